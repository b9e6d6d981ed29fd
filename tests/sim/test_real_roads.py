"""The closed loop on real-road networks: chained edges, curves, an on-ramp merge, a road far
from the origin heading north-west, a speed limit, a lane drop (real SUMO runs)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from erpf_sumo.scenarios import nets_dir, resolve_config
from erpf_sumo.sim.coupling import LANE_END_ID
from erpf_sumo.sim.runner import RunConfig, RunResult, run_scenario

pytestmark = pytest.mark.sumo

VTYPES = """
    <vType id="ego_t" vClass="passenger" length="5.0" width="2.0" minGap="0" maxSpeed="60"
           accel="5" decel="9" emergencyDecel="9" sigma="0"/>
    <vType id="hdv_t" vClass="passenger" length="5.0" width="2.0" minGap="2.5" maxSpeed="60"
           accel="2.6" decel="4.5" emergencyDecel="9" sigma="0.5" tau="1.0" speedDev="0"
           carFollowModel="Krauss" laneChangeModel="SL2015" lcSublane="1.0"/>
    <vType id="bus_t" vClass="bus" length="12.0" width="2.3" minGap="2.5" maxSpeed="30"
           accel="1.2" decel="4" emergencyDecel="7" sigma="0.3" speedDev="0"
           laneChangeModel="SL2015"/>
"""


def scenario(tmp: Path, name: str, net: str, route: str, vehicles: list[str],
             end: float) -> Path:
    """A .sumocfg on bundled net ``net`` with one route ``r`` and ``vehicles`` (XML)."""
    (tmp / f"{name}.rou.xml").write_text(
        f'<routes>{VTYPES}    <route id="r" edges="{route}"/>\n' + "\n".join(vehicles)
        + "\n</routes>\n")
    cfg = tmp / f"{name}.sumocfg"
    cfg.write_text(f"""<configuration>
    <input><net-file value="{nets_dir() / (net + '.net.xml')}"/>
           <route-files value="{name}.rou.xml"/></input>
    <time><begin value="0"/><end value="{end}"/><step-length value="0.1"/></time>
