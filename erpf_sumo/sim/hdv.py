"""Seeded random acceleration episodes for HDVs (the paper's "uncertain accelerations").

On top of SUMO's own driver imperfection (Krauss ``sigma``), each HDV starts an episode as a
Poisson process of rate ``rate`` [1/s]; an episode applies an acceleration drawn uniformly
from [-a_max, a_max] for ``duration`` seconds through ``vehicle.setAcceleration``. SUMO's
default speed mode stays on, so the HDV still respects its own safe speed towards its
leader: the episodes make HDVs unpredictable for the ego, not suicidal.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


class RandomAccelerations:
    """Episode generator; call :meth:`step` once per SUMO step.

    Parameters
    ----------
    rate : float [1/s]
    a_max : float [m/s^2]
    duration : float [s]
    rng : numpy.random.Generator
    """

    def __init__(self, rate: float, a_max: float, duration: float,
                 rng: np.random.Generator) -> None:
        self.rate = rate
        self.a_max = a_max
        self.duration = duration
        self.rng = rng
        self._busy_until: dict[str, float] = {}
        self.episodes = 0

    @property
    def enabled(self) -> bool:
        return self.rate > 0 and self.a_max > 0

    def step(self, tc: Any, t: float, dt: float, vehicle_ids: list[str]) -> None:
        """Start new episodes among ``vehicle_ids`` (sorted here, so runs are reproducible).

        Parameters
        ----------
        tc : the libsumo or traci module
        t, dt : float [s]
            Current time and SUMO step length.
        vehicle_ids : list[str]
            HDVs eligible for episodes (the ego and replayed vehicles excluded).
        """
        if not self.enabled or not vehicle_ids:
            return
        ids = sorted(vehicle_ids)
        free = [v for v in ids if self._busy_until.get(v, -math.inf) <= t]
        if not free:
            return
        p_start = 1.0 - math.exp(-self.rate * dt)
        u = self.rng.random(len(free))
        acc = self.rng.uniform(-self.a_max, self.a_max, len(free))
        for i in np.flatnonzero(u < p_start):
            vid = free[int(i)]
            tc.vehicle.setAcceleration(vid, float(acc[i]), self.duration)
            self._busy_until[vid] = t + self.duration
            self.episodes += 1
