"""Reading both NGSIM layouts, units and the frame mapping."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ngsim_import.frame import LANE_WIDTH, Y_LEFT, lane_centre_y, lane_of_y, local_to_sumo
from ngsim_import.reader import detect_layout, iter_ngsim_arrays, period_of_time, read_ngsim
from ngsim_import.schema import FT, TEXT_COLUMNS

from .conftest import TRUCK


def write_text_layout(df: pd.DataFrame, path: Path, sep: str = "ws") -> None:
    """Write NGSIM rows in the original 18-column headerless text layout."""
    full = df.reindex(columns=list(TEXT_COLUMNS))
    full["Total_Frames"] = len(df)
    full = full.fillna(0)
    lines = []
    for row in full.itertuples(index=False):
        vals = [repr(v) if isinstance(v, float) else str(v) for v in row]
        lines.append(("   " + "    ".join(vals) + "  ") if sep == "ws" else ",".join(vals))
    path.write_text("\n".join(lines) + "\n")


def _common(tab) -> pd.DataFrame:
    cols = [
        "period",
        "vehicle_id",
        "frame",
        "t",
        "local_x",
        "local_y",
        "length",
        "width",
        "v_class",
        "v_raw",
        "a_raw",
        "lane_id",
        "preceding",
        "following",
        "space_headway",
    ]
    return tab.to_pandas()[cols]


def test_detects_layouts(tmp_path: Path) -> None:
    assert detect_layout(TRUCK).layout == "csv-header"
    assert detect_layout(TRUCK).period == "0400-0415"
    txt = tmp_path / "trajectories-0400-0415.txt"
    write_text_layout(pd.read_csv(TRUCK).head(5), txt)
    info = detect_layout(txt)
    assert (info.layout, info.delimiter, info.period) == ("text-18", " ", "0400-0415")


@pytest.mark.parametrize("sep", ["ws", "comma"])
@pytest.mark.parametrize("block", [1 << 12, 1 << 24])
def test_both_layouts_read_identically(tmp_path: Path, sep: str, block: int) -> None:
    raw = pd.read_csv(TRUCK)
    txt = tmp_path / "trajectories-0400-0415.txt"
    write_text_layout(raw, txt, sep)
    a = _common(read_ngsim(TRUCK, block_size=block))
    b = _common(read_ngsim(txt, block_size=block))
    assert len(a) == len(b) == 1005
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_portal_layout_extra_columns_location_filter(tmp_path: Path) -> None:
    raw = pd.read_csv(TRUCK)
    other = raw.head(100).copy()
    other["Vehicle_ID"] = 999
    both = pd.concat([raw.assign(Location="i-80"), other.assign(Location="us-101")])
    for c in ("O_Zone", "D_Zone", "Int_ID", "Section_ID", "Direction", "Movement"):
        both[c] = "" if c in ("Direction",) else 0
    both = both.rename(columns={"v_Length": "v_length"})  # the portal's spelling
    cols = list(both.columns)[::-1]  # any column order
    p = tmp_path / "portal.csv"
    both[cols].to_csv(p, index=False)
    tab = read_ngsim(p, block_size=1 << 12)
    assert tab.num_rows == 1005
    assert set(tab.column("vehicle_id").to_pylist()) == {36}
    pd.testing.assert_frame_equal(_common(tab), _common(read_ngsim(TRUCK)), check_exact=True)
    assert read_ngsim(p, location="US-101").num_rows == 100


def test_arrow_and_numpy_readers_agree_with_missing_values(tmp_path: Path) -> None:
    """read_ngsim (Arrow, nulls) and iter_ngsim_arrays (numpy, NaN) are one converter."""
    raw = pd.read_csv(TRUCK).head(300)
    raw.loc[::5, "v_Acc"] = np.nan  # missing values in a float and in an integer column
    raw.loc[::11, "Lane_ID"] = np.nan
    raw["Location"] = np.where(np.arange(len(raw)) % 7 == 0, "us-101", "i-80")
    p = tmp_path / "gaps.csv"
    raw.to_csv(p, index=False, float_format="%.10g")
    tab = read_ngsim(p, block_size=1 << 12)
    assert tab.num_rows == 300 - len(range(0, 300, 7))
    assert tab.schema.field("lane_id").type == "int64"  # the file's type, nulls kept
    assert tab.column("a_raw").null_count == int(raw[raw.Location == "i-80"].v_Acc.isna().sum())
    blocks = list(iter_ngsim_arrays(p, block_size=1 << 12))
    for name in ("t", "local_x", "local_y", "v_raw", "a_raw", "lane_id", "vehicle_id", "frame"):
        arrays = np.concatenate([b.cols[name] for b in blocks]).astype(float)
        col = tab.column(name).to_numpy(zero_copy_only=False).astype(float)
        np.testing.assert_array_equal(arrays, col, err_msg=name)  # NaN where null


def test_units_and_frame_on_known_rows() -> None:
    tab = read_ngsim(TRUCK).to_pandas()
    r0 = tab.iloc[0]  # 36,4,1113433135300,27.126,75.567,24.8,8.5,3,11.08,0.0,3,...
    assert r0.t == pytest.approx(1113433135.3, abs=1e-6)
    assert r0.local_x == pytest.approx(27.125999999999998 * 0.3048, abs=1e-12)
    assert r0.local_y == pytest.approx(75.567 * 0.3048, abs=1e-12)
    assert r0.length == pytest.approx(7.55904) and r0.width == pytest.approx(2.5908)
    assert r0.v_raw == pytest.approx(3.377184)
    assert FT == 0.3048
    x, y = local_to_sumo(r0.local_x, r0.local_y)
    assert x == pytest.approx(23.0328216, abs=1e-9)
    assert y == pytest.approx(6 * 3.6576 - 8.2680048, abs=1e-9)
    # The truck's Local_X 25.8-32.0 ft is inside lane 3 (24-36 ft): the mapping puts it there.
    _, ys = local_to_sumo(tab.local_x, tab.local_y)
    assert np.all(lane_of_y(ys) == 3)
    assert lane_centre_y(1) == pytest.approx(Y_LEFT - LANE_WIDTH / 2)
    assert lane_centre_y(7) == pytest.approx(-LANE_WIDTH / 2)
    # Last row: frame 1008, Global_Time 1113433235700.
    assert tab.frame.iloc[-1] == 1008 and tab.t.iloc[-1] == pytest.approx(1113433235.7)


def test_period_from_time() -> None:
    t0 = 1113433134.9  # first frame of the 4:00 pm I-80 file
    got = period_of_time(np.array([t0, t0 + 899.0, t0 + 3600.0 + 901.0]))
    assert list(got) == ["0400-0415", "0400-0415", "0515-0530"]
