"""A car, not a crab: the heading bound on the lateral speed, and the automatic emergency
brake (AEB) fallback."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ctl_helpers import make_obs, neighbours
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from oracles.toyworld import THREE_LANES, ToyWorld, run_closed_loop

from erpf_sumo.control import make_controller
from erpf_sumo.control.base import Neighbours
from erpf_sumo.control.model import reference, rollout
from erpf_sumo.control.mpc import FEAS_TOL
from erpf_sumo.control.params import MPCParams
from erpf_sumo.control.qp import CondensedQP, QPInputs, SparseQP
from erpf_sumo.control.safety import aeb_inputs, heading_bound

NAMES = ["mpc", "rpf", "cbf", "erpf-basic", "erpf"]
TAN = math.tan(MPCParams().psi_max)
DT = 0.1

# speeds with standstill and the slow end well represented
speeds = st.one_of(st.just(0.0), st.floats(0.0, 0.5), st.floats(0.0, 40.0))


def lateral_excess(plan: np.ndarray, tan_psi: float = TAN) -> float:
    """max_k |v_y,k| - tan(psi_max) min(v_k, v_{k+1}) of a plan (N+1, 3) [m/s]."""
    vy = np.diff(plan[:, 1]) / DT
    return float(np.max(np.abs(vy) - heading_bound(plan[:, 2], tan_psi)))


def test_the_heading_bound_closed_form() -> None:
    v = np.array([10.0, 9.4, 8.8, 0.0, 0.0])
    np.testing.assert_allclose(heading_bound(v, 0.2), [1.88, 1.76, 0.0, 0.0], atol=1e-12)
    assert np.all(np.isinf(heading_bound(v, math.inf)))
    # the default, 0.2 rad: above vy_max = 3 m/s from 14.8 m/s, 1 m/s at 4.9 m/s
    assert MPCParams().psi_max == 0.2
    assert 3.0 / TAN == pytest.approx(14.80, abs=0.01)
    assert 1.0 / TAN == pytest.approx(4.93, abs=0.01)


def test_the_heading_bound_straightens_before_a_stop_closed_form() -> None:
    """Speeds 3, 2, 1, 0, 0 m/s at dt = 1 s: the plan drives 2.5, 1.5, 0.5, 0 m in its
    steps, so after steps 0..3 it still drives 2.0, 0.5, 0, 0 m. Turning back at 0.2 rad
    per metre, the heading after each step may be at most 0.4 (above psi_max: 0.2 holds),
    0.1, 0 and 0 rad: |v_y| <= tan(0.2) 2, tan(0.1) 1, 0, 0 (min(v_k, v_k+1) = 2, 1, 0,
    0). No braking room beyond the horizon is left at rest (v_N = 0)."""
    v = np.array([3.0, 2.0, 1.0, 0.0, 0.0])
    np.testing.assert_allclose(
        heading_bound(v, TAN, dt=1.0, turn_curvature=0.2, brake=6.0),
        [TAN * 2.0, math.tan(0.1), 0.0, 0.0], rtol=1e-12, atol=1e-15)
    # ending at 3 m/s, braking at 6 m/s^2 still drives 0.75 m beyond the horizon:
    # the last step's heading at most 0.15 rad, the others keep psi_max
    v = np.array([6.0, 5.0, 4.0, 3.0])
    np.testing.assert_allclose(
        heading_bound(v, TAN, dt=1.0, turn_curvature=0.2, brake=6.0),
        [TAN * 5.0, TAN * 4.0, math.tan(0.15) * 3.0], rtol=1e-12)
    # more than psi_max / kappa = 1 m from any stop the bound is psi_max's, bit for bit
    v = np.linspace(12.0, 4.0, 31)
    assert np.array_equal(heading_bound(v, TAN, dt=0.1, turn_curvature=0.2, brake=6.0),
                          heading_bound(v, TAN))


def _planner(name: str, **kw):
    """The controller's RiskMPC (cbf's own: it clips every command, ``RiskMPC.finish``)."""
    ctrl = make_controller(name, **kw)
    return getattr(ctrl, "mpc", ctrl)


@settings(max_examples=60, deadline=None)
@given(v0=st.floats(0.0, 6.0), a=st.floats(-6.0, -0.5), vy=st.floats(-3.0, 3.0),
       name=st.sampled_from(NAMES))
def test_clipped_plans_can_straighten_before_they_stop(v0, a, vy, name) -> None:
    """A plan braking at ``a`` to rest with a lateral speed ``vy`` wanted throughout,
    clipped as every command is (``clip_inputs``): at every step the heading
    atan(|v_y,k| / min(v_k, v_k+1)) is at most 0.2 rad per metre times the distance the
    plan still drives after it (the trapezoids of its own speeds, then v_N^2 / (2 |a_min|)),
    so a car turning back at that curvature is aligned with the road when it stops."""
    mpc = _planner(name)
    p = mpc.params
    U = np.column_stack([np.full(p.N, a), np.full(p.N, vy)])
    Uc = mpc.clip_inputs(U, v0)
    v = v0 + p.dt * np.concatenate([[0.0], np.cumsum(Uc[:, 0])])
    vp = np.maximum(v, 0.0)
    driven = 0.5 * p.dt * (vp[:-1] + vp[1:])
    after = np.array([driven[k + 1:].sum() for k in range(p.N)]) + vp[-1] ** 2 / (-2 * p.a_min)
    vmin = np.maximum(np.minimum(v[:-1], v[1:]), 0.0)
    allowed = np.tan(np.minimum(0.2 * after, p.psi_max)) * vmin
    assert np.all(np.abs(Uc[:, 1]) <= allowed + 1e-12)
    off = _planner(name, straighten_to_stop=False).clip_inputs(U, v0)
    if abs(vy) > 0.1 and v0 > 1.0 and a < -2.0:  # a plan that stops within the horizon
        assert np.abs(off[:, 1]).sum() > np.abs(Uc[:, 1]).sum() + 1e-3


@pytest.mark.parametrize("bad", [0.0, -0.1, math.nan, math.inf])
def test_bad_psi_max_is_named(bad) -> None:
    with pytest.raises(ValueError, match="psi_max"):
        MPCParams(psi_max=bad)


def test_psi_max_of_pi_half_or_more_turns_the_bound_off() -> None:
    assert MPCParams(psi_max=0.5 * math.pi).tan_psi == math.inf
    assert MPCParams(psi_max=2.0).tan_psi == math.inf
    assert MPCParams(psi_max=0.3).tan_psi == pytest.approx(math.tan(0.3), rel=1e-15)


def _lowest_speed(v0: float, a_prev: float, da: float) -> float:
    """[m/s] the lowest speed on the way out of braking at a_prev as fast as the jerk bound
    lets the acceleration rise (da per step): below 0, no input keeps v >= 0."""
    a, v, low = a_prev, v0, v0
    while a < 0.0:
        a = min(a + da, 3.0)
        v += DT * a
        low = min(low, v)
    return low


def _risk(rng: np.random.Generator, N: int):
    M = rng.normal(size=(N, 2, 2))
    return np.einsum("kij,klj->kil", M, M) * 0.3, rng.normal(size=(N, 2)) * 2.0


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(v0=speeds, y_ref=st.sampled_from([1.75, 5.25]), vy_prev=st.floats(-2.0, 2.0),
       a_prev=st.floats(-6.0, 3.0), with_prev=st.booleans(), risk=st.booleans(),
       seed=st.integers(0, 2**16), cls=st.sampled_from([SparseQP, CondensedQP]))
def test_the_qp_solution_meets_the_heading_bound(v0, y_ref, vy_prev, a_prev, with_prev,
                                                 risk, seed, cls) -> None:
    """Random states (standstill and crawling speeds included), previous inputs within the
    heading bound at that speed, random convex risk blocks: the QP's solution moves
    sideways no faster than tan(psi_max) times its speed at each step's start and end, to
    the QP tolerance."""
    p = MPCParams(vy_max=3.0)
    s0 = np.array([0.0, 3.5, v0])
    u_prev = None
    if with_prev:
        u_prev = np.array([a_prev, np.clip(vy_prev, -TAN * v0, TAN * v0)])
    Hr, qr = _risk(np.random.default_rng(seed), p.N) if risk else (None, None)
    d = QPInputs(s0, reference(p, s0, 30.0, y_ref), u_prev, 0.9, 6.1, Hr, qr)
    r = cls(p).solve(d)
    if not r.ok:  # only where the speed cannot stay >= 0 under the jerk bound
        assert with_prev and _lowest_speed(v0, a_prev, p.da_max - p.bound_backoff) < 1e-3
        return
    S = rollout(s0, r.U, p.dt)
    assert lateral_excess(S) <= FEAS_TOL
    if v0 == 0.0:
        assert abs(r.U[0, 1]) <= FEAS_TOL  # no sideways motion from standstill


def test_the_pattern_is_fixed_and_only_bounds_change() -> None:
    """The heading rows are in the constraint matrix from the setup on; different speeds
    (0 included) change the bounds, not the matrix, and the OSQP object is kept."""
    p = MPCParams()
    for cls in (SparseQP, CondensedQP):
        qp = cls(p)
        A0 = qp._A.copy()
        s_ref = reference(p, np.array([0.0, 1.75, 20.0]), 30.0, 5.25)
        qp.solve(QPInputs(np.array([0.0, 1.75, 20.0]), s_ref, None, 0.9, 6.1))
        solver = qp.solver
        for v0 in (0.0, 0.3, 25.0):
            r = qp.solve(QPInputs(np.array([0.0, 1.75, v0]), s_ref, np.array([0.0, 0.0]),
                                  0.9, 6.1))
            assert r.ok and qp.solver is solver
            assert (qp._A != A0).nnz == 0 and qp._A.nnz == A0.nnz
    # 4 heading rows per step in the sparse QP: 273 + 4 N rows
    assert SparseQP(p).m == 273 + 4 * p.N


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    v0=speeds, y0=st.floats(1.0, 6.0), y_ref=st.sampled_from([1.75, 5.25]),
    cars=st.lists(st.tuples(st.floats(-40, 80), st.sampled_from([1.75, 5.25]),
                            st.floats(0.0, 35.0)), min_size=0, max_size=4),
    name=st.sampled_from(NAMES),
)
def test_every_controller_commands_within_the_heading_bound(v0, y0, y_ref, cars,
                                                            name) -> None:
    """Whatever path the step takes (solved, filtered, a fallback, the AEB), the command's
    lateral speed is within tan(psi_max) of the speed at the step's start and end, and so
    is every step of its plan (exactly: the inputs are clipped to it)."""
    nb = neighbours([[c[0], c[1]] for c in cars], [[c[2], 0.0] for c in cars]) if cars \
        else Neighbours.empty()
    ctrl = make_controller(name)
    obs = make_obs(v=v0, y=y0, y_ref=y_ref, nb=nb)
    for i in range(3):  # first step (no previous input) and two warm-started ones
        cmd = ctrl.step(obs)
        v1 = obs.v + DT * cmd.accel
        assert abs(cmd.v_lat) <= TAN * max(min(obs.v, v1), 0.0) + 1e-12
        assert lateral_excess(cmd.plan) <= 1e-9
        xy = np.array([[c[0] + DT * (i + 1) * c[2], c[1]] for c in cars]).reshape(-1, 2)
        nb = neighbours(xy, [[c[2], 0.0] for c in cars]) if cars else Neighbours.empty()
        obs = make_obs(x=cmd.plan[1, 0], y=cmd.plan[1, 1], v=max(cmd.plan[1, 2], 0.0),
                       y_ref=y_ref, nb=nb, t=DT * (i + 1))


def _from_rest(name: str, v_ref: float, steps: int, **kw) -> dict:
    w = ToyWorld(ego=[0.0, 1.75, 0.0], nb_xy=np.zeros((0, 2)), nb_v=np.zeros((0, 2)),
                 v_ref=v_ref, y_ref=5.25)
    return run_closed_loop(make_controller(name, **kw), w, steps)


@pytest.mark.parametrize("name", NAMES)
def test_no_sideways_motion_at_standstill(name) -> None:
    """At rest, with the lateral reference in the other lane (3.5 m away) and no speed
    wanted: the first command is straight ahead, and the ego moves sideways only as it
    rolls forward, along a path no steeper than tan(psi_max) (|dy| <= tan(psi_max) dx at
    every step), where the point mass (the bound off) slides sideways on the spot."""
    r = _from_rest(name, 0.0, 30)
    tr = r["traj"]
    assert r["commands"][0].v_lat == 0.0 and tr[1, 1] == 1.75
    assert all(c.v_lat == 0.0 for c, v in zip(r["commands"], tr[:-1, 2], strict=True)
               if v == 0.0)
    dx, dy = np.diff(tr[:, 0]), np.abs(np.diff(tr[:, 1]))
    assert np.all(dy <= TAN * dx + 1e-12)
    assert lateral_excess(tr) <= 1e-9
    crab = _from_rest(name, 0.0, 30, psi_max=2.0)["traj"]
    assert np.all(crab[:, 0] == 0.0) and crab[-1, 1] > 1.75 + 1.0  # sideways on the spot


@pytest.mark.parametrize("name", NAMES)
def test_moving_off_the_lateral_speed_grows_with_the_speed(name) -> None:
    """From standstill to 10 m/s with a lane change wanted: at every closed-loop step the
    lateral speed stays within tan(psi_max) of the speed, and after 8 s the lane change
    lags the point mass's by less than 0.2 m."""
    tr = _from_rest(name, 10.0, 80)["traj"]
    crab = _from_rest(name, 10.0, 80, psi_max=2.0)["traj"]
    assert lateral_excess(tr) <= 1e-9
    assert lateral_excess(crab) > 0.5  # the point mass breaks the bound moving off
    assert tr[1, 1] == 1.75  # the first step, from rest, is straight ahead
    assert 0.0 <= crab[-1, 1] - tr[-1, 1] < 0.2 and tr[-1, 1] > 4.5


