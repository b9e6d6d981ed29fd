"""Footprint overlap (SAT), clearance and TTC against closed-form values and brute force."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from erpf_sumo.sim import geometry

EGO = (0.0, 0.0, 0.0, 4.0, 2.0)  # x, y, psi, length, width


def test_axis_aligned_gap_and_overlap() -> None:
    # Other box 4 x 2 centred at x = 7: gap between x = 2 and x = 5 -> 3 m.
    x = np.array([7.0, 4.0, 3.9, 0.0])
    y = np.array([0.0, 0.0, 0.0, 5.0])
    z = np.zeros(4)
    L, W = np.full(4, 4.0), np.full(4, 2.0)
    np.testing.assert_allclose(geometry.clearance(EGO, x, y, z, L, W), [3.0, 0.0, 0.0, 3.0],
                               atol=1e-12)
    # x = 4.0 only touches (not an overlap), x = 3.9 overlaps by 0.1 m.
    assert geometry.overlaps(EGO, x, y, z, L, W).tolist() == [False, False, True, False]


def test_corner_to_corner_diagonal() -> None:
    # Other box's lower-left corner at (2 + 3, 1 + 4): distance 5 from the ego corner (2, 1).
    d = geometry.clearance(EGO, [5.0 + 2.0], [5.0 + 1.0], [0.0], [4.0], [2.0])
    np.testing.assert_allclose(d, [5.0])


def test_rotated_square_corner_towards_edge() -> None:
    # A 2 x 2 square rotated 45 deg has its corner sqrt(2) from its centre; centre at x = 5:
    # corner at x = 5 - sqrt(2), ego front edge at x = 2.
    d = geometry.clearance(EGO, [5.0], [0.0], [math.pi / 4], [2.0], [2.0])
    np.testing.assert_allclose(d, [3.0 - math.sqrt(2.0)])
    # Moved so the corner pokes 0.1 m into the ego: an overlap that an axis-aligned box test
    # of the same centres would also see, and one slightly outside it that SAT must reject.
    assert geometry.overlaps(EGO, [2.0 + math.sqrt(2.0) - 0.1], [0.0], [math.pi / 4], [2.0],
                             [2.0]).tolist() == [True]
    # Corner-to-corner near miss: the diamond |dx| + |dy| <= sqrt(2) centred at (2.9, 1.9)
    # has a bounding box overlapping the ego's, but the shapes do not overlap; the ego corner
    # (2, 1) is (1.8 - sqrt(2)) / sqrt(2) from the diamond's edge.
    args = ([2.9], [1.9], [math.pi / 4], [2.0], [2.0])
    assert geometry.overlaps(EGO, *args).tolist() == [False]
    np.testing.assert_allclose(geometry.clearance(EGO, *args),
                               [(1.8 - math.sqrt(2.0)) / math.sqrt(2.0)])


def test_crossing_rectangles_overlap_with_no_corner_inside() -> None:
    # A 1 x 8 bar across the 4 x 2 ego: no corner of either lies in the other, yet they
    # overlap; moved 2.6 m along x (its near edge 0.1 m beyond the ego's front) they do not.
    args = ([0.0], [0.0], [math.pi / 2], [8.0], [1.0])
    assert geometry.overlaps(EGO, *args).tolist() == [True]
    assert geometry.clearance(EGO, *args).tolist() == [0.0]
    np.testing.assert_allclose(geometry.clearance(EGO, [2.6], [0.0], [math.pi / 2], [8.0],
                                                  [1.0]), [0.1], atol=1e-12)


def _brute(ego: tuple, other: tuple, n: int = 400) -> float:
    """Min distance between densely sampled boundaries (upper bound, error ~ perimeter/n)."""

    def boundary(rect: tuple) -> np.ndarray:
        c = geometry.corners(*[np.array([v]) for v in rect])[0]
        t = np.linspace(0, 1, n, endpoint=False)[:, None]
        return np.concatenate([c[i] + t * (c[(i + 1) % 4] - c[i]) for i in range(4)])

    a, b = boundary(ego), boundary(other)
    return float(np.min(np.hypot(*(a[:, None, :] - b[None, :, :]).transpose(2, 0, 1))))


@settings(max_examples=60, deadline=None)
@given(
    x=st.floats(-15, 15), y=st.floats(-8, 8), psi=st.floats(-math.pi, math.pi),
    length=st.floats(1.0, 6.0), width=st.floats(1.0, 3.0), epsi=st.floats(-0.5, 0.5),
)
def test_clearance_matches_brute_force_and_is_symmetric(x, y, psi, length, width, epsi):
    ego = (0.0, 0.0, epsi, 4.5, 1.8)
    other = (x, y, psi, length, width)
    d = float(geometry.clearance(ego, [x], [y], [psi], [length], [width])[0])
    back = float(geometry.clearance(other, [0.0], [0.0], [epsi], [4.5], [1.8])[0])
    assert abs(d - back) < 1e-9
    over = bool(geometry.overlaps(ego, [x], [y], [psi], [length], [width])[0])
    if over:
        assert d == 0.0
    else:
        brute = _brute(ego, other)
        # Sampling overestimates by at most half a sample spacing on each boundary.
        assert d <= brute + 1e-9
        assert brute - d < 0.05


def test_ttc_ahead_behind_and_out_of_corridor() -> None:
    # Ego 30 m/s; leader 20 m ahead (centres), 10 m/s: gap 20 - 5 = 15 m, closing 20 m/s.
    # Follower 30 m behind at 40 m/s: gap 25 m, closing 10 m/s -> 2.5 s.
    # Leader in the next lane (dy = 3.5 > 2): inf; leader faster than ego: inf.
    ttc = geometry.longitudinal_ttc(
        0.0, 0.0, 30.0, 5.0, 2.0,
        x=[20.0, -30.0, 20.0, 20.0], y=[0.5, 0.0, 3.5, 0.0], vx=[10.0, 40.0, 10.0, 35.0],
        length=[5.0] * 4, width=[2.0] * 4,
    )
    np.testing.assert_allclose(ttc, [0.75, 2.5, np.inf, np.inf])


def test_empty_inputs() -> None:
    e = np.zeros(0)
    assert geometry.clearance(EGO, e, e, e, e, e).shape == (0,)
    assert geometry.overlaps(EGO, e, e, e, e, e).shape == (0,)
