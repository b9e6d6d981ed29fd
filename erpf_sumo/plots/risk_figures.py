"""Risk-model figures: the TTC x TWH ellipse grid and ERPF vs RPF field heatmaps.

Matplotlib is used through :class:`matplotlib.figure.Figure` (Agg canvas), never through
pyplot, so nothing global is touched at import or call time.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from erpf_sumo.risk import RiskModel, RiskParams, RiskSnapshot
from erpf_sumo.risk.field import adaptive_ef, ellipse_axes, scaled_axes

FloatArray = NDArray[np.float64]

LANE_WIDTH = 3.5  # [m]
OBS_LENGTH = 4.5  # [m] obstacle footprint drawn in the ellipse grid
OBS_WIDTH = 1.8  # [m]


@dataclass(frozen=True)
class GridCell:
    """One panel of the ellipse grid (all lengths in m, times in s)."""

    ttc: float
    twh: float
    a: float
    b: float
    ef: float
    a_ef: float
    b_ef: float
    a_paper: float
    b_paper: float


def ellipse_grid_cells(
    params: RiskParams | None = None,
    ttcs: Sequence[float] = (2.0, 4.0),
    twhs: Sequence[float] = (0.5, 1.0),
    v_rel: float = 10.0,
) -> list[list[GridCell]]:
    """Ellipse axes for each (TTC, TWH) pair at relative speed ``v_rel`` [m/s].

    The gap is v_rel * TTC (so TTC is exact). ``a, b`` use ``params``; ``a_ef, b_ef`` are
    the EF-scaled axes; ``a_paper, b_paper`` use the same formulas with the lateral budget
    d_lat,max switched off (only b_cap left), which is what the paper's text assumes.
    """
    p = params or RiskParams()
    wide = RiskParams(**{**p.__dict__, "d_lat_max": 1e9})
    v_ego, v_obs = 20.0 + v_rel, 20.0
    rows = []
    for ttc in ttcs:
        row = []
        for twh in twhs:
            gap = v_rel * ttc
            a, b = ellipse_axes(gap, v_ego, v_obs, twh, OBS_WIDTH, p, l_obs=OBS_LENGTH)
            ap, bp = ellipse_axes(gap, v_ego, v_obs, twh, OBS_WIDTH, wide, l_obs=OBS_LENGTH)
            ef = adaptive_ef(ttc, twh, p)
            a_s, b_s = scaled_axes(a, b, ef, p)
            row.append(GridCell(ttc, twh, float(a), float(b), float(ef), float(a_s),
                                float(b_s), float(ap), float(bp)))
        rows.append(row)
    return rows


def ellipse_grid_figure(params: RiskParams | None = None, v_rel: float = 10.0):
    """2 x 2 grid: rows TTC in {2, 4} s, columns TWH in {0.5, 1.0} s.

    Each panel shows the obstacle rectangle, the base ellipse (a, b), the EF-scaled ellipse
    the cost uses, and the paper-formula ellipse without d_lat,max, with a/b labels.
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Ellipse, Rectangle

    p = params or RiskParams()
    cells = ellipse_grid_cells(p, v_rel=v_rel)
    fig = Figure(figsize=(11.0, 6.4), layout="constrained")
    axes = fig.subplots(len(cells), len(cells[0]), sharex=True, sharey=True)
    for i, row in enumerate(cells):
        for j, c in enumerate(row):
            ax = axes[i, j]
            ax.add_patch(Ellipse((0, 0), 2 * c.a_paper, 2 * c.b_paper, fill=False, ls=":",
                                 lw=1.4, ec="0.45", label="paper formula, no $d_{lat,max}$"))
            ax.add_patch(Ellipse((0, 0), 2 * c.a_ef, 2 * c.b_ef, fc="tab:red", alpha=0.12,
                                 ec="tab:red", ls="--", lw=1.4, label="EF-scaled (cost)"))
            ax.add_patch(Ellipse((0, 0), 2 * c.a, 2 * c.b, fill=False, ec="tab:blue", lw=2.0,
                                 label="base ellipse $(a, b)$"))
            ax.add_patch(Rectangle((-OBS_LENGTH / 2, -OBS_WIDTH / 2), OBS_LENGTH, OBS_WIDTH,
                                   fc="0.2", ec="k", label="obstacle"))
            ax.annotate("ego", (-v_rel * c.ttc, 0), xytext=(-v_rel * c.ttc, -3.2),
                        ha="center", fontsize=8,
                        arrowprops={"arrowstyle": "->", "lw": 0.8})
            ax.plot([-v_rel * c.ttc], [0], marker=">", color="tab:green", ms=7)
            for y in (-1.5 * LANE_WIDTH, -0.5 * LANE_WIDTH, 0.5 * LANE_WIDTH, 1.5 * LANE_WIDTH):
                ax.axhline(y, color="0.75", lw=0.6, ls="--", zorder=0)
            ax.text(
                0.02, 0.97,
                f"a = {c.a:.1f} m, b = {c.b:.2f} m, a/b = {c.a / c.b:.1f}\n"
                f"EF = {c.ef:.2f}: a = {c.a_ef:.1f}, b = {c.b_ef:.2f}, "
                f"a/b = {c.a_ef / c.b_ef:.1f}\n"
                f"no $d_{{lat,max}}$: a/b = {c.a_paper / c.b_paper:.1f}",
                transform=ax.transAxes, va="top", fontsize=8.5,
                bbox={"fc": "white", "ec": "0.8", "alpha": 0.9},
            )
            ax.set_title(f"TTC = {c.ttc:g} s, TWH = {c.twh:g} s", fontsize=10)
            ax.set_xlim(-55, 55)
            ax.set_ylim(-11, 11)
            if i == len(cells) - 1:
                ax.set_xlabel("x - x_obs [m] (along the road)")
            if j == 0:
                ax.set_ylabel("y - y_obs [m]")
    axes[0, 0].legend(loc="lower left", fontsize=7.5, framealpha=0.9)
    fig.suptitle(
        f"Risk ellipses over TTC x TWH (v_rel = {v_rel:g} m/s, gap = v_rel TTC; "
        f"x and y scales differ)",
        fontsize=11,
    )
    return fig


