"""Oriented footprint rectangles: overlap (separating-axis test) and clearance, vectorised.

A footprint is a rectangle with centre (x, y) [m], heading psi [rad, CCW from road x],
length L (along the heading) and width W [m]. Every function compares ONE ego footprint
with M others at once; no Python loop over vehicles.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

# Corner pattern in the body frame, counter-clockwise: (+L/2,+W/2), (-L/2,+W/2), ...
_SIGNS = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])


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
    x = np.atleast_1d(np.asarray(x, dtype=float))
    if x.shape[0] == 0:
        return np.zeros(0), np.zeros(0, dtype=bool)
    y = np.atleast_1d(np.asarray(y, dtype=float))
    psi = np.atleast_1d(np.asarray(psi, dtype=float))
    hl = 0.5 * np.atleast_1d(np.asarray(length, dtype=float))
    hw = 0.5 * np.atleast_1d(np.asarray(width, dtype=float))
    ex, ey, epsi, el, ew = (float(v) for v in ego)
    hle, hwe = 0.5 * el, 0.5 * ew
    ce, se = np.cos(epsi), np.sin(epsi)
    co, so = np.cos(psi), np.sin(psi)
    dx, dy = x - ex, y - ey
    cr = (ce * co + se * so)[:, None]  # cos and sin of the relative heading psi - epsi
    sr = (ce * so - se * co)[:, None]
    # the others' corners in the ego's frame (M, 4)
    ax, ay = hl[:, None] * _SIGNS[:, 0], hw[:, None] * _SIGNS[:, 1]
    u = (ce * dx + se * dy)[:, None] + cr * ax - sr * ay
    w = (ce * dy - se * dx)[:, None] + sr * ax + cr * ay
    # the ego's corners in each other's frame (M, 4)
    bx, by = hle * _SIGNS[:, 0], hwe * _SIGNS[:, 1]
    u2 = -(co * dx + so * dy)[:, None] + cr * bx + sr * by
    w2 = (so * dx - co * dy)[:, None] - sr * bx + cr * by
    apart = ((u.min(1) >= hle) | (u.max(1) <= -hle) | (w.min(1) >= hwe) | (w.max(1) <= -hwe)
             | (u2.min(1) >= hl) | (u2.max(1) <= -hl) | (w2.min(1) >= hw)
             | (w2.max(1) <= -hw))
    d = np.minimum(_corner_dist_sq(u, w, hle, hwe),
                   _corner_dist_sq(u2, w2, hl[:, None], hw[:, None]))
    np.sqrt(d, out=d)
    d[~apart] = 0.0
    return d, ~apart


def _corner_dist_sq(u: FloatArray, w: FloatArray, hl: FloatArray | float,
                    hw: FloatArray | float) -> FloatArray:
    """Smallest squared distance (M,) of corners (M, 4) at body-frame (u, w) to a centred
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
    return gx.min(axis=1)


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
    x, y, vx, length, width = (np.atleast_1d(np.asarray(a, dtype=float)) for a in
                               (x, y, vx, length, width))
    dx = x - ego_x
    in_corridor = np.abs(y - ego_y) < 0.5 * (ego_width + width)
    gap = np.maximum(np.abs(dx) - 0.5 * (ego_length + length), 0.0)
    closing = np.where(dx >= 0, ego_v - vx, vx - ego_v)
    with np.errstate(divide="ignore", invalid="ignore"):
        ttc = np.where(in_corridor & (closing > 0), gap / np.where(closing > 0, closing, 1.0),
                       np.inf)
    return ttc
