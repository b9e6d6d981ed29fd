"""The bundled scenario library: names, groups and the ego's size, against the files."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest

from erpf_sumo import scenarios
from erpf_sumo.sim.scenario import read_scenario


def _ego_vtype(name: str) -> ET.Element:
    files = read_scenario(scenarios.resolve_config(name))
    for route_file in files.route_files:
        root = ET.parse(route_file).getroot()
        ego = root.find(f"vehicle[@id='{files.ego_id}']")
        if ego is not None:
            vtype = root.find(f"vType[@id='{ego.get('type')}']")
            assert vtype is not None, (name, ego.get("type"))
            return vtype
    raise AssertionError(f"{name}: no ego")


@pytest.mark.parametrize("name", [*scenarios.PAPER_SCENARIOS, *scenarios.ROAD_SCENARIOS,
                                  *scenarios.STRESS_SCENARIOS])
def test_every_grouped_scenario_is_bundled_with_the_default_ego_size(name: str) -> None:
    assert name in scenarios.bundled()
    vtype = _ego_vtype(name)
    assert float(vtype.get("length")) == scenarios.EGO_LENGTH == 5.0
    assert float(vtype.get("width")) == scenarios.EGO_WIDTH == 2.0


def test_groups_and_default() -> None:
    assert scenarios.SCENARIO_GROUPS["paper"] == scenarios.PAPER_SCENARIOS
    assert scenarios.SCENARIO_GROUPS["roads"] == scenarios.ROAD_SCENARIOS == (
        "curve", "merge", "lane_drop")
    assert scenarios.DEFAULT_SCENARIO in scenarios.PAPER_SCENARIOS
    assert scenarios.PAPER_SCENARIOS == ("lane_change", "overtake", "benchmark_overtake",
                                         "uncertain_hdvs", "highway3")


def test_the_clearance_goal_is_one_number() -> None:
    from erpf_sumo.control.params import CLEARANCE_GOAL, MPCParams
    from erpf_sumo.sim.params import ScenarioParams

    assert CLEARANCE_GOAL == 2.0
    assert MPCParams().clearance_floor == ScenarioParams().clearance_threshold == CLEARANCE_GOAL
