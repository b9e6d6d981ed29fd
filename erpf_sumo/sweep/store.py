"""The durable result store of a sweep: one Parquet file per run, written atomically.

Layout of a store directory ``DIR``::

    DIR/runs/<run_key>.parquet        one row: summary fields + key columns + run_status ...
    DIR/steps/<run_key>.parquet       per control step log of the run (t, x, y, v, ...)
    DIR/neighbours/<run_key>.parquet  per step and neighbour (id, distance, ef, ttc, ...)

``pandas.read_parquet(DIR / "runs")`` returns one row per run. ``<run_key>`` is
``scenario__controller__seedNNNNN__paramhash`` (:attr:`RunSpec.key`), so a run has exactly
one file whatever happens: a retry replaces it.

Every file is first written to a hidden temporary name in the same directory
(``.<name>.<pid>.tmp``, ignored by Parquet dataset readers), flushed to disk and then
renamed over the final name with :func:`os.replace`, which is atomic on POSIX file
systems: a killed sweep leaves complete files or no file, never half a file. A run's
logs are written before its ``runs/`` row, so a row present means the run is complete.
Leftover temporaries from a killed sweep are removed when the next sweep opens the store.
"""

from __future__ import annotations

import io
import os
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from erpf_sumo.errors import UserError
from erpf_sumo.sweep.execute import FAILED, OK, RunOutcome

if TYPE_CHECKING:
    import pandas as pd
    import pyarrow as pa

SUBDIRS = ("runs", "steps", "neighbours")

# Columns first in every runs file, in this order; the run summary fields follow, then TAIL.
HEAD = ("run_key", "scenario", "controller", "seed", "param_hash", "overrides", "run_status",
        "error")
TAIL = ("traceback", "elapsed_s", "host", "code")

# Columns that measure wall time, hence differ between two runs of one seed.
TIMING_MARKERS = ("solve_time", "elapsed", "wall", "host")


def is_timing_column(name: str) -> bool:
    """True for columns that legitimately differ between repeated runs (wall times, host)."""
    return any(m in name for m in TIMING_MARKERS)


