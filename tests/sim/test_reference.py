"""The lane policy (behaviour layer) on hand-built traffic situations."""

from __future__ import annotations

import numpy as np
import pytest

from erpf_sumo.control.base import Neighbours, Road
from erpf_sumo.sim.params import ScenarioParams
from erpf_sumo.sim.reference import LaneReference

ROAD3 = Road(0.0, 10.5, np.array([1.75, 5.25, 8.75]), 3.5)


def nb(*rows: tuple[str, float, float, float]) -> Neighbours:
    """Neighbours from (id, x, y, vx) rows, all 5 x 2 m."""
    ids = tuple(r[0] for r in rows)
    col = lambda i: np.array([r[i] for r in rows], dtype=float)  # noqa: E731
    m = len(rows)
    return Neighbours(ids, col(1), col(2), col(3), np.zeros(m), np.full(m, 5.0),
                      np.full(m, 2.0))


def policy(**kw) -> LaneReference:
    p = ScenarioParams(v_ref=30.0, lane_policy="overtake", **kw)
    return LaneReference(p, ROAD3, home_lane=1)


def test_keeps_lane_without_a_blocking_leader() -> None:
    ref = policy()
    # Leader 100 m ahead: gap 95 m > 30 m/s x 3 s; a slow car in the next lane is irrelevant.
    assert ref.update(0.0, 30.0, 5.0, nb(("a", 100.0, 5.25, 15.0), ("b", 20, 1.75, 10))) == 1
    # A close leader that is not slower than v_ref - margin does not block either.
    assert ref.update(0.0, 30.0, 5.0, nb(("a", 30.0, 5.25, 29.5))) == 1
    assert ref.y_ref == 5.25


def test_blocked_goes_left_then_returns_past_the_gap() -> None:
    ref = policy(return_gap=10.0)
    lv = ("lv", 40.0, 5.25, 15.0)  # gap 35 m < 90 m, 15 m/s < 29 m/s: blocks
    assert ref.update(0.0, 30.0, 5.0, nb(lv)) == 2
    assert ref.y_ref == 8.75
    # Beside the leader (bumper gap < 0): stay out.
    assert ref.update(40.0, 30.0, 5.0, nb(("lv", 42.0, 5.25, 15.0))) == 2
    # Past it by 9 m (centres 14 m apart, minus 5 m of half lengths): still < return gap.
    assert ref.update(56.0, 30.0, 5.0, nb(("lv", 42.0, 5.25, 15.0))) == 2
    # Past it by 11 m: home.
    assert ref.update(58.0, 30.0, 5.0, nb(("lv", 42.0, 5.25, 15.0))) == 1


def test_slowed_ego_is_still_blocked_at_the_headway_of_its_reference_speed() -> None:
    # The ego has slowed to the leader's 15 m/s: gap 60 m is 4 s at 15 m/s but 2 s at
    # v_ref = 30 m/s (< block_headway 3 s): blocked, go left.
    ref = policy(block_headway=3.0)
    assert ref.update(0.0, 15.0, 5.0, nb(("lv", 65.0, 5.25, 15.0))) == 2
    # 95 m (3.17 s at v_ref): not blocked.
    ref = policy(block_headway=3.0)
    assert ref.update(0.0, 15.0, 5.0, nb(("lv", 100.0, 5.25, 15.0))) == 1


def test_left_occupied_goes_right_and_slower_lane_is_not_free() -> None:
    ref = policy()
    lv = ("lv", 40.0, 5.25, 15.0)
    beside_left = ("l", 3.0, 8.75, 30.0)  # bumper overlap in the left lane
    assert ref.update(0.0, 30.0, 5.0, nb(lv, beside_left)) == 0
    # Right lane's own leader slower than the blocker: not worth it; nowhere to go.
    ref = policy()
    assert ref.update(0.0, 30.0, 5.0, nb(lv, beside_left, ("r", 60.0, 1.75, 10.0))) == 1


