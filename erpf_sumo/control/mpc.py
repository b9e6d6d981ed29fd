"""The MPC controller core: tracking MPC, optionally with the (E)RPF risk term via SQP.

One control step (``RiskMPC.step``)::

    validate obs -> predict neighbours (N+1, M, 2) -> reference (N+1, 3)
    -> risk snapshot (once per step: updates the distance history)
    -> initial guess: previous plan's inputs shifted by one step, rolled out from s0
    -> SQP passes: evaluate risk (value, grad, PSD curvature) at the plan positions
                   -> convex QP (tracking + gamma * quadratic risk model) on OSQP
                   -> Armijo backtracking on the true nonconvex objective
                   -> stop on objective/step tolerance or after sqp_max_passes
    -> command u_0, plan (N+1, 3), diagnostics

A failed QP (any OSQP status but "solved", including the iteration limit) in the first
pass triggers the fallback: the shifted previous plan if it is still collision-free under
the new prediction, else the emergency manoeuvre (:func:`.safety.emergency_plan`). A failure
in a later pass keeps the last accepted iterate, which is already a feasible QP solution.

The automatic emergency brake (:meth:`RiskMPC.aeb`, status "fallback-aeb") takes the step
instead when the ego's footprint overlaps a neighbour's (latched until ``reset``: it then
brakes to a standstill and stays there), or when the plan and every multi-start candidate
fall short of the clearance floor against a neighbour ahead in the ego's path. Every
returned command keeps the heading bound |v_y| <= tan(psi_max) min(v_k, v_{k+1}).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from time import perf_counter
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from erpf_sumo.control.base import Command, Observation
from erpf_sumo.control.diagnostics import DeferredSnapshots, Diagnostics, PendingSnapshot
from erpf_sumo.control.model import (
    NU,
    TURN_CURVATURE,
    brake_ramps,
    ramp_loss1,
    reference,
    rollout,
    slew_limit,
    stacked,
    weights,
)
from erpf_sumo.control.params import MPCParams
from erpf_sumo.control.predict import (
    BrakingAware,
    ConstantVelocity,
    Predictor,
    followers_yield,
    stop_at_lane_centre,
)
from erpf_sumo.control.qp import QPInputs, QPResult, make_qp
from erpf_sumo.control.safety import (
    aeb_inputs,
    clearance_sq,
    emergency_plan,
    heading_bound,
    lateral_span,
    max_turned_extents,
    neighbour_extents,
    overlapping_at,
    plan_collides,
    plan_heading_tan,
    prediction_heading_tan,
    turned_clearance_sq,
)

FloatArray = NDArray[np.float64]

#: Tolerance to which returned plans satisfy the constraints: inputs exactly (clipped),
#: step changes and states within FEAS_TOL of the true bounds (OSQP eps 1e-4 leaves
#: primal errors up to ~3e-3 here; the QP bounds are tightened by bound_backoff = 5e-3).
FEAS_TOL = 1e-3

DIAG_KEYS = ("eta", "ef", "a", "b", "ttc", "twh", "risk")
#: The per-neighbour entries of the risk snapshot in ``Command.diagnostics``, in order.
SNAPSHOT_KEYS = DIAG_KEYS + ("dbar", "d")

#: Phases of :attr:`Command.timing` [s]: the neighbours' prediction (and the floor's), the
#: risk snapshot (history, TTC, ellipses), the rest of the problem set-up (reference, road
#: and reachable bounds, EF response), the multi-start, the SQP's QP data and OSQP calls
#: without OSQP itself ("qp_build"), OSQP's update + solve ("osqp"), the SQP's objective
#: evaluations, model checks and line search ("line_search"), the contact / floor / AEB
#: checks, fallbacks and the plan's clipping and rollout ("floor"), the diagnostics, and the
#: whole step ("total"). ``cbf``
#: adds its filter ("filter", without its OSQP time, which is in "osqp").
TIMING_KEYS = ("prediction", "snapshot", "setup", "multi_start", "qp_build", "osqp",
               "line_search", "floor", "diagnostics", "total")

#: A neighbour ahead whose predicted side gap to the ego comes below this within the floor
#: horizon is "in the ego's path": braking in lane acts on the clearance to it [m].
PATH_SIDE_GAP = 0.5
#: Shortfalls below the floor are compared to 1 mm (as the multi-start's ranking) [m].
SHORT_TOL = 1e-3


class RiskEvaluator(Protocol):
    """What the controller needs from :class:`erpf_sumo.risk.model.RiskModel`."""

    def reset(self) -> None: ...

    def snapshot(self, t, ego_x, ego_y, ego_v, ego_length, ego_width,
                 nb_ids, nb_x, nb_y, nb_vx, nb_vy, nb_length, nb_width) -> Any: ...

    def evaluate(self, snap: Any, ego_xy: FloatArray, obs_xy: FloatArray) -> Any: ...


@dataclass(frozen=True, slots=True)
class StartPick:
    """The multi-start's choice (:meth:`RiskMPC.pick_start`).

    Attributes
    ----------
    index : int
        Row of :meth:`RiskMPC.candidates` picked; 0 is the shifted previous plan.
    U : (N, 2) float
        The picked inputs (``StepProblem.U_init`` after the pick).
    J : float or None
        True objective of the pick on the whole horizon, when it is candidate 0 (evaluated
        in the ranking's call); None otherwise (the others are ranked on strided steps).
    ev : RiskEval or None
        Its risk evaluation (with ``J``).
    S : (N+1, 3) float or None
        Its states (with ``J``).
    shortfall : float [m]
        :meth:`RiskMPC.shortfall` of the pick (0 with the floor off).
    front_shortfall : float [m]
        The least front shortfall (second of :meth:`RiskMPC.shortfalls`) over all candidates
        (inf with the floor off).
    """

    index: int
    U: FloatArray
    J: float | None = None
    ev: Any = None
    S: FloatArray | None = None
    shortfall: float = 0.0
    front_shortfall: float = np.inf


@dataclass(frozen=True, slots=True)
class SQPResult:
    """One :meth:`RiskMPC.solve` (the SQP, or the single tracking QP).

    Attributes
    ----------
    ok : bool
        A QP was solved (the plan ``U`` is a feasible QP solution).
    U : (N, 2) float or None
        The plan's inputs (a [m/s^2], v_y [m/s]); None when no QP was solved.
    S : (N+1, 3) float or None
        Its states; None when no QP was solved, or for the single tracking QP.
    J : float
        True objective at ``U``; NaN when no QP was solved, or for the single tracking QP
        (no risk in the cost or nobody around), whose objective nothing but the
        diagnostics needs: ``Command.diagnostics["objective"]`` evaluates it when read.
    ev : RiskEval or None
        Risk evaluation at ``U`` (None without risk in the cost).
    passes : int
        SQP passes (QP solves of the SQP loop).
    iterations : int
        OSQP iterations over all QP solves.
    status : str
        The last OSQP status ("solved", ...), or why no QP ran.
    shortfall : float [m]
        :meth:`RiskMPC.shortfall` of ``U`` (0 with the floor off or without risk in the cost).
    """

    ok: bool
    U: FloatArray | None
    S: FloatArray | None = None
    J: float = np.nan
    ev: Any = None
    passes: int = 0
    iterations: int = 0
    status: str = "not run"
    shortfall: float = 0.0


@dataclass
class StepProblem:
    """Everything that defines one control step's optimisation problem (for benchmarks).

    ``U_shift`` is the shifted previous plan (the fallback's first choice); ``U_init`` the
    SQP's start, the multi-start's pick ``start`` when it ran. ``front`` indexes the
    neighbours ahead in the ego's path (the floor's emergency test); ``half`` and
    ``pred_floor`` are set only where the floor is used (risk in the cost, floor > 0).
    ``snap`` is the risk snapshot where the risk is in the cost; a controller that only
    reports the risk (``mpc``, ``cbf``) has ``snap`` None and takes its snapshot when its
    diagnostics are read (``risk_report``, :mod:`.diagnostics`).
    """

    s0: FloatArray
    s_ref: FloatArray
    u_prev: FloatArray | None
    y_lo: float
    y_hi: float
    pred: FloatArray  # (N+1, M, 2)
    snap: Any
    U_init: FloatArray  # (N, 2)
    U_shift: FloatArray | None = None  # (N, 2)
    start: StartPick | None = None
    ef_response: bool = False
    front: NDArray[np.intp] | None = None
    y_lo_k: FloatArray | None = None  # (N,) reachable road bounds (see RiskMPC.reachable)
    y_hi_k: FloatArray | None = None
    v_hi_k: FloatArray | None = None
    v_cap_k: FloatArray | None = None  # (N,) the plain speed bound, min(v_max, road's limit)
    half: FloatArray | None = None  # (M, 2) half-sums of ego and neighbour length, width [m]
    half_k: FloatArray | None = None  # (k, M, 2) the same, neighbours turned (floor_nb_heading)
    ego_size: tuple[float, float] = (0.0, 0.0)  # the ego's (length, width) [m], for the floor
    psi0: float = 0.0  # the ego's heading relative to the road now [rad]
    nb_size: tuple[FloatArray, FloatArray] | None = None  # neighbours' (length, width) [m]
    tan_nb: FloatArray | None = None  # (k, M) tan of their predicted headings (floor_heading)
    pred_floor: FloatArray | None = None  # (N+1, M, 2) the clearance floor's prediction
    v_stop: FloatArray | None = None  # (M,) neighbours' speeds the stopping term brakes to
    risk_report: PendingSnapshot | None = None  # without risk in the cost: snap deferred

    def start_eval(self) -> tuple[float, Any, FloatArray] | None:
        """(J, ev, S) of ``U_init`` when the multi-start evaluated it already, else None."""
        st = self.start
        if st is None or st.J is None or self.U_init is not st.U:
            return None
        return st.J, st.ev, st.S

    def qp_inputs(self, **kw: Any) -> QPInputs:
        """The QP data of this step (bounds per step), plus ``kw`` (risk terms, pins...)."""
        return QPInputs(self.s0, self.s_ref, self.u_prev,
                        self.y_lo if self.y_lo_k is None else self.y_lo_k,
                        self.y_hi if self.y_hi_k is None else self.y_hi_k,
                        v_hi=self.v_hi_k, **kw)


class RiskMPC:
    """Tracking MPC with an optional risk term gamma * sum_{k=1..N} V(s_k).

    Parameters
    ----------
    name : str
        Registry name, reported as ``Command.diagnostics["controller"]``.
    params : MPCParams
    risk : RiskEvaluator or None
        The risk model. None: no risk at all (no risk diagnostics either).
    risk_in_cost : bool
        True: the risk is part of the objective (rpf, erpf-basic, erpf). False: the risk is
        only evaluated on the final plan for the diagnostics (mpc with ``report_risk``).
    predictor : Predictor, optional
        Defaults to :class:`.BrakingAware` at ``params.brake_threshold`` (constant velocity
        when that is inf).
    """

    def __init__(
        self,
        name: str,
        params: MPCParams,
        risk: RiskEvaluator | None = None,
        risk_in_cost: bool = True,
        predictor: Predictor | None = None,
    ) -> None:
        self.name = name
        self.params = params
        self.risk = risk
        self.risk_in_cost = bool(risk_in_cost and risk is not None)
        if predictor is None:
            predictor = (BrakingAware(params.brake_threshold)
                         if math.isfinite(params.brake_threshold) else ConstantVelocity())
        self.predictor: Predictor = predictor
        self.qp = make_qp(params)
        self._deferred = None if risk is None or self.risk_in_cost else DeferredSnapshots(risk)
        self._precompute()
        self.last_problem: StepProblem | None = None
        self.reset()

    # ------------------------------------------------------------------ run state
    def reset(self) -> None:
        """Forget histories, warm starts and counters; the QP is set up again on first use."""
        self.qp.reset()
        if self._deferred is not None:  # the last run's reports keep their own values
            self._deferred.flush()
        if self.risk is not None:
            self.risk.reset()
        self.predictor.reset()
        self._U_prev: FloatArray | None = None
        self._u_applied: FloatArray | None = None
        self.fallbacks = 0
        self.qp_failures = 0
        self.steps = 0
        self.aeb_steps = 0
        self.aeb_latched = False
        self._contact_obs: Observation | None = None
        self._overlapping: set[str] = set()  # ids overlapping the ego at the last check
        self._latched_by: set[str] = set()  # ids whose contact onset (ahead) latched
        self.timing: dict[str, float] = dict.fromkeys(TIMING_KEYS, 0.0)
        self._t_qp = 0.0

    # ------------------------------------------------------------------ helpers
    def _bounds(self, obs: Observation) -> tuple[float, float]:
        half = 0.5 * obs.ego_width + self.params.y_margin
        return float(obs.road.y_min + half), float(obs.road.y_max - half)

    def reachable(self, s0: FloatArray, y_lo: float, y_hi: float,
                  v_cap: float | FloatArray | None = None,
                  ahead: tuple[FloatArray, FloatArray] | None = None,
                  a_prev: float = 0.0,
                  ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Per-step bounds (N,) on y_k and v_k that the inputs can actually meet.

        ``y_lo``, ``y_hi`` are the road edges at the ego (less half its width), ``v_cap``
        (default ``v_max``) the speed bound, a scalar or (N,) per step, and ``ahead`` the
        road edges along the horizon, (N,) each (:meth:`road_bounds`). Inside them these are
        returned unchanged. A state outside the bounds at the ego (a hand-over from the
        simulator above the speed bound, an ego placed beyond a road edge) would make the QP
        infeasible for good; instead the lateral bound approaches the true one at half the
        fastest possible rate (vy_max / dvy_max ramps, within the heading bound at the speed
        the plan can keep: no lateral reach at standstill), so the plan steers back and the
        QP stays feasible. The speed bound is moved up only where the true one (``v_cap``,
        falling before a lower limit ahead) is out of reach, to 0.9 of the fastest braking
        from the previous acceleration ``a_prev`` (its da_max ramp to a_min; from a
        positive ``a_prev``, 0.1 of the way from that ramp to the one that stops at a = 0,
        plus the QP's bound_backoff margins, since that braking gains speed at first): a
        ramp restarted from zero at every step would hold an ego above a falling bound to
        half of da_max for good, however far above it drifts. An edge ahead that the ego cannot
        reach in time (a lane that ends sooner than the ego can leave it) is moved out only
        as far as needed at 0.9 of the fastest rate, so the plan leaves the lane as fast as
        it can.
        """
        p = self.params
        y0, v0 = float(s0[1]), float(s0[2])
        da_k = self._da_k[0]
        cap = p.v_max if v_cap is None else v_cap
        if a_prev <= 0.0 and v0 <= (cap.min() if isinstance(cap, np.ndarray) else np.min(cap)):
            # the usual case, at or below the bound and not accelerating: the relaxation
            # below (at most v0) never lifts it
            v_hi_k = np.full(p.N, cap) if np.ndim(cap) == 0 else np.array(cap, dtype=float)
            return self._lateral_bounds(y0, v0, y_lo, y_hi, v_hi_k, ahead)
        a_fast = np.maximum(p.a_min, a_prev - da_k)
        if a_prev > 0.0:
            # from a positive acceleration the fastest braking still gains speed at first:
            # 0.1 of the way from it to the ramp down to a = 0, and the QP's backed-off
            # step-change and speed bounds to spare
            v_fast = v0 + p.dt * a_fast.cumsum()
            v_top = v0 + p.dt * np.maximum(a_prev - da_k, 0.0).cumsum()
            relaxed = v_fast + 0.1 * (v_top - v_fast) + self._backoff_room
        else:
            relaxed = v0 + 0.9 * p.dt * a_fast.cumsum()
        v_hi_k = np.maximum(cap, relaxed)
        return self._lateral_bounds(y0, v0, y_lo, y_hi, v_hi_k, ahead)

    def _lateral_bounds(self, y0: float, v0: float, y_lo: float, y_hi: float,
                        v_hi_k: FloatArray, ahead: tuple[FloatArray, FloatArray] | None
                        ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`reachable`'s lateral bounds for the speed bound ``v_hi_k``."""
        p = self.params
        F = self._lateral_reach(v0, v_hi_k)
        if F is self._reach_y_free:  # nowhere heading-limited
            slow, fast = self._reach_free_slow, self._reach_free_fast
        else:
            slow, fast = 0.5 * F, 0.9 * F
            lim = F < self._reach_y_free
            if lim.any():  # heading-limited (slow) steps: room for the QP's bound_backoff
                bo2 = 2.0 * p.bound_backoff
                slow[lim] = np.minimum(slow[lim], F[lim] - bo2)
                fast[lim] = np.minimum(fast[lim], F[lim] - bo2)
        y_lo_k = np.minimum(y_lo, y0 + slow)
        y_hi_k = np.maximum(y_hi, y0 - slow)
        if ahead is not None:
            y_lo_k = np.maximum(y_lo_k, np.minimum(ahead[0], y0 + fast))
            y_hi_k = np.minimum(y_hi_k, np.maximum(ahead[1], y0 - fast))
        return y_lo_k, y_hi_k, v_hi_k

    def _lateral_reach(self, v0: float, v_hi_k: FloatArray) -> FloatArray:
        """The fastest lateral displacement (N,) from y0 by step k = 1..N: v_y ramped from 0
        at dvy_max up to vy_max, within the heading bound at a speed the plan can keep
        (the previous acceleration ramped towards 0 at da_max, at most the speed bound)."""
        p = self.params
        t = p.tan_psi
        if not math.isfinite(t):
            return self._reach_y_free
        a_prev = 0.0 if self._u_applied is None else float(self._u_applied[0])
        # the lowest speed the plan keeps (the braking ramped out at da_max, a hair low:
        # uncapped by the horizon and less a rounding margin) and the bound: fast enough
        # everywhere, the heading never binds
        v_low = (v0 + ramp_loss1(min(a_prev, 0.0), p.da_max, p.dt)
                 - 1e-9 * (1.0 + abs(v0)))
        if t * min(v0, v_low, float(v_hi_k.min())) >= p.vy_max:
            return self._reach_y_free
        a = np.minimum(a_prev + self._da_k[0], 0.0)
        v = np.empty(p.N + 1)
        v[0] = v0
        vk = v[1:]
        a.cumsum(out=vk)
        vk *= p.dt
        vk += v0
        np.maximum(vk, 0.0, out=vk)
        np.minimum(vk, v_hi_k, out=vk)
        w = heading_bound(v, t)
        np.minimum(self._vy_ramp, w, out=w)
        w.cumsum(out=w)
        w *= p.dt
        return w

    def road_bounds(self, obs: Observation, s0: FloatArray, U: FloatArray
                    ) -> tuple[tuple[FloatArray, FloatArray] | None, FloatArray]:
        """The road edges along the horizon (less half the ego's width and ``y_margin``),
        (N,) each, or None where the road does not change ahead (``obs.road.ahead`` None);
        and the speed bound (N,): min(v_max, the road's) at the x each step reaches.

        Each step takes the tightest of the rows under the footprint's front and rear
        (x +- half the ego's length) at two predictions of its x: the rollout of ``U`` and
        constant speed, so that the whole car is inside the road and a plan that speeds up
        still meets a narrowing or a lower limit in time; a lower limit ahead lowers the
        bound before it at ``limit_decel`` (:meth:`RoadAhead.speed_bound`).
        """
        p = self.params
        N = p.N
        ahead = obs.road.ahead
        if ahead is None:
            return None, np.full(N, p.v_max)
        half = 0.5 * obs.ego_width + p.y_margin
        reach = 0.5 * obs.ego_length
        x_plan = self.rollout(s0, U)[1:, 0]
        x_cv = s0[0] + s0[2] * self._t_k[0, 1:]
        # rows under the footprint's front and rear, for both predictions: (4, N)
        x = np.stack([x_plan + reach, x_plan - reach, x_cv + reach, x_cv - reach])
        lo, hi, _ = ahead.at(x)
        v_lim = ahead.speed_bound(x, p.limit_decel).min(axis=0)
        edges = (lo.max(axis=0) + half, hi.min(axis=0) - half)
        return edges, np.minimum(p.v_max, v_lim)

    def _initial_guess(self) -> FloatArray:
        if self._U_prev is None:
            return np.zeros((self.params.N, NU))
        U = np.empty_like(self._U_prev)
        U[:-1] = self._U_prev[1:]
        U[-1] = self._U_prev[-1]
        return U

    def candidates(self, prob: StepProblem, lane_centres: FloatArray) -> FloatArray:
        """Candidate input sequences (C, N, 2) for the multi-start; row 0 is ``prob.U_init``.

        Longitudinal: the initial guess's a, a ramp (at the step-change bound) to a_min / 2 and
        to a_min, speed clamped at 0. Lateral: the initial guess's v_y, and a smoothstep move
        to each other lane centre that the road bounds allow, as fast as vy_max allows.
        """
        p = self.params
        N, dt = p.N, p.dt
        base = prob.U_init
        a0 = base[0, 0] if prob.u_prev is None else prob.u_prev[0]
        # braking ramps from the applied a at the step-change bound, to rest within it
        a_brake = brake_ramps(float(prob.s0[2]), float(a0), self._brake_targets, N, dt,
                              p.da_max)  # (2, N)
        y0 = prob.s0[1]
        c = self._lanes_cache(lane_centres)
        keep = (np.abs(c - y0) >= 0.5) & (c >= prob.y_lo) & (c <= prob.y_hi)
        if p.multi_start_lanes == "target":  # only the lane the behaviour layer chose
            keep &= np.abs(c - prob.s_ref[-1, 1]) < 0.5
        c = c[keep]
        L = c.size
        nv = 1 + L
        out = np.empty((3 * nv, N, NU))
        out[:nv, :, 0] = base[:, 0]
        out[nv:, :, 0] = a_brake.repeat(nv, axis=0)
        # the 3 longitudinal variants share the lateral ones: made (and slew-limited, row by
        # row) in the first group, copied to the other two
        lat = out[:nv, :, 1]
        lat[0] = base[:, 1]
        if L:
            dy = (c - y0)[:, None]  # (L, 1)
            ady = np.abs(dy)
            T = np.maximum(np.maximum(1.5 / p.vy_max * ady, np.sqrt(6.0 * dt / p.dvy_max * ady)),
                           2 * dt)
            tau = np.minimum(self._t_k / T, 1.0)
            y = dy * tau * tau * (3.0 - 2.0 * tau)  # (L, N+1), relative to y0
            np.subtract(y[:, 1:], y[:, :-1], out=lat[1:])
            lat[1:] *= 1.0 / dt
        if prob.u_prev is not None:
            slew_limit(lat, float(prob.u_prev[1]), p.dvy_max)
        out[nv : 2 * nv, :, 1] = lat
        out[2 * nv :, :, 1] = lat
        t = p.tan_psi
        if math.isfinite(t):  # each candidate's lateral speed within its own heading bound
            vc = np.empty((out.shape[0], N + 1))
            vc[:, 0] = prob.s0[2]
            out[:, :, 0].cumsum(axis=1, out=vc[:, 1:])
            vc[:, 1:] *= dt
            vc[:, 1:] += prob.s0[2]
            b = self._heading_bound(vc)
            vy = out[:, :, 1]
            np.maximum(vy, -b, out=vy)
            np.minimum(vy, b, out=vy)
        return out

    def pick_start(self, prob: StepProblem, lane_centres: FloatArray) -> StartPick:
        """The candidate of :meth:`candidates` with the lowest true objective.

        Candidate 0 (the initial guess) is evaluated on the whole horizon in the same call as
        the others' strided samples; when it wins, that evaluation is kept in the pick
        (``J``, ``ev``, ``S``) so the SQP does not evaluate its start again.
        """
        p = self.params
        cand = self.candidates(prob, lane_centres)
        C = cand.shape[0]
        S = self.rollout_many(prob.s0, cand)
        Jt = self.tracking_many(S, cand, prob)
        N = p.N
        # risk on every stride-th step (k = stride, 2 stride, ..), weighted by the stride;
        # candidate 0 on every step (rows 0..N-1), the others strided (rows N..)
        st = p.multi_start_stride
        ks = self._ks
        nk = ks.size
        rows = self._rank_rows(C)
        ego = S[:, :, :2].reshape(-1, 2)[rows[0]]
        obs = prob.pred[rows[1]]  # (N + (C-1) nk, M, 2)
        ev = self.risk.evaluate(prob.snap, ego, obs)
        per = np.asarray(ev.per_step)
        score = Jt.copy()
        score[0] += p.gamma * st * per[ks - 1].sum()
        score[1:] += p.gamma * st * per[N:].reshape(C - 1, nk).sum(axis=1)
        if p.clearance_floor > 0.0:
            # the least shortfall below the floor first (1 mm bins), then the score
            short_all, front_all = self.shortfalls(S, prob)
            short = np.round(short_all, 3)
            score[short > short.min()] = np.inf
        i = int(np.argmin(score))
        short_i, front = 0.0, np.inf
        if p.clearance_floor > 0.0:
            short_i = float(short_all[i])
            front = float(np.min(front_all))
        if i == 0:
            from erpf_sumo.risk.model import RiskEval

            ev0 = RiskEval(float(per[:N].sum()), ev.grad[:N], ev.curv[:N], per[:N],
                           ev.per_obstacle)
            return StartPick(0, cand[0], float(Jt[0] + p.gamma * ev0.value), ev0, S[0],
                             short_i, front)
        return StartPick(i, cand[i], shortfall=short_i, front_shortfall=front)

    def _rank_rows(self, C: int) -> NDArray[np.intp]:
        """(2, N + (C-1) nk): rows of the candidates' states (C (N+1) of them) and of the
        prediction (N+1) the ranking evaluates: candidate 0 at k = 1..N, the others at the
        strided k (cached per C)."""
        rows = self._rank_cache.get(C)
        if rows is None:
            N1, ks = self.params.N + 1, self._ks
            c = np.arange(1, C)[:, None]
            ego = np.concatenate([np.arange(1, N1), (c * N1 + ks).reshape(-1)])
            pred = np.concatenate([np.arange(1, N1), np.tile(ks, C - 1)])
            rows = self._rank_cache[C] = np.stack([ego, pred])
        return rows

    def shortfall(self, S: FloatArray, prob: StepProblem) -> FloatArray:
        """How far plans (..., N+1, 3) come below ``clearance_floor`` [m]: max(floor - the
        smallest footprint clearance to the predictions (lateral motion stopped at the lane
        centre each neighbour heads for) over the first ``clearance_floor_horizon``
        seconds, 0); 0 when the floor is off, not used by this controller or nobody is
        predicted."""
        floor = self.params.clearance_floor
        if floor <= 0.0 or prob.pred_floor is None or prob.pred_floor.shape[1] == 0:
            return np.zeros(S.shape[:-2])
        clr = np.sqrt(self._floor_sq(S, prob).min(axis=(-2, -1)))
        short = np.maximum(floor - clr, 0.0)
        if self.params.floor_stop_decel > 0.0:
            short = np.maximum(short, self.stop_shortfall(S, prob))
        return short

    def stop_shortfall(self, S: FloatArray, prob: StepProblem) -> FloatArray:
        """How far plans (..., N+1, 3) come below ``clearance_floor`` [m] once they brake,
        at ``floor_stop_decel``, from their state at the end of the floor's horizon (step
        k) to the speed of each neighbour then ahead in their path (its footprint's side
        within PATH_SIDE_GAP of theirs; speed from the prediction's last step, at least 0,
        kept): max(floor - (gap_k - max(v_k - v_nb, 0)^2 / (2 floor_stop_decel)), 0), gap_k
        the longitudinal footprint gap at step k; 0 where nobody is ahead in the path."""
        p, k = self.params, self._floor_k
        assert prob.pred_floor is not None and prob.half is not None
        assert prob.v_stop is not None
        pk = prob.pred_floor[k]  # (M, 2)
        v_nb = prob.v_stop
        ego = S[..., k, :]  # (..., 3)
        dx = pk[:, 0] - ego[..., 0:1]  # (..., M)
        side = np.abs(pk[:, 1] - ego[..., 1:2]) - prob.half[:, 1]
        closing = np.maximum(ego[..., 2:3] - v_nb, 0.0)
        clr = dx - prob.half[:, 0] - closing * closing * (0.5 / p.floor_stop_decel)
        short = np.maximum(p.clearance_floor - clr, 0.0)
        short[(dx <= 0.0) | (side >= PATH_SIDE_GAP)] = 0.0
        return short.max(axis=-1)

    def _floor_sq(self, S: FloatArray, prob: StepProblem) -> FloatArray:
        """Squared footprint clearances (..., k, M) of plans ``S`` to the floor's predictions:
        road-aligned (the neighbours turned with ``floor_nb_heading``), and with
        ``floor_heading`` the nearer of that and the turned rectangles
        (:func:`.safety.turned_clearance_sq`), exact below the floor: the pairs whose aligned
        clearance keeps the floor by more than the most any heading within psi_max can add
        to the ego's reach are not measured further."""
        p, k = self.params, self._floor_k
        assert prob.pred_floor is not None and prob.half is not None
        plan, pred = S[..., 1 : k + 1, :2], prob.pred_floor[1 : k + 1]
        half = prob.half if prob.half_k is None else prob.half_k
        if not p.floor_heading:
            return clearance_sq(plan, pred, half)
        assert prob.nb_size is not None and prob.tan_nb is not None
        reach = float(np.hypot(*max_turned_extents(p.tan_psi, *prob.ego_size)))
        return turned_clearance_sq(
            plan, plan_heading_tan(S, k, p.tan_psi, prob.psi0, TURN_CURVATURE), pred,
            prob.tan_nb, prob.ego_size, *prob.nb_size, aligned_half=half,
            cutoff=p.clearance_floor, reach=reach)

    def shortfalls(self, S: FloatArray, prob: StepProblem) -> tuple[FloatArray, FloatArray]:
        """How far plans (..., N+1, 3) come below ``clearance_floor`` [m], against every
        neighbour (:meth:`shortfall`, the same values) and against the neighbours ahead in
        the ego's path only (``prob.front``: the clearance that braking in lane acts on),
        from one evaluation of the clearances to each neighbour."""
        floor = self.params.clearance_floor
        if floor <= 0.0 or prob.pred_floor is None or prob.pred_floor.shape[1] == 0:
            z = np.zeros(S.shape[:-2])
            return z, z.copy()
        each = np.sqrt(self._floor_sq(S, prob).min(axis=-2))
        short = np.maximum(floor - each.min(axis=-1), 0.0)
        front = prob.front
        if front is None or front.size == 0:
            front_short = np.zeros(S.shape[:-2])
        else:
            front_short = np.maximum(floor - each[..., front].min(axis=-1), 0.0)
        if self.params.floor_stop_decel > 0.0:  # braking in lane acts on it as well
            stop = self.stop_shortfall(S, prob)
            short, front_short = np.maximum(short, stop), np.maximum(front_short, stop)
        return short, front_short

    def clip_inputs(self, U: FloatArray, v0: float) -> FloatArray:
        """``U`` within the input box, and its lateral speeds within the heading bound of
        its own speeds from ``v0`` (exactly: v depends on a only), straightening before a
        stop with ``straighten_to_stop`` (the QP's own rows hold psi_max only)."""
        U = np.maximum(U, self._u_lo)
        np.minimum(U, self._u_hi, out=U)
        t = self.params.tan_psi
        if math.isfinite(t):
            v = np.empty(U.shape[0] + 1)
            v[0] = v0
            vk = v[1:]
            U[:, 0].cumsum(out=vk)
            vk *= self.params.dt
            vk += v0
            b = self._heading_bound(v)
            vy = U[:, 1]
            np.maximum(vy, -b, out=vy)
            np.minimum(vy, b, out=vy)
        return U

    def _precompute(self) -> None:
        p = self.params
        N = p.N
        Q, QN, R, Rd = weights(p)
        self._Ws = np.vstack([np.tile(Q, (N, 1)), QN[None]])  # (N+1, 3)
        self._Wr = np.tile(R, (N, 1))  # (N, 2)
        self._Wd = np.tile(Rd, (N, 1))  # (N, 2), row 0 is the u_0 - u_prev term
        self._Wd0 = self._Wd.copy()
        self._Wd0[0] = 0.0
        calA, calB = stacked(N, p.dt)
        self._calA, self._calBT = calA, np.ascontiguousarray(calB.T)
        self._u_lo = np.tile([p.a_min, -p.vy_max], (N, 1))
        self._u_hi = np.tile([p.a_max, p.vy_max], (N, 1))
        self._du_max = np.array([p.da_max, p.dvy_max])
        self._brake_targets = np.array([0.5 * p.a_min, p.a_min])
        # the heading bound of returned plans and candidates, straightening before a stop
        # (safety.heading_bound; the QP's rows, feasible and reachable hold psi_max only)
        self._turn_back = TURN_CURVATURE if p.straighten_to_stop else 0.0
        self._heading_bound = partial(heading_bound, tan_psi=p.tan_psi, dt=p.dt,
                                      turn_curvature=self._turn_back, brake=-p.a_min)
        j = np.arange(1, N + 1, dtype=float)
        self._vy_ramp = np.minimum(p.vy_max, j * p.dvy_max)
        self._reach_y_free = p.dt * np.cumsum(self._vy_ramp)
        self._reach_free_slow = 0.5 * self._reach_y_free
        self._reach_free_fast = 0.9 * self._reach_y_free
        # the QP's backed-off speed and step-change bounds, spared by a relaxed speed bound
        self._backoff_room = p.bound_backoff * (2.0 + p.dt * np.cumsum(j))
        self._da_k = p.da_max * j[None, :]
        self._t_k = np.arange(N + 1, dtype=float)[None, :] * p.dt
        self._floor_k = min(N, max(1, int(round(p.clearance_floor_horizon / p.dt))))
        self._feas_w = np.empty(11 * N)  # feasible()'s violations
        self._ks = np.arange(p.multi_start_stride, N + 1, p.multi_start_stride)
        self._rank_cache: dict[int, NDArray[np.intp]] = {}
        self._lanes_key: tuple[float, ...] | None = None
        self._lanes_arr = np.zeros(0)

    def _lanes_cache(self, lane_centres: FloatArray) -> FloatArray:
        key = tuple(np.asarray(lane_centres, dtype=float).tolist())
        if key != self._lanes_key:
            self._lanes_key, self._lanes_arr = key, np.asarray(key, dtype=float)
        return self._lanes_arr

    def rollout(self, s0: FloatArray, U: FloatArray) -> FloatArray:
        """States (N+1, 3) under inputs U (N, 2): S = calA s0 + calB U."""
        return (self._calA @ s0 + U.reshape(-1) @ self._calBT).reshape(-1, 3)

    def rollout_many(self, s0: FloatArray, U: FloatArray) -> FloatArray:
        """States (C, N+1, 3) under C input sequences U (C, N, 2)."""
        C = U.shape[0]
        return (self._calA @ s0 + U.reshape(C, -1) @ self._calBT).reshape(C, -1, 3)

    def tracking_many(self, S: FloatArray, U: FloatArray, prob: StepProblem) -> FloatArray:
        """:meth:`tracking` of C plans (C, N+1, 3), (C, N, 2): (C,)."""
        e = S - prob.s_ref
        dU = U[:, 1:] - U[:, :-1]
        j = (np.einsum("cki,ki->c", e * e, self._Ws) + np.einsum("cki,ki->c", U * U, self._Wr)
             + np.einsum("cki,ki->c", dU * dU, self._Wd[1:]))
        if prob.u_prev is not None:
            d0 = U[:, 0] - prob.u_prev
            j += (d0 * d0) @ self._Wd[0]
        return j

    def tracking(self, S: FloatArray, U: FloatArray, prob: StepProblem) -> float:
        """Tracking part of the objective (same value as :func:`.model.tracking_cost`)."""
        e = S - prob.s_ref
        dU = U[1:] - U[:-1]
        j = float(np.vdot(e * e, self._Ws) + np.vdot(U * U, self._Wr)
                  + np.vdot(dU * dU, self._Wd[1:]))
        if prob.u_prev is not None:
            d0 = U[0] - prob.u_prev
            j += float(d0 @ (d0 * self._Wd[0]))
        return j

    def objective(
        self, U: FloatArray, prob: StepProblem
    ) -> tuple[float, Any, FloatArray]:
        """True (nonconvex) objective J(U) = tracking + gamma * risk; also the risk evaluation
        (None without risk) and the states (N+1, 3)."""
        S = self.rollout(prob.s0, U)
        j = self.tracking(S, U, prob)
        ev = None
        if self.risk_in_cost and prob.pred.shape[1] > 0:
            ev = self.risk.evaluate(prob.snap, S[1:, :2], prob.pred[1:])
            j += self.params.gamma * float(ev.value)
        return j, ev, S

    def feasible(self, U: FloatArray, S: FloatArray, prob: StepProblem, tol: float = FEAS_TOL
                 ) -> bool:
        """Inputs, step changes and states within their bounds (+ ``tol``)."""
        p = self.params
        N = p.N
        # every violation into one buffer, one reduction: (2, N, 2) input box, (N-1, 2)
        # step changes, (2,) the first change, (5, N) road edges, speed >= 0, speed bound
        # and heading bound
        w = self._feas_w
        box = w[: 4 * N].reshape(2, N, 2)
        np.subtract(self._u_lo, U, out=box[0])
        np.subtract(U, self._u_hi, out=box[1])
        du = w[4 * N : 6 * N - 2].reshape(N - 1, 2)
        np.subtract(U[1:], U[:-1], out=du)
        np.abs(du, out=du)
        du -= self._du_max
        d0 = w[6 * N - 2 : 6 * N]
        if prob.u_prev is None:
            d0[:] = -1.0
        else:
            np.subtract(U[0], prob.u_prev, out=d0)
            np.abs(d0, out=d0)
            d0 -= self._du_max
        st = w[6 * N :].reshape(5, N)
        y, v = S[1:, 1], S[1:, 2]
        np.subtract(prob.y_lo if prob.y_lo_k is None else prob.y_lo_k, y, out=st[0])
        np.subtract(y, prob.y_hi if prob.y_hi_k is None else prob.y_hi_k, out=st[1])
        np.negative(v, out=st[2])
        np.subtract(v, p.v_max if prob.v_hi_k is None else prob.v_hi_k, out=st[3])
        if np.isfinite(p.tan_psi):
            np.abs(U[:, 1], out=st[4])
            st[4] -= heading_bound(S[:, 2], p.tan_psi)
        else:
            st[4] = -1.0
        return float(w.max()) <= tol

    # ------------------------------------------------------------------ the step
    def prepare(self, obs: Observation) -> StepProblem:
        """Validate ``obs`` and build this step's problem (updates the risk history once)."""
        tm = self.timing
        t_in = perf_counter()
        obs.validate()
        p = self.params
        s0 = np.array([obs.x, obs.y, obs.v], dtype=float)
        y_lo, y_hi = self._bounds(obs)
        nb = obs.neighbours
        t = perf_counter()
        pred = self.predictor.predict(nb, p.N, p.dt, obs.t)
        if self.risk_in_cost and len(nb) > 0:
            pred = followers_yield(pred, nb.x, nb.y, nb.vx, nb.width, obs.x, obs.y, obs.v,
                                   obs.ego_width, p.dt)
        t_pred = perf_counter() - t
        snap = report = None
        t = perf_counter()
        if self.risk is not None:
            # the neighbours' arrays copied (one (6, M) array, validated above)
            args = (obs.t, obs.x, obs.y, obs.v, obs.ego_length, obs.ego_width, nb.ids,
                    *np.array((nb.x, nb.y, nb.vx, nb.vy, nb.length, nb.width), dtype=float))
            if self._deferred is None:
                snap = self.risk.snapshot(*args)
            else:  # only reported: taken when the diagnostics are read
                report = self._deferred.defer(args)
        t_snap = perf_counter() - t
        y_ref, v1_cap, ef_hit = obs.y_ref, None, False
        if snap is not None and self.risk_in_cost and len(nb) > 0:
            y_ref, v1_cap, ef_hit = self.ef_response(obs, snap)
        s_ref = reference(p, s0, obs.v_ref, y_ref)
        prob = StepProblem(
            s0=s0, s_ref=s_ref, u_prev=self._previous_input(s0),
            y_lo=y_lo, y_hi=y_hi, pred=pred, snap=snap, U_init=self._initial_guess(),
            risk_report=report,
        )
        edges, prob.v_cap_k = self.road_bounds(obs, s0, prob.U_init)
        a_prev = 0.0 if prob.u_prev is None else float(prob.u_prev[0])
        prob.y_lo_k, prob.y_hi_k, prob.v_hi_k = self.reachable(s0, y_lo, y_hi, prob.v_cap_k,
                                                               edges, a_prev)
        if v1_cap is not None:
            prob.v_hi_k = prob.v_hi_k.copy()
            prob.v_hi_k[0] = min(prob.v_hi_k[0], v1_cap)
        if p.clearance_floor > 0.0 and self.risk_in_cost and len(nb) > 0:
            # only the SQP and its multi-start use the floor (not mpc's or cbf's nominal)
            t = perf_counter()
            prob.pred_floor = stop_at_lane_centre(pred, nb.y, nb.vy, obs.road.lane_centres)
            t_pred += perf_counter() - t
            prob.half = 0.5 * np.column_stack([
                obs.ego_length + np.asarray(nb.length, dtype=float),
                obs.ego_width + np.asarray(nb.width, dtype=float)])
            if p.floor_nb_heading:
                ext = neighbour_extents(prob.pred_floor, self._floor_k, nb.length, nb.width)
                if ext is not None:
                    prob.half_k = prob.half + ext
            prob.ego_size = (float(obs.ego_length), float(obs.ego_width))
            if p.floor_heading:
                prob.nb_size = (np.asarray(nb.length, dtype=float),
                                np.asarray(nb.width, dtype=float))
                prob.tan_nb = (prediction_heading_tan(prob.pred_floor, self._floor_k)
                               if p.floor_nb_heading else
                               np.zeros((self._floor_k, len(nb))))
            prob.psi0 = float(obs.ego_psi)
            # ahead, and predicted within PATH_SIDE_GAP of the ego's side (its current y)
            k = self._floor_k
            gap = np.abs(prob.pred_floor[: k + 1, :, 1] - obs.y) - prob.half[:, 1]
            prob.front = np.flatnonzero(
                (np.asarray(nb.x, dtype=float) > obs.x) & (gap.min(axis=0) < PATH_SIDE_GAP))
            if p.floor_lateral_span:
                prob.pred_floor, prob.half_k = lateral_span(
                    prob.pred_floor, prob.half if prob.half_k is None else prob.half_k,
                    nb.y, k)
            if p.floor_stop_decel > 0.0:  # the speeds the stopping term brakes to
                pf = prob.pred_floor
                prob.v_stop = np.maximum((pf[k, :, 0] - pf[k - 1, :, 0]) * (1.0 / p.dt), 0.0)
        prob.ef_response = ef_hit
        prob.U_shift = prob.U_init
        t_ms = 0.0
        if p.multi_start and self.risk_in_cost and len(nb) > 0:
            t = perf_counter()
            prob.start = self.pick_start(prob, obs.road.lane_centres)
            prob.U_init = prob.start.U
            t_ms = perf_counter() - t
        tm["prediction"] += t_pred
        tm["snapshot"] += t_snap
        tm["multi_start"] += t_ms
        tm["setup"] += perf_counter() - t_in - t_pred - t_snap - t_ms
        return prob

    def _previous_input(self, s0: FloatArray) -> FloatArray | None:
        """The previously applied input, the centre of this step's change bounds; its v_y
        moved (only if need be) to within dvy_max of the heading bound the first step is
        sure to allow, so that a speed lower than planned (the plant is not the model)
        leaves the first lateral speed feasible: the heading bound wins over comfort."""
        if self._u_applied is None:
            return None
        u = self._u_applied.copy()
        p = self.params
        t = p.tan_psi
        if math.isfinite(t):
            a_lo = max(p.a_min, float(u[0]) - p.da_max)
            v0 = float(s0[2])
            room = t * max(0.0, min(v0, v0 + p.dt * a_lo)) + p.dvy_max - 2.0 * p.bound_backoff
            u[1] = min(max(float(u[1]), -room), room)
        return u

    def contact(self, obs: Observation) -> bool:
        """True from an observation in which the ego's footprint starts to overlap the
        footprint of a neighbour level with or ahead of it (centre not behind the ego's)
        until the ego has braked to a standstill with none of those footprints overlapping
        it any more (latched until then, or :meth:`reset`). After a contact ahead or beside
        the ego stops, and a vehicle that ran into it then does not keep it standing in a
        live lane, where the followers behind would run into it too. A vehicle that starts
        to overlap the ego from behind (a replayed follower that cannot react) latches
        nothing, however far it then runs on: braking would only push the ego further into
        it, and the plan, which never accelerates into an overlap ahead, drives on away
        from it. Road-frame footprints, no margin."""
        if obs is not self._contact_obs:
            self._contact_obs = obs  # checked once per observation
            nb = obs.neighbours
            now: set[str] = set()
            if len(nb) > 0:
                hit = overlapping_at(obs.x, obs.y, obs.ego_length, obs.ego_width, nb.x, nb.y,
                                     nb.length, nb.width)
                now = {nb.ids[i] for i in hit}
                for i in hit:
                    vid = nb.ids[i]
                    if vid not in self._overlapping and float(nb.x[i]) >= obs.x:
                        self._latched_by.add(vid)  # an onset ahead or level
            self._overlapping = now
            if now & self._latched_by:
                self.aeb_latched = True
            elif self.aeb_latched and obs.v <= 0.0:
                self.aeb_latched = False
                self._latched_by = set()
        return self.aeb_latched

    def floor_emergency(self, prob: StepProblem, U: FloatArray, obs: Observation) -> bool:
        """No plan keeps the clearance floor to the neighbours ahead in the path: the plan
        ``U`` falls short of it (more than 1 mm), and so did every multi-start candidate
        (when the multi-start ran), and braking in lane (:meth:`aeb`) falls short of the
        floor, against every neighbour, by no more than the plan does. So a swerve that
        keeps more clearance than braking can (a leader closing too fast to stop for, with
        room beside it) is kept. Risk-in-the-cost controllers with the floor on only."""
        if not self.risk_in_cost or self.params.clearance_floor <= 0.0:
            return False
        if prob.start is not None and prob.start.front_shortfall <= SHORT_TOL:
            return False
        S = self.rollout(prob.s0, U)
        short, front = self.shortfalls(S, prob)
        if float(front) <= SHORT_TOL:
            return False
        S_brake = self.rollout(prob.s0, self.aeb(obs, prob))
        return float(self.shortfall(S_brake, prob)) <= float(short) + SHORT_TOL

    def aeb(self, obs: Observation, prob: StepProblem) -> FloatArray:
        """The automatic-emergency-brake inputs (N, 2): :func:`.safety.aeb_inputs` towards
        the lane centre nearest the ego."""
        p = self.params
        c = np.asarray(obs.road.lane_centres, dtype=float)
        y_c = float(c[np.argmin(np.abs(c - obs.y))]) if c.size else float(obs.y)
        return aeb_inputs(prob.s0, prob.u_prev, p.N, p.dt, a_min=p.a_min, da_max=p.da_max,
                          vy_max=p.vy_max, dvy_max=p.dvy_max, tan_psi=p.tan_psi,
                          y_centre=y_c,
                          turn_curvature=self._turn_back)

    @staticmethod
    def not_run(status: str) -> SQPResult:
        """A :meth:`solve` result for a step on which no QP was solved."""
        return SQPResult(ok=False, U=None, status=status)

    def ef_response(self, obs: Observation, snap: Any) -> tuple[float, float | None, bool]:
        """The paper's response to a critical neighbour (EF > ef_threshold) ahead in the
        ego's path (ahead, and less than 0.5 m of side gap).

        Returns (y_ref, v1_cap, responded): the lateral reference shifted by ef_shift away
        from the nearest such neighbour, inside the target lane, and the cap on the speed
        after the first step that makes the applied acceleration at most -ef_brake (None:
        no cap). The cap never asks for more than the step-change bound allows from the
        previous input (with twice bound_backoff to spare, so the QP stays feasible).
        """
        rp = self.risk.params  # type: ignore[union-attr]
        p = self.params
        y_ref = float(obs.y_ref)
        if rp.ef_brake <= 0.0 and rp.ef_shift <= 0.0:
            return y_ref, None, False
        nb = obs.neighbours
        nx, ny = np.asarray(nb.x, dtype=float), np.asarray(nb.y, dtype=float)
        side_gap = np.abs(ny - obs.y) - 0.5 * (obs.ego_width + np.asarray(nb.width, float))
        hit = np.asarray(snap.critical, dtype=bool) & (nx > obs.x) & (side_gap < 0.5)
        if not hit.any():
            return y_ref, None, False
        cap = None
        if rp.ef_brake > 0.0:
            v0 = float(obs.v)
            cap = v0 - p.dt * rp.ef_brake
            if self._u_applied is not None:  # the hardest braking the step change allows
                cap = max(cap, v0 + p.dt * (float(self._u_applied[0]) - p.da_max)
                          + 2.0 * p.bound_backoff)
            cap = max(cap, 2.0 * p.bound_backoff)
        if rp.ef_shift > 0.0:
            j = int(np.flatnonzero(hit)[np.argmin(nx[hit])])
            side = 1.0 if obs.y >= ny[j] else -1.0  # a car dead ahead: to the left
            room = max(0.5 * (obs.road.lane_width - obs.ego_width), 0.0)
            y_ref += side * min(rp.ef_shift, room)
        return y_ref, cap, True

    def solve(self, prob: StepProblem) -> SQPResult:
        """Run the SQP (or the single tracking QP) on ``prob``."""
        t_in = perf_counter()
        osqp_in = self.qp.osqp_s
        try:
            return self._solve(prob)
        finally:
            t_sqp = perf_counter() - t_in
            t_qp, t_osqp = self._t_qp, self.qp.osqp_s - osqp_in
            tm = self.timing
            tm["osqp"] += t_osqp
            tm["qp_build"] += t_qp - t_osqp
            tm["line_search"] += t_sqp - t_qp

    def _qp(self, d: QPInputs) -> QPResult:
        """``self.qp.solve(d)``, timed into the step's QP time."""
        t = perf_counter()
        r = self.qp.solve(d)
        self._t_qp += perf_counter() - t
        return r

    def _solve(self, prob: StepProblem) -> SQPResult:
        p = self.params
        U = prob.U_init
        self._t_qp = 0.0
        if not (self.risk_in_cost and prob.pred.shape[1] > 0):
            r = self._qp(prob.qp_inputs())
            if not r.ok:
                return SQPResult(ok=False, U=r.U, passes=1, iterations=r.iterations,
                                 status=r.status)
            # J (a diagnostic only, not logged) is evaluated when the diagnostics are read
            return SQPResult(ok=True, U=r.U, passes=1, iterations=r.iterations,
                             status=r.status)

        pre = prob.start_eval()
        J, ev, S = self.objective(U, prob) if pre is None else pre
        feas = self.feasible(U, S, prob)
        floor_on = p.clearance_floor > 0.0
        short = 0.0
        if floor_on:  # the multi-start's value for its pick, unless the start was replaced
            picked = prob.start is not None and prob.U_init is prob.start.U
            short = prob.start.shortfall if picked else float(self.shortfall(S, prob))
        short_new = short
        ok = False
        iters = 0
        passes = 0
        status = "not run"
        gamma = p.gamma
        beta = 1.0
        mu = 0.0
        for _ in range(p.sqp_max_passes):
            passes += 1
            t = perf_counter()
            P_bar = S[1:, :2]
            curv = beta * np.asarray(ev.curv, dtype=float)
            grad = np.asarray(ev.grad, dtype=float)
            risk_H = gamma * curv
            CP = curv[:, :, 0] * P_bar[:, :1]
            CP += curv[:, :, 1] * P_bar[:, 1:]
            risk_q = gamma * (grad - CP)
            self._t_qp += perf_counter() - t
            r = self._qp(prob.qp_inputs(risk_H=risk_H, risk_q=risk_q, prox=mu, U_prox=U))
            iters += r.iterations
            status = r.status
            if not r.ok:
                break
            D = r.U - U
            if not ok and not feas:
                # The start (shifted previous plan) violates a bound: take the full step to
                # the feasible QP solution (real-time-iteration step); line searches follow.
                U_new = r.U
                J_new, ev_new, S_new = self.objective(U_new, prob)
                if floor_on:
                    short_new = float(self.shortfall(S_new, prob))
                ok, feas = True, True
            else:
                ok = True
                # Predicted decrease of the convex model m (m(U) = J(U) at the start).
                S_qp = self.rollout(prob.s0, r.U)
                dP = S_qp[1:, :2] - P_bar
                m_qp = self.tracking(S_qp, r.U, prob) + gamma * (
                    float(ev.value) + float(np.sum(grad * dP))
                    + 0.5 * float(np.vdot(curv[:, 0, 0], dP[:, 0] ** 2)
                                  + 2.0 * np.vdot(curv[:, 0, 1], dP[:, 0] * dP[:, 1])
                                  + np.vdot(curv[:, 1, 1], dP[:, 1] ** 2))
                )
                pred_dec = J - m_qp
                if pred_dec <= 1e-12 * max(1.0, abs(J)):
                    # no predicted progress: converged to the QP's accuracy (the current
                    # plan may sit in the bound_backoff margin the QP excludes)
                    break
                alpha = 1.0
                accepted = False
                for _h in range(p.ls_max_halvings):
                    U_new = U + alpha * D
                    J_new, ev_new, S_new = self.objective(U_new, prob)
                    if J_new <= J - p.ls_armijo * alpha * pred_dec:
                        if floor_on:  # filter: no step deeper below the clearance floor
                            short_new = float(self.shortfall(S_new, prob))
                            if short_new > short + 1e-9:
                                alpha *= 0.5
                                continue
                        accepted = True
                        break
                    alpha *= 0.5
                if not accepted:
                    # No sufficient decrease along this direction (kinks of the risk at
                    # d = d_safe, an inexact QP): shrink the trust region and redo the pass,
                    # first by restoring the full curvature, then with a growing proximal
                    # term mu |U - U_bar|^2 (Levenberg-Marquardt); give up at prox_max.
                    if beta < 1.0:
                        beta = 1.0
                        continue
                    if mu < p.prox_max:
                        mu = max(10.0 * mu, p.prox_init)
                        continue
                    break
                # Curvature scaling (a trust-region-like control of the model): the
                # Gauss-Newton curvature drops the risk's negative curvature and so can be
                # much too stiff; when the model predicts well, soften it for longer steps,
                # when a step had to be cut, stiffen it again. Any beta > 0 keeps the model
                # convex with the exact gradient, so the direction stays a descent direction.
                ratio = (J - J_new) / pred_dec
                if alpha == 1.0 and ratio > 0.75:
                    beta = max(beta * 0.25, p.curv_scale_min)
                    mu = 0.0 if mu <= p.prox_init else 0.1 * mu
                elif alpha < 1.0 or ratio < 0.25:
                    beta = min(beta * 4.0, 1.0)
            step = float(np.max(np.abs(U_new - U)))
            dec = J - J_new
            U, J, ev, S, short = U_new, J_new, ev_new, S_new, short_new
            if step <= p.sqp_step_tol or abs(dec) <= p.sqp_tol * max(1.0, abs(J)):
                break
        return SQPResult(ok=ok, U=U, S=S, J=J, ev=ev, passes=passes, iterations=iters,
                         status=status, shortfall=short)

    def step(self, obs: Observation) -> Command:
        """Plan from ``obs``; see the module docstring."""
        t0 = self.start_timing()
        prob = self.prepare(obs)
        self.last_problem = prob
        t = perf_counter()
        contact = self.contact(obs)
        self.timing["floor"] += perf_counter() - t
        res = self.not_run("not run (contact)") if contact else self.solve(prob)
        return self.finish(obs, prob, res, t0)

    def start_timing(self) -> float:
        """Start a step's :attr:`timing` (all phases 0); returns its start time
        (``time.perf_counter``), the ``t0`` of :meth:`finish`."""
        self.timing = dict.fromkeys(TIMING_KEYS, 0.0)
        return perf_counter()

    def finish(self, obs: Observation, prob: StepProblem, res: SQPResult, t0: float
               ) -> Command:
        """The step's command from the solve's result ``res`` (``t0``: the step's start,
        from ``time.perf_counter``): the plan's inputs within their bounds, unless the
        automatic emergency brake (:meth:`aeb`) or a fallback (:meth:`fallback`, after a
        failed solve) takes the step; updates the warm start and the counters."""
        p = self.params
        tm = self.timing
        t_floor = perf_counter()
        self.steps += 1
        aeb = "contact" if self.contact(obs) else ""
        if aeb:
            pass
        elif res.ok:
            status = "solved"
            U = self.clip_inputs(res.U, prob.s0[2])
            if self.floor_emergency(prob, U, obs):
                aeb = "floor"
        else:
            self.qp_failures += 1
            self.fallbacks += 1
            status, U = self.fallback(obs, prob)
        if aeb:
            self.fallbacks += 1
            self.aeb_steps += 1
            status, U = "fallback-aeb", self.aeb(obs, prob)
        plan = rollout(prob.s0, U, p.dt)
        self._U_prev = U
        self._u_applied = U[0].copy()
        t = perf_counter()
        tm["floor"] += t - t_floor
        diag = self._diagnostics(obs, prob, res, plan, {
            "qp_status": res.status, "aeb": aeb, "aeb_steps": int(self.aeb_steps)})
        end = perf_counter()
        tm["diagnostics"] += end - t
        tm["total"] = end - t0
        return Command(
            accel=float(U[0, 0]),
            v_lat=float(U[0, 1]),
            plan=plan,
            status=status,
            iterations=int(res.iterations),
            solve_time_s=end - t0,
            diagnostics=diag,
            timing=tm,
        )

    def fallback(self, obs: Observation, prob: StepProblem) -> tuple[str, FloatArray]:
        """(status, inputs (N, 2)) after a failed solve: the shifted previous plan if it is
        still collision-free under this step's prediction ("fallback-shifted"), else the
        emergency stop (:func:`.safety.emergency_plan`, "fallback-emergency")."""
        p = self.params
        nb = obs.neighbours
        if self._U_prev is not None:
            U_shift = prob.U_init if prob.U_shift is None else prob.U_shift
            U = self.clip_inputs(U_shift, prob.s0[2])
            S = rollout(prob.s0, U, p.dt)
            if not plan_collides(S[1:, :2], prob.pred[1:], obs.ego_length, obs.ego_width,
                                 nb.length, nb.width, p.collision_margin_x,
                                 p.collision_margin_y):
                return "fallback-shifted", U
        U, _ = emergency_plan(prob.s0, p.N, p.dt, p.a_min)
        return "fallback-emergency", U

    def _diagnostics(self, obs: Observation, prob: StepProblem, res: SQPResult,
                     plan: FloatArray, tail: dict[str, Any]) -> Diagnostics:
        """The step's diagnostics, ``tail`` (none of them computed when read) last."""
        m = len(obs.neighbours)
        lazy_J = bool(res.ok and res.U is not None and math.isnan(res.J))
        diag: dict[str, Any] = {
            "controller": self.name,
            "sqp_passes": int(res.passes),
            "objective": float(res.J),
            "fallbacks": int(self.fallbacks),
            "qp_failures": int(self.qp_failures),
            "start": 0 if prob.start is None else int(prob.start.index),
            "ef_response": bool(prob.ef_response),
        }
        snap = prob.snap
        if snap is not None and m > 0:
            _snapshot_entries(diag, snap)
            ev = res.ev
            if self.risk_in_cost and ev is not None and res.ok:
                diag["risk_cost"] = np.asarray(ev.per_obstacle, dtype=float).copy()
            else:
                diag["risk_cost"] = np.full(m, np.nan)
        elif prob.risk_report is not None and m > 0:
            # the snapshot is taken when its entries are first read (in key order here)
            diag.update(dict.fromkeys(SNAPSHOT_KEYS))
            diag["risk_cost"] = np.full(m, np.nan)
            diag.update(tail)
            return Diagnostics(diag, _LAZY_SNAP_J if lazy_J else _LAZY_SNAP,
                               _ReportFill(self, prob, res.U if lazy_J else None,
                                           prob.risk_report))
        else:
            for k in SNAPSHOT_KEYS + ("risk_cost",):
                diag[k] = np.full(m, np.nan)
        diag.update(tail)
        if lazy_J:
            return Diagnostics(diag, _LAZY_J, _ReportFill(self, prob, res.U))
        return Diagnostics(diag)


#: The lazy keys of :meth:`RiskMPC._diagnostics`: the deferred snapshot's, with or without
#: the objective, and the objective alone.
_LAZY_SNAP = frozenset(SNAPSHOT_KEYS)
_LAZY_SNAP_J = frozenset(SNAPSHOT_KEYS + ("objective",))
_LAZY_J = frozenset({"objective"})


def _snapshot_entries(diag: dict[str, Any], snap: Any) -> None:
    """The snapshot's per-neighbour arrays (:data:`SNAPSHOT_KEYS`) into ``diag``, copied."""
    for k, v in snap.diagnostics().items():
        diag[k] = np.asarray(v, dtype=float).copy()


class _ReportFill:
    """Fills a step's diagnostics that are computed when read (see :mod:`.diagnostics`):
    the objective of the tracking QP's plan ``U`` (if not None) and the snapshot entries of
    the deferred snapshot ``rec`` (if not None)."""

    __slots__ = ("ctrl", "prob", "U", "rec")

    def __init__(self, ctrl: RiskMPC, prob: StepProblem, U: FloatArray | None,
                 rec: PendingSnapshot | None = None) -> None:
        self.ctrl, self.prob, self.U, self.rec = ctrl, prob, U, rec

    def __call__(self, diag: dict[str, Any]) -> None:
        if self.U is not None:
            diag["objective"] = float(self.ctrl.objective(self.U, self.prob)[0])
        if self.rec is not None:
            _snapshot_entries(diag, self.ctrl._deferred.take(self.rec))
