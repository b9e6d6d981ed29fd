"""The bundled real-road nets in SUMO: traffic drives through each, and the RouteFrame puts
SUMO's vehicles in the lane slot of the lane SUMO reports."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from erpf_sumo.scenarios import nets_dir
from erpf_sumo.sim.frame import RouteFrame

# net: (route of the mainline, lanes of its first edge, extra routes (id, edges))
NETS = {
    "roads_chain": ("e0 e1 e2", 3, []),
    "roads_curve1000": ("curve", 3, []),
    "roads_curve250": ("in arc out", 3, []),
    "roads_merge": ("up acc down", 3, [("ramp", "ramp acc down")]),
    "roads_nw": ("nw", 3, []),
    "roads_limit": ("road", 2, []),
    "roads_lanedrop": ("e0 e1", 3, []),
}


def route_file(folder: Path, name: str) -> tuple[Path, int]:
    main, lanes, extra = NETS[name]
    routes = [("main", main)] + extra
    vehicles = []
    for k in range(4):  # four waves, one car per lane (and per ramp)
        for lane in range(lanes):
            vehicles.append(f'<vehicle id="m{k}_{lane}" type="car" route="main" depart="{3 * k}" '
                            f'departLane="{lane}" departSpeed="max" departPos="5"/>')
        for rid, _ in extra:
            vehicles.append(f'<vehicle id="{rid}{k}" type="car" route="{rid}" depart="{3 * k}" '
                            'departLane="0" departSpeed="max" departPos="5"/>')
    text = ("<routes>\n"
            '  <vType id="car" length="5" maxSpeed="30" speedFactor="1" sigma="0"/>\n'
            + "".join(f'  <route id="{r}" edges="{e}"/>\n' for r, e in routes)
            + "".join(f"  {v}\n" for v in vehicles)
            + "</routes>\n")
    path = folder / f"{name}.rou.xml"
    path.write_text(text)
    return path, len(vehicles)


@pytest.mark.sumo
@pytest.mark.parametrize("name", list(NETS))
def test_traffic_drives_through_and_frame_lanes_match_sumo(tmp_path: Path, name: str) -> None:
    import libsumo

    net = nets_dir() / f"{name}.net.xml"
    rou, n_veh = route_file(tmp_path, name)
    frame = RouteFrame.from_net(net, NETS[name][0])
    tab = frame.lanes()
    slot_of = {lid: int(c) for (_, c), lid in np.ndenumerate(tab.lane_ids) if lid}
    libsumo.start(["sumo", "-n", str(net), "-r", str(rou), "--step-length", "0.5",
                   "--no-step-log", "true", "--collision.action", "warn", "--seed", "1"])
    arrived = teleports = collisions = 0
    checked = mismatched = 0
    try:
        for _ in range(400):  # 200 s
            libsumo.simulationStep()
            arrived += libsumo.simulation.getArrivedNumber()
            teleports += libsumo.simulation.getStartingTeleportNumber()
            collisions += libsumo.simulation.getCollidingVehiclesNumber()
            ids = libsumo.vehicle.getIDList()
            lanes = [libsumo.vehicle.getLaneID(v) for v in ids]
            on = [i for i, ln in enumerate(lanes) if ln in slot_of]
            if on:
                pos = np.array([libsumo.vehicle.getPosition(ids[i]) for i in on])
                ang = np.array([libsumo.vehicle.getAngle(ids[i]) for i in on])
                s, d, _ = frame.sumo_to_pose(pos[:, 0], pos[:, 1], ang, 5.0)
                # Lane changes move a car across the boundary over a few steps: compare
                # only cars within 1.2 m of their lane's centre.
                rows = tab.at(s)
                slot = np.array([slot_of[lanes[i]] for i in on])
                near = np.abs(d - tab.centre[rows, slot]) < 1.2
                checked += int(near.sum())
                mismatched += int((frame.lane_index(s, d)[near] != slot[near]).sum())
            if libsumo.simulation.getMinExpectedNumber() == 0:
                break
    finally:
        libsumo.close()
    assert (arrived, teleports, collisions) == (n_veh, 0, 0)
    assert checked > 500 and mismatched == 0
