"""Collisions of the ego, counted two ways: our own footprint check and SUMO's list.

Our count is the number of *onsets*: a vehicle whose footprint starts to overlap the ego's
(an overlap that lasts several steps counts once). SUMO's is the same over the pairs of its
``simulation.getCollisions()`` that involve the ego. With ``--collision.action warn`` (the
only action the runner accepts, so that SUMO never removes or teleports a struck vehicle
before our check sees it) both see the same contacts; SUMO's uses its own geometry and
``collision.mingap-factor`` 0.
"""

from __future__ import annotations

import math
from typing import Any

from erpf_sumo.sim import geometry
from erpf_sumo.sim.coupling import Sensed

_TIE = 1e-9  # [m] a clearance this small is contact


class CollisionCounter:
    """Collision onsets of one ego over a run; call :meth:`update` after every SUMO step.

    Each of our onsets is also classified by who moved into whom over the SUMO step in
    which the footprints first overlap:

    - ``ego``: the ego's own motion over that step closed the footprint gap more than the
      other's did (the ego ran into a vehicle ahead, or moved sideways into one);
    - ``other``: the other's motion closed it more: it hit the ego from behind, moved
      sideways into it, turned its footprint into a stopped ego, or appeared on the ego (a
      vehicle first sensed already overlapping: a replayed NGSIM vehicle whose record starts
      there). The ego could not have avoided it by its own motion alone; a replayed NGSIM
      vehicle, which follows its recording and cannot react, is the common case.

    Each share is measured with the footprint clearance (true footprints in the road frame):
    the clearance of the step before, less the clearance with only the ego moved (or only
    the other). When both shares are the whole gap (either motion alone would have made the
    contact), or on the first update of a run (no step before), the contact is judged from
    the states at the onset: *along the road* when the footprints' longitudinal gap was the
    last to close (the larger of the two signed gaps, both negative at the onset), the
    ego's when the other is ahead; else *sideways*, the ego's when its lateral speed
    towards the other is at least the other's towards it.
    """

    def __init__(self, ego_id: str) -> None:
        self.ego_id = ego_id
        self.own = 0
        self.sumo = 0
        self.by_ego = 0
        self.by_other = 0
        self._overlapping: set[str] = set()
        self._sumo_colliding: set[str] = set()
        # the step before: the ego's (x, y, psi) and every sensed footprint by id
        self._ego_before: tuple[float, float, float] | None = None
        self._before: dict[str, tuple[float, float, float, float, float]] = {}

    def update(self, sensed: Sensed, tc: Any, ego: Any | None = None) -> tuple[int, int]:
        """New onsets (ours, SUMO's) since the last call; ``ego`` (the
        :class:`~erpf_sumo.sim.coupling.EgoCoupling`) for the classification."""
        now = {i for i, o in zip(sensed.ids, sensed.overlap.tolist(), strict=True) if o}
        new = now - self._overlapping
        own = len(new)
        self._overlapping = now
        if new and ego is not None:
            for i in (sensed.ids.index(v) for v in sorted(new)):
                if self._ego_caused(sensed, i, ego):
                    self.by_ego += 1
                else:
                    self.by_other += 1
        elif new:
            self.by_ego += own  # no state to tell: counted against the ego
        if ego is not None:
            self._ego_before = (float(ego.x), float(ego.y), float(ego.psi))
            self._before = dict(zip(sensed.ids, zip(
                sensed.x.tolist(), sensed.y.tolist(), sensed.psi.tolist(),
                sensed.length.tolist(), sensed.width.tolist(), strict=True), strict=True))
        ego_id = self.ego_id
        sumo_now = {c.victim if c.collider == ego_id else c.collider
                    for c in tc.simulation.getCollisions() if ego_id in (c.collider, c.victim)}
        sumo = len(sumo_now - self._sumo_colliding)
        self._sumo_colliding = sumo_now
        self.own += own
        self.sumo += sumo
        return own, sumo

    def _ego_caused(self, s: Sensed, i: int, ego: Any) -> bool:
        if self._ego_before is None:
            return self._ego_caused_at_onset(s, i, ego)
        other_before = self._before.get(s.ids[i])
        if other_before is None:
            return False  # it appeared on the ego
        ex0, ey0, epsi0 = self._ego_before
        ox0, oy0, opsi0, ol, ow = other_before
        el, ew = float(ego.length), float(ego.width)
        ego_then, ego_now = (ex0, ey0, epsi0, el, ew), (float(ego.x), float(ego.y),
                                                        float(ego.psi), el, ew)
        c_before, c_ego_moved = (float(geometry.clearance(e, [ox0], [oy0], [opsi0], [ol],
                                                          [ow])[0]) for e in (ego_then, ego_now))
        c_other_moved = float(geometry.clearance(ego_then, [s.x[i]], [s.y[i]], [s.psi[i]], [ol],
                                                 [ow])[0])
        by_ego, by_other = c_before - c_ego_moved, c_before - c_other_moved
        if c_ego_moved > _TIE or c_other_moved > _TIE:  # not both alone: the larger share
            return by_ego > by_other
        return self._ego_caused_at_onset(s, i, ego)

    @staticmethod
    def _ego_caused_at_onset(s: Sensed, i: int, ego: Any) -> bool:
        dx, dy = float(s.x[i] - ego.x), float(s.y[i] - ego.y)
        gap_x = abs(dx) - 0.5 * (ego.length + float(s.length[i]))
        gap_y = abs(dy) - 0.5 * (ego.width + float(s.width[i]))
        if gap_x >= gap_y:  # along the road
            return dx >= 0.0
        side = 1.0 if dy >= 0.0 else -1.0  # where the other is, seen from the ego
        ego_in = ego.v * math.sin(ego.psi) * side  # the ego's lateral speed towards it
        other_in = -float(s.vy[i]) * side
        return ego_in >= other_in
