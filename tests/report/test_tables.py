"""The report's statistics and paper numbers on hand-made runs (exact values)."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from erpf_sumo.report.figures import parse_label
from erpf_sumo.report.paper import paper_metrics, paper_results, paper_text
from erpf_sumo.report.tables import summarise_runs, to_markdown


def _runs() -> pd.DataFrame:
    rows = []
    for seed, (coll, speed, clear, ttc) in enumerate(
        [(0, 30.0, 2.5, None), (2, 32.0, 0.0, 0.4), (1, 34.0, 1.5, 1.2)]
    ):
        rows.append({"scenario": "uncertain_hdvs", "controller": "cbf", "seed": seed,
                     "overrides": "", "run_status": "ok", "collisions": coll,
                     "mean_speed_mps": speed, "speed_ratio": speed / 40.0,
                     "min_clearance_m": clear, "min_ttc_s": ttc, "rms_jerk_mps3": 1.0 + seed,
                     "solve_time_median_ms": 1.0 + seed, "solve_time_p95_ms": 10.0 * (1 + seed)})
    rows.append({"scenario": "uncertain_hdvs", "controller": "cbf", "seed": 3, "overrides": "",
                 "run_status": "failed", "error": "boom"})
    rows.append({"scenario": "uncertain_hdvs", "controller": "erpf", "seed": 0,
                 "overrides": "gamma=2", "run_status": "ok", "collisions": 0,
                 "mean_speed_mps": 40.0, "min_clearance_m": 3.0})
    return pd.DataFrame(rows)


def test_statistics_per_group() -> None:
    st = summarise_runs(_runs())
    cbf = st.loc[("uncertain_hdvs", "cbf", "")]
    assert (cbf["runs"], cbf["failed"]) == (3, 1)
    assert cbf["collisions mean"] == pytest.approx(1.0)
    assert (cbf["collisions min"], cbf["collisions max"], cbf["collisions total"]) == (0, 2, 3)
    assert cbf["runs with any"] == pytest.approx(2 / 3)
    assert cbf["mean speed [m/s]"] == pytest.approx(32.0)
    # 30, 32, 34 m/s: s = 2, t_{0.975, 2} = 4.302653 -> 4.302653 * 2 / sqrt(3)
    assert cbf["mean speed ci95 [m/s]"] == pytest.approx(4.968275, abs=1e-6)
    assert cbf["speed / v_ref"] == pytest.approx(0.8)
    assert cbf["min clearance [m]"] == 0.0 and cbf["min TTC [s]"] == pytest.approx(0.4)
    assert cbf["RMS jerk [m/s³]"] == pytest.approx(2.0)
    assert cbf["solve p50 [ms]"] == pytest.approx(2.0)
    assert cbf["solve p95 [ms]"] == pytest.approx(20.0)
    assert cbf["paper"] == "collisions 3/run (0–6) over 20 runs"
    erpf = st.loc[("uncertain_hdvs", "erpf", "gamma=2")]
    assert erpf["paper"] == ""  # only the default parameter set gets the paper's numbers
    assert math.isnan(erpf["min TTC [s]"])
    md = to_markdown(st, ["cbf", "erpf"])
    assert ("| `cbf` | (defaults) | 3 | 1 | 1.00 (0–2) | 3 | 67 % (20.8–93.9) | 32.00 ± 4.97 "
            "| 80 % | — | 0.00 |") in md
    # one run has no confidence interval
    assert math.isnan(erpf["mean speed ci95 [m/s]"])
    # 0 of 1: the Wilson interval's upper end z^2 / (1 + z^2) = 79.3 %
    assert "| `erpf` | gamma=2 | 1 | 0 | 0.00 (0–0) | 0 | 0 % (0–79.3) | 40.00 | — |" in md


def test_paper_numbers_match_the_notes() -> None:
    # NOTES.md: benchmark overtake, 20 runs: speed MPC ~ RPF ~ ERPF ~ 35, CBF ~ 29 m/s;
    # collisions MPC 9, RPF 7, CBF 0, ERPF 0. Uncertain HDVs: ERPF 0, CBF 3 (0-6),
    # RPF 8.5 (5-12), MPC 9. Three-lane highway: min clearance 4.3 m, no collision.
    assert paper_metrics("benchmark_overtake", "cbf") == {"mean_speed_mps": 29.0, "collisions": 0}
    assert paper_metrics("benchmark_overtake", "mpc")["collisions"] == 9
    assert paper_metrics("uncertain_hdvs", "rpf") == {
        "collisions_mean": 8.5, "collisions_min": 5, "collisions_max": 12}
    assert paper_metrics("highway3", "erpf")["min_clearance_m"] == 4.3
    assert paper_metrics("overtake", "erpf") == {} and paper_text("overtake", "mpc") == ""
    assert paper_results()["scenarios"]["benchmark_overtake"]["runs"] == 20
    assert paper_text("benchmark_overtake", "rpf") == "speed ≈35 m/s; collisions 7 over 20 runs"


def test_parse_label_keeps_commas_inside_values() -> None:
    assert parse_label("") == {}
    assert parse_label("a=1,b=x,y,c=3") == {"a": "1", "b": "x,y", "c": "3"}


def test_speed_against_sumos_driver_on_the_same_seeds() -> None:
    """Each run's mean speed over SUMO's driver's on the same scenario and seed, averaged:
    erpf at 30 and 24 m/s where sumo drove 25 and 20 -> 1.2; seed 2 has no sumo run and is
    left out; sumo against itself is 1; a scenario without sumo runs gets none."""
    rows = [("a", "erpf", 0, 30.0), ("a", "erpf", 1, 24.0), ("a", "erpf", 2, 99.0),
            ("a", "sumo", 0, 25.0), ("a", "sumo", 1, 20.0), ("b", "erpf", 0, 10.0)]
    runs = pd.DataFrame([{"scenario": sc, "controller": c, "seed": sd, "mean_speed_mps": v,
                          "run_status": "ok", "overrides": "", "collisions": 0}
                         for sc, c, sd, v in rows])
    stats = summarise_runs(runs)
    assert stats.loc[("a", "erpf", ""), "speed / sumo"] == pytest.approx(1.2)
    assert stats.loc[("a", "sumo", ""), "speed / sumo"] == pytest.approx(1.0)
    assert math.isnan(stats.loc[("b", "erpf", ""), "speed / sumo"])
    assert stats.loc[("a", "erpf", ""), "speed / sumo ci95"] == pytest.approx(0.0)
    assert "| 120.0 % ± 0.0 |" in to_markdown(stats)


def test_confidence_half_width_closed_form() -> None:
    """t_{0.975, n-1} s / sqrt(n): 1, 2, 3, 4 has s = sqrt(5/3) and t_{0.975, 3} =
    3.182446, so 3.182446 sqrt(5/3) / 2; NaN is ignored; under two values there is none."""
    from erpf_sumo.report.tables import ci95_half_width

    assert ci95_half_width([1.0, 2.0, 3.0, 4.0]) == pytest.approx(2.054260, abs=1e-6)
    assert ci95_half_width([1.0, math.nan, 2.0, 3.0, 4.0]) == pytest.approx(2.054260, abs=1e-6)
    # n = 200 (the evaluation's seeds): t_{0.975, 199} = 1.971957
    x = [0.0, 1.0] * 100
    assert ci95_half_width(x) == pytest.approx(1.971957 * 0.5012547 / math.sqrt(200), abs=1e-6)
    assert math.isnan(ci95_half_width([5.0])) and math.isnan(ci95_half_width([]))


def test_paired_ratio_interval_in_the_table() -> None:
    """Ratios 1.0, 1.1, 1.2 over three seeds against sumo: mean 1.1, s = 0.1, t_{0.975, 2}
    = 4.302653, half-width 0.248414 -> "110.0 % ± 24.8"."""
    rows = [("erpf", 0, 20.0), ("erpf", 1, 22.0), ("erpf", 2, 24.0),
            ("sumo", 0, 20.0), ("sumo", 1, 20.0), ("sumo", 2, 20.0)]
    runs = pd.DataFrame([{"scenario": "a", "controller": c, "seed": sd, "mean_speed_mps": v,
                          "run_status": "ok", "overrides": "", "collisions": 0}
                         for c, sd, v in rows])
    stats = summarise_runs(runs)
    assert stats.loc[("a", "erpf", ""), "speed / sumo"] == pytest.approx(1.1)
    assert stats.loc[("a", "erpf", ""), "speed / sumo ci95"] == pytest.approx(0.248414, abs=1e-6)
    assert "| 22.00 ± 4.97 | — | 110.0 % ± 24.8 |" in to_markdown(stats)


def test_wilson_interval_closed_form() -> None:
    """(p + z^2/2n -+ z sqrt(p (1 - p)/n + z^2/4n^2)) / (1 + z^2/n) with z = 1.959964: 0 of
    200 gives [0, z^2 / (200 + z^2)] = [0, 1.8845 %] (no collision in 200 runs still allows
    up to 1.9 % per run); 2 of 3 gives [20.77 %, 93.85 %]."""
    from erpf_sumo.report.tables import wilson95

    z = 1.959964
    lo, hi = wilson95(0, 200)
    assert lo == pytest.approx(0.0, abs=1e-12)
    assert hi == pytest.approx(z * z / (200 + z * z), abs=1e-6)
    p, n = 2 / 3, 3
    c, h = p + z * z / (2 * n), z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    assert wilson95(2, 3) == pytest.approx(((c - h) / (1 + z * z / n), (c + h) / (1 + z * z / n)),
                                           abs=1e-6)
    assert all(math.isnan(v) for v in wilson95(0, 0))
