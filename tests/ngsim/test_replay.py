"""Replay of recorded NGSIM vehicles in SUMO with a controlled ego (real libsumo runs)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from erpf_sumo.cli import main
from erpf_sumo.control import available
from erpf_sumo.errors import UserError
from ngsim_import.dataset import load_window
from ngsim_import.replay import ReplayConfig, run_replay, sumo_id

pytestmark = pytest.mark.sumo


def test_raw_truck_positions_reproduced_within_5cm(truck_dataset: Path, tmp_path: Path) -> None:
    # v_ref 4 m/s keeps the ego behind the truck, so the whole 100 s record fits the net.
    cfg = ReplayConfig(
        truck_dataset,
        tmp_path / "out",
        leader=36,
        raw_positions=True,
        v_ref=4.0,
        end=100.4,
        gap=3.0,
        side="auto",
    )
    res = run_replay(cfg)
    assert res.run.summary["status"] == "completed"
    tr = res.trace
    rec = load_window(truck_dataset).to_pandas()
    rel = rec.t.to_numpy() - rec.t.iloc[0]
    frame_of = {round(float(t), 1): i for i, t in enumerate(rel)}
    idx = np.array([frame_of[round(float(t), 1)] for t in tr.t])
    err = np.hypot(
        tr.x_sumo.to_numpy() - rec.x_raw.to_numpy()[idx],
        tr.y_sumo.to_numpy() - rec.y_raw.to_numpy()[idx],
    )
    assert len(tr) >= 990  # 0.2 s ... 100.3 s of the 100.4 s record
    assert tr.t.max() == pytest.approx(100.3, abs=0.05)  # the last step is not read back
    assert err.max() < 0.05
    # SUMO's speed of the truck follows the record too (setPreviousSpeed each step).
    assert res.info["replay_position_error_max_m"] < 0.05
    assert res.info["lost_vehicles"] == [] and res.info["skipped_vehicles"] == []


@pytest.mark.parametrize("controller", available())
def test_replay_with_ego_runs_to_the_end_with_every_controller(
    truck_dataset: Path, tmp_path: Path, controller: str
) -> None:
    cfg = ReplayConfig(
        truck_dataset,
        tmp_path / "out",
        window=(50.0, 70.0),
        leader=36,
        controller=controller,
        side="auto",
    )
    res = run_replay(cfg)
    s = res.run.summary
    assert s["status"] == "completed", s["error"]
    assert s["controller"] == controller
    assert s["sim_time_s"] == pytest.approx(res.info["end_s"] - 0.1, abs=0.11)
    assert res.info["end_s"] == pytest.approx(20.0)
    assert len(res.run.steps) >= 195
    assert len(res.leader_distance) >= 195  # the truck is sensed the whole time


@pytest.mark.parametrize("side", ["left", "right", "auto"])
def test_default_erpf_overtakes_the_truck_on_the_chosen_side(
    truck_dataset: Path, tmp_path: Path, side: str
) -> None:
    # The default (tuned) erpf, as a user runs it: `erpf-sumo replay DATA --leader 36
    # --side SIDE`. "auto" is the lane policy's choice (left first).
    cfg = ReplayConfig(
        truck_dataset, tmp_path / side, window=(50.0, 85.0), leader=36, controller="erpf",
        side=side,
    )
    res = run_replay(cfg)
    s, steps, d = res.run.summary, res.run.steps, res.leader_distance
    assert s["status"] == "completed" and s["collisions"] == 0
    truck_y = float(np.mean(d.y))
    ego_y = steps.y.to_numpy()
    # Passed: ahead of the truck at the end, on the chosen side while alongside.
    assert steps.x.iloc[-1] > d.x.iloc[-1] + 10.0
    alongside = np.abs(steps.x.to_numpy()[: len(d)] - d.x.to_numpy()) < 8.0
    assert alongside.any()
    lat = ego_y[: len(d)][alongside] - truck_y
    assert np.all(lat > 2.5) if side in ("left", "auto") else np.all(lat < -2.5)
    # The 2 m clearance goal holds against the real truck too.
    assert s["min_clearance_m"] > 2.0


def test_multivehicle_replay_and_sumo_driven_traffic(derived_dataset: Path, tmp_path: Path) -> None:
    # Vehicle 1 (NGSIM lane 2) is present through the whole derived window; from 20 s on
    # the ego fits behind it with its rear beyond the section's entry.
    cfg = ReplayConfig(
        derived_dataset, tmp_path / "a", window=(20.0, 40.0), leader=1, controller="mpc",
        side="auto",
    )
    rep = run_replay(cfg)
    assert rep.run.summary["status"] == "completed"
    tr = rep.trace
    assert tr.vehicle_id.nunique() >= 15 and tr.error_m.max() < 0.05
    drv = run_replay(dataclasses.replace(cfg, out=tmp_path / "b", sumo_traffic=True))
    assert drv.run.summary["status"] == "completed"
    assert set(drv.trace.vehicle_id) == {1}  # only the leader is replayed
    assert len(drv.info["sumo_driven"]) >= 15
    # The leader itself is still exactly where it was recorded.
    assert drv.trace.error_m.max() < 0.05
    assert sumo_id(1) == "ngsim_1"


def test_replay_bad_input(truck_dataset: Path, tmp_path: Path) -> None:
    with pytest.raises(
        UserError,
        match=r"vehicle 99 is not in the replay window; vehicles "
        r"there: 36",
    ):
        run_replay(ReplayConfig(truck_dataset, tmp_path, leader=99))
    # With a window, the ego must fit behind the leader at its start (0.1 s: the leader's
    # rear at 15.8 m, so 15 m behind it the ego's 5 m reach back to 15.8 - 15 - 5 = -4.2 m).
    with pytest.raises(UserError, match=r"the ego does not fit behind vehicle 36 at the "
                       r"window start with --gap 15: its rear would be at -4.2 m, before "
                       r"the section's start \(0 m\); start the window later"):
        run_replay(ReplayConfig(truck_dataset, tmp_path, leader=36, gap=15.0, window=(0, 20)))
    with pytest.raises(UserError, match=r"the ego never fits 600 m behind it while vehicle 36 "
                       r"is on the mainline"):
        run_replay(ReplayConfig(truck_dataset, tmp_path, leader=36, gap=600.0))
    with pytest.raises(UserError, match=r"--side 'up': choose one of left, right, auto"):
        ReplayConfig(truck_dataset, tmp_path, side="up")
    with pytest.raises(UserError, match=r"--window 5.0:2.0: need 0 <= START < END"):
        ReplayConfig(truck_dataset, tmp_path, window=(5.0, 2.0))


def test_replay_cli(
    truck_dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "cli"
    rc = main(
        [
            "replay",
            str(truck_dataset),
            "--window",
            "50:60",
            "--leader",
            "36",
            "--controller",
            "mpc",
            "--side",
            "right",
            "--out",
            str(out),
        ]
    )
    assert rc == 0, capsys.readouterr().err
    for f in (
        "summary.json",
        "steps.parquet",
        "neighbours.parquet",
        "replay_trace.parquet",
        "replay.json",
        "tmp/replay.sumocfg",
        "tmp/replay.rou.xml",
    ):
        assert (out / f).is_file(), f
    assert "leader_min_clearance_m" in capsys.readouterr().out
    assert main(["replay", str(truck_dataset), "--window", "50-60", "--out", str(out)]) == 2
    assert "expected START:END" in capsys.readouterr().err
    assert main(["replay", str(tmp_path), "--out", str(out)]) == 2
    assert "not an NGSIM dataset" in capsys.readouterr().err
    bad = ["replay", str(truck_dataset), "--window", "50:60", "--out", str(out)]
    assert main([*bad, "--set", "no_such_param=1"]) == 2
    assert "unknown parameter 'no_such_param'" in capsys.readouterr().err
    assert main([*bad, "--set", "novalue"]) == 2
    assert "expected KEY=VALUE" in capsys.readouterr().err
    assert main([*bad, "--side", "left", "--controller", "nope"]) == 2
    assert "nope" in capsys.readouterr().err


def test_replay_empty_out(truck_dataset: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["replay", str(truck_dataset), "--out", ""]) == 2
    err = capsys.readouterr().err
    assert err.strip().splitlines() == [
        "erpf-sumo replay: error: --out '' is empty; give a folder path (it is created if "
        "missing), or leave out --out"]


def test_replay_ctrl_c_keeps_the_logs_so_far(
    truck_dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import json

    from erpf_sumo.sim import runner

    real = runner._Run.control

    def control(self: runner._Run) -> object:  # Ctrl-C in the fourth control step
        assert self.logs is not None
        if self.logs.k == 3:
            raise KeyboardInterrupt
        return real(self)

    monkeypatch.setattr(runner._Run, "control", control)
    out = tmp_path / "int"
    rc = main(["replay", str(truck_dataset), "--window", "50:60", "--leader", "36",
               "--controller", "mpc", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 130, err
    assert err.strip().splitlines()[-1].startswith("erpf-sumo replay: interrupted (Ctrl-C) at t=")
    assert err.strip().endswith(f"the logs up to then are in {out} (summary status "
                                "'interrupted')")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] == 3
    assert len(pd.read_parquet(out / "steps.parquet")) == 3


def test_same_seed_same_result(derived_dataset: Path, tmp_path: Path) -> None:
    def once(name: str):  # noqa: ANN202
        return run_replay(
            ReplayConfig(
                derived_dataset,
                tmp_path / name,
                window=(20.0, 30.0),
                leader=1,
                controller="erpf",
                sumo_traffic=True,
                seed=3,
            )
        )

    a, b = once("a"), once("b")
    pd.testing.assert_frame_equal(
        a.run.steps.drop(columns=["solve_time_s"]), b.run.steps.drop(columns=["solve_time_s"])
    )
    pd.testing.assert_frame_equal(a.trace, b.trace)


def test_ego_replaces_a_recorded_vehicle(derived_dataset: Path, tmp_path: Path) -> None:
    # At 21 s vehicle 11 drives in NGSIM lane 2 with vehicle 1 ahead of it in that lane,
    # its rear beyond the section's entry.
    res = run_replay(
        ReplayConfig(
            derived_dataset, tmp_path / "r", window=(21.0, 41.0), replace=11, controller="mpc"
        )
    )
    assert res.run.summary["status"] == "completed"
    assert res.info["replaced_id"] == 11 and res.leader_id == 1
    assert 11 not in set(res.trace.vehicle_id) and 1 in set(res.trace.vehicle_id)
    rec = load_window(derived_dataset, start=21.0, end=21.5).to_pandas()
    r11 = rec[rec.vehicle_id == 11].sort_values("t")
    x_front = float(np.interp(r11.t.iloc[0] + 0.1, r11.t, r11.x))
    v_rec = float(np.interp(r11.t.iloc[0] + 0.1, r11.t, np.hypot(r11.vx, r11.vy)))
    st = res.run.steps
    assert st.x.iloc[0] == pytest.approx(x_front - 2.5, abs=0.05)  # ego centre, 5 m long
    assert st.y.iloc[0] == pytest.approx(6 * 3.6576 - 1.5 * 3.6576, abs=0.01)  # lane 2
    assert st.v.iloc[0] == pytest.approx(v_rec, abs=0.05)
    assert len(res.leader_distance) > 150


def test_replay_without_window_starts_when_the_ego_fits(
    truck_dataset: Path, tmp_path: Path
) -> None:
    # The truck's record starts with its front at 23.0 m: its rear (7.56 m long) is at
    # 15.5 m, so 15 m behind it there is no room for the 5 m ego until the front is at
    # 27.56 m, 1.4 s into the record (NGSIM samples every 0.1 s).
    res = run_replay(ReplayConfig(truck_dataset, tmp_path / "o", leader=36, end=2.0))
    rec = load_window(truck_dataset).to_pandas().sort_values("t")
    rel = rec.t.to_numpy() - rec.t.iloc[0]
    fits = rec.x.to_numpy() - rec.length.to_numpy() - 15.0 >= 5.0
    t_fit = float(rel[np.flatnonzero(fits)[0]])
    assert t_fit == pytest.approx(1.4, abs=1e-3)
    assert res.info["window_start_s"] == pytest.approx(t_fit - 0.1, abs=1e-3)
    assert res.run.summary["window_start_s"] == pytest.approx(1.3, abs=1e-3)
    x_front = float(np.interp(t_fit, rel, rec.x))
    st = res.run.steps
    # ego centre: 15 m gap behind the truck's rear, half its 5 m length further back
    assert st.x.iloc[0] == pytest.approx(x_front - 7.559 - 15.0 - 2.5, abs=0.05)
    assert res.run.summary["status"] == "completed"
    assert res.run.summary["collisions"] == 0


def _rear_end_csv(path: Path) -> Path:
    """Two recorded vehicles in NGSIM lane 3 for 20 s: vehicle 1 (4.5 m) at 5 m/s from a
    front at 30 m, and vehicle 2 behind it at 12 m/s from 8 m, which in the recording runs
    through vehicle 1's rear at 2.5 s (a constructed rear-end)."""
    ft = 0.3048
    t = np.round(np.arange(200) * 0.1, 1)
    rows = []
    for vid, x0, v in ((1, 30.0, 5.0), (2, 8.0, 12.0)):
        for k, tk in enumerate(t):
            rows.append((vid, k + 1, 1113433136000 + int(round(tk * 1000)), 30.0,
                         (x0 + v * tk) / ft, 4.5 / ft, 6.0, 2, v / ft, 0.0, 3, 0, 0))
    pd.DataFrame(rows, columns=["Vehicle_ID", "Frame_ID", "Global_Time", "Local_X", "Local_Y",
                                "v_Length", "v_Width", "v_Class", "v_Vel", "v_Acc", "Lane_ID",
                                "Preceding", "Following"]).to_csv(path, index=False)
    return path


