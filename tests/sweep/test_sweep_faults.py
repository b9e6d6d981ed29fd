"""Failure capture, --retry-failed, worker crashes and a killed sweep (fault-injecting fakes).

These need faults the real simulator cannot be made to produce on demand, so they use the
deterministic fake run function of ``sweep_fakes``; everything else about the sweep (the
process pool, the store, the CLI) is the real thing.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from sweep_fakes import expected_summary, fake_run

from erpf_sumo.errors import UserError
from erpf_sumo.sweep.engine import run_sweep
from erpf_sumo.sweep.spec import build_matrix
from erpf_sumo.sweep.store import ResultStore, is_timing_column

HERE = Path(__file__).resolve().parent


def _fresh_signals() -> None:
    """In the child before exec: SIGINT and SIGTERM as a shell would give them to a
    foreground command (default action, not blocked), whatever this test process inherited
    or was left with by the tests before it (an ignored disposition survives exec)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
SCENARIOS = ["lane_change", "overtake"]
CONTROLLERS = ["mpc", "erpf"]


def _matrix(**overrides: str):
    return build_matrix(SCENARIOS, CONTROLLERS, range(2), overrides=overrides)


def test_failed_run_is_recorded_and_retried(tmp_path) -> None:
    marker = tmp_path / "armed"
    marker.touch()
    specs = _matrix(**{"fake.fail_seed": "1", "fake.marker": str(marker)})
    out = tmp_path / "store"
    first = run_sweep(specs, out, workers=2, run_fn=fake_run, progress=False)
    assert (first.total, first.done, first.failed, first.skipped) == (8, 4, 4, 0)
    runs = pd.read_parquet(out / "runs")
    assert len(runs) == 8 and runs["run_key"].is_unique
    failed = runs[runs["run_status"] == "failed"]
    assert sorted(failed["seed"]) == [1, 1, 1, 1]
    assert failed["error"].str.contains("FakeSimulationError: injected failure for seed 1").all()
    assert failed["traceback"].str.contains("raise FakeSimulationError").all()
    assert failed["mean_speed_mps"].isna().all()  # summary columns exist, empty
    # the partial log of a failed run is kept (10 of 40 steps)
    key = failed["run_key"].iloc[0]
    assert len(pd.read_parquet(out / "steps" / f"{key}.parquet")) == 10

    # Without --retry-failed nothing is re-run; with it, only the failed runs are.
    again = run_sweep(specs, out, workers=2, run_fn=fake_run, progress=False)
    assert (again.executed, again.skipped) == (0, 8)
    marker.unlink()
    ok_mtimes = {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*seed00000*")}
    retry = run_sweep(specs, out, workers=2, run_fn=fake_run, retry_failed=True, progress=False)
    assert (retry.done, retry.failed, retry.skipped) == (4, 0, 4)
    assert {p: p.stat().st_mtime_ns for p in ok_mtimes} == ok_mtimes
    runs = pd.read_parquet(out / "runs")
    assert len(runs) == 8 and runs["run_key"].is_unique and (runs["run_status"] == "ok").all()
    assert runs["error"].isna().all()
    _assert_matches_direct_calls(runs, specs)


def test_crashing_worker_process_fails_only_its_run(tmp_path) -> None:
    marker = tmp_path / "armed"
    marker.touch()
    specs = _matrix(**{"fake.crash_seed": "1", "fake.marker": str(marker), "fake.sleep_s": "0.05"})
    specs = [s for s in specs if s.seed == 0 or (s.scenario, s.controller) == ("overtake", "erpf")]
    res = run_sweep(specs, tmp_path / "store", workers=2, run_fn=fake_run, progress=False)
    assert (res.total, res.done, res.failed) == (5, 4, 1)
    runs = pd.read_parquet(tmp_path / "store" / "runs")
    bad = runs[runs["run_status"] == "failed"]
    assert list(bad["seed"]) == [1] and list(bad["controller"]) == ["erpf"]
    assert "died again when re-run alone" in bad["error"].iloc[0]
    assert "BrokenProcessPool" in bad["error"].iloc[0]
    _assert_matches_direct_calls(runs[runs["run_status"] == "ok"], specs)


def test_hung_run_is_stopped_by_the_timeout(tmp_path) -> None:
    specs = [s for s in _matrix(**{"fake.hang_seed": "1"}) if s.scenario == "overtake"]
    res = run_sweep(specs, tmp_path, workers=2, run_fn=fake_run, timeout_s=1.0,
                    progress=False)
    assert (res.done, res.failed) == (2, 2)
    runs = pd.read_parquet(tmp_path / "runs")
    bad = runs[runs["run_status"] == "failed"]
    assert sorted(bad["seed"]) == [1, 1]
    assert bad["error"].str.startswith("RunTimeout: the run exceeded the time limit of 1 s").all()
    assert bad["traceback"].str.contains("time.sleep").all()  # where it hung
    assert (runs.loc[runs["seed"] == 0, "run_status"] == "ok").all()


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT], ids=["kill-9", "ctrl-c"])
def test_killed_cli_sweep_resumes_without_duplicates(tmp_path, sig) -> None:
    out = tmp_path / "store"
    cmd = [sys.executable, "-m", "erpf_sumo.cli", "sweep", "--scenarios", *SCENARIOS,
           "--controllers", *CONTROLLERS, "--seeds", "2", "--workers", "1", "--out", str(out),
           "--runner", "sweep_fakes:fake_run", "--set", "fake.sleep_s=0.4", "--no-progress"]
    path = os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")])
    env = {**os.environ, "PYTHONPATH": path}
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, preexec_fn=_fresh_signals,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    runs_dir = out / "runs"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(list(runs_dir.glob("*.parquet"))) < 3:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    os.killpg(proc.pid, sig)  # the CLI and its worker processes, mid-run
    _, err = proc.communicate(timeout=30)
    if sig == signal.SIGINT:
        assert proc.returncode == 130
        assert b"run the same command again to resume" in err
    landed = {p.name for p in runs_dir.glob("*.parquet")}
    assert 3 <= len(landed) < 8
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert f"{len(landed)} already stored, {8 - len(landed)} done, 0 failed" in done.stdout
    runs = pd.read_parquet(runs_dir)
    assert len(runs) == 8 and runs["run_key"].is_unique
    assert sorted(runs["run_key"]) == sorted(s.key for s in _matrix(**{"fake.sleep_s": "0.4"}))
    assert not list(out.glob("*/.*.tmp"))
    assert len(list((out / "steps").glob("*.parquet"))) == 8


