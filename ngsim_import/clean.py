"""Cleaning of NGSIM trajectories: duplicates, gaps, impossible jumps, smoothing, derivatives.

Steps, all vectorised over every vehicle at once:

1. sort by (period, vehicle, time) and drop duplicate (period, vehicle, frame) rows (the
   data portal's CSV repeats some rows);
2. split each vehicle's record into *tracks* at gaps (a time step longer than
   ``gap_factor`` sampling periods; gaps are reported, never bridged);
3. reject physically impossible jumps: a single row that jumps away and back (a spike) is
   replaced by interpolation between its neighbours; a lasting jump (the step speed
   exceeds ``max_speed`` forward, ``max_reverse`` backward or ``max_lat_speed`` sideways)
   splits the track there;
4. smooth positions with a **Savitzky-Golay** filter and take speed and acceleration as
   the analytic derivatives of the same local polynomial fit.

Why Savitzky-Golay rather than the Thiemann-Treiber-Kesting (TTK, 2008) exponential
moving average: a local quadratic fit is exact for constant-acceleration motion, so
smoothing does not bias positions on curved (accelerating) pieces, whereas a symmetric
kernel smoother of positions shifts them by about ``a * sigma^2 / 2``; speed and
acceleration come from one consistent fit (no repeated finite differences, which amplify
the 0.1 s quantisation noise of NGSIM); it has no phase lag; and it handles track ends with
the same polynomial fit instead of a truncated kernel. The price, a slightly weaker
high-frequency suppression than TTK's exponential kernel, is paid back by using a longer
window for acceleration (``accel_window_s``) than for positions (``window_s``).

NGSIM's own ``v_Vel`` / ``v_Acc`` are kept in the dataset as ``v_raw`` / ``a_raw`` for
reference only; nothing downstream feeds them to a controller.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from scipy.signal import savgol_coeffs, savgol_filter

from erpf_sumo.checks import dotted, positive

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class CleanParams:
    """Cleaning settings.

    Attributes
    ----------
    window_s : float [s]
        Savitzky-Golay window for positions and speeds (1.5 s: 15 samples at 10 Hz).
    accel_window_s : float [s]
        Savitzky-Golay window for acceleration (3.1 s: 31 samples at 10 Hz).
    polyorder : int
        Order of the local polynomial (2: exact for constant acceleration).
    gap_factor : float
        A time step longer than this many sampling periods is a gap.
    max_speed : float [m/s]
        Fastest physically possible forward step speed (180 km/h).
    max_reverse : float [m/s]
        Fastest backward step speed accepted (measurement noise at standstill).
    max_lat_speed : float [m/s]
        Fastest lateral step speed accepted.
    min_track_samples : int
        Tracks shorter than this are dropped (and counted).
    """

    window_s: float = 1.5
    accel_window_s: float = 3.1
    polyorder: int = 2
    gap_factor: float = 1.5
    max_speed: float = 50.0
    max_reverse: float = 3.0
    max_lat_speed: float = 6.0
    min_track_samples: int = 5

    def __post_init__(self) -> None:
        positive(self, "window_s", "accel_window_s", "max_speed", "max_reverse",
                 "max_lat_speed", label=dotted("CleanParams"))
        if self.polyorder < 2:
            raise ValueError(f"CleanParams.polyorder must be >= 2, got {self.polyorder}")
        if self.gap_factor <= 1.0:
            raise ValueError(f"CleanParams.gap_factor must be > 1, got {self.gap_factor}")
        if self.min_track_samples < self.polyorder + 2:
            raise ValueError(
                f"CleanParams.min_track_samples must be >= polyorder + 2 = {self.polyorder + 2}"
            )


@dataclass
class CleanReport:
    """What cleaning did (counts are rows unless named otherwise)."""

    rows_in: int = 0
    duplicates: int = 0
    non_finite: int = 0
    spikes: int = 0
    jumps: int = 0
    gaps: int = 0
    short_track_rows: int = 0
    rows_out: int = 0
    vehicles: int = 0
    tracks: int = 0
    gap_examples: list[tuple[str, int, float, float]] = field(default_factory=list)
    """Up to 20 gaps as (period, vehicle_id, t_before [s], t_after [s])."""

    def merge(self, other: CleanReport) -> None:
        for name in (
            "rows_in",
            "duplicates",
            "non_finite",
            "spikes",
            "jumps",
            "gaps",
            "short_track_rows",
            "rows_out",
            "vehicles",
            "tracks",
        ):
            setattr(self, name, getattr(self, name) + getattr(other, name))
        self.gap_examples.extend(other.gap_examples[: max(0, 20 - len(self.gap_examples))])

    def as_dict(self) -> dict[str, Any]:
        d = {k: v for k, v in self.__dict__.items() if k != "gap_examples"}
        d["gap_examples"] = [list(g) for g in self.gap_examples]
        return d


def _track_starts(new_track: NDArray[np.bool_]) -> tuple[IntArray, IntArray]:
    starts = np.flatnonzero(new_track)
    lengths = np.diff(np.append(starts, new_track.size))
    return starts, lengths


def savgol_tracks(
    values: FloatArray,
    starts: IntArray,
    lengths: IntArray,
    window: int,
    polyorder: int,
    deriv: int,
    dt: float,
) -> FloatArray:
    """Savitzky-Golay filter applied to each track of a concatenation of tracks.

    Equal, sample by sample, to ``scipy.signal.savgol_filter(track, window, polyorder,
    deriv, delta=dt, mode="interp")`` on each track, but vectorised: one convolution for
    all interiors, one matrix product per end for all tracks at least ``window`` long;
    only shorter tracks are filtered one by one, with the longest odd window they allow.

    Parameters
    ----------
    values : (n,) float
        Samples of all tracks, track after track, uniformly spaced by ``dt`` within a track.
    starts, lengths : (T,) int
        First index and length of each track (all lengths > polyorder).
    window : int
        Odd window length [samples].
    polyorder, deriv : int
    dt : float [s]

    Returns
    -------
    (n,) float
        The filtered values (the ``deriv``-th derivative, per second^deriv).
    """
    h = window // 2
    long = lengths >= window
    if values.size and long.any():
        c, head, tail = _savgol_matrices(window, polyorder, deriv, dt)
        out = np.convolve(values, c, mode="same")  # a new array
        # Ends: least-squares polynomial on the first/last `window` samples, evaluated
        # (or differentiated) at the first/last h samples, exactly as mode="interp".
        s = starts[long]
        e = s + lengths[long]
        win = np.arange(window)
        idx_h = s[:, None] + win[None, :]
        idx_t = (e - window)[:, None] + win[None, :]
        out[s[:, None] + np.arange(h)[None, :]] = values[idx_h] @ head.T
        out[(e - h)[:, None] + np.arange(h)[None, :]] = values[idx_t] @ tail.T
    else:
        out = np.empty_like(values)
    for s0, n in zip(starts[~long], lengths[~long], strict=True):
        w = n if n % 2 else n - 1
        p = min(polyorder, w - 1)
        seg = values[s0 : s0 + n]
        if deriv > p:
            out[s0 : s0 + n] = 0.0
        else:
            out[s0 : s0 + n] = savgol_filter(seg, w, p, deriv=deriv, delta=dt, mode="interp")
    return out


@functools.lru_cache(maxsize=32)
def _savgol_matrices(
    window: int, polyorder: int, deriv: int, dt: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Convolution coefficients and the (h, window) head / tail matrices of
    :func:`savgol_tracks` (read-only, cached: the same few settings recur for every part)."""
    c = savgol_coeffs(window, polyorder, deriv=deriv, delta=dt, use="conv")
    h = window // 2
    j = np.arange(window, dtype=np.float64)
    vander = j[:, None] ** np.arange(polyorder + 1)[None, :]
    pinv = np.linalg.pinv(vander)  # (p+1, W)

    def eval_matrix(points: FloatArray) -> FloatArray:
        k = np.arange(polyorder + 1)
        fact = np.ones((polyorder + 1,))
        for _ in range(deriv):  # falling factorial k (k-1) ... for d^deriv/dj^deriv
            fact = fact * (k - _)
        powers = np.clip(k - deriv, 0, None)
        m = np.where(k >= deriv, fact * points[:, None] ** powers[None, :], 0.0)
        return (m @ pinv) / dt**deriv  # (len(points), W)

    head = eval_matrix(np.arange(h, dtype=np.float64))
    tail = eval_matrix(np.arange(window - h, window, dtype=np.float64))
    for a in (c, head, tail):
        a.setflags(write=False)
    return c, head, tail


