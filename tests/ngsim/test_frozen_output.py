"""The import's output is frozen: every data file of the datasets built from a deliberately
awkward input (two locations, two periods, duplicates, a spike, a gap, a lasting jump, a
missing position, empty integer fields, a short track, vehicles spanning many read blocks),
read in several block sizes, in both layouts and in time order (the sharded import), hashes
to the values recorded with the reference implementation (commit 82fb8cf, before the
throughput work).

A change to cleaning, smoothing, partitioning or column types shows up here as the list of
(file, column) whose values changed. Refresh ``FROZEN`` only for an intended change:
``python -m tests.ngsim.test_frozen_output``.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from ngsim_import.dataset import META_NAME, convert

from .conftest import DERIVED, TRUCK
from .test_reader import write_text_layout

FROZEN = Path(__file__).resolve().parent / "fixtures" / "frozen_output.json"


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


def dataset_digest(root: Path) -> dict[str, object]:
    """sha256 per (data file, column) of the values (nulls included) and the summary."""
    files: dict[str, dict[str, str]] = {}
    for f in sorted(root.rglob("*.parquet")):
        tab = pq.read_table(f, partitioning=None)
        cols = {}
        for name in tab.schema.names:
            col = tab.column(name).combine_chunks()
            h = hashlib.sha256(str(col.type).encode())
            h.update(np.asarray(col.is_null().to_numpy(zero_copy_only=False)).tobytes())
            h.update(np.ascontiguousarray(col.fill_null(0).to_numpy()).tobytes())
            cols[name] = h.hexdigest()[:16]
        files[f.relative_to(root).as_posix()] = cols
    meta = json.loads((root / META_NAME).read_text())
    return {
        "files": files,
        "periods": meta["periods"],
        "clean_report": meta["clean_report"],
    }


CASES = {
    "csv-default": ("csv", {}),
    "csv-4k": ("csv", {"block_size": 1 << 12}),
    "csv-16k-us101": ("csv", {"block_size": 1 << 14, "location": "us-101"}),
    "csv-period": ("csv", {"period": "0415-0430"}),
    "csv-time-major": ("csv-time-major", {"block_size": 1 << 14}),
    "text-4k": ("text", {"block_size": 1 << 12}),
}


def build(case: str, tmp: Path) -> dict[str, object]:
    layout, kw = CASES[case]
    src = awkward_source(tmp / "awkward.csv", time_major=layout == "csv-time-major")
    if layout == "text":
        txt = tmp / "trajectories.txt"
        df = pd.read_csv(src)
        df = df[df["Location"].str.strip().str.lower() == "i-80"]
        write_text_layout(df.assign(Preceding=df["Preceding"].fillna(0).astype(int)), txt)
        src = txt
    out = tmp / f"ds-{case}"
    convert(src, out, **kw)
    return dataset_digest(out)


@pytest.mark.parametrize("case", sorted(CASES))
def test_output_matches_the_reference(tmp_path: Path, case: str) -> None:
    want = json.loads(FROZEN.read_text())[case]
    got = build(case, tmp_path)
    assert got["clean_report"] == want["clean_report"]
    assert got["periods"] == want["periods"]
    assert sorted(got["files"]) == sorted(want["files"])
    changed = [
        (f, c)
        for f, cols in want["files"].items()
        for c, h in cols.items()
        if got["files"][f].get(c) != h
    ]
    assert changed == []


if __name__ == "__main__":  # refresh the frozen digests (an intended change only)
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        res = {case: build(case, Path(d)) for case in sorted(CASES)}
    FROZEN.write_text(json.dumps(res, indent=1, sort_keys=True) + "\n")
    print(f"wrote {FROZEN}")
