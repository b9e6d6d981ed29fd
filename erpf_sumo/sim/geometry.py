"""Oriented footprint rectangles: overlap (separating-axis test) and clearance, vectorised.

A footprint is a rectangle with centre (x, y) [m], heading psi [rad, CCW from road x],
length L (along the heading) and width W [m]. Every function compares ONE ego footprint
with M others at once. Up to ``SMALL`` others (the common case: a handful of vehicles in the
sensing radius) :func:`clearance_and_overlap` and :func:`longitudinal_ttc` loop over them in
plain Python floats, which costs less than numpy's per-call overhead; they do the same
floating-point operations in the same order as the array form (cosines and sines are numpy's
in both), so both forms give the same numbers bit for bit. More vehicles, or a non-finite
input, take the array form.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from erpf_sumo.control.safety import CORNER_SIGNS as _SIGNS
from erpf_sumo.control.safety import rectangle_gap_sq

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

SMALL = 8  # up to this many others the Python loop is used


def _vec(a: ArrayLike) -> FloatArray:
    """``a`` as a 1-D float array (itself when it is one)."""
    if isinstance(a, np.ndarray) and a.dtype == np.float64 and a.ndim == 1:
        return a
    return np.atleast_1d(np.asarray(a, dtype=float))


def corners(
    x: ArrayLike, y: ArrayLike, psi: ArrayLike, length: ArrayLike, width: ArrayLike
) -> FloatArray:
    """Corners of M rectangles.

    Returns
    -------
    (M, 4, 2) float [m]
        Counter-clockwise corners in the same frame as (x, y).
    """
    x, y, psi, length, width = (np.atleast_1d(np.asarray(a, dtype=float)) for a in
                                (x, y, psi, length, width))
    c, s = np.cos(psi), np.sin(psi)
    hx = 0.5 * length[:, None] * _SIGNS[None, :, 0]  # (M, 4) body-frame x
    hy = 0.5 * width[:, None] * _SIGNS[None, :, 1]
    out = np.empty((x.shape[0], 4, 2))
    out[..., 0] = x[:, None] + c[:, None] * hx - s[:, None] * hy
    out[..., 1] = y[:, None] + s[:, None] * hx + c[:, None] * hy
    return out


def overlaps(
    ego: tuple[float, float, float, float, float],
    x: ArrayLike, y: ArrayLike, psi: ArrayLike, length: ArrayLike, width: ArrayLike,
) -> BoolArray:
    """Whether the ego footprint strictly overlaps each of M footprints (SAT).

    Parameters
    ----------
    ego : (x, y, psi, length, width)
    x, y, psi, length, width : (M,)

    Returns
    -------
    (M,) bool
        Touching (zero-width intersection) does not count as overlap.
    """
    return clearance_and_overlap(ego, x, y, psi, length, width)[1]


def clearance(
    ego: tuple[float, float, float, float, float],
    x: ArrayLike, y: ArrayLike, psi: ArrayLike, length: ArrayLike, width: ArrayLike,
) -> FloatArray:
    """Footprint-to-footprint distance [m] from the ego to each of M footprints; 0 if they
    overlap.

    For two disjoint convex polygons the minimum distance is attained at a vertex of one
    of them, so the 8 corner-to-rectangle distances of a pair suffice.

    Returns
    -------
    (M,) float [m]
    """
    return clearance_and_overlap(ego, x, y, psi, length, width)[0]


def clearance_and_overlap(
    ego: tuple[float, float, float, float, float],
    x: ArrayLike, y: ArrayLike, psi: ArrayLike, length: ArrayLike, width: ArrayLike,
) -> tuple[FloatArray, BoolArray]:
    """:func:`clearance` and :func:`overlaps` at once, from the same corner coordinates.

    Every corner of the others is expressed in the ego's body frame and every ego corner in
    each other's body frame. There the separating-axis test is an interval test on each
    coordinate (the four axes of the pair are the two frames' axes), and a corner's
    distance to the other rectangle is hypot(max(|u| - L/2, 0), max(|w| - W/2, 0)); the
    smallest of the eight is the distance of two disjoint rectangles (it is attained at a
    corner of one of them).

    Returns
    -------
    clearance : (M,) float [m]
    overlap : (M,) bool
    """
    x = _vec(x)
    if x.shape[0] == 0:
        return np.zeros(0), np.zeros(0, dtype=bool)
    y, psi, length, width = _vec(y), _vec(psi), _vec(length), _vec(width)
    ex, ey, epsi, el, ew = (float(v) for v in ego)
    if x.shape[0] <= SMALL and x.shape == y.shape == psi.shape == length.shape == width.shape:
        lists = (x.tolist(), y.tolist(), psi.tolist(), length.tolist(), width.tolist())
        if math.isfinite(ex + ey + epsi + el + ew + sum(map(sum, lists))):
            return _clearance_and_overlap_small((ex, ey, epsi, el, ew), psi, *lists)
    hl = 0.5 * length
    hw = 0.5 * width
    hle, hwe = 0.5 * el, 0.5 * ew
    d, over = rectangle_gap_sq(x - ex, y - ey, np.cos(epsi), np.sin(epsi), np.cos(psi),
                               np.sin(psi), hle, hwe, hl, hw)
    np.sqrt(d, out=d)
    return d, over


def _clearance_and_overlap_small(
    ego: tuple[float, float, float, float, float], psi_arr: FloatArray, x: list[float],
    y: list[float], psi: list[float], length: list[float], width: list[float],
) -> tuple[FloatArray, BoolArray]:
    """:func:`clearance_and_overlap` of a few others (finite inputs), one at a time in
    Python floats, with the array form's operations in its order.

    The array form's corner coordinates are c + a * (+-h1) + b * (+-h2) over the corner
    signs; a * (-h) is -(a * h) and c + (-p) is c - p exactly, so each corner here is the
    same sum written with the sign folded in."""
    ex, ey, epsi, el, ew = ego
    hle, hwe = 0.5 * el, 0.5 * ew
    ce, se = float(np.cos(epsi)), float(np.sin(epsi))
    cos_o, sin_o = np.cos(psi_arr).tolist(), np.sin(psi_arr).tolist()
    clear: list[float] = []
    over: list[bool] = []
    for xo, yo, lo, wo, co, so in zip(x, y, length, width, cos_o, sin_o, strict=True):
        hl, hw = 0.5 * lo, 0.5 * wo
        dx, dy = xo - ex, yo - ey
        cr = ce * co + se * so  # cos and sin of the relative heading
        sr = ce * so - se * co
        # the other's corners in the ego's frame, signs (+,+), (-,+), (-,-), (+,-)
        cu, p, q = ce * dx + se * dy, cr * hl, sr * hw
        u0, u1, u2, u3 = cu + p - q, cu - p - q, cu - p + q, cu + p + q
        cw, p, q = ce * dy - se * dx, sr * hl, cr * hw
        w0, w1, w2, w3 = cw + p + q, cw - p + q, cw - p - q, cw + p - q
        # the ego's corners in the other's frame
        cu, p, q = -(co * dx + so * dy), cr * hle, sr * hwe
        a0, a1, a2, a3 = cu + p + q, cu - p + q, cu - p - q, cu + p - q
        cw, p, q = so * dx - co * dy, sr * hle, cr * hwe
        b0, b1, b2, b3 = cw - p + q, cw + p + q, cw + p - q, cw - p - q
        apart = (min(u0, u1, u2, u3) >= hle or max(u0, u1, u2, u3) <= -hle
                 or min(w0, w1, w2, w3) >= hwe or max(w0, w1, w2, w3) <= -hwe
                 or min(a0, a1, a2, a3) >= hl or max(a0, a1, a2, a3) <= -hl
                 or min(b0, b1, b2, b3) >= hw or max(b0, b1, b2, b3) <= -hw)
        over.append(not apart)
        if not apart:
            clear.append(0.0)
            continue
        d1 = _corner_min_sq(u0, u1, u2, u3, w0, w1, w2, w3, hle, hwe)
        d2 = _corner_min_sq(a0, a1, a2, a3, b0, b1, b2, b3, hl, hw)
        clear.append(math.sqrt(d2 if d2 < d1 else d1))
    return np.array(clear, dtype=float), np.array(over, dtype=bool)


def _corner_min_sq(u0: float, u1: float, u2: float, u3: float, w0: float, w1: float,
                   w2: float, w3: float, hl: float, hw: float) -> float:
    """:func:`~erpf_sumo.control.safety.corner_dist_sq` of one row: the smallest of
    max(|u| - hl, 0)^2 + max(|w| - hw, 0)^2 over four corners."""
    best = math.inf
    for u, w in ((u0, w0), (u1, w1), (u2, w2), (u3, w3)):
        gx = abs(u) - hl
        gy = abs(w) - hw
        d = (gx * gx if gx > 0.0 else 0.0) + (gy * gy if gy > 0.0 else 0.0)
        if d < best:
            best = d
    return best


def longitudinal_ttc(
    ego_x: float, ego_y: float, ego_v: float, ego_length: float, ego_width: float,
    x: ArrayLike, y: ArrayLike, vx: ArrayLike, length: ArrayLike, width: ArrayLike,
) -> FloatArray:
    """Time to collision [s] with each of M vehicles in the ego's lateral corridor.

    A vehicle counts if its footprint overlaps the ego's laterally (|dy| < (W_e + W_o)/2).
    Ahead (dx > 0): TTC = gap / (v_ego - vx) when the ego closes in; behind: gap /
    (vx - v_ego) when it closes in on the ego; gap is bumper to bumper (clipped at 0).
    Vehicles outside the corridor or with an opening gap get ``inf``.

    Returns
    -------
    (M,) float [s]
    """
    x, y, vx, length, width = _vec(x), _vec(y), _vec(vx), _vec(length), _vec(width)
    if x.shape[0] <= SMALL and x.shape == y.shape == vx.shape == length.shape == width.shape:
        lists = (x.tolist(), y.tolist(), vx.tolist(), length.tolist(), width.tolist())
        ego = (float(ego_x), float(ego_y), float(ego_v), float(ego_length), float(ego_width))
        if math.isfinite(sum(ego) + sum(map(sum, lists))):
            return _longitudinal_ttc_small(ego, *lists)
    dx = x - ego_x
    in_corridor = np.abs(y - ego_y) < 0.5 * (ego_width + width)
    gap = np.maximum(np.abs(dx) - 0.5 * (ego_length + length), 0.0)
    closing = np.where(dx >= 0, ego_v - vx, vx - ego_v)
    with np.errstate(divide="ignore", invalid="ignore"):
        ttc = np.where(in_corridor & (closing > 0), gap / np.where(closing > 0, closing, 1.0),
                       np.inf)
    return ttc


def _longitudinal_ttc_small(ego: tuple[float, float, float, float, float], x: list[float],
                            y: list[float], vx: list[float], length: list[float],
                            width: list[float]) -> FloatArray:
    """:func:`longitudinal_ttc` of a few others (finite inputs), one at a time in Python
    floats, with the array form's operations."""
    ex, ey, ev, el, ew = ego
    out: list[float] = []
    for xo, yo, vo, lo, wo in zip(x, y, vx, length, width, strict=True):
        dx = xo - ex
        closing = ev - vo if dx >= 0 else vo - ev
        if abs(yo - ey) < 0.5 * (ew + wo) and closing > 0:
            gap = abs(dx) - 0.5 * (el + lo)
            out.append((gap if gap > 0.0 else 0.0) / closing)
        else:
            out.append(math.inf)
    return np.array(out, dtype=float)
