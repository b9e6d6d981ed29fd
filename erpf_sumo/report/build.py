"""Build ``report.md`` and its PNG figures from a sweep's result store."""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from erpf_sumo.errors import UserError
from erpf_sumo.report import figures as F
from erpf_sumo.report import ngsim as N
from erpf_sumo.report.paper import paper_note
from erpf_sumo.report.tables import column_legend, summarise_runs, to_markdown
from erpf_sumo.sweep.store import ResultStore

CONTROLLER_ORDER = ("mpc", "rpf", "cbf", "erpf-basic", "erpf")
DEFAULT_SAFETY_DISTANCE = 2.0  # [m] the paper's threshold in the lane-change scenario


@dataclass
class ReportResult:
    """What :func:`build_report` wrote.

    Attributes
    ----------
    path : Path
        The ``report.md``.
    figures : dict
        Figure name -> PNG path, for every figure drawn.
    missing : dict
        Figure name -> why it could not be drawn (shown in report.md too).
    skipped : dict
        Store file (``runs/KEY.parquet``, ``steps/...``, ``neighbours/...``) -> why it could
        not be read; such a file is left out of the report (listed in report.md too).
    """

    path: Path
    figures: dict[str, Path] = field(default_factory=dict)
    missing: dict[str, str] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)


def build_report(
    store_dir: str | os.PathLike[str],
    *,
    seed: int | None = None,
    scenarios: Sequence[str] | None = None,
    controllers: Sequence[str] | None = None,
) -> ReportResult:
    """Write ``DIR/report.md``, ``DIR/figures/*.png`` and ``DIR/stats.csv`` (the tables'
    numbers, one row per scenario, controller and parameter set) from the store at ``DIR``.

    Parameters
    ----------
    store_dir : path
        A sweep's result directory (``erpf-sumo sweep --out DIR``).
    seed : int, optional
        Seed of the example runs (trajectories, EF, heatmaps); default 0 if stored, else
        the smallest stored seed.
    scenarios, controllers : sequence of str, optional
        Restrict and order the report; default: every one in the store.

    Files of the store that cannot be read (truncated, or not matching their run) are
    skipped and listed in :attr:`ReportResult.skipped` and in report.md: a run whose runs
    file is unreadable is left out of the tables, a log that is unreadable out of the
    figures.

    Raises
    ------
    UserError
        The directory holds no readable runs, cannot be written, or has a file where the
        report writes a folder (``figures``) or a folder where it writes a file
        (``report.md``, ``stats.csv``).
    """
    store = ResultStore(store_dir)
    root = store.root
    if not store.run_files():
        raise UserError(
            f"{root} holds no runs (no {store.runs_dir}/*.parquet); "
            f"run `erpf-sumo sweep --out {root}` first"
        )
    if not os.access(root, os.W_OK | os.X_OK):
        raise UserError(
            f"{root} is not writable: the report writes report.md, stats.csv and figures/ "
            "into the store; make it writable, or copy the store and report on the copy"
        )
    _check_outputs(root)
    scan = store.scan()
    result = ReportResult(path=root / "report.md")
    result.skipped.update({_rel(root, p): why for p, why in scan.damaged.items()})
    runs = store.load_runs()
    if runs.empty:
        first = next(iter(result.skipped.items()), ("", ""))
        raise UserError(
            f"none of the {len(store.run_files())} runs files in {store.runs_dir} can be read "
            f"(e.g. {first[0]}: {first[1]}); re-run the sweep that made them "
            f"(`erpf-sumo sweep ... --out {root}` redoes unreadable runs)"
        )
    logs = _LogReader(store, scan.damaged, result.skipped)
    runs["overrides"] = runs["overrides"].fillna("") if "overrides" in runs else ""
    scen_order = _order(runs["scenario"].unique(), _paper_order(), scenarios, "scenario")
    ctrl_order = _order(runs["controller"].unique(), CONTROLLER_ORDER, controllers, "controller")
    runs = runs[runs["scenario"].isin(scen_order) & runs["controller"].isin(ctrl_order)]
    ok = runs[runs["run_status"] == "ok"]
    rep = representative_runs(ok)
    rep_keys = set(zip(rep["scenario"], rep["controller"], rep["overrides"], strict=True))
    stats = summarise_runs(runs, paper_rows=rep_keys)

    fig_dir = root / "figures"
    with _writing(fig_dir):
        fig_dir.mkdir(exist_ok=True)
        for stale in fig_dir.glob("*.png"):  # the report owns this folder: no stale figures
            stale.unlink()
    example = _example_runs(representative_runs(ok), seed)
    ex_seed = None if example.empty else int(example["seed"].iloc[0])

    def draw(name: str, make: Callable[[], object]) -> None:
        path = fig_dir / f"{name}.png"
        with _writing(path):
            path.unlink(missing_ok=True)  # never show a stale figure from an earlier report
        try:
            fig = make()
            F.save(fig, path)
            result.figures[name] = path
        except F.MissingData as exc:
            result.missing[name] = str(exc)
        except Exception as exc:  # a figure must not take the whole report down; say so
            result.missing[name] = f"could not be drawn: {type(exc).__name__}: {exc}"
            print(f"erpf-sumo report: figure {name}: {result.missing[name]}", file=sys.stderr)

    draw("comparison", lambda: F.comparison_bars(summarise_runs(rep), scen_order, ctrl_order))
    ng = N.ngsim_runs(ok)
    ng_scen = set(ng["scenario"])
    for scen in [sc for sc in scen_order if sc not in ng_scen]:  # NGSIM: their own section
        ex = example[example["scenario"] == scen]
        draw(f"trajectories_{scen}",
             lambda scen=scen, ex=ex: F.trajectories(
                 logs.get("steps", ex), f"{scen}, seed {ex_seed}", ctrl_order))
        draw(f"ef_distance_{scen}", lambda scen=scen, ex=ex: _ef_figure(logs, scen, ex))
    heat_scen = _heatmap_scenario(scen_order, example)
    heat = _HeatmapSource(logs, heat_scen, example)
    for i in (0, 1):
        draw(f"field_heatmap_{i + 1}", lambda i=i: heat.figure(i))
    draw("ellipse_grid", _ellipse_grid_figure)
    studies = _varied_keys(ok)
    for key in studies:
        draw(f"param_{_safe(key)}", lambda key=key: F.param_study(ok, key, _default_of))

    ng_lines: list[str] = []
    if not ng.empty:
        ng_ctrls = [c for c in ctrl_order if c in set(ng["controller"])]
        draw("ngsim_cdf", lambda: N.cdf_figure(ng, ng_ctrls))
        ng_lines = N.section(ng, ng_ctrls, _figure_md("ngsim_cdf", "Ego against human, per "
                                                      "metric (CDF over runs)", result))
    heat_label = heat_scen or "no scene"
    if heat.instants:
        heat_label = f"{heat_scen}, {heat.ctrl} run, seed {ex_seed}"
    csv = root / "stats.csv"
    tmp_csv = csv.with_name(f".{csv.name}.{os.getpid()}.tmp")
    with _writing(csv, tmp_csv):
        stats.to_csv(tmp_csv)
        tmp_csv.replace(csv)
    picked = sorted({(c, o) for _, c, o in rep_keys if o})
    text = _markdown(root, runs, stats, scen_order, ctrl_order, ex_seed, picked,
                     (heat_label, heat.instants), result,
                     studies, ng_lines)
    tmp = result.path.with_name(f".{result.path.name}.{os.getpid()}.tmp")
    with _writing(result.path, tmp):
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(result.path)
    return result


