"""Footprint checks of plans against predictions (collision, clearance), the heading bound
on the lateral speed, and the emergency manoeuvres (the emergency stop, the automatic
emergency brake)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from erpf_sumo.control.model import rollout

FloatArray = NDArray[np.float64]


def plan_collides(
    plan_xy: FloatArray,
    pred_xy: FloatArray,
    ego_length: float,
    ego_width: float,
    nb_length: FloatArray,
    nb_width: FloatArray,
    margin_x: float,
    margin_y: float,
) -> bool:
    """True when an axis-aligned ego footprint overlaps any neighbour footprint at any step
    (:func:`footprints_overlap`)."""
    if pred_xy.shape[1] == 0:
        return False
    return bool(np.any(footprints_overlap(plan_xy, pred_xy, ego_length, ego_width, nb_length,
                                          nb_width, margin_x, margin_y)))


def footprints_overlap(
    plan_xy: FloatArray,
    pred_xy: FloatArray,
    ego_length: float,
    ego_width: float,
    nb_length: FloatArray,
    nb_width: FloatArray,
    margin_x: float = 0.0,
    margin_y: float = 0.0,
) -> NDArray[np.bool_]:
    """(K, M): whether the axis-aligned ego footprint at step k overlaps neighbour m's.

    Parameters
    ----------
    plan_xy : (K, 2) ego centres [m]; pred_xy : (K, M, 2) neighbour centres at the same times.
    ego_length, ego_width : float [m]; nb_length, nb_width : (M,) [m]
    margin_x, margin_y : float [m] added to the half-sum of the footprints.
    """
    d = np.abs(pred_xy - plan_xy[:, None, :])  # (K, M, 2)
    hx = 0.5 * (ego_length + np.asarray(nb_length)) + margin_x
    hy = 0.5 * (ego_width + np.asarray(nb_width)) + margin_y
    return (d[:, :, 0] < hx[None, :]) & (d[:, :, 1] < hy[None, :])


def overlapping_at(
    x: float,
    y: float,
    ego_length: float,
    ego_width: float,
    nb_x: FloatArray,
    nb_y: FloatArray,
    nb_length: FloatArray,
    nb_width: FloatArray,
) -> list[int]:
    """Indices of the neighbours (centres ``nb_x``, ``nb_y`` (M,)) whose footprint overlaps
    the ego's at ``(x, y)``: the nonzero entries of :func:`footprints_overlap`'s row for
    this one ego centre, without margins, from the same comparisons on Python floats."""
    L, W = float(ego_length), float(ego_width)
    cols = (np.asarray(a, dtype=float).tolist() for a in (nb_x, nb_y, nb_length, nb_width))
    return [i for i, (nx, ny, nl, nw) in enumerate(zip(*cols, strict=True))
            if abs(nx - x) < 0.5 * (L + nl) and abs(ny - y) < 0.5 * (W + nw)]


def plan_clearance(plan_xy: FloatArray, pred_xy: FloatArray, half: FloatArray) -> FloatArray:
    """Smallest footprint clearance of each plan to any predicted neighbour [m].

    The clearance of two axis-aligned footprints (road frame) is the Euclidean length of
    their per-axis gaps, hypot(max(|dx| - half_x, 0), max(|dy| - half_y, 0)): the bumper gap
    in the same lane, the side gap alongside, the corner-to-corner distance otherwise; 0
    when they overlap.

    Parameters
    ----------
    plan_xy : (..., K, 2) ego centres of one or more plans [m].
    pred_xy : (K, M, 2) neighbour centres at the same K times [m].
    half : (M, 2) half-sums of the ego's and each neighbour's (length, width) [m], or
        (..., K, M, 2) per plan and step.

    Returns
    -------
    (...) the minimum over the K steps and M neighbours; +inf with no neighbour.
    """
    plan_xy = np.asarray(plan_xy, dtype=float)
    if pred_xy.shape[1] == 0:
        return np.full(plan_xy.shape[:-2], np.inf)
    return np.sqrt(clearance_sq(plan_xy, pred_xy, half).min(axis=(-2, -1)))


def turned_extents(t: FloatArray, length: FloatArray | float, width: FloatArray | float
                   ) -> FloatArray:
    """How much further than its road-aligned footprint a ``length`` x ``width`` footprint
    turned to a heading of tan ``t`` >= 0 reaches: (..., 2) extra half length and half width
    [m] of its axis-aligned bounding box, 0.5 (L (cos psi - 1) + W sin psi) and
    0.5 (W (cos psi - 1) + L sin psi)."""
    c = t * t
    c += 1.0
    np.sqrt(c, out=c)
    np.divide(1.0, c, out=c)  # cos(atan t)
    sn = t * c
    c -= 1.0
    out = np.empty(np.shape(t) + (2,))
    out[..., 0] = 0.5 * (length * c + width * sn)
    out[..., 1] = 0.5 * (width * c + length * sn)
    return out


def max_turned_extents(tan_max: float, length: float, width: float) -> FloatArray:
    """The most a ``length`` x ``width`` footprint's axis-aligned box grows at any heading
    within atan(``tan_max``) of the road: (2,) extra half length and half width [m]
    (:func:`turned_extents`; L cos psi + W sin psi peaks at atan(W / L))."""
    psi_max = math.atan(tan_max)

    def peak(a: float, b: float) -> float:  # the largest a cos psi + b sin psi, 0..psi_max
        if math.atan2(b, a) <= psi_max:
            return math.hypot(a, b)
        return a * math.cos(psi_max) + b * math.sin(psi_max)

    return np.array([0.5 * (peak(length, width) - length), 0.5 * (peak(width, length) - width)])


def neighbour_extents(pred_xy: FloatArray, k: int, length: FloatArray, width: FloatArray
                      ) -> FloatArray | None:
    """How much further than their road-aligned footprints the neighbours' footprints,
    turned to the heading of their predicted motion, reach at steps 1..k of ``pred_xy``
    (N+1, M, 2): (k, M, 2) (:func:`turned_extents`). The heading at step j is
    atan(|y_j - y_{j-1}| / (x_j - x_{j-1})) of the prediction, so a car predicted to stop
    at its lane centre is aligned from there on; a car not moving forward counts as
    aligned. None when no neighbour moves across the road in the prediction (all
    aligned)."""
    P = np.asarray(pred_xy, dtype=float)
    dx = P[1 : k + 1, :, 0] - P[:k, :, 0]
    t = np.abs(P[1 : k + 1, :, 1] - P[:k, :, 1])
    if not t.any():
        return None
    fwd = dx > 1e-6
    t = np.divide(t, dx, out=np.zeros_like(t), where=fwd)
    return turned_extents(t, np.asarray(length, dtype=float), np.asarray(width, dtype=float))


def lateral_span(pred_xy: FloatArray, half: FloatArray, y0: FloatArray, k: int
                 ) -> tuple[FloatArray, FloatArray]:
    """The floor's boxes widened to each neighbour's lateral span: at steps 1..k of
    ``pred_xy`` (N+1, M, 2) the centre moves to the middle of the observed ``y0`` (M,) and
    the predicted y, and the half-sums ``half`` ((M, 2) or (k, M, 2)) grow across the road
    by half their distance, so the box covers the footprint at every lateral position in
    between. Returns (pred (N+1, M, 2), half (k, M, 2)); the inputs themselves when
    nobody's prediction leaves its observed y."""
    y0 = np.asarray(y0, dtype=float)
    yp = pred_xy[1 : k + 1, :, 1]
    span = np.abs(yp - y0)
    if not span.any():
        return pred_xy, half
    out = pred_xy.copy()
    out[1 : k + 1, :, 1] = 0.5 * (yp + y0)
    grown = np.broadcast_to(half, (k, y0.size, 2)).copy()
    grown[..., 1] += 0.5 * span
    return out, grown


