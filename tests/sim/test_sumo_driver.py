"""The ``sumo`` baseline: the ego is driven by SUMO's own driver model (real SUMO runs)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from simhelpers import ego_xml, hdv_xml, make_net, make_scenario

from erpf_sumo.scenarios import resolve_config
from erpf_sumo.sim.runner import RunConfig, run_scenario

pytestmark = pytest.mark.sumo


def test_free_road_speed_is_sumos_krauss(tmp_path: Path) -> None:
    """On a free road, from 20 m/s with v_ref 28 m/s: SUMO's Krauss with sigma 0 speeds up
    at the vType's accel (SUMO's passenger default, 2.6 m/s^2: the test vType sets none) to
    the desired speed, v(t) = min(20 + 2.6 t, 28), and the ego's logged speed is that within
    0.1 m/s; it stays in its lane."""
    net = make_net(tmp_path, "one", lanes=2, width=3.5)
    cfg = make_scenario(tmp_path, "free", net, ego_xml(100.0, 0, 20.0, {"v_ref": 28}),
                        end=6.0)
    res = run_scenario(RunConfig(cfg, controller="sumo"))
    st = res.steps
    t = st["t"].to_numpy() - st["t"].iloc[0]
    np.testing.assert_allclose(st["v"].to_numpy(), np.minimum(20.0 + 2.6 * t, 28.0), atol=0.1)
    assert (st["status"] == "sumo").all()
    np.testing.assert_allclose(st["y"], 1.75, atol=1e-6)
    # the logged acceleration is what SUMO applied
    np.testing.assert_allclose(st["accel"].to_numpy()[:10], 2.6, atol=0.1)
    assert res.summary["collisions"] == 0


def test_sumo_driver_follows_a_slow_leader_without_contact(tmp_path: Path) -> None:
    """Behind a 15 m/s leader in a single lane, SUMO's driver slows to its speed and keeps a
    gap: no collision (Krauss is collision-free by construction)."""
    net = make_net(tmp_path, "one", lanes=1, width=3.5)
    cfg = make_scenario(tmp_path, "follow", net, "\n".join([
        ego_xml(100.0, 0, 25.0, {"v_ref": 28}), hdv_xml("lead", 160.0, 0, 15.0)]), end=15.0)
    res = run_scenario(RunConfig(cfg, controller="sumo"))
    assert res.summary["collisions"] == 0 and res.summary["sumo_collisions"] == 0
    assert res.steps["v"].iloc[-1] == pytest.approx(15.0, abs=0.5)


def test_sumo_driver_takes_no_parameters() -> None:
    from erpf_sumo.errors import UserError

    with pytest.raises(UserError, match="controller 'sumo' takes no parameters"):
        run_scenario(RunConfig(resolve_config("overtake"), controller="sumo",
                               overrides={"gamma": "3"}))