class ResultStore:
    """A sweep's result directory (see module docstring for the layout).

    Parameters
    ----------
    root : path
        The store directory; created on the first write.
    """

    def __init__(self, root: str | os.PathLike[str]) -> None:
        self.root = Path(root)
        self.runs_dir = self.root / "runs"
        self.steps_dir = self.root / "steps"
        self.neighbours_dir = self.root / "neighbours"
        self._schema: pa.Schema | None = None

    # ----------------------------------------------------------------- housekeeping
    def open(self) -> ResultStore:
        """Create the directories and delete temporaries left by a killed sweep."""
        for name in SUBDIRS:
            d = self.root / name
            if d.exists() and not d.is_dir():
                raise UserError(f"{d} exists and is not a directory; choose another --out")
            d.mkdir(parents=True, exist_ok=True)
        self.remove_temporaries()
        return self

    def remove_temporaries(self) -> int:
        """Delete ``.*.tmp`` leftovers; returns how many were removed."""
        n = 0
        for name in SUBDIRS:
            d = self.root / name
            if not d.is_dir():
                continue
            for p in d.glob(".*.tmp"):
                p.unlink(missing_ok=True)
                n += 1
        return n

    def run_files(self) -> list[Path]:
        """The runs files, sorted by name."""
        if not self.runs_dir.is_dir():
            return []
        return sorted(p for p in self.runs_dir.glob("*.parquet") if not p.name.startswith("."))

    def statuses(self) -> dict[str, str]:
        """``run_key -> run_status`` ("ok" or "failed") of every stored run."""
        import pyarrow.parquet as pq

        out: dict[str, str] = {}
        for p in self.run_files():
            try:
                t = pq.read_table(p, columns=["run_status"])
                out[p.stem] = str(t.column("run_status")[0].as_py())
            except Exception as exc:
                raise UserError(
                    f"{p} is not a readable run file ({type(exc).__name__}: {exc}); "
                    "delete it and re-run the sweep to redo that run"
                ) from exc
        return out

    # ----------------------------------------------------------------- writing
    def write(self, outcome: RunOutcome) -> None:
        """Store one run: logs first, then its row (each file atomically)."""
        key = outcome.spec.key
        for d, blob in ((self.steps_dir, outcome.steps), (self.neighbours_dir, outcome.neighbours)):
            path = d / f"{key}.parquet"
            if blob is None:
                path.unlink(missing_ok=True)  # no stale log from an earlier attempt
            else:
                _atomic_write(path, blob)
        table = self._row_table(outcome.row)
        import pyarrow.parquet as pq

        buf = io.BytesIO()
        pq.write_table(table, buf)
        _atomic_write(self.runs_dir / f"{key}.parquet", buf.getvalue())

    def _known_schema(self) -> pa.Schema | None:
        if self._schema is None:
            import pyarrow.parquet as pq

            files = self.run_files()[:50]  # enough to see every summary column
            if files:
                self._schema = _unify([pq.read_schema(p) for p in files])
        return self._schema

    def _row_table(self, row: dict[str, Any]) -> pa.Table:
        import pyarrow as pa

        known = self._known_schema()
        types = {f.name: f.type for f in known} if known is not None else {}
        names = list(HEAD)
        names += [k for k in row if k not in HEAD and k not in TAIL]
        if known is not None:  # a failed row gets the summary columns too, as nulls
            names += [n for n in known.names if n not in names and n not in TAIL]
        names += list(TAIL)
        arrays, fields = [], []
        for n in names:
            v = row.get(n)
            typ = types.get(n)
            if v is None:
                arr = pa.array([None], type=typ or pa.null())
            else:
                arr = pa.array([v])
                if typ is not None and arr.type != typ and not pa.types.is_null(typ):
                    try:
                        arr = arr.cast(typ)
                    except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
                        pass  # kept as is; consolidate() unifies the store afterwards
            arrays.append(arr)
            fields.append(pa.field(n, arr.type))
        table = pa.Table.from_arrays(arrays, schema=pa.schema(fields))
        self._schema = table.schema if known is None else _unify([known, table.schema])
        return table

    def consolidate(self) -> int:
        """Rewrite runs files whose schema differs from the store's unified one.

        Runs that failed before any run succeeded lack the summary columns, and a column
        may be all-null in one run and typed in another. Parquet dataset readers take the
        schema of one file, so after this every runs file has the same schema and
        ``pandas.read_parquet(DIR / "runs")`` returns every column. Returns the number of
        files rewritten.
        """
        import pyarrow.parquet as pq

        files = self.run_files()
        if not files:
            return 0
        schemas = [pq.read_schema(p) for p in files]
        target = _order(_unify(schemas))
        n = 0
        for p, s in zip(files, schemas, strict=True):
            if s.remove_metadata().equals(target):
                continue
            table = _conform(pq.read_table(p), target)
            buf = io.BytesIO()
            pq.write_table(table, buf)
            _atomic_write(p, buf.getvalue())
            n += 1
        self._schema = target
        return n

    # ----------------------------------------------------------------- reading
    def load_runs(self) -> pd.DataFrame:
        """All runs, one row each, whatever state the store is in (schemas unified)."""
        import pandas as pd
        import pyarrow.parquet as pq

        files = self.run_files()
        if not files:
            return pd.DataFrame(columns=list(HEAD + TAIL))
        target = _order(_unify([pq.read_schema(p) for p in files]))
        import pyarrow as pa
        import pyarrow.dataset as ds

        try:  # one scan with the unified schema: missing columns come back as nulls
            table = ds.dataset([str(p) for p in files], schema=target, format="parquet").to_table()
        except (pa.ArrowInvalid, pa.ArrowNotImplementedError, pa.ArrowTypeError):
            table = pa.concat_tables([_conform(pq.read_table(p), target) for p in files])
        return table.to_pandas()

    def load_log(self, kind: str, keys: Iterable[str] | None = None) -> pd.DataFrame:
        """Concatenated ``steps`` or ``neighbours`` logs (of ``keys``, default all runs)."""
        import pandas as pd
        import pyarrow as pa
        import pyarrow.parquet as pq

        if kind not in ("steps", "neighbours"):
            raise ValueError(f"kind must be 'steps' or 'neighbours', got {kind!r}")
        d = self.root / kind
        if keys is None:
            files = sorted(p for p in d.glob("*.parquet") if not p.name.startswith("."))
        else:
            files = [d / f"{k}.parquet" for k in keys]
            files = [p for p in files if p.exists()]
        if not files:
            return pd.DataFrame()
        tables = [pq.read_table(p) for p in files]
        target = _unify([t.schema for t in tables])
        return pa.concat_tables([_conform(t, target) for t in tables]).to_pandas()


def _atomic_write(path: Path, blob: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as fh:
        fh.write(blob)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _unify(schemas: list[pa.Schema]) -> pa.Schema:
    import pyarrow as pa

    return pa.unify_schemas([s.remove_metadata() for s in schemas], promote_options="permissive")


def _order(schema: pa.Schema) -> pa.Schema:
    import pyarrow as pa

    names = schema.names
    head = [n for n in HEAD if n in names]
    tail = [n for n in TAIL if n in names]
    mid = [n for n in names if n not in head and n not in tail]
    return pa.schema([schema.field(n) for n in head + mid + tail])


def _conform(table: pa.Table, target: pa.Schema) -> pa.Table:
    import pyarrow as pa

    cols = []
    for f in target:
        if f.name in table.column_names:
            col = table.column(f.name)
            cols.append(col if col.type == f.type else col.cast(f.type))
        else:
            cols.append(pa.nulls(table.num_rows, type=f.type))
    return pa.Table.from_arrays(cols, schema=target)


__all__ = ["FAILED", "OK", "ResultStore", "is_timing_column"]
