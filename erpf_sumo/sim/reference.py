"""The behaviour layer: which lane the ego aims for (``Observation.y_ref``).

It is shared by every controller so that a comparison between controllers is fair: they
all get the same lateral reference from the same rule, and differ only in how they plan.

Policies (scenario parameter ``lane_policy``):

``keep``
    Always the home lane.
``fixed``
    Always ``target_lane`` (the lane-change scenario).
``overtake``
    Start in the home lane. When the home-lane leader *blocks* (slower than
    ``v_ref - block_speed_margin`` and its bumper gap below ``max(v_ego, v_ref) *
    block_headway``: the headway at the speed the ego wants, so an ego that has already
    slowed down behind the leader still counts as blocked), aim
    for the first *free* adjacent lane, left before right. A lane is free when no vehicle
    in it is closer than ``free_gap_front`` ahead or ``free_gap_rear + block_headway *
    closing speed`` behind, and its own leader is not slower than the blocker. While in the
    overtaking lane, return home once the home lane has nobody within ``return_gap`` behind
    the ego (so the overtaken vehicle is passed by that gap) and no blocking leader ahead.

A vehicle *occupies* a lane when its footprint reaches more than 0.3 m into it.

On a road whose lanes change along it (:class:`LaneState`), a lane is *usable* when it is
there at the ego and continues for at least max(``lane_end_distance``, v_ego x
``lane_end_time``) along the route. A home or target lane that is not usable is left for
the nearest usable lane (the strategic lane change of SUMO's drivers before a lane drop,
the end of an acceleration lane or a diverge the route does not take), and only usable
lanes are candidates for overtaking.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from erpf_sumo.control.base import Neighbours, Road
from erpf_sumo.sim.params import ScenarioParams

_INTRUSION = 0.3  # [m] a footprint reaching this far into a lane occupies it


@dataclass(frozen=True)
class LaneState:
    """The lanes at the ego on a road whose lanes change along it. Arrays are (L,), one
    entry per lane of the road (``Road.lane_centres``).

    Attributes
    ----------
    present : bool
        The lane is there at the ego's position.
    room : float [m]
        Distance from the ego to where the lane stops continuing along the route (+inf:
        to the end of the route).
    """

    present: NDArray[np.bool_]
    room: NDArray[np.float64]


class LaneReference:
    """Target-lane selection for one run; call :meth:`update` once per control step.

    Parameters
    ----------
    params : ScenarioParams
    road : Road
    home_lane : int
        Lane index (0 = rightmost) of the home lane.
    """

    def __init__(self, params: ScenarioParams, road: Road, home_lane: int) -> None:
        n = len(road.lane_centres)
        for name, lane in (("home_lane", home_lane), ("target_lane", params.target_lane)):
            if name == "target_lane" and params.lane_policy != "fixed":
                continue
            if not 0 <= lane < n:
                raise ValueError(
                    f"scenario parameter {name!r} = {lane} is not a lane of this road "
                    f"(lanes 0..{n - 1})"
                )
        self.params = params
        self.road = road
        self.home_lane = home_lane
        self.target = home_lane
        self.reset()

    def reset(self) -> None:
        self.target = self.params.target_lane if self.params.lane_policy == "fixed" \
            else self.home_lane

    @property
    def y_ref(self) -> float:
        """[m] Road-frame y of the target lane's centre."""
        return float(self.road.lane_centres[self.target])

    # ------------------------------------------------------------------ helpers
    def _occupancy(self, nb: Neighbours) -> NDArray[np.bool_]:
        """(M, L) whether each neighbour occupies each lane."""
        c = np.asarray(self.road.lane_centres)
        half = 0.5 * self.road.lane_width
        lo, hi = nb.y - 0.5 * nb.width, nb.y + 0.5 * nb.width
        reach = np.minimum(hi[:, None], c[None, :] + half) - np.maximum(lo[:, None],
                                                                        c[None, :] - half)
        return reach > _INTRUSION

    def _blocking_leader(self, lane_mask: NDArray[np.bool_], gap: NDArray[np.float64],
                         ahead: NDArray[np.bool_], nb: Neighbours, v: float) -> int | None:
        p = self.params
        cand = np.flatnonzero(lane_mask & ahead)
        if cand.size == 0:
            return None
        lead = int(cand[np.argmin(gap[cand])])
        if nb.vx[lead] < p.v_ref - p.block_speed_margin and \
                gap[lead] < max(v, p.v_ref, 1.0) * p.block_headway:
            return lead
        return None

    def _nearest_usable(self, lane: int, usable: NDArray[np.bool_]) -> int:
        """The usable lane nearest to ``lane`` (``lane`` itself if usable or none is)."""
        if usable[lane] or not usable.any():
            return lane
        c = np.asarray(self.road.lane_centres, dtype=float)
        cand = np.flatnonzero(usable)
        return int(cand[np.argmin(np.abs(c[cand] - c[lane]))])

    # ------------------------------------------------------------------ the policy
    def update(self, x: float, v: float, ego_length: float, nb: Neighbours,
               lanes: LaneState | None = None) -> int:
        """Update and return the target lane from the ego state and the sensed vehicles.

        Parameters
        ----------
        x, v : float [m, m/s]
            Ego centre position along the road and speed.
        ego_length : float [m]
        nb : Neighbours
        lanes : LaneState, optional
            Which lanes are there and how far each continues; None: every lane, to the end.
        """
        p = self.params
        usable = None
        if lanes is not None:
            need = max(p.lane_end_distance, v * p.lane_end_time)
            usable = np.asarray(lanes.present, dtype=bool) & (np.asarray(lanes.room) > need)
            self.home_lane = self._nearest_usable(self.home_lane, usable)
            if not usable[self.target]:
                self.target = self._nearest_usable(self.target, usable)
                return self.target
        if p.lane_policy != "overtake" or len(nb) == 0:
            if p.lane_policy == "overtake" and self.target != self.home_lane:
                self.target = self.home_lane  # nobody sensed: the home lane is free
            return self.target
        occ = self._occupancy(nb)
        dx = nb.x - x
        ahead = dx > 0
        gap = np.abs(dx) - 0.5 * (ego_length + nb.length)  # bumper to bumper
        home = self.home_lane
        if self.target == home:
            lead = self._blocking_leader(occ[:, home], gap, ahead, nb, v)
            if lead is None:
                return self.target
            n_lanes = len(self.road.lane_centres)
            for lane in (home + 1, home - 1):
                if not 0 <= lane < n_lanes or (usable is not None and not usable[lane]):
                    continue
                in_lane = occ[:, lane]
                closing_rear = np.maximum(nb.vx - v, 0.0)
                front_ok = ~(in_lane & ahead & (gap < p.free_gap_front))
                rear_ok = ~(in_lane & ~ahead &
                            (gap < p.free_gap_rear + p.block_headway * closing_rear))
                leaders = np.flatnonzero(in_lane & ahead)
                slower = leaders.size > 0 and \
                    nb.vx[leaders[np.argmin(gap[leaders])]] < nb.vx[lead]
                if front_ok.all() and rear_ok.all() and not slower:
                    self.target = lane
                    break
            return self.target
        # In the overtaking lane: return when the home lane is clear behind by return_gap
        # and has no blocking leader.
        in_home = occ[:, home]
        behind_close = in_home & ~ahead & (gap < p.return_gap)
        beside = in_home & (gap < 0)
        if behind_close.any() or beside.any():
            return self.target
        if self._blocking_leader(in_home, gap, ahead, nb, v) is not None:
            return self.target
        front_close = in_home & ahead & (gap < p.free_gap_front)
        if not front_close.any():
            self.target = home
        return self.target