def test_rear_end_by_a_replayed_follower_and_the_handover(tmp_path: Path) -> None:
    from ngsim_import.dataset import convert

    ds = tmp_path / "ds"
    convert(_rear_end_csv(tmp_path / "rear_end.csv"), ds)
    cfg = ReplayConfig(ds, tmp_path / "a", replace=1, controller="mpc", end=5.0)
    hit = run_replay(cfg)
    s = hit.run.summary
    assert s["status"] == "completed"
    # The ego (5 m) in vehicle 1's place keeps 5 m/s; vehicle 2 follows its recording into
    # the ego's rear at about 2.4 s: one collision, not the ego's.
    assert s["collisions"] == 1 and s["collisions_ego"] == 0 and s["collisions_other"] == 1
    assert s["sumo_collisions"] == 1
    assert hit.info["handed_over"] == []
    nb = hit.run.neighbours
    first = float(nb[(nb.id == sumo_id(2)) & nb.overlap].t.min())
    assert first == pytest.approx(2.4, abs=0.15)
    # With the hand-over vehicle 2 is driven by SUMO once it would reach the ego's rear
    # within 2 s, and brakes behind it.
    safe = run_replay(dataclasses.replace(cfg, out=tmp_path / "b", handover=True))
    s = safe.run.summary
    assert s["status"] == "completed" and safe.info["handed_over"] == [2]
    assert s["collisions"] == 0 and s["collisions_other"] == 0 and s["sumo_collisions"] == 0
    gap = safe.run.neighbours
    assert float(gap[gap.id == sumo_id(2)].clearance_m.min()) > 0.5
    assert s["handed_over"] == 1


