"""Every bad input gets a clear message naming the file, line or column; nothing half-written."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from erpf_sumo.cli import main
from erpf_sumo.errors import UserError
from ngsim_import.dataset import convert, load_window
from ngsim_import.reader import read_ngsim

from .conftest import TRUCK
from .test_reader import write_text_layout


def _lines(p: Path) -> list[str]:
    return p.read_text().splitlines()


def test_missing_column(tmp_path: Path) -> None:
    p = tmp_path / "nolane.csv"
    pd.read_csv(TRUCK).drop(columns=["Lane_ID"]).to_csv(p, index=False)
    with pytest.raises(
        UserError,
        match=r"nolane\.csv: line 1: header lacks NGSIM columns: "
        r"missing column\(s\) Lane_ID",
    ):
        read_ngsim(p)


def test_non_ngsim_csv(tmp_path: Path) -> None:
    p = tmp_path / "weather.csv"
    p.write_text("date,temp,rain\n2005-04-13,18.5,0\n")
    with pytest.raises(UserError, match=r"weather\.csv: line 1: header is not an NGSIM"):
        read_ngsim(p)
    q = tmp_path / "numbers.txt"
    q.write_text("1 2 3\n4 5 6\n")
    with pytest.raises(UserError, match=r"numbers\.txt: line 1: 3 fields, expected the 18"):
        read_ngsim(q)


def test_wrong_type_csv(tmp_path: Path) -> None:
    lines = _lines(TRUCK)
    f = lines[500].split(",")
    f[4] = "abc"  # Local_Y
    lines[500] = ",".join(f)
    p = tmp_path / "badtype.csv"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(
        UserError,
        match=r"badtype\.csv: line 501, column Local_Y: value 'abc' "
        r"is not a number",
    ):
        read_ngsim(p, block_size=1 << 12)


def test_wrong_type_text(tmp_path: Path) -> None:
    p = tmp_path / "trajectories-0400-0415.txt"
    write_text_layout(pd.read_csv(TRUCK), p)
    lines = _lines(p)
    f = lines[700].split()
    f[0] = "3x6"  # Vehicle_ID
    lines[700] = "  ".join(f)
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(
        UserError,
        match=r"line 701, column Vehicle_ID: value '3x6' is not an "
        r"integer",
    ):
        read_ngsim(p, block_size=1 << 12)


@pytest.mark.parametrize("layout", ["csv", "text"])
def test_wrong_row_width(tmp_path: Path, layout: str) -> None:
    if layout == "csv":
        p = tmp_path / "short.csv"
        lines = _lines(TRUCK)
        lines[300] = ",".join(lines[300].split(",")[:-2])
        expect = r"short\.csv: line 301: 12 fields, expected 14"
    else:
        p = tmp_path / "trajectories-0400-0415.txt"
        write_text_layout(pd.read_csv(TRUCK), p)
        lines = _lines(p)
        lines[300] = lines[300] + " 7"
        expect = r"line 301: 19 fields, expected 18 \(NGSIM text layout\)"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(UserError, match=expect):
        read_ngsim(p, block_size=1 << 12)


def test_empty_selection_and_window(tmp_path: Path, truck_dataset: Path) -> None:
    with pytest.raises(UserError, match=r"no rows for location 'i-80', period '0500-0515'"):
        convert(TRUCK, tmp_path / "ds", period="0500-0515")
    portal = tmp_path / "portal.csv"
    pd.read_csv(TRUCK).assign(Location="i-80").to_csv(portal, index=False)
    with pytest.raises(UserError, match=r"portal\.csv: no rows for location 'us-101'"):
        convert(portal, tmp_path / "ds", location="us-101")
    assert not (tmp_path / "ds").exists()
    with pytest.raises(
        UserError,
        match=r"window 200.0:300.0 s of period 0400-0415 has no rows "
        r"\(the period spans 0:100.4 s\)",
    ):
        load_window(truck_dataset, start=200.0, end=300.0)
    with pytest.raises(UserError, match=r"no period '0500-0515'; it holds 0400-0415"):
        load_window(truck_dataset, period="0500-0515")
    with pytest.raises(UserError, match=r"not an NGSIM dataset"):
        load_window(tmp_path)
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(UserError, match=r"empty\.csv: the file is empty"):
        read_ngsim(empty)
    with pytest.raises(UserError, match=r"nothere\.csv: no such file"):
        read_ngsim(tmp_path / "nothere.csv")


def test_nothing_half_written(tmp_path: Path) -> None:
    lines = _lines(TRUCK)
    lines[900] = lines[900].replace(",3,", ",x,", 1)
    p = tmp_path / "late_error.csv"
    p.write_text("\n".join(lines) + "\n")
    out = tmp_path / "out" / "ds"
    with pytest.raises(UserError, match=r"line 901"):
        convert(p, out, block_size=1 << 12)
    assert not out.exists()
    assert list((tmp_path / "out").iterdir()) == []  # no temporary directory left behind
    convert(TRUCK, out)
    with pytest.raises(UserError, match=r"already exists; remove it or pass --overwrite"):
        convert(TRUCK, out)


def test_cli_prints_message_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = tmp_path / "weather.csv"
    p.write_text("date,temp\n1,2\n")
    assert main(["ngsim", "convert", str(p), "--out", str(tmp_path / "ds")]) == 2
    err = capsys.readouterr().err
    assert "erpf-sumo ngsim: error:" in err and "weather.csv" in err and "Traceback" not in err


IMPOSSIBLE = {
    "negative length": ("v_Length", "-14", 500, "a length > 0 ft"),
    "zero width": ("v_Width", "0", 10, "a width > 0 ft"),
    "infinite length": ("v_Length", "inf", 20, "a length > 0 ft"),
    "lane 0": ("Lane_ID", "0", 700, "an I-80 lane (1 to 6 mainline, 7 on-ramp)"),
    "lane 99": ("Lane_ID", "99", 3, "an I-80 lane (1 to 6 mainline, 7 on-ramp)"),
    "class 7": ("v_Class", "7", 900, "an NGSIM vehicle class (1 motorcycle, 2 auto, 3 truck)"),
}


@pytest.mark.parametrize("layout", ["csv", "text"])
@pytest.mark.parametrize("case", list(IMPOSSIBLE))
def test_physically_impossible_values(tmp_path: Path, case: str, layout: str) -> None:
    col, value, row, want = IMPOSSIBLE[case]
    df = pd.read_csv(TRUCK).astype({col: object})
    df.loc[row, col] = value
    if layout == "csv":
        p = tmp_path / "impossible.csv"
        df.to_csv(p, index=False)
        line = row + 2  # after the header
    else:
        p = tmp_path / "trajectories-0400-0415.txt"
        write_text_layout(df, p)
        line = row + 1
    expect = f"{p}: line {line}, column {col}: value {value!r} is not {want}; fix or remove"
    for block in (1 << 12, 1 << 24):
        with pytest.raises(UserError) as err:
            read_ngsim(p, block_size=block)
        assert str(err.value).startswith(expect), str(err.value)
    out = tmp_path / "ds"
    with pytest.raises(UserError, match=f"line {line}, column {col}: value"):
        convert(p, out, block_size=1 << 12)
    assert not out.exists()


def test_lanes_of_other_locations_and_missing_values_pass(tmp_path: Path) -> None:
    truck = pd.read_csv(TRUCK)
    other = truck.head(100).assign(Vehicle_ID=999, Lane_ID=8)  # US-101 has lane 8
    both = pd.concat([truck.assign(Location="i-80"), other.assign(Location="us-101")])
    both.loc[both.index[:5], "v_Class"] = pd.NA  # an empty field: missing, not wrong
    both = both.astype({"v_Class": "Int64"})
    p = tmp_path / "portal.csv"
    both.to_csv(p, index=False)
    assert read_ngsim(p).num_rows == 1005
    us101 = read_ngsim(p, location="us-101")
    assert set(us101.column("lane_id").to_pylist()) == {8}
    bad = both.copy()
    bad.iloc[1010, bad.columns.get_loc("v_Width")] = -1.0  # a US-101 row
    bad.to_csv(p, index=False)
    assert read_ngsim(p).num_rows == 1005  # not among the rows read
    with pytest.raises(UserError, match=r"line 1012, column v_Width: value '-1' is not a width"):
        read_ngsim(p, location="us-101")


def test_binary_file_is_shown_escaped(tmp_path: Path) -> None:
    p = tmp_path / "traj.csv"
    p.write_bytes(b"\x1f\x8b\x08\x08\x00\x00\x00\x00\x00\x03" + bytes(range(256)) * 40)
    with pytest.raises(UserError) as err:
        read_ngsim(p)
    msg = str(err.value)
    assert msg.startswith(f"{p}: line 1 is not text (it starts '\\x1f\\x8b\\x08\\x08\\x00")
    assert "'...); this is not an NGSIM trajectory file" in msg
    assert msg.isprintable() and len(msg) - len(str(p)) < 200, msg
    png = tmp_path / "figure.csv"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + b"\x00" * 100)
    with pytest.raises(UserError, match=r"line 1 is not text \(it starts '\\x89PNG\\r\\n'\)"):
        read_ngsim(png)


def test_source_that_is_a_folder(tmp_path: Path) -> None:
    with pytest.raises(UserError, match=r": is a folder, not a CSV file; give the path of an"):
        read_ngsim(tmp_path)
