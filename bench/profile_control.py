"""Step time against OSQP time per controller, for any checkout (before / after a change).

``python bench/profile_control.py erpf,mpc 6 [--cpu] [--prof]`` steps each controller 100
times in :func:`bench_control.world` (``6`` neighbours) and prints, over the steps on which
a QP ran (the first step, OSQP's set-up, dropped), the median step time, the median OSQP
time (``qp._Base._solve`` timed from outside: update + solve, so it also works on code
without ``Command.timing``) and their ratio. ``--cpu`` times with the thread's CPU clock
instead of the wall clock (steadier on a shared machine); ``--prof`` adds a cProfile of 100
steps per controller, sorted by own time. Run it from the checkout's root with that
checkout on ``PYTHONPATH``; two checkouts run alternately give a before / after.
"""

from __future__ import annotations

import cProfile
import pstats
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_control import world  # noqa: E402

from erpf_sumo.control import make_controller  # noqa: E402
from erpf_sumo.control import qp as qp_module  # noqa: E402


def measure(name: str, m: int, clock) -> tuple[float, float, int]:
    """(median step [ms], median OSQP [ms], steps with a QP) of ``name`` in ``world(m)``."""
    orig = qp_module._Base._solve
    acc = [0.0]

    def timed(self, *args, **kwargs):
        t0 = clock()
        try:
            return orig(self, *args, **kwargs)
        finally:
            acc[0] += clock() - t0

    qp_module._Base._solve = timed
    try:
        ctrl = make_controller(name)
        w = world(m)
        ctrl.reset()
        steps, osqp = [], []
        for _ in range(100):
            obs = w.observe()
            acc[0] = 0.0
            t0 = clock()
            cmd = ctrl.step(obs)
            steps.append(clock() - t0)
            osqp.append(acc[0])
            w.advance(cmd, ctrl.params.dt)
    finally:
        qp_module._Base._solve = orig
    t, o = 1e3 * np.array(steps[1:]), 1e3 * np.array(osqp[1:])
    qp = o > 0.0
    return float(np.median(t[qp])), float(np.median(o[qp])), int(qp.sum())


def main(argv: list[str]) -> int:
    args = [a for a in argv if not a.startswith("--")]
    if not args:
        print(__doc__)
        return 2
    names = args[0].split(",")
    m = int(args[1]) if len(args) > 1 else 6
    clock = time.thread_time if "--cpu" in argv else time.perf_counter
    for name in names:
        t, o, n = measure(name, m, clock)
        print(f"{name:<11} m={m}: step {t:.3f} ms, OSQP {o:.3f} ms, ratio {t / o:.2f} "
              f"({n} steps with a QP, {'CPU' if '--cpu' in argv else 'wall'} time)")
        if "--prof" in argv:
            ctrl = make_controller(name)
            w = world(m)
            ctrl.reset()
            pr = cProfile.Profile()
            for _ in range(100):
                obs = w.observe()
                pr.enable()
                cmd = ctrl.step(obs)
                pr.disable()
                w.advance(cmd, ctrl.params.dt)
            pstats.Stats(pr).sort_stats("tottime").print_stats(25)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
