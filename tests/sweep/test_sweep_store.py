"""Run keys, argument parsing and the Parquet result store (no simulation needed)."""

from __future__ import annotations

import pandas as pd
import pyarrow.parquet as pq
import pytest
from sweep_fakes import fake_run

from erpf_sumo.errors import UserError
from erpf_sumo.sweep.execute import execute_run
from erpf_sumo.sweep.spec import (
    RunSpec,
    build_matrix,
    parse_overrides,
    parse_seed_range,
    parse_vary,
)
from erpf_sumo.sweep.store import ResultStore


def test_param_hash_covers_parameters_but_not_seed() -> None:
    a = RunSpec("overtake", "erpf", 0, overrides=(("b", "2"), ("a", "1")))
    b = RunSpec("overtake", "erpf", 7, overrides=(("a", "1"), ("b", "2")))
    c = RunSpec("overtake", "erpf", 0, overrides=(("a", "1"), ("b", "3")))
    d = RunSpec("overtake", "erpf", 0, overrides=(("a", "1"), ("b", "2")), end=10.0)
    assert a.param_hash == b.param_hash  # order of --set and the seed do not matter
    assert len({a.param_hash, c.param_hash, d.param_hash}) == 3
    assert a.key == f"overtake__erpf__seed00000__{a.param_hash}"
    assert b.key.split("__")[2] == "seed00007"
    assert a.overrides == (("a", "1"), ("b", "2"))


@pytest.mark.parametrize(
    "kwargs, field",
    [({"scenario": "a/b"}, "scenario"), ({"controller": ""}, "controller"),
     ({"seed": -1}, "seed"), ({"end": 0.0}, "end"),
     ({"overrides": (("k", "1"), ("k", "2"))}, "overrides")],
)
def test_runspec_rejects_bad_fields(kwargs, field) -> None:
    base = {"scenario": "overtake", "controller": "erpf", "seed": 0}
    with pytest.raises(ValueError, match=f"RunSpec.{field}"):
        RunSpec(**{**base, **kwargs})


def test_build_matrix_order_and_size() -> None:
    specs = build_matrix(["s1", "s2"], ["c1", "c2", "c3"], range(4), overrides={"k": "v"})
    assert len(specs) == 24 and len({s.key for s in specs}) == 24
    assert [(s.scenario, s.controller, s.seed) for s in specs[:5]] == [
        ("s1", "c1", 0), ("s1", "c1", 1), ("s1", "c1", 2), ("s1", "c1", 3), ("s1", "c2", 0)]
    assert all(s.overrides == (("k", "v"),) for s in specs)


def test_vary_builds_one_parameter_set_per_combination() -> None:
    specs = build_matrix(["s"], ["mpc", "erpf"], [0], overrides={"v_ref": "30"},
                         vary={"erpf:gamma": ["1", "2"], "lam": ["0.5", "1"]})
    labels = [(s.controller, s.overrides_label()) for s in specs]
    assert labels == [
        ("mpc", "lam=0.5,v_ref=30"), ("mpc", "lam=1,v_ref=30"),
        ("erpf", "gamma=1,lam=0.5,v_ref=30"), ("erpf", "gamma=1,lam=1,v_ref=30"),
        ("erpf", "gamma=2,lam=0.5,v_ref=30"), ("erpf", "gamma=2,lam=1,v_ref=30")]
    assert len({s.key for s in specs}) == 6
    assert parse_vary(["erpf:gamma=1, 2", "lam=3"]) == {"erpf:gamma": ["1", "2"], "lam": ["3"]}
    for bad in (["gamma"], ["gamma="], ["=1,2"], ["g=1,1"], ["g=1", "g=2"], [":g=1"]):
        with pytest.raises(UserError, match="--vary"):
            parse_vary(bad)


def test_argument_parsers() -> None:
    assert parse_seed_range("3:7") == range(3, 7)
    for bad in ("7:3", "3", "a:b", "3:3"):
        with pytest.raises(UserError, match="--seed-range"):
            parse_seed_range(bad)
    assert parse_overrides(["erpf.gamma=2.0", " x = y=z "]) == {"erpf.gamma": "2.0", "x": "y=z"}
    for bad in (["novalue"], ["=3"], ["a=1", "a=2"]):
        with pytest.raises(UserError, match="--set"):
            parse_overrides(bad)


def test_store_roundtrip_temporaries_and_schema_unification(tmp_path) -> None:
    store = ResultStore(tmp_path).open()
    good = RunSpec("lane_change", "erpf", 3)
    # A failed run written before any success has none of the summary columns ...
    bad = execute_run(RunSpec("lane_change", "erpf", 1), _raise)
    assert not bad.ok and "ZeroDivisionError" in bad.row["error"]
    assert "_raise" in bad.row["traceback"] and bad.steps is None
    store.write(bad)
    store.write(execute_run(good, fake_run))
    # ... and a killed write leaves a hidden temporary, which readers ignore.
    (store.runs_dir / ".x.parquet.123.tmp").write_bytes(b"half a file")
    before = store.load_runs()  # reads a mixed-schema store right, before consolidation
    assert len(before) == 2 and before["mean_speed_mps"].notna().sum() == 1
    assert store.consolidate() == 1  # the failed run's file is rewritten with all columns
    df = pd.read_parquet(tmp_path / "runs")
    assert sorted(df["seed"]) == [1, 3]
    row = df.set_index("seed").loc[3]
    assert row["run_status"] == "ok" and row["mean_speed_mps"] > 0
    assert pd.isna(df.set_index("seed").loc[1, "mean_speed_mps"])
    # Steps carry the key columns; summary and log agree with a direct call.
    steps = pd.read_parquet(store.steps_dir / f"{good.key}.parquet")
    direct = fake_run(good)
    assert list(steps.columns[:6]) == ["run_key", "scenario", "controller", "seed",
                                       "param_hash", "overrides"]
    pd.testing.assert_frame_equal(steps[direct.steps.columns], direct.steps)
    assert row["min_clearance_m"] == direct.summary["min_clearance_m"]
    assert store.statuses() == {bad.spec.key: "failed", good.key: "ok"}
    assert store.open().remove_temporaries() == 0  # open() already removed it
    assert pq.read_schema(store.runs_dir / f"{bad.spec.key}.parquet").names == list(df.columns)


def _raise(spec):
    return 1 / 0
