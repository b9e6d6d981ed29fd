"""RiskParams: defaults, validation errors naming the field, from_dict."""

from __future__ import annotations

import math

import pytest

from erpf_sumo.risk import RiskParams


def test_defaults_valid_and_documented():
    p = RiskParams()
    assert p.epsilon == 0.1 and p.a_cap == 50.0 and p.b_cap == 10.0 and p.ef_threshold == 2.2
    assert p.ef_min < p.ef_threshold < p.ef_min + p.ef_gain
    assert (p.ef_min, p.ef_min + p.ef_gain) == (0.5, 3.0)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("d_safe", -1.0),
        ("d_safe", 0.0),
        ("n_history", 0),
        ("n_history", 2.5),
        ("alpha", math.nan),
        ("lam", math.inf),
        ("a_cap", 0.0),
        ("b_cap", -3.0),
        ("epsilon", 0.0),
        ("d_lat_max", 0.0),
        ("forget_after", -1.0),
        ("w_ttc", 1.5),
        ("t_react", -0.1),
        ("ttc_scale", 0.0),
        ("alpha_r", math.nan),
        ("distance", "manhattan"),
        ("d_safe", "5"),
        ("alpha", True),
    ],
)
def test_bad_value_is_value_error_naming_field(field, value):
    with pytest.raises(ValueError, match=field):
        RiskParams(**{field: value})


def test_epsilon_must_be_below_d_safe():
    with pytest.raises(ValueError, match="epsilon"):
        RiskParams(epsilon=2.0, d_safe=1.0)


def test_threshold_outside_ef_range():
    with pytest.raises(ValueError, match="ef_threshold"):
        RiskParams(ef_gain=1.0)  # EF in (0.5, 1.5): 2.2 unreachable


def test_frozen():
    p = RiskParams()
    with pytest.raises(AttributeError):
        p.d_safe = 3.0  # type: ignore[misc]


def test_from_dict_rejects_unknown_keys():
    assert RiskParams.from_dict({"d_safe": 6.0}).d_safe == 6.0
    with pytest.raises(ValueError, match="d_saef"):
        RiskParams.from_dict({"d_saef": 6.0})
