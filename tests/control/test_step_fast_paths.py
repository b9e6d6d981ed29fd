"""The controllers' one-point and in-place forms give the same numbers as the array forms,
bit for bit.

Each fast form does the array form's floating-point operations in the same order (on Python
floats, or into preallocated buffers), so the comparisons are exact: ``assert_array_equal``.
"""

from __future__ import annotations

import numpy as np
import pytest

from erpf_sumo.control.base import Neighbours
from erpf_sumo.control.model import ramp_loss, ramp_loss1, reference, rollout, rollout_batch
from erpf_sumo.control.params import MPCParams
from erpf_sumo.control.predict import ConstantVelocity
from erpf_sumo.control.safety import (
    AEB_TAU_Y,
    aeb_inputs,
    footprints_overlap,
    heading_bound,
    overlapping_at,
    straighten_tan,
)


def test_overlapping_at_is_the_row_of_footprints_overlap() -> None:
    rng = np.random.default_rng(0)
    for _ in range(300):
        m = int(rng.integers(0, 9))
        x, y = rng.uniform(-5, 5, 2)
        nx, ny = rng.uniform(-8, 8, m), rng.uniform(-3, 3, m)
        nl, nw = rng.uniform(3, 12, m), rng.uniform(1.5, 2.6, m)
        if m:  # touching footprints exactly: the strict comparison decides
            nx[0] = x + 0.5 * (4.5 + nl[0])
            ny[-1] = y - 0.5 * (1.8 + nw[-1])
        want = np.flatnonzero(footprints_overlap(np.array([[x, y]]), np.stack([nx, ny], 1)[None],
                                                 4.5, 1.8, nl, nw)[0]).tolist()
        assert overlapping_at(x, y, 4.5, 1.8, nx, ny, nl, nw) == want


@pytest.mark.parametrize("da, dt", [(3.0, 0.1), (0.7, 0.05), (1e-3, 0.2)])
def test_ramp_loss1_equals_ramp_loss(da: float, dt: float) -> None:
    rng = np.random.default_rng(1)
    a = np.concatenate([-rng.uniform(0, 12, 200), -da * np.arange(6), [0.0, -0.0, -1e-300]])
    for ai in a.tolist():
        assert ramp_loss1(ai, da, dt) == float(ramp_loss(ai, da, dt))
    np.testing.assert_array_equal([ramp_loss1(ai, da, dt) for ai in a.tolist()],
                                  ramp_loss(a, da, dt))


def test_rollout_equals_the_batch_form() -> None:
    rng = np.random.default_rng(2)
    for N in (1, 2, 30):
        for _ in range(50):
            s0 = rng.normal(0, 20, 3)
            U = rng.normal(0, 2, (N, 2))
            np.testing.assert_array_equal(rollout(s0, U, 0.1), rollout_batch(s0, U[None], 0.1)[0])
    np.testing.assert_array_equal(rollout(np.ones(3), np.zeros((0, 2)), 0.1), np.ones((1, 3)))


@pytest.mark.parametrize("ramp", ["linear", "smooth", "step"])
def test_reference_equals_the_array_form(ramp: str) -> None:
    p = MPCParams(y_ramp=ramp)
    rng = np.random.default_rng(3)
    k = np.arange(p.N + 1, dtype=float)
    for _ in range(50):
        s0 = rng.normal(0, 50, 3)
        v_ref, y_ref = float(rng.uniform(0, 35)), float(rng.uniform(-2, 9))
        want = np.empty((p.N + 1, 3))
        want[:, 0] = s0[0] + k * p.dt * v_ref
        want[:, 2] = v_ref
        if ramp == "step":
            want[:, 1] = y_ref
        else:
            tau = k / p.N
            if ramp == "smooth":
                tau = tau * tau * (3.0 - 2.0 * tau)
            want[:, 1] = s0[1] + tau * (y_ref - s0[1])
        np.testing.assert_array_equal(reference(p, s0, v_ref, y_ref), want)


def test_constant_velocity_equals_the_array_form() -> None:
    rng = np.random.default_rng(4)
    for m in (0, 1, 7):
        x, y, vx, vy = rng.normal(0, 30, (4, m))
        nb = Neighbours(tuple(f"v{i}" for i in range(m)), x, y, vx, vy, np.full(m, 4.5),
                        np.full(m, 1.8))
        k = np.arange(31, dtype=float)[:, None] * 0.1
        want = np.empty((31, m, 2))
        want[:, :, 0] = x[None, :] + k * vx[None, :]
        want[:, :, 1] = y[None, :] + k * vy[None, :]
        np.testing.assert_array_equal(ConstantVelocity().predict(nb, 30, 0.1), want)


def test_straighten_tan_one_plan_equals_the_batch_form() -> None:
    rng = np.random.default_rng(5)
    for i in range(200):  # plans that stop, and (every third) plans that end fast
        v0 = rng.uniform(-1, 4) + (12.0 if i % 3 == 0 else 0.0)
        v = np.maximum(v0 + np.cumsum(rng.uniform(-1.5, 0.5, 31)) * 0.3, 0.0)
        one = straighten_tan(v, 0.2, 0.1, 0.2, 6.0)
        many = straighten_tan(v[None], 0.2, 0.1, 0.2, 6.0)
        if one is None:
            assert many is None
        else:
            np.testing.assert_array_equal(one, many[0])
        np.testing.assert_array_equal(heading_bound(v, 0.2, 0.1, 0.2, 6.0),
                                      heading_bound(v[None], 0.2, 0.1, 0.2, 6.0)[0])


def _aeb_array_form(s0, u_prev, N, dt, *, a_min, da_max, vy_max, dvy_max, tan_psi, y_centre,
                    turn_curvature=0.0):
    v0, y = float(s0[2]), float(s0[1])
    k = np.arange(1, N + 1, dtype=float)
    a = np.full(N, a_min) if u_prev is None else np.maximum(a_min, u_prev[0] - da_max * k)
    np.minimum(a, 0.0, out=a)
    v = np.empty(N + 1)
    v[0] = v0
    v[1:] = np.maximum(v0 + dt * np.cumsum(a), 0.0)
    U = np.empty((N, 2))
    U[:, 0] = np.diff(v) / dt
    b = np.minimum(heading_bound(v, tan_psi, dt, turn_curvature, -a_min), vy_max).tolist()
    vy_prev = None if u_prev is None else float(u_prev[1])
    vys = []
    for bj in b:
        vy = (y_centre - y) / AEB_TAU_Y
        if vy_prev is not None:
            vy = min(max(vy, vy_prev - dvy_max), vy_prev + dvy_max)
        vy = min(max(vy, -bj), bj)
        vys.append(vy)
        y += dt * vy
        vy_prev = vy
    U[:, 1] = vys
    return U


def test_aeb_inputs_equal_the_array_form() -> None:
    rng = np.random.default_rng(6)
    for i in range(200):
        s0 = np.array([0.0, rng.uniform(0, 10), rng.uniform(0, 30) if i % 4 else 0.0])
        u_prev = None if i % 5 == 0 else rng.uniform([-6, -2], [2, 2])
        kw = dict(a_min=-6.0, da_max=float(rng.uniform(0.5, 4)), vy_max=2.0,
                  dvy_max=float(rng.uniform(0.05, 0.5)), tan_psi=0.2,
                  y_centre=float(rng.uniform(0, 10)), turn_curvature=0.2 if i % 2 else 0.0)
        np.testing.assert_array_equal(aeb_inputs(s0, u_prev, 30, 0.1, **kw),
                                      _aeb_array_form(s0, u_prev, 30, 0.1, **kw))
