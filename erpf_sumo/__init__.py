"""erpf-sumo: the ERPF-MPC risk-aware planner, co-simulated with SUMO traffic.

The closed loop (:func:`erpf_sumo.sim.runner.run_scenario`), once per control period::

    SUMO (libsumo)                       erpf_sumo
    ─────────────                        ─────────
    HDVs driven by SUMO's car-following
    and sublane lane-change models,
    or replayed from NGSIM I-80
          │ context subscription (sensing radius)
          ▼
    sim.coupling.EgoCoupling.sense()     the neighbours in the ego's route frame (s, d)
          │
          ▼
    sim.reference.LaneReference          the target lane (lane policy)
          │
          ▼
    EgoCoupling.observation() ──► Observation ──► control.<controller>.step()
                 (ego x, y, v; neighbours     │  risk.*  : RPF, history evolution factor η,
                  as arrays; road ahead)      │            TTC/TWH risk ellipses, adaptive EF
                                              │  OSQP    : QP set up once, values updated
                                              ▼
    EgoCoupling.integrate() / .apply() ◄── Command (a, v_y, plan, diagnostics)
    (vehicle.moveToXY, keepRoute 3; every SUMO step of the period)
          │
          ▼
    sim.collisions, sim.metrics (collisions, clearance, TTC, comfort)
          ──► summary.json, Parquet logs (sim.logs)

Where things live:

- :mod:`erpf_sumo.risk`       the risk model (pure numpy, vectorised over horizon x obstacles)
- :mod:`erpf_sumo.control`    the controller interface, registry, MPC/RPF/CBF/ERPF controllers
- :mod:`erpf_sumo.sim`        SUMO coupling, route frame, metrics, ``erpf-sumo run``
- :mod:`erpf_sumo.scenarios`  the bundled scenarios and networks
- :mod:`erpf_sumo.sweep`      Monte-Carlo sweeps (process pool or Dask) and the result store
- :mod:`erpf_sumo.report`     figures and ``report.md`` from a sweep
- :mod:`erpf_sumo.plots`      risk-model figures and a finished run's figures (``erpf-sumo plot``)
- :mod:`ngsim_import`         NGSIM I-80 reader, cleaner, Parquet dataset, replay support

The Python API, importable from here (each name is imported on first use, so ``import
erpf_sumo`` itself loads neither numpy nor libsumo):

- :class:`RunConfig`, :func:`run_scenario` (:mod:`erpf_sumo.sim.runner`): one closed-loop run,
  as ``erpf-sumo run`` does it;
- :func:`make_controller`, :func:`available` (:mod:`erpf_sumo.control`): the controllers by
  name;
- :class:`EgoCoupling` (:mod:`erpf_sumo.sim.coupling`): the ego of a simulation you run
  yourself (``attach``, ``sense``, ``observation``, ``integrate``, ``apply``,
  ``position_error``); ``examples/own_loop.py`` drives a bundled scenario with it.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

__version__ = "0.1.0"

_LAZY: dict[str, str] = {
    "RunConfig": "erpf_sumo.sim.runner",
    "run_scenario": "erpf_sumo.sim.runner",
    "make_controller": "erpf_sumo.control",
    "available": "erpf_sumo.control",
    "EgoCoupling": "erpf_sumo.sim.coupling",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    try:
        module = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'erpf_sumo' has no attribute {name!r}") from None
    value = getattr(import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
