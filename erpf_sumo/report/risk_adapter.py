"""Bridge to the risk model's own plotting functions (:mod:`erpf_sumo.plots.risk_figures`).

The report does not redraw risk fields or ellipses itself; it picks a traffic scene from
a stored run and hands it to the risk figures module.
"""

from __future__ import annotations

import pandas as pd

from erpf_sumo.report.figures import MissingData


def _risk_figures():
    try:
        from erpf_sumo.plots import risk_figures
    except ImportError as exc:
        raise MissingData(f"the risk figures module is not available ({exc})") from None
    return risk_figures


def heatmaps(steps: pd.DataFrame | None, neighbours: pd.DataFrame, title: str):
    """ERPF vs RPF field heatmaps at two instants of a run."""
    _risk_figures()
    raise MissingData("ERPF vs RPF heatmap adapter not connected yet")


def ellipse_grid():
    """The TTC x TWH ellipse grid."""
    _risk_figures()
    raise MissingData("ellipse grid adapter not connected yet")