def clearance_sq(plan_xy: FloatArray, pred_xy: FloatArray, half: FloatArray) -> FloatArray:
    """Squared footprint clearances (..., K, M) of :func:`plan_clearance` (sqrt after the
    minimum: it is monotone)."""
    g = pred_xy - plan_xy[..., :, None, :]  # (..., K, M, 2)
    np.abs(g, out=g)
    g -= half
    np.maximum(g, 0.0, out=g)
    g *= g
    return g[..., 0] + g[..., 1]


#: A rectangle's corners in its body frame, counter-clockwise: (+L/2, +W/2), (-L/2, +W/2), ...
CORNER_SIGNS = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])


def plan_heading_tan(S: FloatArray, k: int, tan_psi: float, psi0: float = 0.0,
                     turn_curvature: float = 0.0) -> FloatArray:
    """Signed tan of the ego's heading at steps 1..k of plans ``S`` (..., N+1, 3): (..., k).

    The heading at step j is the plan's, atan((y_j - y_{j-1}) / (x_j - x_{j-1})) within
    +-atan(tan_psi) (the heading bound), or, where larger in size, what is left of the
    current heading ``psi0`` [rad] after turning back at ``turn_curvature`` [1/m] over the
    metres driven since, with its sign: at low speed a car cannot straighten within the
    step it stops moving sideways.
    """
    S = np.asarray(S, dtype=float)
    ds = S[..., 1 : k + 1, 0] - S[..., :k, 0]
    t = S[..., 1 : k + 1, 1] - S[..., :k, 1]
    t /= np.maximum(ds, 1e-9)
    np.clip(t, -tan_psi, tan_psi, out=t)
    if psi0 != 0.0:
        left = abs(psi0) - turn_curvature * np.cumsum(ds, axis=-1)
        np.clip(left, 0.0, math.atan(tan_psi), out=left)
        tl = np.tan(left)
        keep = tl > np.abs(t)
        t[keep] = math.copysign(1.0, psi0) * tl[keep]
    return t


