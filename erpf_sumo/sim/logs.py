"""A run's logs: numpy arrays that grow with the run, turned into tables once, and written.

No pandas in the loop: :class:`RunLogs` appends to preallocated arrays (the capacity doubles
when full, so memory follows the steps taken, not the requested end) and :meth:`RunLogs.tables`
builds Arrow tables from them at the end, with no pandas round trip: a sweep's worker encodes
them to Parquet as they are, and a DataFrame is made only when someone asks for one
(:class:`erpf_sumo.sim.runner.RunResult`). :func:`write_outputs` writes a run folder atomically.

A run folder holds

- ``summary.json``: the metrics (:mod:`erpf_sumo.sim.metrics`) and the run's settings;
- ``steps.parquet``: one row per control step (the ego in the road frame, its command, the
  controller's status and timing, the nearest clearance and TTC);
- ``neighbours.parquet``: one row per control step and sensed vehicle (its road-frame state,
  clearance, TTC and the controller's per-neighbour diagnostics: eta, ef, a, b, ...);
- ``lanes.parquet``: the road along the ego's route (columns ``s``, ``y_min``, ``y_max`` and
  ``centre_0`` ... ``centre_{L-1}``; row k holds from s[k] to s[k+1], NaN where a lane is
  absent), so that a run's figures need neither SUMO nor the network.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from erpf_sumo.outputs import atomic_dir

NEIGHBOUR_COLUMNS = ("step", "t", "id", "x", "y", "vx", "vy", "length", "width", "distance_m",
                     "clearance_m", "overlap", "ttc_s")


class RunLogs:
    """Per-control-step and per-SUMO-step arrays of one run (see the module docstring)."""

    # name -> (dtype, fill)
    _CTRL: dict[str, tuple[Any, Any]] = {
        **{n: (float, np.nan) for n in ("t", "x", "y", "v", "psi", "accel", "v_lat", "y_ref",
                                        "solve_time_s", "min_clearance", "min_ttc")},
        "pos_err": (float, 0.0),
        "target_lane": (np.int64, -1), "lane": (np.int64, -1),
        **{n: (np.int64, 0) for n in ("iterations", "n_nb", "collision_onsets",
                                      "sumo_collision_onsets")},
        "fallback": (bool, False), "status": (object, None),
    }
    _FINE: dict[str, tuple[Any, Any]] = {n: (float, np.nan)
                                         for n in ("fine_t", "fine_clear", "fine_ttc")}

    def __init__(self, capacity: int = 256) -> None:
        self.k = 0  # control steps logged
        self.j = 0  # SUMO steps logged
        for names in (self._CTRL, self._FINE):
            for name, (dtype, fill) in names.items():
                setattr(self, name, np.full(capacity, fill, dtype=dtype))
        self.nb_chunks: list[dict[str, np.ndarray]] = []

    @property
    def capacity(self) -> int:
        """Allocated control steps."""
        return len(self.t)

    @staticmethod
    def _grow(obj: Any, names: dict[str, tuple[Any, Any]], need: int) -> None:
        first = getattr(obj, next(iter(names)))
        if need <= len(first):
            return
        size = max(need, 2 * len(first))
        for name, (dtype, fill) in names.items():
            old = getattr(obj, name)
            new = np.full(size, fill, dtype=dtype)
            new[: len(old)] = old
            setattr(obj, name, new)

    def reserve(self, n_ctrl: int) -> None:
        """Room for control steps 0..n_ctrl-1."""
        self._grow(self, self._CTRL, n_ctrl)

    def add_fine(self, t: float, clear: float, ttc: float) -> None:
        """One SUMO step's nearest clearance [m] and TTC [s]."""
        self._grow(self, self._FINE, self.j + 1)
        self.fine_t[self.j], self.fine_clear[self.j], self.fine_ttc[self.j] = t, clear, ttc
        self.j += 1

    def add_onsets(self, own: int, sumo: int) -> None:
        """Collision onsets seen after the last control step (logged on the next row)."""
        self.reserve(self.k + 1)
        self.collision_onsets[self.k] += own
        self.sumo_collision_onsets[self.k] += sumo

    def add_position_error(self, err: float) -> None:
        """[m] where SUMO put the ego against where it was sent, during the last period."""
        k = max(self.k - 1, 0)
        self.pos_err[k] = max(self.pos_err[k], err)

    def add_neighbours(self, columns: dict[str, np.ndarray]) -> None:
        """Per-neighbour columns of the current control step (all of one length)."""
        self.nb_chunks.append(columns)

    def tables(self) -> tuple[Any, Any]:
        """(steps, neighbours) as ``pyarrow.Table``: the columns of ``steps.parquet`` and
        ``neighbours.parquet``, built from the arrays without copying through pandas."""
        import pyarrow as pa

        k = self.k
        cols: dict[str, Any] = {
            "t": self.t[:k], "x": self.x[:k], "y": self.y[:k], "v": self.v[:k],
            "psi": self.psi[:k], "accel": self.accel[:k], "v_lat": self.v_lat[:k],
            "y_ref": self.y_ref[:k], "target_lane": self.target_lane[:k],
            "lane": self.lane[:k], "solve_time_s": self.solve_time_s[:k],
            "iterations": self.iterations[:k],
            "status": pa.array(self.status[:k].astype(str), type=pa.large_string()),
            "fallback": self.fallback[:k], "n_neighbours": self.n_nb[:k],
            "min_clearance_m": self.min_clearance[:k], "min_ttc_s": self.min_ttc[:k],
            "collision_onsets": self.collision_onsets[:k],
            "sumo_collision_onsets": self.sumo_collision_onsets[:k],
            "ego_position_error_m": self.pos_err[:k],
        }
        steps = pa.table(cols)
        if not self.nb_chunks:
            return steps, empty_neighbours_table()
        keys = list(dict.fromkeys(kk for ch in self.nb_chunks for kk in ch))
        nb: dict[str, Any] = {}
        for key in keys:
            parts = [ch[key] if key in ch else np.full(len(ch["step"]), np.nan)
                     for ch in self.nb_chunks]
            nb[key] = np.concatenate(parts)
        nb["id"] = pa.array(nb["id"].astype(str), type=pa.large_string())
        return steps, pa.table(nb)


