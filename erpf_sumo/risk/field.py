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
    den = 1.0 + e
    return np.where(z >= 0, 1.0 / den, e / den)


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
    # a tiny relative speed overflows to inf, which the cap then clips: no collision course
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ttc = np.where(closing, np.abs(gap) / np.where(closing, np.abs(rel), 1.0), np.inf)
    return np.minimum(ttc, cap)


def time_window_of_hazard(
    gap: ArrayLike, v_ego: ArrayLike, v_obs: ArrayLike, p: RiskParams
) -> FloatArray:
    """Time window of hazard (this project's definition; the paper gives none).

    TWH = min(t_react + v_close / a_max, twh_max),
    v_close = |v_ego - v_obs| if the gap closes (or is zero), else 0.

    Meaning: the time during which the conflict with this neighbour persists even if the
    ego starts resolving it now: a reaction / manoeuvre-onset time, plus the time a
    maximal deceleration a_max needs to cancel the closing speed. While this window is
    open, a lateral deviation of either vehicle (the lateral position uncertainty the
    paper attributes to TWH) can still end in contact; once the closing speed is gone the
    hazard is over. Fast approaches therefore have long windows, equal speeds and
    opening gaps only the reaction time; twh_max bounds it by the planning horizon.

    Parameters
    ----------
    gap : array [m]
        Signed longitudinal centre gap x_obs - x_ego (negative: obstacle behind).
    v_ego, v_obs : array [m/s]
        Longitudinal speeds.
    p : RiskParams

    Returns
    -------
    array [s] in [min(t_react, twh_max), twh_max].
    """
    gap = np.asarray(gap, dtype=float)
    rel = np.asarray(v_ego, float) - np.asarray(v_obs, float)
    v_close = np.where(gap * rel >= 0.0, np.abs(rel), 0.0)
    return np.minimum(p.t_react + v_close / p.a_max, p.twh_max)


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
    EF  = ef_min + ef_gain * (w_ttc*s_T + (1 - w_ttc)*s_W)

    EF lies in (ef_min, ef_min + ef_gain) = (0.5, 3) by default. Since the base semi-axis
    a equals the gap, EF = 1 puts the ego exactly on the ellipse: EF < 1 (no collision
    course, short hazard window) leaves it outside, EF > 1 inside. The paper's threshold
    2.2 means a normalised score of 0.68, e.g. closing at 10 m/s with TTC = 2 s (EF 2.48),
    but not at TTC = 4 s (EF 1.60).

    Parameters
    ----------
    ttc : array [s] (may be +inf)
    twh : array [s]
    p : RiskParams

    Returns
    -------
    array [-] in (ef_min, ef_min + ef_gain).
    """
    s_t = sigmoid((p.ttc_ref - np.asarray(ttc, float)) / p.ttc_scale)
    s_w = sigmoid((np.asarray(twh, float) - p.twh_ref) / p.twh_scale)
    return p.ef_min + p.ef_gain * (p.w_ttc * s_t + (1.0 - p.w_ttc) * s_w)


def scaled_axes(
    a: ArrayLike,
    b: ArrayLike,
    ef: ArrayLike,
    p: RiskParams,
    a_floor: ArrayLike | None = None,
    b_floor: ArrayLike | None = None,
) -> tuple[FloatArray, FloatArray]:
    """EF-scaled semi-axes used in the cost [m].

    a_s = max(min(EF*a, a_cap), a_floor),  b_s = max(min(EF*b, b_cap), b_floor)

    The floors (default ``axis_min``; the snapshot passes half the obstacle's length and
    width) keep a shrunken ellipse (EF < 1) around the obstacle's body.
    """
    ef = np.asarray(ef, float)
    a_floor = p.axis_min if a_floor is None else np.maximum(a_floor, p.axis_min)
    b_floor = p.axis_min if b_floor is None else np.maximum(b_floor, p.axis_min)
    a_s = np.maximum(np.minimum(ef * np.asarray(a, float), p.a_cap), a_floor)
    b_s = np.maximum(np.minimum(ef * np.asarray(b, float), p.b_cap), b_floor)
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
