"""``erpf-sumo ngsim convert|segments`` and ``erpf-sumo replay``: thin layers over the library.

Only argparse is imported here; the handlers import the library lazily.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``ngsim`` command (``convert``, ``segments``) and the ``replay`` command."""
    from erpf_sumo.outputs import seed_arg

    ng = subparsers.add_parser(
        "ngsim",
        help="import NGSIM I-80 trajectories and find overtaking segments",
        description="Import NGSIM trajectory files into a cleaned Parquet dataset.",
    )
    ngsub = ng.add_subparsers(dest="ngsim_command", metavar="SUBCOMMAND")
    ng.set_defaults(func=lambda a: (ng.print_help(), 2)[1])

    cv = ngsub.add_parser(
        "convert",
        help="NGSIM CSV/text file -> cleaned Parquet dataset",
        description=(
            "Read an NGSIM trajectory file (data-portal CSV with header, or an original "
            "18-column text file), convert to SI units and the SUMO net frame, clean and smooth "
            "it, and write a Parquet dataset partitioned by period and minute."
        ),
    )
    cv.add_argument("src", metavar="SRC", help="NGSIM file (.csv or trajectories-*.txt)")
    cv.add_argument("--out", required=True, metavar="DATASET", help="dataset directory to create")
    cv.add_argument("--location", default="i-80", help="Location to keep (default: i-80)")
    cv.add_argument("--period", default=None, help="keep only this period, e.g. 0400-0415")
    cv.add_argument("--overwrite", action="store_true", help="replace an existing DATASET")
    cv.add_argument("--block-mb", type=float, default=4.0, help="read block size [MiB] (default 4)")
    cv.set_defaults(func=_convert)

    sg = ngsub.add_parser(
        "segments",
        help="list candidate overtaking segments in a dataset",
        description=(
            "List stretches where a recorded vehicle is slower than the traffic around it "
            "while an adjacent lane is free, long enough to try an overtake."
        ),
    )
    sg.add_argument("dataset", metavar="DATASET")
    sg.add_argument("--period", default=None, help="period to search (needed if several)")
    sg.add_argument("--min-dv", type=float, default=2.0, help="speed deficit [m/s] (default 2)")
    sg.add_argument("--radius", type=float, default=100.0, help="neighbourhood [m] (default 100)")
    sg.add_argument(
        "--min-duration", type=float, default=4.0, help="shortest segment [s] (default 4)"
    )
    sg.add_argument("--top", type=int, default=20, help="rows to print (default 20)")
    sg.add_argument("--csv", default=None, metavar="FILE", help="also write all rows to FILE")
    sg.set_defaults(func=_segments)

    rp = subparsers.add_parser(
        "replay",
        help="drive the ego behind a recorded NGSIM leader on the I-80 net",
        description=(
            "Replay recorded NGSIM vehicles on sumo_nets/i80.net.xml exactly as recorded "
            "(they do not react to the ego) and let a controller drive the ego, which starts "
            "behind the chosen leader at its speed. Extra SUMO options go after a bare --."
        ),
    )
    rp.add_argument("data", metavar="DATA", help="dataset (from `ngsim convert`) or NGSIM file")
    rp.add_argument("--window", default=None, metavar="START:END",
                    help="seconds of the period (default: the whole period, starting when "
                    "the ego first fits behind the leader)")
    rp.add_argument("--period", default=None, help="period (needed if the dataset has several)")
    rp.add_argument(
        "--leader",
        type=int,
        default=None,
        metavar="VEHICLE_ID",
        help="recorded leader (default: the only vehicle, or the longest present "
        "at the window start)",
    )
    rp.add_argument(
        "--replace",
        type=int,
        default=None,
        metavar="VEHICLE_ID",
        help="the ego takes this recorded vehicle's place instead of starting behind the "
        "leader (its position, lane and speed; it is not replayed)",
    )
    rp.add_argument(
        "--controller",
        default="erpf",
        metavar="NAME",
        help="controller name (see `erpf-sumo run --help`; default erpf)",
    )
    rp.add_argument(
        "--side",
        choices=("left", "right", "auto"),
        default="auto",
        help="overtaking side; auto: the behaviour layer picks (left first)",
    )
    rp.add_argument("--gap", type=float, default=15.0, help="ego start gap to leader [m]")
    rp.add_argument("--v-ref", type=float, default=None, help="ego reference speed [m/s]")
    rp.add_argument(
        "--sumo-traffic",
        action="store_true",
        help="recorded vehicles other than the leader are SUMO-driven (they react)",
    )
    rp.add_argument(
        "--handover",
        action="store_true",
        help="a replayed vehicle that would run into the ego from behind is handed over to "
        "SUMO's car-following model",
    )
    rp.add_argument("--seed", type=seed_arg, default=0, help="SUMO seed (default 0)")
    rp.add_argument(
        "--end",
        type=float,
        default=None,
        metavar="SECONDS",
        help="run length [s] (default: the window, capped to the section)",
    )
    rp.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="scenario or controller parameter, as for `erpf-sumo run` (repeatable)",
    )
    rp.add_argument(
        "--out",
        default="results/replay",
        metavar="DIR",
        help="output directory (default results/replay)",
    )
    rp.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    rp.set_defaults(func=_replay)


