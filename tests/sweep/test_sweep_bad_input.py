"""Bad input to ``sweep`` and ``report`` and damaged stores: exit codes, messages, files kept.

Most cases use the deterministic fake run function of ``sweep_fakes`` through the real CLI
(the checks under test happen before or after the runs, not in them); one test (marked
``sumo``) drives the SUMO runner.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from sweep_fakes import N_STEPS, expected_summary, fake_run

import erpf_sumo.sweep.store as store_mod
from erpf_sumo.cli import main as cli_main
from erpf_sumo.sweep.cli import MAX_RUNS
from erpf_sumo.sweep.execute import execute_run
from erpf_sumo.sweep.spec import RunSpec, build_matrix
from erpf_sumo.sweep.store import ResultStore

FAKE = ["--scenarios", "lane_change", "--controllers", "mpc", "--runner",
        "sweep_fakes:fake_run", "--no-progress"]
KEY0, KEY1 = (s.key for s in build_matrix(["lane_change"], ["mpc"], range(2)))


def _sweep(capsys, out: Path, *extra: str) -> tuple[int, str, str]:
    code = cli_main(["sweep", *FAKE, "--seeds", "2", "--out", str(out), *extra])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def _error_line(err: str, command: str = "sweep") -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err  # one line, no traceback
    assert lines[0].startswith(f"erpf-sumo {command}: error: ")
    return lines[0]


def _not_writable(store: Path, monkeypatch) -> None:
    """``store`` reads as not writable (os.access), even to root."""
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: (
        False if Path(p) == store and mode & os.W_OK else real_access(p, mode, **kw)))


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


# ---------------------------------------------------------------------- --out
def test_out_at_an_existing_file_is_refused_before_any_run(tmp_path, capsys) -> None:
    target = tmp_path / "notes.txt"
    target.write_text("my notes\n")
    code, out, err = _sweep(capsys, target)
    assert code == 2 and out == ""
    line = _error_line(err)
    assert f"--out '{target}' is an existing file, not a folder" in line
    assert target.read_text() == "my notes\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_out_in_a_read_only_folder_is_refused_before_any_run(tmp_path, capsys,
                                                              monkeypatch) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    # root may write anywhere: the permission check is made to answer as for a user
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: (
        False if Path(p) == ro and mode & os.W_OK else real_access(p, mode, **kw)))
    try:
        code, out, err = _sweep(capsys, ro / "store")
        assert code == 2 and out == ""
        assert f"'{ro}' is not writable; choose a folder you can write to" in _error_line(err)
        assert list(ro.iterdir()) == []
    finally:
        ro.chmod(0o755)


def test_out_that_cannot_be_created_is_one_line(capsys) -> None:
    # Linux's /proc takes no new folders, not even from root (for whom os.access says
    # writable)
    code, out, err = _sweep(capsys, Path("/proc/erpf-sumo-no-such/store"))
    assert code == 2 and out == ""
    assert "/proc" in _error_line(err)
    assert not Path("/proc/erpf-sumo-no-such").exists()


def test_dry_run_reads_a_read_only_store(tmp_path, capsys, monkeypatch) -> None:
    store = tmp_path / "store"
    assert _sweep(capsys, store)[0] == 0
    _not_writable(store, monkeypatch)
    store.chmod(0o555)
    try:
        code = cli_main(["sweep", *FAKE, "--seeds", "3", "--out", str(store), "--dry-run"])
        cap = capsys.readouterr()
        assert code == 0, cap.err
        assert "3 runs (1 scenarios x 1 controllers x 3 seeds): 2 stored, 0 stored as failed, " \
               "1 to run" in cap.out
        code, _, err = _sweep(capsys, store, "--seeds", "3")  # a real sweep still refuses it
        assert code == 2 and "is not writable" in _error_line(err)
    finally:
        store.chmod(0o755)


# ---------------------------------------------------------------------- store writes failing
def _fail_writes_from(monkeypatch, n: int, how: str) -> list[Path]:
    """Make the store's writes fail from the ``n``-th file on (a disk that fills up, or a
    folder made read-only); returns the paths of the attempts that failed."""
    real_fsync, real_write = os.fsync, store_mod._atomic_write
    calls, failed = [0], []

    def fsync(fd: int) -> None:  # the real write, with the disk full when it is flushed
        calls[0] += 1
        if calls[0] >= n:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real_fsync(fd)

    def atomic_write(path: Path, blob: bytes) -> None:
        calls[0] += 1
        if calls[0] >= n:
            failed.append(path)
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(path))
        real_write(path, blob)

    if how == "full":
        monkeypatch.setattr(os, "fsync", fsync)
    else:
        monkeypatch.setattr(store_mod, "_atomic_write", atomic_write)
    return failed


@pytest.mark.parametrize(("how", "reason"), [("full", "[Errno 28] No space left on device"),
                                             ("denied", "[Errno 13] Permission denied")])
def test_a_store_write_failing_mid_sweep_stops_and_keeps_the_stored_runs(
        tmp_path, capsys, monkeypatch, how, reason) -> None:
    store = tmp_path / "store"
    assert _sweep(capsys, store)[0] == 0
    before = {p: p.read_bytes() for p in store.glob("*/*.parquet")}
    # each run writes 3 files (steps, neighbours, then its row): the 2nd new run's row fails
    _fail_writes_from(monkeypatch, 6, how)
    code, out, err = _sweep(capsys, store, "--seeds", "6", "--workers", "2")
    assert code == 2 and out == ""
    line = _error_line(err)
    assert f"writing {store}/runs/" in line and f".parquet failed ({reason})" in line
    assert "the sweep stopped with 3 of its 6 runs stored" in line
    assert "free disk space or make" in line and "run the same command again to resume" in line
    assert {p: p.read_bytes() for p in before} == before
    statuses = ResultStore(store).scan().statuses
    assert len(statuses) == 3 and set(statuses.values()) == {"ok"}
    assert not list(store.glob("*/.*.tmp"))  # no half-written temporary is left

    monkeypatch.undo()
    code, out, _ = _sweep(capsys, store, "--seeds", "6")
    assert code == 0
    assert "6 runs: 3 already stored, 3 done, 0 failed" in out
    assert {p: p.read_bytes() for p in before} == before


def test_store_write_names_the_file_that_failed(tmp_path, monkeypatch) -> None:
    store = ResultStore(tmp_path).open()
    failed = _fail_writes_from(monkeypatch, 3, "denied")
    spec = RunSpec("lane_change", "mpc", 0)
    with pytest.raises(store_mod.StoreWriteError) as exc:
        store.write(execute_run(spec, fake_run))
    assert exc.value.path == store.runs_dir / f"{spec.key}.parquet" == failed[0]
    assert str(exc.value) == (f"writing {exc.value.path} failed ([Errno 13] Permission denied)")
    assert store.scan().statuses == {}  # the logs were written, the row was not: not stored


# ---------------------------------------------------------------------- seeds
@pytest.mark.parametrize(("args", "message"), [
    (["--seed-range", "2147483647:2147483649"],
     "--seed-range '2147483647:2147483649': B can be at most 2147483648 (B excluded)"),
    (["--seeds", "2147483649"], "--seeds 2147483649: give a number of seeds from 1 to "
     "2147483648"),
    (["--seeds", "0"], "--seeds 0: give a number of seeds from 1 to 2147483648"),
    (["--seed-range=-1:2"], "--seed-range '-1:2' is not A:B with integers 0 <= A < B"),
])
def test_seeds_outside_sumo_range_are_refused_up_front(tmp_path, capsys, args, message) -> None:
    out = tmp_path / "store"
    code = cli_main(["sweep", *FAKE, *args, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert message in _error_line(err)
    assert not out.exists()  # nothing stored, not even as failed runs


@pytest.mark.parametrize(("args", "message"), [
    (["--seeds", "100000000"], "this sweep would be 100,000,000 runs (1 scenarios x 1 "
     "controllers x 100000000 seeds); one sweep is at most 1,000,000 runs: give fewer seeds, "
     "or split it with --seed-range into several sweeps into the same --out"),
    (["--seed-range", "0:2147483648"], "this sweep would be 2,147,483,648 runs"),
    (["--seeds", "400000", "--vary", "k=1,2,3"],
     "1,200,000 runs (1 scenarios x 1 controllers x 400000 seeds x 3 parameter sets)"),
])
def test_a_matrix_over_the_run_limit_is_refused_up_front(tmp_path, capsys, args,
                                                         message) -> None:
    out = tmp_path / "store"
    code = cli_main(["sweep", *FAKE, *args, "--out", str(out), "--dry-run"])
    assert code == 2
    assert message in _error_line(capsys.readouterr().err)
    assert not out.exists()


def test_the_run_limit_is_in_the_help(capsys) -> None:
    assert MAX_RUNS == 1_000_000
    with pytest.raises(SystemExit):
        cli_main(["sweep", "--help"])
    assert "one sweep is at most 1,000,000 runs" in " ".join(capsys.readouterr().out.split())


def test_the_largest_seed_runs(tmp_path, capsys) -> None:
    out = tmp_path / "store"
    code = cli_main(["sweep", *FAKE, "--seed-range", "2147483646:2147483648", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    runs = pd.read_parquet(out / "runs")
    assert sorted(runs["seed"]) == [2147483646, 2147483647]
    assert (runs["run_status"] == "ok").all()


def test_runspec_refuses_a_seed_sumo_cannot_take() -> None:
    with pytest.raises(ValueError, match="from 0 to 2147483647"):
        RunSpec("lane_change", "mpc", 2**31)


@pytest.mark.parametrize(("args", "message"), [
    (["--end", "nan"], "--end nan: give a positive number of seconds (the simulation end of "
     "every run), or inf"),
    (["--end", "-1"], "--end -1.0: give a positive number of seconds"),
    (["--end", "0"], "--end 0.0: give a positive number of seconds"),
    (["--workers", "0"], "--workers must be at least 1, got 0"),
    (["--timeout", "0"], "--timeout must be a positive number of seconds, got 0.0"),
])
def test_bad_numbers_are_refused_up_front(tmp_path, capsys, args, message) -> None:
    out = tmp_path / "store"
    code = cli_main(["sweep", *FAKE, "--seeds", "2", *args, "--out", str(out)])
    assert code == 2
    assert message in _error_line(capsys.readouterr().err)
    assert not out.exists()


def test_end_inf_runs_to_the_end_of_the_road(tmp_path, capsys) -> None:
    out = tmp_path / "store"
    code = cli_main(["sweep", *FAKE, "--seeds", "1", "--end", "inf", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    spec = build_matrix(["lane_change"], ["mpc"], [0], end=float("inf"))[0]
    assert spec.key != KEY0  # the end time is part of the run key
    assert pd.read_parquet(out / "runs")["run_key"].tolist() == [spec.key]


# ---------------------------------------------------------------------- SUMO arguments
@pytest.mark.parametrize(("extra", "message"), [
    (["--collision.action", "remove"], "--collision.action remove after --: "),
    (["--end", "1"], "the SUMO argument --end after -- would be ignored"),
    (["--fcd-output"], "SUMO option --fcd-output after -- needs a value"),
])
def test_sumo_arguments_the_runner_cannot_honour_are_refused(tmp_path, capsys, extra,
                                                             message) -> None:
    out = tmp_path / "store"
    code = cli_main(["sweep", "--scenarios", "overtake", "--controllers", "mpc", "--seeds", "2",
                     "--end", "2", "--out", str(out), "--no-progress", "--", *extra])
    assert code == 2
    assert message in _error_line(capsys.readouterr().err)
    assert not out.exists()


# ---------------------------------------------------------------------- damaged stores
def _damage(store: Path, how: str) -> Path:
    kind, _, action = how.partition(":")
    path = store / kind / f"{KEY1}.parquet"
    if action == "other":  # another run's log in its place
        path.write_bytes((store / "neighbours" / f"{KEY0}.parquet").read_bytes())
    else:
        _truncate(path)
    return path


@pytest.mark.parametrize(("how", "reason"), [
    ("runs", "not a complete Parquet file (truncated or overwritten)"),
    ("steps", "not a complete Parquet file (truncated or overwritten)"),
    ("neighbours", "not a complete Parquet file (truncated or overwritten)"),
    ("steps:other", f"has {2 * N_STEPS} rows, its run recorded {N_STEPS}"),
])
def test_resume_redoes_a_run_whose_files_are_damaged(tmp_path, capsys, how, reason) -> None:
    store = tmp_path / "store"
    assert _sweep(capsys, store)[0] == 0
    intact = {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in store.glob(f"*/{KEY0}.parquet")}
    assert len(intact) == 3
    damaged = _damage(store, how)
    rel = f"{damaged.parent.name}/{damaged.name}"

    code = cli_main(["sweep", *FAKE, "--seeds", "2", "--out", str(store), "--dry-run"])
    assert code == 0
    assert ("1 stored, 0 stored as failed, 1 stored with unreadable files (run again), "
            "1 to run") in capsys.readouterr().out

    code, out, err = _sweep(capsys, store)
    assert code == 0
    assert "2 runs: 1 already stored, 1 done, 0 failed" in out
    assert "1 stored run(s) had unreadable files and were run again:" in err
    assert f"{rel}: {reason}" in err
    # the intact run is untouched; the damaged one is whole again, with the right numbers
    assert {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in intact} == intact
    assert ResultStore(store).scan().damaged == {}
    runs = pd.read_parquet(store / "runs").set_index("run_key")
    want = expected_summary(RunSpec("lane_change", "mpc", 1))
    assert abs(runs.at[KEY1, "min_clearance_m"] - want["min_clearance_m"]) < 1e-12
    assert len(pd.read_parquet(store / "steps" / f"{KEY1}.parquet")) == N_STEPS
    assert len(pd.read_parquet(store / "neighbours" / f"{KEY1}.parquet")) == 2 * N_STEPS


def test_a_store_copied_without_its_logs_keeps_its_runs(tmp_path, capsys) -> None:
    store = tmp_path / "store"
    assert _sweep(capsys, store)[0] == 0
    for log in store.glob("steps/*.parquet"):
        log.unlink()
    assert ResultStore(store).scan().statuses == {KEY0: "ok", KEY1: "ok"}
    code, out, err = _sweep(capsys, store)
    assert code == 0 and "2 runs: 2 already stored, 0 done" in out
    assert "unreadable" not in err


def test_scan_finds_a_log_left_by_an_interrupted_retry(tmp_path) -> None:
    store = ResultStore(tmp_path).open()
    spec = RunSpec("lane_change", "mpc", 1)
    failed = execute_run(spec, _raise)
    store.write(failed)
    assert store.scan().statuses == {spec.key: "failed"}
    # a retry wrote its logs and was killed before its row: the failed row does not own them
    good = execute_run(spec, fake_run)
    (store.steps_dir / f"{spec.key}.parquet").write_bytes(good.steps)
    scan = store.scan()
    assert scan.statuses == {}
    assert scan.damaged == {store.steps_dir / f"{spec.key}.parquet":
                            "not written with its run (left by an interrupted write)"}
    store.write(good)
    assert store.scan().statuses == {spec.key: "ok"} and store.scan().damaged == {}


def test_a_write_killed_before_the_row_leaves_the_run_unstored(tmp_path, monkeypatch) -> None:
    import erpf_sumo.sweep.store as store_mod

    store = ResultStore(tmp_path).open()
    spec = RunSpec("lane_change", "mpc", 0)
    real = store_mod._atomic_write

    def killed_at_the_row(path: Path, blob: bytes) -> None:
        if path.parent.name == "runs":
            path.with_name(f".{path.name}.999.tmp").write_bytes(blob[: len(blob) // 2])
            raise KeyboardInterrupt
        real(path, blob)

    monkeypatch.setattr(store_mod, "_atomic_write", killed_at_the_row)
    with pytest.raises(KeyboardInterrupt):
        store.write(execute_run(spec, fake_run))
    monkeypatch.setattr(store_mod, "_atomic_write", real)
    assert store.scan().statuses == {} and store.load_runs().empty
    assert ResultStore(tmp_path).open().remove_temporaries() == 0  # open() removed the half row
    assert not list(store.runs_dir.iterdir())


def test_rows_without_recorded_logs_still_have_their_logs_checked(tmp_path) -> None:
    store = ResultStore(tmp_path).open()
    spec = RunSpec("lane_change", "mpc", 0)
    store.write(execute_run(spec, fake_run))
    path = store.runs_dir / f"{spec.key}.parquet"
    pq.write_table(pq.read_table(path).drop_columns(["logs"]), path)  # an older store's row
    assert store.scan().statuses == {spec.key: "ok"}
    _truncate(store.neighbours_dir / f"{spec.key}.parquet")
    assert set(store.scan().damaged) == {store.neighbours_dir / f"{spec.key}.parquet"}


def _raise(spec):
    raise RuntimeError("boom")


# ---------------------------------------------------------------------- run functions
def test_a_run_function_raising_system_exit_is_stored_as_failed(tmp_path, capsys) -> None:
    store = tmp_path / "store"
    code, out, _ = _sweep(capsys, store, "--set", "fake.exit_seed=1")
    assert code == 1  # a sweep with failed runs
    assert "2 runs: 0 already stored, 1 done, 1 failed" in out
    runs = pd.read_parquet(store / "runs").set_index("seed")
    assert runs.at[0, "run_status"] == "ok"
    assert runs.at[1, "run_status"] == "failed" and runs.at[1, "error"] == "SystemExit: 3"
    assert "raise SystemExit(3)" in runs.at[1, "traceback"]
    assert f"{runs.at[1, 'run_key']}: SystemExit: 3" in out


def test_execute_run_records_base_exceptions_but_not_a_keyboard_interrupt() -> None:
    spec = RunSpec("lane_change", "mpc", 0)

    def exits(spec):
        raise SystemExit("stopped")

    def interrupted(spec):
        raise KeyboardInterrupt

    outcome = execute_run(spec, exits)
    assert not outcome.ok and outcome.row["error"] == "SystemExit: stopped"
    with pytest.raises(KeyboardInterrupt):
        execute_run(spec, interrupted)


@pytest.mark.parametrize(("returns", "what"), [("none", "None"), ("text", "a str ('done')")])
def test_a_run_function_returning_no_result_is_stored_as_failed(tmp_path, capsys, returns,
                                                                what) -> None:
    store = tmp_path / "store"
    code, out, _ = _sweep(capsys, store, "--set", f"fake.returns={returns}")
    assert code == 1
    assert "2 runs: 0 already stored, 0 done, 2 failed" in out
    runs = pd.read_parquet(store / "runs")
    assert (runs["run_status"] == "failed").all()
    assert (runs["error"] == f"the runner returned {what}, not a result with .summary (a dict), "
            ".steps and optionally .neighbours").all()
    assert not list((store / "steps").iterdir()) and not list((store / "neighbours").iterdir())


def test_a_result_without_a_summary_dict_is_a_failed_run() -> None:
    class NoSteps:
        summary = {"collisions": 0}

    class NotADict:
        summary = "ok"
        steps = None

    spec = RunSpec("lane_change", "mpc", 0)
    for result, what in ((NoSteps(), "a NoSteps"), (NotADict(), "a NotADict")):
        outcome = execute_run(spec, lambda s, r=result: r)
        assert not outcome.ok
        assert outcome.row["error"].startswith(f"the runner returned {what} (")
    assert execute_run(spec, fake_run).ok


# ---------------------------------------------------------------------- report
@pytest.mark.parametrize(("how", "runs_in_table"), [("runs", 1), ("steps", 2),
                                                    ("neighbours", 2)])
def test_report_skips_and_names_unreadable_files(tmp_path, capsys, how, runs_in_table) -> None:
    store = tmp_path / "store"
    assert _sweep(capsys, store)[0] == 0
    # the example seed's logs are what the figures read: damage those of seed 0 too
    _damage(store, how)
    if how != "runs":
        _truncate(store / how / f"{KEY0}.parquet")
    kept = {p: p.read_bytes() for p in store.glob("*/*.parquet")}

    code = cli_main(["report", str(store)])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    n_bad = 1 if how == "runs" else 2
    assert f"report: skipped {n_bad} unreadable file(s) of the store" in cap.err
    assert f"  {how}/{KEY1}.parquet: not a complete Parquet file" in cap.err
    text = (store / "report.md").read_text()
    assert f"{n_bad} unreadable file(s) of the store were skipped" in text
    assert f"| `{how}/{KEY1}.parquet` | not a complete Parquet file" in text
    stats = pd.read_csv(store / "stats.csv")
    assert stats["runs"].tolist() == [runs_in_table]
    assert {p: p.read_bytes() for p in kept} == kept  # the report changes no stored file


def test_report_with_no_readable_run_is_one_line(tmp_path, capsys) -> None:
    store = tmp_path / "store"
    assert _sweep(capsys, store)[0] == 0
    for key in (KEY0, KEY1):
        (store / "runs" / f"{key}.parquet").write_bytes(b"")
    assert cli_main(["report", str(store)]) == 2
    line = _error_line(capsys.readouterr().err, "report")
    assert "none of the 2 runs files in" in line
    assert "not a complete Parquet file (truncated or overwritten)" in line
    assert not (store / "report.md").exists()


def test_report_skips_a_foreign_file_in_runs(tmp_path, capsys) -> None:
    store = tmp_path / "store"
    assert _sweep(capsys, store)[0] == 0
    stray = store / "runs" / "stray.parquet"  # a steps log copied into runs/
    stray.write_bytes((store / "steps" / f"{KEY0}.parquet").read_bytes())
    kept = stray.read_bytes()

    code = cli_main(["report", str(store)])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    assert "report: skipped 1 unreadable file(s) of the store" in cap.err
    assert "  runs/stray.parquet: not a runs file (no column run_status; " in cap.err
    assert "| `runs/stray.parquet` | not a runs file" in (store / "report.md").read_text()
    assert pd.read_csv(store / "stats.csv")["runs"].tolist() == [2]
    # the sweep neither counts it nor rewrites it when it unifies the runs files
    code, out, _ = _sweep(capsys, store)
    assert code == 0 and "2 runs: 2 already stored, 0 done" in out
    assert stray.read_bytes() == kept
    assert len(ResultStore(store).load_runs()) == 2


def test_report_lists_a_failed_run_with_an_empty_error(tmp_path, capsys) -> None:
    store = tmp_path / "store"
    marker = tmp_path / "armed"
    marker.touch()
    fail = ["--set", "fake.fail_seed=1", "--set", f"fake.marker={marker}"]
    assert _sweep(capsys, store, *fail)[0] == 1
    path = next(p for p in (store / "runs").iterdir()
                if pq.read_table(p)["run_status"][0].as_py() == "failed")
    t = pq.read_table(path)
    i = t.column_names.index("error")
    pq.write_table(t.set_column(i, t.field(i), pa.array([""], t.field(i).type)), path)

    code = cli_main(["report", str(store)])
    assert code == 0, capsys.readouterr().err
    assert f"| `{path.stem}` | (no error recorded) |" in (store / "report.md").read_text()


def test_report_skips_a_runs_file_with_a_column_of_another_type(tmp_path, capsys) -> None:
    store = tmp_path / "store"
    assert cli_main(["sweep", *FAKE, "--seeds", "3", "--out", str(store)]) == 0
    path = store / "runs" / f"{KEY0}.parquet"  # first by name: the two others outvote it
    t = pq.read_table(path)
    i = t.column_names.index("min_clearance_m")
    pq.write_table(t.set_column(i, "min_clearance_m", t.column(i).cast(pa.string())), path)
    reason = ("column min_clearance_m is string, in the other runs files it is double, so it "
              "cannot be read with them")

    code = cli_main(["report", str(store)])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    assert f"  runs/{KEY0}.parquet: {reason}" in cap.err
    assert f"| `runs/{KEY0}.parquet` | {reason} |" in (store / "report.md").read_text()
    assert pd.read_csv(store / "stats.csv")["runs"].tolist() == [2]
    # the sweep redoes that run, as it does a truncated one
    code = cli_main(["sweep", *FAKE, "--seeds", "3", "--out", str(store)])
    cap = capsys.readouterr()
    assert code == 0 and "3 runs: 2 already stored, 1 done, 0 failed" in cap.out
    assert f"runs/{KEY0}.parquet: {reason}" in cap.err
    assert pd.read_parquet(store / "runs")["min_clearance_m"].dtype == "float64"


@pytest.mark.parametrize(("name", "kind"), [("figures", "file"), ("report.md", "folder"),
                                            ("stats.csv", "folder")])
def test_report_with_a_path_in_the_way_is_one_line(tmp_path, capsys, name, kind) -> None:
    store = tmp_path / "store"
    assert _sweep(capsys, store)[0] == 0
    in_the_way = store / name
    if kind == "file":
        in_the_way.write_text("x\n")
    else:
        in_the_way.mkdir()
    kept = {p: p.read_bytes() for p in store.glob("*/*.parquet")}
    assert cli_main(["report", str(store)]) == 2
    line = _error_line(capsys.readouterr().err, "report")
    assert f"{in_the_way} is in the way: it is a {kind}" in line
    assert "move or delete it" in line
    assert (in_the_way.read_text() == "x\n") if kind == "file" else in_the_way.is_dir()
    assert {p: p.read_bytes() for p in kept} == kept
    assert not (store / "stats.csv").is_file() and not (store / "report.md").is_file()


@pytest.mark.parametrize("seed", ["-1", "2147483648"])
def test_report_seed_outside_sumo_range_is_refused(tmp_path, capsys, seed) -> None:
    with pytest.raises(SystemExit) as exc:
        cli_main(["report", str(tmp_path), "--seed", seed])
    assert exc.value.code == 2
    assert "argument --seed: a seed must be from 0 to 2147483647" in capsys.readouterr().err


def test_report_into_a_read_only_store_is_refused(tmp_path, capsys, monkeypatch) -> None:
    store = tmp_path / "store"
    assert _sweep(capsys, store)[0] == 0
    _not_writable(store, monkeypatch)
    assert cli_main(["report", str(store)]) == 2
    assert f"{store} is not writable" in _error_line(capsys.readouterr().err, "report")
    assert not (store / "figures").exists() and not (store / "report.md").exists()


# ---------------------------------------------------------------------- with SUMO
@pytest.mark.sumo
def test_real_sweep_redoes_a_truncated_steps_log(tmp_path, capsys) -> None:
    argv = ["sweep", "--scenarios", "overtake", "--controllers", "mpc", "--seeds", "2",
            "--end", "2", "--out", str(tmp_path), "--no-progress"]
    assert cli_main(argv) == 0
    capsys.readouterr()
    key = build_matrix(["overtake"], ["mpc"], [1], end=2.0)[0].key
    log = tmp_path / "steps" / f"{key}.parquet"
    rows = len(pd.read_parquet(log))
    assert rows >= 19  # 2 s of 0.1 s steps
    _truncate(log)
    assert cli_main(["report", str(tmp_path)]) == 0
    assert cli_main(argv) == 0
    cap = capsys.readouterr()
    assert "2 runs: 1 already stored, 1 done, 0 failed" in cap.out
    assert f"steps/{key}.parquet: not a complete Parquet file" in cap.err
    assert len(pd.read_parquet(log)) == rows


@pytest.mark.parametrize("kind", ["missing", "file"])
def test_report_on_a_folder_without_runs_is_one_line(tmp_path, capsys, kind) -> None:
    target = tmp_path / "store"
    if kind == "file":
        target.write_text("not a store\n")
    assert cli_main(["report", str(target)]) == 2
    line = _error_line(capsys.readouterr().err, "report")
    assert f"{target} holds no runs (no {target}/runs/*.parquet)" in line
    assert (target.read_text() == "not a store\n") if kind == "file" else not target.exists()


@pytest.mark.parametrize("damage", ["route file", "net missing"])
def test_a_scenario_file_that_cannot_be_read_stops_the_sweep_before_any_run(
        tmp_path, capsys, damage) -> None:
    import shutil

    from erpf_sumo.sim.scenario import read_scenario

    repo = Path(__file__).resolve().parents[2]
    nets, routes = tmp_path / "nets", tmp_path / "routes"  # the config's ../routes layout
    nets.mkdir()
    routes.mkdir()
    cfg = nets / "hw.sumocfg"
    shutil.copy(repo / "sumo_nets" / "highway3.sumocfg", cfg)
    shutil.copy(repo / "sumo_nets" / "road3.net.xml", nets / "road3.net.xml")
    route = routes / "highway3.rou.xml"
    shutil.copy(repo / "routes" / "highway3.rou.xml", route)
    read_scenario(cfg)  # the copy is a valid scenario
    if damage == "route file":
        route.write_text(route.read_text()[:300])  # cut mid-element
        want = "highway3.rou.xml: malformed XML at line"
    else:
        (nets / "road3.net.xml").unlink()
        want = "road3.net.xml' not found"
    store = tmp_path / "store"
    code = cli_main(["sweep", "--scenarios", str(cfg), "--controllers", "erpf", "mpc",
                     "--seeds", "3", "--end", "1", "--no-progress", "--out", str(store)])
    line = _error_line(capsys.readouterr().err)
    assert code == 2
    assert line.startswith("erpf-sumo sweep: error: --scenarios hw: ")
    assert want in line
    assert not any((store / "runs").glob("*.parquet"))  # nothing ran
