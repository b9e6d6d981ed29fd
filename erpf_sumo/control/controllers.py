"""Built-in controllers, registered by name.

============  ==================================================================
name          what it is
============  ==================================================================
mpc           tracking MPC only (no risk term); risk reported, not optimised
rpf           MPC + static RPF (eta == 1), no ellipses
cbf           tracking MPC + discrete-time CBF-QP safety filter on u_0
erpf-basic    MPC + RPF with history evolution factor (the paper's "Original")
erpf          MPC + RPF with history factor + adaptive risk ellipses ("Improved")
============  ==================================================================

``make_controller(name, **overrides)`` (in :mod:`.base`) calls the factories below; each
accepts every parameter of its groups by flat name (strings are converted by field type).
:func:`controller_params` lists them with their defaults.

The dataclass defaults are shared by every controller; :data:`TUNED_DEFAULTS` holds each
controller's own values of the parameters it was tuned on (docs/results.md: a grid on the
tuning seeds 1000-1019, picked by fewest collisions, then fewest runs below 2 m clearance,
then speed). An explicit override always wins over them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from erpf_sumo.control.base import register
from erpf_sumo.control.params import CBFParams, MPCParams, defaults_of, split_overrides
from erpf_sumo.risk.params import RiskParams

#: (use_history, use_ellipse) of the risk-in-the-cost controllers.
RISK_VARIANTS: dict[str, tuple[bool, bool]] = {
    "rpf": (False, False),
    "erpf-basic": (True, False),
    "erpf": (True, True),
}

_GROUPS: dict[str, dict[str, type]] = {
    "mpc": {"mpc": MPCParams, "risk": RiskParams},
    "rpf": {"mpc": MPCParams, "risk": RiskParams},
    "erpf-basic": {"mpc": MPCParams, "risk": RiskParams},
    "erpf": {"mpc": MPCParams, "risk": RiskParams},
    "cbf": {"mpc": MPCParams, "cbf": CBFParams, "risk": RiskParams},
}


#: Per-controller defaults from the tuning of docs/results.md (``bench/paper_run.py tune``,
#: with the clearance floor): every parameter the tuning varied for that
#: controller, at its pick (``tune_choice.json``), so a later change of a shared dataclass
#: default does not change a tuned controller; flat names, applied under any explicit
#: override. erpf's pick is the dataclass defaults but for vy_max (docs/results.md).
TUNED_DEFAULTS: dict[str, dict[str, object]] = {
    "mpc": {"q_y": 2.0, "multi_start_lanes": "target", "q_v": 0.05, "vy_max": 3.0},
    "rpf": {"gamma": 40.0, "distance": "clearance", "d_safe": 2.5, "headway": 0.5,
            "multi_start_lanes": "target", "vy_max": 3.0, "q_v": 0.05},
    "erpf-basic": {"gamma": 20.0, "lam": 2.0, "distance": "clearance", "d_safe": 2.5,
                   "headway": 0.5, "multi_start_lanes": "target", "vy_max": 3.0, "q_v": 0.2},
    "erpf": {"gamma": 20.0, "distance": "footprint", "d_safe": 5.0, "headway": 0.0,
             "multi_start_lanes": "all", "vy_max": 3.0, "q_v": 0.05, "ef_brake": 0.0,
             "ef_shift": 0.0},
    "cbf": {"kappa": 0.1, "d0_y": 1.5, "multi_start_lanes": "all", "vy_max": 3.0, "q_v": 0.05},
}


def controller_params(name: str) -> dict[str, object]:
    """Every parameter of controller ``name`` with its default (flat or ``group.field`` names).

    Raises
    ------
    ValueError
        Unknown controller name (the message lists the valid ones).
    """
    return {**untuned_params(name), **TUNED_DEFAULTS.get(name, {})}


def untuned_params(name: str) -> dict[str, object]:
    """The shared dataclass defaults of controller ``name``, before :data:`TUNED_DEFAULTS`
    (the starting point of the tuning, so that a re-tune does not start from its own
    previous result)."""
    if name not in _GROUPS:
        raise ValueError(
            f"unknown controller {name!r}; valid controllers: {', '.join(sorted(_GROUPS))}"
        )
    return defaults_of(_GROUPS[name])


def build_params(name: str, overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Parameter objects of controller ``name`` with ``overrides`` applied.

    The risk model's ``t_horizon`` and ``a_max`` (hardest deceleration) follow the MPC's
    ``N * dt`` and ``-a_min`` unless given explicitly.
    """
    groups = _GROUPS[name]
    split = split_overrides(groups, {**TUNED_DEFAULTS.get(name, {}), **overrides})
    mpc = MPCParams(**split["mpc"])
    out: dict[str, Any] = {"mpc": mpc}
    risk_kw = dict(split.get("risk", {}))
    risk_kw.setdefault("t_horizon", mpc.N * mpc.dt)
    risk_kw.setdefault("a_max", -mpc.a_min)
    out["risk"] = RiskParams(**risk_kw)
    if "cbf" in groups:
        out["cbf"] = CBFParams(**split["cbf"])
    return out


def _risk_model(params: RiskParams, use_history: bool, use_ellipse: bool):
    from erpf_sumo.risk.model import RiskModel

    return RiskModel(params, use_history=use_history, use_ellipse=use_ellipse)


@register("mpc")
def make_mpc(**overrides: Any):
    """Tracking MPC (no risk in the cost)."""
    from erpf_sumo.control.mpc import RiskMPC

    ps = build_params("mpc", overrides)
    rm = _risk_model(ps["risk"], True, True) if ps["mpc"].report_risk else None
    return RiskMPC("mpc", ps["mpc"], rm, risk_in_cost=False)


def _make_risk(name: str, overrides: Mapping[str, Any]):
    from erpf_sumo.control.mpc import RiskMPC

    ps = build_params(name, overrides)
    hist, ell = RISK_VARIANTS[name]
    return RiskMPC(name, ps["mpc"], _risk_model(ps["risk"], hist, ell), risk_in_cost=True)


@register("rpf")
def make_rpf(**overrides: Any):
    """MPC + static RPF (eta == 1)."""
    return _make_risk("rpf", overrides)


@register("erpf-basic")
def make_erpf_basic(**overrides: Any):
    """MPC + RPF with the history evolution factor (the paper's "Original")."""
    return _make_risk("erpf-basic", overrides)


@register("erpf")
def make_erpf(**overrides: Any):
    """MPC + ERPF with history factor and adaptive risk ellipses (the paper's "Improved")."""
    return _make_risk("erpf", overrides)


@register("cbf")
def make_cbf(**overrides: Any):
    """Tracking MPC + discrete-time CBF-QP safety filter on the first input."""
    from erpf_sumo.control.cbf import CBFController

    ps = build_params("cbf", overrides)
    rm = _risk_model(ps["risk"], True, True) if ps["mpc"].report_risk else None
    return CBFController("cbf", ps["mpc"], ps["cbf"], rm)


#: The controllers this module registers, in the paper's order (tests and plugins may
#: register more).
BUILTIN: tuple[str, ...] = ("mpc", "rpf", "cbf", "erpf-basic", "erpf")
