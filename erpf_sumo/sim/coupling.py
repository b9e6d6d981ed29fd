"""One ego in a running SUMO simulation, coupled to a controller: observation in, command out.

:class:`EgoCoupling` is the one place where the simulation meets the controllers:

- :meth:`~EgoCoupling.attach` takes over an ego that SUMO has inserted: its own speed and
  lane-change logic off, a context subscription around it, and the road frame of its route
  (:class:`erpf_sumo.sim.frame.RouteFrame`, curvilinear (s, d) through every edge and
  junction of the route);
- :meth:`~EgoCoupling.sense` reads the sensed vehicles in one call and maps them to the
  frame, with footprint clearance, overlap and TTC (clearance and overlap in true x-y);
- :meth:`~EgoCoupling.observation` is what a controller sees, with the road at the ego
  and how it changes ahead (edges, speed limits; :class:`~erpf_sumo.control.base.Road`);
- :meth:`~EgoCoupling.integrate` integrates a command over one SUMO step and
  :meth:`~EgoCoupling.apply` places the ego there with ``vehicle.moveToXY`` (exact position,
  matched to its own route: keepRoute 3).

``erpf_sumo.sim.runner`` drives its loop through this class; a user's own TraCI or libsumo
loop can do the same.

The ego's plant is the controllers' point mass, integrated in (s, d): the longitudinal
speed v is the speed along the ego's own path, so on a curve s advances by
v dt / (1 - kappa (d - d_ref)) (kappa the reference line's curvature, d_ref the
reference line's d); v_lat moves d directly, and the heading relative to the road is
psi = atan2(v_lat, v). One property of a car is added to the point mass: its heading turns
by at most ``TURN_CURVATURE`` per metre driven (a kinematic bicycle at full lock). Where the
command asks for a faster turn, which happens at low speed only (the limit is 0.2 rad per
metre: 6 rad/s at 30 m/s, 0.1 rad/s at 0.5 m/s), the heading turns as far as the metres
driven allow and d moves along it; such steps are counted (``turn_limited_steps``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from erpf_sumo.control.base import Command, Neighbours, Observation, Road, RoadAhead
from erpf_sumo.control.model import TURN_CURVATURE
from erpf_sumo.errors import UserError
from erpf_sumo.sim import geometry
from erpf_sumo.sim.frame import RouteFrame
from erpf_sumo.sim.reference import LaneState

FloatArray = NDArray[np.float64]

KEEP_ROUTE = 3  # moveToXY: exact position (bit 1), on an edge of the ego's own route (bit 0)
_CURVATURE_STEP = 1.0  # [m] half-step of the central difference of the reference heading
LANE_END_ID = "lane-end"  # the neighbour id of the end of the ego's lane (see observation)
_WALL_LENGTH = 1.0  # [m] the lane end as a stopped vehicle: this long beyond the end
_INTRUSION = 0.1  # [m] a footprint reaching this far into a lane is in it (for lane ends)


@dataclass
class Sensed:
    """Sensed vehicles at one SUMO step. Arrays are (M,); positions are footprint centres.

    Attributes
    ----------
    ids : tuple[str, ...]
        Sorted vehicle ids.
    x, y : float [m]
        Frame s and d.
    psi : float [rad]
        Heading relative to the road frame's tangent.
    vx, vy : float [m/s]
        Velocity along and across the road frame.
    length, width : float [m]
    clearance : float [m]
        Footprint-to-footprint distance to the ego (0 when they overlap), in true x-y.
    overlap : bool
        Footprints overlap (true x-y).
    ttc : float [s]
        Time to collision in the ego's lateral corridor (inf: none).
    """

    ids: tuple[str, ...]
    x: FloatArray
    y: FloatArray
    psi: FloatArray
    vx: FloatArray
    vy: FloatArray
    length: FloatArray
    width: FloatArray
    clearance: FloatArray
    overlap: NDArray[np.bool_]
    ttc: FloatArray
    _min_clearance: float | None = field(default=None, init=False, repr=False, compare=False)
    _min_ttc: float | None = field(default=None, init=False, repr=False, compare=False)

    def neighbours(self) -> Neighbours:
        return Neighbours(self.ids, self.x, self.y, self.vx, self.vy, self.length, self.width)

    def min_clearance(self) -> float:
        """[m] the smallest clearance (inf: nobody sensed); computed once."""
        if self._min_clearance is None:
            self._min_clearance = float(self.clearance.min()) if len(self.ids) else math.inf
        return self._min_clearance

    def min_ttc(self) -> float:
        """[s] the smallest TTC (inf: nobody sensed); computed once."""
        if self._min_ttc is None:
            self._min_ttc = float(self.ttc.min()) if len(self.ids) else math.inf
        return self._min_ttc


@dataclass(frozen=True)
class EgoState:
    """The ego's point-mass state in the road frame.

    Attributes
    ----------
    x, y : float [m]
        Frame s and d of the footprint centre.
    v : float [m/s]
        Speed along its path.
    psi : float [rad]
        Heading relative to the frame's tangent.
    """

    x: float
    y: float
    v: float
    psi: float


class EgoCoupling:
    """The ego of a running simulation and its road frame; see the module docstring.

    Build it with :meth:`attach`. Attributes ``x`` (frame s of the footprint centre),
    ``y`` (frame d), ``v`` (speed along its path), ``psi`` (heading relative to the frame)
    are the ego's state, in the frame the controllers see.

    Parameters
    ----------
    tc : module
        libsumo or traci, with the simulation running.
    ego_id : str
    frame : RouteFrame
        The frame of the ego's route.
    speed_limit_scale : float
        The speed bound is the lanes' speed limit times this (1: the limit).
    """

    def __init__(self, tc: Any, ego_id: str, frame: RouteFrame,
                 speed_limit_scale: float = 1.0) -> None:
        self.tc = tc
        self.ego_id = ego_id
        self.frame = frame
        self.table = frame.lanes()
        self._vars = (tc.constants.VAR_POSITION, tc.constants.VAR_ANGLE,
                      tc.constants.VAR_SPEED, tc.constants.VAR_LENGTH, tc.constants.VAR_WIDTH)
        tab = self.table
        with np.errstate(all="ignore"):
            # a slot's centre where it is absent: its centre elsewhere (the lane policy and
            # the controllers index lanes by slot; absent slots lie outside the road edges)
            nominal = np.nanmedian(tab.centre, axis=0)
            widths = np.nanmedian(tab.width, axis=0)
            limit = np.nanmax(np.where(np.isnan(tab.speed), -np.inf, tab.speed), axis=1)
        self._nominal = nominal
        self._widths = widths
        self.speed_limit = np.where(np.isfinite(limit), limit, np.inf)  # (K,) [m/s]
        self.set_speed_scale(speed_limit_scale)
        self._d_ref = float(frame.d_ref)
        self.sumo_drives = False
        self.x = self.y = self.v = self.psi = 0.0
        self.turn_limited_steps = 0
        self.length = self.width = 0.0
        self._placed = (math.nan, math.nan)
        # per lane-table row: the road's edges, lane centres and lane width (road())
        self._road_rows: dict[int, tuple[float, float, FloatArray, float]] = {}

    # ------------------------------------------------------------------ set-up
    @classmethod
    def attach(cls, tc: Any, ego_id: str, net_file: str | Path, *, sensing_radius: float,
               x_origin: float = 0.0, sumo_drives: bool = False) -> EgoCoupling:
        """Take over ``ego_id`` (already in the simulation) and build its route's frame.

        With ``sumo_drives`` the ego keeps SUMO's own driver model (speed and lane-change
        modes untouched; :meth:`drive_by_sumo` sets its desired speed) and the coupling only
        reads where SUMO put it (:meth:`follow_sumo`); otherwise SUMO's logic for the ego is
        off and :meth:`integrate` / :meth:`apply` move it.

        Raises
        ------
        UserError
            The ego's route cannot be followed by the frame (the message says why).
        """
        c = tc.constants
        route = tuple(tc.vehicle.getRoute(ego_id))
        lane = int(tc.vehicle.getLaneIndex(ego_id))
        edge = tc.vehicle.getRoadID(ego_id)
        if edge != route[0] or lane < 0:
            lane = 0  # not on its first edge (a junction): the frame starts from lane 0
        frame = RouteFrame.from_net(net_file, route, start_lane=lane, x_origin=x_origin)
        if not sumo_drives:
            tc.vehicle.setSpeedMode(ego_id, 0)
            tc.vehicle.setLaneChangeMode(ego_id, 0)
        coupling = cls(tc, ego_id, frame)
        coupling.sumo_drives = bool(sumo_drives)
        tc.vehicle.subscribe(ego_id, list(coupling._vars))
        tc.vehicle.subscribeContext(ego_id, c.CMD_GET_VEHICLE_VARIABLE, float(sensing_radius),
                                    list(coupling._vars))
        coupling.read_state()
        return coupling

    def read_state(self) -> None:
        """Set the ego's state from where SUMO has it (its speed taken as along the road)."""
        c = self.tc.constants
        res = self.tc.vehicle.getSubscriptionResults(self.ego_id)
        if not res:
            raise UserError(f"ego {self.ego_id!r} is not in the simulation")
        self.length, self.width = float(res[c.VAR_LENGTH]), float(res[c.VAR_WIDTH])
        px, py = res[c.VAR_POSITION]
        s, d, psi = self.frame.sumo_to_pose(px, py, res[c.VAR_ANGLE], self.length)
        self.x, self.y, self.psi = float(s), float(d), float(psi)
        self.v = float(res[c.VAR_SPEED])

    def set_speed_scale(self, scale: float) -> None:
        """Scale the speed bound: the ego may drive ``scale`` times the speed limit."""
        self.speed_limit_scale = float(scale)
        tab = self.table
        self._ahead = RoadAhead(tab.s.astype(float), tab.y_min.astype(float),
                                tab.y_max.astype(float), self.speed_limit * self.speed_limit_scale)

    # ------------------------------------------------------------------ the road
    def slot_of_lane(self, lane_index: int, edge: str | None = None,
                     what: str = "lane") -> int:
        """Slot of SUMO lane ``lane_index`` of ``edge`` (default: the route's first edge).

        Raises UserError (naming the lane as ``what``) when the edge has no such lane."""
        edge_id = edge or self.frame.route[0]
        rows, cols = np.nonzero(self.table.lane_ids == f"{edge_id}_{int(lane_index)}")
        if cols.size == 0:
            n = int(self.tc.edge.getLaneNumber(edge_id))
            raise UserError(f"{what} = {lane_index} is not a lane of edge {edge_id!r}, the "
                            f"first of the ego's route (lanes 0..{n - 1})")
        return int(cols[0])

    def slot_centres(self) -> FloatArray:
        """(L,) [m] every lane slot's centre (where it is there; the lane policy's lanes)."""
        return self._nominal.copy()

    def road_edges_at(self, s: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Right and left road edges [m] at frame s (any shape)."""
        k = self.table.at(s)
        return self.table.y_min[k], self.table.y_max[k]

    def speed_limit_at(self, s: float) -> float:
        """[m/s] the lanes' speed limit at frame s (the largest of its lanes')."""
        return float(self.speed_limit[int(self.table.at(s))])

    def road(self) -> Road:
        """The road at the ego, with how it changes ahead (its lane centres a fresh array)."""
        k = self.table.row(float(self.x))
        at_row = self._road_rows.get(k)
        if at_row is None:
            tab = self.table
            here = np.isfinite(tab.centre[k])
            centres = np.where(here, tab.centre[k], self._nominal)
            width = float(np.mean(tab.width[k][here])) if here.any() else float(
                np.nanmean(self._widths))
            at_row = self._road_rows[k] = (float(tab.y_min[k]), float(tab.y_max[k]), centres,
                                           width)
        y_min, y_max, centres, width = at_row
        return Road(y_min, y_max, centres.copy(), width, self._ahead)

    def lane_state(self) -> LaneState:
        """Which lanes are at the ego and how far each continues along the route."""
        k = self.table.row(float(self.x))
        end = self.table.end_s[k]
        present = np.isfinite(self.table.centre[k])  # end_s is finite or +inf there
        return LaneState(present, np.where(present, end - self.x, 0.0))

    def lane_index(self) -> int:
        """Slot the ego's centre is in (-1: off the road)."""
        return self.frame.lane_index1(float(self.x), float(self.y))

    # ------------------------------------------------------------------ sensing
    def _centre_xy(self) -> tuple[float, float, float]:
        x, frame = float(self.x), self.frame
        cx, cy = frame.xy1(x, float(self.y))
        return cx, cy, frame.xy_heading1(x, float(self.psi))

    def sense(self) -> Sensed:
        """The vehicles in the sensing radius now (one subscription read)."""
        tc, c = self.tc, self.tc.constants
        res = tc.vehicle.getContextSubscriptionResults(self.ego_id) or {}
        ids = tuple(sorted(v for v in res if v != self.ego_id))
        m = len(ids)
        if not m:
            return Sensed(ids, *(np.zeros(0) for _ in range(8)), np.zeros(0, dtype=bool),
                          np.zeros(0))
        pos, ang, spd, len_, wid = (c.VAR_POSITION, c.VAR_ANGLE, c.VAR_SPEED, c.VAR_LENGTH,
                                    c.VAR_WIDTH)
        # one (6, M) array: front x, front y, angle, speed, length, width
        cols = np.array([(*r[pos], r[ang], r[spd], r[len_], r[wid])
                         for r in (res[v] for v in ids)], dtype=float).T.copy()
        px, py, ang_deg, spd_v, length, width = cols
        h = np.radians(90.0 - ang_deg)  # x-y heading
        cx = px - 0.5 * length * np.cos(h)
        cy = py - 0.5 * length * np.sin(h)
        s, d = self.frame.to_frame(cx, cy, s_hint=self.x)
        z = np.exp(1j * (h - self.frame.tangent_angle(s)))
        psi = np.arctan2(z.imag, z.real)  # np.angle(z)
        vx, vy = spd_v * np.cos(psi), spd_v * np.sin(psi)
        ex, ey, eh = self._centre_xy()
        clear, over = geometry.clearance_and_overlap((ex, ey, eh, self.length, self.width),
                                                     cx, cy, h, length, width)
        ttc = geometry.longitudinal_ttc(self.x, self.y, self.v, self.length, self.width,
                                        s, d, vx, length, width)
        return Sensed(ids, s, d, psi, vx, vy, length, width, clear, over, ttc)

    def lane_ends(self, horizon: float) -> list[tuple[float, float, float]]:
        """Ends ahead, within ``horizon`` [m] of the ego's front, of the lanes its footprint
        reaches into (by more than 0.1 m): (s of the end, d of the lane's centre, the lane's
        width) each.

        A lane that ends is a wall for a car that stays in it, even partly; SUMO's drivers
        stop at the end of a lane they could not leave. The controllers see each such end
        as a stopped vehicle (:meth:`observation`), so that they slow down for it when no
        gap opens beside."""
        front = self.front_s()
        y, half = float(self.y), 0.5 * self.width
        out = []
        for end, centre, width in self.table.slots(self.table.row(float(self.x))):
            # an absent slot has NaN end, centre and width
            if not (math.isfinite(end) and centre == centre and width == width):
                continue
            reach = min(y + half, centre + 0.5 * width) - max(y - half, centre - 0.5 * width)
            if end - front >= 0.0 and end - front <= horizon and reach > _INTRUSION:
                out.append((end, centre, width))
        return out

    def observation(self, t: float, sensed: Sensed, v_ref: float, y_ref: float,
                    lane_end_horizon: float = 0.0) -> Observation:
        """What the controller sees now.

        With ``lane_end_horizon`` > 0, the end of each lane the ego is in within that
        distance is one more neighbour (id ``LANE_END_ID``): a stopped vehicle as wide as the
        lane whose rear is at the lane's end (:meth:`lane_ends`)."""
        nb = sensed.neighbours()
        walls = self.lane_ends(lane_end_horizon) if lane_end_horizon > 0 else []
        if walls:
            s_end, d, w = (np.array(c, dtype=float) for c in zip(*walls, strict=True))
            n = len(walls)
            ids = tuple(LANE_END_ID if n == 1 else f"{LANE_END_ID}-{i}" for i in range(n))
            nb = Neighbours((*nb.ids, *ids), np.append(nb.x, s_end + 0.5 * _WALL_LENGTH),
                            np.append(nb.y, d), np.append(nb.vx, np.zeros(n)),
                            np.append(nb.vy, np.zeros(n)),
                            np.append(nb.length, np.full(n, _WALL_LENGTH)),
                            np.append(nb.width, w))
        return Observation(t, self.x, self.y, self.v, self.length, self.width, self.road(),
                           v_ref, y_ref, nb, ego_psi=self.psi)

    # ------------------------------------------------------------------ acting
    def curvature(self, s: float) -> float:
        """[1/m] signed curvature of the reference line at s (left bends positive)."""
        h = _CURVATURE_STEP
        s = float(s)
        turn = np.float64(self.frame.tangent1(s + h) - self.frame.tangent1(s - h))
        return float(np.angle(np.exp(1j * turn))) / (2.0 * h)

    def integrate(self, cmd: Command, dt: float) -> EgoState:
        """The ego's state after one SUMO step of ``dt`` under ``cmd`` (not yet applied).

        The heading follows the command, psi = atan2(v_lat, v), as far as a car can turn over
        the distance it drives in the step (``TURN_CURVATURE``); beyond that d moves along
        the heading reached (see the module docstring)."""
        a, v, v_lat = float(cmd.accel), self.v, float(cmd.v_lat)
        v_new = max(v + a * dt, 0.0)
        # exact for a constant acceleration until the speed reaches zero
        t_move = dt if a >= 0 or v + a * dt >= 0 else v / -a
        dist = v * t_move + 0.5 * a * t_move**2
        bend = 1.0 - self.curvature(self.x) * (self.y - self._d_ref)
        psi = math.atan2(v_lat, v_new) if v_new > 0 or v_lat != 0 else 0.0
        dy = v_lat * dt
        turn = TURN_CURVATURE * dist
        if abs(psi - self.psi) > turn:
            psi = self.psi + math.copysign(turn, psi - self.psi)
            dy = dist * math.tan(0.5 * (self.psi + psi))
            self.turn_limited_steps += 1
        return EgoState(self.x + dist / max(bend, 0.1), self.y + dy, v_new, psi)

    def apply(self, state: EgoState) -> tuple[float, float]:
        """Make ``state`` the ego's and place it there in SUMO (``moveToXY``, speed).

        Returns the commanded front-bumper position (SUMO x-y) for :meth:`position_error`.
        """
        tc, ego = self.tc, self.ego_id
        self.x, self.y, self.v, self.psi = state.x, state.y, state.v, state.psi
        fx, fy, angle = self.frame.pose_to_sumo1(float(self.x), float(self.y),
                                                 float(self.psi), float(self.length))
        tc.vehicle.moveToXY(ego, "", -1, float(fx), float(fy), float(angle), KEEP_ROUTE)
        # moveToXY alone makes SUMO's speed the distance moved / dt (the mean over the
        # step); setSpeed makes it our end-of-step speed, which HDVs react to.
        tc.vehicle.setSpeed(ego, self.v)
        tc.vehicle.setPreviousSpeed(ego, self.v)
        self._placed = (float(fx), float(fy))
        return self._placed

    def drive_by_sumo(self, v_ref: float) -> None:
        """SUMO's driver model drives the ego at ``v_ref`` as its desired speed (its maximum
        speed; its speedFactor raised where v_ref is above the limit where it starts)."""
        limit = self.speed_limit_at(self.x)
        self.tc.vehicle.setMaxSpeed(self.ego_id, float(v_ref))
        factor = max(1.0, float(v_ref) / limit) if math.isfinite(limit) and limit > 0 else 1.0
        self.tc.vehicle.setSpeedFactor(self.ego_id, factor)

    def follow_sumo(self) -> bool:
        """After a SUMO step in which SUMO drove the ego: read its state (False when it is no
        longer in the simulation)."""
        if not self.tc.vehicle.getSubscriptionResults(self.ego_id):
            return False
        self.read_state()
        return True

    def position_error(self) -> float | None:
        """[m] distance between where :meth:`apply` put the ego and where SUMO has it
        after the step; None when the ego is no longer in the simulation."""
        res = self.tc.vehicle.getSubscriptionResults(self.ego_id)
        if not res:
            return None
        px, py = res[self.tc.constants.VAR_POSITION]
        return math.hypot(px - self._placed[0], py - self._placed[1])

    def front_s(self, state: EgoState | None = None) -> float:
        """[m] frame s of the ego's front bumper (now, or in ``state``)."""
        st = state if state is not None else EgoState(self.x, self.y, self.v, self.psi)
        return st.x + 0.5 * self.length * math.cos(st.psi)
