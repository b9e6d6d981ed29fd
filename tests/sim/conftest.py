"""Fixtures for the SUMO coupling tests: a tiny controller that implements the protocol.

``sim-test`` tracks v_ref and y_ref with proportional gains and brakes IDM-style for a
leader in its corridor: enough to drive the loop without depending on the MPC controllers.
"""

from __future__ import annotations

import numpy as np
import pytest

from erpf_sumo.control.base import Command, Observation, available, register


class SimTestController:
    name = "sim-test"

    def __init__(self, k_v: float | str = 0.8, k_y: float | str = 1.0,
                 accel: float | str | None = None, v_lat: float | str | None = None) -> None:
        self.k_v, self.k_y = float(k_v), float(k_y)
        # Fixed commands (scripted tests): override the feedback when given.
        self.fixed_accel = None if accel is None else float(accel)
        self.fixed_v_lat = None if v_lat is None else float(v_lat)

    def reset(self) -> None:
        pass

    def step(self, obs: Observation) -> Command:
        nb = obs.neighbours
        a = self.k_v * (obs.v_ref - obs.v)
        if len(nb):
            dx = nb.x - obs.x
            corridor = (np.abs(nb.y - obs.y) < 0.5 * (obs.ego_width + nb.width)) & (dx > 0)
            if corridor.any():
                i = int(np.flatnonzero(corridor)[np.argmin(dx[corridor])])
                gap = max(dx[i] - 0.5 * (obs.ego_length + nb.length[i]), 0.1)
                s_star = 2.0 + obs.v * 1.2 + obs.v * (obs.v - nb.vx[i]) / (2 * np.sqrt(6.0))
                a = min(a, 2.0 * (1 - (s_star / gap) ** 2))
        a = float(np.clip(a, -8.0, 3.0))
        v_lat = float(np.clip(self.k_y * (obs.y_ref - obs.y), -1.5, 1.5))
        if self.fixed_accel is not None:
            a = self.fixed_accel
        if self.fixed_v_lat is not None:
            v_lat = self.fixed_v_lat
        plan = np.array([[obs.x, obs.y, obs.v]])
        return Command(a, v_lat, plan, status="solved", iterations=1,
                       diagnostics={"gain": np.full(len(nb), self.k_v)})


if "sim-test" not in available():
    register("sim-test")(SimTestController)


@pytest.fixture
def sim_test_controller() -> str:
    return "sim-test"
