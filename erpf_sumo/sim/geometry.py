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


def _axes(psi: FloatArray) -> FloatArray:
    """(M, 2, 2) unit axes (heading, left normal) of M rectangles."""
    c, s = np.cos(psi), np.sin(psi)
    out = np.empty((psi.shape[0], 2, 2))
    out[:, 0, 0], out[:, 0, 1], out[:, 1, 0], out[:, 1, 1] = c, s, -s, c
    return out


def _sat(ce: FloatArray, psi_e: float, co: FloatArray, psi_o: FloatArray) -> BoolArray:
    """Strict overlap of the ego corners ce (4, 2) with M rectangles' corners co (M, 4, 2)."""
    m = co.shape[0]
    ax = np.concatenate(
        [np.broadcast_to(_axes(np.array([psi_e])), (m, 2, 2)), _axes(psi_o)], axis=1
    )  # (M, 4 axes, 2)
    pe = np.einsum("mad,kd->mak", ax, ce)  # (M, 4 axes, 4 corners)
    po = np.einsum("mad,mkd->mak", ax, co)
    separated = (pe.max(-1) <= po.min(-1)) | (po.max(-1) <= pe.min(-1))  # (M, 4)
    return ~separated.any(axis=1)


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


def _point_segment_dist(p: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Distance of points p (..., 2) to segments a-b (..., 2), broadcasting."""
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, -1) / np.maximum(np.sum(ab * ab, -1), 1e-12), 0.0, 1.0)
    d = p - (a + t[..., None] * ab)
    return np.sqrt(np.sum(d * d, -1))


def clearance(
    ego: tuple[float, float, float, float, float],
    x: ArrayLike, y: ArrayLike, psi: ArrayLike, length: ArrayLike, width: ArrayLike,
) -> FloatArray:
    """Footprint-to-footprint distance [m] from the ego to each of M footprints; 0 if they
    overlap.

    For two disjoint convex polygons the minimum distance is attained between a vertex of
    one and an edge of the other, so 2 x 4 x 4 point-segment distances per pair suffice.

    Returns
    -------
    (M,) float [m]
    """
    return clearance_and_overlap(ego, x, y, psi, length, width)[0]


def clearance_and_overlap(
    ego: tuple[float, float, float, float, float],
    x: ArrayLike, y: ArrayLike, psi: ArrayLike, length: ArrayLike, width: ArrayLike,
) -> tuple[FloatArray, BoolArray]:
    """:func:`clearance` and :func:`overlaps` at once (corners computed once).

    Returns
    -------
    clearance : (M,) float [m]
    overlap : (M,) bool
    """
    x = np.atleast_1d(np.asarray(x, dtype=float))
    if x.shape[0] == 0:
        return np.zeros(0), np.zeros(0, dtype=bool)
    psi_o = np.atleast_1d(np.asarray(psi, dtype=float))
    ce = corners(*ego)[0]  # (4, 2)
    co = corners(x, y, psi_o, length, width)  # (M, 4, 2)
    over = _sat(ce, float(ego[2]), co, psi_o)
    ea, eb = ce, np.roll(ce, -1, axis=0)  # ego edges (4, 2)
    oa, ob = co, np.roll(co, -1, axis=1)  # other edges (M, 4, 2)
    # ego corners (k) to other edges (j): (M, 4k, 4j)
    d1 = _point_segment_dist(ce[None, :, None, :], oa[:, None, :, :], ob[:, None, :, :])
    # other corners (k) to ego edges (j): (M, 4k, 4j)
    d2 = _point_segment_dist(co[:, :, None, :], ea[None, None, :, :], eb[None, None, :, :])
    d = np.minimum(d1.min(axis=(1, 2)), d2.min(axis=(1, 2)))
    return np.where(over, 0.0, d), over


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
