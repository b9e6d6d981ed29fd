"""The road frame on straight nets: the bundled three-lane road and straight nets at other
coordinates, headings and lane widths (the affine special case of the route frame)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from simhelpers import make_net

from erpf_sumo.errors import UserError
from erpf_sumo.scenarios import nets_dir
from erpf_sumo.sim.frame import RouteFrame


def test_bundled_three_lane_net_matches_the_paper_frame() -> None:
    road = RouteFrame.from_net(nets_dir() / "road3.net.xml", ["hw"], x_origin=100.0)
    tab = road.lanes()
    np.testing.assert_allclose(tab.centre[0], [1.75, 5.25, 8.75])
    np.testing.assert_allclose(tab.width[0], 3.5)
    assert tab.y_min[0] == pytest.approx(0.0) and tab.y_max[0] == pytest.approx(10.5)
    # This net lies along +x with its right edge on y = 0: SUMO (x, y) = (100 + X, Y).
    np.testing.assert_allclose(road.to_frame(150.0, 5.25), (50.0, 5.25))
    np.testing.assert_allclose(road.to_xy(50.0, 5.25), (150.0, 5.25))
    _, _, angle = road.pose_to_sumo(50.0, 5.25, 0.0, 5.0)
    assert float(angle) == pytest.approx(90.0)  # east is 90 deg in SUMO


@pytest.mark.parametrize("angle_deg, x0, y0, lanes, width", [
    (30.0, 5000.0, -300.0, 4, 3.2), (-120.0, -700.0, 1200.0, 3, 3.6), (135.0, 2000.0, -800.0,
                                                                      2, 3.3)])
def test_rotated_offset_net_with_other_lane_width(tmp_path: Path, angle_deg: float, x0: float,
                                                  y0: float, lanes: int, width: float) -> None:
    net = make_net(tmp_path, "rot", lanes=lanes, width=width, x0=x0, y0=y0,
                   angle_deg=angle_deg)
    road = RouteFrame.from_net(net, ["hw"])
    tab = road.lanes()
    centres = width * (np.arange(lanes) + 0.5)
    # netconvert writes coordinates to 0.01 m, so a rotated net is exact to < 1 cm.
    np.testing.assert_allclose(tab.centre[0], centres, atol=0.01)
    assert tab.y_max[0] == pytest.approx(lanes * width, abs=0.01)
    np.testing.assert_allclose(road.tangent_angle([10.0, 500.0]), math.radians(angle_deg),
                               atol=1e-4)
    # Round trip of random points, and headings: road heading 0 is SUMO angle 90 - angle.
    rng = np.random.default_rng(0)
    x, y = rng.uniform(0, 1900, 50), rng.uniform(-5, 15, 50)
    np.testing.assert_allclose(road.to_frame(*road.to_xy(x, y)), (x, y), atol=1e-6)
    fx, fy, ang = road.pose_to_sumo(x, y, 0.1, 5.0)
    assert float(ang[0]) == pytest.approx((90.0 - angle_deg - math.degrees(0.1)) % 360.0,
                                          abs=1e-3)
    np.testing.assert_allclose(road.sumo_to_pose(fx, fy, ang, 5.0), (x, y, np.full(50, 0.1)),
                               atol=1e-6)
    # The lane shapes themselves map onto the lane centres.
    import sumolib

    for i, ln in enumerate(sumolib.net.readNet(str(net)).getEdge("hw").getLanes()):
        sx, sy = np.array(ln.getShape()).T
        rs, rd = road.to_frame(sx, sy)
        np.testing.assert_allclose(rd, centres[i], atol=0.01)
        np.testing.assert_allclose(rs, [0.0, ln.getLength()], atol=0.05)
    probe = [0.5 * width, 1.5 * width - 0.1, lanes * width - 0.1, lanes * width + 3.0]
    assert road.lane_index(100.0, probe).tolist() == [0, 1, lanes - 1, -1]


def test_unknown_edge_or_missing_net(tmp_path: Path) -> None:
    net = make_net(tmp_path, "two", lanes=2, width=3.5, edge="main")
    assert RouteFrame.from_net(net, ["main"]).route == ("main",)
    with pytest.raises(UserError, match="route edge 'ramp' is not in the network"):
        RouteFrame.from_net(net, ["ramp"])
    with pytest.raises(UserError, match="not found"):
        RouteFrame.from_net(tmp_path / "nope.net.xml", ["main"])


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