def wall(distance: float, v0: float = 30.0) -> ToyWorld:
    """A stopped car in each of the three lanes ``distance`` ahead, the ego in the middle
    lane at ``v0``."""
    return ToyWorld(ego=[0.0, 5.25, v0], nb_xy=[[distance, 1.75], [distance, 5.25],
                                                [distance, 8.75]],
                    nb_v=np.zeros((3, 2)), road=THREE_LANES, v_ref=30.0, y_ref=5.25)


def test_the_aeb_brakes_in_lane_before_a_wall_it_cannot_stop_for() -> None:
    """Stopped cars across all lanes 60 m ahead at 30 m/s: braking at a_min = -6 m/s^2
    from the first instant takes v^2 / (2 |a_min|) = 75 m, more than the 55 m to the
    contact (bumper to bumper), so no plan keeps the clearance floor. The AEB takes
    over within the first steps, brakes at the step-change bound down to a_min in lane,
    and after the contact keeps braking to a standstill. The toy world lets the ego pass
    through the cars: at rest it overlaps none, so the latch ends there and it plans again."""
    ctrl = make_controller("erpf")
    p = ctrl.params
    assert 30.0**2 / (2 * -p.a_min) > 60.0 - 5.0
    r = run_closed_loop(ctrl, wall(60.0), 100)
    cmds, tr = r["commands"], r["traj"]
    st_ = [c.status for c in cmds]
    first = st_.index("fallback-aeb")
    assert first <= 5 and cmds[first].diagnostics["aeb"] == "floor"
    # a contact latches it until the ego is at rest (observed speed 0) with no overlap
    rest = int(np.flatnonzero(tr[:-1, 2] == 0.0)[0])  # the first observation at rest
    assert set(st_[first:rest]) == {"fallback-aeb"}
    assert "fallback-aeb" not in st_[rest:]
    assert r["collided"] and not ctrl.aeb_latched
    assert {c.diagnostics["aeb"] for c in cmds[first:rest]} == {"floor", "contact"}
    a = np.array([c.accel for c in cmds])
    # from the AEB's first step: down at da_max per step to a_min, then a_min to the stop
    moving = tr[first:rest, 2] > -p.a_min * DT
    aeb_a = a[first:rest][moving]
    expect = np.maximum(p.a_min, a[first - 1] - p.da_max * np.arange(1, aeb_a.size + 1)) \
        if first else np.full(aeb_a.size, p.a_min)
    np.testing.assert_allclose(aeb_a, np.minimum(expect, 0.0), atol=1e-12)
    assert aeb_a.min() == pytest.approx(p.a_min, abs=1e-9)
    # in lane (the middle lane, 3.5 to 7 m) all along, within the heading bound
    assert np.all(tr[:, 1] - 0.9 >= 3.5) and np.all(tr[:, 1] + 0.9 <= 7.0)
    assert lateral_excess(tr) <= 1e-9
    assert ctrl.aeb_steps == rest - first and ctrl.fallbacks >= ctrl.aeb_steps
    assert cmds[-1].diagnostics["aeb_steps"] == ctrl.aeb_steps
    ctrl.reset()
    assert not ctrl.aeb_latched and ctrl.aeb_steps == 0 and ctrl.fallbacks == 0


