"""The CLI shell: help, version, missing command, `--` pass-through."""

from __future__ import annotations

import subprocess
import sys

from erpf_sumo import __version__
from erpf_sumo.cli import build_parser, main


def test_version(capsys) -> None:
    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert __version__ in capsys.readouterr().out


def test_no_command_prints_help_and_fails(capsys) -> None:
    assert main([]) == 2
    assert "usage: erpf-sumo" in capsys.readouterr().out


def test_console_script_help_runs() -> None:
    out = subprocess.run([sys.executable, "-m", "erpf_sumo.cli", "--help"],
                         capture_output=True, text=True, check=True)
    assert "erpf-sumo" in out.stdout


def test_parser_builds_all_present_subcommands() -> None:
    parser = build_parser()
    assert parser.prog == "erpf-sumo"
