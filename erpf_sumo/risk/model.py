"""The risk model a controller calls: one snapshot per control step, many evaluations.

``snapshot`` freezes everything that depends on the current instant (history mean dbar,
TTC, TWH, EF, EF-scaled ellipse axes) and updates the distance history. ``evaluate``
then prices a planned ego path against predicted obstacle centres and returns the value,
its gradient and a PSD curvature model, loop-free over horizon steps and obstacles.

Cost per obstacle i and horizon step k (summed by ``evaluate``)::

    c_ik = alpha * eta(d_ik) * phi(d_ik)                         (RPF x history factor)
         + w_ellipse * exp(-alpha_r * (ERF_s,ik - 1))             (ellipse, if use_ellipse)

with d the distance metric of ``RiskParams.distance``, eta(d) = 1 + lam*sigmoid((dbar - d)
/d_safe) (dbar frozen; eta == 1 when ``use_history`` is False) and the smoothed ellipse
factor ERF_s = sqrt(ERF^2 + erf_smooth^2) with the EF-scaled axes. The ellipse term is the
paper's R without the clip to 1 inside the ellipse, so the optimiser is pushed outward
everywhere; the clipped R is reported in ``RiskSnapshot.risk``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from erpf_sumo.risk.field import (
    adaptive_ef,
    ellipse_axes,
    ellipse_risk,
    ellipse_risk_factor,
    evolution_factor,
    scaled_axes,
    time_to_collision,
    time_window_of_hazard,
)
from erpf_sumo.risk.history import DistanceHistory
from erpf_sumo.risk.params import RiskParams

FloatArray = NDArray[np.float64]

_TINY = 1e-12  # [m] below this a distance counts as zero (direction undefined)
_ZMAX = 50.0  # sigmoid argument clip: sigma(50) == 1 to double precision


@dataclass(frozen=True)
class RiskSnapshot:
    """Per-neighbour quantities frozen at one control instant; every array is (M,).

    Attributes
    ----------
    t : float [s]
    ids : tuple[str, ...]
    d : [m] current distance (``RiskParams.distance`` metric).
    dbar : [m] mean distance over the history window, current sample included.
    eta_now : [-] history evolution factor at the current distance (1 without history).
    ttc : [s] time to collision, capped at ``ttc_cap`` (cap = no collision course).
    twh : [s] time window of hazard.
    ef : [-] adaptive evolution factor in (1, 1 + ef_gain).
    a_base, b_base : [m] ellipse semi-axes before EF scaling.
    a, b : [m] EF-scaled semi-axes used in the cost.
    scale : [-] longitudinal factor s of the distance metric (1 for ``"centre"``).
    erf : [-] ellipse risk factor of the current ego position (EF-scaled axes).
    risk : [-] reporting risk R = exp(-alpha_r (ERF - 1)) clipped to 1 inside.
    critical : bool, ef > ef_threshold.
    """

    t: float
    ids: tuple[str, ...]
    d: FloatArray
    dbar: FloatArray
    eta_now: FloatArray
    ttc: FloatArray
    twh: FloatArray
    ef: FloatArray
    a_base: FloatArray
    b_base: FloatArray
    a: FloatArray
    b: FloatArray
    scale: FloatArray
    erf: FloatArray
    risk: FloatArray
    critical: NDArray[np.bool_]

    def __len__(self) -> int:
        return len(self.ids)

    def diagnostics(self) -> dict[str, FloatArray]:
        """Per-neighbour arrays for ``Command.diagnostics`` (keys eta, ef, a, b, ttc, twh, risk)."""
        return {
            "eta": self.eta_now,
            "ef": self.ef,
            "a": self.a,
            "b": self.b,
            "ttc": self.ttc,
            "twh": self.twh,
            "risk": self.risk,
            "dbar": self.dbar,
            "d": self.d,
        }


@dataclass(frozen=True)
class RiskEval:
    """Risk cost of one planned ego path (without the MPC's gamma).

    Attributes
    ----------
    value : float [-]
        Sum over horizon steps and obstacles of the cost.
    grad : (N, 2) float [1/m]
        d value / d ego_xy.
    curv : (N, 2, 2) float [1/m^2]
        Symmetric positive semi-definite curvature model per step (Gauss-Newton).
    per_step : (N,) float
        Cost of each step summed over obstacles.
    per_obstacle : (M,) float
        Cost of each obstacle at step 0.
    """

    value: float
    grad: FloatArray
    curv: FloatArray
    per_step: FloatArray
    per_obstacle: FloatArray


class RiskModel:
    """RPF / ERPF risk cost with history evolution factor and adaptive risk ellipses.

    Parameters
    ----------
    params : RiskParams
    use_history : bool
        False gives eta == 1 (static RPF, controller ``rpf``).
    use_ellipse : bool
        False drops the ellipse term (controller ``erpf-basic``, the paper's "Original");
        both True is the paper's "Improved" ERPF (controller ``erpf``).
    """

    def __init__(
        self, params: RiskParams, *, use_history: bool = True, use_ellipse: bool = True
    ) -> None:
        if not isinstance(params, RiskParams):
            raise TypeError(f"params must be a RiskParams, got {type(params).__name__}")
        self.params = params
        self.use_history = bool(use_history)
        self.use_ellipse = bool(use_ellipse)
        self.history = DistanceHistory(params.n_history, params.forget_after)

    def reset(self) -> None:
        """Forget the distance history (start of a run)."""
        self.history.reset()

    # ------------------------------------------------------------------ per control step
    def snapshot(
        self,
        t: float,
        ego_x: float,
        ego_y: float,
        ego_v: float,
        ego_length: float,
        ego_width: float,
        nb_ids: Sequence[str],
        nb_x: ArrayLike,
        nb_y: ArrayLike,
        nb_vx: ArrayLike,
        nb_vy: ArrayLike,
        nb_length: ArrayLike,
        nb_width: ArrayLike,
    ) -> RiskSnapshot:
        """Freeze the per-neighbour risk quantities at time ``t`` and update the history.

        Call once per control step. Positions [m] and speeds [m/s] in the road frame;
        ``nb_*`` arrays are (M,) aligned with ``nb_ids``. ``nb_vy`` is accepted for the
        interface; the paper's TTC/TWH/axes use longitudinal speeds only.
        """
        p = self.params
        ids = tuple(nb_ids)
        m = len(ids)
        arrs = []
        for name, val in (("nb_x", nb_x), ("nb_y", nb_y), ("nb_vx", nb_vx), ("nb_vy", nb_vy),
                          ("nb_length", nb_length), ("nb_width", nb_width)):
            arr = np.asarray(val, dtype=float).reshape(-1)
            if arr.shape != (m,):
                raise ValueError(f"{name} has shape {arr.shape}, expected ({m},) to match nb_ids")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} is not finite: {arr!r}")
            arrs.append(arr)
        x, y, vx, _vy, length, width = arrs
        for name, val in (("t", t), ("ego_x", ego_x), ("ego_y", ego_y), ("ego_v", ego_v),
                          ("ego_length", ego_length), ("ego_width", ego_width)):
            if not np.isfinite(val):
                raise ValueError(f"{name} is not finite: {val!r}")

        if p.distance == "footprint":
            scale = (ego_width + width) / np.maximum(ego_length + length, 1e-9)
        else:
            scale = np.ones(m)
        gap = x - ego_x  # signed, > 0: obstacle ahead
        lat = y - ego_y
        d = np.hypot(scale * gap, lat)
        if self.use_history:
            dbar = self.history.update(t, ids, d)
            eta_now = evolution_factor(dbar, d, p)
        else:
            dbar = d.copy()
            eta_now = np.ones(m)
        ttc = time_to_collision(gap, ego_v, vx, cap=p.ttc_cap)
        twh = time_window_of_hazard(ego_v, vx, ego_length, length, p)
        a0, b0 = ellipse_axes(gap, ego_v, vx, twh, width, p, l_obs=length)
        ef = adaptive_ef(ttc, twh, p)
        a, b = scaled_axes(a0, b0, ef, p)
        erf = ellipse_risk_factor(gap, lat, a, b)
        risk = ellipse_risk(erf, p)
        return RiskSnapshot(
            t=float(t), ids=ids, d=d, dbar=dbar, eta_now=eta_now, ttc=ttc, twh=twh, ef=ef,
            a_base=a0, b_base=b0, a=a, b=b, scale=scale, erf=erf, risk=risk,
            critical=ef > p.ef_threshold,
        )

    # ------------------------------------------------------------------ per SQP pass
    def evaluate(self, snap: RiskSnapshot, ego_xy: ArrayLike, obs_xy: ArrayLike) -> RiskEval:
        """Risk cost, gradient and PSD curvature of a planned ego path.

        Parameters
        ----------
        snap : RiskSnapshot
            From :meth:`snapshot` at the current step (M neighbours).
        ego_xy : (N, 2) float [m]
            Planned ego positions over the horizon.
        obs_xy : (N, M, 2) float [m]
            Predicted obstacle centres at the same steps.

        Returns
        -------
        RiskEval
        """
        ego = np.asarray(ego_xy, dtype=float)
        obs = np.asarray(obs_xy, dtype=float)
        n = ego.shape[0]
        m = len(snap.ids)
        if ego.shape != (n, 2) or obs.shape != (n, m, 2):
            raise ValueError(
                f"ego_xy must be (N, 2) and obs_xy (N, M, 2) with M = {m}; "
                f"got {ego.shape} and {obs.shape}"
            )
        if m == 0:
            z = np.zeros(n)
            return RiskEval(0.0, np.zeros((n, 2)), np.zeros((n, 2, 2)), z, np.zeros(0))
        p = self.params
        cost, gx, gy, hxx, hxy, hyy = _terms(
            p, self.use_history, self.use_ellipse, snap, ego[:, None, 0] - obs[:, :, 0],
            ego[:, None, 1] - obs[:, :, 1],
        )
        per_step = cost.sum(axis=1)
        grad = np.empty((n, 2))
        grad[:, 0] = gx.sum(axis=1)
        grad[:, 1] = gy.sum(axis=1)
        curv = np.empty((n, 2, 2))
        curv[:, 0, 0] = hxx.sum(axis=1)
        curv[:, 1, 1] = hyy.sum(axis=1)
        curv[:, 0, 1] = curv[:, 1, 0] = hxy.sum(axis=1)
        return RiskEval(float(per_step.sum()), grad, curv, per_step, cost[0].copy())

    def field(
        self, snap: RiskSnapshot, X: ArrayLike, Y: ArrayLike, obs_xy_now: ArrayLike
    ) -> FloatArray:
        """Risk cost of an ego placed at each grid point, obstacles at ``obs_xy_now``.

        Parameters
        ----------
        snap : RiskSnapshot
        X, Y : arrays [m], same shape
            Ego positions (e.g. from ``numpy.meshgrid``).
        obs_xy_now : (M, 2) float [m]
            Obstacle centres.

        Returns
        -------
        array, shape of X: sum over obstacles of the per-step cost.
        """
        X = np.asarray(X, dtype=float)
        Y = np.asarray(Y, dtype=float)
        obs = np.asarray(obs_xy_now, dtype=float).reshape(-1, 2)
        if obs.shape[0] != len(snap.ids):
            raise ValueError(
                f"obs_xy_now has {obs.shape[0]} rows, snapshot has {len(snap.ids)} neighbours"
            )
        if X.shape != Y.shape:
            raise ValueError(f"X and Y must have the same shape, got {X.shape} and {Y.shape}")
        if obs.shape[0] == 0:
            return np.zeros(X.shape)
        dx = X.reshape(-1, 1) - obs[None, :, 0]
        dy = Y.reshape(-1, 1) - obs[None, :, 1]
        cost = _terms(self.params, self.use_history, self.use_ellipse, snap, dx, dy)[0]
        return cost.sum(axis=1).reshape(X.shape)


def _terms(
    p: RiskParams,
    use_history: bool,
    use_ellipse: bool,
    snap: RiskSnapshot,
    dx: FloatArray,
    dy: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Cost, gradient components and Gauss-Newton curvature components, each (K, M).

    ``dx, dy`` (K, M) are ego minus obstacle centre. For f(d) = alpha*eta(d)*phi(d):
    f' <= 0 everywhere (eta' < 0 with phi >= 0, phi' <= 0, eta > 0), so the tangential
    curvature max(f'/d, 0)(I - n n^T) is identically 0 and the PSD model is
    max(f'', 0) * (grad d)(grad d)^T. For the ellipse term c(E) = w*exp(-alpha_r(E - 1)),
    c'' > 0 and E is convex, so c'' grad E grad E^T is the Gauss-Newton (PSD) part.
    """
    s = snap.scale
    sdx = s * dx
    d = np.sqrt(sdx * sdx + dy * dy)
    inv = 1.0 / np.maximum(d, p.epsilon)
    act = (d < p.d_safe).astype(float)
    phi = (inv - 1.0 / p.d_safe) * act
    act *= d > p.epsilon
    dphi = -inv * inv * act
    ddphi = -2.0 * inv * dphi
    if use_history:
        z = np.clip((snap.dbar - d) * (1.0 / p.d_safe), -_ZMAX, _ZMAX)
        sg = 1.0 / (1.0 + np.exp(-z))
        eta = 1.0 + p.lam * sg
        sp = sg * (1.0 - sg)
        deta = (-p.lam / p.d_safe) * sp
        ddeta = (p.lam / p.d_safe**2) * sp * (1.0 - 2.0 * sg)
        cost = p.alpha * eta * phi
        f1 = p.alpha * (deta * phi + eta * dphi)
        f2 = p.alpha * (ddeta * phi + 2.0 * deta * dphi + eta * ddphi)
    else:
        cost = p.alpha * phi
        f1 = p.alpha * dphi
        f2 = p.alpha * ddphi
    # grad d = (s^2 dx, dy)/d; at d == 0 the direction is undefined and the gradient 0.
    rd = 1.0 / np.maximum(d, _TINY)
    ux = s * sdx * rd
    uy = dy * rd
    gx = f1 * ux
    gy = f1 * uy
    c1 = np.maximum(f2, 0.0)
    hxx = c1 * ux * ux
    hxy = c1 * ux * uy
    hyy = c1 * uy * uy
    if use_ellipse:
        ia2 = 1.0 / (snap.a * snap.a)
        ib2 = 1.0 / (snap.b * snap.b)
        ex = dx * ia2
        ey = dy * ib2
        e = np.sqrt(dx * ex + dy * ey + p.erf_smooth**2)
        ce = p.w_ellipse * np.exp(-p.alpha_r * (e - 1.0))
        cost = cost + ce
        re = 1.0 / e
        ex *= re  # dE/dx
        ey *= re  # dE/dy
        ce1 = -p.alpha_r * ce
        gx += ce1 * ex
        gy += ce1 * ey
        ce2 = (p.alpha_r * p.alpha_r) * ce
        t = ce2 * ex
        hxx += t * ex
        hxy += t * ey
        hyy += ce2 * ey * ey
    return cost, gx, gy, hxx, hxy, hyy
