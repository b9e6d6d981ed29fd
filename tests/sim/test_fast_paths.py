"""The one-point and few-vehicle forms of the road frame, the footprint geometry and the
coupling's per-step road queries give the same numbers as the array forms, bit for bit.

The fast forms do the array forms' floating-point operations in the same order (cosines and
sines through numpy in both), so the comparisons are exact: ``assert_array_equal``, which
also holds NaN where the array form gives NaN.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from erpf_sumo.control.base import RoadAhead
from erpf_sumo.scenarios import nets_dir
from erpf_sumo.sim import geometry
from erpf_sumo.sim.coupling import EgoCoupling
from erpf_sumo.sim.frame import RouteFrame, _interp1, _wrap, _wrap1

ROUTES = {
    "roads_curve250": (("in", "arc", "out"), 1, 0.0),
    "roads_chain": (("e0", "e1", "e2"), 0, 0.0),
    "roads_merge": (("up", "acc", "down"), 0, 25.0),
    "roads_lanedrop": (("e0", "e1"), 0, 0.0),
    "road3": (("hw",), 0, 100.0),
}


@pytest.fixture(scope="module")
def frames() -> dict[str, RouteFrame]:
    return {name: RouteFrame.from_net(nets_dir() / f"{name}.net.xml", route, start_lane=lane,
                                      x_origin=x0)
            for name, (route, lane, x0) in ROUTES.items()}


def _stations(f: RouteFrame, rng: np.random.Generator, n: int = 300) -> list[float]:
    """s [m] over the frame and 60 m beyond both ends, its vertices and lane-table knots
    exactly, and the ends themselves."""
    span = f.s_max - f.s_min
    s = rng.uniform(f.s_min - 60.0, f.s_max + 60.0, n)
    knots = np.asarray(f._sk) - f.x_origin
    table = f.lanes().s
    picks = np.concatenate([knots[rng.integers(0, len(knots), 20)],
                            table[rng.integers(0, len(table), 20)]])
    return [*s.tolist(), *picks.tolist(), f.s_min, f.s_max, f.s_min - 1e-9,
            f.s_max + 1e-9, f.s_min + 0.5 * span]


def _offsets(f: RouteFrame, rng: np.random.Generator, n: int) -> list[float]:
    """d [m] across the road and up to 8 m off it on either side."""
    tab = f.lanes()
    lo, hi = float(np.nanmin(tab.y_min)), float(np.nanmax(tab.y_max))
    return rng.uniform(lo - 8.0, hi + 8.0, n).tolist()


@pytest.mark.parametrize("name", list(ROUTES))
def test_one_point_mappings_equal_the_array_forms(frames: dict[str, RouteFrame],
                                                  name: str) -> None:
    f = frames[name]
    rng = np.random.default_rng(7)
    s = _stations(f, rng)
    d = _offsets(f, rng, len(s))
    psi = rng.uniform(-0.6, 0.6, len(s)).tolist()
    length = rng.uniform(3.0, 18.0, len(s)).tolist()
    sa, da, pa, la = (np.array(v) for v in (s, d, psi, length))

    xy = np.array([f.xy1(a, b) for a, b in zip(s, d, strict=True)])
    np.testing.assert_array_equal(xy, np.stack(f.to_xy(sa, da), axis=1))
    np.testing.assert_array_equal([f.tangent1(a) for a in s], f.tangent_angle(sa))
    pose = np.array([f.pose_to_sumo1(*v) for v in zip(s, d, psi, length, strict=True)])
    np.testing.assert_array_equal(pose, np.stack(f.pose_to_sumo(sa, da, pa, la), axis=1))
    np.testing.assert_array_equal([f.lane_index1(a, b) for a, b in zip(s, d, strict=True)],
                                  f.lane_index(sa, da))
    tab = f.lanes()
    np.testing.assert_array_equal([tab.row(a) for a in s], tab.at(sa))

    # the public methods take the fast form for floats and keep the array form's types
    for a, b, p, ln in list(zip(s, d, psi, length, strict=True))[::25]:
        x1, y1 = f.to_xy(a, b)
        assert type(x1) is np.float64 and (x1, y1) == f.xy1(a, b)
        assert type(f.tangent_angle(a)) is np.float64
        assert f.tangent_angle(a) == f.tangent_angle(np.array(a))
        assert f.xy_heading(a, p) == f.xy_heading(np.array(a), np.array(p))
        assert f.pose_to_sumo(a, b, p, ln) == tuple(
            f.pose_to_sumo(np.array(a), np.array(b), np.array(p), np.array(ln)))
        idx = f.lane_index(a, b)
        assert isinstance(idx, np.ndarray) and idx.shape == () and idx.dtype == np.int64
        assert idx == f.lane_index(np.array([a]), np.array([b]))[0]
        assert type(tab.at(a)) is np.int64 and tab.at(a) == tab.at(np.array([a]))[0]


def test_interp_and_wrap_of_one_value_equal_numpy() -> None:
    rng = np.random.default_rng(3)
    xp = np.cumsum(rng.uniform(0.01, 20.0, 40))
    fp = rng.normal(0.0, 2.0, 40)
    fp[10] = fp[11]  # a flat piece
    x = np.concatenate([rng.uniform(xp[0] - 30.0, xp[-1] + 30.0, 2000), xp,
                        [xp[0] - 1e-12, xp[-1] + 1e-12, np.nan, -np.inf, np.inf]])
    xl, fl = xp.tolist(), fp.tolist()
    np.testing.assert_array_equal([_interp1(v, xl, fl) for v in x.tolist()],
                                  np.interp(x, xp, fp))
    big = np.array([0.0, 1e308, 2e308])  # an infinite slope: numpy's second form
    np.testing.assert_array_equal([_interp1(v, [0.0, 1.0, 2.0], big.tolist())
                                   for v in (0.5, 1.5, 1.0)],
                                  np.interp([0.5, 1.5, 1.0], [0.0, 1.0, 2.0], big))
    a = np.concatenate([rng.uniform(-40.0, 40.0, 5000), [math.pi, -math.pi, 0.0, -0.0]])
    np.testing.assert_array_equal([_wrap1(v) for v in a.tolist()], _wrap(a))


def _footprints(rng: np.random.Generator, m: int, near: bool) -> tuple[np.ndarray, ...]:
    spread = 6.0 if near else 60.0
    return (rng.uniform(-spread, spread, m), rng.uniform(-spread / 3, spread / 3, m),
            rng.uniform(-math.pi, math.pi, m), rng.uniform(2.0, 16.0, m),
            rng.uniform(1.5, 3.0, m))


def _array_forms(monkeypatch: pytest.MonkeyPatch, *args: object) -> tuple[np.ndarray, ...]:
    with monkeypatch.context() as mp:
        mp.setattr(geometry, "SMALL", 0)
        clear, over = geometry.clearance_and_overlap(*args[:6])
        ttc = geometry.longitudinal_ttc(*args[6:])
    return clear, over, ttc


@pytest.mark.parametrize("near", [True, False])
def test_few_footprints_equal_the_array_form(monkeypatch: pytest.MonkeyPatch,
                                             near: bool) -> None:
    rng = np.random.default_rng(11 + near)
    for trial in range(400):
        m = int(rng.integers(1, geometry.SMALL + 1))
        x, y, psi, length, width = _footprints(rng, m, near)
        if trial % 4 == 0:  # aligned with the ego, edges touching or overlapping exactly
            psi[:] = 0.0
            x[0], y[0], length[0], width[0] = 5.0, 2.0, 5.0, 2.0
        vx = rng.uniform(0.0, 35.0, m)
        ego = (float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)),
               0.0 if trial % 4 == 0 else float(rng.uniform(-0.3, 0.3)), 5.0, 2.0)
        ttc_args = (ego[0], ego[1], float(rng.uniform(0.0, 35.0)), ego[3], ego[4],
                    x, y, vx, length, width)
        want = _array_forms(monkeypatch, ego, x, y, psi, length, width, *ttc_args)
        clear, over = geometry.clearance_and_overlap(ego, x, y, psi, length, width)
        ttc = geometry.longitudinal_ttc(*ttc_args)
        for got, exp in zip((clear, over, ttc), want, strict=True):
            assert got.dtype == exp.dtype and got.shape == exp.shape
            np.testing.assert_array_equal(got, exp)
            np.testing.assert_array_equal(np.signbit(got), np.signbit(exp))


def test_non_finite_or_many_footprints_take_the_array_form(
        monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(5)
    ego = (0.0, 0.0, 0.1, 5.0, 2.0)
    for m in (geometry.SMALL + 1, 3):
        x, y, psi, length, width = _footprints(rng, m, True)
        if m == 3:
            x[1], y[2] = np.nan, np.inf
        vx = np.full(m, 10.0)
        args = (ego[0], ego[1], 20.0, ego[3], ego[4], x, y, vx, length, width)
        want = _array_forms(monkeypatch, ego, x, y, psi, length, width, *args)
        with np.errstate(invalid="ignore"):
            got = (*geometry.clearance_and_overlap(ego, x, y, psi, length, width),
                   geometry.longitudinal_ttc(*args))
        for g, w in zip(got, want, strict=True):
            np.testing.assert_array_equal(g, w)


@pytest.mark.parametrize("name", ["roads_curve250", "road3"])
def test_projection_with_one_hint_equals_the_hint_array(frames: dict[str, RouteFrame],
                                                        name: str) -> None:
    f = frames[name]
    rng = np.random.default_rng(4)
    for s0 in _stations(f, rng, 40):
        n = int(rng.integers(1, 6))
        xy = f.to_xy(np.full(n, s0) + rng.uniform(-80.0, 80.0, n), np.array(_offsets(f, rng, n)))
        got = f.to_frame(*xy, s_hint=s0)
        want = f.to_frame(*xy, s_hint=np.array([s0]))
        np.testing.assert_array_equal(got, want)


def _project_by_arrays(f: RouteFrame, q: np.ndarray, lo: int, hi: int) -> tuple[np.ndarray, ...]:
    """The projection onto segments lo..hi-1 with the pick of every row by argmin."""
    w = (q[:, None] - f._p0c[lo:hi]) * f._ec[lo:hi]
    a, d = w.real, w.imag
    den = f._L[lo:hi] + d * f._dme[lo:hi]
    t = (a - d * f._m0e[lo:hi]) / np.maximum(den, 1e-12)
    cost = np.abs(d)
    cost[(den <= 0.0) | (t < f._t_lo[lo:hi]) | (t > f._t_hi[lo:hi])] = np.inf
    k = np.argmin(cost, axis=1)
    rows = np.arange(len(q))
    return (f._sk[lo:hi][k] + t[rows, k] * f._L[lo:hi][k], d[rows, k],
            cost[rows, k] < np.inf)


def test_projection_onto_one_segment_equals_the_argmin_form(
        frames: dict[str, RouteFrame]) -> None:
    rng = np.random.default_rng(8)
    for f in frames.values():
        for k in rng.integers(0, len(f._L), 10).tolist():
            x, y = f.to_xy(rng.uniform(f.s_min - 30.0, f.s_max + 30.0, 6),
                           np.array(_offsets(f, rng, 6)))
            q = x + 1j * y
            got, want = f._project(q, k, k + 1), _project_by_arrays(f, q, k, k + 1)
            ok = want[2]
            np.testing.assert_array_equal(got[2], ok)
            for g, w in zip(got[:2], want[:2], strict=True):
                np.testing.assert_array_equal(g[ok], w[ok])  # elsewhere the nearest point


def test_road_ahead_rows_clamp_like_clip() -> None:
    ahead = RoadAhead(np.array([0.0, 10.0, 25.0, 90.0]), np.zeros(4), np.full(4, 7.0),
                      np.full(4, 30.0))
    x = np.array([-5.0, 0.0, 9.99, 10.0, 50.0, 90.0, 1e9, np.nan])
    want = np.clip(np.searchsorted(ahead.x, x, side="right") - 1, 0, 3)
    np.testing.assert_array_equal(ahead.rows(x), want)
    assert ahead.rows(-1.0) == 0 and ahead.rows(95.0) == 3


def _coupling(f: RouteFrame) -> EgoCoupling:
    consts = SimpleNamespace(VAR_POSITION=0, VAR_ANGLE=1, VAR_SPEED=2, VAR_LENGTH=3,
                             VAR_WIDTH=4)
    ego = EgoCoupling(SimpleNamespace(constants=consts), "ego", f)
    ego.length, ego.width = 5.0, 2.0
    return ego


def _lane_ends_by_arrays(ego: EgoCoupling, horizon: float) -> list[tuple[float, ...]]:
    tab = ego.table
    k = int(tab.at(np.array(ego.x)))
    front = ego.front_s()
    end, centre, width = tab.end_s[k], tab.centre[k], tab.width[k]
    with np.errstate(invalid="ignore"):
        reach = np.minimum(ego.y + 0.5 * ego.width, centre + 0.5 * width) - \
            np.maximum(ego.y - 0.5 * ego.width, centre - 0.5 * width)
        near = np.isfinite(end) & (end - front >= 0.0) & (end - front <= horizon) & \
            (reach > 0.1)
    return [(float(end[i]), float(centre[i]), float(width[i])) for i in np.flatnonzero(near)]


@pytest.mark.parametrize("name", ["roads_merge", "roads_lanedrop", "roads_curve250"])
def test_coupling_road_queries_equal_the_array_forms(frames: dict[str, RouteFrame],
                                                     name: str) -> None:
    f = frames[name]
    ego = _coupling(f)
    rng = np.random.default_rng(2)
    s = _stations(f, rng, 200)
    d = _offsets(f, rng, len(s))
    ends = 0
    for x, y in zip(s, d, strict=True):
        ego.x, ego.y, ego.psi = x, y, float(rng.uniform(-0.3, 0.3))
        for horizon in (30.0, 120.0):
            got = ego.lane_ends(horizon)
            assert got == _lane_ends_by_arrays(ego, horizon)
            ends += len(got)
        assert ego.lane_index() == int(f.lane_index(np.array(x), np.array(y)))
        cx, cy, h = ego._centre_xy()
        assert (cx, cy) == tuple(float(v) for v in f.to_xy(np.array(x), np.array(y)))
        assert h == float(f.xy_heading(np.array(x), np.array(ego.psi)))
        a = f.tangent_angle(np.array([x - 1.0, x + 1.0]))
        assert ego.curvature(x) == float(np.angle(np.exp(1j * (a[1] - a[0])))) / 2.0
        k = int(ego.table.at(np.array(x)))
        road, tab = ego.road(), ego.table
        assert road.y_min == float(tab.y_min[k]) and road.y_max == tab.y_max[k]
        here = np.isfinite(tab.centre[k])
        np.testing.assert_array_equal(road.lane_centres,
                                      np.where(here, tab.centre[k], ego.slot_centres()))
        assert road.lane_width == float(np.mean(tab.width[k][here]))
        assert road.lane_centres is not ego.road().lane_centres  # a fresh array each call
    if name != "roads_curve250":
        assert ends > 0  # the lane end was in reach at some stations


def test_frames_of_one_route_share_one_lane_table() -> None:
    from erpf_sumo.sim.frame import _build_table

    net = nets_dir() / "roads_merge.net.xml"
    route = ("up", "acc", "down")
    a, b = (RouteFrame.from_net(net, route) for _ in range(2))
    other = RouteFrame.from_net(net, route, x_origin=5.0)
    assert a.lanes() is b.lanes() and other.lanes() is not a.lanes()
    fresh = _build_table(b, b._net_lanes)
    for name in ("s", "centre", "width", "speed", "y_min", "y_max", "end_s", "lane_ids"):
        shared = getattr(a.lanes(), name)
        np.testing.assert_array_equal(shared, getattr(fresh, name))
        assert not shared.flags.writeable
    np.testing.assert_allclose(other.lanes().s, fresh.s - 5.0, rtol=0.0, atol=1e-9)
