"""Run metrics, from the project's own geometry (and SUMO's collision list beside it).

Definitions (``summary.json`` keys; units in the names):

``collisions``
    Number of collision *events*: each start of an overlap between the ego's and another
    vehicle's oriented footprint rectangle (separating-axis test at every SUMO step).
``sumo_collisions``
    The same count from SUMO's own collision list (``--collision.action warn``,
    ``--collision.mingap-factor 0``): each start of a (ego, other) pair being listed.
``min_clearance_m``
    Smallest footprint-to-footprint distance to any sensed vehicle (0 while overlapping).
``time_below_clearance_s``
    Simulated time with that clearance below ``clearance_threshold_m``.
``min_ttc_s``
    Smallest longitudinal time to collision with a vehicle in the ego's lateral corridor
    (see :func:`erpf_sumo.sim.geometry.longitudinal_ttc`); null if never closing.
``time_ttc_below_s``
    Simulated time with TTC below ``ttc_threshold_s`` (1.5 s by default).
``mean_speed_mps``, ``v_ref_mps``, ``speed_ratio``
    Mean ego speed over the control steps, the reference, and their ratio.
``progress_m``
    Distance the ego travelled along the road.
``lane_change_time_s``
    Time from the start of the run until the ego's centre is first within
    ``lane_tolerance`` of the first target lane other than the home lane (the paper's
    "reaches the target lane at t = 3.5 s"); null if the target never changes or is never
    reached.
``lane_change_duration_s``
    Duration of that manoeuvre: from the last time the ego was within ``lane_tolerance``
    of the home-lane centre (before arriving) to its arrival.
``rms_jerk_mps3``
    RMS of the longitudinal jerk, finite differences of the commanded acceleration.
``peak_lat_accel_mps2``
    Largest |change of commanded lateral velocity| / control period.
``solve_time_median_ms``, ``solve_time_p95_ms``, ``solve_time_max_ms``
    Controller wall time per control step.
``fallbacks``
    Control steps whose command status starts with "fallback".

Added by the runner: ``off_road_time_s`` (control steps with the ego's footprint, taken
lane-aligned, beyond a road edge, times the control period), ``ego_position_error_max_m``
(largest distance between where the ego was commanded and where SUMO put it),
``lane_changes`` (changes of the lane containing the ego's centre), ``target_lane_changes``
(changes of the lane policy's target),
``hdv_accel_episodes``, ``sim_time_s``, ``wall_time_s``, ``control_period_s``,
``step_length_s``, ``lane_policy``, ``home_lane``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def _f(val: float) -> float | None:
    """JSON-safe float: NaN and infinities become None."""
    val = float(val)
    return val if math.isfinite(val) else None


def summarise(
    *,
    t: FloatArray,
    x: FloatArray,
    y: FloatArray,
    v: FloatArray,
    accel: FloatArray,
    v_lat: FloatArray,
    y_ref: FloatArray,
    solve_time_s: FloatArray,
    fallback: NDArray[np.bool_],
    x_final: float,
    x_start: float,
    control_period: float,
    step_length: float,
    fine_clearance: FloatArray,
    fine_ttc: FloatArray,
    collisions: int,
    sumo_collisions: int,
    v_ref: float,
    clearance_threshold: float,
    ttc_threshold: float,
    lane_tolerance: float,
    y_home: float | None = None,
) -> dict[str, Any]:
    """Compute the metrics.

    Parameters
    ----------
    t, x, y, v, accel, v_lat, y_ref, solve_time_s, fallback : (K,)
        Per control step: time [s], ego centre [m], speed [m/s], commanded acceleration
        [m/s^2] and lateral velocity [m/s], lateral reference [m], solve time [s], fallback.
    x_final, x_start : float [m]
        Ego road-frame x at the end and at the start.
    control_period, step_length : float [s]
    fine_clearance, fine_ttc : (S,)
        Per SUMO step: minimum clearance [m] and minimum TTC [s] over the sensed vehicles
        (inf with none).
    collisions, sumo_collisions : int
    v_ref, clearance_threshold, ttc_threshold, lane_tolerance : float
    y_home : float | None [m]
        Centre of the home lane: a target lane other than it from the first step (a fixed
        lane change) counts as a change at the first step. None: ``y_ref[0]``.
    """
    k = len(t)
    out: dict[str, Any] = {
        "collisions": int(collisions),
        "sumo_collisions": int(sumo_collisions),
        "min_clearance_m": _f(np.min(fine_clearance)) if fine_clearance.size else None,
        "clearance_threshold_m": float(clearance_threshold),
        "time_below_clearance_s": float(np.count_nonzero(fine_clearance < clearance_threshold)
                                        * step_length),
        "min_ttc_s": _f(np.min(fine_ttc)) if fine_ttc.size else None,
        "ttc_threshold_s": float(ttc_threshold),
        "time_ttc_below_s": float(np.count_nonzero(fine_ttc < ttc_threshold) * step_length),
        "mean_speed_mps": _f(np.mean(v)) if k else None,
        "v_ref_mps": float(v_ref),
        "speed_ratio": _f(np.mean(v) / v_ref) if k and v_ref > 0 else None,
        "progress_m": float(x_final - x_start),
        "lane_change_time_s": None,
        "lane_change_duration_s": None,
        "rms_jerk_mps3": None,
        "peak_lat_accel_mps2": None,
        "solve_time_median_ms": None,
        "solve_time_p95_ms": None,
        "solve_time_max_ms": None,
        "fallbacks": int(np.count_nonzero(fallback)),
        "steps": int(k),
    }
    if k:
        ms = 1e3 * solve_time_s
        out["solve_time_median_ms"] = float(np.median(ms))
        out["solve_time_p95_ms"] = float(np.percentile(ms, 95))
        out["solve_time_max_ms"] = float(np.max(ms))
    if k > 1:
        jerk = np.diff(accel) / control_period
        out["rms_jerk_mps3"] = float(np.sqrt(np.mean(jerk**2)))
        out["peak_lat_accel_mps2"] = float(np.max(np.abs(np.diff(v_lat))) / control_period)
        base = y_ref[0] if y_home is None else y_home
        changed = np.flatnonzero(np.abs(y_ref - base) > 1e-9)
        if changed.size:
            k0 = int(changed[0])
            done = np.flatnonzero(np.abs(y[k0:] - y_ref[k0]) <= lane_tolerance)
            if done.size:
                kd = k0 + int(done[0])
                home = np.flatnonzero(np.abs(y[: kd + 1] - base) <= lane_tolerance)
                kl = int(home[-1]) if home.size else 0
                out["lane_change_time_s"] = float(t[kd] - t[0])
                out["lane_change_duration_s"] = float(t[kd] - t[kl])
    return out
