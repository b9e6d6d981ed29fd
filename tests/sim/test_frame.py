"""RouteFrame: the curvilinear (s, d) frame along a route, on the bundled real-road nets."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
import sumolib

from erpf_sumo.errors import UserError
from erpf_sumo.scenarios import nets_dir
from erpf_sumo.scenarios.build_nets import build_all
from erpf_sumo.sim.frame import RouteFrame

ROUTES = {
    "roads_chain": ("e0", "e1", "e2"),
    "roads_curve1000": ("curve",),
    "roads_curve250": ("in", "arc", "out"),
    "roads_merge": ("up", "acc", "down"),
    "roads_lanedrop": ("e0", "e1"),
    "roads_limit": ("road",),
    "roads_nw": ("nw",),
}
# Curves: the reference on the middle lane, whose centre line is the circle of radius R.
START_LANE = {"roads_curve1000": 1, "roads_curve250": 1}
KAPPA = {"roads_curve1000": 1.0 / 1000.0, "roads_curve250": -1.0 / 250.0}  # [1/m], left > 0


@pytest.fixture(scope="module")
def frames() -> dict[str, RouteFrame]:
    return {name: RouteFrame.from_net(nets_dir() / f"{name}.net.xml", route,
                                      start_lane=START_LANE.get(name, 0))
            for name, route in ROUTES.items()}


@pytest.fixture(scope="module")
def nets() -> dict[str, sumolib.net.Net]:
    return {name: sumolib.net.readNet(str(nets_dir() / f"{name}.net.xml"), withInternal=True)
            for name in ROUTES}


def lane_xy(net: sumolib.net.Net, lane: str) -> np.ndarray:
    return np.array([p[:2] for p in net.getLane(lane).getShape()])


@pytest.mark.parametrize("name", ["roads_curve250", "roads_curve1000", "roads_chain",
                                  "roads_merge"])
def test_round_trip_within_15_m_of_the_reference(frames: dict[str, RouteFrame],
                                                 name: str) -> None:
    f = frames[name]
    d_ref = {"roads_chain": 1.75, "roads_merge": 1.6}.get(name, 5.25)  # the reference lane
    rng = np.random.default_rng(3)
    s = rng.uniform(f.s_min, f.s_max, 4000)
    d = d_ref + rng.uniform(-15.0, 15.0, 4000)
    x, y = f.to_xy(s, d)
    s2, d2 = f.to_frame(x, y)
    x2, y2 = f.to_xy(s2, d2)
    assert np.hypot(x2 - x, y2 - y).max() < 1e-6  # [m] (1 cm required)
    np.testing.assert_allclose(s2, s, atol=1e-6)
    np.testing.assert_allclose(d2, d, atol=1e-6)
    # The hinted search finds the same (s, d).
    s3, d3 = f.to_frame(x, y, s_hint=s)
    np.testing.assert_allclose((s3, d3), (s2, d2), atol=1e-9)
    # Shapes are kept.
    sg, dg = f.to_frame(x.reshape(40, 100), y.reshape(40, 100))
    assert sg.shape == (40, 100) and f.to_xy(sg, dg)[0].shape == (40, 100)


@pytest.mark.parametrize("name", ["roads_curve250", "roads_curve1000"])
def test_lane_centres_of_a_curve_have_constant_d(frames: dict[str, RouteFrame],
                                                 nets: dict[str, sumolib.net.Net],
                                                 name: str) -> None:
    f, net = frames[name], nets[name]
    tab = f.lanes()
    assert tab.n_slots == 3
    # Offset curves: each slot's centre is the same everywhere along the curve (1 cm).
    np.testing.assert_allclose(tab.centre, np.broadcast_to([1.75, 5.25, 8.75], tab.centre.shape),
                               atol=0.01)
    np.testing.assert_allclose(tab.width, 3.5)
    np.testing.assert_allclose(tab.y_min, 0.0, atol=0.01)
    np.testing.assert_allclose(tab.y_max, 10.5, atol=0.01)
    for edge in ROUTES[name]:
        for i in range(3):
            xy = lane_xy(net, f"{edge}_{i}")
            s, d = f.to_frame(xy[:, 0], xy[:, 1])
            rows = tab.at(s)
            np.testing.assert_allclose(d, tab.centre[rows, i], atol=0.01)
            np.testing.assert_allclose(d, 1.75 + 3.5 * i, atol=1e-3)
            assert (f.lane_index(s, d) == i).all()


def test_tangent_of_a_curve_turns_with_its_curvature(frames: dict[str, RouteFrame]) -> None:
    f = frames["roads_curve1000"]
    s = np.linspace(0.0, f.s_max, 500)
    # Arc of R = 1000 m starting east: heading s / R, to 1e-4 rad between the vertices'
    # bisectors; on the first and last chords (0.5 degrees of arc) the chord's heading.
    inner = (s > 10.0) & (s < f.s_max - 10.0)
    np.testing.assert_allclose(f.tangent_angle(s[inner]), s[inner] / 1000.0, atol=1e-4)
    np.testing.assert_allclose(f.tangent_angle(s), s / 1000.0, atol=math.radians(0.26))
    # A velocity along the circle's tangent is along the frame's tangent (to 3 mm/s at
    # 30 m/s between the end chords).
    vs, vd = f.vec_to_frame(30.0 * np.cos(s / 1000.0), 30.0 * np.sin(s / 1000.0), s)
    np.testing.assert_allclose(vs[inner], 30.0, atol=1e-6)
    np.testing.assert_allclose(vd[inner], 0.0, atol=3e-3)
    g = frames["roads_curve250"]
    s = np.linspace(210.0, 780.0, 50)  # on the arc (the straight 'in' is 200 m)
    h = np.unwrap(g.tangent_angle(s))
    assert (h[-1] - h[0]) / (s[-1] - s[0]) == pytest.approx(-1 / 250.0, rel=1e-4)
    # Locally to 0.5 %: the arc's points are written to 1 mm.
    np.testing.assert_allclose(np.diff(h) / np.diff(s), -1 / 250.0, rtol=5e-3)


def test_single_straight_edge_is_the_affine_frame_of_the_edge() -> None:
    """road3's edge runs along +x with its right road edge on y = 0: the frame is SUMO's
    x-y shifted by x_origin, exactly (1e-9), as the paper scenarios' road frame."""
    net = nets_dir() / "road3.net.xml"
    new = RouteFrame.from_net(net, ["hw"], x_origin=120.0)
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-50.0, 3050.0, 500), rng.uniform(-20.0, 30.0, 500)
    np.testing.assert_allclose(new.to_frame(x, y), (x - 120.0, y), atol=1e-9)
    X, Y = rng.uniform(-120.0, 2880.0, 500), rng.uniform(-5.0, 15.0, 500)
    np.testing.assert_allclose(new.to_xy(X, Y), (X + 120.0, Y), atol=1e-9)
    length = sumolib.net.readNet(str(net)).getEdge("hw").getLength()
    assert (new.s_min, new.s_max) == (pytest.approx(-120.0), pytest.approx(length - 120.0))
    tab = new.lanes()
    np.testing.assert_allclose(tab.centre, np.broadcast_to([1.75, 5.25, 8.75], tab.centre.shape))
    np.testing.assert_allclose((tab.y_min, tab.y_max), (0.0 * tab.y_min, tab.y_max * 0 + 10.5))
    np.testing.assert_allclose(new.tangent_angle(X), 0.0)
    assert (tab.end_s == np.inf).all() and (tab.speed == 50.0).all()
    np.testing.assert_array_equal(new.lane_index(X[:5], [0.1, 3.6, 10.4, -0.1, 10.6]),
                                  [0, 1, 2, -1, -1])


