"""Convert an NGSIM file into a cleaned, partitioned Parquet dataset, and read windows of it.

Layout of a dataset directory::

    DATASET/
      _ngsim.json                       summary: source, periods, units, cleaning report
      period=0400-0415/bucket=18557218/part-0-0.parquet
      ...

Partition keys are the study ``period`` and ``bucket = floor(t / BUCKET_S)`` (60 s of epoch
time), so reading a time window of one period opens only that period's buckets overlapping
the window. Every column carries its unit in the Parquet field metadata (``unit``) and the
schema metadata holds the whole unit table (``ngsim_units``, JSON).

Conversion is two-pass with bounded memory: pass 1 streams the source block by block,
converts to SI and the SUMO frame, and stages the rows into ``n_shards`` Parquet files by
vehicle id; pass 2 cleans one shard at a time (every vehicle is whole in one shard) and
appends it to the dataset. All of it happens in a temporary directory next to the target,
renamed into place at the end: an error or an interrupt leaves nothing half-written.
"""

from __future__ import annotations

import json
import math
import os
import queue
import shutil
import tempfile
import threading
import time
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq

from erpf_sumo.errors import UserError
from ngsim_import.clean import CleanParams, CleanReport, clean_arrays
from ngsim_import.frame import local_to_sumo
from ngsim_import.reader import DEFAULT_BLOCK_SIZE, RawBlock, detect_layout, iter_ngsim_arrays
from ngsim_import.schema import DATASET_UNITS, RENAME

BUCKET_S: float = 60.0
"""Width of a time-bucket partition [s]."""

SHARD_BYTES: int = 32 << 20
"""Source bytes per cleaning shard [B]: bounds the memory of pass 2."""

META_NAME = "_ngsim.json"

_COLUMNS: tuple[tuple[str, pa.DataType], ...] = (
    ("vehicle_id", pa.int64()),
    ("track", pa.int32()),
    ("frame", pa.int64()),
    ("t", pa.float64()),
    ("x", pa.float64()),
    ("y", pa.float64()),
    ("vx", pa.float64()),
    ("vy", pa.float64()),
    ("ax", pa.float64()),
    ("x_raw", pa.float64()),
    ("y_raw", pa.float64()),
    ("v_raw", pa.float64()),
    ("a_raw", pa.float64()),
    ("lane_id", pa.int8()),
    ("v_class", pa.int8()),
    ("length", pa.float32()),
    ("width", pa.float32()),
    ("preceding", pa.int64()),
    ("following", pa.int64()),
    ("space_headway", pa.float32()),
    ("time_headway", pa.float32()),
)


def dataset_schema() -> pa.Schema:
    """The Arrow schema of the data files, units in field and schema metadata."""
    fields = [pa.field(name, typ, metadata={"unit": DATASET_UNITS[name]}) for name, typ in _COLUMNS]
    return pa.schema(fields, metadata={"ngsim_units": json.dumps(DATASET_UNITS)})


def _partitioning() -> ds.Partitioning:
    return ds.partitioning(
        pa.schema([("period", pa.string()), ("bucket", pa.int64())]), flavor="hive"
    )


@dataclass
class ConvertReport:
    """Outcome of :func:`convert`.

    Attributes
    ----------
    source, out : str
    layout : str
    rows_read : int
        Rows of the source file kept by the location / period filter.
    clean : dict
        :class:`~ngsim_import.clean.CleanReport` as a dict.
    periods : dict
        Per period: ``t_start``, ``t_end`` [s epoch], ``rows``, ``vehicles``.
    elapsed_s : float [s]
    """

    source: str
    out: str
    layout: str
    rows_read: int = 0
    clean: dict[str, Any] = field(default_factory=dict)
    periods: dict[str, dict[str, float]] = field(default_factory=dict)
    elapsed_s: float = 0.0

    @property
    def rows_per_s(self) -> float:
        return self.rows_read / self.elapsed_s if self.elapsed_s > 0 else float("nan")


