"""``sumo``: the ego driven by SUMO's own driver model, the yardstick of "what the traffic
allows".

Its vType's car-following and lane-change models (Krauss and, with the sublane model,
SL2015 unless the vType names others; ``carFollowModel="IDM"`` or
``laneChangeModel="LC2013"`` in the route file select others) drive the ego at its v_ref as
desired speed, under the same seeds, randomisation and metrics as every other controller. The
runner asks :attr:`SumoDriver.plant` and leaves the ego's motion to SUMO (speed and
lane-change modes as SUMO's defaults, no ``moveToXY``); the logs then record what SUMO
applied.

The ego follows its own route and SUMO's strategic, cooperative and speed-gain lane
changes; the shared lane policy's target lane is not given to it (SUMO's driver has its
own), so the comparison is with SUMO's driver as a user would otherwise use it.
"""

from __future__ import annotations

import numpy as np

from erpf_sumo.control.base import Command, Observation, register


@register("sumo")
class SumoDriver:
    """The ego left to SUMO's driver model (see the module docstring). No parameters: the
    driver's models and their settings are the ego vType's, in the route file."""

    name = "sumo"
    #: who moves the ego: "sumo" (its own driver model) rather than the point-mass plant
    plant = "sumo"

    def __init__(self, **overrides: object) -> None:
        if overrides:
            raise ValueError(
                f"controller 'sumo' takes no parameters (got {', '.join(sorted(overrides))}); "
                "its driver models and their settings are the ego vType's attributes in the "
                "route file (e.g. carFollowModel=\"IDM\", laneChangeModel=\"LC2013\")")

    def reset(self) -> None:
        pass

    def step(self, obs: Observation) -> Command:
        """Nothing to plan: SUMO drives. The command is the present state held (the runner
        logs what SUMO applied)."""
        plan = np.array([[obs.x, obs.y, obs.v]])
        return Command(0.0, 0.0, plan, status="sumo")
