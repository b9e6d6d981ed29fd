"""``erpf-sumo sweep``: the Monte-Carlo sweep command (a thin layer over :func:`run_sweep`)."""

from __future__ import annotations

import argparse
import os
import signal
import sys

from erpf_sumo.errors import UserError
from erpf_sumo.outputs import SEED_MAX, check_out_dir

DEFAULT_SEEDS = 20
DEFAULT_OUT = "results/sweep"
# Most runs one sweep takes: the client builds every run's spec up front (about 40 s and
# 500 MB per million runs), so a larger matrix is refused before anything is built.
MAX_RUNS = 1_000_000


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "sweep",
        help="Monte-Carlo sweep: scenarios x controllers x seeds, resumable, into a Parquet store",
        description=(
            "Run every (scenario, controller, seed) combination, each run in its own worker "
            "process, locally or on a Dask cluster, into a resumable Parquet store. "
            "Re-running the same command skips finished runs. Default: the paper's matrix "
            "(every paper scenario x every controller x 20 seeds) into results/sweep. "
            "Arguments after a bare `--` go to SUMO."
        ),
    )
    p.add_argument("--scenarios", nargs="+", metavar="NAME",
                   help="scenario names, .sumocfg paths or a group: paper (the default), "
                        "roads (curve, merge, lane_drop), stress (the five emergencies)")
    p.add_argument("--controllers", nargs="+", metavar="NAME",
                   help="controller names (default: all registered controllers)")
    seeds = p.add_mutually_exclusive_group()
    seeds.add_argument("--seeds", type=int, metavar="N",
                       help=f"seeds 0..N-1 (default {DEFAULT_SEEDS}); one sweep is at most "
                       f"{MAX_RUNS:,} runs (scenarios x controllers x seeds x parameter sets): "
                       "split a larger one into several sweeps into the same --out")
    seeds.add_argument("--seed-range", metavar="A:B",
                       help="seeds A..B-1 (the limit on runs of --seeds holds)")
    p.add_argument("--workers", type=int, metavar="K",
                   help=f"local worker processes (default: the number of cores, {os.cpu_count()})")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask distributed cluster, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--out", default=DEFAULT_OUT, metavar="DIR",
                   help=f"result store directory (default {DEFAULT_OUT})")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="parameter override for every run (repeatable); CONTROLLER:KEY=VALUE "
                   "applies to that controller only; part of the run key")
    p.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="parameter study: one parameter set per value (repeatable: every "
                   "combination); KEY may be scoped as CONTROLLER:KEY")
    p.add_argument("--end", type=float, metavar="SECONDS",
                   help="simulation end time of every run (default: the scenario's); inf: "
                   "until the ego reaches the end of its road")
    p.add_argument("--timeout", type=float, metavar="SECONDS",
                   help="per-run wall-time limit on the local pool: a run over it is stored "
                   "as failed (default: none)")
    p.add_argument("--retry-failed", action="store_true",
                   help="also re-run the runs stored as failed (finished runs are never re-run)")
    p.add_argument("--runner", metavar="MODULE:FUNCTION",
                   help="advanced: run function `f(RunSpec) -> result` instead of the SUMO runner")
    ng = p.add_argument_group(
        "NGSIM replays", "with --ngsim DATASET the runs are replays of a dataset from `erpf-sumo "
        "ngsim convert` instead of scenarios (default seeds: 1)")
    ng.add_argument("--ngsim", metavar="DATASET",
                    help="one replay per overtaking segment of DATASET (as `erpf-sumo ngsim "
                    "segments` lists them) for every controller")
    ng.add_argument("--segments", type=int, metavar="N", help="keep the first N segments")
    ng.add_argument("--ngsim-replace", action="store_true",
                    help="instead: one replay per recorded vehicle present for --min-present "
                    "s, the ego in its place, and the driver's own run as controller human")
    ng.add_argument("--period", help="period of DATASET (needed if it has several)")
    ng.add_argument("--window", metavar="START:END",
                    help="with --ngsim-replace: seconds of the period (default: all of it)")
    ng.add_argument("--min-present", type=float, default=10.0, metavar="S",
                    help="with --ngsim-replace: shortest presence of a replaced vehicle [s] "
                    "(default 10)")
    ng.add_argument("--min-dv", type=float, default=2.0,
                    help="segments: speed deficit [m/s] (default 2)")
    ng.add_argument("--radius", type=float, default=100.0,
                    help="segments: neighbourhood [m] (default 100)")
    ng.add_argument("--min-duration", type=float, default=4.0,
                    help="segments: shortest segment [s] (default 4)")
    ng.add_argument("--handover", action="store_true",
                    help="a replayed vehicle that would run into the ego from behind is handed "
                    "over to SUMO's car-following model")
    p.add_argument("--dry-run", action="store_true",
                   help="print how many runs are stored, failed and to run, and stop (reads "
                   "the store only: it may be read-only)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=handle)


def handle(args: argparse.Namespace) -> int:
    from erpf_sumo.sweep.engine import run_sweep
    from erpf_sumo.sweep.spec import build_matrix, parse_overrides, parse_seed_range, parse_vary
    from erpf_sumo.sweep.store import ResultStore

    if args.dry_run:
        _check_store_readable(args.out)
    else:
        check_out_dir(args.out)
    run_fn = _load_runner(args.runner) if args.runner else None
    sumo_args = tuple(getattr(args, "sumo_args", ()) or ())
    if sumo_args and run_fn is None:  # a custom run function reads them its own way
        from erpf_sumo.sim.sumo_options import check_user_args

        check_user_args(sumo_args)
    ngsim = getattr(args, "ngsim", None)
    if ngsim is not None:
        for flag, given in (("--scenarios", args.scenarios), ("--vary", args.vary),
                            ("--runner", args.runner)):
            if given:
                raise UserError(f"--ngsim runs replays: {flag} cannot be used with it")
        scenarios, configs = [], {}
        controllers = _controllers(args.controllers)
    elif args.ngsim_replace or args.segments is not None:
        raise UserError("--ngsim-replace and --segments need --ngsim DATASET")
    elif run_fn is not None and args.scenarios and args.controllers:
        # A custom run function defines its own scenarios and controllers.
        scenarios, configs, controllers = list(args.scenarios), {}, list(args.controllers)
    else:
        scenarios, configs = _scenarios(args.scenarios)
        controllers = _controllers(args.controllers)
    if args.seed_range:
        seeds = parse_seed_range(args.seed_range)
    else:
        n = (1 if ngsim else DEFAULT_SEEDS) if args.seeds is None else args.seeds
        if not 1 <= n <= SEED_MAX:
            raise UserError(f"--seeds {n}: give a number of seeds from 1 to {SEED_MAX} "
                            f"(seeds 0..N-1; a seed must be below {SEED_MAX})")
        seeds = range(n)
    if args.workers is not None and args.workers < 1:
        raise UserError(f"--workers must be at least 1, got {args.workers}")
    if args.timeout is not None and not args.timeout > 0:
        raise UserError(f"--timeout must be a positive number of seconds, got {args.timeout}")
    if args.end is not None and not args.end > 0:  # nan and <= 0; inf is allowed
        raise UserError(f"--end {args.end}: give a positive number of seconds (the simulation "
                        "end of every run), or inf: until the ego reaches the end of its road")
    overrides = parse_overrides(args.overrides)
    vary = parse_vary(args.vary)
    both = sorted(set(overrides) & set(vary))
    if both:
        raise UserError(f"{both[0]} is given with both --set and --vary; keep one")
    _check_size(len(scenarios), len(controllers), len(seeds), vary, ngsim is not None)
    if run_fn is None:
        from itertools import product

        for values in product(*vary.values()):
            _check_overrides({**overrides, **dict(zip(vary, values, strict=True))}, controllers)
        if ngsim is None:
            _check_scenario_files(scenarios, configs)
    try:
        if ngsim is not None:
            specs = _ngsim_specs(args, controllers, list(seeds), overrides, sumo_args)
            scenarios = list(dict.fromkeys(sp.scenario for sp in specs))
        else:
            specs = build_matrix(
                scenarios, controllers, seeds, overrides=overrides, vary=vary, end=args.end,
                sumo_args=sumo_args, configs=configs,
            )
    except ValueError as exc:
        raise UserError(str(exc)) from None
    if args.dry_run:
        try:
            scan = ResultStore(args.out).scan()
        except OSError as exc:
            raise UserError(f"--out {args.out!r}: cannot read the store ({exc}); make it "
                            "readable") from None
        status = scan.statuses
        keys = list(dict.fromkeys(s.key for s in specs))
        ok = sum(status.get(k) == "ok" for k in keys)
        bad = sum(status.get(k) == "failed" for k in keys)
        damaged = len(scan.damaged_keys & set(keys))
        todo = len(keys) - ok - (0 if args.retry_failed else bad)
        print(f"sweep (dry run): {len(keys)} runs ({len(scenarios)} scenarios x "
              f"{len(controllers)} controllers x {len(seeds)} seeds"
              f"{' x parameter sets' if vary else ''}): {ok} stored, {bad} stored as failed, "
              + (f"{damaged} stored with unreadable files (run again), " if damaged else "")
              + f"{todo} to run -> {args.out}")
        return 0
    # SIGTERM (a batch system's stop, `kill PID`) stops the sweep as Ctrl-C does: the pool is
    # shut down (its workers end with their current run) instead of being left running
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        summary = run_sweep(
            specs, args.out, workers=args.workers, scheduler=args.scheduler, run_fn=run_fn,
            retry_failed=args.retry_failed, progress=not args.no_progress,
            timeout_s=args.timeout,
        )
    except KeyboardInterrupt:
        print(f"sweep: stopped; every finished run is stored in {args.out}; run the same "
              "command again to resume", file=sys.stderr)
        raise
    finally:
        signal.signal(signal.SIGTERM, previous)
    _warn_mixed_code(args.out, specs)
    _say_damaged(summary.damaged)
    where = summary.scheduler or f"{summary.workers} local worker(s)"
    print(
        f"sweep: {summary.total} runs: {summary.skipped} already stored, {summary.done} done, "
        f"{summary.failed} failed, in {summary.elapsed_s:.1f} s ({summary.runs_per_s:.2f} runs/s "
        f"on {where}) -> {summary.out}"
    )
    status = ResultStore(args.out).statuses()
    failed = [s.key for s in specs if status.get(s.key) == "failed"]
    if failed:
        runs = ResultStore(args.out).load_runs().set_index("run_key")
        print(f"sweep: {len(failed)} run(s) of this matrix are stored as failed, e.g.:")
        for key in failed[:5]:
            err = (str(runs.at[key, "error"]).splitlines() or [""])[0][:200]
            print(f"  {key}: {err}")
        print("sweep: the tracebacks are in the `traceback` column of "
              f"{os.path.join(args.out, 'runs')}; re-run with --retry-failed to retry them")
        return 1
    return 0


def _check_store_readable(out: str) -> None:
    """Refuse an ``--out`` a dry run cannot read (it writes nothing, so it needs no more)."""
    from pathlib import Path

    path = Path(out)
    if path.exists() and not path.is_dir():
        raise UserError(f"--out {out!r} is an existing file, not a folder; give the folder of "
                        "a result store")
    runs = path / "runs"
    if runs.is_dir() and not os.access(runs, os.R_OK | os.X_OK):
        raise UserError(f"--out {out!r}: {str(runs)!r} is not readable; make it readable to "
                        "count its runs")


def _check_size(n_scenarios: int, n_controllers: int, n_seeds: int,
                vary: dict[str, list[str]], ngsim: bool) -> None:
    """Refuse a matrix of more than MAX_RUNS runs before any spec is built.

    With ``ngsim`` the number of segments is not known yet: the count is per segment.
    """
    import math

    n_sets = math.prod(len(v) for v in vary.values())
    n = (1 if ngsim else n_scenarios) * n_controllers * n_seeds * n_sets
    if n <= MAX_RUNS:
        return
    if ngsim:
        what = f"{n_controllers} controllers x {n_seeds} seeds per segment"
    else:
        what = f"{n_scenarios} scenarios x {n_controllers} controllers x {n_seeds} seeds"
    if vary:
        what += f" x {n_sets} parameter sets"
    raise UserError(f"this sweep would be {'at least ' if ngsim else ''}{n:,} runs ({what}); "
                    f"one sweep is at most {MAX_RUNS:,} runs: give fewer seeds, or split it "
                    "with --seed-range into several sweeps into the same --out")


def _ngsim_specs(args: argparse.Namespace, controllers: list[str], seeds: list[int],
                 overrides: dict[str, str], sumo_args: tuple[str, ...]) -> list:
    """The runs of ``--ngsim``: segments, or replaced drivers with --ngsim-replace."""
    import math

    from ngsim_import.replay import parse_window
    from ngsim_import.segments import SegmentParams
    from ngsim_import.sweep import replace_specs, segment_specs

    if args.segments is not None and args.segments < 1:
        raise UserError(f"--segments {args.segments}: must be at least 1")
    common = dict(period=args.period, overrides=overrides, end=args.end,
                  sumo_args=sumo_args, handover=args.handover)
    if args.ngsim_replace:
        window = parse_window(args.window)
        if window is not None and not (0 <= window[0] < window[1] and math.isfinite(window[1])):
            raise UserError(f"--window {args.window}: need 0 <= START < END (seconds)")
        return replace_specs(args.ngsim, controllers, seeds, window=window,
                             min_present=args.min_present, n_vehicles=args.segments, **common)
    if args.window is not None:
        raise UserError("--window is for --ngsim-replace; segments start where they start")
    for flag, v, low in (("--min-dv", args.min_dv, 0.0), ("--radius", args.radius, None),
                         ("--min-duration", args.min_duration, None)):
        if not (math.isfinite(v) and (v >= low if low is not None else v > 0)):
            raise UserError(f"{flag} {v}: must be a finite number {'>= 0' if low == 0 else '> 0'}")
    prm = SegmentParams(min_dv=args.min_dv, radius=args.radius, min_duration=args.min_duration)
    return segment_specs(args.ngsim, controllers, seeds, params=prm, n_segments=args.segments,
                         **common)


def _say_damaged(damaged: dict[str, str]) -> None:
    """Name the stored runs that were run again because their files could not be read."""
    import sys

    if not damaged:
        return
    print(f"sweep: {len(damaged)} stored run(s) had unreadable files and were run again:",
          file=sys.stderr)
    for reason in list(damaged.values())[:5]:
        print(f"  {reason}", file=sys.stderr)
    if len(damaged) > 5:
        print(f"  ... and {len(damaged) - 5} more", file=sys.stderr)


def _warn_mixed_code(out: str, specs) -> None:
    """Say so when stored runs of this matrix come from other code than the current one."""
    import sys

    from erpf_sumo.sweep.execute import code_fingerprint
    from erpf_sumo.sweep.store import ResultStore

    runs = ResultStore(out).load_runs()
    if "code" not in runs.columns or runs.empty:
        return
    keys = {s.key for s in specs}
    mine = runs[runs["run_key"].isin(keys) & runs["code"].notna()]
    other = mine[mine["code"] != code_fingerprint()]
    if len(other):
        print(f"sweep: warning: {len(other)} of the {len(mine)} stored runs of this matrix were "
              f"made by other code than the current one (code {code_fingerprint()}); they were "
              "kept, since code is not part of the run key. Sweep into a fresh --out to redo "
              "them all.", file=sys.stderr)


def _scenarios(names: list[str] | None) -> tuple[list[str], dict[str, str]]:
    from pathlib import Path

    from erpf_sumo.scenarios import PAPER_SCENARIOS, SCENARIO_GROUPS, resolve_config

    if not names:
        return list(PAPER_SCENARIOS), {}
    out: list[str] = []
    configs: dict[str, str] = {}
    names = [n for name in names for n in SCENARIO_GROUPS.get(name, (name,))]
    for name in names:
        path = Path(name)
        if name.endswith(".sumocfg"):
            if not path.is_file():
                raise UserError(f"--scenarios: no such SUMO config file {name!r}")
            out.append(path.stem)
            configs[path.stem] = str(path.resolve())
            continue
        try:
            resolve_config(name)
        except Exception as exc:
            raise UserError(
                f"--scenarios: unknown scenario {name!r} ({exc}); valid: "
                f"{', '.join(PAPER_SCENARIOS)}, a group ({', '.join(SCENARIO_GROUPS)}), or a "
                "path to a .sumocfg file"
            ) from None
        out.append(name)
    if len(set(out)) != len(out):
        raise UserError(f"--scenarios names a scenario twice: {out}")
    return out, configs


def _check_scenario_files(scenarios: list[str], configs: dict[str, str]) -> None:
    """Each scenario's config, route files and net as the runner reads them before SUMO
    starts (:func:`erpf_sumo.sim.scenario.read_scenario`), so that a malformed or missing
    file is one error before anything runs, not a failed run per controller and seed."""
    from erpf_sumo.scenarios import resolve_config
    from erpf_sumo.sim.scenario import read_scenario

    for name in scenarios:
        config = configs.get(name) or resolve_config(name)
        try:
            read_scenario(config)
        except UserError as exc:
            raise UserError(f"--scenarios {name}: {exc}") from None


def _controllers(names: list[str] | None) -> list[str]:
    from erpf_sumo.control import available

    valid = available()
    if not names:
        return valid
    bad = [n for n in names if n not in valid]
    if bad:
        raise UserError(f"--controllers: unknown {', '.join(bad)}; valid: {', '.join(valid)}")
    if len(set(names)) != len(names):
        raise UserError(f"--controllers names a controller twice: {names}")
    return list(names)


def _check_overrides(overrides: dict[str, str], controllers: list[str]) -> None:
    """Refuse unknown parameter names and bad values before starting hundreds of runs."""
    from erpf_sumo.sweep.spec import controller_overrides

    scopes = sorted({k.partition(":")[0] for k in overrides if ":" in k})
    stray = [s for s in scopes if s not in controllers]
    if stray:
        raise UserError(
            f"--set {stray[0]}:...: controller {stray[0]!r} is not in this sweep "
            f"(--controllers {' '.join(controllers)})"
        )
    from erpf_sumo.control.controllers import build_params, controller_params
    from erpf_sumo.sim.params import ScenarioParams

    scen_names = set(ScenarioParams.names())
    for ctrl in controllers:
        ov = controller_overrides(overrides, ctrl)
        try:
            known = set(controller_params(ctrl))
        except ValueError:  # a controller registered outside the built-in module
            continue
        unknown = [k for k in ov if k not in known and k not in scen_names]
        if unknown:
            raise UserError(
                f"--set {unknown[0]}: not a parameter of controller {ctrl!r} nor of the "
                f"scenario; if only some controllers have it, scope it: "
                f"--set CONTROLLER:{unknown[0]}=VALUE (`erpf-sumo run --help` lists parameters)"
            )
        try:
            build_params(ctrl, {k: v for k, v in ov.items() if k not in scen_names})
            ScenarioParams().with_values({k: v for k, v in ov.items() if k in scen_names})
        except (ValueError, TypeError, UserError) as exc:
            raise UserError(f"--set (controller {ctrl}): {exc}") from None


def _load_runner(text: str):
    from erpf_sumo.sweep.execute import load_runner

    return load_runner(text)
