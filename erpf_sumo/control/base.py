"""The one interface every controller implements, and the registry of controllers by name.

The simulation loop builds an :class:`Observation` each control period, calls
``controller.step(obs)`` and applies the returned :class:`Command`. It never asks which
kind of controller it holds.

Frames and units: all positions are in the *road frame* (x along the road in the
direction of travel, y to the left, metres, y = 0 on the right road edge where the ego's
route starts; on a curved road x is the arc length along it and y the offset across it),
speeds in m/s, times in s. The SUMO x-y to road-frame mapping lives in
:mod:`erpf_sumo.sim.frame` only.
"""

from __future__ import annotations

import math
from collections.abc import Callable, MutableMapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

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
class RoadAhead:
    """The road along x as piecewise-constant tables: row k holds for x in [x[k], x[k+1]).

    Where the road changes along x (lanes added or dropped, a speed limit per edge), the
    controllers bound each step of their horizon by the row at its predicted x. Before
    ``x[0]`` the first row holds, after the last knot the last row.

    Attributes
    ----------
    x : (K,) float [m]
        Increasing knots in the road frame.
    y_min, y_max : (K,) float [m]
        Right and left road edges.
    v_max : (K,) float [m/s]
        Speed bound (the speed limit the ego keeps to; +inf for none).
    """

    x: FloatArray
    y_min: FloatArray
    y_max: FloatArray
    v_max: FloatArray
    _suffix_argmin: dict[float, NDArray[np.intp]] = field(
        default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        k = np.asarray(self.x).shape
        if len(k) != 1 or k[0] == 0:
            raise ValueError(f"RoadAhead.x must be a non-empty 1-D array, got shape {k}")
        for name in ("y_min", "y_max", "v_max"):
            if np.asarray(getattr(self, name)).shape != k:
                raise ValueError(f"RoadAhead.{name} must have the shape of x, {k}")
        if np.any(np.diff(self.x) <= 0):
            raise ValueError("RoadAhead.x must be strictly increasing")

    def rows(self, x: ArrayLike) -> NDArray[np.intp]:
        """Row index for each road-frame ``x`` (any shape)."""
        i = np.asarray(self.x).searchsorted(np.asarray(x, dtype=float), side="right") - 1
        return np.maximum(i, 0)  # searchsorted gives at most len(x): i <= len(x) - 1

    def at(self, x: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(y_min, y_max, v_max) at each ``x``."""
        i = self.rows(x)
        return self.y_min[i], self.y_max[i], self.v_max[i]

    def speed_bound(self, x: ArrayLike, decel: float) -> FloatArray:
        """The speed bound at each ``x`` that meets every lower limit ahead in time.

        min(v_max(x), min over knots x_j > x of sqrt(v_max_j^2 + 2 decel (x_j - x))): a
        vehicle at this bound, braking at ``decel`` [m/s^2], is at each limit where it
        starts (as SUMO's drivers are), however far beyond a horizon it lies.

        The knot that attains the minimum is the one of least v_max_j^2 + 2 decel x_j among
        those ahead, the same for every x between two knots: a suffix argmin over the knots,
        computed once per ``decel``, so a call costs a search, not a pass over all knots.
        """
        xq = np.asarray(x, dtype=float)
        flat = xq.reshape(-1)
        out = self.v_max[self.rows(flat)].astype(float)
        first = np.searchsorted(self.x, flat, side="right")  # the first knot ahead
        ahead = first < len(self.x)
        if ahead.any():
            j = self._binding_knot(float(decel))[first[ahead]]
            reach = np.sqrt(self.v_max[j] ** 2 + 2.0 * decel * (self.x[j] - flat[ahead]))
            out[ahead] = np.minimum(out[ahead], reach)
        return out.reshape(xq.shape)

    def _binding_knot(self, decel: float) -> NDArray[np.intp]:
        """(K,) for each knot k, the knot j >= k of least v_max_j^2 + 2 decel x_j."""
        cached = self._suffix_argmin.get(decel)
        if cached is None:
            e = np.asarray(self.v_max, dtype=float) ** 2 + 2.0 * decel * self.x
            cached = np.empty(len(e), dtype=np.intp)
            best = len(e) - 1
            for k in range(len(e) - 1, -1, -1):  # once per table and decel, not per step
                if e[k] <= e[best]:
                    best = k
                cached[k] = best
            self._suffix_argmin[decel] = cached
        return cached


@dataclass(frozen=True)
class Road:
    """The road in the road frame, as the controllers see it.

    Attributes
    ----------
    y_min, y_max : float [m]
        Right and left road edges at the ego.
    lane_centres : (L,) float [m]
        Centre lines of the lanes at the ego, increasing (rightmost lane first).
    lane_width : float [m]
    ahead : RoadAhead or None
        How the edges and the speed bound change along the road; None: a road that stays
        as it is at the ego (no speed limit beyond the controller's own ``v_max``).
    """

    y_min: float
    y_max: float
    lane_centres: FloatArray
    lane_width: float
    ahead: RoadAhead | None = None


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
    ego_psi : float [rad]
        The ego's heading relative to the road (left positive); 0 by default. The plant
        turns it by at most ``TURN_CURVATURE`` per metre driven, so at low speed it lags
        the command: the clearance floor measures the footprint turned to it.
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
    ego_psi: float = 0.0

    def validate(self) -> None:
        """Raise ValueError naming the first non-finite or inconsistent field."""
        nb = self.neighbours
        m = len(nb.ids)
        try:  # the usual case in two checks; the field-by-field search only on a failure
            ok = math.isfinite(math.fsum((self.t, self.x, self.y, self.v, self.ego_length,
                                          self.ego_width, self.v_ref, self.y_ref,
                                          self.ego_psi)))
            arrs = np.array((nb.x, nb.y, nb.vx, nb.vy, nb.length, nb.width), dtype=float)
            ok = ok and arrs.shape == (6, m) and bool(np.isfinite(arrs).all())
        except (TypeError, ValueError, OverflowError):
            ok = False
        if ok:
            return
        for name in ("t", "x", "y", "v", "ego_length", "ego_width", "v_ref", "y_ref",
                     "ego_psi"):
            val = getattr(self, name)
            if not math.isfinite(val):
                raise ValueError(f"observation field {name!r} is not finite: {val!r}")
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
        Lateral velocity to apply over the next control period; |v_lat| <= tan(psi_max)
        min(v, v + dt accel), so the heading atan2(v_lat, v) stays within psi_max.
    plan : (N+1, 3) float
        Planned states (x, y, v) over the horizon, row 0 the current state.
    status : str
        "solved", or the fallback taken ("fallback-shifted", "fallback-emergency",
        "fallback-aeb": the automatic emergency brake).
    iterations : int
        Total OSQP iterations over all SQP passes this step.
    solve_time_s : float [s]
        Wall time of the whole control step (all passes).
    diagnostics : mapping
        Per-neighbour arrays keyed by name (``eta``, ``ef``, ``a``, ``b``, ``ttc``, ``twh``,
        ``risk``), aligned with ``Observation.neighbours.ids``; and scalars such as
        ``sqp_passes`` and ``objective``. A dict, or a mapping that computes some entries
        when first read (:class:`erpf_sumo.control.diagnostics.Diagnostics`).
    timing : dict[str, float]
        Wall time [s] of the step's phases, keyed by phase (the MPC controllers:
        :data:`erpf_sumo.control.mpc.TIMING_KEYS`); for profiling, not logged by the runner.
    """

    accel: float
    v_lat: float
    plan: FloatArray
    status: str = "solved"
    iterations: int = 0
    solve_time_s: float = 0.0
    diagnostics: MutableMapping[str, Any] = field(default_factory=dict)
    timing: dict[str, float] = field(default_factory=dict)

    @property
    def is_fallback(self) -> bool:
        return self.status.startswith("fallback")


class Controller(Protocol):
    """Every controller: configured on construction, ``reset()`` per run, ``step()`` per period.

    A controller may also declare ``plant = "sumo"``: the ego is then moved by SUMO's own
    driver model and the command is only logged (the ``sumo`` baseline); by default the
    simulator integrates the command on the point-mass plant.
    """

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
    from erpf_sumo.control import controllers, sumo_driver  # noqa: F401
