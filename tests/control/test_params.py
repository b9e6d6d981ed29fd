"""Parameters, overrides from strings, and the registry's error messages."""

from __future__ import annotations

import pytest

from erpf_sumo.control import available, controller_params, make_controller
from erpf_sumo.control.controllers import TUNED_DEFAULTS
from erpf_sumo.control.params import CBFParams, MPCParams, coerce_value

NAMES = ["cbf", "erpf", "erpf-basic", "mpc", "rpf"]


def test_all_five_registered() -> None:
    # Other test folders may register test-only controllers; the built-in five must all be there.
    from erpf_sumo.control import controllers

    assert set(NAMES) <= set(available())
    assert sorted(controllers.BUILTIN) == NAMES


def test_unknown_controller_lists_valid_names() -> None:
    with pytest.raises(ValueError, match="unknown controller 'nope'") as ei:
        make_controller("nope")
    for n in NAMES:
        assert n in str(ei.value)
    with pytest.raises(ValueError, match="valid controllers: cbf, erpf"):
        controller_params("nope")


@pytest.mark.parametrize("name", NAMES)
def test_unknown_parameter_lists_valid_names(name: str) -> None:
    with pytest.raises(ValueError, match="unknown parameter 'bogus'; valid parameters:") as ei:
        make_controller(name, bogus=1)
    msg = str(ei.value)
    for valid in ("gamma", "N", "dt", "d_safe", "lam"):
        assert valid in msg
    if name == "cbf":
        assert "kappa" in msg


def test_string_overrides_converted_by_field_type() -> None:
    c = make_controller(
        "erpf", gamma="5", N="20", polish="false", y_ramp="step", d_safe="4.5", n_history="7"
    )
    assert c.params.gamma == 5.0 and isinstance(c.params.gamma, float)
    assert c.params.N == 20 and isinstance(c.params.N, int)
    assert c.params.polish is False
    assert c.params.y_ramp == "step"
    assert c.risk.params.d_safe == 4.5
    assert c.risk.params.n_history == 7
    # risk horizon follows the MPC horizon unless given
    assert c.risk.params.t_horizon == pytest.approx(20 * 0.1)


def test_ambiguous_name_refused_and_qualified_accepted() -> None:
    with pytest.raises(ValueError, match="ambiguous; write one of mpc.a_max, risk.a_max"):
        make_controller("erpf", a_max=2)
    c = make_controller("erpf", **{"mpc.a_max": "2", "risk.a_max": 5})
    assert c.params.a_max == 2.0 and c.risk.params.a_max == 5.0


def test_bad_values_are_named() -> None:
    with pytest.raises(ValueError, match="parameter 'N'.*integer"):
        make_controller("mpc", N="2.5")
    with pytest.raises(ValueError, match="parameter 'gamma'"):
        make_controller("mpc", gamma="lots")
    with pytest.raises(ValueError, match="'a_min' must be < 0"):
        MPCParams(a_min=1.0)
    with pytest.raises(ValueError, match="'kappa' must be in"):
        CBFParams(kappa=0.0)
    with pytest.raises(ValueError, match="'formulation' must be one of"):
        MPCParams(formulation="dense")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="y_ramp"):
        coerce_value(MPCParams, "y_ramp", "zigzag")


def test_controller_params_lists_defaults_including_risk() -> None:
    ps = controller_params("erpf")
    assert ps["gamma"] == TUNED_DEFAULTS["erpf"].get("gamma", MPCParams().gamma)
    assert ps["q_y"] == TUNED_DEFAULTS["erpf"].get("q_y", MPCParams().q_y)
    assert ps["N"] == 30 and ps["dt"] == 0.1
    assert "d_safe" in ps and "lam" in ps and "mpc.a_max" in ps and "risk.a_max" in ps
    assert "kappa" in controller_params("cbf") and "kappa" not in ps
