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

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from erpf_sumo.risk.field import (
    ellipse_axes,
    ellipse_risk,
    ellipse_risk_factor,
    scaled_axes,
    sigmoid,
    time_to_collision,
    time_window_of_hazard,
)
from erpf_sumo.risk.history import DistanceHistory
from erpf_sumo.risk.params import RiskParams

FloatArray = NDArray[np.float64]

_TINY = 1e-12  # [m] below this a distance counts as zero (direction undefined)
_ZMAX = 50.0  # sigmoid argument clip: sigma(50) == 1 to double precision
# the kernel's summed rows (cost, -gx, -gy, hxx/2, hxy/2, hyy/2) -> columns of its (N, 7)
# result (cost, gx, gy, hxx, hxy, hyx, hyy) and the factor that restores each
_OUT_MAP = ((0, (0,), 1.0), (1, (1,), -1.0), (2, (2,), -1.0), (3, (3,), 2.0), (4, (4, 5), 2.0),
            (5, (6,), 2.0))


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
    ef : [-] adaptive evolution factor in (ef_min, ef_min + ef_gain).
    a_base, b_base : [m] ellipse semi-axes before EF scaling.
    a, b : [m] EF-scaled semi-axes used in the cost.
    scale : [-] longitudinal factor s of the distance metric (1 for ``"centre"``).
    erf : [-] ellipse risk factor of the current ego position (EF-scaled axes).
    risk : [-] reporting risk R = exp(-alpha_r (ERF - 1)) clipped to 1 inside.
    critical : bool, ef > ef_threshold.
    half_x, half_y : [m] the half-extents subtracted from |dx| and |dy| (clipped at 0) before
        the distance metric: (L_ego + L_obs)/2 and (W_ego + W_obs)/2 for ``"clearance"``,
        0 for the other metrics (None: 0).
    coef : (2M, 2) float, derived (not an argument): rows (s^2, 1) of the distance metric
        then rows (1/a^2, 1/b^2) of the ellipses, used by ``evaluate``.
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
    half_x: FloatArray | None = None
    half_y: FloatArray | None = None
    coef: FloatArray = field(init=False, repr=False, compare=False)
    coef_t: FloatArray = field(init=False, repr=False, compare=False)
    shrinks: bool = field(init=False, repr=False, compare=False)
    """True when some half-extent is > 0 (the ``"clearance"`` metric)."""

    def __post_init__(self) -> None:
        m = len(self.ids)
        shrinks = False
        for name in ("half_x", "half_y"):
            val = getattr(self, name)
            if val is None:
                h = np.zeros(m)
            else:
                h = np.array(val, dtype=float)
                shrinks = shrinks or bool((h > 0).any())
            h.flags.writeable = False
            object.__setattr__(self, name, h)
        object.__setattr__(self, "shrinks", shrinks)
        coef = np.empty((2 * m, 2))
        coef[:m, 0] = self.scale * self.scale
        coef[:m, 1] = 1.0
        coef[m:, 0] = 1.0 / (self.a * self.a)
        coef[m:, 1] = 1.0 / (self.b * self.b)
        coef.flags.writeable = False
        object.__setattr__(self, "coef", coef)
        coef_t = np.ascontiguousarray(coef.T.reshape(2, 2, 1, m))  # (2, H, 1, M) for evaluate
        coef_t.flags.writeable = False
        object.__setattr__(self, "coef_t", coef_t)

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
        self._ws: dict[tuple[int, int], _Work] = {}
        self._c = _Consts(params)

    def reset(self) -> None:
        """Forget the distance history (start of a run)."""
        self.history.reset()

    def __getstate__(self) -> dict[str, object]:
        # The scratch workspaces hold numpy views into shared buffers; copy/pickle would turn
        # them into independent arrays and the copy would compute wrong risk values. A copy
        # rebuilds them on first use.
        state = dict(self.__dict__)
        state["_ws"] = {}
        return state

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
        vals = (nb_x, nb_y, nb_vx, nb_vy, nb_length, nb_width)
        try:  # the usual case in one conversion: six (M,) arrays
            arrs = np.array(vals, dtype=float)
        except (ValueError, TypeError):
            arrs = None
        if arrs is None or arrs.shape != (6, m):
            arrs = _neighbour_arrays(vals, m)
        if m and not np.isfinite(arrs).all():  # one check; find the culprit only on failure
            for name, arr in zip(_NB_NAMES, arrs, strict=True):
                if not np.all(np.isfinite(arr)):
                    raise ValueError(f"{name} is not finite: {arr!r}")
        x, y, vx, _vy, length, width = arrs
        for name, val in (("t", t), ("ego_x", ego_x), ("ego_y", ego_y), ("ego_v", ego_v),
                          ("ego_length", ego_length), ("ego_width", ego_width)):
            if not math.isfinite(val):
                raise ValueError(f"{name} is not finite: {val!r}")

        gap = x - ego_x  # signed, > 0: obstacle ahead
        lat = y - ego_y
        half_x = half_y = None
        if p.distance == "footprint":
            scale = (ego_width + width) / np.maximum(ego_length + length, 1e-9)
        elif p.distance == "clearance":
            v_follow = np.where(gap >= 0.0, ego_v, vx)  # the speed of the one behind
            scale = p.d_safe / (p.d_safe + p.headway * np.maximum(v_follow, 0.0))
            half_x = 0.5 * (ego_length + length)
            half_y = 0.5 * (ego_width + width)
        else:
            scale = np.ones(m)
        if half_x is None:
            d = np.hypot(scale * gap, lat)
        else:
            d = np.hypot(scale * _footprint_gap(gap, half_x), _footprint_gap(lat, half_y))
        ttc = time_to_collision(gap, ego_v, vx, cap=p.ttc_cap)
        twh = time_window_of_hazard(gap, ego_v, vx, p)
        a0, b0 = ellipse_axes(gap, ego_v, vx, twh, width, p, l_obs=length)
        # the sigmoids of evolution_factor and adaptive_ef in one call, same arithmetic
        z = np.empty((3, m))
        np.divide(p.ttc_ref - ttc, p.ttc_scale, z[0])
        np.divide(twh - p.twh_ref, p.twh_scale, z[1])
        if self.use_history:
            dbar = self.history.update(t, ids, d)
            np.divide(dbar - d, p.d_safe, z[2])
            sg = sigmoid(z)
            eta_now = 1.0 + p.lam * sg[2]
        else:
            dbar = d.copy()
            sg = sigmoid(z[:2])
            eta_now = np.ones(m)
        ef = p.ef_min + p.ef_gain * (p.w_ttc * sg[0] + (1.0 - p.w_ttc) * sg[1])
        a, b = scaled_axes(a0, b0, ef, p, a_floor=0.5 * length, b_floor=0.5 * width)
        erf = ellipse_risk_factor(gap, lat, a, b)
        risk = ellipse_risk(erf, p)
        return RiskSnapshot(
            t=float(t), ids=ids, d=d, dbar=dbar, eta_now=eta_now, ttc=ttc, twh=twh, ef=ef,
            a_base=a0, b_base=b0, a=a, b=b, scale=scale, erf=erf, risk=risk,
            critical=ef > p.ef_threshold, half_x=half_x, half_y=half_y,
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
        if m == 0 or n == 0:  # nothing to price (per_obstacle is then all zeros)
            return RiskEval(0.0, np.zeros((n, 2)), np.zeros((n, 2, 2)), np.zeros(n), np.zeros(m))
        return self._kernel(snap, ego, obs, n, m)

    def _workspace(self, snap: RiskSnapshot, n: int, m: int) -> _Work:
        key = (n, m)
        ws = self._ws.get(key)
        if ws is None:
            if len(self._ws) > 8:  # horizon/neighbour counts vary little; bound the cache
                self._ws.clear()
            ws = self._ws[key] = _Work(n, m, 2 if self.use_ellipse else 1, self._c)
        if ws.snap is not snap:
            # per-snapshot constants broadcast once to (.., N, M): later ufuncs skip broadcasting
            ws.coef[...] = snap.coef_t[:, : ws.coef.shape[1]]
            np.multiply(snap.dbar, 0.5 / self.params.d_safe, ws.zoff)
            if snap.shrinks:
                ws.half[0] = snap.half_x
                ws.half[1] = snap.half_y
                np.negative(ws.half, ws.nhalf)
            ws.snap = snap
        return ws

    def _kernel(
        self, snap: RiskSnapshot, ego: FloatArray, obs: FloatArray, n: int, m: int
    ) -> RiskEval:
        """Fused evaluation into preallocated buffers (same maths as :func:`_terms`).

        Work arrays are (H, N, M): half 0 holds the RPF term, half 1 the ellipse term, so
        shared steps (differences, quadratic forms, sqrt, the weighted sums) run once over
        both and each half is a contiguous block; vectors are stored component-first
        (2, H, N, M). Per term with vector v ((s^2 dx, dy) for the RPF, (dx/a^2, dy/b^2)
        for the ellipse) and radius r (d, or ERF_s): grad = sum g v, curv = sum h v v^T
        with g = f'(r)/r, h = max(f''(r), 0)/r^2. G holds -g and H holds h/2 (constant
        factors folded into the coefficients); the final row scaling restores them.
        Every ufunc gets its output positionally and 0-d array constants: at these sizes
        the call overhead, not the arithmetic, is the cost. (fmax/fmin stand for
        maximum/minimum, identical on the finite values here, because the latter
        deprecate a positional output.)
        """
        c = self._c
        w = self._workspace(snap, n, m)
        mul, add, div, mx = np.multiply, np.add, np.divide, np.fmax
        ell = self.use_ellipse
        d = w.d
        # D[c, h, k, i] = ego[k, c] - obs[k, i, c] for both halves h at once
        np.subtract(ego.T[:, None, :, None], obs.transpose(2, 0, 1)[:, None], w.D)
        if snap.shrinks:
            # clearance metric: the RPF half gets the gap between the footprints,
            # D - clip(D, -half, half) = sign(D) max(|D| - half, 0); d(gap)/dD is 1 where the
            # gap is > 0 and the gap itself is 0 elsewhere, so the gradient/curvature algebra
            # below is unchanged.
            D0 = w.D[:, 0]
            _clip(D0, w.nhalf, w.half, w.gap)
            np.subtract(D0, w.gap, D0)
        mul(w.D, w.coef, w.V)
        mul(w.V, w.D, w.T)
        add(w.T0, w.T1, w.Q)
        if ell:
            add(w.Q1, c.delta2, w.Q1)
        np.sqrt(w.Q, w.R)

        # --- RPF x history: f(d) = alpha * eta(d) * phi(d) -------------------------
        inv, phi, p1, p2, w4 = w.inv, w.phi, w.p1, w.p2, w.w4
        _clip(d, c.eps, c.ds, inv)
        np.equal(inv, d, w.act, casting="unsafe")  # 1 where epsilon < d < d_safe
        div(c.one, inv, inv)
        np.subtract(inv, c.ids, phi)  # phi, 0 for d >= d_safe
        mul(inv, inv, p1)
        mul(p1, w.act, p1)  # -phi'
        mul(inv, p1, p2)  # phi''/2
        f1, f2, cost = w.G0, w.H0, w.cost0
        if self.use_history:
            # sigmoid(z) = (1 + tanh(z/2))/2 with z = (dbar - d)/d_safe: tanh never
            # overflows, and sigma(1 - sigma) = (1 - th^2)/4, 1 - 2 sigma = -th.
            th, ae = w.th, w.ae
            mul(d, c.th_k, th)
            add(th, w.zoff, th)
            np.tanh(th, th)
            mul(th, th, w.th2)
            # (alpha eta, e1) with e1 = -alpha eta' = alpha lam/(4 d_safe) (1 - th^2)
            mul(w.pw, w.ae_k, ae)
            add(ae, w.ae_c, ae)
            eta, e1 = ae
            mul(eta, phi, cost)
            # -f' = alpha (-eta' phi - eta phi') = e1 phi + (alpha eta) p1
            mul(e1, phi, f1)
            mul(eta, p1, w4)
            add(f1, w4, f1)
            # f''/2 = alpha (eta''/2 phi + eta' phi' + eta phi''/2)
            #       = e1 (p1 - th phi/(2 d_safe)) + (alpha eta) p2
            mul(th, phi, w4)
            mul(w4, c.e2_k, w4)
            add(w4, p1, w4)
            mul(w4, e1, f2)
            mul(eta, p2, w4)
            add(f2, w4, f2)
        else:
            mul(phi, c.alpha, cost)
            mul(p1, c.alpha, f1)
            mul(p2, c.alpha, f2)
        mx(f2, c.zero, f2)

        # --- ellipse: c(E) = w exp(-alpha_r (E - 1)), E = sqrt(ERF^2 + delta^2) -------
        if ell:
            # numerators of -g = -c'/E = alpha_r c/E and h/2 = c''/(2 E^2) = alpha_r^2 c/(2 E^2)
            x1 = w.x1
            mul(w.R1, c.ar_neg, x1)
            np.exp(x1, x1)
            mul(x1, c.ce_k, w.cost1)
            mul(x1, c.cg_k, w.G1)
            mul(x1, c.ch_k, w.H1)
        # -g = (-f')/r, h/2 = (f''/2)/r^2 for both halves at once (r = d or E, floored: at
        # d == 0 the direction vector v is 0 anyway)
        mx(w.RQ, w.rq_min, w.RQm)
        div(w.GH, w.RQm, w.GH)

        G, H, V0, V1 = w.G, w.H, w.V0, w.V1
        mul(G, V0, w.B1)
        mul(G, V1, w.B2)
        mul(H, V0, w.T0)
        mul(w.T0, V0, w.B3)
        mul(w.T0, V1, w.B4)
        mul(H, V1, w.T1)
        mul(w.T1, V1, w.B5)
        # sums over obstacles per row and half, then one product that adds the halves,
        # restores the signs and factors 2 (powers of two: exact) and copies hxy/2 into
        # both off-diagonal entries: (N, 7) rows cost, gx, gy, hxx, hxy, hxy, hyy
        np.dot(w.Bflat, w.ones, w.Sh)
        out = np.dot(w.ShT, w.Wout)
        per_obs = add(w.cost0[0], w.cost1[0]) if ell else w.cost0[0].copy()
        return RiskEval(
            math.fsum(out[:, 0].tolist()), out[:, 1:3], out[:, 3:7].reshape(n, 2, 2), out[:, 0],
            per_obs,
        )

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


_NB_NAMES = ("nb_x", "nb_y", "nb_vx", "nb_vy", "nb_length", "nb_width")


def _neighbour_arrays(vals: Sequence[ArrayLike], m: int) -> FloatArray:
    """The six neighbour arrays as rows of a (6, M) float array, or a ValueError naming the
    one whose shape does not match the M ids."""
    out = np.empty((6, m))
    for j, (name, val) in enumerate(zip(_NB_NAMES, vals, strict=True)):
        arr = np.asarray(val, dtype=float).reshape(-1)
        if arr.shape != (m,):
            raise ValueError(f"{name} has shape {arr.shape}, expected ({m},) to match nb_ids")
        out[j] = arr
    return out


def _footprint_gap(offset: ArrayLike, half: ArrayLike) -> FloatArray:
    """sign(offset) max(|offset| - half, 0): a centre offset shrunk by the half-extents, the
    per-axis gap between two footprints of the ``"clearance"`` metric (the offset itself
    where ``half`` is 0)."""
    offset = np.asarray(offset, dtype=float)
    return np.copysign(np.maximum(np.abs(offset) - half, 0.0), offset)


def _clip_ufunc() -> np.ufunc:
    # the clip ufunc itself: np.clip's Python wrapper costs more than its arithmetic here
    from numpy._core import umath

    return umath.clip


_clip = _clip_ufunc()


class _Consts:
    """Kernel constants as 0-d arrays (a ufunc converts a Python float on every call)."""

    def __init__(self, p: RiskParams) -> None:
        ce_k = p.w_ellipse * math.exp(p.alpha_r)
        self.p = p
        vals = {
            "eps": p.epsilon, "ds": p.d_safe, "ids": 1.0 / p.d_safe, "one": 1.0, "zero": 0.0,
            "th_k": -0.5 / p.d_safe,  # z/2 = dbar/(2 d_safe) - d/(2 d_safe)
            "e2_k": -0.5 / p.d_safe,
            "alpha": p.alpha, "ar_neg": -p.alpha_r,
            "ce_k": ce_k, "cg_k": ce_k * p.alpha_r, "ch_k": 0.5 * ce_k * p.alpha_r**2,
            "delta2": p.erf_smooth**2,
        }
        for k, v in vals.items():
            setattr(self, k, np.array(v))


class _Work:
    """Preallocated buffers and their views for one (N, M) problem size."""

    def __init__(self, n: int, m: int, h: int, c: _Consts) -> None:
        e = np.empty
        self.snap: RiskSnapshot | None = None
        self.coef = e((2, h, n, m))
        self.zoff = e((n, m))
        self.D = e((2, h, n, m))
        self.half = e((2, n, m))  # half-extents of the clearance metric, per snapshot
        self.nhalf = e((2, n, m))
        self.gap = e((2, n, m))
        self.V = e((2, h, n, m))
        self.V0, self.V1 = self.V
        self.T = e((2, h, n, m))
        self.T0, self.T1 = self.T
        # (r, r^2) and (-g, h/2) stacked, so one floor and one division serve both halves;
        # constants are full-size: a ufunc on equal contiguous shapes skips its iterator
        self.RQ = e((2, h, n, m))
        self.R, self.Q = self.RQ
        self.RQm = e((2, h, n, m))
        self.rq_min = np.empty((2, h, n, m))
        self.rq_min[0] = _TINY
        self.rq_min[1] = _TINY * _TINY
        self.GH = e((2, h, n, m))
        self.G, self.H = self.GH
        # summed rows: cost, -g v (2), h/2 v v^T (3: xx, xy, yy), per half
        self.B = e((6, h, n, m))
        self.B1, self.B2, self.B3, self.B4, self.B5 = self.B[1:]
        self.Bflat = self.B.reshape(6 * h * n, m)
        self.Sh = e(6 * h * n)
        self.ShT = self.Sh.reshape(6 * h, n).T
        self.Wout = np.zeros((6 * h, 7))
        for row, cols, sign in _OUT_MAP:
            for col in cols:
                self.Wout[row * h : (row + 1) * h, col] = sign
        self.ones = np.ones(m)
        self.Q0, self.d, self.G0, self.H0 = self.Q[0], self.R[0], self.G[0], self.H[0]
        self.cost0 = self.B[0, 0]
        if h == 2:
            self.Q1, self.R1, self.G1, self.H1 = self.Q[1], self.R[1], self.G[1], self.H[1]
            self.cost1 = self.B[0, 1]
        self.inv, self.phi, self.p1, self.p2, self.act, self.w4 = (e((n, m)) for _ in range(6))
        self.pw = e((2, n, m))  # th, th^2
        self.th, self.th2 = self.pw
        self.ae = e((2, n, m))  # alpha eta, e1
        self.ae_k = np.empty((2, n, m))
        self.ae_c = np.empty((2, n, m))
        p = c.p
        self.ae_k[0] = 0.5 * p.alpha * p.lam  # alpha eta = ae_c + ae_k th
        self.ae_k[1] = -0.25 * p.alpha * p.lam / p.d_safe  # e1 = ae_c + ae_k th^2
        self.ae_c[0] = p.alpha * (1.0 + 0.5 * p.lam)
        self.ae_c[1] = 0.25 * p.alpha * p.lam / p.d_safe
        self.x1 = e((n, m))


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
    # the RPF's offsets (rx, ry): the footprint gap for the clearance metric; the ellipse
    # keeps the centre offsets (dx, dy)
    rx, ry = dx, dy
    if snap.shrinks:
        rx, ry = _footprint_gap(dx, snap.half_x), _footprint_gap(dy, snap.half_y)
    sdx = s * rx
    d = np.sqrt(sdx * sdx + ry * ry)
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
    # grad d = (s^2 rx, ry)/d; at d == 0 the direction is undefined and the gradient 0.
    rd = 1.0 / np.maximum(d, _TINY)
    ux = s * sdx * rd
    uy = ry * rd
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