def test_an_avoidable_wall_is_no_emergency() -> None:
    """The same wall 120 m ahead: the erpf stops before it on its own plans."""
    ctrl = make_controller("erpf")
    r = run_closed_loop(ctrl, wall(120.0), 100)
    assert not r["collided"] and ctrl.aeb_steps == 0
    assert all(c.status == "solved" for c in r["commands"])


def test_the_stopping_floor_stops_a_strong_speed_pull_for_the_wall() -> None:
    """The wall 120 m ahead, with the speed weight q_v = 0.2 in place of 0.05: the risk
    term alone no longer brakes early enough, the floor's 2 s (60 m) see the wall too late
    and the emergency brake meets it. With ``floor_stop_decel`` the plans must also be
    able to stop from the end of the floor's horizon, and the ego stops on its own plans."""
    fast = make_controller("erpf", q_v=0.2)
    r = run_closed_loop(fast, wall(120.0), 100)
    assert r["collided"] and fast.aeb_steps > 0
    ctrl = make_controller("erpf", q_v=0.2, floor_stop_decel=4.8)
    r = run_closed_loop(ctrl, wall(120.0), 100)
    assert not r["collided"] and ctrl.aeb_steps == 0
    assert all(c.status == "solved" for c in r["commands"])


@pytest.mark.parametrize("name", ["rpf", "erpf-basic", "erpf"])
def test_side_and_rear_traffic_trigger_no_aeb(name) -> None:
    """Cars in both neighbouring lanes 1 m ahead (side gaps 3.5 - 1.8 = 1.7 m, below the
    2 m floor, as on any road of 3.5 m lanes) and a tailgater 1 m behind: no plan keeps
    the floor, but none of them is ahead in the ego's path, and braking would not help:
    the plans are solved, with no hard braking."""
    w = ToyWorld(ego=[0.0, 5.25, 25.0], nb_xy=[[1.0, 1.75], [1.0, 8.75], [-6.0, 5.25]],
                 nb_v=[[25.0, 0.0], [25.0, 0.0], [25.0, 0.0]], road=THREE_LANES,
                 v_ref=25.0, y_ref=5.25)
    ctrl = make_controller(name)
    r = run_closed_loop(ctrl, w, 10)
    assert ctrl.aeb_steps == 0
    assert all(c.status == "solved" for c in r["commands"])
    assert min(c.accel for c in r["commands"]) > -1.0