</configuration>
""")
    return cfg


def veh(vid: str, vtype: str, pos: float, lane: int, speed: float, factor: float | None = None,
        params: dict[str, object] | None = None) -> str:
    ps = "".join(f'<param key="{k}" value="{v}"/>' for k, v in (params or {}).items())
    sf = f' speedFactor="{factor}"' if factor is not None else ""
    return (f'    <vehicle id="{vid}" type="{vtype}" route="r" depart="0" departPos="{pos}" '
            f'departLane="{lane}" departSpeed="{speed}"{sf} insertionChecks="none">{ps}'
            "</vehicle>")


def lanes_at(res: RunResult, s: np.ndarray) -> pd.DataFrame:
    lanes = res.lanes
    k = np.clip(np.searchsorted(lanes["s"].to_numpy(), s, side="right") - 1, 0, len(lanes) - 1)
    return lanes.iloc[k].reset_index(drop=True)


def assert_safe_and_on_road(res: RunResult) -> None:
    s = res.summary
    assert s["status"] == "completed", s["error"]
    assert s["collisions"] == 0 and s["sumo_collisions"] == 0
    assert s["off_road_time_s"] == 0.0
    assert s["ego_position_error_max_m"] < 0.01


def test_chained_edges_are_one_road(tmp_path: Path) -> None:
    """a) Three chained 400 m edges: the ego drives from e0 through e1 into e2 (the road
    frame spans the whole route, not its first edge); its x grows by the distance driven."""
    cfg = scenario(tmp_path, "chain", "roads_chain", "e0 e1 e2", [
        veh("ego", "ego_t", 250, 1, 28, params={"v_ref": 30}),
        veh("a", "hdv_t", 300, 1, 20, 0.6), veh("b", "hdv_t", 280, 0, 24, 0.72),
    ], end=24.0)
    res = run_scenario(RunConfig(cfg))
    assert_safe_and_on_road(res)
    st = res.steps
    assert st["x"].iloc[-1] > 850.0  # on e2 (from 800 m)
    assert res.summary["route"] == "e0 e1 e2"
    # no jump at the junctions: the ego's x advances by v dt every step (to 1 cm)
    dx = np.diff(st["x"].to_numpy())
    v_mid = 0.5 * (st["v"].to_numpy()[1:] + st["v"].to_numpy()[:-1])
    np.testing.assert_allclose(dx, 0.1 * v_mid, atol=0.01)


@pytest.mark.parametrize("seed", [0, 1])
def test_curve_is_driven_on_the_curved_frame(seed: int) -> None:
    """b) The bundled 'curve' scenario (R = 1000 m): the ego overtakes in the curve with no
    collision and stays on the road; SUMO puts it where it was sent (1 cm)."""
    res = run_scenario(RunConfig(resolve_config("curve"), seed=seed))
    assert_safe_and_on_road(res)
    assert res.summary["min_clearance_m"] >= 2.0
    assert res.summary["lane_changes"] >= 2  # out and back
    assert res.summary["v_ref_mps"] == pytest.approx(33.33 * 0.9)


def test_merge_sees_ramp_vehicles_before_they_merge() -> None:
    """c) The bundled 'merge' scenario: ramp vehicles are neighbours while still on the ramp
    (road-frame y below the right road edge) and the ego passes the merge safely."""
    res = run_scenario(RunConfig(resolve_config("merge")))
    assert_safe_and_on_road(res)
    nb = res.neighbours
    ramp = nb[nb["id"].isin(["r1", "r2", "r3"])].copy()
    assert not ramp.empty
    edges = lanes_at(res, ramp["x"].to_numpy())
    outside = ramp["y"].to_numpy() + 0.5 * ramp["width"].to_numpy() < edges["y_min"].to_numpy()
    assert outside.any()  # seen on the ramp, outside the road
    first_seen = ramp.groupby("id")["t"].min()
    in_acc = ramp[~outside].groupby("id")["t"].min()
    common = first_seen.index.intersection(in_acc.index)
    assert len(common) >= 1 and (first_seen[common] < in_acc[common]).all()
    # the road the ego sees widens by the acceleration lane there
    lanes = res.lanes
    assert lanes["y_min"].min() == pytest.approx(-3.2, abs=0.01)
    assert res.summary["min_clearance_m"] >= 2.0


def test_far_from_the_origin_heading_north_west(tmp_path: Path) -> None:
    """d) Lanes of 3.75 / 3.5 / 3.25 m near (5e4, 3e4), heading north-west: the ego overtakes
    and returns; lane centres are the net's (1.875, 5.5, 8.875 m)."""
    cfg = scenario(tmp_path, "nw", "roads_nw", "nw", [
        veh("ego", "ego_t", 60, 0, 28, params={"v_ref": 30}),
        veh("lv", "hdv_t", 100, 0, 18, 0.54),
    ], end=16.0)
    res = run_scenario(RunConfig(cfg))
    assert_safe_and_on_road(res)
    np.testing.assert_allclose(res.lanes[["centre_0", "centre_1", "centre_2"]].iloc[0],
                               [1.875, 5.5, 8.875], atol=0.01)
    assert res.summary["lane_changes"] >= 1
    lead = res.neighbours[res.neighbours["id"] == "lv"]
    assert res.steps["x"].iloc[-1] > lead["x"].iloc[-1]  # passed it


