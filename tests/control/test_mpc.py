"""Closed-loop behaviour, constraints, fallbacks, determinism and diagnostics."""

from __future__ import annotations

import numpy as np
import pytest
from ctl_helpers import make_obs, neighbours
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from oracles.nlp import build_nlp, solve_slsqp
from oracles.toyworld import TWO_LANES, ToyWorld, run_closed_loop

from erpf_sumo.control import make_controller
from erpf_sumo.control.base import Neighbours, Road
from erpf_sumo.control.mpc import FEAS_TOL

NAMES = ["mpc", "rpf", "cbf", "erpf-basic", "erpf"]


def slow_leader() -> ToyWorld:
    """Ego at 30 m/s, one vehicle at 12 m/s 50 m ahead in the ego lane, left lane free."""
    return ToyWorld(ego=[0.0, 1.75, 30.0], nb_xy=[[50.0, 1.75]], nb_v=[[12.0, 0.0]],
                    road=TWO_LANES, v_ref=30.0, y_ref=1.75)


def test_slow_leader_erpf_avoids_while_mpc_drives_into_it() -> None:
    r_mpc = run_closed_loop(make_controller("mpc"), slow_leader(), 50)
    r_erpf = run_closed_loop(make_controller("erpf"), slow_leader(), 50)
    # mpc: straight on at the reference speed into the leader, then the automatic emergency
    # brake (latched by the contact) in lane
    assert r_mpc["collided"]
    assert np.allclose(r_mpc["traj"][:, 1], 1.75, atol=1e-6)
    status = [c.status for c in r_mpc["commands"]]
    first = status.index("fallback-aeb")
    assert first > 0 and set(status[:first]) == {"solved"}
    assert set(status[first:]) == {"fallback-aeb"}
    assert r_mpc["traj"][: first + 1, 2].min() > 29.9
    # the closing speed 18 m/s covers the 50 - 5 m gap in 2.5 s: the footprints touch at
    # step 25 and overlap from step 26, the first observation of the contact
    assert first == 26
    assert all(c.accel <= 0.0 for c in r_mpc["commands"][first:])
    # erpf: no contact, a real margin, and it either changed lane or braked
    assert not r_erpf["collided"]
    assert r_erpf["min_clearance"] > 0.5
    tr = r_erpf["traj"]
    changed_lane = tr[:, 1].max() > 1.75 + 1.8  # side-by-side clearance reached
    braked = tr[:, 2].min() < 20.0
    assert changed_lane or braked
    assert all(c.status == "solved" for c in r_erpf["commands"])


def test_first_mpc_plan_goes_through_the_leader_and_erpf_plan_does_not() -> None:
    obs = slow_leader().observe()
    for name, expect_overlap in (("mpc", True), ("erpf", False)):
        cmd = make_controller(name).step(obs)
        k = np.arange(cmd.plan.shape[0]) * 0.1
        lead_x = 50.0 + 12.0 * k
        overlap = (np.abs(cmd.plan[:, 0] - lead_x) < 5.0) & (np.abs(cmd.plan[:, 1] - 1.75) < 1.8)
        assert overlap.any() == expect_overlap, name


def check_plan(cmd, obs, p) -> None:
    """Every constraint of the MPC on a returned plan, within FEAS_TOL."""
    plan = cmd.plan
    assert plan.shape == (p.N + 1, 3)
    np.testing.assert_allclose(plan[0], [obs.x, obs.y, obs.v], atol=1e-12)
    a = np.diff(plan[:, 2]) / p.dt
    vy = np.diff(plan[:, 1]) / p.dt
    # the point-mass dynamics hold exactly
    np.testing.assert_allclose(np.diff(plan[:, 0]), p.dt * plan[:-1, 2], atol=1e-9)
    assert cmd.accel == pytest.approx(a[0], abs=1e-9)
    assert cmd.v_lat == pytest.approx(vy[0], abs=1e-9)
    if cmd.status == "fallback-emergency":
        assert np.all(a >= p.a_min - 1e-9) and np.all(a <= 0.0) and np.all(vy == 0.0)
        assert np.all(plan[:, 2] >= -1e-9)
        return
    assert np.all(a >= p.a_min - 1e-9) and np.all(a <= p.a_max + 1e-9)
    assert np.all(np.abs(vy) <= p.vy_max + 1e-9)
    if cmd.status != "solved":
        return
    half = 0.5 * obs.ego_width + p.y_margin
    assert np.all(plan[1:, 1] >= obs.road.y_min + half - FEAS_TOL)
    assert np.all(plan[1:, 1] <= obs.road.y_max - half + FEAS_TOL)
    assert np.all(plan[1:, 2] >= -FEAS_TOL) and np.all(plan[1:, 2] <= p.v_max + FEAS_TOL)
    assert np.all(np.abs(np.diff(a)) <= p.da_max + FEAS_TOL)
    assert np.all(np.abs(np.diff(vy)) <= p.dvy_max + FEAS_TOL)


