"""Figures of a finished run, drawn from its logs alone (``erpf-sumo plot RUN_DIR``).

A run folder, as ``erpf-sumo run --out DIR`` writes it, holds ``summary.json``,
``steps.parquet`` (one row per control step) and ``neighbours.parquet`` (one row per step
and sensed neighbour), and may hold ``lanes.parquet`` (the road's lanes along x:
columns ``s``, ``y_min``, ``y_max``, ``centre_0`` ... ``centre_{L-1}``, optionally
``width_0`` ... ``width_{L-1}``; row k holds from ``s[k]`` to ``s[k+1]``, NaN where a lane
is absent). Nothing here starts SUMO or imports the simulation:

- :func:`load_run` reads and checks a run folder into a :class:`RunLogs`;
- :func:`write_run_figures` writes the PNGs of :data:`FIGURES` (bird's-eye trajectory,
  speed, lateral position, distance and EF per neighbour, clearance and TTC, solve time);
- :class:`BirdsEye` draws one control step of the bird's-eye view (footprints and each
  neighbour's risk ellipse), and :func:`write_animation` saves every step as a GIF.

All positions are in the road frame: x along the road, y across it (left positive), both
in metres; geometry is drawn with equal aspect. Matplotlib is used through
:class:`matplotlib.figure.Figure`, never through pyplot.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from erpf_sumo.errors import UserError
from erpf_sumo.scenarios import EGO_LENGTH, EGO_WIDTH

FloatArray = NDArray[np.float64]

RUN_FILES = ("summary.json", "steps.parquet", "neighbours.parquet")
STEP_COLUMNS = ("t", "x", "y", "v")
NEIGHBOUR_COLUMNS = ("step", "t", "id", "x", "y")
LANE_COLUMNS = ("s", "y_min", "y_max")

# The bundled scenarios' ego vType (routes/*.rou.xml), used when summary.json does not
# carry ego_length_m / ego_width_m.
DEFAULT_EGO_LENGTH = EGO_LENGTH  # [m]
DEFAULT_EGO_WIDTH = EGO_WIDTH  # [m]
DEFAULT_NB_LENGTH = 5.0  # [m] a neighbour row without length / width
DEFAULT_NB_WIDTH = 2.0  # [m]

EGO_COLOUR = "crimson"
# tab20 without its reds (the ego's) and greys (the road's): dark shades first.
_PALETTE = (0, 2, 4, 8, 10, 12, 16, 18, 1, 3, 5, 9, 11, 13, 17, 19)
_ROAD_FILL = "0.93"
_EDGE_COLOUR = "0.25"
_LANE_COLOUR = "0.55"


# ----------------------------------------------------------------------------- lanes
@dataclass(frozen=True)
class RoadLine:
    """One drawn line of the road: a road edge or a lane line.

    ``x`` and ``y`` [m] form one polyline with steps where the road changes and NaN
    where the line is absent (matplotlib breaks the line there).
    """

    kind: str  # "edge" or "lane"
    x: FloatArray
    y: FloatArray


@dataclass(frozen=True)
class RoadLanes:
    """The lanes along the road as piecewise-constant rows over x.

    Attributes
    ----------
    s : (K,) float [m]
        Increasing row starts; row k holds for x in [s[k], s[k+1]), the last row onwards.
    y_min, y_max : (K,) float [m]
        Right and left road edge of each row (NaN: no road in that row).
    centre : (K, L) float [m]
        Lane centre of each lane slot in each row, NaN where the slot is absent; slots are
        ordered right to left.
    width : (K, L) float [m] or None
        Lane widths, when the file gives them.
    """

    s: FloatArray
    y_min: FloatArray
    y_max: FloatArray
    centre: FloatArray
    width: FloatArray | None = None

    @property
    def n_slots(self) -> int:
        return int(self.centre.shape[1])

    def row(self, x: Any) -> NDArray[np.int64]:
        """Row index of each x (any shape); x before the first row gives row 0."""
        idx = np.searchsorted(self.s, np.asarray(x, dtype=float), side="right") - 1
        return np.clip(idx, 0, len(self.s) - 1)

    def centres_at(self, x: Any) -> FloatArray:
        """Lane centres [m] at each x: shape (N, L), NaN where a slot is absent."""
        return self.centre[self.row(np.atleast_1d(x))]

    def boundaries(self) -> FloatArray:
        """(K, L) lane line y [m] on the left of each slot, towards the next slot present.

        NaN where a slot is absent or is the leftmost of its row (its left side is the road
        edge). With widths, a line is the slot's centre + width/2. Without, lanes are taken
        as contiguous from the right edge: each lane's width follows from its centre and
        its right line (w = 2 (c - right)); if that does not close at the left edge within
        5 cm, lines are drawn midway between neighbouring centres instead.
        """
        k, n = self.centre.shape
        out = np.full((k, n), np.nan)
        for r in range(k):
            present = np.flatnonzero(np.isfinite(self.centre[r]))
            if len(present) < 2:
                continue
            c = self.centre[r, present]
            if self.width is not None and np.isfinite(self.width[r, present[:-1]]).all():
                lines = c[:-1] + 0.5 * self.width[r, present[:-1]]
            else:
                right = float(self.y_min[r])
                lines = np.empty(len(present) - 1)
                for i, ci in enumerate(c[:-1]):
                    right = 2.0 * float(ci) - right
                    lines[i] = right
                closes = abs(2.0 * float(c[-1]) - right - float(self.y_max[r])) <= 0.05
                between = bool(np.all((lines > c[:-1]) & (lines < c[1:])))
                if not (np.isfinite(lines).all() and closes and between):
                    lines = 0.5 * (c[:-1] + c[1:])
            out[r, present[:-1]] = lines
        return out

    def lines(self, x_end: float) -> list[RoadLine]:
        """The road edges and lane lines as polylines, the last row drawn up to ``x_end``."""
        bounds = np.append(self.s, max(float(x_end), float(self.s[-1])))
        xs = np.repeat(bounds, 2)[1:-1]

        def steps(values: FloatArray) -> FloatArray:
            return np.repeat(np.asarray(values, dtype=float), 2)

        out = [RoadLine("edge", xs, steps(self.y_min)), RoadLine("edge", xs, steps(self.y_max))]
        lanes = self.boundaries()
        for j in range(self.n_slots):
            if np.isfinite(lanes[:, j]).any():
                out.append(RoadLine("lane", xs, steps(lanes[:, j])))
        return out

    def y_extent(self) -> tuple[float, float]:
        """Lowest right edge and highest left edge over the whole road [m]."""
        return float(np.nanmin(self.y_min)), float(np.nanmax(self.y_max))


def _read_lanes(path: Path) -> RoadLanes:
    return lanes_from_frame(_read_parquet(path), path)


def lanes_from_frame(df: Any, path: str | Path = "lanes.parquet") -> RoadLanes:
    """:class:`RoadLanes` from a DataFrame with the columns of ``lanes.parquet``.

    ``path`` names the source in the error messages. Raises UserError for missing or
    misnamed columns, no rows, non-numeric values, an s that is not strictly increasing,
    or no lane at all.
    """
    missing = [c for c in LANE_COLUMNS if c not in df.columns]
    slots = sorted((c for c in df.columns if c.startswith("centre_")),
                   key=lambda c: _slot_index(c, path))
    if missing or not slots:
        need = ", ".join(missing + ([] if slots else ["centre_0"]))
        raise UserError(f"{path}: missing column(s) {need}; lanes.parquet needs s, y_min, "
                        "y_max and centre_0 ... centre_{L-1}")
    if [_slot_index(c, path) for c in slots] != list(range(len(slots))):
        raise UserError(f"{path}: centre columns {', '.join(slots)} are not centre_0 ... "
                        f"centre_{len(slots) - 1}")
    if len(df) == 0:
        raise UserError(f"{path} has no rows; remove it or write one row per knot along "
                        "the road")
    try:
        s = df["s"].to_numpy(dtype=float)
        y_min, y_max = df["y_min"].to_numpy(dtype=float), df["y_max"].to_numpy(dtype=float)
        centre = df[slots].to_numpy(dtype=float)
        widths = [f"width_{i}" for i in range(len(slots))]
        width = df[widths].to_numpy(dtype=float) if all(w in df for w in widths) else None
    except (TypeError, ValueError) as exc:
        raise UserError(f"{path}: a column is not numeric ({exc})") from None
    if not np.isfinite(s).all() or (len(s) > 1 and not (np.diff(s) > 0).all()):
        raise UserError(f"{path}: column s must be finite and strictly increasing")
    if not np.isfinite(centre).any():
        raise UserError(f"{path}: every centre_* value is NaN, so there is no lane to draw")
    return RoadLanes(s, y_min, y_max, centre, width)


def _slot_index(col: str, path: str | Path) -> int:
    tail = col[len("centre_"):]
    if not tail.isdigit():
        raise UserError(f"{path}: column {col!r} is not centre_<number>")
    return int(tail)


# ----------------------------------------------------------------------------- the logs
@dataclass(frozen=True)
class RunLogs:
    """The logs of one finished run, checked.

    Attributes
    ----------
    run_dir : Path
    summary : dict
        ``summary.json``.
    steps : pandas.DataFrame
        One row per control step, sorted by t.
    neighbours : pandas.DataFrame
        One row per step and neighbour, sorted by step then id; ``id`` as str.
    lanes : RoadLanes or None
        From ``lanes.parquet`` when the run folder holds it.
    ego_length, ego_width : float [m]
    ego_size_logged : bool
        False when the ego's size was not in ``summary.json`` and the defaults are used.
    """

    run_dir: Path
    summary: dict[str, Any]
    steps: Any
    neighbours: Any
    lanes: RoadLanes | None
    ego_length: float = DEFAULT_EGO_LENGTH
    ego_width: float = DEFAULT_EGO_WIDTH
    ego_size_logged: bool = False
    colours: dict[str, Any] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        from matplotlib import colormaps

        cmap = colormaps["tab20"]
        ids = self.neighbour_ids
        object.__setattr__(self, "colours", {
            vid: cmap(_PALETTE[i % len(_PALETTE)]) for i, vid in enumerate(ids)})

    @property
    def neighbour_ids(self) -> list[str]:
        """Neighbour ids in the order they were first sensed."""
        nb = self.neighbours
        if len(nb) == 0:
            return []
        return list(dict.fromkeys(nb["id"].tolist()))

    @property
    def label(self) -> str:
        s = self.summary
        text = (f"{s.get('scenario', self.run_dir.name)}: controller "
                f"{s.get('controller', '?')}, seed {s.get('seed', '?')}")
        status = s.get("status")
        if status not in (None, "completed"):
            text += f" ({status})"
        return text

    @property
    def lanes_note(self) -> str:
        """Title note when the road is not drawn."""
        return "" if self.lanes is not None else " | no lanes.parquet: road and lanes not drawn"

    def has(self, column: str) -> bool:
        """True when ``neighbours`` has ``column`` with at least one finite value."""
        nb = self.neighbours
        return column in nb.columns and bool(np.isfinite(nb[column].to_numpy(float)).any())


def check_run_dir(run_dir: str | Path) -> Path:
    """``run_dir`` as a Path if it is a folder holding ``summary.json``; else UserError."""
    path = Path(run_dir)
    if not path.exists():
        raise UserError(f"run folder {str(run_dir)!r} does not exist; give the --out folder "
                        "of a finished erpf-sumo run")
    if not path.is_dir():
        raise UserError(f"{str(run_dir)!r} is a file, not a run folder; give the --out folder "
                        "of a finished erpf-sumo run")
    if not (path / "summary.json").is_file():
        raise UserError(f"{str(run_dir)!r} is not a run folder: it has no summary.json "
                        f"(a run folder holds {', '.join(RUN_FILES)})")
    return path


def load_run(run_dir: str | Path) -> RunLogs:
    """Read and check the logs of a run folder.

    Raises
    ------
    UserError
        The folder is missing or not a run, a file is missing or unreadable, a required
        column is missing, not numeric or holds a NaN or infinite value, or the run has no
        steps.
    """
    path = check_run_dir(run_dir)
    try:
        summary = json.loads((path / "summary.json").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UserError(f"{path / 'summary.json'} is unreadable ({_reason(exc)}); "
                        "run the scenario again to rewrite it") from None
    if not isinstance(summary, dict):
        raise UserError(f"{path / 'summary.json'} is not a JSON object; run the scenario "
                        "again to rewrite it")
    for name in RUN_FILES[1:]:
        if not (path / name).is_file():
            raise UserError(f"{str(path)!r} has no {name}; a run folder holds "
                            f"{', '.join(RUN_FILES)} (run the scenario again)")
    steps = _read_parquet(path / "steps.parquet")
    nb = _read_parquet(path / "neighbours.parquet")
    _require(steps, STEP_COLUMNS, path / "steps.parquet")
    if len(steps) == 0:
        raise UserError(f"{path / 'steps.parquet'} has no rows: the run ended before its "
                        "first control step, so there is nothing to plot")
    _require_finite(steps, STEP_COLUMNS, path / "steps.parquet")
    if len(nb):
        _require(nb, NEIGHBOUR_COLUMNS, path / "neighbours.parquet")
        _require_finite(nb, tuple(c for c in NEIGHBOUR_COLUMNS if c != "id"),
                        path / "neighbours.parquet")
        nb = nb.assign(id=nb["id"].astype(str)).sort_values(["step", "id"], kind="stable")
        nb = nb.reset_index(drop=True)
    steps = steps.sort_values("t", kind="stable").reset_index(drop=True)
    lanes = _read_lanes(path / "lanes.parquet") if (path / "lanes.parquet").exists() else None
    length, width = summary.get("ego_length_m"), summary.get("ego_width_m")
    logged = _positive(length) and _positive(width)
    return RunLogs(path, summary, steps, nb, lanes,
                   float(length) if logged else DEFAULT_EGO_LENGTH,
                   float(width) if logged else DEFAULT_EGO_WIDTH, logged)


def _positive(value: object) -> bool:
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value) and value > 0)


def _reason(exc: BaseException) -> str:
    text = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
    return text.splitlines()[0]


def _read_parquet(path: Path) -> Any:
    import pandas as pd
    import pyarrow as pa

    try:
        return pd.read_parquet(path)
    except (OSError, ValueError, pa.ArrowException) as exc:
        raise UserError(f"{path} is not a readable Parquet file ({_reason(exc)}); "
                        "run the scenario again to rewrite it") from None


def _require(df: Any, columns: tuple[str, ...], path: Path) -> None:
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise UserError(f"{path} lacks column(s) {', '.join(missing)}; it was not written "
                        "by erpf-sumo run (run the scenario again)")


def _require_finite(df: Any, columns: tuple[str, ...], path: Path) -> None:
    """Refuse a log whose ``columns`` are not numeric or hold a NaN or infinite value,
    naming the column and its first bad row (1-based, in file order)."""
    from pandas.api.types import is_bool_dtype, is_numeric_dtype

    for col in columns:
        values = df[col]
        if not is_numeric_dtype(values) or is_bool_dtype(values):
            raise UserError(f"{path}: column {col} holds {values.dtype} values, not numbers "
                            f"(row 1: {values.iat[0]!r}); the log is damaged: run the "
                            "scenario again to rewrite it")
        bad = np.flatnonzero(~np.isfinite(values.to_numpy(dtype=float)))
        if bad.size:
            i = int(bad[0])
            raise UserError(f"{path}: column {col} is {float(values.iat[i])} at row {i + 1} "
                            f"({bad.size} of {len(df)} rows not finite); the log is damaged: "
                            "run the scenario again to rewrite it")


# ----------------------------------------------------------------------------- drawing helpers
def footprint(x: float, y: float, psi: float, length: float, width: float) -> FloatArray:
    """(4, 2) corners [m] of a footprint centred at (x, y) with heading psi [rad]."""
    c, s = math.cos(psi), math.sin(psi)
    hl, hw = 0.5 * length, 0.5 * width
    local = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
    return np.column_stack([x + local[:, 0] * c - local[:, 1] * s,
                            y + local[:, 0] * s + local[:, 1] * c])


def neighbour_heading(rows: Any) -> FloatArray:
    """Heading [rad] of neighbour rows: their ``psi`` if logged, else atan2(vy, vx)."""
    if "psi" in rows.columns:
        return rows["psi"].to_numpy(float)
    if "vx" not in rows.columns or "vy" not in rows.columns:
        return np.zeros(len(rows))
    vx, vy = rows["vx"].to_numpy(float), rows["vy"].to_numpy(float)
    return np.where(np.hypot(vx, vy) > 0.1, np.arctan2(vy, vx), 0.0)


def _sizes(rows: Any) -> tuple[FloatArray, FloatArray]:
    n = len(rows)
    length = rows["length"].to_numpy(float) if "length" in rows else np.full(n, DEFAULT_NB_LENGTH)
    width = rows["width"].to_numpy(float) if "width" in rows else np.full(n, DEFAULT_NB_WIDTH)
    return length, width


def _track(rows: Any, col: str, key: str = "step") -> tuple[FloatArray, FloatArray]:
    """(t or x, col) of one neighbour with NaN breaks where it was not sensed."""
    step = rows["step"].to_numpy(np.int64)
    brk = np.flatnonzero(np.diff(step) > 1) + 1
    xs = np.insert(rows[key].to_numpy(float), brk, np.nan)
    ys = np.insert(rows[col].to_numpy(float), brk, np.nan)
    return xs, ys


def draw_road(ax: Any, lanes: RoadLanes | None, x_lo: float, x_hi: float) -> None:
    """Road surface, edges (solid) and lane lines (dashed) on ``ax``; nothing without lanes."""
    if lanes is None:
        return
    lines = lanes.lines(x_hi)
    ax.fill_between(lines[0].x, lines[0].y, lines[1].y, color=_ROAD_FILL, lw=0, zorder=0)
    for ln in lines:
        if ln.kind == "edge":
            ax.plot(ln.x, ln.y, color=_EDGE_COLOUR, lw=1.2, zorder=1)
        else:
            ax.plot(ln.x, ln.y, color=_LANE_COLOUR, lw=0.8, ls=(0, (6, 6)), zorder=1)


def _y_extent(logs: RunLogs) -> tuple[float, float]:
    ys = [logs.steps["y"].to_numpy(float)]
    if len(logs.neighbours):
        ys.append(logs.neighbours["y"].to_numpy(float))
    y = np.concatenate(ys)
    lo, hi = float(np.nanmin(y)) - 2.0, float(np.nanmax(y)) + 2.0
    if logs.lanes is not None:
        rlo, rhi = logs.lanes.y_extent()
        lo, hi = min(lo, rlo - 0.8), max(hi, rhi + 0.8)
    return lo, hi


def _x_extent(logs: RunLogs) -> tuple[float, float]:
    xs = [logs.steps["x"].to_numpy(float)]
    if len(logs.neighbours):
        xs.append(logs.neighbours["x"].to_numpy(float))
    x = np.concatenate(xs)
    return float(np.nanmin(x)) - 6.0, float(np.nanmax(x)) + 6.0


def _mark_period(duration: float, max_marks: int = 12) -> float:
    for period in (1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 60.0, 120.0, 300.0, 600.0):
        if duration / period <= max_marks:
            return period
    return 600.0 * math.ceil(duration / (600.0 * max_marks))


def _legend_outside(ax: Any, handles: list[Any] | None = None, **kw: Any) -> None:
    handles = handles if handles is not None else ax.get_legend_handles_labels()[0]
    if handles:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                  fontsize=8, borderaxespad=0.0, **kw)


def _new_figure(width: float, height: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _mark_collisions(ax: Any, logs: RunLogs) -> None:
    st = logs.steps
    if "collision_onsets" in st:
        onsets = st["t"].to_numpy(float)[st["collision_onsets"].to_numpy() > 0]
        for i, t in enumerate(onsets):
            ax.axvline(t, color="red", lw=1.0, alpha=0.7,
                       label="collision onset" if i == 0 else None)


# ----------------------------------------------------------------------------- the figures
def trajectory_figure(logs: RunLogs, strip_length: float = 80.0, max_strips: int = 8) -> Any:
    """Bird's-eye view of the whole run: tracks of the ego and every sensed neighbour.

    The road is cut into strips of equal length stacked top to bottom, each with equal
    aspect, so footprints keep their true shape. Footprints are drawn at regular times
    and labelled with the time [s], so positions at one instant can be compared.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Polygon

    x_lo, x_hi = _x_extent(logs)
    y_lo, y_hi = _y_extent(logs)
    span = x_hi - x_lo
    n_strips = int(min(max_strips, max(1, math.ceil(span / strip_length))))
    strip = span / n_strips
    width_in = 13.0
    axes_in = width_in - 0.9
    strip_in = max(axes_in * (y_hi - y_lo) / strip, 0.35)
    fig = _new_figure(width_in, n_strips * (strip_in + 0.42) + 0.9)
    axes = fig.subplots(n_strips, 1, squeeze=False)[:, 0]

    st, nb = logs.steps, logs.neighbours
    t = st["t"].to_numpy(float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.1
    period = _mark_period(float(t[-1] - t[0]))
    on_mark = np.abs(t - period * np.round(t / period)) < 0.5 * dt
    on_mark[0] = True  # the first step, wherever it falls
    marks = np.flatnonzero(on_mark)
    psi = st["psi"].to_numpy(float) if "psi" in st else np.zeros(len(st))
    steps_index = st["step"].to_numpy() if "step" in st else np.arange(len(st))
    by_id = {vid: rows for vid, rows in nb.groupby("id", sort=False)} if len(nb) else {}
    # (x, y, psi, length, width, colour, t) of every footprint drawn
    prints = []
    for k in marks:
        prints.append((float(st["x"].iat[k]), float(st["y"].iat[k]), float(psi[k]),
                       logs.ego_length, logs.ego_width, EGO_COLOUR, float(t[k])))
        if len(nb):
            rows = nb[nb["step"] == steps_index[k]]
            lengths, widths = _sizes(rows)
            prints += [(float(xn), float(yn), float(h), float(ln), float(wd), logs.colours[vid],
                        float(t[k])) for vid, xn, yn, h, ln, wd in zip(
                            rows["id"], rows["x"], rows["y"], neighbour_heading(rows), lengths,
                            widths, strict=True)]

    for i, ax in enumerate(axes):
        lo = x_lo + i * strip
        draw_road(ax, logs.lanes, x_lo, x_hi)
        for vid, rows in by_id.items():
            xs, ys = _track(rows, "y", key="x")
            ax.plot(xs, ys, color=logs.colours[vid], lw=1.3, zorder=2)
        ax.plot(st["x"], st["y"], color=EGO_COLOUR, lw=2.0, zorder=3)
        for x, y, h, length, width, colour, tk in prints:
            if not lo - 0.5 * length <= x <= lo + strip + 0.5 * length:
                continue  # not in this strip
            corners = footprint(x, y, h, length, width)
            ax.add_patch(Polygon(corners, closed=True, fc=colour, ec="black", lw=0.5,
                                 alpha=0.85, zorder=5 if colour == EGO_COLOUR else 4))
            _time_label(ax, corners, tk, colour)
        ax.set_xlim(lo, lo + strip)
        ax.set_ylim(y_lo, y_hi)
        ax.set_aspect("equal", adjustable="box")
        ax.set_ylabel("y [m]")
        ax.tick_params(labelsize=8)
    axes[-1].set_xlabel("x along the road [m]")
    handles = [Line2D([], [], color=EGO_COLOUR, lw=2.0, label="ego")]
    handles += [Line2D([], [], color=logs.colours[v], lw=1.3, label=v) for v in by_id]
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 10),
               fontsize=8, frameon=False)
    size = "" if logs.ego_size_logged else " (ego size not logged: assumed)"
    fig.suptitle(f"{logs.label} | footprints every {period:g} s, labelled with t [s]; ego "
                 f"{logs.ego_length:g} x {logs.ego_width:g} m{size}{logs.lanes_note}",
                 fontsize=9)
    return fig