def _assert_matches_direct_calls(runs: pd.DataFrame, specs) -> None:
    by_key = {s.key: s for s in specs}
    for _, row in runs.iterrows():
        want = expected_summary(by_key[row["run_key"]])
        for k, v in want.items():
            if not is_timing_column(k):
                assert row[k] == v, (row["run_key"], k)


def test_store_reads_back_what_the_sweep_wrote(tmp_path) -> None:
    specs = _matrix()
    run_sweep(specs, tmp_path, workers=2, run_fn=fake_run, progress=False)
    store = ResultStore(tmp_path)
    nb = store.load_log("neighbours")
    assert len(nb) == 8 * 80 and set(nb["id"]) == {"hdv1", "hdv2"}
    steps = store.load_log("steps", [specs[0].key])
    assert len(steps) == 40 and (steps["run_key"] == specs[0].key).all()
    # a column selection reads those columns only, in the order asked, with the same values
    some = store.load_log("steps", [specs[0].key], columns=["t", "run_key"])
    assert list(some.columns) == ["t", "run_key"]
    pd.testing.assert_frame_equal(some, steps[["t", "run_key"]])
    with pytest.raises(UserError, match=r"no column 'speed'; they have: .*run_key"):
        store.load_log("steps", columns=["t", "speed"])
    assert list(store.load_log("steps", ["no-such-run"], columns=["t"]).columns) == ["t"]


def test_runs_made_by_other_code_are_kept_and_reported(tmp_path, capsys) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    from erpf_sumo.cli import main as cli_main
    from erpf_sumo.report.build import build_report
    from erpf_sumo.sweep.execute import code_fingerprint

    argv = ["sweep", "--scenarios", "lane_change", "--controllers", "mpc", "--seeds", "2",
            "--out", str(tmp_path), "--runner", "sweep_fakes:fake_run", "--no-progress"]
    assert cli_main(argv) == 0
    assert "warning" not in capsys.readouterr().err
    runs = pd.read_parquet(tmp_path / "runs")
    assert (runs["code"] == code_fingerprint()).all() and len(code_fingerprint()) == 12
    # pretend one run was made by an older version of the code
    path = tmp_path / "runs" / f"{runs['run_key'].iloc[0]}.parquet"
    t = pq.read_table(path)
    t = t.set_column(t.schema.get_field_index("code"), "code", pa.array(["0123456789ab"]))
    pq.write_table(t, path)
    assert cli_main(argv) == 0
    cap = capsys.readouterr()
    assert "2 already stored, 0 done" in cap.out
    assert "warning: 1 of the 2 stored runs of this matrix were made by other code" in cap.err
    text = build_report(tmp_path).path.read_text()
    assert "made by 2 different versions of the code" in text


def test_a_terminated_cli_sweep_stops_its_workers(tmp_path) -> None:
    """SIGTERM to the sweep's own process only (what `kill PID` or a batch system does):
    it stops as on Ctrl-C (exit 130, the resume hint), and no worker process outlives it
    by more than its current run."""
    out, pids = tmp_path / "store", tmp_path / "pids"
    pids.mkdir()
    cmd = [sys.executable, "-m", "erpf_sumo.cli", "sweep", "--scenarios", *SCENARIOS,
           "--controllers", *CONTROLLERS, "--seeds", "4", "--workers", "2", "--out", str(out),
           "--runner", "sweep_fakes:fake_run", "--set", "fake.sleep_s=1.0",
           "--set", f"fake.pid_dir={pids}", "--no-progress"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE),
                                                        os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, preexec_fn=_fresh_signals,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(list((out / "runs").glob("*.parquet"))) < 2:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)  # the client alone, not its process group
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130
    assert b"run the same command again to resume" in err
    workers = [int(p.name) for p in pids.iterdir()]
    assert workers and proc.pid not in workers

    def alive(pid: int) -> bool:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True

    deadline = time.monotonic() + 10  # a worker ends its current run (1 s) at most
    while time.monotonic() < deadline and any(alive(p) for p in workers):
        time.sleep(0.1)
    assert not any(alive(p) for p in workers)
    assert len(list((out / "runs").glob("*.parquet"))) < 16
