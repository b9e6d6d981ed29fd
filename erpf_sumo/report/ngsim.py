"""The NGSIM section of ``report.md``: replays of recorded traffic (``sweep --ngsim``).

Runs of a store are NGSIM runs when their ``ngsim_mode`` column is set ("segment" or
"replace"); the recorded drivers' own runs are controller ``human``. The section has

- per metric the distribution over runs of each controller and of the human drivers
  (empirical CDFs, one panel per metric: :func:`cdf_figure`);
- collisions by kind (:func:`collision_table`): the ego's own (``collisions_ego``: its front
  involved, or it moved into the other) and those of the others (``collisions_other``: a
  recorded vehicle, which cannot react, ran into it);
- the runs where each controller did worst (:func:`worst_runs`), with the ``erpf-sumo
  replay`` command that repeats each.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

HUMAN = "human"

#: (column, label, better) of the metrics compared; better: "high" or "low".
METRICS: tuple[tuple[str, str, str], ...] = (
    ("mean_speed_mps", "mean speed [m/s]", "high"),
    ("progress_m", "progress [m]", "high"),
    ("min_clearance_m", "minimum clearance [m]", "high"),
    ("min_ttc_s", "minimum TTC [s]", "high"),
    ("rms_jerk_mps3", "RMS jerk [m/s^3]", "low"),
)
CLEARANCE_FLOOR = 2.0  # [m] the clearance the goals count runs against


def ngsim_runs(ok: pd.DataFrame) -> pd.DataFrame:
    """The NGSIM runs among the successful runs ``ok`` (empty when there are none)."""
    if "ngsim_mode" not in ok.columns:
        return ok.iloc[0:0]
    return ok[ok["ngsim_mode"].notna()]


def cdf_figure(runs: pd.DataFrame, controllers: Sequence[str]) -> Figure:
    """Empirical CDF of each metric of :data:`METRICS`, one line per controller (human
    drivers dashed). A run without a value (e.g. TTC never defined) is left out."""
    from erpf_sumo.report.figures import MissingData, controller_colour

    cols = [m for m in METRICS if m[0] in runs.columns and runs[m[0]].notna().any()]
    if runs.empty or not cols:
        raise MissingData("no NGSIM runs with metrics in the store")
    fig = Figure(figsize=(3.2 * len(cols), 3.0), layout="constrained")
    axes = fig.subplots(1, len(cols), squeeze=False)[0]
    for ax, (col, label, better) in zip(axes, cols, strict=True):
        for ctrl in controllers:
            v = np.sort(runs.loc[runs["controller"] == ctrl, col].dropna().to_numpy(float))
            if v.size == 0:
                continue
            y = np.arange(1, v.size + 1) / v.size
            ax.step(v, y, where="post", label=f"{ctrl} ({v.size})",
                    color="black" if ctrl == HUMAN else controller_colour(ctrl, controllers),
                    linestyle="--" if ctrl == HUMAN else "-")
        ax.set_xlabel(label + (" (higher is better)" if better == "high" else
                               " (lower is better)"), fontsize=8)
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("fraction of runs")
    axes[0].legend(fontsize=7)
    return fig


def collision_table(runs: pd.DataFrame, controllers: Sequence[str]) -> pd.DataFrame:
    """Per controller: runs, collisions of each kind and runs with one of the ego's own."""
    rows = []
    for ctrl in controllers:
        r = runs[runs["controller"] == ctrl]
        if r.empty:
            continue
        ego = r.get("collisions_ego", pd.Series(0, index=r.index)).fillna(0).astype(int)
        other = r.get("collisions_other", pd.Series(0, index=r.index)).fillna(0).astype(int)
        clear = r["min_clearance_m"].astype(float) if "min_clearance_m" in r else None
        rows.append({"controller": ctrl, "runs": len(r),
                     "collisions_ego": int(ego.sum()), "collisions_other": int(other.sum()),
                     "runs_with_own_collision": int((ego > 0).sum()),
                     f"runs_clearance_ge_{CLEARANCE_FLOOR:g}m":
                         int((clear >= CLEARANCE_FLOOR).sum()) if clear is not None else 0,
                     "mean_speed_mps": float(r["mean_speed_mps"].mean())})
    return pd.DataFrame(rows)


