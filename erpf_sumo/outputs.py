"""Checks of user-given seeds and output folders, and atomic writes of a run's files.

Shared by every command that writes results (``run``, ``replay``, ``sweep``, ``ngsim``), so
that a bad ``--out`` is refused *before* any work is done and a folder the user owns is
never deleted or half-written:

- :func:`check_seed` validates a seed once, up front (SUMO takes 0 <= seed < 2**31).
- :func:`check_out_dir` refuses an ``--out`` that is a file or cannot be written.
- :func:`atomic_dir` writes a folder's files into a temporary sibling and moves them in
  place only when every file is complete, so a full disk leaves the previous files (or
  none), never a new ``summary.json`` beside a truncated log.
- :func:`format_summary` prints a run's summary as the commands show it.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from erpf_sumo.errors import UserError

SEED_MAX = 2**31  # SUMO's --seed is a 32-bit signed int


def check_seed(seed: object, flag: str = "--seed") -> int:
    """``seed`` as an int in [0, 2**31); :class:`UserError` naming ``flag`` otherwise."""
    try:
        value = int(str(seed).strip(), 10) if not isinstance(seed, int) else int(seed)
    except ValueError:
        raise UserError(f"{flag} {seed!r}: expected a whole number from 0 to "
                        f"{SEED_MAX - 1}") from None
    if isinstance(seed, bool) or not 0 <= value < SEED_MAX:
        raise UserError(f"{flag} {seed!r}: a seed must be from 0 to {SEED_MAX - 1} "
                        "(SUMO's --seed is a 32-bit signed integer)")
    return value


def seed_arg(text: str) -> int:
    """argparse ``type=`` for a seed: argparse prints the message and exits with 2."""
    import argparse

    try:
        return check_seed(text)
    except UserError as exc:
        raise argparse.ArgumentTypeError(str(exc).split(": ", 1)[-1]) from None


def check_out_dir(out: str | Path, flag: str = "--out") -> Path:
    """Refuse an output folder that cannot be used, before any work is done.

    ``out`` may exist (as a folder) or not; the nearest existing ancestor must be a
    writable folder. Returns ``out`` as a Path. Nothing is created.
    """
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise UserError(f"{flag} {str(out)!r} is an existing file, not a folder; give a "
                        "folder path (it is created if missing)")
    probe = path
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise UserError(f"{flag} {str(out)!r}: {str(probe)!r} is a file, so the folder "
                        "cannot be created there")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise UserError(f"{flag} {str(out)!r}: {str(probe)!r} is not writable; choose a "
                        "folder you can write to")
    return path


@contextmanager
def atomic_dir(out: str | Path) -> Iterator[Path]:
    """Yield a temporary folder beside ``out``; on success move its files into ``out``.

    Files already in ``out`` that the block did not write are kept; those it wrote are
    replaced. Each file is renamed into place (atomic on one filesystem) only after all of
    them were written, so an error while writing (a full disk) leaves ``out`` as it was.
    """
    target = Path(out)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-", dir=target.parent))
    try:
        yield tmp
        target.mkdir(parents=True, exist_ok=True)
        for item in sorted(tmp.iterdir()):
            os.replace(item, target / item.name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def format_summary(summary: dict[str, object]) -> str:
    """A run's summary as an aligned two-column table (floats to 4 significant digits,
    empty values as ``-``)."""
    rows = []
    for key, val in summary.items():
        if isinstance(val, float):
            text = f"{val:.4g}" if abs(val) < 1e4 else f"{val:.1f}"
        elif val is None or val == "":
            text = "-"
        else:
            text = str(val)
        rows.append((key, text))
    width = max((len(k) for k, _ in rows), default=0)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)