Block = dict[str, np.ndarray]
"""Rows being imported: the raw-frame columns the dataset keeps, ``x_raw`` / ``y_raw`` (SUMO
frame) and ``period`` (int32 code into the conversion's period labels), as numpy arrays."""


class _PeriodCodes:
    """Period labels of a conversion, numbered in order of appearance."""

    def __init__(self) -> None:
        self.labels: list[str] = []
        self._code: dict[str, int] = {}

    def recode(self, codes: np.ndarray, labels: list[str]) -> np.ndarray:
        """``codes`` into ``labels`` as codes into :attr:`labels` (int32)."""
        lut = [self._code.setdefault(lab, len(self._code)) for lab in labels]
        if len(self.labels) < len(self._code):
            self.labels = list(self._code)
        if lut == list(range(len(lut))):
            return codes
        return np.asarray(lut, dtype=np.int32)[codes]


def _stage_block(blk: RawBlock, periods: _PeriodCodes) -> Block:
    """Add the SUMO-frame positions and the period codes; drop the local positions."""
    cols = blk.cols
    x, y = local_to_sumo(cols["local_x"], cols["local_y"])
    out = {k: v for k, v in cols.items() if k not in _UNUSED}
    out["x_raw"], out["y_raw"] = x, y
    out["period"] = periods.recode(blk.codes, blk.labels)
    return out


def _block_rows(b: Block) -> int:
    return int(b["period"].size)


def _slice(b: Block, lo: int, hi: int | None = None) -> Block:
    return {k: v[lo:hi] for k, v in b.items()}


def _concat(parts: list[Block]) -> Block:
    if len(parts) == 1:
        return parts[0]
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def convert(
    src: str | Path,
    out: str | Path,
    *,
    location: str = "i-80",
    period: str | None = None,
    params: CleanParams | None = None,
    block_size: int = DEFAULT_BLOCK_SIZE,
    overwrite: bool = False,
) -> ConvertReport:
    """Import an NGSIM file into a cleaned Parquet dataset at ``out``.

    Parameters
    ----------
    src : path
        NGSIM trajectory file, either layout (see :mod:`ngsim_import.reader`).
    out : path
        Dataset directory to create.
    location : str
        Location to keep (data-portal CSV ``Location`` column), default ``"i-80"``.
    period : str or None
        Keep only this study period (``"0400-0415"``).
    params : CleanParams
    block_size : int [B]
        Read block size.
    overwrite : bool
        Replace an existing dataset at ``out``.

    Raises
    ------
    UserError
        Bad input (naming file, line, column), an empty selection, or ``out`` existing.
    """
    t_start = time.perf_counter()
    src_p = Path(src)
    info = detect_layout(src_p)
    _check_location(info, location)
    if not 1 <= block_size < 2**31:
        raise UserError(f"block size {block_size} B: must be from 1 B to 2 GiB")
    out_p = _check_target(src_p, Path(out), overwrite)
    prm = params or CleanParams()
    report = ConvertReport(source=str(src_p), out=str(out), layout=info.layout)
    try:
        out_p.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out_p.name}.tmp-", dir=out_p.parent))
    except OSError as exc:
        raise UserError(f"--out {str(out)!r}: cannot create the dataset there "
                        f"({exc.strerror}); choose a folder you can write to") from None
    try:
        periods = _PeriodCodes()
        seen: set[str] = set()  # periods of the location's rows, kept by --period or not

        def blocks() -> Iterator[Block]:
            for blk in _prefetch(
                iter_ngsim_arrays(
                    src_p,
                    location=location,
                    period=period,
                    block_size=block_size,
                    columns=_READ_COLUMNS,
                )
            ):
                if period is not None:
                    seen.update(blk.labels)
                if blk.num_rows:
                    report.rows_read += blk.num_rows
                    yield _stage_block(blk, periods)

        sink = _Sink(tmp, prm, periods)
        try:
            _pass_grouped(blocks(), sink)
            sink.close()
        except _NotGrouped:
            sink.close_quietly()  # its partial output is discarded just below
            # Rows of a vehicle are not contiguous (e.g. a time-ordered file): start again
            # with the two-pass, vehicle-sharded import.
            for child in tmp.iterdir():
                shutil.rmtree(child) if child.is_dir() else child.unlink()
            report.rows_read = 0
            sink = _Sink(tmp, prm, periods)
            n_shards = max(2, math.ceil(src_p.stat().st_size / SHARD_BYTES))
            try:
                _pass_sharded(blocks(), sink, tmp / "_stage", n_shards)
            finally:
                sink.close()
        except BaseException:
            sink.close_quietly()
            raise
        if report.rows_read == 0:
            raise UserError(_empty_message(src_p, location, period, seen))
        total, periods = sink.total, sink.periods
        if total.rows_out == 0:
            raise UserError(
                f"{src_p}: no rows left after cleaning ({total.rows_in} read: "
                f"{total.duplicates} duplicates, {total.non_finite} with a missing or "
                f"non-finite time or position, {total.short_track_rows} in tracks shorter "
                f"than {prm.min_track_samples} samples); check the file's Local_X, Local_Y "
                "and Global_Time columns"
            )
        report.clean = total.as_dict()
        report.periods = periods
        report.elapsed_s = time.perf_counter() - t_start
        meta = {
            "format": "erpf-sumo ngsim dataset 1",
            "source": str(src_p),
            "layout": info.layout,
            "location": location,
            "bucket_s": BUCKET_S,
            "periods": periods,
            "units": DATASET_UNITS,
            "frame": "SUMO net frame of sumo_nets/i80.net.xml (ngsim_import.frame.local_to_sumo)",
            "clean_params": asdict(prm),
            "clean_report": report.clean,
        }
        (tmp / META_NAME).write_text(json.dumps(meta, indent=2))
        _install(tmp, out_p)
    except OSError as exc:
        raise UserError(f"{exc.filename or src_p}: {exc.strerror or exc}; nothing was "
                        f"written to --out {str(out)!r}") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    report.elapsed_s = time.perf_counter() - t_start
    return report