class Recorder:
    """Wraps a controller: checks every plan against the observation it came from."""

    def __init__(self, ctrl) -> None:
        self.ctrl = ctrl
        self.prev = None

    def reset(self) -> None:
        self.ctrl.reset()
        self.prev = None

    def step(self, obs):
        cmd = self.ctrl.step(obs)
        check_plan(cmd, obs, self.ctrl.params)
        if self.prev is not None and cmd.status == "solved":
            p = self.ctrl.params
            assert abs(cmd.accel - self.prev.accel) <= p.da_max + FEAS_TOL
            assert abs(cmd.v_lat - self.prev.v_lat) <= p.dvy_max + FEAS_TOL
        self.prev = cmd
        return cmd


@pytest.mark.parametrize("name", NAMES)
def test_every_plan_satisfies_the_constraints_in_closed_loop(name) -> None:
    w = ToyWorld(ego=[0.0, 1.75, 30.0], nb_xy=[[50.0, 1.75], [40.0, 5.25]],
                 nb_v=[[12.0, 0.0], [20.0, 0.0]], road=TWO_LANES, y_ref=5.25)
    run_closed_loop(Recorder(make_controller(name)), w, 40)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    v0=st.floats(0.0, 40.0), y0=st.floats(1.0, 6.0), y_ref=st.sampled_from([1.75, 5.25]),
    gaps=st.lists(st.tuples(st.floats(-40, 80), st.sampled_from([1.75, 5.25]),
                            st.floats(5.0, 35.0)), min_size=0, max_size=4),
    name=st.sampled_from(NAMES),
)
def test_plans_satisfy_constraints_property(v0, y0, y_ref, gaps, name) -> None:
    nb = neighbours([[g[0], g[1]] for g in gaps], [[g[2], 0.0] for g in gaps]) if gaps \
        else Neighbours.empty()
    ctrl = Recorder(make_controller(name))
    obs = make_obs(v=v0, y=y0, y_ref=y_ref, nb=nb)
    for i in range(3):  # first step (no u_prev) and two warm-started ones
        cmd = ctrl.step(obs)
        obs = make_obs(x=cmd.plan[1, 0], y=cmd.plan[1, 1], v=cmd.plan[1, 2], y_ref=y_ref,
                       nb=nb, t=0.1 * (i + 1))


NARROW = Road(0.0, 1.5, np.array([0.75]), 1.5)  # narrower than the 1.8 m ego: infeasible


def test_infeasible_setup_falls_back_to_emergency() -> None:
    ctrl = make_controller("erpf")
    obs = make_obs(y=0.75, road=NARROW, nb=neighbours([[60.0, 0.75]], [[20.0, 0.0]]))
    cmd = ctrl.step(obs)
    assert cmd.status == "fallback-emergency" and cmd.is_fallback
    assert cmd.accel == ctrl.params.a_min and cmd.v_lat == 0.0
    assert cmd.diagnostics["fallbacks"] == 1
    assert "infeasible" in cmd.diagnostics["qp_status"]
    check_plan(cmd, obs, ctrl.params)
    # it keeps braking to standstill, never reversing
    assert np.all(np.diff(cmd.plan[:, 2]) <= 0.0) and cmd.plan[-1, 2] >= 0.0