def test_chain_follows_every_edge(frames: dict[str, RouteFrame]) -> None:
    f = frames["roads_chain"]
    assert f.s_max == pytest.approx(1200.0, abs=1e-6)
    assert f.ref_lanes == ("e0_0", ":n1_0_0", "e1_0", ":n2_0_0", "e2_0")
    np.testing.assert_allclose(f.to_frame([100.0, 650.0, 1199.0], [1.75, 8.75, 5.25]),
                               ([100.0, 650.0, 1199.0], [1.75, 8.75, 5.25]), atol=1e-9)
    tab = f.lanes()
    assert (np.diff(tab.s) <= 10.0 + 1e-9).all() and tab.s[0] == 0.0
    assert (tab.end_s == np.inf).all()  # every lane continues through both junctions
    k = tab.at([10.0, 410.0, 810.0])
    assert tab.lane_ids[k, 2].tolist() == ["e0_2", "e1_2", "e2_2"]


def test_merge_ramp_is_outside_until_it_reaches_the_acceleration_lane(
        frames: dict[str, RouteFrame], nets: dict[str, sumolib.net.Net]) -> None:
    f, net = frames["roads_merge"], nets["roads_merge"]
    tab = f.lanes()
    assert tab.n_slots == 4
    np.testing.assert_allclose(np.nanmedian(tab.centre, axis=0), [-1.6, 1.6, 4.8, 8.0],
                               atol=1e-6)
    # The through lanes keep one slot each along the whole route, renumbered 0,1,2 -> 1,2,3.
    assert np.isfinite(tab.centre[:, 1:]).all() and (tab.end_s[:, 1:] == np.inf).all()
    k = tab.at([100.0, 600.0, 1000.0])
    assert tab.lane_ids[k, 1].tolist() == ["up_0", "acc_1", "down_0"]
    assert tab.lane_ids[k, 3].tolist() == ["up_2", "acc_3", "down_2"]
    # The acceleration lane: only on the 4-lane edge, ending with it.
    acc = np.isfinite(tab.centre[:, 0])
    acc_start = float(f.to_frame(*lane_xy(net, "acc_0")[0])[0])
    acc_end = float(f.to_frame(*lane_xy(net, "acc_1")[-1])[0])  # end of the 4-lane edge
    assert acc_start == pytest.approx(501.5, abs=1e-3) and acc_end == pytest.approx(746.0)
    np.testing.assert_allclose(tab.s[acc][[0, -1]], [acc_start, acc_end - 10.0], atol=0.5)
    np.testing.assert_allclose(tab.end_s[acc, 0], acc_end, atol=1.0)
    np.testing.assert_allclose(tab.y_min[acc], -3.2, atol=1e-6)
    np.testing.assert_allclose(tab.y_min[~acc], 0.0, atol=1e-6)
    # The ramp: right of the road (d < y_min) until it reaches the acceleration lane.
    ramp = lane_xy(net, "ramp_0")
    s, d = f.to_frame(ramp[:, 0], ramp[:, 1])
    assert d[0] == pytest.approx(-51.6, abs=1e-6) and s[0] == pytest.approx(200.0, abs=1e-6)
    before = s < acc_start
    assert before.all() and (d < tab.y_min[tab.at(s)]).all()
    assert (f.lane_index(s, d) == -1).all()
    assert f.lane_index(600.0, [-1.6, 1.6, 8.0, -3.3]).tolist() == [0, 1, 3, -1]


