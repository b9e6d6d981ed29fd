"""RiskModel.evaluate: value/gradient/curvature against finite differences and the loop."""

from __future__ import annotations

import numpy as np
import pytest
from oracles.risk_loop import evaluate_loop

from erpf_sumo.risk import RiskModel, RiskParams

VARIANTS = [(True, True), (True, False), (False, True), (False, False)]


def _plan(rng: np.random.Generator, n: int, m: int):
    k = np.arange(n)
    ego = np.stack([3.0 * k + rng.normal(0, 2, n), 1.75 + rng.normal(0, 1.5, n)], axis=1)
    obs = np.stack(
        [
            np.array([25.0, 8.0, -12.0, 70.0])[None, :m]
            + 1.5 * k[:, None]
            + rng.normal(0, 2, (n, m)),
            np.array([1.75, 5.25, 1.75, 5.25])[None, :m] + rng.normal(0, 1, (n, m)),
        ],
        axis=2,
    )
    return ego, obs


@pytest.mark.parametrize(("hist", "ell"), VARIANTS)
def test_gradient_matches_central_differences(hist, ell, rng, make_snapshot):
    p = RiskParams()
    model = RiskModel(p, use_history=hist, use_ellipse=ell)
    snap = make_snapshot(model)
    ego, obs = _plan(rng, 12, 4)
    res = model.evaluate(snap, ego, obs)
    h = 1e-6
    num = np.zeros_like(ego)
    for k in range(ego.shape[0]):
        for j in range(2):
            e1, e2 = ego.copy(), ego.copy()
            e1[k, j] += h
            e2[k, j] -= h
            up, dn = model.evaluate(snap, e1, obs).value, model.evaluate(snap, e2, obs).value
            num[k, j] = (up - dn) / (2 * h)
    scale = np.maximum(np.abs(num), 1e-3)
    assert np.max(np.abs(res.grad - num) / scale) < 1e-5


