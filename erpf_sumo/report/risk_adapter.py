"""Bridge to the risk model's own plotting functions (:mod:`erpf_sumo.plots.risk_figures`).

The report does not redraw risk fields or ellipses itself: it turns the stored logs of one
run into the ``Scene`` sequence that :func:`~erpf_sumo.plots.risk_figures.field_heatmap_figure`
takes (one scene per control step up to the instant, so the history evolution factor sees
the run's real past) and hands it over, with the risk parameters the run used.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from erpf_sumo.report.figures import MissingData
from erpf_sumo.scenarios import EGO_LENGTH, EGO_WIDTH

PAPER_INSTANTS = (3.0, 9.0)  # [s] the paper's ERPF vs RPF heatmaps are at t = 3 s and 9 s


def _risk_figures():
    from erpf_sumo.plots import risk_figures

    return risk_figures


def risk_params_of(controller: str, overrides: dict[str, str]):
    """The RiskParams a run of ``controller`` with ``overrides`` used (defaults if unknown)."""
    from erpf_sumo.risk import RiskParams

    try:
        from erpf_sumo.control.controllers import build_params, controller_params

        known = set(controller_params(controller))
        return build_params(controller, {k: v for k, v in overrides.items() if k in known})[
            "risk"]
    except (ImportError, KeyError, ValueError, TypeError):
        return RiskParams()


# The heatmap window around the ego (as drawn by risk_figures.field_heatmap_figure).
WINDOW_BEHIND, WINDOW_AHEAD = 10.0, 110.0  # [m]
WINDOW_Y = (0.0, 7.0)  # [m]


def pick_instants(steps: pd.DataFrame, neighbours: pd.DataFrame,
                  wanted: Sequence[float] = PAPER_INSTANTS) -> list[float]:
    """Control instants [s] nearest to ``wanted`` with a neighbour inside the heatmap window.

    Instants past the end of the run are replaced by 1/3 and 2/3 of its duration. A window
    without any neighbour would show an empty field.
    """
    ego = steps[["t", "x"]].rename(columns={"x": "ego_x"})
    ego = ego.assign(_t=ego["t"].round(6)).drop(columns="t")
    nb = neighbours.assign(_t=neighbours["t"].round(6)).merge(ego, on="_t", how="inner")
    ahead = nb["x"] - nb["ego_x"]
    inside = ((ahead > -WINDOW_BEHIND) & (ahead < WINDOW_AHEAD)
              & (nb["y"] > WINDOW_Y[0]) & (nb["y"] < WINDOW_Y[1]))
    times = np.sort(nb.loc[inside, "t"].unique())
    if times.size == 0:
        raise MissingData("no neighbour came within the heatmap window (10 m behind to 110 m "
                          "ahead of the ego, on the first two lanes) during the run")
    t_end = float(steps["t"].max())
    goals = list(wanted) if max(wanted) <= t_end else [t_end / 3, 2 * t_end / 3]
    return [float(times[np.argmin(np.abs(times - g))]) for g in goals]


def scenes_until(steps: pd.DataFrame, neighbours: pd.DataFrame, t: float) -> list:
    """One ``Scene`` per control step of the run, from its start to instant ``t``."""
    rf = _risk_figures()
    need = {"t", "x", "y", "v"} - set(steps.columns)
    need_nb = {"t", "id", "x", "y", "vx", "length", "width"} - set(neighbours.columns)
    if need or need_nb:
        raise MissingData(f"logs lack column(s) {', '.join(sorted(need | need_nb))}")
    st = steps[steps["t"] <= t + 1e-9].sort_values("t")
    by_t = {round(float(k), 6): g for k, g in neighbours.groupby("t")}
    empty = neighbours.iloc[:0]
    scenes = []
    for row in st.itertuples(index=False):
        g = by_t.get(round(float(row.t), 6), empty)
        scenes.append(rf.Scene(
            t=float(row.t), ego_x=float(row.x), ego_y=float(row.y), ego_v=float(row.v),
            ids=tuple(g["id"].astype(str)),
            x=g["x"].to_numpy(float), y=g["y"].to_numpy(float), vx=g["vx"].to_numpy(float),
            length=g["length"].to_numpy(float), width=g["width"].to_numpy(float),
            ego_length=EGO_LENGTH, ego_width=EGO_WIDTH,
        ))
    if not scenes or not len(scenes[-1].ids):
        raise MissingData(f"no neighbour sensed at t = {t:.1f} s")
    return scenes


def heatmap(steps: pd.DataFrame | None, neighbours: pd.DataFrame, t: float, title: str,
            params=None):
    """RPF vs ERPF field heatmaps (the risk module's figure) at instant ``t`` of a run."""
    rf = _risk_figures()
    if steps is None or steps.empty:
        raise MissingData("no per-step log for the heatmap run")
    fig = rf.field_heatmap_figure(scenes_until(steps, neighbours, t), params)
    # the risk module's title names its own demo scene: say which run this is instead
    fig.suptitle(f"Risk field seen by an ego placed at (x, y): {title}, t = {t:.1f} s "
                 "(history: the run's own)", fontsize=10.5)
    return fig


def ellipse_grid(params=None):
    """The TTC x TWH ellipse grid (the risk module's figure)."""
    return _risk_figures().ellipse_grid_figure(params)