def _check_outputs(root: Path) -> None:
    """Refuse, before any work, a store where a report output's path is taken."""
    fig_dir = root / "figures"
    if fig_dir.exists() and not fig_dir.is_dir():
        raise UserError(f"{fig_dir} is in the way: it is a file, and the report writes its "
                        "figures into a folder of that name; move or delete it")
    for path in (root / "report.md", root / "stats.csv"):
        if path.is_dir():
            raise UserError(f"{path} is in the way: it is a folder, and the report writes a "
                            "file of that name; move or delete it")


@contextmanager
def _writing(path: Path, tmp: Path | None = None) -> Iterator[None]:
    """Word an OSError while writing ``path`` (a full disk, no permission) as a UserError;
    ``tmp``, the temporary written first, is removed."""
    try:
        yield
    except OSError as exc:
        if tmp is not None:
            with suppress(OSError):
                tmp.unlink(missing_ok=True)
        raise UserError(f"writing {path} failed ({exc.strerror or exc}); free some space or "
                        "make the store writable, then run the report again") from None


# ---------------------------------------------------------------------- data selection
def _paper_order() -> tuple[str, ...]:
    from erpf_sumo.scenarios import PAPER_SCENARIOS

    return tuple(PAPER_SCENARIOS)


def _order(present, preferred: Sequence[str], asked: Sequence[str] | None, what: str) -> list[str]:
    present = [str(p) for p in present]
    if asked:
        bad = [a for a in asked if a not in present]
        if bad:
            raise UserError(
                f"--{what}s: {', '.join(bad)} not in the store; "
                f"stored: {', '.join(sorted(present))}"
            )
        return list(asked)
    first = [p for p in preferred if p in present]
    return first + sorted(p for p in present if p not in first)


