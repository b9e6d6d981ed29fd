"""``cbf``: the tracking MPC with a discrete-time control-barrier-function safety filter.

Each step the tracking MPC (no risk term) gives a nominal first input u_nom = (a, v_y).
The filter then solves, on OSQP (set up once, fixed pattern),

    min_{u, s}  w_a (a - a_nom)^2 + w_vy (v_y - v_y,nom)^2 + sum_i W_i (s_i^2 + s_i)
    s.t.        u within the input, step-change, one-step state and heading bounds
                h_i(s_1(u)) + s_i >= (1 - kappa) h_i(s_0),  s_i >= 0   (linearised at u_nom)

with, per neighbour i (d = p_i - p_ego at the same instant, obstacles predicted at
constant velocity),

    h_i(s) = (d_x / A_i)^2 + (d_y / B_i)^2 - 1
    A_i = (L_ego + L_i)/2 + d0_x + tau_h v_ego + max(v_ego - v_i, 0)^2 / (2 b_brake)
                                                  if d_x >= 0 (ahead)
    A_i = (L_ego + L_i)/2 + d0_x                  behind
    B_i = (W_ego + W_i)/2 + d0_y

h_i >= 0 outside an ellipse around the neighbour whose length grows with a time headway and
with the distance needed to shed the closing speed v_ego - v_i (v_i the neighbour's speed
along the road) at b_brake, the safe-distance term of adaptive-cruise barriers. Braking,
through v_1 = v_0 + dt a, raises h (x_1 itself does not depend on a_0). Without the
closing-speed term a stopped car is held off by tau_h v only (36 m at 30 m/s), nearer than
the ego can stop (84 m), and the filter brakes too late. A_i is continuous across d_x = 0
because there (d_x / A_i)^2 = 0 either way. Class-K function: alpha(h) = kappa h (linear,
kappa in (0, 1]). The condition is imposed on the linearisation of h_i(s_1(u)) at u_nom:
in v_y, h_i is convex, so the linearisation under-estimates it; in a it is exact to first
order (a_0 changes v_1 by at most dt |a_min| = 0.6 m/s). Each condition has its own slack,
so that the filter always returns its best effort (with the input bounds, the exact
condition can be unreachable, e.g. after a cut-in) and a violation forced by one neighbour
does not excuse one towards another (with a shared slack, braking for a leader that brakes
harder than the ego can made swerving into the car beside free). A neighbour ahead or
alongside is priced W_i = W_F = 1e4 (any violation means braking as hard as the bounds
allow), one behind W_R = 1e2, whom the ego cannot brake away from (rear traffic is the
follower's responsibility). A failed OSQP solve triggers the usual fallback; ``cbf_slack``
reports the largest slack of a neighbour ahead or alongside.

The rest of the plan is then re-optimised by the tracking QP with u_0 pinned to the
filtered input, so ``Command.plan`` is consistent and within bounds.
"""

from __future__ import annotations

from dataclasses import replace
from time import perf_counter
from typing import Any

import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import NDArray

from erpf_sumo.control.base import Command, Observation
from erpf_sumo.control.mpc import RiskEvaluator, RiskMPC, StepProblem
from erpf_sumo.control.params import CBFParams, MPCParams
from erpf_sumo.control.qp import INF, solved

FloatArray = NDArray[np.float64]
W_F = 1e4
W_R = 1e2
REAR_SLACK = float(np.sqrt(W_F / W_R))