@pytest.mark.parametrize(("hist", "ell"), VARIANTS)
def test_matches_python_loop_reference(hist, ell, rng, make_snapshot):
    p = RiskParams()
    model = RiskModel(p, use_history=hist, use_ellipse=ell)
    snap = make_snapshot(model)
    ego, obs = _plan(rng, 30, 4)
    res = model.evaluate(snap, ego, obs)
    ref = evaluate_loop(p, snap, ego, obs, use_history=hist, use_ellipse=ell)
    assert res.value == pytest.approx(ref.value, rel=1e-12)
    np.testing.assert_allclose(res.grad, ref.grad, rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(res.curv, ref.curv, rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(res.per_step, ref.per_step, rtol=1e-12)
    np.testing.assert_allclose(res.per_obstacle, ref.per_obstacle, rtol=1e-12)


def test_curvature_symmetric_psd(rng, make_snapshot):
    model = RiskModel(RiskParams())
    snap = make_snapshot(model)
    ego, obs = _plan(rng, 30, 4)
    curv = model.evaluate(snap, ego, obs).curv
    np.testing.assert_array_equal(curv, np.swapaxes(curv, 1, 2))
    assert np.linalg.eigvalsh(curv).min() >= -1e-12


# ------------------------------------------------------------------ property tests
from hypothesis import assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from erpf_sumo.risk.field import (  # noqa: E402
    adaptive_ef,
    ellipse_axes,
    evolution_factor,
    phi,
    time_to_collision,
    time_window_of_hazard,
)

coord = st.floats(-60.0, 60.0, allow_nan=False)
speed = st.floats(0.0, 45.0, allow_nan=False)


def _one_snapshot(model, ego_v, ox, oy, ovx, length=4.5, width=1.8):
    return model.snapshot(
        0.0, 0.0, 0.0, ego_v, 4.8, 1.8, ["o"], [ox], [oy], [ovx], [0.0], [length], [width]
    )


@settings(max_examples=150, deadline=None)
@given(
    hist=st.booleans(), ell=st.booleans(), centre=st.booleans(),
    ego_v=speed, ox=coord, oy=st.floats(-8, 8), ovx=speed,
    ex=coord, ey=st.floats(-8, 8), dbar_shift=st.floats(-6, 6),
)
def test_gradient_fd_random_points(hist, ell, centre, ego_v, ox, oy, ovx, ex, ey, dbar_shift):
    p = RiskParams(distance="centre" if centre else "footprint")
    model = RiskModel(p, use_history=hist, use_ellipse=ell)
    model.snapshot(-0.1, 0.0, 0.0, ego_v, 4.8, 1.8, ["o"], [ox + dbar_shift], [oy], [ovx],
                   [0.0], [4.5], [1.8])
    snap = model.snapshot(0.0, 0.0, 0.0, ego_v, 4.8, 1.8, ["o"], [ox], [oy], [ovx], [0.0],
                          [4.5], [1.8])
    ego = np.array([[ex, ey]])
    obs = np.array([[[ox + 3.0, oy]]])
    d = float(np.hypot(snap.scale[0] * (ex - ox - 3.0), ey - oy))
    # away from the kinks of phi (d = epsilon, d = d_safe) and the cone at d = 0
    assume(abs(d - p.epsilon) > 1e-3 and abs(d - p.d_safe) > 1e-3 and d > 1e-3)
    res = model.evaluate(snap, ego, obs)
    h = 1e-6
    for j in range(2):
        e1, e2 = ego.copy(), ego.copy()
        e1[0, j] += h
        e2[0, j] -= h
        num = (model.evaluate(snap, e1, obs).value - model.evaluate(snap, e2, obs).value) / (2 * h)
        assert abs(res.grad[0, j] - num) <= 1e-5 * max(abs(num), 1e-3)


@settings(max_examples=150, deadline=None)
@given(
    ego_v=speed, ovx=speed, ox=coord, oy=st.floats(-8, 8),
    ex=coord, ey=st.floats(-8, 8), coincident=st.booleans(),
)
def test_outputs_finite_and_curvature_psd(ego_v, ovx, ox, oy, ex, ey, coincident):
    model = RiskModel(RiskParams())
    snap = _one_snapshot(model, ego_v, ox, oy, ovx)
    if coincident:
        ex, ey = ox, oy
    res = model.evaluate(snap, np.array([[ex, ey]]), np.array([[[ox, oy]]]))
    for arr in (res.grad, res.curv, res.per_step, res.per_obstacle):
        assert np.all(np.isfinite(arr))
    assert np.isfinite(res.value) and res.value >= 0.0
    # bounded: RPF <= alpha (1 + lam) (1/eps - 1/d_safe), ellipse <= w exp(alpha_r)
    p = model.params
    bound = p.alpha * (1 + p.lam) * (1 / p.epsilon - 1 / p.d_safe) + p.w_ellipse * np.exp(p.alpha_r)
    assert res.value <= bound
    assert np.linalg.eigvalsh(res.curv).min() >= -1e-9 * max(1.0, np.abs(res.curv).max())
    for name in ("d", "dbar", "eta_now", "ttc", "twh", "ef", "a", "b", "erf", "risk"):
        assert np.all(np.isfinite(getattr(snap, name))), name


def test_degenerate_inputs_finite():
    """d = 0, coincident positions, equal speeds, zero speeds, zero-size footprints."""
    model = RiskModel(RiskParams())
    snap = model.snapshot(0.0, 5.0, 1.0, 0.0, 0.0, 0.0, ["a", "b"], [5.0, 5.0], [1.0, 1.0],
                          [0.0, 0.0], [0.0, 0.0], [0.0, 4.0], [0.0, 2.0])
    res = model.evaluate(snap, np.array([[5.0, 1.0]] * 3), np.full((3, 2, 2), [5.0, 1.0]))
    assert np.isfinite(res.value)
    assert np.all(np.isfinite(res.grad)) and np.all(np.isfinite(res.curv))
    np.testing.assert_array_equal(res.grad, 0.0)  # centre of a symmetric field
    assert np.all(snap.ttc == model.params.ttc_cap)


@settings(max_examples=60, deadline=None)
@given(r1=st.floats(0.0, 20.0), r2=st.floats(0.0, 20.0), d_end=st.floats(1.0, 30.0))
def test_eta_monotone_in_approach_rate(r1, r2, d_end):
    """A neighbour approaching faster (same final distance) gets a larger eta."""

    def eta_after(rate):
        model = RiskModel(RiskParams(distance="centre"))
        snap = None
        for k in range(10):
            x = d_end + rate * 0.1 * (9 - k)
            snap = model.snapshot(0.1 * k, 0.0, 0.0, 20.0, 4.8, 1.8, ["o"], [x], [0.0], [20.0],
                                  [0.0], [4.5], [1.8])
        return snap.eta_now[0]

    lo, hi = sorted((r1, r2))
    assert eta_after(hi) >= eta_after(lo)
    if hi - lo > 1.0:
        assert eta_after(hi) > eta_after(lo)


def test_snapshot_matches_field_functions(make_snapshot):
    p = RiskParams()
    model = RiskModel(p)
    snap = make_snapshot(model)
    gap = np.array([25.0, 8.0, -12.0, 70.0])
    vx = np.array([15.0, 28.0, 33.0, 20.0])
    length = np.array([4.5, 5.0, 4.0, 12.0])
    width = np.array([1.8, 1.9, 1.7, 2.5])
    np.testing.assert_allclose(snap.scale, (1.8 + width) / (5.0 + length))
    np.testing.assert_allclose(snap.ttc, time_to_collision(gap, 30.0, vx, cap=p.ttc_cap))
    np.testing.assert_allclose(snap.ttc[:3], [25 / 15, 8 / 2, 12 / 3])
    twh = time_window_of_hazard(gap, 30.0, vx, p)
    np.testing.assert_allclose(snap.twh, twh)
    a0, b0 = ellipse_axes(gap, 30.0, vx, twh, width, p, l_obs=length)
    np.testing.assert_allclose(snap.a_base, a0)
    np.testing.assert_allclose(snap.ef, adaptive_ef(snap.ttc, twh, p))
    np.testing.assert_allclose(snap.a, np.maximum(np.minimum(snap.ef * a0, p.a_cap), length / 2))
    np.testing.assert_allclose(snap.b, np.maximum(np.minimum(snap.ef * b0, p.b_cap), width / 2))
    np.testing.assert_allclose(snap.dbar, snap.d)  # first sight
    np.testing.assert_allclose(snap.eta_now, 1.5)  # the paper's 1 + lam/2 at d == dbar
    np.testing.assert_array_equal(snap.critical, snap.ef > 2.2)
    assert set(snap.diagnostics()) >= {"eta", "ef", "a", "b", "ttc", "twh", "risk"}


def test_rpf_variant_is_static_paper_field(make_snapshot):
    """use_history=False, use_ellipse=False: cost == alpha * phi(d) per obstacle and step."""
    p = RiskParams(distance="centre", d_safe=10.0, alpha=2.0)
    model = RiskModel(p, use_history=False, use_ellipse=False)
    snap = make_snapshot(model)
    np.testing.assert_array_equal(snap.eta_now, 1.0)
    ego = np.array([[0.0, 1.75], [3.0, 2.5]])
    obs = np.array([[[4.0, 1.75], [0.0, 5.25], [-12.0, 1.75], [70.0, 5.25]]] * 2)
    res = model.evaluate(snap, ego, obs)
    d = np.hypot(ego[:, None, 0] - obs[..., 0], ego[:, None, 1] - obs[..., 1])
    np.testing.assert_allclose(res.per_step, (2.0 * phi(d, p)).sum(axis=1), rtol=1e-14)
    np.testing.assert_allclose(res.per_obstacle, 2.0 * phi(d[0], p), rtol=1e-14)


def test_history_factor_in_cost(make_snapshot):
    """use_history=True, no ellipse: cost == alpha * eta(dbar, d) * phi(d) with dbar frozen."""
    p = RiskParams(distance="centre", d_safe=10.0)
    model = RiskModel(p, use_ellipse=False)
    make_snapshot(model, t=0.0)
    snap = make_snapshot(model, t=0.1)
    ego = np.array([[1.0, 2.0]])
    obs = np.array([[[4.0, 1.75], [3.0, 5.25], [-6.0, 1.75], [70.0, 5.25]]])
    d = np.hypot(ego[0, 0] - obs[0, :, 0], ego[0, 1] - obs[0, :, 1])
    expected = evolution_factor(snap.dbar, d, p) * phi(d, p)
    np.testing.assert_allclose(model.evaluate(snap, ego, obs).per_obstacle, expected, rtol=1e-14)


def test_radial_curvature_equals_second_derivative():
    """Where f'' > 0 the Gauss-Newton model is exact along the radial direction."""
    p = RiskParams(distance="centre")
    model = RiskModel(p, use_ellipse=False)
    snap = _one_snapshot(model, 20.0, 0.0, 0.0, 20.0)
    n = np.array([0.6, 0.8])
    obs = np.zeros((1, 1, 2))
    for r in (0.5, 1.3, 3.0):
        x = r * n
        res = model.evaluate(snap, x[None], obs)
        h = 1e-4
        fp = model.evaluate(snap, (x + h * n)[None], obs).value
        fm = model.evaluate(snap, (x - h * n)[None], obs).value
        f2 = (fp - 2 * res.value + fm) / h**2
        assert f2 > 0
        assert n @ res.curv[0] @ n == pytest.approx(f2, rel=1e-5)


def test_field_grid_matches_evaluate(make_snapshot):
    model = RiskModel(RiskParams())
    snap = make_snapshot(model)
    obs_now = np.array([[25.0, 1.75], [8.0, 5.25], [-12.0, 1.75], [70.0, 5.25]])
    X, Y = np.meshgrid(np.linspace(-20, 80, 7), np.linspace(0, 7, 5))
    F = model.field(snap, X, Y, obs_now)
    assert F.shape == X.shape
    pts = np.stack([X.ravel(), Y.ravel()], axis=1)
    res = model.evaluate(snap, pts, np.broadcast_to(obs_now, (pts.shape[0], 4, 2)))
    np.testing.assert_allclose(F.ravel(), res.per_step, rtol=1e-12)


def test_no_neighbours_and_shape_errors(make_snapshot):
    model = RiskModel(RiskParams())
    snap = model.snapshot(0.0, 0.0, 0.0, 10.0, 4.8, 1.8, [], [], [], [], [], [], [])
    res = model.evaluate(snap, np.zeros((5, 2)), np.zeros((5, 0, 2)))
    assert res.value == 0.0 and res.grad.shape == (5, 2) and res.curv.shape == (5, 2, 2)
    snap = make_snapshot(model)
    res = model.evaluate(snap, np.zeros((0, 2)), np.zeros((0, 4, 2)))  # empty horizon
    assert res.value == 0.0 and res.per_obstacle.shape == (4,) and res.curv.shape == (0, 2, 2)
    with pytest.raises(ValueError, match="obs_xy"):
        model.evaluate(snap, np.zeros((5, 2)), np.zeros((5, 3, 2)))
    with pytest.raises(ValueError, match="nb_y"):
        model.snapshot(0.2, 0, 0, 1, 1, 1, ["a"], [0.0], [0.0, 1.0], [0], [0], [1], [1])
    with pytest.raises(ValueError, match="ego_v"):
        model.snapshot(0.2, 0, 0, np.nan, 1, 1, ["a"], [0.0], [0.0], [0], [0], [1], [1])


def test_reset_clears_history(make_snapshot):
    model = RiskModel(RiskParams())
    make_snapshot(model, t=0.0)
    model.reset()
    assert len(model.history) == 0
    snap = make_snapshot(model, t=0.0)  # time may restart after reset
    np.testing.assert_allclose(snap.dbar, snap.d)


def test_evaluate_results_independent_of_later_calls(make_snapshot, rng):
    """Preallocated buffers must not leak into returned arrays."""
    model = RiskModel(RiskParams())
    snap = make_snapshot(model)
    ego, obs = _plan(rng, 8, 4)
    r1 = model.evaluate(snap, ego, obs)
    g1, c1, s1, o1 = r1.grad.copy(), r1.curv.copy(), r1.per_step.copy(), r1.per_obstacle.copy()
    model.evaluate(snap, ego + 3.0, obs)
    np.testing.assert_array_equal(r1.grad, g1)
    np.testing.assert_array_equal(r1.curv, c1)
    np.testing.assert_array_equal(r1.per_step, s1)
    np.testing.assert_array_equal(r1.per_obstacle, o1)


def test_static_variant_keeps_no_history(make_snapshot):
    model = RiskModel(RiskParams(), use_history=False)
    make_snapshot(model, t=0.0)
    snap = make_snapshot(model, t=0.1)
    assert len(model.history) == 0
    np.testing.assert_array_equal(snap.dbar, snap.d)


@pytest.mark.parametrize("m", [1, 6, 12])
@pytest.mark.parametrize(("hist", "ell"), VARIANTS)
def test_kernel_matches_loop_at_benchmark_sizes(m, hist, ell):
    """The benchmark's scene (N = 30, history built over 1 s) at 1, 6 and 12 obstacles: every
    output within 1e-12 of the loop, relative to the largest entry of that output."""
    from bench_risk import _scenario

    p = RiskParams()
    model = RiskModel(p, use_history=hist, use_ellipse=ell)
    snap, ego, obs = _scenario(model, m)
    res = model.evaluate(snap, ego, obs)
    ref = evaluate_loop(p, snap, ego, obs, use_history=hist, use_ellipse=ell)
    assert ref.value > 0.0
    assert res.value == pytest.approx(ref.value, rel=1e-12)
    for name in ("grad", "curv", "per_step", "per_obstacle"):
        got, want = getattr(res, name), getattr(ref, name)
        scale = float(np.abs(want).max())
        assert scale > 0.0 or name == "per_obstacle", name  # step 0 may be out of reach
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * scale, err_msg=name)
    np.testing.assert_array_equal(res.curv, np.swapaxes(res.curv, 1, 2))
