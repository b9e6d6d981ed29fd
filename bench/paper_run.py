"""The paper's comparison: tune, evaluate on held-out seeds and the stress suite, study.

Subcommands (``python bench/paper_run.py SUB --out DIR``; ``make paper`` runs ``all``):

``tune``
    Every controller's grids on the five paper scenarios and the tuning seeds
    :data:`TUNE_SEEDS` (1000-1019), picked by the lexicographic rule of :func:`rank` (fewest
    collisions, then fewest runs with a minimum clearance below 2 m, then the highest mean
    speed ratio), in the five :data:`STAGES` (a beam search: the :data:`BEAM` best sets
    of a stage go on to the next): the controller's own key parameters
    (:data:`GRIDS`; the RPF controllers also with the clearance metric, :data:`CLEARANCE`),
    then :data:`STAGE2` and :data:`STAGE3` (the same for every controller), then erpf's
    response to a critical EF (:data:`EF_STAGE`), then a second pass over the key
    parameter (:func:`_stage5`), each on top of the previous pick. The
    start is the untuned dataclass defaults (:func:`untuned_base`), so a re-tune does not
    start from its own result. Writes ``DIR/tune.csv`` and ``DIR/tune_choice.json``. Not
    part of ``all``: the picks are frozen as each controller's defaults in
    ``erpf_sumo.control.controllers.TUNED_DEFAULTS``.
``eval``
    Every controller with its (tuned) defaults on the held-out seeds 0..N-1 (default 200,
    disjoint from the tuning seeds), then ``erpf-sumo report``.
``study``
    ``erpf`` (its tuned defaults) with one parameter changed at a time (:data:`STUDY`) on
    seeds 0..19, one store per parameter, and the figures ``DIR/study_<key>.png``
    (collisions, mean speed ratio, 5th-percentile minimum clearance and RMS jerk against
    the value, one line per scenario).
``stress``
    Every controller, ``sumo`` included, on the five emergencies of the stress suite and
    seeds 0..N-1 (default 50), into ``DIR/stress``, and their table (``bench/stress_table.py``,
    the table of docs/sim.md) into ``DIR/stress_table.md``.
``all``
    ``eval``, ``stress``, ``study``, then ``limits``.
``limits``
    From the ``eval`` store: per scenario, the share of erpf's control steps behind a
    blocking leader, that leader's speed and erpf's speed otherwise (``traffic_limits``).

Failed runs are stored as failed by the sweep and counted in the tables; they never stop
the report.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from erpf_sumo.control.controllers import BUILTIN
from erpf_sumo.control.params import CLEARANCE_GOAL
from erpf_sumo.scenarios import PAPER_SCENARIOS, STRESS_SCENARIOS

SCENARIOS = PAPER_SCENARIOS
CONTROLLERS = (*BUILTIN, "sumo")
TUNABLE = BUILTIN  # `sumo` is SUMO's own driver: nothing of ours to tune
TUNE_SEEDS = range(1000, 1020)
CLEARANCE_M = CLEARANCE_GOAL  # [m] the clearance goal of the lexicographic rule

#: The RPF distance metric offered to every RPF controller in its stage-1 grid, next to
#: the footprint metric: the gap between the footprints, with d_safe = 2.5 m of side
#: clearance and a 0.5 s headway in the longitudinal reach (values from an exploration
#: with erpf on the tuning seeds; docs/results.md).
CLEARANCE: dict[str, list[str]] = {"distance": ["clearance"], "d_safe": ["2.5"],
                                   "headway": ["0.5"]}
_GAMMA = ["20", "40", "80"]

#: Tuning grids: the 1-3 key parameters of each controller. A grid is a list of
#: Cartesian products whose union is run (so that the footprint metric's d_safe values and
#: the clearance metric's are not crossed).
GRIDS: dict[str, list[dict[str, list[str]]]] = {
    "mpc": [{"q_v": ["0.05", "0.2"], "q_y": ["0.5", "2"]}],
    "rpf": [{"gamma": _GAMMA, "d_safe": ["5", "7"]}, {"gamma": _GAMMA, **CLEARANCE}],
    "erpf-basic": [{"gamma": _GAMMA, "lam": ["1", "2"]},
                   {"gamma": _GAMMA, "lam": ["1", "2"], **CLEARANCE}],
    "cbf": [{"kappa": ["0.1", "0.2", "0.4"], "d0_y": ["0.8", "1.5"]}],
    "erpf": [{"gamma": _GAMMA, "d_safe": ["5", "7"], "vy_max": ["2", "3"]},
             {"gamma": _GAMMA, "vy_max": ["2", "3"], **CLEARANCE}],
}

#: Stage 2, the same for every controller, on top of its stage-1 pick: the lateral speed
#: bound and whether the multi-start may start lane changes of its own.
STAGE2: dict[str, list[str]] = {"vy_max": ["2", "3"], "multi_start_lanes": ["all", "target"]}

#: Stage 3, the same for every controller: the speed-tracking weight (0.05, the default,
#: is the previous pick itself).
STAGE3: dict[str, list[str]] = {"q_v": ["0.2", "0.5"]}

#: Stage 4, erpf only (the controller with the adaptive EF): the paper's response to a
#: critical neighbour ahead, braking pulses (ef_brake [m/s^2]) and the in-lane shift
#: (ef_shift [m]); the previous pick (both off) stays a candidate.
EF_STAGE: dict[str, list[dict[str, list[str]]]] = {
    "erpf": [{"ef_brake": ["0.5", "1"], "ef_shift": ["0", "0.3"]}],
}

#: Stage 5: a second pass over the stage-1 key parameter, one step towards the faster
#: side of each pick (after stages 2-3 changed the behaviour), keeping the pick: half the
#: risk weight gamma, twice the CBF's class-K gain kappa.
STAGE5_KEY: dict[str, tuple[str, float]] = {
    "rpf": ("gamma", 0.5), "erpf-basic": ("gamma", 0.5), "erpf": ("gamma", 0.5),
    "cbf": ("kappa", 2.0),
}


def _stage5(c: str, pick: Mapping[str, str]) -> list[dict[str, list[str]]]:
    if c not in STAGE5_KEY:
        return [{}]  # the pick itself
    key, factor = STAGE5_KEY[c]
    from erpf_sumo.control.controllers import untuned_params

    value = float(pick.get(key, untuned_params(c)[key])) * factor
    return [{key: [_label(value)]}]


#: How many of the best sets of a stage go on to the next one (a beam search over the
#: stages): with 1, a set that wins a stage by a little can lead the later stages away from
#: a better combination. Beams of 1 and 2 give the same picks; a set ranked
#: 4th in stage 1 (erpf, clearance metric) would have been faster after stage 3.
BEAM = 2

#: The stages of ``tune``: (grids of a controller given its previous pick, keep the
#: previous pick as a candidate).
STAGES: list[tuple] = [
    (lambda c, pick: GRIDS[c], False),
    (lambda c, pick: [STAGE2], False),
    (lambda c, pick: [STAGE3], True),
    (lambda c, pick: EF_STAGE.get(c, [{}]), True),
    (_stage5, True),
]


def untuned_base(controller: str) -> dict[str, str]:
    """Every parameter the tuning varies or has frozen, at its untuned dataclass default:
    the explicit starting point of ``tune`` (so a re-tune does not inherit
    ``TUNED_DEFAULTS``)."""
    from erpf_sumo.control.controllers import TUNED_DEFAULTS, untuned_params

    keys = set(TUNED_DEFAULTS.get(controller, {}))
    for grid in GRIDS[controller] + [STAGE2, STAGE3] + EF_STAGE.get(controller, []):
        keys |= set(grid)
    if controller in STAGE5_KEY:
        keys.add(STAGE5_KEY[controller][0])
    base = untuned_params(controller)
    return {k: _label(base[k]) for k in sorted(keys)}


def _label(value: object) -> str:
    """A parameter value as the grids spell it ("2", not "2.0"), so the same set gets the
    same run key in every stage and is run once."""
    return f"{value:g}" if isinstance(value, float) else str(value)


#: Parameter study of ``erpf``: one parameter at a time, the others at their defaults.
STUDY: dict[str, list[str]] = {
    "lam": ["0.25", "1", "2", "4"],
    "gamma": ["20", "40", "80", "160"],
    "n_history": ["1", "5", "10", "30"],
    "ef_threshold": ["1.8", "2.2", "2.6"],
    "d_safe": ["2", "2.5", "3", "5", "7"],  # the RPF radius (footprint metric: 5 m tuned)
    "clearance_floor": ["0", "1", "2", "2.5"],  # 0: the paper's soft risk cost alone
    "ef_brake": ["0", "0.5", "1", "2"],  # the braking pulses at a critical EF
}

#: Parameters a study holds at another value where the tuned default would make it
#: meaningless: the EF threshold only decides when the braking pulses fire, so with them
#: off by default its study runs with ef_brake = 1 m/s^2.
STUDY_WITH: dict[str, dict[str, str]] = {"ef_threshold": {"ef_brake": "1"}}


def study_fixed(key: str) -> dict[str, str]:
    """The :data:`STUDY_WITH` values of ``key`` whose tuned default is 0 (off)."""
    from erpf_sumo.control.controllers import controller_params

    base = controller_params("erpf")
    return {k: v for k, v in STUDY_WITH.get(key, {}).items() if float(base[k]) == 0.0}


def _sweep(specs: list, out: Path, workers: int) -> None:
    from erpf_sumo.sweep import run_sweep

    summary = run_sweep(specs, out, workers=workers, progress=sys.stderr.isatty())
    print(f"{out}: {summary.done} done, {summary.failed} failed, "
          f"{summary.executed} executed", flush=True)


def _scoped(controller: str, params: Mapping[str, str]) -> dict[str, str]:
    return {f"{controller}:{k}": v for k, v in params.items()}


def aggregate(runs: pd.DataFrame) -> pd.DataFrame:
    """Per (controller, overrides): the quantities of the lexicographic rule.

    Returns
    -------
    DataFrame
        ``runs``, ``failed``, ``collisions`` (total over every run), ``low_clearance``
        (runs whose minimum clearance is below 2 m), ``speed_ratio`` (mean over the
        scenarios of the mean over runs of mean speed / v_ref), ``min_clearance_m``,
        ``rms_jerk`` (mean).
    """
    runs = runs.assign(overrides=runs["overrides"].fillna(""))
    ok = runs["run_status"] == "ok"
    rows = []
    for (ctrl, ov), g in runs.groupby(["controller", "overrides"], sort=False):
        good = g[g["run_status"] == "ok"]
        ratio = good.groupby("scenario")["speed_ratio"].mean().mean()
        rows.append({
            "controller": ctrl, "overrides": ov, "runs": len(g),
            "failed": int((~ok[g.index]).sum()),
            "collisions": int(good["collisions"].sum()),
            "low_clearance": int((good["min_clearance_m"] < CLEARANCE_M).sum()),
            "speed_ratio": float(ratio),
            "min_clearance_m": float(good["min_clearance_m"].min()),
            "rms_jerk": float(good["rms_jerk_mps3"].mean()),
        })
    return pd.DataFrame(rows)


def rank(table: pd.DataFrame) -> pd.DataFrame:
    """One controller's parameter sets in the order of the lexicographic rule.

    Fewest failed runs and collisions, then fewest runs with a minimum clearance below
    2 m, then the highest mean speed ratio; a tie keeps the order of the grid.
    """
    order = table.assign(_neg_speed=-table["speed_ratio"], _i=np.arange(len(table)))
    order = order.sort_values(["failed", "collisions", "low_clearance", "_neg_speed", "_i"],
                              kind="stable")
    return order.drop(columns=["_neg_speed", "_i"])


def _parse(label: str) -> dict[str, str]:
    return dict(kv.split("=", 1) for kv in label.split(",") if kv)


def changes_from_defaults(controller: str, pick: Mapping[str, str]) -> dict[str, tuple[str, str]]:
    """The parameters where a tuning's ``pick`` differs from ``controller``'s defaults
    (``TUNED_DEFAULTS`` over the dataclass defaults), as {key: (default, pick)} spelled as
    the grids spell values. Empty: the tuning confirms the defaults."""
    from erpf_sumo.control.controllers import TUNED_DEFAULTS, untuned_params

    now = {**untuned_params(controller), **TUNED_DEFAULTS.get(controller, {})}
    return {k: (_label(now[k]), v) for k, v in pick.items() if _label(now[k]) != v}


def tune(out: Path, controllers: Sequence[str], workers: int) -> dict[str, dict[str, str]]:
    """The grid stages of :data:`STAGES` per controller on the tuning seeds; the picks.

    Stage 1 is :data:`GRIDS` (the controller's own key parameters); every later stage
    varies its parameters on top of each of the previous stage's :data:`BEAM` best sets
    (its values win over the same keys of that set) and, where the stage says so, keeps
    those sets themselves as candidates (their stored runs). The pick is the best set of
    the last stage.
    """
    from erpf_sumo.sweep import ResultStore, build_matrix

    tables: list[pd.DataFrame] = []
    # per controller: the BEAM best sets so far, as (overrides label, parameters, run keys)
    beams: dict[str, list[tuple[str, dict[str, str], set[str]]]] = {
        c: [("", untuned_base(c), set())] for c in controllers}
    for i, (vary_of, keep_prev) in enumerate(STAGES, start=1):
        specs: dict[str, list] = {}
        for c in controllers:  # every grid on top of every set of the beam, each run once
            merged: dict[str, object] = {}
            for _, params, _ in beams[c]:
                for vary in vary_of(c, params):
                    for s in build_matrix(SCENARIOS, [c], TUNE_SEEDS,
                                          overrides=_scoped(c, params),
                                          vary={f"{c}:{k}": v for k, v in vary.items()}):
                        merged.setdefault(s.key, s)
            specs[c] = list(merged.values())
        _sweep([s for c in controllers for s in specs[c]], out, workers)
        runs = ResultStore(out).load_runs()
        for c in controllers:
            keys = {s.key for s in specs[c]}
            cand = aggregate(runs[runs["run_key"].isin(keys)]).assign(stage=i)
            tables.append(cand)
            known = {label: ks for label, _, ks in beams[c]}
            if keep_prev:
                old_keys = set().union(*known.values())
                old = aggregate(runs[runs["run_key"].isin(old_keys)]).assign(stage=i - 1)
                old = old[~old["overrides"].isin(cand["overrides"])]
                cand = pd.concat([old, cand], ignore_index=True)
            beam = []
            for label in rank(cand)["overrides"].head(BEAM):
                ks = {s.key for s in specs[c] if s.overrides_label() == label} or known[label]
                beam.append((label, _parse(label), ks))
            beams[c] = beam
    prev = {c: beams[c][0][1] for c in controllers}
    table = pd.concat(tables, ignore_index=True)
    with pd.option_context("display.width", 200, "display.max_rows", 300,
                           "display.max_colwidth", 80):
        for c in controllers:
            print(table[table["controller"] == c].drop(columns="controller")
                  .to_string(index=False))
            print(f"-> {c}: {prev[c]}", flush=True)
            diff = changes_from_defaults(c, prev[c])
            if diff:  # rule 5: a new pick is adopted only if the behaviour tests still pass
                print("   differs from the defaults: "
                      + ", ".join(f"{k} {a} -> {b}" for k, (a, b) in diff.items())
                      + "; before adopting it, run the behaviour tests (tests/control, "
                      "tests/scenarios/test_stress.py) with it (docs/results.md, rule 5)\n",
                      flush=True)
            else:
                print("   the defaults, confirmed\n", flush=True)
    table.to_csv(out / "tune.csv", index=False)
    (out / "tune_choice.json").write_text(json.dumps(prev, indent=2) + "\n")
    return prev


def evaluate(out: Path, seeds: int, workers: int) -> None:
    from erpf_sumo.report import build_report
    from erpf_sumo.sweep import build_matrix

    specs = build_matrix(SCENARIOS, CONTROLLERS, range(seeds))
    _sweep(specs, out, workers)
    res = build_report(out)
    print(f"report: {res.path}")


def stress(out: Path, seeds: int, workers: int, scenarios: Sequence[str] = STRESS_SCENARIOS,
           controllers: Sequence[str] = CONTROLLERS) -> str:
    """The stress suite's matrix into ``out / "stress"`` and its table into
    ``out / "stress_table.md"``; returns the table."""
    from stress_table import table

    from erpf_sumo.sweep import build_matrix

    store = out / "stress"
    _sweep(build_matrix(scenarios, controllers, range(seeds)), store, workers)
    text = table(store)
    (out / "stress_table.md").write_text(text)
    return text


def study(out: Path, seeds: int, workers: int) -> None:
    from erpf_sumo.sweep import ResultStore, build_matrix

    for key, values in STUDY.items():
        store = out / f"study_{key}"
        fixed = study_fixed(key)
        specs = build_matrix(SCENARIOS, ["erpf"], range(seeds), overrides=_scoped("erpf", fixed),
                             vary={key: values})
        _sweep(specs, store, workers)
        runs = ResultStore(store).load_runs()
        fig = study_figure(runs, key, fixed)
        path = out / f"study_{key}.png"
        fig.savefig(path, dpi=80)
        print(f"figure: {path}")


def study_figure(runs: pd.DataFrame, key: str, fixed: Mapping[str, str] | None = None):
    """Collisions, speed ratio, min clearance (5th percentile, share of runs below 2 m) and
    RMS jerk against ``key``, one line per scenario.

    Parameters
    ----------
    runs : DataFrame
        One store's runs, ``overrides`` of the form ``key=value``.
    key : str
    fixed : mapping, optional
        Other parameters the study held away from their defaults (named in the title).
    """
    from matplotlib.figure import Figure

    from erpf_sumo.control.controllers import controller_params

    default = controller_params("erpf").get(key)
    ok = runs[runs["run_status"] == "ok"].copy()
    ok["_v"] = [float(dict(kv.split("=", 1) for kv in lab.split(",") if kv).get(key, default))
                for lab in ok["overrides"].fillna("")]
    metrics = [("collisions", "collisions per run", "mean"),
               ("speed_ratio", "mean speed / v_ref", "mean"),
               ("min_clearance_m", "min clearance, 5th pct [m]", "p5"),
               ("min_clearance_m", "runs below 2 m", "low"),
               ("rms_jerk_mps3", "RMS jerk [m/s³]", "mean")]
    fig = Figure(figsize=(7.0, 10.0), layout="constrained")
    axes = fig.subplots(len(metrics), 1, sharex=True)
    for scen, g in ok.groupby("scenario", sort=True):
        for ax, (col, _, how) in zip(axes, metrics, strict=True):
            grp = pd.to_numeric(g[col], errors="coerce").groupby(g["_v"])
            if how == "p5":
                m = grp.quantile(0.05)
            elif how == "low":
                m = grp.apply(lambda x: float((x < CLEARANCE_M).mean()))
            else:
                m = grp.mean()
            ax.plot(m.index, m.to_numpy(), marker="o", lw=1.4, label=scen)
    for ax, (_col, label, _) in zip(axes, metrics, strict=True):
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
        ax.axvline(float(default), color="k", ls=":", lw=1)
        if label.startswith("min clearance"):
            ax.axhline(CLEARANCE_M, color="r", ls="--", lw=0.8)
    held = "".join(f", {k} = {v}" for k, v in (fixed or {}).items())
    axes[0].set_title(f"erpf parameter study: {key} (dotted: default {default}{held}; "
                      f"{ok['seed'].nunique()} seeds)", fontsize=9)
    axes[0].legend(fontsize=7, ncols=2)
    axes[-1].set_xlabel(key)
    return fig


def traffic_limits(store: Path, controller: str = "erpf") -> pd.DataFrame:
    """Where the traffic, not the controller, sets the speed: one row per scenario.

    A control step is *blocked* when a vehicle ahead overlaps the ego's lateral extent
    (|dy| < 2 m, centre to centre) within a 3 s time gap (bumper gap < 3 s x ego speed)
    and is slower than v_ref - 1 m/s: the lane policy's own definition of a blocking
    leader, applied to whatever lane the ego is in.

    Returns
    -------
    DataFrame
        ``runs``, ``v_ref``, ``mean_speed`` (all steps), ``blocked_share`` (of the steps),
        ``leader_speed`` (mean speed of the blocking leader over blocked steps),
        ``free_speed`` (mean ego speed over the other steps).
    """
    from erpf_sumo.sweep import ResultStore

    st = ResultStore(store)
    runs = st.load_runs()
    runs = runs[(runs["controller"] == controller) & (runs["run_status"] == "ok")]
    cols_s = ["run_key", "scenario", "t", "x", "y", "v"]
    cols_n = ["run_key", "t", "x", "y", "vx", "length"]
    steps = pd.read_parquet(st.root / "steps", columns=cols_s,
                            filters=[("controller", "==", controller)])
    nbs = pd.read_parquet(st.root / "neighbours", columns=cols_n,
                          filters=[("controller", "==", controller)])
    steps = steps[steps["run_key"].isin(runs["run_key"])]
    vref = runs.set_index("run_key")["v_ref_mps"]
    m = nbs.merge(steps, on=["run_key", "t"], suffixes=("", "_e"))
    m["v_ref"] = vref.reindex(m["run_key"]).to_numpy()
    gap = m["x"] - m["x_e"] - 0.5 * (m["length"] + 5.0)
    blk = ((m["y"] - m["y_e"]).abs() < 2.0) & (m["x"] > m["x_e"]) & \
        (gap < 3.0 * m["v"].clip(lower=1.0)) & (m["vx"] < m["v_ref"] - 1.0)
    lead = m[blk].sort_values("x").groupby(["run_key", "t"], as_index=False).first()
    steps = steps.merge(lead[["run_key", "t", "vx"]], on=["run_key", "t"], how="left")
    steps["blocked"] = steps["vx"].notna()
    rows = []
    for scen, g in steps.groupby("scenario", sort=False):
        rows.append({
            "scenario": scen, "runs": g["run_key"].nunique(),
            "v_ref": float(vref.reindex(g["run_key"].unique()).mean()),
            "mean_speed": float(g["v"].mean()),
            "blocked_share": float(g["blocked"].mean()),
            "leader_speed": float(g.loc[g["blocked"], "vx"].mean()),
            "free_speed": float(g.loc[~g["blocked"], "v"].mean()),
        })
    return pd.DataFrame(rows)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("command", choices=["tune", "eval", "stress", "study", "all", "limits"])
    ap.add_argument("--out", default="results/paper", help="output folder")
    ap.add_argument("--seeds", type=int, default=200, help="evaluation seeds 0..N-1")
    ap.add_argument("--stress-seeds", type=int, default=50, help="stress-suite seeds 0..N-1")
    ap.add_argument("--study-seeds", type=int, default=20, help="study seeds 0..N-1")
    ap.add_argument("--controllers", nargs="+", default=list(TUNABLE),
                    help="controllers to tune")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.command == "tune":
        tune(out, args.controllers, args.workers)
    if args.command in ("eval", "all"):
        evaluate(out / "eval", args.seeds, args.workers)
    if args.command in ("stress", "all"):
        print(stress(out, args.stress_seeds, args.workers), end="")
    if args.command in ("study", "all"):
        study(out, args.study_seeds, args.workers)
    if args.command in ("limits", "all"):
        t = traffic_limits(out / "eval")
        t.to_csv(out / "traffic_limits.csv", index=False)
        print(t.round(3).to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