def _time_label(ax: Any, corners: FloatArray, t: float, colour: Any) -> None:
    text = f"{t:.1f}".rstrip("0").rstrip(".")
    ax.text(float(corners[:, 0].mean()), float(corners[:, 1].max()) + 0.25, text,
            ha="center", va="bottom", fontsize=6, color=colour, zorder=6, clip_on=True)


def speed_figure(logs: RunLogs) -> Any:
    """The ego's speed (with v_ref) and acceleration over time."""
    st = logs.steps
    fig = _new_figure(10.0, 5.6)
    ax, axa = fig.subplots(2, 1, sharex=True)
    ax.plot(st["t"], st["v"], color=EGO_COLOUR, label="ego speed v")
    v_ref = logs.summary.get("v_ref_mps")
    if _positive(v_ref):
        ax.axhline(float(v_ref), color="0.3", ls=":", lw=1.2, label=f"v_ref = {v_ref:g} m/s")
    _mark_collisions(ax, logs)
    ax.set_ylabel("speed [m/s]")
    ax.legend(loc="best", fontsize=8)
    _command_axis(axa, st, "accel", "commanded acceleration", "acceleration [m/s²]")
    fig.suptitle(f"{logs.label} | speed", fontsize=9)
    return fig


def _command_axis(ax: Any, st: Any, column: str, label: str, ylabel: str) -> None:
    """A commanded input over time around its zero line (or a note that it is not logged),
    as the lower axis of a figure whose x is t."""
    if column in st:
        ax.plot(st["t"], st[column], color=EGO_COLOUR, label=label)
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.legend(loc="best", fontsize=8)
    else:
        _no_data(ax, f"no {column} column in steps.parquet")
    ax.set_ylabel(ylabel)
    ax.set_xlabel("t [s]")


