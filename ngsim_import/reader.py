"""Stream NGSIM trajectory files (either published layout) into SI-unit Arrow tables.

Memory stays bounded whatever the file size: the file is read block by block
(``block_size`` bytes at a time): the data-portal CSV with pyarrow's streaming reader
(``pyarrow.csv.open_csv``), the text layout in byte blocks cut at their last newline whose
runs of whitespace are collapsed to commas before pyarrow parses them. Each block is
filtered (location, period) and converted to SI units, and only the converted block is
handed on.

Layouts (see :mod:`ngsim_import.schema`) are told apart by the first line: a line holding
NGSIM column names is the data portal's CSV header; a line of 18 numbers (separated by runs
of whitespace, or by commas) is the original headerless text layout.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Collection, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, TypeVar

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pcsv

from erpf_sumo.errors import UserError
from ngsim_import.schema import (
    I80_LANES,
    INT_COLUMNS,
    PORTAL_EXTRA,
    RENAME,
    REQUIRED,
    TEXT_COLUMNS,
    VEHICLE_CLASSES,
)

Layout = Literal["csv-header", "text-18"]

DEFAULT_BLOCK_SIZE: int = 4 << 20
"""Bytes read per block [B]; peak memory is a small multiple of this."""

#: Offset between a period's nominal start and its first Global_Time [s]. The 4:00 pm I-80
#: file starts at 1113433134900 ms = 15:58:54.9 PDT, 65.1 s before 16:00.
PERIOD_LEAD_S: float = 65.1
#: Pacific Daylight Time offset from UTC on 2005-04-13 [s].
PDT_OFFSET_S: float = -7 * 3600.0

_T = TypeVar("_T")

_PERIOD_RE = re.compile(r"(?<!\d)(\d{4})-(\d{4})(?!\d)")


@dataclass(frozen=True)
class SourceInfo:
    """What :func:`detect_layout` found out about a file.

    Attributes
    ----------
    path : Path
    layout : {"csv-header", "text-18"}
    delimiter : str
        Field separator: "," or " " (runs of whitespace) for the text layout.
    columns : tuple[str, ...]
        Column names in file order, canonical NGSIM spelling where recognised.
    period : str | None
        Study period from the file name (``...0400-0415...``), else None (derived from time).
    """

    path: Path
    layout: Layout
    delimiter: str
    columns: tuple[str, ...]
    period: str | None


_CANON = {name.lower(): name for name in (*TEXT_COLUMNS, *PORTAL_EXTRA)}


def detect_layout(path: str | Path) -> SourceInfo:
    """Tell which NGSIM layout ``path`` is in, from its first non-empty line.

    Raises
    ------
    UserError
        Missing or empty file, a header without the required NGSIM columns (a non-NGSIM
        CSV), or a headerless line that is not 18 numbers.
    """
    p = Path(path)
    if p.is_dir():
        raise UserError(f"{p}: is a folder, not a CSV file; give the path of an NGSIM "
                        "trajectory file (the data-portal CSV or a trajectories-*.txt file)")
    if not p.is_file():
        raise UserError(f"{p}: no such file; give the path of an NGSIM trajectory file")
    with p.open("rb") as fh:
        first = b""
        lineno = 0
        for raw in iter(lambda: fh.readline(_FIRST_LINE_MAX), b""):
            lineno += 1
            if raw.strip():
                first = raw
                break
    if not first:
        raise UserError(f"{p}: the file is empty; expected NGSIM trajectory rows")
    text = first.decode("utf-8", errors="replace").strip().lstrip("\ufeff")
    if _NOT_TEXT_RE.search(text):
        raise UserError(
            f"{p}: line {lineno} is not text (it starts {_preview(first)}); this is not an "
            "NGSIM trajectory file: give the data-portal CSV or a trajectories-*.txt file"
        )
    m = _PERIOD_RE.search(p.name)
    period = f"{m.group(1)}-{m.group(2)}" if m else None
    if re.search(r"[A-DF-Za-df-z_]", text):  # letters other than an exponent's e: a header
        delim = "," if "," in text else ("\t" if "\t" in text else ",")
        names = [c.strip().strip('"') for c in text.split(delim)]
        canon = tuple(_CANON.get(n.lower(), n) for n in names)
        missing = [c for c in REQUIRED if c not in canon]
        if missing:
            known = sum(1 for c in canon if c in _CANON.values())
            what = "is not an NGSIM trajectory CSV" if known < 3 else "lacks NGSIM columns"
            shown = ", ".join(names[:12]) + (", ..." if len(names) > 12 else "")
            if len(shown) > 200:
                shown = shown[:200] + "..."
            raise UserError(
                f"{p}: line {lineno}: header {what}: missing column(s) {', '.join(missing)} "
                f"(header has {shown}); "
                "expected the NGSIM names Vehicle_ID, Frame_ID, Global_Time, Local_X, Local_Y, "
                "v_Length, v_Width, v_Class, Lane_ID, ..."
            )
        dup = sorted({c for c in canon if canon.count(c) > 1})
        if dup:
            raise UserError(f"{p}: line {lineno}: header repeats column(s) {', '.join(dup)}")
        return SourceInfo(p, "csv-header", delim, canon, period)
    delim = "," if "," in text else " "
    fields = text.split(",") if delim == "," else text.split()
    if len(fields) != len(TEXT_COLUMNS):
        raise UserError(
            f"{p}: line {lineno}: {len(fields)} fields, expected the 18 columns of the NGSIM "
            "text layout (or a CSV header with NGSIM column names); this is not an NGSIM file"
        )
    return SourceInfo(p, "text-18", delim, TEXT_COLUMNS, period)


#: Bytes of a line read when telling the layout; longer lines are cut there.
_FIRST_LINE_MAX = 1 << 16
#: Characters that no text line holds: controls other than tab, newline, carriage return
#: and form feed, and the replacement character of bytes that are not UTF-8.
_NOT_TEXT_RE = re.compile("[\x00-\x08\x0b\x0e-\x1f\x7f\ufffd]")


def _preview(raw: bytes, n: int = 60) -> str:
    """The start of ``raw`` as a printable repr of at most ``n`` characters (bytes that are
    not printable ASCII escaped, ``\\xNN``), with ``...`` when cut."""
    k = min(len(raw), n)
    while k and len(repr(raw[:k])) - 1 > n:
        k -= 1
    return repr(raw[:k])[1:] + ("..." if k < len(raw) else "")


def period_codes(t: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Study-period codes and labels (``"0400-0415"``, 12-hour clock as NGSIM names them).

    The slot is the 15-minute PDT slot containing ``t + PERIOD_LEAD_S``: each NGSIM period's
    clock starts about a minute before its nominal start.

    Parameters
    ----------
    t : (n,) float [s since the Unix epoch]

    Returns
    -------
    codes : (n,) int32
        Index into ``labels`` per row.
    labels : list of str
    """
    slot = np.floor((np.asarray(t, dtype=np.float64) + PERIOD_LEAD_S + PDT_OFFSET_S) / 900.0)
    ok = np.isfinite(slot)
    if not ok.all():  # a missing time: its row is dropped in cleaning, any period will do
        slot = np.where(ok, slot, slot[ok][0] if ok.any() else 0.0)
    slot_i = slot.astype(np.int64)
    lo = int(slot_i.min()) if slot_i.size else 0
    hi = int(slot_i.max()) if slot_i.size else 0
    if slot_i.size and hi == lo:  # the usual case for a block: one period
        uniq, inv = np.array([lo]), np.zeros(slot_i.size, dtype=np.int32)
    elif slot_i.size and hi - lo < 1024:  # a few periods: no sort needed
        present = np.zeros(hi - lo + 1, dtype=bool)
        present[slot_i - lo] = True
        uniq = np.flatnonzero(present) + lo
        remap = np.cumsum(present) - 1
        inv = remap[slot_i - lo]
    else:
        uniq, inv = np.unique(slot_i, return_inverse=True)
    labels = []
    for s in uniq:
        m0 = int(s * 15) % (24 * 60)
        m1 = (m0 + 15) % (24 * 60)
        h0, h1 = (m0 // 60) % 12 or 12, (m1 // 60) % 12 or 12
        labels.append(f"{h0:02d}{m0 % 60:02d}-{h1:02d}{m1 % 60:02d}")
    return inv.astype(np.int32), labels


def period_of_time(t: np.ndarray) -> np.ndarray:
    """Study-period label per epoch time (see :func:`period_codes`); (n,) object array."""
    codes, labels = period_codes(t)
    return np.asarray(labels, dtype=object)[codes]


def _arrow_type(name: str) -> pa.DataType:
    if name in INT_COLUMNS:
        return pa.int64()
    if name == "Location":  # few distinct values: filter on the dictionary
        return pa.dictionary(pa.int32(), pa.string())
    if name in PORTAL_EXTRA:
        return pa.string()
    return pa.float64()


def _bad_value_error(
    info: SourceInfo, exc: pa.ArrowInvalid, source: Any, skip_rows: int, line_offset: int
) -> UserError:
    """Turn pyarrow's conversion error into a message naming file, line and column.

    pyarrow names the column but not always the row (not with threads or column
    selection), so the row is found by re-reading that one column as text (error path only).
    """
    msg = str(exc)
    mcol = re.search(r"column #(\d+)", msg)
    mval = re.search(r"invalid value '([^']*)'", msg)
    icol = int(mcol.group(1)) if mcol else -1
    col = info.columns[icol] if 0 <= icol < len(info.columns) else "?"
    want = "an integer" if col in INT_COLUMNS else "a number"
    where = "a row"
    if col != "?":
        row = _locate_bad_value(source, info, col, skip_rows)
        if row is not None:
            where = f"line {row + skip_rows + line_offset}"
    value = f" {mval.group(1)!r}" if mval else ""
    return UserError(
        f"{info.path}: {where}, column {col}: value{value} is not {want}; fix or remove that row"
    )


_INT_RE = r"^\s*[+-]?\d+\s*$"
_FLOAT_RE = r"^\s*[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?\s*$|^\s*[+-]?(nan|inf)\s*$"


def _locate_bad_value(source: Any, info: SourceInfo, col: str, skip_rows: int) -> int | None:
    """1-based data row of the first value of ``col`` that is not a number (or None)."""
    if isinstance(source, pa.Buffer):
        source = pa.BufferReader(source)
    names = list(info.columns)
    reader = pcsv.open_csv(
        source,
        read_options=pcsv.ReadOptions(column_names=names, skip_rows=skip_rows, use_threads=False),
        parse_options=pcsv.ParseOptions(
            delimiter=info.delimiter if info.layout == "csv-header" else ","
        ),
        convert_options=pcsv.ConvertOptions(
            column_types={col: pa.string()}, include_columns=[col], strings_can_be_null=False
        ),
    )
    pattern = _INT_RE if col in INT_COLUMNS else _FLOAT_RE
    seen = 0
    for batch in reader:
        vals = batch.column(0)
        ok = pc.match_substring_regex(vals, pattern)
        bad = np.flatnonzero(~np.asarray(ok.to_numpy(zero_copy_only=False), dtype=bool))
        if bad.size:
            return seen + int(bad[0]) + 1
        seen += batch.num_rows
    return None


def _find_width_error(info: SourceInfo, start_line: int = 1) -> UserError:
    """Scan the file for the first row whose field count is not the header's (error path)."""
    n_expected = len(info.columns)
    with info.path.open("rb") as fh:
        for lineno, raw in enumerate(fh, start=1):
            if lineno < start_line or not raw.strip():
                continue
            s = raw.decode("utf-8", errors="replace").strip()
            n = len(s.split()) if info.delimiter == " " else len(s.split(info.delimiter))
            if n != n_expected:
                return UserError(
                    f"{info.path}: line {lineno}: {n} fields, expected {n_expected} "
                    f"({'NGSIM text layout' if info.layout == 'text-18' else 'as in the header'}); "
                    "fix or remove that row"
                )
    return UserError(f"{info.path}: a row has the wrong number of fields")


_CLASS_TEXT = ", ".join(f"{k} {v}" for k, v in VEHICLE_CLASSES.items())
#: Column -> what its value must be, for :func:`_check_values`.
_VALUE_RULES: dict[str, str] = {
    "v_Length": "a length > 0 ft",
    "v_Width": "a width > 0 ft",
    "v_Class": f"an NGSIM vehicle class ({_CLASS_TEXT})",
    "Lane_ID": f"an I-80 lane ({I80_LANES[0]} to {I80_LANES[-2]} mainline, "
    f"{I80_LANES[-1]} on-ramp)",
}


def _check_values(
    info: SourceInfo, block: pa.RecordBatch | pa.Table, location: str | None,
    first_line: Callable[[], int],
) -> None:
    """Refuse a physically impossible vehicle size, an unknown vehicle class or (on I-80) a
    lane that does not exist, in the rows of ``location``: UserError naming the file, line
    (``first_line()`` is the line of the block's first row), column and value. Missing
    values are left alone (they stay null)."""
    names = block.schema.names
    bad_rows: dict[str, np.ndarray] = {}
    for col in _VALUE_RULES:
        if col not in names:
            continue
        a = block.column(col).to_numpy(zero_copy_only=False)  # float with NaN where null
        with np.errstate(invalid="ignore"):
            if col == "v_Class":  # integers: 1, 2, 3
                ok = (a >= min(VEHICLE_CLASSES)) & (a <= max(VEHICLE_CLASSES))
            elif col == "Lane_ID":
                ok = (a >= I80_LANES[0]) & (a <= I80_LANES[-1])
            else:
                ok = (a > 0) & (a < np.inf)
        bad = ~ok & ~np.isnan(a) if a.dtype.kind == "f" else ~ok
        if bad.any():
            bad_rows[col] = bad
    if not bad_rows:
        return
    kept = _location_mask(block, location)
    first: tuple[int, str] | None = None
    for col, bad in bad_rows.items():
        if col == "Lane_ID":  # other locations number their lanes otherwise
            bad = bad & _location_mask(block, "i-80", location)
        rows = np.flatnonzero(bad & kept)
        if rows.size and (first is None or rows[0] < first[0]):
            first = (int(rows[0]), col)
    if first is None:
        return
    row, col = first
    value = block.column(col)[row].as_py()
    text = f"{value:g}" if isinstance(value, float) else str(value)
    raise UserError(
        f"{info.path}: line {first_line() + row}, column {col}: value {text!r} is not "
        f"{_VALUE_RULES[col]}; fix or remove that row"
    )


def _location_mask(
    block: pa.RecordBatch | pa.Table, location: str | None, default: str | None = None
) -> np.ndarray:
    """(n,) whether each row is of ``location`` (case-insensitive; None: every row). Rows of
    a file without a ``Location`` column are of ``default`` when given, else of any."""
    n = block.num_rows
    if location is None:
        return np.ones(n, dtype=bool)
    if "Location" not in block.schema.names:
        same = default is None or default.strip().lower() == location.strip().lower()
        return np.full(n, same)
    loc = block.column("Location")
    loc = loc.combine_chunks() if isinstance(loc, pa.ChunkedArray) else loc
    if pa.types.is_dictionary(loc.type):
        loc = loc.cast(pa.string())
    hit = _is_location(loc, location)
    return np.asarray(hit.to_numpy(zero_copy_only=False), dtype=bool)


def _is_location(names: pa.Array, location: str) -> pa.BooleanArray:
    """Whether each of ``names`` (a string array) is ``location``: trimmed, case-insensitive;
    False where null."""
    return pc.fill_null(pc.equal(pc.utf8_lower(pc.utf8_trim_whitespace(names)),
                                 location.lower()), False)


def _filter_location(
    block: pa.RecordBatch | pa.Table, location: str | None
) -> pa.RecordBatch | pa.Table:
    """Rows of ``block`` whose ``Location`` is ``location`` (case-insensitive); a block whose
    locations all match is returned as is (no copy)."""
    if location is None or "Location" not in block.schema.names:
        return block
    loc = block.column("Location")
    loc = loc.combine_chunks() if isinstance(loc, pa.ChunkedArray) else loc
    if pa.types.is_dictionary(loc.type):
        hit = _is_location(loc.dictionary, location)
        if loc.null_count == 0 and pc.all(hit).as_py() is not False:
            return block  # every dictionary entry (hence every row) matches
        mask = pc.fill_null(pc.take(hit, loc.indices), False)
    else:
        mask = _is_location(loc, location)
    return block.filter(mask)


def _convert_block(
    info: SourceInfo, block: pa.RecordBatch | pa.Table, location: str | None, period: str | None
) -> pa.Table:
    """Filter one block by location and period, rename to the raw frame and convert to SI:
    :func:`_block_arrays` as an Arrow table, with the file's own column types and missing
    values as nulls (absent columns all null)."""
    raw = _block_arrays(info, block, location, period, RENAME)
    n = raw.num_rows
    present = set(block.schema.names)
    cols: dict[str, pa.Array] = {}
    for ngsim, (name, scale) in RENAME.items():
        if ngsim in present:
            arr = pa.array(raw.cols[name], from_pandas=True)  # NaN (a null) -> null
            if scale == 1.0:
                arr = arr.cast(block.schema.field(ngsim).type)
            cols[name] = arr
        else:
            cols[name] = pa.nulls(n, pa.int64() if ngsim in INT_COLUMNS else pa.float64())
    per = pa.DictionaryArray.from_arrays(
        pa.array(raw.codes, pa.int32()), pa.array(raw.labels, pa.string())
    ).cast(pa.string())
    return pa.table({"period": per, **cols})


@dataclass
class RawBlock:
    """One block of the raw frame as numpy arrays (what :func:`iter_ngsim_arrays` yields).

    Attributes
    ----------
    cols : dict of (n,) arrays
        Raw-frame columns (:data:`ngsim_import.schema.RAW_UNITS` names, SI units); a column
        that is absent from the file is all NaN. Arrays may be read-only views of Arrow
        buffers.
    codes : (n,) int32
        Study-period code per row, index into ``labels``.
    labels : list of str
    """

    cols: dict[str, np.ndarray]
    codes: np.ndarray
    labels: list[str]

    @property
    def num_rows(self) -> int:
        return int(self.codes.size)


def _block_arrays(
    info: SourceInfo,
    block: pa.RecordBatch | pa.Table,
    location: str | None,
    period: str | None,
    wanted: Collection[str],
) -> RawBlock:
    """Filter one block by location and period, rename to the raw frame and convert to SI,
    as numpy arrays, for the NGSIM columns ``wanted`` only (missing values NaN; absent
    columns all NaN). :func:`_convert_block` is this as an Arrow table."""
    names = block.schema.names
    block = _filter_location(block, location)
    n = block.num_rows
    cols: dict[str, np.ndarray] = {}
    for ngsim, (name, scale) in RENAME.items():
        if ngsim not in wanted:
            continue
        if ngsim in names:
            a = block.column(ngsim).to_numpy(zero_copy_only=False)
            if scale != 1.0:
                a = a.astype(np.float64, copy=False) * scale
            cols[name] = a
        else:
            cols[name] = np.full(n, np.nan)
    if info.period is not None:
        codes, labels = np.zeros(n, dtype=np.int32), [info.period]
    else:
        codes, labels = period_codes(cols["t"])
    if period is not None and n:
        if period not in labels:
            return RawBlock({k: v[:0] for k, v in cols.items()}, codes[:0], labels)
        hit = codes == labels.index(period)
        if not hit.all():
            cols = {k: v[hit] for k, v in cols.items()}
            codes = codes[hit]
    return RawBlock(cols, codes, labels)


def _text_block_to_csv(buf: bytes) -> bytes:
    """Collapse runs of spaces/tabs to one comma and strip them at line ends (vectorised)."""
    a = np.frombuffer(buf, dtype=np.uint8)
    ws = (a == 32) | (a == 9) | (a == 13)
    if not ws.any():
        return buf
    # Run boundaries of whitespace.
    d = np.diff(ws.astype(np.int8), prepend=np.int8(0), append=np.int8(0))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)  # exclusive
    before = np.where(starts > 0, a[np.maximum(starts - 1, 0)], 10)
    after = np.where(ends < a.size, a[np.minimum(ends, a.size - 1)], 10)
    inner = (before != 10) & (after != 10)  # a separator between two fields
    keep = ~ws
    keep[starts[inner]] = True
    out = a[keep].copy()
    out[ws[keep]] = 44
    return out.tobytes()


