"""A run in a long-lived sweep worker equals the same run in a fresh process.

A local sweep's worker process runs many runs one after the other (SUMO closed and started
again for each, imports done once). Here one worker runs ``highway3`` (three lanes, its own
net) and then two seeds of ``uncertain_hdvs`` (two lanes, another net, randomised initial
layout and random HDV accelerations from the seed); the same two runs are then made each in
a fresh process (``max_tasks_per_child=1``). Summaries and logs must agree to 1e-9, and the
two seeds must differ: SUMO's seed, the randomised route files and the HDV generator are
applied per run, not left over from the run before.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pandas as pd
import pytest

from erpf_sumo.scenarios import resolve_config
from erpf_sumo.sim.scenario import read_scenario
from erpf_sumo.sweep.engine import run_sweep
from erpf_sumo.sweep.execute import run_real
from erpf_sumo.sweep.spec import RunSpec, build_matrix
from erpf_sumo.sweep.store import is_timing_column

pytestmark = pytest.mark.sumo

TOL = 1e-9
FIRST = build_matrix(["highway3"], ["mpc"], [1])
REUSED = build_matrix(["uncertain_hdvs"], ["mpc"], [3, 4])
KEYS = ("run_key", "scenario", "controller", "seed", "param_hash", "overrides")

_RUNS_IN_PROCESS = [0]


def run_in_worker(spec: RunSpec):
    """The SUMO runner, with the worker's pid and how many runs it made before this one."""
    result = run_real(spec)
    result.summary["worker_pid"] = os.getpid()
    result.summary["runs_before"] = _RUNS_IN_PROCESS[0]
    _RUNS_IN_PROCESS[0] += 1
    return result


@pytest.fixture(scope="module")
def stores(tmp_path_factory):
    long_lived = tmp_path_factory.mktemp("long_lived")
    fresh = tmp_path_factory.mktemp("fresh")
    a = run_sweep(FIRST + REUSED, long_lived, workers=1, run_fn=run_in_worker, progress=False)
    b = run_sweep(REUSED, fresh, workers=1, max_tasks_per_child=1, run_fn=run_in_worker,
                  progress=False)
    assert (a.done, a.failed, b.done, b.failed) == (3, 0, 2, 0)
    return (pd.read_parquet(long_lived / "runs").set_index("run_key"),
            pd.read_parquet(fresh / "runs").set_index("run_key"), long_lived, fresh)


def test_the_runs_were_made_where_the_test_says(stores) -> None:
    long_runs, fresh_runs, _, _ = stores
    first = long_runs.loc[FIRST[0].key]
    assert first["runs_before"] == 0
    for spec in REUSED:  # after highway3, in the same process
        assert long_runs.loc[spec.key, "worker_pid"] == first["worker_pid"]
        assert long_runs.loc[spec.key, "runs_before"] >= 1
        assert fresh_runs.loc[spec.key, "runs_before"] == 0
    assert fresh_runs["worker_pid"].nunique() == 2
    nets = {read_scenario(resolve_config(s.scenario)).net_file.name for s in FIRST + REUSED}
    assert nets == {"road3.net.xml", "road2.net.xml"}  # the second run loads another net


def test_summary_of_a_reused_worker_equals_a_fresh_process(stores) -> None:
    long_runs, fresh_runs, _, _ = stores
    skip = {"worker_pid", "runs_before", "code", "error", "traceback", "logs"}
    for spec in REUSED:
        a, b = long_runs.loc[spec.key], fresh_runs.loc[spec.key]
        compared = 0
        for col in fresh_runs.columns:
            if col in skip or is_timing_column(col):
                continue
            va, vb = a[col], b[col]
            if isinstance(vb, (float, np.floating)) and not math.isnan(vb):
                assert va == pytest.approx(vb, abs=TOL, rel=0), (spec.key, col)
            elif pd.isna(vb):
                assert pd.isna(va), (spec.key, col)
            else:
                assert va == vb, (spec.key, col)
            compared += 1
        assert compared > 40
        assert a["status"] == "completed" and a["init_layout"] == "randomised"


def _log(store, kind: str, spec: RunSpec) -> pd.DataFrame:
    df = pd.read_parquet(store / kind / f"{spec.key}.parquet")
    return df.drop(columns=[c for c in df.columns if is_timing_column(c) or c in KEYS])


@pytest.mark.parametrize("kind", ["steps", "neighbours"])
def test_logs_of_a_reused_worker_equal_a_fresh_process(stores, kind) -> None:
    _, _, long_lived, fresh = stores
    for spec in REUSED:
        a, b = _log(long_lived, kind, spec), _log(fresh, kind, spec)
        assert len(a) == len(b) > 100
        pd.testing.assert_frame_equal(a, b, check_exact=False, atol=TOL, rtol=0)


def test_the_seed_is_applied_per_run(stores) -> None:
    long_runs, _, long_lived, _ = stores
    s3, s4 = (long_runs.loc[s.key] for s in REUSED)
    assert s3["hdv_accel_episodes"] != s4["hdv_accel_episodes"] or \
        s3["mean_speed_mps"] != s4["mean_speed_mps"]
    # the randomised initial layout: the HDVs start at other places for the other seed
    n3, n4 = (_log(long_lived, "neighbours", s) for s in REUSED)
    first3 = n3[n3["step"] == 0].set_index("id")["x"]
    first4 = n4[n4["step"] == 0].set_index("id")["x"]
    common = first3.index.intersection(first4.index)
    assert len(common) >= 2
    assert np.abs(first3[common] - first4[common]).max() > 0.1  # [m]
