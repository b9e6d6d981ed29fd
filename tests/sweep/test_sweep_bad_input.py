"""Bad input to ``sweep`` and ``report`` and damaged stores: exit codes, messages, files kept.

Most cases use the deterministic fake run function of ``sweep_fakes`` through the real CLI
(the checks under test happen before or after the runs, not in them); one test (marked
``sumo``) drives the SUMO runner.
"""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest
from sweep_fakes import N_STEPS, expected_summary, fake_run

from erpf_sumo.cli import main as cli_main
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


@pytest.mark.parametrize("seed", ["-1", "2147483648"])
def test_report_seed_outside_sumo_range_is_refused(tmp_path, capsys, seed) -> None:
    with pytest.raises(SystemExit) as exc:
        cli_main(["report", str(tmp_path), "--seed", seed])
    assert exc.value.code == 2
    assert "argument --seed: a seed must be from 0 to 2147483647" in capsys.readouterr().err


def test_report_into_a_read_only_store_is_refused(tmp_path, capsys, monkeypatch) -> None:
    store = tmp_path / "store"
    assert _sweep(capsys, store)[0] == 0
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: (
        False if Path(p) == store and mode & os.W_OK else real_access(p, mode, **kw)))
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
