"""Sweep throughput with the real SUMO runner: runs/s with 1 and 2 local workers.

``run()`` (what ``bench/run_all.py`` collects) times a subset of the default matrix, every
paper scenario x every controller x ``SUBSET_SEEDS`` seeds, into a fresh temporary store,
once with 1 worker and once with 2, and scales the 2-worker rate to the default matrix
(every paper scenario x every controller x 20 seeds) for an estimate of ``make sweep``.
``python bench/bench_sweep.py --full`` also runs the whole default matrix and reports its
measured wall time. Wall times include worker start-up (process spawn and imports) and
the writes to the store, as a user sees them.

Usage: ``python bench/bench_sweep.py [--full] [--seeds N] [--dask]``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

SUBSET_SEEDS = 2
DEFAULT_SEEDS = 20


def _matrix(seeds: int):
    from erpf_sumo.control import available
    from erpf_sumo.scenarios import PAPER_SCENARIOS
    from erpf_sumo.sweep.spec import build_matrix

    return build_matrix(list(PAPER_SCENARIOS), available(), range(seeds))


def _timed(specs, workers: int | None = None, scheduler=None) -> dict:
    from erpf_sumo.sweep.engine import run_sweep

    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        t0 = time.perf_counter()
        res = run_sweep(specs, Path(tmp), workers=workers, scheduler=scheduler, progress=False)
        wall = time.perf_counter() - t0
    if res.failed:
        raise RuntimeError(f"{res.failed} runs failed in the bench, e.g. {res.failed_keys[:3]}")
    return {"runs": res.executed, "wall_s": round(wall, 2),
            "runs_per_s": round(res.executed / wall, 3)}


def run(seeds: int = SUBSET_SEEDS, full: bool = False, dask: bool = False) -> dict:
    """Measure; returns a JSON-able dict (see module docstring)."""
    subset = _matrix(seeds)
    out: dict = {
        "cores": os.cpu_count(),
        "subset": f"{len(subset)} runs: every paper scenario x every controller x {seeds} seeds",
    }
    one = _timed(subset, workers=1)
    two = _timed(subset, workers=2)
    out["workers_1"] = one
    out["workers_2"] = two
    out["speedup_2_vs_1"] = round(two["runs_per_s"] / one["runs_per_s"], 2)
    n_default = len(_matrix(DEFAULT_SEEDS))
    out["default_matrix_runs"] = n_default
    out["default_matrix_estimated_s_2_workers"] = round(n_default / two["runs_per_s"], 1)
    if dask:
        from distributed import LocalCluster

        with LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                          dashboard_address=None, silence_logs=40) as cluster:
            out["dask_localcluster_2_workers"] = _timed(subset, scheduler=cluster.scheduler_address)
    if full:
        out["default_matrix_measured"] = _timed(_matrix(DEFAULT_SEEDS), workers=os.cpu_count())
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="also time the whole default matrix")
    ap.add_argument("--seeds", type=int, default=SUBSET_SEEDS, help="seeds in the subset")
    ap.add_argument("--dask", action="store_true", help="also time a 2-worker LocalCluster")
    args = ap.parse_args(argv)
    print(json.dumps(run(args.seeds, args.full, args.dask), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
