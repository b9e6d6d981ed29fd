"""Neighbour prediction over the horizon, behind a small interface a better model can replace."""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from erpf_sumo.control.base import Neighbours

FloatArray = NDArray[np.float64]


class Predictor(Protocol):
    """Predicts neighbour centre positions over the horizon."""

    def predict(self, neighbours: Neighbours, N: int, dt: float) -> FloatArray:
        """Positions (N+1, M, 2) [m] at t + k dt, k = 0..N (row 0 = the observed positions)."""


class ConstantVelocity:
    """The paper's prediction: p_i(k) = p_i(0) + v_i k dt."""

    def predict(self, neighbours: Neighbours, N: int, dt: float) -> FloatArray:
        k = np.arange(N + 1, dtype=float)[:, None] * dt  # (N+1, 1)
        out = np.empty((N + 1, len(neighbours), 2))
        out[:, :, 0] = np.asarray(neighbours.x)[None, :] + k * np.asarray(neighbours.vx)[None, :]
        out[:, :, 1] = np.asarray(neighbours.y)[None, :] + k * np.asarray(neighbours.vy)[None, :]
        return out
