"""The stress matrix's table (bench/stress_table.py): counts, the start-clearance rule."""

from __future__ import annotations

import pandas as pd
import pytest
import stress_table as st


def _runs() -> pd.DataFrame:
    # (key, scenario, controller, seed, min clearance, collisions own, other, speed, turns)
    rows = [
        ("a0", "stress_wall", "erpf", 0, 1.495, 0, 0, 16.0, 3),  # within 0.01 of its start
        ("a1", "stress_wall", "erpf", 1, 1.480, 0, 0, 17.0, 4),  # below its start
        ("a2", "stress_wall", "erpf", 2, 2.100, 0, 0, 18.0, 0),  # below its start, not 2 m
        ("b0", "stress_wall", "mpc", 0, 0.0, 2, 1, 20.0, 7),
        ("c0", "stress_brake", "zz", 0, 3.0, 0, 0, 10.0, 0),  # unknown names sort last
        ("c1", "stress_brake", "cbf", 0, 0.5, 0, 1, 12.0, 1),
    ]
    df = pd.DataFrame(rows, columns=["run_key", "scenario", "controller", "seed",
                                     "min_clearance_m", "collisions_ego", "collisions_other",
                                     "mean_speed_mps", "turn_limited_steps"])
    return df.assign(collisions=df["collisions_ego"] + df["collisions_other"])


def _steps() -> pd.DataFrame:
    start = {"a0": 1.5, "a1": 1.5, "a2": 2.5, "b0": 1.5, "c0": 4.0, "c1": 0.8}
    return pd.DataFrame([(k, t, c + t) for k, c in start.items() for t in (0.2, 0.1)],
                        columns=["run_key", "t", "min_clearance_m"])


def test_the_start_clearance_is_the_first_logged_step() -> None:
    s = st.start_clearance(_steps())
    # t = 0.1 is the first, whatever the order
    assert s["a0"] == pytest.approx(1.6, abs=1e-12)
    assert s["c0"] == pytest.approx(4.1, abs=1e-12)


def test_rows_count_collisions_clearances_and_the_start_rule() -> None:
    start = pd.Series({"a0": 1.5, "a1": 1.5, "a2": 2.5, "b0": 1.5, "c0": 4.0, "c1": 0.8})
    assert st.rows(_runs(), start) == [
        "| stress_brake | cbf | 1 | 1 (0 / 1) | 1 | 0.50 | 1 | 1 | 12.0 | 1 |",
        "| stress_brake | zz | 1 | 0 (0 / 0) | 0 | 3.00 | 0 | 0 | 10.0 | 0 |",
        "| stress_wall | mpc | 1 | 3 (2 / 1) | 1 | 0.00 | 1 | 1 | 20.0 | 7 |",
        "| stress_wall | **erpf** | 3 | 0 (0 / 0) | 0 | 1.48 | 2 | 1 | 17.0 | 7 |",
    ]


def test_closest_lists_the_nearest_erpf_runs_first() -> None:
    assert st.closest(_runs(), k=2) == {"stress_wall": [(1, 1.48), (0, 1.5)]}
