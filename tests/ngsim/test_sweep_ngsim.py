"""`erpf-sumo sweep --ngsim`: replays of overtaking segments and of replaced drivers in the
ordinary sweep store (real libsumo runs, 3 s each)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from erpf_sumo.cli import main
from erpf_sumo.sim import geometry
from ngsim_import.dataset import load_window

pytestmark = pytest.mark.sumo


def _runs(out: Path) -> pd.DataFrame:
    return pd.read_parquet(out / "runs").sort_values(["scenario", "controller"])


def test_two_segment_sweep_resumes(
    derived_dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "store"
    base = ["sweep", "--ngsim", str(derived_dataset), "--min-dv", "1", "--controllers", "mpc",
            "--end", "3", "--workers", "2", "--out", str(out), "--no-progress"]
    # `ngsim segments --min-dv 1` lists vehicle 11 at 6.0 s first, then vehicle 1 at 4.0 s;
    # the ego first fits behind them (its rear beyond the section's entry, clear of every
    # recorded vehicle) at 25.9 s and 18.4 s.
    assert main([*base, "--segments", "1"]) == 0
    assert "sweep: 1 runs: 0 already stored, 1 done, 0 failed" in capsys.readouterr().out
    assert main([*base, "--segments", "2"]) == 0
    assert "sweep: 2 runs: 1 already stored, 1 done, 0 failed" in capsys.readouterr().out
    assert main([*base, "--segments", "2"]) == 0
    assert "sweep: 2 runs: 2 already stored, 0 done, 0 failed" in capsys.readouterr().out
    runs = _runs(out)
    assert list(runs.scenario) == ["ngsim_0400-0415_leader11_t6.0",
                                   "ngsim_0400-0415_leader1_t4.0"]
    assert set(runs.run_status) == {"ok"} and set(runs.status) == {"completed"}
    assert list(runs.leader_id) == [11, 1] and list(runs.side) == ["left", "left"]
    assert runs.replay_start_s.tolist() == pytest.approx([25.9, 18.4], abs=1e-6)
    assert runs.sim_time_s.tolist() == pytest.approx([2.9, 2.9], abs=0.011)
    assert (runs.collisions == runs.collisions_ego + runs.collisions_other).all()
    for key in runs.run_key:
        steps = pd.read_parquet(out / "steps" / f"{key}.parquet")
        assert len(steps) == 29  # 0.1 ... 2.9 s
    # the report reads the store as any other
    assert main(["report", str(out)]) == 0
    assert (out / "report.md").is_file()


def heading(vx: np.ndarray, vy: np.ndarray) -> np.ndarray:
    """Heading of the velocity; along the road below 0.5 m/s (as the replay orients them)."""
    return np.where(np.hypot(vx, vy) < 0.5, 0.0, np.arctan2(vy, vx))


def _expected_human(ds: Path, vid: int, start: float, end: float) -> dict[str, float]:
    """The recorded driver's metrics straight from the dataset, one vehicle pair at a time."""
    tab = load_window(ds, start=start, end=60.0).to_pandas()
    rows = tab.sort_values(["vehicle_id", "t"])
    # times from the window's start: the period's first row + start
    origin = float(load_window(ds).to_pandas().t.min()) + start
    grid = 0.1 + 0.1 * np.arange(int(round((end - 0.1) / 0.1)))

    def state(v: int) -> tuple[np.ndarray, ...] | None:
        r = rows[rows.vehicle_id == v]
        r = r[r.track == r.track.value_counts().idxmax()]
        tt = r.t.to_numpy() - origin
        inside = (grid >= tt[0] - 1e-6) & (grid <= tt[-1] + 1e-6)
        vals = [np.interp(grid, tt, r[c].to_numpy()) for c in ("x", "y", "vx", "vy", "ax")]
        return (inside, *vals, float(r.length.iloc[0]), float(r.width.iloc[0]))

    me = state(vid)
    _, fx, fy, vx, vy, ax, length, width = me
    psi = heading(vx, vy)
    cx, cy = fx - 0.5 * length * np.cos(psi), fy - 0.5 * length * np.sin(psi)
    speed = np.hypot(vx, vy)
    clear = np.full(grid.size, np.inf)
    for other in rows.vehicle_id.unique():
        if other == vid:
            continue
        inside, ox, oy, ovx, ovy, _, ol, ow = state(int(other))
        opsi = heading(ovx, ovy)
        for k in np.flatnonzero(inside):
            if math.hypot(ox[k] - fx[k], oy[k] - fy[k]) > 100.0:
                continue
            c = geometry.clearance((cx[k], cy[k], psi[k], length, width),
                                   ox[k] - 0.5 * ol * math.cos(opsi[k]),
                                   oy[k] - 0.5 * ol * math.sin(opsi[k]), opsi[k], ol, ow)
            clear[k] = min(clear[k], float(c[0]))
    jerk = np.diff(ax) / 0.1
    return {"mean_speed_mps": float(speed.mean()), "progress_m": float(cx[-1] - cx[0]),
            "min_clearance_m": float(clear.min()), "rms_jerk_mps3": float(np.sqrt(np.mean(
                jerk**2))), "steps": grid.size}


