"""The import's output is frozen: the datasets built from a deliberately awkward input (two
locations, two periods, duplicates, a spike, a gap, a lasting jump, a missing position,
empty integer fields, a short track, vehicles spanning many read blocks), read in several
block sizes, in both layouts and in time order (the sharded import), match a compact
reference, ``fixtures/frozen_output.parquet``.

What is compared, per case:

- exactly: the data files (partition paths ``period=P/bucket=B/part-k.parquet``) and their
  row counts, the cleaning report, the periods' row and vehicle counts, the column types,
  every column's null count, and every integer column in full (sha256 of its values in the
  canonical order ``period, vehicle_id, track, frame``);
- within ``ATOL`` = 1e-6 in the column's SI unit (m, m/s, m/s^2, s): every float column's
  minimum, maximum and mean, the periods' start and end times, and all values of the
  sampled rows (the first and last row of every track and every ``STRIDE``-th row of a
  track), integer and partition values of those rows exactly.

Floats are compared with a tolerance because the smoother's last bits differ between CPUs
and math-library builds. A change to cleaning, smoothing, partitioning or column types shows
up as the list of differences.

Refresh the reference only for an intended change of the output::

    ERPF_REFRESH_FROZEN=1 .venv/bin/pytest tests/ngsim/test_frozen_output.py

writes ``fixtures/frozen_output.parquet`` from the current code and fails the tests on
purpose, since they would only compare the output with itself; run them again without the
variable to test.
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from ngsim_import.dataset import META_NAME, convert

from .conftest import DERIVED, TRUCK
from .test_reader import write_text_layout

FROZEN = Path(__file__).resolve().parent / "fixtures" / "frozen_output.parquet"
REFRESH_ENV = "ERPF_REFRESH_FROZEN"
ATOL = 1e-6  # [m], [m/s], [m/s^2], [s]: in each float column's own unit
STRIDE = 50  # every STRIDE-th row of a track is sampled (besides its first and last)
KEY = ["period", "vehicle_id", "track", "frame"]
_META_KEY = b"erpf_frozen"


def awkward_source(path: Path, time_major: bool = False) -> Path:
    """Write the awkward data-portal CSV (with a Location column) to ``path``."""
    truck = pd.read_csv(TRUCK)
    bad = truck.assign(Vehicle_ID=3600)
    bad.loc[100, "Local_Y"] += 40.0  # a spike (one row away and back)
    bad.loc[700:, "Local_Y"] += 300.0  # a lasting jump: the track splits
    bad.loc[350, "Local_X"] = np.nan  # a missing position
    bad = bad.drop(index=range(400, 420))  # a 2 s gap
    bad = pd.concat([bad, bad.iloc[200:206]]).sort_index(kind="stable")  # duplicates
    bad = bad.drop(index=range(880, 1002))  # a gap leaving a 3-row (too short) track
    other = truck.assign(Vehicle_ID=9036, Local_X=truck["Local_X"] + 5.0)  # another location
    later = pd.read_csv(DERIVED)
    later = later.assign(Global_Time=later["Global_Time"] + 900_000)  # the next period
    parts = [
        pd.read_csv(DERIVED).assign(Location="i-80"),
        other.assign(Location="us-101"),
        bad.assign(Location=" I-80 "),
        later.assign(Location="i-80"),
    ]
    df = pd.concat(parts, ignore_index=True)
    df["Preceding"] = df["Preceding"].astype("Int64")
    df.loc[5:9, "Preceding"] = pd.NA  # empty integer fields
    if time_major:  # rows of a vehicle not contiguous: the vehicle-sharded import
        df = df.sort_values(["Global_Time", "Vehicle_ID"], kind="stable")
    df.to_csv(path, index=False, float_format="%.3f")
    return path


CASES = {
    "csv-default": ("csv", {}),
    "csv-4k": ("csv", {"block_size": 1 << 12}),
    "csv-16k-us101": ("csv", {"block_size": 1 << 14, "location": "us-101"}),
    "csv-period": ("csv", {"period": "0415-0430"}),
    "csv-time-major": ("csv-time-major", {"block_size": 1 << 14}),
    "text-4k": ("text", {"block_size": 1 << 12}),
}


@dataclass
class Built:
    """One case's dataset: its rows in canonical order (partition keys included), the data
    files with their row counts, the column types and ``_ngsim.json``."""

    table: pd.DataFrame
    files: dict[str, int]
    types: dict[str, str]
    meta: dict[str, Any]


def read_built(root: Path) -> Built:
    parts, files = [], {}
    types: dict[str, str] = {}
    for f in sorted(root.rglob("*.parquet")):
        rel = f.relative_to(root).as_posix()
        tab = pq.read_table(f, partitioning=None)
        files[rel] = tab.num_rows
        types = {n: str(tab.schema.field(n).type) for n in tab.schema.names}
        keys = dict(p.split("=", 1) for p in rel.split("/")[:-1])
        df = tab.to_pandas(types_mapper={pa.int64(): pd.Int64Dtype()}.get)
        df.insert(0, "bucket", int(keys["bucket"]))
        df.insert(0, "period", keys["period"])
        parts.append(df)
    table = pd.concat(parts, ignore_index=True).sort_values(KEY, kind="stable")
    meta = json.loads((root / META_NAME).read_text())
    return Built(table.reset_index(drop=True), files, types, meta)


def build(case: str, tmp: Path) -> Built:
    layout, kw = CASES[case]
    src = awkward_source(tmp / f"awkward-{case}.csv", time_major=layout == "csv-time-major")
    if layout == "text":
        txt = tmp / "trajectories.txt"
        df = pd.read_csv(src)
        df = df[df["Location"].str.strip().str.lower() == "i-80"]
        write_text_layout(df.assign(Preceding=df["Preceding"].fillna(0).astype(int)), txt)
        src = txt
    out = tmp / f"ds-{case}"
    convert(src, out, **kw)
    return read_built(out)


# ------------------------------------------------------------------------ the reference
def _is_float(s: pd.Series) -> bool:
    return pd.api.types.is_float_dtype(s.dtype)


def _int_digest(s: pd.Series) -> str:
    null = s.isna().to_numpy()
    h = hashlib.sha256(null.tobytes())
    h.update(s.fillna(0).to_numpy(np.int64).astype("<i8").tobytes())
    return h.hexdigest()[:16]


def summarise(b: Built) -> dict[str, Any]:
    """Everything of a case compared over all rows (see the module docstring)."""
    cols: dict[str, Any] = {}
    for name in b.types:
        s = b.table[name]
        entry: dict[str, Any] = {"nulls": int(s.isna().sum())}
        if _is_float(s):
            v = s.dropna().to_numpy(float)
            if v.size:  # a column absent from the source is all null
                entry.update(min=float(v.min()), max=float(v.max()), mean=float(v.mean()))
        else:
            entry["sha256"] = _int_digest(s)
        cols[name] = entry
    return {
        "files": b.files,
        "types": b.types,
        "clean_report": b.meta["clean_report"],
        "periods": b.meta["periods"],
        "columns": cols,
    }


def sample(b: Built) -> pd.DataFrame:
    """First and last row of every track and every STRIDE-th row of a track."""
    t = b.table
    g = t.groupby(["period", "vehicle_id", "track"], sort=False)
    k = g.cumcount()
    last = k == g["frame"].transform("size") - 1
    return t[(k % STRIDE == 0) | last].reset_index(drop=True)


def _float_close(a: pd.Series, b: pd.Series) -> np.ndarray:
    x, y = a.to_numpy(float, na_value=np.nan), b.to_numpy(float, na_value=np.nan)
    return (np.isnan(x) & np.isnan(y)) | (np.abs(x - y) <= ATOL)


def _same(a: pd.Series, b: pd.Series) -> np.ndarray:
    if _is_float(a) or _is_float(b):
        return _float_close(a, b)
    return ((a.isna() & b.isna()) | (a == b).fillna(False)).to_numpy(bool)


def write_reference(built: dict[str, Built], path: Path = FROZEN) -> None:
    """One row per distinct sampled row (``cases`` lists the cases it belongs to); the
    cases' summaries in the schema metadata."""
    rows: list[pd.DataFrame] = []
    for case in sorted(built):
        s = sample(built[case])
        for prev in rows:  # rows equal (within ATOL) to another case's are stored once
            m = s.merge(prev, on=KEY, how="inner", suffixes=("", "_ref"))
            ok = np.ones(len(m), bool)
            for c in s.columns:
                if c not in KEY:
                    ok &= _same(m[c], m[f"{c}_ref"])
            shared = m.loc[ok, KEY]
            hit = prev.merge(shared.assign(_hit=True), on=KEY, how="left")["_hit"].eq(True)
            prev.loc[hit.to_numpy(), "cases"] += f",{case}"
            s = s.merge(shared.assign(_hit=True), on=KEY, how="left")
            s = s[s.pop("_hit").ne(True)]
        rows.append(s.assign(cases=case))
    ref = pd.concat(rows, ignore_index=True)
    tab = pa.Table.from_pandas(ref, preserve_index=False)
    summaries = {case: summarise(b) for case, b in sorted(built.items())}
    packed = base64.b64encode(zlib.compress(json.dumps(summaries, sort_keys=True).encode(), 9))
    # Written as the file's key-value metadata, not the Arrow schema's (which Parquet would
    # store twice); the column types are Parquet's own.
    tab = tab.replace_schema_metadata(None)
    with pq.ParquetWriter(
        path, tab.schema, compression="zstd", compression_level=19, store_schema=False
    ) as w:
        w.write_table(tab)
        w.add_key_value_metadata({_META_KEY: packed})


