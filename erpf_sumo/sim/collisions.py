"""Collisions of the ego, counted two ways: our own footprint check and SUMO's list.

Our count is the number of *onsets*: a vehicle whose footprint starts to overlap the ego's
(an overlap that lasts several steps counts once). SUMO's is the same over the pairs of its
``simulation.getCollisions()`` that involve the ego. With ``--collision.action warn`` (the
only action the runner accepts, so that SUMO never removes or teleports a struck vehicle
before our check sees it) both see the same contacts; SUMO's uses its own geometry and
``collision.mingap-factor`` 0.
"""

from __future__ import annotations

from typing import Any

from erpf_sumo.sim.coupling import Sensed


class CollisionCounter:
    """Collision onsets of one ego over a run; call :meth:`update` after every SUMO step."""

    def __init__(self, ego_id: str) -> None:
        self.ego_id = ego_id
        self.own = 0
        self.sumo = 0
        self._overlapping: set[str] = set()
        self._sumo_colliding: set[str] = set()

    def update(self, sensed: Sensed, tc: Any) -> tuple[int, int]:
        """New onsets (ours, SUMO's) since the last call."""
        now = {i for i, o in zip(sensed.ids, sensed.overlap, strict=True) if o}
        own = len(now - self._overlapping)
        self._overlapping = now
        ego = self.ego_id
        sumo_now = {c.victim if c.collider == ego else c.collider
                    for c in tc.simulation.getCollisions() if ego in (c.collider, c.victim)}
        sumo = len(sumo_now - self._sumo_colliding)
        self._sumo_colliding = sumo_now
        self.own += own
        self.sumo += sumo
        return own, sumo
