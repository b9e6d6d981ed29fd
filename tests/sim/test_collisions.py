"""Who ran into whom: the collision kinds on scripted contacts in SUMO."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from simhelpers import ego_xml, hdv_xml, make_net, make_scenario

from erpf_sumo.sim.runner import RunConfig, SimContext, run_scenario

pytestmark = pytest.mark.sumo


class _Ram:
    """A follower that cannot react: its speed is held at ``speed`` (speed mode 0), as a
    replayed vehicle follows its recording."""

    def __init__(self, vid: str, speed: float) -> None:
        self.vid, self.speed = vid, speed

    def on_start(self, ctx: SimContext) -> None:
        ctx.controlled_ids.add(self.vid)
        ctx.traci.vehicle.setSpeedMode(self.vid, 0)

    def before_step(self, ctx: SimContext) -> None:
        if self.vid in ctx.traci.vehicle.getIDList():
            ctx.traci.vehicle.setSpeed(self.vid, self.speed)


def test_rear_ended_by_a_vehicle_that_cannot_react(tmp_path: Path) -> None:
    """The ego holds 10 m/s; a follower 30 m behind holds 20 m/s: it hits the ego from
    behind after about 2.5 s. One collision, SUMO's too, and it is the other's."""
    net = make_net(tmp_path, "one", lanes=1, width=3.5)
    cfg = make_scenario(tmp_path, "rear", net, "\n".join([
        ego_xml(150.0, 0, 10.0, {"v_ref": 10}), hdv_xml("f", 120.0, 0, 20.0)]), end=5.0)
    res = run_scenario(RunConfig(cfg, controller="sim-test",
                                 overrides={"accel": "0", "v_lat": "0"}),
                       hooks=[_Ram("f", 20.0)])
    s = res.summary
    assert (s["collisions"], s["sumo_collisions"]) == (1, 1)
    assert (s["collisions_ego"], s["collisions_other"]) == (0, 1)


def test_the_ego_running_into_a_leader_is_the_egos(tmp_path: Path) -> None:
    """The ego holds 20 m/s behind a 10 m/s leader: its front hits it."""
    net = make_net(tmp_path, "one", lanes=1, width=3.5)
    cfg = make_scenario(tmp_path, "front", net, "\n".join([
        ego_xml(100.0, 0, 20.0, {"v_ref": 20}), hdv_xml("lead", 130.0, 0, 10.0)]), end=5.0)
    res = run_scenario(RunConfig(cfg, controller="sim-test",
                                 overrides={"accel": "0", "v_lat": "0"}),
                       hooks=[_Ram("lead", 10.0)])
    s = res.summary
    assert (s["collisions"], s["collisions_ego"], s["collisions_other"]) == (1, 1, 0)


def test_the_ego_moving_sideways_into_a_car_beside_is_the_egos(tmp_path: Path) -> None:
    """Side by side at 15 m/s in two lanes, the ego steers left at 1 m/s into the car
    beside it."""
    net = make_net(tmp_path, "two", lanes=2, width=3.5)
    cfg = make_scenario(tmp_path, "side", net, "\n".join([
        ego_xml(100.0, 0, 15.0, {"v_ref": 15}), hdv_xml("b", 100.0, 1, 15.0)]), end=4.0)
    res = run_scenario(RunConfig(cfg, controller="sim-test",
                                 overrides={"accel": "0", "v_lat": "1.0"}),
                       hooks=[_Ram("b", 15.0)])
    s = res.summary
    assert s["collisions"] == 1
    assert (s["collisions_ego"], s["collisions_other"]) == (1, 0)


class _Appear:
    """Adds a vehicle that cannot react onto the ego's lane at ``t_add``, its front ``dx``
    ahead of the ego's front, as a replayed NGSIM vehicle appears where its record starts."""

    def __init__(self, t_add: float, dx: float, speed: float) -> None:
        self.t_add, self.dx, self.speed, self.added = t_add, dx, speed, False

    def on_start(self, ctx: SimContext) -> None:
        ctx.traci.route.add("r_appear", ["hw"])

    def before_step(self, ctx: SimContext) -> None:
        tc = ctx.traci
        if not self.added and ctx.time >= self.t_add - 1e-9:
            x, y = tc.vehicle.getPosition(ctx.ego_id)
            tc.vehicle.add("new", "r_appear", departSpeed=f"{self.speed}")
            tc.vehicle.setSpeedMode("new", 0)
            ctx.controlled_ids.add("new")
            self.added = True
        if self.added:
            x, y = tc.vehicle.getPosition(ctx.ego_id)
            tc.vehicle.moveToXY("new", "", -1, x + self.dx, y, 90.0, 2)
            tc.vehicle.setPreviousSpeed("new", self.speed)


def test_a_vehicle_appearing_on_the_ego_is_the_others(tmp_path: Path) -> None:
    """At 1 s a vehicle is placed with its front 2 m ahead of the ego's front, overlapping
    it, where nothing was a step before: the ego's front is in it, but the ego did not
    move into it."""
    net = make_net(tmp_path, "one", lanes=1, width=3.5)
    cfg = make_scenario(tmp_path, "appear", net, ego_xml(100.0, 0, 10.0, {"v_ref": 10}),
                        end=2.0)
    res = run_scenario(RunConfig(cfg, controller="sim-test",
                                 overrides={"accel": "0", "v_lat": "0"}),
                       hooks=[_Appear(1.0, 2.0, 10.0)])
    s = res.summary
    assert s["collisions"] == 1
    assert (s["collisions_ego"], s["collisions_other"]) == (0, 1)


def test_a_stopped_ego_and_a_yawing_car_beside_is_the_others(tmp_path: Path) -> None:
    """The ego stands still; a car beside it, 0.3 m of side gap, drifts away from it at
    0.1 m/s while its heading turns away at 0.1 rad/s, so its rear corner swings into the
    ego's side (as the heading of a smoothed NGSIM record swings). Neither lateral speed
    points towards the other, but only the car moved: the other's."""
    net = make_net(tmp_path, "two", lanes=2, width=3.5)
    cfg = make_scenario(tmp_path, "yaw", net, "\n".join([
        ego_xml(100.0, 0, 0.0, {"v_ref": 1}), hdv_xml("p", 101.0, 1, 0.1)]), end=4.0)

    class _Yaw:
        def on_start(self, ctx: SimContext) -> None:
            ctx.controlled_ids.add("p")
            ctx.traci.vehicle.setSpeedMode("p", 0)
            ctx.traci.vehicle.setLaneChangeMode("p", 0)

        def before_step(self, ctx: SimContext) -> None:
            tc = ctx.traci
            k = round(ctx.time / ctx.step_length)
            ex, ey = tc.vehicle.getPosition(ctx.ego_id)
            psi = 0.01 * k  # [rad] nose to the left, away from the ego
            # the car's centre 2.3 m left of the ego's (0.3 m side gap), drifting away
            cx, cy = ex - 2.5 + 1.0, ey + 2.3 + 0.01 * k
            fx, fy = cx + 2.5 * math.cos(psi), cy + 2.5 * math.sin(psi)
            tc.vehicle.moveToXY("p", "", -1, fx, fy, 90.0 - math.degrees(psi), 2)
            tc.vehicle.setPreviousSpeed("p", 0.1)

    res = run_scenario(RunConfig(cfg, controller="sim-test",
                                 overrides={"accel": "0", "v_lat": "0"}), hooks=[_Yaw()])
    s = res.summary
    assert s["collisions"] == 1
    assert (s["collisions_ego"], s["collisions_other"]) == (0, 1)