def iter_ngsim(
    path: str | Path,
    *,
    location: str | None = "i-80",
    period: str | None = None,
    block_size: int = DEFAULT_BLOCK_SIZE,
) -> Iterator[pa.Table]:
    """Yield the rows of an NGSIM file as SI-unit Arrow tables, one per block read.

    Parameters
    ----------
    path : str or Path
        A data-portal CSV (with header) or an original 18-column text file.
    location : str or None
        Keep rows whose ``Location`` is this (case-insensitive); files without a
        ``Location`` column are taken to be of this location. None keeps all.
    period : str or None
        Keep only this study period (e.g. ``"0400-0415"``).
    block_size : int [B]
        Bytes per block.

    Yields
    ------
    pyarrow.Table
        Columns of :data:`ngsim_import.schema.RAW_UNITS` (absent optional columns null).

    Raises
    ------
    UserError
        Naming the file, line and column of the first bad row.
    """
    info = detect_layout(path)
    wanted = [c for c in info.columns if c in RENAME or c == "Location"]

    def conv(block: pa.RecordBatch | pa.Table) -> pa.Table:
        return _convert_block(info, block, location, period)

    if info.layout == "csv-header":
        yield from _iter_csv(info, wanted, conv, block_size, location)
    else:
        yield from _iter_blocks(info, wanted, conv, block_size, location)


