"""``erpf-sumo``: a thin command-line layer over library calls.

Each subcommand lives beside the code it drives and exposes ``register(subparsers)``,
which adds its parser and sets ``func`` (called with the parsed namespace, returning an
exit code). Registration imports only argparse-level code; heavy modules (libsumo, osqp,
matplotlib) are imported inside the handlers.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

from erpf_sumo.errors import UserError

# Subcommand modules, in the order the subcommands appear in --help; together they
# register COMMANDS.
_SUBCOMMANDS: tuple[str, ...] = (
    "erpf_sumo.sim.cli",
    "ngsim_import.cli",
    "erpf_sumo.sweep.cli",
    "erpf_sumo.report.cli",
    "erpf_sumo.plots.cli",
)

COMMANDS: tuple[str, ...] = ("run", "ngsim", "replay", "sweep", "report", "figures", "plot")
"""Every subcommand of ``erpf-sumo``, in --help order."""


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one line (no usage block), exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="erpf-sumo",
        description=(
            "Risk-aware ERPF-MPC planning against SUMO traffic and NGSIM I-80 replays. "
            "Run `erpf-sumo COMMAND --help` for each command's options."
        ),
    )
    from erpf_sumo import __version__

    parser.add_argument("--version", action="version", version=f"erpf-sumo {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for modname in _SUBCOMMANDS:
        importlib.import_module(modname).register(sub)  # a missing module is a broken install
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args_list = list(sys.argv[1:] if argv is None else argv)
    # Everything after a bare `--` goes to SUMO unchanged.
    extra: list[str] = []
    if "--" in args_list:
        i = args_list.index("--")
        args_list, extra = args_list[:i], args_list[i + 1 :]
    args = parser.parse_args(args_list)
    args.sumo_args = extra
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"erpf-sumo {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"erpf-sumo {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