def test_lane_drop_ends_the_leftmost_slot(frames: dict[str, RouteFrame],
                                          nets: dict[str, sumolib.net.Net]) -> None:
    f, net = frames["roads_lanedrop"], nets["roads_lanedrop"]
    tab = f.lanes()
    assert tab.n_slots == 3
    drop_end = float(f.to_frame(*lane_xy(net, "e0_2")[-1])[0])
    assert drop_end == pytest.approx(496.0)
    present = np.isfinite(tab.centre[:, 2])
    np.testing.assert_allclose(tab.end_s[present, 2], drop_end, atol=1.0)
    assert (tab.end_s[:, :2] == np.inf).all()
    before = tab.s < drop_end - 1e-6
    np.testing.assert_array_equal(present, before)
    np.testing.assert_allclose(tab.y_max[before], 10.5)
    np.testing.assert_allclose(tab.y_max[~before], 7.0)
    np.testing.assert_allclose(tab.y_min, 0.0)


def test_speed_limit_is_in_every_slot(frames: dict[str, RouteFrame]) -> None:
    tab = frames["roads_limit"].lanes()
    assert tab.n_slots == 2 and np.isfinite(tab.speed).all()
    np.testing.assert_allclose(tab.speed, 13.9)
    assert frames["roads_merge"].lanes().speed[np.isfinite(frames["roads_merge"].lanes().speed)
                                               ].max() == pytest.approx(33.33)


