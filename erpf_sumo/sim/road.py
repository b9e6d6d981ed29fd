"""The road frame: the ONE place where SUMO x-y coordinates map to the controllers' frame.

The road frame (see :mod:`erpf_sumo.control.base`) has x along the road in the direction
of travel and y to the left, with y = 0 on the right road edge. It is derived from the
network's own lane shapes and widths (never from constants), so any straight multi-lane
highway works, whatever its coordinates, orientation, lane count or lane width.

Only straight edges are supported today: :meth:`RoadFrame.from_lanes` checks that every
lane shape is straight and parallel. A curved road would replace the affine map in
:meth:`to_road` / :meth:`to_sumo` by a projection onto a reference polyline; callers
(the runner, hooks, plots) only use these methods, so nothing else would change.

SUMO conventions handled here: a vehicle's position is the middle of its *front bumper*;
its angle is in degrees, clockwise from north (+y).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from erpf_sumo.control.base import Road
from erpf_sumo.errors import UserError

FloatArray = NDArray[np.float64]

_STRAIGHT_TOL = 0.05  # [m] largest deviation of a lane shape point from a straight line


@dataclass(frozen=True)
class RoadFrame:
    """Affine map between SUMO x-y and the road frame of one straight multi-lane edge.

    Attributes
    ----------
    edge_id : str
        The SUMO edge the frame was built from.
    origin : (2,) float [m]
        SUMO x-y of the road-frame point (x_offset, 0): the right road edge at the start
        of the edge.
    direction : (2,) float
        Unit vector of the direction of travel in SUMO coordinates.
    lane_centres : (L,) float [m]
        Road-frame y of each lane centre, rightmost (SUMO lane index 0) first.
    lane_widths : (L,) float [m]
    length : float [m]
        Length of the edge along the direction of travel.
    x_offset : float [m]
        Distance along the edge of the road-frame x origin (road x = s - x_offset).
    """

    edge_id: str
    origin: FloatArray
    direction: FloatArray
    lane_centres: FloatArray
    lane_widths: FloatArray
    length: float
    x_offset: float = 0.0

    def __post_init__(self) -> None:
        if abs(float(np.hypot(*self.direction)) - 1.0) > 1e-9:
            raise ValueError(f"RoadFrame.direction must be a unit vector, got {self.direction}")
        if len(self.lane_centres) == 0 or len(self.lane_centres) != len(self.lane_widths):
            raise ValueError("RoadFrame needs one width per lane centre and at least one lane")
        if np.any(np.diff(self.lane_centres) <= 0):
            raise ValueError(f"lane centres must increase to the left: {self.lane_centres}")

    # ---------------------------------------------------------------- construction
    @staticmethod
    def from_lanes(
        edge_id: str,
        shapes: Sequence[Sequence[tuple[float, float]]],
        widths: Sequence[float],
        x_offset: float = 0.0,
    ) -> RoadFrame:
        """Build the frame from lane shapes (SUMO x-y polylines) and widths, lane 0 first.

        Raises
        ------
        UserError
            A lane shape is not straight, or the lanes are not parallel and adjacent.
        """
        if not shapes:
            raise UserError(f"edge {edge_id!r} has no lanes")
        pts0 = np.asarray(shapes[0], dtype=float)
        d = pts0[-1] - pts0[0]
        length = float(np.hypot(*d))
        if length <= 0:
            raise UserError(f"edge {edge_id!r}: lane 0 has zero length")
        e = d / length
        n = np.array([-e[1], e[0]])  # left normal
        w = np.asarray(widths, dtype=float)
        offsets = np.empty(len(shapes))
        for i, shp in enumerate(shapes):
            pts = np.asarray(shp, dtype=float)
            rel = pts - pts0[0]
            lat = rel @ n
            if np.ptp(lat) > _STRAIGHT_TOL:
                raise UserError(
                    f"edge {edge_id!r}, lane {i}: the lane shape is not straight (lateral "
                    f"deviation {np.ptp(lat):.2f} m); only straight highway edges are supported"
                )
            offsets[i] = float(np.mean(lat))
        # Right road edge: half the rightmost lane's width to the right of its centre.
        right_edge = offsets[0] - w[0] / 2.0
        centres = offsets - right_edge
        expected = np.concatenate([[w[0] / 2.0], w[0] + np.cumsum(w[1:]) - w[1:] / 2.0])
        if np.max(np.abs(centres - expected)) > 0.1:
            raise UserError(
                f"edge {edge_id!r}: lanes are not adjacent (centres {np.round(centres, 2)} m, "
                f"expected {np.round(expected, 2)} m from the widths)"
            )
        origin = pts0[0] + right_edge * n
        return RoadFrame(edge_id, origin, e, centres, w, length, float(x_offset))

    @staticmethod
    def from_traci(tc: Any, edge_id: str | None = None, x_offset: float = 0.0) -> RoadFrame:
        """Build the frame from a running simulation (libsumo or traci module ``tc``).

        ``edge_id`` None picks the non-internal edge with the most lanes (ties: the longest).
        """
        if edge_id is None:
            edges = [e for e in tc.edge.getIDList() if not e.startswith(":")]
            if not edges:
                raise UserError("the network has no edges")

            def key(e: str) -> tuple[int, float]:
                return (tc.edge.getLaneNumber(e), tc.lane.getLength(f"{e}_0"))

            edge_id = max(edges, key=key)
        try:
            nl = tc.edge.getLaneNumber(edge_id)
        except Exception as exc:  # libsumo.TraCIException
            raise UserError(f"edge {edge_id!r} is not in the network: {exc}") from None
        lanes = [f"{edge_id}_{i}" for i in range(nl)]
        return RoadFrame.from_lanes(
            edge_id,
            [tc.lane.getShape(ln) for ln in lanes],
            [tc.lane.getWidth(ln) for ln in lanes],
            x_offset,
        )

    @staticmethod
    def from_net_file(
        net_file: str | Path, edge_id: str | None = None, x_offset: float = 0.0
    ) -> RoadFrame:
        """Build the frame from a ``.net.xml`` file (sumolib; no simulation needed)."""
        import sumolib

        path = Path(net_file)
        if not path.is_file():
            raise UserError(f"network file {str(path)!r} not found")
        net = sumolib.net.readNet(str(path))
        if edge_id is None:
            edges = [e for e in net.getEdges() if e.getFunction() != "internal"]
            if not edges:
                raise UserError(f"{path}: the network has no edges")
            edge = max(edges, key=lambda e: (e.getLaneNumber(), e.getLength()))
        else:
            if not net.hasEdge(edge_id):
                raise UserError(f"{path}: edge {edge_id!r} is not in the network")
            edge = net.getEdge(edge_id)
        lanes = edge.getLanes()
        return RoadFrame.from_lanes(
            edge.getID(), [ln.getShape() for ln in lanes], [ln.getWidth() for ln in lanes],
            x_offset,
        )

    # ---------------------------------------------------------------- geometry
    @property
    def normal(self) -> FloatArray:
        """(2,) unit vector to the left of the direction of travel, SUMO coordinates."""
        return np.array([-self.direction[1], self.direction[0]])

    @property
    def y_min(self) -> float:
        """[m] right road edge."""
        return 0.0

    @property
    def y_max(self) -> float:
        """[m] left road edge."""
        return float(self.lane_centres[-1] + self.lane_widths[-1] / 2.0)

    @property
    def lane_width(self) -> float:
        """[m] mean lane width (the lanes' own widths are in :attr:`lane_widths`)."""
        return float(np.mean(self.lane_widths))

    @property
    def x_end(self) -> float:
        """[m] road-frame x of the end of the edge."""
        return self.length - self.x_offset

    def as_road(self) -> Road:
        """The controllers' view of this road."""
        return Road(self.y_min, self.y_max, self.lane_centres.copy(), self.lane_width)

    def lane_index(self, y: ArrayLike) -> NDArray[np.int64]:
        """Index of the lane containing road-frame ``y`` (clipped to the road), any shape."""
        bounds = np.concatenate([[0.0], np.cumsum(self.lane_widths)])
        idx = np.searchsorted(bounds, np.asarray(y, dtype=float), side="right") - 1
        return np.clip(idx, 0, len(self.lane_centres) - 1)

    def to_road(self, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """SUMO x-y [m] (any broadcastable shapes) -> road-frame x, y [m]."""
        dx = np.asarray(x, dtype=float) - self.origin[0]
        dy = np.asarray(y, dtype=float) - self.origin[1]
        e, n = self.direction, self.normal
        return dx * e[0] + dy * e[1] - self.x_offset, dx * n[0] + dy * n[1]

    def to_sumo(self, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Road-frame x, y [m] -> SUMO x-y [m]."""
        s = np.asarray(x, dtype=float) + self.x_offset
        q = np.asarray(y, dtype=float)
        e, n = self.direction, self.normal
        return self.origin[0] + s * e[0] + q * n[0], self.origin[1] + s * e[1] + q * n[1]

    def vec_to_road(self, vx: ArrayLike, vy: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """A SUMO-frame vector (velocity) -> road-frame components."""
        vx = np.asarray(vx, dtype=float)
        vy = np.asarray(vy, dtype=float)
        e, n = self.direction, self.normal
        return vx * e[0] + vy * e[1], vx * n[0] + vy * n[1]

    def heading_to_road(self, angle_deg: ArrayLike) -> FloatArray:
        """SUMO angle [deg, clockwise from north] -> road heading [rad, CCW from road x]."""
        a = np.radians(np.asarray(angle_deg, dtype=float))
        ux, uy = np.sin(a), np.cos(a)  # SUMO-frame unit vector of the heading
        hx, hy = self.vec_to_road(ux, uy)
        return np.arctan2(hy, hx)

    def heading_to_sumo(self, psi: ArrayLike) -> FloatArray:
        """Road heading [rad, CCW from road x] -> SUMO angle [deg, clockwise from north, 0-360)."""
        psi = np.asarray(psi, dtype=float)
        c, s = np.cos(psi), np.sin(psi)
        e, n = self.direction, self.normal
        ux = c * e[0] + s * n[0]
        uy = c * e[1] + s * n[1]
        return np.mod(np.degrees(np.arctan2(ux, uy)), 360.0)

    def front_to_centre(
        self, fx: ArrayLike, fy: ArrayLike, psi: ArrayLike, length: ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        """Road-frame front-bumper point and heading -> footprint centre (SUMO's reference
        point is the front bumper; the controllers use the centre)."""
        half = 0.5 * np.asarray(length, dtype=float)
        psi = np.asarray(psi, dtype=float)
        return np.asarray(fx) - half * np.cos(psi), np.asarray(fy) - half * np.sin(psi)

    def centre_to_front(
        self, cx: ArrayLike, cy: ArrayLike, psi: ArrayLike, length: ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        """Inverse of :meth:`front_to_centre`."""
        half = 0.5 * np.asarray(length, dtype=float)
        psi = np.asarray(psi, dtype=float)
        return np.asarray(cx) + half * np.cos(psi), np.asarray(cy) + half * np.sin(psi)


def heading_from_velocity(vx: float, vy: float) -> float:
    """Road heading [rad] of a vehicle moving with road-frame velocity (vx, vy); 0 at rest."""
    if vx == 0.0 and vy == 0.0:
        return 0.0
    return math.atan2(vy, vx)
