"""The paper's NGSIM figure: the ego overtakes the recorded truck on the left and on the right.

``python -m ngsim_import.figure [--data DATASET_OR_FILE] [--out docs/img/ngsim_overtake.png]``
runs two replays of the raw truck (vehicle 36, 4:00-4:15 pm) in a window where it drives at
4.6-7.6 m/s (50-85 s of the record), one with ``--side left`` and one with ``--side right``,
and plots the paths, the lateral position over time, and the distance to the real leader
over time against the clearance threshold.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

DEFAULT_WINDOW = (50.0, 85.0)
DEFAULT_LEADER = 36


def make_overtake_figure(
    data: Path,
    out_png: Path,
    window: tuple[float, float] = DEFAULT_WINDOW,
    leader: int = DEFAULT_LEADER,
    controller: str = "erpf",
    work: Path | None = None,
) -> dict[str, dict[str, float]]:
    """Run the left and right replays and write the figure; returns per-side key numbers.

    Parameters
    ----------
    data : Path
        Dataset directory (or an NGSIM file, converted into ``work`` first).
    out_png : Path
    window : (float, float) [s]
    leader : int
    controller : str
    work : Path, optional
        Where the replays write their outputs (default: a temporary directory).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ngsim_import.frame import LANE_WIDTH, N_MAIN_LANES
    from ngsim_import.replay import ReplayConfig, run_replay

    tmp = tempfile.TemporaryDirectory(prefix="ngsim_fig_") if work is None else None
    root = Path(tmp.name) if tmp is not None else Path(work)  # type: ignore[arg-type]
    data = Path(data)
    if data.is_file():
        from ngsim_import.dataset import convert

        ds = root / "dataset"
        convert(data, ds, overwrite=True)
        data = ds
    runs = {}
    for side in ("left", "right"):
        runs[side] = run_replay(
            ReplayConfig(
                data, root / side, window=window, leader=leader, controller=controller, side=side
            )
        )
    colours = {"left": "tab:blue", "right": "tab:red"}
    fig, axes = plt.subplots(3, 1, figsize=(9, 9.5), constrained_layout=True)
    ax0, ax1, ax2 = axes
    for k in range(N_MAIN_LANES + 1):
        ax0.axhline(k * LANE_WIDTH, color="0.8", lw=0.8, ls="-" if k in (0, 6) else "--")
    summary: dict[str, dict[str, float]] = {}
    for side, res in runs.items():
        st, d = res.run.steps, res.leader_distance
        thr = float(res.run.summary["clearance_threshold_m"])
        c = colours[side]
        ax0.plot(st.x, st.y, color=c, lw=2, label=f"ego, {side} overtake ({controller})")
        if side == "left":
            ax0.plot(d.x, d.y, color="k", lw=2.5, label=f"recorded truck (NGSIM vehicle {leader})")
        ax1.plot(st.t, st.y, color=c, lw=2, label=f"ego, {side}")
        ax2.plot(d.t, d.distance_m, color=c, lw=2, label=f"{side}: centre distance")
        ax2.plot(d.t, d.clearance_m, color=c, lw=1.5, ls=":", label=f"{side}: footprint clearance")
        summary[side] = {
            "min_distance_m": float(d.distance_m.min()),
            "min_clearance_m": float(d.clearance_m.min()),
            "collisions": float(res.run.summary["collisions"]),
            "mean_speed_mps": float(res.run.summary["mean_speed_mps"]),
            "v_ref_mps": float(res.run.summary["v_ref_mps"]),
            "final_lead_m": float(st.x.iloc[-1] - d.x.iloc[-1]),
        }
    end = float(runs["left"].info["end_s"])
    d0 = runs["left"].leader_distance
    ax1.plot(d0.t, d0.y, color="k", lw=2.5, label="recorded truck")
    ax2.axhline(thr, color="tab:green", ls="--", lw=1.5, label=f"clearance threshold {thr:g} m")
    ax0.set(
        xlabel="x along I-80 [m]",
        ylabel="y [m] (lane 1 HOV at top)",
        title=f"NGSIM I-80, 4:00-4:15 pm, {window[0]:g}-{window[0] + end:g} s of the record: "
        "ego behind the recorded truck",
    )
    ax0.set_ylim(-0.5, N_MAIN_LANES * LANE_WIDTH + 0.5)
    ax1.set(xlabel="t [s]", ylabel="lateral position y [m]")
    ax2.set(xlabel="t [s]", ylabel="distance to the real leader [m]")
    ax2.set_ylim(bottom=0)
    for a in axes:
        a.grid(alpha=0.3)
        a.legend(fontsize=8, loc="best")
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    if tmp is not None:
        tmp.cleanup()
    return summary


def main(argv: list[str] | None = None) -> int:
    from erpf_sumo.errors import UserError

    here = Path(__file__).resolve().parents[1]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--data",
        type=Path,
        default=here / "tests" / "ngsim" / "fixtures" / "i80_0400-0415_veh36_raw.csv",
    )
    ap.add_argument("--out", type=Path, default=here / "docs" / "img" / "ngsim_overtake.png")
    ap.add_argument("--controller", default="erpf")
    args = ap.parse_args(argv)
    try:
        summary = make_overtake_figure(args.data, args.out, controller=args.controller)
    except UserError as exc:
        print(f"ngsim figure: error: {exc}", file=sys.stderr)
        return 2
    for side, vals in summary.items():
        print(side, {k: round(v, 2) for k, v in vals.items()})
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
