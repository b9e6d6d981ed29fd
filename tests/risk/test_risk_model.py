"""RiskModel.evaluate: value/gradient/curvature against finite differences and the loop."""

from __future__ import annotations

import numpy as np
import pytest

from erpf_sumo.risk import RiskModel, RiskParams
from erpf_sumo.risk.reference import evaluate_loop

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
