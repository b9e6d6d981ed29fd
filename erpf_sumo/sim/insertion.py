"""The ego's insertion: step SUMO until the ego has departed, and word what went wrong.

A scenario's ego may be refused by SUMO (a departLane or departPos off its first edge), held
back (insertion checks against close traffic), or placed at a lane's end with only a warning
(a numeric departPos beyond the edge). The first and last are bad input (``UserError``); a
held-back ego is a simulation outcome (:class:`~erpf_sumo.sim.runner.SimulationError`).
"""

from __future__ import annotations

from typing import Any

from erpf_sumo.errors import UserError
from erpf_sumo.sim.scenario import ScenarioFiles


class EgoNotInserted(Exception):
    """SUMO did not insert the ego by its depart time (the message says why)."""


def step_until_departed(tc: Any, files: ScenarioFiles, dt: float) -> int:
    """Step the simulation until the ego's depart time has passed; return the number of
    vehicles SUMO inserted meanwhile (the ego included).

    Raises
    ------
    UserError
        The ego cannot be placed (departLane or departPos off the road).
    EgoNotInserted
        SUMO held it back or it is not in the simulation.
    """
    ego = files.ego_id
    departed = 0
    while tc.simulation.getTime() < files.ego_depart + 0.5 * dt:
        try:
            tc.simulationStep()
        except (tc.TraCIException, tc.FatalTraCIError) as exc:
            msg = str(exc).strip()
            if "depart" in msg and repr(ego) in msg:
                raise UserError(placement_message(tc, files, msg)) from None
            raise
        departed += tc.simulation.getDepartedNumber()
    if ego not in tc.vehicle.getIDList():
        pending = ego in tc.simulation.getPendingVehicles()
        why = ("SUMO could not insert it (insertion blocked; set insertionChecks=\"none\" "
               "and a free departPos/departLane on the ego)") if pending else \
            "it is not in the simulation"
        raise EgoNotInserted(
            f"ego {ego!r} is not in the simulation at t={tc.simulation.getTime():.2f} s "
            f"after its depart time {files.ego_depart} s: {why}")
    check_depart_pos(tc, files)
    return departed


def placement_message(tc: Any, files: ScenarioFiles, sumo_msg: str) -> str:
    """UserError text for an ego SUMO cannot place (departLane/departPos off the road)."""
    a = files.ego_attrs
    where = ""
    try:
        edge = tc.route.getEdges(a["route"])[0]
        where = (f"; its first edge {edge!r} has lanes 0..{tc.edge.getLaneNumber(edge) - 1}"
                 f" and is {tc.lane.getLength(edge + '_0'):.1f} m long")
    except (KeyError, IndexError, tc.TraCIException, tc.FatalTraCIError):
        pass
    return (f"{files.ego_file}: ego {files.ego_id!r} cannot be placed "
            f"(departLane={a.get('departLane', '-')!r}, departPos={a.get('departPos', '-')!r})"
            f"{where}; SUMO said: {sumo_msg}")


def check_depart_pos(tc: Any, files: ScenarioFiles) -> None:
    """A numeric departPos beyond the ego's first edge (SUMO only warns and puts the ego
    at the lane end) is bad input."""
    raw = files.ego_attrs.get("departPos", "")
    try:
        pos = float(raw)
    except ValueError:
        return
    ego = files.ego_id
    length = tc.lane.getLength(tc.vehicle.getLaneID(ego))
    if not -length <= pos <= length:
        raise UserError(
            f"{files.ego_file}: ego {ego!r} has departPos={raw!r}, beyond its edge "
            f"{tc.vehicle.getRoadID(ego)!r} ({length:.1f} m long); give a departPos from 0 "
            f"to {length:.1f}")