def test_far_net_heading_north_west(frames: dict[str, RouteFrame]) -> None:
    f = frames["roads_nw"]
    tab = f.lanes()
    np.testing.assert_allclose(tab.width[0], [3.75, 3.5, 3.25])
    np.testing.assert_allclose(tab.centre[0], [1.875, 5.5, 8.875], atol=2e-4)
    np.testing.assert_allclose(f.tangent_angle([0.0, 500.0]), 0.75 * math.pi, atol=1e-6)
    # Heading north-west is SUMO angle 315 degrees; the front bumper is 2.5 m ahead.
    xf, yf, ang = f.pose_to_sumo(100.0, 5.5, 0.0, 5.0)
    assert float(ang) == pytest.approx(315.0, abs=1e-6)
    cx, cy = f.to_xy(100.0, 5.5)
    assert (float(xf - cx), float(yf - cy)) == (pytest.approx(-2.5 / math.sqrt(2)),
                                                pytest.approx(2.5 / math.sqrt(2)))
    assert np.hypot(cx - 50000.0, cy - 30000.0) < 120.0


def test_pose_round_trip_on_the_curve(frames: dict[str, RouteFrame]) -> None:
    f = frames["roads_curve250"]
    rng = np.random.default_rng(7)
    s = rng.uniform(0.0, f.s_max, 1000)
    d = rng.uniform(-3.0, 14.0, 1000)
    psi = rng.uniform(-0.5, 0.5, 1000)
    length = rng.uniform(4.0, 12.0, 1000)
    xf, yf, ang = f.pose_to_sumo(s, d, psi, length)
    assert ((ang >= 0.0) & (ang < 360.0)).all()
    s2, d2, psi2 = f.sumo_to_pose(xf, yf, ang, length)
    np.testing.assert_allclose(s2, s, atol=1e-6)
    np.testing.assert_allclose(d2, d, atol=1e-6)
    np.testing.assert_allclose(psi2, psi, atol=1e-6)
    # The centre is found in true x-y: half a length behind the front along the heading.
    h = f.xy_heading(s, psi)
    cx, cy = f.to_xy(s, d)
    np.testing.assert_allclose(np.hypot(xf - cx, yf - cy), 0.5 * length, rtol=1e-9)
    np.testing.assert_allclose(np.arctan2(yf - cy, xf - cx), h, atol=1e-9)


@pytest.mark.parametrize("name", ["roads_curve250", "roads_curve1000"])
def test_curvature_error_of_the_point_mass_model(frames: dict[str, RouteFrame],
                                                 nets: dict[str, sumolib.net.Net],
                                                 name: str) -> None:
    """A car keeps a lane centre for 3 s at 30 m/s; the (s, d) point-mass model predicts
    s = s0 + v t, d = d0. The s error is v t kappa delta / (1 - kappa delta) (delta = lane
    offset from the reference lane); the module docstring quotes these numbers."""
    f, net = frames[name], nets[name]
    kappa = KAPPA[name]
    v, t = 30.0, np.arange(0.0, 3.0 + 1e-9, 0.1)
    edge = "arc" if name == "roads_curve250" else "curve"
    at_3s = {}
    for lane in (0, 2):
        xy = lane_xy(net, f"{edge}_{lane}")
        u = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
        u_car = 150.0 + v * t  # arc length along the lane's own shape
        x, y = np.interp(u_car, u, xy[:, 0]), np.interp(u_car, u, xy[:, 1])
        s, d = f.to_frame(x, y)
        delta = (1.75 + 3.5 * lane) - 5.25
        err = s - (s[0] + v * t)
        closed = v * t * kappa * delta / (1.0 - kappa * delta)
        np.testing.assert_allclose(err, closed, atol=2e-3)  # [m]
        np.testing.assert_allclose(d, d[0], atol=1e-3)
        at_3s[lane] = float(err[-1])
    inner, outer = (at_3s[0], at_3s[2]) if kappa < 0 else (at_3s[2], at_3s[0])
    expected = {"roads_curve250": (1.278, -1.243), "roads_curve1000": (0.316, -0.314)}[name]
    np.testing.assert_allclose((inner, outer), expected, atol=1e-3)