def stopping_queue(steps: int, name: str) -> tuple[list, list]:
    """Three lanes of cars 2.5 m apart at 15 m/s, ego in the middle lane, all stopping at
    once at 8 m/s^2 but the ego (from its own commands): the ego's car ahead is 2.5 m
    away, so the contact cannot be avoided at a_min = -6 m/s^2."""
    ctrl = make_controller(name)
    xs = np.arange(-3, 4) * 7.5  # 5 m cars, 2.5 m gaps
    xy = np.array([[x, y] for y in (1.75, 5.25, 8.75) for x in xs if not (x == 0 and y == 5.25)])
    v_nb = np.full(len(xy), 15.0)
    ego = np.array([0.0, 5.25, 15.0])
    overlaps, cmds = [], []
    ctrl.reset()
    for k in range(steps):
        nb = neighbours(xy, np.column_stack([v_nb, np.zeros(len(xy))]))
        obs = make_obs(x=ego[0], y=ego[1], v=ego[2], road=THREE_LANES, v_ref=15.0,
                       y_ref=5.25, nb=nb, t=DT * k)
        gx = np.abs(xy[:, 0] - ego[0]) - 5.0
        gy = np.abs(xy[:, 1] - ego[1]) - 1.8
        overlaps.append(bool(np.any((gx < 0) & (gy < 0))))
        cmd = ctrl.step(obs)
        cmds.append(cmd)
        ego = np.array([ego[0] + DT * ego[2], ego[1] + DT * cmd.v_lat,
                        max(ego[2] + DT * cmd.accel, 0.0)])
        xy[:, 0] += DT * v_nb
        v_nb = np.maximum(v_nb - 8.0 * DT, 0.0)
    return overlaps, cmds


