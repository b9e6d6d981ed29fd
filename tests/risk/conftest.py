"""Shared fixtures for the risk-model tests."""

from __future__ import annotations

import numpy as np
import pytest

from erpf_sumo.risk import RiskModel, RiskParams


def _make_snapshot(model: RiskModel, t: float = 0.0, ego_v: float = 30.0):
    """A 4-neighbour snapshot around an ego at (0, 1.75)."""
    ids = ["lead", "left", "behind", "far"]
    return model.snapshot(
        t, 0.0, 1.75, ego_v, 5.0, 1.8, ids,
        np.array([25.0, 8.0, -12.0, 70.0]), np.array([1.75, 5.25, 1.75, 5.25]),
        np.array([15.0, 28.0, 33.0, 20.0]), np.zeros(4),
        np.array([4.5, 5.0, 4.0, 12.0]), np.array([1.8, 1.9, 1.7, 2.5]),
    )


@pytest.fixture
def params() -> RiskParams:
    return RiskParams()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture
def make_snapshot():
    """Factory: ``make_snapshot(model, t=0.0, ego_v=30.0)`` -> 4-neighbour RiskSnapshot."""
    return _make_snapshot