def prediction_heading_tan(pred_xy: FloatArray, k: int) -> FloatArray:
    """Signed tan of each neighbour's heading at steps 1..k of ``pred_xy`` (N+1, M, 2):
    dy / dx of its predicted motion, 0 (aligned) where it does not move forward: (k, M)."""
    P = np.asarray(pred_xy, dtype=float)
    dx = P[1 : k + 1, :, 0] - P[:k, :, 0]
    dy = P[1 : k + 1, :, 1] - P[:k, :, 1]
    return np.divide(dy, dx, out=np.zeros_like(dy), where=dx > 1e-6)


def turned_clearance_sq(plan_xy: FloatArray, tan_e: FloatArray, pred_xy: FloatArray,
                        tan_n: FloatArray, ego_size: tuple[float, float],
                        nb_length: FloatArray, nb_width: FloatArray, *,
                        aligned_half: FloatArray | None = None, cutoff: float = math.inf,
                        reach: float = 0.0) -> FloatArray:
    """Squared footprint clearances (..., K, M) of turned rectangles: the ego's
    (``ego_size`` = length, width [m]) centred at ``plan_xy`` (..., K, 2) at heading
    atan(``tan_e``) (..., K), to each neighbour's (``nb_length``, ``nb_width`` (M,))
    centred at ``pred_xy`` (K, M, 2) at heading atan(``tan_n``) (K, M); 0 where they
    overlap (:func:`rectangle_gap_sq`).

    With ``aligned_half`` (M, 2) or (K, M, 2), the half-sums of the road-aligned footprints
    (the neighbours' turned boxes with ``floor_nb_heading``), each pair keeps the nearer of
    the turned rectangles and the aligned footprints: the plant's heading lags the plan's,
    so the footprint can be anywhere between the two. A finite ``cutoff`` [m] then measures
    as rectangles only the pairs whose aligned clearance is below ``cutoff + reach``,
    ``reach`` [m] being at least how much further the turned ego reaches (the length of
    :func:`max_turned_extents`); the others keep their aligned clearance, which is then
    at least the cutoff, as the exact one is (all a floor of ``cutoff`` needs).
    """
    hle, hwe = 0.5 * ego_size[0], 0.5 * ego_size[1]
    hl = 0.5 * np.asarray(nb_length, dtype=float)
    hw = 0.5 * np.asarray(nb_width, dtype=float)
    if aligned_half is None or not math.isfinite(cutoff):
        d = pred_xy - plan_xy[..., :, None, :]  # (..., K, M, 2)
        sq = rectangle_gap_sq(d[..., 0], d[..., 1], *_cos_sin(tan_e[..., None]),
                              *_cos_sin(tan_n), hle, hwe, hl, hw)[0]
        if aligned_half is not None:
            np.minimum(sq, clearance_sq(plan_xy, pred_xy, aligned_half), out=sq)
        return sq
    sq = clearance_sq(plan_xy, pred_xy, aligned_half)
    near = sq < (cutoff + reach) ** 2
    if near.any():
        idx = np.nonzero(near)
        lead, kk, mm = idx[:-1], idx[-2], idx[-1]
        d = pred_xy[kk, mm] - plan_xy[lead]  # (P, 2)
        turned = rectangle_gap_sq(d[:, 0], d[:, 1], *_cos_sin(tan_e[lead]),
                                  *_cos_sin(tan_n[kk, mm]), hle, hwe, hl[mm], hw[mm])[0]
        np.minimum(turned, sq[near], out=turned)
        sq[near] = turned
    return sq


