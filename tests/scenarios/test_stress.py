"""The stress suite: each emergency is avoidable by braking, shown from the scenario's own
numbers (a stopping-distance calculation) and in SUMO (SUMO's own driver avoids each)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest

from erpf_sumo import scenarios
from erpf_sumo.sim.runner import RunConfig, run_scenario
from erpf_sumo.sim.scenario import read_scenario

A_BRAKE = 6.0  # [m/s^2] the controllers' hardest braking (MPCParams.a_min)
JERK = 10.0  # [m/s^3] its step-change bound (da_max 1 m/s^2 per 0.1 s)
FLOOR = 2.0  # [m] the clearance the risk-aware controllers keep
LENGTH = 5.0  # [m] every vehicle of the suite


def stopping_distance(v: float, v_end: float = 0.0) -> float:
    """[m] from v to v_end [m/s]: the braking ramp to A_BRAKE at JERK, then A_BRAKE."""
    t_ramp = A_BRAKE / JERK
    dv_ramp = 0.5 * A_BRAKE * t_ramp
    d_ramp = v * t_ramp - A_BRAKE * t_ramp**2 / 6.0
    return d_ramp + ((v - dv_ramp) ** 2 - v_end**2) / (2.0 * A_BRAKE)


def _vehicles(name: str) -> tuple[dict[str, ET.Element], dict[str, str]]:
    files = read_scenario(scenarios.resolve_config(name))
    vehicles: dict[str, ET.Element] = {}
    for route_file in files.route_files:
        for veh in ET.parse(route_file).getroot().iter("vehicle"):
            vehicles[veh.get("id")] = veh
    return vehicles, files.ego_params


def _f(veh: ET.Element, key: str) -> float:
    return float(veh.get(key))


@pytest.mark.parametrize("v0", [10.0, 25.0, 30.0])
def test_the_stopping_distance_formula(v0: float) -> None:
    """Against a fine numerical integration of the same braking (to 1 cm)."""
    dt, x, v, a = 1e-4, 0.0, v0, 0.0
    while v > 0.0:
        a = max(a - JERK * dt, -A_BRAKE)
        x += v * dt + 0.5 * a * dt**2
        v += a * dt
    assert stopping_distance(v0) == pytest.approx(x, abs=0.01)


def test_a_wall_across_every_lane_can_be_stopped_for() -> None:
    v, p = _vehicles("stress_wall")
    ego, sensing = v["ego"], float(p["sensing_radius"])
    gap = _f(v["w1"], "departPos") - LENGTH - _f(ego, "departPos")  # bumper to bumper
    seen_at = min(gap, sensing - LENGTH)  # sensed once within the radius
    assert {_f(v[w], "departLane") for w in ("w0", "w1", "w2")} == {0.0, 1.0, 2.0}
    need = stopping_distance(_f(ego, "departSpeed")) + FLOOR
    assert need < seen_at  # 86 m < 145 m


def test_a_leader_braking_hard_between_cars_can_be_followed() -> None:
    v, _ = _vehicles("stress_brake")
    ego, lead = v["ego"], v["lead"]
    gap = _f(lead, "departPos") - LENGTH - _f(ego, "departPos")
    v0 = _f(ego, "departSpeed")
    assert _f(lead, "departSpeed") == v0 == 25.0
    lead_stop = v0**2 / (2.0 * 8.0)  # the leader's vType brakes at decel = 8
    ego_stop = stopping_distance(v0)
    margin = gap + lead_stop - ego_stop
    assert margin > FLOOR  # 35 + 39 - 60 = 14 m
    # cars on both sides: braking is the way out, not a lane change
    assert {_f(v["s0"], "departLane"), _f(v["s2"], "departLane")} == {0.0, 2.0}


def test_the_tail_of_a_slow_queue_can_be_caught_up_with() -> None:
    v, p = _vehicles("stress_queue")
    ego = v["ego"]
    tail = min(_f(v[q], "departPos") for q in v if q.startswith("q")) - LENGTH
    v0, vq = _f(ego, "departSpeed"), 5.0
    seen_at = min(tail - _f(ego, "departPos"), float(p["sensing_radius"]) - LENGTH)
    t_slow = (v0 - vq) / A_BRAKE + A_BRAKE / JERK
    need = stopping_distance(v0, vq) - vq * t_slow + FLOOR  # the queue moves meanwhile
    assert need < seen_at


def test_a_cut_in_at_a_short_gap_needs_gentle_braking_only() -> None:
    v, _ = _vehicles("stress_cutin")
    ego, cut = v["ego"], v["cut"]
    gap = _f(cut, "departPos") - LENGTH - _f(ego, "departPos")
    closing = _f(ego, "departSpeed") - _f(cut, "departSpeed")
    # to stop closing in within the gap (less the floor): a = closing^2 / (2 (gap - floor))
    assert closing**2 / (2.0 * (gap - FLOOR)) < 1.0  # 0.8 m/s^2


def test_a_stopped_car_in_the_lane_can_be_stopped_for() -> None:
    v, p = _vehicles("stress_stopped")
    ego = v["ego"]
    gap = _f(v["st"], "departPos") - LENGTH - _f(ego, "departPos")
    seen_at = min(gap, float(p["sensing_radius"]) - LENGTH)
    assert stopping_distance(_f(ego, "departSpeed")) + FLOOR < seen_at


@pytest.mark.sumo
@pytest.mark.parametrize("name", scenarios.STRESS_SCENARIOS)
def test_sumos_own_driver_avoids_every_stress_scenario(name: str) -> None:
    """Avoidable in SUMO too: its own driver (Krauss, collision-free by design) drives each
    with no contact, nominal and randomised."""
    for seed in (0, 1):
        s = run_scenario(RunConfig(scenarios.resolve_config(name), controller="sumo",
                                   seed=seed)).summary
        assert s["status"] == "completed", s["error"]
        assert s["collisions"] == 0 and s["sumo_collisions"] == 0, (name, seed)


@pytest.mark.sumo
def test_erpf_follows_the_braking_leader_because_it_predicts_the_braking() -> None:
    """stress_brake, seed 43 (a 30-35 m randomised gap): erpf with the braking-aware
    prediction has no contact and keeps more than 1 m; with constant velocity for every
    neighbour (the paper's prediction) it brakes too late and gently, then hard, and hits
    the leader."""
    def run(**overrides: str) -> dict:
        s = run_scenario(RunConfig(scenarios.resolve_config("stress_brake"),
                                   controller="erpf", seed=43, overrides=overrides)).summary
        assert s["status"] == "completed", s["error"]
        return s

    on, off = run(), run(brake_threshold="inf")
    assert on["collisions"] == 0 and on["min_clearance_m"] > 1.0
    assert off["collisions"] >= 1 and off["collisions_ego"] >= 1


@pytest.mark.sumo
def test_erpf_passes_the_braking_leader_at_its_start_clearance() -> None:
    """stress_brake, seed 24: erpf goes round the leader braking at 8 m/s^2 into the next
    lane, behind a car passing it there 1.5 m away. Its braking candidates keep the
    step-change bound, so the SQP never takes an unfiltered full step from one: it keeps
    about the 1.5 m it starts with (a ramp that jumped up to a_min / 2 from a harder
    braking sent it 0.4 m towards that car, to 1.01 m)."""
    s = run_scenario(RunConfig(scenarios.resolve_config("stress_brake"), controller="erpf",
                               seed=24)).summary
    assert s["status"] == "completed", s["error"]
    assert s["collisions"] == 0
    assert s["min_clearance_m"] > 1.45


def erpf_without_contact(name: str, seed: int, **overrides: str) -> dict:
    """The summary of an ``erpf`` run of scenario ``name``, checked to have run to its end
    without a collision."""
    s = run_scenario(RunConfig(scenarios.resolve_config(name), controller="erpf",
                               seed=seed, overrides=overrides)).summary
    assert s["status"] == "completed", s["error"]
    assert s["collisions"] == 0
    return s


@pytest.mark.sumo
def test_the_turned_floor_keeps_the_swinging_corner_off_the_car_beside() -> None:
    """stress_wall, seed 9: erpf brakes from 13 m/s to 3 m/s while it moves 1.2 m across
    its lane towards the car braking beside it in the next lane, at up to 0.19 rad. The
    road-aligned floor (the default) sees 1.5 m where the turned front corner comes to
    1.16 m; the turned floor (``floor_heading``) holds it further off."""
    turned = erpf_without_contact("stress_wall", 9, floor_heading="true")
    aligned = erpf_without_contact("stress_wall", 9)
    assert aligned["min_clearance_m"] < 1.2
    assert turned["min_clearance_m"] > 1.3


@pytest.mark.sumo
def test_erpf_stopping_at_the_wall_stops_straight_off_the_car_beside_it() -> None:
    """stress_wall, seed 31: erpf brakes for the wall from 6 m/s while moving 1.2 m across
    its lane at the heading bound, 0.2 rad. Straightening before the stop (the default) it
    turns back over its last metre and stands aligned with the road, about 1.41 m from the
    car stopped in the next lane. Without it, it stops turned 0.2 rad, and the corner its
    heading swings out comes to about 1.02 m of that car."""
    def run(**overrides: str):
        r = run_scenario(RunConfig(scenarios.resolve_config("stress_wall"),
                                   controller="erpf", seed=31, overrides=overrides))
        assert r.summary["status"] == "completed", r.summary["error"]
        assert r.summary["collisions"] == 0
        rest = r.steps[r.steps["v"] <= 1e-6]
        assert len(rest) >= 3  # it comes to rest
        return r.summary["min_clearance_m"], float(rest["psi"].abs().max())

    (clr_on, psi_on), (clr_off, psi_off) = run(), run(straighten_to_stop="false")
    assert psi_on < 0.01 and clr_on > 1.35
    assert psi_off > 0.15 and 0.9 < clr_off < clr_on - 0.2


@pytest.mark.sumo
def test_the_floor_spans_a_car_leaving_the_lane_ahead() -> None:
    """stress_queue, seed 35: at 12 m/s erpf comes up behind a queue car that is leaving
    the ego's lane for the next one, and passes it at the far edge of its lane. Its
    prediction has it at its new lane centre within 0.6 s; SUMO's driver eases in, so with
    the prediction's positions only (``floor_lateral_span=false``) the ego brakes late and
    the car's turned rear corner comes to about 1.91 m. Measured from where the car is now
    to where it is predicted (the default), the floor brakes in time: above 2 m."""
    off = erpf_without_contact("stress_queue", 35, floor_lateral_span="false")
    assert off["min_clearance_m"] < 1.95
    assert erpf_without_contact("stress_queue", 35)["min_clearance_m"] > 2.0


@pytest.mark.sumo
def test_the_stopping_floor_keeps_a_strong_speed_pull_off_the_wall() -> None:
    """stress_wall, seed 0, with the speed weight q_v = 0.2 (the re-tune's, four times the
    default): the risk term brakes at about 1.5 m/s^2 for the wall 145 m ahead, the floor's
    2 s see it 38 m before it at 21 m/s, and the emergency brake meets it at about 7 m/s.
    With ``floor_stop_decel`` the plan must be able to stop from the end of the floor's
    horizon, and the ego stops behind the wall."""
    fast = run_scenario(RunConfig(scenarios.resolve_config("stress_wall"), controller="erpf",
                                  seed=0, overrides={"q_v": "0.2"})).summary
    assert fast["status"] == "completed", fast["error"]
    assert fast["collisions"] > 0
    s = erpf_without_contact("stress_wall", 0, q_v="0.2", floor_stop_decel="4.8")
    assert s["min_clearance_m"] > 1.4
