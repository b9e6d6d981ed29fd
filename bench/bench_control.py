"""Controller benchmark: control-step time and OSQP iterations per controller and traffic
density, and the SQP against SLSQP on the same nonconvex ERPF problem.

``run()`` returns ``{"controllers": {NAME: {"1"|"6"|"12": {"median_ms", "p95_ms",
"iterations_median", "osqp_ms", "step_over_osqp", "breakdown_ms", ...}}}, "flops": {...},
"meta": {...}}``: ``osqp_ms`` is the median OSQP time (update + solve) per control step,
``step_over_osqp`` the median step over it, ``breakdown_ms`` the median of each phase of
``Command.timing`` (:data:`erpf_sumo.control.mpc.TIMING_KEYS`), all three over the
``qp_steps`` steps on which a QP ran (not those the emergency brake takes after a contact:
``mpc`` drives into its leader here), ``report_ms`` the median time to read a step's
diagnostics as the runner logs them, after the step (for ``mpc`` and ``cbf`` their risk
snapshot, deferred to that read). For ``erpf`` each density also carries ``slsqp_ratio``
(SLSQP wall time / our WHOLE control step: snapshot, multi-start, SQP passes,
diagnostics), ``slsqp_ratio_sqp`` (SLSQP / our SQP passes alone, on the closed loop's own
problem from the same start, the controller's multi-start pick) and ``objective_gap``
((J_ours - J_slsqp) / |J_slsqp| on the true nonconvex objective, the worst of 4 snapshots);
``*_cold`` variants solve the same instants from U = 0 as a first step, ``*_fd`` give SLSQP
its default finite-difference gradient. ``python bench/bench_control.py`` prints a table.

Closed loop in the point-mass :class:`oracles.toyworld.ToyWorld` (3 lanes, ego in
the middle lane at 28 m/s, v_ref 30 m/s, neighbours at fixed gaps and speeds), 100 control
steps per controller; the first step (OSQP setup) is reported separately as ``setup_ms``.
``python bench/bench_control.py --scenarios`` prints the toy versions of the paper's
scenarios (collisions, clearance, speeds) for every controller instead.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np
from oracles.nlp import build_nlp, solve_slsqp
from oracles.toyworld import THREE_LANES, ToyWorld

from erpf_sumo.control import make_controller
from erpf_sumo.control.controllers import BUILTIN

CONTROLLERS = BUILTIN
DENSITIES = (1, 6, 12)
STEPS = 100
SNAPSHOTS = (15, 35, 55, 75)  # steps at which the erpf problem is also solved by SLSQP
PAPER_FLOPS = {"per_interaction": 60.7, "per_step": 350.0, "per_time_step": 5058.0}

_X = np.array([40, -25, 60, 15, -40, 90, 120, -60, 30, 75, -15, 140], dtype=float)
_Y = np.array([5.4, 5.1, 1.75, 8.75, 1.9, 8.6, 5.25, 8.75, 1.6, 5.25, 8.9, 1.75])
_V = np.array([22, 30, 25, 27, 28, 24, 20, 29, 26, 23, 31, 21], dtype=float)


def world(m: int) -> ToyWorld:
    """Ego in the middle of three lanes, ``m`` neighbours ahead, behind and alongside."""
    return ToyWorld(
        ego=[0.0, 5.25, 28.0], nb_xy=np.c_[_X[:m], _Y[:m]], nb_v=np.c_[_V[:m], np.zeros(m)],
        road=THREE_LANES, v_ref=30.0, y_ref=5.25,
    )


def _closed_loop(name: str, m: int) -> dict[str, object]:
    ctrl = make_controller(name)
    w = world(m)
    ctrl.reset()
    times, iters, passes, cpu, timing, report = [], [], [], [], [], []
    snaps = []
    collided = False
    for i in range(STEPS):
        obs = w.observe()
        if name == "erpf" and i in SNAPSHOTS:
            snaps.append(_slsqp_compare(ctrl, obs))
        c0 = time.thread_time()
        cmd = ctrl.step(obs)
        cpu.append(time.thread_time() - c0)
        times.append(cmd.solve_time_s)
        timing.append(cmd.timing)
        r0 = time.perf_counter()
        for _ in cmd.diagnostics.items():  # as the runner logs them (mpc, cbf: the snapshot)
            pass
        report.append(time.perf_counter() - r0)
        iters.append(cmd.iterations)
        passes.append(cmd.diagnostics["sqp_passes"])
        w.advance(cmd, ctrl.params.dt)
        collided = collided or w.collided()
    t = np.array(times[1:]) * 1e3
    # the steps on which a QP ran (not those the emergency brake took after a contact)
    phases = {k: 1e3 * np.array([tm.get(k, 0.0) for tm in timing[1:]]) for k in timing[-1]}
    qp = phases["osqp"] > 0.0
    osqp_ms = float(np.median(phases["osqp"][qp]))
    out: dict[str, object] = {
        "median_ms": float(np.median(t)),
        "osqp_ms": osqp_ms,
        "step_over_osqp": float(np.median(t[qp])) / osqp_ms,
        "qp_steps": int(qp.sum()),
        "breakdown_ms": {k: float(np.median(v[qp])) for k, v in phases.items()
                         if k != "total"},
        "report_ms": float(np.median(report[1:]) * 1e3),
        "p95_ms": float(np.percentile(t, 95)),
        "cpu_median_ms": float(np.median(cpu[1:]) * 1e3),
        "iterations_median": float(np.median(iters[1:])),
        "iterations_p95": float(np.percentile(iters[1:], 95)),
        "sqp_passes_mean": float(np.mean(passes[1:])),
        "setup_ms": float(times[0] * 1e3),
        "fallbacks": int(ctrl.fallbacks),
        "collided": bool(collided),
    }
    if snaps:
        # SLSQP against our whole control step (snapshot, multi-start, SQP, diagnostics)
        out["slsqp_ratio"] = float(
            np.median([s["t_slsqp_warm"] for s in snaps]) / np.median(times[1:]))
        for label, suffix in (("warm", ""), ("cold", "_cold"), ("cold_conv", "_cold_conv")):
            gaps = np.array([s[f"gap_{label}"] for s in snaps])
            out["slsqp_ratio_sqp" + suffix] = float(
                np.median([s[f"ratio_{label}"] for s in snaps]))
            out["objective_gap" + suffix] = float(gaps.max())
            out["objective_gap_median" + suffix] = float(np.median(gaps))
            out["slsqp_ms_median" + suffix] = float(
                np.median([s[f"t_slsqp_{label}"] for s in snaps]) * 1e3)
            out["sqp_ms_median" + suffix] = float(
                np.median([s[f"t_ours_{label}"] for s in snaps]) * 1e3)
            out["slsqp_iterations_median" + suffix] = float(
                np.median([s[f"slsqp_iters_{label}"] for s in snaps]))
            out["sqp_passes_median" + suffix] = float(
                np.median([s[f"passes_{label}"] for s in snaps]))
            if f"ratio_fd_{label}" in snaps[0]:
                out["slsqp_ratio_fd" + suffix] = float(
                    np.median([s[f"ratio_fd_{label}"] for s in snaps]))
                out["objective_gap_fd" + suffix] = float(
                    max(s[f"gap_fd_{label}"] for s in snaps))
    return out


def _slsqp_compare(ctrl, obs) -> dict[str, float]:
    """This step's nonconvex problem solved by our SQP and by SLSQP from the same start.

    Variants: "warm" is the problem the closed loop really solves, from the controller's
    own start (the multi-start pick around the shifted previous plan), with the default
    settings. "cold" is the same instant solved from scratch as the first step of a run
    (no previous command, so no step-change bound on u_0) from U = 0 (hold speed and lane,
    feasible), with the default settings (at most 4 SQP passes); "cold_conv" the same with
    the SQP run to convergence (20 passes, sqp_tol 1e-6), to compare solution quality. The
    comparison runs on a copy of the controller, because ``prepare`` advances the risk
    history.
    """
    import copy
    import dataclasses

    twin = copy.deepcopy(ctrl)  # the copy sets up its own OSQP object
    prob = twin.prepare(obs)
    base_params = twin.params
    out: dict[str, float] = {}
    variants = (
        ("warm", prob.U_init.copy(), prob.u_prev, base_params),
        ("cold", np.zeros_like(prob.U_init), None, base_params),
        ("cold_conv", np.zeros_like(prob.U_init), None,
         dataclasses.replace(base_params, sqp_max_passes=20, sqp_tol=1e-6)),
    )
    for label, U0, u_prev, params in variants:
        twin.params = params
        prob.U_init, prob.u_prev = U0, u_prev  # a start other than the pick: evaluated again
        twin.solve(prob)  # OSQP set up / warmed as in the running controller
        reps = []
        for _ in range(5):
            t0 = time.perf_counter()
            res = twin.solve(prob)
            reps.append(time.perf_counter() - t0)
        t_ours = float(np.median(reps))
        nlp = build_nlp(twin, prob)
        ref = solve_slsqp(nlp, U0)
        j_ours = nlp.fun(res.U.reshape(-1))
        out.update({
            f"gap_{label}": (j_ours - ref["J"]) / abs(ref["J"]),
            f"ratio_{label}": ref["time_s"] / t_ours,
            f"t_ours_{label}": t_ours, f"t_slsqp_{label}": ref["time_s"],
            f"slsqp_iters_{label}": ref["iterations"], f"passes_{label}": res.passes,
        })
        if label != "cold_conv":
            fd = solve_slsqp(nlp, U0, analytic_gradient=False)
            out[f"ratio_fd_{label}"] = fd["time_s"] / t_ours
            out[f"gap_fd_{label}"] = (j_ours - fd["J"]) / abs(fd["J"])
    twin.params = base_params
    return out


def kkt_costs() -> dict[str, float]:
    """FLOPs of one OSQP iteration and of one KKT refactorisation for the sparse QP.

    The KKT matrix [[P + sigma I, A'], [A, -I/rho]] of the default sparse QP is factored by
    SuperLU with a minimum-degree ordering of A + A' in symmetric mode (a stand-in for
    OSQP's AMD-ordered QDLDL); nnz(L) gives 2 triangular solves = 4 nnz(L) FLOPs, the
    factorisation sum_j c_j^2 (c_j = nonzeros below the diagonal of column j of L).
    """
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    from erpf_sumo.control.params import MPCParams
    from erpf_sumo.control.qp import SparseQP

    qp = SparseQP(MPCParams())
    P = qp._P_pattern.copy()
    P.data[:] = 1.0
    P = P + sp.triu(P, 1).T
    A = qp._A
    n, m = A.shape[1], A.shape[0]
    K = sp.bmat([[P + 1e-6 * sp.eye(n), A.T], [A, -10.0 * sp.eye(m)]], format="csc")
    lu = splu(K, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
              options={"SymmetricMode": True})
    L = lu.L.tocsc()
    col = np.diff(L.indptr) - 1
    nnz_l = float(L.nnz - L.shape[0])
    per_iter = 4.0 * nnz_l + 4.0 * A.nnz + 2.0 * (2 * qp._P_pattern.nnz) + 20.0 * (n + m)
    return {"n": float(n), "m": float(m), "nnz_L": nnz_l, "iteration": per_iter,
            "factorisation": float(np.sum(col.astype(float) ** 2))}


def flop_counts(m: int = 6, passes: float = 1.0, qp_iters: float = 25.0) -> dict[str, float]:
    """Analytic FLOP counts of our ERPF evaluation and control step (see docs/control.md).

    per_interaction: one (horizon step, neighbour) pair of the ``erpf`` cost with its
    gradient and Gauss-Newton curvature, counted operation by operation from
    ``erpf_sumo.risk.model`` (+, -, *, /, compare, sqrt, exp each one FLOP).
    per_step: one horizon step: m interactions, their sums, and the QP data of that step.
    per_time_step: one control step: multi-start ranking (9 candidates x 10 strided steps),
    ``passes`` SQP passes (risk at the linearisation point and at the line-search point, the
    KKT refactorisation after the P update, ``qp_iters`` OSQP iterations in total).
    """
    rpf = 4 + 2 + 1 + 2 + 2 + 2 + 2  # scaled distance, phi and its two derivatives
    hist = 4 + 3 + 2 + 2 + 1 + 3 + 2 + 4 + 7  # sigmoid eta, its derivatives, chain rule
    geo = 2 + 2 + 1 + 2 + 1 + 6  # unit direction, gradient, PSD curvature
    ell = 2 + 5 + 4 + 1 + 1 + 2 + 1 + 4 + 2 + 1 + 7  # ERF, exp risk, gradient, GN curvature
    per_int = 2 + rpf + hist + geo + ell + 6  # offsets dx, dy and the 6 sums over obstacles
    N = 30
    qp_step = 4 + 6 + 8  # gamma*curv (4), linear term q = gamma (g - C p) (6), plan update
    per_step = m * per_int + qp_step
    k = kkt_costs()
    multi = 9 * 10 * (m * per_int)
    per_time = (multi + passes * (2 * N * per_step + k["factorisation"])
                + qp_iters * k["iteration"])
    risk_only = multi + passes * 2 * N * m * per_int
    return {"per_interaction": float(per_int), "per_step": float(per_step),
            "per_time_step": float(per_time), "per_time_step_risk_only": float(risk_only),
            "kkt_nnz_L": k["nnz_L"],
            "osqp_iteration": k["iteration"], "kkt_factorisation": k["factorisation"]}


def run() -> dict[str, object]:
    res: dict[str, dict[str, dict[str, object]]] = {}
    for name in CONTROLLERS:
        res[name] = {}
        for m in DENSITIES:
            res[name][str(m)] = _closed_loop(name, m)
    e6 = res["erpf"]["6"]
    flops = flop_counts(6, float(e6["sqp_passes_mean"]), float(e6["iterations_median"]))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return {
        "controllers": res,
        "flops": {"ours": flops, "paper": PAPER_FLOPS},
        "meta": {"steps": STEPS, "snapshots": list(SNAPSHOTS), "loadavg_1min": load,
                 "cpu_count": os.cpu_count()},
    }


def _table(doc: dict[str, object]) -> str:
    lines = []
    hdr = (f"{'controller':<11} {'nb':>3} {'median ms':>10} {'p95 ms':>8} {'cpu ms':>7} "
           f"{'OSQP ms':>8} {'x OSQP':>6} "
           f"{'OSQP it':>8} {'passes':>6} {'fallb':>5} {'coll':>4} {'SLSQP x':>8} "
           f"{'x step':>7} {'J gap':>9} {'FD x':>6} {'cold x':>7} {'cold gap':>9}")
    lines.append(hdr)
    lines.append("-" * len(hdr))

    def fmt(r, key, spec):
        return format(r[key], spec) if key in r else ""

    for name, per in doc["controllers"].items():
        for m, r in per.items():
            lines.append(
                f"{name:<11} {m:>3} {r['median_ms']:>10.3f} {r['p95_ms']:>8.3f} "
                f"{r['cpu_median_ms']:>7.3f} {r['osqp_ms']:>8.3f} {r['step_over_osqp']:>6.2f} "
                f"{r['iterations_median']:>8.0f} "
                f"{r['sqp_passes_mean']:>6.2f} {r['fallbacks']:>5d} {int(r['collided']):>4d} "
                f"{fmt(r, 'slsqp_ratio_sqp', '.0f'):>8} {fmt(r, 'slsqp_ratio', '.0f'):>7} "
                f"{fmt(r, 'objective_gap', '+.1e'):>9} {fmt(r, 'slsqp_ratio_fd', '.0f'):>6} "
                f"{fmt(r, 'slsqp_ratio_sqp_cold', '.0f'):>7} "
                f"{fmt(r, 'objective_gap_cold', '+.1e'):>9}"
            )
    lines.append(
        "SLSQP x: SLSQP (analytic gradient) time / our SQP time on the closed loop's own problem "
        "from the same start (median of 4 snapshots); x step: the same against our whole "
        "control step; J gap: (J_ours - J_slsqp)/|J_slsqp|, worst snapshot; FD x: SLSQP with "
        "its default finite-difference gradient; cold: first step of a run from U = 0")
    lines.append("x OSQP: median step / median OSQP time (update + solve) per step")
    lines.append("")
    keys = list(next(iter(next(iter(doc["controllers"].values())).values()))["breakdown_ms"])
    keys += ["filter"]
    lines.append("median ms per phase: " + f"{'controller':<11} {'nb':>3} "
                 + " ".join(f"{k[:11]:>11}" for k in keys))
    for name, per in doc["controllers"].items():
        for m, r in per.items():
            b = r["breakdown_ms"]
            lines.append(" " * 21 + f"{name:<11} {m:>3} " + " ".join(
                f"{b[k]:>11.3f}" if k in b else f"{'':>11}" for k in keys))
    f = doc["flops"]
    lines.append("")
    lines.append(f"{'FLOPs':<16} {'ours (erpf, 6 nb)':>18} {'paper':>8}")
    for k, label in (("per_interaction", "per interaction"), ("per_step", "per step"),
                     ("per_time_step", "per time step")):
        lines.append(f"{label:<16} {f['ours'][k]:>18,.0f} {f['paper'][k]:>8,.1f}")
    lines.append(f"{'  risk terms only':<16} {f['ours']['per_time_step_risk_only']:>18,.0f}")
    lines.append(f"(OSQP: nnz(L) = {f['ours']['kkt_nnz_L']:,.0f}, "
                 f"{f['ours']['osqp_iteration']:,.0f} FLOPs/iteration, "
                 f"{f['ours']['kkt_factorisation']:,.0f} per refactorisation)")
    meta = doc["meta"]
    lines.append("")
    lines.append(f"load average {meta['loadavg_1min']:.2f} on {meta['cpu_count']} CPUs; "
                 f"{meta['steps']} steps per run")
    return "\n".join(lines)


#: Point-mass versions of the paper's scenarios (ego first; neighbours at constant speed).
TOY_SCENARIOS = {
    "lead50": dict(ego=[0, 1.75, 30.0], nb_xy=[[50, 1.75]], nb_v=[[12, 0]], y_ref=1.75,
                   v_ref=30.0),
    "s1_keep": dict(ego=[0, 1.75, 30.0], nb_xy=[[50, 1.75], [40, 5.25]],
                    nb_v=[[12, 0], [20, 0]], y_ref=1.75, v_ref=30.0),
    "s1_lc": dict(ego=[0, 1.75, 30.0], nb_xy=[[50, 1.75], [40, 5.25]],
                  nb_v=[[12, 0], [20, 0]], y_ref=5.25, v_ref=30.0),
    "s3": dict(ego=[0, 1.75, 35.0], nb_xy=[[50, 1.75], [80, 1.75], [40, 5.25], [100, 5.25]],
               nb_v=[[15, 0], [15, 0], [30, 0], [15, 0]], y_ref=1.75, v_ref=35.0),
    "s4": dict(ego=[5, 1.75, 45.0], nb_xy=[[55, 1.75], [45, 5.25], [85, 1.75]],
               nb_v=[[15, 0], [30, 0], [15, 0]], y_ref=1.75, v_ref=45.0),
}


def toy_scenarios(steps: int = 120) -> list[dict[str, object]]:
    """Every controller on every :data:`TOY_SCENARIOS` entry for ``steps`` control steps."""
    from oracles.toyworld import run_closed_loop

    rows = []
    for sname, kw in TOY_SCENARIOS.items():
        for name in CONTROLLERS:
            r = run_closed_loop(make_controller(name), ToyWorld(**kw), steps)
            tr = r["traj"]
            rows.append({
                "scenario": sname, "controller": name, "collided": bool(r["collided"]),
                "min_clearance_m": float(r["min_clearance"]), "v_mean": float(tr[:, 2].mean()),
                "v_min": float(tr[:, 2].min()), "y_max": float(tr[:, 1].max()),
                "fallbacks": sum(c.is_fallback for c in r["commands"]),
            })
    return rows


if __name__ == "__main__":
    if "--scenarios" in sys.argv[1:]:
        print(f"{'scenario':<9} {'controller':<11} {'collided':>8} {'min clear m':>11} "
              f"{'v mean':>7} {'v min':>6} {'y max':>6} {'fallb':>5}")
        for r in toy_scenarios():
            print(f"{r['scenario']:<9} {r['controller']:<11} {int(r['collided']):>8} "
                  f"{r['min_clearance_m']:>11.2f} {r['v_mean']:>7.1f} {r['v_min']:>6.1f} "
                  f"{r['y_max']:>6.2f} {r['fallbacks']:>5d}")
        sys.exit(0)
    doc = run()
    print(_table(doc))
    sys.exit(0)
