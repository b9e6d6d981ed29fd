"""The ego's plant in SUMO turns like a car: no sideways motion at rest, and its heading turns
by at most TURN_CURVATURE per metre driven, read back from SUMO's own FCD output."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from simhelpers import ego_xml, make_net, make_scenario

from erpf_sumo.control import make_controller
from erpf_sumo.sim.coupling import TURN_CURVATURE
from erpf_sumo.sim.runner import RunConfig, run_scenario

pytestmark = pytest.mark.sumo


def _ego_track(fcd: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x, y [m] of the front bumper and heading to the road [rad] per SUMO step, from FCD
    (the test net runs due east: SUMO angle 90 degrees is along the road)."""
    xs, ys, psi = [], [], []
    for ts in ET.parse(fcd).getroot().iter("timestep"):
        for v in ts.iter("vehicle"):
            if v.get("id") == "ego":
                xs.append(float(v.get("x")))
                ys.append(float(v.get("y")))
                psi.append(math.radians(90.0 - float(v.get("angle"))))
    return np.array(xs), np.array(ys), np.array(psi)


def _run(tmp_path: Path, name: str, speed: float, accel: float, v_lat: float):
    net = make_net(tmp_path, "one", lanes=3, width=3.5)
    cfg = make_scenario(tmp_path, name, net, ego_xml(50.0, 1, speed, {"v_ref": speed}),
                        end=3.0)
    fcd = tmp_path / f"{name}.fcd.xml"
    res = run_scenario(RunConfig(cfg, controller="sim-test",
                                 overrides={"accel": str(accel), "v_lat": str(v_lat)},
                                 sumo_args=("--fcd-output", str(fcd))))
    assert res.summary["status"] == "completed", res.summary["error"]
    return res, _ego_track(fcd)


def test_no_sideways_motion_at_standstill(tmp_path: Path) -> None:
    """Standing still, a command of 1 m/s sideways moves the ego by nothing: a car at rest
    cannot turn (SUMO's own positions, to 1e-6 m)."""
    res, (x, y, psi) = _run(tmp_path, "rest", 0.0, 0.0, 1.0)
    assert len(y) >= 25
    np.testing.assert_allclose(y, y[0], atol=1e-6)
    np.testing.assert_allclose(x, x[0], atol=1e-6)
    np.testing.assert_allclose(psi, 0.0, atol=1e-6)
    assert res.summary["turn_limited_steps"] >= 25


def test_the_heading_turns_by_at_most_the_turn_curvature_per_metre(tmp_path: Path) -> None:
    """At 2 m/s a command of 0.4 m/s sideways (a heading of atan(0.2) = 0.197 rad) turns the
    ego at the car's limit, 0.2 rad per metre: 0.04 rad per 0.1 s step, so the heading
    ramps up over five steps (SUMO's FCD angle), then holds, and the ego moves along it."""
    res, (x, y, psi) = _run(tmp_path, "turn", 2.0, 0.0, 0.4)
    target = math.atan2(0.4, 2.0)
    # the front bumper's path: arc length per step, from SUMO's positions
    ds = np.hypot(np.diff(x), np.diff(y))
    dpsi = np.abs(np.diff(psi))
    assert np.all(dpsi <= TURN_CURVATURE * ds + 1e-4)  # FCD angles are rounded to 1e-2 deg
    assert dpsi[:4].min() == pytest.approx(TURN_CURVATURE * 0.2, abs=2e-3)  # at the limit
    assert psi[-1] == pytest.approx(target, abs=1e-3)
    assert int(np.argmax(psi > target - 1e-3)) in (5, 6)
    assert res.summary["turn_limited_steps"] in (4, 5)
    # once turned, the lateral speed is the commanded one: 0.4 m/s
    assert (y[-1] - y[-6]) / 0.5 == pytest.approx(0.4, abs=1e-3)


def test_the_controller_sees_the_plants_heading(tmp_path: Path, monkeypatch) -> None:
    """Observation.ego_psi is the heading the plant reached: at 2 m/s under a command of
    0.4 m/s sideways it ramps by 0.2 rad/m x 0.2 m = 0.04 rad per step to atan(0.2)."""
    cls = type(make_controller("sim-test"))
    seen: list[float] = []
    step = cls.step

    def record(self, obs):
        seen.append(obs.ego_psi)
        return step(self, obs)

    monkeypatch.setattr(cls, "step", record)
    _run(tmp_path, "seen", 2.0, 0.0, 0.4)
    k = np.arange(len(seen))
    np.testing.assert_allclose(seen, np.minimum(0.04 * k, math.atan2(0.4, 2.0)), atol=1e-9)
