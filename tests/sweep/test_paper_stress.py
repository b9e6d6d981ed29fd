"""``bench/paper_run.py stress``: the stress suite's matrix and table, as ``make paper``
makes them, on one real SUMO run per controller."""

from __future__ import annotations

import paper_run as pr
import pytest

from erpf_sumo.sweep import ResultStore

pytestmark = pytest.mark.sumo


def test_stress_sweeps_the_suite_and_writes_its_table(tmp_path) -> None:
    text = pr.stress(tmp_path, seeds=1, workers=1, scenarios=("stress_cutin",),
                     controllers=("erpf", "sumo"))
    runs = ResultStore(tmp_path / "stress").load_runs().set_index("controller")
    assert sorted(runs.index) == ["erpf", "sumo"]
    assert set(runs["run_status"]) == {"ok"} and set(runs["seed"]) == {0}
    assert (tmp_path / "stress_table.md").read_text() == text
    lines = text.splitlines()
    assert lines[0] == "2 runs, 0 failed (left out of the table)"
    # each row carries its run's own numbers: minimum clearance to 0.005 m, mean speed to 0.05
    for name, c in (("**erpf**", "erpf"), ("sumo", "sumo")):
        row = next(x for x in lines if x.startswith(f"| stress_cutin | {name} | 1 |"))
        cells = [x.strip() for x in row.strip("|").split("|")]
        assert float(cells[5]) == pytest.approx(runs.loc[c, "min_clearance_m"], abs=0.005)
        assert float(cells[8]) == pytest.approx(runs.loc[c, "mean_speed_mps"], abs=0.05)
        assert int(cells[4]) == int(runs.loc[c, "collisions"] > 0)
    assert lines[-1].startswith("closest erpf runs in stress_cutin (seed, m): [(0, ")
