"""``erpf-sumo run``: one closed-loop simulation of a scenario (thin layer over the runner)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from erpf_sumo.outputs import format_summary, seed_arg
from erpf_sumo.sim.overrides import parse_sets

_EXIT_SIMULATION_ERROR = 3
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports a process stopped by Ctrl-C


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "run",
        help="run one scenario in SUMO with a controller and print its summary",
        description=(
            "Run CONFIG (a .sumocfg; nets/NAME.sumocfg or NAME for a bundled scenario) with "
            "the ego driven by a controller. Everything after a bare `--` goes to SUMO "
            "unchanged (e.g. -- --fcd-output fcd.xml)."
        ),
    )
    p.add_argument("config", metavar="CONFIG", nargs="?",
                   help="a .sumocfg, nets/NAME.sumocfg or NAME")
    p.add_argument("--controller", default="erpf",
                   help="a registered controller (default erpf; an unknown name lists them)")
    p.add_argument("--ego", default="ego", help="the ego's vehicle id (default ego)")
    p.add_argument("--seed", type=seed_arg, default=0,
                   help="SUMO and HDV random seed, 0 to 2147483647 (default 0)")
    p.add_argument("--end", type=_end_arg, default=None, metavar="SECONDS",
                   help="simulation end [s] (default: the scenario's own); inf: until the "
                        "ego reaches the end of its road")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="write summary.json, steps.parquet, neighbours.parquet and "
                        "lanes.parquet (the road along the route) here")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario, controller or risk parameter (repeatable)")
    p.add_argument("--gui", action="store_true", help="watch it in sumo-gui (through traci)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--list-params", action="store_true",
                   help="list the scenario parameters and those of --controller, then exit")
    p.set_defaults(func=_run)


def _end_arg(text: str) -> float:
    """argparse ``type=`` for --end: a number of seconds > 0, or inf."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds (or inf)") \
            from None
    if not value > 0:  # nan and <= 0
        raise argparse.ArgumentTypeError(f"{text!r}: must be > 0 seconds (or inf)")
    return value


def list_params(controller: str) -> str:
    """Every name ``--set`` accepts: scenario parameters, then the controller's."""
    from erpf_sumo.errors import UserError
    from erpf_sumo.sim.params import param_docs

    lines = ["Scenario parameters (<param> on the ego in the route file, or --set):"]
    for name, (default, doc) in param_docs().items():
        lines.append(f"  {name} = {default!r}\n      {doc}")
    from erpf_sumo.control.base import available
    from erpf_sumo.control.controllers import controller_params

    try:
        ctrl = controller_params(controller)
    except ValueError as exc:
        if controller not in available():
            raise UserError(f"unknown controller {controller!r}; valid controllers: "
                            f"{', '.join(available())}") from exc
        ctrl = {}  # registered outside the built-in module (the sumo driver): none listed
    lines.append(f"\nParameters of controller {controller!r} (--set NAME=VALUE):")
    lines.extend(f"  {k} = {v!r}" for k, v in ctrl.items())
    return "\n".join(lines)


def print_warnings(command: str, warnings: list[str]) -> None:
    """A run's warnings on stderr, one line each."""
    for text in warnings:
        print(f"erpf-sumo {command}: warning: {text}", file=sys.stderr)


def out_arg(value: str | None, flag: str = "--out") -> Any:
    """``--out`` checked before any work (:func:`erpf_sumo.outputs.check_out_dir`), or None
    when not given; an empty path is refused (it would write nothing, silently)."""
    from erpf_sumo.errors import UserError
    from erpf_sumo.outputs import check_out_dir

    if value is None:
        return None
    if not value.strip():
        raise UserError(f"{flag} {value!r} is empty; give a folder path (it is created if "
                        "missing), or leave out " + flag)
    return check_out_dir(value, flag)


def save_partial(command: str, partial: Any, out: Any) -> None:
    """A failed run's logs so far: its warnings on stderr, the logs to ``out`` (when given)
    and a line saying so."""
    if partial is None:
        return
    print_warnings(command, partial.warnings)
    if out is not None:
        save(partial, out, "partial logs")
        print(f"partial logs written to {out}", file=sys.stderr)


def report_interrupt(command: str, exc: BaseException, out: Any) -> int:
    """Ctrl-C during a run (a :class:`~erpf_sumo.sim.runner.SimulationInterrupted`): its
    warnings on stderr, the logs so far (``exc.partial``) written to ``out``, one line
    saying where they are; returns exit code 130."""
    partial = getattr(exc, "partial", None)
    if partial is None:
        where = "nothing was logged"
    elif out is None:
        where = "no --out given, so its logs are not kept"
    else:
        print_warnings(command, partial.warnings)
        save(partial, out, "partial logs")
        where = f"the logs up to then are in {out} (summary status 'interrupted')"
    print(f"erpf-sumo {command}: {exc or 'interrupted'}; {where}", file=sys.stderr)
    return EXIT_INTERRUPTED


def save(result: Any, out: Any, what: str) -> None:
    """``write_outputs`` with a full disk or a vanished folder worded as one line."""
    from erpf_sumo.errors import UserError
    from erpf_sumo.sim.runner import write_outputs

    try:
        write_outputs(result, out)
    except OSError as exc:
        raise UserError(f"--out {str(out)!r}: writing the {what} failed ({exc}); the folder "
                        "keeps its previous files; free some space or choose another "
                        "folder") from None


def _run(args: argparse.Namespace) -> int:
    from erpf_sumo.errors import UserError
    from erpf_sumo.scenarios import resolve_config
    from erpf_sumo.sim.runner import (
        RunConfig,
        SimulationError,
        SimulationInterrupted,
        run_scenario,
    )
    from erpf_sumo.sim.sumo_options import check_user_args

    if args.list_params:
        print(list_params(args.controller))
        return 0
    if args.config is None:
        raise UserError("CONFIG is missing: give a .sumocfg, nets/NAME.sumocfg or a bundled "
                        "scenario name (e.g. highway3)")
    out = out_arg(args.out)
    sumo_args = tuple(getattr(args, "sumo_args", ()) or ())
    check_user_args(sumo_args)
    cfg = RunConfig(
        config=resolve_config(args.config),
        controller=args.controller,
        ego_id=args.ego,
        seed=args.seed,
        end=args.end,
        overrides=parse_sets(args.overrides),
        sumo_args=sumo_args,
        gui=args.gui,
    )
    progress = not args.no_progress and sys.stderr.isatty()
    try:
        result = run_scenario(cfg, progress=progress)
    except SimulationError as exc:
        save_partial("run", exc.partial, out)
        print(f"erpf-sumo run: simulation error: {exc}", file=sys.stderr)
        return _EXIT_SIMULATION_ERROR
    except SimulationInterrupted as exc:
        return report_interrupt("run", exc, out)
    print_warnings("run", result.warnings)
    print(format_summary(result.summary))
    if out is not None:
        save(result, out, "results")
        print(f"\nwrote {out / 'summary.json'}, steps.parquet, neighbours.parquet, "
              f"lanes.parquet (figures: erpf-sumo plot {out})")
    return 0
