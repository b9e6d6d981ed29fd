"""Controller parameters: frozen dataclasses with units, validated on construction.

Every field can be overridden by name from the command line (``--set gamma=5``): the value
may arrive as a string and is converted by the field's declared type
(:func:`coerce_value`). Names are flat (``gamma``, ``kappa``); a name that two parameter
groups of one controller share must be qualified (``mpc.dt`` / ``risk.dt``), and an
unknown name is an error listing the valid ones (:func:`apply_overrides`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

from erpf_sumo.checks import finite, non_negative, positive

N_MAX = 1000  # [steps] longest prediction horizon (N = 1000 at dt 0.1 s looks 100 s ahead)
CLEARANCE_GOAL = 2.0  # [m] footprint clearance to every other vehicle: the project's safety goal

Formulation = Literal["sparse", "condensed"]
YRamp = Literal["linear", "smooth", "step"]
StartLanes = Literal["all", "target"]


@dataclass(frozen=True)
class MPCParams:
    """Point-mass MPC: horizon, weights, bounds, SQP and OSQP settings.

    State s = (x, y, v) [m, m, m/s], input u = (a, v_y) [m/s^2, m/s]. The cost is
    ``sum_{k<N} |s_k - s_ref_k|_Q^2 + |u_k|_R^2 + |u_k - u_{k-1}|_{R_d}^2 + gamma sum_{k=1..N}
    V(s_k) + |s_N - s_ref_N|_{Q_N}^2`` with diagonal Q, Q_N, R, R_d.
    """

    N: int = 30
    """Prediction horizon [steps]."""
    dt: float = 0.1
    """Sample time of the model and of the plan [s]."""

    q_x: float = 0.0
    """Stage weight on x - x_ref [1/m^2]; x_ref rolls forward from the current x at v_ref."""
    q_y: float = 0.5
    """Stage weight on y - y_ref [1/m^2]."""
    q_v: float = 0.05
    """Stage weight on v - v_ref [s^2/m^2]."""
    qN_x: float = 0.0
    """Terminal weight on x - x_ref [1/m^2]."""
    qN_y: float = 5.0
    """Terminal weight on y - y_ref [1/m^2]."""
    qN_v: float = 0.5
    """Terminal weight on v - v_ref [s^2/m^2]."""
    r_a: float = 0.5
    """Input weight on the acceleration a [s^4/m^2]."""
    r_vy: float = 2.0
    """Input weight on the lateral velocity v_y [s^2/m^2]."""
    r_da: float = 1.0
    """Weight on the step-to-step change of a [s^4/m^2]."""
    r_dvy: float = 5.0
    """Weight on the step-to-step change of v_y [s^2/m^2]."""

    gamma: float = 20.0
    """Weight of the risk term gamma * sum_k V(s_k) [cost units per risk unit]."""

    v_max: float = 50.0
    """Upper speed bound [m/s] (the lower bound is 0)."""
    a_min: float = -6.0
    """Lower acceleration bound, i.e. the hardest braking [m/s^2]."""
    limit_decel: float = 1.5
    """Deceleration at which the speed bound falls towards a lower speed limit ahead, so
    that the ego is at the limit where it starts [m/s^2]."""
    a_max: float = 3.0
    """Upper acceleration bound [m/s^2]."""
    vy_max: float = 2.0
    """Lateral velocity bound, |v_y| <= vy_max [m/s]."""
    da_max: float = 1.0
    """Comfort bound on |a_k - a_{k-1}| per step [m/s^2] (1.0 per 0.1 s = 10 m/s^3)."""
    dvy_max: float = 0.3
    """Comfort bound on |v_y,k - v_y,k-1| per step [m/s] (0.3 per 0.1 s = 3 m/s^2)."""
    psi_max: float = 0.2
    """Largest heading relative to the road, as a bound on the lateral speed by the
    longitudinal one: |v_y,k| <= tan(psi_max) min(v_k, v_{k+1}) on every step k, so the
    heading sent to the simulator, atan2(v_y, v), stays within psi_max over the whole
    step, and at standstill there is no sideways motion. A car's heading to its lane in
    a highway lane change is a few degrees (1 m/s lateral at 25 m/s is 2.3 deg; SUMO's
    sublane model caps the lateral speed at lcMaxSpeedLat = 1 m/s); 0.2 rad (11.5 deg)
    leaves evasive room: the bound is above vy_max = 3 m/s from 14.8 m/s up (2 m/s: from
    9.9 m/s), so it shapes only the slow end, where it allows 1 m/s at 4.9 m/s. Values
    >= pi/2 turn the bound off (the paper's point mass, sideways motion at any speed)
    [rad]."""
    straighten_to_stop: bool = True
    """True: near a stop the heading bound also keeps the heading the car can still turn
    back from before it stops (at TURN_CURVATURE, 0.2 rad per metre, the plant's limit):
    psi_k <= TURN_CURVATURE x the distance the plan drives after step k (braking at a_min
    beyond the horizon), within psi_max / TURN_CURVATURE = 1 m of a stop only. Without it a
    plan may move sideways at psi_max until it stops, and the car stops turned, its
    corners 0.5 m further across the road than its road-aligned footprint
    (:func:`.safety.heading_bound`; docs/control.md, "Feasible motion"). False: psi_max
    only."""
    bound_backoff: float = 5e-3
    """The QP uses the road-edge, v_max and step-change bounds tightened by this much, so
    that OSQP's inexact solutions (eps 1e-4) still meet the true bounds [m, m/s, ...]."""
    y_margin: float = 0.0
    """Extra clearance to the road edges beyond half the ego width [m]."""

    y_ramp: YRamp = "linear"
    """Lateral reference over the horizon: 'linear' (the paper's y0 + k/N (y_ref - y0)),
    'smooth' (cubic smoothstep from y0 to y_ref) or 'step' (y_ref at every k)."""
    formulation: Formulation = "sparse"
    """QP form handed to OSQP: 'sparse' (states and inputs as variables, dynamics as
    equality rows) or 'condensed' (the paper's H, g over U only)."""

    multi_start: bool = True
    """Start the SQP from the best (by the true objective) of a few candidate manoeuvres: the
    shifted previous plan and its combinations with moderate (a_min / 2) and hard (a_min)
    braking and with a lane change to every other lane. The risk term is nonconvex; this
    picks the homotopy class (stay / brake / change lane) before the local SQP refines it."""
    multi_start_lanes: StartLanes = "all"
    """Lane-change candidates of the multi-start: 'all' (every other lane centre the road
    bounds allow) or 'target' (only the lane of the lateral reference ``obs.y_ref``, i.e.
    the lane the behaviour layer chose; the MPC then never starts a lane change of its own
    and dodges within its lane only through the risk gradient)."""
    multi_start_stride: int = 3
    """The multi-start ranks candidates with the risk sampled on every stride-th step
    (times the stride): a ranking, not the objective the SQP then minimises. The RPF is
    short-ranged (d_safe), so strides above 3 miss contacts in the ranking [steps]."""
    clearance_floor: float = CLEARANCE_GOAL
    """Clearance the plan keeps to every predicted neighbour [m]; 0 turns it off (the
    paper's controller, risk in the cost only). The multi-start takes the candidate with the
    smallest shortfall below the floor (then the lowest objective), and the SQP accepts no
    step that deepens the shortfall: the soft risk term may not trade side or bumper
    clearance below the floor for speed (docs/control.md, "Clearance floor"). The default
    is the 2 m clearance goal of docs/results.md, set before the tuning, not by it.
    Risk-in-the-cost controllers (rpf, erpf-basic, erpf) only [m]."""
    floor_heading: bool = False
    """True: the floor measures the footprints as turned rectangles wherever that brings
    them nearer than road-aligned ones: the ego's turned to its heading at each step (the
    plan's, atan(v_y / v) within psi_max, or what is left of the plant's current heading
    ``Observation.ego_psi`` after turning back at TURN_CURVATURE per metre, whichever is
    larger) and each neighbour's to the heading of its predicted motion (with
    ``floor_nb_heading``). At low speed a small lateral speed is a large heading, and a 5 m
    car at 0.2 rad swings its corners 0.5 m out, in front on the side it turns to and behind
    on the other; the plant's heading lags the plan's, so the nearer of the two footprints
    counts. False (the default): road-aligned footprints only. On the stress suite the turned
    floor lifts erpf's lowest clearance from 1.16 to 1.28 m; in place of the NGSIM drivers
    it is slower and collides more (docs/control.md, "Feasible motion")."""
    floor_lateral_span: bool = True
    """True: the floor's footprint of a neighbour moving across the road covers every
    lateral position from where it is now to where its prediction has it at each step
    (stopped at the lane centre it heads for), as one box. SUMO's drivers ease into their
    lane, slower than the lateral speed they have now, and may turn back; a car leaving the
    ego's lane is then nearer than the prediction, longer than it says. False: the
    prediction's positions only."""
    floor_nb_heading: bool = True
    """True: the floor measures each neighbour's footprint turned to the heading of its
    predicted motion (atan(dy / dx) step by step; aligned from where the prediction stops
    it at its lane centre), as its axis-aligned bounding box: a car changing lane at
    0.14 rad reaches 0.35 m further across the road than its road-aligned footprint, and
    the runner's clearance measures it turned. False: road-aligned."""
    brake_threshold: float = 4.0
    """A neighbour whose speed along the road fell faster than this over the last control
    period is predicted to keep braking at that rate until it stops; everyone else at
    constant velocity (:class:`~erpf_sumo.control.predict.BrakingAware`). Hard braking
    only: above the 1.3 m/s^2 by which SUMO's Krauss drivers dawdle here and the 2-3 m/s^2
    of a driver slowing behind traffic, which the next steps' observations follow soon
    enough; inf: constant velocity for all, the paper's prediction [m/s^2]."""
    clearance_floor_horizon: float = 2.0
    """The floor is checked on the plan's first this many seconds (at least one step): the
    near future that the constant-velocity prediction gets right; the risk term looks
    further [s]."""
    floor_stop_decel: float = 0.0
    """> 0: the floor also asks the plan's state at the end of its horizon
    (``clearance_floor_horizon``) to be able to slow to the speed of each neighbour then
    ahead in its path, braking at this rate, and still keep the floor: gap - (v - v_nb)^2 /
    (2 ``floor_stop_decel``) >= ``clearance_floor`` (the neighbour's speed from its
    prediction, kept constant). The floor's 2 s are 60 m at 30 m/s, and stopping from
    there takes 84 m, so without it stopping for a stopped row beyond the horizon rests on
    the risk term braking early, which a stronger speed weight undoes (docs/results.md,
    tuning). 0 (the default): the floor's clearances only [m/s^2]."""
    sqp_max_passes: int = 4
    """Maximum SQP passes (convexify, solve QP, line search) per control step [-]."""
    sqp_tol: float = 1e-3
    """Stop when a pass lowers the true objective by less than sqp_tol * max(1, |J|) [-]."""
    sqp_step_tol: float = 1e-3
    """... or when the accepted step is below this in infinity norm [m/s^2, m/s]."""
    curv_scale_min: float = 1.0 / 64.0
    """Smallest factor on the risk curvature model (adapted per pass, 1 at each step's
    first pass; see docs/control.md) [-]."""
    prox_init: float = 1.0
    """First weight of the proximal trust-region term mu |U - U_bar|^2 after a failed line
    search [cost per (m/s^2)^2]."""
    prox_max: float = 1e4
    """The SQP gives up on a step (keeps the current plan) once mu would exceed this [-]."""
    ls_max_halvings: int = 8
    """Armijo backtracking: at most this many step halvings before the pass is rejected [-]."""
    ls_armijo: float = 1e-4
    """Armijo sufficient-decrease constant in (0, 1) [-]."""

    eps_abs: float = 1e-4
    """OSQP absolute tolerance [-]."""
    eps_rel: float = 1e-4
    """OSQP relative tolerance [-]."""
    max_iter: int = 4000
    """OSQP iteration limit per QP; hitting it counts as a failed solve [-]."""
    rho: float = 0.1
    """OSQP initial ADMM step size [-]."""
    adaptive_rho: bool = True
    """Let OSQP adapt rho (costs a refactorisation when it changes) [-]."""
    polish: bool = False
    """OSQP solution polishing (active-set refinement). Off by default: it costs an extra
    factorisation (~75 us of a ~115 us solve here) and the plan is re-rolled out exactly from
    the clipped inputs anyway [-]."""
    scaling: int = 10
    """OSQP Ruiz scaling iterations [-]."""
    check_termination: int = 5
    """OSQP checks its stopping criteria every this many iterations [-]."""

    collision_margin_x: float = 0.5
    """Longitudinal margin added to the footprints when checking a fallback plan [m]."""
    collision_margin_y: float = 0.2
    """Lateral margin added to the footprints when checking a fallback plan [m]."""
    report_risk: bool = True
    """For controllers without a risk term, still evaluate the ERPF risk of the plan for the
    diagnostics (eta, ef, ellipse axes, ttc, twh, risk per neighbour)."""

    @property
    def tan_psi(self) -> float:
        """tan(psi_max), the lateral speed allowed per m/s of speed; inf with the bound off
        (computed once, on construction)."""
        return self._tan_psi  # type: ignore[attr-defined]

    def __post_init__(self) -> None:
        if not 2 <= self.N <= N_MAX:
            raise ValueError(f"parameter 'N' must be from 2 to {N_MAX} (the controller's "
                             f"matrices grow with N squared), got {self.N!r}")
        positive(self, "dt", "v_max", "limit_decel", "vy_max", "da_max", "dvy_max", "a_max",
                 "psi_max")
        non_negative(
            self, "q_x", "q_y", "q_v", "qN_x", "qN_y", "qN_v", "r_da", "r_dvy", "gamma",
            "y_margin", "collision_margin_x", "collision_margin_y", "bound_backoff",
            "clearance_floor", "clearance_floor_horizon", "floor_stop_decel",
        )
        positive(self, "r_a", "r_vy", "sqp_tol", "sqp_step_tol", "eps_abs", "rho")
        if not self.brake_threshold > 0:  # inf allowed: constant velocity
            raise ValueError(
                f"parameter 'brake_threshold' must be > 0 (inf: off), got {self.brake_threshold!r}")
        positive(self, "curv_scale_min", "prox_init", "prox_max")
        if self.curv_scale_min > 1.0:
            raise ValueError(
                f"parameter 'curv_scale_min' must be <= 1, got {self.curv_scale_min!r}"
            )
        non_negative(self, "eps_rel")
        finite(self, "a_min")
        if self.a_min >= 0:
            raise ValueError(f"parameter 'a_min' must be < 0 (braking), got {self.a_min!r}")
        if self.y_ramp not in typing.get_args(YRamp):
            raise ValueError(
                f"parameter 'y_ramp' must be one of {typing.get_args(YRamp)}, got {self.y_ramp!r}"
            )
        if self.multi_start_lanes not in typing.get_args(StartLanes):
            raise ValueError(
                f"parameter 'multi_start_lanes' must be one of {typing.get_args(StartLanes)}, "
                f"got {self.multi_start_lanes!r}"
            )
        if self.formulation not in typing.get_args(Formulation):
            raise ValueError(
                f"parameter 'formulation' must be one of {typing.get_args(Formulation)}, "
                f"got {self.formulation!r}"
            )
        for n in ("sqp_max_passes", "max_iter", "ls_max_halvings", "check_termination"):
            if getattr(self, n) < 1:
                raise ValueError(f"parameter {n!r} must be >= 1, got {getattr(self, n)!r}")
        if not 1 <= self.multi_start_stride <= self.N:
            raise ValueError(
                f"parameter 'multi_start_stride' must be in [1, N], got {self.multi_start_stride!r}"
            )
        if self.scaling < 0:
            raise ValueError(f"parameter 'scaling' must be >= 0, got {self.scaling!r}")
        if not 0.0 < self.ls_armijo < 1.0:
            raise ValueError(f"parameter 'ls_armijo' must be in (0, 1), got {self.ls_armijo!r}")
        object.__setattr__(self, "_tan_psi", math.inf if self.psi_max >= 0.5 * math.pi
                           else math.tan(self.psi_max))


@dataclass(frozen=True)
class CBFParams:
    """Discrete-time CBF safety filter on the first input of the tracking MPC.

    Barrier per neighbour i (obstacle frame, d = p_i - p_ego):
    ``h_i = (d_x / A_i)^2 + (d_y / B_i)^2 - 1`` with
    ``A_i = (L_ego + L_i)/2 + d0_x + tau_h * v_ego + max(v_ego - v_i, 0)^2 / (2 b_brake)`` for a
    neighbour ahead (d_x >= 0), and ``A_i = (L_ego + L_i)/2 + d0_x`` behind;
    ``B_i = (W_ego + W_i)/2 + d0_y``. The last term of A_i is the distance the ego needs to shed
    its closing speed at b_brake (the safe-distance barrier of adaptive cruise control): without
    it a time headway alone lets the ego close on a stopped car until no braking within a_min
    can stop it. Condition: ``h_i(s_1) >= (1 - kappa) h_i(s_0)``, class-K function
    alpha(h) = kappa h.
    """

    kappa: float = 0.2
    """Linear class-K gain of the discrete-time barrier condition, in (0, 1] [-]."""
    tau_h: float = 1.2
    """Time headway in the longitudinal barrier axis (ahead only) [s]."""
    b_brake: float = 4.0
    """Deceleration at which the barrier's axis sheds the closing speed to a neighbour ahead
    [m/s^2]: two thirds of |a_min| (6 m/s^2), so the braking the barrier asks for is within
    the input bounds after the 0.6 s ramp the step-change bound da_max imposes."""
    d0_x: float = 2.0
    """Standstill longitudinal clearance in the barrier axis [m]."""
    d0_y: float = 0.8
    """Lateral clearance in the barrier axis [m]."""
    w_a: float = 1.0
    """Filter weight on (a - a_nom)^2 [s^4/m^2]."""
    w_vy: float = 4.0
    """Filter weight on (v_y - v_y,nom)^2 [s^2/m^2]."""
    max_neighbours: int = 16
    """Barrier rows reserved in the fixed OSQP pattern; the nearest ones are kept [-]."""
    range_x: float = 80.0
    """Neighbours farther than this longitudinally get no barrier row [m], unless their
    barrier axis A_i (which grows with the closing speed) reaches farther: a neighbour within
    its own A_i always has a row."""

    def __post_init__(self) -> None:
        finite(self, "kappa")
        if not 0.0 < self.kappa <= 1.0:
            raise ValueError(f"parameter 'kappa' must be in (0, 1], got {self.kappa!r}")
        non_negative(self, "tau_h", "d0_x", "d0_y")
        positive(self, "w_a", "w_vy", "range_x", "b_brake")
        if self.max_neighbours < 1:
            raise ValueError(
                f"parameter 'max_neighbours' must be >= 1, got {self.max_neighbours!r}"
            )


# ---------------------------------------------------------------------------------------
# Overrides: string/number -> field type, flat names, ambiguity refused.

_TRUE = {"1", "true", "yes", "on"}
_FALSE = {"0", "false", "no", "off"}


@functools.cache
def _field_types(cls: type) -> Mapping[str, Any]:
    """The resolved field types of the parameter dataclass ``cls``, resolved once per class
    (every run coerces its overrides through them)."""
    return typing.get_type_hints(cls)


def coerce_value(cls: type, name: str, value: Any) -> Any:
    """Convert ``value`` (often a string from the CLI) to the type of field ``name`` of ``cls``.

    Raises
    ------
    ValueError
        The value cannot be read as that type (the message names the parameter).
    """
    tp = _field_types(cls)[name]
    origin = typing.get_origin(tp)
    try:
        if origin is Literal:
            choices = typing.get_args(tp)
            v = str(value)
            if v not in choices:
                raise ValueError(f"choose one of {choices}")
            return v
        if tp is bool:
            if isinstance(value, bool):
                return value
            if isinstance(value, (int, float)) and value in (0, 1):
                return bool(value)
            s = str(value).strip().lower()
            if s in _TRUE:
                return True
            if s in _FALSE:
                return False
            raise ValueError("expected true/false")
        if tp is int:
            if isinstance(value, bool):
                raise ValueError("expected an integer")
            if isinstance(value, int):
                return value
            f = float(value)
            if not f.is_integer():
                raise ValueError("expected an integer")
            return int(f)
        if tp is float:
            if isinstance(value, bool):
                raise ValueError("expected a number")
            return float(value)
        if tp is str:
            return str(value)
        if origin is tuple:
            args = typing.get_args(tp)
            items = value
            if isinstance(value, str):
                items = [p for p in value.strip("()[] ").split(",") if p.strip()]
            elem = args[0]
            return tuple(elem(x) for x in items)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"parameter {name!r}: cannot use {value!r} ({exc})") from None
    return value


def split_overrides(
    groups: Mapping[str, type], overrides: Mapping[str, Any]
) -> dict[str, dict[str, Any]]:
    """Assign each override to its parameter group, converting values by field type.

    Parameters
    ----------
    groups : mapping group name -> dataclass type, e.g. ``{"mpc": MPCParams, "risk": RiskParams}``
    overrides : mapping name -> value; names are flat (``gamma``) or qualified (``risk.gamma``).

    Raises
    ------
    ValueError
        Unknown name (the message lists every valid name) or a flat name that more than one
        group defines (the message gives the qualified spellings).
    """
    fields = {g: [f.name for f in dataclasses.fields(cls)] for g, cls in groups.items()}
    out: dict[str, dict[str, Any]] = {g: {} for g in groups}
    for key, value in overrides.items():
        if "." in key:
            g, _, n = key.partition(".")
            if g not in groups or n not in fields[g]:
                raise ValueError(_unknown_message(key, fields))
            owners = [g]
        else:
            n = key
            owners = [g for g in groups if n in fields[g]]
            if not owners:
                raise ValueError(_unknown_message(key, fields))
            if len(owners) > 1:
                raise ValueError(
                    f"parameter {key!r} is ambiguous; write one of "
                    + ", ".join(f"{g}.{n}" for g in owners)
                )
        g = owners[0]
        out[g][n] = coerce_value(groups[g], n, value)
    return out


def _unknown_message(key: str, fields: Mapping[str, list[str]]) -> str:
    names = sorted(_flat_names(fields))
    return f"unknown parameter {key!r}; valid parameters: {', '.join(names)}"


def _flat_names(fields: Mapping[str, list[str]]) -> list[str]:
    count: dict[str, int] = {}
    for names in fields.values():
        for n in names:
            count[n] = count.get(n, 0) + 1
    out = []
    for g, names in fields.items():
        for n in names:
            out.append(n if count[n] == 1 else f"{g}.{n}")
    return out


def defaults_of(groups: Mapping[str, type]) -> dict[str, object]:
    """Default value of every parameter of ``groups``, keyed by its flat (or qualified) name."""
    fields = {g: [f.name for f in dataclasses.fields(cls)] for g, cls in groups.items()}
    count: dict[str, int] = {}
    for names in fields.values():
        for n in names:
            count[n] = count.get(n, 0) + 1
    out: dict[str, object] = {}
    for g, cls in groups.items():
        inst = cls()
        for n in fields[g]:
            out[n if count[n] == 1 else f"{g}.{n}"] = getattr(inst, n)
    return out