def iter_ngsim_arrays(
    path: str | Path,
    *,
    location: str | None = "i-80",
    period: str | None = None,
    block_size: int = DEFAULT_BLOCK_SIZE,
    columns: Collection[str] | None = None,
) -> Iterator[RawBlock]:
    """:func:`iter_ngsim` as numpy blocks (:class:`RawBlock`), parsing only ``columns``.

    Parameters
    ----------
    columns : collection of str, optional
        NGSIM names (:data:`ngsim_import.schema.RENAME` keys) to parse and return; default
        all. Columns left out are not even converted from text, so a malformed value in one
        of them goes unnoticed (the others are checked as by :func:`iter_ngsim`).

    See :func:`iter_ngsim` for the other parameters and the errors raised.
    """
    info = detect_layout(path)
    keep = set(RENAME if columns is None else columns) | set(REQUIRED)
    wanted = [c for c in info.columns if c in keep or c == "Location"]

    def conv(block: pa.RecordBatch | pa.Table) -> RawBlock:
        return _block_arrays(info, block, location, period, keep)

    if info.layout == "csv-header":
        yield from _iter_csv(info, wanted, conv, block_size, location)
    else:
        yield from _iter_blocks(info, wanted, conv, block_size, location)


def _iter_csv(
    info: SourceInfo,
    wanted: list[str],
    conv: Callable[[pa.RecordBatch], _T],
    block_size: int,
    location: str | None,
) -> Iterator[_T]:
    """The data-portal CSV: pyarrow's streaming reader (``open_csv``), only the ``wanted``
    columns converted, with their types given (no inference); ``conv`` of each block, after
    :func:`_check_values` of the rows of ``location``."""
    names = list(info.columns)
    skip = 0  # lines up to and including the header
    with info.path.open("rb") as fh:
        for raw in fh:
            skip += 1
            if raw.strip():
                break
    ropts = pcsv.ReadOptions(
        column_names=names, skip_rows=skip, block_size=block_size, use_threads=True
    )
    popts = pcsv.ParseOptions(delimiter=info.delimiter)
    copts = pcsv.ConvertOptions(
        column_types={c: _arrow_type(c) for c in wanted},
        include_columns=wanted,
        strings_can_be_null=False,
    )
    try:
        reader = pcsv.open_csv(
            info.path, read_options=ropts, parse_options=popts, convert_options=copts
        )
        seen = 0  # data rows before the batch
        for batch in reader:
            _check_values(info, batch, location, lambda n=skip + seen + 1: n)
            seen += batch.num_rows
            yield conv(batch)
    except pa.ArrowInvalid as exc:
        if "Expected" in str(exc) and "columns" in str(exc):
            raise _find_width_error(info, start_line=skip + 1) from None
        raise _bad_value_error(info, exc, info.path, skip, 0) from None


