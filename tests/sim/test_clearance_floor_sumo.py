"""The clearance floor in SUMO, with the tuned erpf (docs/results.md)."""

from __future__ import annotations

import pytest

from erpf_sumo.scenarios import resolve_config
from erpf_sumo.sim.runner import RunConfig, run_scenario

pytestmark = pytest.mark.sumo


def run(scenario: str, seed: int, **overrides: str) -> dict:
    res = run_scenario(RunConfig(resolve_config(scenario), controller="erpf", seed=seed,
                                 overrides=overrides))
    assert res.summary["status"] == "completed", res.summary["error"]
    return res.summary


@pytest.mark.parametrize("seed", [42, 17, 145, 129])
def test_keeps_two_metres_where_the_soft_field_alone_does_not(seed: int) -> None:
    # held-out lane_change runs that pass HDV2 on the right at the road edge after it has
    # drifted towards the ego (the closest passes of the scenario)
    s = run("lane_change", seed)
    assert s["collisions"] == 0
    assert s["min_clearance_m"] >= 2.0


def test_the_floor_is_what_keeps_the_tuned_erpf_at_two_metres() -> None:
    on = run("uncertain_hdvs", 1)
    off = run("uncertain_hdvs", 1, clearance_floor="0")
    assert on["collisions"] == 0 and on["min_clearance_m"] >= 2.0
    # the same weights with the risk in the cost only: a collision
    assert off["collisions"] > 0 and off["min_clearance_m"] == 0.0


def test_a_leader_slowing_behind_traffic_is_not_predicted_to_stop() -> None:
    """uncertain_hdvs seed 37: the leader slows at about 2.5 m/s^2 while the ego, at 45 m/s,
    changes lanes to pass it. Below the default brake_threshold (4 m/s^2) that is no hard
    braking: the ego passes at 2 m or more. Predicted to stop (threshold 2), the leader
    leaves no plan at the floor, the emergency brake cuts the lane change short, and the
    ego passes it closer."""
    on = run("uncertain_hdvs", 37)
    low = run("uncertain_hdvs", 37, brake_threshold="2")
    assert on["collisions"] == 0 and on["min_clearance_m"] >= 2.0
    assert low["min_clearance_m"] < 1.8 and low["fallbacks"] > on["fallbacks"]