def _odd(n: float) -> int:
    k = max(3, int(round(n)))
    return k if k % 2 else k + 1


def clean_arrays(
    cols: dict[str, np.ndarray],
    params: CleanParams | None = None,
    period_labels: Sequence[str] | None = None,
) -> tuple[dict[str, np.ndarray], CleanReport]:
    """Clean raw rows of whole vehicles (all rows of each (period, vehicle) present).

    Parameters
    ----------
    cols : dict of (n,) arrays
        The raw frame of :mod:`ngsim_import.reader` plus ``x_raw``, ``y_raw`` (SUMO frame,
        front centre [m]); ``period`` as strings, or as integer codes into
        ``period_labels``.
    params : CleanParams
    period_labels : sequence of str, optional
        Labels of the codes in ``cols["period"]``.

    Returns
    -------
    out : dict of (m,) arrays
        Input columns of the kept rows, sorted by (period, vehicle, t), plus ``track``,
        ``x``, ``y`` (smoothed [m]), ``vx``, ``vy`` [m/s], ``ax`` [m/s^2], ``period``
        (labels) and ``period_code``.
    report : CleanReport
    """
    prm = params or CleanParams()
    rep = CleanReport(rows_in=int(len(cols["t"])))
    if rep.rows_in == 0:
        return _empty_like(cols), rep
    if period_labels is None:
        # Hash-based factorisation (np.unique would sort the strings).
        codes, uniq = pd.factorize(np.asarray(cols["period"], dtype=object), sort=True)
        per_labels = np.asarray(uniq, dtype=object)
    else:
        codes = np.asarray(cols["period"])
        per_labels = np.asarray(list(period_labels), dtype=object)
    per_code = codes.astype(np.int64, copy=False)
    veh = np.asarray(cols["vehicle_id"], dtype=np.int64)
    t = np.asarray(cols["t"], dtype=np.float64)
    frame = np.asarray(cols["frame"], dtype=np.int64)
    x_raw = np.asarray(cols["x_raw"], dtype=np.float64)
    y_raw = np.asarray(cols["y_raw"], dtype=np.float64)
    order, dts = _sort_order(per_code, veh, t, frame)
    if order is not None:
        per_code, veh, t, frame, x_raw, y_raw = (
            a[order] for a in (per_code, veh, t, frame, x_raw, y_raw)
        )
        dts = None
    n = t.size
    same_veh = _same_vehicle(per_code, veh)
    # Duplicate (vehicle, frame) rows; with frames renumbered (derived files) also same t.
    dup = np.zeros(n, dtype=bool)
    dup[1:] = same_veh[1:] & ((frame[1:] == frame[:-1]) | (t[1:] == t[:-1]))
    rep.duplicates = int(dup.sum())
    finite = np.isfinite(x_raw) & np.isfinite(y_raw) & np.isfinite(t)
    rep.non_finite = int((~finite & ~dup).sum())
    keep = finite & ~dup
    if not keep.all():
        sel = np.flatnonzero(keep)
        order = sel if order is None else order[sel]
        per_code, veh, t, frame, x_raw, y_raw = (
            a[sel] for a in (per_code, veh, t, frame, x_raw, y_raw)
        )
        n = t.size
        same_veh = _same_vehicle(per_code, veh)
        dts = None
        if n == 0:  # every row a duplicate or without a finite time and position
            return _empty_like(cols), rep
    # Sampling period per period: the median positive step within vehicles.
    if dts is None:
        dts = np.diff(t)
    dt_of_period = np.full(len(per_labels), 0.1)
    # Rows are sorted by period: only the periods present have steps.
    present = per_code[np.concatenate([[0], np.flatnonzero(per_code[1:] != per_code[:-1]) + 1])]
    sel_all = same_veh[1:] & (dts > 0)
    for k in present:
        sel_k = sel_all
        if present.size > 1:
            sel_k = sel_all & (per_code[1:] == k)
        if sel_k.any():
            dt_of_period[k] = float(np.round(np.median(dts[sel_k]), 4))
    dt_row = dt_of_period[per_code] if len(per_labels) > 1 else np.full(n, dt_of_period[0])

    def steps_ok(px: FloatArray, py: FloatArray) -> NDArray[np.bool_]:
        """(n-1,) whether the step from row i to row i+1 is physically possible."""
        with np.errstate(divide="ignore", invalid="ignore"):  # steps across vehicles
            sx = np.diff(px) / dts
            sy = np.abs(np.diff(py)) / dts
        return (sx <= prm.max_speed) & (sx >= -prm.max_reverse) & (sy <= prm.max_lat_speed)

    ok = steps_ok(x_raw, y_raw)
    # Spikes: one row jumping away and back, while skipping it is a possible step.
    spike = np.zeros(n, dtype=bool)
    if n > 2:
        cand = np.flatnonzero(same_veh[1:-1] & same_veh[2:] & ~ok[:-1] & ~ok[1:]) + 1
        if cand.size:
            dtt = t[cand + 1] - t[cand - 1]
            sx = (x_raw[cand + 1] - x_raw[cand - 1]) / dtt
            sy = np.abs(y_raw[cand + 1] - y_raw[cand - 1]) / dtt
            skip_ok = (sx <= prm.max_speed) & (sx >= -prm.max_reverse) & (sy <= prm.max_lat_speed)
            spike[cand[skip_ok]] = True
    rep.spikes = int(spike.sum())
    # A rejected spike is replaced by linear interpolation between its neighbours for the
    # smoother (keeping the sampling uniform); x_raw / y_raw keep the recorded values.
    xs_in, ys_in = x_raw, y_raw
    if rep.spikes:
        xs_in, ys_in = x_raw.copy(), y_raw.copy()
        sp = np.flatnonzero(spike)
        w = (t[sp] - t[sp - 1]) / (t[sp + 1] - t[sp - 1])
        xs_in[sp] = (1 - w) * x_raw[sp - 1] + w * x_raw[sp + 1]
        ys_in[sp] = (1 - w) * y_raw[sp - 1] + w * y_raw[sp + 1]
        ok = steps_ok(xs_in, ys_in)
    # Track boundaries: new vehicle, gap, or a lasting impossible jump.
    gap = np.zeros(n, dtype=bool)
    jump = np.zeros(n, dtype=bool)
    gap[1:] = same_veh[1:] & (dts > prm.gap_factor * dt_row[1:])
    jump[1:] = same_veh[1:] & ~gap[1:] & ~ok
    rep.gaps = int(gap.sum())
    rep.jumps = int(jump.sum())
    for i in np.flatnonzero(gap)[:20]:
        rep.gap_examples.append(
            (str(per_labels[per_code[i]]), int(veh[i]), float(t[i - 1]), float(t[i]))
        )
    new_track = ~same_veh | gap | jump
    starts, lengths = _track_starts(new_track)
    short = lengths < prm.min_track_samples
    if short.any():
        k3 = np.flatnonzero(~np.repeat(short, lengths))
        rep.short_track_rows = int(n - k3.size)
        order = k3 if order is None else order[k3]
        per_code, veh, t, frame, x_raw, y_raw, xs_in, ys_in, dt_row, new_track = (
            a[k3] for a in (per_code, veh, t, frame, x_raw, y_raw, xs_in, ys_in, dt_row, new_track)
        )
        starts, lengths = _track_starts(new_track)
    n = t.size
    # Track number within its vehicle.
    track_id = np.cumsum(new_track) - 1
    veh_start = ~_same_vehicle(per_code, veh)
    first_track_of_vehicle = np.maximum.accumulate(np.where(veh_start, track_id, 0))
    track = (track_id - first_track_of_vehicle).astype(np.int32)

    track_dt = dt_row[starts] if n else np.zeros(0)
    dt_values = np.unique(track_dt)
    p = prm.polyorder
    if dt_values.size == 1:  # the usual case: filter all tracks at once, no copies
        dtv = float(dt_values[0])
        w = _odd(prm.window_s / dtv)
        wa = _odd(prm.accel_window_s / dtv)
        x = savgol_tracks(xs_in, starts, lengths, w, p, 0, dtv)
        y = savgol_tracks(ys_in, starts, lengths, w, p, 0, dtv)
        vx = savgol_tracks(xs_in, starts, lengths, w, p, 1, dtv)
        vy = savgol_tracks(ys_in, starts, lengths, w, p, 1, dtv)
        ax = savgol_tracks(xs_in, starts, lengths, wa, p, 2, dtv)
        dt_values = dt_values[:0]
    else:
        x, y, vx, vy, ax = (np.empty(n) for _ in range(5))
    for dtv in dt_values:
        sel_t = track_dt == dtv
        s_sel, l_sel = starts[sel_t], lengths[sel_t]
        if sel_t.all():
            rows: slice | IntArray = slice(None)
            new_starts = s_sel
        else:
            # Re-index the selected tracks as one contiguous concatenation.
            rows = np.concatenate(
                [np.arange(a, a + ln) for a, ln in zip(s_sel, l_sel, strict=True)]
            )
            new_starts = np.concatenate([[0], np.cumsum(l_sel)[:-1]]).astype(np.int64)
        w = _odd(prm.window_s / dtv)
        wa = _odd(prm.accel_window_s / dtv)
        xs, ys = xs_in[rows], ys_in[rows]
        x[rows] = savgol_tracks(xs, new_starts, l_sel, w, p, 0, dtv)
        y[rows] = savgol_tracks(ys, new_starts, l_sel, w, p, 0, dtv)
        vx[rows] = savgol_tracks(xs, new_starts, l_sel, w, p, 1, dtv)
        vy[rows] = savgol_tracks(ys, new_starts, l_sel, w, p, 1, dtv)
        ax[rows] = savgol_tracks(xs, new_starts, l_sel, wa, p, 2, dtv)

    out: dict[str, np.ndarray] = {}
    done = {"x_raw": x_raw, "y_raw": y_raw, "vehicle_id": veh, "t": t, "frame": frame}
    for name, arr in cols.items():
        if name == "period":
            continue
        if name in done:
            out[name] = done[name]
        else:
            a = np.asarray(arr)
            out[name] = a if order is None else a[order]
    out["period_code"] = per_code.astype(np.int32)
    # Labels per row; rows are sorted by period, so repeat each run's label (cheaper than a
    # gather for an object array).
    if n:
        run0 = np.concatenate([[0], np.flatnonzero(per_code[1:] != per_code[:-1]) + 1])
        out["period"] = np.repeat(per_labels[per_code[run0]], np.diff(np.append(run0, n)))
    else:
        out["period"] = per_labels[per_code]
    out.update(track=track, x=x, y=y, vx=vx, vy=vy, ax=ax)
    rep.rows_out = int(n)
    rep.tracks = int(starts.size)
    rep.vehicles = int(veh_start.sum())
    return out, rep


