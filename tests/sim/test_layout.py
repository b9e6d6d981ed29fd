"""Seeded scenario randomisation: initial HDV positions and speeds (erpf_sumo.sim.layout)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import norm
from simhelpers import ego_xml, hdv_xml, make_net, make_scenario

from erpf_sumo.errors import UserError
from erpf_sumo.scenarios import PAPER_SCENARIOS, resolve_config
from erpf_sumo.sim.layout import CANDIDATES, Layout, draw_jitter, read_layout
from erpf_sumo.sim.params import ScenarioParams
from erpf_sumo.sim.runner import RunConfig, SimContext, run_scenario
from erpf_sumo.sim.scenario import read_scenario


def _layout(lane: list[str], pos: list[float], ego: int = 0, speed: float = 20.0) -> Layout:
    n = len(pos)
    return Layout(tuple(f"v{i}" for i in range(n)), np.arange(n) == ego, np.asarray(lane),
                  np.asarray(pos, float), np.full(n, 5.0), np.full(n, 3000.0),
                  np.full(n, 50.0), np.full(n, speed), np.full(n, speed / 50))


def _bundled_layout(name: str) -> Layout:
    files = read_scenario(resolve_config(name))
    assert files.net_file is not None
    roots = [(p, ET.parse(p).getroot()) for p in files.route_files]
    return read_layout(roots, files.net_file, "ego", files.ego_depart)[0]


def _gaps(layout: Layout, pos: np.ndarray) -> np.ndarray:
    fol, lead = layout.pairs()
    return pos[lead] - layout.length[lead] - pos[fol]


# ---------------------------------------------------------------------------- pure draws
def test_uniform_bounds_ego_fixed_and_moments() -> None:
    lay = _layout(["a", "a", "b", "b"], [100.0, 160.0, 130.0, 200.0])
    draws = [draw_jitter(lay, 5.0, 1.5, 2.5, "uniform", np.random.default_rng(s))
             for s in range(2000)]
    dx = np.array([d.dx for d in draws])
    dv = np.array([d.dv for d in draws])
    assert np.all(dx[:, 0] == 0) and np.all(dv[:, 0] == 0)  # the ego
    assert np.abs(dx).max() <= 5.0 and np.abs(dv).max() <= 1.5
    # U(-J, J): std J / sqrt(3); the spacing here never rejects, so nothing biases it.
    assert dx[:, 1:].std() == pytest.approx(5.0 / math.sqrt(3), rel=0.03)
    assert dv[:, 1:].std() == pytest.approx(1.5 / math.sqrt(3), rel=0.03)
    assert abs(dx[:, 1:].mean()) < 0.1
    # Speeds: departSpeed + dv; speedFactor + dv / lane speed (desired speed + dv).
    d = draws[7]
    np.testing.assert_allclose(d.speed, 20.0 + d.dv)
    np.testing.assert_allclose(d.speed_factor * 50.0, 20.0 + d.dv)
    np.testing.assert_allclose(d.pos, lay.pos + d.dx)


def test_normal_is_truncated_at_the_bound() -> None:
    lay = _layout(["a", "b"], [100.0, 160.0])
    dx = np.array([draw_jitter(lay, 4.0, 0.0, 2.5, "normal", np.random.default_rng(s)).dx[1]
                   for s in range(4000)])
    assert np.abs(dx).max() <= 4.0
    # std of N(0, (J/2)^2) truncated at +-2 sigma: sigma sqrt(1 - 2 * 2 phi(2) / (2 Phi(2) - 1))
    sigma = 2.0
    factor = math.sqrt(1 - 4 * norm.pdf(2) / (2 * norm.cdf(2) - 1))
    assert dx.std() == pytest.approx(sigma * factor, rel=0.04)
    assert abs(dx.mean()) < 0.1


def test_tight_lane_keeps_order_and_gap_over_many_seeds() -> None:
    # Bumper gaps of 4 m and +-6 m jitter: most candidates collide; the chosen one never.
    lay = _layout(["a"] * 4 + ["b"], [100.0, 109.0, 118.0, 127.0, 105.0], ego=1)
    for s in range(500):
        d = draw_jitter(lay, 6.0, 0.0, 2.5, "uniform", np.random.default_rng(s))
        assert np.all(np.diff(d.pos[:4]) > 0)
        assert _gaps(lay, d.pos).min() >= 2.5 - 1e-9
        assert d.dx[1] == 0.0
    # Only where every candidate fails: a clear error naming the parameters.
    with pytest.raises(UserError, match="init_pos_jitter=40.0 m is too large.*init_min_gap"):
        draw_jitter(_layout(["a"] * 6, [100.0 + 8 * i for i in range(6)]), 40.0, 0.0, 2.5,
                    "uniform", np.random.default_rng(0))


def test_nominal_gap_below_min_gap_is_kept_not_refused() -> None:
    lay = _layout(["a", "a"], [100.0, 106.0])  # bumper gap 1 m < init_min_gap 2.5 m
    d = draw_jitter(lay, 3.0, 0.0, 2.5, "uniform", np.random.default_rng(1))
    assert _gaps(lay, d.pos).min() >= 1.0 - 1e-9


def test_generator_advances_by_a_fixed_number_of_draws() -> None:
    lay = _layout(["a"] * 4, [100.0, 109.0, 118.0, 127.0])
    rng = np.random.default_rng(3)
    draw_jitter(lay, 6.0, 1.0, 2.5, "uniform", rng)
    ref = np.random.default_rng(3)
    ref.random((CANDIDATES, 4))
    ref.random((CANDIDATES, 4))
    assert rng.random() == ref.random()


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_bundled_layouts_never_overlap(name: str) -> None:
    lay = _bundled_layout(name)
    p = ScenarioParams().with_values(read_scenario(resolve_config(name)).ego_params, "file")
    assert p.init_pos_jitter == 5.0 and p.init_speed_jitter == 1.5
    nominal = _gaps(lay, lay.pos)
    for s in range(1, 1001):
        d = draw_jitter(lay, p.init_pos_jitter, p.init_speed_jitter, p.init_min_gap,
                        p.init_jitter_dist, np.random.default_rng(s))
        gaps = _gaps(lay, d.pos)
        assert gaps.min() >= min(2.5, nominal.min()) - 1e-9
        assert np.all(d.speed >= 0)


# ---------------------------------------------------------------------------- validation
@pytest.mark.parametrize(("key", "value", "match"), [
    ("init_pos_jitter", "-1", "'init_pos_jitter' must be >= 0"),
    ("init_speed_jitter", "nan", "'init_speed_jitter' must be >= 0"),
    ("init_min_gap", "-0.5", "'init_min_gap' must be >= 0"),
    ("init_jitter_dist", "gauss", "'init_jitter_dist' must be one of uniform, normal"),
    ("hdv_sigma", "1.5", r"'hdv_sigma' must be in \[0, 1\]"),
    ("init_pos_jitter", "five", "'init_pos_jitter' needs a float"),
])
def test_parameter_validation(key: str, value: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        ScenarioParams().with_values({key: value})


def test_bad_value_through_the_runner_is_a_user_error() -> None:
    with pytest.raises(UserError, match="init_jitter_dist"):
        run_scenario(RunConfig(resolve_config("overtake"), controller="sim-test",
                               overrides={"init_jitter_dist": "x"}))


# ---------------------------------------------------------------------------- real SUMO
class _Starts:
    """Hook: every vehicle's lane, front position, speed, speed factor and sigma at start."""

    def __init__(self) -> None:
        self.state: dict[str, tuple[str, float, float, float, float]] = {}

    def on_start(self, ctx: SimContext) -> None:
        v = ctx.traci.vehicle
        self.state = {i: (v.getLaneID(i), v.getLanePosition(i), v.getSpeed(i),
                          v.getSpeedFactor(i), v.getImperfection(i)) for i in v.getIDList()}

    def before_step(self, ctx: SimContext) -> None:
        pass