def rectangle_gap_sq(dx: FloatArray, dy: FloatArray, ce: FloatArray | float,
                     se: FloatArray | float, co: FloatArray, so: FloatArray, hle: float,
                     hwe: float, hl: FloatArray, hw: FloatArray
                     ) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Squared distance (...) of two turned rectangles, 0 where they overlap, and whether
    they overlap: the ego's (half length and width ``hle``, ``hwe`` [m]) at the heading of
    cos ``ce``, sin ``se``, and another (``hl``, ``hw``) at cos ``co``, sin ``so``, whose
    centre is (``dx``, ``dy``) from the ego's [m]; every argument broadcast elementwise.

    Each rectangle's corners are taken into the other's body frame: there the separating
    axis test is an interval test per coordinate (the four axes of the pair are the two
    frames' axes), and a corner's squared distance to the rectangle is max(|u| - l, 0)^2 +
    max(|w| - h, 0)^2; the least of the eight is the distance of two disjoint rectangles
    (it is attained at a corner of one of them). The planner's floor and the runner's
    clearance (:func:`erpf_sumo.sim.geometry.clearance_and_overlap`) both use it.
    """
    cr = (ce * co + se * so)[..., None]  # the relative heading's cos and sin (..., 1)
    sr = (ce * so - se * co)[..., None]
    hl = np.asarray(hl, dtype=float)[..., None]
    hw = np.asarray(hw, dtype=float)[..., None]
    ax, ay = hl * CORNER_SIGNS[:, 0], hw * CORNER_SIGNS[:, 1]  # the other's corners
    u = (ce * dx + se * dy)[..., None] + cr * ax - sr * ay  # ... in the ego's frame
    w = (ce * dy - se * dx)[..., None] + sr * ax + cr * ay
    bx, by = hle * CORNER_SIGNS[:, 0], hwe * CORNER_SIGNS[:, 1]  # the ego's corners
    u2 = -(co * dx + so * dy)[..., None] + cr * bx + sr * by  # ... in the other's frame
    w2 = (so * dx - co * dy)[..., None] - sr * bx + cr * by
    apart = ((u.min(-1) >= hle) | (u.max(-1) <= -hle) | (w.min(-1) >= hwe)
             | (w.max(-1) <= -hwe) | (u2.min(-1) >= hl[..., 0]) | (u2.max(-1) <= -hl[..., 0])
             | (w2.min(-1) >= hw[..., 0]) | (w2.max(-1) <= -hw[..., 0]))
    d = np.minimum(corner_dist_sq(u, w, hle, hwe), corner_dist_sq(u2, w2, hl, hw))
    d[~apart] = 0.0
    return d, ~apart


def _cos_sin(t: FloatArray) -> tuple[FloatArray, FloatArray]:
    """cos and sin of atan(t)."""
    c = 1.0 / np.sqrt(1.0 + t * t)
    return c, t * c


def corner_dist_sq(u: FloatArray, w: FloatArray, hl: FloatArray | float,
                   hw: FloatArray | float) -> FloatArray:
    """Least squared distance (...) of corners (..., 4) at body-frame (u, w) to a centred
    rectangle of half sizes (hl, hw) (0 inside it)."""
    gx = np.abs(u)
    gx -= hl
    np.maximum(gx, 0.0, out=gx)
    gy = np.abs(w)
    gy -= hw
    np.maximum(gy, 0.0, out=gy)
    gx *= gx
    gy *= gy
    gx += gy
    return gx.min(axis=-1)


def emergency_inputs(v0: float, N: int, dt: float, a_min: float) -> FloatArray:
    """Brake at ``a_min`` down to standstill, v_y = 0 (hold the lane): inputs (N, 2).

    The last braking step uses the deceleration that reaches exactly v = 0, so the plan never
    reverses. Comfort (step-change) bounds are deliberately ignored: this is an emergency.
    """
    k = np.arange(N, dtype=float)
    v_start = np.maximum(v0 + a_min * dt * k, 0.0)
    a = np.maximum(a_min, -v_start / dt)
    U = np.zeros((N, 2))
    U[:, 0] = a
    return U


def emergency_plan(
    s0: FloatArray, N: int, dt: float, a_min: float
) -> tuple[FloatArray, FloatArray]:
    """Inputs (N, 2) and states (N+1, 3) of :func:`emergency_inputs` from ``s0``."""
    U = emergency_inputs(float(s0[2]), N, dt, a_min)
    return U, rollout(s0, U, dt)


def heading_bound(v: FloatArray, tan_psi: float, dt: float = 0.0, turn_curvature: float = 0.0,
                  brake: float = np.inf) -> FloatArray:
    """The largest |v_y,k| (..., N) that the heading bound allows along speeds ``v``
    (..., N+1): tan(psi_max) max(min(v_k, v_{k+1}), 0), so that atan2(v_y,k, v) <= psi_max
    at every speed between the step's start and end; inf with the bound off [m/s].

    With ``turn_curvature`` kappa > 0 [1/m] (and the step ``dt`` [s]) the heading must also
    come back to the road's before the plan stops, as a car turning back at kappa per metre
    can: psi_k <= kappa D_k, D_k the distance driven after step k, dt (v_j + v_{j+1}) / 2
    over the remaining steps plus v_N^2 / (2 ``brake``) beyond the horizon (braking at
    ``brake`` [m/s^2] from its last speed). It binds only within psi_max / kappa of a stop
    (1 m at 0.2 rad and 0.2 / m) and leaves the bound unchanged elsewhere
    (:func:`straighten_tan`)."""
    v = np.asarray(v, dtype=float)
    if not math.isfinite(tan_psi):
        return np.full(v[..., 1:].shape, np.inf)
    vmin = np.minimum(v[..., :-1], v[..., 1:])
    np.maximum(vmin, 0.0, out=vmin)
    b = tan_psi * vmin
    if turn_curvature > 0.0 and vmin.any():  # at rest throughout the bound is 0 already
        t = straighten_tan(v, tan_psi, dt, turn_curvature, brake)
        if t is not None:
            np.minimum(b, t * vmin, out=b)
    return b


def straighten_tan(v: FloatArray, tan_psi: float, dt: float, turn_curvature: float,
                   brake: float) -> FloatArray | None:
    """tan of the largest heading after each step (..., N) of speeds ``v`` (..., N+1) from
    which a car turning back at ``turn_curvature`` is aligned when it stops, where that is
    below psi_max, and tan(psi_max) elsewhere; None where it is nowhere below (the usual
    case: a plan that does not come close to a stop). See :func:`heading_bound`."""
    psi_max = math.atan(tan_psi)
    # a plan ending at least this fast still drives psi_max / kappa after its horizon
    fast = math.sqrt(2.0 * brake * psi_max / turn_curvature)
    if (float(v[-1]) >= fast) if v.ndim == 1 else bool((v[..., -1] >= fast).all()):
        return None
    vp = np.maximum(v, 0.0)
    tail = vp[..., -1] ** 2 / (2.0 * brake)
    seg = 0.5 * dt * (vp[..., :-1] + vp[..., 1:])  # (..., N) metres driven in each step
    after = np.empty(seg.shape)
    after[..., -1] = 0.0
    seg[..., :0:-1].cumsum(axis=-1, out=after[..., -2::-1])  # sum over j > k
    after += tail[..., None]
    after *= turn_curvature
    bind = after < psi_max
    if not bind.any():
        return None
    return np.where(bind, np.tan(np.minimum(after, psi_max)), tan_psi)


#: Time constant of the automatic emergency brake's return to the lane centre [s].
AEB_TAU_Y = 1.0


def aeb_inputs(
    s0: FloatArray, u_prev: FloatArray | None, N: int, dt: float, *, a_min: float,
    da_max: float, vy_max: float, dvy_max: float, tan_psi: float, y_centre: float,
    turn_curvature: float = 0.0,
) -> FloatArray:
    """The automatic emergency brake: inputs (N, 2) that brake in lane to a standstill.

    Longitudinal: a ramps down from the previous input at the step-change bound ``da_max``
    to ``a_min`` (at once without a previous input), and is never positive (from a positive
    previous acceleration it drops to 0 at once); the step that reaches v = 0 takes the
    deceleration that ends exactly there, and the plan then stays at rest. Lateral: v_y
    returns to ``y_centre`` (v_y = (y_centre - y) / AEB_TAU_Y), within ``vy_max``, within
    ``dvy_max`` per step of the previous v_y where the heading bound allows it, and always
    within the heading bound (:func:`heading_bound`, straightening before the stop with
    ``turn_curvature`` > 0), so at rest there is no sideways motion.
    """
    v0, y = float(s0[2]), float(s0[1])
    if u_prev is None:
        a = np.full(N, a_min)
    else:
        a = u_prev[0] - da_max * np.arange(1, N + 1, dtype=float)
        np.maximum(a_min, a, out=a)
    np.minimum(a, 0.0, out=a)
    v = np.empty(N + 1)
    v[0] = v0
    vk = v[1:]
    a.cumsum(out=vk)
    vk *= dt
    vk += v0
    np.maximum(vk, 0.0, out=vk)
    U = np.empty((N, 2))
    np.subtract(vk, v[:-1], out=U[:, 0])
    U[:, 0] /= dt
    b = heading_bound(v, tan_psi, dt, turn_curvature, -a_min)
    b = np.minimum(b, vy_max, out=b).tolist()
    vys = []
    vy_prev = None if u_prev is None else float(u_prev[1])
    for bj in b:  # feedback on y: a short loop over Python floats, on the fallback path only
        vy = (y_centre - y) / AEB_TAU_Y
        if vy_prev is not None:
            vy = min(max(vy, vy_prev - dvy_max), vy_prev + dvy_max)
        vy = min(max(vy, -bj), bj)
        vys.append(vy)
        y += dt * vy
        vy_prev = vy
    U[:, 1] = vys
    return U
