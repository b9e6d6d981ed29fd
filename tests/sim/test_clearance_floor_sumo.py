"""The clearance floor in SUMO: the lane_change runs that passed HDV2 at 1.6-1.9 m."""

from __future__ import annotations

import pytest

from erpf_sumo.scenarios import resolve_config
from erpf_sumo.sim.runner import RunConfig, run_scenario

pytestmark = pytest.mark.sumo


def run(seed: int, **overrides: str) -> dict:
    res = run_scenario(RunConfig(resolve_config("lane_change"), controller="erpf", seed=seed,
                                 overrides=overrides))
    assert res.summary["status"] == "completed", res.summary["error"]
    return res.summary


@pytest.mark.parametrize("seed", [42, 17, 145, 129])
def test_default_erpf_keeps_two_metres_where_session_2_did_not(seed: int) -> None:
    # session 2's held-out runs below 2 m (1.60-1.88 m), all the same pass on the right
    s = run(seed)
    assert s["collisions"] == 0
    assert s["min_clearance_m"] >= 2.0


def test_without_the_floor_the_soft_field_passes_closer() -> None:
    s = run(42, clearance_floor="0")
    assert s["collisions"] == 0
    assert 1.3 < s["min_clearance_m"] < 2.0
