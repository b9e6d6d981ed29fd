"""The closed loop: SUMO (libsumo) drives the traffic, a registered controller drives the ego.

One simulation per process (libsumo is a singleton). Each control period the runner

1. reads the sensed vehicles from a context subscription around the ego (one call),
2. maps them to the road frame (:mod:`erpf_sumo.sim.road`), asks the behaviour layer
   (:mod:`erpf_sumo.sim.reference`) for the target lane, builds an
   :class:`~erpf_sumo.control.base.Observation` and calls ``controller.step``;
3. applies the command for the period: each SUMO step it integrates the point mass
   (x, y, v) with (a, v_y), moves the ego with ``vehicle.moveToXY(keepRoute=2)`` and a
   heading angle, sets SUMO's speed to match, calls ``simulationStep`` and checks where SUMO
   put the ego and whether anything overlaps it.

The ego's own speed and lane-change logic are off (speed mode 0, lane-change mode 0); the
HDVs keep SUMO's car-following and SL2015 sublane lane changing, so they react to the ego.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Protocol

import numpy as np

from erpf_sumo.control.base import Command, Neighbours, Observation
from erpf_sumo.errors import UserError
from erpf_sumo.outputs import atomic_dir, check_seed
from erpf_sumo.sim import geometry
from erpf_sumo.sim.hdv import RandomAccelerations, hold_constant
from erpf_sumo.sim.metrics import summarise
from erpf_sumo.sim.params import ScenarioParams
from erpf_sumo.sim.reference import LaneReference
from erpf_sumo.sim.road import RoadFrame
from erpf_sumo.sim.scenario import ScenarioFiles, read_scenario
from erpf_sumo.sim.sumo_options import BASE_OPTIONS as _BASE_OPTIONS
from erpf_sumo.sim.sumo_options import GUI_OPTIONS as _GUI_OPTIONS
from erpf_sumo.sim.sumo_options import check_display as _check_display
from erpf_sumo.sim.sumo_options import close as _close
from erpf_sumo.sim.sumo_options import gui_binary as _gui_binary
from erpf_sumo.sim.sumo_options import merge_options as _merge_options
from erpf_sumo.sim.sumo_options import sumo_module as _sumo_module
from erpf_sumo.sim.sumo_options import user_option

_END_MARGIN = 1.0  # [m] the ego may not get closer than this to the end of the road edge
_DEFAULT_END = 20.0  # [s] when neither --end nor the config's <end> says


@dataclass(frozen=True)
class RunConfig:
    """One run.

    Attributes
    ----------
    config : Path
        A ``.sumocfg``.
    controller : str
        Registered controller name (see :func:`erpf_sumo.control.available`).
    ego_id : str
        The ego's vehicle id in the route files.
    seed : int
        SUMO's ``--seed`` and the seed of the HDV random-acceleration generator,
        0 <= seed < 2**31.
    end : float | None [s]
        Simulation end; None: the config's ``<end>`` (20 s if it has none); ``math.inf``:
        until the ego reaches the end of its road edge (the run then completes).
    overrides : Mapping[str, str]
        ``--set KEY=VALUE``: scenario parameters (:class:`ScenarioParams`) or controller /
        risk parameters by name.
    sumo_args : tuple[str, ...]
        Passed to SUMO after the coupling's own options (checked by
        :func:`erpf_sumo.sim.sumo_options.check_user_args`).
    gui : bool
        Run sumo-gui through traci instead of libsumo.
    """

    config: Path
    controller: str = "erpf"
    ego_id: str = "ego"
    seed: int = 0
    end: float | None = None
    overrides: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    sumo_args: tuple[str, ...] = ()
    gui: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "config", Path(self.config))
        object.__setattr__(self, "overrides", MappingProxyType(dict(self.overrides)))
        object.__setattr__(self, "sumo_args", tuple(self.sumo_args))
        object.__setattr__(self, "seed", check_seed(self.seed, "seed"))
        if self.end is not None and not self.end > 0:  # nan and <= 0 fail; inf is allowed
            raise ValueError(f"RunConfig.end must be > 0 seconds, got {self.end!r}")
        if not self.ego_id:
            raise ValueError("RunConfig.ego_id must not be empty")


@dataclass
class RunResult:
    """What a run produced.

    Attributes
    ----------
    summary : dict
        The metrics (:mod:`erpf_sumo.sim.metrics`), plus ``scenario``, ``controller``,
        ``seed``, ``status`` ("completed" or "error") and ``error`` (message or "").
        JSON-serialisable; units in the key names.
    steps : pandas.DataFrame
        One row per control step.
    neighbours : pandas.DataFrame
        One row per control step and sensed neighbour.
    warnings : list[str]
        What the user should know about the run although it ran: the ego starting on top
        of another vehicle, no traffic at all, SUMO's warnings (counted in the summary's
        ``sumo_warnings``, the first one quoted; SUMO prints them all to stderr itself).
    """

    summary: dict[str, Any]
    steps: Any
    neighbours: Any
    warnings: list[str] = field(default_factory=list)


class SimulationError(Exception):
    """The simulation failed mid-run; ``partial`` holds whatever was logged until then."""

    def __init__(self, message: str, partial: RunResult | None = None) -> None:
        super().__init__(message)
        self.partial = partial


@dataclass
class SimContext:
    """What a :class:`StepHook` sees.

    Attributes
    ----------
    traci : module
        The libsumo (or, with --gui, traci) module of the running simulation.
    road : RoadFrame
    time : float [s]
        Current simulation time.
    step_length : float [s]
    ego_id : str
    params : ScenarioParams
    controlled_ids : set[str]
        Vehicles a hook moves itself: excluded from random acceleration episodes.
    """

    traci: Any
    road: RoadFrame
    time: float
    step_length: float
    ego_id: str
    params: ScenarioParams
    controlled_ids: set[str] = field(default_factory=set)


class StepHook(Protocol):
    """Extension point (e.g. NGSIM replay: recorded vehicles moved by moveToXY each step)."""

    def on_start(self, ctx: SimContext) -> None:
        """Called once, after the ego is in the simulation and before the first control step."""

    def before_step(self, ctx: SimContext) -> None:
        """Called before every ``simulationStep`` (``ctx.time`` is the current time)."""


# ---------------------------------------------------------------------------- set-up
def _split_overrides(
    values: Mapping[str, str], controller: str, source: str
) -> tuple[dict[str, str], dict[str, str]]:
    """Split ``values`` into scenario and controller parameters (unknown names: UserError)."""
    scen_names = ScenarioParams.names()
    ctrl_names: list[str] | None
    try:
        from erpf_sumo.control.controllers import controller_params
    except ImportError:  # the controller module does not list its parameters (yet)
        ctrl_names = None
    else:
        from erpf_sumo.control.base import available

        try:
            ctrl_names = list(controller_params(controller))
        except ValueError as exc:
            # A controller registered elsewhere (not listed by the built-in module) gets its
            # parameters checked by its own factory.
            if controller not in available():
                raise UserError(str(exc)) from None
            ctrl_names = None
    scen: dict[str, str] = {}
    ctrl: dict[str, str] = {}
    for key, val in values.items():
        if key in scen_names:
            scen[key] = val
        elif ctrl_names is None or key in ctrl_names:
            ctrl[key] = val
        else:
            raise UserError(
                f"{source}: unknown parameter {key!r}. Scenario parameters: "
                f"{', '.join(scen_names)}. Parameters of controller {controller!r}: "
                f"{', '.join(ctrl_names) or 'none'}"
            )
    return scen, ctrl


def _controller_param_names(controller: str) -> list[str]:
    """Parameter names the built-in controller module lists for ``controller`` ([] if none)."""
    try:
        from erpf_sumo.control.controllers import controller_params

        return list(controller_params(controller))
    except (ImportError, ValueError):
        return []


# ---------------------------------------------------------------------------- the logs
class _Logs:
    """Per-control-step and per-SUMO-step numpy arrays that grow with the run (capacity
    doubled when full, so the memory follows the steps taken, not the requested end; no
    pandas in the loop)."""

    # name -> (dtype, fill)
    _CTRL: dict[str, tuple[Any, Any]] = {
        **{n: (float, np.nan) for n in ("t", "x", "y", "v", "psi", "accel", "v_lat", "y_ref",
                                        "solve_time_s", "min_clearance", "min_ttc")},
        "pos_err": (float, 0.0),
        "target_lane": (np.int64, -1), "lane": (np.int64, -1),
        **{n: (np.int64, 0) for n in ("iterations", "n_nb", "collision_onsets",
                                      "sumo_collision_onsets")},
        "fallback": (bool, False), "status": (object, None),
    }
    _FINE: dict[str, tuple[Any, Any]] = {n: (float, np.nan)
                                         for n in ("fine_t", "fine_clear", "fine_ttc")}

    def __init__(self, capacity: int = 256) -> None:
        self.k = 0  # control steps logged
        self.j = 0  # SUMO steps logged
        for names in (self._CTRL, self._FINE):
            for name, (dtype, fill) in names.items():
                setattr(self, name, np.full(capacity, fill, dtype=dtype))
        self.nb_chunks: list[dict[str, np.ndarray]] = []

    @property
    def capacity(self) -> int:
        """Allocated control steps."""
        return len(self.t)

    @staticmethod
    def _grow(obj: Any, names: dict[str, tuple[Any, Any]], need: int) -> None:
        first = getattr(obj, next(iter(names)))
        if need <= len(first):
            return
        size = max(need, 2 * len(first))
        for name, (dtype, fill) in names.items():
            old = getattr(obj, name)
            new = np.full(size, fill, dtype=dtype)
            new[: len(old)] = old
            setattr(obj, name, new)

    def reserve(self, n_ctrl: int) -> None:
        """Room for control steps 0..n_ctrl-1."""
        self._grow(self, self._CTRL, n_ctrl)

    def add_fine(self, t: float, clear: float, ttc: float) -> None:
        self._grow(self, self._FINE, self.j + 1)
        self.fine_t[self.j], self.fine_clear[self.j], self.fine_ttc[self.j] = t, clear, ttc
        self.j += 1


@dataclass
class _Sensed:
    """Sensed vehicles at one SUMO step, road frame, footprint centres. Arrays are (M,)."""

    ids: tuple[str, ...]
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    length: np.ndarray
    width: np.ndarray
    clearance: np.ndarray
    overlap: np.ndarray
    ttc: np.ndarray

    def neighbours(self) -> Neighbours:
        return Neighbours(self.ids, self.x, self.y, self.vx, self.vy, self.length, self.width)


# ---------------------------------------------------------------------------- the run
class _Run:
    """State of one closed-loop run (an implementation detail of :func:`run_scenario`)."""

    def __init__(self, cfg: RunConfig, hooks: Sequence[StepHook], progress: bool) -> None:
        self.cfg = cfg
        self.hooks = tuple(hooks)
        self.progress = progress
        self.files: ScenarioFiles = read_scenario(cfg.config, cfg.ego_id)
        scen_file, ctrl_file = _split_overrides(
            self.files.ego_params, cfg.controller,
            f"{self.files.ego_file}: <param> of {cfg.ego_id!r}",
        )
        scen_set, ctrl_set = _split_overrides(cfg.overrides, cfg.controller, "--set")
        try:
            params = ScenarioParams().with_values(scen_file, f"<param> of {cfg.ego_id!r}")
            self.params = params.with_values(scen_set, "--set")
        except ValueError as exc:
            raise UserError(str(exc)) from None
        from erpf_sumo.control import base as control_base

        ctrl = {**ctrl_file, **ctrl_set}
        # The controller's sample time follows the control period unless set explicitly.
        if "dt" not in ctrl and "dt" in _controller_param_names(cfg.controller):
            ctrl["dt"] = repr(self.params.control_period)
        try:
            self.controller = control_base.make_controller(cfg.controller, **ctrl)
        except (ValueError, TypeError) as exc:
            raise UserError(f"controller {cfg.controller!r}: {exc} (scenario parameters: "
                            f"{', '.join(ScenarioParams.names())})") from None
        self.end = cfg.end if cfg.end is not None else (self.files.end or _DEFAULT_END)
        if self.end <= self.files.ego_depart:
            raise UserError(f"the run ends at {self.end} s, before the ego departs at "
                            f"{self.files.ego_depart} s; raise --end")
        self.tc = _sumo_module(cfg.gui)
        if cfg.gui:
            _check_display()
        self.rng = np.random.default_rng(cfg.seed)
        self.constant_hdvs = self.params.hdv_model == "constant"
        self.hdv = RandomAccelerations(self.params.hdv_accel_rate, self.params.hdv_accel_max,
                                       self.params.hdv_accel_duration, self.rng,
                                       hold=self.constant_hdvs)
        self._held: set[str] = set()
        self._tmp: Any = None  # TemporaryDirectory of randomised route files
        self.init_layout = "nominal"
        self.jitter: tuple[Any, Any] | None = None  # (Layout, Jitter) when randomised
        self.logs: _Logs | None = None
        self.error = ""
        self.collisions = 0
        self.sumo_collisions = 0
        self._overlapping: set[str] = set()
        self._sumo_colliding: set[str] = set()
        self.initial_overlaps: tuple[str, ...] = ()
        self.departed = 0  # vehicles SUMO inserted (the ego included)
        self.reached_road_end = False
        self.warnings: list[str] = []
        self._logdir: Any = None  # TemporaryDirectory of SUMO's error log
        self.error_log: Path | None = None
        self.t_wall0 = time.perf_counter()

    # ------------------------------------------------------------------ SUMO start
    def start(self) -> None:
        cfg, tc = self.cfg, self.tc
        binary = _gui_binary() if cfg.gui else "sumo"
        ours: tuple[str, ...] = ("--lateral-resolution", repr(self.params.lateral_resolution),
                                 *_BASE_OPTIONS)
        routes = self._randomised_routes()
        if routes:
            ours = ("--route-files", ",".join(map(str, routes)), *ours)
        # SUMO's warnings (it also prints them to stderr) are read back from its error log.
        user_log = user_option(cfg.sumo_args, "error-log")
        if user_log is None:
            import tempfile

            self._logdir = tempfile.TemporaryDirectory(prefix="erpf_sumo_log_")
            self.error_log = Path(self._logdir.name) / "sumo_errors.log"
            ours = (*ours, "--error-log", str(self.error_log))
        else:
            self.error_log = Path(user_log)
        cmd = [binary, "-c", str(cfg.config), "--seed", str(int(cfg.seed)),
               *_merge_options(ours, cfg.sumo_args)]
        if cfg.gui:
            cmd += list(_GUI_OPTIONS)
        _close(tc)  # one simulation per process: never run on top of a stale one
        try:
            tc.start(cmd)
        except (tc.TraCIException, tc.FatalTraCIError) as exc:
            _close(tc)
            msg = str(exc).strip().replace("\n", ";")
            raise UserError(f"SUMO could not load {cfg.config}: {msg}") from None
        self.dt = float(tc.simulation.getDeltaT())
        ratio = self.params.control_period / self.dt
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise UserError(
                f"control_period {self.params.control_period} s must be a whole multiple of "
                f"SUMO's step length {self.dt} s (set <step-length> in {cfg.config} or "
                "--set control_period=...)"
            )
        self.n_sub = int(round(ratio))

    def _randomised_routes(self) -> list[Path]:
        """Route-file copies with this seed's layout (:mod:`erpf_sumo.sim.layout`), or []."""
        p, files = self.params, self.files
        randomise = self.cfg.seed > 0 and p.randomises_layout
        if not randomise and math.isnan(p.hdv_sigma):
            return []
        given = {a.split("=", 1)[0] for a in self.cfg.sumo_args if a.startswith("-")}
        if given & {"-r", "--route-files"}:
            raise UserError("route files given after -- cannot be randomised: put them in the "
                            "config's <route-files>, or --set init_pos_jitter=0 --set "
                            "init_speed_jitter=0 (and leave hdv_sigma unset)")
        if files.net_file is None:
            raise UserError(f"{self.cfg.config}: no <net-file>; init_pos_jitter, "
                            "init_speed_jitter and hdv_sigma need it (or set them to 0 / nan)")
        import tempfile

        from erpf_sumo.sim.layout import write_randomised_routes

        self._tmp = tempfile.TemporaryDirectory(prefix="erpf_sumo_routes_")
        try:
            paths, layout, jit = write_randomised_routes(
                files.route_files, files.net_file, self.cfg.ego_id, files.ego_depart,
                Path(self._tmp.name), pos_jitter=p.init_pos_jitter,
                speed_jitter=p.init_speed_jitter, min_gap=p.init_min_gap,
                dist=p.init_jitter_dist, hdv_sigma=p.hdv_sigma,
                ego_type=files.ego_attrs.get("type", ""), rng=self.rng if randomise else None)
        except BaseException:
            self.cleanup()
            raise
        if jit is not None and layout is not None:
            self.init_layout = "randomised"
            self.jitter = (layout, jit)
        return paths

    def cleanup(self) -> None:
        """Delete the randomised route files and SUMO's error log (idempotent)."""
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None
        if self._logdir is not None:
            self._logdir.cleanup()
            self._logdir = None

    def add_sumo_messages(self, result: RunResult) -> None:
        """After SUMO closed (it writes its error log then): SUMO's warnings, the absence of
        traffic, into ``result``'s summary and warnings."""
        lines: list[str] = []
        if self.error_log is not None and self.error_log.is_file():
            text = self.error_log.read_text(errors="replace")
            lines = [ln.strip() for ln in text.splitlines() if ln.startswith("Warning:")]
        result.summary["sumo_warnings"] = len(lines)
        result.summary["hdvs_inserted"] = max(self.departed - 1, 0) if self.logs else 0
        if lines:
            result.warnings.append(f"SUMO gave {len(lines)} warning(s), the first: {lines[0]}")
        if self.logs is not None and self.departed <= 1:
            result.warnings.append(
                f"no HDV was ever inserted: {self.cfg.config.stem} ran with no traffic at all "
                "(see SUMO's warnings; e.g. a route file not sorted by depart time)")

    def insert_ego(self) -> None:
        tc, ego = self.tc, self.cfg.ego_id
        # Step until the ego's depart time has passed; it must then be on the road.
        while tc.simulation.getTime() < self.files.ego_depart + 0.5 * self.dt:
            try:
                tc.simulationStep()
            except (tc.TraCIException, tc.FatalTraCIError) as exc:
                msg = str(exc).strip()
                if "depart" in msg and repr(ego) in msg:
                    raise UserError(self._placement_message(msg)) from None
                raise
            self.departed += tc.simulation.getDepartedNumber()
        if ego not in tc.vehicle.getIDList():
            pending = ego in tc.simulation.getPendingVehicles()
            why = ("SUMO could not insert it (insertion blocked; set insertionChecks=\"none\" "
                   "and a free departPos/departLane on the ego)") if pending else \
                "it is not in the simulation"
            raise SimulationError(
                f"ego {ego!r} is not in the simulation at t={tc.simulation.getTime():.2f} s "
                f"after its depart time {self.files.ego_depart} s: {why}",
                None,
            )
        self._check_depart_pos()
        tc.vehicle.setSpeedMode(ego, 0)
        tc.vehicle.setLaneChangeMode(ego, 0)
        c = tc.constants
        self.vars = (c.VAR_POSITION, c.VAR_ANGLE, c.VAR_SPEED, c.VAR_LENGTH, c.VAR_WIDTH)
        tc.vehicle.subscribe(ego, list(self.vars))
        tc.vehicle.subscribeContext(ego, c.CMD_GET_VEHICLE_VARIABLE,
                                    self.params.sensing_radius, list(self.vars))
        try:
            self.road = RoadFrame.from_traci(tc, self.params.road_edge or None,
                                             self.params.x_origin)
        except UserError as exc:
            raise UserError(f"{self.files.net_file or self.cfg.config}: {exc}") from None
        res = tc.vehicle.getSubscriptionResults(ego)
        self.ego_len, self.ego_w = float(res[c.VAR_LENGTH]), float(res[c.VAR_WIDTH])
        fx, fy = self.road.to_road(*res[c.VAR_POSITION])
        psi = float(self.road.heading_to_road(res[c.VAR_ANGLE]))
        cx, cy = self.road.front_to_centre(fx, fy, psi, self.ego_len)
        self.x, self.y, self.v, self.psi = float(cx), float(cy), float(res[c.VAR_SPEED]), psi
        self.x_start = self.x
        p = self.params
        v_ref = p.v_ref if not math.isnan(p.v_ref) else self.v
        home = p.home_lane if p.home_lane >= 0 else int(self.road.lane_index(self.y))
        try:
            self.params = p = dataclasses.replace(p, v_ref=v_ref, home_lane=home)
        except ValueError as exc:
            raise UserError(f"{self.cfg.config}: {exc}") from None
        try:
            self.reference = LaneReference(p, self.road.as_road(), home)
        except ValueError as exc:
            raise UserError(f"{self.cfg.config}: {exc}") from None
        self.road_view = self.road.as_road()
        self.ctx = SimContext(tc, self.road, float(tc.simulation.getTime()), self.dt, ego, p)
        self.logs = _Logs()
        self.sensed = self._sense()
        s = self.sensed
        self.initial_overlaps = tuple(i for i, o in zip(s.ids, s.overlap, strict=True) if o)
        if self.initial_overlaps:
            self.warnings.append(
                f"the ego {ego!r} starts overlapping {', '.join(self.initial_overlaps)} at "
                f"t={self.ctx.time:.2f} s: that collision is the scenario's placement, not the "
                f"controller's (move the ego's departPos/departLane in {self.files.ego_file})")
        self._record_fine()

    def _placement_message(self, sumo_msg: str) -> str:
        """UserError text for an ego SUMO cannot place (departLane/departPos off the road)."""
        a, tc = self.files.ego_attrs, self.tc
        where = ""
        try:
            edge = tc.route.getEdges(a["route"])[0]
            where = (f"; its first edge {edge!r} has lanes 0..{tc.edge.getLaneNumber(edge) - 1}"
                     f" and is {tc.lane.getLength(edge + '_0'):.1f} m long")
        except (KeyError, IndexError, tc.TraCIException, tc.FatalTraCIError):
            pass
        return (f"{self.files.ego_file}: ego {self.cfg.ego_id!r} cannot be placed "
                f"(departLane={a.get('departLane', '-')!r}, departPos={a.get('departPos', '-')!r})"
                f"{where}; SUMO said: {sumo_msg}")

    def _check_depart_pos(self) -> None:
        """A numeric departPos beyond the ego's first edge (SUMO only warns and puts the ego
        at the lane end) is bad input."""
        raw = self.files.ego_attrs.get("departPos", "")
        try:
            pos = float(raw)
        except ValueError:
            return
        tc = self.tc
        length = tc.lane.getLength(tc.vehicle.getLaneID(self.cfg.ego_id))
        if not -length <= pos <= length:
            raise UserError(
                f"{self.files.ego_file}: ego {self.cfg.ego_id!r} has departPos={raw!r}, beyond "
                f"its edge {tc.vehicle.getRoadID(self.cfg.ego_id)!r} ({length:.1f} m long); "
                f"give a departPos from 0 to {length:.1f}")

    # ------------------------------------------------------------------ sensing
    def _sense(self) -> _Sensed:
        tc, c, road = self.tc, self.tc.constants, self.road
        res = tc.vehicle.getContextSubscriptionResults(self.cfg.ego_id) or {}
        ids = tuple(sorted(v for v in res if v != self.cfg.ego_id))
        m = len(ids)
        if m:
            rows = [res[v] for v in ids]
            pos = np.array([r[c.VAR_POSITION] for r in rows], dtype=float).reshape(m, 2)
            ang = np.array([r[c.VAR_ANGLE] for r in rows], dtype=float)
            spd = np.array([r[c.VAR_SPEED] for r in rows], dtype=float)
            length = np.array([r[c.VAR_LENGTH] for r in rows], dtype=float)
            width = np.array([r[c.VAR_WIDTH] for r in rows], dtype=float)
        else:
            pos = np.zeros((0, 2))
            ang = spd = length = width = np.zeros(0)
        fx, fy = road.to_road(pos[:, 0], pos[:, 1])
        psi = road.heading_to_road(ang)
        x, y = road.front_to_centre(fx, fy, psi, length)
        vx, vy = spd * np.cos(psi), spd * np.sin(psi)
        ego = (self.x, self.y, self.psi, self.ego_len, self.ego_w)
        clear, over = geometry.clearance_and_overlap(ego, x, y, psi, length, width)
        ttc = geometry.longitudinal_ttc(self.x, self.y, self.v, self.ego_len, self.ego_w,
                                        x, y, vx, length, width)
        return _Sensed(ids, x, y, psi, vx, vy, length, width, clear, over, ttc)

    def _record_fine(self) -> None:
        s, logs = self.sensed, self.logs
        assert logs is not None
        now = {i for i, o in zip(s.ids, s.overlap, strict=True) if o}
        onsets = len(now - self._overlapping)
        self._overlapping = now
        cols = self.tc.simulation.getCollisions()
        ego = self.cfg.ego_id
        sumo_now = {c.victim if c.collider == ego else c.collider for c in cols
                    if ego in (c.collider, c.victim)}
        sumo_onsets = len(sumo_now - self._sumo_colliding)
        self._sumo_colliding = sumo_now
        self.collisions += onsets
        self.sumo_collisions += sumo_onsets
        k = logs.k  # onsets after control step k-1 are logged on the next step's row
        logs.reserve(k + 1)
        logs.collision_onsets[k] += onsets
        logs.sumo_collision_onsets[k] += sumo_onsets
        logs.add_fine(self.ctx.time,
                      float(s.clearance.min()) if len(s.ids) else math.inf,
                      float(s.ttc.min()) if len(s.ids) else math.inf)

    # ------------------------------------------------------------------ one period
    def control(self) -> Command:
        s, logs, p = self.sensed, self.logs, self.params
        assert logs is not None
        nb = s.neighbours()
        target = self.reference.update(self.x, self.v, self.ego_len, nb)
        obs = Observation(self.ctx.time, self.x, self.y, self.v, self.ego_len, self.ego_w,
                          self.road_view, p.v_ref, self.reference.y_ref, nb)
        try:
            obs.validate()
        except ValueError as exc:
            raise SimulationError(f"bad observation at t={self.ctx.time:.2f} s: {exc}") from None
        t0 = time.perf_counter()
        try:
            cmd = self.controller.step(obs)
        except Exception as exc:  # a controller bug: keep the logs, say who failed
            raise SimulationError(
                f"controller {self.cfg.controller!r} failed at t={self.ctx.time:.2f} s: "
                f"{type(exc).__name__}: {exc}"
            ) from exc
        wall = time.perf_counter() - t0
        if not (math.isfinite(cmd.accel) and math.isfinite(cmd.v_lat)):
            raise SimulationError(
                f"controller {self.cfg.controller!r} returned a non-finite command "
                f"(accel={cmd.accel}, v_lat={cmd.v_lat}) at t={self.ctx.time:.2f} s"
            )
        k = logs.k
        logs.reserve(k + 1)
        logs.t[k], logs.x[k], logs.y[k], logs.v[k], logs.psi[k] = \
            self.ctx.time, self.x, self.y, self.v, self.psi
        logs.accel[k], logs.v_lat[k], logs.y_ref[k] = cmd.accel, cmd.v_lat, obs.y_ref
        logs.target_lane[k] = target
        logs.lane[k] = int(self.road.lane_index(self.y))
        logs.solve_time_s[k] = cmd.solve_time_s if cmd.solve_time_s > 0 else wall
        logs.iterations[k] = cmd.iterations
        logs.fallback[k] = cmd.is_fallback
        logs.status[k] = cmd.status
        logs.n_nb[k] = len(nb)
        logs.min_clearance[k] = s.clearance.min() if len(nb) else np.inf
        logs.min_ttc[k] = s.ttc.min() if len(nb) else np.inf
        if len(nb):
            chunk: dict[str, np.ndarray] = {
                "step": np.full(len(nb), k), "t": np.full(len(nb), self.ctx.time),
                "id": np.array(nb.ids, dtype=object), "x": s.x, "y": s.y, "vx": s.vx,
                "vy": s.vy, "length": s.length, "width": s.width,
                "distance_m": np.hypot(s.x - self.x, s.y - self.y),
                "clearance_m": s.clearance, "overlap": s.overlap, "ttc_s": s.ttc,
            }
            for key, val in cmd.diagnostics.items():
                arr = np.asarray(val) if not np.isscalar(val) else None
                if arr is not None and arr.shape == (len(nb),):
                    chunk[key] = arr.astype(float)
            logs.nb_chunks.append(chunk)
        logs.k += 1
        return cmd

    def advance(self, cmd: Command) -> None:
        """Apply ``cmd`` for one control period (n_sub SUMO steps)."""
        tc, ego, road, dt = self.tc, self.cfg.ego_id, self.road, self.dt
        c = tc.constants
        logs = self.logs
        assert logs is not None
        for _ in range(self.n_sub):
            for hook in self.hooks:
                hook.before_step(self.ctx)
            if self.hdv.enabled or self.constant_hdvs:
                ids = [v for v in tc.vehicle.getIDList()
                       if v != ego and v not in self.ctx.controlled_ids]
                if self.constant_hdvs:
                    new_ids = [v for v in ids if v not in self._held]
                    if new_ids:
                        hold_constant(tc, new_ids)
                        self._held.update(new_ids)
                self.hdv.step(tc, self.ctx.time, dt, ids)
            v_new = max(self.v + cmd.accel * dt, 0.0)
            # Exact for a constant acceleration until the speed reaches zero.
            t_move = dt if cmd.accel >= 0 or self.v + cmd.accel * dt >= 0 else \
                self.v / -cmd.accel
            x_new = self.x + self.v * t_move + 0.5 * cmd.accel * t_move**2
            y_new = self.y + cmd.v_lat * dt
            psi_new = math.atan2(cmd.v_lat, v_new) if v_new > 0 or cmd.v_lat != 0 else 0.0
            fx, fy = road.centre_to_front(x_new, y_new, psi_new, self.ego_len)
            if float(fx) > road.x_end - _END_MARGIN and math.isinf(self.end):
                self.reached_road_end = True  # "until the ego leaves the road": done
                return
            self.x, self.y, self.psi, self.v = x_new, y_new, psi_new, v_new
            if float(fx) > road.x_end - _END_MARGIN:
                raise SimulationError(
                    f"ego {ego!r} reached the end of road edge {road.edge_id!r} at "
                    f"t={self.ctx.time:.2f} s (its front would be at road x={float(fx):.1f} m;"
                    f" the edge ends at x={road.x_end:.1f} m); shorten the run with --end or "
                    "use a longer network"
                )
            sx, sy = road.to_sumo(fx, fy)
            angle = float(road.heading_to_sumo(self.psi))
            tc.vehicle.moveToXY(ego, "", -1, float(sx), float(sy), angle, 2)
            # moveToXY alone makes SUMO's speed the distance moved / dt (the mean over the
            # step); setSpeed makes it our end-of-step speed, which HDVs react to.
            tc.vehicle.setSpeed(ego, self.v)
            tc.vehicle.setPreviousSpeed(ego, self.v)
            tc.simulationStep()
            self.departed += tc.simulation.getDepartedNumber()
            self.ctx.time = float(tc.simulation.getTime())
            res = tc.vehicle.getSubscriptionResults(ego)
            if not res:
                raise SimulationError(
                    f"ego {ego!r} was removed from the simulation at t={self.ctx.time:.2f} s "
                    "(it left the network, or something removed it)"
                )
            px, py = res[c.VAR_POSITION]
            err = math.hypot(px - float(sx), py - float(sy))
            k = max(logs.k - 1, 0)
            logs.pos_err[k] = max(logs.pos_err[k], err)
            self.sensed = self._sense()
            self._record_fine()

    # ------------------------------------------------------------------ results
    def result(self, status: str) -> RunResult:
        import pandas as pd

        logs = self.logs
        base = {
            "scenario": self.cfg.config.stem, "config": str(self.cfg.config),
            "controller": self.cfg.controller, "seed": int(self.cfg.seed),
            "status": status, "error": self.error,
        }
        if logs is None:  # failed before the first control step: every metric empty
            z = np.zeros(0)
            p = self.params
            empty = summarise(
                t=z, x=z, y=z, v=z, accel=z, v_lat=z, y_ref=z, solve_time_s=z,
                fallback=np.zeros(0, dtype=bool), x_final=0.0, x_start=0.0,
                control_period=p.control_period, step_length=getattr(self, "dt", math.nan),
                fine_clearance=z, fine_ttc=z, collisions=0, sumo_collisions=0,
                v_ref=p.v_ref, clearance_threshold=p.clearance_threshold,
                ttc_threshold=p.ttc_threshold, lane_tolerance=p.lane_tolerance,
            )
            empty["v_ref_mps"] = None if math.isnan(p.v_ref) else p.v_ref
            empty["initial_overlaps"] = 0
            return RunResult({**base, **empty}, pd.DataFrame(), pd.DataFrame(),
                             list(self.warnings))
        k, j = logs.k, logs.j
        p = self.params
        summary = summarise(
            t=logs.t[:k], x=logs.x[:k], y=logs.y[:k], v=logs.v[:k], accel=logs.accel[:k],
            v_lat=logs.v_lat[:k], y_ref=logs.y_ref[:k], solve_time_s=logs.solve_time_s[:k],
            fallback=logs.fallback[:k], x_final=self.x, x_start=self.x_start,
            control_period=p.control_period, step_length=self.dt,
            fine_clearance=logs.fine_clear[:j], fine_ttc=logs.fine_ttc[:j],
            collisions=self.collisions, sumo_collisions=self.sumo_collisions,
            v_ref=p.v_ref, clearance_threshold=p.clearance_threshold,
            ttc_threshold=p.ttc_threshold, lane_tolerance=p.lane_tolerance,
            y_home=float(self.road.lane_centres[p.home_lane]),
        )
        summary = {**base, **summary,
                   "sim_time_s": float(self.ctx.time - (logs.t[0] if k else self.ctx.time)),
                   "wall_time_s": float(time.perf_counter() - self.t_wall0),
                   "control_period_s": p.control_period, "step_length_s": self.dt,
                   "ego_position_error_max_m": float(logs.pos_err[:k].max()) if k else 0.0,
                   "off_road_time_s": float(np.count_nonzero(
                       (logs.y[:k] - 0.5 * self.ego_w < self.road.y_min - 1e-6)
                       | (logs.y[:k] + 0.5 * self.ego_w > self.road.y_max + 1e-6))
                       * p.control_period),
                   "lane_changes": int(np.count_nonzero(np.diff(logs.lane[:k]))),
                   "target_lane_changes": int(np.count_nonzero(np.diff(logs.target_lane[:k]))),
                   "hdv_accel_episodes": int(self.hdv.episodes),
                   "init_layout": self.init_layout,
                   "init_pos_jitter_m": p.init_pos_jitter,
                   "init_speed_jitter_mps": p.init_speed_jitter,
                   "lane_policy": p.lane_policy, "home_lane": p.home_lane,
                   "initial_overlaps": len(self.initial_overlaps),
                   "ended_at_road_end": self.reached_road_end}
        steps = pd.DataFrame({
            "t": logs.t[:k], "x": logs.x[:k], "y": logs.y[:k], "v": logs.v[:k],
            "psi": logs.psi[:k], "accel": logs.accel[:k], "v_lat": logs.v_lat[:k],
            "y_ref": logs.y_ref[:k], "target_lane": logs.target_lane[:k],
            "lane": logs.lane[:k], "solve_time_s": logs.solve_time_s[:k],
            "iterations": logs.iterations[:k], "status": logs.status[:k].astype(str),
            "fallback": logs.fallback[:k], "n_neighbours": logs.n_nb[:k],
            "min_clearance_m": logs.min_clearance[:k], "min_ttc_s": logs.min_ttc[:k],
            "collision_onsets": logs.collision_onsets[:k],
            "sumo_collision_onsets": logs.sumo_collision_onsets[:k],
            "ego_position_error_m": logs.pos_err[:k],
        })
        if logs.nb_chunks:
            keys = list(dict.fromkeys(kk for ch in logs.nb_chunks for kk in ch))
            cols = {}
            for key in keys:
                parts = [ch[key] if key in ch else np.full(len(ch["step"]), np.nan)
                         for ch in logs.nb_chunks]
                cols[key] = np.concatenate(parts)
            neighbours = pd.DataFrame(cols)
            neighbours["id"] = neighbours["id"].astype(str)
        else:
            neighbours = pd.DataFrame({c: [] for c in (
                "step", "t", "id", "x", "y", "vx", "vy", "length", "width", "distance_m",
                "clearance_m", "overlap", "ttc_s")})
        return RunResult(summary, steps, neighbours, list(self.warnings))


