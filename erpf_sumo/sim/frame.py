"""The route frame: a curvilinear road frame (s, d) that follows the ego's SUMO route.

The frame's reference line is one chain of lanes along the route: it starts on a lane of the
route's first edge and follows the net's lane connections, through the junction-internal
lanes, to the end of the route (never lane indices: SUMO renumbers the lanes of an edge when a
lane is added on the right). s is the arc length along the reference line minus ``x_origin``;
d is the signed lateral offset (left positive) plus the constant that puts d = 0 on the right
road edge of the route's first edge at its start. On one straight edge this is an affine map
(x along the road, y from the right road edge).

Geometry
--------
The reference line is a polyline P_0 ... P_M. Every vertex carries the mitred normal
m_i = (n_a + n_b) / (1 + n_a . n_b) of its two segments' unit left normals n_a, n_b (the
offset SUMO itself uses for the lanes of an edge), and a point of segment i is

    p(t, d) = P_i + t (P_{i+1} - P_i) + d ((1 - t) m_i + t m_{i+1}),   t in [0, 1].

Both m_i and m_{i+1} have a unit component along the segment's own normal, so d is exactly
the perpendicular distance from the segment, and t follows from a linear equation: the
inverse is exact, per segment, for all segments at once (numpy, no loop over points or
segments). Neighbouring segments share the mitred normal at their common vertex, so the map is
continuous across vertices, leaves no gaps on the outside of a bend, and every lane of an
edge (an offset polyline of the same shape) has constant d. Of the segments whose t is in
[0, 1] (the first and last segments extend beyond the ends of the line) a point takes the one
with the smallest |d|. The heading of the reference, :meth:`RouteFrame.tangent_angle`, is
continuous: linear in s between the bisector headings at the vertices.

Cost: a point first tries the four segments around its nearest vertex (all segments at once
on references of up to 16 segments), and all segments only if none of those holds it.
:meth:`RouteFrame.to_frame` of 12 points takes about 80 us on the bundled curves (139
segments) and 45 us on the merge net (5 segments), best of repeated calls on a shared 2-core
machine (2 to 3 times that while the other core is busy).

The point-mass model in (s, d)
------------------------------
The controllers predict s = s0 + v t, d = d0, which neglects the curvature kappa of the
reference: a car that keeps a lane at offset delta = d - d_ref from the reference (lane centre
of the reference lane at d_ref) covers ds/dt = v / (1 - kappa delta), so after t seconds its s
is ahead of the prediction by v t kappa delta / (1 - kappa delta) (behind on the outside of the
bend, where kappa delta < 0); d stays exact. Measured on the bundled 3-lane curves (3.5 m
lanes, reference on the middle lane, 3 s at 30 m/s, ``tests/sim/test_frame.py``):

    ============  ============  ============
    radius        inner lane    outer lane
    ============  ============  ============
    R = 1000 m    +0.316 m      -0.314 m
    R = 250 m     +1.278 m      -1.243 m
    ============  ============  ============

The relative speed error is |kappa delta| (0.35 % and 1.4 % here). It stops being negligible
against the 2 m clearance the controllers keep once v t |kappa delta| reaches a few tenths of
a metre over the horizon: lane offsets of two or more lanes from the reference on curves of
R < 500 m, or any offset on R < 100 m (ramps, junction turns), where d0 would also have to
follow the change of curvature. The frame itself stays exact there; only the prediction
degrades.

Supported networks
------------------
One-way carriageways (each direction its own edges), any number of lanes and lane widths,
lanes added or ended along the route, curves and chains of edges. Refused with a
:class:`~erpf_sumo.errors.UserError`: an empty route, an edge not in the net, route edges not
connected in order, a route that turns back (its heading turning by more than 120 degrees
within 100 m) and opposite directions sharing one edge's lanes (bidirectional edges).

SUMO conventions handled here: a vehicle's position is the middle of its *front bumper*; its
angle is in degrees, clockwise from north (+y).
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from erpf_sumo.errors import UserError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

_DEDUP = 1e-3  # [m] consecutive reference points closer than this are one point
_KNOT_STEP = 10.0  # [m] largest spacing of the lane table's knots
_KNOT_MERGE = 0.01  # [m] lane ends closer than this share one knot
_TURN_BACK = math.radians(120.0)  # [rad] largest heading change of the route within ...
_TURN_WINDOW = 100.0  # [m] ... this distance along the reference line
_HINT_WINDOW = 150.0  # [m] reference searched either side of the hinted s
_T_TOL = 1e-9  # slack on t in [0, 1] so a point on a vertex belongs to both segments
_NEAR = np.array([-2, -1, 0, 1])  # segments tried first: these, from the nearest vertex
_FULL_SEARCH = 16  # up to this many segments every point tries all of them at once
_TABLES_KEPT = 16  # lane tables kept for frames of the same route (RouteFrame.lanes)


def _wrap(a: FloatArray) -> FloatArray:
    """Angles [rad] to [-pi, pi)."""
    return np.mod(a + np.pi, 2.0 * np.pi) - np.pi


_TWO_PI = 2.0 * math.pi


def _wrap1(a: float) -> float:
    """:func:`_wrap` of one angle [rad]; the same floating-point operations (Python's float
    ``%`` is numpy's ``mod``: fmod, then one addition where the signs differ)."""
    return (a + math.pi) % _TWO_PI - math.pi


def _interp1(x: float, xp: Sequence[float], fp: Sequence[float]) -> float:
    """``np.interp(x, xp, fp)`` of one x, with numpy's arithmetic and its special cases
    (xp increasing, at least two knots): the ends beyond the knots, a knot hit exactly,
    and the second form where the first gives NaN."""
    if x != x:
        return x
    j = bisect_right(xp, x) - 1
    if j < 0:
        return fp[0]
    if j >= len(xp) - 1:
        return fp[-1]
    if xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    out = slope * (x - xp[j]) + fp[j]
    if out != out:
        out = slope * (x - xp[j + 1]) + fp[j + 1]
        if out != out and fp[j] == fp[j + 1]:
            out = fp[j]
    return out


@dataclass(frozen=True)
class LaneTable:
    """The lanes along a route as piecewise-constant tables over the frame's s.

    Lanes are grouped into SLOTS by their frame-d centre: a lane keeps its slot along the
    whole route wherever SUMO renumbers it. Slot 0 is the rightmost slot anywhere along the
    route; slots are ordered by d. Row k holds for s in [s[k], s[k+1]) (the last row up to the
    frame's s_max); absent slots are NaN (``lane_ids`` ""). Only the lanes of the route's
    edges and the junction-internal lanes between consecutive route edges are included.

    Attributes
    ----------
    s : (K,) float [m]
        Increasing knots: every lane start and end, and at least every 10 m.
    centre : (K, L) float [m]
        Frame d of each slot's lane centre (at the middle of the row).
    width : (K, L) float [m]
    speed : (K, L) float [m/s]
        Lane speed limit (``lane.getSpeed()``).
    y_min, y_max : (K,) float [m]
        Right and left road edge d over the row's lanes.
    end_s : (K, L) float [m]
        Frame s where the slot stops continuing along the route (a lane drop, the end of an
        acceleration lane, a diverge the route does not take), evaluated from row k; +inf if
        it runs to s_max, NaN where the slot is absent.
    lane_ids : (K, L) object
        The SUMO lane id of each slot in each row, "" where absent.
    """

    s: FloatArray
    centre: FloatArray
    width: FloatArray
    speed: FloatArray
    y_min: FloatArray
    y_max: FloatArray
    end_s: FloatArray
    lane_ids: NDArray[np.object_]
    _knots: list[float] = field(init=False, repr=False, compare=False)
    _slots: list[tuple[tuple[float, float, float], ...]] = field(init=False, repr=False,
                                                                 compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_knots", np.asarray(self.s, dtype=float).tolist())
        object.__setattr__(self, "_slots", [
            tuple(zip(e, c, w, strict=True)) for e, c, w in
            zip(np.asarray(self.end_s).tolist(), np.asarray(self.centre).tolist(),
                np.asarray(self.width).tolist(), strict=True)])

    def slots(self, k: int) -> tuple[tuple[float, float, float], ...]:
        """Row ``k``'s slots as Python floats: (end s, centre d, width) [m] each, NaN for an
        absent slot."""
        return self._slots[k]

    @property
    def n_slots(self) -> int:
        """Number of lane slots L."""
        return int(self.centre.shape[1])

    def at(self, s: ArrayLike) -> IntArray:
        """Row index of each s (any shape); s before the first knot gives row 0."""
        if isinstance(s, float):
            return np.int64(self.row(s))
        idx = np.asarray(self.s).searchsorted(np.asarray(s, dtype=float), side="right") - 1
        return np.minimum(np.maximum(idx, 0), len(self.s) - 1)

    def row(self, s: float) -> int:
        """:meth:`at` of one s [m], as a Python int (a bisection over the knots)."""
        return min(max(bisect_right(self._knots, s) - 1, 0), len(self._knots) - 1)


class RouteFrame:
    """SUMO x-y <-> curvilinear (s, d) along one route; see the module docstring.

    Build it with :meth:`from_net`. All mapping methods are vectorised: they take arrays of
    any broadcastable shapes and return arrays of that shape.

    Attributes
    ----------
    route : tuple[str, ...]
        The route's edge ids.
    ref_lanes : tuple[str, ...]
        The lane ids the reference line runs along (internal lanes included).
    s_min, s_max : float [m]
        Frame s of the reference line's start and end.
    """

    def __init__(self, points: ArrayLike, route: Sequence[str], point_lanes: Sequence[str],
                 x_origin: float = 0.0) -> None:
        """Frame of the reference polyline ``points`` (N, 2) [m] (SUMO x-y), whose point i
        lies on lane ``point_lanes[i]``; d = 0 on the reference line itself."""
        pts = np.asarray(points, dtype=float)
        keep = np.concatenate([[True], np.hypot(*np.diff(pts, axis=0).T) > _DEDUP])
        pts = pts[keep]
        self._point_lane = [ln for ln, k in zip(point_lanes, keep, strict=True) if k]
        if len(pts) < 2:
            raise UserError(f"route {list(route)}: its lanes have no length; the road frame "
                            "needs a route of at least one edge with a lane longer than 1 mm")
        self.route = tuple(route)
        self.ref_lanes = tuple(dict.fromkeys(point_lanes))
        self._net_lanes: list[_NetLane] = []
        self._x_origin = float(x_origin)
        self._d_offset = 0.0
        self._table: LaneTable | None = None
        self._init_geometry(pts)

    def _init_geometry(self, pts: FloatArray) -> None:
        seg = np.diff(pts, axis=0)
        length = np.hypot(seg[:, 0], seg[:, 1])
        e = seg / length[:, None]
        n = np.stack([-e[:, 1], e[:, 0]], axis=1)
        miter = np.empty_like(pts)
        miter[0], miter[-1] = n[0], n[-1]
        cos_turn = np.einsum("ij,ij->i", n[:-1], n[1:])
        miter[1:-1] = (n[:-1] + n[1:]) / (1.0 + cos_turn)[:, None]
        heading = np.unwrap(np.arctan2(e[:, 1], e[:, 0]))
        vert_heading = np.concatenate([heading[:1], 0.5 * (heading[:-1] + heading[1:]),
                                       heading[-1:]])
        self._P = pts
        self._p0x, self._p0y = pts[:-1, 0].copy(), pts[:-1, 1].copy()
        self._p0c = self._p0x + 1j * self._p0y
        self._ec = e[:, 0] - 1j * e[:, 1]  # multiplying by it rotates a segment onto +x
        self._ex, self._ey = e[:, 0].copy(), e[:, 1].copy()
        self._nx, self._ny = n[:, 0].copy(), n[:, 1].copy()
        self._L = length
        self._m0 = miter[:-1].copy()
        self._m1 = miter[1:].copy()
        self._m0e = np.einsum("ij,ij->i", self._m0, e)
        self._dme = np.einsum("ij,ij->i", self._m1, e) - self._m0e
        self._sk = np.concatenate([[0.0], np.cumsum(length)])
        self._heading = heading
        self._vert_heading = vert_heading
        m = len(length)
        self._t_lo = np.full(m, -_T_TOL)
        self._t_hi = np.full(m, 1.0 + _T_TOL)
        self._t_lo[0] = -np.inf  # the ends extend straight beyond the line
        self._t_hi[-1] = np.inf
        self._pc = pts[:, 0] + 1j * pts[:, 1]
        self._seg = np.stack([self._L, self._dme, self._m0e, self._t_lo, self._t_hi,
                              self._sk[:-1]], axis=1)
        self._geo = np.stack([self._p0c, self._ec], axis=1)
        # the same numbers as Python floats, for the mappings of one point
        self._sk_list: list[float] = self._sk.tolist()
        self._vh_list: list[float] = vert_heading.tolist()
        self._seg_rows: list[tuple[float, ...]] = list(zip(
            length.tolist(), self._p0x.tolist(), self._p0y.tolist(), self._ex.tolist(),
            self._ey.tolist(), self._m0[:, 0].tolist(), self._m0[:, 1].tolist(),
            self._m1[:, 0].tolist(), self._m1[:, 1].tolist(), strict=True))

    # ---------------------------------------------------------------- construction
    @classmethod
    def from_net(cls, net_file: str | Path, route: Sequence[str] | str, *, start_lane: int = 0,
                 x_origin: float = 0.0) -> RouteFrame:
        """Build the frame of ``route`` (edge ids in order) on a ``.net.xml`` file.

        The reference line starts on lane ``start_lane`` of ``route[0]`` and follows lane
        connections to the next route edge, preferring a chain that continues to the end of
        the route (if ``start_lane`` itself ends before, the nearest lane of ``route[0]`` that
        continues) and, among those, the least lateral shift. A string ``route`` is split at
        white space (SUMO's ``edges="..."`` attribute).

        Raises
        ------
        UserError
            Missing file, malformed XML (line and column), empty route, unknown or internal
            edge, route edges not connected, a lane index not on ``route[0]``, a route that
            turns back, or an edge whose opposite direction shares its lanes.
        """
        import sumolib

        path = Path(net_file)
        if not path.is_file():
            raise UserError(f"network file {str(path)!r} not found")
        edges_ids = tuple(route.split()) if isinstance(route, str) else tuple(route)
        if not edges_ids:
            raise UserError("the route is empty: give the ego's route as its edge ids in order "
                            "(at least one edge)")
        net = _read_net(sumolib, path)
        for eid in edges_ids:
            if not net.hasEdge(eid):
                raise UserError(f"{path}: route edge {eid!r} is not in the network")
            if net.getEdge(eid).getFunction() == "internal":
                raise UserError(f"{path}: route edge {eid!r} is a junction-internal edge; "
                                "give the route's normal edges only")
        edges = [net.getEdge(eid) for eid in edges_ids]
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            if b not in a.getOutgoing():
                raise UserError(
                    f"{path}: the route is not connected: no lane of edge {a.getID()!r} leads "
                    f"to edge {b.getID()!r}; give consecutive edges of one SUMO route")
        n0 = edges[0].getLaneNumber()
        if not 0 <= int(start_lane) < n0:
            raise UserError(f"{path}: start lane {start_lane} is not a lane of edge "
                            f"{edges_ids[0]!r} (it has lanes 0 to {n0 - 1})")
        for edge in edges:
            _check_one_way(net, edge, path)

        chain = _reference_chain(net, edges, int(start_lane))
        pts: list[tuple[float, float]] = []
        labels: list[str] = []
        for lane in chain:
            shp = lane.getShape()
            pts.extend((float(p[0]), float(p[1])) for p in shp)
            labels.extend([lane.getID()] * len(shp))
        frame = cls(np.asarray(pts), edges_ids, labels, x_origin)
        frame._check_turn_back(path)
        frame._net_lanes = _route_lanes(net, edges)

        # d = 0 on the right road edge of route[0] at its start.
        lane0 = edges[0].getLane(0)
        shp = np.asarray([p[:2] for p in lane0.getShape()], dtype=float)
        u = shp[1] - shp[0]
        u /= np.hypot(*u)
        right = shp[0] - 0.5 * lane0.getWidth() * np.array([-u[1], u[0]])
        _, d_raw = frame.to_frame(right[0], right[1])
        frame._d_offset = -float(d_raw)
        return frame

    def _check_turn_back(self, path: Path) -> None:
        h = self._heading
        s0 = self._sk[:-1]
        ends = np.searchsorted(s0, self._sk[1:] + _TURN_WINDOW, side="right")
        for i, j in enumerate(ends):
            turn = float(np.ptp(h[i:max(j, i + 1)]))
            if turn > _TURN_BACK:
                raise UserError(
                    f"{path}: route {list(self.route)} turns back (its heading turns by "
                    f"{math.degrees(turn):.0f} degrees within {_TURN_WINDOW:.0f} m from lane "
                    f"{self._point_lane[i]!r}); the road frame follows routes that keep their "
                    f"direction (turning by at most {math.degrees(_TURN_BACK):.0f} degrees "
                    f"within {_TURN_WINDOW:.0f} m)")

    # ---------------------------------------------------------------- properties
    @property
    def s_min(self) -> float:
        """[m] frame s of the reference line's start."""
        return -self._x_origin

    @property
    def s_max(self) -> float:
        """[m] frame s of the reference line's end."""
        return float(self._sk[-1]) - self._x_origin

    @property
    def d_ref(self) -> float:
        """[m] frame d of the reference line itself (the centre of the lane it follows)."""
        return self._d_offset

    @property
    def x_origin(self) -> float:
        """[m] arc length of the reference line at s = 0."""
        return self._x_origin

    # ---------------------------------------------------------------- mapping
    def _project_near(self, q: NDArray[np.complex128], lo: int, hi: int
                      ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        """Raw (arc length, lateral offset) of points q = x + iy (N,), trying only the four
        segments around each point's nearest vertex among vertices lo..hi (``ok`` False where
        none of them holds the point)."""
        dv = np.abs(q[:, None] - self._pc[lo:hi + 1])
        kv = dv.argmin(axis=1)
        kv += lo
        cand = kv[:, None] + _NEAR  # (N, 4) segment indices
        np.maximum(cand, lo, out=cand)
        np.minimum(cand, hi - 1, out=cand)
        seg = self._seg[cand]  # (N, 4, 6)
        geo = self._geo[cand]  # (N, 4, 2): P0, conj(e)
        w = (q[:, None] - geo[..., 0]) * geo[..., 1]
        a, d = w.real, w.imag
        length = seg[..., 0]
        den = d * seg[..., 1]
        den += length
        t = d * seg[..., 2]
        np.subtract(a, t, out=t)
        t /= np.maximum(den, 1e-12)
        cost = np.abs(d)
        cost[(den <= 0.0) | (t < seg[..., 3]) | (t > seg[..., 4])] = np.inf
        j = cost.argmin(axis=1)
        j += np.arange(0, 4 * len(q), 4)  # flat index of each row's pick
        t, d, length, cost = t.ravel()[j], d.ravel()[j], length.ravel()[j], cost.ravel()[j]
        return seg[..., 5].ravel()[j] + t * length, d, cost < np.inf

    def _project(self, q: NDArray[np.complex128], lo: int, hi: int
                 ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        """Raw (arc length, lateral offset) of points q = x + iy (N,), trying every segment
        lo..hi-1."""
        # (q - P0) rotated into each segment's frame: real part along, imaginary part left.
        w = (q[:, None] - self._p0c[lo:hi]) * self._ec[lo:hi]
        a, d = w.real, w.imag
        den = self._L[lo:hi] + d * self._dme[lo:hi]
        t = (a - d * self._m0e[lo:hi]) / np.maximum(den, 1e-12)
        cost = np.abs(d)
        cost[(den <= 0.0) | (t < self._t_lo[lo:hi]) | (t > self._t_hi[lo:hi])] = np.inf
        if hi - lo == 1:  # one segment: every point's pick
            ok = cost[:, 0] < np.inf
            s = self._sk[lo] + t[:, 0] * self._L[lo]
            dd = d[:, 0].copy()
        else:
            k = cost.argmin(axis=1)
            rows = np.arange(len(q))
            ok = cost[rows, k] < np.inf
            s = self._sk[lo:hi][k] + t[rows, k] * self._L[lo:hi][k]
            dd = d[rows, k]
        if not ok.all():
            # Beyond a bend's centre of curvature no segment's strip holds the point: take
            # the nearest point of the polyline instead.
            bad = ~ok
            tc = np.clip(a[bad] / self._L[lo:hi], 0.0, 1.0)
            dist2 = (a[bad] - tc * self._L[lo:hi]) ** 2 + d[bad] ** 2
            kb = np.argmin(dist2, axis=1)
            rb = np.arange(int(bad.sum()))
            s[bad] = self._sk[lo:hi][kb] + tc[rb, kb] * self._L[lo:hi][kb]
            dd[bad] = d[bad][rb, kb]
        return s, dd, ok

    def _hint_window(self, s_hint: ArrayLike) -> tuple[int, int]:
        """Segments lo..hi-1 within 150 m of the hinted s (:meth:`to_frame`)."""
        h = np.asarray(s_hint, dtype=float)
        h_lo = float(h.min()) + self._x_origin - _HINT_WINDOW
        h_hi = float(h.max()) + self._x_origin + _HINT_WINDOW
        lo = max(int(self._sk.searchsorted(h_lo, side="right")) - 1, 0)
        hi = min(max(int(self._sk.searchsorted(h_hi, side="left")), lo + 1), len(self._L))
        return lo, hi

    def to_frame(self, x: ArrayLike, y: ArrayLike, s_hint: ArrayLike | None = None
                 ) -> tuple[FloatArray, FloatArray]:
        """SUMO x-y [m] -> frame (s, d) [m], any broadcastable shapes.

        ``s_hint`` (frame s, scalar or array): search only the reference within 150 m of the
        hinted s (all of it for a point with no segment there). It picks the nearby part of
        a road that comes close to itself and bounds the cost on long routes.
        """
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if x.shape != y.shape:
            x, y = np.broadcast_arrays(x, y)
        shape = x.shape
        q = (x + 1j * y).ravel()
        m = len(self._L)
        lo, hi = 0, m
        if s_hint is not None and self._sk_list[-1] > 2.0 * _HINT_WINDOW:
            if isinstance(s_hint, float) and math.isfinite(s_hint):
                sk = self._sk_list  # bisection: searchsorted of one finite value
                lo = max(bisect_right(sk, s_hint + self._x_origin - _HINT_WINDOW) - 1, 0)
                hi = min(max(bisect_left(sk, s_hint + self._x_origin + _HINT_WINDOW), lo + 1),
                         m)
            else:
                lo, hi = self._hint_window(s_hint)
        if hi - lo <= _FULL_SEARCH:
            s, d, ok = self._project(q, lo, hi)
        else:
            s, d, ok = self._project_near(q, lo, hi)
        if not ok.all():
            s2, d2, ok2 = self._project(q[~ok], lo, hi)
            if (lo > 0 or hi < m) and not ok2.all():
                s2[~ok2], d2[~ok2], _ = self._project(q[~ok][~ok2], 0, m)
            s[~ok], d[~ok] = s2, d2
        return (s - self._x_origin).reshape(shape), (d + self._d_offset).reshape(shape)

    def _segment(self, s: ArrayLike) -> tuple[IntArray, FloatArray, FloatArray]:
        sr = np.asarray(s, dtype=float) + self._x_origin
        k = np.minimum(np.maximum(self._sk.searchsorted(sr, side="right") - 1, 0),
                       len(self._L) - 1)
        return k, sr, (sr - self._sk[k]) / self._L[k]

    def _segment1(self, s: float) -> tuple[int, float]:
        """:meth:`_segment` of one s [m]: the segment index k and t along it."""
        sr = s + self._x_origin
        sk = self._sk_list
        k = min(max(bisect_right(sk, sr) - 1, 0), len(sk) - 2)
        return k, (sr - sk[k]) / self._seg_rows[k][0]

    def xy1(self, s: float, d: float) -> tuple[float, float]:
        """:meth:`to_xy` of one point (Python floats, s and d [m] -> x, y [m]), with the
        same floating-point operations."""
        k, t = self._segment1(s)
        length, p0x, p0y, ex, ey, m0x, m0y, m1x, m1y = self._seg_rows[k]
        dr = d - self._d_offset
        along = t * length
        mx = (1.0 - t) * m0x + t * m1x
        my = (1.0 - t) * m0y + t * m1y
        return p0x + along * ex + dr * mx, p0y + along * ey + dr * my

    def tangent1(self, s: float) -> float:
        """:meth:`tangent_angle` of one s [m] [rad], with the same floating-point
        operations."""
        return _wrap1(_interp1(s + self._x_origin, self._sk_list, self._vh_list))

    def xy_heading1(self, s: float, psi: float) -> float:
        """:meth:`xy_heading` of one frame heading ``psi`` [rad] at one s [m] [rad], with
        the same floating-point operations."""
        return _wrap1(self.tangent1(s) + psi)

    def pose_to_sumo1(self, s: float, d: float, psi: float, length: float
                      ) -> tuple[float, float, float]:
        """:meth:`pose_to_sumo` of one pose (Python floats; front-bumper x, y [m], SUMO
        angle [deg]), with the same floating-point operations. Cosine and sine are
        numpy's, as in the array form."""
        cx, cy = self.xy1(s, d)
        h = self.tangent1(s) + psi
        half = 0.5 * length
        return (cx + half * float(np.cos(h)), cy + half * float(np.sin(h)),
                (90.0 - math.degrees(h)) % 360.0)

    def to_xy(self, s: ArrayLike, d: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Frame (s, d) [m] -> SUMO x-y [m], any broadcastable shapes."""
        if isinstance(s, float) and isinstance(d, float):
            x, y = self.xy1(s, d)
            return np.float64(x), np.float64(y)
        sb, db = np.broadcast_arrays(np.asarray(s, dtype=float), np.asarray(d, dtype=float))
        k, _, t = self._segment(sb)
        dr = db - self._d_offset
        along = t * self._L[k]
        mx = (1.0 - t) * self._m0[k, 0] + t * self._m1[k, 0]
        my = (1.0 - t) * self._m0[k, 1] + t * self._m1[k, 1]
        return (self._p0x[k] + along * self._ex[k] + dr * mx,
                self._p0y[k] + along * self._ey[k] + dr * my)

    def tangent_angle(self, s: ArrayLike) -> FloatArray:
        """Heading of the reference at s [rad, CCW from +x (east), in [-pi, pi)]."""
        if isinstance(s, float):
            return np.float64(self.tangent1(s))
        sr = np.asarray(s, dtype=float) + self._x_origin
        return _wrap(np.interp(sr, self._sk, self._vert_heading))

    def xy_heading(self, s: ArrayLike, psi: ArrayLike) -> FloatArray:
        """True x-y heading [rad, CCW from +x] of a frame heading ``psi`` [rad] at s."""
        if isinstance(s, float) and isinstance(psi, float):
            return np.float64(self.xy_heading1(s, psi))
        return _wrap(self.tangent_angle(s) + np.asarray(psi, dtype=float))

    def vec_to_frame(self, vx: ArrayLike, vy: ArrayLike, s: ArrayLike
                     ) -> tuple[FloatArray, FloatArray]:
        """An x-y vector (e.g. a velocity) at frame s -> components along and left of the
        reference tangent there."""
        th = self.tangent_angle(s)
        c, sn = np.cos(th), np.sin(th)
        vx = np.asarray(vx, dtype=float)
        vy = np.asarray(vy, dtype=float)
        return vx * c + vy * sn, -vx * sn + vy * c

    def sumo_to_pose(self, x_front: ArrayLike, y_front: ArrayLike, angle_deg: ArrayLike,
                     length: ArrayLike, s_hint: ArrayLike | None = None
                     ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """SUMO pose (front-bumper middle [m], angle [deg, clockwise from north]) -> the
        footprint centre's (s, d) [m] and its heading psi relative to the reference tangent
        at that s [rad, CCW]. The centre is found in true x-y, then projected."""
        h = np.radians(90.0 - np.asarray(angle_deg, dtype=float))
        half = 0.5 * np.asarray(length, dtype=float)
        cx = np.asarray(x_front, dtype=float) - half * np.cos(h)
        cy = np.asarray(y_front, dtype=float) - half * np.sin(h)
        s, d = self.to_frame(cx, cy, s_hint)
        return s, d, _wrap(h - self.tangent_angle(s))

    def pose_to_sumo(self, s: ArrayLike, d: ArrayLike, psi: ArrayLike, length: ArrayLike
                     ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Inverse of :meth:`sumo_to_pose`: (front-bumper x, y [m], SUMO angle [deg, 0-360))
        for ``vehicle.moveToXY``."""
        if isinstance(s, float) and isinstance(d, float) and isinstance(psi, float) \
                and isinstance(length, float):
            fx, fy, angle = self.pose_to_sumo1(s, d, psi, length)
            return np.float64(fx), np.float64(fy), np.float64(angle)
        cx, cy = self.to_xy(s, d)
        h = self.tangent_angle(s) + np.asarray(psi, dtype=float)
        half = 0.5 * np.asarray(length, dtype=float)
        return (cx + half * np.cos(h), cy + half * np.sin(h),
                np.mod(90.0 - np.degrees(h), 360.0))

    # ---------------------------------------------------------------- lanes
    def lanes(self) -> LaneTable:
        """The lane slots along the route (built on first use, then cached).

        The table is a function of the reference line, ``x_origin``, the d offset and the
        route's lanes (ids, shapes, widths, speed limits, successors); frames that agree on
        all of them (the runs of one scenario in a process) share one table, built once
        (its arrays are read-only)."""
        if self._table is None:
            key = (self._P.tobytes(), self._x_origin, self._d_offset,
                   tuple((ln.lane_id, ln.shape.shape, ln.shape.tobytes(), ln.width, ln.speed,
                          ln.successors) for ln in self._net_lanes))
            table = _TABLES.pop(key, None)
            if table is None:
                table = _build_table(self, self._net_lanes)
                for name in ("s", "centre", "width", "speed", "y_min", "y_max", "end_s",
                             "lane_ids"):
                    getattr(table, name).flags.writeable = False
            _TABLES[key] = table  # most recently used last
            while len(_TABLES) > _TABLES_KEPT:
                del _TABLES[next(iter(_TABLES))]
            self._table = table
        return self._table

    def lane_index(self, s: ArrayLike, d: ArrayLike) -> IntArray:
        """Slot index containing (s, d), -1 off the road; any broadcastable shapes.

        s beyond the ends of the frame takes the first or last row of the table."""
        if isinstance(s, float) and isinstance(d, float):
            return np.array(self.lane_index1(s, d), dtype=np.int64)
        tab = self.lanes()
        sb, db = np.broadcast_arrays(np.asarray(s, dtype=float), np.asarray(d, dtype=float))
        r = tab.at(sb)
        off = np.abs(db[..., None] - tab.centre[r])
        inside = off <= 0.5 * tab.width[r]  # NaN (absent) compares False
        off = np.where(inside, off, np.inf)
        idx = np.argmin(off, axis=-1)
        return np.where(inside.any(axis=-1), idx, -1).astype(np.int64)

    def lane_index1(self, s: float, d: float) -> int:
        """:meth:`lane_index` of one point (s, d [m]), as a Python int: the nearest slot
        centre among the slots whose half width holds d, the first of equals."""
        tab = self.lanes()
        best, best_off = -1, math.inf
        for i, (_, c, width) in enumerate(tab.slots(tab.row(s))):
            off = abs(d - c)
            if off <= 0.5 * width and off < best_off:  # NaN (absent) compares False
                best, best_off = i, off
        return best


# -------------------------------------------------------------------- net reading
def _read_net(sumolib: Any, path: Path) -> Any:
    """``sumolib.net.readNet`` of ``path`` (internal edges included); XML that sumolib's
    parser rejects (SUMO's own reader may accept it, e.g. trailing NUL bytes) is a
    :class:`UserError` naming the file, line and column."""
    import xml.sax

    try:
        return sumolib.net.readNet(str(path), withInternal=True)
    except xml.sax.SAXParseException as exc:
        raise UserError(
            f"{path}: malformed XML at line {exc.getLineNumber()}, column "
            f"{exc.getColumnNumber() + 1}: {exc.getMessage()}; regenerate the network with "
            "netconvert (or fix the file)") from None


def _check_one_way(net: Any, edge: Any, path: Path) -> None:
    """Refuse an edge whose opposite direction shares its lanes."""
    from sumolib.geomhelper import distancePointToPolygon

    rev = [e for e in edge.getToNode().getOutgoing()
           if e.getToNode() is edge.getFromNode() and e.getFunction() != "internal"]
    if edge.getBidi() is not None and edge.getBidi() not in rev:
        rev.append(edge.getBidi())
    for r in rev:
        for rl in r.getLanes():
            shp = rl.getShape()
            mid = shp[len(shp) // 2] if len(shp) > 2 else (
                tuple((np.asarray(shp[0][:2]) + np.asarray(shp[-1][:2])) / 2.0))
            for ln in edge.getLanes():
                dist = distancePointToPolygon(mid[:2], [p[:2] for p in ln.getShape()])
                if dist < 0.5 * (ln.getWidth() + rl.getWidth()) - 0.01:
                    raise UserError(
                        f"{path}: edge {edge.getID()!r} and its opposite direction "
                        f"{r.getID()!r} share their lanes (a bidirectional edge or both "
                        "directions spread over one centre line); the road frame supports "
                        "one-way carriageways: give each direction its own lanes (netconvert "
                        "spreadType=\"right\")")


def _reference_chain(net: Any, edges: Sequence[Any], start_lane: int) -> list[Any]:
    """Lanes (normal and internal, in order) of the reference line along ``edges``."""
    # continues[i]: lane indices of edges[i] from which a chain reaches the route's end
    continues: list[set[int]] = [set() for _ in edges]
    continues[-1] = {ln.getIndex() for ln in edges[-1].getLanes()}
    for i in range(len(edges) - 2, -1, -1):
        for ln in edges[i].getLanes():
            if any(c.getToLane().getEdge() is edges[i + 1]
                   and c.getToLane().getIndex() in continues[i + 1] for c in ln.getOutgoing()):
                continues[i].add(ln.getIndex())
    if not continues[0]:  # unreachable: the route was checked to be connected
        raise UserError(f"no chain of lanes follows route {[e.getID() for e in edges]}")
    j = min(continues[0], key=lambda k: (abs(k - start_lane), k))
    lane = edges[0].getLane(j)
    chain = [lane]
    for i in range(len(edges) - 1):
        conns = [c for c in lane.getOutgoing() if c.getToLane().getEdge() is edges[i + 1]
                 and c.getToLane().getIndex() in continues[i + 1]]
        end = np.asarray(lane.getShape()[-1][:2])

        def shift(c: Any, end: NDArray[np.float64] = end) -> float:
            return float(np.hypot(*(np.asarray(c.getToLane().getShape()[0][:2]) - end)))

        conn = min(conns, key=shift)
        chain.extend(_via_lanes(net, conn))
        lane = conn.getToLane()
        chain.append(lane)
    return chain


def _via_lanes(net: Any, conn: Any) -> list[Any]:
    """The junction-internal lanes a connection runs through, in order."""
    out: list[Any] = []
    via = conn.getViaLaneID()
    target = conn.getToLane()
    while via and all(v.getID() != via for v in out):
        vl = net.getLane(via)
        out.append(vl)
        nxt = [c for c in vl.getOutgoing() if c.getToLane() is target]
        via = nxt[0].getViaLaneID() if nxt else ""
    return out


@dataclass(frozen=True)
class _NetLane:
    lane_id: str
    shape: FloatArray  # (n, 2) x-y
    width: float
    speed: float
    successors: frozenset[str]


def _route_lanes(net: Any, edges: Sequence[Any]) -> list[_NetLane]:
    """The route's lanes and the internal lanes between consecutive route edges."""
    lanes: dict[str, Any] = {}
    succ: dict[str, set[str]] = {}

    def add(ln: Any) -> None:
        if ln.getID() not in lanes:
            lanes[ln.getID()] = ln
            succ[ln.getID()] = set()

    for i, edge in enumerate(edges):
        for ln in edge.getLanes():
            add(ln)
            if i + 1 == len(edges):
                continue
            for c in ln.getOutgoing():
                if c.getToLane().getEdge() is not edges[i + 1]:
                    continue
                prev = ln.getID()
                for vl in _via_lanes(net, c):
                    add(vl)
                    succ[prev].add(vl.getID())
                    prev = vl.getID()
                succ[prev].add(c.getToLane().getID())
    return [_NetLane(lid, np.asarray([p[:2] for p in ln.getShape()], dtype=float),
                     float(ln.getWidth()), float(ln.getSpeed()), frozenset(succ[lid]))
            for lid, ln in lanes.items()]


# -------------------------------------------------------------------- lane table
_TABLES: dict[tuple[Any, ...], LaneTable] = {}


def _build_table(frame: RouteFrame, net_lanes: Sequence[_NetLane]) -> LaneTable:
    s_lo, s_hi = frame.s_min, frame.s_max
    mapped = []
    skipped: dict[str, frozenset[str]] = {}
    for ln in net_lanes:
        s, d = frame.to_frame(ln.shape[:, 0], ln.shape[:, 1])
        s = np.maximum.accumulate(s)
        if s[-1] - s[0] <= _KNOT_MERGE or s[-1] <= s_lo or s[0] >= s_hi:
            # zero-length internal lanes (a straight node) and lanes beyond the frame's ends
            skipped[ln.lane_id] = ln.successors
            continue
        mapped.append((ln, s, d))

    def through(lane_ids: frozenset[str], seen: frozenset[str] = frozenset()) -> set[str]:
        # successors with the skipped lanes replaced by their own successors
        out: set[str] = set()
        for lid in lane_ids - seen:
            out |= through(skipped[lid], seen | {lid}) if lid in skipped else {lid}
        return out

    succ = [through(ln.successors) for ln, _, _ in mapped]
    br = np.concatenate([[s_lo, s_hi]] + [[s[0], s[-1]] for _, s, _ in mapped])
    br = np.unique(np.clip(br, s_lo, s_hi))
    br = br[np.concatenate([[True], np.diff(br) > _KNOT_MERGE])]
    br[-1] = s_hi
    fine = [br[:1]]
    for a, b in zip(br[:-1], br[1:], strict=True):
        n = max(1, math.ceil((b - a) / _KNOT_STEP - 1e-9))
        fine.append(np.linspace(a, b, n + 1)[1:])
    br = np.concatenate(fine)
    mid = 0.5 * (br[:-1] + br[1:])
    n_rows = len(mid)

    # Per row: the lanes covering its middle and their d there.
    present: list[list[tuple[int, float]]] = [[] for _ in range(n_rows)]
    for li, (_, s, d) in enumerate(mapped):
        rows = np.flatnonzero((mid >= s[0]) & (mid <= s[-1]))
        for r, dv in zip(rows, np.interp(mid[rows], s, d), strict=True):
            present[r].append((li, float(dv)))

    # Slots: a lane keeps its slot; a successor, or a lane at the same d, takes it over.
    slot_d: list[float] = []  # d of each slot's lane in the latest row holding it
    assign: list[dict[int, int]] = [{} for _ in range(n_rows)]  # row: {slot: mapped lane}
    for r in range(n_rows):
        taken: dict[int, float] = {}
        prev = assign[r - 1] if r else {}
        for li, dv in sorted(present[r], key=lambda item: item[1]):
            ln = mapped[li][0]
            tol = 0.5 * ln.width
            slot = next((k for k, pl in prev.items() if pl == li and k not in taken), None)
            if slot is None:
                slot = next((k for k, pl in prev.items() if k not in taken
                             and ln.lane_id in succ[pl]
                             and abs(dv - slot_d[k]) < tol), None)
            if slot is None:
                free = [k for k in range(len(slot_d))
                        if k not in taken and abs(dv - slot_d[k]) < tol]
                slot = min(free, key=lambda k: abs(dv - slot_d[k])) if free else None
            if slot is None:
                dup = [k for k, td in taken.items() if abs(dv - td) < tol]
                if dup:
                    continue  # overlaps a lane already in this row (a diverge's two branches)
                slot = len(slot_d)
                slot_d.append(dv)
            taken[slot] = dv
            slot_d[slot] = dv
            assign[r][slot] = li

    # Order slots by d (median over the rows they hold).
    n_slots = len(slot_d)
    raw_centre = np.full((n_rows, n_slots), np.nan)
    for r in range(n_rows):
        for k, li in assign[r].items():
            raw_centre[r, k] = dict(present[r])[li]
    order = np.argsort(np.nanmedian(raw_centre, axis=0), kind="stable")
    rank = np.empty(n_slots, dtype=np.int64)
    rank[order] = np.arange(n_slots)

    centre = np.full((n_rows, n_slots), np.nan)
    width = np.full((n_rows, n_slots), np.nan)
    speed = np.full((n_rows, n_slots), np.nan)
    lane_ids = np.full((n_rows, n_slots), "", dtype=object)
    lane_of = np.full((n_rows, n_slots), -1, dtype=np.int64)
    for r in range(n_rows):
        for k, li in assign[r].items():
            ln = mapped[li][0]
            c = rank[k]
            centre[r, c] = raw_centre[r, k]
            width[r, c] = ln.width
            speed[r, c] = ln.speed
            lane_ids[r, c] = ln.lane_id
            lane_of[r, c] = li

    end_s = np.full((n_rows, n_slots), np.nan)
    for c in range(n_slots):
        for r in range(n_rows - 1, -1, -1):
            li = lane_of[r, c]
            if li < 0:
                continue
            if r == n_rows - 1:
                end_s[r, c] = np.inf
                continue
            nxt = lane_of[r + 1, c]
            if nxt >= 0 and (nxt == li or mapped[nxt][0].lane_id in succ[li]):
                end_s[r, c] = end_s[r + 1, c]
            else:
                end_s[r, c] = min(float(mapped[li][1][-1]), s_hi)
    with np.errstate(invalid="ignore"):
        lo_edge = centre - 0.5 * width
        hi_edge = centre + 0.5 * width
    any_lane = np.isfinite(centre).any(axis=1)
    y_min = np.where(any_lane, np.nanmin(np.where(any_lane[:, None], lo_edge, 0.0), axis=1),
                     np.nan)
    y_max = np.where(any_lane, np.nanmax(np.where(any_lane[:, None], hi_edge, 0.0), axis=1),
                     np.nan)
    return LaneTable(br[:-1].copy(), centre, width, speed, y_min, y_max, end_s, lane_ids)
