"""Rebuild every ``sumo_nets/src/*.netccfg`` with netconvert (``make nets``).

Generic: any ``.netccfg`` dropped into ``sumo_nets/src/`` is built; its ``<output-file>``
(relative to the .netccfg) decides where the net goes.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from erpf_sumo.errors import UserError
from erpf_sumo.scenarios import nets_dir


def find_netconvert() -> Path:
    """netconvert from the eclipse-sumo wheel, beside the Python executable, or on PATH."""
    cands: list[Path] = []
    try:
        import sumo  # the eclipse-sumo wheel

        cands.append(Path(sumo.SUMO_HOME) / "bin" / "netconvert")
    except ImportError:
        pass
    cands.append(Path(sys.executable).parent / "netconvert")
    found = shutil.which("netconvert")
    if found:
        cands.append(Path(found))
    for c in cands:
        if c.is_file():
            return c
    raise UserError("netconvert not found: install eclipse-sumo (pip) or put SUMO's bin on PATH")


def build_all(src: Path | None = None) -> list[Path]:
    """Run netconvert on every ``*.netccfg`` in ``src`` (default ``sumo_nets/src``).

    Returns
    -------
    list[Path]
        The .netccfg files built.

    Raises
    ------
    UserError
        netconvert missing or failing (its message is included).
    """
    src = src or nets_dir() / "src"
    cfgs = sorted(Path(src).glob("*.netccfg"))
    if not cfgs:
        raise UserError(f"no *.netccfg files in {src}")
    exe = find_netconvert()
    for cfg in cfgs:
        proc = subprocess.run([str(exe), "-c", cfg.name], cwd=cfg.parent, capture_output=True,
                              text=True, check=False)
        if proc.returncode != 0:
            raise UserError(f"netconvert failed on {cfg}: {proc.stderr.strip() or proc.stdout}")
    return cfgs


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--src", type=Path, default=None, help="folder of .netccfg files")
    args = parser.parse_args(argv)
    try:
        for cfg in build_all(args.src):
            print(f"built {cfg}")
    except UserError as exc:
        print(f"build_nets: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
