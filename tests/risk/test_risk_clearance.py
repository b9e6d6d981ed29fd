"""The "clearance" distance metric: the gap between the two footprints, headway-stretched.

d = sqrt((s gx)^2 + gy^2), gx = max(|dx| - (L_ego + L_i)/2, 0), gy = max(|dy| - (W_ego +
W_i)/2, 0), s = d_safe/(d_safe + headway v_f), v_f = max(speed of the follower, 0).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from oracles.risk_loop import evaluate_loop

from erpf_sumo.risk import RiskModel, RiskParams
from erpf_sumo.risk.field import phi

VARIANTS = [(True, True), (True, False), (False, True), (False, False)]


def _snap(model, ego_v, nb_x, nb_y, nb_vx, nb_len, nb_wid, *, t=0.0, ego_len=5.0, ego_wid=2.0):
    """Snapshot of an ego at the origin against obstacles given as lists."""
    m = len(nb_x)
    return model.snapshot(
        t, 0.0, 0.0, ego_v, ego_len, ego_wid, [f"o{i}" for i in range(m)],
        np.asarray(nb_x, float), np.asarray(nb_y, float), np.asarray(nb_vx, float),
        np.zeros(m), np.asarray(nb_len, float), np.asarray(nb_wid, float),
    )


def _rpf_cost(p, ego_v, ox, oy, ovx, length=5.0, width=2.0):
    """alpha * phi of one obstacle for an ego at the origin (static RPF, no ellipse)."""
    model = RiskModel(p, use_history=False, use_ellipse=False)
    snap = _snap(model, ego_v, [ox], [oy], [ovx], [length], [width])
    res = model.evaluate(snap, np.zeros((1, 2)), np.array([[[ox, oy]]]))
    return float(res.value), snap


# ------------------------------------------------------------------ 1. closed form
def test_snapshot_distance_closed_form():
    p = RiskParams(distance="clearance", d_safe=2.5, headway=0.5)
    model = RiskModel(p)
    # obstacles: ahead, behind, beside, overlapping, just short of bumper contact behind
    snap = _snap(model, 20.0,
                 [12.0, -12.0, 3.0, 2.0, -4.99],
                 [3.5, 3.5, -3.5, 1.0, 0.0],
                 [15.0, 10.0, 20.0, 20.0, 30.0],
                 [5.0] * 5, [2.0] * 5)
    np.testing.assert_array_equal(snap.half_x, 5.0)
    np.testing.assert_array_equal(snap.half_y, 2.0)
    assert snap.shrinks is True
    # ahead: gx = 12 - 5 = 7, gy = 3.5 - 2 = 1.5, follower = ego (20 m/s): s = 2.5/12.5
    s_ahead = 2.5 / (2.5 + 0.5 * 20.0)
    assert snap.scale[0] == pytest.approx(0.2, rel=1e-15)
    assert snap.d[0] == pytest.approx(math.hypot(s_ahead * 7.0, 1.5), rel=1e-14)
    assert snap.d[0] == pytest.approx(2.0518284528683193, rel=1e-14)
    # behind: the follower is the obstacle (10 m/s): s = 2.5/7.5
    assert snap.scale[1] == pytest.approx(1.0 / 3.0, rel=1e-15)
    assert snap.d[1] == pytest.approx(math.hypot(7.0 / 3.0, 1.5), rel=1e-14)
    # beside (|dx| = 3 < 5): d is the side clearance exactly
    assert snap.d[2] == 1.5
    # overlapping boxes: d = 0
    assert snap.d[3] == 0.0
    # just inside bumper contact from behind (|dx| = 4.99 < 5), same lane: overlap
    assert snap.d[4] == 0.0
    assert snap.scale[4] == pytest.approx(2.5 / (2.5 + 0.5 * 30.0), rel=1e-15)


def test_follower_speed_clipped_and_zero_headway():
    # negative follower speed is clipped to 0: s = 1 (obstacle ahead: the ego follows)
    p = RiskParams(distance="clearance", d_safe=2.5, headway=0.5)
    snap = _snap(RiskModel(p), -4.0, [12.0, -12.0], [0.0, 0.0], [15.0, -3.0], [5.0] * 2, [2.0] * 2)
    assert snap.scale[0] == 1.0  # ego behind, v_ego = -4 -> 0
    assert snap.scale[1] == 1.0  # obstacle behind, vx = -3 -> 0
    np.testing.assert_array_equal(snap.d, 7.0)
    # headway = 0: s = 1 at any speed, d is the plain rounded-rectangle distance
    p0 = RiskParams(distance="clearance", d_safe=2.5)
    assert p0.headway == 0.0
    snap0 = _snap(RiskModel(p0), 30.0, [12.0, -9.0], [3.5, -5.0], [15.0, 40.0],
                  [5.0, 4.0], [2.0, 1.8])
    np.testing.assert_array_equal(snap0.scale, 1.0)
    np.testing.assert_allclose(snap0.d, [math.hypot(7.0, 1.5), math.hypot(4.5, 3.1)],
                               rtol=1e-14)
    # the obstacle exactly alongside (gap 0) counts as ahead: the ego's speed is used
    snap1 = _snap(RiskModel(p), 20.0, [0.0], [3.5], [5.0], [5.0], [2.0])
    assert snap1.scale[0] == pytest.approx(0.2, rel=1e-15)


def test_evaluate_uses_the_snapshot_distance():
    """Cost at step 0 with the snapshot geometry is alpha * phi(snap.d) (static RPF)."""
    p = RiskParams(distance="clearance", d_safe=2.5, headway=0.5, alpha=1.5)
    model = RiskModel(p, use_history=False, use_ellipse=False)
    nb_x = np.array([12.0, -12.0, 3.0, 2.0, 6.0, -5.5])
    nb_y = np.array([3.5, 3.5, -3.5, 1.0, 2.2, -2.1])
    snap = _snap(model, 20.0, nb_x, nb_y, [15.0, 10.0, 20.0, 20.0, 18.0, 25.0],
                 [5.0] * 6, [2.0] * 6)
    obs = np.stack([nb_x, nb_y], axis=1)[None]
    res = model.evaluate(snap, np.zeros((1, 2)), obs)
    np.testing.assert_allclose(res.per_obstacle, 1.5 * phi(snap.d, p), rtol=1e-13)
    # overlapping: phi is at its cap 1/epsilon - 1/d_safe
    assert res.per_obstacle[3] == pytest.approx(1.5 * (1 / 0.1 - 1 / 2.5), rel=1e-14)
    # the corner cases (6, 2.2) and (-5.5, -2.1): tiny gaps in both directions
    assert snap.d[4] == pytest.approx(math.hypot(0.2 * 1.0, 0.2), rel=1e-14)
    assert snap.d[5] == pytest.approx(math.hypot(2.5 / 15.0 * 0.5, 0.1), rel=1e-14)


# ------------------------------------------------------------------ random layouts
def _layout(rng, n, m, half_x, half_y):
    """Obstacle paths and an ego path whose step k sits near obstacle k % m, in one of
    five regions of the footprint gap: overlap, x-band, y-band, corner, far."""
    k = np.arange(n)
    base = np.stack([rng.uniform(-30, 30, m), rng.choice([-3.5, 0.0, 3.5], m)], axis=1)
    obs = base[None] + np.stack([1.5 * k[:, None] + rng.normal(0, 0.5, (n, m)),
                                 rng.normal(0, 0.3, (n, m))], axis=2)
    ego = np.empty((n, 2))
    regions = np.empty(n, dtype=int)
    for j in range(n):
        i = j % m
        hx, hy = half_x[i], half_y[i]
        r = rng.integers(5)
        sx, sy = rng.choice([-1.0, 1.0], 2)
        if r == 0:  # overlap
            off = (rng.uniform(-0.95, 0.95) * hx, rng.uniform(-0.95, 0.95) * hy)
        elif r == 1:  # beside: inside the x band, clear laterally
            off = (rng.uniform(-0.95, 0.95) * hx, sy * (hy + rng.uniform(0.02, 3.0)))
        elif r == 2:  # ahead/behind: inside the y band, clear longitudinally
            off = (sx * (hx + rng.uniform(0.02, 10.0)), rng.uniform(-0.95, 0.95) * hy)
        elif r == 3:  # corner
            off = (sx * (hx + rng.uniform(0.02, 6.0)), sy * (hy + rng.uniform(0.02, 2.0)))
        else:  # anywhere
            off = (rng.uniform(-40, 40), rng.uniform(-8, 8))
        ego[j] = obs[j, i] + off
        regions[j] = r
    return ego, obs, regions


def _clearance_model(hist, ell, rng, m, *, d_safe=3.0, headway=0.8):
    p = RiskParams(distance="clearance", d_safe=d_safe, headway=headway)
    model = RiskModel(p, use_history=hist, use_ellipse=ell)
    x = rng.uniform(-25, 25, m)
    y = rng.choice([-3.5, 0.0, 3.5], m) + rng.normal(0, 0.2, m)
    vx = rng.uniform(-2.0, 35.0, m)  # includes negative speeds (clipped in s)
    length = rng.uniform(3.5, 16.0, m)
    width = rng.uniform(1.6, 2.6, m)
    ego_v = 25.0
    # a previous sample with other positions, so that dbar != d under history
    _snap(model, ego_v, x + rng.normal(0, 3, m), y + rng.uniform(0.5, 1.5, m), vx, length,
          width, t=-0.1, ego_len=4.8, ego_wid=1.9)
    snap = _snap(model, ego_v, x, y, vx, length, width, t=0.0, ego_len=4.8, ego_wid=1.9)
    np.testing.assert_allclose(snap.half_x, 0.5 * (4.8 + length))
    np.testing.assert_allclose(snap.half_y, 0.5 * (1.9 + width))
    return p, model, snap


def _rpf_offsets(snap, ego, obs):
    dx = ego[:, None, 0] - obs[..., 0]
    dy = ego[:, None, 1] - obs[..., 1]
    gx = np.maximum(np.abs(dx) - snap.half_x, 0.0)
    gy = np.maximum(np.abs(dy) - snap.half_y, 0.0)
    return dx, dy, gx, gy, np.hypot(snap.scale * gx, gy)


# ------------------------------------------------------------------ 2. kernel == loop
@pytest.mark.parametrize(("hist", "ell"), VARIANTS)
@pytest.mark.parametrize(("n", "m", "seed"), [(1, 1, 1), (7, 3, 2), (30, 6, 3), (40, 11, 4)])
def test_kernel_matches_loop_reference(hist, ell, n, m, seed):
    rng = np.random.default_rng(seed)
    p, model, snap = _clearance_model(hist, ell, rng, m)
    assert snap.shrinks
    if hist:
        assert np.any(snap.dbar != snap.d)
    ego, obs, regions = _layout(rng, n, m, snap.half_x, snap.half_y)
    res = model.evaluate(snap, ego, obs)
    ref = evaluate_loop(p, snap, ego, obs, use_history=hist, use_ellipse=ell)
    assert res.value == pytest.approx(ref.value, rel=1e-12)
    np.testing.assert_allclose(res.grad, ref.grad, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res.curv, ref.curv, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res.per_step, ref.per_step, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(res.per_obstacle, ref.per_obstacle, rtol=1e-12, atol=1e-14)
    np.testing.assert_array_equal(res.curv, np.swapaxes(res.curv, 1, 2))
    assert np.linalg.eigvalsh(res.curv).min() >= -1e-9 * max(1.0, np.abs(res.curv).max())


def test_kernel_loop_layouts_cover_every_region():
    """The random layouts above really exercise the bands, overlaps and the active RPF."""
    rng = np.random.default_rng(3)
    p, model, snap = _clearance_model(True, True, rng, 6)
    ego, obs, regions = _layout(rng, 30, 6, snap.half_x, snap.half_y)
    assert set(regions.tolist()) == {0, 1, 2, 3, 4}
    dx, dy, gx, gy, d = _rpf_offsets(snap, ego, obs)
    own = d[np.arange(30), np.arange(30) % 6]
    assert np.any(own == 0.0)  # overlapping footprints
    assert np.any((gx == 0) & (gy > 0)) and np.any((gy == 0) & (gx > 0))  # both bands
    assert np.any((own > 0) & (own < p.d_safe))  # active RPF outside the footprint
    res = model.evaluate(snap, ego, obs)
    ref = evaluate_loop(p, snap, ego, obs)
    # the ellipse term keeps every step's cost > 0
    assert np.all(res.per_step > 0) and np.isfinite(res.value)
    np.testing.assert_allclose(res.per_step, ref.per_step, rtol=1e-12)


def test_overlap_rpf_is_flat_and_ellipse_pushes_out():
    """Inside the overlap the RPF is constant (no gradient); the ellipse term pushes out."""
    p = RiskParams(distance="clearance", d_safe=2.5, headway=0.5)
    obs = np.array([[[0.0, 0.0]]])
    for hist in (False, True):
        rpf = RiskModel(p, use_history=hist, use_ellipse=False)
        snap = _snap(rpf, 20.0, [0.0], [0.0], [15.0], [5.0], [2.0])
        ego = np.array([[1.5, 0.4]])  # |dx| < 5, |dy| < 2: overlapping footprints
        res = rpf.evaluate(snap, ego, obs)
        np.testing.assert_array_equal(res.grad, 0.0)
        np.testing.assert_array_equal(res.curv, 0.0)
        ref = evaluate_loop(p, snap, ego, obs, use_history=hist, use_ellipse=False)
        np.testing.assert_array_equal(ref.grad, 0.0)
        assert res.value == pytest.approx(ref.value, rel=1e-14)
        erpf = RiskModel(p, use_history=hist, use_ellipse=True)
        snap = _snap(erpf, 20.0, [0.0], [0.0], [15.0], [5.0], [2.0])
        g = erpf.evaluate(snap, ego, obs).grad[0]
        # descent direction -g points away from the obstacle centre in both components
        assert g[0] < 0 and g[1] < 0  # cost increases towards the centre (dx, dy > 0)


# ------------------------------------------------------------------ 3. gradient vs FD
@pytest.mark.parametrize(("hist", "ell"), VARIANTS)
def test_gradient_matches_central_differences(hist, ell):
    rng = np.random.default_rng(2024)
    p, model, snap = _clearance_model(hist, ell, rng, 5)
    ego, obs, regions = _layout(rng, 200, 5, snap.half_x, snap.half_y)
    dx, dy, gx, gy, d = _rpf_offsets(snap, ego, obs)
    margin = 1e-3
    ok = (
        np.all(np.abs(np.abs(dx) - snap.half_x) > margin, axis=1)
        & np.all(np.abs(np.abs(dy) - snap.half_y) > margin, axis=1)
        & np.all(np.abs(d - p.d_safe) > margin, axis=1)
        & np.all(np.abs(d - p.epsilon) > margin, axis=1)
    )
    ego, obs, regions, d = ego[ok], obs[ok], regions[ok], d[ok]
    own = d[np.arange(len(d)), np.arange(len(d)) % 5]
    assert len(ego) > 150 and set(regions.tolist()) == {0, 1, 2, 3, 4}
    assert np.sum((own > 0) & (own < p.d_safe)) > 20  # many points on the active RPF
    res = model.evaluate(snap, ego, obs)
    h = 1e-6
    num = np.zeros_like(ego)
    for j in range(2):
        for k in range(ego.shape[0]):
            e1, e2 = ego[k : k + 1].copy(), ego[k : k + 1].copy()
            e1[0, j] += h
            e2[0, j] -= h
            up = model.evaluate(snap, e1, obs[k : k + 1]).value
            dn = model.evaluate(snap, e2, obs[k : k + 1]).value
            num[k, j] = (up - dn) / (2 * h)
    scale = np.maximum(np.abs(num), 1e-3)
    assert np.max(np.abs(res.grad - num) / scale) < 1e-5
    assert np.max(np.abs(res.grad)) > 0.1  # not a trivially flat field


def test_curvature_exact_across_the_band():
    """Beside an obstacle (|dx| < half_x) the RPF depends on dy alone: curv = f''(d) e_y e_y^T."""
    p = RiskParams(distance="clearance", d_safe=2.5, headway=0.5)
    model = RiskModel(p, use_history=False, use_ellipse=False)
    snap = _snap(model, 20.0, [0.0], [0.0], [20.0], [5.0], [2.0])
    obs = np.zeros((1, 1, 2))
    for x, y in ((1.0, 2.3), (-4.0, -3.1), (0.0, 4.2)):  # side gaps 0.3, 1.1, 2.2
        pt = np.array([[x, y]])
        res = model.evaluate(snap, pt, obs)
        gap = abs(y) - 2.0
        assert res.value == pytest.approx(1 / gap - 1 / 2.5, rel=1e-13)
        assert res.grad[0, 0] == 0.0
        assert res.grad[0, 1] == pytest.approx(-math.copysign(1 / gap**2, y), rel=1e-13)
        np.testing.assert_allclose(res.curv[0], [[0.0, 0.0], [0.0, 2 / gap**3]], rtol=1e-13)
        h = 1e-4
        fp = model.evaluate(snap, pt + [[0.0, h]], obs).value
        fm = model.evaluate(snap, pt - [[0.0, h]], obs).value
        assert res.curv[0, 1, 1] == pytest.approx((fp - 2 * res.value + fm) / h**2, rel=1e-5)


# ------------------------------------------------------------------ 4. field == evaluate
@pytest.mark.parametrize(("hist", "ell"), VARIANTS)
def test_field_matches_evaluate(hist, ell):
    rng = np.random.default_rng(77)
    p, model, snap = _clearance_model(hist, ell, rng, 4)
    obs_now = np.stack([rng.uniform(-20, 20, 4), rng.choice([-3.5, 0.0, 3.5], 4)], axis=1)
    X, Y = np.meshgrid(np.linspace(-35, 35, 57), np.linspace(-6, 6, 31))
    F = model.field(snap, X, Y, obs_now)
    assert F.shape == X.shape
    pts = np.stack([X.ravel(), Y.ravel()], axis=1)
    obs = np.broadcast_to(obs_now, (pts.shape[0], 4, 2))
    res = model.evaluate(snap, pts, obs)
    np.testing.assert_allclose(F.ravel(), res.per_step, rtol=1e-12, atol=1e-14)
    # the grid covers overlaps, bands and the active ring
    _, _, gx, gy, d = _rpf_offsets(snap, pts, obs)
    assert np.any(d == 0) and np.any((gx == 0) & (gy > 0)) and np.any((gy == 0) & (gx > 0))
    assert np.any((d > 0) & (d < p.d_safe))


# ------------------------------------------------------------------ 5. what it is for
def test_adjacent_lane_car_is_free_under_clearance_but_not_footprint():
    # car alongside in the next lane: centre offset 3.5 m, widths 2 + 2 -> side gap 1.5 m
    for dx in (0.0, 2.0, -4.5):
        for d_safe in (1.0, 1.5):  # side clearance >= d_safe: no RPF, whatever the headway
            for headway in (0.0, 1.0, 2.0):
                p = RiskParams(distance="clearance", d_safe=d_safe, headway=headway,
                               epsilon=0.05)
                cost, snap = _rpf_cost(p, 30.0, dx, 3.5, 30.0)
                assert snap.d[0] == 1.5
                assert cost == 0.0
        # side clearance < d_safe: the RPF is on
        cost, _ = _rpf_cost(RiskParams(distance="clearance", d_safe=2.0, headway=1.0),
                            30.0, dx, 3.5, 30.0)
        assert cost == pytest.approx(1 / 1.5 - 1 / 2.0, rel=1e-14)
        # the footprint metric with a following-distance-sized d_safe penalises it
        cost_fp, snap_fp = _rpf_cost(RiskParams(distance="footprint", d_safe=7.0),
                                     30.0, dx, 3.5, 30.0)
        s = 4.0 / 10.0
        assert snap_fp.d[0] == pytest.approx(math.hypot(s * dx, 3.5), rel=1e-14)
        assert cost_fp == pytest.approx(1 / snap_fp.d[0] - 1 / 7.0, rel=1e-13)
        assert cost_fp > 0.05


def test_adjacent_lane_truck():
    # truck 15 m x 2.5 m at 4.3 m lateral: side gap 4.3 - (2 + 2.5)/2 = 2.05 m
    for dx in (0.0, 6.0, -9.5):  # |dx| < (5 + 15)/2 = 10: alongside
        cost, snap = _rpf_cost(RiskParams(distance="clearance", d_safe=2.0, headway=1.5),
                               25.0, dx, 4.3, 22.0, length=15.0, width=2.5)
        assert snap.half_x[0] == 10.0 and snap.half_y[0] == 2.25
        assert snap.d[0] == pytest.approx(2.05, abs=1e-14)
        assert cost == 0.0
        cost, _ = _rpf_cost(RiskParams(distance="clearance", d_safe=2.1, headway=1.5),
                            25.0, dx, 4.3, 22.0, length=15.0, width=2.5)
        assert cost == pytest.approx(1 / 2.05 - 1 / 2.1, rel=1e-12)
        cost_fp, snap_fp = _rpf_cost(RiskParams(distance="footprint", d_safe=7.0),
                                     25.0, dx, 4.3, 22.0, length=15.0, width=2.5)
        assert snap_fp.d[0] == pytest.approx(math.hypot(4.5 / 20.0 * dx, 4.3), rel=1e-14)
        assert cost_fp > 0.0


@pytest.mark.parametrize(("d_safe", "headway", "ego_v"), [(1.5, 1.0, 30.0), (2.5, 0.5, 20.0),
                                                          (2.0, 0.0, 25.0), (1.0, 2.0, 0.0)])
def test_leader_reach_is_d_safe_plus_headway_times_speed(d_safe, headway, ego_v):
    p = RiskParams(distance="clearance", d_safe=d_safe, headway=headway)
    reach = d_safe + headway * ego_v
    for ego_len, lead_len in ((5.0, 5.0), (4.5, 15.0)):
        half = 0.5 * (ego_len + lead_len)
        for g, on in ((reach - 0.05, True), (reach - 1e-6, True), (reach + 1e-6, False),
                      (reach + 0.05, False), (0.5 * reach, True)):
            model = RiskModel(p, use_history=False, use_ellipse=False)
            snap = model.snapshot(0.0, 0.0, 0.0, ego_v, ego_len, 2.0, ["lead"], [half + g],
                                  [0.1], [ego_v - 3.0], [0.0], [lead_len], [2.0])
            cost = model.evaluate(snap, np.zeros((1, 2)), np.array([[[half + g, 0.1]]])).value
            assert snap.d[0] == pytest.approx(g * d_safe / reach, rel=1e-12)
            if on:
                expected = 1 / max(g * d_safe / reach, p.epsilon) - 1 / d_safe
                assert cost > 0.0
                assert cost == pytest.approx(expected, rel=1e-9)
            else:
                assert cost == 0.0


def test_follower_from_behind_uses_its_own_speed():
    """A car behind the ego at bumper gap g is in range exactly when g < d_safe + h v_obs."""
    p = RiskParams(distance="clearance", d_safe=2.0, headway=1.0)
    v_obs, ego_v = 33.0, 10.0  # reach 35 m for the follower (12 m would be the ego's)
    for g, on in ((34.9, True), (35.1, False), (20.0, True)):
        cost, snap = _rpf_cost(p, ego_v, -(5.0 + g), 0.0, v_obs)
        assert snap.scale[0] == pytest.approx(2.0 / 35.0, rel=1e-15)
        assert (cost > 0.0) is on


# ------------------------------------------------------------------ 6. validation
def test_headway_validation():
    with pytest.raises(ValueError, match="headway"):
        RiskParams(headway=-1)
    with pytest.raises(ValueError, match="headway"):
        RiskParams(distance="clearance", headway=math.nan)
    with pytest.raises(ValueError, match="headway"):
        RiskParams(headway="1")
    assert RiskParams(headway=0).headway == 0
    assert RiskParams.from_dict({"distance": "clearance", "headway": 1.2}).headway == 1.2


def test_unknown_distance_lists_the_three_metrics():
    with pytest.raises(ValueError, match="distance") as exc:
        RiskParams(distance="bogus")
    msg = str(exc.value)
    for name in ("footprint", "centre", "clearance", "bogus"):
        assert name in msg


# ------------------------------------------------------------------ 7. other metrics
@pytest.mark.parametrize("distance", ["footprint", "centre"])
def test_other_metrics_do_not_shrink(distance, make_snapshot):
    model = RiskModel(RiskParams(distance=distance, headway=2.0))  # headway unused there
    snap = make_snapshot(model)
    assert snap.shrinks is False
    np.testing.assert_array_equal(snap.half_x, 0.0)
    np.testing.assert_array_equal(snap.half_y, 0.0)
    # the scaled centre-offset distance hypot(s dx, dy), bit for bit
    gap = np.array([25.0, 8.0, -12.0, 70.0])
    lat = np.array([1.75, 5.25, 1.75, 5.25]) - 1.75
    np.testing.assert_array_equal(snap.d, np.hypot(snap.scale * gap, lat))
    # headway does not enter these metrics: bit-identical results with and without it
    other = RiskModel(RiskParams(distance=distance))
    snap0 = make_snapshot(other)
    np.testing.assert_array_equal(snap.scale, snap0.scale)
    rng = np.random.default_rng(5)
    ego = np.stack([rng.uniform(-20, 60, 12), rng.uniform(-2, 7, 12)], axis=1)
    obs = np.stack([gap[None] + rng.normal(0, 3, (12, 4)),
                    (lat + 1.75)[None] + rng.normal(0, 1, (12, 4))], axis=2)
    r1, r0 = model.evaluate(snap, ego, obs), other.evaluate(snap0, ego, obs)
    assert r1.value == r0.value
    for name in ("grad", "curv", "per_step", "per_obstacle"):
        np.testing.assert_array_equal(getattr(r1, name), getattr(r0, name))


def test_zero_half_extents_take_the_unshrunk_path():
    """A snapshot with explicit zero half-extents equals one without them, bit for bit,
    and clearance with zero-size vehicles and headway 0 is the centre metric exactly."""
    rng = np.random.default_rng(9)
    pc = RiskParams(distance="centre", d_safe=3.0)
    pk = RiskParams(distance="clearance", d_safe=3.0)
    mc, mk = RiskModel(pc), RiskModel(pk)
    args = (rng.uniform(-10, 10, 3), rng.uniform(-4, 4, 3), rng.uniform(0, 30, 3))
    sc = _snap(mc, 20.0, *args, [0.0] * 3, [0.0] * 3, ego_len=0.0, ego_wid=0.0)
    sk = _snap(mk, 20.0, *args, [0.0] * 3, [0.0] * 3, ego_len=0.0, ego_wid=0.0)
    assert sk.shrinks is False
    np.testing.assert_array_equal(sk.scale, 1.0)
    np.testing.assert_array_equal(sk.d, sc.d)
    explicit = dataclasses.replace(sc, half_x=np.zeros(3), half_y=np.zeros(3))
    assert explicit.shrinks is False
    ego = np.stack([rng.uniform(-12, 12, 9), rng.uniform(-5, 5, 9)], axis=1)
    obs = np.stack([args[0][None] + rng.normal(0, 1, (9, 3)),
                    args[1][None] + rng.normal(0, 1, (9, 3))], axis=2)
    rc = mc.evaluate(sc, ego, obs)
    for model, snap in ((mk, sk), (RiskModel(pc), explicit)):
        r = model.evaluate(snap, ego, obs)
        assert r.value == rc.value
        for name in ("grad", "curv", "per_step", "per_obstacle"):
            np.testing.assert_array_equal(getattr(r, name), getattr(rc, name))