def read_reference(path: Path = FROZEN) -> tuple[pd.DataFrame, dict[str, Any]]:
    tab = pq.read_table(path)
    packed = pq.ParquetFile(path).metadata.metadata[_META_KEY]
    summaries = json.loads(zlib.decompress(base64.b64decode(packed)))
    ref = tab.to_pandas(types_mapper={pa.int64(): pd.Int64Dtype()}.get)
    return ref, summaries


def _approx(a: Any, b: Any) -> bool:
    """Equal, floats within ATOL, recursively."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_approx(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_approx(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) or isinstance(b, float):
        return abs(float(a) - float(b)) <= ATOL
    return a == b


def differences(case: str, got: Built, ref: pd.DataFrame, summaries: dict[str, Any]) -> list[str]:
    """What of ``got`` differs from the reference of ``case`` (empty: it matches)."""
    want = summaries[case]
    have = summarise(got)
    out = [
        f"{what}: {have[what]!r} != {want[what]!r}"
        for what in ("files", "types", "clean_report", "periods")
        if not _approx(have[what], want[what])
    ]
    for name, w in want["columns"].items():
        h = have["columns"].get(name)
        if h is None or not _approx(h, w):
            out.append(f"column {name}: {h} != {w}")
    rows = ref[ref["cases"].str.split(",").map(lambda cs: case in cs)].drop(columns="cases")
    m = rows.merge(got.table, on=KEY, how="left", suffixes=("_ref", ""), indicator=True)
    missing = m["_merge"] != "both"
    if missing.any():
        out.append(f"{int(missing.sum())} reference rows missing, e.g. "
                   f"{m.loc[missing, KEY].head(3).to_dict('records')}")
    m = m[~missing]
    for c in rows.columns:
        if c in KEY:
            continue
        bad = ~_same(m[c], m[f"{c}_ref"])
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            out.append(f"{c}: {int(bad.sum())} of {len(m)} sampled rows differ, e.g. "
                       f"{m.iloc[i][KEY].to_dict()}: {m[c].iloc[i]!r} != "
                       f"{m[f'{c}_ref'].iloc[i]!r}")
    return out


# ------------------------------------------------------------------------ the tests
@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Built]:
    tmp = tmp_path_factory.mktemp("frozen")
    res = {case: build(case, tmp) for case in sorted(CASES)}
    if os.environ.get(REFRESH_ENV) == "1":
        write_reference(res)
        pytest.fail(f"{REFRESH_ENV}=1: wrote {FROZEN.name} from this code; run the tests again "
                    f"without {REFRESH_ENV} to compare against it")
    return res


@pytest.fixture(scope="module")
def reference(built: dict[str, Built]) -> tuple[pd.DataFrame, dict[str, Any]]:
    return read_reference()


@pytest.mark.parametrize("case", sorted(CASES))
def test_output_matches_the_reference(
    built: dict[str, Built], reference: tuple[pd.DataFrame, dict[str, Any]], case: str
) -> None:
    ref, summaries = reference
    n_rows = int(ref["cases"].str.split(",").map(lambda cs: case in cs).sum())
    assert n_rows >= 20  # every case has sampled rows to compare
    assert differences(case, built[case], ref, summaries) == []


def test_a_perturbed_value_is_reported(
    built: dict[str, Built], reference: tuple[pd.DataFrame, dict[str, Any]]
) -> None:
    ref, summaries = reference
    case = "csv-default"
    got = built[case]
    rows = ref[ref["cases"].str.contains(case)]
    key = rows.iloc[len(rows) // 2][KEY]
    at = (got.table[KEY] == key.to_numpy()).all(axis=1).to_numpy()
    assert at.sum() == 1
    for col, delta, unit_ok in (("x", 3 * ATOL, 0.5 * ATOL), ("vx", 3 * ATOL, 0.5 * ATOL)):
        small = Built(got.table.copy(), got.files, got.types, got.meta)
        small.table.loc[at, col] += unit_ok  # within the tolerance: no difference
        assert differences(case, small, ref, summaries) == []
        big = Built(got.table.copy(), got.files, got.types, got.meta)
        big.table.loc[at, col] += delta
        found = differences(case, big, ref, summaries)
        assert len(found) == 1 and found[0].startswith(f"{col}: 1 of "), found
    # An integer value off by one, a dropped data file and a changed count are all reported.
    lane = Built(got.table.copy(), got.files, got.types, got.meta)
    lane.table.loc[at, "lane_id"] += 1
    found = differences(case, lane, ref, summaries)
    assert [f.split(":")[0] for f in found] == ["column lane_id", "lane_id"]
    files = dict(got.files)
    files.pop(sorted(files)[-1])
    fewer = Built(got.table, files, got.types, got.meta)
    assert [f.split(":")[0] for f in differences(case, fewer, ref, summaries)] == ["files"]
    meta = json.loads(json.dumps(got.meta))
    meta["clean_report"]["spikes"] += 1
    spikes = Built(got.table, got.files, got.types, meta)
    assert [f.split(":")[0] for f in differences(case, spikes, ref, summaries)] == [
        "clean_report"
    ]
