"""Run metrics on synthetic logs with closed-form answers."""

from __future__ import annotations

import numpy as np
import pytest

from erpf_sumo.sim.metrics import summarise


def test_metrics_closed_form() -> None:
    k, tc = 50, 0.1
    t = 0.1 + tc * np.arange(k)
    accel = np.where(np.arange(k) % 2 == 0, 1.0, -1.0)  # jerk +-20 m/s^3 every step
    v_lat = np.zeros(k)
    v_lat[10:] = 0.5  # one jump of 0.5 m/s in one period: 5 m/s^2
    y = np.full(k, 1.75)
    y[30:] = 5.20  # within 0.25 m of 5.25 from step 30
    y_ref = np.full(k, 1.75)
    y_ref[10:] = 5.25  # target changes at step 10
    fine_clear = np.array([5.0, 1.5, 1.0, 3.0, np.inf])
    fine_ttc = np.array([np.inf, 1.0, 1.2, 2.0, np.inf])
    s = summarise(
        t=t, x=np.zeros(k), y=y, v=np.linspace(20, 30, k), accel=accel, v_lat=v_lat,
        y_ref=y_ref, solve_time_s=np.linspace(0.001, 0.002, k), fallback=np.arange(k) < 3,
        x_final=510.0, x_start=10.0, control_period=tc, step_length=0.1,
        fine_clearance=fine_clear, fine_ttc=fine_ttc, collisions=1, sumo_collisions=1,
        v_ref=30.0, clearance_threshold=2.0, ttc_threshold=1.5, lane_tolerance=0.25,
    )
    assert s["min_clearance_m"] == 1.0
    assert s["time_below_clearance_s"] == pytest.approx(0.2, abs=1e-12)
    assert s["min_ttc_s"] == 1.0
    assert s["time_ttc_below_s"] == pytest.approx(0.2, abs=1e-12)
    assert s["mean_speed_mps"] == pytest.approx(25.0, abs=1e-12)
    assert abs(s["speed_ratio"] - 25.0 / 30.0) < 1e-12
    assert s["progress_m"] == 500.0
    # Target changes at step 10; the ego jumps from 1.75 to 5.20 m between steps 29 and 30.
    assert abs(s["lane_change_time_s"] - 3.0) < 1e-9  # t[30] - t[0]
    assert abs(s["lane_change_duration_s"] - 0.1) < 1e-9  # t[30] - t[29]
    assert abs(s["rms_jerk_mps3"] - 20.0) < 1e-9
    assert abs(s["peak_lat_accel_mps2"] - 5.0) < 1e-9
    assert abs(s["solve_time_median_ms"] - 1.5) < 1e-9
    assert abs(s["solve_time_max_ms"] - 2.0) < 1e-9
    assert s["fallbacks"] == 3 and s["steps"] == k


def test_no_neighbours_and_fixed_lane_change_from_the_start() -> None:
    k = 20
    y = np.linspace(1.75, 5.25, k)
    s = summarise(
        t=0.1 * np.arange(k), x=np.zeros(k), y=y, v=np.full(k, 10.0), accel=np.zeros(k),
        v_lat=np.zeros(k), y_ref=np.full(k, 5.25), solve_time_s=np.zeros(k),
        fallback=np.zeros(k, bool), x_final=0.0, x_start=0.0, control_period=0.1,
        step_length=0.1, fine_clearance=np.full(5, np.inf), fine_ttc=np.full(5, np.inf),
        collisions=0, sumo_collisions=0, v_ref=10.0, clearance_threshold=2.0,
        ttc_threshold=1.5, lane_tolerance=0.25, y_home=1.75,
    )
    assert s["min_clearance_m"] is None and s["min_ttc_s"] is None
    # y climbs 3.5/19 m per step: within 0.25 m of 1.75 up to step 1, of 5.25 from step 18.
    assert abs(s["lane_change_time_s"] - 1.8) < 1e-9
    assert abs(s["lane_change_duration_s"] - 1.7) < 1e-9