def lateral_figure(logs: RunLogs) -> Any:
    """The ego's lateral position y (with y_ref and lane centres) and lateral speed."""
    st = logs.steps
    fig = _new_figure(10.0, 5.6)
    ax, axv = fig.subplots(2, 1, sharex=True, height_ratios=[1.6, 1])
    t = st["t"].to_numpy(float)
    if logs.lanes is not None:
        centres = logs.lanes.centres_at(st["x"].to_numpy(float))
        for j in range(centres.shape[1]):
            if np.isfinite(centres[:, j]).any():
                ax.plot(t, centres[:, j], color=_LANE_COLOUR, lw=0.9, ls="--",
                        label="lane centres at the ego's x" if j == 0 else None)
    ax.plot(t, st["y"], color=EGO_COLOUR, lw=1.8, label="ego y")
    if "y_ref" in st:
        ax.plot(t, st["y_ref"], color="black", lw=1.0, ls=":", drawstyle="steps-post",
                label="y_ref")
    ax.set_ylabel("lateral position y [m]")
    handles = ax.get_legend_handles_labels()[0]
    if logs.lanes is not None and handles and handles[0].get_label().startswith("lane"):
        handles = handles[1:] + handles[:1]
    ax.legend(handles=handles, loc="best", fontsize=8)
    _command_axis(axv, st, "v_lat", "commanded lateral speed", "lateral speed [m/s]")
    fig.suptitle(f"{logs.label} | lateral position{logs.lanes_note}", fontsize=9)
    return fig


