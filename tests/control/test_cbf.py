"""The cbf baseline's barrier: its closed form, its speed derivative, and the cases the
closing-speed term and the per-row slacks exist for (toy world, no SUMO)."""

from __future__ import annotations

import numpy as np
import pytest
from oracles.toyworld import THREE_LANES, ToyWorld, run_closed_loop

from erpf_sumo.control import make_controller
from erpf_sumo.control.cbf import barrier
from erpf_sumo.control.params import CBFParams


def test_the_barrier_axis_holds_the_distance_to_shed_the_closing_speed() -> None:
    """A stopped car 100 m ahead at 30 m/s: A = 2.5 + d0_x + tau_h v + v^2 / (2 b_brake)
    = 2.5 + 2 + 36 + 112.5 = 153 m, so h = (100 / 153)^2 - 1 < 0: inside the barrier,
    where stopping takes v^2 / (2 * 6) = 75 m plus the ramp. Behind, A has no speed terms."""
    c = CBFParams()
    h, A, B, dA = barrier(np.array([100.0, -20.0]), np.array([0.0, 0.0]), 30.0,
                          np.array([5.0, 5.0]), np.array([1.9, 1.9]), c,
                          np.array([0.0, 0.0]))
    assert A[0] == pytest.approx(2.5 + 2.5 + 2.0 + 1.2 * 30.0 + 30.0**2 / 8.0, abs=1e-12)
    assert A[1] == pytest.approx(5.0 + 2.0, abs=1e-12)
    assert B[0] == pytest.approx(1.9 + 0.8, abs=1e-12)
    assert h[0] == pytest.approx((100.0 / A[0]) ** 2 - 1.0, abs=1e-12) and h[0] < 0.0
    assert dA[0] == pytest.approx(1.2 + 30.0 / 4.0, abs=1e-12) and dA[1] == 0.0
    # a leader as fast as the ego: the headway term only
    _, A_same, _, _ = barrier(np.array([50.0]), np.array([0.0]), 25.0, np.array([5.0]),
                              np.array([1.9]), c, np.array([25.0]))
    assert A_same[0] == pytest.approx(5.0 + 2.0 + 30.0, abs=1e-12)


@pytest.mark.parametrize("v, v_nb", [(30.0, 0.0), (25.0, 20.0), (12.0, 14.0)])
def test_the_speed_derivative_of_the_axis_matches_finite_differences(v, v_nb) -> None:
    c = CBFParams()
    args = (np.array([60.0]), np.array([0.7]))
    size = (np.array([5.0]), np.array([1.9]))
    _, _, _, dA = barrier(*args, v, *size, c, np.array([v_nb]))
    eps = 1e-6
    _, Ap, _, _ = barrier(*args, v + eps, *size, c, np.array([v_nb]))
    _, Am, _, _ = barrier(*args, v - eps, *size, c, np.array([v_nb]))
    assert dA[0] == pytest.approx((Ap[0] - Am[0]) / (2 * eps), rel=1e-7)


def _wall(distance: float) -> ToyWorld:
    return ToyWorld(ego=[0.0, 5.25, 30.0], nb_xy=[[distance, 1.75], [distance, 5.25],
                                                   [distance, 8.75]],
                    nb_v=np.zeros((3, 2)), road=THREE_LANES, v_ref=30.0, y_ref=5.25)


def test_cbf_stops_for_a_row_of_stopped_cars() -> None:
    """A stopped car in every lane 145 m ahead (where the stress scenario's wall is first
    sensed), ego at 30 m/s: braking suffices (84 m), and the filter stops the ego before
    the wall with more than 1.5 m to spare, at rest and without an emergency fallback."""
    ctrl = make_controller("cbf")
    r = run_closed_loop(ctrl, _wall(145.0), 150)
    assert not r["collided"]
    assert r["min_clearance"] > 1.5
    assert r["traj"][-1, 2] < 0.1
    assert ctrl.fallbacks == 0


def test_cbf_does_not_swerve_into_the_car_beside_when_it_brakes() -> None:
    """A leader 60 m ahead at 5 m/s, the ego at 25 m/s, and a car beside in each neighbouring
    lane at the ego's speed: the leader's barrier cannot be kept whatever the filter does
    (a slack), and that must not buy a violation towards a car beside. The ego stays within
    0.3 m of its lane centre and brakes at a_min."""
    w = ToyWorld(ego=[0.0, 5.25, 25.0], nb_xy=[[60.0, 5.25], [0.0, 1.75], [0.0, 8.75]],
                 nb_v=[[5.0, 0.0], [25.0, 0.0], [25.0, 0.0]], road=THREE_LANES, v_ref=25.0,
                 y_ref=5.25)
    ctrl = make_controller("cbf")
    r = run_closed_loop(ctrl, w, 20)
    slack = np.array([cmd.diagnostics["cbf_slack"] for cmd in r["commands"]])
    assert slack.max() > 0.0  # the leader's barrier could not be kept
    assert np.abs(r["traj"][:, 1] - 5.25).max() < 0.3
    assert min(cmd.accel for cmd in r["commands"]) == pytest.approx(-6.0, abs=1e-6)