def test_fallback_to_shifted_plan_when_still_collision_free() -> None:
    ctrl = make_controller("erpf")
    nb = neighbours([[80.0, 5.25]], [[30.0, 0.0]])
    first = ctrl.step(make_obs(v=30.0, nb=nb))
    assert first.status == "solved"
    U_prev = np.column_stack([np.diff(first.plan[:, 2]), np.diff(first.plan[:, 1])]) / 0.1
    # next instant the road is reported narrower than the ego: infeasible QP
    obs = make_obs(x=first.plan[1, 0], y=first.plan[1, 1], v=first.plan[1, 2], nb=nb, t=0.1,
                   road=NARROW)
    cmd = ctrl.step(obs)
    assert cmd.status == "fallback-shifted"
    assert cmd.accel == pytest.approx(U_prev[1, 0]) and cmd.v_lat == pytest.approx(U_prev[1, 1])
    assert cmd.diagnostics["fallbacks"] == 1
    # a vehicle now sits on the shifted plan: emergency instead, and the count goes on
    blocker = neighbours([[first.plan[10, 0], first.plan[10, 1]]], [[0.0, 0.0]])
    obs2 = make_obs(x=cmd.plan[1, 0], y=cmd.plan[1, 1], v=cmd.plan[1, 2], nb=blocker, t=0.2,
                    road=NARROW)
    cmd2 = ctrl.step(obs2)
    assert cmd2.status == "fallback-emergency"
    assert cmd2.diagnostics["fallbacks"] == 2


@pytest.mark.parametrize("name", NAMES)
def test_recovers_from_a_state_outside_the_bounds(name) -> None:
    """Above v_max or beyond a road edge is not infeasible: the plan steers back."""
    ctrl = make_controller(name, v_max=30.0)
    w = ToyWorld(ego=[0.0, 0.5, 36.0], nb_xy=[[200.0, 5.25]], nb_v=[[30.0, 0.0]],
                 road=TWO_LANES, v_ref=30.0, y_ref=1.75)
    r = run_closed_loop(ctrl, w, 40)
    assert all(c.status == "solved" for c in r["commands"])
    tr = r["traj"]
    assert tr[-1, 2] <= 30.0 + FEAS_TOL and tr[-1, 1] >= 0.9 - FEAS_TOL
    assert np.all(np.diff(tr[:12, 2]) < 0)  # braking back below v_max from the start


@pytest.mark.parametrize("name", NAMES)
def test_deterministic(name) -> None:
    def run():
        r = run_closed_loop(make_controller(name), ToyWorld(
            ego=[0.0, 1.75, 30.0], nb_xy=[[50.0, 1.75], [40.0, 5.25]],
            nb_v=[[12.0, 0.0], [20.0, 0.0]], road=TWO_LANES), 25)
        return r["commands"]

    a, b = run(), run()
    for ca, cb in zip(a, b, strict=True):
        assert ca.accel == cb.accel and ca.v_lat == cb.v_lat and ca.status == cb.status
        np.testing.assert_array_equal(ca.plan, cb.plan)
        assert ca.iterations == cb.iterations


def test_reset_restores_the_first_run() -> None:
    ctrl = make_controller("erpf")
    w1 = run_closed_loop(ctrl, slow_leader(), 15)["commands"]
    w2 = run_closed_loop(ctrl, slow_leader(), 15)["commands"]  # run_closed_loop resets
    for ca, cb in zip(w1, w2, strict=True):
        np.testing.assert_array_equal(ca.plan, cb.plan)


@pytest.mark.parametrize("name", NAMES)
def test_non_finite_observation_rejected_naming_the_field(name) -> None:
    nb = neighbours([[30.0, 1.75], [10.0, 5.25]], [[20.0, 0.0], [25.0, 0.0]])
    nb = Neighbours(nb.ids, nb.x, nb.y, np.array([20.0, np.inf]), nb.vy, nb.length, nb.width)
    with pytest.raises(ValueError, match=r"neighbours\.vx.*'n1'"):
        make_controller(name).step(make_obs(nb=nb))
    with pytest.raises(ValueError, match="'v' is not finite"):
        make_controller(name).step(make_obs(v=float("nan")))


@pytest.mark.parametrize("name", NAMES)
def test_diagnostics_aligned_with_neighbours(name) -> None:
    nb = neighbours([[30.0, 1.75], [10.0, 5.25], [-20.0, 5.25]],
                    [[20.0, 0.0], [25.0, 0.0], [31.0, 0.0]])
    cmd = make_controller(name).step(make_obs(nb=nb))
    d = cmd.diagnostics
    for k in ("eta", "ef", "a", "b", "ttc", "twh", "risk"):
        assert d[k].shape == (3,), k
        assert np.all(np.isfinite(d[k])), k
    assert d["sqp_passes"] >= 1 and np.isfinite(d["objective"]) and d["fallbacks"] == 0
    assert cmd.plan.shape == (31, 3) and cmd.iterations > 0 and cmd.solve_time_s > 0
    # the paper's TTC = (x_obs - x_ego) / (v_ego - v_obs) of the leader 30 m ahead
    assert d["ttc"][0] == pytest.approx(30.0 / 10.0)
    cmd0 = make_controller(name).step(make_obs(nb=Neighbours.empty()))
    assert cmd0.diagnostics["eta"].shape == (0,)