def is_dataset_dir(path: Path) -> bool:
    """Whether ``path`` is a folder holding only what :func:`convert` writes (its
    ``_ngsim.json`` and ``period=*`` partition folders)."""
    if not path.is_dir() or not (path / META_NAME).is_file():
        return False
    return all(
        p.name == META_NAME or (p.name.startswith("period=") and p.is_dir() and
                                not p.is_symlink())
        for p in path.iterdir()
    )


def _check_location(info: Any, location: str | None) -> None:
    """A file without a ``Location`` column is I-80 (the original text files): asking for
    another location would silently keep every row."""
    if location is None or "Location" in info.columns:
        return
    if location.strip().lower() != "i-80":
        raise UserError(
            f"{info.path}: --location {location!r}, but the file has no Location column "
            "(its rows are I-80); drop --location or give a data-portal CSV"
        )


def _check_target(src: Path, out: Path, overwrite: bool) -> Path:
    """The resolved dataset folder to write, after refusing any ``out`` whose replacement
    could cost a file that is not a dataset of this tool.

    ``out`` may be missing, an empty folder, or (with ``overwrite``) a dataset folder
    (:func:`is_dataset_dir`). Nothing is created or removed here.
    """
    from erpf_sumo.outputs import check_out_dir

    check_out_dir(out)
    target = out.resolve()
    cwd = Path.cwd().resolve()
    if target == cwd or target in cwd.parents or target.parent == target:
        raise UserError(
            f"--out {str(out)!r} is {'the current folder' if target == cwd else 'above it'}; "
            "give a new folder for the dataset, e.g. --out results/i80_0400"
        )
    if target == src.resolve().parent or target in src.resolve().parents:
        raise UserError(
            f"--out {str(out)!r} holds the source file {str(src)!r}; give a folder outside it"
        )
    if not os.access(target.parent, os.W_OK | os.X_OK) and target.parent.exists():
        raise UserError(f"--out {str(out)!r}: {str(target.parent)!r} is not writable; choose "
                        "a folder you can write to")
    if target.is_dir() and any(target.iterdir()):
        if not is_dataset_dir(target):
            raise UserError(
                f"--out {str(out)!r} is a folder that is not an NGSIM dataset (no "
                f"{META_NAME}, or files besides it); it is never replaced: give a new folder"
            )
        if not overwrite:
            raise UserError(f"{out}: already exists; remove it or pass --overwrite")
    return target


