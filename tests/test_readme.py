"""The README's Python code blocks run as written from the repository root, and the README
stays a front page."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def python_blocks(text: str) -> list[str]:
    """The bodies of the ```python fenced blocks, in order."""
    return re.findall(r"^```python\n(.*?)^```[ \t]*$", text, flags=re.S | re.M)


def test_python_blocks_are_found() -> None:
    text = "a\n```python\nx = 1\n```\n```sh\nls\n```\n```python\ny = 2\n```\n"
    assert python_blocks(text) == ["x = 1\n", "y = 2\n"]


@pytest.mark.sumo
@pytest.mark.parametrize("index", range(len(python_blocks(README.read_text()))))
def test_readme_python_block_runs(index: int) -> None:
    code = python_blocks(README.read_text())[index]
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, f"README python block {index + 1} failed:\n{out.stderr}"
    assert "Traceback" not in out.stderr
    assert out.stdout.strip(), "README python blocks print what they show"


def test_readme_has_python_and_stays_short() -> None:
    text = README.read_text()
    assert len(python_blocks(text)) >= 1
    assert len(text.encode()) <= 12_000