def neighbours_figure(logs: RunLogs) -> Any:
    """Distance to each neighbour and its adaptive evolution factor EF over time."""
    nb = logs.neighbours
    fig = _new_figure(11.0, 5.8)
    ax, axe = fig.subplots(2, 1, sharex=True)
    dist = "distance_m" if "distance_m" in nb else None
    for vid, rows in (nb.groupby("id", sort=False) if len(nb) else []):
        colour = logs.colours[vid]
        if dist:
            ax.plot(*_track(rows, dist, key="t"), color=colour, lw=1.3, label=vid)
        if logs.has("ef"):
            axe.plot(*_track(rows, "ef", key="t"), color=colour, lw=1.3, label=vid)
    if not len(nb):
        _no_data(ax, "no neighbour was sensed in this run")
    elif dist is None:
        _no_data(ax, "no distance_m column in neighbours.parquet")
    if len(nb) and not logs.has("ef"):
        _no_data(axe, f"controller {logs.summary.get('controller', '?')} logged no EF")
    ax.set_ylabel("centre distance [m]")
    axe.set_ylabel("adaptive EF [-]")
    axe.set_xlabel("t [s]")
    ax.set_xlim(*_t_extent(logs))
    _legend_outside(ax, title="neighbour")
    fig.suptitle(f"{logs.label} | distance and evolution factor per neighbour", fontsize=9)
    return fig


