"""The stress matrix's table of docs/sim.md from a sweep store.

``python bench/stress_table.py DIR`` reads the runs of ``erpf-sumo sweep --scenarios stress
--out DIR`` and prints one Markdown row per (scenario, controller): runs, collisions (the
ego's own / the others', counted at their onset), runs with a collision, the smallest
minimum clearance, runs below 2 m, runs below their start clearance, the mean speed and the
turn-limited SUMO steps of all runs together; then, per scenario, the ``erpf`` runs that
came closest.

A run is below its start clearance when its minimum clearance is below both 2 m and, by
more than :data:`START_TOL`, the clearance of its first logged step: a car that starts
beside the ego in the next lane gives 1.5 m there, and no controller can be asked for more.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from erpf_sumo.control.controllers import BUILTIN
from erpf_sumo.control.params import CLEARANCE_GOAL

START_TOL = 0.01  # [m] below the start clearance by more than this
ORDER = (*BUILTIN, "sumo")


def start_clearance(steps: pd.DataFrame) -> pd.Series:
    """The clearance of each run's first logged step [m], indexed by run key."""
    first = steps.sort_values(["run_key", "t"]).groupby("run_key", sort=False).head(1)
    return first.set_index("run_key")["min_clearance_m"]


def rows(runs: pd.DataFrame, start: pd.Series) -> list[str]:
    """The table's Markdown rows, scenarios sorted, controllers in :data:`ORDER` (others
    after them, sorted); ``erpf`` in bold."""
    runs = runs.assign(start_clr=runs["run_key"].map(start))
    known = [c for c in ORDER if c in set(runs["controller"])]
    others = sorted(set(runs["controller"]) - set(ORDER))
    out = []
    for sc in sorted(runs["scenario"].unique()):
        for c in known + others:
            r = runs[(runs["scenario"] == sc) & (runs["controller"] == c)]
            if r.empty:
                continue
            clr = r["min_clearance_m"]
            below = int(((clr < CLEARANCE_GOAL) & (clr < r["start_clr"] - START_TOL)).sum())
            name = f"**{c}**" if c == "erpf" else c
            out.append(
                f"| {sc} | {name} | {len(r)} | {int(r['collisions'].sum())} "
                f"({int(r['collisions_ego'].sum())} / {int(r['collisions_other'].sum())}) | "
                f"{int((r['collisions'] > 0).sum())} | {clr.min():.2f} | "
                f"{int((clr < CLEARANCE_GOAL).sum())} | {below} | "
                f"{r['mean_speed_mps'].mean():.1f} | {int(r['turn_limited_steps'].sum())} |")
    return out


def closest(runs: pd.DataFrame, controller: str = "erpf", k: int = 6) -> dict[str, list]:
    """Per scenario, the ``k`` runs of ``controller`` with the smallest minimum clearance:
    [(seed, clearance [m]), ...]."""
    out = {}
    for sc, g in runs[runs["controller"] == controller].groupby("scenario"):
        g = g.sort_values(["min_clearance_m", "seed"]).head(k)
        out[sc] = [(int(s), round(float(c), 2)) for s, c in zip(g["seed"], g["min_clearance_m"],
                                                                 strict=True)]
    return out


HEADER = ("| scenario | controller | runs | collisions (own / other) | runs with a collision "
          "| min clearance [m] | runs < 2 m | runs below their start clearance "
          "| mean speed [m/s] | turn-limited steps |\n"
          "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")


def table(store_dir: Path) -> str:
    """The whole table of a stress sweep's store, as :func:`main` prints it: a count of the
    runs and the failed ones (left out), the Markdown table, then the closest ``erpf`` runs
    per scenario.

    Raises
    ------
    UserError
        The store has no runs.
    """
    from erpf_sumo.errors import UserError
    from erpf_sumo.sweep import ResultStore

    store = ResultStore(store_dir)
    runs = store.load_runs()
    if runs.empty:
        raise UserError(f"{store_dir}: no stored runs; run erpf-sumo sweep --scenarios "
                        f"stress --out {store_dir} first")
    ok = runs[runs["run_status"] == "ok"]
    steps = store.load_log("steps", ok["run_key"], columns=["run_key", "t", "min_clearance_m"])
    lines = [f"{len(runs)} runs, {len(runs) - len(ok)} failed (left out of the table)", HEADER,
             *rows(ok, start_clearance(steps))]
    lines += [f"closest erpf runs in {sc} (seed, m): {near}" for sc, near in closest(ok).items()]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("store", type=Path, help="the sweep's --out folder")
    args = ap.parse_args(argv)
    from erpf_sumo.errors import UserError

    try:
        text = table(args.store)
    except UserError as exc:
        print(f"stress_table: {exc}", file=sys.stderr)
        return 2
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
