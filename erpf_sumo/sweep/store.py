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

The row records the logs it was written with (``logs``: ``steps=ROWS;neighbours=ROWS``),
so :meth:`ResultStore.scan` can tell a stored run from a damaged one (a file truncated or
overwritten outside the sweep, a log from another attempt) by reading only Parquet footers. A sweep
runs a damaged run of its matrix again; the report skips damaged files and names them.
"""

from __future__ import annotations

import contextlib
import io
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from erpf_sumo.errors import UserError
from erpf_sumo.sweep.execute import FAILED, OK, RunOutcome

if TYPE_CHECKING:
    import pandas as pd
    import pyarrow as pa

SUBDIRS = ("runs", "steps", "neighbours")
LOG_KINDS = ("steps", "neighbours")

# Columns first in every runs file, in this order; the run summary fields follow, then TAIL.
HEAD = ("run_key", "scenario", "controller", "seed", "param_hash", "overrides", "run_status",
        "error")
TAIL = ("traceback", "elapsed_s", "host", "code", "logs")

# Columns a runs file must have; a Parquet file in runs/ without them is not one.
RUNS_COLUMNS = ("run_key", "scenario", "controller", "seed", "run_status")

# Columns that measure wall time, hence differ between two runs of one seed.
TIMING_MARKERS = ("solve_time", "elapsed", "wall", "host")


def is_timing_column(name: str) -> bool:
    """True for columns that legitimately differ between repeated runs (wall times, host)."""
    return any(m in name for m in TIMING_MARKERS)


@dataclass(frozen=True)
class StoreScan:
    """What :meth:`ResultStore.scan` found: the stored runs and the damaged files.

    Attributes
    ----------
    statuses : dict
        ``run_key -> run_status`` ("ok" or "failed") of every run whose files are all
        readable and complete.
    damaged : dict
        ``path -> reason`` (one line) of every file that cannot be read: a runs file or a
        log that is truncated or not Parquet, a runs file without the runs columns or with
        a column whose type does not merge with the other runs files', a log with other
        rows than its run recorded, or one its run did not write. The run key of a path is
        its stem.
    """

    statuses: dict[str, str] = field(default_factory=dict)
    damaged: dict[Path, str] = field(default_factory=dict)

    @property
    def damaged_keys(self) -> set[str]:
        """Run keys with at least one damaged file."""
        return {p.stem for p in self.damaged}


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
            try:
                d.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise UserError(f"cannot create the store folder {d} ({_os_reason(exc)}); "
                                "choose another --out, a folder you can write to") from None
        try:
            self.remove_temporaries()
        except OSError as exc:
            raise UserError(f"cannot remove temporaries in {self.root} ({_os_reason(exc)}); "
                            "make the store writable or choose another --out") from None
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
        """``run_key -> run_status`` ("ok" or "failed") of every intact stored run."""
        return self.scan().statuses

    def scan(self) -> StoreScan:
        """Check every stored run's files by their Parquet footers (cheap: no data read).

        A run is stored when its runs file is readable, has the runs columns with types
        that merge with the other runs files' (:func:`_compatible`), and each log its row
        records is readable with the recorded number of rows where it is present (a log
        that is absent is not damage: a store may be copied without its logs). Logs of rows
        written before rows recorded their logs need only be readable.
        """
        import pyarrow.parquet as pq

        scan = StoreScan()
        schemas = {}
        for p in self.run_files():
            try:
                schema = pq.read_schema(p)
                names = schema.names
                why = _not_runs_schema(schema)
                if why is not None:
                    scan.damaged[p] = why
                    continue
                cols = ["run_status"] + (["logs"] if "logs" in names else [])
                t = pq.read_table(p, columns=cols)
                status = str(t.column("run_status")[0].as_py())
                logs = t.column("logs")[0].as_py() if "logs" in names else None
            except Exception as exc:
                scan.damaged[p] = _unreadable(exc)
                continue
            schemas[p] = schema
            recorded = _parse_logs(logs)
            bad = False
            for kind in LOG_KINDS:
                reason = _check_log(self.root / kind / p.name, recorded)
                if reason is not None:
                    scan.damaged[self.root / kind / p.name] = reason
                    bad = True
            if not bad:
                scan.statuses[p.stem] = status
        for p, why in _compatible(schemas)[1].items():
            scan.damaged[p] = why
            scan.statuses.pop(p.stem, None)
        return scan

    # ----------------------------------------------------------------- writing
    def write(self, outcome: RunOutcome) -> None:
        """Store one run: logs first, then its row (each file atomically).

        A file that cannot be written (a full disk, no permission) raises
        :class:`StoreWriteError` naming it; the run's row is then not written, so the run
        is not stored and a later sweep runs it again.
        """
        key = outcome.spec.key
        written = []
        for kind, blob in (("steps", outcome.steps), ("neighbours", outcome.neighbours)):
            path = self.root / kind / f"{key}.parquet"
            if blob is None:
                path.unlink(missing_ok=True)  # no stale log from an earlier attempt
            else:
                written.append(f"{kind}={_blob_rows(blob)}")
                self._write_file(path, blob)
        table = self._row_table({**outcome.row, "logs": ";".join(written)})
        import pyarrow.parquet as pq

        buf = io.BytesIO()
        pq.write_table(table, buf)
        self._write_file(self.runs_dir / f"{key}.parquet", buf.getvalue())

    def _write_file(self, path: Path, blob: bytes) -> None:
        try:
            _atomic_write(path, blob)
        except OSError as exc:
            raise StoreWriteError(path, exc) from exc

    def _known_schema(self) -> pa.Schema | None:
        if self._schema is None:
            schemas = _runs_schemas(self.run_files()[:50])  # enough to see every summary column
            if schemas:
                self._schema = _unify(list(schemas.values()))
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
        files rewritten. Raises :class:`StoreWriteError` when a file cannot be rewritten.
        """
        import pyarrow.parquet as pq

        schemas = _runs_schemas(self.run_files())  # an unreadable or foreign file is left as is
        if not schemas:
            return 0
        target = _order(_unify(list(schemas.values())))
        n = 0
        for p, s in schemas.items():
            if s.remove_metadata().equals(target):
                continue
            table = _conform(pq.read_table(p), target)
            buf = io.BytesIO()
            pq.write_table(table, buf)
            self._write_file(p, buf.getvalue())
            n += 1
        self._schema = target
        return n

    # ----------------------------------------------------------------- reading
    def load_runs(self) -> pd.DataFrame:
        """All readable runs files, one row each (schemas unified).

        Runs files that cannot be read, that lack the runs columns or whose column types do
        not merge with the others' are left out; :meth:`scan` names them.
        """
        import pandas as pd
        import pyarrow.parquet as pq

        schemas = _runs_schemas(self.run_files())
        files = list(schemas)
        if not files:
            return pd.DataFrame(columns=list(HEAD + TAIL))
        target = _order(_unify(list(schemas.values())))
        import pyarrow as pa
        import pyarrow.dataset as ds

        try:  # one scan with the unified schema: missing columns come back as nulls
            table = ds.dataset([str(p) for p in files], schema=target, format="parquet").to_table()
        except (pa.ArrowInvalid, pa.ArrowNotImplementedError, pa.ArrowTypeError):
            table = pa.concat_tables([_conform(pq.read_table(p), target) for p in files])
        return table.to_pandas()

    def load_log(self, kind: str, keys: Iterable[str] | None = None,
                 columns: Sequence[str] | None = None) -> pd.DataFrame:
        """Concatenated ``steps`` or ``neighbours`` logs (of ``keys``, default all runs).

        ``columns``: read only these (in this order), e.g. ``["run_key", "t",
        "min_clearance_m"]`` of a large sweep; a column some logs lack comes back as
        nulls for their rows, and one that no log has is an error that lists those there
        are.
        """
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
        want = None if columns is None else list(dict.fromkeys(columns))
        if not files:
            return pd.DataFrame(columns=want)
        tables = []
        known: set[str] = set()  # every column the logs have (a selection's error lists them)
        for p in files:
            try:
                if want is None:
                    tables.append(pq.read_table(p))
                    continue
                with pq.ParquetFile(p) as pf:  # one footer read for names and data
                    names = pf.schema_arrow.names
                    known.update(names)
                    tables.append(pf.read(columns=[c for c in want if c in names]))
            except Exception as exc:
                raise UserError(f"{p}: {_unreadable(exc)}; re-run the sweep to redo that "
                                "run") from None
        target = _unify([t.schema for t in tables])
        if want is not None:
            missing = [c for c in want if c not in known]
            if missing:
                raise UserError(f"{kind} logs in {self.root} have no column "
                                f"{', '.join(map(repr, missing))}; they have: "
                                f"{', '.join(sorted(known))}")
            target = pa.schema([target.field(c) for c in want])
        return pa.concat_tables([_conform(t, target) for t in tables]).to_pandas()


