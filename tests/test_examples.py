"""examples/own_loop.py runs as written, from a folder of its own, and drives the ego."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.sumo
def test_own_loop_drives_highway3(tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "own_loop.py")],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    m = re.fullmatch(r"t=(\S+) s x=(\S+) m y=(\S+) m v=(\S+) m/s min clearance (\S+) m\n",
                     out.stdout)
    assert m, out.stdout
    t, x, y, v, clearance = map(float, m.groups())
    assert t == pytest.approx(5.0, abs=1e-9)
    # 5 s from x = 0 at 28 m/s (v_ref 28): 140 m, within 15 m whatever the manoeuvre
    assert x == pytest.approx(140.0, abs=15.0)
    assert 20.0 <= v <= 35.0
    assert 0.0 < y < 10.5  # on the three 3.5 m lanes
    assert clearance >= 2.0  # the controller's clearance goal, against SUMO's traffic
    assert list(tmp_path.iterdir()) == []  # writes nothing where it runs


def test_own_loop_is_short() -> None:
    lines = (ROOT / "examples" / "own_loop.py").read_text().splitlines()
    assert len(lines) < 40