def empty_neighbours_table() -> Any:
    """The neighbours table of a run that never sensed anyone (no rows, typed columns)."""
    import pyarrow as pa

    types = {"step": pa.int64(), "id": pa.large_string(), "overlap": pa.bool_()}
    return pa.schema([(c, types.get(c, pa.float64())) for c in NEIGHBOUR_COLUMNS]).empty_table()


def lanes_table(table: Any) -> Any:
    """The lane table of a route (:class:`erpf_sumo.sim.frame.LaneTable`) as a
    ``pyarrow.Table`` (the columns of ``lanes.parquet``)."""
    import pyarrow as pa

    cols: dict[str, Any] = {"s": np.asarray(table.s, dtype=float),
                            "y_min": np.asarray(table.y_min, dtype=float),
                            "y_max": np.asarray(table.y_max, dtype=float)}
    for i in range(table.centre.shape[1]):
        cols[f"centre_{i}"] = np.ascontiguousarray(table.centre[:, i], dtype=float)
    for i in range(table.width.shape[1]):
        cols[f"width_{i}"] = np.ascontiguousarray(table.width[:, i], dtype=float)
    return pa.table(cols)


def _json_value(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, np.generic):
        return _json_value(v.item())
    if isinstance(v, tuple):
        return [_json_value(x) for x in v]
    return v


def write_outputs(result: Any, out_dir: Path) -> None:
    """Write a :class:`~erpf_sumo.sim.runner.RunResult` into ``out_dir``: ``summary.json``,
    ``steps.parquet``, ``neighbours.parquet`` and, when the run has a road, ``lanes.parquet``.

    The files are written into a temporary sibling folder and moved in place only when all
    are complete (:func:`erpf_sumo.outputs.atomic_dir`): an error while writing (a full
    disk) leaves ``out_dir`` as it was. Other files in ``out_dir`` are kept.
    """
    import json

    summary = {k: _json_value(v) for k, v in result.summary.items()}
    text = json.dumps(summary, indent=2, allow_nan=False) + "\n"
    with atomic_dir(out_dir) as tmp:
        result.steps.to_parquet(tmp / "steps.parquet", index=False)
        result.neighbours.to_parquet(tmp / "neighbours.parquet", index=False)
        lanes = getattr(result, "lanes", None)
        if lanes is not None:
            lanes.to_parquet(tmp / "lanes.parquet", index=False)
        (tmp / "summary.json").write_text(text)


def as_table(result: Any, name: str) -> Any:
    """``result``'s log ``name`` ("steps", "neighbours" or "lanes") as a ``pyarrow.Table``
    (None when it has none): the table a :class:`~erpf_sumo.sim.runner.RunResult` holds, or
    any other run function's DataFrame converted."""
    table = getattr(result, f"{name}_table", None)
    if table is not None:
        return table
    df = getattr(result, name, None)
    if df is None:
        return None
    import pyarrow as pa

    return pa.Table.from_pandas(df, preserve_index=False)