def representative_runs(ok: pd.DataFrame) -> pd.DataFrame:
    """One parameter set per (scenario, controller): the defaults ("" overrides) if run,
    else the set with the most runs (first by label on a tie). Figures that compare
    controllers use these; the table shows every set."""
    if ok.empty:
        return ok
    keep = []
    for _, g in ok.groupby(["scenario", "controller"], sort=False):
        counts = g["overrides"].value_counts()
        if "" in counts.index:
            label = ""
        else:
            best = counts.max()
            label = sorted(counts.index[counts == best])[0]
        keep.append(g[g["overrides"] == label])
    return pd.concat(keep)


def _example_runs(base: pd.DataFrame, seed: int | None) -> pd.DataFrame:
    """The runs of the example seed among ``base``."""
    if base.empty:
        return base
    seeds = sorted(base["seed"].unique())
    pick = seed if seed is not None else (0 if 0 in seeds else int(seeds[0]))
    if seed is not None and seed not in seeds:
        raise UserError(f"--seed {seed} has no successful run in the store; stored seeds: "
                        f"{', '.join(map(str, seeds[:20]))}")
    return base[base["seed"] == pick]


def _rel(root: Path, path: Path) -> str:
    try:
        return str(path.relative_to(root))
    except ValueError:
        return str(path)


class _LogReader:
    """Reads the runs' logs, skipping (and recording in ``skipped``) what cannot be read."""

    def __init__(self, store: ResultStore, damaged: dict[Path, str],
                 skipped: dict[str, str]) -> None:
        self.store = store
        self.damaged = set(damaged)
        self.skipped = skipped

    def get(self, kind: str, runs: pd.DataFrame) -> dict[str, pd.DataFrame]:
        """Controller -> the ``kind`` log of its run among ``runs``, for each readable log."""
        out = {}
        for _, r in runs.iterrows():
            path = self.store.root / kind / f"{r['run_key']}.parquet"
            if path in self.damaged or not path.exists():
                continue
            try:
                out[str(r["controller"])] = pd.read_parquet(path)
            except Exception as exc:  # a footer that reads but data that does not
                self.damaged.add(path)
                first = str(exc).splitlines()[0][:160] if str(exc) else ""
                self.skipped[_rel(self.store.root, path)] = (
                    f"not readable ({type(exc).__name__}: {first})")
        return out


def _ef_figure(reader: _LogReader, scen: str, ex: pd.DataFrame):
    logs = reader.get("neighbours", ex)
    with_ef = [c for c, df in logs.items() if "ef" in df.columns and df["ef"].notna().any()]
    if not with_ef:
        raise F.MissingData(f"no neighbour log with EF values for {scen} (seed of the examples)")
    ctrl = "erpf" if "erpf" in with_ef else with_ef[0]
    run = ex[ex["controller"] == ctrl].iloc[0]
    safety = DEFAULT_SAFETY_DISTANCE
    if "clearance_threshold_m" in run and pd.notna(run["clearance_threshold_m"]):
        safety = float(run["clearance_threshold_m"])
    return F.ef_distance(logs[ctrl], f"{scen}, {ctrl}, seed {int(run['seed'])}",
                         _ef_threshold(), safety)


def _ef_threshold() -> float:
    from erpf_sumo.risk.params import RiskParams

    return float(RiskParams().ef_threshold)


def _heatmap_scenario(scen_order: Sequence[str], example: pd.DataFrame) -> str | None:
    have = set(example[example["controller"].isin(["erpf", "rpf"])]["scenario"])
    for pref in ("benchmark_overtake", "uncertain_hdvs", "overtake", *scen_order):
        if pref in have:
            return pref
    return next(iter(sorted(have)), None)