def _iter_blocks(
    info: SourceInfo,
    wanted: list[str],
    conv: Callable[[pa.Table], _T],
    block_size: int,
    location: str | None,
) -> Iterator[_T]:
    """The text layout: read ``block_size`` bytes at a time, cut at the last newline,
    collapse runs of whitespace to commas (numpy), parse the block with pyarrow's
    multi-threaded CSV parser, yield ``conv`` of it after :func:`_check_values` of the rows
    of ``location``. (Also works for a headered CSV.)"""
    names = list(info.columns)
    types = {c: _arrow_type(c) for c in wanted}
    ropts = pcsv.ReadOptions(column_names=names, use_threads=True, block_size=1 << 22)
    popts = pcsv.ParseOptions(
        delimiter=info.delimiter if info.layout == "csv-header" else ",",
    )
    copts = pcsv.ConvertOptions(
        column_types=types, include_columns=wanted, strings_can_be_null=False
    )
    collapse = info.layout == "text-18" and info.delimiter == " "
    offset0 = 0  # byte offset of the current block in the file
    rest = b""
    with info.path.open("rb") as fh:
        if info.layout == "csv-header":  # skip up to and including the header line
            for raw in fh:
                offset0 += len(raw)
                if raw.strip():
                    break
        while True:
            chunk = fh.read(block_size)
            data = rest + chunk if rest else chunk
            if not data:
                break
            if chunk:
                cut = data.rfind(b"\n") + 1
                if cut == 0:
                    rest = data
                    continue
                rest = data[cut:]
            else:
                cut, rest = len(data), b""
            buf = pa.py_buffer(data)
            csv = pa.py_buffer(_text_block_to_csv(data[:cut])) if collapse else buf.slice(0, cut)
            try:
                table = pcsv.read_csv(
                    csv, read_options=ropts, parse_options=popts, convert_options=copts
                )
            except pa.ArrowInvalid as exc:
                line0 = _lines_before(info.path, offset0)
                if "Expected" in str(exc) and "columns" in str(exc):
                    raise _find_width_error(info, start_line=line0 + 1) from None
                raise _bad_value_error(info, exc, csv, 0, line0) from None
            del csv, buf, data
            _check_values(info, table, location,
                          lambda at=offset0: _lines_before(info.path, at) + 1)
            yield conv(table)
            offset0 += cut
            if not chunk:
                break


def _lines_before(path: Path, offset: int) -> int:
    """Newlines in the first ``offset`` bytes of ``path`` (error path only)."""
    n = 0
    with path.open("rb") as fh:
        while offset > 0:
            part = fh.read(min(offset, 1 << 24))
            if not part:
                break
            n += part.count(b"\n")
            offset -= len(part)
    return n


def read_ngsim(
    path: str | Path,
    *,
    location: str | None = "i-80",
    period: str | None = None,
    block_size: int = DEFAULT_BLOCK_SIZE,
) -> pa.Table:
    """Read a whole NGSIM file into one SI-unit table (for files that fit in memory).

    See :func:`iter_ngsim` for the parameters; :func:`ngsim_import.dataset.convert` streams
    instead.
    """
    tables = list(iter_ngsim(path, location=location, period=period, block_size=block_size))
    if not tables:
        return _convert_block(detect_layout(path), _empty_block(), location, period)
    return pa.concat_tables(tables)


def _empty_block() -> pa.Table:
    return pa.table({c: pa.array([], _arrow_type(c)) for c in TEXT_COLUMNS})
