"""``--set`` values: parsed (:func:`parse_sets`, for every command that takes them) and split
into scenario and controller parameters (:func:`split_overrides`).

Scenario parameters are :class:`~erpf_sumo.sim.params.ScenarioParams` fields; every other
name must be a parameter of the chosen controller (its registry entry lists them), so a
misspelt key is an error naming both lists, never a silently ignored setting.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from erpf_sumo.errors import UserError

# The parameter lists (controllers, ScenarioParams) are imported where they are used, so that
# the parser alone stays light (the CLI and the sweep's specs import it).


def parse_sets(items: Sequence[str]) -> dict[str, str]:
    """Repeated ``--set KEY=VALUE`` (or ``CONTROLLER:KEY=VALUE``) options -> dict.

    Keys and values are stripped; a value may contain ``=``. ``CONTROLLER:KEY`` scopes a
    parameter to one controller (``erpf-sumo sweep``; for one run it is an unknown name).

    Raises
    ------
    UserError
        An item without ``=`` or without a key, an empty scope or name, or a key given twice.
    """
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        scope, colon, name = key.partition(":")
        if not sep or not key or (colon and (not scope.strip() or not name.strip())):
            raise UserError(
                f"--set {item!r}: expected KEY=VALUE or CONTROLLER:KEY=VALUE "
                "(e.g. --set v_ref=30 or --set cbf:kappa=1.5)"
            )
        if colon:
            key = f"{scope.strip()}:{name.strip()}"
        if key in out:
            raise UserError(f"--set {key} is given twice ({out[key]!r} and {value.strip()!r}); "
                            "keep one")
        out[key] = value.strip()
    return out


def split_overrides(
    values: Mapping[str, str], controller: str, source: str
) -> tuple[dict[str, str], dict[str, str]]:
    """Split ``values`` into scenario and controller parameters (unknown names: UserError)."""
    from erpf_sumo.control.base import available
    from erpf_sumo.control.controllers import controller_params
    from erpf_sumo.sim.params import ScenarioParams

    scen_names = ScenarioParams.names()
    ctrl_names: list[str] | None
    try:
        ctrl_names = list(controller_params(controller))
    except ValueError as exc:
        # A controller registered elsewhere (not listed by the built-in module) gets its
        # parameters checked by its own factory.
        if controller not in available():
            raise UserError(f"unknown controller {controller!r}; valid controllers: "
                            f"{', '.join(available())}") from exc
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
    from erpf_sumo.control.controllers import controller_params

    try:
        return list(controller_params(controller))
    except ValueError:
        return []