def _start_csv(path: Path) -> Path:
    """Four recorded vehicles (4.5 m long) at constant speeds for 12 s: 1 in NGSIM lane 3
    from a front at 80 m and 2 behind it from 64 m, both at 5 m/s; 3 in lane 2 entering
    the section at 3 s with its front at 30 m, at 5 m/s; 4 in lane 4 from 42 m at 2 m/s."""
    ft = 0.3048
    rows = []
    for vid, x0, v, lane, t_in in ((1, 80.0, 5.0, 3, 0.0), (2, 64.0, 5.0, 3, 0.0),
                                   (3, 30.0, 5.0, 2, 3.0), (4, 42.0, 2.0, 4, 0.0)):
        for k, tk in enumerate(np.round(np.arange(t_in, 12.0, 0.1), 1)):
            x = x0 + v * (tk - t_in)
            rows.append((vid, k + 1, 1113433136000 + int(round(tk * 1000)),
                         (lane - 0.5) * 12.0, x / ft, 4.5 / ft, 6.0, 2, v / ft, 0.0, lane, 0, 0))
    pd.DataFrame(rows, columns=["Vehicle_ID", "Frame_ID", "Global_Time", "Local_X", "Local_Y",
                                "v_Length", "v_Width", "v_Class", "v_Vel", "v_Acc", "Lane_ID",
                                "Preceding", "Following"]).to_csv(path, index=False)
    return path


