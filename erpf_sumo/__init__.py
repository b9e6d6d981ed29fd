"""erpf-sumo: the ERPF-MPC risk-aware planner, co-simulated with SUMO traffic.

The closed loop, once per control period::

    SUMO (libsumo)                       erpf_sumo
    ─────────────                        ─────────
    HDVs driven by SUMO's car-following
    and sublane lane-change models,
    or replayed from NGSIM I-80
          │ subscriptions (sensing radius)
          ▼
    sim.coupling ──► Observation ──► control.<controller>.step()
                    (ego x, y, v;        │  risk.*  : RPF, history evolution factor η,
                     neighbours as       │            TTC/TWH risk ellipses, adaptive EF
                     arrays; road)       │  OSQP    : QP set up once, values updated
                                         ▼
    vehicle.moveToXY(keepRoute=2) ◄── Command (a, v_y, plan, diagnostics)
          │
          ▼
    sim.metrics (collisions, clearance, TTC, comfort) ──► summary.json, Parquet logs

Where things live:

- :mod:`erpf_sumo.risk`     the risk model (pure numpy, vectorised over horizon x obstacles)
- :mod:`erpf_sumo.control`  the controller interface, registry, MPC/RPF/CBF/ERPF controllers
- :mod:`erpf_sumo.sim`      SUMO coupling, road frame, metrics, ``erpf-sumo run``
- :mod:`erpf_sumo.sweep`    Monte-Carlo sweeps (process pool or Dask) and the result store
- :mod:`erpf_sumo.report`   figures and ``report.md`` from a sweep
- :mod:`ngsim_import`       NGSIM I-80 reader, cleaner, Parquet dataset, replay support
"""

from __future__ import annotations

__version__ = "0.1.0"
