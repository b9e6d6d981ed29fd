"""The pure parts of the tuning procedure (bench/paper_run.py): the rule, the aggregation,
the untuned start and the study settings."""

from __future__ import annotations

import pandas as pd
import paper_run as pr
import pytest


def table(rows: list[tuple[str, int, int, int, float]]) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=["overrides", "failed", "collisions", "low_clearance",
                                       "speed_ratio"])


def test_rank_is_lexicographic_and_keeps_the_grid_order_on_ties() -> None:
    t = table([
        ("fast-but-colliding", 0, 1, 0, 0.99),
        ("low-clearance", 0, 0, 3, 0.95),
        ("safe-slow", 0, 0, 0, 0.80),
        ("safe-fast", 0, 0, 0, 0.90),
        ("safe-fast-twin", 0, 0, 0, 0.90),
        ("failed", 1, 0, 0, 1.00),
    ])
    assert pr.rank(t)["overrides"].tolist() == [
        "safe-fast", "safe-fast-twin", "safe-slow", "low-clearance", "fast-but-colliding",
        "failed"]
    assert list(pr.rank(t).columns) == list(t.columns)  # no helper columns left behind


def test_aggregate_counts_and_averages_over_scenarios() -> None:
    runs = pd.DataFrame({
        "controller": ["erpf"] * 4, "overrides": ["a=1"] * 4,
        "run_status": ["ok", "ok", "ok", "failed"],
        "scenario": ["s1", "s1", "s2", "s2"],
        "collisions": [0, 2, 1, 0], "min_clearance_m": [2.5, 0.0, 1.5, 3.0],
        "speed_ratio": [1.0, 0.8, 0.5, 0.0], "rms_jerk_mps3": [1.0, 2.0, 3.0, 9.0],
    })
    row = pr.aggregate(runs).iloc[0]
    assert (row["runs"], row["failed"], row["collisions"], row["low_clearance"]) == (4, 1, 3, 2)
    # the mean over scenarios of the per-scenario means (the failed run left out)
    assert row["speed_ratio"] == pytest.approx(0.5 * (0.9 + 0.5))
    assert row["min_clearance_m"] == 0.0 and row["rms_jerk"] == pytest.approx(2.0)


def test_untuned_start_spells_values_as_the_grids_do() -> None:
    base = pr.untuned_base("erpf")
    assert base["gamma"] == "20" and base["vy_max"] == "2" and base["d_safe"] == "5"
    assert base["ef_brake"] == "0" and base["ef_shift"] == "0"
    assert base["distance"] == "footprint" and base["multi_start_lanes"] == "all"
    # every key a stage varies is in the start, for every controller
    for c in pr.TUNABLE:
        keys = set(pr.untuned_base(c))
        for grid in pr.GRIDS[c] + [pr.STAGE2, pr.STAGE3] + pr.EF_STAGE.get(c, []):
            assert set(grid) <= keys, (c, grid)


def test_a_pick_is_compared_with_the_defaults_as_the_grids_spell_them() -> None:
    # the defaults themselves: nothing differs
    same = {"gamma": "20", "d_safe": "5", "q_v": "0.05", "distance": "footprint",
            "vy_max": "3", "multi_start_lanes": "all"}
    assert pr.changes_from_defaults("erpf", same) == {}
    # the set the tuning with the floor's lateral span picks
    pick = {**same, "d_safe": "7", "q_v": "0.2"}
    assert pr.changes_from_defaults("erpf", pick) == {"d_safe": ("5", "7"),
                                                      "q_v": ("0.05", "0.2")}
    assert pr.changes_from_defaults("cbf", {"kappa": "0.4"}) == {"kappa": ("0.1", "0.4")}


def test_stage5_halves_gamma_of_the_pick() -> None:
    assert pr._stage5("erpf", {"gamma": "40"}) == [{"gamma": ["20"]}]
    assert pr._stage5("cbf", {"kappa": "0.1"}) == [{"kappa": ["0.2"]}]
    assert pr._stage5("mpc", {}) == [{}]


def test_the_ef_threshold_study_runs_with_the_pulses_on_while_they_are_off() -> None:
    from erpf_sumo.control.controllers import controller_params

    off = float(controller_params("erpf")["ef_brake"]) == 0.0
    assert pr.study_fixed("ef_threshold") == ({"ef_brake": "1"} if off else {})
    assert pr.study_fixed("gamma") == {}
