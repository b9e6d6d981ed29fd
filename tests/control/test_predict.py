"""Neighbour prediction: constant velocity, and braking carried on to a stop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ctl_helpers import make_obs, neighbours

from erpf_sumo.control import make_controller
from erpf_sumo.control.base import Road
from erpf_sumo.control.params import MPCParams
from erpf_sumo.control.predict import BrakingAware, ConstantVelocity


def test_constant_velocity_closed_form() -> None:
    nb = neighbours([[10.0, 1.75], [-5.0, 5.25]], [[20.0, 0.5], [25.0, 0.0]])
    out = ConstantVelocity().predict(nb, 4, 0.5)
    k = np.arange(5) * 0.5
    np.testing.assert_allclose(out[:, 0, 0], 10.0 + 20.0 * k, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out[:, 0, 1], 1.75 + 0.5 * k, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out[:, 1, 0], -5.0 + 25.0 * k, rtol=0, atol=1e-12)


def test_a_braking_neighbour_is_predicted_to_stop_at_its_deceleration() -> None:
    """The leader drops from 25.0 to 24.2 m/s in 0.1 s (8 m/s^2): it is predicted to stop
    after 24.2 / 8 = 3.025 s, 24.2^2 / 16 = 36.6025 m on; the other car (steady) at
    constant velocity."""
    pr = BrakingAware(threshold=2.0)
    first = neighbours([[30.0, 1.75], [0.0, 5.25]], [[25.0, 0.0], [25.0, 0.0]])
    out0 = pr.predict(first, 40, 0.1, t=1.0)
    np.testing.assert_allclose(out0, ConstantVelocity().predict(first, 40, 0.1), atol=1e-12)
    then = neighbours([[32.46, 1.75], [2.5, 5.25]], [[24.2, 0.0], [25.0, 0.0]])
    out = pr.predict(then, 40, 0.1, t=1.1)
    np.testing.assert_allclose(pr.accel, [-8.0, 0.0], rtol=0, atol=1e-9)
    tau = np.arange(41) * 0.1
    s = np.minimum(tau, 24.2 / 8.0)
    np.testing.assert_allclose(out[:, 0, 0], 32.46 + 24.2 * s - 4.0 * s * s, atol=1e-9)
    assert out[-1, 0, 0] == pytest.approx(32.46 + 24.2 ** 2 / 16.0, abs=1e-9)
    np.testing.assert_allclose(out[:, 0, 1], 1.75, atol=1e-12)  # y: constant velocity (0)
    np.testing.assert_allclose(out[:, 1, 0], 2.5 + 25.0 * tau, atol=1e-9)


@pytest.mark.parametrize(("v1", "gap", "braking"), [
    (24.9, 0.1, False),   # 1 m/s^2: easing off, not braking
    (24.75, 0.1, True),   # 2.5 m/s^2
    (24.0, 0.6, False),   # 1.67 m/s^2 and too long between the two looks anyway
    (26.0, 0.1, False),   # accelerating: constant velocity
])
def test_only_a_deceleration_above_the_threshold_counts(v1: float, gap: float,
                                                         braking: bool) -> None:
    pr = BrakingAware(threshold=2.0, max_gap=0.5)
    pr.predict(neighbours([[30.0, 1.75]], [[25.0, 0.0]]), 10, 0.1, t=0.0)
    pr.predict(neighbours([[32.5, 1.75]], [[v1, 0.0]]), 10, 0.1, t=gap)
    assert bool(pr.accel[0] < 0.0) is braking
    if braking:
        assert pr.accel[0] == pytest.approx((v1 - 25.0) / gap, abs=1e-9)


def test_a_second_call_at_the_same_instant_differences_against_the_previous_one() -> None:
    """Several planning passes in one control period see the same deceleration."""
    pr = BrakingAware()
    pr.predict(neighbours([[30.0, 1.75]], [[25.0, 0.0]]), 5, 0.1, t=0.0)
    nb = neighbours([[32.5, 1.75]], [[24.0, 0.0]])
    a = pr.predict(nb, 5, 0.1, t=0.1)
    b = pr.predict(nb, 5, 0.1, t=0.1)
    np.testing.assert_array_equal(a, b)
    assert pr.accel[0] == pytest.approx(-10.0, abs=1e-9)


def test_reset_forgets_the_previous_speeds() -> None:
    pr = BrakingAware()
    pr.predict(neighbours([[30.0, 1.75]], [[25.0, 0.0]]), 5, 0.1, t=0.0)
    pr.reset()
    pr.predict(neighbours([[32.5, 1.75]], [[20.0, 0.0]]), 5, 0.1, t=0.1)
    assert pr.accel[0] == 0.0


def test_threshold_must_be_positive() -> None:
    with pytest.raises(ValueError, match="threshold"):
        BrakingAware(threshold=0.0)
    with pytest.raises(ValueError, match="brake_threshold"):
        MPCParams(brake_threshold=-1.0)


def test_the_controller_brakes_harder_for_a_leader_seen_braking() -> None:
    """erpf at 25 m/s on a one-lane road behind a leader 30 m ahead (bumper gap 25 m) at
    25 m/s, which then shows 8 m/s^2 of braking: with the braking prediction the first
    deceleration is harder than under constant velocity, which sees a 0.8 m/s slower
    leader only."""
    road = Road(0.0, 3.5, np.array([1.75]), 3.5)

    def first_accel(threshold: float) -> float:
        ctl = make_controller("erpf", brake_threshold=threshold)
        ctl.step(make_obs(v=25.0, v_ref=25.0, road=road, t=0.0,
                          nb=neighbours([[30.0, 1.75]], [[25.0, 0.0]])))
        cmd = ctl.step(make_obs(x=2.5, v=25.0, v_ref=25.0, road=road, t=0.1,
                                nb=neighbours([[32.46, 1.75]], [[24.2, 0.0]])))
        return float(cmd.accel)

    a_cv, a_brake = first_accel(math.inf), first_accel(2.0)
    assert a_brake < a_cv - 0.5


def test_followers_yield_caps_only_a_faster_follower_in_the_ego_path() -> None:
    """Ego at x = 0, y = 1.75, 10 m/s, 1.8 m wide. A 14 m/s follower 8 m behind in its lane
    is predicted at the ego's speed: x(k) = -8 + 10 k dt. A 14 m/s car 8 m behind in the
    next lane (y = 5.25: side gap 3.5 - 1.8 > 0), a slower follower and a car ahead keep
    their constant velocity."""
    from erpf_sumo.control.predict import followers_yield

    nb = neighbours([[-8.0, 1.75], [-8.0, 5.25], [-8.0, 2.2], [10.0, 1.75]],
                    [[14.0, 0.0], [14.0, 0.0], [9.0, 0.0], [14.0, 0.0]])
    cv = ConstantVelocity().predict(nb, 20, 0.1)
    out = followers_yield(cv, nb.x, nb.y, nb.vx, nb.width, 0.0, 1.75, 10.0, 1.8, 0.1)
    k = np.arange(21) * 0.1
    np.testing.assert_allclose(out[:, 0, 0], -8.0 + 10.0 * k, atol=1e-12)
    np.testing.assert_array_equal(out[:, 1:], cv[:, 1:])
    np.testing.assert_array_equal(out[:, :, 1], cv[:, :, 1])


@pytest.mark.parametrize("name", ["rpf", "erpf-basic", "erpf"])
def test_a_contact_from_behind_latches_no_emergency_brake(name: str) -> None:
    """A car whose footprint overlaps the ego's rear by 0.5 m (centre 4.5 m behind, 2 m/s
    faster): braking would only push the ego into it. No latch and no AEB; erpf's plan
    does not brake either (rpf's and erpf-basic's may: their field has no slope inside
    an overlap, so which way their plan goes is the multi-start's pick, not the latch)."""
    road = Road(0.0, 10.5, np.array([1.75, 5.25, 8.75]), 3.5)
    ctl = make_controller(name)
    cmd = ctl.step(make_obs(y=5.25, v=20.0, v_ref=20.0, y_ref=5.25, road=road,
                            nb=neighbours([[-4.5, 5.25]], [[22.0, 0.0]])))
    assert not ctl.aeb_latched
    assert cmd.status == "solved" and cmd.diagnostics["aeb"] == ""
    if name == "erpf":
        assert cmd.accel >= 0.0
