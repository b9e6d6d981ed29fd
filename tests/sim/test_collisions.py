"""Who ran into whom: the collision kinds on scripted contacts in SUMO."""

from __future__ import annotations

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
