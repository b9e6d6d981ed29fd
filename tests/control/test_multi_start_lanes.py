"""multi_start_lanes: lane-change candidates of the multi-start ('all' or 'target')."""

from __future__ import annotations

import numpy as np
import pytest
from oracles.toyworld import TWO_LANES, ToyWorld, run_closed_loop

from erpf_sumo.control import make_controller
from erpf_sumo.control.params import MPCParams


def leader(y_ref: float) -> ToyWorld:
    """Ego 30 m/s in the right lane, a 12 m/s leader 50 m ahead; left lane free."""
    return ToyWorld(ego=[0.0, 1.75, 30.0], nb_xy=[[50.0, 1.75]], nb_v=[[12.0, 0.0]],
                    road=TWO_LANES, v_ref=30.0, y_ref=y_ref)


#: fixed weights, so the test is about the option and not about the tuned defaults
KW = {"gamma": 40.0, "d_safe": 7.0, "vy_max": 3.0, "distance": "footprint", "headway": 0.0,
      "q_v": 0.05}


def run(world: ToyWorld, lanes: str) -> dict:
    return run_closed_loop(make_controller("erpf", multi_start_lanes=lanes, **KW), world, 60)


def test_target_keeps_the_lane_the_behaviour_layer_chose() -> None:
    # y_ref = own lane: 'all' leaves the lane on its own, 'target' stays and brakes
    r_all = run(leader(1.75), "all")
    r_tgt = run(leader(1.75), "target")
    assert r_all["traj"][:, 1].max() > 5.0
    # the footprint (1.8 m wide) stays inside the right lane [0, 3.5] m
    assert r_tgt["traj"][:, 1].max() < 3.5 - 0.9 + 1e-3
    assert not r_tgt["collided"] and r_tgt["min_clearance"] > 2.0
    assert r_tgt["traj"][-1, 2] < 13.0  # settled near the leader's 12 m/s
    assert all(c.status == "solved" for c in r_tgt["commands"])


def test_target_still_changes_lane_when_the_reference_does() -> None:
    r_all = run(leader(5.25), "all")
    r_tgt = run(leader(5.25), "target")
    assert r_tgt["traj"][:, 1].max() > 5.0 and not r_tgt["collided"]
    np.testing.assert_allclose(r_tgt["traj"], r_all["traj"], atol=1e-9)


def test_bad_value_is_named() -> None:
    with pytest.raises(ValueError, match="multi_start_lanes"):
        MPCParams(multi_start_lanes="some")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="multi_start_lanes"):
        make_controller("erpf", multi_start_lanes="left")