class StoreWriteError(UserError):
    """A file of the store could not be written (a full disk, no permission).

    Attributes
    ----------
    path : Path
        The file that was being written.
    os_error : OSError
    """

    def __init__(self, path: Path, os_error: OSError) -> None:
        self.path = path
        self.os_error = os_error
        super().__init__(f"writing {path} failed ({_os_reason(os_error)})")


def _os_reason(exc: OSError) -> str:
    """``[Errno 28] No space left on device`` without the file name."""
    if exc.strerror:
        return f"[Errno {exc.errno}] {exc.strerror}" if exc.errno is not None else exc.strerror
    return str(exc) or type(exc).__name__


def _unreadable(exc: BaseException) -> str:
    """One line saying why a Parquet file cannot be read."""
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    if "magic bytes" in text or "size is 0" in text or "too small" in text:
        return "not a complete Parquet file (truncated or overwritten)"
    return f"not readable ({type(exc).__name__}: {text[:160]})"


def _schemas(files: Iterable[Path]) -> dict[Path, pa.Schema]:
    """The schema of each readable file among ``files`` (footer only)."""
    import pyarrow.parquet as pq

    out = {}
    for p in files:
        try:
            out[p] = pq.read_schema(p)
        except Exception:  # reported by scan(); readers skip it
            continue
    return out


