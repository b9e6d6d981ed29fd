"""Field functions: closed-form values at hand-computed points and property tests."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from erpf_sumo.risk import RiskParams
from erpf_sumo.risk.field import (
    adaptive_ef,
    ellipse_axes,
    ellipse_risk,
    ellipse_risk_factor,
    evolution_factor,
    phi,
    scaled_axes,
    sigmoid,
    time_to_collision,
    time_window_of_hazard,
)

P = RiskParams()  # d_safe 5, eps 0.1, lam 1, t_h 3, a_max 6, d_lat_max 1.75, t_react 0.5
finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)
nonneg = st.floats(min_value=0.0, max_value=1e6, allow_nan=False)


# ---------------------------------------------------------------- closed form
def test_phi_closed_form():
    np.testing.assert_allclose(
        phi([2.0, 0.05, 0.0, 0.1, 4.0, 5.0, 7.0], P),
        [0.5 - 0.2, 10 - 0.2, 10 - 0.2, 10 - 0.2, 0.25 - 0.2, 0.0, 0.0],
        rtol=1e-15,
    )


def test_eta_closed_form():
    np.testing.assert_allclose(
        evolution_factor([3.0, 8.0, 3.0], [3.0, 3.0, 8.0], P),
        [1.5, 1 + 1 / (1 + math.exp(-1)), 1 + 1 / (1 + math.e)],
        rtol=1e-15,
    )
    p2 = RiskParams(lam=2.0, d_safe=4.0)
    assert evolution_factor(6.0, 2.0, p2) == pytest.approx(1 + 2 / (1 + math.exp(-1)), rel=1e-15)


@pytest.mark.parametrize(
    ("gap", "v_ego", "v_obs", "expected"),
    [
        (40.0, 30.0, 20.0, 4.0),  # slower obstacle ahead
        (-20.0, 20.0, 30.0, 2.0),  # faster obstacle behind closes in
        (40.0, 20.0, 30.0, math.inf),  # opening gap ahead
        (-20.0, 30.0, 20.0, math.inf),  # slower obstacle behind: opening
        (40.0, 25.0, 25.0, math.inf),  # zero relative speed
        (0.0, 25.0, 25.0, math.inf),  # coincident, equal speeds
        (0.0, 30.0, 20.0, 0.0),  # side by side, different speeds
        (1e10, 1e-310, 0.0, math.inf),  # vanishing relative speed overflows to inf
    ],
)
def test_ttc_cases(gap, v_ego, v_obs, expected):
    assert time_to_collision(gap, v_ego, v_obs) == expected
    assert time_to_collision(gap, v_ego, v_obs, cap=100.0) == min(expected, 100.0)


def test_ttc_broadcasts():
    out = time_to_collision(np.array([[40.0], [-20.0]]), 30.0, np.array([20.0, 40.0]), cap=50.0)
    np.testing.assert_allclose(out, [[4.0, 50.0], [50.0, 2.0]])


@pytest.mark.parametrize(
    ("gap", "v_ego", "v_obs", "expected"),
    [
        (40.0, 30.0, 20.0, 0.5 + 10.0 / 6.0),  # closing 10 m/s: reaction + 10/a_max
        (-20.0, 20.0, 30.0, 0.5 + 10.0 / 6.0),  # faster car behind closes in
        (0.0, 30.0, 20.0, 0.5 + 10.0 / 6.0),  # side by side counts as closing
        (40.0, 20.0, 30.0, 0.5),  # opening: reaction time only
        (40.0, 25.0, 25.0, 0.5),  # equal speeds
        (50.0, 45.0, 15.0, 3.0),  # 0.5 + 30/6 = 5.5, capped at twh_max
    ],
)
def test_twh_closed_form(gap, v_ego, v_obs, expected):
    assert time_window_of_hazard(gap, v_ego, v_obs, P) == pytest.approx(expected, rel=1e-15)


def test_ellipse_axes_closed_form():
    # reach = 10*3 + 0.5*6*9 = 57 m; lateral min(10*1.5, 1.75) = 1.75
    a, b = ellipse_axes(40.0, 30.0, 20.0, 1.5, 1.8, P)
    assert a == 40.0
    assert b == pytest.approx(math.sqrt(0.9**2 + 1.75**2), rel=1e-15)
    a, _ = ellipse_axes(54.0, 30.0, 25.0, 1.5, 1.8, P)  # reach 5*3 + 27 = 42
    assert a == 42.0
    a, _ = ellipse_axes(-80.0, 30.0, 20.0, 1.5, 1.8, P)  # min(80, 57) then cap 50
    assert a == 50.0
    a, b = ellipse_axes(2.0, 25.5, 25.0, 2.0, 1.8, P, l_obs=5.0)  # floor l/2; lat 0.5*2
    assert a == 2.5
    assert b == pytest.approx(math.sqrt(0.81 + 1.0), rel=1e-15)
    _, b = ellipse_axes(10.0, 30.0, 20.0, 1.0, 30.0, P)  # very wide obstacle: b_cap
    assert b == 10.0
    a, b = ellipse_axes(0.0, 20.0, 20.0, 3.0, 0.0, P)  # degenerate: both floors
    assert (a, b) == (P.axis_min, P.axis_min)
    # without the d_lat_max clip the paper's grid point TTC=2 s, TWH=1 s gives a/b ~ 2
    wide = RiskParams(d_lat_max=100.0)
    a, b = ellipse_axes(10.0, 30.0, 25.0, 1.0, 1.8, wide)  # v_rel 5: gap 10 m, lat 5 m
    assert a / b == pytest.approx(10.0 / math.sqrt(0.81 + 25.0), rel=1e-12)
    assert 1.9 < a / b < 2.0
    a, b = ellipse_axes(20.0, 30.0, 20.0, 1.0, 1.8, wide)  # v_rel 10: b hits b_cap = 10
    assert (a, b) == (20.0, 10.0)


def test_adaptive_ef_closed_form():
    assert adaptive_ef(3.0, 1.5, P) == pytest.approx(1.75, rel=1e-15)  # both sigmoids 1/2
    s_w = 1 / (1 + math.exp(3.0))  # TWH = 0: (0 - 1.5)/0.5 = -3
    assert adaptive_ef(math.inf, 0.0, P) == pytest.approx(0.5 + 2.5 * 0.4 * s_w, rel=1e-14)
    s_t = 1 / (1 + math.exp(-4.0 / 3.0))  # TTC = 2: (3 - 2)/0.75
    s_w = 1 / (1 + math.exp(-2.0))  # TWH = 2.5
    expected = 0.5 + 2.5 * (0.6 * s_t + 0.4 * s_w)
    assert adaptive_ef(2.0, 2.5, P) == pytest.approx(expected, rel=1e-14)


def test_ef_threshold_and_boundary_meaning():
    """EF = 1 puts the ego on the ellipse (a = gap): safe cases shrink, threats grow."""
    def ef(gap, v_ego, v_obs):
        ttc = time_to_collision(gap, v_ego, v_obs, cap=P.ttc_cap)
        return adaptive_ef(ttc, time_window_of_hazard(gap, v_ego, v_obs, P), P)

    assert ef(20.0, 30.0, 20.0) > P.ef_threshold  # closing 10 m/s, TTC 2 s
    assert ef(50.0, 45.0, 15.0) > P.ef_threshold  # the paper's 45 vs 15 m/s, TTC 1.7 s
    assert ef(-20.0, 25.0, 35.0) > P.ef_threshold  # fast car from behind
    assert 1.0 < ef(40.0, 30.0, 20.0) < P.ef_threshold  # TTC 4 s: inside, not critical
    assert ef(15.0, 25.0, 25.0) < 1.0  # equal speeds: ellipse shrinks below the gap
    assert ef(15.0, 20.0, 25.0) < 1.0  # opening gap


def test_scaled_axes_caps_and_floor():
    a, b = scaled_axes([10.0, 40.0, 4.0], [2.0, 4.0, 1.0], [0.5, 2.0, 0.5], P,
                       a_floor=2.25, b_floor=0.9)
    np.testing.assert_allclose(a, [5.0, 50.0, 2.25])  # shrunk, capped, floored
    np.testing.assert_allclose(b, [1.0, 8.0, 0.9])
    a, b = scaled_axes(0.1, 9.0, 3.0, P)
    assert (a, b) == (P.axis_min, P.b_cap)


def test_erf_and_risk_closed_form():
    np.testing.assert_allclose(
        ellipse_risk_factor([3.0, 6.0, 0.0, -12.0], [4.0, 0.0, 0.0, 0.0], 6.0, 8.0),
        [math.sqrt(0.5), 1.0, 0.0, 2.0],
        rtol=1e-15,
    )
    np.testing.assert_allclose(
        ellipse_risk([0.0, 0.5, 1.0, 1.5, 3.0], P),
        [1.0, 1.0, 1.0, math.exp(-1.0), math.exp(-4.0)],
        rtol=1e-15,
    )


def test_sigmoid_no_overflow():
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        np.testing.assert_allclose(sigmoid([-1e308, -800.0, 0.0, 800.0]), [0, 0, 0.5, 1])


# ---------------------------------------------------------------- properties
@settings(max_examples=200, deadline=None)
@given(d=nonneg, dbar=nonneg)
def test_phi_eta_finite_bounded(d, dbar):
    f = phi(d, P)
    assert 0.0 <= f <= 1 / P.epsilon - 1 / P.d_safe
    e = evolution_factor(dbar, d, P)
    assert 1.0 <= e <= 1.0 + P.lam


@settings(max_examples=200, deadline=None)
@given(gap=finite, v_ego=finite, v_obs=finite, l2=nonneg, w=nonneg)
def test_ellipse_chain_finite_bounded(gap, v_ego, v_obs, l2, w):
    ttc = time_to_collision(gap, v_ego, v_obs, cap=P.ttc_cap)
    assert 0.0 <= ttc <= P.ttc_cap
    twh = time_window_of_hazard(gap, v_ego, v_obs, P)
    assert min(P.t_react, P.twh_max) <= twh <= P.twh_max
    a, b = ellipse_axes(gap, v_ego, v_obs, twh, w, P, l_obs=l2)
    assert P.axis_min <= a <= max(P.a_cap, l2 / 2) and P.axis_min <= b <= P.b_cap
    ef = adaptive_ef(ttc, twh, P)
    assert P.ef_min <= ef <= P.ef_min + P.ef_gain
    a_s, b_s = scaled_axes(a, b, ef, P, a_floor=l2 / 2, b_floor=w / 2)
    assert max(P.axis_min, l2 / 2) <= a_s <= max(P.a_cap, l2 / 2)
    assert max(P.axis_min, w / 2) <= b_s <= max(P.b_cap, w / 2)


@settings(max_examples=100, deadline=None)
@given(ttc1=nonneg, ttc2=nonneg, twh=st.floats(0, 10))
def test_ef_decreases_with_ttc(ttc1, ttc2, twh):
    lo, hi = sorted((ttc1, ttc2))
    assert adaptive_ef(lo, twh, P) >= adaptive_ef(hi, twh, P)


@settings(max_examples=200, deadline=None)
@given(dx=finite, dy=finite, a=st.floats(0.1, 100), b=st.floats(0.1, 100))
def test_erf_risk_bounded(dx, dy, a, b):
    e = ellipse_risk_factor(dx, dy, a, b)
    assert e >= 0.0 and np.isfinite(e)
    r = ellipse_risk(e, P)
    assert 0.0 <= r <= 1.0
    if e <= 1.0:
        assert r == 1.0