# ---------------------------------------------------------------------- heatmaps
@dataclass(frozen=True)
class Scene:
    """A traffic snapshot in the road frame: ego and neighbours at time ``t``."""

    t: float
    ego_x: float
    ego_y: float
    ego_v: float
    ids: tuple[str, ...]
    x: FloatArray
    y: FloatArray
    vx: FloatArray
    length: FloatArray
    width: FloatArray
    ego_length: float = 4.8
    ego_width: float = 1.8


def paper_scene(t: float = 1.0) -> list[Scene]:
    """The paper's uncertain-HDV scenario (AV 45 m/s at x = 5; HDVs at 55, 45, 85 m),
    propagated at constant speeds, one scene per 0.1 s control step up to ``t``."""
    ids = ("HDV1", "HDV2", "HDV3")
    x0 = np.array([55.0, 45.0, 85.0])
    y = np.array([1.75, 5.25, 1.75])
    vx = np.array([15.0, 30.0, 15.0])
    ego_v = 45.0
    out = []
    for k in range(int(round(t / 0.1)) + 1):
        tk = 0.1 * k
        out.append(Scene(tk, 5.0 + ego_v * tk, 1.75, ego_v, ids, x0 + vx * tk, y, vx,
                         np.full(3, 4.5), np.full(3, 1.8)))
    return out


def scene_snapshot(model: RiskModel, scenes: Sequence[Scene]) -> RiskSnapshot:
    """Feed ``scenes`` (one per control step) to ``model`` and return the last snapshot."""
    model.reset()
    snap = None
    for s in scenes:
        snap = model.snapshot(s.t, s.ego_x, s.ego_y, s.ego_v, s.ego_length, s.ego_width, s.ids,
                              s.x, s.y, s.vx, np.zeros(len(s.ids)), s.length, s.width)
    assert snap is not None
    return snap


VARIANTS = (
    ("RPF (static)", False, False),
    ('ERPF "Original" (history eta)', True, False),
    ('ERPF "Improved" (eta + adaptive ellipses)', True, True),
)


