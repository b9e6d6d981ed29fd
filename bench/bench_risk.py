"""Benchmark: RiskModel.evaluate (value + gradient + curvature) for N = 30, M = 6.

Compares the vectorised evaluation with a plain-Python loop over steps and obstacles that
computes the same maths (``oracles.risk_loop.evaluate_loop``), after asserting
that both give the same numbers. Both are timed in interleaved batches so that load from
other processes hits them alike; the reported figures are medians of per-call times.

Run: ``python bench/bench_risk.py`` (or ``make bench-risk``). ``run()`` returns the numbers
for ``bench/run_all.py``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

import numpy as np
from oracles.risk_loop import evaluate_loop

from erpf_sumo.risk import RiskModel, RiskParams

N = 30  # horizon steps (3 s at 0.1 s)
M = 6  # obstacles
DT = 0.1  # [s]


def _scenario(model: RiskModel, m: int = M, seed: int = 0):
    """An m-vehicle snapshot after 1 s of history and a wavy ego plan over the horizon.

    The first six vehicles are fixed (three lanes, ahead, alongside and behind); more are
    drawn from ``numpy.random.default_rng(seed)``.
    """
    rng = np.random.default_rng(seed)
    ids = [f"hdv{i}" for i in range(m)]
    x0 = np.array([30.0, 50.0, 20.0, 80.0, -10.0, 10.0])
    y = np.array([1.75, 5.25, 5.25, 1.75, 1.75, 8.75])
    vx = np.array([15.0, 20.0, 30.0, 15.0, 35.0, 25.0])
    extra = max(m - 6, 0)
    x0 = np.concatenate([x0, rng.uniform(-40.0, 120.0, extra)])[:m]
    y = np.concatenate([y, rng.choice([1.75, 5.25, 8.75], extra)])[:m]
    vx = np.concatenate([vx, rng.uniform(10.0, 40.0, extra)])[:m]
    ego_v = 30.0
    snap = None
    for t in np.arange(0.0, 1.0 + 1e-9, DT):
        snap = model.snapshot(
            t, ego_v * t, 1.75, ego_v, 4.8, 1.8, ids, x0 + vx * t, y, vx, np.zeros(m),
            np.full(m, 4.6), np.full(m, 1.85),
        )
    t_now = 1.0
    k = np.arange(1, N + 1)
    ego = np.stack(
        [ego_v * t_now + ego_v * DT * k, 1.75 + 1.2 * np.sin(0.2 * k) + rng.normal(0, 0.05, N)],
        axis=1,
    )
    obs = np.empty((N, m, 2))
    obs[:, :, 0] = (x0 + vx * t_now)[None, :] + vx[None, :] * DT * k[:, None]
    obs[:, :, 1] = y[None, :]
    return snap, ego, obs


def _time_per_call(fn, calls: int) -> float:
    t0 = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - t0) / calls


def run(rounds: int = 40, vec_calls: int = 200, loop_calls: int = 10) -> dict[str, float]:
    """Time both implementations; return medians in microseconds and their ratio.

    Parameters
    ----------
    rounds : int
        Interleaved measurement rounds; each round times ``vec_calls`` vectorised and
        ``loop_calls`` loop evaluations and records the mean per call of each.

    Returns
    -------
    dict with ``median_us``, ``loop_median_us``, ``ratio`` (N = 30, M = 6, the target
    case), the minima, and ``m20_median_us`` / ``m20_ratio`` for M = 20 (scaling).
    """
    res = _measure(M, rounds, vec_calls, loop_calls)
    big = _measure(20, max(rounds // 4, 3), vec_calls // 2, max(loop_calls // 3, 2))
    res["m20_median_us"] = big["median_us"]
    res["m20_loop_median_us"] = big["loop_median_us"]
    res["m20_ratio"] = big["ratio"]
    return res


def _measure(m: int, rounds: int, vec_calls: int, loop_calls: int) -> dict[str, float]:
    p = RiskParams()
    model = RiskModel(p)
    snap, ego, obs = _scenario(model, m)
    vec = model.evaluate(snap, ego, obs)
    ref = evaluate_loop(p, snap, ego, obs)
    # Same numbers, or the comparison means nothing.
    assert abs(vec.value - ref.value) <= 1e-10 * max(1.0, abs(ref.value)), (vec.value, ref.value)
    np.testing.assert_allclose(vec.grad, ref.grad, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(vec.curv, ref.curv, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(vec.per_step, ref.per_step, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(vec.per_obstacle, ref.per_obstacle, rtol=1e-9, atol=1e-12)

    def f_vec():
        return model.evaluate(snap, ego, obs)

    def f_loop():
        return evaluate_loop(p, snap, ego, obs)

    for _ in range(50):  # warm-up (workspace allocation, caches)
        f_vec()
    vec_t, loop_t = [], []
    for _ in range(rounds):
        vec_t.append(_time_per_call(f_vec, vec_calls))
        loop_t.append(_time_per_call(f_loop, loop_calls))
    med_vec = statistics.median(vec_t) * 1e6
    med_loop = statistics.median(loop_t) * 1e6
    return {
        "median_us": med_vec,
        "loop_median_us": med_loop,
        "ratio": med_loop / med_vec,
        "min_us": min(vec_t) * 1e6,
        "loop_min_us": min(loop_t) * 1e6,
        "N": N,
        "M": m,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=40)
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    args = parser.parse_args(argv)
    res = run(rounds=args.rounds)
    if args.json:
        print(json.dumps(res))
        return 0
    print(f"risk evaluate (value+grad+curv), N={N}, M={M}, ellipse + history included")
    print(f"  vectorised : median {res['median_us']:8.1f} us   (min {res['min_us']:.1f})")
    print(f"  python loop: median {res['loop_median_us']:8.1f} us   (min {res['loop_min_us']:.1f})")
    print(f"  ratio loop/vectorised: {res['ratio']:.1f}x")
    print(f"  M = 20: vectorised {res['m20_median_us']:.1f} us, loop "
          f"{res['m20_loop_median_us']:.1f} us, ratio {res['m20_ratio']:.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