@pytest.mark.parametrize("name", ["rpf", "erpf-basic", "erpf"])
def test_sqp_matches_slsqp_on_the_nonconvex_problem(name) -> None:
    # leader 0.15 m off the lane centre: with exact symmetry (dy = 0) the lateral gradient is
    # exactly 0 and the SQP stays on that saddle, while SLSQP's rounding breaks the symmetry
    w = ToyWorld(ego=[0.0, 1.75, 30.0], nb_xy=[[50.0, 1.9], [40.0, 5.25]],
                 nb_v=[[12.0, 0.0], [20.0, 0.0]], road=TWO_LANES)
    ctrl = make_controller(name, sqp_tol=1e-6, sqp_max_passes=10)
    ctrl.reset()
    for _ in range(12):
        w.advance(ctrl.step(w.observe()), 0.1)
    prob = ctrl.prepare(w.observe())
    res = ctrl.solve(prob)
    nlp = build_nlp(ctrl, prob)
    J0 = nlp.fun(prob.U_init.reshape(-1))
    assert res.J <= J0 + 1e-9  # the line search never increases the true objective
    assert res.J == pytest.approx(ctrl.objective(res.U, prob)[0])
    ref = solve_slsqp(nlp, prob.U_init)
    assert ref["success"]
    assert (res.J - ref["J"]) / abs(ref["J"]) < 0.01  # the bench's target


def test_cbf_keeps_the_barrier_behind_a_slow_leader() -> None:
    ctrl = make_controller("cbf")
    r = run_closed_loop(ctrl, slow_leader(), 80)
    assert not r["collided"] and r["min_clearance"] > 0.3
    c = ctrl.cbf
    kappa = c.kappa
    hs = np.array([cmd.diagnostics["cbf_h"][0] for cmd in r["commands"]])
    slack = np.array([cmd.diagnostics["cbf_slack"] for cmd in r["commands"]])
    active = np.array([cmd.diagnostics["cbf_active"] for cmd in r["commands"]])
    assert active.any()  # the filter had to act: the tracking MPC alone drives into it
    ok = slack[:-1] < 1e-6
    # discrete-time barrier condition along the closed loop: h_{k+1} >= (1 - kappa) h_k
    assert np.all(hs[1:][ok] >= (1 - kappa) * hs[:-1][ok] - 1e-3)


@pytest.mark.parametrize("name", NAMES)
def test_controller_copies_and_pickles_mid_run(name) -> None:
    """A copy (or a pickled controller in another process) continues with the same plan up to
    the solver tolerances: the OSQP object (and so its internal warm start) is not copied
    but set up again, so the inexact QP may differ slightly; histories, previous plan and
    counters are copied, and the risk values must be the same."""
    import copy
    import pickle

    ctrl = make_controller(name)
    w = slow_leader()
    for _ in range(5):
        w.advance(ctrl.step(w.observe()), 0.1)
    obs = w.observe()
    twin = copy.deepcopy(ctrl)
    other = pickle.loads(pickle.dumps(ctrl))
    a, b, c = ctrl.step(obs), twin.step(obs), other.step(obs)
    for x in (b, c):
        np.testing.assert_array_equal(x.diagnostics["eta"], a.diagnostics["eta"])  # history
        # same problem (risk values included), solved to the QP tolerance
        assert x.diagnostics["objective"] == pytest.approx(a.diagnostics["objective"], rel=1e-3,
                                                           abs=1e-6)
        assert abs(x.accel - a.accel) < 0.02 and abs(x.v_lat - a.v_lat) < 0.02
        np.testing.assert_allclose(x.plan, a.plan, atol=0.05)
    np.testing.assert_array_equal(b.plan, c.plan)  # both cold OSQP: identical
    assert b.diagnostics["fallbacks"] == a.diagnostics["fallbacks"]