def clearance_figure(logs: RunLogs) -> Any:
    """Footprint clearance to each neighbour and the minimum, and the minimum TTC."""
    st, nb = logs.steps, logs.neighbours
    fig = _new_figure(11.0, 5.8)
    ax, axt = fig.subplots(2, 1, sharex=True)
    if len(nb) and "clearance_m" in nb:
        for vid, rows in nb.groupby("id", sort=False):
            ax.plot(*_track(rows, "clearance_m", key="t"), color=logs.colours[vid], lw=1.0,
                    alpha=0.8, label=vid)
    top = 10.0
    if "min_clearance_m" in st:
        clear = st["min_clearance_m"].to_numpy(float)
        finite = np.isfinite(clear)
        ax.plot(st["t"], np.where(finite, clear, np.nan), color="black", lw=2.0,
                label="minimum")
        if finite.any():
            top = max(top, min(60.0, 1.1 * float(clear[finite].max())))
    thr = logs.summary.get("clearance_threshold_m")
    if _positive(thr):
        ax.axhline(float(thr), color="black", ls=":", lw=1.2, label=f"threshold {thr:g} m")
    _mark_collisions(ax, logs)
    ax.set_ylim(0.0, top)
    ax.set_ylabel("footprint clearance [m]")
    ax.set_xlim(*_t_extent(logs))
    _legend_outside(ax)
    if "min_ttc_s" in st:
        ttc = st["min_ttc_s"].to_numpy(float)
        finite = np.isfinite(ttc)
        axt.plot(st["t"], np.where(finite, ttc, np.nan), color="black", lw=1.6,
                 label="minimum TTC (gaps: none closing)")
        thr_t = logs.summary.get("ttc_threshold_s")
        if _positive(thr_t):
            axt.axhline(float(thr_t), color="black", ls=":", lw=1.2,
                        label=f"threshold {thr_t:g} s")
        top_t = min(20.0, 1.1 * float(ttc[finite].max())) if finite.any() else 10.0
        axt.set_ylim(0.0, max(top_t, 2.0 * float(thr_t) if _positive(thr_t) else 1.0))
        _legend_outside(axt)
    else:
        _no_data(axt, "no min_ttc_s column in steps.parquet")
    axt.set_ylabel("time to collision [s]")
    axt.set_xlabel("t [s]")
    fig.suptitle(f"{logs.label} | clearance and TTC", fontsize=9)
    return fig


