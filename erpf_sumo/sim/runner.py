"""The closed loop: SUMO (libsumo) drives the traffic, a registered controller drives the ego.

One simulation per process (libsumo is a singleton). :func:`run_scenario` reads top to
bottom; each job is a module of its own:

=====================================  ================================================
``sim.overrides``                      ``--set`` / ``<param>`` split into scenario and
                                       controller parameters
``sim.sumo_options``                   SUMO's command line, the user's extra arguments
``sim.layout``                         the seed's randomised initial traffic
``sim.insertion``                      stepping until the ego has departed
``sim.coupling``                       the ego: road frame of its route, sensing,
                                       observation, plant and ``moveToXY``
``sim.collisions``                     collision onsets (ours and SUMO's)
``sim.logs``                           growing logs, tables, the run folder
``sim.metrics``                        the summary's metrics
=====================================  ================================================

Each control period the runner senses the vehicles around the ego, asks the behaviour
layer (:mod:`erpf_sumo.sim.reference`) for the target lane, builds the controller's
observation and calls ``controller.step``; then, for each SUMO step of the period, it
integrates the command, places the ego, steps SUMO and checks for collisions.

The ego's own speed and lane-change logic are off (speed mode 0, lane-change mode 0); the
HDVs keep SUMO's car-following and SL2015 sublane lane changing, so they react to the ego.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Protocol

import numpy as np

from erpf_sumo.control.base import Command
from erpf_sumo.errors import UserError
from erpf_sumo.outputs import check_seed
from erpf_sumo.sim import sumo_options
from erpf_sumo.sim.collisions import CollisionCounter
from erpf_sumo.sim.coupling import EgoCoupling, Sensed
from erpf_sumo.sim.frame import RouteFrame
from erpf_sumo.sim.hdv import RandomAccelerations, hold_constant
from erpf_sumo.sim.insertion import EgoNotInserted, step_until_departed
from erpf_sumo.sim.layout import randomised_route_files
from erpf_sumo.sim.logs import RunLogs, lanes_table, write_outputs
from erpf_sumo.sim.metrics import summarise
from erpf_sumo.sim.overrides import controller_param_names, split_overrides
from erpf_sumo.sim.params import ScenarioParams
from erpf_sumo.sim.reference import LaneReference
from erpf_sumo.sim.scenario import ScenarioFiles, read_scenario

__all__ = ["RunConfig", "RunResult", "SimContext", "SimulationError", "SimulationInterrupted",
           "StepHook", "run_scenario", "write_outputs"]

_END_MARGIN = 1.0  # [m] the ego may not get closer than this to the end of its route
_DEFAULT_END = 20.0  # [s] when neither --end nor the config's <end> says
_END_EPS = 1e-6  # [s] a control step starting this close to the end is not run
_SCALARS = (bool, int, float, str)  # diagnostics np.isscalar is True for, checked first
_OFF_ROAD_TOL = 5e-3  # [m] footprint beyond a road edge by more than this is off the road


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
        until the ego reaches the end of its route (the run then completes).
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
            raise UserError("the ego's vehicle id is empty: give the id of the ego's <vehicle> "
                            "in the route files (--ego ID; default ego)")


class RunResult:
    """What a run produced.

    The logs are held as Arrow tables (what the Parquet files are written from); each is
    turned into a DataFrame on first use of its attribute, and that DataFrame is kept.

    Attributes
    ----------
    summary : dict
        The metrics (:mod:`erpf_sumo.sim.metrics`), plus ``scenario``, ``controller``,
        ``seed``, ``status`` ("completed", "error" or "interrupted") and ``error`` (message
        or "").
        JSON-serialisable; units in the key names.
    steps : pandas.DataFrame
        One row per control step (``steps_table``: the same as a ``pyarrow.Table``).
    neighbours : pandas.DataFrame
        One row per control step and sensed neighbour (``neighbours_table``).
    lanes : pandas.DataFrame or None
        The road along the ego's route (:func:`erpf_sumo.sim.logs.lanes_table`;
        ``lanes_table``).
    warnings : list[str]
        What the user should know about the run although it ran: the ego starting on top
        of another vehicle, no traffic at all, SUMO's warnings (counted in the summary's
        ``sumo_warnings``, the first one quoted; SUMO prints them all to stderr itself).

    Parameters
    ----------
    summary : dict
    steps, neighbours : pyarrow.Table or pandas.DataFrame
    warnings : list[str], optional
    lanes : pyarrow.Table or pandas.DataFrame, optional
    """

    _LOGS = ("steps", "neighbours", "lanes")

    def __init__(self, summary: dict[str, Any], steps: Any, neighbours: Any,
                 warnings: Sequence[str] = (), lanes: Any = None) -> None:
        self.summary = summary
        self.warnings = list(warnings)
        self._tables: dict[str, Any] = {}
        self._frames: dict[str, Any] = {}
        for name, value in zip(self._LOGS, (steps, neighbours, lanes), strict=True):
            self._set(name, value)

    def _set(self, name: str, value: Any) -> None:
        import pyarrow as pa

        self._tables.pop(name, None)
        self._frames.pop(name, None)
        if isinstance(value, pa.Table):
            self._tables[name] = value
        else:
            self._frames[name] = value

    def _frame(self, name: str) -> Any:
        if name not in self._frames:
            self._frames[name] = self._tables[name].to_pandas()
        return self._frames[name]

    def _table(self, name: str) -> Any:
        if name not in self._tables:
            df = self._frames[name]
            if df is None:
                return None
            import pyarrow as pa

            self._tables[name] = pa.Table.from_pandas(df, preserve_index=False)
        return self._tables[name]

    @property
    def steps(self) -> Any:
        return self._frame("steps")

    @steps.setter
    def steps(self, value: Any) -> None:
        self._set("steps", value)

    @property
    def neighbours(self) -> Any:
        return self._frame("neighbours")

    @neighbours.setter
    def neighbours(self, value: Any) -> None:
        self._set("neighbours", value)

    @property
    def lanes(self) -> Any:
        return self._frame("lanes")

    @lanes.setter
    def lanes(self, value: Any) -> None:
        self._set("lanes", value)

    @property
    def steps_table(self) -> Any:
        """``pyarrow.Table`` of :attr:`steps`."""
        return self._table("steps")

    @property
    def neighbours_table(self) -> Any:
        """``pyarrow.Table`` of :attr:`neighbours`."""
        return self._table("neighbours")

    @property
    def lanes_table(self) -> Any:
        """``pyarrow.Table`` of :attr:`lanes` (None when the run has no road)."""
        return self._table("lanes")


class SimulationError(Exception):
    """The simulation failed mid-run; ``partial`` holds whatever was logged until then."""

    def __init__(self, message: str, partial: RunResult | None = None) -> None:
        super().__init__(message)
        self.partial = partial


class SimulationInterrupted(KeyboardInterrupt):
    """Ctrl-C (KeyboardInterrupt) during the run; ``partial`` holds the logs until then
    (summary status "interrupted"). A KeyboardInterrupt, so callers that stop on Ctrl-C
    still stop."""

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
    road : RouteFrame
        The road frame of the ego's route (SUMO x-y <-> road-frame s, d).
    time : float [s]
        Current simulation time.
    step_length : float [s]
    ego_id : str
    params : ScenarioParams
    controlled_ids : set[str]
        Vehicles a hook moves itself: excluded from random acceleration episodes.
    """

    traci: Any
    road: RouteFrame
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


