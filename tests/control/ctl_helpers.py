"""Shared helpers for the controller tests (imported as ``ctl_helpers``)."""

from __future__ import annotations

import numpy as np

from erpf_sumo.control.base import Neighbours, Observation, Road

BIG = 1e4


def make_obs(
    x: float = 0.0, y: float = 1.75, v: float = 30.0, *, road: Road | None = None,
    v_ref: float = 30.0, y_ref: float = 1.75, nb: Neighbours | None = None, t: float = 0.0,
) -> Observation:
    return Observation(
        t=t, x=x, y=y, v=v, ego_length=5.0, ego_width=1.8,
        road=road if road is not None else Road(0.0, 7.0, np.array([1.75, 5.25]), 3.5),
        v_ref=v_ref, y_ref=y_ref, neighbours=nb if nb is not None else Neighbours.empty(),
    )


def neighbours(xy, vxy) -> Neighbours:
    xy = np.asarray(xy, float).reshape(-1, 2)
    vxy = np.asarray(vxy, float).reshape(-1, 2)
    m = xy.shape[0]
    return Neighbours(
        tuple(f"n{i}" for i in range(m)), xy[:, 0].copy(), xy[:, 1].copy(), vxy[:, 0].copy(),
        vxy[:, 1].copy(), np.full(m, 5.0), np.full(m, 1.8),
    )


UNBOUNDED = dict(
    v_max=BIG, a_min=-BIG, a_max=BIG, vy_max=BIG, da_max=BIG, dvy_max=BIG,
    eps_abs=1e-9, eps_rel=1e-9, max_iter=100000, report_risk=False,
    straighten_to_stop=False,  # with a_min = -BIG every plan could stop at its horizon
)
BIG_ROAD = Road(-BIG, BIG, np.array([1.75, 5.25]), 3.5)


def inputs_of(plan: np.ndarray, dt: float) -> np.ndarray:
    """Recover (a, v_y) (N, 2) from a plan (N+1, 3) of the point-mass model."""
    return np.column_stack([np.diff(plan[:, 2]) / dt, np.diff(plan[:, 1]) / dt])


def as_overrides(kw: dict) -> dict:
    """MPCParams keyword arguments as make_controller overrides (a_max is shared with the
    risk parameters, so it must be qualified)."""
    return {("mpc.a_max" if k == "a_max" else k): v for k, v in kw.items()}
