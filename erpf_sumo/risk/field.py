"""Pure, vectorised risk-field functions (numpy broadcasting over any shape).

Each function takes arrays (or scalars) that broadcast together and returns float arrays
of the broadcast shape. Every output is finite for finite input (infinite TTC is reported
as ``cap`` when one is given). The formulas, and where they depart from the paper, are in
``docs/risk.md``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from erpf_sumo.risk.params import RiskParams

FloatArray = NDArray[np.float64]


def sigmoid(z: ArrayLike) -> FloatArray:
    """Logistic function 1/(1 + exp(-z)), overflow-free for any finite z."""
    z = np.asarray(z, dtype=float)
    # exp of a non-positive number never overflows.
    e = np.exp(-np.abs(z))
    return np.where(z >= 0, 1.0 / (1.0 + e), e / (1.0 + e))


def phi(d: ArrayLike, p: RiskParams) -> FloatArray:
    """The paper's RPF: phi(d) = 1/max(d, epsilon) - 1/d_safe for d < d_safe, else 0.

    Parameters
    ----------
    d : array [m]
        Distance (any shape, d >= 0).
    p : RiskParams

    Returns
    -------
    array [1/m], same shape, in [0, 1/epsilon - 1/d_safe].
    """
    d = np.asarray(d, dtype=float)
    val = 1.0 / np.maximum(d, p.epsilon) - 1.0 / p.d_safe
    return np.where(d < p.d_safe, val, 0.0)


def evolution_factor(dbar: ArrayLike, d: ArrayLike, p: RiskParams) -> FloatArray:
    """The paper's history evolution factor eta = 1 + lam * sigmoid((dbar - d)/d_safe).

    Parameters
    ----------
    dbar : array [m]
        Mean distance over the last N_H control steps (including the current one).
    d : array [m]
        Distance at which eta is evaluated.
    p : RiskParams

    Returns
    -------
    array [-] in (1, 1 + lam); equal to 1 + lam/2 when d == dbar (the paper's formula).
    """
    return 1.0 + p.lam * sigmoid((np.asarray(dbar, float) - np.asarray(d, float)) / p.d_safe)


def time_to_collision(
    gap: ArrayLike, v_ego: ArrayLike, v_obs: ArrayLike, cap: float = np.inf
) -> FloatArray:
    """The paper's TTC = (x_obs - x_ego)/(v_ego - v_obs), with explicit edge cases.

    Parameters
    ----------
    gap : array [m]
        Signed longitudinal centre gap x_obs - x_ego (negative: obstacle behind the ego).
    v_ego, v_obs : array [m/s]
        Longitudinal speeds.
    cap : float [s]
        Returned when there is no collision course, and the upper clip of finite TTCs.

    Returns
    -------
    array [s] in [0, cap].
        The formula is positive exactly when the gap closes, and that covers both an
        obstacle ahead that is slower and an obstacle behind that is faster. An opening
        gap (negative ratio) or zero relative speed gives ``cap`` (+inf by default);
        gap == 0 with nonzero relative speed gives 0.
    """
    gap = np.asarray(gap, dtype=float)
    rel = np.asarray(v_ego, dtype=float) - np.asarray(v_obs, dtype=float)
    closing = (gap * rel >= 0.0) & (rel != 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ttc = np.where(closing, np.abs(gap) / np.where(closing, np.abs(rel), 1.0), np.inf)
    return np.minimum(ttc, cap)


def time_window_of_hazard(
    v_ego: ArrayLike,
    v_obs: ArrayLike,
    l_ego: ArrayLike,
    l_obs: ArrayLike,
    p: RiskParams,
) -> FloatArray:
    """Time window of hazard (this project's definition; the paper gives none).

    TWH = min(t_react + (l_ego + l_obs) / max(|v_ego - v_obs|, v_floor), twh_max)

    Meaning: once the two footprints start to overlap longitudinally they stay side by
    side for (l_ego + l_obs)/|v_rel| seconds if the speeds persist; during that window any
    lateral deviation of either vehicle (lateral position uncertainty) is a collision, and
    the window opens t_react earlier because a deviation takes that long to be noticed and
    countered. Slow relative speeds give long windows (risk persists), fast passes short
    ones; twh_max bounds it by the horizon.

    Parameters
    ----------
    v_ego, v_obs : array [m/s]
    l_ego, l_obs : array [m]
        Footprint lengths.
    p : RiskParams

    Returns
    -------
    array [s] in [min(t_react, twh_max), twh_max].
    """
    rel = np.abs(np.asarray(v_ego, float) - np.asarray(v_obs, float))
    overlap = (np.asarray(l_ego, float) + np.asarray(l_obs, float)) / np.maximum(rel, p.v_floor)
    return np.minimum(p.t_react + overlap, p.twh_max)


def ellipse_axes(
    gap: ArrayLike,
    v_ego: ArrayLike,
    v_obs: ArrayLike,
    twh: ArrayLike,
    w_obs: ArrayLike,
    p: RiskParams,
    l_obs: ArrayLike = 0.0,
) -> tuple[FloatArray, FloatArray]:
    """Base semi-axes (a, b) of the risk ellipse, before EF scaling.

    a = max(min(|gap|, v_rel*t_horizon + a_max*t_horizon^2/2, a_cap), l_obs/2, axis_min)
    b = max(min(sqrt((w_obs/2)^2 + min(v_rel*TWH, d_lat_max)^2), b_cap), axis_min)
    v_rel = |v_ego - v_obs|

    The paper's first argument of a, (v_ego - v_obs)*TTC, equals the centre gap whenever
    TTC is finite; |gap| is used in every case, so an opening gap gets the same a as a
    closing one (its lower TTC-driven EF is what makes it less risky), and zero relative
    speed gives a finite a. The floor l_obs/2 keeps the ellipse around the obstacle's body;
    the floor axis_min keeps both axes > 0 for degenerate input. b uses |v_ego - v_obs|:
    the paper's signed product is squared, except inside min(., d_lat_max), where a
    negative value would wrongly win the min.

    Parameters
    ----------
    gap : array [m]
        Longitudinal centre gap x_obs - x_ego (sign ignored).
    v_ego, v_obs : array [m/s]
    twh : array [s]
    w_obs : array [m]
        Obstacle width.
    p : RiskParams
    l_obs : array [m]
        Obstacle length (floor of a). 0 gives the paper's formula exactly.

    Returns
    -------
    a, b : arrays [m], broadcast shape; axis_min <= a <= max(a_cap, l_obs/2),
        axis_min <= b <= b_cap.
    """
    rel = np.abs(np.asarray(v_ego, float) - np.asarray(v_obs, float))
    reach = rel * p.t_horizon + 0.5 * p.a_max * p.t_horizon**2
    a = np.minimum(np.minimum(np.abs(np.asarray(gap, float)), reach), p.a_cap)
    a = np.maximum(np.maximum(a, 0.5 * np.asarray(l_obs, float)), p.axis_min)
    lat = np.minimum(rel * np.asarray(twh, float), p.d_lat_max)
    b = np.minimum(np.sqrt((0.5 * np.asarray(w_obs, float)) ** 2 + lat**2), p.b_cap)
    b = np.maximum(b, p.axis_min)
    return a, b


def adaptive_ef(ttc: ArrayLike, twh: ArrayLike, p: RiskParams) -> FloatArray:
    """Adaptive evolution factor from sigmoid-normalised TTC and TWH.

    s_T = sigmoid((ttc_ref - TTC)/ttc_scale)    (-> 1 as the collision gets imminent)
    s_W = sigmoid((TWH - twh_ref)/twh_scale)    (-> 1 as the hazard window gets long)
    EF  = 1 + ef_gain * (w_ttc*s_T + (1 - w_ttc)*s_W)

    EF lies in (1, 1 + ef_gain) = (1, 3) by default, so the paper's threshold 2.2 means a
    combined normalised score of 0.6: e.g. TTC below about 2.3 s at a typical TWH of 1.5 s.

    Parameters
    ----------
    ttc : array [s] (may be +inf)
    twh : array [s]
    p : RiskParams

    Returns
    -------
    array [-] in (1, 1 + ef_gain).
    """
    s_t = sigmoid((p.ttc_ref - np.asarray(ttc, float)) / p.ttc_scale)
    s_w = sigmoid((np.asarray(twh, float) - p.twh_ref) / p.twh_scale)
    return 1.0 + p.ef_gain * (p.w_ttc * s_t + (1.0 - p.w_ttc) * s_w)


def scaled_axes(
    a: ArrayLike, b: ArrayLike, ef: ArrayLike, p: RiskParams
) -> tuple[FloatArray, FloatArray]:
    """EF-scaled semi-axes used in the cost: (min(EF*a, a_cap), min(EF*b, b_cap)) [m]."""
    a = np.asarray(a, float)
    ef = np.asarray(ef, float)
    # a exceeds a_cap only through the l_obs/2 floor; EF >= 1 never shrinks an axis.
    a_s = np.maximum(np.minimum(ef * a, p.a_cap), a)
    b_s = np.minimum(ef * np.asarray(b, float), p.b_cap)
    return a_s, b_s


def ellipse_risk_factor(dx: ArrayLike, dy: ArrayLike, a: ArrayLike, b: ArrayLike) -> FloatArray:
    """ERF = sqrt((dx/a)^2 + (dy/b)^2) in the obstacle frame (centred on it, x along the road).

    Parameters
    ----------
    dx, dy : array [m]
        Ego position minus obstacle centre, longitudinal and lateral.
    a, b : array [m], > 0
        Semi-axes.

    Returns
    -------
    array [-] >= 0; < 1 inside the ellipse, 1 on it.
    """
    return np.hypot(np.asarray(dx, float) / a, np.asarray(dy, float) / b)


def ellipse_risk(erf: ArrayLike, p: RiskParams) -> FloatArray:
    """Reporting risk R = exp(-alpha_r (ERF - 1)), clipped to 1 inside the ellipse; in (0, 1]."""
    return np.exp(-p.alpha_r * np.maximum(np.asarray(erf, float) - 1.0, 0.0))
