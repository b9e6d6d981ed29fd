"""Seeded random acceleration episodes for HDVs (the paper's "uncertain accelerations").

On top of SUMO's own driver imperfection (Krauss ``sigma``), each HDV starts an episode as a
Poisson process of rate ``rate`` [1/s]; an episode holds an acceleration drawn uniformly
from [-a_max, a_max] for ``duration`` seconds. It is applied each SUMO step with
``vehicle.setSpeed(v + a dt)`` under speed mode 95: SUMO's safe speed, acceleration and
deceleration limits stay in force (bits 0-4), but the HDV may exceed its own desired speed
(bit 6), which would otherwise cancel every positive episode. So the episodes make HDVs
unpredictable for the ego without making them drive into their own leaders.

With ``hdv_model = "constant"`` (the paper's MATLAB setting) HDVs are instead held at their
speed by ``setSpeed`` with speed mode 0 and lane-change mode 0 (:func:`hold_constant`):
they neither react to anyone nor change lanes, and may drive through each other. Episodes
then change the held speed, which persists after the episode.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

_EPISODE_SPEED_MODE = 95  # 0b1011111: default checks + may exceed the desired speed
_DEFAULT_SPEED_MODE = 31


class RandomAccelerations:
    """Episode generator; call :meth:`step` once per SUMO step.

    Parameters
    ----------
    rate : float [1/s]
    a_max : float [m/s^2]
    duration : float [s]
    rng : numpy.random.Generator
    hold : bool
        HDVs are held at constant speed (``hdv_model = "constant"``): episodes keep speed
        mode 0 and their final speed persists.
    """

    def __init__(self, rate: float, a_max: float, duration: float,
                 rng: np.random.Generator, hold: bool = False) -> None:
        self.hold = hold
        self.rate = rate
        self.a_max = a_max
        self.duration = duration
        self.rng = rng
        self._active: dict[str, tuple[float, float]] = {}  # id -> (accel [m/s^2], until [s])
        self.episodes = 0

    @property
    def enabled(self) -> bool:
        return self.rate > 0 and self.a_max > 0

    def step(self, tc: Any, t: float, dt: float, vehicle_ids: list[str]) -> None:
        """End, start and apply episodes among ``vehicle_ids`` (sorted, for reproducibility).

        Parameters
        ----------
        tc : the libsumo or traci module
        t, dt : float [s]
            Current time and SUMO step length.
        vehicle_ids : list[str]
            HDVs eligible for episodes (the ego and replayed vehicles excluded).
        """
        if not self.enabled:
            return
        present = set(vehicle_ids)
        for vid in sorted(self._active):
            _, until = self._active[vid]
            if vid not in present:
                del self._active[vid]  # left the network
            elif until <= t + 1e-9:
                del self._active[vid]
                if not self.hold:  # back to SUMO's own car-following
                    tc.vehicle.setSpeed(vid, -1.0)
                    tc.vehicle.setSpeedMode(vid, _DEFAULT_SPEED_MODE)
        free = [v for v in sorted(present) if v not in self._active]
        if free:
            p_start = 1.0 - math.exp(-self.rate * dt)
            u = self.rng.random(len(free))
            acc = self.rng.uniform(-self.a_max, self.a_max, len(free))
            for i in np.flatnonzero(u < p_start):
                vid = free[int(i)]
                self._active[vid] = (float(acc[i]), t + self.duration)
                if not self.hold:
                    tc.vehicle.setSpeedMode(vid, _EPISODE_SPEED_MODE)
                self.episodes += 1
        for vid in sorted(self._active):
            a, _ = self._active[vid]
            tc.vehicle.setSpeed(vid, max(tc.vehicle.getSpeed(vid) + a * dt, 0.0))


def hold_constant(tc: Any, vehicle_ids: list[str]) -> None:
    """Hold each vehicle at its current speed, blind to others, in its lane (paper mode)."""
    for vid in vehicle_ids:
        tc.vehicle.setSpeedMode(vid, 0)
        tc.vehicle.setLaneChangeMode(vid, 0)
        tc.vehicle.setSpeed(vid, tc.vehicle.getSpeed(vid))
