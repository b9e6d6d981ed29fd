"""Point-mass model of the paper: s = (x, y, v), u = (a, v_y), s_{k+1} = A s_k + B u_k.

Also the stacked (condensed) prediction S = calA s0 + calB U, the paper's H and g, the
reference trajectory and an exact rollout.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from erpf_sumo.control.params import MPCParams

FloatArray = NDArray[np.float64]

NX = 3
NU = 2
#: [1/m] the most a car's heading turns per metre driven: a 5 m turning radius (a
#: wheelbase of 2.7 m at 28 degrees of front-wheel lock). The simulator's plant turns the
#: ego no faster (:mod:`erpf_sumo.sim.coupling`); the clearance floor assumes the same.
TURN_CURVATURE = 0.2


def dynamics(dt: float) -> tuple[FloatArray, FloatArray]:
    """A (3, 3) and B (3, 2) of the point mass for sample time ``dt`` [s]."""
    A = np.array([[1.0, 0.0, dt], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    B = np.array([[0.0, 0.0], [0.0, dt], [dt, 0.0]])
    return A, B


def stacked(N: int, dt: float) -> tuple[FloatArray, FloatArray]:
    """calA ((N+1)*3, 3) and calB ((N+1)*3, N*2) with S = calA s0 + calB U (S row-blocks k=0..N)."""
    A, B = dynamics(dt)
    calA = np.zeros(((N + 1) * NX, NX))
    calB = np.zeros(((N + 1) * NX, N * NU))
    powers = [np.eye(NX)]
    for _ in range(N):
        powers.append(A @ powers[-1])
    for k in range(N + 1):
        calA[k * NX : (k + 1) * NX] = powers[k]
        for j in range(k):
            calB[k * NX : (k + 1) * NX, j * NU : (j + 1) * NU] = powers[k - 1 - j] @ B
    return calA, calB


def weights(p: MPCParams) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Diagonals Q (3,), Q_N (3,), R (2,), R_d (2,)."""
    return (
        np.array([p.q_x, p.q_y, p.q_v]),
        np.array([p.qN_x, p.qN_y, p.qN_v]),
        np.array([p.r_a, p.r_vy]),
        np.array([p.r_da, p.r_dvy]),
    )


def condensed_cost(
    p: MPCParams, s0: FloatArray, s_ref: FloatArray, u_prev: FloatArray | None = None
) -> tuple[FloatArray, FloatArray, float]:
    """The paper's H = 2(calB' calQ calB + calR) and g = 2 calB' calQ (calA s0 - S_ref).

    With nonzero rate weights R_d the term sum_k |u_k - u_{k-1}|^2_{R_d} is added
    (u_{-1} = ``u_prev``, or no k = 0 rate term when it is None); with R_d = 0 this is the
    paper's formula exactly.

    Returns
    -------
    H : (2N, 2N), g : (2N,), c : float
        ``J_track(U) = 1/2 U'HU + g'U + c``.
    """
    N = p.N
    calA, calB = stacked(N, p.dt)
    Q, QN, R, Rd = weights(p)
    qdiag = np.concatenate([np.tile(Q, N), QN])
    rdiag = np.tile(R, N)
    e0 = calA @ s0 - s_ref.reshape(-1)
    H = 2.0 * (calB.T @ (qdiag[:, None] * calB) + np.diag(rdiag))
    g = 2.0 * calB.T @ (qdiag * e0)
    c = float(e0 @ (qdiag * e0))
    D, d0 = _difference(N, u_prev)
    rd = np.tile(Rd, N)
    H += 2.0 * D.T @ (rd[:, None] * D)
    g += 2.0 * D.T @ (rd * d0)
    c += float(d0 @ (rd * d0))
    return H, g, c


def _difference(N: int, u_prev: FloatArray | None) -> tuple[FloatArray, FloatArray]:
    """D (2N, 2N), d0 (2N,) with D U + d0 = (u_0 - u_{-1}, u_1 - u_0, ...)."""
    D = np.eye(N * NU) - np.eye(N * NU, k=-NU)
    d0 = np.zeros(N * NU)
    if u_prev is None:
        D[:NU] = 0.0
    else:
        d0[:NU] = -np.asarray(u_prev, dtype=float)
    return D, d0