def _starts(name: str, seed: int, **overrides: str) -> tuple[dict, dict]:
    hook = _Starts()
    res = run_scenario(RunConfig(resolve_config(name), controller="sim-test", seed=seed,
                                 end=0.5, overrides=overrides), hooks=[hook])
    return hook.state, res.summary


@pytest.mark.sumo
@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_seeds_give_bounded_distinct_layouts(name: str) -> None:
    nominal, s0 = _starts(name, 0)
    assert s0["init_layout"] == "nominal"
    lay = _bundled_layout(name)
    for i, vid in enumerate(lay.ids):  # seed 0 is exactly the file's layout
        assert nominal[vid][1] == pytest.approx(lay.pos[i], abs=1e-9)
        assert nominal[vid][2] == pytest.approx(lay.speed[i], abs=1e-9)
    seen = []
    for seed in (1, 2, 3):
        st, summ = _starts(name, seed)
        assert summ["init_layout"] == "randomised"
        assert (summ["init_pos_jitter_m"], summ["init_speed_jitter_mps"]) == (5.0, 1.5)
        assert st["ego"][:3] == nominal["ego"][:3]  # the ego is never jittered
        dx = np.array([st[v][1] - nominal[v][1] for v in lay.ids if v != "ego"])
        dv = np.array([st[v][2] - nominal[v][2] for v in lay.ids if v != "ego"])
        dsf = np.array([(st[v][3] - nominal[v][3]) * 50.0 for v in lay.ids if v != "ego"])
        assert np.abs(dx).max() <= 5.0 + 1e-6 and np.abs(dv).max() <= 1.5 + 1e-6
        np.testing.assert_allclose(dsf, dv, atol=1e-4)  # desired speed moved with it (6 digits)
        assert np.abs(dx).min() > 0 and np.abs(dv).min() > 0
        assert all(st[v][0] == nominal[v][0] for v in lay.ids)  # same lanes
        # No overlap: per lane, consecutive front positions differ by > length + 2.5 m.
        for lane in {st[v][0] for v in st}:
            front = np.sort([st[v][1] for v in st if st[v][0] == lane])
            assert np.all(np.diff(front) >= 5.0 + 2.5 - 1e-6)
        seen.append(dx)
    assert not np.allclose(seen[0], seen[1]) and not np.allclose(seen[1], seen[2])