def field_heatmap_figure(
    scenes: Sequence[Scene] | None = None, params: RiskParams | None = None
):
    """Risk cost of an ego placed anywhere on the road, for RPF, ERPF-Original, ERPF.

    The history and the ellipses are those of the real ego at the last scene; the colour
    is the per-step cost summed over neighbours (log scale, one scale per panel).
    """
    from matplotlib.colors import LogNorm
    from matplotlib.figure import Figure
    from matplotlib.patches import Ellipse, Rectangle

    p = params or RiskParams()
    scenes = list(scenes) if scenes is not None else paper_scene()
    last = scenes[-1]
    xs = np.linspace(last.ego_x - 10.0, last.ego_x + 110.0, 721)
    ys = np.linspace(0.0, 2 * LANE_WIDTH, 141)
    X, Y = np.meshgrid(xs, ys)
    obs_now = np.stack([last.x, last.y], axis=1)
    fields, snaps = [], []
    for _, hist, ell in VARIANTS:
        model = RiskModel(p, use_history=hist, use_ellipse=ell)
        snap = scene_snapshot(model, scenes)
        fields.append(model.field(snap, X, Y, obs_now))
        snaps.append(snap)
    fig = Figure(figsize=(12.0, 4.6), layout="constrained")
    axes = fig.subplots(len(VARIANTS), 1, sharex=True)
    for ax, (title, _, ell), F, snap in zip(axes, VARIANTS, fields, snaps, strict=True):
        # one log colour scale per panel: the ellipse term lifts the whole road, so a
        # shared scale would hide the structure of either the RPF or the ERPF panel
        lo = max(float(F[F > 0].min()) if np.any(F > 0) else 1e-3, 1e-3)
        norm = LogNorm(vmin=lo, vmax=float(F.max()))
        im = ax.pcolormesh(X, Y, np.maximum(F, lo), norm=norm, cmap="inferno",
                           shading="auto", rasterized=True)
        fig.colorbar(im, ax=ax, label="cost / step", pad=0.01, fraction=0.03, aspect=6)
        for yl in (0.0, LANE_WIDTH, 2 * LANE_WIDTH):
            ax.axhline(yl, color="w", lw=0.8, ls="--", alpha=0.6)
        for i, vid in enumerate(last.ids):
            ax.add_patch(Rectangle((last.x[i] - last.length[i] / 2, last.y[i] - last.width[i] / 2),
                                   last.length[i], last.width[i], fc="none", ec="cyan", lw=1.2))
            label = f"{vid} {last.vx[i]:.0f} m/s\neta = {snap.eta_now[i]:.2f}"
            if ell:
                label += f"\nEF = {snap.ef[i]:.2f}"
                ax.add_patch(Ellipse((last.x[i], last.y[i]), 2 * snap.a[i], 2 * snap.b[i],
                                     fill=False, ec="cyan", lw=0.9, ls=":"))
            ax.text(last.x[i] + last.length[i] / 2 + 0.8, last.y[i], label, color="cyan",
                    fontsize=7.5, ha="left", va="center")
        ax.add_patch(Rectangle((last.ego_x - last.ego_length / 2, last.ego_y - last.ego_width / 2),
                               last.ego_length, last.ego_width, fc="lime", ec="k", lw=0.8))
        ax.text(last.ego_x + last.ego_length / 2 + 0.8, last.ego_y, f"ego {last.ego_v:.0f} m/s",
                color="lime", fontsize=7.5, ha="left", va="center")
        ax.set_ylim(0.0, 2 * LANE_WIDTH)
        ax.set_xlim(xs[0], xs[-1])
        ax.set_aspect("equal")  # metres the same both ways: a 5 x 2 m car looks 5 x 2
        ax.set_ylabel("y [m]")
        ax.set_title(title + ("   (dotted: EF-scaled ellipses)" if ell else ""), fontsize=10,
                     loc="left")
    axes[-1].set_xlabel("x [m]")
    fig.suptitle(
        f"Risk field seen by an ego placed at (x, y), t = {last.t:.1f} s of the paper's "
        f"uncertain-HDV scenario (history over the previous {p.n_history} steps)",
        fontsize=10.5,
    )
    return fig


def write_figures(out_dir: str | Path, dpi: int = 130) -> list[Path]:
    """Write ``ellipse_grid.png`` and ``field_heatmap.png`` into ``out_dir``; return paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fig in (("ellipse_grid.png", ellipse_grid_figure()),
                      ("field_heatmap.png", field_heatmap_figure())):
        path = out / name
        fig.savefig(path, dpi=dpi)
        paths.append(path)
    return paths
