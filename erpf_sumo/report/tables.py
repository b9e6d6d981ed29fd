"""Statistics per scenario x controller (x parameter set) over the runs of a sweep."""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence

import numpy as np
import pandas as pd

from erpf_sumo.report.paper import paper_text

GROUP = ("scenario", "controller", "overrides")

# Table columns: (header, meaning), in table order.
_COLUMNS: tuple[tuple[str, str], ...] = (
    ("runs", "number of successful runs"),
    ("failed", "runs that raised (see the runs table)"),
    ("collisions", "collision events per run: mean over runs (fewest–most in one run)"),
    ("collisions total", "sum over runs"),
    ("runs with any", "share of runs with at least one collision (its 95 % Wilson score "
                      "interval: how high the per-run collision rate may be, even at 0 %)"),
    ("mean speed [m/s]", "mean over runs of the run's mean ego speed, ± the half-width of "
                         "its 95 % confidence interval (Student's t over the runs)"),
    ("speed / v_ref", "mean over runs of the run's mean speed over its reference speed"),
    ("speed / sumo", "mean over the seeds both ran of the run's mean speed over that of "
                     "SUMO's own driver (controller `sumo`) on the same scenario and seed, ± "
                     "the half-width of its 95 % confidence interval (Student's t over those "
                     "seeds: a paired comparison)"),
    ("min clearance [m]", "smallest footprint clearance over all runs"),
    ("min TTC [s]", "smallest time to collision over all runs (— if never closing)"),
    ("RMS jerk [m/s³]", "mean over runs of the run's RMS longitudinal jerk"),
    ("solve p50 [ms]", "median over runs of the per-run median controller time"),
    ("solve p95 [ms]", "median over runs of the per-run 95th percentile"),
)


def column_legend() -> list[tuple[str, str]]:
    """(header, meaning) of every statistics column, for the report."""
    return list(_COLUMNS)


def _col(df: pd.DataFrame, name: str) -> pd.Series:
    if name in df.columns:
        return pd.to_numeric(df[name], errors="coerce")
    return pd.Series(np.nan, index=df.index, dtype=float)


def summarise_runs(
    runs: pd.DataFrame, paper_rows: Collection[tuple[str, str, str]] | None = None
) -> pd.DataFrame:
    """One row per (scenario, controller, overrides) with the report's statistics.

    Parameters
    ----------
    runs : DataFrame
        The runs table (``ResultStore.load_runs()``): one row per run.
    paper_rows : collection of (scenario, controller, overrides), optional
        The rows that get the paper's numbers (default: the rows without overrides).

    Returns
    -------
    DataFrame indexed by (scenario, controller, overrides), columns ``runs, failed,
    collisions mean, collisions min, collisions max, collisions total, runs with any,
    mean speed [m/s], mean speed ci95 [m/s], speed / v_ref, speed / sumo, speed / sumo ci95,
    min clearance [m], min TTC [s], RMS jerk [m/s³], solve p50 [ms], solve p95 [ms]`` and
    ``paper`` (the paper's numbers as text, "" if none); the ``ci95`` columns are the
    half-widths of the 95 % confidence intervals of the means before them
    (:func:`ci95_half_width`), ``runs with any lo95`` and ``hi95`` the Wilson interval of
    that share (:func:`wilson95`).
    """
    runs = runs.copy()
    if "overrides" not in runs.columns:
        runs["overrides"] = ""
    runs["overrides"] = runs["overrides"].fillna("")
    sumo_speed = _sumo_speeds(runs)
    rows = []
    for key, g in runs.groupby(list(GROUP), sort=True, dropna=False):
        ok = g[g["run_status"] == "ok"] if "run_status" in g.columns else g
        coll = _col(ok, "collisions")
        speed = _col(ok, "mean_speed_mps")
        ref = [sumo_speed.get((key[0], sd), math.nan) for sd in ok.get("seed", [])]
        vs_sumo = (speed.to_numpy() / np.asarray(ref, dtype=float)
                   if len(ref) else np.zeros(0))
        any_lo, any_hi = wilson95(int((coll > 0).sum()), int(coll.notna().sum()))
        row = {
            "runs": len(ok),
            "failed": len(g) - len(ok),
            "collisions mean": coll.mean(),
            "collisions min": coll.min(),
            "collisions max": coll.max(),
            "collisions total": coll.sum(min_count=1),
            "runs with any": (coll > 0).mean() if coll.notna().any() else math.nan,
            "runs with any lo95": any_lo,
            "runs with any hi95": any_hi,
            "mean speed [m/s]": speed.mean(),
            "mean speed ci95 [m/s]": ci95_half_width(speed),
            "speed / v_ref": _col(ok, "speed_ratio").mean(),
            "speed / sumo": float(np.nanmean(vs_sumo)) if np.isfinite(vs_sumo).any()
            else math.nan,
            "speed / sumo ci95": ci95_half_width(vs_sumo),
            "min clearance [m]": _col(ok, "min_clearance_m").min(),
            "min TTC [s]": _col(ok, "min_ttc_s").min(),
            "RMS jerk [m/s³]": _col(ok, "rms_jerk_mps3").mean(),
            "solve p50 [ms]": _col(ok, "solve_time_median_ms").median(),
            "solve p95 [ms]": _col(ok, "solve_time_p95_ms").median(),
            "paper": paper_text(key[0], key[1])
            if (key in paper_rows if paper_rows is not None else key[2] == "") else "",
        }
        rows.append((key, row))
    if not rows:
        return pd.DataFrame(columns=[c for c, _ in _COLUMNS] + ["paper"])
    index = pd.MultiIndex.from_tuples([k for k, _ in rows], names=list(GROUP))
    return pd.DataFrame([r for _, r in rows], index=index)


