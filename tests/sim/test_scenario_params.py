"""ScenarioParams: parsing from strings, validation, unknown names."""

from __future__ import annotations

import math

import pytest

from erpf_sumo.sim.params import ScenarioParams


def test_strings_are_parsed_to_the_field_types() -> None:
    p = ScenarioParams().with_values({"v_ref": "31.5", "target_lane": "2", "lane_policy": "fixed",
                                      "init_jitter_dist": "normal"})
    assert (p.v_ref, p.target_lane, p.lane_policy, p.init_jitter_dist) == (31.5, 2, "fixed",
                                                                           "normal")
    assert math.isnan(ScenarioParams().v_ref)


def test_unknown_name_lists_the_valid_ones() -> None:
    with pytest.raises(ValueError, match=r"--set: unknown scenario parameter 'vref'; valid: "
                                         r"v_ref, home_lane"):
        ScenarioParams().with_values({"vref": "30"})


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("control_period", "0", "'control_period' must be > 0"),
        ("sensing_radius", "-5", "'sensing_radius' must be > 0"),
        ("hdv_accel_rate", "nan", "'hdv_accel_rate' must be >= 0"),
        ("lane_policy", "zigzag", "'lane_policy' must be one of keep, fixed, overtake"),
        ("target_lane", "1.5", "'target_lane' needs a int"),
        ("v_ref", "fast", "'v_ref' needs a float"),
    ],
)
def test_invalid_values_name_the_parameter(key: str, value: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        ScenarioParams().with_values({key: value}, source="route.xml")


def test_fixed_policy_needs_a_target_lane() -> None:
    with pytest.raises(ValueError, match="needs scenario parameter 'target_lane'"):
        ScenarioParams(lane_policy="fixed")
