"""The clearance floor in SUMO, with the tuned erpf (docs/results.md)."""

from __future__ import annotations

import pytest

from erpf_sumo.scenarios import resolve_config
from erpf_sumo.sim.runner import RunConfig, run_scenario

pytestmark = pytest.mark.sumo


def run(scenario: str, seed: int, **overrides: str) -> dict:
    res = run_scenario(RunConfig(resolve_config(scenario), controller="erpf", seed=seed,
                                 overrides=overrides))
    assert res.summary["status"] == "completed", res.summary["error"]
    return res.summary


@pytest.mark.parametrize("seed", [42, 17, 145, 129])
def test_keeps_two_metres_where_the_soft_field_alone_does_not(seed: int) -> None:
    # held-out lane_change runs that the soft risk term alone passes below 2 m (1.60-1.88 m):
    # passing HDV2 on the right at the road edge after it had drifted towards the ego
    s = run("lane_change", seed)
    assert s["collisions"] == 0
    assert s["min_clearance_m"] >= 2.0


@pytest.mark.parametrize(("scenario", "seed", "collides"), [
    ("uncertain_hdvs", 1, True), ("highway3", 2, False)])
def test_the_floor_is_what_keeps_the_tuned_erpf_at_two_metres(scenario: str, seed: int,
                                                               collides: bool) -> None:
    on, off = run(scenario, seed), run(scenario, seed, clearance_floor="0")
    assert on["collisions"] == 0 and on["min_clearance_m"] >= 2.0
    # the same weights with the risk in the cost only: a collision, or a pass below 2 m
    assert (off["collisions"] > 0) == collides
    assert off["min_clearance_m"] < 2.0