def _install(tmp: Path, target: Path) -> None:
    """Move the finished dataset ``tmp`` to ``target``, replacing a dataset there; the
    previous one comes back if the move fails, and no copy of it is left behind."""
    if target.is_dir() and not any(target.iterdir()):
        target.rmdir()
    if not target.exists():
        tmp.rename(target)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
    old.rmdir()
    target.rename(old)
    try:
        tmp.rename(target)
    except BaseException:
        old.rename(target)
        raise
    shutil.rmtree(old, ignore_errors=True)


class _NotGrouped(Exception):
    """The rows of some (period, vehicle) are not contiguous in the source."""


_UNUSED = frozenset({"local_x", "local_y", "global_x", "global_y", "total_frames"})
#: NGSIM columns the import parses (the others are never converted from text).
_READ_COLUMNS = tuple(ngsim for ngsim, (name, _) in RENAME.items() if name not in _UNUSED) + (
    "Local_X",
    "Local_Y",
)
_SINK_ROWS = 1 << 18  # rows gathered before cleaning and writing a part (fewer, larger files)


class _Sink:
    """Cleans tables of whole vehicles and appends them to the dataset being built."""

    def __init__(self, root: Path, prm: CleanParams, periods: _PeriodCodes) -> None:
        self.root = root
        self.prm = prm
        self._labels = periods
        self.schema = dataset_schema()
        self.total = CleanReport()
        self.periods: dict[str, dict[str, float]] = {}
        self.k = 0
        self._pending: list[Block] = []
        self._rows = 0
        # One part is written in the background while the next is cleaned (Parquet
        # encoding releases the GIL); at most one is in flight, which bounds memory.
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="ngsim-write")
        self._writing: Future[None] | None = None

    def put(self, *blocks: Block) -> None:
        """Queue ``blocks`` (whole vehicles); clean and write once enough rows are queued."""
        for b in blocks:
            n = _block_rows(b)
            if n:
                self._pending.append(b)
                self._rows += n
        if self._rows >= _SINK_ROWS:
            self.flush()

    def flush(self) -> None:
        if self._rows:
            cols = _concat(self._pending)
            self._pending, self._rows = [], 0
            self._clean_write(cols)

    def _clean_write(self, cols: Block) -> None:
        cleaned, rep = clean_arrays(cols, self.prm, period_labels=list(self._labels.labels))
        del cols
        self.total.merge(rep)
        if rep.rows_out:
            _update_periods(self.periods, cleaned)
            self.wait()
            self._writing = self._pool.submit(_write_part, self.root, cleaned, self.schema, self.k)
            self.k += 1

    def wait(self) -> None:
        """Block until the part being written is on disk (re-raising its error)."""
        if self._writing is not None:
            fut, self._writing = self._writing, None
            fut.result()

    def close_quietly(self) -> None:
        """Stop the writer after an error elsewhere (its own error is not raised)."""
        try:
            self.wait()
        except Exception:  # noqa: BLE001 - the original error is the one that matters
            pass
        self._pool.shutdown(wait=True)

    def close(self) -> None:
        """Flush, wait for the writer and stop it."""
        try:
            self.flush()
            self.wait()
        finally:
            self._pool.shutdown(wait=True)


