"""Candidate overtaking segments on synthetic traffic with known answers."""

from __future__ import annotations

import shlex
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from erpf_sumo.cli import main
from erpf_sumo.errors import UserError
from ngsim_import.replay import ReplayConfig, parse_window, plan_replay
from ngsim_import.segments import SegmentParams, dataset_segments, find_segments, replay_hint
from ngsim_import.sweep import replay_config, segment_specs


def _traffic(block_left_until: float) -> pd.DataFrame:
    """Leader (id 1) at 5 m/s in lane 3; two cars (ids 2, 3) at 12 m/s in lane 4, far from
    the leader's right side... until they pass; a car (id 4) sits beside the leader in
    lane 2 until ``block_left_until`` seconds, then vanishes."""
    t = np.round(np.arange(0.0, 20.0, 0.1), 1)
    rows = []
    for vid, lane, x0, v in ((1, 3, 100.0, 5.0), (2, 4, 20.0, 12.0), (3, 4, 0.0, 12.0)):
        rows.append(
            pd.DataFrame(
                {"vehicle_id": vid, "track": 0, "t": t, "x": x0 + v * t, "vx": v, "lane_id": lane}
            )
        )
    tb = t[t < block_left_until]
    rows.append(
        pd.DataFrame(
            {"vehicle_id": 4, "track": 0, "t": tb, "x": 100.0 + 5.0 * tb, "vx": 5.0, "lane_id": 2}
        )
    )
    return pd.concat(rows, ignore_index=True)


def test_left_free_after_blocker_leaves() -> None:
    prm = SegmentParams(
        min_dv=2.0,
        radius=200.0,
        free_behind=30.0,
        free_ahead=20.0,
        min_duration=4.0,
        min_neighbours=2,
    )
    seg = find_segments(_traffic(8.0), t_origin=0.0, params=prm)
    left = seg[(seg.vehicle_id == 1) & (seg.side == "left")]
    assert len(left) == 1
    # Left lane free from t = 8.0 (blocker gone) to the end, 19.9 s.
    assert left.t_start.iloc[0] == pytest.approx(8.0)
    assert left.t_end.iloc[0] == pytest.approx(19.9)
    assert left.leader_speed.iloc[0] == pytest.approx(5.0)
    # Neighbours within 200 m: the two 12 m/s cars and (before 8 s) the 5 m/s blocker.
    assert left.traffic_speed.iloc[0] == pytest.approx(12.0)
    # Right lane (4) holds the fast cars: free only while both are > 30 m behind or
    # > 20 m ahead of the leader's front.
    right = seg[(seg.vehicle_id == 1) & (seg.side == "right")]
    for r in right.itertuples():
        for tt in np.arange(r.t_start, r.t_end + 1e-9, 0.1):
            xl = 100 + 5 * tt
            for x0 in (20.0, 0.0):
                xc = x0 + 12 * tt
                assert not (xl - 30 <= xc <= xl + 20)
    # Car 2 closes from 80 m behind at 7 m/s: within 30 m from t = 50/7 = 7.14 s.
    assert len(right) == 1
    assert (right.t_start.iloc[0], right.t_end.iloc[0]) == pytest.approx((0.0, 7.1))
    # The blocker (5 m/s, lane 2, lane 1 free) is a slow leader too while it exists; the
    # fast cars never are.
    assert set(seg.vehicle_id) == {1, 4}
    assert seg[seg.vehicle_id == 4].t_end.max() == pytest.approx(7.9)


def test_min_duration() -> None:
    prm = SegmentParams(radius=200.0, min_duration=15.0)
    seg = find_segments(_traffic(8.0), 0.0, prm)
    assert seg[seg.side == "left"].empty


def _hint(dataset: Path, capsys: pytest.CaptureFixture[str], *extra: str) -> list[str]:
    """The replay command that ``ngsim segments`` prints, as argv (without ``erpf-sumo``)."""
    assert main(["ngsim", "segments", str(dataset), *extra]) == 0
    last = capsys.readouterr().out.splitlines()[-1]
    assert "replay one with: erpf-sumo replay " in last, last
    cmd = shlex.split(last.split("replay one with: ", 1)[1].split(" (", 1)[0])
    assert cmd[0] == "erpf-sumo"
    return cmd[1:]


def test_the_printed_replay_is_the_sweeps_and_is_accepted(
    derived_dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # One segment: vehicle 1, left, 4.5-10.5 s. The ego first fits behind it at 18.4 s: a
    # replay with the segment's own window is refused, as the sweep's start shows.
    seg = dataset_segments(str(derived_dataset))
    assert (int(seg.vehicle_id[0]), seg.side[0], seg.t_start[0]) == (1, "left", 4.5)
    with pytest.raises(UserError, match=r"the ego does not fit behind vehicle 1 at the window "
                       r"start with --gap 15: its rear would be at 23.5 m, before where "
                       r"recorded vehicles enter the section \(26.6 m\)"):
        plan_replay(ReplayConfig(data=derived_dataset, out=tmp_path, leader=1,
                                 window=(4.5, 10.5)))
    argv = _hint(derived_dataset, capsys)
    assert argv == ["replay", str(derived_dataset), "--leader", "1", "--side", "left",
                    "--window", "18.4:60.0"]
    printed = plan_replay(ReplayConfig(data=derived_dataset, out=tmp_path, leader=1,
                                       side="left", window=parse_window(argv[-1])))
    swept = plan_replay(replay_config(segment_specs(derived_dataset, ["erpf"], [0])[0],
                                      tmp_path))
    assert printed.window[0] == pytest.approx(swept.window[0], abs=0.05)
    assert (printed.leader, printed.lane, printed.end) == (swept.leader, swept.lane, swept.end)
    assert printed.params == swept.params
    assert printed.ego_front == pytest.approx(swept.ego_front, abs=1e-3)


def test_the_hint_skips_segments_the_replay_refuses(derived_dataset: Path) -> None:
    seg = dataset_segments(str(derived_dataset), params=SegmentParams(min_dv=1.0))
    late = seg.head(1).assign(t_start=59.9)  # no room left in the period
    absent = seg.head(1).assign(vehicle_id=424242)
    assert replay_hint(str(derived_dataset), "0400-0415", pd.concat([late, absent])) is None
    hint = replay_hint(str(derived_dataset), "0400-0415", pd.concat([late, absent, seg]))
    assert hint is not None and hint.vehicle_id == int(seg.vehicle_id[0])


@pytest.mark.sumo
def test_the_printed_replay_runs(
    derived_dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = _hint(derived_dataset, capsys, "--min-dv", "1")
    out = tmp_path / "rp"
    code = main([*argv, "--end", "2", "--no-progress", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    assert (out / "summary.json").is_file() and (out / "replay.json").is_file()
