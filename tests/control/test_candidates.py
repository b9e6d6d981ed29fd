"""The multi-start's candidates keep the step-change bounds from the previous input and
come to rest without breaking them, so the floor's ranking compares plans the SQP can start
from."""

from __future__ import annotations

import numpy as np
import pytest
from ctl_helpers import make_obs, neighbours
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from erpf_sumo.control import make_controller
from erpf_sumo.control.base import Road
from erpf_sumo.control.model import brake_ramps, slew_limit

THREE = Road(0.0, 10.5, np.array([1.75, 5.25, 8.75]), 3.5)


def slew_reference(u: np.ndarray, u_prev: float, d: float) -> np.ndarray:
    """The definition, step by step."""
    out = u.copy()
    for r in range(out.shape[0]):
        prev = u_prev
        for k in range(out.shape[1]):
            out[r, k] = min(max(out[r, k], prev - d), prev + d)
            prev = out[r, k]
    return out


def test_slew_limit_closed_form() -> None:
    u = np.array([[1.0, 1.0, 1.0, 1.0, 1.0],     # a jump of 1 from 0: 0.3, 0.6, 0.9, 1, 1
                  [0.2, 0.4, 0.6, 0.4, 0.2],     # within reach all along: unchanged
                  [0.0, 0.0, -1.0, -1.0, 0.0]])  # a late jump down and back
    out = slew_limit(u.copy(), 0.0, 0.3)
    np.testing.assert_allclose(out, [[0.3, 0.6, 0.9, 1.0, 1.0],
                                     [0.2, 0.4, 0.6, 0.4, 0.2],
                                     [0.0, 0.0, -0.3, -0.6, -0.3]], atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(arrays(float, st.tuples(st.integers(1, 6), st.integers(1, 30)),
              elements=st.floats(-3.0, 3.0)),
       st.floats(-3.0, 3.0), st.floats(0.01, 1.0))
def test_slew_limit_is_the_step_by_step_definition(u, u_prev, d) -> None:
    out = slew_limit(u.copy(), u_prev, d)
    np.testing.assert_array_equal(out, slew_reference(u, u_prev, d))
    steps = np.diff(np.column_stack([np.full(u.shape[0], u_prev), out]), axis=1)
    assert np.abs(steps).max() <= d + 1e-12


def test_every_candidate_starts_within_the_step_change_of_the_applied_input() -> None:
    """Moving right at about 0.8 m/s and asked for the left lane: the lane change's smooth
    start (v_y from 0) would jump 0.8 m/s in one step; it ramps at dvy_max instead."""
    c = make_controller("erpf")
    nb = neighbours([[60.0, 8.75]], [[10.0, 0.0]])
    y = 5.25
    for k in range(4):
        cmd = c.step(make_obs(x=1.0 * k, y=y, v=10.0, road=THREE, v_ref=10.0, y_ref=1.75,
                              nb=nb, t=0.1 * k))
        y += 0.1 * cmd.v_lat
    prob = c.prepare(make_obs(x=4.0, y=y, v=10.0, road=THREE, v_ref=10.0, y_ref=8.75, nb=nb,
                              t=0.4))
    prob.U_init = prob.U_shift  # the candidates around the shifted plan, as the step built them
    vy = c.candidates(prob, THREE.lane_centres)[:, :, 1]
    d, vy_prev = c.params.dvy_max, float(prob.u_prev[1])
    assert vy_prev < -0.7
    steps = np.diff(np.column_stack([np.full(vy.shape[0], vy_prev), vy]), axis=1)
    assert np.abs(steps).max() <= d + 1e-12
    # the candidates that change lane start at the bound, not at 0
    assert vy[:, 0].max() == pytest.approx(vy_prev + d, abs=1e-12)


def speeds(v0: float, a: np.ndarray, dt: float) -> np.ndarray:
    return v0 + dt * np.cumsum(a, axis=-1)


def test_brake_ramps_closed_form() -> None:
    """dt 0.1 s, da 1 m/s^2 per step. From -5 m/s^2 towards -3: up at the bound (not a jump
    of 2). From 0 towards -6 at 20 m/s: down to -6 in six steps and no stop within 3 s."""
    up, down = brake_ramps(20.0, -5.0, np.array([-3.0]), 30, 0.1, 1.0)[0], \
        brake_ramps(20.0, 0.0, np.array([-6.0]), 30, 0.1, 1.0)[0]
    np.testing.assert_allclose(up[:4], [-4.0, -3.0, -3.0, -3.0], atol=1e-12)
    np.testing.assert_allclose(down[:7], [-1, -2, -3, -4, -5, -6, -6], atol=1e-12)
    np.testing.assert_allclose(down[6:], -6.0, atol=1e-12)


def test_brake_ramps_come_to_rest_within_the_step_change_bound() -> None:
    """At 5 m/s from a = 0 towards -6: holding -6 would stop in 0.83 s and then jump to 0.
    The ramp instead raises a to 0 at 1 m/s^2 per step and ends at rest with a = 0; the
    speed lost on the way up from -6 is 0.1 (5 + 4 + 3 + 2 + 1) = 1.5 m/s."""
    a = brake_ramps(5.0, 0.0, np.array([-6.0]), 30, 0.1, 1.0)[0]
    v = speeds(5.0, a, 0.1)
    assert np.abs(np.diff(np.concatenate([[0.0], a]))).max() <= 1.0 + 1e-12
    assert v.min() >= -1e-9
    assert v[-1] == pytest.approx(0.0, abs=1e-9)
    assert a[-1] == pytest.approx(0.0, abs=1e-12)
    # -6 is held while the ramp up still fits: at 1.7 m/s (after eight steps) the next a
    # solves 0.1 (6 a + 15) = -1.7, a = -16/3, and rises by 1 per step from there
    np.testing.assert_allclose(a[:14], [-1, -2, -3, -4, -5, -6, -6, -6, -16 / 3, -13 / 3,
                                        -10 / 3, -7 / 3, -4 / 3, -1 / 3], atol=1e-9)


@settings(max_examples=300, deadline=None)
@given(st.floats(0.0, 40.0), st.floats(-6.0, 3.0), st.floats(-8.0, 0.0),
       st.floats(0.2, 3.0))
def test_brake_ramps_keep_their_bounds(v0, a0, target, da) -> None:
    a = brake_ramps(v0, a0, np.array([target]), 30, 0.1, da)[0]
    steps = np.diff(np.concatenate([[a0], a]))
    v = speeds(v0, a, 0.1)
    # a start too fast to stop from (a0 far below 0 at a low speed) cannot keep v >= 0
    stoppable = v0 + 0.1 * (a0 + float(np.sum(np.minimum(a0 + da * np.arange(1, 40), 0.0)))) \
        >= 0.0
    assert np.abs(steps).max() <= da + 1e-9
    assert a.min() >= min(a0, target) - 1e-12
    if stoppable:
        assert v.min() >= -1e-9