@pytest.mark.sumo
def test_jitter_zero_is_the_nominal_layout_for_every_seed() -> None:
    nominal, _ = _starts("highway3", 0)
    st, summ = _starts("highway3", 9, init_pos_jitter="0", init_speed_jitter="0")
    assert summ["init_layout"] == "nominal"
    # The ego's speedFactor is SUMO's own draw (its vType has a speedDev; the ego ignores
    # it, being moved by the runner), so it is left out.
    drop = lambda d: {k: v[:3] + v[4:] if k == "ego" else v for k, v in d.items()}  # noqa: E731
    assert drop(st) == drop(nominal)


@pytest.mark.sumo
def test_hdv_sigma_is_written_into_the_hdv_types_only() -> None:
    st, _ = _starts("overtake", 0, hdv_sigma="0.2")
    assert st["lv"][4] == pytest.approx(0.2) and st["ego"][4] == 0.0
    st, _ = _starts("overtake", 0)
    assert st["lv"][4] == pytest.approx(0.5)  # the vType's own


@pytest.mark.sumo
def test_same_seed_identical_across_processes() -> None:
    code = (
        "import hashlib, json, sys\n"
        "import pandas as pd\n"
        "from erpf_sumo.scenarios import resolve_config\n"
        "from erpf_sumo.sim.runner import RunConfig, run_scenario\n"
        "r = run_scenario(RunConfig(resolve_config('uncertain_hdvs'), controller='mpc', "
        "seed=int(sys.argv[1]), end=6.0))\n"
        "s = {k: v for k, v in r.summary.items() if 'time' not in k and k != 'config'}\n"
        "h = hashlib.sha256(pd.util.hash_pandas_object(r.neighbours, index=True).values)\n"
        "h.update(pd.util.hash_pandas_object(r.steps.drop(columns=['solve_time_s']), "
        "index=True).values)\n"
        "print(json.dumps({'summary': s, 'hash': h.hexdigest()}, sort_keys=True, "
        "default=str))\n"
    )
    out = [json.loads(subprocess.run([sys.executable, "-c", code, str(seed)], check=True,
                                     capture_output=True, text=True).stdout)
           for seed in (4, 4, 5)]
    assert out[0] == out[1]
    assert out[0]["summary"]["init_layout"] == "randomised"
    assert out[0]["hash"] != out[2]["hash"]


@pytest.mark.sumo
def test_non_numeric_depart_pos_is_refused_when_jittering(tmp_path: Path) -> None:
    net = make_net(tmp_path, "two", lanes=2, width=3.5)
    cfg = make_scenario(tmp_path, "rnd", net, "\n".join([
        ego_xml(100.0, 0, 20.0, {"v_ref": 20, "lane_policy": "keep"}),
        hdv_xml("h", 150.0, 1, 20.0).replace('departPos="150.0"', 'departPos="random"')]))
    with pytest.raises(UserError, match=r"vehicle 'h' needs a numeric departPos.*'random'"):
        run_scenario(RunConfig(cfg, controller="sim-test", seed=1,
                               overrides={"init_pos_jitter": "3"}))
    # Seed 0 keeps the file as it is, so SUMO's own departPos="random" is fine there.
    res = run_scenario(RunConfig(cfg, controller="sim-test", seed=0,
                                 overrides={"init_pos_jitter": "3"}))
    assert res.summary["status"] == "completed"


def test_route_files_after_double_dash_are_refused_when_randomising() -> None:
    with pytest.raises(UserError, match="route files given after -- cannot be randomised"):
        run_scenario(RunConfig(resolve_config("overtake"), controller="sim-test", seed=2,
                               sumo_args=("--route-files", "x.rou.xml")))


@pytest.mark.sumo
def test_vehicles_departing_later_keep_their_file_state(tmp_path: Path) -> None:
    net = make_net(tmp_path, "two", lanes=2, width=3.5)
    late = hdv_xml("late", 400.0, 1, 20.0).replace('depart="0"', 'depart="1.0"')
    cfg = make_scenario(tmp_path, "late", net, "\n".join([
        ego_xml(100.0, 0, 20.0, {"v_ref": 20, "lane_policy": "keep"}),
        hdv_xml("h", 150.0, 1, 20.0), late]), end=1.5)

    class Late:
        pos: dict[str, float] = {}

        def on_start(self, ctx: SimContext) -> None:
            self.pos["h"] = ctx.traci.vehicle.getLanePosition("h")

        def before_step(self, ctx: SimContext) -> None:
            ids = ctx.traci.vehicle.getIDList()
            if "late" in ids and "late" not in self.pos:
                self.pos["late"] = ctx.traci.vehicle.getLanePosition("late")

    hook = Late()
    run_scenario(RunConfig(cfg, controller="sim-test", seed=5,
                           overrides={"init_pos_jitter": "4"}), hooks=[hook])
    assert 0 < abs(hook.pos["h"] - 150.0) <= 4.0
    assert hook.pos["late"] == pytest.approx(400.0, abs=1e-9)
