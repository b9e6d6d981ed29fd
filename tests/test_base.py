"""The shared controller interface: observation validation and the registry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from erpf_sumo.control import base
from erpf_sumo.control.base import Neighbours, Observation, Road


def _obs(**kw) -> Observation:
    nb = Neighbours(
        ids=("a", "b"),
        x=np.array([10.0, 20.0]),
        y=np.array([1.75, 5.25]),
        vx=np.array([10.0, 12.0]),
        vy=np.zeros(2),
        length=np.full(2, 5.0),
        width=np.full(2, 1.8),
    )
    road = Road(0.0, 7.0, np.array([1.75, 5.25]), 3.5)
    fields = dict(
        t=0.0, x=0.0, y=1.75, v=30.0, ego_length=5.0, ego_width=1.8, road=road,
        v_ref=30.0, y_ref=1.75, neighbours=nb,
    )
    fields.update(kw)
    return Observation(**fields)


def test_valid_observation_passes() -> None:
    _obs().validate()


@pytest.mark.parametrize("name", ["x", "y", "v", "v_ref", "t"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_scalar_is_named(name: str, bad: float) -> None:
    with pytest.raises(ValueError, match=rf"'{name}' is not finite"):
        _obs(**{name: bad}).validate()


def test_non_finite_neighbour_names_field_and_vehicle() -> None:
    o = _obs()
    nb = Neighbours(o.neighbours.ids, o.neighbours.x, np.array([1.75, np.nan]), o.neighbours.vx,
                    o.neighbours.vy, o.neighbours.length, o.neighbours.width)
    with pytest.raises(ValueError, match=r"neighbours\.y.*'b'"):
        _obs(neighbours=nb).validate()


def test_neighbour_shape_mismatch_is_reported() -> None:
    o = _obs()
    nb = Neighbours(o.neighbours.ids, np.zeros(3), o.neighbours.y, o.neighbours.vx,
                    o.neighbours.vy, o.neighbours.length, o.neighbours.width)
    with pytest.raises(ValueError, match=r"neighbours\.x.*shape \(3,\).*\(2,\)"):
        _obs(neighbours=nb).validate()


def test_huge_finite_fields_are_valid() -> None:
    """Finite values whose sum overflows are still valid (the one-call check falls back to
    the field-by-field one, which finds nothing)."""
    _obs(x=1e308, y=1e308, t=1e308).validate()
    with pytest.raises(ValueError, match=r"'v' is not finite"):
        _obs(x=1e308, y=1e308, v=math.inf).validate()


def test_empty_neighbours_valid() -> None:
    _obs(neighbours=Neighbours.empty()).validate()
    assert len(Neighbours.empty()) == 0


def test_registry_refuses_duplicates() -> None:
    name = "__test_duplicate__"
    base.register(name)(lambda **kw: None)
    try:
        with pytest.raises(ValueError, match="registered twice"):
            base.register(name)(lambda **kw: None)
    finally:
        base._REGISTRY.pop(name, None)


def test_unknown_controller_lists_valid_names() -> None:
    with pytest.raises(ValueError, match="unknown controller 'nope'; valid controllers:") as ei:
        base.make_controller("nope")
    for name in base.available():
        assert name in str(ei.value)
