"""Controllers: one interface (:mod:`.base`), the OSQP MPC core, and the registry.

Layout: :mod:`.params` (MPCParams, CBFParams, --set overrides), :mod:`.model` (point mass,
condensed H and g), :mod:`.qp` (sparse / condensed QP on OSQP, set up once),
:mod:`.predict` (neighbour prediction), :mod:`.mpc` (tracking MPC + SQP on the risk term,
fallbacks), :mod:`.cbf` (CBF-QP safety filter), :mod:`.safety` (collision check, emergency
manoeuvre), :mod:`.controllers` (registry entries). The test world and the SLSQP reference
are in ``bench/oracles/``.
"""

from __future__ import annotations

from typing import Any

from erpf_sumo.control.base import (
    Command,
    Controller,
    Neighbours,
    Observation,
    Road,
    available,
    make_controller,
    register,
)


def controller_params(name: str) -> dict[str, Any]:
    """Every parameter of controller ``name`` with its default value (see :mod:`.controllers`)."""
    from erpf_sumo.control.controllers import controller_params as _cp

    return _cp(name)


__all__ = [
    "Command",
    "Controller",
    "Neighbours",
    "Observation",
    "Road",
    "available",
    "controller_params",
    "make_controller",
    "register",
]