def rollout(s0: FloatArray, U: FloatArray, dt: float) -> FloatArray:
    """Exact states (N+1, 3) from ``s0`` (3,) under inputs ``U`` (N, 2), vectorised."""
    N = U.shape[0]
    S = np.empty((N + 1, NX))
    S[0] = s0
    if N == 0:
        return S
    for i, j in ((2, 0), (1, 1)):  # v_k = v0 + dt sum a, y_k = y0 + dt sum v_y
        col = S[1:, i]
        U[:, j].cumsum(out=col)
        col *= dt
        col += s0[i]
    # x_{k+1} = x_k + dt v_k with v_0 = s0[2]
    x = S[1:, 0]
    S[:-1, 2].cumsum(out=x)
    x *= dt
    x += s0[0]
    return S


def reference(p: MPCParams, s0: FloatArray, v_ref: float, y_ref: float) -> FloatArray:
    """Reference states (N+1, 3): x rolls forward from x0 at v_ref, v = v_ref, y per ``y_ramp``."""
    ref = np.empty((p.N + 1, NX))
    x = ref[:, 0]
    np.multiply(step_times(p.N, p.dt), v_ref, out=x)
    x += s0[0]
    ref[:, 2] = v_ref
    tau = _lateral_ramp(p.N, p.y_ramp)
    if tau is None:
        ref[:, 1] = y_ref
    else:
        y = ref[:, 1]
        np.multiply(tau, y_ref - s0[1], out=y)
        y += s0[1]
    return ref


_TIMES: dict[tuple[int, float], FloatArray] = {}
_RAMPS: dict[tuple[int, str], FloatArray | None] = {}


def step_times(N: int, dt: float) -> FloatArray:
    """(N+1,) the horizon's times k dt, k = 0..N, read-only (computed once per N and dt;
    the reference and the neighbours' prediction share them)."""
    k = _TIMES.get((N, dt))
    if k is None:
        k = _TIMES[(N, dt)] = np.arange(N + 1, dtype=float) * dt
        k.flags.writeable = False
    return k


def _lateral_ramp(N: int, y_ramp: str) -> FloatArray | None:
    """The lateral ramp tau_k (N+1,) of :func:`reference` for ``y_ramp``, None for "step"
    (computed once per N and ramp)."""
    key = (N, y_ramp)
    if key not in _RAMPS:
        tau = None
        if y_ramp != "step":
            tau = np.arange(N + 1, dtype=float) / N
            if y_ramp == "smooth":
                tau = tau * tau * (3.0 - 2.0 * tau)
            tau.flags.writeable = False
        _RAMPS[key] = tau
    return _RAMPS[key]


def tracking_cost(
    p: MPCParams, S: FloatArray, U: FloatArray, s_ref: FloatArray, u_prev: FloatArray | None
) -> float:
    """The tracking part of the paper's cost (with the optional rate term), evaluated exactly."""
    Q, QN, R, Rd = weights(p)
    e = S - s_ref
    j = float(np.sum(e[:-1] ** 2 @ Q) + e[-1] ** 2 @ QN + np.sum(U**2 @ R))
    dU = np.diff(U, axis=0)
    j += float(np.sum(dU**2 @ Rd))
    if u_prev is not None:
        j += float((U[0] - u_prev) ** 2 @ Rd)
    return j


def rollout_batch(s0: FloatArray, U: FloatArray, dt: float) -> FloatArray:
    """States (C, N+1, 3) from ``s0`` (3,) under C input sequences ``U`` (C, N, 2)."""
    C, N, _ = U.shape
    S = np.empty((C, N + 1, NX))
    S[:, 0] = s0
    v = s0[2] + dt * np.cumsum(U[:, :, 0], axis=1)
    S[:, 1:, 2] = v
    S[:, 1:, 1] = s0[1] + dt * np.cumsum(U[:, :, 1], axis=1)
    vk = np.concatenate((np.full((C, 1), s0[2]), v[:, :-1]), axis=1)
    S[:, 1:, 0] = s0[0] + dt * np.cumsum(vk, axis=1)
    return S


def tracking_cost_batch(
    p: MPCParams, S: FloatArray, U: FloatArray, s_ref: FloatArray, u_prev: FloatArray | None
) -> FloatArray:
    """:func:`tracking_cost` of C plans at once: (C,)."""
    Q, QN, R, Rd = weights(p)
    e = S - s_ref[None]
    j = np.sum(e[:, :-1] ** 2 @ Q, axis=1) + e[:, -1] ** 2 @ QN + np.sum(U**2 @ R, axis=1)
    dU = np.diff(U, axis=1)
    j += np.sum(dU**2 @ Rd, axis=1)
    if u_prev is not None:
        j += (U[:, 0] - u_prev) ** 2 @ Rd
    return j


