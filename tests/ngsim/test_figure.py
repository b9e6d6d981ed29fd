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
        # The tuned erpf changes lane but stays behind the truck in this window (docs/ngsim.md,
        # section 4): the figure shows what the default does, with a real clearance and lead.
        assert -40.0 < s["final_lead_m"] < 80.0
        assert 2.0 < s["min_clearance_m"] < s["min_distance_m"]
    assert (tmp_path / "work" / "left" / "tmp" / "replay.sumocfg").is_file()
