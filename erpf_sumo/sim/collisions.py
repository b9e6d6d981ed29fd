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

from erpf_sumo.sim.coupling import Sensed


class CollisionCounter:
    """Collision onsets of one ego over a run; call :meth:`update` after every SUMO step.

    Each of our onsets is also classified by who ran into whom, from the road-frame states at
    the step the footprints first overlap:

    - ``ego``: the ego's front was involved (the other vehicle ahead of it, the contact
      along the road), or the ego moved sideways into the other;
    - ``other``: the other vehicle hit the ego from behind, or moved sideways into it, so the
      ego could not have avoided it by its own motion alone (a replayed NGSIM vehicle, which
      follows its recording and cannot react, is the common case).

    The contact is *along the road* when the footprints' longitudinal gap was the last to
    close (the larger of the two signed gaps, both negative at the onset), else *sideways*.
    """

    def __init__(self, ego_id: str) -> None:
        self.ego_id = ego_id
        self.own = 0
        self.sumo = 0
        self.by_ego = 0
        self.by_other = 0
        self._overlapping: set[str] = set()
        self._sumo_colliding: set[str] = set()

    def update(self, sensed: Sensed, tc: Any, ego: Any | None = None) -> tuple[int, int]:
        """New onsets (ours, SUMO's) since the last call; ``ego`` (the
        :class:`~erpf_sumo.sim.coupling.EgoCoupling`) for the classification."""
        now = {i for i, o in zip(sensed.ids, sensed.overlap, strict=True) if o}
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
        ego_id = self.ego_id
        sumo_now = {c.victim if c.collider == ego_id else c.collider
                    for c in tc.simulation.getCollisions() if ego_id in (c.collider, c.victim)}
        sumo = len(sumo_now - self._sumo_colliding)
        self._sumo_colliding = sumo_now
        self.own += own
        self.sumo += sumo
        return own, sumo

    @staticmethod
    def _ego_caused(s: Sensed, i: int, ego: Any) -> bool:
        dx, dy = float(s.x[i] - ego.x), float(s.y[i] - ego.y)
        gap_x = abs(dx) - 0.5 * (ego.length + float(s.length[i]))
        gap_y = abs(dy) - 0.5 * (ego.width + float(s.width[i]))
        if gap_x >= gap_y:  # along the road
            return dx >= 0.0
        side = 1.0 if dy >= 0.0 else -1.0  # where the other is, seen from the ego
        ego_in = ego.v * math.sin(ego.psi) * side  # the ego's lateral speed towards it
        other_in = -float(s.vy[i]) * side
        return ego_in >= other_in
