"""The response to a critical neighbour (EF > ef_threshold): braking pulses, in-lane shift."""

from __future__ import annotations

import numpy as np
import pytest
from ctl_helpers import make_obs, neighbours
from oracles.toyworld import TWO_LANES, ToyWorld, run_closed_loop

from erpf_sumo.control import make_controller
from erpf_sumo.risk.params import RiskParams

#: ego 30 m/s, a 15 m/s car 20 m ahead (centres) in the same lane: TTC = 1 s, critical
CLOSING = dict(xy=[[20.0, 1.75]], vxy=[[15.0, 0.0]])


def prepared(xy, vxy, **kw):
    ctrl = make_controller("erpf", **kw)
    obs = make_obs(nb=neighbours(xy, vxy))
    return ctrl, obs, ctrl.prepare(obs)


def test_the_closing_car_is_critical() -> None:
    _, _, prob = prepared(**CLOSING)
    assert prob.snap.critical.tolist() == [True]
    assert prob.snap.ef[0] > RiskParams().ef_threshold


def test_off_by_default() -> None:
    _, obs, prob = prepared(**CLOSING)
    assert prob.ef_response is False
    np.testing.assert_allclose(prob.s_ref[:, 2], obs.v_ref)


def test_braking_pulse_caps_the_first_step_speed() -> None:
    ctrl, obs, prob = prepared(**CLOSING, ef_brake=1.5)
    assert prob.ef_response is True
    assert prob.v_hi_k[0] == pytest.approx(obs.v - 0.1 * 1.5)  # a_0 <= -1.5 (first step)
    np.testing.assert_array_equal(prob.v_hi_k[1:], ctrl.reachable(prob.s0, 0, 7)[2][1:])
    np.testing.assert_allclose(prob.s_ref[:, 2], obs.v_ref)  # the reference is untouched
    assert ctrl.step(obs).accel <= -1.5 + 1e-3


def overtaking(ef_brake: float) -> list:
    """Ego 30 m/s closing on a 20 m/s car 25 m ahead, y_ref in the other lane."""
    world = ToyWorld(ego=[0.0, 1.75, 30.0], nb_xy=[[25.0, 1.75]], nb_v=[[20.0, 0.0]],
                     road=TWO_LANES, v_ref=30.0, y_ref=5.25)
    return run_closed_loop(make_controller("erpf", ef_brake=ef_brake), world, 40)["commands"]


def test_braking_pulses_while_the_car_ahead_is_critical() -> None:
    on, off = overtaking(1.0), overtaking(0.0)
    hits = [k for k, c in enumerate(on) if c.diagnostics["ef_response"]]
    assert len(hits) >= 3 and hits[0] == 0
    for k in hits:  # at most -1 m/s^2, or the hardest braking the step change allows
        prev = on[k - 1].accel if k else np.inf
        assert on[k].accel <= max(-1.0, prev - 1.0) + 1e-3
    assert any(off[k].accel > -1.0 + 0.05 for k in hits)  # without pulses it brakes less
    assert not any(c.diagnostics["ef_response"] for c in off)


@pytest.mark.parametrize(("shift", "moved"), [(0.5, 0.5), (2.0, (3.5 - 1.8) / 2)])
def test_shift_moves_away_from_the_car_inside_the_lane(shift: float, moved: float) -> None:
    # dead ahead: to the left; the lane (3.5 m) leaves (3.5 - 1.8) / 2 for a 1.8 m ego
    ctrl, obs, prob = prepared(**CLOSING, ef_shift=shift)
    assert prob.s_ref[-1, 1] == pytest.approx(obs.y_ref + moved)
    np.testing.assert_array_equal(prob.v_hi_k, ctrl.reachable(prob.s0, 0, 7)[2])
    # a car a little to the left: to the right
    _, obs, prob = prepared([[20.0, 2.2]], [[15.0, 0.0]], ef_shift=shift)
    assert prob.s_ref[-1, 1] == pytest.approx(obs.y_ref - moved)


@pytest.mark.parametrize(("xy", "vxy"), [
    ([[20.0, 5.25]], [[15.0, 0.0]]),  # in the other lane (side gap 1.7 m): not in the path
    ([[20.0, 1.75]], [[35.0, 0.0]]),  # pulling away: not critical
    ([[-20.0, 1.75]], [[45.0, 0.0]]),  # behind
])
def test_no_response_outside_the_path_or_without_a_critical_car(xy, vxy) -> None:
    ctrl, obs, prob = prepared(xy, vxy, ef_brake=2.0, ef_shift=0.5)
    assert prob.ef_response is False
    np.testing.assert_array_equal(prob.v_hi_k, ctrl.reachable(prob.s0, 0, 7)[2])
    np.testing.assert_allclose(prob.s_ref[-1, 1], obs.y_ref)


@pytest.mark.parametrize("name", ["ef_brake", "ef_shift"])
def test_negative_values_are_named(name: str) -> None:
    with pytest.raises(ValueError, match=name):
        RiskParams(**{name: -0.5})
