"""``erpf-sumo figures`` and the risk figure builders."""

from __future__ import annotations

import math

import pytest

from erpf_sumo.cli import main
from erpf_sumo.plots.risk_figures import ellipse_grid_cells, paper_scene
from erpf_sumo.risk import RiskParams


def test_grid_cells_use_the_formulas():
    cells = ellipse_grid_cells(RiskParams(), v_rel=10.0)
    c = cells[0][1]  # TTC 2 s, TWH 1 s
    assert (c.ttc, c.twh) == (2.0, 1.0)
    assert c.a == 20.0  # gap 20 m < reach 57 m
    assert c.b == pytest.approx(math.hypot(0.9, 1.75))  # d_lat_max binds
    assert c.a_paper / c.b_paper == pytest.approx(2.0)  # b_paper = b_cap = 10: a/b = 2, not 15
    assert cells[1][0].a == 40.0


def test_paper_scene_constant_speeds():
    scenes = paper_scene(1.0)
    assert len(scenes) == 11
    assert scenes[-1].x[0] == pytest.approx(55.0 + 15.0)
    assert scenes[-1].ego_x == pytest.approx(50.0)


def test_figures_command_writes_pngs(tmp_path, capsys):
    out = tmp_path / "img"
    assert main(["figures", "--out", str(out), "--dpi", "40"]) == 0
    for name in ("ellipse_grid.png", "field_heatmap.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    assert "ellipse_grid.png" in capsys.readouterr().out


def test_figures_command_bad_input(tmp_path, capsys):
    assert main(["figures", "--out", str(tmp_path), "--dpi", "5"]) == 2
    assert "--dpi" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["figures", "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err
    assert "cannot write figures" in err and "Traceback" not in err
