"""Closed-loop runs against real SUMO (libsumo)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from simhelpers import ego_xml, hdv_xml, make_net, make_scenario

from erpf_sumo.control.base import available
from erpf_sumo.scenarios import PAPER_SCENARIOS, bundled, resolve_config
from erpf_sumo.sim.runner import RunConfig, SimContext, run_scenario, write_outputs

pytestmark = pytest.mark.sumo

SUMMARY_KEYS = ("collisions", "sumo_collisions", "min_clearance_m", "mean_speed_mps",
                "v_ref_mps", "min_ttc_s", "solve_time_median_ms", "solve_time_p95_ms",
                "fallbacks", "steps", "controller", "seed", "scenario", "status")


def test_paper_scenarios_are_bundled() -> None:
    assert set(PAPER_SCENARIOS) <= set(bundled())
    assert resolve_config("nets/highway3.sumocfg") == resolve_config("highway3")


@pytest.mark.parametrize("controller", available())
@pytest.mark.parametrize("scenario", PAPER_SCENARIOS)
def test_every_scenario_runs_to_its_end(scenario: str, controller: str) -> None:
    res = run_scenario(RunConfig(resolve_config(scenario), controller=controller, seed=1))
    s = res.summary
    assert s["status"] == "completed", s["error"]
    for key in SUMMARY_KEYS:
        assert key in s
    # 20 s at 0.1 s from the ego's insertion at t = 0.1 s: 199 control steps.
    assert s["steps"] == 199 and len(res.steps) == 199
    assert res.steps["t"].iloc[-1] == pytest.approx(19.9)
    assert s["ego_position_error_max_m"] < 0.01
    assert s["progress_m"] > 100.0
    assert s["v_ref_mps"] > 0 and math.isfinite(s["mean_speed_mps"])
    assert set(res.neighbours["id"]) <= {"hdv1", "hdv2", "hdv3", "hdv4", "lv", "v2", "v3",
                                         "v4", "v5", "v6"}


class _PositionProbe:
    """Records SUMO's own ego position before every step (independent of the runner's log)."""

    def __init__(self) -> None:
        self.rows: list[tuple[float, float, float, float]] = []

    def on_start(self, ctx: SimContext) -> None:
        self.road = ctx.road

    def before_step(self, ctx: SimContext) -> None:
        x, y = ctx.traci.vehicle.getPosition(ctx.ego_id)
        self.rows.append((ctx.time, x, y, ctx.traci.vehicle.getSpeed(ctx.ego_id)))


def test_ego_is_where_it_was_commanded_on_a_rotated_net(tmp_path: Path) -> None:
    """Within 1 cm every step, on a net at other coordinates, heading and lane width."""
    net = make_net(tmp_path, "rot", lanes=3, width=3.3, x0=2000.0, y0=-800.0, angle_deg=135.0)
    cfg = make_scenario(tmp_path, "rot", net, "\n".join([
        ego_xml(100.0, 0, 25.0, {"v_ref": 30, "lane_policy": "fixed", "target_lane": 2}),
        hdv_xml("h1", 160.0, 1, 20.0),
    ]), end=8.0)
    probe = _PositionProbe()
    res = run_scenario(RunConfig(cfg, controller="sim-test"), hooks=[probe])
    steps = res.steps
    # The ego changed lanes and sped up, so the check covers lateral and heading motion.
    assert res.summary["lane_changes"] == 2 and res.summary["target_lane_changes"] == 0
    lanes = probe.road.lanes()
    assert steps["y"].iloc[-1] == pytest.approx(lanes.centre[0, 2], abs=0.3)
    assert steps["v"].iloc[-1] > 29.0
    np.testing.assert_allclose(lanes.width[0], 3.3, atol=1e-6)
    seen = pd.DataFrame(probe.rows, columns=["t", "sx", "sy", "speed"]).drop_duplicates("t")
    merged = steps.merge(seen, on="t")
    assert len(merged) == len(steps) - 0  # a probe row at every control instant
    ex, ey, _ = probe.road.pose_to_sumo(merged["x"], merged["y"], merged["psi"], 5.0)
    err = np.hypot(ex - merged["sx"], ey - merged["sy"])
    assert err.max() < 0.01
    # SUMO's speed follows ours (setPreviousSpeed) after the first move.
    np.testing.assert_allclose(merged["speed"].iloc[2:], merged["v"].iloc[2:], atol=1e-6)


def test_scripted_rear_end_is_one_collision_for_us_and_for_sumo(tmp_path: Path) -> None:
    net = make_net(tmp_path, "one", lanes=1, width=3.5)
    # Ego 20 m/s with zero acceleration, HDV 30 m ahead (front bumpers) at 10 m/s: the
    # bumper gap of 25 m closes at 10 m/s: both are inserted at t = 0.1 s, the footprints
    # touch at t = 2.6 s (not an overlap) and overlap from the next step, t = 2.7 s.
    cfg = make_scenario(tmp_path, "rear", net, "\n".join([
        ego_xml(100.0, 0, 20.0, {"v_ref": 20}), hdv_xml("lead", 130.0, 0, 10.0)]), end=6.0)
    res = run_scenario(RunConfig(cfg, controller="sim-test",
                                 overrides={"accel": "0", "v_lat": "0"}))
    s = res.summary
    assert s["collisions"] == 1
    assert s["sumo_collisions"] == 1
    assert s["min_clearance_m"] == 0.0
    onset = res.steps.loc[res.steps["collision_onsets"] > 0, "t"]
    sumo_onset = res.steps.loc[res.steps["sumo_collision_onsets"] > 0, "t"]
    assert len(onset) == 1 and len(sumo_onset) == 1
    assert onset.iloc[0] == pytest.approx(2.7, abs=1e-6)
    assert sumo_onset.iloc[0] == pytest.approx(2.7, abs=1e-6)
    # The overlap lasts several steps (it is one event, not one per step).
    assert (res.neighbours["overlap"]).sum() >= 5
    # A SUMO argument after `--` replaces the runner's default for that option: with SUMO's
    # collision detection off only our own check sees the collision.
    off = run_scenario(RunConfig(cfg, controller="sim-test", overrides={"accel": "0"},
                                 sumo_args=("--collision.action", "none")))
    assert off.summary["collisions"] == 1 and off.summary["sumo_collisions"] == 0


def test_same_seed_same_run_other_seed_other_hdvs() -> None:
    cfg = resolve_config("uncertain_hdvs")
    a = run_scenario(RunConfig(cfg, controller="sim-test", seed=7))
    b = run_scenario(RunConfig(cfg, controller="sim-test", seed=7))
    c = run_scenario(RunConfig(cfg, controller="sim-test", seed=8))
    drop = ["solve_time_s"]
    pd.testing.assert_frame_equal(a.steps.drop(columns=drop), b.steps.drop(columns=drop))
    pd.testing.assert_frame_equal(a.neighbours, b.neighbours)
    assert a.summary["hdv_accel_episodes"] == b.summary["hdv_accel_episodes"] > 0
    hdv = lambda r: r.neighbours.set_index(["step", "id"])["x"]  # noqa: E731
    both = pd.concat([hdv(a), hdv(c)], axis=1, join="inner")
    assert np.abs(both.iloc[:, 0] - both.iloc[:, 1]).max() > 1.0


def test_sumo_driver_imperfection_alone_differs_by_seed(tmp_path: Path) -> None:
    net = make_net(tmp_path, "two", lanes=2, width=3.5)
    cfg = make_scenario(tmp_path, "sig", net, "\n".join([
        ego_xml(100.0, 1, 20.0, {"v_ref": 20, "lane_policy": "keep"}),
        hdv_xml("h", 150.0, 0, 20.0, vtype="hdv_sigma")]), end=6.0)
    runs = [run_scenario(RunConfig(cfg, controller="sim-test", seed=s)) for s in (1, 1, 2)]
    xs = [r.neighbours.set_index("step")["x"] for r in runs]
    pd.testing.assert_series_equal(xs[0], xs[1])
    assert np.abs(xs[0] - xs[2]).max() > 0.05
    assert all(r.summary["hdv_accel_episodes"] == 0 for r in runs)


def test_random_accelerations_change_hdv_speeds() -> None:
    cfg = resolve_config("uncertain_hdvs")
    nominal = {"init_pos_jitter": "0", "init_speed_jitter": "0"}  # desired speeds as written
    off = run_scenario(RunConfig(cfg, controller="sim-test", seed=3,
                                 overrides={"hdv_accel_rate": "0", **nominal}))
    on = run_scenario(RunConfig(cfg, controller="sim-test", seed=3,
                                overrides={"hdv_accel_rate": "2", "hdv_accel_max": "3",
                                           **nominal}))
    assert off.summary["hdv_accel_episodes"] == 0
    assert on.summary["hdv_accel_episodes"] > 20
    spread = lambda r: r.neighbours.groupby("id")["vx"].std().mean()  # noqa: E731
    assert spread(on) > 5 * spread(off)
    # Episodes push HDVs both below and above their own desired speeds (15, 30, 15 m/s).
    desired = pd.Series({"hdv1": 15.0, "hdv2": 30.0, "hdv3": 15.0})
    vx = on.neighbours.groupby("id")["vx"]
    assert ((vx.max() - desired) > 0.5).any() and ((desired - vx.min()) > 0.5).any()
    assert ((off.neighbours.groupby("id")["vx"].max() - desired) < 0.01).all()


def test_control_period_twice_the_step_length(tmp_path: Path) -> None:
    res = run_scenario(RunConfig(resolve_config("overtake"), controller="sim-test", end=5.0,
                                 overrides={"control_period": "0.2"}))
    assert res.summary["control_period_s"] == 0.2 and res.summary["step_length_s"] == 0.1
    np.testing.assert_allclose(np.diff(res.steps["t"]), 0.2)
    assert res.summary["steps"] == 25  # 0.1 .. 4.9 s
    assert res.summary["ego_position_error_max_m"] < 0.01


def test_write_outputs_round_trip(tmp_path: Path) -> None:
    import json

    res = run_scenario(RunConfig(resolve_config("overtake"), controller="sim-test", end=3.0))
    write_outputs(res, tmp_path / "out")
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["steps"] == res.summary["steps"] == 29
    steps = pd.read_parquet(tmp_path / "out" / "steps.parquet")
    nbs = pd.read_parquet(tmp_path / "out" / "neighbours.parquet")
    assert len(steps) == 29 and {"t", "x", "y", "v", "accel", "v_lat", "solve_time_s",
                                 "status"} <= set(steps.columns)
    assert {"step", "id", "x", "y", "vx", "distance_m", "clearance_m", "ttc_s",
            "gain"} <= set(nbs.columns)
    assert (nbs["id"] == "lv").all()


def test_controller_sample_time_follows_the_control_period(monkeypatch) -> None:
    from erpf_sumo.control import base

    seen: list[dict] = []
    real = base.make_controller

    def spy(name, **kw):
        seen.append(kw)
        return real(name, **kw)

    monkeypatch.setattr(base, "make_controller", spy)
    cfg = resolve_config("overtake")
    run_scenario(RunConfig(cfg, controller="mpc", end=1.0, overrides={"control_period": "0.2"}))
    run_scenario(RunConfig(cfg, controller="mpc", end=1.0,
                           overrides={"control_period": "0.2", "dt": "0.1"}))
    assert seen[0]["dt"] == "0.2" and seen[1]["dt"] == "0.1"


def test_gui_code_path_through_traci(monkeypatch: pytest.MonkeyPatch) -> None:
    """--gui drives SUMO through traci (TCP) instead of libsumo; here with plain `sumo` as
    the binary, since the test machine has no display."""
    import sumo

    from erpf_sumo.sim import sumo_options

    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(sumo_options, "gui_binary",
                        lambda: str(Path(sumo.SUMO_HOME) / "bin" / "sumo"))
    monkeypatch.setattr(sumo_options, "GUI_OPTIONS", ())
    monkeypatch.setattr(sumo_options, "check_display", lambda: None)
    cfg = resolve_config("overtake")
    via_traci = run_scenario(RunConfig(cfg, controller="sim-test", end=3.0, gui=True))
    via_lib = run_scenario(RunConfig(cfg, controller="sim-test", end=3.0))
    assert via_traci.summary["status"] == "completed"
    drop = ["solve_time_s"]
    pd.testing.assert_frame_equal(via_traci.steps.drop(columns=drop),
                                  via_lib.steps.drop(columns=drop))
    pd.testing.assert_frame_equal(via_traci.neighbours, via_lib.neighbours)


def test_hdvs_react_to_the_ego(tmp_path: Path) -> None:
    """SUMO's car-following sees the ego: a follower brakes when the ego brakes."""
    net = make_net(tmp_path, "one", lanes=1, width=3.5)
    cfg = make_scenario(tmp_path, "brake", net, "\n".join([
        ego_xml(200.0, 0, 20.0, {"v_ref": 20}), hdv_xml("follower", 170.0, 0, 20.0)]),
        end=6.0)
    res = run_scenario(RunConfig(cfg, controller="sim-test", overrides={"accel": "-3"}))
    nb = res.neighbours.set_index("t")
    assert res.steps["v"].iloc[-1] == pytest.approx(20.0 - 3.0 * 5.8, abs=1e-6)
    assert nb["vx"].iloc[-1] < 8.0  # it would keep 20 m/s on an empty road
    assert res.summary["collisions"] == 0 and res.summary["sumo_collisions"] == 0


