"""The exact nonconvex step problem as a dense NLP, for a reference solver (SLSQP).

``min_U J(U) = 1/2 U'HU + g'U + c + gamma * V(S(U))`` subject to the same linear
constraints as the QP (input box, step-change bounds, road edges and speed bounds on
s_1..s_N, the heading bound). Used by the benchmark and the tests to check the SQP against
``scipy.optimize.minimize(method="SLSQP")`` on the same problem from the same start.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from erpf_sumo.control.model import NU, NX, condensed_cost, stacked

FloatArray = NDArray[np.float64]


@dataclass
class StepNLP:
    """Dense form of one control step's problem (see the module docstring)."""

    H: FloatArray
    g: FloatArray
    c: float
    calA: FloatArray
    calB: FloatArray
    G: FloatArray  # (r, 2N): G U >= h
    h: FloatArray
    lb: FloatArray
    ub: FloatArray
    ctrl: Any
    prob: Any

    def fun(self, u: FloatArray) -> float:
        return float(self.fun_grad(u)[0])

    def fun_grad(self, u: FloatArray) -> tuple[float, FloatArray]:
        ctrl, prob = self.ctrl, self.prob
        p = ctrl.params
        j = 0.5 * u @ self.H @ u + self.g @ u + self.c
        gr = self.H @ u + self.g
        if ctrl.risk_in_cost and prob.pred.shape[1] > 0:
            S = (self.calA @ prob.s0 + self.calB @ u).reshape(-1, NX)
            ev = ctrl.risk.evaluate(prob.snap, S[1:, :2], prob.pred[1:])
            j += p.gamma * float(ev.value)
            gS = np.zeros((p.N + 1, NX))
            gS[1:, :2] = ev.grad
            gr = gr + p.gamma * (self.calB.T @ gS.reshape(-1))
        return float(j), gr


def build_nlp(ctrl: Any, prob: Any) -> StepNLP:
    """Dense NLP of controller ``ctrl`` (a :class:`.mpc.RiskMPC`) on step problem ``prob``."""
    p = ctrl.params
    N = p.N
    H, g, c = condensed_cost(p, prob.s0, prob.s_ref, prob.u_prev)
    calA, calB = stacked(N, p.dt)
    n = NU * N
    D = np.eye(n) - np.eye(n, k=-NU)
    dmax = np.tile([p.da_max, p.dvy_max], N)
    off = np.zeros(n)
    if prob.u_prev is None:
        D, dmax, off = D[NU:], dmax[NU:], off[NU:]
    else:
        off[:NU] = -prob.u_prev
    y_rows = NX * np.arange(1, N + 1) + 1
    v_rows = NX * np.arange(1, N + 1) + 2
    By, y0 = calB[y_rows], calA[y_rows] @ prob.s0
    Bv, v0 = calB[v_rows], calA[v_rows] @ prob.s0
    # all as G U >= h
    G = [D, -D, By, -By, Bv, -Bv]
    h = [-dmax - off, -dmax + off, prob.y_lo - y0, -(prob.y_hi - y0), -v0, -(p.v_max - v0)]
    t = p.tan_psi
    if np.isfinite(t):  # heading bound: tan(psi_max) v_j -+ v_y,k >= 0, j = k, k + 1
        Evy = np.zeros((N, n))
        Evy[np.arange(N), NU * np.arange(N) + 1] = 1.0
        for Vj in (np.vstack([np.zeros((1, n)), Bv[:-1]]), Bv):
            G += [t * Vj - Evy, t * Vj + Evy]
            h += [np.full(N, -t * float(prob.s0[2]))] * 2
    G = np.vstack(G)
    h = np.concatenate(h)
    lb = np.tile([p.a_min, -p.vy_max], N)
    ub = np.tile([p.a_max, p.vy_max], N)
    return StepNLP(H, g, c, calA, calB, G, h, lb, ub, ctrl, prob)


def solve_slsqp(nlp: StepNLP, U0: FloatArray, maxiter: int = 200, ftol: float = 1e-4,
                analytic_gradient: bool = True) -> dict[str, Any]:
    """SLSQP from ``U0`` (N, 2); returns U, J, time, iterations.

    ``analytic_gradient`` False leaves the gradient to SLSQP's default finite differences.
    ``ftol`` is SLSQP's absolute objective-change stopping test (J is O(10^2..10^3) here).
    """
    t0 = time.perf_counter()
    fun = nlp.fun_grad if analytic_gradient else nlp.fun
    res = minimize(
        fun, np.clip(U0.reshape(-1), nlp.lb, nlp.ub), jac=analytic_gradient, method="SLSQP",
        bounds=list(zip(nlp.lb, nlp.ub, strict=True)),
        constraints=[{"type": "ineq", "fun": lambda u: nlp.G @ u - nlp.h,
                      "jac": lambda u: nlp.G}],
        options={"maxiter": maxiter, "ftol": ftol},
    )
    dt = time.perf_counter() - t0
    return {"U": res.x.reshape(-1, NU), "J": float(res.fun), "time_s": dt,
            "iterations": int(res.nit), "success": bool(res.success), "message": res.message}
