"""Cost of the road frame per control step, against the erpf control step in the same process.

Per control step (control period = SUMO step here) the coupling maps the sensed vehicles into
the frame (their centres, headings and velocities), places the ego (pose -> SUMO x-y and
angle), and builds the controllers' road (lanes at the ego, the table ahead) and the lane
policy's lane state. This benchmark times exactly those calls of
:class:`erpf_sumo.sim.coupling.EgoCoupling` without SUMO (a stand-in for the subscription
results), on the curved and the merging nets with 12 neighbours, and the erpf controller's
step at 6 neighbours as the reference; it reports medians and the ratio.
"""

from __future__ import annotations

import statistics
import time
from types import SimpleNamespace

import numpy as np

REPEATS = 400


def _median_us(fn, repeats: int = REPEATS) -> float:
    for _ in range(20):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e6


class _Vehicles:
    """The two subscription reads EgoCoupling.sense makes, from fixed arrays."""

    def __init__(self, ego: dict, others: dict) -> None:
        self.ego, self.others = ego, others

    def getContextSubscriptionResults(self, _ego_id: str) -> dict:  # noqa: N802 (TraCI name)
        return self.others

    def getSubscriptionResults(self, _ego_id: str) -> dict:  # noqa: N802
        return self.ego


def _coupling(net: str, route: list[str], s0: float, d0: float, m: int, seed: int):
    import libsumo

    from erpf_sumo.scenarios import nets_dir
    from erpf_sumo.sim.coupling import EgoCoupling
    from erpf_sumo.sim.frame import RouteFrame

    c = libsumo.constants
    frame = RouteFrame.from_net(nets_dir() / f"{net}.net.xml", route)
    rng = np.random.default_rng(seed)
    s = s0 + rng.uniform(-60.0, 60.0, m)
    d = d0 + rng.choice([-3.2, 0.0, 3.2], m) + rng.uniform(-0.5, 0.5, m)
    fx, fy, ang = frame.pose_to_sumo(s, d, np.zeros(m), np.full(m, 5.0))
    others = {f"v{i}": {c.VAR_POSITION: (float(fx[i]), float(fy[i])),
                        c.VAR_ANGLE: float(ang[i]), c.VAR_SPEED: 25.0, c.VAR_LENGTH: 5.0,
                        c.VAR_WIDTH: 2.0} for i in range(m)}
    ex, ey, ea = frame.pose_to_sumo(s0, d0, 0.0, 5.0)
    ego = {c.VAR_POSITION: (float(ex), float(ey)), c.VAR_ANGLE: float(ea), c.VAR_SPEED: 25.0,
           c.VAR_LENGTH: 5.0, c.VAR_WIDTH: 2.0}
    tc = SimpleNamespace(constants=c, vehicle=_Vehicles(ego, others))
    coupling = EgoCoupling(tc, "ego", frame)
    coupling.read_state()
    return coupling


def _frame_map(coupling, cx: np.ndarray, cy: np.ndarray) -> None:
    """The frame's mapping per control step: the sensed centres ``cx``, ``cy`` (SUMO x-y)
    into (s, d) with their headings, the ego's centre and pose back to SUMO x-y, the
    curvature under the ego."""
    f = coupling.frame
    s, d = f.to_frame(cx, cy, s_hint=coupling.x)
    f.tangent_angle(s)
    f.to_xy(coupling.x, coupling.y)
    f.xy_heading(coupling.x, coupling.psi)
    f.pose_to_sumo(coupling.x, coupling.y, coupling.psi, coupling.length)
    coupling.curvature(coupling.x)


def _frame_lanes(coupling) -> None:
    """The lanes per control step: the controllers' road, the lane policy's lane state, the
    ego's lane, the lane ends."""
    coupling.road()
    coupling.lane_state()
    coupling.lane_index()
    coupling.lane_ends(100.0)


def _whole(coupling) -> None:
    """Everything the coupling does per control step (sensing with clearance, overlap and
    TTC in true x-y; the observation; the lane state; the ego's pose)."""
    sensed = coupling.sense()
    coupling.observation(0.0, sensed, 25.0, coupling.y, lane_end_horizon=100.0)
    coupling.lane_state()
    coupling.lane_index()
    coupling.frame.pose_to_sumo(coupling.x, coupling.y, coupling.psi, coupling.length)
    coupling.curvature(coupling.x)


def _erpf_step_us() -> float:
    from erpf_sumo.control import make_controller
    from erpf_sumo.control.base import Neighbours, Observation, Road

    ctrl = make_controller("erpf")
    rng = np.random.default_rng(0)
    m = 6
    nb = Neighbours(tuple(f"n{i}" for i in range(m)), rng.uniform(-40, 60, m),
                    rng.choice([1.75, 5.25, 8.75], m), rng.uniform(18, 30, m), np.zeros(m),
                    np.full(m, 5.0), np.full(m, 2.0))
    road = Road(0.0, 10.5, np.array([1.75, 5.25, 8.75]), 3.5)
    k = [0]

    def step() -> None:
        t = 0.1 * k[0]
        k[0] += 1
        obs = Observation(t, 25.0 * t, 5.25, 25.0, 5.0, 2.0, road, 28.0, 5.25,
                          Neighbours(nb.ids, nb.x + nb.vx * t, nb.y, nb.vx, nb.vy, nb.length,
                                     nb.width))
        ctrl.step(obs)

    return _median_us(step, repeats=150)


def run() -> dict:
    out: dict[str, object] = {}
    ref = _erpf_step_us()
    out["erpf_step_us_6_neighbours"] = ref
    for name, net, route, s0, d0 in (
        ("curve1000", "roads_curve1000", ["curve"], 400.0, 5.25),
        ("curve250", "roads_curve250", ["in", "arc", "out"], 400.0, 5.25),
        ("merge", "roads_merge", ["up", "acc", "down"], 560.0, 1.6),
    ):
        coupling = _coupling(net, route, s0, d0, 12, seed=1)
        sensed = coupling.sense()
        cx, cy = coupling.frame.to_xy(sensed.x, sensed.y)
        frame_us = _median_us(lambda c=coupling, x=cx, y=cy: _frame_map(c, x, y)) + \
            _median_us(lambda c=coupling: _frame_lanes(c))
        whole = _median_us(lambda c=coupling: _whole(c))
        out[name] = {"frame_us_per_control_step_12_neighbours": frame_us,
                     "coupling_us_per_control_step_12_neighbours": whole,
                     "frame_ratio_to_erpf_step": frame_us / ref,
                     "coupling_ratio_to_erpf_step": whole / ref}
    return out


def _table(result: dict) -> str:
    ref = result["erpf_step_us_6_neighbours"]
    lines = [f"erpf control step (6 neighbours, the reference): {ref:.0f} us median",
             "net         frame (map + lanes)          whole coupling step (sensing incl.)"]
    for name in ("curve1000", "curve250", "merge"):
        r = result[name]
        lines.append(f"{name:10s}  {r['frame_us_per_control_step_12_neighbours']:6.0f} us "
                     f"({100 * r['frame_ratio_to_erpf_step']:4.1f} % of erpf)    "
                     f"{r['coupling_us_per_control_step_12_neighbours']:6.0f} us "
                     f"({100 * r['coupling_ratio_to_erpf_step']:4.1f} % of erpf)")
    return "\n".join(lines)


if __name__ == "__main__":
    print(_table(run()))
