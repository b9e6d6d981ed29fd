"""Diagnostics: what a controller without risk in its cost computes, and when."""

from __future__ import annotations

import numpy as np
import pytest
from oracles.toyworld import TWO_LANES, ToyWorld

from erpf_sumo.control import make_controller
from erpf_sumo.control.controllers import build_params
from erpf_sumo.control.diagnostics import DeferredSnapshots, Diagnostics
from erpf_sumo.control.mpc import SNAPSHOT_KEYS
from erpf_sumo.risk.model import RiskModel


def _world() -> ToyWorld:
    return ToyWorld(ego=[0.0, 1.75, 30.0], nb_xy=[[50.0, 1.9], [40.0, 5.25], [-20.0, 5.25]],
                    nb_v=[[12.0, 0.0], [20.0, 0.0], [25.0, 0.0]], road=TWO_LANES)


def _eager_snapshots(name: str, observations) -> list:
    """The snapshots an eager risk model of ``name`` takes, one per observation."""
    risk = RiskModel(build_params(name, {})["risk"], use_history=True, use_ellipse=True)
    out = []
    for obs in observations:
        nb = obs.neighbours
        out.append(risk.snapshot(obs.t, obs.x, obs.y, obs.v, obs.ego_length, obs.ego_width,
                                 nb.ids, nb.x, nb.y, nb.vx, nb.vy, nb.length, nb.width))
    return out


@pytest.mark.parametrize("name", ["mpc", "cbf"])
@pytest.mark.parametrize("read_each_step", [True, False])
def test_deferred_report_equals_an_eager_snapshot_per_step(name, read_each_step) -> None:
    ctrl = make_controller(name)
    ctrl.reset()
    w = _world()
    observations, cmds = [], []
    for _ in range(25):
        obs = w.observe()
        cmd = ctrl.step(obs)
        assert cmd.diagnostics.pending  # nothing computed for the report in the step
        assert cmd.diagnostics["sqp_passes"] == 1 and cmd.diagnostics.pending  # scalars
        if read_each_step:
            dict(cmd.diagnostics.items())  # as the runner's logging reads it
            assert not cmd.diagnostics.pending
        observations.append(obs)
        cmds.append(cmd)
        w.advance(cmd, 0.1)
    # read in reverse order: the oldest pending snapshots are taken first all the same
    got = [{k: cmd.diagnostics[k] for k in SNAPSHOT_KEYS} for cmd in reversed(cmds)][::-1]
    for g, snap in zip(got, _eager_snapshots(name, observations), strict=True):
        for k, v in snap.diagnostics().items():
            np.testing.assert_array_equal(g[k], v)  # bit for bit, the history included
    assert np.any(got[-1]["dbar"] != got[-1]["d"])  # the history did act
    keys = list(cmds[0].diagnostics)
    assert keys.index("eta") < keys.index("risk_cost")  # the logged columns keep their order
    if name == "cbf":
        assert keys.index("risk_cost") < keys.index("cbf_h")
    np.testing.assert_array_equal(cmds[0].diagnostics["risk_cost"], np.full(3, np.nan))


def test_reset_takes_the_last_runs_pending_snapshots() -> None:
    ctrl = make_controller("mpc")
    w = _world()
    obs = [w.observe()]
    cmd = ctrl.step(obs[0])
    ctrl.reset()  # a new run: the last run's report is taken before the history is reset
    ctrl.step(w.observe())
    np.testing.assert_array_equal(cmd.diagnostics["d"], _eager_snapshots("mpc", obs)[0].d)


def test_risk_in_the_cost_reports_its_own_snapshot() -> None:
    ctrl = make_controller("erpf")
    w = _world()
    obs = w.observe()
    cmd = ctrl.step(obs)
    assert not getattr(cmd.diagnostics, "pending", False)
    np.testing.assert_array_equal(cmd.diagnostics["eta"], ctrl.last_problem.snap.eta_now)
    assert np.all(np.isfinite(cmd.diagnostics["risk_cost"]))


def test_pending_snapshots_are_bounded() -> None:
    calls = []

    class Risk:
        def snapshot(self, *args):
            calls.append(args[0])
            return args[0]

    d = DeferredSnapshots(Risk(), limit=3)
    recs = [d.defer((i,)) for i in range(5)]
    assert calls == [0, 1, 2] and len(d) == 2  # the 4th deferral took the first three
    assert d.take(recs[4]) == 4 and calls == [0, 1, 2, 3, 4] and len(d) == 0
    assert d.take(recs[1]) == 1 and calls == [0, 1, 2, 3, 4]  # each taken once


def test_diagnostics_mapping_fills_its_lazy_keys_once() -> None:
    n = []

    def fill(data):
        n.append(1)
        data["x"] = 2.0

    d = Diagnostics({"a": 1, "x": None}, frozenset({"x"}), fill)
    assert list(d) == ["a", "x"] and len(d) == 2 and "x" in d
    assert d["a"] == 1 and not n
    assert d["x"] == 2.0 and d["x"] == 2.0 and n == [1]
    d.update({"b": 3})
    assert dict(d) == {"a": 1, "x": 2.0, "b": 3}
