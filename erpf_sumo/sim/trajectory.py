"""Trajectories of every vehicle in a run, and the y-over-x plot used in the docs.

``python -m erpf_sumo.sim.trajectory [SCENARIO] [--controller NAME] [--seed N] [--out PNG]``
regenerates ``docs/img/highway3_trajectory.png``.

The runner logs only the vehicles the ego senses; :class:`TrajectoryRecorder` is a
:class:`~erpf_sumo.sim.runner.StepHook` that records all of them (road frame, footprint
centres) before every SUMO step. It loops over vehicles with getters, which is fine for a
plot but is not meant for sweeps.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from erpf_sumo.sim.runner import RunResult, SimContext

_HDV_COLOURS = (0, 1, 2, 4, 5, 6, 8, 9)  # tab10 without red (the ego's) and grey


class TrajectoryRecorder:
    """StepHook recording (t, id, x, y, v) of every vehicle in the simulation."""

    def __init__(self) -> None:
        self.rows: list[tuple[float, str, float, float, float]] = []
        self.road: Any = None

    def on_start(self, ctx: SimContext) -> None:
        self.road = ctx.road
        self.before_step(ctx)

    def before_step(self, ctx: SimContext) -> None:
        veh, road = ctx.traci.vehicle, ctx.road
        for vid in veh.getIDList():
            x, y = veh.getPosition(vid)
            cx, cy, _ = road.sumo_to_pose(x, y, veh.getAngle(vid), veh.getLength(vid))
            self.rows.append((ctx.time, vid, float(cx), float(cy), float(veh.getSpeed(vid))))

    def frame(self) -> Any:
        """The records as a DataFrame (columns t, id, x, y, v), one row per time and id."""
        import pandas as pd

        df = pd.DataFrame(self.rows, columns=["t", "id", "x", "y", "v"])
        return df.drop_duplicates(["t", "id"]).reset_index(drop=True)


def plot_trajectories(result: RunResult, tracks: Any, road: Any, path: Path,
                      ego_id: str = "ego", marks_every: float = 2.0) -> None:
    """Plot y over x for the ego and every HDV, with time marks, and the ego's speed.

    Parameters
    ----------
    result : RunResult
    tracks : DataFrame
        From :meth:`TrajectoryRecorder.frame`.
    road : RouteFrame
    path : Path
        PNG to write.
    marks_every : float [s]
        Every vehicle gets a numbered dot at multiples of this time, so positions at the
        same instant can be compared across vehicles.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = result.summary
    fig, (ax, axv) = plt.subplots(2, 1, figsize=(12, 6.2), height_ratios=[2.2, 1],
                                  constrained_layout=True)
    x_lo, x_hi = float(tracks["x"].min()) - 5, float(tracks["x"].max()) + 5
    tab = road.lanes()  # the lanes at the start of the route
    here = np.isfinite(tab.centre[0])
    centres, widths = tab.centre[0][here], tab.width[0][here]
    edges = np.unique(np.round(np.concatenate([centres - widths / 2, centres + widths / 2]), 6))
    for i, yb in enumerate(edges):
        style = "-" if i in (0, len(edges) - 1) else "--"
        ax.axhline(yb, color="0.3", lw=1.2 if style == "-" else 0.8, ls=style, zorder=0)
    ax.axhspan(edges[0], edges[-1], color="0.93", zorder=-1)
    cmap = plt.get_cmap("tab10")
    hdvs = sorted(v for v in tracks["id"].unique() if v != ego_id)
    t0 = float(tracks["t"].min())
    for j, vid in enumerate([*hdvs, ego_id]):
        tr = tracks[tracks["id"] == vid].sort_values("t")
        is_ego = vid == ego_id
        color = "crimson" if is_ego else cmap(_HDV_COLOURS[j % len(_HDV_COLOURS)])
        ax.plot(tr["x"], tr["y"], color=color, lw=2.6 if is_ego else 1.4,
                label=f"{vid} (ego, {s.get('controller', '')})" if is_ego else vid,
                zorder=3 if is_ego else 2)
        marks = tr[np.isclose(np.mod(tr["t"] - t0 + 1e-9, marks_every), 0.0, atol=1e-6)]
        ax.scatter(marks["x"], marks["y"], color=color, s=16, zorder=4)
        for _, m in marks.iterrows():
            ax.annotate(f"{m['t']:.0f}", (m["x"], m["y"]), textcoords="offset points",
                        xytext=(0, 5), ha="center", fontsize=6.5, color=color)
    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(edges[0] - 0.6, edges[-1] + 0.6)
    ax.set_xlabel("x along the road [m]")
    ax.set_ylabel("y [m]")
    ax.set_yticks(centres)
    ax.legend(loc="upper left", fontsize=8, ncol=len(hdvs) + 1, framealpha=0.9)
    ax.set_title(
        f"{s.get('scenario', '')}: controller {s.get('controller', '')}, seed {s.get('seed')}"
        f" | collisions {s.get('collisions')} (SUMO {s.get('sumo_collisions')}), "
        f"min clearance {s.get('min_clearance_m') or float('nan'):.2f} m, "
        f"mean speed {s.get('mean_speed_mps') or float('nan'):.1f} m/s "
        f"(v_ref {s.get('v_ref_mps')}) | dots: time [s]", fontsize=9)
    st = result.steps
    axv.plot(st["t"], st["v"], color="crimson", label="ego speed [m/s]")
    axv.axhline(s.get("v_ref_mps", np.nan), color="crimson", ls=":", lw=1, label="v_ref")
    axv.set_xlabel("t [s]")
    axv.set_ylabel("speed [m/s]")
    ax2 = axv.twinx()
    clear = st["min_clearance_m"].where(np.isfinite(st["min_clearance_m"]))
    ax2.plot(st["t"], clear, color="tab:blue", label="min clearance [m]")
    ax2.axhline(s.get("clearance_threshold_m", 2.0), color="tab:blue", ls=":", lw=1)
    ax2.set_ylabel("min clearance [m]", color="tab:blue")
    ax2.set_ylim(0.0, max(10.0, min(30.0, float(np.nanmax(clear)) if clear.notna().any()
                                    else 10.0)))
    h1, l1 = axv.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    axv.legend(h1 + h2, l1 + l2, loc="lower right", fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    from erpf_sumo.errors import UserError
    from erpf_sumo.scenarios import DEFAULT_SCENARIO, resolve_config
    from erpf_sumo.sim.runner import RunConfig, SimulationError, run_scenario

    parser = argparse.ArgumentParser(description="Trajectory plot of one run (y over x).")
    parser.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO)
    parser.add_argument("--controller", default="erpf")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("docs/img/highway3_trajectory.png"))
    args = parser.parse_args(argv)
    rec = TrajectoryRecorder()
    try:
        res = run_scenario(RunConfig(resolve_config(args.scenario), controller=args.controller,
                                     seed=args.seed), hooks=[rec])
    except (UserError, SimulationError) as exc:
        print(f"trajectory: error: {exc}", file=sys.stderr)
        return 2
    plot_trajectories(res, rec.frame(), rec.road, args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