def ci95_half_width(values: object) -> float:
    """Half-width of the 95 % confidence interval of the mean of ``values`` (NaN ignored):
    t_{0.975, n-1} s / sqrt(n), s the sample standard deviation (Student's t, the runs taken
    as independent draws); NaN for fewer than two values."""
    from scipy.stats import t

    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size < 2:
        return math.nan
    return float(t.ppf(0.975, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))


def wilson95(k: int, n: int) -> tuple[float, float]:
    """The 95 % Wilson score interval of a share of ``k`` in ``n`` (NaN, NaN for n = 0): the
    interval that stays informative at 0 of n (upper end z^2 / (n + z^2))."""
    if n <= 0:
        return math.nan, math.nan
    from scipy.stats import binomtest

    ci = binomtest(k, n).proportion_ci(0.95, method="wilson")
    return float(ci.low), float(ci.high)


def _sumo_speeds(runs: pd.DataFrame) -> dict[tuple[str, int], float]:
    """(scenario, seed) -> mean speed of SUMO's own driver there (its default parameters)."""
    if "controller" not in runs.columns or "seed" not in runs.columns:
        return {}
    sel = (runs["controller"] == "sumo") & (runs["overrides"] == "")
    if "run_status" in runs.columns:
        sel &= runs["run_status"] == "ok"
    ref = runs[sel]
    return {(str(sc), int(sd)): float(v) for sc, sd, v in
            zip(ref["scenario"], ref["seed"], _col(ref, "mean_speed_mps"), strict=True)
            if math.isfinite(v) and v > 0}


def _fmt(v: object, header: str) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    if isinstance(v, str):
        return v or "—"
    if header in ("runs", "failed"):
        return str(int(v))
    if header in ("runs with any", "speed / v_ref"):
        return f"{100 * float(v):.0f} %"
    if header == "speed / sumo":
        return f"{100 * float(v):.1f} %"
    if header == "collisions total":
        return f"{float(v):g}"
    return f"{float(v):.2f}"


#: The columns whose cells carry their confidence half-width, and its column.
_CI_OF = {"mean speed [m/s]": "mean speed ci95 [m/s]", "speed / sumo": "speed / sumo ci95"}


def _ci_text(row: pd.Series, header: str) -> str:
    """`` ± h`` for a column with a finite confidence half-width (in its cell's units)."""
    if header == "runs with any":
        lo, hi = row.get("runs with any lo95", math.nan), row.get("runs with any hi95", math.nan)
        if not (isinstance(hi, float) and math.isfinite(hi)):
            return ""
        return f" ({100 * lo:.{0 if lo == 0.0 else 1}f}–{100 * hi:.1f})"
    col = _CI_OF.get(header)
    h = row.get(col, math.nan) if col is not None else math.nan
    if not (isinstance(h, float) and math.isfinite(h)):  # NaN also where the mean is
        return ""
    return f" ± {100 * h:.1f}" if header == "speed / sumo" else f" ± {h:.2f}"


def to_markdown(stats: pd.DataFrame, controller_order: Sequence[str] = (),
                scenario_order: Sequence[str] = ()) -> str:
    """A Markdown table per scenario of :func:`summarise_runs` output, in the given orders."""
    order = {c: i for i, c in enumerate(controller_order)}
    out: list[str] = []
    headers = [c for c, _ in _COLUMNS] + ["paper"]
    stats = stats.copy()
    stats["collisions"] = [
        "—" if not math.isfinite(m) else f"{m:.2f} ({lo:g}–{hi:g})"
        for m, lo, hi in zip(stats["collisions mean"].astype(float),
                             stats["collisions min"].astype(float),
                             stats["collisions max"].astype(float), strict=True)
    ]
    present = list(dict.fromkeys(stats.index.get_level_values("scenario")))
    scenarios = [s for s in scenario_order if s in present]
    scenarios += [s for s in present if s not in scenarios]
    for scenario in scenarios:
        block = stats.xs(scenario, level="scenario", drop_level=False)
        out.append(f"### {scenario}\n")
        multi = block.index.get_level_values("overrides").nunique() > 1 or (
            block.index.get_level_values("overrides") != ""
        ).any()
        first = ["controller"] + (["parameters"] if multi else [])
        out.append("| " + " | ".join(first + headers) + " |")
        out.append("|" + "|".join(["---"] * len(first) + ["---:"] * (len(headers) - 1) + ["---"])
                   + "|")
        keys = sorted(block.index, key=lambda k: (order.get(k[1], len(order)), k[1], k[2]))
        for k in keys:
            row = block.loc[k]
            cells = [f"`{k[1]}`"] + ([k[2] or "(defaults)"] if multi else [])
            cells += [_fmt(row[h], h) + _ci_text(row, h) for h in headers]
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)
