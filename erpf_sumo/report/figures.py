"""The report's figures, one function each; every function returns a matplotlib Figure.

No pyplot: figures are built with :class:`matplotlib.figure.Figure` (Agg canvas), so the
report runs headless and leaves no global state. A function raises :class:`MissingData`
with a one-line reason when the data it needs is not in the store; the report then shows
that reason in place of the figure.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from erpf_sumo.report.paper import paper_metrics

LANE_WIDTH = 3.5  # [m] the paper's lanes (centres 1.75, 5.25, 8.75 m)

_COLOURS = {
    "mpc": "#7f7f7f",
    "rpf": "#ff7f0e",
    "cbf": "#9467bd",
    "erpf-basic": "#17becf",
    "erpf": "#1f4e9c",
}
_EXTRA = ("#2ca02c", "#d62728", "#8c564b", "#e377c2", "#bcbd22")


class MissingData(Exception):
    """The data a figure needs is not in the store (the message says which)."""


def controller_colour(name: str, order: Sequence[str] = ()) -> str:
    if name in _COLOURS:
        return _COLOURS[name]
    others = [c for c in order if c not in _COLOURS]
    i = others.index(name) if name in others else abs(hash(name))
    return _EXTRA[i % len(_EXTRA)]


def _time_col(df: pd.DataFrame) -> str:
    for c in ("t", "time", "t_s"):
        if c in df.columns:
            return c
    raise MissingData(f"the log has no time column (t); columns: {', '.join(df.columns)}")


def comparison_bars(
    stats: pd.DataFrame, scenarios: Sequence[str], controllers: Sequence[str]
) -> Figure:
    """Mean speed (whiskers: its 95 % confidence interval) and collisions per run, per
    controller, grouped by scenario.

    Parameters
    ----------
    stats : DataFrame
        :func:`erpf_sumo.report.tables.summarise_runs` output, one parameter set per
        (scenario, controller) (see ``build.representative_runs``).
    scenarios, controllers : sequence of str
        Order of the groups and of the bars in a group.

    Black diamonds mark the paper's value where the paper gives one.
    """
    if stats.empty:
        raise MissingData("no successful runs")
    sub = stats.droplevel("overrides") if "overrides" in stats.index.names else stats
    if not sub.index.is_unique:
        raise ValueError("comparison_bars needs one parameter set per scenario and controller")
    fig = Figure(figsize=(max(7.0, 1.9 * len(scenarios) + 2.5), 6.4), layout="constrained")
    ax_v, ax_c = fig.subplots(2, 1, sharex=True)
    n = max(len(controllers), 1)
    width = 0.8 / n
    centres = np.arange(len(scenarios), dtype=float)
    paper_done = False
    for j, ctrl in enumerate(controllers):
        xs = centres - 0.4 + width * (j + 0.5)
        v = np.full(len(scenarios), np.nan)
        v_ci = np.full(len(scenarios), np.nan)
        c_mean = np.full(len(scenarios), np.nan)
        c_lo = np.full(len(scenarios), np.nan)
        c_hi = np.full(len(scenarios), np.nan)
        for i, scen in enumerate(scenarios):
            if (scen, ctrl) in sub.index:
                r = sub.loc[(scen, ctrl)]
                v[i] = r["mean speed [m/s]"]
                v_ci[i] = r["mean speed ci95 [m/s]"]
                c_mean[i] = r["collisions mean"]
                c_lo[i] = r["collisions min"]
                c_hi[i] = r["collisions max"]
        colour = controller_colour(ctrl, controllers)
        ax_v.bar(xs, v, width, color=colour, label=ctrl, yerr=np.nan_to_num(v_ci), capsize=2,
                 error_kw={"elinewidth": 0.8, "ecolor": "#333333"})
        err = np.vstack([c_mean - c_lo, c_hi - c_mean])
        ax_c.bar(xs, c_mean, width, color=colour, yerr=np.nan_to_num(err), capsize=2,
                 error_kw={"elinewidth": 0.8, "ecolor": "#333333"})
        for x_i, m_i, hi_i in zip(xs, c_mean, c_hi, strict=True):
            if np.isfinite(m_i):
                ax_c.annotate(f"{m_i:.2g}", (x_i, hi_i if np.isfinite(hi_i) else m_i),
                              xytext=(0, 2), textcoords="offset points", ha="center",
                              va="bottom", fontsize=7, color="#333333")
        for i, scen in enumerate(scenarios):
            pm = paper_metrics(scen, ctrl)
            kw = {"marker": "D", "color": "black", "ms": 5, "zorder": 5}
            lab = None if paper_done else "paper"
            if "mean_speed_mps" in pm:
                ax_v.plot(xs[i], pm["mean_speed_mps"], ls="none", label=lab, **kw)
                paper_done = True
            pc = pm.get("collisions_mean", pm.get("collisions"))
            if pc is not None:
                ax_c.plot(xs[i], pc, ls="none", **kw)
    ax_v.set_ylabel("mean speed [m/s]\n(whisker: 95 % confidence)")
    ax_c.set_ylabel("collisions per run\n(bar: mean, whisker: min–max)")
    ax_c.set_xticks(centres, list(scenarios), rotation=15)
    for ax in (ax_v, ax_c):
        ax.grid(axis="y", alpha=0.3)
        ax.set_axisbelow(True)
    ax_v.legend(ncols=min(n + 1, 6), loc="lower center", bbox_to_anchor=(0.5, 1.0),
                frameon=False, fontsize=9)
    ax_c.set_ylim(bottom=0, top=max(ax_c.get_ylim()[1] * 1.08, 1.0))
    return fig


def trajectories(
    steps: Mapping[str, pd.DataFrame], title: str, controllers: Sequence[str] = ()
) -> Figure:
    """Ego path y over x and speed over time, one line per controller (one seed).

    Parameters
    ----------
    steps : mapping controller -> per-step log (columns t, x, y, v)
    title : str
    """
    steps = {c: df for c, df in steps.items() if df is not None and len(df)}
    if not steps:
        raise MissingData("no per-step logs for this seed")
    order = list(controllers) or list(steps)
    fig = Figure(figsize=(9.0, 6.0), layout="constrained")
    ax_xy, ax_v = fig.subplots(2, 1)
    ys: list[float] = []
    for ctrl in sorted(steps, key=lambda c: order.index(c) if c in order else len(order)):
        df = steps[ctrl]
        missing = {"x", "y", "v"} - set(df.columns)
        if missing:
            raise MissingData(f"the {ctrl} step log has no column(s) {', '.join(sorted(missing))}")
        t = _time_col(df)
        colour = controller_colour(ctrl, order)
        ax_xy.plot(df["x"], df["y"], color=colour, lw=1.6, label=ctrl)
        ax_v.plot(df[t], df["v"], color=colour, lw=1.6, label=ctrl)
        ys += [float(df["y"].min()), float(df["y"].max())]
    lo = np.floor(min(ys) / LANE_WIDTH) * LANE_WIDTH
    hi = np.ceil(max(ys) / LANE_WIDTH) * LANE_WIDTH
    for yb in np.arange(lo, hi + 1e-9, LANE_WIDTH):
        ax_xy.axhline(yb, color="#999999", lw=0.8, ls="--", zorder=0)
    ax_xy.set_ylim(lo - 0.5, hi + 0.5)
    ax_xy.set_xlabel("x [m]")
    ax_xy.set_ylabel("y [m]")
    ax_xy.set_title(f"{title}: ego path (dashed: lane lines)")
    ax_v.set_xlabel("t [s]")
    ax_v.set_ylabel("speed [m/s]")
    ax_v.set_title("ego speed")
    for ax in (ax_xy, ax_v):
        ax.grid(alpha=0.3)
    ax_v.legend(ncols=min(len(steps), 5), fontsize=9, loc="best")
    return fig


def ef_distance(
    neighbours: pd.DataFrame, title: str, ef_threshold: float, safety_distance: float
) -> Figure:
    """EF per neighbour over time (with the EF threshold) and distance per neighbour.

    Parameters
    ----------
    neighbours : DataFrame
        Per step and neighbour log of one run: columns t, id, ef and the distance, taken
        from ``clearance_m`` (footprint gap, what the safety distance bounds) or else
        ``distance_m`` / ``distance``.
    ef_threshold : float [-]
        The critical EF (the paper's 2.2).
    safety_distance : float [m]
        The clearance threshold drawn on the distance panel (whose axis stops at 50 m).
    """
    if neighbours is None or neighbours.empty:
        raise MissingData("no neighbour log for this run")
    missing = {"id", "ef"} - set(neighbours.columns)
    if missing:
        raise MissingData(f"the neighbour log has no column(s) {', '.join(sorted(missing))}")
    dcol = next((c for c in ("clearance_m", "distance_m", "distance") if c in neighbours), None)
    if dcol is None:
        raise MissingData("the neighbour log has no clearance_m / distance_m column")
    t = _time_col(neighbours)
    fig = Figure(figsize=(9.0, 6.0), layout="constrained")
    ax_ef, ax_d = fig.subplots(2, 1, sharex=True)
    ids = sorted(neighbours["id"].astype(str).unique())
    cmap = _qualitative(len(ids))
    for k, vid in enumerate(ids):
        g = neighbours[neighbours["id"].astype(str) == vid].sort_values(t)
        ax_ef.plot(g[t], g["ef"], color=cmap[k], lw=1.4, label=vid)
        ax_d.plot(g[t], g[dcol], color=cmap[k], lw=1.4, label=vid)
    ax_ef.axhline(ef_threshold, color="#c00000", ls="--", lw=1.2,
                  label=f"EF threshold {ef_threshold:g}")
    ax_d.axhline(safety_distance, color="#c00000", ls="--", lw=1.2,
                 label=f"clearance threshold {safety_distance:g} m")
    ax_ef.set_ylabel("EF [-]")
    ax_ef.set_title(f"{title}: adaptive evolution factor per neighbour")
    what = "clearance (footprint gap)" if dcol == "clearance_m" else "distance"
    ax_d.set_ylabel(f"{what} [m]")
    ax_d.set_xlabel("t [s]")
    ax_d.set_title(f"{what} to each neighbour")
    # what matters is near the threshold: far-away neighbours are cut off at 50 m
    top = float(np.nanmax(neighbours[dcol].to_numpy(float))) if len(neighbours) else 1.0
    ax_d.set_ylim(0.0, max(min(top * 1.05, 50.0), 3.0 * safety_distance))
    for ax in (ax_ef, ax_d):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncols=min(len(ids) + 1, 4), loc="upper right")
    return fig


def parse_label(label: str) -> dict[str, str]:
    """``"k1=v1,k2=v2"`` (``RunSpec.overrides_label``) -> dict; a comma inside a value is kept."""
    out: dict[str, str] = {}
    last = None
    for piece in (label or "").split(","):
        if "=" in piece:
            last, _, v = piece.partition("=")
            out[last] = v
        elif last is not None:
            out[last] += "," + piece
    return out


def param_study(
    runs: pd.DataFrame, key: str, default_of: Callable[[str, str], object]
) -> Figure:
    """Collisions, mean speed and RMS jerk against the value of parameter ``key``.

    Parameters
    ----------
    runs : DataFrame
        Successful runs; ``overrides`` labels carry the parameter values.
    key : str
        The parameter studied.
    default_of : callable
        ``default_of(controller, key)``: the value a run without ``key`` in its overrides
        used (None if unknown: such runs are left out).

    One line per (scenario, controller) with at least two values of ``key``; metrics are
    means over that value's runs (all seeds, and all values of any other varied key).
    """
    vals = []
    for lab, ctrl in zip(runs["overrides"].fillna(""), runs["controller"], strict=True):
        v = parse_label(lab).get(key, default_of(ctrl, key))
        try:
            vals.append(float(v))  # type: ignore[arg-type]
        except (TypeError, ValueError):
            vals.append(np.nan)
    df = runs.assign(_v=vals).dropna(subset=["_v"])
    metrics = [("collisions", "collisions per run"), ("mean_speed_mps", "mean speed [m/s]"),
               ("rms_jerk_mps3", "RMS jerk [m/s³]")]
    fig = Figure(figsize=(8.0, 8.0), layout="constrained")
    axes = fig.subplots(len(metrics), 1, sharex=True)
    n = 0
    for (scen, ctrl), g in df.groupby(["scenario", "controller"], sort=True):
        if g["_v"].nunique() < 2:
            continue
        for ax, (col, _) in zip(axes, metrics, strict=True):
            if col not in g:
                continue
            m = pd.to_numeric(g[col], errors="coerce").groupby(g["_v"]).mean()
            ax.plot(m.index, m.to_numpy(), marker="o", lw=1.4, label=f"{scen} / {ctrl}",
                    color=_qualitative(12)[n % 10])
        n += 1
    if n == 0:
        raise MissingData(f"no scenario and controller with two or more values of {key!r}")
    xs = df["_v"].to_numpy()
    if np.all(xs > 0) and xs.max() / xs.min() >= 10:
        axes[-1].set_xscale("log")
    for ax, (_, label) in zip(axes, metrics, strict=True):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_title(f"parameter study: {key} (mean over runs)")
    axes[0].legend(fontsize=8, ncols=2)
    axes[-1].set_xlabel(key)
    return fig


def _qualitative(n: int) -> list:
    import matplotlib as mpl

    cmap = mpl.colormaps["tab10"]
    return [cmap(i % 10) for i in range(max(n, 1))]


def save(fig: Figure, path) -> None:
    """Write ``fig`` as PNG (120 dpi)."""
    fig.savefig(path, dpi=120)
