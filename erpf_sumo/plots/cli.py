"""``erpf-sumo figures`` (risk-model figures) and ``erpf-sumo plot`` (a finished run's figures)."""

from __future__ import annotations

import argparse

from erpf_sumo.errors import UserError


def register(subparsers: argparse._SubParsersAction) -> None:
    _register_figures(subparsers)
    _register_plot(subparsers)


def _register_figures(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "figures",
        help="risk-model figures: TTC x TWH ellipse grid and ERPF vs RPF field heatmap",
        description=(
            "Write ellipse_grid.png (risk ellipses for TTC in {2, 4} s x TWH in {0.5, 1} s) "
            "and field_heatmap.png (RPF, ERPF-Original and ERPF risk fields for the paper's "
            "three-HDV scene) into DIR, with the default risk parameters."
        ),
    )
    p.add_argument("--out", default="docs/img", metavar="DIR",
                   help="output directory (created if missing; default docs/img)")
    p.add_argument("--dpi", type=int, default=130, help="resolution (default 130)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    if not 20 <= args.dpi <= 1200:
        raise UserError(f"--dpi must be between 20 and 1200, got {args.dpi}")
    from erpf_sumo.plots.risk_figures import write_figures

    try:
        paths = write_figures(args.out, dpi=args.dpi)
    except OSError as exc:
        raise UserError(f"cannot write figures into {args.out!r}: {exc.strerror or exc}; "
                        "pass a writable directory with --out") from None
    for path in paths:
        print(path)
    return 0


_PLOT_DESCRIPTION = """\
Draw the figures of a finished run from its logs alone: no re-run, no SUMO.

RUN_DIR is the --out folder of `erpf-sumo run` (summary.json, steps.parquet,
neighbours.parquet; optionally lanes.parquet). Written into --out (default RUN_DIR/plots):

  trajectory.png   bird's-eye view of the whole run in strips of equal aspect: tracks of
                   the ego and each sensed neighbour, footprints every few seconds
                   labelled with the time, road edges and lane lines
  speed.png        ego speed with v_ref, and acceleration
  lateral.png      ego lateral position with y_ref and the lane centres, lateral speed
  neighbours.png   centre distance and adaptive evolution factor EF per neighbour
  clearance.png    footprint clearance per neighbour and its minimum, minimum TTC
  solve_time.png   controller solve time per step, median and 95th percentile
  birdseye.gif     with --animation: the bird's-eye view following the ego, one frame per
                   control step at real time, footprints and each neighbour's risk ellipse

x is along the road and y across it (road frame, metres). The road is drawn from
RUN_DIR/lanes.parquet (columns s, y_min, y_max, centre_0 ... centre_{L-1}, one row per
knot along the road); without it no road is drawn and the titles say so. The ego is drawn
5 x 2 m unless summary.json gives ego_length_m and ego_width_m. A controller that logs no
EF or ellipse axes gets those panels marked as such. Files already in --out other than
these are kept; these are replaced only when all of them were written.

From Python: erpf_sumo.plots.run_figures.load_run(RUN_DIR), then write_run_figures(logs,
DIR) and write_animation(logs, PATH), or one figure at a time from FIGURES.
"""


def _register_plot(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "plot",
        help="figures of a finished run from its logs (PNGs; --animation: a GIF)",
        description=_PLOT_DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run folder written by erpf-sumo run")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="output folder (created if missing; default RUN_DIR/plots)")
    p.add_argument("--animation", action="store_true",
                   help="also write birdseye.gif (one frame per control step)")
    p.add_argument("--dpi", type=int, default=130, help="PNG resolution (default 130; the "
                   "GIF uses 90 * DPI / 130)")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar on stderr while the animation is written")
    p.set_defaults(func=_run_plot)


def _run_plot(args: argparse.Namespace) -> int:
    from pathlib import Path

    from erpf_sumo.outputs import atomic_dir, check_out_dir
    from erpf_sumo.plots import run_figures

    if not 20 <= args.dpi <= 1200:
        raise UserError(f"--dpi must be between 20 and 1200, got {args.dpi}")
    run_dir = run_figures.check_run_dir(args.run_dir)
    out = check_out_dir(args.out if args.out is not None else Path(run_dir) / "plots")
    logs = run_figures.load_run(run_dir)
    try:
        with atomic_dir(out) as tmp:
            paths = run_figures.write_run_figures(logs, tmp, dpi=args.dpi)
            if args.animation:
                gif = tmp / "birdseye.gif"
                run_figures.write_animation(logs, gif, dpi=max(20, round(90 * args.dpi / 130)),
                                            progress=not args.no_progress)
                paths.append(gif)
    except OSError as exc:
        raise UserError(f"cannot write the figures into {str(out)!r}: "
                        f"{exc.strerror or exc}; pass a writable folder with --out") from None
    for path in paths:
        print(out / path.name)
    return 0
