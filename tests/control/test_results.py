"""The typed results of a control step: the multi-start's pick and the SQP's result."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from oracles.toyworld import TWO_LANES, ToyWorld

from erpf_sumo.control import make_controller
from erpf_sumo.control.model import condensed_cost
from erpf_sumo.control.mpc import SQPResult, StartPick, StepProblem


def _warm(name: str, steps: int = 8):
    """A controller after ``steps`` closed-loop steps behind a slow leader, and the world."""
    w = ToyWorld(ego=[0.0, 1.75, 30.0], nb_xy=[[50.0, 1.9], [40.0, 5.25]],
                 nb_v=[[12.0, 0.0], [20.0, 0.0]], road=TWO_LANES)
    ctrl = make_controller(name)
    ctrl.reset()
    for _ in range(steps):
        w.advance(ctrl.step(w.observe()), 0.1)
    return ctrl, w


def test_step_problem_has_no_string_keyed_state() -> None:
    names = {f.name for f in dataclasses.fields(StepProblem)}
    assert "extra" not in names
    assert {"U_shift", "start", "ef_response", "front"} <= names


def test_sqp_result_is_typed_and_consistent_with_the_objective() -> None:
    ctrl, w = _warm("erpf")
    prob = ctrl.prepare(w.observe())
    res = ctrl.solve(prob)
    assert isinstance(res, SQPResult) and res.ok and res.status == "solved"
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.J = 0.0  # type: ignore[misc]
    J, ev, S = ctrl.objective(res.U, prob)
    assert res.J == pytest.approx(J, rel=1e-12)
    np.testing.assert_allclose(res.S, S, rtol=0, atol=1e-12)
    assert float(ev.value) == pytest.approx(float(res.ev.value), rel=1e-12)
    assert 1 <= res.passes <= ctrl.params.sqp_max_passes and res.iterations > 0
    assert res.shortfall == pytest.approx(float(ctrl.shortfall(S, prob)), abs=1e-12)


# After 8 steps behind the slow leader the shifted previous plan wins the multi-start;
# after 10 a lane move does (index 2: the guess's accelerations with a smoothstep to the
# other lane centre).
@pytest.mark.parametrize("steps, picks_guess", [(8, True), (10, False)])
def test_start_pick_carries_the_evaluation_of_candidate_zero(steps, picks_guess) -> None:
    ctrl, w = _warm("erpf", steps=steps)
    obs = w.observe()
    prob = ctrl.prepare(obs)
    pick = prob.start
    assert isinstance(pick, StartPick)
    assert (pick.index == 0) == picks_guess
    assert prob.U_init is pick.U and prob.U_shift is not None
    cand = ctrl.candidates(prob, obs.road.lane_centres)
    np.testing.assert_array_equal(cand[pick.index], pick.U)
    if picks_guess:  # evaluated on the whole horizon in the ranking's call
        J, _, S = ctrl.objective(pick.U, prob)
        assert pick.J == pytest.approx(J, rel=1e-12)
        assert prob.start_eval() is not None
    else:  # the others only on the ranking's strided steps: the SQP evaluates it again
        assert pick.J is None and prob.start_eval() is None
    # a start other than the pick is evaluated again
    prob.U_init = pick.U.copy()
    assert prob.start_eval() is None


def test_mpc_has_no_multi_start_and_a_tracking_only_result() -> None:
    ctrl, w = _warm("mpc")
    prob = ctrl.prepare(w.observe())
    assert prob.start is None and prob.front is None
    res = ctrl.solve(prob)
    assert res.ok and res.passes == 1 and res.ev is None
    assert np.isnan(res.J) and res.S is None  # nothing but the diagnostics needs them
    cmd = ctrl.finish(w.observe(), prob, res, 0.0)
    assert cmd.diagnostics["start"] == 0
    # when read: the tracking cost 1/2 U'HU + g'U + c of the plan, in closed form
    H, g, c = condensed_cost(ctrl.params, prob.s0, prob.s_ref, prob.u_prev)
    u = res.U.reshape(-1)
    assert cmd.diagnostics["objective"] == pytest.approx(0.5 * u @ H @ u + g @ u + c,
                                                         rel=1e-9)


def test_not_run_result() -> None:
    r = make_controller("erpf").not_run("not run (contact)")
    assert (r.ok, r.U, r.passes, r.iterations, r.status) == (False, None, 0, 0,
                                                              "not run (contact)")
    assert np.isnan(r.J)


@pytest.mark.parametrize("name", ["mpc", "cbf", "erpf"])
def test_step_timing_covers_the_step_in_disjoint_phases(name) -> None:
    from erpf_sumo.control.mpc import TIMING_KEYS

    ctrl, w = _warm(name, steps=3)
    cmd = ctrl.step(w.observe())
    tm = cmd.timing
    want = set(TIMING_KEYS) | ({"filter"} if name == "cbf" else set())
    assert set(tm) == want
    assert all(v >= 0.0 for v in tm.values())
    assert tm["total"] == cmd.solve_time_s
    assert tm["osqp"] > 0.0  # a QP was solved
    assert (tm["multi_start"] > 0.0) == (name == "erpf")
    for k in ("prediction", "setup", "qp_build", "line_search", "floor", "diagnostics"):
        assert tm[k] > 0.0, k  # every phase of a solved step ran
    parts = sum(v for k, v in tm.items() if k != "total")
    # disjoint intervals inside the step: nothing counted twice (no assertion on how much of
    # the step they cover: on a loaded machine a gap between them can be descheduled)
    assert parts <= tm["total"] * (1 + 1e-9)
    assert ctrl.step(w.observe()).timing is not tm  # a fresh record per step
