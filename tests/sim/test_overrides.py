"""The one parser of --set values (run, replay, sweep)."""

from __future__ import annotations

import pytest

from erpf_sumo.errors import UserError
from erpf_sumo.sim.overrides import parse_sets


def test_keys_values_and_scopes() -> None:
    assert parse_sets([]) == {}
    assert parse_sets(["v_ref=30", " gamma = 2.5 ", "note=a=b", "empty="]) == {
        "v_ref": "30", "gamma": "2.5", "note": "a=b", "empty": ""}
    assert parse_sets([" cbf : kappa =1.5", "erpf.gamma=2"]) == {
        "cbf:kappa": "1.5", "erpf.gamma": "2"}


@pytest.mark.parametrize(("items", "message"), [
    (["v_ref"], "--set 'v_ref': expected KEY=VALUE or CONTROLLER:KEY=VALUE"),
    (["=3"], "--set '=3': expected KEY=VALUE"),
    ([":kappa=1"], "--set ':kappa=1': expected KEY=VALUE"),
    (["cbf:=1"], "--set 'cbf:=1': expected KEY=VALUE"),
    (["a=1", "a = 2"], "--set a is given twice ('1' and '2'); keep one"),
    (["cbf:kappa=1", "cbf: kappa=2"], "--set cbf:kappa is given twice"),
])
def test_bad_items(items: list[str], message: str) -> None:
    with pytest.raises(UserError) as exc:
        parse_sets(items)
    assert str(exc.value).startswith(message)


def test_run_and_sweep_share_it() -> None:
    from erpf_sumo.sim import cli

    assert cli.parse_sets(["a=1"]) == {"a": "1"}
    with pytest.raises(UserError, match="given twice"):
        cli.parse_sets(["a=1", "a=2"])
