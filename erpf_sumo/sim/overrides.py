"""``--set`` and ``<param>`` values split into scenario and controller parameters.

Scenario parameters are :class:`~erpf_sumo.sim.params.ScenarioParams` fields; every other
name must be a parameter of the chosen controller (its registry entry lists them), so a
misspelt key is an error naming both lists, never a silently ignored setting.
"""

from __future__ import annotations

from collections.abc import Mapping

from erpf_sumo.control.base import available
from erpf_sumo.control.controllers import controller_params
from erpf_sumo.errors import UserError
from erpf_sumo.sim.params import ScenarioParams


def split_overrides(
    values: Mapping[str, str], controller: str, source: str
) -> tuple[dict[str, str], dict[str, str]]:
    """Split ``values`` into scenario and controller parameters (unknown names: UserError)."""
    scen_names = ScenarioParams.names()
    ctrl_names: list[str] | None
    try:
        ctrl_names = list(controller_params(controller))
    except ValueError as exc:
        # A controller registered elsewhere (not listed by the built-in module) gets its
        # parameters checked by its own factory.
        if controller not in available():
            raise UserError(str(exc)) from None
        ctrl_names = None
    scen: dict[str, str] = {}
    ctrl: dict[str, str] = {}
    for key, val in values.items():
        if key in scen_names:
            scen[key] = val
        elif ctrl_names is None or key in ctrl_names:
            ctrl[key] = val
        else:
            raise UserError(
                f"{source}: unknown parameter {key!r}. Scenario parameters: "
                f"{', '.join(scen_names)}. Parameters of controller {controller!r}: "
                f"{', '.join(ctrl_names) or 'none'}"
            )
    return scen, ctrl


def controller_param_names(controller: str) -> list[str]:
    """Parameter names the built-in controller module lists for ``controller`` ([] if none)."""
    try:
        return list(controller_params(controller))
    except ValueError:
        return []
