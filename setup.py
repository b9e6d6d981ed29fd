"""Build hook: the bundled scenarios ship inside the package.

The repository keeps them at its root (``sumo_nets/*.sumocfg``, ``sumo_nets/*.net.xml``,
``routes/*.rou.xml``); a build copies them into ``erpf_sumo/_bundled/`` with the same
relative layout (each .sumocfg names ``../routes/...``), so an installed ``erpf-sumo run
highway3`` works from any folder. :func:`erpf_sumo.scenarios.nets_dir` finds them in the
checkout first, else in the package. Everything else is configured in pyproject.toml.
"""

from __future__ import annotations

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
BUNDLED: dict[str, tuple[str, ...]] = {
    "sumo_nets": ("*.sumocfg", "*.net.xml"),
    "routes": ("*.rou.xml",),
}


class BuildPyWithScenarios(build_py):
    """``build_py``, plus the scenario files into ``<build_lib>/erpf_sumo/_bundled/``."""

    def run(self) -> None:
        super().run()
        for folder, patterns in BUNDLED.items():
            files = sorted(p for pattern in patterns for p in (ROOT / folder).glob(pattern))
            if not files:
                raise SystemExit(f"setup.py: no {', '.join(patterns)} in {ROOT / folder}")
            dest = Path(self.build_lib) / "erpf_sumo" / "_bundled" / folder
            self.mkpath(str(dest))
            for src in files:
                self.copy_file(str(src), str(dest / src.name))


setup(cmdclass={"build_py": BuildPyWithScenarios})
