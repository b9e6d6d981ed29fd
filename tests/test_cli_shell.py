"""The CLI shell: help, version, missing command, `--` pass-through."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from erpf_sumo import __version__, cli
from erpf_sumo.cli import COMMANDS, build_parser, main


def test_version(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert __version__ in capsys.readouterr().out


def test_no_command_prints_help_and_fails(capsys) -> None:
    assert main([]) == 2
    assert "usage: erpf-sumo" in capsys.readouterr().out


def test_console_script_help_runs() -> None:
    out = subprocess.run([sys.executable, "-m", "erpf_sumo.cli", "--help"],
                         capture_output=True, text=True, check=True)
    assert "erpf-sumo" in out.stdout


def _subcommands(parser) -> list[str]:
    (sub,) = (a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return list(sub.choices)


def test_every_subcommand_is_registered() -> None:
    parser = build_parser()
    assert parser.prog == "erpf-sumo"
    assert _subcommands(parser) == list(COMMANDS)
    assert COMMANDS == ("run", "ngsim", "replay", "sweep", "report", "figures", "plot")


def test_a_missing_subcommand_module_fails_loudly(monkeypatch) -> None:
    monkeypatch.setattr(cli, "_SUBCOMMANDS", (*cli._SUBCOMMANDS, "erpf_sumo.no_such_cli"))
    with pytest.raises(ModuleNotFoundError, match="erpf_sumo.no_such_cli"):
        build_parser()
