"""``erpf-sumo report DIR``: figures and report.md from a sweep's store."""

from __future__ import annotations

import argparse
import sys

from erpf_sumo.outputs import seed_arg


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "report",
        help="figures and report.md from a sweep's result store",
        description=(
            "Write DIR/report.md and DIR/figures/*.png from the runs stored in DIR by "
            "`erpf-sumo sweep --out DIR`: a statistics table per scenario and controller "
            "beside the paper's numbers, comparison bars, trajectories, EF and distance over "
            "time, ERPF vs RPF field heatmaps and the TTC x TWH ellipse grid."
        ),
    )
    p.add_argument("dir", metavar="DIR", help="the sweep's result directory")
    p.add_argument("--seed", type=seed_arg, help="seed of the example runs (default 0)")
    p.add_argument("--scenarios", nargs="+", metavar="NAME", help="only these, in this order")
    p.add_argument("--controllers", nargs="+", metavar="NAME", help="only these, in this order")
    p.set_defaults(func=handle)


def handle(args: argparse.Namespace) -> int:
    from erpf_sumo.report.build import build_report

    res = build_report(args.dir, seed=args.seed, scenarios=args.scenarios,
                       controllers=args.controllers)
    print(f"report: {res.path} with {len(res.figures)} figure(s)")
    for name, why in res.missing.items():
        print(f"report: figure {name} not drawn: {why}")
    if res.skipped:
        print(f"report: skipped {len(res.skipped)} unreadable file(s) of the store (listed in "
              f"{res.path.name}); re-running the sweep that made them redoes those runs (a "
              f"file of another kind in the store is only left out):",
              file=sys.stderr)
        for path, why in list(res.skipped.items())[:5]:
            print(f"  {path}: {why}", file=sys.stderr)
        if len(res.skipped) > 5:
            print(f"  ... and {len(res.skipped) - 5} more", file=sys.stderr)
    return 0
