"""The one interface every controller implements, and the registry of controllers by name.

The simulation loop builds an :class:`Observation` each control period, calls
``controller.step(obs)`` and applies the returned :class:`Command`. It never asks which
kind of controller it holds.

Frames and units: all positions are in the *road frame* (x along the road in the
direction of travel, y to the left, metres, origin at the right road edge of the section),
speeds in m/s, times in s. The SUMO-xy to road-frame mapping lives in
:mod:`erpf_sumo.sim.road` only.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Neighbours:
    """Sensed vehicles at one instant, as parallel arrays of length M (M may be 0).

    Attributes
    ----------
    ids : tuple[str, ...]
        Vehicle ids (stable across steps; the history evolution factor is keyed by them).
    x, y : (M,) float [m]
        Centre of the footprint in the road frame.
    vx, vy : (M,) float [m/s]
        Velocity in the road frame.
    length, width : (M,) float [m]
        Footprint size.
    """

    ids: tuple[str, ...]
    x: FloatArray
    y: FloatArray
    vx: FloatArray
    vy: FloatArray
    length: FloatArray
    width: FloatArray

    def __len__(self) -> int:
        return len(self.ids)

    @staticmethod
    def empty() -> Neighbours:
        z = np.zeros(0)
        return Neighbours((), z, z, z, z, z, z)


@dataclass(frozen=True)
class Road:
    """Straight road in the road frame.

    Attributes
    ----------
    y_min, y_max : float [m]
        Right and left road edges.
    lane_centres : (L,) float [m]
        Lane centre lines, increasing (rightmost lane first).
    lane_width : float [m]
    """

    y_min: float
    y_max: float
    lane_centres: FloatArray
    lane_width: float


@dataclass(frozen=True)
class Observation:
    """What a controller sees at one control instant.

    Attributes
    ----------
    t : float [s]
    x, y, v : float [m, m, m/s]
        Ego centre position in the road frame and longitudinal speed.
    ego_length, ego_width : float [m]
    road : Road
    v_ref : float [m/s]
        Reference speed.
    y_ref : float [m]
        Lateral reference (target lane centre) at the end of the horizon.
    neighbours : Neighbours
    """

    t: float
    x: float
    y: float
    v: float
    ego_length: float
    ego_width: float
    road: Road
    v_ref: float
    y_ref: float
    neighbours: Neighbours

    def validate(self) -> None:
        """Raise ValueError naming the first non-finite or inconsistent field."""
        for name in ("t", "x", "y", "v", "ego_length", "ego_width", "v_ref", "y_ref"):
            val = getattr(self, name)
            if not math.isfinite(val):
                raise ValueError(f"observation field {name!r} is not finite: {val!r}")
        nb = self.neighbours
        m = len(nb.ids)
        for name in ("x", "y", "vx", "vy", "length", "width"):
            arr = np.asarray(getattr(nb, name))
            if arr.shape != (m,):
                raise ValueError(
                    f"observation field 'neighbours.{name}' has shape {arr.shape}, expected ({m},)"
                )
            if not np.all(np.isfinite(arr)):
                bad = int(np.flatnonzero(~np.isfinite(arr))[0])
                raise ValueError(
                    f"observation field 'neighbours.{name}' is not finite for neighbour "
                    f"{nb.ids[bad]!r}: {arr[bad]!r}"
                )


@dataclass
class Command:
    """What a controller returns.

    Attributes
    ----------
    accel : float [m/s^2]
        Longitudinal acceleration to apply over the next control period.
    v_lat : float [m/s]
        Lateral velocity to apply over the next control period.
    plan : (N+1, 3) float
        Planned states (x, y, v) over the horizon, row 0 the current state.
    status : str
        "solved", or the fallback taken ("fallback-shifted", "fallback-emergency").
    iterations : int
        Total OSQP iterations over all SQP passes this step.
    solve_time_s : float [s]
        Wall time of the whole control step (all passes).
    diagnostics : dict
        Per-neighbour arrays keyed by name (``eta``, ``ef``, ``a``, ``b``, ``ttc``, ``twh``,
        ``risk``), aligned with ``Observation.neighbours.ids``; and scalars such as
        ``sqp_passes`` and ``objective``.
    """

    accel: float
    v_lat: float
    plan: FloatArray
    status: str = "solved"
    iterations: int = 0
    solve_time_s: float = 0.0
    diagnostics: dict[str, Any] = field(default_factory=dict)

    @property
    def is_fallback(self) -> bool:
        return self.status.startswith("fallback")


class Controller(Protocol):
    """Every controller: configured on construction, ``reset()`` per run, ``step()`` per period."""

    name: str

    def reset(self) -> None:
        """Forget all run state (histories, warm starts, counters)."""

    def step(self, obs: Observation) -> Command:
        """Plan from ``obs`` and return the command for the next control period."""


ControllerFactory = Callable[..., Controller]
_REGISTRY: dict[str, ControllerFactory] = {}


def register(name: str) -> Callable[[ControllerFactory], ControllerFactory]:
    """Class decorator: register a controller factory under ``name`` (duplicates refused)."""

    def deco(factory: ControllerFactory) -> ControllerFactory:
        if name in _REGISTRY:
            raise ValueError(f"controller {name!r} is registered twice")
        _REGISTRY[name] = factory
        return factory

    return deco


def available() -> list[str]:
    """Names of every registered controller, sorted."""
    _load_builtin()
    return sorted(_REGISTRY)


def make_controller(name: str, **overrides: Any) -> Controller:
    """Build the controller registered as ``name``; ``overrides`` set its parameters.

    Raises
    ------
    ValueError
        Unknown name (the message lists the valid ones) or unknown parameter.
    """
    _load_builtin()
    try:
        factory = _REGISTRY[name]
    except KeyError:
        raise ValueError(
            f"unknown controller {name!r}; valid controllers: {', '.join(sorted(_REGISTRY))}"
        ) from None
    return factory(**overrides)


def _load_builtin() -> None:
    # Importing the module runs its @register decorators; done lazily so that importing
    # this interface module stays cheap and free of side effects.
    from erpf_sumo.control import controllers  # noqa: F401