@pytest.mark.parametrize("controller", ["erpf", "mpc", "cbf"])
def test_the_speed_limit_is_the_reference_and_the_bound(tmp_path: Path, controller: str) -> None:
    """e) Two lanes at 13.9 m/s with a slow bus: without a v_ref the ego's reference is the
    limit, it never drives faster than the limit (to the QP's tolerance), and it passes the
    bus. The bus is 2.3 m wide: beside it on the 7 m road the ego has 2.2 m; a 2.5 m bus
    leaves 2.0 m less the road margin, below erpf's 2 m clearance floor, and erpf then
    rides alongside it at the bus's speed."""
    cfg = scenario(tmp_path, "limit", "roads_limit", "road", [
        veh("ego", "ego_t", 60, 0, 12),
        veh("bus", "bus_t", 110, 0, 8, 0.6),
    ], end=30.0)
    res = run_scenario(RunConfig(cfg, controller=controller))
    assert_safe_and_on_road(res)
    assert res.summary["v_ref_mps"] == pytest.approx(13.9)
    assert res.steps["v"].max() <= 13.9 + 1e-3
    bus = res.neighbours[res.neighbours["id"] == "bus"]
    assert res.steps["x"].iloc[-1] > bus["x"].iloc[-1] + 10.0


def test_an_explicit_v_ref_above_the_limit_scales_the_bound(tmp_path: Path) -> None:
    """v_ref set above the limit is the user's choice: the bound follows the limit scaled by
    v_ref / limit (here 16 / 13.9), so the ego reaches 16 m/s."""
    cfg = scenario(tmp_path, "limit", "roads_limit", "road", [
        veh("ego", "ego_t", 60, 0, 12, params={"v_ref": 16})], end=12.0)
    res = run_scenario(RunConfig(cfg, controller="mpc"))
    assert res.summary["speed_limit_scale"] == pytest.approx(16 / 13.9)
    assert 15.8 < res.steps["v"].max() <= 16.0 + 1e-3


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_ego_leaves_a_dropping_lane_before_it_ends(seed: int) -> None:
    """f) The bundled 'lane_drop' scenario: the ego starts in the left lane, which ends at
    s = 496 m; its footprint is inside the two remaining lanes wherever the left lane has
    ended, and the lane end was shown to the controller as a stopped vehicle only while the
    ego was in that lane."""
    res = run_scenario(RunConfig(resolve_config("lane_drop"), seed=seed))
    assert_safe_and_on_road(res)
    st = res.steps
    past = st["x"].to_numpy() + 2.5 >= 496.0
    assert past.any()
    assert (st["y"].to_numpy()[past] + 1.0 <= 7.0 + 5e-3).all()
    assert (st["lane"].to_numpy()[past] <= 1).all()
    assert LANE_END_ID not in set(res.neighbours["id"])  # never logged as a vehicle


class _EdgeProbe:
    """Records the edge SUMO has the ego on, before every step."""

    def __init__(self) -> None:
        self.edges: list[str] = []

    def on_start(self, ctx) -> None:
        pass

    def before_step(self, ctx) -> None:
        self.edges.append(ctx.traci.vehicle.getRoadID(ctx.ego_id))


def test_an_off_ramp_on_the_route_is_taken(tmp_path: Path) -> None:
    """An off-ramp leaves the mainline from its right-hand lane at 600 m; the ego starts in
    the left lane with a route onto the ramp: it changes two lanes in time, SUMO has it on
    the ramp at the end, it keeps to the ramp's 25 m/s limit there, and it never leaves the
    road. A car in the middle lane beside it makes it wait for its gap."""
    cfg = scenario(tmp_path, "exit", "roads_exit", "up exit", [
        veh("ego", "ego_t", 120, 2, 26, params={"v_ref": 28}),
        veh("m", "hdv_t", 125, 1, 26, 0.78),
    ], end=28.0)
    probe = _EdgeProbe()
    res = run_scenario(RunConfig(cfg), hooks=[probe])
    assert_safe_and_on_road(res)
    assert probe.edges[0] == "up" and probe.edges[-1] == "exit"
    assert set(probe.edges) <= {"up", "exit"} | {e for e in probe.edges if e.startswith(":")}
    st = res.steps
    on_ramp = st["x"].to_numpy() - 2.5 > 610.0  # the whole car past the diverge
    assert on_ramp.any()
    assert st["v"].to_numpy()[on_ramp].max() <= 25.0 + 1e-3
    assert (st["lane"].to_numpy()[st["x"].to_numpy() + 2.5 >= 596.0] == 0).all()