def _same_vehicle(per_code: IntArray, veh: IntArray) -> NDArray[np.bool_]:
    """(n,) whether row i belongs to the same (period, vehicle) as row i-1."""
    same = np.zeros(veh.size, dtype=bool)
    same[1:] = (veh[1:] == veh[:-1]) & (per_code[1:] == per_code[:-1])
    return same


def _sort_order(
    per_code: IntArray, veh: IntArray, t: FloatArray, frame: IntArray
) -> tuple[IntArray | None, FloatArray | None]:
    """Row order by (period, vehicle, t, frame), or None when already sorted (NGSIM files
    are written vehicle by vehicle, frame by frame), found without sorting; with the steps
    ``np.diff(t)`` when already sorted (else None)."""
    n = t.size
    if n <= 1:
        return None, (np.diff(t) if n else None)
    dp = np.diff(per_code)
    if not (dp < 0).any():
        # Steps where a later key is smaller: only the first differing key counts.
        dv = np.diff(veh)
        down_v = np.flatnonzero(dv < 0)
        if not (dp[down_v] == 0).any():
            dt = np.diff(t)
            down_t = np.flatnonzero(~(dt > 0))  # also NaN steps, as the full comparison
            i = down_t[(dp[down_t] == 0) & (dv[down_t] == 0)]
            if not i.size or bool(((dt[i] == 0) & (frame[i + 1] >= frame[i])).all()):
                return None, dt
    return np.lexsort((frame, t, veh, per_code)), None


def _empty_like(cols: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    out = {k: np.asarray(v)[:0] for k, v in cols.items()}
    out["track"] = np.zeros(0, dtype=np.int32)
    for k in ("x", "y", "vx", "vy", "ax"):
        out[k] = np.zeros(0)
    return out