def _convert(args: argparse.Namespace) -> int:
    from erpf_sumo.errors import UserError
    from ngsim_import.dataset import convert

    if not (math.isfinite(args.block_mb) and 1 / 16 <= args.block_mb <= 1024):
        raise UserError(f"--block-mb {args.block_mb}: give a block size from 0.0625 to 1024 MiB")
    rep = convert(
        args.src,
        args.out,
        location=args.location,
        period=args.period,
        overwrite=args.overwrite,
        block_size=int(args.block_mb * (1 << 20)),
    )
    print(convert_line(rep))
    for g in rep.clean["gap_examples"][:5]:
        print(f"  gap: period {g[0]} vehicle {g[1]}: {g[3] - g[2]:.1f} s at t={g[2]:.1f}")
    for per, p in sorted(rep.periods.items()):
        print(
            f"  period {per}: {p['rows']} rows, {p['vehicles']} vehicles, "
            f"{p['t_end'] - p['t_start']:.1f} s"
        )
    print(f"wrote {rep.out} in {rep.elapsed_s:.2f} s ({rep.rows_per_s:,.0f} rows/s)")
    return 0


def convert_line(rep: Any) -> str:
    """The first printed line of ``ngsim convert``: every row read is kept or counted once
    (read = kept + duplicates + non-finite + rows in too-short tracks)."""
    c = rep.clean
    return (
        f"{rep.source} ({rep.layout}): {rep.rows_read} rows read, {c['rows_out']} kept; "
        f"dropped {c['duplicates']} duplicates, {c['non_finite']} with a missing or "
        f"non-finite time or position, {c['short_track_rows']} in too-short tracks; "
        f"{c['spikes']} spikes smoothed over, {c['jumps']} jumps and {c['gaps']} gaps split "
        f"tracks; {c['vehicles']} vehicles in {c['tracks']} tracks"
    )


_SEGMENT_FLAGS = {"min_dv": "--min-dv", "radius": "--radius", "min_duration": "--min-duration"}


def _segments(args: argparse.Namespace) -> int:
    from pathlib import Path

    from erpf_sumo.errors import UserError
    from ngsim_import.segments import SegmentParams, dataset_segments

    for name, flag in _SEGMENT_FLAGS.items():
        v = getattr(args, name)
        if not (math.isfinite(v) and (v >= 0 if name == "min_dv" else v > 0)):
            raise UserError(f"{flag} {v}: must be a finite number "
                            f"{'>= 0' if name == 'min_dv' else '> 0'}")
    if args.top < 1:
        raise UserError(f"--top {args.top}: must be at least 1")
    csv = Path(args.csv) if args.csv else None
    if csv is not None:
        _check_csv(csv)
    prm = SegmentParams(min_dv=args.min_dv, radius=args.radius, min_duration=args.min_duration)
    seg = dataset_segments(args.dataset, args.period, prm)
    if csv is not None:
        try:
            seg.to_csv(csv, index=False)
        except OSError as exc:
            raise UserError(f"--csv {str(csv)!r}: {exc.strerror or exc}") from None
    if seg.empty:
        print("no candidate segments with these criteria (try a smaller --min-dv/--min-duration)")
        return 0
    with_fmt = seg.head(args.top).round(2)
    print(with_fmt.to_string(index=False))
    print(f"{len(seg)} segment(s); {_replay_line(args.dataset, args.period, seg, args.top)}")
    return 0