def test_the_ego_starts_clear_of_recorded_vehicles_and_beyond_the_entry(tmp_path: Path) -> None:
    from ngsim_import.dataset import convert
    from ngsim_import.replay import entry_front, plan_replay

    ds = tmp_path / "ds"
    convert(_start_csv(tmp_path / "start.csv"), ds)
    # 15 m behind vehicle 1 (rear at 75.5 m at 0 s) the ego would overlap vehicle 2
    # (59.5-64 m); the 11.5 m space between them holds it with 3.25 m to each end.
    cfg = ReplayConfig(ds, tmp_path / "a", leader=1, window=(0.0, 6.0), controller="mpc")
    plan = plan_replay(cfg)
    assert entry_front(plan.rec) == pytest.approx(30.0, abs=1e-6)  # where 3 enters
    assert plan.ego_front == pytest.approx(75.5 + 0.5 - 3.25, abs=1e-3)
    res = run_replay(cfg)
    s = res.run.summary
    assert s["status"] == "completed" and s["collisions"] == 0
    assert float(res.run.steps.min_clearance_m.iloc[0]) >= 1.0
    # Behind the slow vehicle 4 (rear 37.5 + 2 t) the ego's rear (15 m and 5 m further
    # back) passes 30 m, where vehicle 3 enters, at 6.25 s: the replay starts at the
    # first record after it (6.3 s), 0.1 s before the ego is in the simulation.
    late = plan_replay(ReplayConfig(ds, tmp_path / "b", leader=4, controller="mpc"))
    assert late.window[0] == pytest.approx(6.2, abs=1e-6)
    ego_rear = late.ego_front - 5.0
    assert ego_rear == pytest.approx(42.0 + 2.0 * 6.3 - 4.5 - 15.0 - 5.0, abs=1e-3)  # 30.1 m


