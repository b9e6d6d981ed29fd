"""RoadFrame: built from the network's own lane shapes, on the bundled and other nets."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from simhelpers import make_net

from erpf_sumo.errors import UserError
from erpf_sumo.scenarios import nets_dir
from erpf_sumo.sim.road import RoadFrame


def test_bundled_three_lane_net_matches_the_paper_frame() -> None:
    road = RoadFrame.from_net_file(nets_dir() / "road3.net.xml", x_offset=100.0)
    np.testing.assert_allclose(road.lane_centres, [1.75, 5.25, 8.75])
    assert road.lane_width == 3.5 and road.y_min == 0.0 and road.y_max == 10.5
    r = road.as_road()
    np.testing.assert_allclose(r.lane_centres, [1.75, 5.25, 8.75])
    # This net lies along +x with its right edge on y = 0: SUMO (x, y) = (100 + X, Y).
    np.testing.assert_allclose(road.to_road(150.0, 5.25), (50.0, 5.25))
    np.testing.assert_allclose(road.to_sumo(50.0, 5.25), (150.0, 5.25))
    assert road.heading_to_sumo(0.0) == pytest.approx(90.0)  # east is 90 deg in SUMO


def test_rotated_offset_net_with_other_lane_width(tmp_path: Path) -> None:
    # Four 3.2 m lanes, starting at (5000, -300), heading 30 deg CCW from east.
    net = make_net(tmp_path, "rot", lanes=4, width=3.2, x0=5000.0, y0=-300.0, angle_deg=30.0)
    road = RoadFrame.from_net_file(net)
    # netconvert writes coordinates to 0.01 m, so a rotated net is exact to < 1 cm.
    np.testing.assert_allclose(road.lane_centres, [1.6, 4.8, 8.0, 11.2], atol=0.01)
    assert road.lane_width == pytest.approx(3.2)
    assert road.y_max == pytest.approx(12.8, abs=0.01)
    np.testing.assert_allclose(road.direction, [math.cos(math.pi / 6), math.sin(math.pi / 6)],
                               atol=1e-5)
    # Round trip of random points, and headings: road heading 0 is SUMO angle 60 deg.
    rng = np.random.default_rng(0)
    x, y = rng.uniform(0, 3000, 50), rng.uniform(-5, 15, 50)
    np.testing.assert_allclose(road.to_road(*road.to_sumo(x, y)), (x, y), atol=1e-9)
    assert road.heading_to_sumo(0.0) == pytest.approx(60.0, abs=1e-3)
    np.testing.assert_allclose(road.heading_to_road(road.heading_to_sumo([0.1, -0.2])),
                               [0.1, -0.2])
    # The lane shapes themselves map onto the lane centres.
    import sumolib

    lanes = sumolib.net.readNet(str(net)).getEdge("hw").getLanes()
    for i, ln in enumerate(lanes):
        sx, sy = np.array(ln.getShape()).T
        rx, ry = road.to_road(sx, sy)
        np.testing.assert_allclose(ry, road.lane_centres[i], atol=0.01)
        np.testing.assert_allclose(rx, [0.0, ln.getLength()], atol=0.05)
    assert road.lane_index([0.5, 3.3, 12.7, 20.0]).tolist() == [0, 1, 3, 3]


def test_edge_choice_and_bad_edge(tmp_path: Path) -> None:
    net = make_net(tmp_path, "two", lanes=2, width=3.5, edge="main")
    assert RoadFrame.from_net_file(net).edge_id == "main"
    assert RoadFrame.from_net_file(net, "main").edge_id == "main"
    with pytest.raises(UserError, match="edge 'ramp' is not in the network"):
        RoadFrame.from_net_file(net, "ramp")
    with pytest.raises(UserError, match="not found"):
        RoadFrame.from_net_file(tmp_path / "nope.net.xml")


def test_curved_lane_is_refused() -> None:
    shape = [(0.0, 0.0), (100.0, 2.0), (200.0, 0.0)]
    with pytest.raises(UserError, match="not straight"):
        RoadFrame.from_lanes("c", [shape], [3.5])


@pytest.mark.sumo
def test_from_traci_equals_from_net_file(tmp_path: Path) -> None:
    import libsumo

    net = make_net(tmp_path, "rot", lanes=3, width=3.6, x0=-700.0, y0=1200.0, angle_deg=-120.0)
    libsumo.start(["sumo", "-n", str(net), "--no-step-log", "true"])
    try:
        live = RoadFrame.from_traci(libsumo)
    finally:
        libsumo.close()
    ref = RoadFrame.from_net_file(net)
    np.testing.assert_allclose(live.origin, ref.origin, atol=1e-6)
    np.testing.assert_allclose(live.direction, ref.direction, atol=1e-9)
    np.testing.assert_allclose(live.lane_centres, [1.8, 5.4, 9.0], atol=0.01)


def test_bundled_nets_are_what_make_nets_builds(tmp_path: Path) -> None:
    """The committed nets match a fresh netconvert build of sumo_nets/src (lane geometry)."""
    import shutil

    import sumolib

    from erpf_sumo.scenarios.build_nets import build_all

    src = tmp_path / "src"
    shutil.copytree(nets_dir() / "src", src)
    for p in src.glob("i80*"):
        p.unlink()  # the NGSIM net is checked by its own tests
    build_all(src)
    for fresh in tmp_path.glob("*.net.xml"):
        a = sumolib.net.readNet(str(fresh))
        b = sumolib.net.readNet(str(nets_dir() / fresh.name))
        shapes = lambda n: sorted((ln.getID(), tuple(ln.getShape()), ln.getWidth())  # noqa: E731
                                  for e in n.getEdges() for ln in e.getLanes())
        assert shapes(a) == shapes(b), fresh.name


@settings(max_examples=50, deadline=None)
@given(
    angle=st.floats(-math.pi, math.pi), ox=st.floats(-1e4, 1e4), oy=st.floats(-1e4, 1e4),
    widths=st.lists(st.floats(2.5, 4.5), min_size=1, max_size=6),
    x_offset=st.floats(0, 500),
)
def test_from_lanes_recovers_any_straight_layout(angle, ox, oy, widths, x_offset) -> None:
    """Lane shapes generated from a known layout give back its centres, widths and map."""
    e = np.array([math.cos(angle), math.sin(angle)])
    n = np.array([-e[1], e[0]])
    w = np.array(widths)
    centres = np.cumsum(w) - w / 2
    origin = np.array([ox, oy])
    shapes = [[tuple(origin + c * n), tuple(origin + 1000.0 * e + c * n)] for c in centres]
    road = RoadFrame.from_lanes("e", shapes, list(w), x_offset)
    np.testing.assert_allclose(road.lane_centres, centres, atol=1e-6)
    np.testing.assert_allclose(road.origin, origin, atol=1e-6)
    assert road.y_max == pytest.approx(w.sum())
    pt = origin + 300.0 * e + 1.0 * n
    np.testing.assert_allclose(road.to_road(*pt), (300.0 - x_offset, 1.0), atol=1e-6)
    assert road.lane_index(centres).tolist() == list(range(len(w)))
    psi = 0.2
    back = road.heading_to_road(road.heading_to_sumo(psi))
    assert float(back) == pytest.approx(psi, abs=1e-9)