def _replay_line(dataset: str, period: str | None, seg: Any, top: int) -> str:
    """The ``erpf-sumo replay`` command of the first listed segment that the replay
    accepts as printed (:func:`ngsim_import.segments.replay_hint`), or why there is none."""
    import shlex

    from ngsim_import.dataset import open_dataset, resolve_period
    from ngsim_import.segments import replay_hint

    info = open_dataset(dataset)
    per = resolve_period(info, period)
    tries = min(top, 5)
    hint = replay_hint(dataset, per, seg, max_tries=tries)
    if hint is None:
        return (f"erpf-sumo replay refuses the first {min(tries, len(seg))}: the ego never fits "
                "behind their leader on the mainline (a smaller --gap may make room)")
    a, b = hint.window
    per_arg = f" --period {per}" if len(info.periods) > 1 else ""
    where = (f"; the ego first fits behind it at {a:.1f} s" if a > hint.t_start + 0.05
             else "")
    return (f"replay one with: erpf-sumo replay {shlex.quote(dataset)}{per_arg} --leader "
            f"{hint.vehicle_id} --side {hint.side} --window {a:.1f}:{b:.1f} (vehicle "
            f"{hint.vehicle_id}'s segment from {hint.t_start:.1f} s{where})")


def _check_csv(csv: Path) -> None:
    """Refuse a ``--csv`` that cannot be written, before the search."""
    import os

    from erpf_sumo.errors import UserError

    if csv.is_dir():
        raise UserError(f"--csv {str(csv)!r} is a folder; give a file name, e.g. seg.csv")
    parent = csv.parent if str(csv.parent) else Path(".")
    if not parent.is_dir():
        above = next((p for p in (parent, *parent.parents) if p.exists()), None)
        if above is not None and not above.is_dir():
            raise UserError(f"--csv {str(csv)!r}: {str(above)!r} is a file, not a folder; "
                            "give a file name in a folder, e.g. seg.csv")
        raise UserError(f"--csv {str(csv)!r}: folder {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK) or (csv.exists() and not os.access(csv, os.W_OK)):
        raise UserError(f"--csv {str(csv)!r} cannot be written; choose a file you can write")


def _replay(args: argparse.Namespace) -> int:
    """Handler of ``erpf-sumo replay``: ``--out`` is checked before anything is imported or
    simulated; a raw NGSIM file is imported into a temporary dataset under ``OUT/tmp``,
    removed afterwards."""
    import shutil
    import sys
    import tempfile

    from erpf_sumo.errors import UserError
    from erpf_sumo.outputs import check_seed, format_summary
    from erpf_sumo.sim.cli import out_arg, report_interrupt, save_partial
    from erpf_sumo.sim.overrides import parse_sets
    from erpf_sumo.sim.runner import SimulationError, SimulationInterrupted
    from ngsim_import.replay import ReplayConfig, parse_window, run_replay, write_replay

    out = out_arg(args.out)
    out_existed = out.exists()
    seed = check_seed(args.seed)
    overrides = parse_sets(args.overrides)
    window = parse_window(args.window)
    data = Path(args.data)
    imported: Path | None = None
    try:
        if data.is_file():  # a raw NGSIM file: import it first
            from ngsim_import.dataset import convert

            imported = Path(tempfile.mkdtemp(prefix="ngsim-", dir=_mk(out / "tmp")))
            convert(data, imported / "dataset")
            data = imported / "dataset"
        cfg = ReplayConfig(
            data=data,
            out=out,
            period=args.period,
            window=window,
            leader=args.leader,
            replace=args.replace,
            controller=args.controller,
            side=args.side,
            gap=args.gap,
            v_ref=args.v_ref,
            sumo_traffic=args.sumo_traffic,
            handover=getattr(args, "handover", False),
            seed=seed,
            end=args.end,
            overrides=overrides,
            sumo_args=tuple(getattr(args, "sumo_args", ()) or ()),
        )
        progress = not getattr(args, "no_progress", False) and sys.stderr.isatty()
        try:
            res = run_replay(cfg, progress=progress)
        except SimulationError as exc:
            save_partial("replay", exc.partial, out)
            print(f"erpf-sumo replay: simulation error: {exc}", file=sys.stderr)
            return 3
        except SimulationInterrupted as exc:
            return report_interrupt("replay", exc, out)
    except UserError:
        if not out_existed:  # bad input: leave no trace of an --out that was not there
            shutil.rmtree(out, ignore_errors=True)
        raise
    finally:
        if imported is not None:
            shutil.rmtree(imported, ignore_errors=True)
    write_replay(res, out)
    print(format_summary(res.run.summary))
    print(
        f"\nwrote {out / 'summary.json'}, steps.parquet, neighbours.parquet, "
        "replay_trace.parquet, replay.json"
    )
    return 0


def _mk(p: Path) -> Path:
    """``p``, created if missing."""
    p.mkdir(parents=True, exist_ok=True)
    return p
