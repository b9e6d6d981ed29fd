"""``erpf-sumo run``: one closed-loop simulation of a scenario (thin layer over the runner)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

_EXIT_SIMULATION_ERROR = 3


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
                   help="controller name (mpc, rpf, cbf, erpf-basic, erpf; default erpf)")
    p.add_argument("--ego", default="ego", help="the ego's vehicle id (default ego)")
    p.add_argument("--seed", type=int, default=0, help="SUMO and HDV random seed (default 0)")
    p.add_argument("--end", type=float, default=None, metavar="SECONDS",
                   help="simulation end [s] (default: the scenario's own)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="write summary.json, steps.parquet and neighbours.parquet here")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario, controller or risk parameter (repeatable)")
    p.add_argument("--gui", action="store_true", help="watch it in sumo-gui (through traci)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--list-params", action="store_true",
                   help="list the scenario parameters and those of --controller, then exit")
    p.set_defaults(func=_run)


def parse_sets(items: list[str]) -> dict[str, str]:
    """Repeated ``--set KEY=VALUE`` options -> dict (the last of a repeated key wins).

    Shared by ``erpf-sumo run`` and ``erpf-sumo replay``. Raises UserError on a malformed item.
    """
    from erpf_sumo.errors import UserError

    out: dict[str, str] = {}
    for item in items:
        key, sep, val = item.partition("=")
        if not sep or not key.strip():
            raise UserError(f"--set {item!r}: expected KEY=VALUE, e.g. --set v_ref=30")
        out[key.strip()] = val.strip()
    return out


def format_summary(summary: dict[str, Any]) -> str:
    """The summary as an aligned two-column table."""
    rows = []
    for key, val in summary.items():
        if isinstance(val, float):
            text = f"{val:.4g}" if abs(val) < 1e4 else f"{val:.1f}"
        elif val is None or val == "":
            text = "-"
        else:
            text = str(val)
        rows.append((key, text))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def list_params(controller: str) -> str:
    """Every name ``--set`` accepts: scenario parameters, then the controller's."""
    from erpf_sumo.errors import UserError
    from erpf_sumo.sim.params import param_docs

    lines = ["Scenario parameters (<param> on the ego in the route file, or --set):"]
    for name, (default, doc) in param_docs().items():
        lines.append(f"  {name} = {default!r}\n      {doc}")
    try:
        from erpf_sumo.control.controllers import controller_params

        ctrl = controller_params(controller)
    except ImportError:
        ctrl = {}
    except ValueError as exc:
        raise UserError(str(exc)) from None
    lines.append(f"\nParameters of controller {controller!r} (--set NAME=VALUE):")
    lines.extend(f"  {k} = {v!r}" for k, v in ctrl.items())
    return "\n".join(lines)


def _run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from erpf_sumo.errors import UserError
    from erpf_sumo.scenarios import resolve_config
    from erpf_sumo.sim.runner import RunConfig, SimulationError, run_scenario, write_outputs

    if args.list_params:
        print(list_params(args.controller))
        return 0
    if args.config is None:
        raise UserError("CONFIG is missing: give a .sumocfg, nets/NAME.sumocfg or a bundled "
                        "scenario name (e.g. highway3)")
    if args.end is not None and not args.end > 0:
        raise UserError(f"--end {args.end}: must be > 0 seconds")
    cfg = RunConfig(
        config=resolve_config(args.config),
        controller=args.controller,
        ego_id=args.ego,
        seed=args.seed,
        end=args.end,
        overrides=parse_sets(args.overrides),
        sumo_args=tuple(getattr(args, "sumo_args", ()) or ()),
        gui=args.gui,
    )
    progress = not args.no_progress and sys.stderr.isatty()
    try:
        result = run_scenario(cfg, progress=progress)
    except SimulationError as exc:
        if exc.partial is not None and args.out:
            write_outputs(exc.partial, Path(args.out))
            print(f"partial logs written to {args.out}", file=sys.stderr)
        print(f"erpf-sumo run: simulation error: {exc}", file=sys.stderr)
        return _EXIT_SIMULATION_ERROR
    print(format_summary(result.summary))
    if args.out:
        write_outputs(result, Path(args.out))
        print(f"\nwrote {Path(args.out) / 'summary.json'}, steps.parquet, neighbours.parquet")
    return 0