@pytest.mark.parametrize("name", NAMES)
def test_never_accelerates_into_an_overlap_and_stops_after_a_contact(name) -> None:
    overlaps, cmds = stopping_queue(60, name)
    assert any(overlaps)
    first = overlaps.index(True)
    for ov, c in zip(overlaps, cmds, strict=True):
        if ov:
            assert c.accel <= 0.0 and c.status == "fallback-aeb"
    assert all(c.status == "fallback-aeb" and c.accel <= 0.0 for c in cmds[first:])
    assert cmds[-1].plan[0, 2] == 0.0  # stopped
    assert all(c.v_lat == 0.0 for c in cmds[first:] if c.plan[0, 2] == 0.0)


@pytest.mark.parametrize("name", NAMES)
def test_an_overlap_while_accelerating_stops_the_acceleration_at_once(name) -> None:
    """Accelerating at the step-change bound's pace, then a car's footprint overlaps the
    ego's: the next command does not accelerate (the comfort bound yields), for every
    controller."""
    ctrl = make_controller(name)
    obs = make_obs(v=15.0, v_ref=30.0)
    for k in range(5):
        cmd = ctrl.step(obs)
        obs = make_obs(x=cmd.plan[1, 0], y=cmd.plan[1, 1], v=cmd.plan[1, 2], v_ref=30.0,
                       t=DT * (k + 1))
    assert cmd.accel > 1.0
    hit = neighbours([[obs.x + 4.0, obs.y + 0.5]], [[obs.v, 0.0]])
    c = ctrl.step(make_obs(x=obs.x, y=obs.y, v=obs.v, v_ref=30.0, nb=hit, t=obs.t))
    assert c.status == "fallback-aeb" and c.diagnostics["aeb"] == "contact"
    assert c.accel == 0.0  # the first step down from a positive acceleration
    assert np.all(np.diff(c.plan[:, 2]) <= 0.0)
    assert c.diagnostics["fallbacks"] == 1 and c.diagnostics["aeb_steps"] == 1


