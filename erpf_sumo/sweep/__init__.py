"""Monte-Carlo sweeps: many runs, each in its own worker process, into a durable store.

- :mod:`.spec`    :class:`RunSpec` (one run and its key), :func:`build_matrix`
- :mod:`.execute` :func:`execute_run`, what a worker does for one run (never raises)
- :mod:`.store`   :class:`ResultStore`, one atomically written Parquet file per run
- :mod:`.engine`  :func:`run_sweep` on a local process pool or a Dask cluster
- :mod:`.cli`     ``erpf-sumo sweep``

Names are exported lazily so that importing the CLI module stays light.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "RunSpec": "spec",
    "build_matrix": "spec",
    "RunOutcome": "execute",
    "execute_run": "execute",
    "run_real": "execute",
    "ResultStore": "store",
    "is_timing_column": "store",
    "SweepSummary": "engine",
    "run_sweep": "engine",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    try:
        mod = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'erpf_sumo.sweep' has no attribute {name!r}") from None
    return getattr(importlib.import_module(f"erpf_sumo.sweep.{mod}"), name)
