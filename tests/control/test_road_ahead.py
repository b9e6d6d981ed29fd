"""Bounds that change along the road (``Road.ahead``): speed limits and lanes that end."""

from __future__ import annotations

import numpy as np
import pytest
from ctl_helpers import make_obs, neighbours
from hypothesis import given, settings
from hypothesis import strategies as st

from erpf_sumo.control import make_controller
from erpf_sumo.control.base import Road, RoadAhead
from erpf_sumo.control.mpc import FEAS_TOL

CONTROLLERS = ("mpc", "rpf", "cbf", "erpf-basic", "erpf")
LANES = np.array([1.75, 5.25, 8.75])


def test_rows_are_piecewise_constant_and_clipped() -> None:
    ahead = RoadAhead(np.array([0.0, 50.0, 80.0]), np.zeros(3), np.array([10.5, 7.0, 7.0]),
                      np.array([30.0, 20.0, 13.9]))
    y_min, y_max, v_max = ahead.at(np.array([-5.0, 0.0, 49.999, 50.0, 79.0, 80.0, 1e6]))
    np.testing.assert_array_equal(y_max, [10.5, 10.5, 10.5, 7.0, 7.0, 7.0, 7.0])
    np.testing.assert_array_equal(v_max, [30.0, 30.0, 30.0, 20.0, 20.0, 13.9, 13.9])
    np.testing.assert_array_equal(y_min, np.zeros(7))


@pytest.mark.parametrize("bad", [
    dict(x=np.array([0.0, 0.0])), dict(x=np.array([])), dict(v_max=np.array([1.0])),
])
def test_malformed_tables_are_refused(bad) -> None:
    kw = dict(x=np.array([0.0, 1.0]), y_min=np.zeros(2), y_max=np.ones(2),
              v_max=np.ones(2))
    kw.update(bad)
    if len(kw["x"]) != 2:
        kw["y_min"] = kw["y_max"] = kw["v_max"] = np.ones(len(kw["x"]))
    with pytest.raises(ValueError, match="RoadAhead"):
        RoadAhead(**kw)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_a_constant_table_changes_nothing(name) -> None:
    """A road whose table repeats the edges at the ego, with no limit below v_max, gives
    the same plans as the road without a table (the straight-road special case)."""
    nb = neighbours([[40.0, 1.75], [-20.0, 5.25]], [[22.0, 0.0], [30.0, 0.0]])
    flat = Road(0.0, 10.5, LANES, 3.5)
    table = Road(0.0, 10.5, LANES, 3.5, RoadAhead(np.array([-100.0, 0.0, 500.0]),
                                                 np.zeros(3), np.full(3, 10.5),
                                                 np.full(3, np.inf)))
    plans = []
    for road in (flat, table):
        ctrl = make_controller(name)
        cmds = [ctrl.step(make_obs(x=2.0 * k, y=1.75, v=28.0, road=road, v_ref=30.0,
                                   y_ref=1.75, nb=nb, t=0.1 * k)) for k in range(3)]
        plans.append(np.array([np.r_[c.accel, c.v_lat] for c in cmds]))
    np.testing.assert_allclose(plans[0], plans[1], rtol=0, atol=1e-12)


def _drive(name: str, road: Road, *, v0: float, y0: float, y_ref: float, v_ref: float,
           steps: int, nb_xy=None, nb_v=None, **overrides: str) -> np.ndarray:
    """Closed loop on the point-mass plant; rows (t, x, y, v)."""
    ctrl = make_controller(name, **overrides)
    x, y, v, dt = 0.0, y0, v0, 0.1
    out = []
    for k in range(steps):
        nb = None
        if nb_xy is not None:
            xy = np.asarray(nb_xy, float) + np.asarray(nb_v, float) * dt * k
            nb = neighbours(xy, nb_v)
        cmd = ctrl.step(make_obs(x=x, y=y, v=v, road=road, v_ref=v_ref, y_ref=y_ref, nb=nb,
                                 t=dt * k))
        x += v * dt + 0.5 * cmd.accel * dt**2
        v = max(v + cmd.accel * dt, 0.0)
        y += cmd.v_lat * dt
        out.append((dt * (k + 1), x, y, v))
    return np.array(out)


def _two_limits(name: str, **overrides: str) -> np.ndarray:
    """v_ref 30 m/s on a road limited to 25 m/s from x = 0 and to 13.9 m/s from x = 200 m:
    the closed loop's rows (t, x, y, v), checked to keep the limits (below)."""
    ahead = RoadAhead(np.array([0.0, 200.0]), np.zeros(2), np.full(2, 10.5),
                      np.array([25.0, 13.9]))
    road = Road(0.0, 10.5, LANES, 3.5, ahead)
    log = _drive(name, road, v0=24.0, y0=1.75, y_ref=1.75, v_ref=30.0, steps=120, **overrides)
    start = log[:, 1] - log[:, 3] * 0.1  # about where each step began
    bound = ahead.speed_bound(start, 1.5)
    # within 0.1 m/s of the envelope: the step-change bound (da_max) makes the braking lag
    # it by a few hundredths where it bends (RiskMPC.reachable relaxes the bound only where
    # it is out of reach)
    assert np.max(log[:, 3] - bound) <= 0.1
    limit = np.where(log[:, 1] >= 200.0, 13.9, 25.0)
    assert np.max(log[:, 3] - limit) <= 0.15
    assert np.max(log[log[:, 1] >= 205.0, 3]) <= 13.9 + FEAS_TOL
    assert log[-1, 1] > 205.0  # it got there
    assert log[:, 3].max() > 24.4  # it sped up towards the first limit before slowing
    return log