def replay_command(row: pd.Series) -> str:
    """The ``erpf-sumo replay`` command that repeats one NGSIM run."""
    start = float(row["replay_start_s"])
    end = float(row["replay_end_s"])
    parts = ["erpf-sumo replay", str(row["ngsim_data"])]
    if isinstance(row.get("ngsim_period"), str):
        parts += ["--period", row["ngsim_period"]]
    parts += ["--window", f"{start:.3f}:{float(row['window_end_s']):.3f}"]
    vid = int(row["ngsim_vehicle"])
    if row["ngsim_mode"] == "replace":
        parts += ["--replace", str(vid)]
    else:
        parts += ["--leader", str(vid), "--side", str(row.get("side") or "auto")]
    parts += ["--controller", str(row["controller"]), "--seed", str(int(row["seed"])),
              "--end", f"{end - start:.1f}"]
    if row.get("ngsim_handover") is True:
        parts.append("--handover")
    for item in filter(None, str(row.get("overrides") or "").split(",")):
        parts += ["--set", item]
    return " ".join(parts)


def worst_runs(runs: pd.DataFrame, n: int = 5) -> pd.DataFrame:
    """Per controller (not ``human``) the ``n`` runs where it did worst: most collisions of
    its own first, then the smallest minimum clearance, then the lowest mean speed."""
    ego = runs[runs["controller"] != HUMAN].copy()
    if ego.empty:
        return ego
    ego["_own"] = ego.get("collisions_ego", 0)
    ego = ego.sort_values(["controller", "_own", "min_clearance_m", "mean_speed_mps"],
                          ascending=[True, False, True, True])
    out = ego.groupby("controller", sort=False).head(n).drop(columns="_own")
    return out.assign(command=[replay_command(r) for _, r in out.iterrows()])


def section(runs: pd.DataFrame, controllers: Sequence[str], figure_md: list[str]) -> list[str]:
    """Markdown lines of the NGSIM section (``figure_md``: the CDF figure's lines)."""
    ctrls = [c for c in controllers if c != HUMAN] + ([HUMAN] if (runs["controller"]
                                                                   == HUMAN).any() else [])
    n_scen = runs["scenario"].nunique()
    modes = ", ".join(sorted(runs["ngsim_mode"].unique()))
    lines = ["## NGSIM replays", "",
             f"{len(runs)} successful runs on {n_scen} recorded situations ({modes}); "
             "`human` is the recorded driver the ego replaced, its metrics computed from the "
             "recording by the runner's metric code.", ""]
    lines += figure_md
    tab = collision_table(runs, ctrls)
    lines += ["### Collisions by kind", "",
              "`collisions_ego`: the ego's front involved or the ego moved into the other; "
              "`collisions_other`: a vehicle hit the ego from behind or moved into it "
              "(replayed vehicles follow their recording and cannot react; `--handover` "
              "hands them to SUMO's car-following model instead).", ""]
    lines += [_md_table(tab), ""]
    worst = worst_runs(runs)
    if not worst.empty:
        lines += ["### Where each controller did worst", "",
                  "| controller | situation | own collisions | min clearance [m] | "
                  "mean speed [m/s] | replay |", "|---|---|---|---|---|---|"]
        for _, r in worst.iterrows():
            lines.append(f"| {r['controller']} | {r['scenario']} | "
                         f"{int(r.get('collisions_ego', 0) or 0)} | "
                         f"{_num(r['min_clearance_m'])} | {_num(r['mean_speed_mps'])} | "
                         f"`{r['command']}` |")
        lines.append("")
    return lines


def _num(v: object) -> str:
    try:
        f = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return "-"
    return "-" if not np.isfinite(f) else f"{f:.2f}"


def _md_table(df: pd.DataFrame) -> str:
    head = "| " + " | ".join(df.columns) + " |"
    sep = "|" + "---|" * len(df.columns)
    body = ["| " + " | ".join(_num(v) if isinstance(v, float) else str(v) for v in row) + " |"
            for row in df.itertuples(index=False)]
    return "\n".join([head, sep, *body])
