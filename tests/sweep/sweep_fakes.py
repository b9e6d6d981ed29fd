"""Fake run functions for the sweep tests: deterministic in the seed, with injectable faults.

Only the tests that need to inject a failure, a crash or a slow run use these; the others
drive the real SUMO runner. The faults are switched by ``--set fake.*`` overrides, which
are part of the run key like any other parameter:

- ``fake.sleep_s=S``      sleep S seconds (so a test can kill a sweep part-way)
- ``fake.fail_seed=K``    raise for seed K while the file ``fake.marker`` exists
- ``fake.crash_seed=K``   kill the worker process (os._exit) for seed K while the marker exists
- ``fake.hang_seed=K``    sleep 60 s for seed K (a hung run)
- ``fake.exit_seed=K``    raise SystemExit(3) for seed K
- ``fake.returns=WHAT``   return None (``none``) or a string (``text``) instead of a result
"""

from __future__ import annotations

import os
import time
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

DT = 0.1  # [s]
N_STEPS = 40


@dataclass
class FakeResult:
    summary: dict
    steps: pd.DataFrame
    neighbours: pd.DataFrame


class FakeSimulationError(RuntimeError):
    def __init__(self, msg: str, partial: FakeResult) -> None:
        super().__init__(msg)
        self.partial = partial


def _result(spec) -> FakeResult:
    rng = np.random.default_rng(
        [spec.seed, zlib.crc32(spec.scenario.encode()), zlib.crc32(spec.controller.encode())]
    )
    t = np.arange(N_STEPS) * DT
    accel = rng.normal(0.0, 0.5, N_STEPS)
    v = 30.0 + np.cumsum(accel) * DT
    x = np.cumsum(v) * DT
    y = 1.75 + 0.5 * np.sin(t)
    jerk = np.diff(accel) / DT
    ids = np.array(["hdv1", "hdv2"])
    nt = np.repeat(t, 2)
    dist = np.abs(rng.normal(20.0, 5.0, nt.size)) + 1.0
    summary = {
        "collisions": int(rng.integers(0, 3)),
        "sumo_collisions": 0,
        "min_clearance_m": float(dist.min()),
        "mean_speed_mps": float(v.mean()),
        "v_ref_mps": 30.0,
        "min_ttc_s": float(rng.uniform(1.0, 5.0)),
        "rms_jerk_mps3": float(np.sqrt(np.mean(jerk**2))),
        "solve_time_median_ms": float(time.perf_counter() % 1.0),  # wall time: not repeatable
        "solve_time_p95_ms": float(time.perf_counter() % 1.0) + 1.0,
        "fallbacks": 0,
        "steps": N_STEPS,
        "controller": spec.controller,
        "seed": spec.seed,
        "scenario": spec.scenario,
        "status": "completed",
    }
    steps = pd.DataFrame(
        {"t": t, "x": x, "y": y, "v": v, "accel": accel, "v_lat": np.cos(t) * 0.5,
         "solve_time_ms": np.full(N_STEPS, 1.0), "status": ["solved"] * N_STEPS}
    )
    neighbours = pd.DataFrame(
        {"t": nt, "id": np.tile(ids, N_STEPS), "x": np.repeat(x, 2) + dist, "y": 1.75,
         "distance_m": dist, "clearance_m": dist - 1.0, "eta": 1.0,
         "ef": rng.uniform(0.0, 3.0, nt.size), "a": 10.0, "b": 2.0, "ttc": 3.0}
    )
    return FakeResult(summary, steps, neighbours)


def fake_run(spec) -> FakeResult | str | None:
    opts = dict(spec.overrides)
    if "fake.pid_dir" in opts:  # which processes ran runs (for the tests of stopping)
        (Path(opts["fake.pid_dir"]) / str(os.getpid())).touch()
    if "fake.sleep_s" in opts:
        time.sleep(float(opts["fake.sleep_s"]))
    if opts.get("fake.hang_seed") == str(spec.seed):
        time.sleep(60.0)
    if opts.get("fake.exit_seed") == str(spec.seed):
        raise SystemExit(3)
    if opts.get("fake.returns") in ("none", "text"):
        return None if opts["fake.returns"] == "none" else "done"
    armed = "fake.marker" in opts and Path(opts["fake.marker"]).exists()
    if armed and opts.get("fake.crash_seed") == str(spec.seed):
        os._exit(3)
    if armed and opts.get("fake.fail_seed") == str(spec.seed):
        partial = _result(spec)
        partial.steps = partial.steps.iloc[:10]
        raise FakeSimulationError(f"injected failure for seed {spec.seed}", partial)
    return _result(spec)


def expected_summary(spec) -> dict:
    """What fake_run's summary is for ``spec`` (computed in this process)."""
    return _result(spec).summary
