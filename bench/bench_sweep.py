"""Sweep throughput with the real SUMO runner, and where a run's time goes.

``run()`` (what ``bench/run_all.py`` collects) measures

- ``paper_matrix``: the paper matrix (every paper scenario x the five planners ``mpc``,
  ``rpf``, ``cbf``, ``erpf-basic``, ``erpf`` x 20 seeds = 500 runs), timed on a subset of
  ``SUBSET_SEEDS`` seeds into a fresh store with 1 and with 2 local workers, as a user sees
  it (worker start-up and every store write included): ``runs_per_s``,
  ``runs_per_s_per_worker`` and the full matrix's wall time estimated from the 2-worker rate;
- ``default_matrix``: the same with every registered controller (``sumo``, SUMO's own
  driver, included), 2 workers, one seed;
- ``overhead_ms``: one run's parts in ms of CPU time (``time.thread_time``, so other jobs on
  the machine do not inflate them), averaged over one seed of the paper matrix run one after
  the other in this process, as a pool worker runs them: controller construction, SUMO
  start, the insertion wait, taking over the ego (its road frame), the control loop (the
  controller's step, ``simulationStep``, sensing, the rest), the tables, the Parquet
  encoding, the store's write, SUMO's close; and a worker's start-up (its imports, once per
  worker: workers live for the whole sweep) measured in a fresh process.

``python bench/bench_sweep.py --full`` also runs the whole paper matrix on 2 workers and
reports its measured wall time.

Usage: ``python bench/bench_sweep.py [--full] [--seeds N] [--dask]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

SUBSET_SEEDS = 2
MATRIX_SEEDS = 20
PAPER_CONTROLLERS = ("mpc", "rpf", "cbf", "erpf-basic", "erpf")
GOAL_S = 60.0  # [s] the paper matrix on 2 workers


def _matrix(seeds: int, controllers: Any = PAPER_CONTROLLERS) -> list:
    from erpf_sumo.scenarios import PAPER_SCENARIOS
    from erpf_sumo.sweep.spec import build_matrix

    return build_matrix(list(PAPER_SCENARIOS), list(controllers), range(seeds))


def _timed(specs: list, workers: int | None = None, scheduler: Any = None) -> dict:
    from erpf_sumo.sweep.engine import run_sweep

    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        t0 = time.perf_counter()
        res = run_sweep(specs, Path(tmp), workers=workers, scheduler=scheduler, progress=False)
        wall = time.perf_counter() - t0
    if res.failed:
        raise RuntimeError(f"{res.failed} runs failed in the bench, e.g. {res.failed_keys[:3]}")
    out = {"runs": res.executed, "wall_s": round(wall, 2),
           "runs_per_s": round(res.executed / wall, 3)}
    if workers:
        out["runs_per_s_per_worker"] = round(res.executed / wall / workers, 3)
    return out


# ---------------------------------------------------------------------- a run's parts
class _Parts:
    """CPU seconds (this thread) spent inside wrapped callables, by name."""

    def __init__(self) -> None:
        self.cpu: dict[str, float] = defaultdict(float)
        self._undo: list[tuple[Any, str, Any]] = []

    def wrap(self, owner: Any, attr: str, name: str) -> None:
        fn = getattr(owner, attr)
        cpu = self.cpu

        def timed(*args: Any, **kwargs: Any) -> Any:
            t = time.thread_time()
            try:
                return fn(*args, **kwargs)
            finally:
                cpu[name] += time.thread_time() - t

        self._keep(owner, attr)
        setattr(owner, attr, timed)

    def wrap_result(self, owner: Any, attr: str, method: str, name: str) -> None:
        """Time ``method`` of every object that ``owner.attr(...)`` returns."""
        fn = getattr(owner, attr)

        def make(*args: Any, **kwargs: Any) -> Any:
            obj = fn(*args, **kwargs)
            self.wrap(obj, method, name)
            return obj

        self._keep(owner, attr)
        setattr(owner, attr, make)

    def _keep(self, owner: Any, attr: str) -> None:
        # a class keeps its own descriptor (a classmethod stays one); an instance or a
        # module its attribute
        raw = vars(owner).get(attr) if isinstance(owner, type) else getattr(owner, attr)
        self._undo.append((owner, attr, raw))

    def restore(self) -> None:
        for owner, attr, fn in reversed(self._undo):
            setattr(owner, attr, fn)
        self._undo.clear()


def _worker_start_ms() -> float:
    """CPU ms a fresh process spends importing what a sweep worker imports."""
    code = ("import time; t = time.process_time(); import libsumo, pyarrow.parquet, "
            "erpf_sumo.sweep.execute, erpf_sumo.sim.runner, erpf_sumo.control, "
            "erpf_sumo.scenarios; print(time.process_time() - t)")
    samples = []
    for _ in range(3):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True)
        samples.append(float(out.stdout.strip()) * 1e3)
    return sorted(samples)[1]


def overhead_parts(seeds: int = 1) -> dict:
    """A run's parts in CPU ms (see the module docstring), averaged over the runs of
    ``seeds`` seeds of the paper matrix made one after the other in this process."""
    import libsumo

    from erpf_sumo.control import base as control_base
    from erpf_sumo.sim import coupling, runner
    from erpf_sumo.sweep import execute
    from erpf_sumo.sweep.store import ResultStore

    specs = _matrix(seeds)
    execute.execute_run(specs[0])  # imports and first-use caches, as in a started worker
    p = _Parts()
    run = runner._Run
    p.wrap(run, "__init__", "set_up")
    p.wrap(control_base, "make_controller", "controller_construction")
    p.wrap_result(control_base, "make_controller", "step", "controller_step")
    p.wrap(libsumo, "start", "sumo_start")
    p.wrap(libsumo, "close", "sumo_close")
    p.wrap(runner, "randomised_route_files", "randomised_routes")
    p.wrap(runner, "step_until_departed", "insertion_wait")
    p.wrap(coupling.EgoCoupling, "attach", "ego_attach")
    p.wrap(run, "control", "loop_control")
    p.wrap(run, "advance", "loop_advance")
    p.wrap(libsumo, "simulationStep", "sumo_step")
    p.wrap(coupling.EgoCoupling, "sense", "sensing")
    p.wrap(run, "result", "result")
    p.wrap(runner.RunLogs, "tables", "tables")
    p.wrap(execute, "_encode_table", "parquet_encode")
    p.wrap(execute, "execute_run", "run_total")
    cpu = p.cpu
    try:
        with tempfile.TemporaryDirectory(prefix="bench_sweep_parts_") as tmp:
            store = ResultStore(tmp).open()
            p.wrap(store, "write", "store_write")
            wall0 = time.perf_counter()
            for spec in specs:
                outcome = execute.execute_run(spec)
                if not outcome.ok:
                    raise RuntimeError(f"{spec.key}: {outcome.row['error']}")
                store.write(outcome)
            wall = time.perf_counter() - wall0
    finally:
        p.restore()
    n = len(specs)

    def ms(name: str) -> float:
        return round(cpu[name] / n * 1e3, 1)

    loop = ms("loop_control") + ms("loop_advance")
    loop_rest = loop - ms("controller_step") - ms("sumo_step") - ms("sensing")
    overhead = {
        "controller_construction": ms("controller_construction"),
        "sumo_start": ms("sumo_start"),
        "randomised_routes": ms("randomised_routes"),
        "insertion_wait": ms("insertion_wait"),
        "ego_attach": ms("ego_attach"),
        "set_up_rest": round(ms("set_up") - ms("controller_construction"), 1),
        "result": ms("result"),
        "parquet_encode": ms("parquet_encode"),
        "store_write": ms("store_write"),
        "sumo_close": ms("sumo_close"),
    }
    per_run = round(cpu["run_total"] / n * 1e3 + ms("store_write"), 1)
    return {
        "runs": n,
        "run_cpu_ms": per_run,
        "run_wall_ms": round(wall / n * 1e3, 1),
        "loop": {"controller_step": ms("controller_step"), "sumo_step": ms("sumo_step"),
                 "sensing": ms("sensing"), "rest": round(loop_rest, 1)},
        "overhead": overhead,
        "overhead_total": round(sum(overhead.values()), 1),
        "worker_start_once": round(_worker_start_ms(), 1),
    }


def run(seeds: int = SUBSET_SEEDS, full: bool = False, dask: bool = False) -> dict:
    """Measure; returns a JSON-able dict (see module docstring)."""
    from erpf_sumo.control import available

    subset = _matrix(seeds)
    n_paper = len(_matrix(MATRIX_SEEDS))
    out: dict = {"cores": os.cpu_count(), "goal_paper_matrix_s_2_workers": GOAL_S}
    one = _timed(subset, workers=1)
    two = _timed(subset, workers=2)
    out["paper_matrix"] = {
        "controllers": list(PAPER_CONTROLLERS), "runs": n_paper,
        "subset": f"{len(subset)} runs: every paper scenario x 5 planners x {seeds} seeds",
        "workers_1": one, "workers_2": two,
        "speedup_2_vs_1": round(two["runs_per_s"] / one["runs_per_s"], 2),
        "runs_per_s_per_worker": two["runs_per_s_per_worker"],
        "estimated_s_2_workers": round(n_paper / two["runs_per_s"], 1),
    }
    default = _matrix(1, available())
    n_default = len(_matrix(MATRIX_SEEDS, available()))
    d2 = _timed(default, workers=2)
    out["default_matrix"] = {
        "controllers": list(available()), "runs": n_default,
        "subset": f"{len(default)} runs: every paper scenario x every controller x 1 seed",
        "workers_2": d2, "runs_per_s_per_worker": d2["runs_per_s_per_worker"],
        "estimated_s_2_workers": round(n_default / d2["runs_per_s"], 1),
    }
    parts = overhead_parts()
    out["overhead_ms"] = parts
    # what the paper matrix would take on 2 idle cores from CPU time alone
    out["paper_matrix"]["cpu_bound_s_2_workers"] = round(n_paper * parts["run_cpu_ms"] / 2e3, 1)
    if dask:
        from distributed import LocalCluster

        with LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                          dashboard_address=None, silence_logs=40) as cluster:
            out["dask_localcluster_2_workers"] = _timed(subset, scheduler=cluster.scheduler_address)
    if full:
        out["paper_matrix"]["measured"] = _timed(_matrix(MATRIX_SEEDS), workers=2)
    return out


def _table(result: dict) -> str:
    """A readable summary for ``bench/run_all.py``."""
    pm, dm, oh = result["paper_matrix"], result["default_matrix"], result["overhead_ms"]
    lines = [
        f"  paper matrix ({pm['runs']} runs): {pm['workers_2']['runs_per_s']} runs/s on 2 "
        f"workers ({pm['runs_per_s_per_worker']} per worker, {pm['speedup_2_vs_1']}x of 1); "
        f"estimated {pm['estimated_s_2_workers']} s (CPU-bound on idle cores: "
        f"{pm['cpu_bound_s_2_workers']} s; goal {result['goal_paper_matrix_s_2_workers']} s)",
        f"  default matrix with sumo ({dm['runs']} runs): {dm['runs_per_s_per_worker']} runs/s "
        f"per worker, estimated {dm['estimated_s_2_workers']} s",
        f"  one run: {oh['run_cpu_ms']} CPU ms ({oh['run_wall_ms']} ms wall); control loop "
        + ", ".join(f"{k} {v}" for k, v in oh["loop"].items()),
        f"  per-run overhead {oh['overhead_total']} ms: "
        + ", ".join(f"{k} {v}" for k, v in oh["overhead"].items()),
        f"  worker start-up (imports, once per worker): {oh['worker_start_once']} ms",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="also time the whole paper matrix")
    ap.add_argument("--seeds", type=int, default=SUBSET_SEEDS, help="seeds in the subset")
    ap.add_argument("--dask", action="store_true", help="also time a 2-worker LocalCluster")
    ap.add_argument("--parts-only", action="store_true",
                    help="only the per-run parts (overhead_ms)")
    args = ap.parse_args(argv)
    if args.parts_only:
        print(json.dumps(overhead_parts(), indent=2))
        return 0
    res = run(args.seeds, args.full, args.dask)
    print(json.dumps(res, indent=2))
    print(_table(res), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
