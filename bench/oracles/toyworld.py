"""A tiny deterministic point-mass world for controller tests and benchmarks (no SUMO).

The ego follows the controller's model exactly (s_{k+1} = A s_k + B u_k); neighbours drive
at constant velocity. Used to close the loop in ``tests/control`` and ``bench``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from erpf_sumo.control.base import Command, Controller, Neighbours, Observation, Road

FloatArray = NDArray[np.float64]

TWO_LANES = Road(0.0, 7.0, np.array([1.75, 5.25]), 3.5)
THREE_LANES = Road(0.0, 10.5, np.array([1.75, 5.25, 8.75]), 3.5)


@dataclass
class ToyWorld:
    """Ego state plus constant-velocity neighbours.

    Attributes
    ----------
    ego : (3,) x, y, v [m, m, m/s]
    nb_xy : (M, 2) neighbour centres [m]; nb_v : (M, 2) velocities [m/s]
    nb_len, nb_wid : (M,) footprint [m]
    """

    ego: FloatArray
    nb_xy: FloatArray
    nb_v: FloatArray
    road: Road = TWO_LANES
    v_ref: float = 30.0
    y_ref: float = 1.75
    ego_length: float = 5.0
    ego_width: float = 1.8
    nb_len: FloatArray = field(default_factory=lambda: np.zeros(0))
    nb_wid: FloatArray = field(default_factory=lambda: np.zeros(0))
    t: float = 0.0

    def __post_init__(self) -> None:
        self.ego = np.asarray(self.ego, dtype=float).copy()
        self.nb_xy = np.asarray(self.nb_xy, dtype=float).reshape(-1, 2).copy()
        self.nb_v = np.asarray(self.nb_v, dtype=float).reshape(-1, 2).copy()
        m = self.nb_xy.shape[0]
        if self.nb_len.size == 0:
            self.nb_len = np.full(m, 5.0)
        if self.nb_wid.size == 0:
            self.nb_wid = np.full(m, 1.8)

    def observe(self) -> Observation:
        m = self.nb_xy.shape[0]
        nb = Neighbours(
            ids=tuple(f"v{i}" for i in range(m)),
            x=self.nb_xy[:, 0].copy(), y=self.nb_xy[:, 1].copy(),
            vx=self.nb_v[:, 0].copy(), vy=self.nb_v[:, 1].copy(),
            length=self.nb_len.copy(), width=self.nb_wid.copy(),
        )
        return Observation(
            t=self.t, x=float(self.ego[0]), y=float(self.ego[1]), v=float(self.ego[2]),
            ego_length=self.ego_length, ego_width=self.ego_width, road=self.road,
            v_ref=self.v_ref, y_ref=self.y_ref, neighbours=nb,
        )

    def advance(self, cmd: Command, dt: float) -> None:
        x, y, v = self.ego
        self.ego = np.array([x + dt * v, y + dt * cmd.v_lat, v + dt * cmd.accel])
        self.nb_xy = self.nb_xy + dt * self.nb_v
        self.t += dt

    def gaps(self) -> tuple[FloatArray, FloatArray]:
        """Bumper-to-bumper longitudinal and side-to-side lateral gaps (M,) [m] (< 0: overlap)."""
        d = np.abs(self.nb_xy - self.ego[None, :2])
        gx = d[:, 0] - 0.5 * (self.ego_length + self.nb_len)
        gy = d[:, 1] - 0.5 * (self.ego_width + self.nb_wid)
        return gx, gy

    def collided(self) -> bool:
        gx, gy = self.gaps()
        return bool(np.any((gx < 0) & (gy < 0)))

    def clearance(self) -> float:
        """Smallest footprint clearance max(gap_x, gap_y) over neighbours [m]."""
        gx, gy = self.gaps()
        if gx.size == 0:
            return np.inf
        return float(np.min(np.maximum(gx, gy)))


def run_closed_loop(
    ctrl: Controller, world: ToyWorld, steps: int, dt: float = 0.1
) -> dict[str, object]:
    """Step ``ctrl`` in ``world``; returns ego trajectory (steps+1, 3), min clearance,
    collision flag, commands."""
    ctrl.reset()
    traj = np.empty((steps + 1, 3))
    traj[0] = world.ego
    cmds = []
    min_clear = world.clearance()
    collided = world.collided()
    for i in range(steps):
        cmd = ctrl.step(world.observe())
        cmds.append(cmd)
        world.advance(cmd, dt)
        traj[i + 1] = world.ego
        min_clear = min(min_clear, world.clearance())
        collided = collided or world.collided()
    return {"traj": traj, "min_clearance": min_clear, "collided": collided, "commands": cmds}