def solve_time_figure(logs: RunLogs) -> Any:
    """Controller solve time per step (log scale), with its median and 95th percentile."""
    from matplotlib.ticker import FuncFormatter

    st = logs.steps
    fig = _new_figure(10.0, 4.2)
    ax = fig.subplots()
    if "solve_time_s" not in st:
        _no_data(ax, "no solve_time_s column in steps.parquet")
    else:
        ms = 1e3 * st["solve_time_s"].to_numpy(float)
        ok = np.isfinite(ms) & (ms > 0)
        ax.plot(st["t"][ok], ms[ok], color="tab:blue", lw=0.9, marker=".", ms=3,
                label="solve time")
        if ok.any():
            med, p95 = np.percentile(ms[ok], [50, 95])
            ax.axhline(med, color="black", ls="--", lw=1.0, label=f"median {med:.2f} ms")
            ax.axhline(p95, color="black", ls=":", lw=1.0, label=f"95th percentile {p95:.2f} ms")
            ax.set_yscale("log")
            plain = FuncFormatter(lambda v, _pos: f"{v:g}")
            ax.yaxis.set_major_formatter(plain)
            ax.yaxis.set_minor_formatter(plain)
            ax.tick_params(axis="y", which="minor", labelsize=7)
        if "fallback" in st:
            fb = st["fallback"].to_numpy(bool) & ok
            if fb.any():
                ax.plot(st["t"][fb], ms[fb], "x", color="red", ms=6,
                        label=f"fallback ({int(fb.sum())})")
        ax.legend(loc="best", fontsize=8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("solve time [ms]")
    ax.set_xlim(*_t_extent(logs))
    fig.suptitle(f"{logs.label} | controller solve time", fontsize=9)
    return fig


def _t_extent(logs: RunLogs) -> tuple[float, float]:
    t = logs.steps["t"].to_numpy(float)
    return (float(t[0]), float(t[-1])) if t[-1] > t[0] else (float(t[0]) - 0.5,
                                                            float(t[0]) + 0.5)


def _no_data(ax: Any, text: str) -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=10,
            color="0.35")