def _runs_schemas(files: Iterable[Path]) -> dict[Path, pa.Schema]:
    """The schemas of the runs files among ``files`` that can be read together."""
    return _compatible(_schemas(files))[0]


def _not_runs_schema(schema: pa.Schema) -> str | None:
    """Why a file with ``schema`` is not a runs file (None when it is one)."""
    missing = [c for c in RUNS_COLUMNS if c not in schema.names]
    if not missing:
        return None
    return (f"not a runs file (no column {', '.join(missing)}; a file of another kind "
            "copied into runs/?)")


def _compatible(schemas: dict[Path, pa.Schema]) -> tuple[dict[Path, pa.Schema], dict[Path, str]]:
    """Split runs files into those whose schemas unify and the others, with why.

    Files without the runs columns are refused. The others are unified in order of how
    many files share a schema (most first; on a tie, the first file by name first), so a
    file whose column has a type that cannot be merged (a string among numbers) is the one
    refused, not the many that agree.
    """
    import pyarrow as pa

    bad: dict[Path, str] = {}
    groups: dict[tuple, list[Path]] = {}
    for p, s in schemas.items():
        why = _not_runs_schema(s)
        if why is not None:
            bad[p] = why
            continue
        groups.setdefault(tuple((f.name, str(f.type)) for f in s), []).append(p)
    target = None
    for sig in sorted(groups, key=lambda g: -len(groups[g])):  # sorted() is stable
        paths = groups[sig]
        s = schemas[paths[0]]
        try:
            target = s.remove_metadata() if target is None else _unify([target, s])
        except (pa.ArrowTypeError, pa.ArrowInvalid, pa.ArrowNotImplementedError) as exc:
            bad.update(dict.fromkeys(paths, _type_conflict(target, s, exc)))
    good = {p: s for p, s in schemas.items() if p not in bad}
    return good, bad


def _type_conflict(target: pa.Schema, schema: pa.Schema, exc: Exception) -> str:
    """One line naming the column of ``schema`` whose type does not merge with ``target``."""
    import pyarrow as pa

    for f in schema:
        if f.name not in target.names:
            continue
        other = target.field(f.name)
        try:
            _unify([pa.schema([other]), pa.schema([f])])
        except (pa.ArrowTypeError, pa.ArrowInvalid, pa.ArrowNotImplementedError):
            return (f"column {f.name} is {f.type}, in the other runs files it is {other.type}, "
                    "so it cannot be read with them")
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return f"its columns cannot be read with the other runs files' ({text[:160]})"


def _blob_rows(blob: bytes) -> int:
    import pyarrow as pa
    import pyarrow.parquet as pq

    return int(pq.read_metadata(pa.BufferReader(blob)).num_rows)


def _parse_logs(text: str | None) -> dict[str, int] | None:
    """``"steps=40;neighbours=80"`` -> ``{"steps": 40, "neighbours": 80}``.

    None: a row written before rows recorded their logs (each log need only be readable).
    """
    if text is None:
        return None
    out: dict[str, int] = {}
    for part in filter(None, str(text).split(";")):
        kind, _, rows = part.partition("=")
        out[kind] = int(rows) if rows.isdigit() else -1
    return out


def _check_log(path: Path, recorded: dict[str, int] | None) -> str | None:
    """Why the log at ``path`` does not belong to its run as stored (None when it does).

    ``recorded``: the logs the run's row records (kind -> rows), None when unknown.
    """
    import pyarrow.parquet as pq

    kind = path.parent.name
    exists = path.exists()
    expected = None if recorded is None else recorded.get(kind)
    if recorded is not None and expected is None:
        return "not written with its run (left by an interrupted write)" if exists else None
    if not exists:  # logs left out on purpose (a store copied without them) are no damage
        return None
    try:
        n = pq.read_metadata(path).num_rows
    except Exception as exc:
        return _unreadable(exc)
    if expected is not None and n != expected:
        return f"has {n} rows, its run recorded {expected}"
    return None


def _atomic_write(path: Path, blob: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as fh:
            fh.write(blob)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError:  # a full disk: no half-written temporary is left behind
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise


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


__all__ = ["FAILED", "OK", "ResultStore", "StoreScan", "StoreWriteError", "is_timing_column"]