# ---------------------------------------------------------------------------- the run
class _Run:
    """State of one closed-loop run (an implementation detail of :func:`run_scenario`)."""

    def __init__(self, cfg: RunConfig, hooks: Sequence[StepHook], progress: bool) -> None:
        self.cfg = cfg
        self.hooks = tuple(hooks)
        self.progress = progress
        self.files: ScenarioFiles = read_scenario(cfg.config, cfg.ego_id)
        scen_file, ctrl_file = split_overrides(
            self.files.ego_params, cfg.controller,
            f"{self.files.ego_file}: <param> of {cfg.ego_id!r}",
        )
        scen_set, ctrl_set = split_overrides(cfg.overrides, cfg.controller, "--set")
        try:
            params = ScenarioParams().with_values(scen_file, f"<param> of {cfg.ego_id!r}")
            self.params = params.with_values(scen_set, "--set")
        except ValueError as exc:
            raise UserError(str(exc)) from None
        if self.files.net_file is None:
            raise UserError(f"{cfg.config}: no <net-file>; the road frame follows the ego's "
                            "route through the network, so the config must name it")
        from erpf_sumo.control import base as control_base

        ctrl = {**ctrl_file, **ctrl_set}
        # The controller's sample time follows the control period unless set explicitly.
        if "dt" not in ctrl and "dt" in controller_param_names(cfg.controller):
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
        # Who moves the ego: the point-mass plant (every planner), or SUMO's own driver
        # model (the `sumo` baseline); the loop below is the same for both.
        self.sumo_drives = getattr(self.controller, "plant", "point-mass") == "sumo"
        self.tc = sumo_options.sumo_module(cfg.gui)
        if cfg.gui:
            sumo_options.check_display()
        self.rng = np.random.default_rng(cfg.seed)
        self.constant_hdvs = self.params.hdv_model == "constant"
        self.hdv = RandomAccelerations(self.params.hdv_accel_rate, self.params.hdv_accel_max,
                                       self.params.hdv_accel_duration, self.rng,
                                       hold=self.constant_hdvs)
        self._held: set[str] = set()
        self._tmp = tempfile.TemporaryDirectory(prefix="erpf_sumo_run_")
        self.init_layout = "nominal"
        self.jitter: tuple[Any, Any] | None = None  # (Layout, Jitter) when randomised
        self.logs: RunLogs | None = None
        self.ego: EgoCoupling | None = None
        self.collisions = CollisionCounter(cfg.ego_id)
        self.error = ""
        self.initial_overlaps: tuple[str, ...] = ()
        self.departed = 0  # vehicles SUMO inserted (the ego included)
        self.reached_road_end = False
        self.warnings: list[str] = []
        self.error_log: Path | None = None
        self.t_wall0 = time.perf_counter()

    # ------------------------------------------------------------------ SUMO start
    def start(self) -> None:
        cfg, tc = self.cfg, self.tc
        tmp = Path(self._tmp.name)
        binary = sumo_options.gui_binary() if cfg.gui else "sumo"
        ours: tuple[str, ...] = ("--lateral-resolution", repr(self.params.lateral_resolution),
                                 *sumo_options.BASE_OPTIONS)
        routes, layout, jit = randomised_route_files(self.files, self.params, cfg.seed,
                                                     cfg.sumo_args, self.rng, tmp)
        if jit is not None and layout is not None:
            self.init_layout = "randomised"
            self.jitter = (layout, jit)
        if routes:
            ours = ("--route-files", ",".join(map(str, routes)), *ours)
        # SUMO's warnings go to its error log only (--no-warnings keeps them off the
        # console, not out of the log): the run counts them and quotes the first, and a
        # sweep's thousands of runs do not flood the terminal.
        user_log = sumo_options.user_option(cfg.sumo_args, "error-log")
        if user_log is None:
            self.error_log = tmp / "sumo_errors.log"
            ours = (*ours, "--error-log", str(self.error_log), "--no-warnings", "true")
        else:
            self.error_log = Path(user_log)
        cmd = [binary, "-c", str(cfg.config), "--seed", str(int(cfg.seed)),
               *sumo_options.merge_options(ours, cfg.sumo_args)]
        if cfg.gui:
            cmd += list(sumo_options.GUI_OPTIONS)
        sumo_options.close(tc)  # one simulation per process: never run on top of a stale one
        sumo_options.start(tc, cmd, cfg.config, None if cfg.gui else tmp / "sumo_start.txt")
        self.dt = float(tc.simulation.getDeltaT())
        ratio = self.params.control_period / self.dt
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise UserError(
                f"control_period {self.params.control_period} s must be a whole multiple of "
                f"SUMO's step length {self.dt} s (set <step-length> in {cfg.config} or "
                "--set control_period=...)"
            )
        self.n_sub = int(round(ratio))

    def cleanup(self) -> None:
        """Delete the randomised route files and SUMO's error log (idempotent)."""
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def add_sumo_messages(self, result: RunResult) -> None:
        """After SUMO closed (it writes its error log then): SUMO's warnings, the absence of
        traffic, into ``result``'s summary and warnings."""
        lines = sumo_options.warnings_in(self.error_log)
        result.summary["sumo_warnings"] = len(lines)
        result.summary["hdvs_inserted"] = max(self.departed - 1, 0) if self.logs else 0
        if lines:
            result.warnings.append(f"SUMO gave {len(lines)} warning(s), the first: {lines[0]}")
        if self.logs is not None and self.departed <= 1:
            result.warnings.append(
                f"no HDV was ever inserted: {self.cfg.config.stem} ran with no traffic at all "
                "(see SUMO's warnings; e.g. a route file not sorted by depart time)")

    # ------------------------------------------------------------------ the ego
    def insert_ego(self) -> None:
        tc, ego_id, files = self.tc, self.cfg.ego_id, self.files
        try:
            self.departed += step_until_departed(tc, files, self.dt)
        except EgoNotInserted as exc:
            raise SimulationError(str(exc), None) from None
        try:
            self.ego = ego = EgoCoupling.attach(
                tc, ego_id, str(files.net_file), sensing_radius=self.params.sensing_radius,
                x_origin=self.params.x_origin, sumo_drives=self.sumo_drives)
        except UserError as exc:
            msg = str(exc)
            if not msg.startswith(f"{files.net_file}:"):
                msg = f"{files.net_file}: {msg}"
            raise UserError(msg) from None
        self.x_start = ego.x
        self.params = p = self._resolve_params(ego)
        if self.sumo_drives:
            ego.drive_by_sumo(p.v_ref)
        try:
            self.reference = LaneReference(p, self._policy_road(ego), p.home_lane)
        except ValueError as exc:
            raise UserError(f"{self.cfg.config}: {exc}") from None
        self.ctx = SimContext(tc, ego.frame, float(tc.simulation.getTime()), self.dt, ego_id, p)
        self.logs = RunLogs()
        self.sensed = ego.sense()
        s = self.sensed
        self.initial_overlaps = tuple(i for i, o in zip(s.ids, s.overlap, strict=True) if o)
        if self.initial_overlaps:
            self.warnings.append(
                f"the ego {ego_id!r} starts overlapping {', '.join(self.initial_overlaps)} at "
                f"t={self.ctx.time:.2f} s: that collision is the scenario's placement, not the "
                f"controller's (move the ego's departPos/departLane in {files.ego_file})")
        self._record_fine()

    def check_end(self) -> None:
        """Refuse a run that ends less than one control period after its first control step
        (the time the ego is in the simulation): it would have no control step at all, or
        one that runs past the end."""
        first, period = self.ctx.time, self.params.control_period
        if self.end < first + period - _END_EPS:
            source = "--end" if self.cfg.end is not None else f"<end> of {self.cfg.config}"
            raise UserError(
                f"the run ends at {self.end:g} s ({source}), less than one control period "
                f"({period:g} s) after its first control step at t={first:.2f} s; give an "
                f"--end of at least {first + period:.2f} s (or inf)")

    def _resolve_params(self, ego: EgoCoupling) -> ScenarioParams:
        """v_ref from the speed limit where the ego starts (unless set), lanes as slots."""
        p, tc = self.params, self.tc
        limit = ego.speed_limit_at(ego.x)
        if math.isnan(p.v_ref):
            # the vehicle's own speedFactor if its route file sets one, else its vType's
            # mean (not the draw from the vType's speedDev)
            if "speedFactor" in self.files.ego_attrs:
                factor = float(tc.vehicle.getSpeedFactor(ego.ego_id))
            else:
                factor = float(tc.vehicletype.getSpeedFactor(tc.vehicle.getTypeID(ego.ego_id)))
            v_ref = limit * factor if math.isfinite(limit) else ego.v
        else:
            v_ref = p.v_ref
            if math.isfinite(limit) and v_ref > limit:
                # an explicit v_ref above the limit: the bound follows the limit, scaled
                ego.set_speed_scale(v_ref / limit)
        try:
            if p.home_lane >= 0:
                home = ego.slot_of_lane(p.home_lane, what="scenario parameter 'home_lane'")
            else:
                home = ego.lane_index()
                if home < 0:
                    raise UserError(f"the ego {ego.ego_id!r} starts off the road (road-frame "
                                    f"d = {ego.y:.2f} m); give it a departLane on its road")
            target = ego.slot_of_lane(p.target_lane, what="scenario parameter 'target_lane'") \
                if p.target_lane >= 0 else -1
            return dataclasses.replace(p, v_ref=v_ref, home_lane=home, target_lane=target)
        except ValueError as exc:
            raise UserError(f"{self.cfg.config}: {exc}") from None

    @staticmethod
    def _policy_road(ego: EgoCoupling) -> Any:
        """The road the lane policy indexes: every lane slot of the route, at its centre."""
        road = ego.road()
        return dataclasses.replace(road, lane_centres=ego.slot_centres())

    def _record_fine(self) -> None:
        """After a SUMO step: collisions and the nearest clearance and TTC."""
        s, logs = self.sensed, self.logs
        assert logs is not None
        own, sumo = self.collisions.update(s, self.tc, self.ego)
        logs.add_onsets(own, sumo)
        logs.add_fine(self.ctx.time, s.min_clearance(), s.min_ttc())

    # ------------------------------------------------------------------ one period
    def control(self) -> Command:
        s, logs, p, ego = self.sensed, self.logs, self.params, self.ego
        assert logs is not None and ego is not None
        nb = s.neighbours()
        target = self.reference.update(ego.x, ego.v, ego.length, nb, ego.lane_state())
        obs = ego.observation(self.ctx.time, s, p.v_ref, self.reference.y_ref,
                              lane_end_horizon=p.sensing_radius)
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
        self._log_step(obs, cmd, target, wall, s)
        return cmd

    def _log_step(self, obs: Any, cmd: Command, target: int, wall: float, s: Sensed) -> None:
        logs, ego = self.logs, self.ego
        assert logs is not None and ego is not None
        k = logs.k
        logs.reserve(k + 1)
        logs.t[k], logs.x[k], logs.y[k], logs.v[k], logs.psi[k] = \
            self.ctx.time, ego.x, ego.y, ego.v, ego.psi
        logs.accel[k], logs.v_lat[k], logs.y_ref[k] = cmd.accel, cmd.v_lat, obs.y_ref
        logs.target_lane[k] = target
        logs.lane[k] = ego.lane_index()
        logs.solve_time_s[k] = cmd.solve_time_s if cmd.solve_time_s > 0 else wall
        logs.iterations[k] = cmd.iterations
        logs.fallback[k] = cmd.is_fallback
        logs.status[k] = cmd.status
        m = len(s.ids)
        logs.n_nb[k] = m
        logs.min_clearance[k] = s.min_clearance()
        logs.min_ttc[k] = s.min_ttc()
        if m:
            chunk: dict[str, np.ndarray] = {
                "step": np.full(m, k), "t": np.full(m, self.ctx.time),
                "id": np.array(s.ids, dtype=object), "x": s.x, "y": s.y, "vx": s.vx,
                "vy": s.vy, "length": s.length, "width": s.width,
                "distance_m": np.hypot(s.x - ego.x, s.y - ego.y),
                "clearance_m": s.clearance, "overlap": s.overlap, "ttc_s": s.ttc,
            }
            n_obs = len(obs.neighbours)  # the sensed vehicles first, then a lane end
            for key, val in cmd.diagnostics.items():
                if not isinstance(val, np.ndarray):  # arrays are the common case
                    if isinstance(val, _SCALARS) or np.isscalar(val):
                        continue
                    val = np.asarray(val)
                if val.shape == (n_obs,):
                    chunk[key] = val[:m].astype(float)
            logs.add_neighbours(chunk)
        logs.k += 1

    def advance(self, cmd: Command) -> None:
        """Apply ``cmd`` for one control period (n_sub SUMO steps)."""
        tc, ego_id, dt, ego, logs = self.tc, self.cfg.ego_id, self.dt, self.ego, self.logs
        assert ego is not None and logs is not None
        road_end = ego.frame.s_max - _END_MARGIN
        v0, y0, turns0 = ego.v, ego.y, ego.turn_limited_steps
        for _ in range(self.n_sub):
            for hook in self.hooks:
                hook.before_step(self.ctx)
            if self.hdv.enabled or self.constant_hdvs:
                ids = [v for v in tc.vehicle.getIDList()
                       if v != ego_id and v not in self.ctx.controlled_ids]
                if self.constant_hdvs:
                    new_ids = [v for v in ids if v not in self._held]
                    if new_ids:
                        hold_constant(tc, new_ids)
                        self._held.update(new_ids)
                self.hdv.step(tc, self.ctx.time, dt, ids)
            state = None if self.sumo_drives else ego.integrate(cmd, dt)
            front = ego.front_s(state)
            if front > road_end and math.isinf(self.end):
                self.reached_road_end = True  # "until the ego leaves the road": done
                return
            if front > road_end:
                raise SimulationError(
                    f"ego {ego_id!r} reached the end of its route (edges "
                    f"{' '.join(ego.frame.route)}) at t={self.ctx.time:.2f} s (its front would "
                    f"be at road x={front:.1f} m; the route ends at x={ego.frame.s_max:.1f} m);"
                    " shorten the run with --end, give the ego a longer route, or --end inf to "
                    "run until it reaches the end"
                )
            if state is not None:
                ego.apply(state)
            tc.simulationStep()
            self.departed += tc.simulation.getDepartedNumber()
            self.ctx.time = float(tc.simulation.getTime())
            if self.sumo_drives:
                err = 0.0 if ego.follow_sumo() else None
            else:
                err = ego.position_error()
            if err is None:
                raise SimulationError(
                    f"ego {ego_id!r} was removed from the simulation at t={self.ctx.time:.2f} s "
                    "(it left the network, or something removed it)"
                )
            logs.add_position_error(err)
            self.sensed = ego.sense()
            self._record_fine()
        # log what the ego did over the period where it was not the command: SUMO's driver
        # drove it, or the plant turned slower than commanded
        period = self.n_sub * dt
        if self.sumo_drives:
            logs.accel[logs.k - 1] = (ego.v - v0) / period
        if self.sumo_drives or ego.turn_limited_steps > turns0:
            logs.v_lat[logs.k - 1] = (ego.y - y0) / period

    # ------------------------------------------------------------------ results
    def result(self, status: str) -> RunResult:
        import pyarrow as pa

        logs, ego = self.logs, self.ego
        base = {
            "scenario": self.cfg.config.stem, "config": str(self.cfg.config),
            "controller": self.cfg.controller, "seed": int(self.cfg.seed),
            "status": status, "error": self.error,
        }
        p = self.params
        if logs is None or ego is None:  # failed before the first control step
            z = np.zeros(0)
            empty = summarise(
                t=z, x=z, y=z, v=z, accel=z, v_lat=z, y_ref=z, solve_time_s=z,
                fallback=np.zeros(0, dtype=bool), x_final=0.0, x_start=0.0,
                control_period=p.control_period, step_length=getattr(self, "dt", math.nan),
                fine_clearance=z, fine_ttc=z, collisions=0, sumo_collisions=0,
                v_ref=p.v_ref, clearance_threshold=p.clearance_threshold,
                ttc_threshold=p.ttc_threshold, lane_tolerance=p.lane_tolerance,
            )
            empty["v_ref_mps"] = None if math.isnan(p.v_ref) else p.v_ref
            empty.update(initial_overlaps=0, collisions_ego=0, collisions_other=0,
                         turn_limited_steps=0)
            return RunResult({**base, **empty}, pa.table({}), pa.table({}),
                             list(self.warnings))
        k, j = logs.k, logs.j
        summary = summarise(
            t=logs.t[:k], x=logs.x[:k], y=logs.y[:k], v=logs.v[:k], accel=logs.accel[:k],
            v_lat=logs.v_lat[:k], y_ref=logs.y_ref[:k], solve_time_s=logs.solve_time_s[:k],
            fallback=logs.fallback[:k], x_final=ego.x, x_start=self.x_start,
            control_period=p.control_period, step_length=self.dt,
            fine_clearance=logs.fine_clear[:j], fine_ttc=logs.fine_ttc[:j],
            collisions=self.collisions.own, sumo_collisions=self.collisions.sumo,
            v_ref=p.v_ref, clearance_threshold=p.clearance_threshold,
            ttc_threshold=p.ttc_threshold, lane_tolerance=p.lane_tolerance,
            y_home=float(ego.slot_centres()[p.home_lane]),
        )
        y_min, y_max = ego.road_edges_at(logs.x[:k])
        # beyond a road edge by more than the QP meets its bounds to (OSQP's tolerance)
        off_road = (logs.y[:k] - 0.5 * ego.width < y_min - _OFF_ROAD_TOL) | \
            (logs.y[:k] + 0.5 * ego.width > y_max + _OFF_ROAD_TOL)
        summary = {**base, **summary,
                   "sim_time_s": float(self.ctx.time - (logs.t[0] if k else self.ctx.time)),
                   "wall_time_s": float(time.perf_counter() - self.t_wall0),
                   "control_period_s": p.control_period, "step_length_s": self.dt,
                   "ego_position_error_max_m": float(logs.pos_err[:k].max()) if k else 0.0,
                   "off_road_time_s": float(np.count_nonzero(off_road) * p.control_period),
                   "lane_changes": int(np.count_nonzero(np.diff(logs.lane[:k]))),
                   "target_lane_changes": int(np.count_nonzero(np.diff(logs.target_lane[:k]))),
                   "hdv_accel_episodes": int(self.hdv.episodes),
                   "init_layout": self.init_layout,
                   "init_pos_jitter_m": p.init_pos_jitter,
                   "init_speed_jitter_mps": p.init_speed_jitter,
                   "lane_policy": p.lane_policy, "home_lane": p.home_lane,
                   "route": " ".join(ego.frame.route),
                   "ego_length_m": ego.length, "ego_width_m": ego.width,
                   "speed_limit_start_mps": ego.speed_limit_at(self.x_start),
                   "speed_limit_scale": ego.speed_limit_scale,
                   "collisions_ego": self.collisions.by_ego,
                   "collisions_other": self.collisions.by_other,
                   "initial_overlaps": len(self.initial_overlaps),
                   "turn_limited_steps": ego.turn_limited_steps,
                   "ended_at_road_end": self.reached_road_end}
        steps, neighbours = logs.tables()
        return RunResult(summary, steps, neighbours, list(self.warnings),
                         lanes_table(ego.table))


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
        The run failed after it started (ego not inserted or removed, ego at the end of its
        route, SUMO raising, a non-finite command); ``.partial`` holds the logs so far.
    SimulationInterrupted
        Ctrl-C after SUMO started (a KeyboardInterrupt); ``.partial`` holds the logs so far.
    """
    run = _Run(cfg, hooks, progress)
    tc = run.tc
    try:
        try:
            result = _drive(run, progress)
        except (SimulationError, SimulationInterrupted) as exc:
            sumo_options.close(tc)  # SUMO writes its error log on closing
            if exc.partial is not None:
                run.add_sumo_messages(exc.partial)
            raise
        sumo_options.close(tc)
        run.add_sumo_messages(result)
        return result
    finally:
        sumo_options.close(tc)
        run.cleanup()


def _drive(run: _Run, progress: bool) -> RunResult:
    """Start SUMO, insert the ego and run the loop; SimulationError and SimulationInterrupted
    carry the partial logs."""
    cfg, tc = run.cfg, run.tc
    run.start()
    bar = None
    try:
        run.insert_ego()
        run.check_end()
        for hook in run.hooks:
            hook.on_start(run.ctx)
        run.controller.reset()
        if progress:
            from tqdm import tqdm

            period = run.params.control_period
            total = None if math.isinf(run.end) else \
                int(math.ceil((run.end - run.ctx.time) / period - 1e-6))
            bar = tqdm(total=total, unit="step", desc=cfg.config.stem, leave=False)
        while run.ctx.time < run.end - _END_EPS and not run.reached_road_end:
            cmd = run.control()
            run.advance(cmd)
            if bar is not None:
                bar.update(1)
    except SimulationError as exc:
        run.error = str(exc)
        exc.partial = run.result("error")
        raise
    except KeyboardInterrupt:
        t_now = run.ctx.time if hasattr(run, "ctx") else 0.0
        run.error = f"interrupted (Ctrl-C) at t={t_now:.2f} s"
        raise SimulationInterrupted(run.error, run.result("interrupted")) from None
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
    finally:
        if bar is not None:
            bar.close()
    return run.result("completed")