def test_hint_picks_the_nearby_part_and_the_frame_is_refused_for_bad_routes() -> None:
    net = nets_dir() / "roads_merge.net.xml"
    with pytest.raises(UserError, match="route edge 'nope' is not in the network"):
        RouteFrame.from_net(net, ["up", "nope"])
    with pytest.raises(UserError, match="not connected: no lane of edge 'up' leads to edge "
                                        "'down'"):
        RouteFrame.from_net(net, ["up", "down"])
    with pytest.raises(UserError, match="the route is empty"):
        RouteFrame.from_net(net, [])
    with pytest.raises(UserError, match="junction-internal"):
        RouteFrame.from_net(net, [":m1_1"])
    with pytest.raises(UserError, match="start lane 3 is not a lane of edge 'up'"):
        RouteFrame.from_net(net, ["up"], start_lane=3)
    with pytest.raises(UserError, match="not found"):
        RouteFrame.from_net(nets_dir() / "missing.net.xml", ["up"])
    # A space-separated route string is SUMO's edges attribute.
    assert RouteFrame.from_net(net, "up acc down").route == ("up", "acc", "down")


def two_way_net(tmp_path: Path) -> Path:
    """A 500 m road a -> b (edge ab) and back (ba), two lanes each way."""
    src = tmp_path / "src"
    src.mkdir()
    (src / "tw.nod.xml").write_text('<nodes><node id="a" x="0" y="0"/>'
                                    '<node id="b" x="500" y="0"/></nodes>\n')
    (src / "tw.edg.xml").write_text(
        '<edges><edge id="ab" from="a" to="b" numLanes="2" speed="30"/>'
        '<edge id="ba" from="b" to="a" numLanes="2" speed="30"/></edges>\n')
    (src / "tw.netccfg").write_text("""<configuration>
  <input><node-files value="tw.nod.xml"/><edge-files value="tw.edg.xml"/></input>
  <output><output-file value="../tw.net.xml"/></output>
  <processing><offset.disable-normalization value="true"/></processing>
</configuration>
""")
    build_all(src)
    return tmp_path / "tw.net.xml"


def test_two_way_road_turning_back_and_shared_lanes_are_refused(tmp_path: Path) -> None:
    net = two_way_net(tmp_path)
    f = RouteFrame.from_net(net, ["ab"])  # each direction on its own lanes: supported
    np.testing.assert_allclose(f.lanes().centre[0], [1.6, 4.8], atol=0.01)
    assert f.to_frame(250.0, 0.0)[1] == pytest.approx(6.4, abs=0.01)  # the centre line
    with pytest.raises(UserError, match=r"turns back \(its heading turns by 180 degrees"):
        RouteFrame.from_net(net, ["ab", "ba"])
    # Opposite directions on one set of lanes (a bidirectional edge): ba's lanes on ab's.
    shared = tmp_path / "shared.net.xml"
    text = net.read_text()
    for i in range(2):
        ab = re.search(rf'id="ab_{1 - i}".*?shape="([^"]*)"', text).group(1)
        rev = " ".join(reversed(ab.split()))
        text = re.sub(rf'(id="ba_{i}".*?shape=")[^"]*"', rf'\g<1>{rev}"', text)
    shared.write_text(text)
    with pytest.raises(UserError, match="'ab' and its opposite direction 'ba' share their "
                                        "lanes.*one-way carriageways"):
        RouteFrame.from_net(shared, ["ab"])
