"""The NGSIM overtake figure is produced from two real replays."""

from __future__ import annotations

from pathlib import Path

import pytest

from ngsim_import.figure import make_overtake_figure

pytestmark = pytest.mark.sumo


def test_overtake_figure(truck_dataset: Path, tmp_path: Path) -> None:
    png = tmp_path / "ngsim_overtake.png"
    summary = make_overtake_figure(truck_dataset, png, work=tmp_path / "work")
    assert png.is_file() and png.stat().st_size > 20_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert set(summary) == {"left", "right"}
    for side in ("left", "right"):
        s = summary[side]
        assert s["collisions"] == 0
        # The default erpf passes the truck on both sides (docs/ngsim.md, section 4), more
        # than 10 m ahead of it at the end and never within 2 m of it.
        assert 10.0 < s["final_lead_m"] < 150.0
        assert 2.0 < s["min_clearance_m"] < s["min_distance_m"]
    assert (tmp_path / "work" / "left" / "tmp" / "replay.sumocfg").is_file()