def _pass_grouped(blocks: Iterator[Block], sink: _Sink) -> None:
    """One pass for sources whose vehicles' rows are contiguous (the NGSIM files): every
    vehicle but the last of a block is complete and cleaned; the last is carried over
    (as views of its block, joined to the next block's rows only when the sink copies)."""
    finished: set[int] = set()
    carry: list[Block] = []  # pieces of the (period, vehicle) run still open
    carry_key: int | None = None
    for b in blocks:
        key = (b["period"].astype(np.int64) << 40) | b["vehicle_id"].astype(np.int64)
        change = np.flatnonzero(key[1:] != key[:-1]) + 1
        run_keys = key[np.concatenate([[0], change])]
        first = int(run_keys[0])
        if carry_key is not None and first != carry_key:
            finished.add(carry_key)  # the carried run ended with the previous block
        if np.unique(run_keys).size != run_keys.size or any(int(k) in finished for k in run_keys):
            raise _NotGrouped
        if not change.size:  # one run: all of it carried on
            if carry_key is not None and first != carry_key:
                sink.put(*carry)
                carry = []
            carry.append(b)
            carry_key = first
            continue
        last = int(change[-1])
        finished.update(int(k) for k in run_keys[:-1])
        sink.put(*carry, _slice(b, 0, last))
        carry, carry_key = [_slice(b, last)], int(run_keys[-1])
    sink.put(*carry)
    sink.flush()


def _pass_sharded(blocks: Iterator[Block], sink: _Sink, stage: Path, n_shards: int) -> None:
    """Two passes for any row order: stage rows into ``n_shards`` Arrow IPC files by
    vehicle id, then clean one shard (holding whole vehicles) at a time."""
    stage.mkdir()
    sinks: dict[int, pa.OSFile] = {}
    writers: dict[int, pa.ipc.RecordBatchStreamWriter] = {}
    try:
        for b in blocks:
            tab = _stage_arrow(b)
            shard_np = b["vehicle_id"] % n_shards
            for k in np.unique(shard_np):
                part = tab.filter(pa.array(shard_np == k))
                k = int(k)
                if k not in writers:
                    sinks[k] = pa.OSFile(str(stage / f"{k}.arrow"), "wb")
                    writers[k] = pa.ipc.new_stream(sinks[k], part.schema)
                writers[k].write_table(part)
    finally:
        for k, w in writers.items():
            w.close()
            sinks[k].close()
    for f in sorted(stage.glob("*.arrow"), key=lambda p: int(p.stem)):
        with pa.memory_map(str(f)) as src:
            tab = pa.ipc.open_stream(src).read_all()
            sink.put({n: tab.column(n).to_numpy() for n in tab.schema.names})
            del tab
        sink.flush()
        f.unlink()
    shutil.rmtree(stage)


_STAGE_INT = frozenset({"vehicle_id", "frame", "lane_id", "v_class", "preceding", "following"})


def _stage_arrow(b: Block) -> pa.Table:
    """A block as an Arrow table of fixed column types, whatever its numpy dtypes: integer
    columns int64 (a missing value, NaN in numpy, null), ``period`` int32, the rest float64."""
    cols = {}
    for k, v in b.items():
        typ = pa.int32() if k == "period" else pa.int64() if k in _STAGE_INT else pa.float64()
        cols[k] = pa.array(v, type=typ, from_pandas=v.dtype.kind == "f" and k in _STAGE_INT)
    return pa.table(cols)


def _prefetch(it: Iterator[pa.Table], depth: int = 1) -> Iterator[pa.Table]:
    """Run ``it`` in a background thread, ``depth`` items ahead (reading and parsing overlap
    cleaning and writing; pyarrow and numpy release the GIL). Errors are re-raised here."""
    q: queue.Queue[Any] = queue.Queue(maxsize=depth)
    stop = threading.Event()
    done = object()

    def work() -> None:
        try:
            for item in it:
                if stop.is_set():
                    return
                q.put(item)
            q.put(done)
        except BaseException as exc:  # noqa: BLE001 - handed to the consumer
            q.put(exc)

    th = threading.Thread(target=work, daemon=True)
    th.start()
    try:
        while True:
            item = q.get()
            if item is done:
                return
            if isinstance(item, BaseException):
                raise item
            yield item
    finally:
        stop.set()
        while th.is_alive():
            try:
                q.get_nowait()
            except queue.Empty:
                th.join(0.01)


