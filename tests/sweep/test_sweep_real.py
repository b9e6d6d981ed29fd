"""The sweep with the real SUMO runner: pool vs Dask, determinism, CLI, and the report.

The small matrix is 2 scenarios x 2 controllers x 2 seeds. ``uncertain_hdvs`` draws random
HDV accelerations from the seed, so its two seeds give different runs: a mix-up of seeds
or results between runs would show as a mismatch.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pandas as pd
import pytest

from erpf_sumo.cli import main as cli_main
from erpf_sumo.sweep.engine import run_sweep
from erpf_sumo.sweep.execute import run_real
from erpf_sumo.sweep.spec import build_matrix
from erpf_sumo.sweep.store import is_timing_column

pytestmark = pytest.mark.sumo

SCENARIOS = ["uncertain_hdvs", "lane_change"]
CONTROLLERS = ["mpc", "erpf"]
SPECS = build_matrix(SCENARIOS, CONTROLLERS, range(2))


@pytest.fixture(scope="module")
def pool_store(tmp_path_factory):
    out = tmp_path_factory.mktemp("pool")
    res = run_sweep(SPECS, out, workers=2, progress=False)
    assert (res.total, res.done, res.failed) == (8, 8, 0), res.failed_keys
    return out


def _comparable(df: pd.DataFrame) -> pd.DataFrame:
    # `code` says which source made a run: other helpers' commits during a test change it
    cols = [c for c in df.columns if not is_timing_column(c) and c != "code"]
    return df[cols].sort_values("run_key").reset_index(drop=True)


def test_pool_and_dask_cluster_give_the_same_runs(pool_store, tmp_path) -> None:
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster:
        res = run_sweep(SPECS, tmp_path, scheduler=cluster.scheduler_address, progress=False)
    assert (res.total, res.done, res.failed, res.workers) == (8, 8, 0, None)
    assert res.scheduler.startswith("tcp://")
    a = _comparable(pd.read_parquet(pool_store / "runs"))
    b = _comparable(pd.read_parquet(tmp_path / "runs"))
    assert len(a) == 8 and list(a["run_key"]) == sorted(s.key for s in SPECS)
    assert "wall_time_s" in pd.read_parquet(pool_store / "runs").columns  # excluded above
    pd.testing.assert_frame_equal(a, b)
    for spec in SPECS:  # the per-step logs too, value for value
        sa = pd.read_parquet(pool_store / "steps" / f"{spec.key}.parquet")
        sb = pd.read_parquet(tmp_path / "steps" / f"{spec.key}.parquet")
        pd.testing.assert_frame_equal(sa.drop(columns="solve_time_s"),
                                      sb.drop(columns="solve_time_s"))
        assert len(sa) == sa["t"].nunique() > 50
    # the comparison can fail: the seeds of uncertain_hdvs give different runs
    u = a[(a["scenario"] == "uncertain_hdvs") & (a["controller"] == "erpf")]
    assert u["seed"].tolist() == [0, 1]
    assert u["mean_speed_mps"].iloc[0] != u["mean_speed_mps"].iloc[1]


def test_stored_run_equals_a_direct_run(pool_store) -> None:
    spec = next(s for s in SPECS if s.scenario == "uncertain_hdvs" and s.seed == 1)
    direct = run_real(spec)
    row = pd.read_parquet(pool_store / "runs").set_index("run_key").loc[spec.key]
    n = 0
    for k, v in direct.summary.items():
        if is_timing_column(k) or k == "error":
            continue
        stored = row[k]
        if v is None or (isinstance(v, float) and math.isnan(v)):
            assert pd.isna(stored), k
        else:
            assert stored == v, k
        n += 1
    assert n > 20
    assert row["run_status"] == "ok" and row["param_hash"] == spec.param_hash
    steps = pd.read_parquet(pool_store / "steps" / f"{spec.key}.parquet")
    np.testing.assert_array_equal(steps["x"].to_numpy(), direct.steps["x"].to_numpy())
    nb = pd.read_parquet(pool_store / "neighbours" / f"{spec.key}.parquet")
    assert len(nb) == len(direct.neighbours) > 0 and nb["ef"].notna().any()


def test_rerun_skips_everything_and_resume_fills_gaps(pool_store, tmp_path) -> None:
    again = run_sweep(SPECS, pool_store, workers=2, progress=False)
    assert (again.skipped, again.executed) == (8, 0)
    # a store missing two runs (as after a kill) gets exactly those two
    import shutil

    shutil.copytree(pool_store, tmp_path / "s", ignore=shutil.ignore_patterns(".lock"))
    gone = [SPECS[1].key, SPECS[6].key]
    for k in gone:
        (tmp_path / "s" / "runs" / f"{k}.parquet").unlink()
    res = run_sweep(SPECS, tmp_path / "s", workers=2, progress=False)
    assert (res.skipped, res.done) == (6, 2)
    runs = pd.read_parquet(tmp_path / "s" / "runs")
    assert len(runs) == 8 and runs["run_key"].is_unique
    pd.testing.assert_frame_equal(_comparable(runs),
                                  _comparable(pd.read_parquet(pool_store / "runs")))


def test_cli_rejects_bad_input_in_one_line(tmp_path, capsys) -> None:
    cases = [
        (["--controllers", "nope"], "unknown nope; valid:"),
        (["--scenarios", "atlantis"], "--scenarios: unknown scenario 'atlantis'"),
        (["--set", "warp=9"], "--set warp: not a parameter of controller"),
        (["--set", "gamma=abc"], "gamma"),
        (["--set", "cbf:kappa=1", "--controllers", "erpf"], "controller 'cbf' is not in"),
        (["--seed-range", "5:2"], "--seed-range"),
        (["--workers", "0"], "--workers must be at least 1"),
        (["--timeout", "0"], "--timeout must be a positive number"),
        (["--vary", "gamma=1,1"], "--vary gamma: a value is listed twice"),
    ]
    for extra, needle in cases:
        code = cli_main(["sweep", "--out", str(tmp_path / "x"), "--no-progress", *extra])
        err = capsys.readouterr().err.strip()
        assert code == 2, extra
        assert needle in err and "\n" not in err and "Traceback" not in err, (extra, err)
    assert not (tmp_path / "x" / "runs").exists() or not list((tmp_path / "x" / "runs").iterdir())


def test_cli_parameter_study_with_scoped_vary(tmp_path, capsys) -> None:
    from erpf_sumo.report.build import build_report

    argv = ["sweep", "--scenarios", "lane_change", "--controllers", "mpc", "erpf",
            "--seeds", "1", "--workers", "2", "--out", str(tmp_path), "--no-progress",
            "--vary", "erpf:gamma=0.5,4.0", "--set", "erpf:lam=2.0", "--end", "6"]
    assert cli_main(argv) == 0
    assert "3 runs: 0 already stored, 3 done, 0 failed" in capsys.readouterr().out
    runs = pd.read_parquet(tmp_path / "runs").sort_values("overrides")
    assert list(runs["overrides"]) == ["", "gamma=0.5,lam=2.0", "gamma=4.0,lam=2.0"]
    assert (runs["sim_time_s"] - 6.0).abs().max() < 0.11
    # the mpc run's key is the one of a sweep without the erpf-only parameters
    plain = build_matrix(["lane_change"], ["mpc"], [0], end=6.0)[0]
    assert runs["run_key"].iloc[0] == plain.key
    erpf = runs[runs["controller"] == "erpf"]
    assert erpf["rms_jerk_mps3"].nunique() == 2  # gamma reached the controller
    res = build_report(tmp_path)
    assert "param_gamma" in res.figures and res.figures["param_gamma"].stat().st_size > 10_000
    assert "param_lam" not in res.figures  # one value only: no study
    text = res.path.read_text()
    assert "## Parameter study" in text and "| `erpf` | gamma=4.0,lam=2.0 |" in text


def test_report_builds_every_figure(pool_store) -> None:
    from erpf_sumo.report.build import build_report

    res = build_report(pool_store)
    assert res.missing == {}, res.missing
    expected = {"comparison", "field_heatmap_1", "field_heatmap_2", "ellipse_grid"} | {
        f"{kind}_{s}" for s in SCENARIOS for kind in ("trajectories", "ef_distance")}
    assert set(res.figures) == expected
    text = res.path.read_text()
    for name, path in res.figures.items():
        assert path.stat().st_size > 10_000, name  # a real PNG, not an empty canvas
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"(figures/{name}.png)" in text
    assert "### uncertain_hdvs" in text and "collisions 0/run (0–0) over 20 runs" in text
    assert "Figure not drawn" not in text
    stats = pd.read_csv(pool_store / "stats.csv")
    assert len(stats) == 4 and stats["runs"].tolist() == [2, 2, 2, 2]
    runs = pd.read_parquet(pool_store / "runs")
    want = runs[(runs["scenario"] == "uncertain_hdvs") & (runs["controller"] == "erpf")]
    got = stats[(stats["scenario"] == "uncertain_hdvs") & (stats["controller"] == "erpf")]
    assert got["mean speed [m/s]"].iloc[0] == pytest.approx(want["mean_speed_mps"].mean())
    assert got["min clearance [m]"].iloc[0] == pytest.approx(want["min_clearance_m"].min())
    assert "ERPF vs RPF risk field at t = 3.0 s (uncertain_hdvs, erpf run, seed 0)" in text


def test_report_degrades_without_logs(pool_store, tmp_path) -> None:
    import shutil

    from erpf_sumo.report.build import build_report

    shutil.copytree(pool_store / "runs", tmp_path / "runs")
    res = build_report(tmp_path)
    assert set(res.figures) == {"comparison", "ellipse_grid"}
    text = res.path.read_text()
    assert text.count("**Figure not drawn**") == len(res.missing) == 6
    assert "no per-step logs" in res.missing["trajectories_lane_change"]
    stats_rows = [ln for ln in text.splitlines() if ln.startswith("| `")]
    assert len(stats_rows) == 4


def test_report_of_an_empty_directory_is_a_user_error(tmp_path, capsys) -> None:
    assert cli_main(["report", str(tmp_path)]) == 2
    assert "holds no runs" in capsys.readouterr().err


def test_real_simulation_error_is_stored_with_its_partial_log(tmp_path) -> None:
    # driving past the end of the lane_change road raises SimulationError in the runner
    # (erpf gets there at t = 99.1 s; mpc stops for good after its first contact)
    spec = build_matrix(["lane_change"], ["erpf"], [0], end=120.0)[0]
    res = run_sweep([spec], tmp_path, workers=1, progress=False)
    assert (res.done, res.failed) == (0, 1)
    row = pd.read_parquet(tmp_path / "runs").iloc[0]
    assert row["error"].startswith("SimulationError: ego 'ego' reached the end of its route")
    assert "run_scenario" in row["traceback"] and "raise SimulationError" in row["traceback"]
    steps = pd.read_parquet(tmp_path / "steps" / f"{spec.key}.parquet")
    t_fail = float(row["error"].split(" at t=")[1].split(" s")[0])
    assert 50 < len(steps) and steps["t"].max() == pytest.approx(t_fail, abs=0.11)