def run_scenario(
    cfg: RunConfig, hooks: Sequence[StepHook] = (), progress: bool = False
) -> RunResult:
    """Run one closed-loop simulation.

    Parameters
    ----------
    cfg : RunConfig
    hooks : sequence of StepHook
        Called at the start and before every SUMO step (e.g. NGSIM replay).
    progress : bool
        Show a tqdm progress bar on stderr.

    Returns
    -------
    RunResult

    Raises
    ------
    UserError
        Bad input found before or while loading: missing/malformed files (naming file and
        line), no ego, unknown parameter or controller, inconsistent step lengths.
    SimulationError
        The run failed after it started (ego not inserted or removed, ego at the end of the
        road, SUMO raising, a non-finite command); ``.partial`` holds the logs so far.
    """
    run = _Run(cfg, hooks, progress)
    tc = run.tc
    try:
        try:
            result = _drive(run, progress)
        except SimulationError as exc:
            _close(tc)  # SUMO writes its error log on closing
            if exc.partial is not None:
                run.add_sumo_messages(exc.partial)
            raise
        _close(tc)
        run.add_sumo_messages(result)
        return result
    finally:
        _close(tc)
        run.cleanup()


def _drive(run: _Run, progress: bool) -> RunResult:
    """Start SUMO, insert the ego and run the loop; SimulationError carries partial logs."""
    cfg, tc = run.cfg, run.tc
    run.start()
    try:
        run.insert_ego()
        for hook in run.hooks:
            hook.on_start(run.ctx)
        run.controller.reset()
        bar = None
        if progress:
            from tqdm import tqdm

            period = run.params.control_period
            total = None if math.isinf(run.end) else \
                int(math.ceil((run.end - run.ctx.time) / period - 1e-6))
            bar = tqdm(total=total, unit="step", desc=cfg.config.stem, leave=False)
        eps = 1e-6
        while run.ctx.time < run.end - eps and not run.reached_road_end:
            cmd = run.control()
            run.advance(cmd)
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()
    except SimulationError as exc:
        run.error = str(exc)
        exc.partial = run.result("error")
        raise
    except (tc.TraCIException, tc.FatalTraCIError) as exc:
        t_now = run.ctx.time if hasattr(run, "ctx") else 0.0
        run.error = f"SUMO raised at t={t_now:.2f} s: {str(exc).strip()}"
        try:
            gone = cfg.ego_id not in tc.vehicle.getIDList()
        except (tc.TraCIException, tc.FatalTraCIError):
            gone = False
        if gone:
            run.error = (f"ego {cfg.ego_id!r} was removed from the simulation at "
                         f"t={t_now:.2f} s (it left the network, or something removed it; "
                         f"SUMO said: {str(exc).strip()})")
        raise SimulationError(run.error, run.result("error")) from None
    return run.result("completed")


def write_outputs(result: RunResult, out_dir: Path) -> None:
    """Write ``summary.json``, ``steps.parquet`` and ``neighbours.parquet`` into ``out_dir``.

    The three files are written into a temporary sibling folder and moved in place only when
    all are complete (:func:`erpf_sumo.outputs.atomic_dir`): an error while writing (a full
    disk) leaves ``out_dir`` as it was. Other files in ``out_dir`` are kept.
    """
    import json

    def clean(v: Any) -> Any:
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, np.generic):
            return clean(v.item())
        return v

    summary = {k: clean(v) for k, v in result.summary.items()}
    text = json.dumps(summary, indent=2, allow_nan=False) + "\n"
    with atomic_dir(out_dir) as tmp:
        result.steps.to_parquet(tmp / "steps.parquet", index=False)
        result.neighbours.to_parquet(tmp / "neighbours.parquet", index=False)
        (tmp / "summary.json").write_text(text)
