"""SUMO co-simulation: road frame, behaviour layer, closed-loop runner, metrics, ``erpf-sumo run``.

- :mod:`.frame`     the route frame: SUMO x-y <-> curvilinear (s, d) along the ego's route
- :mod:`.coupling`  :class:`~.coupling.EgoCoupling`: sensing, observation, moving the ego
- :mod:`.scenario`  reading a .sumocfg, its route files and the ego's ``<param>`` settings
- :mod:`.params`    :class:`~.params.ScenarioParams`, typed and validated
- :mod:`.reference` the lane policy that sets ``Observation.y_ref`` (shared by all controllers)
- :mod:`.hdv`       seeded random acceleration episodes for HDVs
- :mod:`.geometry`  oriented footprints: overlap (SAT), clearance, TTC
- :mod:`.metrics`   the run summary
- :mod:`.runner`    :func:`~.runner.run_scenario`, :func:`~.runner.write_outputs`
- :mod:`.cli`       ``erpf-sumo run``

Nothing heavy is imported here: import the submodules you need.
"""

from __future__ import annotations