def test_human_rows_equal_metrics_from_the_recording(
    derived_dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "store"
    rc = main(["sweep", "--ngsim", str(derived_dataset), "--ngsim-replace", "--segments", "2",
               "--controllers", "mpc", "--end", "3", "--workers", "2", "--out", str(out),
               "--no-progress"])
    assert rc == 0, capsys.readouterr().err
    runs = _runs(out)
    # vehicles 1 and 2 are the first two on the mainline for 10 s with room for the ego
    assert sorted(set(runs.scenario)) == ["ngsim_0400-0415_replace1_t10.4",
                                          "ngsim_0400-0415_replace2_t41.5"]
    assert sorted(runs.controller) == ["human", "human", "mpc", "mpc"]
    human = runs[runs.controller == "human"].set_index("ngsim_vehicle")
    ego = runs[runs.controller == "mpc"].set_index("ngsim_vehicle")
    for vid, start in ((1, 10.4), (2, 41.5)):
        exp = _expected_human(derived_dataset, vid, start, 3.0)
        row = human.loc[vid]
        # 1e-5: window starts are added to epoch seconds (~1.1e9 s, resolved to 2.4e-7 s)
        # in two ways, which moves interpolated positions by up to ~2e-6 m at 8 m/s
        for key in ("mean_speed_mps", "progress_m", "min_clearance_m", "rms_jerk_mps3"):
            assert row[key] == pytest.approx(exp[key], abs=1e-5), key
        assert row["steps"] == exp["steps"] == ego.loc[vid, "steps"]
        assert row["replay_start_s"] == pytest.approx(start, abs=1e-6)
        assert ego.loc[vid, "replay_start_s"] == pytest.approx(start, abs=1e-6)
        assert row["collisions"] == 0 and row["collisions_other"] == 0
    # The report's NGSIM section: the CDF figure, collisions by kind summed from the rows,
    # and the worst runs with the replay command that repeats each.
    assert main(["report", str(out)]) == 0
    text = (out / "report.md").read_text()
    assert (out / "figures" / "ngsim_cdf.png").stat().st_size > 10_000
    sec = text[text.index("## NGSIM replays"):]
    assert "4 successful runs on 2 recorded situations (replace)" in sec
    for ctrl in ("mpc", "human"):
        r = runs[runs.controller == ctrl]
        own, other = int(r.collisions_ego.sum()), int(r.collisions_other.sum())
        assert f"| {ctrl} | 2 | {own} | {other} | {int((r.collisions_ego > 0).sum())} |" in sec
    worst = ego.sort_values(["collisions_ego", "min_clearance_m"],
                            ascending=[False, True]).iloc[0]
    cmd = (f"erpf-sumo replay {derived_dataset} --period 0400-0415 --window "
           f"{worst.replay_start_s:.3f}:60.000 --replace {worst.name} --controller mpc "
           "--seed 0 --end 3.0")
    assert f"`{cmd}`" in sec
    # that command repeats the run
    rc = main([*cmd.split()[1:], "--out", str(tmp_path / "again"), "--no-progress"])
    assert rc == 0
    import json

    again = json.loads((tmp_path / "again" / "summary.json").read_text())
    for key in ("mean_speed_mps", "progress_m", "min_clearance_m", "collisions"):
        assert again[key] == pytest.approx(worst[key], abs=1e-6), key