def slew_limit(u: FloatArray, u_prev: float, du_max: float) -> FloatArray:
    """Limit the rows of ``u`` (C, N), in place, to change by at most ``du_max`` per step,
    starting from ``u_prev``: u_k = clip(u_k, u_{k-1} - du_max, u_{k-1} + du_max), with
    u_{-1} = u_prev. A row that starts within reach of ``u_prev`` and never changes faster
    than ``du_max`` is left as it is; the others follow their own values as
    fast as the bound allows. Returns ``u``.
    """
    C, N = u.shape
    if C == 0 or N == 0:
        return u
    # fast[:, k]: u_k out of reach of the row's own u_{k-1} (the comparisons of the clip)
    before = np.empty((C, N))
    before[:, 0] = u_prev
    before[:, 1:] = u[:, :-1]
    fast = (u < before - du_max) | (u > before + du_max)
    for r in np.flatnonzero(fast.any(axis=1)).tolist():
        row = u[r].tolist()
        # from the step after the last fast change on, the row's own values are in reach
        last = int(np.flatnonzero(fast[r])[-1])
        prev = float(u_prev)
        for k in range(N):
            v = row[k]
            if v < prev - du_max:
                v = prev - du_max
            elif v > prev + du_max:
                v = prev + du_max
            elif k > last:
                break
            row[k] = prev = v
        u[r, :k + 1] = row[: k + 1]
    return u


def ramp_loss(a: FloatArray | float, da: float, dt: float) -> FloatArray:
    """The speed lost while an acceleration ``a`` <= 0 is raised to 0 at ``da`` per step:
    dt sum_{j >= 1} min(a + j da, 0) = dt (n a + da n (n + 1) / 2) with n the number of
    j >= 1 at which a + j da is still negative [m/s, <= 0]."""
    n = np.maximum(np.ceil(-a / da) - 1.0, 0.0)
    return dt * (n * a + 0.5 * da * n * (n + 1.0))


def ramp_loss1(a: float, da: float, dt: float) -> float:
    """:func:`ramp_loss` of one acceleration, on Python floats (the same operations)."""
    x = -a / da
    if not math.isfinite(x):
        return float(ramp_loss(a, da, dt))
    n = float(math.ceil(x)) - 1.0
    if n < 0.0:
        n = 0.0
    return dt * (n * a + 0.5 * da * n * (n + 1.0))


def _lowest_stoppable(v: float, da: float, dt: float) -> float:
    """The most negative acceleration from which speed ``v`` >= 0 still comes to rest (not
    below 0) when the acceleration is then raised to 0 at ``da`` per step: the a with
    dt sum_{j >= 0} min(a + j da, 0) = -v (piecewise linear in a; on the piece where
    a + j da < 0 for j = 0..n it is dt ((n + 1) a + da n (n + 1) / 2))."""
    if v <= 0.0:
        return 0.0
    n = 0
    while True:
        a = (-v / dt - 0.5 * da * n * (n + 1)) / (n + 1)
        if a >= -(n + 1) * da:
            return a
        n += 1


def brake_ramps(v0: float, a0: float, targets: FloatArray, N: int, dt: float,
                da: float) -> FloatArray:
    """Accelerations (R, N) that go from ``a0`` towards each of ``targets`` (R,) at ``da``
    per step and hold it, and that come to rest without breaking the step-change bound:
    where holding a target would take the speed below 0, the acceleration is raised to 0
    at ``da`` per step early enough that the speed reaches 0 (or stays just above it)
    as the acceleration reaches 0. Every row changes by at most ``da`` per step from
    ``a0`` on and keeps v_k = v0 + dt sum a >= 0 (to rounding)."""
    targets = np.asarray(targets, dtype=float).reshape(-1)
    steps = da * np.arange(1, N + 1, dtype=float)
    a = np.clip(targets[:, None], a0 - steps, a0 + steps)
    v = v0 + dt * np.cumsum(a, axis=1)  # v_1 .. v_N
    ok = np.all(v + ramp_loss(np.minimum(a, 0.0), da, dt) >= 0.0, axis=1)
    for r in np.flatnonzero(~ok).tolist():
        target, prev, vk = float(targets[r]), float(a0), float(v0)
        row = a[r]
        for k in range(N):
            ak = min(max(target, prev - da), prev + da)
            ak = min(max(ak, _lowest_stoppable(vk, da, dt)), prev + da)
            row[k] = prev = ak
            vk = max(vk + dt * ak, 0.0)
    return a
