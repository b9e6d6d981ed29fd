"""The Parquet dataset: units, partition pruning, round trip, CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest

from erpf_sumo.cli import main
from ngsim_import.dataset import BUCKET_S, convert, load_window, open_dataset

from .conftest import DERIVED, TRUCK


def test_units_in_schema_metadata(truck_dataset: Path) -> None:
    files = sorted(truck_dataset.rglob("*.parquet"))
    sch = pq.read_schema(files[0])
    units = json.loads(sch.metadata[b"ngsim_units"])
    assert units["x"].startswith("m, SUMO net frame") and units["ax"].startswith("m/s^2")
    assert sch.field("vx").metadata[b"unit"].startswith(b"m/s")
    assert sch.field("t").metadata[b"unit"] == b"s since the Unix epoch"


def test_round_trip_and_window(truck_dataset: Path) -> None:
    info = open_dataset(truck_dataset)
    p = info.periods["0400-0415"]
    assert p["rows"] == 1005 and p["t_start"] == pytest.approx(1113433135.3)
    w = load_window(truck_dataset, start=10.0, end=20.0).to_pandas()
    assert len(w) == 101
    assert w.t.min() == pytest.approx(p["t_start"] + 10.0) and w.frame.min() == 104
    assert (w.period == "0400-0415").all()


def test_window_reads_only_its_partitions(tmp_path: Path) -> None:
    out = tmp_path / "ds"
    convert(TRUCK, out)
    buckets = sorted(int(d.name.split("=")[1]) for d in (out / "period=0400-0415").iterdir())
    assert len(buckets) == 3  # 100 s over three 60 s epoch buckets
    t0 = open_dataset(out).periods["0400-0415"]["t_start"]
    first = int(np.floor(t0 / BUCKET_S))
    # Corrupt every partition but the first: a window inside the first must not touch them.
    for b in buckets:
        if b != first:
            for f in (out / "period=0400-0415" / f"bucket={b}").glob("*.parquet"):
                f.write_bytes(b"not parquet")
    end = (first + 1) * BUCKET_S - t0 - 1.0
    w = load_window(out, start=0.0, end=end)
    assert w.num_rows == int(round(end * 10)) + 1
    with pytest.raises(Exception):  # noqa: B017 - pyarrow's own error on the corrupt file
        load_window(out, start=0.0, end=100.0)


def test_multivehicle_dataset(derived_dataset: Path) -> None:
    info = open_dataset(derived_dataset)
    p = info.periods["0400-0415"]
    assert p["vehicles"] == 76  # 77 in the file; one has 2 rows only (a too-short track)
    rep = info.meta["clean_report"]
    assert rep["short_track_rows"] == 2 and rep["rows_out"] == 4257
    tab = ds.dataset(derived_dataset, format="parquet", partitioning="hive").to_table()
    assert tab.num_rows == 4257


def test_cli_convert_and_segments(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ds"
    assert main(["ngsim", "convert", str(DERIVED), "--out", str(out)]) == 0
    txt = capsys.readouterr().out
    assert "4259 rows read, 4257 kept" in txt and "76 vehicles" in txt
    csv = tmp_path / "seg.csv"
    assert main(["ngsim", "segments", str(out), "--min-dv", "1", "--csv", str(csv)]) == 0
    txt = capsys.readouterr().out
    assert "segment(s); replay one with: erpf-sumo replay" in txt
    assert csv.read_text().startswith("vehicle_id,side,lane_id,t_start")


def test_time_ordered_file_takes_the_sharded_path_same_result(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A time-major file (rows of each vehicle not contiguous) cannot be cleaned in one pass;
    # convert() restarts with the vehicle-sharded two-pass import: same dataset.
    import pandas as pd

    df = pd.read_csv(DERIVED).sort_values(["Global_Time", "Vehicle_ID"], kind="stable")
    shuffled = tmp_path / "time_major.csv"
    df.to_csv(shuffled, index=False)
    import ngsim_import.dataset as dsmod

    calls: list[int] = []
    real = dsmod._pass_sharded

    def spy(*args, **kw):  # noqa: ANN002, ANN003, ANN202
        calls.append(args[3])
        return real(*args, **kw)

    monkeypatch.setattr(dsmod, "_pass_sharded", spy)
    a = convert(DERIVED, tmp_path / "a")
    assert calls == []  # the file is vehicle-grouped: one pass
    b = convert(shuffled, tmp_path / "b", block_size=1 << 14)
    assert calls == [2]
    assert a.clean == b.clean and a.periods == b.periods
    cols = ["vehicle_id", "track", "t", "x", "y", "vx", "ax", "lane_id"]
    ta = load_window(tmp_path / "a", columns=cols).to_pandas()
    tb = load_window(tmp_path / "b", columns=cols).to_pandas()
    pd.testing.assert_frame_equal(ta, tb)
    assert not any(p.name.startswith("_stage") for p in (tmp_path / "b").iterdir())
