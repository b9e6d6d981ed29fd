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


def stop_at_lane_centre(pred: FloatArray, y: FloatArray, vy: FloatArray,
                        lane_centres: FloatArray) -> FloatArray:
    """``pred`` (N+1, M, 2) with each neighbour's lateral motion stopped at the lane centre
    it is heading for.

    A neighbour moving toward the centre nearest to it (settling into that lane, the end of
    a lane change) stops there; one moving away from it (starting a lane change, or drifting
    inside its lane) stops at the next centre in that direction, i.e. a whole lane change
    is the most it is assumed to do; beyond the outermost centres nothing changes. Constant
    velocity instead carries a lane change on across the next lane within a 2-3 s horizon.

    Parameters
    ----------
    pred : (N+1, M, 2) constant-velocity positions [m]
    y, vy : (M,) observed lateral positions and velocities [m, m/s]
    lane_centres : (L,) lane-centre y of the road, any order [m]
    """
    c = np.sort(np.asarray(lane_centres, dtype=float))
    y = np.asarray(y, dtype=float)
    vy = np.asarray(vy, dtype=float)
    out = pred.copy()
    moving = np.flatnonzero(vy != 0.0)  # nothing to stop for the others
    if c.size == 0 or moving.size == 0:
        return out
    if moving.size < y.size:
        out[:, moving] = stop_at_lane_centre(pred[:, moving], y[moving], vy[moving], c)
        return out
    near = c[np.argmin(np.abs(y[:, None] - c[None, :]), axis=1)]  # (M,)
    up = vy > 0
    # the next centre strictly beyond y in the direction of motion (inf: none)
    above = np.where(c[None, :] > y[:, None], c[None, :], np.inf).min(axis=1)
    below = np.where(c[None, :] < y[:, None], c[None, :], -np.inf).max(axis=1)
    toward = (near - y) * vy > 0
    stop = np.where(toward, near, np.where(up, above, below))
    ys = out[:, :, 1]
    out[:, :, 1] = np.where(up, np.minimum(ys, stop), np.where(vy < 0, np.maximum(ys, stop), ys))
    return out
