"""Candidate overtaking segments on synthetic traffic with known answers."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from ngsim_import.segments import SegmentParams, find_segments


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
