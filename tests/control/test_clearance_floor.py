"""The clearance floor: plan_clearance, the lane-centre prediction, and the controller's use."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from ctl_helpers import make_obs, neighbours
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from oracles.toyworld import TWO_LANES, ToyWorld, run_closed_loop

from erpf_sumo.control import make_controller
from erpf_sumo.control.params import MPCParams
from erpf_sumo.control.predict import ConstantVelocity, stop_at_lane_centre
from erpf_sumo.control.safety import (
    clearance_sq,
    lateral_span,
    max_turned_extents,
    neighbour_extents,
    plan_clearance,
    plan_heading_tan,
    turned_clearance_sq,
    turned_extents,
)

HALF = np.array([[5.0, 2.0]])  # two 5 m x 2 m cars: half-sums of the sizes


def one(ego, nb) -> float:
    return float(plan_clearance(np.array([ego], float), np.array([[nb]], float), HALF))


def test_plan_clearance_closed_form() -> None:
    assert one((0, 0), (12, 0)) == pytest.approx(7.0)  # same lane: the bumper gap
    assert one((0, 0), (2, 3.5)) == pytest.approx(1.5)  # alongside: the side gap
    assert one((0, 0), (-8, -4)) == pytest.approx(np.hypot(3.0, 2.0))  # corner to corner
    assert one((0, 0), (1, 0.5)) == 0.0  # overlap


def test_plan_clearance_batches_and_no_neighbour() -> None:
    # 2 plans x 3 steps against 2 neighbours: the minimum over steps and neighbours
    plans = np.array([[[0, 0], [1, 0], [2, 0]], [[0, 0], [0, 0], [0, 0]]], float)
    pred = np.array([[[10, 0], [0, 4]], [[10, 0], [0, 4]], [[10, 0], [0, 4]]], float)
    half = np.array([[5.0, 2.0], [5.0, 2.0]])
    np.testing.assert_allclose(plan_clearance(plans, pred, half), [2.0, 2.0])
    pred[:, 1, 1] = 40.0  # the second neighbour far away
    np.testing.assert_allclose(plan_clearance(plans, pred, half), [3.0, 5.0])
    assert plan_clearance(plans, np.zeros((3, 0, 2)), half[:0]).tolist() == [np.inf] * 2


CENTRES = np.array([5.25, 1.75, 8.75])  # any order


@pytest.mark.parametrize(("y", "vy", "stop"), [
    (6.68, -1.0, 5.25),  # the end of a lane change into lane 1: stops at its centre
    (5.25, -0.5, 1.75),  # on a centre, moving: a whole lane change at most
    (4.60, -0.3, 1.75),  # drifting away from its centre: the next one
    (3.00, 1.0, 5.25),  # nearest centre 1.75 behind it: the next one up
    (1.50, -0.5, None),  # below the outermost centre: unchanged
    (9.00, 0.5, None),  # above it: unchanged
    (5.00, 0.0, None),  # no lateral motion: unchanged
])
def test_stop_at_lane_centre(y: float, vy: float, stop: float | None) -> None:
    nb = neighbours([[30.0, y]], [[20.0, vy]])
    pred = ConstantVelocity().predict(nb, 30, 0.1)
    before = pred.copy()
    out = stop_at_lane_centre(pred, nb.y, nb.vy, CENTRES)
    np.testing.assert_array_equal(pred, before)  # the input is not modified
    np.testing.assert_array_equal(out[:, :, 0], pred[:, :, 0])  # x untouched
    if stop is None:
        np.testing.assert_array_equal(out, pred)
        return
    expect = np.minimum(pred[:, 0, 1], stop) if vy > 0 else np.maximum(pred[:, 0, 1], stop)
    np.testing.assert_allclose(out[:, 0, 1], expect)
    if (pred[-1, 0, 1] - stop) * vy > 0:  # constant velocity runs past the centre in 3 s
        assert out[-1, 0, 1] == pytest.approx(stop)


def drifted_neighbour() -> ToyWorld:
    """Ego 28 m/s at the right road edge (y = 0.9) behind a 19 m/s car that has drifted to
    y = 4.6 in the left lane: passing it leaves 4.6 - 0.9 - 1.8 = 1.9 m of side gap."""
    return ToyWorld(ego=[0.0, 0.9, 28.0], nb_xy=[[25.0, 4.6]], nb_v=[[19.0, 0.0]],
                    road=TWO_LANES, v_ref=30.0, y_ref=1.75)


def euclidean_clearance(traj: np.ndarray) -> np.ndarray:
    """The footprint clearance along a toy run (the neighbour drives at constant velocity)."""
    t = 0.1 * np.arange(traj.shape[0])
    nb = np.column_stack([25.0 + 19.0 * t, np.full_like(t, 4.6)])[:, None, :]
    half = np.array([[5.0, 1.8]])  # the toy cars are 1.8 m wide
    return np.array([plan_clearance(traj[k : k + 1, :2], nb[k : k + 1], half)
                     for k in range(traj.shape[0])])


def test_floor_keeps_two_metres_where_the_soft_field_passes_at_1_9() -> None:
    off = run_closed_loop(make_controller("erpf", clearance_floor=0.0), drifted_neighbour(), 100)
    on = run_closed_loop(make_controller("erpf"), drifted_neighbour(), 100)
    c_off, c_on = euclidean_clearance(off["traj"]), euclidean_clearance(on["traj"])
    # without the floor the ego passes on the right, at the 1.9 m the road edge allows
    assert off["traj"][-1, 0] > 25.0 + 19.0 * 10.0 + 10.0
    assert c_off.min() == pytest.approx(1.9, abs=0.02)
    # with it (2 m, the default) it stays behind and never comes below 2 m
    assert on["traj"][-1, 0] < 25.0 + 19.0 * 10.0
    assert c_on.min() >= 2.0 - 1e-3
    assert on["traj"][-1, 2] == pytest.approx(19.0, abs=0.5)  # following at its speed
    assert all(c.status == "solved" for c in on["commands"])


def test_plans_keep_the_floor_when_the_start_does() -> None:
    """Every returned plan of that run keeps the floor on its first 2 s (to the 1 mm to
    which the multi-start compares shortfalls)."""
    ctrl = make_controller("erpf")
    world = drifted_neighbour()
    for _ in range(60):
        obs = world.observe()
        cmd = ctrl.step(obs)
        prob = ctrl.last_problem
        assert float(ctrl.shortfall(cmd.plan, prob)) <= 1e-3
        world.advance(cmd, 0.1)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    v0=st.floats(10.0, 35.0), y0=st.floats(1.0, 6.0), y_ref=st.sampled_from([1.75, 5.25]),
    cars=st.lists(st.tuples(st.floats(-30, 60), st.floats(1.0, 6.0), st.floats(5.0, 35.0),
                            st.floats(-1.0, 1.0)), min_size=1, max_size=4),
)
def test_the_sqp_never_deepens_the_shortfall_of_a_feasible_start(v0, y0, y_ref, cars) -> None:
    nb = neighbours([[c[0], c[1]] for c in cars], [[c[2], c[3]] for c in cars])
    ctrl = make_controller("erpf")
    obs = make_obs(v=v0, y=y0, y_ref=y_ref, nb=nb)
    for i in range(3):  # first step (no u_prev) and two warm-started ones
        prob = ctrl.prepare(obs)
        U0 = prob.U_init
        S0 = ctrl.rollout(prob.s0, U0)
        start = float(ctrl.shortfall(S0, prob))
        res = ctrl.solve(prob)
        if res.ok and ctrl.feasible(U0, S0, prob):
            got = float(ctrl.shortfall(ctrl.rollout(prob.s0, res.U), prob))
            assert got <= start + 1e-9
        cmd = ctrl.finish(obs, prob, res, 0.0)
        nb = neighbours([[c[0] + 0.1 * (i + 1) * c[2], c[1] + 0.1 * (i + 1) * c[3]]
                         for c in cars], [[c[2], c[3]] for c in cars])
        obs = make_obs(x=cmd.plan[1, 0], y=cmd.plan[1, 1], v=cmd.plan[1, 2], y_ref=y_ref,
                       nb=nb, t=0.1 * (i + 1))


def test_braking_candidates_meet_the_step_change_bound_after_accelerating() -> None:
    ctrl = make_controller("erpf")
    p = ctrl.params
    world = ToyWorld(ego=[0.0, 1.75, 20.0], nb_xy=[[150.0, 1.75]], nb_v=[[30.0, 0.0]],
                     road=TWO_LANES, v_ref=30.0, y_ref=1.75)
    run_closed_loop(ctrl, world, 10)  # free road: accelerating towards v_ref
    obs = world.observe()
    prob = ctrl.prepare(obs)
    assert prob.u_prev[0] > p.da_max  # a step to a <= 0 would break the bound
    cand = ctrl.candidates(prob, obs.road.lane_centres)
    a = cand[:, :, 0]
    assert np.all(np.abs(a[:, 0] - prob.u_prev[0]) <= p.da_max + 1e-12)
    assert np.all(np.abs(np.diff(a, axis=1)) <= p.da_max + 1e-12)
    assert a[:, -1].min() == pytest.approx(p.a_min)  # the hard ramp still reaches a_min


def test_floor_off_changes_nothing_without_neighbours_in_range() -> None:
    obs = make_obs(nb=neighbours([[80.0, 5.25]], [[30.0, 0.0]]))
    on, off = make_controller("erpf"), make_controller("erpf", clearance_floor=0.0)
    np.testing.assert_allclose(on.step(obs).plan, off.step(obs).plan, atol=1e-12)


@pytest.mark.parametrize("name", ["clearance_floor", "clearance_floor_horizon"])
def test_negative_floor_settings_are_named(name: str) -> None:
    with pytest.raises(ValueError, match=name):
        MPCParams(**{name: -1.0})


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-1.0, 9.0), st.sampled_from([0.0, 0.0, -1.3, 0.7, 2.0])),
                min_size=1, max_size=6))
def test_stop_at_lane_centre_treats_each_neighbour_alone(cars) -> None:
    # neighbours without lateral speed keep their prediction; the others are stopped as if
    # each were the only one
    nb = neighbours([[10.0 * i, c[0]] for i, c in enumerate(cars)],
                    [[20.0, c[1]] for c in cars])
    pred = ConstantVelocity().predict(nb, 30, 0.1)
    out = stop_at_lane_centre(pred, nb.y, nb.vy, CENTRES)
    for i in range(len(cars)):
        one = stop_at_lane_centre(pred[:, i : i + 1], nb.y[i : i + 1], nb.vy[i : i + 1],
                                  CENTRES)
        np.testing.assert_array_equal(out[:, i : i + 1], one)
        if cars[i][1] == 0.0:
            np.testing.assert_array_equal(out[:, i], pred[:, i])


def test_clearance_to_each_neighbour_and_the_shortfalls_agree() -> None:
    rng = np.random.default_rng(3)
    plans = rng.uniform(-5, 5, (4, 7, 2))
    pred = rng.uniform(-5, 5, (7, 3, 2))
    half = np.array([[2.5, 0.9], [3.0, 1.0], [2.0, 0.8]])
    each = np.sqrt(clearance_sq(plans, pred, half).min(axis=-2))  # what the floor takes
    assert each.shape == (4, 3)
    np.testing.assert_array_equal(each.min(axis=-1), plan_clearance(plans, pred, half))
    # by hand for plan 0 and neighbour 1
    g = np.maximum(np.abs(pred[:, 1] - plans[0]) - half[1], 0.0)
    assert each[0, 1] == pytest.approx(np.hypot(g[:, 0], g[:, 1]).min(), abs=1e-12)
    # the controller's pair from one evaluation equals the two separate ones
    ctrl = make_controller("erpf")
    nb = neighbours([[20.0, 1.75], [8.0, 5.25], [-10.0, 1.75]], [[25.0, 0.0]] * 3)
    prob = ctrl.prepare(make_obs(nb=nb))
    S = ctrl.rollout_many(prob.s0, ctrl.candidates(prob, np.array([1.75, 5.25])))
    short, front = ctrl.shortfalls(S, prob)
    np.testing.assert_array_equal(short, ctrl.shortfall(S, prob))
    k = ctrl._floor_k  # the front shortfall by hand: the floor against the front only
    ref = np.maximum(ctrl.params.clearance_floor - plan_clearance(
        S[..., 1 : k + 1, :2], prob.pred_floor[1 : k + 1][:, prob.front],
        prob.half[prob.front]), 0.0)
    np.testing.assert_array_equal(front, ref)
    assert prob.front.tolist() == [0] and short.max() > 0.0


def test_plan_heading_tan_closed_form() -> None:
    """The plan's heading, signed, within the heading bound; where larger, what is left of
    the heading now after turning back per metre driven."""
    tan_max = np.tan(0.2)
    # 1 m/step along, 0.1 m/step across: the plan's heading atan(0.1); to the right, -0.1
    S = np.array([[0.0, 0.0, 10.0], [1.0, 0.1, 10.0], [2.0, 0.2, 10.0]])
    np.testing.assert_allclose(plan_heading_tan(S, 2, tan_max), [0.1, 0.1], atol=1e-12)
    S[:, 1] *= -1.0
    np.testing.assert_allclose(plan_heading_tan(S, 2, tan_max), [-0.1, -0.1], atol=1e-12)
    # 0.5 m/step across is beyond the heading bound: psi_max
    S[:, 1] = [0.0, 0.5, 1.0]
    np.testing.assert_allclose(plan_heading_tan(S, 2, tan_max), [tan_max] * 2, atol=1e-12)
    # straight ahead at 0.1 m/step with a heading of -0.15 rad now: it turns back by
    # 0.2 rad/m x 0.1 m per step, -0.13 then -0.11 rad
    S = np.array([[0.0, 0.0, 1.0], [0.1, 0.0, 1.0], [0.2, 0.0, 1.0]])
    np.testing.assert_allclose(plan_heading_tan(S, 2, tan_max, -0.15, 0.2),
                               np.tan([-0.13, -0.11]), atol=1e-12)
    np.testing.assert_allclose(plan_heading_tan(S, 2, tan_max), 0.0, atol=1e-15)


def test_turned_clearance_is_the_runners_clearance() -> None:
    """Batched over plans, steps and neighbours, the floor's turned-rectangle clearance is
    the one the runner measures (:func:`erpf_sumo.sim.geometry.clearance_and_overlap`),
    overlaps (0) included."""
    from erpf_sumo.sim.geometry import clearance_and_overlap

    rng = np.random.default_rng(5)
    C, K, M = 4, 6, 5
    plan = rng.uniform(-6.0, 6.0, (C, K, 2))
    tan_e = rng.uniform(-0.3, 0.3, (C, K))
    pred = rng.uniform(-9.0, 9.0, (K, M, 2))
    tan_n = rng.uniform(-0.4, 0.4, (K, M))
    length, width = rng.uniform(3.0, 12.0, M), rng.uniform(1.5, 2.6, M)
    got = np.sqrt(turned_clearance_sq(plan, tan_e, pred, tan_n, (4.8, 1.9), length, width))
    assert got.shape == (C, K, M)
    overlaps = 0
    for c in range(C):
        for k in range(K):
            ref, over = clearance_and_overlap(
                (plan[c, k, 0], plan[c, k, 1], np.arctan(tan_e[c, k]), 4.8, 1.9),
                pred[k, :, 0], pred[k, :, 1], np.arctan(tan_n[k]), length, width)
            np.testing.assert_allclose(got[c, k], ref, atol=1e-12)
            overlaps += int(over.sum())
    assert 0 < overlaps < C * K * M
    # with the aligned footprints: the nearer of the two; below a cutoff only the pairs
    # whose aligned clearance is below cutoff + reach are measured, the same values there,
    # and at least the cutoff elsewhere
    half = 0.5 * np.column_stack([4.8 + length, 1.9 + width])
    g = np.maximum(np.abs(pred[None] - plan[:, :, None]) - half, 0.0)  # (C, K, M, 2)
    aligned = np.hypot(g[..., 0], g[..., 1])
    ref = np.minimum(got, aligned)
    both = np.sqrt(turned_clearance_sq(plan, tan_e, pred, tan_n, (4.8, 1.9), length, width,
                                       aligned_half=half))
    np.testing.assert_allclose(both, ref, atol=1e-12)
    assert (aligned < got).any() and (got < aligned).any()
    # the turned ego reaches at most this much further than the aligned one; turned
    # neighbours (tan_n) reach further too, so the aligned half-sums hold their boxes
    reach = float(np.hypot(*max_turned_extents(0.3, 4.8, 1.9)))
    box = half + turned_extents(np.abs(tan_n), length, width)  # (K, M, 2)
    g = np.maximum(np.abs(pred[None] - plan[:, :, None]) - box, 0.0)
    ref = np.minimum(got, np.hypot(g[..., 0], g[..., 1]))
    cut = np.sqrt(turned_clearance_sq(plan, tan_e, pred, tan_n, (4.8, 1.9), length,
                                      width, aligned_half=box, cutoff=2.0, reach=reach))
    below = ref < 2.0
    assert 0 < below.sum() < below.size
    np.testing.assert_allclose(cut[below], ref[below], atol=1e-12)
    assert np.all(cut[~below] >= 2.0 - 1e-12)


def test_max_turned_extents_closed_form() -> None:
    """Within 0.2 rad a 5 x 2 m box grows most at 0.2 rad; allowed any heading, its half
    length grows to the half diagonal, at atan(W / L), and its half width to it as well."""
    np.testing.assert_allclose(max_turned_extents(np.tan(0.2), 5.0, 2.0),
                               turned_extents(np.array([np.tan(0.2)]), 5.0, 2.0)[0], atol=1e-12)
    half_diag = 0.5 * np.hypot(5.0, 2.0)
    np.testing.assert_allclose(max_turned_extents(1e9, 5.0, 2.0),
                               [half_diag - 2.5, half_diag - 1.0], atol=1e-9)
    np.testing.assert_allclose(max_turned_extents(0.0, 5.0, 2.0), 0.0, atol=1e-15)


def standing_shortfalls(obs, flag: str) -> dict[bool, float]:
    """erpf's shortfall of the standing plan (zero inputs) from ``obs``, with the bool
    parameter ``flag`` on and off."""
    short = {}
    for on in (True, False):
        c = make_controller("erpf", **{flag: on})
        prob = c.prepare(obs)
        short[on] = float(c.shortfall(c.rollout(prob.s0, np.zeros((c.params.N, 2))), prob))
    return short


def test_the_floor_sees_the_corner_a_heading_swings_out() -> None:
    """Stopped at 0.15 rad beside a car passing 1.5 m away: road-aligned, the shortfall is
    the floor's 2 m minus the 1.5 m side gap; turned, the footprint reaches 0.40 m
    further across."""
    nb = neighbours([[-3.0, 1.75]], [[6.0, 0.0]])
    obs = replace(make_obs(x=0.0, y=5.25, v=0.0, v_ref=0.0, y_ref=5.25, nb=nb), ego_psi=0.15)
    short = standing_shortfalls(obs, "floor_heading")
    assert short[False] == pytest.approx(2.0 - (3.5 - 1.8), abs=1e-9)
    grow_y = 0.5 * (1.8 * (np.cos(0.15) - 1.0) + 5.0 * np.sin(0.15))
    assert short[True] == pytest.approx(short[False] + grow_y, abs=1e-9)


def test_a_corner_that_swings_away_leaves_the_aligned_floor() -> None:
    """Stopped at 0.15 rad (turned left) with a car standing behind on the left: the rear
    left corner swings away from it, so the turned rectangles are further apart than the
    road-aligned footprints, and the floor keeps the nearer, the aligned one (the plant's
    heading may lag the plan's). The nearest points are the ego's rear left corner and the
    car's front right one."""
    nb = neighbours([[-6.0, 8.0]], [[0.0, 0.0]])
    obs = replace(make_obs(x=0.0, y=5.25, v=0.0, v_ref=0.0, y_ref=5.25, nb=nb), ego_psi=0.15)
    short = standing_shortfalls(obs, "floor_heading")
    L, W = float(nb.length[0]), float(nb.width[0])
    nb_corner = np.array([-6.0 + 0.5 * L, 8.0 - 0.5 * W])
    c, s = np.cos(0.15), np.sin(0.15)
    rear_left = np.array([-2.5 * c - 0.9 * s, 5.25 - 2.5 * s + 0.9 * c])
    aligned = np.array([-2.5, 5.25 + 0.9])
    assert short[False] == pytest.approx(2.0 - np.hypot(*(nb_corner - aligned)), abs=1e-9)
    assert short[True] == short[False]
    turned = turned_clearance_sq(np.array([[0.0, 5.25]]), np.array([np.tan(0.15)]),
                                 np.array([[[-6.0, 8.0]]]), np.zeros((1, 1)), (5.0, 1.8),
                                 np.array([L]), np.array([W]))
    assert np.sqrt(turned[0, 0]) == pytest.approx(np.hypot(*(nb_corner - rear_left)), abs=1e-9)
    assert np.sqrt(turned[0, 0]) > 2.0 - short[False] + 0.15


def test_neighbour_extents_closed_form() -> None:
    """A 4.6 x 1.8 m car predicted 1 m/step along and 0.1 m/step across for two steps, then
    stopped at its lane centre: turned by atan(0.1) on those steps, aligned after; a car
    that does not move forward counts as aligned."""
    def grow(psi: float) -> list[float]:
        c, s = np.cos(psi), np.sin(psi)
        return [0.5 * (4.6 * (c - 1.0) + 1.8 * s), 0.5 * (1.8 * (c - 1.0) + 4.6 * s)]

    pred = np.zeros((5, 2, 2))
    pred[:, 0, 0] = [0.0, 1.0, 2.0, 3.0, 4.0]
    pred[:, 0, 1] = [5.0, 5.1, 5.2, 5.2, 5.2]
    pred[:, 1, 1] = [1.0, 1.2, 1.4, 1.6, 1.8]  # sideways on the spot
    ext = neighbour_extents(pred, 4, np.array([4.6, 4.6]), np.array([1.8, 1.8]))
    assert ext.shape == (4, 2, 2)
    np.testing.assert_allclose(ext[:, 0], [grow(np.arctan(0.1))] * 2 + [[0.0, 0.0]] * 2,
                               atol=1e-12)
    np.testing.assert_allclose(ext[:, 1], 0.0, atol=1e-15)
    pred[:, :, 1] = 5.0  # nobody moves across the road: no extents at all
    assert neighbour_extents(pred, 4, np.array([4.6, 4.6]), np.array([1.8, 1.8])) is None


def test_the_floor_sees_a_neighbour_turned_to_its_lane_change() -> None:
    """Stopped beside a car passing at 10 m/s that drifts towards its lane centre at
    0.3 m/s (heading atan(0.03)), 1.67 m from the ego's side now: with the neighbours
    turned (the default) the shortfall grows by exactly its turned box's extra half width,
    0.5 (W (cos psi - 1) + L sin psi); the floor measures it from where it is now (its
    lateral span, the default), not from the lane centre it reaches after one step."""
    nb = neighbours([[0.0, 8.72]], [[10.0, 0.3]])
    obs = make_obs(x=0.0, y=5.25, v=0.0, v_ref=0.0, y_ref=5.25, nb=nb)
    short = standing_shortfalls(obs, "floor_nb_heading")
    psi = np.arctan(0.03)
    L, W = float(nb.length[0]), float(nb.width[0])
    grow_y = 0.5 * (W * (np.cos(psi) - 1.0) + L * np.sin(psi))
    half_y = 0.5 * (obs.ego_width + W)
    assert short[False] == pytest.approx(2.0 - (8.72 - 5.25 - half_y), abs=1e-9)
    assert short[True] == pytest.approx(short[False] + grow_y, abs=1e-9)


def test_lateral_span_closed_form() -> None:
    """Each box covers the neighbour's lateral positions from its observed y to the
    predicted one: centre at the middle, half width grown by half the span; a neighbour
    that keeps its y keeps its box, and nobody moving returns the inputs."""
    pred = np.zeros((4, 2, 2))
    pred[:, 0, 1] = [8.3, 8.36, 8.42, 8.42]  # drifting up, stopped at 8.42 from step 2
    pred[:, 1, 1] = 1.75
    half = np.array([[4.8, 1.9], [4.8, 1.9]])
    out, grown = lateral_span(pred, half, np.array([8.3, 1.75]), 3)
    np.testing.assert_allclose(out[1:, 0, 1], [8.33, 8.36, 8.36], atol=1e-12)
    np.testing.assert_allclose(grown[:, 0, 1], 1.9 + np.array([0.03, 0.06, 0.06]), atol=1e-12)
    np.testing.assert_array_equal(out[:, 1], pred[:, 1])
    np.testing.assert_array_equal(grown[:, 1], np.tile(half[1], (3, 1)))
    assert out[0, 0, 1] == 8.3 and grown.shape == (3, 2, 2)
    still = np.zeros((4, 1, 2))
    one_half = half[:1]
    same, h = lateral_span(still, one_half, np.zeros(1), 3)
    assert same is still and h is one_half


def test_the_floor_keeps_a_car_leaving_lane_where_it_is_now() -> None:
    """Stopped beside a car passing at 10 m/s that moves away at 0.3 m/s towards its lane
    centre: its prediction is 0.03 m further off after one step, but it may ease into its
    lane more slowly (or turn back), so with the span (the default) the floor measures it
    from where it is now, 0.03 m nearer."""
    nb = neighbours([[0.0, 8.4]], [[10.0, 0.3]])
    obs = make_obs(x=0.0, y=5.25, v=0.0, v_ref=0.0, y_ref=5.25, nb=nb)
    short = standing_shortfalls(obs, "floor_lateral_span")
    assert short[True] > 0.0
    assert short[True] == pytest.approx(short[False] + 0.3 * 0.1, abs=1e-9)


def test_stop_shortfall_closed_form() -> None:
    """A car stopped 100 m ahead in the ego's lane, one in the next lane and one behind:
    the stopping term is the floor less (gap - v^2 / (2 b)) at the end of the floor's
    horizon, against the car in the path only, 0 when the plan can stop in time; with
    the term off, the shortfall is the floor's alone."""
    b = 4.0
    ctrl = make_controller("erpf", floor_stop_decel=b)
    nb = neighbours([[100.0, 1.75], [60.0, 5.25], [-30.0, 1.75]],
                    [[0.0, 0.0], [30.0, 0.0], [30.0, 0.0]])
    prob = ctrl.prepare(make_obs(nb=nb))
    k, floor = ctrl._floor_k, ctrl.params.clearance_floor
    assert k == 20
    S = np.zeros((3, ctrl.params.N + 1, 3))
    S[:, k] = [[60.0, 1.75, 30.0],  # cruising: far short of stopping
               [48.0, 1.75, 18.0],  # braking hard: gap 47, needs 40.5
               [60.0, 5.25, 30.0]]  # in the next lane: nobody slower ahead in its path
    got = ctrl.stop_shortfall(S, prob)
    half_x = 5.0  # half the two cars' lengths
    assert got[0] == pytest.approx(floor - (100.0 - 60.0 - half_x - 30.0**2 / (2 * b)),
                                   abs=1e-9)
    assert got[0] == pytest.approx(79.5, abs=1e-9)
    assert got[1] == 0.0 and got[2] == 0.0
    # one step short of stopping in time: the shortfall is what is missing
    S[1, k] = [48.0, 1.75, 19.0]
    assert ctrl.stop_shortfall(S, prob)[1] == pytest.approx(
        floor - (47.0 - 19.0**2 / 8.0), abs=1e-9)
    # it adds to the floor's own shortfall, never lowers it; off, the floor's alone
    R = ctrl.rollout_many(prob.s0, np.zeros((2, ctrl.params.N, 2)))
    off = make_controller("erpf")
    prob0 = off.prepare(make_obs(nb=nb))
    np.testing.assert_array_equal(
        ctrl.shortfall(R, prob), np.maximum(off.shortfall(R, prob0), ctrl.stop_shortfall(R, prob)))
    short, front = ctrl.shortfalls(R, prob)
    np.testing.assert_array_equal(short, ctrl.shortfall(R, prob))
    assert np.all(front >= ctrl.stop_shortfall(R, prob))
