"""Controllers: one interface (:mod:`.base`), the OSQP MPC core, and the registry."""

from __future__ import annotations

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

__all__ = [
    "Command",
    "Controller",
    "Neighbours",
    "Observation",
    "Road",
    "available",
    "make_controller",
    "register",
]
