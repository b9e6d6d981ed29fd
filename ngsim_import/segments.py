"""Find candidate overtaking segments in a cleaned dataset.

A *segment* is a stretch of time during which one recorded vehicle (the candidate leader)

* drives at least ``min_dv`` slower than the mean speed of the other vehicles within
  ``radius`` metres of it (any lane, at the same instant), and
* has an adjacent mainline lane (left: Lane_ID - 1 >= 1; right: Lane_ID + 1 <= 6) with no
  vehicle front within ``free_behind`` metres behind to ``free_ahead`` metres ahead of its
  own front,

without interruption for at least ``min_duration`` seconds. Everything is vectorised with
sorted keys and ``searchsorted`` (no loop over vehicles or instants).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from erpf_sumo.checks import dotted, non_negative, positive
from erpf_sumo.errors import UserError


@dataclass(frozen=True)
class SegmentParams:
    """Segment criteria.

    Attributes
    ----------
    min_dv : float [m/s]
        How much slower than the surrounding traffic the leader must be.
    radius : float [m]
        Longitudinal half-width of the neighbourhood whose mean speed is the traffic speed.
    free_behind, free_ahead : float [m]
        Stretch of the adjacent lane, relative to the leader's front, that must be empty.
    min_duration : float [s]
        Shortest segment reported.
    min_neighbours : int
        Vehicles needed in the neighbourhood for a traffic speed to count.
    """

    min_dv: float = 2.0
    radius: float = 100.0
    free_behind: float = 30.0
    free_ahead: float = 20.0
    min_duration: float = 4.0
    min_neighbours: int = 2

    def __post_init__(self) -> None:
        label = dotted("SegmentParams")
        positive(self, "radius", "free_behind", "free_ahead", "min_duration", label=label)
        non_negative(self, "min_dv", label=label)
        if self.min_neighbours < 1:
            raise ValueError("SegmentParams.min_neighbours must be >= 1")


_K = 1.0e4  # key stride [m]: more than any x span, so (group, x) sorts as one float
_X_OFF = 1000.0  # makes every x positive [m]


def find_segments(
    rows: pd.DataFrame, t_origin: float, params: SegmentParams | None = None
) -> pd.DataFrame:
    """Candidate overtaking segments of one period.

    Parameters
    ----------
    rows : DataFrame
        Columns ``vehicle_id, track, t, x, vx, lane_id`` (one period, cleaned).
    t_origin : float [s epoch]
        Times are reported relative to this (the period's first row).
    params : SegmentParams

    Returns
    -------
    DataFrame
        One row per segment: ``vehicle_id, side, lane_id, t_start, t_end, duration`` [s],
        ``x_start`` [m], ``leader_speed``, ``traffic_speed`` [m/s]; longest first.
    """
    prm = params or SegmentParams()
    cols = [
        "vehicle_id",
        "side",
        "lane_id",
        "t_start",
        "t_end",
        "duration",
        "x_start",
        "leader_speed",
        "traffic_speed",
    ]
    if rows.empty:
        return pd.DataFrame(columns=cols)
    r = rows.sort_values(["vehicle_id", "track", "t"], kind="stable").reset_index(drop=True)
    t = r["t"].to_numpy(float)
    x = r["x"].to_numpy(float) + _X_OFF
    v = r["vx"].to_numpy(float)
    lane = r["lane_id"].to_numpy(np.int64)
    veh = r["vehicle_id"].to_numpy(np.int64)
    trk = r["track"].to_numpy(np.int64)
    dts = np.diff(t)
    same = (veh[1:] == veh[:-1]) & (trk[1:] == trk[:-1])
    dt = float(np.median(dts[same])) if same.any() else 0.1
    k = np.round((t - t.min()) / dt).astype(np.int64)

    # Traffic speed: mean speed of the others within +-radius at the same instant.
    key = k * _K + x
    o = np.argsort(key, kind="stable")
    ks = key[o]
    csum = np.concatenate([[0.0], np.cumsum(v[o])])
    lo = np.searchsorted(ks, key - prm.radius, "left")
    hi = np.searchsorted(ks, key + prm.radius, "right")
    count = hi - lo - 1
    traffic = np.where(count > 0, (csum[hi] - csum[lo] - v) / np.maximum(count, 1), np.nan)
    slow = (count >= prm.min_neighbours) & (traffic - v >= prm.min_dv)

    # Free adjacent lane.
    lkey = (k * 8 + lane) * _K + x
    lo_sorted = np.sort(lkey)

    def free(adj: np.ndarray) -> np.ndarray:
        q = (k * 8 + adj) * _K + x
        a = np.searchsorted(lo_sorted, q - prm.free_behind, "left")
        b = np.searchsorted(lo_sorted, q + prm.free_ahead, "right")
        return b == a

    out = []
    for side, adj, valid in (
        ("left", lane - 1, lane - 1 >= 1),
        ("right", lane + 1, (lane + 1 <= 6) & (lane <= 6)),
    ):
        cond = slow & valid & free(adj)
        # Runs of consecutive samples of one track.
        brk = np.ones(cond.size, dtype=bool)
        brk[1:] = ~same | (k[1:] - k[:-1] != 1) | (cond[1:] != cond[:-1])
        starts = np.flatnonzero(brk)
        ends = np.append(starts[1:], cond.size) - 1
        keep = cond[starts] & ((t[ends] - t[starts]) >= prm.min_duration - 1e-9)
        for s0, e0 in zip(starts[keep], ends[keep], strict=True):
            out.append(
                (
                    int(veh[s0]),
                    side,
                    int(np.bincount(lane[s0 : e0 + 1]).argmax()),
                    float(t[s0] - t_origin),
                    float(t[e0] - t_origin),
                    float(t[e0] - t[s0]),
                    float(x[s0] - _X_OFF),
                    float(v[s0 : e0 + 1].mean()),
                    float(np.nanmean(traffic[s0 : e0 + 1])),
                )
            )
    res = pd.DataFrame(out, columns=cols)
    return res.sort_values(["duration", "vehicle_id"], ascending=[False, True]).reset_index(
        drop=True
    )


def dataset_segments(
    path: str, period: str | None = None, params: SegmentParams | None = None
) -> pd.DataFrame:
    """:func:`find_segments` over one period of a dataset written by ``ngsim convert``."""
    from ngsim_import.dataset import load_window, open_dataset, resolve_period

    info = open_dataset(path)
    per = resolve_period(info, period)
    tab = load_window(path, period=per, columns=["vehicle_id", "track", "t", "x", "vx", "lane_id"])
    if tab.num_rows == 0:
        raise UserError(f"{path}: period {per} has no rows")
    return find_segments(tab.to_pandas(), info.periods[per]["t_start"], params)


@dataclass(frozen=True)
class ReplayHint:
    """A segment's replay as ``erpf-sumo replay`` runs it (see :func:`replay_hint`).

    Attributes
    ----------
    vehicle_id : int
    side : str
    t_start : float [s]
        The segment's start (seconds of the period).
    window : tuple[float, float] [s]
        ``--window`` of the replay: it starts where the ego first fits behind the leader
        at or after ``t_start`` and runs to the end of the period.
    """

    vehicle_id: int
    side: str
    t_start: float
    window: tuple[float, float]


def replay_hint(
    path: str, period: str, seg: pd.DataFrame, max_tries: int = 5
) -> ReplayHint | None:
    """The first of the first ``max_tries`` segments of ``seg`` that ``erpf-sumo replay``
    accepts with the printed ``--leader``, ``--side`` and ``--window``, or None.

    The window is the one ``erpf-sumo sweep --ngsim`` replays for the segment: from the
    first moment at or after its start at which the ego fits behind the leader (the replay
    with an explicit ``--window`` places the ego at the window start and refuses it there
    otherwise) to the end of the period. Each candidate is checked by planning that replay
    (:func:`ngsim_import.replay.plan_replay`, no simulation).
    """
    import math
    import tempfile

    from ngsim_import.replay import ReplayConfig, plan_replay
    from ngsim_import.sweep import period_span

    # the sweep's window end, cut to the 0.1 s the printed --window shows
    span = math.floor(period_span(path, period)[1] * 10 + 1e-6) / 10
    out = Path(tempfile.gettempdir())  # planning writes nothing
    for row in seg.head(max_tries).itertuples(index=False):
        vid, side, t0 = int(row.vehicle_id), str(row.side), round(float(row.t_start), 1)
        if t0 >= span:
            continue
        try:
            swept = plan_replay(ReplayConfig(data=Path(path), out=out, period=period,
                                             window=(t0, span), leader=vid, side=side,
                                             fit_start=True))
            window = (round(swept.window[0], 1), span)
            plan_replay(ReplayConfig(data=Path(path), out=out, period=period, window=window,
                                     leader=vid, side=side))
        except UserError:
            continue
        return ReplayHint(vid, side, float(row.t_start), window)
    return None
