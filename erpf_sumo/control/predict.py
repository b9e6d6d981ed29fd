"""Neighbour prediction over the horizon, behind a small interface a better model can replace."""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from erpf_sumo.control.base import Neighbours
from erpf_sumo.control.model import step_times

FloatArray = NDArray[np.float64]


class Predictor(Protocol):
    """Predicts neighbour centre positions over the horizon."""

    def predict(self, neighbours: Neighbours, N: int, dt: float, t: float = 0.0
                ) -> FloatArray:
        """Positions (N+1, M, 2) [m] at t + k dt, k = 0..N (row 0 = the observed positions);
        ``t`` [s] is the observation's time (a predictor with memory keys it by that)."""

    def reset(self) -> None:
        """Forget what earlier observations taught (between runs)."""


class ConstantVelocity:
    """The paper's prediction: p_i(k) = p_i(0) + v_i k dt."""

    def predict(self, neighbours: Neighbours, N: int, dt: float, t: float = 0.0
                ) -> FloatArray:
        m = len(neighbours)
        xy = np.empty((m, 2))
        xy[:, 0] = neighbours.x
        xy[:, 1] = neighbours.y
        v = np.empty((m, 2))
        v[:, 0] = neighbours.vx
        v[:, 1] = neighbours.vy
        out = step_times(N, dt)[:, None, None] * v  # (N+1, M, 2): p_i(0) + v_i k dt
        out += xy
        return out

    def reset(self) -> None:
        """Nothing to forget."""


class BrakingAware(ConstantVelocity):
    """Constant velocity, except that a neighbour seen braking keeps braking until it stops.

    Each call compares a neighbour's speed along the road with its speed at the previous
    call (the previous control period, at most ``max_gap`` seconds earlier). A drop faster
    than ``threshold`` [m/s^2] is a braking neighbour: its x is predicted at that
    deceleration, x_i(tau) = x_i + v_i s + a_i s^2 / 2 with s = min(tau, v_i / -a_i), at
    rest from then on; its y as under constant velocity. Everyone else moves at constant
    velocity (the paper's prediction), so a car that dawdles or eases off (SUMO's Krauss
    driver slows by up to sigma * accel, 1.3 m/s^2 for the bundled HDVs) is predicted as
    before, and only a real brake changes the plan. Constant velocity carries a braking
    leader on at its speed: a controller then sees the gap close only as fast as it has
    closed so far, and brakes late and gently for a leader that stops hard.

    Parameters
    ----------
    threshold : float
        Smallest deceleration taken as braking [m/s^2], > 0 (inf: constant velocity).
    max_gap : float
        Longest time between two observations of a vehicle that are differenced [s].
    """

    def __init__(self, threshold: float = 4.0, max_gap: float = 0.5) -> None:
        if not threshold > 0:
            raise ValueError(f"threshold must be > 0 [m/s^2], got {threshold!r}")
        self.threshold = float(threshold)
        self.max_gap = float(max_gap)
        self._last: dict[str, tuple[float, float]] = {}  # this call's (t, vx) by id
        self._prev: dict[str, tuple[float, float]] = {}  # the previous call's
        self._t = -np.inf
        self.accel = np.zeros(0)  # the last call's deceleration per neighbour (0: none)

    def reset(self) -> None:
        self._last, self._prev = {}, {}
        self._t = -np.inf
        self.accel = np.zeros(0)

    def braking(self, neighbours: Neighbours, t: float) -> FloatArray:
        """(M,) each neighbour's measured deceleration where it is braking (< 0), else 0;
        remembers this call's speeds (a second call at the same ``t`` reuses the first
        one's reference speeds)."""
        return self._braking(neighbours, t)[0]

    def _braking(self, neighbours: Neighbours, t: float) -> tuple[FloatArray, bool]:
        """:meth:`braking`, and whether any neighbour brakes."""
        M = len(neighbours)
        a = np.zeros(M)
        if M == 0 or not math.isfinite(self.threshold):
            return a, False
        vx = np.asarray(neighbours.vx, dtype=float).tolist()
        last = self._last
        if t != self._t:
            self._prev, self._t = last, t
            last = self._last = {}
        prev = self._prev
        thr, max_gap = -self.threshold, self.max_gap
        hit = False
        for j, vid in enumerate(neighbours.ids):
            vxj = vx[j]
            seen = prev.get(vid)
            if seen is not None:
                gap = t - seen[0]
                if 0.0 < gap <= max_gap:
                    acc = (vxj - seen[1]) / gap
                    if acc < thr and vxj > 0.0:
                        a[j] = acc
                        hit = True
            last[vid] = (t, vxj)
        return a, hit

    def predict(self, neighbours: Neighbours, N: int, dt: float, t: float = 0.0
                ) -> FloatArray:
        out = super().predict(neighbours, N, dt, t)
        a, braking = self._braking(neighbours, t)
        self.accel = a
        if braking:
            hit = np.flatnonzero(a < 0.0)
            vx = np.asarray(neighbours.vx, dtype=float)[hit]
            x0 = np.asarray(neighbours.x, dtype=float)[hit]
            tau = step_times(N, dt)[:, None]  # (N+1, 1)
            s = np.minimum(tau, vx / -a[hit])
            out[:, hit, 0] = x0 + vx * s + 0.5 * a[hit] * s * s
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


def followers_yield(pred: FloatArray, x: FloatArray, y: FloatArray, vx: FloatArray,
                    width: FloatArray, ego_x: float, ego_y: float, ego_v: float,
                    ego_width: float, dt: float) -> FloatArray:
    """``pred`` (N+1, M, 2) with each follower in the ego's path predicted at no more than
    the ego's speed.

    A follower is behind the ego (centre behind its centre), overlapping it across the road
    (side gap < 0) and faster than the ego: under constant velocity it drives into the ego,
    and every plan, however it brakes or holds its speed, looks as if it collided; the
    ego would then dodge sideways out of its own lane (into the next lane's traffic) away
    from a car whose driver is the one who must brake. Here the follower keeps its gap:
    x_i(k) = min(x_i(k), x_i + v_ego k dt). The ego's braking still closes on it, so the
    risk and the floor still count a follower the ego brakes in front of; a car beside or
    in the next lane is not touched (a lane change keeps looking at its constant velocity).
    """
    x = np.asarray(x, dtype=float)
    hit = np.flatnonzero(
        (x < ego_x) & (np.asarray(vx, dtype=float) > ego_v)
        & (np.abs(np.asarray(y, dtype=float) - ego_y)
           < 0.5 * (np.asarray(width, dtype=float) + ego_width)))
    if hit.size == 0:
        return pred
    out = pred.copy()
    k = np.arange(pred.shape[0], dtype=float)[:, None] * dt
    out[:, hit, 0] = np.minimum(out[:, hit, 0], x[hit] + max(ego_v, 0.0) * k)
    return out