def test_aeb_inputs_closed_form() -> None:
    """From 2 m/s, previous input (-3, 0.4), 0.5 m right of the lane centre: a ramps to -6
    at 1 per step until v would go below 0, the step reaching 0 exactly; v_y steers left
    at (centre - y) / 1 s, limited by the step change and by the heading bound."""
    U = aeb_inputs(np.array([0.0, 1.25, 2.0]), np.array([-3.0, 0.4]), 10, DT, a_min=-6.0,
                   da_max=1.0, vy_max=3.0, dvy_max=0.3, tan_psi=0.2, y_centre=1.75)
    v = 2.0 + DT * np.concatenate([[0.0], np.cumsum(U[:, 0])])
    np.testing.assert_allclose(U[:4, 0], [-4.0, -5.0, -6.0, -5.0], atol=1e-12)
    np.testing.assert_allclose(v[4:], 0.0, atol=1e-12)
    assert np.all(U[4:, 0] == 0.0)
    # v_y: wanted 0.5 m/s, allowed 0.2 min(v_k, v_{k+1}) = 0.32, 0.22, 0.10, 0, ...
    np.testing.assert_allclose(U[:4, 1], [0.32, 0.22, 0.10, 0.0], atol=1e-12)
    assert np.all(U[4:, 1] == 0.0)


def test_the_contact_latch_holds_while_the_ego_overlaps_a_car_at_rest() -> None:
    """At rest with a stopped car's footprint over the ego's front (2 m of overlap): every
    step is the contact AEB, the ego does not move, and the latch holds; once the car is
    gone (it drove off), the next step plans again."""
    ctrl = make_controller("erpf")
    w = ToyWorld(ego=[0.0, 5.25, 0.0], nb_xy=[[3.0, 5.25]], nb_v=np.zeros((1, 2)),
                 road=THREE_LANES, v_ref=30.0, y_ref=5.25)
    r = run_closed_loop(ctrl, w, 10)
    assert {c.status for c in r["commands"]} == {"fallback-aeb"}
    assert {c.diagnostics["aeb"] for c in r["commands"]} == {"contact"}
    assert np.all(r["traj"][:, :3] == r["traj"][0, :3]) and ctrl.aeb_latched
    w.nb_xy = np.array([[200.0, 5.25]])  # the car has left
    cmd = ctrl.step(w.observe())
    assert cmd.status != "fallback-aeb" and not ctrl.aeb_latched
