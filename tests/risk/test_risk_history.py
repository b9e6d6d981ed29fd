"""DistanceHistory bookkeeping: first sight, window, vanishing and reappearing ids."""

from __future__ import annotations

import numpy as np
import pytest

from erpf_sumo.risk import DistanceHistory


def test_first_sight_is_current_distance():
    h = DistanceHistory(5, forget_after=1.0)
    np.testing.assert_array_equal(h.update(0.0, ["a", "b"], [12.0, 7.0]), [12.0, 7.0])


def test_window_mean_includes_current_and_slides():
    h = DistanceHistory(3, forget_after=1.0)
    out = [h.update(0.1 * k, ["a"], [d])[0] for k, d in enumerate([10.0, 8.0, 6.0, 4.0, 2.0])]
    np.testing.assert_allclose(out, [10.0, 9.0, 8.0, 6.0, 4.0])
    assert h.samples("a") == 3


def test_alignment_follows_ids_order_not_insertion_order():
    h = DistanceHistory(4, forget_after=1.0)
    h.update(0.0, ["a", "b"], [10.0, 20.0])
    np.testing.assert_allclose(h.update(0.1, ["b", "a"], [22.0, 12.0]), [21.0, 11.0])


def test_short_absence_continues_window():
    h = DistanceHistory(4, forget_after=0.5)
    h.update(0.0, ["a", "b"], [10.0, 30.0])
    h.update(0.1, ["a", "b"], [9.0, 30.0])
    h.update(0.2, ["b"], [30.0])  # a out of sensing range for 0.2 s
    h.update(0.3, ["b"], [30.0])
    dbar = h.update(0.4, ["a", "b"], [5.0, 30.0])
    assert dbar[0] == pytest.approx((10 + 9 + 5) / 3)
    assert h.samples("a") == 3


def test_long_absence_restarts_as_first_sight():
    h = DistanceHistory(4, forget_after=0.5)
    h.update(0.0, ["a"], [10.0])
    h.update(0.1, ["a"], [9.0])
    h.update(0.5, ["b"], [1.0])  # 0.4 s after a's last sample: a still remembered
    assert "a" in h
    h.update(0.7, ["b"], [1.0])  # 0.6 s: a forgotten
    assert "a" not in h and len(h) == 1
    assert h.update(0.8, ["a", "b"], [3.0, 1.0])[0] == 3.0


def test_vanish_reappear_with_empty_steps():
    h = DistanceHistory(2, forget_after=0.25)
    h.update(0.0, ["a"], [4.0])
    assert h.update(0.1, [], []).shape == (0,)
    assert h.update(0.2, ["a"], [2.0])[0] == pytest.approx(3.0)
    h.update(0.3, [], [])
    h.update(0.6, [], [])  # a forgotten here
    assert h.update(0.7, ["a"], [8.0])[0] == 8.0


def test_same_instant_replaces_sample():
    h = DistanceHistory(3, forget_after=1.0)
    h.update(0.0, ["a"], [10.0])
    h.update(0.1, ["a"], [8.0])
    assert h.update(0.1, ["a"], [6.0])[0] == pytest.approx(8.0)  # (10 + 6)/2
    assert h.samples("a") == 2


def test_reset_forgets_everything():
    h = DistanceHistory(3, forget_after=1.0)
    h.update(0.0, ["a"], [10.0])
    h.update(0.1, ["a"], [8.0])
    h.reset()
    assert len(h) == 0
    assert h.update(0.0, ["a"], [3.0])[0] == 3.0  # time may restart after reset


def test_many_transient_ids_do_not_grow_storage():
    h = DistanceHistory(10, forget_after=0.3)
    for k in range(2000):
        ids = [f"v{k}", f"v{k + 1}", "stay"]
        h.update(0.1 * k, ids, [5.0, 6.0, 7.0])
    assert len(h) <= 6
    assert h._buf.shape[0] == 16  # never needed more than the initial capacity


def test_capacity_grows_when_many_ids_alive():
    h = DistanceHistory(2, forget_after=1.0, capacity=2)
    ids = [f"v{i}" for i in range(9)]
    d = np.arange(9.0)
    np.testing.assert_array_equal(h.update(0.0, ids, d), d)
    np.testing.assert_allclose(h.update(0.1, ids, d + 2.0), d + 1.0)


@pytest.mark.parametrize(
    ("t", "ids", "d", "match"),
    [
        (0.05, ["a"], [1.0], "backwards"),
        (1.0, ["a", "a"], [1.0, 2.0], "unique"),
        (1.0, ["a"], [1.0, 2.0], "shape"),
        (1.0, ["a"], [np.nan], "finite"),
        (np.inf, ["a"], [1.0], "finite"),
    ],
)
def test_bad_input(t, ids, d, match):
    h = DistanceHistory(3, forget_after=1.0)
    h.update(0.1, ["a"], [1.0])
    with pytest.raises(ValueError, match=match):
        h.update(t, ids, d)


def test_bad_construction():
    with pytest.raises(ValueError, match="n_history"):
        DistanceHistory(0, 1.0)
    with pytest.raises(ValueError, match="forget_after"):
        DistanceHistory(3, 0.0)