@pytest.mark.parametrize("name", CONTROLLERS)
def test_the_speed_limit_ahead_is_kept(name) -> None:
    """The ego never drives above the limit of the road under it, and is at 13.9 m/s where
    that limit starts: the bound falls before it at ``limit_decel`` (1.5 m/s^2), from 40 m
    beyond the horizon's reach, so a step that ends just past x = 120 m may be above the
    lower limit by what that deceleration sheds over one step's travel (0.15 m/s here)."""
    _two_limits(name)


@pytest.mark.parametrize("name", ["mpc", "cbf", "erpf"])
def test_a_strong_speed_weight_does_not_hold_the_ego_above_a_falling_bound(name) -> None:
    """The same road with q_v = 0.5 (10x the default pull to v_ref): the plan rides the
    falling bound, and a step that ends a little above it must not leave the ego there. The
    bound is relaxed only where the true one is out of reach from the previous
    acceleration; a relaxation that restarts from zero acceleration at every step allowed
    just 0.5 m/s^2 of braking and ended 6.6 m/s above the 13.9 m/s limit."""
    log = _two_limits(name, q_v="0.5")
    assert log[-1, 3] == pytest.approx(13.9, abs=0.1)  # and drives on at the limit


@pytest.mark.parametrize("name", CONTROLLERS)
def test_a_lane_that_ends_ahead_is_left_before_it_ends(name) -> None:
    """The left lane (centre 8.75 m) ends at x = 150 m; the ego, in it at 20 m/s with the
    reference still in it (the lane policy would have moved it: the bound is the safety
    net), is inside the two lanes that remain from x = 150 m on."""
    ahead = RoadAhead(np.array([0.0, 150.0]), np.zeros(2), np.array([10.5, 7.0]),
                      np.full(2, np.inf))
    road = Road(0.0, 10.5, LANES, 3.5, ahead)
    log = _drive(name, road, v0=20.0, y0=8.75, y_ref=8.75, v_ref=20.0, steps=90)
    half = 0.5 * 1.8
    # the plan bounds y at its own steps, 2 m apart here, and the step at the lane's end
    # may fall just before it: the ego is within 0.2 m of the edge where the lane ends
    # and inside it four steps later
    at_end = (log[:, 1] >= 150.0) & (log[:, 1] < 158.0)
    assert np.max(log[at_end, 2] + half) <= 7.0 + 0.2
    past = log[:, 1] >= 158.0
    assert past.any()
    assert np.max(log[past, 2] + half) <= 7.0 + FEAS_TOL


def test_speed_bound_equals_the_minimum_over_every_knot_ahead() -> None:
    """The suffix-argmin evaluation against the plain minimum over all knots ahead, on
    random tables (limits of +inf included) and queries before, between and after knots."""
    rng = np.random.default_rng(0)
    for _ in range(100):
        k = int(rng.integers(1, 40))
        x = np.sort(rng.choice(np.arange(-100.0, 3000.0), k, replace=False))
        v = rng.uniform(5.0, 50.0, k)
        v[rng.random(k) < 0.2] = np.inf
        ahead = RoadAhead(x, np.zeros(k), np.ones(k), v)
        q, decel = rng.uniform(-200.0, 3200.0, (4, 30)), float(rng.uniform(0.5, 3.0))
        flat = q.ravel()
        room = np.where(x[None, :] > flat[:, None], x[None, :] - flat[:, None], np.inf)
        brute = np.minimum(v[ahead.rows(flat)], np.sqrt(v[None, :] ** 2 + 2 * decel * room)
                           .min(axis=1)).reshape(q.shape)
        np.testing.assert_allclose(ahead.speed_bound(q, decel), brute, rtol=0, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(st.floats(0.5, 35.0), st.floats(-6.0, 3.0), st.floats(0.0, 1.0))
def test_the_relaxed_speed_bound_is_within_reach_of_the_qp(v0, a_prev, frac) -> None:
    """A speed bound far below the ego (``frac`` of its speed, falling to it at once) is
    relaxed to one the QP can meet: the fastest braking its backed-off bounds allow (a
    ramp from ``a_prev`` at da_max - bound_backoff per step, to a_min + bound_backoff)
    stays at least bound_backoff below the relaxed bound at every step, also from a
    positive acceleration (where braking gains speed first); and the relaxation never
    lifts it above the speed of the ramp from ``a_prev`` down to a = 0 (bound_backoff
    margins aside): an ego is not let speed up past a falling bound."""
    ctrl = make_controller("mpc")
    p = ctrl.params
    s0 = np.array([0.0, 1.75, v0])
    cap = np.full(p.N, frac * v0)
    v_hi = ctrl.reachable(s0, 0.0, 10.5, cap, None, a_prev)[2]
    bo = p.bound_backoff
    a = np.maximum(p.a_min + bo, a_prev - (p.da_max - bo) * np.arange(1, p.N + 1))
    v_fast = v0 + p.dt * np.cumsum(a)
    assert np.all(v_fast <= v_hi - bo + 1e-12)
    assert np.all(v_hi >= cap)
    v_top = v0 + p.dt * np.cumsum(np.maximum(a_prev - p.da_max * np.arange(1, p.N + 1), 0.0))
    assert np.all(v_hi <= np.maximum(cap, v_top + 0.05))
