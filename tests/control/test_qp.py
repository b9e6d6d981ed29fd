"""The MPC's QP against closed-form solutions: H U = -g, LQR, sparse == condensed."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from ctl_helpers import BIG_ROAD, UNBOUNDED, as_overrides, inputs_of, make_obs

from erpf_sumo.control import make_controller
from erpf_sumo.control.model import condensed_cost, dynamics, reference, rollout, stacked
from erpf_sumo.control.params import MPCParams
from erpf_sumo.control.qp import CondensedQP, QPInputs, SparseQP


def test_stacked_matrices_reproduce_rollout(rng) -> None:
    N, dt = 12, 0.1
    calA, calB = stacked(N, dt)
    s0 = np.array([3.0, 1.0, 20.0])
    U = rng.normal(size=(N, 2))
    S = (calA @ s0 + calB @ U.reshape(-1)).reshape(N + 1, 3)
    np.testing.assert_allclose(S, rollout(s0, U, dt), atol=1e-12)
    A, B = dynamics(dt)
    np.testing.assert_allclose(S[1], A @ s0 + B @ U[0], atol=1e-12)


@pytest.mark.parametrize("formulation", ["sparse", "condensed"])
@pytest.mark.parametrize("rate_weights", [(0.0, 0.0), (1.0, 5.0)])
def test_unconstrained_mpc_equals_closed_form(formulation, rate_weights) -> None:
    """Without risk and (effectively) without constraints the plan solves H U = -g."""
    ctrl = make_controller("mpc", **as_overrides({**UNBOUNDED, "formulation": formulation,
                                     "r_da": rate_weights[0], "r_dvy": rate_weights[1]}))
    p = ctrl.params  # the controller's own weights (its tuned defaults included)
    obs = make_obs(v=25.0, y=1.0, v_ref=30.0, y_ref=5.25, road=BIG_ROAD)
    cmd = ctrl.step(obs)
    s0 = np.array([obs.x, obs.y, obs.v])
    H, g, _ = condensed_cost(p, s0, reference(p, s0, 30.0, 5.25), None)
    U_star = np.linalg.solve(H, -g).reshape(-1, 2)
    U = inputs_of(cmd.plan, p.dt)
    np.testing.assert_allclose(U, U_star, atol=1e-6)
    assert cmd.accel == pytest.approx(U_star[0, 0], abs=1e-6)
    assert cmd.v_lat == pytest.approx(U_star[0, 1], abs=1e-6)
    assert cmd.status == "solved"
    # the paper's objective: 1/2 U'HU + g'U + c equals the evaluated tracking cost
    H2, g2, c2 = condensed_cost(p, s0, reference(p, s0, 30.0, 5.25), None)
    u = U_star.reshape(-1)
    assert cmd.diagnostics["objective"] == pytest.approx(0.5 * u @ H2 @ u + g2 @ u + c2,
                                                         rel=1e-8)


def _lqr_gain(p: MPCParams) -> tuple[np.ndarray, np.ndarray]:
    A, B = dynamics(p.dt)
    Q = np.diag([p.q_x, p.q_y, p.q_v])
    R = np.diag([p.r_a, p.r_vy])
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    return K, P


def test_long_horizon_mpc_matches_lqr() -> None:
    """With Q_N = Q and a long horizon the first MPC input is the LQR feedback -K e0."""
    w = dict(q_x=0.2, q_y=1.0, q_v=0.5, r_a=0.5, r_vy=2.0, r_da=0.0, r_dvy=0.0, y_ramp="step")
    p = MPCParams(N=300, qN_x=0.2, qN_y=1.0, qN_v=0.5, **w, **UNBOUNDED)
    K, _ = _lqr_gain(p)
    ctrl = make_controller("mpc", N=300, qN_x=0.2, qN_y=1.0, qN_v=0.5, **w,
                           **as_overrides(UNBOUNDED))
    obs = make_obs(v=26.0, y=1.75, v_ref=30.0, y_ref=5.25, road=BIG_ROAD)
    cmd = ctrl.step(obs)
    e0 = np.array([0.0, 1.75 - 5.25, 26.0 - 30.0])
    u_lqr = -K @ e0
    np.testing.assert_allclose([cmd.accel, cmd.v_lat], u_lqr, rtol=1e-4, atol=1e-5)
    # and along the horizon: the MPC plan follows the closed-loop LQR trajectory
    U = inputs_of(cmd.plan, p.dt)
    A, B = dynamics(p.dt)
    e = e0.copy()
    for k in range(40):
        np.testing.assert_allclose(U[k], -K @ e, atol=1e-4)
        e = A @ e + B @ U[k]


def test_terminal_weight_dare_gives_lqr_exactly_on_short_horizon() -> None:
    w = dict(q_x=0.2, q_y=1.0, q_v=0.5, r_a=0.5, r_vy=2.0, r_da=0.0, r_dvy=0.0, y_ramp="step")
    p0 = MPCParams(**w, **UNBOUNDED)
    K, P = _lqr_gain(p0)
    # a diagonal Q_N cannot hold the full DARE matrix: test on the condensed QP directly
    N = 10
    p = MPCParams(N=N, **w, **UNBOUNDED)
    calA, calB = stacked(N, p.dt)
    Qbar = scipy.linalg.block_diag(*([np.diag([p.q_x, p.q_y, p.q_v])] * N + [P]))
    Rbar = np.kron(np.eye(N), np.diag([p.r_a, p.r_vy]))
    e0 = np.array([0.0, -2.0, -3.0])
    H = 2 * (calB.T @ Qbar @ calB + Rbar)
    g = 2 * calB.T @ Qbar @ (calA @ e0)
    U = np.linalg.solve(H, -g).reshape(N, 2)
    np.testing.assert_allclose(U[0], -K @ e0, atol=1e-9)


def _random_risk(rng, N):
    M = rng.normal(size=(N, 2, 2))
    return np.einsum("kij,klj->kil", M, M) * 0.3, rng.normal(size=(N, 2)) * 2.0


@pytest.mark.parametrize("with_prev", [False, True])
def test_sparse_and_condensed_give_the_same_plan(rng, with_prev) -> None:
    """Same data (risk blocks and active constraints included) -> same plan."""
    tight = dict(eps_abs=1e-8, eps_rel=1e-8, max_iter=100000, bound_backoff=0.0)
    p_s = MPCParams(formulation="sparse", **tight)
    p_c = MPCParams(formulation="condensed", **tight)
    s0 = np.array([0.0, 1.75, 28.0])
    s_ref = reference(p_s, s0, 34.0, 5.25)
    Hr, qr = _random_risk(rng, p_s.N)
    u_prev = np.array([0.4, -0.1]) if with_prev else None
    d = QPInputs(s0, s_ref, u_prev, 0.9, 6.1, Hr, qr)
    rs = SparseQP(p_s).solve(d)
    rc = CondensedQP(p_c).solve(d)
    assert rs.ok and rc.ok
    np.testing.assert_allclose(rs.U, rc.U, atol=1e-5)
    # some constraint is active, so the check is not trivially unconstrained
    S = rollout(s0, rs.U, p_s.dt)
    dU = np.abs(np.diff(rs.U, axis=0))
    active = (np.isclose(dU[:, 0], p_s.da_max, atol=1e-4).any()
              or np.isclose(dU[:, 1], p_s.dvy_max, atol=1e-4).any()
              or np.isclose(S[1:, 1], 6.1, atol=1e-4).any()
              or np.isclose(np.abs(rs.U[:, 1]), p_s.vy_max, atol=1e-4).any())
    assert active


def test_qp_set_up_once_and_pattern_fixed(rng) -> None:
    p = MPCParams()
    qp = SparseQP(p)
    s0 = np.array([0.0, 1.75, 28.0])
    s_ref = reference(p, s0, 30.0, 1.75)
    qp.solve(QPInputs(s0, s_ref, None, 0.9, 6.1))
    solver = qp.solver
    nnz = qp._P_pattern.nnz
    for _ in range(3):
        Hr, qr = _random_risk(rng, p.N)
        Hr[::2] = 0.0  # zero curvature blocks keep their explicit entries
        r = qp.solve(QPInputs(s0, s_ref, np.array([0.1, 0.0]), 0.9, 6.1, Hr, qr))
        assert r.ok
        assert qp.solver is solver
        assert qp._P_pattern.nnz == nnz


class _CountingCore:
    """The OSQP extension object, counting the P updates it is given."""

    def __init__(self, core) -> None:
        self._core, self.p_updates = core, 0

    def update_data_mat(self, **kw):
        self.p_updates += 1
        return self._core.update_data_mat(**kw)

    def __getattr__(self, name):
        return getattr(self._core, name)


@pytest.mark.parametrize("cls", [SparseQP, CondensedQP])
def test_p_is_refactorised_only_when_its_values_change(rng, cls) -> None:
    """A tracking QP has the same P on every step: OSQP gets it once, and each solve still
    equals a fresh solver's (to the solver's tolerance); a new risk curvature is set."""
    p = MPCParams(eps_abs=1e-8, eps_rel=1e-8, max_iter=100000)
    qp = cls(p)
    s0 = np.array([0.0, 1.75, 28.0])
    prev = np.array([0.1, 0.0])
    qp.solve(QPInputs(s0, reference(p, s0, 30.0, 1.75), prev, 0.9, 6.1))
    if qp._core is None:
        pytest.fail("this osqp exposes no extension object to count updates on")
    qp._core = core = _CountingCore(qp._core)
    for v_ref, y_ref in ((32.0, 1.75), (26.0, 5.25), (30.0, 3.0)):
        d = QPInputs(s0, reference(p, s0, v_ref, y_ref), prev, 0.9, 6.1)
        r, fresh = qp.solve(d), cls(p).solve(d)
        assert r.ok and fresh.ok
        np.testing.assert_allclose(r.U, fresh.U, atol=1e-5)
    assert core.p_updates == 0
    Hr, qr = _random_risk(rng, p.N)
    d = QPInputs(s0, reference(p, s0, 30.0, 1.75), prev, 0.9, 6.1, Hr, qr)
    r, fresh = qp.solve(d), cls(p).solve(d)
    assert core.p_updates == 1
    np.testing.assert_allclose(r.U, fresh.U, atol=1e-5)


@pytest.mark.parametrize("cls", [SparseQP, CondensedQP])
def test_solution_independent_of_the_road_frame_origin(rng, cls) -> None:
    """The QP is solved relative to x0: shifting x0, x_ref and the risk expansion point by
    1 km gives the same inputs (the shifted risk model q + H o is handled inside)."""
    p = MPCParams(eps_abs=1e-8, eps_rel=1e-8, max_iter=100000)
    Hr, qr = _random_risk(rng, p.N)
    out = []
    for x0 in (0.0, 1000.0):
        s0 = np.array([x0, 1.75, 28.0])
        s_ref = reference(p, s0, 30.0, 5.25)
        # the same quadratic risk model written around the shifted positions
        o = np.array([x0, 0.0])
        q_shift = qr - np.einsum("kij,j->ki", Hr, o)
        out.append(cls(p).solve(QPInputs(s0, s_ref, None, 0.9, 6.1, Hr, q_shift)).U)
    np.testing.assert_allclose(out[0], out[1], atol=1e-6)


def test_fast_cost_paths_equal_the_reference_formulas(rng) -> None:
    """The controller's vectorised rollout/tracking equal the plain model functions."""
    from erpf_sumo.control.model import rollout_batch, tracking_cost, tracking_cost_batch
    from erpf_sumo.control.mpc import StepProblem

    ctrl = make_controller("erpf")
    p = ctrl.params
    s0 = np.array([12.0, 2.0, 27.0])
    U = rng.normal(size=(5, p.N, 2))
    s_ref = reference(p, s0, 30.0, 5.25)
    for u_prev in (None, np.array([0.3, -0.2])):
        prob = StepProblem(s0, s_ref, u_prev, 0.9, 6.1, np.zeros((p.N + 1, 0, 2)), None,
                           U[0])
        S = ctrl.rollout_many(s0, U)
        np.testing.assert_allclose(S, rollout_batch(s0, U, p.dt), atol=1e-9)
        np.testing.assert_allclose(ctrl.rollout(s0, U[0]), rollout(s0, U[0], p.dt), atol=1e-9)
        np.testing.assert_allclose(ctrl.tracking_many(S, U, prob),
                                   tracking_cost_batch(p, S, U, s_ref, u_prev), rtol=1e-12)
        assert ctrl.tracking(S[0], U[0], prob) == pytest.approx(
            tracking_cost(p, S[0], U[0], s_ref, u_prev), rel=1e-12)


def test_a_solve_ctrl_c_stopped_raises_keyboard_interrupt() -> None:
    """OSQP takes SIGINT for itself during a solve and returns the status OSQP_SIGINT; the
    QP raises KeyboardInterrupt then, rather than report a failed QP to fall back from."""
    import osqp

    class Stopped:
        status_val = int(osqp.SolverStatus.OSQP_SIGINT)

    class Solved:
        status_val = int(osqp.SolverStatus.OSQP_SOLVED)

    class Failed:
        status_val = int(osqp.SolverStatus.OSQP_MAX_ITER_REACHED)

    from erpf_sumo.control.qp import solved

    assert solved(Solved()) is True and solved(Failed()) is False
    with pytest.raises(KeyboardInterrupt):
        solved(Stopped())
