"""A non-editable install of the package runs a bundled scenario from an empty folder.

The wheel is built from a copy of the source tree (what ``pip install .`` builds), installed
with pip into a fresh venv, which gets the test environment's third-party packages through a
``.pth`` line (the locked dependencies, not installed again); then ``erpf-sumo run highway3``
runs in an empty folder, far from the checkout.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import sysconfig
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md", "erpf_sumo",
           "ngsim_import", "sumo_nets", "routes")


def _build_isolation_needed() -> bool:
    """pip builds in this environment if it has pyproject.toml's build requirements."""
    try:
        major = int(metadata.version("setuptools").split(".")[0])
        metadata.version("wheel")
    except metadata.PackageNotFoundError:
        return True
    return major < 77


def _run(cmd: list[str], **kw) -> subprocess.CompletedProcess:
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300, **kw)
    assert out.returncode == 0, f"{' '.join(cmd)}\n{out.stdout[-2000:]}\n{out.stderr[-2000:]}"
    return out


@pytest.mark.sumo
def test_wheel_runs_a_bundled_scenario_from_an_empty_folder(tmp_path: Path) -> None:
    src = tmp_path / "src"
    src.mkdir()
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name,
                            ignore=shutil.ignore_patterns("__pycache__", "*.egg-info", "src"))
        else:
            shutil.copy2(ROOT / name, src / name)
    wheels = tmp_path / "wheels"
    build = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(wheels)]
    if not _build_isolation_needed():
        build.append("--no-build-isolation")
    _run([*build, str(src)])
    (wheel,) = wheels.glob("erpf_sumo-*.whl")

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)])
    python = venv / "bin" / "python"
    site = Path(_run([str(python), "-c", "import sysconfig; print(sysconfig.get_path("
                      "'purelib'))"]).stdout.strip())
    # the dependencies: this environment's site-packages as a plain path entry (its own .pth
    # files, among them an editable erpf_sumo, are not processed)
    (site / "deps.pth").write_text(sysconfig.get_path("purelib") + "\n")
    _run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps",
          "--no-index", "--quiet", str(wheel)])

    empty = tmp_path / "elsewhere"
    empty.mkdir()
    where = _run([str(python), "-c", "import erpf_sumo.scenarios as s; print(s.__file__); "
                  "print(s.nets_dir()); print(' '.join(s.bundled()))"], cwd=empty)
    module, nets, names = where.stdout.splitlines()
    assert Path(module).is_relative_to(site)
    assert Path(nets) == site / "erpf_sumo" / "_bundled" / "sumo_nets"
    assert set(names.split()) >= {"highway3", "lane_change", "curve", "merge", "lane_drop"}

    run = _run([str(venv / "bin" / "erpf-sumo"), "run", "highway3", "--end", "2", "--out",
                "run", "--no-progress"], cwd=empty)
    assert "completed" in run.stdout
    summary = json.loads((empty / "run" / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert summary["collisions"] == 0
    assert sorted(p.name for p in empty.iterdir()) == ["run"]
    # the same run as from the checkout, to the last bit of its metrics
    _run([sys.executable, "-m", "erpf_sumo.cli", "run", "highway3", "--end", "2", "--out",
          str(tmp_path / "checkout_run"), "--no-progress"], cwd=ROOT)
    ref = json.loads((tmp_path / "checkout_run" / "summary.json").read_text())
    for key in ("steps", "min_clearance_m", "mean_speed_mps", "rms_jerk_mps3", "progress_m"):
        assert summary[key] == ref[key], key
    assert summary["steps"] == 19  # control steps from t = 0.1 s (the ego departed) to 2 s


def test_a_checkout_uses_its_own_scenarios() -> None:
    from erpf_sumo import scenarios

    assert scenarios.data_root() == ROOT
    assert scenarios.nets_dir() == ROOT / "sumo_nets"
    assert scenarios.resolve_config("highway3") == ROOT / "sumo_nets" / "highway3.sumocfg"