def _empty_message(
    src: Path, location: str, period: str | None, periods: set[str] | None = None
) -> str:
    """Why ``convert`` found no rows: with ``periods`` (those of the location's rows in the
    file), the periods to pick from."""
    what = f"location {location!r}" + (f", period {period!r}" if period else "")
    if period is not None and periods:
        return (
            f"{src}: no rows for {what}; the file's rows of location {location!r} are of "
            f"period(s) {', '.join(sorted(periods))}: pick one with --period"
        )
    return (
        f"{src}: no rows for {what}; check --location / --period against the file "
        "(periods are named like 0400-0415)"
    )


def _update_periods(periods: dict[str, dict[str, float]], c: dict[str, np.ndarray]) -> None:
    code = c["period_code"]
    n_codes = int(code.max()) + 1
    first = np.full(n_codes, -1)
    first[code[::-1]] = np.arange(code.size)[::-1]  # first row of each code
    # Rows are sorted by (period, vehicle, t): each period is one contiguous block.
    for k in np.flatnonzero(first >= 0):
        lo = int(first[k])
        hi = int(np.searchsorted(code, k, side="right"))
        tt = c["t"][lo:hi]
        vv = c["vehicle_id"][lo:hi]
        label = str(c["period"][lo])
        entry = periods.setdefault(
            label, {"t_start": math.inf, "t_end": -math.inf, "rows": 0, "vehicles": 0}
        )
        entry["t_start"] = float(min(entry["t_start"], tt.min()))
        entry["t_end"] = float(max(entry["t_end"], tt.max()))
        entry["rows"] = int(entry["rows"] + (hi - lo))
        entry["vehicles"] = int(entry["vehicles"] + 1 + np.count_nonzero(np.diff(vv)))


_DICT_COLUMNS = (
    "vehicle_id",
    "track",
    "lane_id",
    "v_class",
    "length",
    "width",
    "preceding",
    "following",
)


def _write_part(root: Path, c: dict[str, np.ndarray], schema: pa.Schema, k: int) -> None:
    """Write cleaned rows into the hive layout ``period=P/bucket=B/part-k.parquet``.

    Rows are grouped by (period, bucket) with one stable argsort and written with
    ``pyarrow.parquet.write_table`` per group (faster than ``dataset.write_dataset``'s
    generic partitioner); the partition keys live in the paths, as in any hive dataset.
    """
    bucket = np.floor(c["t"] / BUCKET_S).astype(np.int64)
    code = c["period_code"].astype(np.int64)
    key = (code << 40) | (bucket - bucket.min())
    order = np.argsort(key, kind="stable")
    ks = key[order]
    cut = np.flatnonzero(ks[1:] != ks[:-1]) + 1
    bounds = np.concatenate([[0], cut, [ks.size]])
    arrays = []
    for f in schema:
        a = np.asarray(c[f.name])
        # NaN -> null only where a missing integer column arrived as float NaN.
        arrays.append(
            pa.array(
                a, type=f.type, from_pandas=a.dtype.kind == "f" and not pa.types.is_floating(f.type)
            )
        )
    tab = pa.Table.from_arrays(arrays, schema=schema).take(pa.array(order))
    for lo, hi in zip(bounds[:-1], bounds[1:], strict=True):
        first = order[lo]
        d = root / f"period={c['period'][first]}" / f"bucket={int(bucket[first])}"
        d.mkdir(parents=True, exist_ok=True)
        pq.write_table(
            tab.slice(int(lo), int(hi - lo)),
            d / f"part-{k}.parquet",
            compression="snappy",
            use_dictionary=list(_DICT_COLUMNS),
            row_group_size=1 << 20,
        )


@dataclass(frozen=True)
class DatasetInfo:
    """Summary of a dataset (its ``_ngsim.json``)."""

    path: Path
    periods: dict[str, dict[str, float]]
    meta: dict[str, Any]