class _HeatmapSource:
    """The run whose logs feed the two field heatmaps (an erpf run, else an rpf one)."""

    def __init__(self, reader: _LogReader, scen: str | None, example: pd.DataFrame) -> None:
        self.scen = scen
        self.error: str | None = None
        self.instants: list[float] = []
        if scen is None:
            self.error = "no erpf or rpf run to take a traffic scene from"
            return
        ex = example[example["scenario"] == scen]
        self.steps = reader.get("steps", ex)
        self.nbs = reader.get("neighbours", ex)
        self.ctrl = "erpf" if "erpf" in self.nbs else ("rpf" if "rpf" in self.nbs else None)
        if self.ctrl is None:
            self.error = f"no neighbour log of an erpf or rpf run in {scen}"
            return
        self.run = ex[ex["controller"] == self.ctrl].iloc[0]

    def figure(self, i: int):
        from erpf_sumo.report import risk_adapter as R

        if self.error:
            raise F.MissingData(self.error)
        steps = self.steps.get(self.ctrl)
        if steps is None:
            raise F.MissingData(f"no per-step log of the {self.ctrl} run in {self.scen}")
        if not self.instants:
            self.instants = R.pick_instants(steps, self.nbs[self.ctrl])
        params = R.risk_params_of(self.ctrl, F.parse_label(str(self.run["overrides"])))
        title = f"{self.scen}, {self.ctrl}, seed {int(self.run['seed'])}"
        return R.heatmap(steps, self.nbs[self.ctrl], self.instants[i], title, params)


def _ellipse_grid_figure():
    from erpf_sumo.report import risk_adapter

    return risk_adapter.ellipse_grid()


def _varied_keys(ok: pd.DataFrame) -> list[str]:
    """Parameters that take two or more values within one scenario and controller."""
    keys: set[str] = set()
    for _, g in ok.groupby(["scenario", "controller"]):
        labels = [F.parse_label(lab) for lab in g["overrides"].unique()]
        names = set().union(*labels) if labels else set()
        for k in names:
            if len({lab.get(k) for lab in labels}) >= 2:
                keys.add(k)
    return sorted(keys)


def _safe(key: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in key)


def _default_of(controller: str, key: str) -> object:
    """The default of parameter ``key`` for ``controller`` (None if unknown)."""
    try:
        from erpf_sumo.control.controllers import controller_params

        params = controller_params(controller)
    except (ImportError, ValueError):
        params = {}
    if key in params:
        return params[key]
    from erpf_sumo.sim.params import ScenarioParams

    return getattr(ScenarioParams(), key, None)


# ---------------------------------------------------------------------- markdown
_CAPTIONS = {
    "comparison": "Mean speed and collisions per run for each controller (the paper's "
                  "comparison figure); black diamonds: the paper's numbers.",
    "field_heatmap_1": "Risk cost an ego would see at each point of the road under RPF, "
                       "ERPF 'Original' and ERPF, with the run's own distance history.",
    "field_heatmap_2": "The same, at the second instant.",
    "ellipse_grid": "Risk ellipses over TTC x TWH with their a/b ratios.",
}