def test_fast_follower_in_target_lane_blocks_the_change() -> None:
    ref = policy(free_gap_rear=10.0, block_headway=3.0)
    lv = ("lv", 40.0, 5.25, 15.0)
    # Follower 20 m behind in the left lane (gap 15 m), 5 m/s faster: needs 10 + 15 = 25 m.
    assert ref.update(0.0, 30.0, 5.0, nb(lv, ("f", -20.0, 8.75, 35.0),
                                         ("r", -3.0, 1.75, 30.0))) == 1
    # Same follower at our speed: 15 m > 10 m, so the left lane is free.
    assert ref.update(0.0, 30.0, 5.0, nb(lv, ("f", -20.0, 8.75, 30.0))) == 2


def test_fixed_and_keep() -> None:
    p = ScenarioParams(v_ref=30.0, lane_policy="fixed", target_lane=2)
    ref = LaneReference(p, ROAD3, home_lane=0)
    assert ref.y_ref == 8.75
    assert ref.update(0.0, 30.0, 5.0, nb(("lv", 10.0, 8.75, 1.0))) == 2
    keep = LaneReference(ScenarioParams(v_ref=30.0, lane_policy="keep"), ROAD3, home_lane=0)
    assert keep.update(0.0, 30.0, 5.0, nb(("lv", 10.0, 1.75, 1.0))) == 0


def test_lane_outside_the_road_is_rejected() -> None:
    with pytest.raises(ValueError, match="target_lane.*lanes 0..2"):
        LaneReference(ScenarioParams(lane_policy="fixed", target_lane=3), ROAD3, home_lane=0)


# ---------------------------------------------------------------- lanes that end
def lanes(present=(True, True, True), room=(np.inf, np.inf, np.inf)):
    from erpf_sumo.sim.reference import LaneState

    return LaneState(np.array(present), np.array(room, dtype=float))


def test_a_home_lane_that_ends_is_left_in_time() -> None:
    """The left lane ends 300 m ahead: at 30 m/s the lookahead is max(80 m, 8 s x 30 m/s)
    = 240 m, so the ego stays until its end is 240 m away, then moves to the middle lane,
    which becomes its home."""
    ref = LaneReference(ScenarioParams(v_ref=30.0, lane_policy="keep"), ROAD3, home_lane=2)
    assert ref.update(0.0, 30.0, 5.0, nb(), lanes(room=(np.inf, np.inf, 241.0))) == 2
    assert ref.update(1.0, 30.0, 5.0, nb(), lanes(room=(np.inf, np.inf, 239.0))) == 1
    assert ref.home_lane == 1
    assert ref.y_ref == 5.25
    # At 5 m/s the lookahead is the 80 m floor.
    ref = LaneReference(ScenarioParams(v_ref=5.0, lane_policy="keep"), ROAD3, home_lane=2)
    assert ref.update(0.0, 5.0, 5.0, nb(), lanes(room=(np.inf, np.inf, 81.0))) == 2
    assert ref.update(0.0, 5.0, 5.0, nb(), lanes(room=(np.inf, np.inf, 79.0))) == 1


def test_an_ending_or_absent_lane_is_no_overtaking_lane() -> None:
    """Blocked in the middle lane: the left lane ends within the lookahead, so the ego
    overtakes on the right; with the right lane not there either, it stays."""
    ref = policy()
    lv = ("lv", 40.0, 5.25, 15.0)
    assert ref.update(0.0, 30.0, 5.0, nb(lv), lanes(room=(np.inf, np.inf, 100.0))) == 0
    ref = policy()
    state = lanes(present=(False, True, True), room=(np.inf, np.inf, 100.0))
    assert ref.update(0.0, 30.0, 5.0, nb(lv), state) == 1
    # and with every lane continuing, the left lane as before
    ref = policy()
    assert ref.update(0.0, 30.0, 5.0, nb(lv), lanes()) == 2