def open_dataset(path: str | Path) -> DatasetInfo:
    """Read a dataset's summary; raise UserError when ``path`` is not one."""
    p = Path(path)
    meta_p = p / META_NAME
    if not meta_p.is_file():
        hint = (
            "; it looks like a raw NGSIM file: run `erpf-sumo ngsim convert` first"
            if p.is_file()
            else ""
        )
        raise UserError(f"{p}: not an NGSIM dataset (no {META_NAME}){hint}")
    try:
        meta = json.loads(meta_p.read_text())
        periods = meta["periods"]
        for entry in periods.values():
            float(entry["t_start"]), float(entry["t_end"])
    except (ValueError, KeyError, TypeError, AttributeError, UnicodeDecodeError) as exc:
        raise UserError(
            f"{meta_p}: damaged dataset summary ({type(exc).__name__}: {exc}); convert the "
            "NGSIM file again (`erpf-sumo ngsim convert SRC --out DATASET --overwrite`)"
        ) from None
    return DatasetInfo(p, periods, meta)


def resolve_period(info: DatasetInfo, period: str | None) -> str:
    """``period``, or the dataset's only period when None; UserError for a period the
    dataset does not hold, None with several, or a dataset without periods."""
    if not info.periods:
        raise UserError(
            f"{info.path}: holds no periods (its {META_NAME} lists none); convert the NGSIM "
            "file again (`erpf-sumo ngsim convert SRC --out DATASET --overwrite`)"
        )
    if period is None:
        if len(info.periods) != 1:
            raise UserError(
                f"{info.path}: holds periods {', '.join(sorted(info.periods))}; pick one with "
                "--period"
            )
        return next(iter(info.periods))
    if period not in info.periods:
        raise UserError(
            f"{info.path}: no period {period!r}; it holds {', '.join(sorted(info.periods))}"
        )
    return period


def load_window(
    path: str | Path,
    *,
    period: str | None = None,
    start: float | None = None,
    end: float | None = None,
    columns: list[str] | None = None,
) -> pa.Table:
    """Rows of one period between ``start`` and ``end`` seconds after the period's first row.

    Only the partitions of that period whose time bucket overlaps the window are opened.

    Returns
    -------
    pyarrow.Table
        Sorted by (vehicle_id, track, t); includes ``period``.

    Raises
    ------
    UserError
        Not a dataset, unknown period, or an empty window.
    """
    info = open_dataset(path)
    per = resolve_period(info, period)
    t0p = info.periods[per]["t_start"]
    t1p = info.periods[per]["t_end"]
    lo = t0p + (start if start is not None else 0.0)
    hi = t0p + end if end is not None else t1p
    if hi < lo:
        raise UserError(f"window {start}:{end} is empty (END before START)")
    flt = (
        (ds.field("period") == per)
        & (ds.field("bucket") >= math.floor(lo / BUCKET_S))
        & (ds.field("bucket") <= math.floor(hi / BUCKET_S))
        & (ds.field("t") >= lo - 1e-6)
        & (ds.field("t") <= hi + 1e-6)
    )
    try:
        dset = ds.dataset(info.path, format="parquet", partitioning=_partitioning())
        tab = dset.to_table(columns=columns, filter=flt)
    except (pa.ArrowException, OSError) as exc:
        raise UserError(
            f"{info.path}: a data file of the dataset cannot be read ({str(exc).splitlines()[0]}"
            "); convert the NGSIM file again (`erpf-sumo ngsim convert SRC --out DATASET "
            "--overwrite`)"
        ) from None
    if tab.num_rows == 0:
        raise UserError(
            f"{info.path}: window {start}:{end} s of period {per} has no rows "
            f"(the period spans 0:{t1p - t0p:.1f} s)"
        )
    keys = [k for k in ("vehicle_id", "track", "t") if k in tab.schema.names]
    return tab.sort_by([(k, "ascending") for k in keys])