FIGURES: dict[str, Callable[[RunLogs], Any]] = {
    "trajectory": trajectory_figure,
    "speed": speed_figure,
    "lateral": lateral_figure,
    "neighbours": neighbours_figure,
    "clearance": clearance_figure,
    "solve_time": solve_time_figure,
}
"""Each figure's file stem (``<stem>.png``) and the function drawing it."""


def write_run_figures(logs: RunLogs, out_dir: str | Path, dpi: int = 130) -> list[Path]:
    """Write every figure of :data:`FIGURES` as ``out_dir/<name>.png``; return the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, draw in FIGURES.items():
        fig = draw(logs)
        path = out / f"{name}.png"
        fig.savefig(path, dpi=dpi)
        paths.append(path)
    return paths


# ----------------------------------------------------------------------------- animation
class BirdsEye:
    """Bird's-eye view that follows the ego, one control step at a time.

    Draws the road (when known), the ego's and every sensed neighbour's footprint, and
    each neighbour's risk ellipse: centred on the neighbour, axis-aligned with the road,
    semi-axes ``a`` (along x) and ``b`` (across) as the controller logged them. Runs whose
    controller logs no ellipse axes get footprints only.

    Parameters
    ----------
    logs : RunLogs
    behind, ahead : float [m]
        The window's extent behind and ahead of the ego's centre.
    """

    def __init__(self, logs: RunLogs, behind: float = 30.0, ahead: float = 70.0) -> None:
        from matplotlib.patches import Ellipse, Polygon

        self.logs = logs
        self.behind, self.ahead = float(behind), float(ahead)
        st, nb = logs.steps, logs.neighbours
        self.t = st["t"].to_numpy(float)
        self.x, self.y = st["x"].to_numpy(float), st["y"].to_numpy(float)
        self.v = st["v"].to_numpy(float)
        self.psi = st["psi"].to_numpy(float) if "psi" in st else np.zeros(len(st))
        self.clear = (st["min_clearance_m"].to_numpy(float) if "min_clearance_m" in st
                      else np.full(len(st), np.nan))
        step = st["step"].to_numpy(np.int64) if "step" in st else np.arange(len(st))
        self.ellipses_logged = logs.has("a") and logs.has("b")
        if len(nb):
            nb_step = nb["step"].to_numpy(np.int64)
            self._lo = np.searchsorted(nb_step, step, side="left")
            self._hi = np.searchsorted(nb_step, step, side="right")
            self._ids = nb["id"].to_numpy(object)
            self._nx, self._ny = nb["x"].to_numpy(float), nb["y"].to_numpy(float)
            self._psi = neighbour_heading(nb)
            self._len, self._wid = _sizes(nb)
            self._a = nb["a"].to_numpy(float) if self.ellipses_logged else None
            self._b = nb["b"].to_numpy(float) if self.ellipses_logged else None
            self._ef = nb["ef"].to_numpy(float) if logs.has("ef") else None
        else:
            self._lo = self._hi = np.zeros(len(st), dtype=np.int64)

        y_lo, y_hi = _y_extent(logs)
        width_in = 12.0
        axes_h = (width_in - 0.8) * (y_hi - y_lo) / (self.behind + self.ahead)
        self.fig = _new_figure(width_in, max(axes_h, 0.6) + 1.0)
        self.ax = ax = self.fig.subplots()
        x_lo, x_hi = _x_extent(logs)
        draw_road(ax, logs.lanes, x_lo - self.behind, x_hi + self.ahead)
        ax.set_ylim(y_lo, y_hi)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x along the road [m]")
        ax.set_ylabel("y [m]")
        ax.tick_params(labelsize=8)
        self.ego = Polygon(np.zeros((4, 2)), closed=True, fc=EGO_COLOUR, ec="black", lw=0.6,
                           zorder=5)
        ax.add_patch(self.ego)
        self.ego_label = ax.text(0.0, 0.0, "ego", fontsize=7, color=EGO_COLOUR, ha="center",
                                 va="bottom", zorder=6, clip_on=True)
        self.bodies: dict[str, Any] = {}
        self.ellipses: dict[str, Any] = {}
        self.labels: dict[str, Any] = {}
        for vid in logs.neighbour_ids:
            colour = logs.colours[vid]
            self.bodies[vid] = ax.add_patch(Polygon(np.zeros((4, 2)), closed=True, fc=colour,
                                                    ec="black", lw=0.6, zorder=4,
                                                    visible=False))
            if self.ellipses_logged:
                self.ellipses[vid] = ax.add_patch(Ellipse((0.0, 0.0), 1.0, 1.0,
                                                          fc=(*colour[:3], 0.14), ec=colour,
                                                          lw=1.0, zorder=3, visible=False))
            self.labels[vid] = ax.text(0.0, 0.0, "", fontsize=7, color=colour, ha="center",
                                       va="bottom", zorder=6, visible=False, clip_on=True)
        notes = [logs.lanes_note.lstrip(" |")] if logs.lanes is None else []
        if not self.ellipses_logged:
            notes.append(f"controller {logs.summary.get('controller', '?')} logged no "
                         "risk ellipses")
        if not logs.ego_size_logged:
            notes.append(f"ego size not logged: {logs.ego_length:g} x {logs.ego_width:g} m "
                         "assumed")
        self._static_title = logs.label + "".join(f" | {n}" for n in notes)
        self.title = ax.set_title("", fontsize=9)
        # Lay the figure out once, on a two-line title, and keep it: constrained layout
        # on every frame would cost more than drawing the frame.
        self.draw(0)
        self.fig.canvas.draw()
        self.fig.set_layout_engine("none")

    @property
    def n_frames(self) -> int:
        return len(self.t)

    def draw(self, k: int) -> list[Any]:
        """Move the artists to control step ``k``; return the changed artists."""
        xe = float(self.x[k])
        self.ego.set_xy(footprint(xe, float(self.y[k]), float(self.psi[k]),
                                  self.logs.ego_length, self.logs.ego_width))
        self.ax.set_xlim(xe - self.behind, xe + self.ahead)
        self.ego_label.set_position((xe, float(self.y[k]) + 0.5 * self.logs.ego_width + 0.2))
        seen = set()
        for i in range(int(self._lo[k]), int(self._hi[k])):
            vid = str(self._ids[i])
            seen.add(vid)
            xn, yn = float(self._nx[i]), float(self._ny[i])
            body = self.bodies[vid]
            body.set_xy(footprint(xn, yn, float(self._psi[i]), float(self._len[i]),
                                  float(self._wid[i])))
            body.set_visible(True)
            top = yn + 0.5 * float(self._wid[i])
            if self._a is not None and self._b is not None:
                a, b = float(self._a[i]), float(self._b[i])
                ell = self.ellipses[vid]
                ok = math.isfinite(a) and math.isfinite(b)
                if ok:
                    ell.set_center((xn, yn))
                    ell.set_width(2.0 * a)
                    ell.set_height(2.0 * b)
                ell.set_visible(ok)
            label = self.labels[vid]
            ef = float(self._ef[i]) if self._ef is not None else math.nan
            label.set_text(vid if not math.isfinite(ef) else f"{vid}  EF {ef:.2f}")
            label.set_position((xn, top + 0.2))
            label.set_visible(True)
        for vid in self.bodies.keys() - seen:
            self.bodies[vid].set_visible(False)
            self.labels[vid].set_visible(False)
            if vid in self.ellipses:
                self.ellipses[vid].set_visible(False)
        clear = self.clear[k]
        clear_text = f"{clear:.2f} m" if math.isfinite(clear) else "none sensed"
        self.title.set_text(f"{self._static_title}\nt = {self.t[k]:.1f} s, ego v = "
                            f"{self.v[k]:.1f} m/s, min clearance {clear_text}")
        return [self.ego, self.ego_label, self.title, *self.bodies.values(),
                *self.ellipses.values(), *self.labels.values()]


def write_animation(logs: RunLogs, path: str | Path, *, dpi: int = 90, progress: bool = True,
                    behind: float = 30.0, ahead: float = 70.0) -> Path:
    """Save the bird's-eye view of every control step as an animated GIF at real time.

    One frame per control step; the frame rate is 1 / control period (``summary.json``'s
    ``control_period_s``, else the median step of t). ``progress`` shows a tqdm bar on
    stderr.
    """
    from matplotlib.animation import PillowWriter

    view = BirdsEye(logs, behind=behind, ahead=ahead)
    period = logs.summary.get("control_period_s")
    if not _positive(period):
        diffs = np.diff(view.t)
        period = float(np.median(diffs)) if len(diffs) and np.median(diffs) > 0 else 0.1
    out = Path(path)
    frames: Any = range(view.n_frames)
    if progress:
        from tqdm import tqdm

        frames = tqdm(frames, unit="frame", desc="animation", file=sys.stderr,
                      dynamic_ncols=True, leave=False)
    # The writer's own loop (FuncAnimation.save) draws each frame twice; one draw is enough.
    writer = PillowWriter(fps=1.0 / float(period))
    with writer.saving(view.fig, out, dpi):
        for k in frames:
            view.draw(k)
            writer.grab_frame()
    return out
