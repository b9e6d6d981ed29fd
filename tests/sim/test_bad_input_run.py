"""Bad input to ``erpf-sumo run``: exit 2 with one line (3 for a simulation error), never a
traceback, and nothing of the user's lost (docs/sim.md, "Bad input and faults")."""

from __future__ import annotations

import json
import os
import tracemalloc
from pathlib import Path

import pandas as pd
import pytest
from simhelpers import ego_xml, hdv_xml, make_net, make_scenario

from erpf_sumo.cli import main
from erpf_sumo.control.params import MPCParams
from erpf_sumo.errors import UserError
from erpf_sumo.scenarios import resolve_config
from erpf_sumo.sim import runner
from erpf_sumo.sim.runner import RunConfig, SimulationInterrupted, run_scenario
from erpf_sumo.sim.sumo_options import check_user_args

pytestmark = pytest.mark.sumo

NOTE = "my own notes, not the tool's\n"


@pytest.fixture(scope="module")
def net(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_net(tmp_path_factory.mktemp("net"), "two", lanes=2, width=3.5, length=400.0)


def scenario(net: Path, tmp: Path, name: str, vehicles: list[str], end: float = 3.0) -> Path:
    (tmp / net.name).write_bytes(net.read_bytes())
    return make_scenario(tmp, name, tmp / net.name, "\n".join(vehicles), end=end)


def user_dir(tmp: Path) -> Path:
    """An --out folder that already holds a file of the user's."""
    out = tmp / "out"
    out.mkdir()
    (out / "notes.txt").write_text(NOTE)
    return out


def cli(capsys: pytest.CaptureFixture, *args: str) -> tuple[int, str, str]:
    rc = main(["run", *args])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def one_line_error(err: str, text: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("erpf-sumo run: error: ") and text in lines[0], err
    assert "Traceback" not in err


def untouched(out: Path) -> None:
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    assert (out / "notes.txt").read_text() == NOTE
    assert not list(out.parent.glob(".out.tmp-*"))


@pytest.mark.parametrize("action", ["remove", "teleport"])
def test_collision_action_that_removes_the_struck_car_is_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture, action: str) -> None:
    out = user_dir(tmp_path)
    rc, stdout, err = cli(capsys, "overtake", "--controller", "mpc", "--out", str(out), "--",
                          "--collision.action", action)
    assert rc == 2 and stdout == ""
    one_line_error(err, f"--collision.action {action} after --: SUMO would take the struck "
                        "vehicle away")
    untouched(out)


def test_out_at_an_existing_file_is_refused_before_simulating(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    target = tmp_path / "results.txt"
    target.write_text(NOTE)
    rc, stdout, err = cli(capsys, "overtake", "--end", "1", "--out", str(target))
    assert rc == 2 and stdout == ""  # no summary: nothing was simulated
    one_line_error(err, f"--out {str(target)!r} is an existing file, not a folder")
    assert target.read_text() == NOTE


def test_out_in_a_read_only_folder_is_refused_before_simulating(
        tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    real_access = os.access
    # The tests may run as root, for whom chmod does not stop writing: deny it explicitly.
    monkeypatch.setattr(os, "access", lambda p, mode: False if Path(p) == locked
                        else real_access(p, mode))
    rc, stdout, err = cli(capsys, "overtake", "--end", "1", "--out", str(locked / "run"))
    assert rc == 2 and stdout == ""
    one_line_error(err, f"{str(locked)!r} is not writable; choose a folder you can write to")
    assert list(locked.iterdir()) == []


def test_full_disk_while_writing_keeps_the_previous_results(
        tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch) -> None:
    out = user_dir(tmp_path)
    args = ("overtake", "--controller", "sim-test", "--out", str(out))
    assert cli(capsys, *args, "--end", "1")[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert set(before) == {"notes.txt", "summary.json", "steps.parquet", "neighbours.parquet",
                           "lanes.parquet"}
    real = pd.DataFrame.to_parquet

    def full_disk(self: pd.DataFrame, path: object, *a: object, **kw: object) -> object:
        if str(path).endswith("neighbours.parquet"):
            Path(str(path)).write_bytes(b"PAR1 truncated")  # half a file, then the error
            raise OSError(28, "No space left on device")
        return real(self, path, *a, **kw)

    monkeypatch.setattr(pd.DataFrame, "to_parquet", full_disk)
    rc, stdout, err = cli(capsys, *args, "--end", "2")
    assert rc == 2
    one_line_error(err, "writing the results failed ([Errno 28] No space left on device); "
                        "the folder keeps its previous files")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert json.loads((out / "summary.json").read_text())["steps"] == 9  # the 1 s run's
    assert not list(tmp_path.glob(".out.tmp-*"))


def test_end_far_beyond_the_run_allocates_for_the_run_only(
        net: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    # 400 m road, the ego's front at 100 m doing 30 m/s: it reaches the end after ~10 s.
    cfg = scenario(net, tmp_path, "far", [ego_xml(100, 0, 30, {"v_ref": 30})])
    out = user_dir(tmp_path)
    tracemalloc.start()
    try:
        rc, _, err = cli(capsys, str(cfg), "--controller", "sim-test", "--end", "1e9",
                         "--out", str(out))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert rc == 3 and "reached the end of its route (edges hw) at t=10.00 s" in err
    assert peak < 50e6  # bytes; logs for 1e9 s would be tens of GiB
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "error" and summary["steps"] == 100
    assert (out / "notes.txt").read_text() == NOTE


def test_end_inf_runs_until_the_ego_reaches_the_end_of_the_road(
        net: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    cfg = scenario(net, tmp_path, "inf", [ego_xml(100, 0, 30, {"v_ref": 30})])
    out = user_dir(tmp_path)
    rc, stdout, err = cli(capsys, str(cfg), "--controller", "sim-test", "--end", "inf",
                          "--out", str(out))
    assert rc == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["ended_at_road_end"] is True
    # Front bumper from 100 m to the 399 m limit at 30 m/s: 9.97 s; the last control step
    # starts at 10.0 s and stops before its first SUMO step would cross the limit.
    assert summary["steps"] == 100
    assert summary["sim_time_s"] == pytest.approx(9.9, abs=1e-6)
    assert summary["progress_m"] == pytest.approx(30 * 9.9, abs=0.5)
    assert (out / "notes.txt").read_text() == NOTE


RANGE = "a seed must be from 0 to 2147483647 (SUMO's --seed is a 32-bit signed integer)"


@pytest.mark.parametrize(("value", "text"), [
    ("-1", RANGE), ("2147483648", RANGE),
    ("1.5", "expected a whole number from 0 to 2147483647"),
])
def test_seed_out_of_range(tmp_path: Path, capsys: pytest.CaptureFixture, value: str,
                           text: str) -> None:
    out = user_dir(tmp_path)
    with pytest.raises(SystemExit) as info:
        main(["run", "overtake", "--seed", value, "--out", str(out)])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.strip().splitlines() == [
        f"erpf-sumo run: error: argument --seed: {text} (see erpf-sumo run --help)"]
    untouched(out)
    with pytest.raises(UserError, match=r"seed '?-1'?: a seed must be from 0"):
        RunConfig(resolve_config("overtake"), seed=-1)


@pytest.mark.parametrize("value", ["nan", "0", "-3", "soon"])
def test_bad_end(capsys: pytest.CaptureFixture, value: str) -> None:
    with pytest.raises(SystemExit) as info:
        main(["run", "overtake", "--end", value])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert err.startswith(f"erpf-sumo run: error: argument --end: {value!r}")


@pytest.mark.parametrize(("sumo_args", "text"), [
    (["--end", "1"], "the SUMO argument --end after -- would be ignored: the run ends at "
                     "erpf-sumo's --end SECONDS"),
    (["-e", "1"], "the SUMO argument --end after -- would be ignored"),
    (["--begin", "5"], "the SUMO argument --begin after -- is not supported"),
    (["--fcd-output"], "SUMO option --fcd-output after -- needs a value (FILE)"),
    (["--fcd-output", "--no-warnings"], "SUMO option --fcd-output after -- needs a value"),
    (["--seed", "3"], "set the seed with erpf-sumo's --seed N"),
    (["--remote-port", "8813"], "the SUMO argument --remote-port after -- conflicts"),
    (["-c", "other.sumocfg"], "the SUMO argument --configuration-file after -- conflicts"),
    (["--warp-drive", "1"], "SUMO has no option '--warp-drive' (after --)"),
    (["fcd.xml"], "SUMO argument 'fcd.xml' after -- is not an option"),
    (["--route-files", "x.rou.xml"], "the SUMO argument --route-files after -- is not "
                                     "supported: the runner reads the ego's <param>s and "
                                     "depart from the config's <route-files>; set "
                                     "<route-files> in the .sumocfg instead"),
    (["-r", "x.rou.xml"], "the SUMO argument --route-files after -- is not supported"),
    (["--net-file", "x.net.xml"], "the SUMO argument --net-file after -- is not supported: "
                                  "the runner reads the road frame's network from the "
                                  "config's <net-file>; set <net-file> in the .sumocfg"),
    (["-n", "x.net.xml"], "the SUMO argument --net-file after -- is not supported"),
])
def test_sumo_args_the_runner_cannot_honour(tmp_path: Path, capsys: pytest.CaptureFixture,
                                            monkeypatch: pytest.MonkeyPatch,
                                            sumo_args: list[str], text: str) -> None:
    monkeypatch.chdir(tmp_path)
    out = user_dir(tmp_path)
    rc, stdout, err = cli(capsys, "overtake", "--controller", "sim-test", "--out", str(out),
                          "--", *sumo_args)
    assert rc == 2 and stdout == ""
    one_line_error(err, text)
    untouched(out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no file named `true`


def test_sumo_step_length_after_dashes_is_honoured(capsys: pytest.CaptureFixture) -> None:
    rc, stdout, err = cli(capsys, "overtake", "--controller", "sim-test", "--end", "2",
                          "--", "--step-length", "0.05", "--time-to-teleport", "-1")
    assert rc == 0, err
    # Inserted at 0.05 s, control steps every 0.1 s (two SUMO steps) up to 1.95 s.
    rows = dict(ln.split(None, 1) for ln in stdout.splitlines() if ln.strip())
    assert rows["step_length_s"].strip() == "0.05" and rows["steps"].strip() == "20"


@pytest.mark.parametrize(("attr", "text"), [
    ('departLane="5"', "ego 'ego' cannot be placed (departLane='5', departPos='100'); its "
                       "first edge 'hw' has lanes 0..1 and is 400.0 m long; SUMO said: Invalid "
                       "departLane definition for vehicle 'ego'."),
    ('departPos="9000"', "ego 'ego' has departPos='9000', beyond its edge 'hw' (400.0 m long); "
                         "give a departPos from 0 to 400.0"),
])
def test_ego_placed_off_the_road(net: Path, tmp_path: Path, capsys: pytest.CaptureFixture,
                                 attr: str, text: str) -> None:
    key = attr.split("=", 1)[0]
    ego = ego_xml(100, 0, 20).replace(f'{key}="{"0" if key == "departLane" else "100"}"', attr)
    cfg = scenario(net, tmp_path, "place", [ego])
    out = user_dir(tmp_path)
    rc, stdout, err = cli(capsys, str(cfg), "--controller", "sim-test", "--out", str(out))
    assert rc == 2 and stdout == ""
    assert err.strip().splitlines()[-1] == f"erpf-sumo run: error: {cfg.parent}/place.rou.xml: " \
        + text
    assert "Traceback" not in err
    untouched(out)


def test_ego_starting_on_another_vehicle_is_warned(net: Path, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture) -> None:
    cfg = scenario(net, tmp_path, "overlap", [ego_xml(100, 0, 20), hdv_xml("a", 102, 0, 20)])
    out = user_dir(tmp_path)
    rc, _, err = cli(capsys, str(cfg), "--controller", "sim-test", "--end", "1",
                     "--out", str(out))
    assert rc == 0
    assert (f"erpf-sumo run: warning: the ego 'ego' starts overlapping a at t=0.10 s: that "
            f"collision is the scenario's placement, not the controller's (move the ego's "
            f"departPos/departLane in {cfg.parent}/overlap.rou.xml)") in err.splitlines()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["initial_overlaps"] == 1 and summary["collisions"] == 1
    assert (out / "notes.txt").read_text() == NOTE


def test_scenario_without_traffic_and_sumo_warnings_are_reported(
        net: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    # The HDV comes after the ego (depart 1 s) with an earlier depart: SUMO drops it.
    ego = ego_xml(100, 0, 20).replace('depart="0"', 'depart="1"')
    cfg = scenario(net, tmp_path, "unsorted", [ego, hdv_xml("a", 150, 0, 20)])
    out = user_dir(tmp_path)
    rc, _, err = cli(capsys, str(cfg), "--controller", "sim-test", "--out", str(out))
    assert rc == 0
    assert ("erpf-sumo run: warning: SUMO gave 1 warning(s), the first: Warning: Route file "
            "should be sorted by departure time, ignoring 'a'!") in err.splitlines()
    assert ("erpf-sumo run: warning: no HDV was ever inserted: unsorted ran with no traffic "
            "at all (see SUMO's warnings; e.g. a route file not sorted by depart time)"
            ) in err.splitlines()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["sumo_warnings"] == 1 and summary["hdvs_inserted"] == 0
    # With traffic: no such warning, and the HDVs are counted.
    cfg2 = scenario(net, tmp_path, "sorted", [ego_xml(100, 0, 20), hdv_xml("a", 150, 1, 20),
                                              hdv_xml("b", 200, 0, 20)])
    rc, _, err = cli(capsys, str(cfg2), "--controller", "sim-test", "--out", str(out))
    assert rc == 0 and "warning" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["sumo_warnings"] == 0 and summary["hdvs_inserted"] == 2


@pytest.mark.parametrize("display", [":93", "127.0.0.1:93"])
def test_gui_with_an_unreachable_display(tmp_path: Path, capsys: pytest.CaptureFixture,
                                         monkeypatch: pytest.MonkeyPatch, display: str) -> None:
    monkeypatch.setenv("DISPLAY", display)
    out = user_dir(tmp_path)
    rc, stdout, err = cli(capsys, "overtake", "--gui", "--out", str(out))
    assert rc == 2 and stdout == ""
    one_line_error(err, f"--gui: the display DISPLAY={display!r} does not answer (")
    assert "start an X server or fix DISPLAY, or run without --gui" in err
    untouched(out)


def test_i80_is_a_replay_network(capsys: pytest.CaptureFixture) -> None:
    rc, stdout, err = cli(capsys, "i80")
    assert rc == 2 and stdout == ""
    one_line_error(err, "'i80' is the NGSIM network sumo_nets/i80.net.xml, driven by recorded "
                        "traffic: replay it with `erpf-sumo replay DATASET --leader ID`")
    assert "`erpf-sumo run` takes one of: benchmark_overtake, curve, highway3" in err


def test_additional_files_after_dashes_are_left_to_sumo() -> None:
    # The runner reads no additional file, not even the config's: SUMO's are SUMO's business.
    check_user_args(["-a", "x.add.xml"])
    check_user_args(["--additional-files", "x.add.xml"])


def test_empty_ego_id(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = user_dir(tmp_path)
    rc, stdout, err = cli(capsys, "overtake", "--ego", "", "--end", "1", "--out", str(out))
    assert rc == 2 and stdout == ""
    one_line_error(err, "the ego's vehicle id is empty: give the id of the ego's <vehicle> in "
                        "the route files (--ego ID; default ego)")
    untouched(out)


@pytest.mark.parametrize("out", ["", " "])
def test_empty_out(capsys: pytest.CaptureFixture, out: str) -> None:
    rc, stdout, err = cli(capsys, "overtake", "--end", "1", "--out", out)
    assert rc == 2 and stdout == ""
    one_line_error(err, f"--out {out!r} is empty; give a folder path")


def test_horizon_beyond_its_bound(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = user_dir(tmp_path)
    rc, stdout, err = cli(capsys, "overtake", "--set", "N=100000", "--end", "1",
                          "--out", str(out))
    assert rc == 2 and stdout == ""
    one_line_error(err, "controller 'erpf': parameter 'N' must be from 2 to 1000 (the "
                        "controller's matrices grow with N squared), got 100000")
    untouched(out)
    assert MPCParams(N=1000).N == 1000


def test_net_that_sumolib_cannot_parse(net: Path, tmp_path: Path,
                                       capsys: pytest.CaptureFixture) -> None:
    cfg = scenario(net, tmp_path, "nul", [ego_xml(100, 0, 20)])
    bad = tmp_path / net.name
    text = bad.read_bytes()
    bad.write_bytes(text + b"\0" * 300)  # SUMO's reader accepts it, sumolib's does not
    line = text.count(b"\n") + 1
    out = user_dir(tmp_path)
    rc, stdout, err = cli(capsys, str(cfg), "--controller", "sim-test", "--end", "1",
                          "--out", str(out))
    assert rc == 2 and stdout == ""
    one_line_error(err, f"{bad}: malformed XML at line {line}, column 1: not well-formed "
                        "(invalid token); regenerate the network with netconvert")
    assert f"{bad}: {bad}" not in err
    untouched(out)


def test_empty_net_file_carries_sumos_own_message(net: Path, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture) -> None:
    cfg = scenario(net, tmp_path, "empty", [ego_xml(100, 0, 20)])
    (tmp_path / net.name).write_bytes(b"")
    out = user_dir(tmp_path)
    rc, stdout, err = cli(capsys, str(cfg), "--controller", "sim-test", "--out", str(out))
    assert rc == 2 and stdout == ""
    one_line_error(err, f"SUMO could not load {cfg}: invalid document structure; In file "
                        f"'{tmp_path / net.name}'; At line/column 2/1")
    assert "Process Error" not in err
    untouched(out)


@pytest.mark.parametrize(("args", "text"), [
    (["--end", "1e-9"], "the run ends at 1e-09 s (--end), less than one control period "
                        "(0.1 s) after its first control step at t=0.10 s; give an --end of "
                        "at least 0.20 s (or inf)"),
    (["--end", "0.25", "--set", "control_period=0.2"],
     "the run ends at 0.25 s (--end), less than one control period (0.2 s) after its first "
     "control step at t=0.10 s; give an --end of at least 0.30 s (or inf)"),
])
def test_end_shorter_than_one_control_period(tmp_path: Path, capsys: pytest.CaptureFixture,
                                             args: list[str], text: str) -> None:
    out = user_dir(tmp_path)
    rc, stdout, err = cli(capsys, "overtake", "--controller", "sim-test", *args,
                          "--out", str(out))
    assert rc == 2 and stdout == ""
    one_line_error(err, text)
    untouched(out)
    rc, _, err = cli(capsys, "overtake", "--controller", "sim-test", "--end", "0.2",
                     "--out", str(out))
    assert rc == 0, err
    assert json.loads((out / "summary.json").read_text())["steps"] == 1


def interrupt_after(monkeypatch: pytest.MonkeyPatch, steps: int) -> None:
    """Ctrl-C (KeyboardInterrupt) arriving in the control step after ``steps`` steps."""
    real = runner._Run.control

    def control(self: runner._Run) -> object:
        assert self.logs is not None
        if self.logs.k == steps:
            raise KeyboardInterrupt
        return real(self)

    monkeypatch.setattr(runner._Run, "control", control)


def test_ctrl_c_keeps_the_logs_so_far(tmp_path: Path, capsys: pytest.CaptureFixture,
                                      monkeypatch: pytest.MonkeyPatch) -> None:
    import libsumo

    interrupt_after(monkeypatch, 5)
    out = user_dir(tmp_path)
    rc, stdout, err = cli(capsys, "overtake", "--controller", "sim-test", "--end", "inf",
                          "--out", str(out))
    assert rc == 130 and stdout == ""
    assert err.strip().splitlines()[-1] == (
        f"erpf-sumo run: interrupted (Ctrl-C) at t=0.60 s; the logs up to then are in {out} "
        "(summary status 'interrupted')")
    assert "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] == 5
    assert summary["error"] == "interrupted (Ctrl-C) at t=0.60 s"
    steps = pd.read_parquet(out / "steps.parquet")
    assert list(steps["t"].round(6)) == [0.1, 0.2, 0.3, 0.4, 0.5]
    assert {"neighbours.parquet", "lanes.parquet", "notes.txt"} <= {p.name for p in
                                                                    out.iterdir()}
    assert (out / "notes.txt").read_text() == NOTE
    assert not libsumo.isLoaded()  # SUMO closed
    # Without --out: nothing written, and the line says so.
    rc, _, err = cli(capsys, "overtake", "--controller", "sim-test", "--end", "inf")
    assert rc == 130
    assert err.strip().splitlines()[-1] == ("erpf-sumo run: interrupted (Ctrl-C) at t=0.60 s; "
                                            "no --out given, so its logs are not kept")
    # A library caller gets a KeyboardInterrupt carrying the partial result.
    with pytest.raises(KeyboardInterrupt) as info:
        run_scenario(RunConfig(resolve_config("overtake"), controller="sim-test"))
    assert isinstance(info.value, SimulationInterrupted)
    assert info.value.partial is not None and len(info.value.partial.steps) == 5
    assert not libsumo.isLoaded()


def test_ctrl_c_the_qp_solver_caught_stops_the_run(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    # OSQP takes a Ctrl-C during a solve for itself and only returns the status SIGINT:
    # the 4th QP of mpc's run reports it, as OSQP would.
    import osqp

    from erpf_sumo.control import qp

    real, calls = qp.solved, []

    class Stopped:
        status_val = int(osqp.SolverStatus.OSQP_SIGINT)

    def solved(info: object) -> bool:
        calls.append(1)
        return real(Stopped() if len(calls) == 4 else info)

    monkeypatch.setattr(qp, "solved", solved)
    out = user_dir(tmp_path)
    rc, stdout, err = cli(capsys, "overtake", "--controller", "mpc", "--end", "inf",
                          "--out", str(out))
    assert rc == 130 and stdout == ""
    assert err.strip().splitlines()[-1].startswith(
        "erpf-sumo run: interrupted (Ctrl-C) at t=0.40 s; the logs up to then are in ")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] == 3
