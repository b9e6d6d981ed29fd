"""Per-controller tuned defaults (controllers.TUNED_DEFAULTS, docs/results.md)."""

from __future__ import annotations

import dataclasses

import pytest

from erpf_sumo.control import controller_params, make_controller
from erpf_sumo.control.controllers import BUILTIN, TUNED_DEFAULTS, build_params
from erpf_sumo.control.params import MPCParams
from erpf_sumo.risk.params import RiskParams


def _unknown(name: str, tuned: dict[str, object]) -> list[str]:
    """Keys of ``tuned`` that are no parameter of controller ``name`` (its dataclass fields,
    without the tuning), and keys whose value has another type than that field's default."""
    from erpf_sumo.control.controllers import untuned_params

    fields = untuned_params(name)
    return sorted(k for k, v in tuned.items()
                  if k not in fields or type(v) is not type(fields[k]))


def test_every_builtin_has_an_entry_and_only_known_names() -> None:
    assert set(TUNED_DEFAULTS) == set(BUILTIN)
    for name, tuned in TUNED_DEFAULTS.items():
        assert tuned, name
        assert _unknown(name, tuned) == [], name


def test_the_known_names_check_finds_a_misspelt_or_mistyped_key() -> None:
    assert _unknown("erpf", {"gamma": 20.0, "gama": 20.0, "vy_max": "3"}) == ["gama", "vy_max"]
    assert _unknown("cbf", {"kappa": 0.1, "kapa": 0.1}) == ["kapa"]


def test_tuned_values_reach_the_parameter_objects() -> None:
    for name, tuned in TUNED_DEFAULTS.items():
        ps = build_params(name, {})
        fields = {}
        for group in ps.values():
            fields.update(dataclasses.asdict(group))
        for key, value in tuned.items():
            assert fields[key] == value, (name, key)


def test_tuned_values_do_not_leak_into_the_shared_dataclass_defaults() -> None:
    # the tuned values are each controller's own: the shared MPCParams / RiskParams keep
    # theirs (erpf's vy_max, rpf's clearance metric)
    assert build_params("erpf", {})["mpc"].vy_max == 3.0 != MPCParams().vy_max
    ps = build_params("rpf", {})
    assert ps["risk"].distance == "clearance" != RiskParams().distance
    assert ps["risk"].d_safe == 2.5 != RiskParams().d_safe
    assert controller_params("mpc")["gamma"] == TUNED_DEFAULTS["mpc"].get("gamma", 20.0)


def test_explicit_override_beats_a_tuned_default() -> None:
    c = make_controller("erpf", gamma="7", d_safe="4")
    assert c.params.gamma == 7.0
    assert build_params("erpf", {"d_safe": "4"})["risk"].d_safe == 4.0
    # qualified spelling wins too
    assert build_params("erpf", {"mpc.gamma": 9.0})["mpc"].gamma == 9.0


def test_untuned_params_are_the_dataclass_defaults_without_the_tuning() -> None:
    from erpf_sumo.control.controllers import untuned_params

    for name in BUILTIN:
        untuned = untuned_params(name)
        tuned = controller_params(name)
        assert set(untuned) == set(tuned)
        assert untuned["q_v"] == MPCParams().q_v
        if "d_safe" in untuned:
            assert untuned["d_safe"] == RiskParams().d_safe
            assert untuned["distance"] == RiskParams().distance
        # only the tuned keys differ
        assert {k for k in tuned if tuned[k] != untuned[k]} <= set(TUNED_DEFAULTS[name])
    with pytest.raises(ValueError, match="valid controllers"):
        untuned_params("nope")