def test_sensing_radius_limits_the_neighbours() -> None:
    cfg = resolve_config("highway3")
    wide = run_scenario(RunConfig(cfg, controller="sim-test", end=5.0))
    near = run_scenario(RunConfig(cfg, controller="sim-test", end=5.0,
                                  overrides={"sensing_radius": "30"}))
    first = wide.neighbours[wide.neighbours["step"] == 0].set_index("id")["distance_m"]
    # v6 starts 110 m ahead: outside the default 100 m radius; v3 is 50 m away.
    assert "v6" not in first.index and first["v3"] == pytest.approx(50.12, abs=0.01)
    assert near.neighbours["distance_m"].max() <= 30.5
    assert len(near.neighbours) < len(wide.neighbours)


def test_constant_hdvs_as_in_the_paper(tmp_path: Path) -> None:
    """hdv_model=constant: HDVs keep speed and lane, blind to the ego and to each other."""
    net = make_net(tmp_path, "one", lanes=1, width=3.5)
    cfg = make_scenario(tmp_path, "brake", net, "\n".join([
        ego_xml(200.0, 0, 20.0, {"v_ref": 20}), hdv_xml("follower", 170.0, 0, 20.0)]),
        end=6.0)
    res = run_scenario(RunConfig(cfg, controller="sim-test",
                                 overrides={"accel": "-3", "hdv_model": "constant"}))
    np.testing.assert_allclose(res.neighbours["vx"], 20.0, atol=1e-9)
    assert res.summary["collisions"] == 1  # the blind follower runs into the braking ego
    # benchmark_overtake: HDV3 (30 m/s) drives through HDV4 (15 m/s) instead of queueing.
    rec_res = run_scenario(RunConfig(resolve_config("benchmark_overtake"),
                                     controller="sim-test", overrides={"hdv_model": "constant"}))
    nb = rec_res.neighbours
    for vid, v in (("hdv1", 15.0), ("hdv2", 15.0), ("hdv3", 30.0), ("hdv4", 15.0)):
        np.testing.assert_allclose(nb.loc[nb["id"] == vid, "vx"], v, atol=1e-9)
    assert (nb.groupby("id")["y"].agg(np.ptp) < 1e-9).all()


def test_constant_hdvs_with_random_accelerations_keep_the_new_speed() -> None:
    res = run_scenario(RunConfig(resolve_config("uncertain_hdvs"), controller="sim-test",
                                 seed=2, overrides={"hdv_model": "constant",
                                                    "hdv_accel_rate": "1"}))
    assert res.summary["hdv_accel_episodes"] > 5
    nb = res.neighbours.sort_values(["id", "t"])
    dv = nb.groupby("id")["vx"].diff().dropna()
    # Speeds change only by episode accelerations (|a| <= 3 m/s^2, dt = 0.1 s) and are held
    # in between: many steps with exactly no change, some with a change.
    assert (dv.abs() <= 0.3 + 1e-9).all()
    assert (dv == 0).mean() > 0.2 and (dv != 0).any()