def _markdown(root: Path, runs: pd.DataFrame, stats: pd.DataFrame, scen_order: list[str],
              ctrl_order: list[str], ex_seed: int | None, picked: list[tuple[str, str]],
              heat: tuple[str, list[float]],
              result: ReportResult, studies: Sequence[str] = (),
              ngsim_lines: Sequence[str] = ()) -> str:
    n_ok = int((runs["run_status"] == "ok").sum())
    n_failed = len(runs) - n_ok
    seeds = sorted(runs["seed"].unique())
    lines = [
        "# Sweep report",
        "",
        f"Store: `{root}` — {len(runs)} runs ({n_ok} ok, {n_failed} failed); "
        f"scenarios: {', '.join(scen_order)}; controllers: {', '.join(ctrl_order)}; "
        f"seeds: {_seed_text(seeds)}. Generated "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by `erpf-sumo report`.",
        "",
    ]
    if result.skipped:
        lines += [f"> **Warning**: {len(result.skipped)} unreadable file(s) of the store were "
                  "skipped (listed under *Unreadable files* below).", ""]
    lines += [
        "## Results per scenario and controller",
        "",
        "Our numbers come from SUMO traffic, which reacts to the ego; the paper's (last column) "
        "from its own MATLAB study, so they are comparable in shape, not digit for digit.",
        "",
    ]
    if "code" in runs.columns and runs["code"].dropna().nunique() > 1:
        n_code = runs["code"].dropna().nunique()
        lines += [f"> **Warning**: these runs were made by {n_code} different versions of the "
                  "code (column `code` of the runs table); sweep into a fresh directory for a "
                  "consistent comparison.", ""]
    lines += [f"- **{h}**: {meaning}" for h, meaning in column_legend()]
    lines.append("")
    lines.append(to_markdown(stats, ctrl_order, scen_order))
    notes = [(s, paper_note(s)) for s in scen_order if paper_note(s)]
    if notes:
        lines += ["What the paper reports, per scenario:", ""]
        lines += [f"- *{s}*: {n}" for s, n in notes]
        lines.append("")
    lines += ["## Figures", ""]
    if picked:
        lines += ["Figures that compare controllers show one parameter set per controller: "
                  "the defaults where they were run, else the set with the most runs: "
                  + "; ".join(f"`{c}`: {o}" for c, o in picked) + ".", ""]
    lines += _figure_md("comparison", "Comparison", result)
    for scen in scen_order:
        lines += _figure_md(f"trajectories_{scen}",
                            f"Trajectories, {scen} (seed {ex_seed})", result,
                            "Ego path y over x and speed over time, one line per controller.")
        lines += _figure_md(f"ef_distance_{scen}", f"EF and clearance, {scen} (seed {ex_seed})",
                            result, "EF per neighbour with the critical threshold, and clearance "
                            "(footprint gap) to each neighbour with the clearance threshold.")
    label, instants = heat
    for i in (1, 2):
        when = f"at t = {instants[i - 1]:.1f} s " if len(instants) >= i else f"{i}/2 "
        lines += _figure_md(f"field_heatmap_{i}", f"ERPF vs RPF risk field {when}({label})",
                            result)
    lines += _figure_md("ellipse_grid", "Risk ellipse grid", result)
    if studies:
        lines += ["## Parameter study", "",
                  "Runs without the parameter in their overrides used its default.", ""]
        for key in studies:
            lines += _figure_md(f"param_{_safe(key)}", f"Parameter {key}", result,
                                f"Collisions, mean speed and RMS jerk against {key}, "
                                "one line per scenario and controller.")
    lines += list(ngsim_lines)
    lines += _skipped_md(result.skipped)
    failed = runs[runs["run_status"] != "ok"]
    if len(failed):
        lines += ["## Failed runs", "",
                  "Re-run the sweep with `--retry-failed` to retry them; the full tracebacks "
                  "are in the `traceback` column of the runs table.", "",
                  "| run | error |", "|---|---|"]
        for _, r in failed.head(30).iterrows():
            err = (str(r.get("error") or "").splitlines() or ["(no error recorded)"])[0]
            err = err[:160].replace("|", "\\|")
            lines.append(f"| `{r['run_key']}` | {err} |")
        if len(failed) > 30:
            lines.append(f"| … | {len(failed) - 30} more |")
        lines.append("")
    return "\n".join(lines)


def _skipped_md(skipped: dict[str, str]) -> list[str]:
    if not skipped:
        return []
    lines = ["## Unreadable files", "",
             "These files of the store could not be read and were skipped: a run whose "
             "`runs/` file is unreadable is not in the tables; an unreadable log is not in the "
             "figures (its run's row still counts in the tables). Re-running the sweep that "
             "made them redoes those runs.", "",
             "| file | problem |", "|---|---|"]
    for path, why in sorted(skipped.items())[:50]:
        lines.append(f"| `{path}` | {why.replace('|', chr(92) + '|')} |")
    if len(skipped) > 50:
        lines.append(f"| … | {len(skipped) - 50} more |")
    return lines + [""]


def _figure_md(name: str, heading: str, result: ReportResult, caption: str = "") -> list[str]:
    out = [f"### {heading}", ""]
    if name in result.figures:
        out += [f"![{heading}](figures/{name}.png)", ""]
        cap = caption or _CAPTIONS.get(name, "")
        if cap:
            out += [cap, ""]
    else:
        out += [f"> **Figure not drawn**: {result.missing.get(name, 'no data')}.", ""]
    return out


def _seed_text(seeds: list) -> str:
    if not seeds:
        return "none"
    s = [int(x) for x in seeds]
    if s == list(range(s[0], s[-1] + 1)):
        return f"{s[0]}–{s[-1]} ({len(s)})" if len(s) > 1 else str(s[0])
    return ", ".join(map(str, s[:10])) + (" …" if len(s) > 10 else "")
