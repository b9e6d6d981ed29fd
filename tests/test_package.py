"""The package namespace: the public API by name, nothing heavy imported by ``import erpf_sumo``."""

from __future__ import annotations

import subprocess
import sys

import pytest

import erpf_sumo


def test_import_loads_no_numpy_or_sumo() -> None:
    code = ("import sys, erpf_sumo; heavy = {'numpy', 'libsumo', 'traci', 'osqp', 'pandas'}; "
            "print(sorted(heavy & set(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"


def test_public_names_are_the_library_objects() -> None:
    from erpf_sumo.control import available, make_controller
    from erpf_sumo.sim.coupling import EgoCoupling
    from erpf_sumo.sim.runner import RunConfig, run_scenario

    assert erpf_sumo.RunConfig is RunConfig
    assert erpf_sumo.run_scenario is run_scenario
    assert erpf_sumo.make_controller is make_controller
    assert erpf_sumo.available is available
    assert erpf_sumo.EgoCoupling is EgoCoupling
    assert set(erpf_sumo.__all__) == {"__version__", "RunConfig", "run_scenario",
                                      "make_controller", "available", "EgoCoupling"}
    assert set(erpf_sumo.__all__) <= set(dir(erpf_sumo))


def test_unknown_name_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="no attribute 'RunConfg'"):
        erpf_sumo.RunConfg  # noqa: B018
