"""Bad input and faults: each gets a clear message; partial logs survive a mid-run fault."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from simhelpers import ego_xml, hdv_xml, make_net, make_scenario

from erpf_sumo.errors import UserError
from erpf_sumo.scenarios import resolve_config
from erpf_sumo.sim.runner import RunConfig, SimContext, SimulationError, run_scenario

pytestmark = pytest.mark.sumo


@pytest.fixture(scope="module")
def net(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_net(tmp_path_factory.mktemp("net"), "two", lanes=2, width=3.5, length=400.0)


def scenario(net: Path, name: str, vehicles: list[str], end: float = 5.0) -> Path:
    folder = net.parent / name
    folder.mkdir()
    (folder / net.name).write_bytes(net.read_bytes())
    return make_scenario(folder, name, folder / net.name, "\n".join(vehicles), end=end)


def run(cfg: Path, **kw) -> object:
    return run_scenario(RunConfig(cfg, controller="sim-test", **kw.pop("rc", {})), **kw)


def test_missing_config(tmp_path: Path) -> None:
    with pytest.raises(UserError, match=r"SUMO config '.*nope.sumocfg' not found"):
        run(tmp_path / "nope.sumocfg")
    with pytest.raises(UserError, match=r"scenario 'nets/nope.sumocfg' not found \(tried .*"
                                        r"sumo_nets/nope.sumocfg\).*highway3"):
        resolve_config("nets/nope.sumocfg")


def test_malformed_route_file_names_file_and_line(net: Path) -> None:
    cfg = scenario(net, "bad", [ego_xml(100, 0, 20), '    <vehicle id="x" '])
    with pytest.raises(UserError, match=r"bad.rou.xml: malformed XML at line 10, column 1: "
                                        r"not well-formed \(invalid token\)$"):
        run(cfg)


def test_malformed_config_names_file_and_line(net: Path, tmp_path: Path) -> None:
    cfg = tmp_path / "broken.sumocfg"
    cfg.write_text("<configuration>\n  <input>\n    <net-file value='x.net.xml'>\n"
                   "</configuration>\n")
    with pytest.raises(UserError, match=r"broken.sumocfg: malformed XML at line 4"):
        run(cfg)


def test_sumo_semantic_error_is_reported(net: Path) -> None:
    cfg = scenario(net, "badroute", [ego_xml(100, 0, 20)])
    route = cfg.with_suffix("").with_suffix(".rou.xml")
    route.write_text(route.read_text().replace('edges="hw"', 'edges="nowhere"'))
    with pytest.raises(UserError, match=r"SUMO could not load .*badroute.sumocfg: The edge "
                                        r"'nowhere' within the route 'r' is not known"):
        run(cfg)


def test_no_ego_lists_the_vehicles(net: Path) -> None:
    cfg = scenario(net, "noego", [hdv_xml("a", 100, 0, 10), hdv_xml("b", 150, 0, 10)])
    with pytest.raises(UserError, match=r"no vehicle 'ego' in .*noego.rou.xml \(vehicles "
                                        r"found: a, b\); name the ego with --ego ID"):
        run(cfg)
    res = run(cfg, rc={"ego_id": "b"})  # --ego names another vehicle: it becomes the ego
    assert res.summary["status"] == "completed"
    assert set(res.neighbours["id"]) == {"a"}


def test_ego_blocked_at_insertion(net: Path) -> None:
    # Without insertionChecks="none" SUMO refuses to insert the ego on top of an HDV.
    cfg = scenario(net, "blocked", [hdv_xml("a", 100, 0, 10),
                                    ego_xml(102, 0, 10, checks=True)])
    with pytest.raises(SimulationError, match=r"ego 'ego' is not in the simulation at "
                                              r"t=0.10 s .*insertionChecks") as info:
        run(cfg)
    s = info.value.partial.summary
    assert s["status"] == "error" and s["steps"] == 0 and s["collisions"] == 0
    assert s["min_clearance_m"] is None and "insertionChecks" in s["error"]


class _Remove:
    def __init__(self, victim: str | None, at: float) -> None:
        self.victim, self.at, self.done = victim, at, False

    def on_start(self, ctx: SimContext) -> None:
        pass

    def before_step(self, ctx: SimContext) -> None:
        if not self.done and ctx.time >= self.at:
            ctx.traci.vehicle.remove(self.victim or ctx.ego_id)
            self.done = True


def test_ego_removed_mid_run_keeps_partial_logs(net: Path) -> None:
    cfg = scenario(net, "removed", [ego_xml(100, 0, 20), hdv_xml("a", 150, 1, 20)])
    with pytest.raises(SimulationError, match=r"ego 'ego' was removed from the simulation at "
                                              r"t=1.00 s") as info:
        run(cfg, hooks=[_Remove(None, 0.95)])
    part = info.value.partial
    assert part is not None and part.summary["status"] == "error"
    assert "was removed" in part.summary["error"]
    assert 8 <= len(part.steps) <= 10 and len(part.neighbours) == len(part.steps)


def test_ego_reaching_the_end_of_the_road(net: Path) -> None:
    # 400 m road, ego at 100 m doing 30 m/s: the end (399 m) comes after ~10 s.
    cfg = scenario(net, "short", [ego_xml(100, 0, 30, {"v_ref": 30})], end=20.0)
    with pytest.raises(SimulationError, match=r"reached the end of its route \(edges hw\) at "
                                              r"t=10.00 s \(its front would be at road "
                                              r"x=(39|40)\d.\d m; the route ends at x=400.0 m\)"
                                              r".*--end") as info:
        run(cfg)
    assert info.value.partial is not None and len(info.value.partial.steps) > 90


def test_neighbour_vanishing_mid_run_is_handled(net: Path) -> None:
    cfg = scenario(net, "vanish", [ego_xml(100, 0, 20), hdv_xml("a", 130, 1, 20),
                                   hdv_xml("b", 160, 0, 25)])
    res = run(cfg, hooks=[_Remove("a", 1.0)])
    assert res.summary["status"] == "completed"
    seen = res.neighbours.groupby("id")["t"].max()
    assert seen["a"] == pytest.approx(1.0) and seen["b"] > 4.5


def test_sumo_raising_mid_run(net: Path) -> None:
    class Bad:
        def on_start(self, ctx: SimContext) -> None:
            pass

        def before_step(self, ctx: SimContext) -> None:
            if ctx.time > 0.45:
                ctx.traci.vehicle.setSpeed("ghost", 1.0)

    cfg = scenario(net, "raise", [ego_xml(100, 0, 20)])
    with pytest.raises(SimulationError, match=r"SUMO raised at t=0.50 s: .*ghost") as info:
        run(cfg, hooks=[Bad()])
    assert len(info.value.partial.steps) == 5


def test_unknown_set_name_lists_valid_ones(net: Path) -> None:
    cfg = resolve_config("overtake")
    with pytest.raises(UserError, match=r"--set: unknown parameter 'vref'. Scenario parameters: "
                                        r"v_ref, home_lane, .* Parameters of controller 'mpc': "):
        run_scenario(RunConfig(cfg, controller="mpc", overrides={"vref": "3"}))
    with pytest.raises(UserError, match=r"'target_lane' needs a int"):
        run_scenario(RunConfig(cfg, controller="mpc", overrides={"target_lane": "x"}))


def test_unknown_ego_param_in_route_file(net: Path) -> None:
    cfg = scenario(net, "badparam", [ego_xml(100, 0, 20, {"warp_speed": 9})])
    with pytest.raises(UserError, match=r"badparam.rou.xml: <param> of 'ego': unknown "
                                        r"parameter 'warp_speed'. Scenario parameters: v_ref"):
        run_scenario(RunConfig(cfg, controller="mpc"))
    # A controller registered outside the built-in module checks its own parameters.
    with pytest.raises(UserError, match=r"controller 'sim-test': .*'warp_speed'.*\(scenario "
                                        r"parameters: v_ref"):
        run(cfg)


def test_unknown_controller() -> None:
    with pytest.raises(UserError, match=r"unknown controller 'nope'; valid controllers: .*mpc"):
        run_scenario(RunConfig(resolve_config("overtake"), controller="nope"))


def test_control_period_not_a_multiple_of_the_step(net: Path) -> None:
    with pytest.raises(UserError, match=r"control_period 0.15 s must be a whole multiple of "
                                        r"SUMO's step length 0.1 s"):
        run_scenario(RunConfig(resolve_config("overtake"), controller="sim-test",
                               overrides={"control_period": "0.15"}))


def test_lane_outside_the_net(net: Path) -> None:
    cfg = scenario(net, "lane9", [ego_xml(100, 0, 20, {"lane_policy": "fixed",
                                                       "target_lane": 5})])
    with pytest.raises(UserError, match=r"'target_lane' = 5 is not a lane of edge 'hw', the "
                                        r"first of the ego's route \(lanes 0..1\)"):
        run(cfg)


def test_gui_without_display(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(UserError, match=r"--gui needs a graphical display"):
        run_scenario(RunConfig(resolve_config("overtake"), controller="sim-test", gui=True))


def test_sumo_seed_after_dashes_is_refused() -> None:
    with pytest.raises(UserError, match=r"set the seed with erpf-sumo's --seed N"):
        run_scenario(RunConfig(resolve_config("overtake"), controller="sim-test",
                               sumo_args=("--seed", "3")))


def test_controller_exception_keeps_partial_logs(net: Path) -> None:
    from erpf_sumo.control.base import available, register

    class Boom:
        name = "sim-boom"

        def __init__(self) -> None:
            self.n = 0

        def reset(self) -> None:
            self.n = 0

        def step(self, obs):
            self.n += 1
            if self.n > 3:
                raise RuntimeError("matrix not positive definite")
            from erpf_sumo.control.base import Command

            return Command(0.0, 0.0, np.zeros((1, 3)))

    if "sim-boom" not in available():
        register("sim-boom")(Boom)
    cfg = scenario(net, "boom", [ego_xml(100, 0, 20)])
    with pytest.raises(SimulationError, match=r"controller 'sim-boom' failed at t=0.40 s: "
                                              r"RuntimeError: matrix not positive definite"
                       ) as info:
        run_scenario(RunConfig(cfg, controller="sim-boom"))
    assert len(info.value.partial.steps) == 3
    assert isinstance(info.value.__cause__, RuntimeError)


def test_sumo_device_params_on_the_ego_are_left_to_sumo(net: Path, tmp_path: Path) -> None:
    out = tmp_path / "ssm.xml"
    cfg = scenario(net, "ssm", [ego_xml(100, 0, 20, {"has.ssm.device": "true",
                                                     "device.ssm.file": str(out)}),
                                hdv_xml("a", 140, 0, 10)])
    res = run(cfg)
    assert res.summary["status"] == "completed"
    assert "<conflict" in out.read_text() or "<SSMLog" in out.read_text()
