"""``erpf-sumo figures``: draw the risk-model figures (ellipse grid, ERPF vs RPF heatmap)."""

from __future__ import annotations

import argparse

from erpf_sumo.errors import UserError


def register(subparsers: argparse._SubParsersAction) -> None:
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
