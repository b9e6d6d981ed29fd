"""``erpf-sumo run`` end to end (in-process, real SUMO)."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from simhelpers import ego_xml, make_net, make_scenario

from erpf_sumo.cli import main

pytestmark = pytest.mark.sumo


def test_run_prints_the_summary_and_writes_outputs(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "run"
    fcd = tmp_path / "fcd.xml"
    rc = main(["run", "nets/overtake.sumocfg", "--controller", "sim-test", "--seed", "4",
               "--end", "3", "--out", str(out), "--set", "v_ref=25", "--set", "k_v=0.5",
               "--", "--fcd-output", str(fcd)])
    text = capsys.readouterr().out
    assert rc == 0
    lines = {ln.split()[0]: ln.split()[1:] for ln in text.splitlines() if ln.strip()}
    assert lines["collisions"] == ["0"] and lines["controller"] == ["sim-test"]
    assert lines["v_ref_mps"] == ["25"] and lines["seed"] == ["4"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steps"] == 29 and summary["v_ref_mps"] == 25.0
    assert len(pd.read_parquet(out / "steps.parquet")) == 29
    assert len(pd.read_parquet(out / "neighbours.parquet")) == 29
    # Everything after `--` reached SUMO: it wrote the FCD file with the ego in it.
    assert 'id="ego"' in fcd.read_text()


def test_bad_input_exits_2_with_one_line(capsys: pytest.CaptureFixture) -> None:
    assert main(["run", "nets/nope.sumocfg"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("erpf-sumo run: error: scenario 'nets/nope.sumocfg' not found")
    assert len(err.strip().splitlines()) == 1
    assert main(["run", "overtake", "--set", "v_ref"]) == 2
    assert "expected KEY=VALUE" in capsys.readouterr().err
    assert main(["run", "overtake", "--controller", "mpc", "--set", "nonsense=1"]) == 2
    assert "unknown parameter 'nonsense'. Scenario parameters: v_ref" in capsys.readouterr().err


def test_simulation_error_exits_3_and_keeps_partial_logs(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture) -> None:
    net = make_net(tmp_path, "short", lanes=1, width=3.5, length=250.0)
    cfg = make_scenario(tmp_path, "short", net, ego_xml(100, 0, 30, {"v_ref": 30}), end=20.0)
    out = tmp_path / "out"
    rc = main(["run", str(cfg), "--controller", "sim-test", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 3
    assert "simulation error: ego 'ego' reached the end of its route (edges hw)" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "error" and "reached the end" in summary["error"]
    steps = pd.read_parquet(out / "steps.parquet")
    assert summary["steps"] == len(steps) > 40


def test_list_params(capsys: pytest.CaptureFixture) -> None:
    assert main(["run", "--list-params", "--controller", "mpc"]) == 0
    out = capsys.readouterr().out
    assert "  v_ref = nan\n      [m/s] Reference speed of the ego." in out
    assert "  return_gap = 10.0" in out
    assert "Parameters of controller 'mpc'" in out and "  dt = 0.1" in out
    assert main(["run"]) == 2
    assert "CONFIG is missing" in capsys.readouterr().err