def test_no_start_where_a_recorded_follower_closes_in() -> None:
    """Leader A (4.5 m, NGSIM lane 3) with its front at 100 m at 3 m/s, follower F's front at
    83.5 m: the 12 m space holds the ego in its middle, 3.5 m from each. F at 3 m/s keeps
    the 3.5 m: the ego fits. F at 5 m/s closes 2 m/s x 2 s = 4 m of them: it does not."""
    from ngsim_import.replay import Recorded, _start_front

    def rec(v_f: float) -> Recorded:
        t = np.round(np.arange(0.0, 5.0, 0.1), 1)
        n = t.size
        y = np.full(2 * n, (6 - 3 + 0.5) * 3.6576)
        return Recorded(ids=np.array([1, 2]), starts=np.array([0, n, 2 * n]),
                        t=np.concatenate([t, t]),
                        x=np.concatenate([100.0 + 3.0 * t, 83.5 + v_f * t]), y=y,
                        vx=np.concatenate([np.full(n, 3.0), np.full(n, v_f)]),
                        vy=np.zeros(2 * n), length=np.array([4.5, 4.5]),
                        width=np.array([2.0, 2.0]), v_class=np.array([2, 2]),
                        lane_id=np.full(2 * n, 3), t0=0.0)

    assert _start_front(rec(3.0), 0, 0.0, False, 15.0, 0.0) == pytest.approx(92.0, abs=1e-9)
    assert _start_front(rec(5.0), 0, 0.0, False, 15.0, 0.0) is None
