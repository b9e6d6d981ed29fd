"""The I-80 SUMO net: geometry, alignment with the data frame, recorded lanes land right."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import sumolib

from erpf_sumo.sim.frame import RouteFrame
from ngsim_import.frame import (
    LANE_WIDTH,
    RAMP_END,
    SECTION_LENGTH,
    Y_LEFT,
    lane_centre_y,
    local_to_sumo,
)
from ngsim_import.reader import read_ngsim

from .conftest import DERIVED

ROOT = Path(__file__).resolve().parents[2]
NET = ROOT / "sumo_nets" / "i80.net.xml"

# Measured on the 77-vehicle derived window: 4234 of 4259 rows (99.41 %) match.
LANE_MATCH_SHARE = 0.99


def _lanes() -> list[tuple[int, float, float, float, float]]:
    """(NGSIM lane id, x start, x end, centre y, width) of every lane, from the net file."""
    net = sumolib.net.readNet(str(NET))
    out = []
    for edge in net.getEdges():
        for ln in edge.getLanes():
            shp = np.asarray(ln.getShape())
            assert np.ptp(shp[:, 1]) < 1e-9  # straight along +x
            lane_id = 7 if edge.getID() == "i80_ramp" else 6 - ln.getIndex()
            out.append((lane_id, shp[0, 0], shp[-1, 0], shp[0, 1], ln.getWidth()))
    return out


def test_geometry_matches_the_frame() -> None:
    lanes = {ln[0]: ln for ln in _lanes()}
    assert sorted(lanes) == [1, 2, 3, 4, 5, 6, 7]
    for lid, (_, x0, x1, yc, w) in lanes.items():
        assert w == pytest.approx(LANE_WIDTH, abs=1e-4)
        assert yc == pytest.approx(lane_centre_y(lid), abs=1e-4)
        assert x0 == pytest.approx(0.0, abs=1e-4)
        assert x1 == pytest.approx(RAMP_END if lid == 7 else SECTION_LENGTH, abs=1e-3)
    assert SECTION_LENGTH == pytest.approx(502.92)
    # The road frame of the mainline route coincides with the SUMO frame.
    road = RouteFrame.from_net(NET, ["i80"])
    assert road.s_max == pytest.approx(502.92, abs=1e-3)
    tab = road.lanes()
    assert tab.y_max[0] == pytest.approx(Y_LEFT, abs=1e-3)
    x, y = road.to_frame(10.0, 3.0)
    assert (float(x), float(y)) == pytest.approx((10.0, 3.0))


def test_recorded_lane_matches_sumo_lane() -> None:
    tab = read_ngsim(DERIVED).to_pandas()
    x, y = local_to_sumo(tab.local_x, tab.local_y)
    under = np.zeros(len(tab), dtype=np.int64)  # 0: on no lane
    for lid, x0, x1, yc, w in _lanes():
        inside = (x >= x0) & (x <= x1) & (np.abs(y - yc) <= w / 2)
        under[inside] = lid
    share = float(np.mean(under == tab.lane_id.to_numpy()))
    assert len(tab) == 4259 and tab.vehicle_id.nunique() == 77
    assert share >= LANE_MATCH_SHARE, share
    # Every mainline lane 1-5 row lands on its own lane but one (measured: 1 of 3394).
    main = tab.lane_id.to_numpy() <= 5
    assert np.sum(under[main] != tab.lane_id.to_numpy()[main]) <= 1


def test_net_rebuilds_identically(tmp_path: Path) -> None:
    exe = ROOT / ".venv" / "bin" / "netconvert"
    exe = exe if exe.is_file() else Path(shutil.which("netconvert") or "netconvert")
    src = ROOT / "sumo_nets" / "src"
    for f in ("i80.nod.xml", "i80.edg.xml", "i80.netccfg"):
        shutil.copy(src / f, tmp_path / f)
    (tmp_path / "out").mkdir()
    cfg = (tmp_path / "i80.netccfg").read_text().replace("../i80.net.xml", "out/i80.net.xml")
    (tmp_path / "i80.netccfg").write_text(cfg)
    subprocess.run([str(exe), "-c", "i80.netccfg"], cwd=tmp_path, check=True, capture_output=True)

    def lanes(p: Path) -> list[str]:
        return [ln.strip() for ln in p.read_text().splitlines() if "<lane " in ln]

    assert lanes(tmp_path / "out" / "i80.net.xml") == lanes(NET)
