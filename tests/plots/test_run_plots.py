"""``erpf-sumo plot``: a finished run's figures and animation from its logs alone."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.colors import to_rgba
from matplotlib.patches import Ellipse, Polygon
from PIL import Image

from erpf_sumo.cli import main
from erpf_sumo.plots import run_figures as rf

N_STEPS = 30
DT = 0.1
PNGS = [f"{name}.png" for name in rf.FIGURES]


def _steps(n: int = N_STEPS) -> pd.DataFrame:
    k = np.arange(n)
    y = np.clip(1.75 + 0.3 * np.maximum(k - 5, 0), 1.75, 5.25)
    return pd.DataFrame({
        "t": DT * (k + 1), "x": 3.0 * k, "y": y, "v": 30.0 - 0.05 * k, "psi": np.zeros(n),
        "accel": np.full(n, -0.5), "v_lat": np.diff(y, prepend=y[:1]) / DT,
        "y_ref": np.full(n, 5.25),
        "target_lane": np.ones(n, dtype=np.int64), "lane": (y > 3.5).astype(np.int64),
        "solve_time_s": 1e-3 * (1.0 + 0.1 * k), "status": ["solved"] * n,
        "fallback": k == 7, "min_clearance_m": 30.0 - 0.5 * k, "min_ttc_s": np.full(n, 4.0),
        "collision_onsets": np.zeros(n, dtype=np.int64),
    })


def _neighbours(n: int = N_STEPS, diagnostics: bool = True) -> pd.DataFrame:
    rows = []
    for k in range(n):
        rows.append({"step": k, "id": "lv", "x": 40.0 + 1.5 * k, "y": 1.75, "vx": 15.0,
                     "vy": 0.0, "a": 20.0 + 0.5 * k, "b": 3.0 + 0.01 * k, "ef": 2.0 - 0.02 * k})
        if 10 <= k < 20:  # sensed for steps 10 to 19 only
            rows.append({"step": k, "id": "lf", "x": -10.0 + 3.2 * k, "y": 5.25, "vx": 32.0,
                         "vy": 0.0, "a": 8.0, "b": 2.5, "ef": 0.8})
    df = pd.DataFrame(rows)
    df["t"] = DT * (df["step"] + 1)
    df["length"], df["width"] = 5.0, 2.0
    df["distance_m"] = np.hypot(df["x"] - 3.0 * df["step"], df["y"] - 1.75)
    df["clearance_m"] = df["distance_m"] - 5.0
    df["overlap"] = False
    if not diagnostics:
        df = df.drop(columns=["a", "b", "ef"])
    return df


def _lanes() -> pd.DataFrame:
    # Two lanes; an acceleration lane on the right from x = 30 to 60; the left lane ends
    # at x = 90.
    return pd.DataFrame({
        "s": [0.0, 30.0, 60.0, 90.0],
        "y_min": [0.0, -3.5, 0.0, 0.0],
        "y_max": [7.0, 7.0, 7.0, 3.5],
        "centre_0": [np.nan, -1.75, np.nan, np.nan],
        "centre_1": [1.75, 1.75, 1.75, 1.75],
        "centre_2": [5.25, 5.25, 5.25, np.nan],
    })


def make_run(path: Path, *, lanes: bool = True, diagnostics: bool = True,
             n: int = N_STEPS) -> Path:
    path.mkdir(parents=True, exist_ok=True)
    summary = {"scenario": "synthetic", "controller": "erpf" if diagnostics else "mpc",
               "seed": 3, "status": "completed", "v_ref_mps": 30.0,
               "clearance_threshold_m": 2.0, "ttc_threshold_s": 1.5, "control_period_s": DT}
    (path / "summary.json").write_text(json.dumps(summary))
    _steps(n).to_parquet(path / "steps.parquet", index=False)
    _neighbours(n, diagnostics).to_parquet(path / "neighbours.parquet", index=False)
    if lanes:
        _lanes().to_parquet(path / "lanes.parquet", index=False)
    return path


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _block_sumo(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("libsumo", "traci", "sumolib"):
        monkeypatch.setitem(sys.modules, name, None)  # any import of them now fails


# ----------------------------------------------------------------------------- the command
def test_figures_and_animation_from_the_logs_alone(tmp_path, monkeypatch, capsys):
    run = make_run(tmp_path / "run")
    before = _snapshot(run)
    _block_sumo(monkeypatch)
    with pytest.raises(ImportError):
        import libsumo  # noqa: F401  (the block works)
    assert main(["plot", str(run), "--animation", "--no-progress"]) == 0
    out = run / "plots"
    printed = capsys.readouterr()
    assert printed.out.split() == [str(out / n) for n in [*PNGS, "birdseye.gif"]]
    assert printed.err == ""
    for name in PNGS:
        with Image.open(out / name) as im:
            assert im.format == "PNG"
            assert im.width >= 1000 and im.height >= 400, (name, im.size)
            colours = im.convert("RGB").getcolors(maxcolors=1 << 20)
            assert len(colours) > 100, name  # drawn, not a blank canvas
    with Image.open(out / "birdseye.gif") as gif:
        assert gif.n_frames == N_STEPS
        assert gif.info["duration"] == pytest.approx(1000 * DT, abs=10)  # real time, ms
        gif.seek(0)
        first = np.asarray(gif.convert("RGB"))
        gif.seek(N_STEPS - 1)
        last = np.asarray(gif.convert("RGB"))
    assert (first != last).any(axis=2).mean() > 0.01  # the frames differ
    assert _snapshot(run) == before  # the logs are untouched


def test_out_keeps_other_files_and_replaces_figures(tmp_path, capsys):
    run = make_run(tmp_path / "run")
    out = tmp_path / "figs"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    (out / "speed.png").write_bytes(b"old")
    assert main(["plot", str(run), "--out", str(out), "--dpi", "60"]) == 0
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "speed.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in out.iterdir()) == sorted([*PNGS, "notes.txt"])
    assert not (run / "plots").exists()
    with Image.open(out / "speed.png") as im:
        assert im.size == (600, 336)  # 10 x 5.6 in at 60 dpi


def test_animation_progress_bar_on_stderr(tmp_path, capsys):
    run = make_run(tmp_path / "run", n=6)
    assert main(["plot", str(run), "--animation"]) == 0
    err = capsys.readouterr().err
    # the bar with its total; tqdm throttles its refreshes, so the last count it prints
    # before clearing the line (leave=False) depends on the machine's speed
    assert "animation" in err and "0/6" in err and "frame" in err


def test_controller_without_diagnostics(tmp_path, capsys):
    run = make_run(tmp_path / "run", diagnostics=False)
    assert main(["plot", str(run), "--animation", "--no-progress"]) == 0
    logs = rf.load_run(run)
    view = rf.BirdsEye(logs)
    assert not view.ellipses_logged and view.ellipses == {}
    assert "controller mpc logged no risk ellipses" in view.title.get_text()
    fig = rf.neighbours_figure(logs)
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert "controller mpc logged no EF" in texts
    assert len(fig.axes[1].lines) == 0  # no EF curves drawn
    assert len(fig.axes[0].lines) == 2  # the distances of lv and lf


def test_ego_size_from_the_summary(tmp_path):
    run = make_run(tmp_path / "run")
    summary = json.loads((run / "summary.json").read_text())
    summary.update(ego_length_m=4.2, ego_width_m=1.8)
    (run / "summary.json").write_text(json.dumps(summary))
    logs = rf.load_run(run)
    assert (logs.ego_length, logs.ego_width, logs.ego_size_logged) == (4.2, 1.8, True)
    view = rf.BirdsEye(logs)
    xy = view.ego.get_xy()
    assert (np.ptp(xy[:, 0]), np.ptp(xy[:, 1])) == pytest.approx((4.2, 1.8), abs=1e-9)
    assert "ego size" not in view.title.get_text()
    assert rf.BirdsEye(rf.load_run(make_run(tmp_path / "other"))).title.get_text().count(
        "ego size not logged: 5 x 2 m assumed") == 1


def test_a_run_of_one_step(tmp_path, capsys):
    run = make_run(tmp_path / "run", n=1)
    assert main(["plot", str(run), "--animation", "--no-progress"]) == 0
    with Image.open(run / "plots" / "birdseye.gif") as gif:
        assert gif.n_frames == 1
    assert len(list((run / "plots").glob("*.png"))) == len(PNGS)


# ----------------------------------------------------------------------------- lanes
def test_road_lines_follow_the_lanes_table():
    lanes = rf.lanes_from_frame(_lanes())
    lines = lanes.lines(x_end=120.0)
    edges = [ln for ln in lines if ln.kind == "edge"]
    lane_lines = [ln for ln in lines if ln.kind == "lane"]
    assert len(edges) == 2 and len(lane_lines) == 2
    xs = [0, 30, 30, 60, 60, 90, 90, 120]
    np.testing.assert_allclose(edges[0].x, xs)
    np.testing.assert_allclose(edges[0].y, [0, 0, -3.5, -3.5, 0, 0, 0, 0])  # right edge
    np.testing.assert_allclose(edges[1].y, [7, 7, 7, 7, 7, 7, 3.5, 3.5])  # left edge
    # acceleration lane | lane 1: only where the acceleration lane is, at y = 0
    np.testing.assert_allclose(lane_lines[0].y, [np.nan, np.nan, 0, 0] + [np.nan] * 4)
    # lane 1 | lane 2: up to the left lane's end at x = 90, at y = 3.5
    np.testing.assert_allclose(lane_lines[1].y, [3.5] * 6 + [np.nan] * 2)
    np.testing.assert_allclose(lanes.centres_at([10.0, 45.0, 95.0])[:, 0],
                               [np.nan, -1.75, np.nan])


def test_lane_lines_of_unequal_widths():
    # 3.5 m and 3.0 m lanes from y = 0: the line is at 3.5, not midway (3.375).
    df = pd.DataFrame({"s": [0.0], "y_min": [0.0], "y_max": [6.5], "centre_0": [1.75],
                       "centre_1": [5.0]})
    assert rf.lanes_from_frame(df).boundaries()[0, 0] == pytest.approx(3.5, abs=1e-12)
    # Widths given: centre + width / 2.
    df_w = df.assign(width_0=[3.2], width_1=[3.0])
    assert rf.lanes_from_frame(df_w).boundaries()[0, 0] == pytest.approx(3.35, abs=1e-12)
    # Lanes that do not fill the road from its right edge: midway between the centres.
    df_gap = df.assign(y_max=[9.0])
    assert rf.lanes_from_frame(df_gap).boundaries()[0, 0] == pytest.approx(3.375, abs=1e-12)


# ----------------------------------------------------------------------------- geometry
def _pixel_aspect(ax) -> float:
    """Metres per pixel along y over metres per pixel along x (1: equal aspect)."""
    box = ax.get_window_extent()
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    return ((y1 - y0) / box.height) / ((x1 - x0) / box.width)


def test_trajectory_is_drawn_to_scale(tmp_path):
    logs = rf.load_run(make_run(tmp_path / "run"))
    fig = rf.trajectory_figure(logs)
    fig.canvas.draw()
    strips = [ax for ax in fig.axes if ax.get_ylabel() == "y [m]"]
    assert len(strips) == 2  # 3 * 29 + 12 m of road in strips of <= 80 m
    for ax in strips:
        assert _pixel_aspect(ax) == pytest.approx(1.0, rel=0.01)
    ego = [p for ax in strips for p in ax.patches
           if isinstance(p, Polygon) and p.get_facecolor()[:3] == to_rgba(rf.EGO_COLOUR)[:3]]
    # footprints at the first step and every 1 s: t = 0.1, 1, 2, 3 s at x = 0, 27, 57, 87
    assert len(ego) == 4
    for p in ego:
        xy = p.get_xy()
        assert np.ptp(xy[:, 0]) == pytest.approx(5.0, abs=1e-9)
        assert np.ptp(xy[:, 1]) == pytest.approx(2.0, abs=1e-9)
    labels = sorted(t.get_text() for ax in strips for t in ax.texts)
    # the ego and lv at each mark, lf only at t = 2 s (sensed from t = 1.1 to 2 s)
    assert labels == ["0.1", "0.1", "1", "1", "2", "2", "2", "3", "3"]
    assert "no lanes.parquet" not in fig.get_suptitle()


def test_without_lanes_no_road_and_the_title_says_so(tmp_path):
    logs = rf.load_run(make_run(tmp_path / "run", lanes=False))
    assert logs.lanes is None
    for draw in (rf.trajectory_figure, rf.lateral_figure):
        fig = draw(logs)
        assert "no lanes.parquet: road and lanes not drawn" in fig.get_suptitle()
    fig = rf.trajectory_figure(logs)
    grey = [ln for ax in fig.axes for ln in ax.lines if ln.get_color() == rf._EDGE_COLOUR]
    assert grey == []
    assert "no lanes.parquet" in rf.BirdsEye(logs).title.get_text()


def test_birdseye_frame_footprints_and_ellipses(tmp_path):
    logs = rf.load_run(make_run(tmp_path / "run"))
    view = rf.BirdsEye(logs)
    assert view.n_frames == N_STEPS and view.ellipses_logged
    view.draw(5)
    view.fig.canvas.draw()
    assert _pixel_aspect(view.ax) == pytest.approx(1.0, rel=0.01)
    assert view.ax.get_xlim() == pytest.approx((15.0 - 30.0, 15.0 + 70.0), abs=1e-9)
    ell = view.ellipses["lv"]
    assert isinstance(ell, Ellipse) and ell.get_visible()
    assert ell.get_center() == pytest.approx((47.5, 1.75), abs=1e-9)
    assert ell.get_width() == pytest.approx(2 * 22.5, abs=1e-9)  # 2 a, a = 20 + 0.5 * 5
    assert ell.get_height() == pytest.approx(2 * 3.05, abs=1e-9)  # 2 b
    body = view.bodies["lv"].get_xy()
    assert (np.ptp(body[:, 0]), np.ptp(body[:, 1])) == pytest.approx((5.0, 2.0), abs=1e-9)
    assert view.labels["lv"].get_text() == "lv  EF 1.90"
    assert not view.bodies["lf"].get_visible() and not view.ellipses["lf"].get_visible()
    view.draw(12)
    assert view.bodies["lf"].get_visible()
    assert view.ellipses["lf"].get_center() == pytest.approx((-10.0 + 3.2 * 12, 5.25))
    view.draw(25)
    assert not view.bodies["lf"].get_visible() and not view.labels["lf"].get_visible()
    assert "t = 2.6 s" in view.title.get_text()


# ----------------------------------------------------------------------------- bad input
def _corrupt_steps(run: Path) -> None:
    (run / "steps.parquet").write_bytes(b"PAR1 this is not parquet")


def _empty_steps(run: Path) -> None:
    _steps().iloc[:0].to_parquet(run / "steps.parquet", index=False)


def _damage_steps(run: Path, **rows: tuple[int, object]) -> None:
    """Rewrite steps.parquet with ``column=(row, value)`` set (0-based row)."""
    st = _steps()
    for col, (row, value) in rows.items():
        st.loc[row, col] = value
    st.to_parquet(run / "steps.parquet", index=False)


def _damage_neighbours(run: Path, col: str, row: int, value: float) -> None:
    nb = _neighbours()
    nb.loc[row, col] = value
    nb.to_parquet(run / "neighbours.parquet", index=False)


BAD_RUNS = {
    "missing": (lambda run: None, "does not exist"),
    "file": (lambda run: None, "is a file, not a run folder"),
    "no summary": (lambda run: (run / "summary.json").unlink(), "has no summary.json"),
    "bad summary": (lambda run: (run / "summary.json").write_text("{oops"),
                    "summary.json is unreadable"),
    "no neighbours": (lambda run: (run / "neighbours.parquet").unlink(),
                      "has no neighbours.parquet"),
    "corrupt steps": (_corrupt_steps, "steps.parquet is not a readable Parquet file"),
    "empty run": (_empty_steps, "has no rows: the run ended before its first control step"),
    "no x column": (lambda run: _steps().drop(columns="x").to_parquet(run / "steps.parquet"),
                    "lacks column(s) x"),
    "bad lanes": (lambda run: _lanes().drop(columns="y_max").to_parquet(
        run / "lanes.parquet"), "missing column(s) y_max"),
    "infinite x and y": (lambda run: _damage_steps(run, x=(3, np.inf), y=(5, -np.inf)),
                         "steps.parquet: column x is inf at row 4 (1 of 30 rows not finite); "
                         "the log is damaged: run the scenario again"),
    "x all NaN": (lambda run: _steps().assign(x=np.nan).to_parquet(run / "steps.parquet"),
                  "steps.parquet: column x is nan at row 1 (30 of 30 rows not finite)"),
    "infinite t": (lambda run: _damage_steps(run, t=(29, np.inf)),
                   "steps.parquet: column t is inf at row 30"),
    "v as strings": (lambda run: _steps().assign(v=lambda d: d["v"].astype(str)).to_parquet(
        run / "steps.parquet"), "steps.parquet: column v holds"),
    "neighbour y infinite": (lambda run: _damage_neighbours(run, "y", 4, -np.inf),
                             "neighbours.parquet: column y is -inf at row 5"),
}


@pytest.mark.parametrize("case", list(BAD_RUNS))
def test_bad_run_folder_is_one_line_exit_2(tmp_path, capsys, case):
    damage, expected = BAD_RUNS[case]
    run = tmp_path / "run"
    if case == "file":
        run.write_text("not a folder")
    elif case != "missing":
        make_run(run)
        damage(run)
    before = _snapshot(run) if run.is_dir() else None
    assert main(["plot", str(run), "--animation", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("erpf-sumo plot: error: ") and expected in err, err
    assert err.count("\n") == 1 and "Traceback" not in err
    if case == "v as strings":
        assert "values, not numbers (row 1: '30.0'); the log is damaged" in err
    if before is not None:
        assert _snapshot(run) == before
        assert not (run / "plots").exists()


def test_out_at_a_file_is_refused_before_reading(tmp_path, capsys):
    run = make_run(tmp_path / "run")
    _corrupt_steps(run)  # --out is checked first, so the damage is not reached
    target = tmp_path / "taken"
    target.write_text("keep me")
    assert main(["plot", str(run), "--out", str(target)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "is an existing file, not a folder" in err
    assert target.read_text() == "keep me"


def test_bad_dpi(tmp_path, capsys):
    run = make_run(tmp_path / "run")
    assert main(["plot", str(run), "--dpi", "5"]) == 2
    assert "--dpi must be between 20 and 1200, got 5" in capsys.readouterr().err


# ----------------------------------------------------------------------------- a real run
@pytest.mark.sumo
def test_plot_a_real_run(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["run", "overtake", "--end", "3", "--out", str(run), "--no-progress"]) == 0
    capsys.readouterr()
    logs = rf.load_run(run)
    assert len(logs.steps) >= 20 and logs.neighbour_ids
    assert main(["plot", str(run), "--animation", "--no-progress"]) == 0
    for name in PNGS:
        assert (run / "plots" / name).stat().st_size > 10_000
    with Image.open(run / "plots" / "birdseye.gif") as gif:
        assert gif.n_frames == len(logs.steps)