def barrier(
    dx: FloatArray, dy: FloatArray, v_ego: float | FloatArray, half_len: FloatArray,
    half_wid: FloatArray, c: CBFParams, v_nb: float | FloatArray = 0.0,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """h (M,), semi-axes A (M,), B (M,) and dA/dv_ego (M,) for offsets d = p_i - p_ego
    (dx, dy) [m], the ego's speed ``v_ego`` and the neighbours' speeds along the road
    ``v_nb`` [m/s]."""
    ahead = dx >= 0.0
    v = np.asarray(v_ego, dtype=float)
    closing = np.maximum(v - np.asarray(v_nb, dtype=float), 0.0)
    A = half_len + c.d0_x + ahead * (c.tau_h * v + closing**2 / (2.0 * c.b_brake))
    B = half_wid + c.d0_y
    dA_dv = ahead * (c.tau_h + closing / c.b_brake)
    return (dx / A) ** 2 + (dy / B) ** 2 - 1.0, A, B, dA_dv


def _stop_limit(room: float, dt: float, delta: float) -> float:
    """Largest u >= 0 whose effect can still be ramped to 0 within ``room``.

    Applying u for one step and then lowering it by ``delta`` per step moves the integrated
    quantity (v for u = a, y for u = v_y) by at most dt (u + u^2 / (2 delta)); solve
    dt (u + u^2 / (2 delta)) <= room for u.
    """
    if room <= 0.0:
        return 0.0
    return float(-delta + np.sqrt(delta * delta + 2.0 * delta * room / dt))


class CBFController:
    """Tracking MPC + discrete-time CBF-QP filter on u_0 (see the module docstring)."""

    def __init__(self, name: str, params: MPCParams, cbf: CBFParams,
                 risk: RiskEvaluator | None = None) -> None:
        self.name = name
        self.params = params
        self.cbf = cbf
        self.mpc = RiskMPC(name, params, risk, risk_in_cost=False)
        K = cbf.max_neighbours
        self._K = K
        # variables (a, v_y, s_1..s_K): one slack per barrier row; rows: 2 input-box rows,
        # K slack rows (s_i >= 0), then K barrier rows (a, v_y and the row's own slack)
        n = 2 + K
        rows = np.concatenate([np.arange(n), np.repeat(n + np.arange(K), 3)])
        cols = np.concatenate([np.arange(n), np.column_stack(
            [np.zeros(K, int), np.ones(K, int), 2 + np.arange(K)]).ravel()])
        vals = np.ones(n + 3 * K)
        self._n = n
        self._m = n + K
        A = sp.csc_matrix((vals, (rows, cols)), shape=(self._m, n))
        A.sort_indices()
        # map (barrier row, a | v_y | own slack) -> position in A.data (CSC: column-major)
        self._A_pat = A
        pos = np.empty((K, 3), dtype=np.int64)
        for j in range(n):
            start, end = A.indptr[j], A.indptr[j + 1]
            r = A.indices[start:end]
            sel = r >= n
            pos[r[sel] - n, min(j, 2)] = np.arange(start, end)[sel]
        self._A_pos = pos
        self._P = sp.csc_matrix(np.diag([2.0 * cbf.w_a, 2.0 * cbf.w_vy] + [2.0 * W_F] * K))
        self.reset()

    def reset(self) -> None:
        self.mpc.reset()
        self._solver: osqp.OSQP | None = None
        self.filter_active_steps = 0
        #: Wall time [s] of the filter's OSQP (setup, update, solve) since construction.
        self.osqp_s = 0.0

    def __getstate__(self) -> dict[str, object]:
        state = dict(self.__dict__)
        state["_solver"] = None  # OSQP objects do not copy; set up again on first use
        return state

    @property
    def timing(self) -> dict[str, float]:
        """The last step's phase times [s] (:data:`.mpc.TIMING_KEYS` and "filter")."""
        return self.mpc.timing

    @property
    def fallbacks(self) -> int:
        return self.mpc.fallbacks

    @property
    def aeb_steps(self) -> int:
        return self.mpc.aeb_steps

    @property
    def aeb_latched(self) -> bool:
        return self.mpc.aeb_latched

    def _filter(self, prob: StepProblem, obs: Observation, u_nom: FloatArray
                ) -> tuple[bool, FloatArray, dict[str, Any], int]:
        p, c = self.params, self.cbf
        dt = p.dt
        s0 = prob.s0
        nb = obs.neighbours
        m = len(nb)
        K = self._K
        # bounds on u from the box, the step-change bounds and the one-step state bounds
        # Tightened like the MPC's QP, and such that the step-change bounds can still bring
        # v_y (a) back to 0 before the road edge (v = 0 / v_max): otherwise the re-plan with
        # u_0 pinned would be infeasible.
        bo = p.bound_backoff
        v_cap = p.v_max if prob.v_cap_k is None else float(prob.v_cap_k[0])
        dmax = np.array([p.da_max, p.dvy_max]) - bo
        lo = np.array([
            max(p.a_min, -_stop_limit(s0[2], dt, dmax[0])),
            max(-p.vy_max, -_stop_limit(s0[1] - prob.y_lo - bo, dt, dmax[1])),
        ])
        hi = np.array([
            min(p.a_max, _stop_limit(v_cap - bo - s0[2], dt, dmax[0])),
            min(p.vy_max, _stop_limit(prob.y_hi - bo - s0[1], dt, dmax[1])),
        ])
        if prob.u_prev is not None:
            lo = np.maximum(lo, prob.u_prev - dmax)
            hi = np.minimum(hi, prob.u_prev + dmax)
        t = p.tan_psi
        if np.isfinite(t):
            # the heading bound at the lowest speed the box allows after the step (so it
            # holds for every a in it, without coupling a and v_y); it wins over the
            # step-change bound
            b0 = t * max(0.0, min(s0[2], s0[2] + dt * lo[0]))
            lo[1], hi[1] = min(max(lo[1], -b0), b0), max(min(hi[1], b0), -b0)
        info: dict[str, Any] = {"cbf_h": np.full(m, np.nan), "cbf_slack": 0.0}
        if np.any(lo > hi + 1e-9):
            info["cbf_status"] = "bounds-infeasible"
            return False, u_nom, info, 0
        n = self._n
        Ax = self._A_pat.data.copy()
        Ax[self._A_pos[:, :2]] = 0.0
        Ax[self._A_pos[:, 2]] = 1.0
        l_all = np.full(self._m, -INF)
        u_all = np.full(self._m, INF)
        l_all[:2], u_all[:2] = lo, hi
        l_all[2:n] = 0.0
        front_rows = np.zeros(0, dtype=np.intp)
        if m > 0:
            half_len = 0.5 * (obs.ego_length + np.asarray(nb.length, float))
            half_wid = 0.5 * (obs.ego_width + np.asarray(nb.width, float))
            d0 = prob.pred[0] - s0[None, :2]
            v_nb = np.asarray(nb.vx, float)
            h0, A0, _, _ = barrier(d0[:, 0], d0[:, 1], s0[2], half_len, half_wid, c, v_nb)
            info["cbf_h"] = h0
            x1 = s0[0] + dt * s0[2]
            y1 = s0[1] + dt * u_nom[1]
            v1 = s0[2] + dt * u_nom[0]
            dx1 = prob.pred[1, :, 0] - x1
            dy1 = prob.pred[1, :, 1] - y1
            h1, A1, B1, dA1 = barrier(dx1, dy1, v1, half_len, half_wid, c, v_nb)
            g_a = -2.0 * dx1**2 / A1**3 * dA1 * dt
            g_vy = -2.0 * dy1 / B1**2 * dt
            rhs = (1.0 - c.kappa) * h0 - h1 + g_a * u_nom[0] + g_vy * u_nom[1]
            # keep the K nearest neighbours within range (or within their own barrier axis)
            cand = np.flatnonzero(np.abs(d0[:, 0]) <= np.maximum(c.range_x, A0))
            order = cand[np.argsort(np.hypot(d0[cand, 0], d0[cand, 1]), kind="stable")][:K]
            r = np.arange(order.size)
            # row scaling to unit gradient (bounded): conditioning for ADMM; same constraint
            sc = 1.0 / np.maximum(np.hypot(g_a[order], g_vy[order]), 1e-2)
            Ax[self._A_pos[r, 0]] = g_a[order] * sc
            Ax[self._A_pos[r, 1]] = g_vy[order] * sc
            # a row's own slack is in units of its h (scaled with the row), so the price of a
            # violation compares across neighbours; a neighbour behind gets a slack
            # REAR_SLACK times as effective: violating its barrier costs W_F / REAR_SLACK^2
            # per unit of h squared (= W_R)
            behind = d0[order, 0] < -half_len[order]
            Ax[self._A_pos[r, 2]] = sc * np.where(behind, REAR_SLACK, 1.0)
            front_rows = r[~behind]
            l_all[n + r] = rhs[order] * sc
        q = np.concatenate([[-2.0 * c.w_a * u_nom[0], -2.0 * c.w_vy * u_nom[1]],
                            np.full(self._K, W_F)])
        t_osqp = perf_counter()
        if self._solver is None:
            self._solver = osqp.OSQP()
            A = self._A_pat.copy()
            A.data = Ax
            self._solver.setup(self._P, q, A, l_all, u_all, eps_abs=1e-5, eps_rel=1e-5,
                               polishing=True, verbose=False, max_iter=p.max_iter)
        else:
            self._solver.update(q=q, l=l_all, u=u_all, Ax=Ax)
        res = self._solver.solve(raise_error=False)
        self.osqp_s += perf_counter() - t_osqp
        ok = solved(res.info)
        info["cbf_status"] = str(res.info.status)
        if not ok:
            return False, u_nom, info, int(res.info.iter)
        u = np.clip(res.x[:2], lo, hi)
        if np.isfinite(t):  # exactly within |v_y| <= tan(psi_max) min(v0, v_1)
            b1 = t * max(min(s0[2], s0[2] + dt * u[0]), 0.0)
            u[1] = min(max(u[1], -b1), b1)
        info["cbf_slack"] = float(max(np.max(res.x[2 + front_rows], initial=0.0), 0.0))
        return True, u, info, int(res.info.iter)

    def step(self, obs: Observation) -> Command:
        mpc = self.mpc
        t0 = mpc.start_timing()
        tm = mpc.timing
        prob = mpc.prepare(obs)
        mpc.last_problem = prob
        t = perf_counter()
        contact = mpc.contact(obs)
        tm["floor"] += perf_counter() - t
        res = mpc.not_run("not run (contact)") if contact else mpc.solve(prob)
        t_f = perf_counter()
        osqp_in = mpc.qp.osqp_s + self.osqp_s
        info: dict[str, Any] = {"cbf_h": np.full(len(obs.neighbours), np.nan),
                                "cbf_slack": 0.0, "cbf_active": False}
        if res.ok:
            U_nom = mpc.clip_inputs(res.U, prob.s0[2])
            ok, u_f, finfo, it = self._filter(prob, obs, U_nom[0])
            info.update(finfo)
            res = replace(res, iterations=res.iterations + it)
            if not ok:
                res = replace(res, ok=False, status="cbf-infeasible")
            elif float(np.max(np.abs(u_f - U_nom[0]))) > 1e-6:
                info["cbf_active"] = True
                self.filter_active_steps += 1
                r = mpc.qp.solve(prob.qp_inputs(u0_fix=u_f))
                res = replace(res, iterations=res.iterations + r.iterations)
                if r.ok:
                    U = r.U
                    U[0] = u_f
                    res = replace(res, U=U)  # its objective: evaluated when read
                else:
                    # the filtered u_0 has no admissible continuation: not a valid plan
                    res = replace(res, ok=False, status="cbf-replan-" + r.status)
        t_osqp = mpc.qp.osqp_s + self.osqp_s - osqp_in
        tm["osqp"] += t_osqp
        tm["filter"] = perf_counter() - t_f - t_osqp
        cmd = mpc.finish(obs, prob, res, t0)
        t = perf_counter()
        cmd.diagnostics.update(info)
        cmd.diagnostics["cbf_active_steps"] = self.filter_active_steps
        end = perf_counter()
        tm["diagnostics"] += end - t
        tm["total"] = cmd.solve_time_s = end - t0
        return cmd
