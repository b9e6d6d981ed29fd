"""NGSIM replays as sweep runs: one per overtaking segment, or one per replaced driver.

:func:`segment_specs` makes one :class:`~erpf_sumo.sweep.spec.RunSpec` per overtaking
segment that :func:`ngsim_import.segments.dataset_segments` finds (the ego starts behind the
segment's leader, at the segment's start or as soon as it fits), for every controller and
seed. :func:`replace_specs` makes one per recorded vehicle present for at least
``min_present`` seconds (the ego in its place, ``replay --replace``), plus the recorded
driver's own run as controller ``human``: its metrics computed from the recording by the
runner's metric code (:func:`human_result`). Every spec names :func:`run_spec` as its run
function, so the sweep's store, resume, retry and Dask work unchanged.

The scenario column names the run: ``ngsim_<period>_leader<ID>_t<START>`` or
``ngsim_<period>_replace<ID>_t<START>`` (START: seconds of the period where the replay
starts).
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from erpf_sumo.errors import UserError
from erpf_sumo.sweep.spec import RunSpec, controller_overrides
from ngsim_import.replay import (
    EGO_LENGTH,
    SENSING_RADIUS,
    TAU0,
    ReplayConfig,
    _first_fit,
    load_recorded,
    plan_replay,
)
from ngsim_import.segments import SegmentParams, dataset_segments

RUNNER = "ngsim_import.sweep:run_spec"
HUMAN = "human"
MIN_PRESENT = 10.0  # [s] default shortest presence of a replaced driver


def period_span(dataset: str | Path, period: str | None) -> tuple[str, float]:
    """(the period ``period`` of ``dataset`` resolves to, its length [s])."""
    from ngsim_import.dataset import open_dataset, resolve_period

    info = open_dataset(dataset)
    per = resolve_period(info, period)
    return per, float(info.periods[per]["t_end"] - info.periods[per]["t_start"])


def _specs(
    name: str, inputs: dict[str, str], controllers: Sequence[str], seeds: Sequence[int],
    overrides: Mapping[str, str], end: float | None, sumo_args: Sequence[str],
) -> list[RunSpec]:
    return [
        RunSpec(scenario=name, controller=c, seed=int(k),
                overrides=tuple(controller_overrides(overrides, c).items()), end=end,
                sumo_args=tuple(sumo_args), runner=RUNNER, inputs=tuple(inputs.items()))
        for c in controllers
        for k in seeds
    ]


def segment_specs(
    dataset: str | Path,
    controllers: Sequence[str],
    seeds: Sequence[int],
    *,
    period: str | None = None,
    params: SegmentParams | None = None,
    n_segments: int | None = None,
    overrides: Mapping[str, str] | None = None,
    end: float | None = None,
    sumo_args: Sequence[str] = (),
    handover: bool = False,
) -> list[RunSpec]:
    """One replay per overtaking segment (longest first; ``n_segments`` keeps the first N),
    for every controller and seed.

    A segment's replay starts at its ``t_start`` (or, if the ego does not fit behind the
    leader there, as soon as it does), overtakes on the segment's free side, and runs to the
    end of the period, capped as every replay (the leader's record, the section's end).
    Segments of one leader starting at the same time (left and right) are one run.
    """
    ds = Path(dataset).resolve()
    per, span = period_span(ds, period)
    seg = dataset_segments(str(ds), per, params)
    seg = seg.assign(t0=seg.t_start.round(1)).drop_duplicates(["vehicle_id", "t0"])
    if n_segments is not None:
        seg = seg.head(n_segments)
    if seg.empty:
        raise UserError(f"{dataset}: no overtaking segments with these criteria (see "
                        "`erpf-sumo ngsim segments`; try a smaller --min-dv or --min-duration)")
    out: list[RunSpec] = []
    for row in seg.itertuples(index=False):
        start = float(row.t0)
        inputs = {"mode": "segment", "data": str(ds), "period": per,
                  "leader": str(int(row.vehicle_id)), "side": str(row.side),
                  "window": f"{start:.1f}:{span:.3f}", "handover": str(int(handover))}
        name = f"ngsim_{per}_leader{int(row.vehicle_id)}_t{start:.1f}"
        out += _specs(name, inputs, controllers, seeds, overrides or {}, end, sumo_args)
    return out


def replace_candidates(
    dataset: str | Path,
    period: str | None = None,
    window: tuple[float, float] | None = None,
    min_present: float = MIN_PRESENT,
) -> pd.DataFrame:
    """Recorded vehicles the ego can replace: present on the mainline, with room for the
    ego, for at least ``min_present`` seconds of ``window``.

    Returns
    -------
    DataFrame
        ``vehicle_id, start, present`` [-, s of the period, s]: where each replay starts
        and how long the vehicle stays in the window from then; by vehicle id.
    """
    if not (math.isfinite(min_present) and min_present > 0):
        raise UserError(f"--min-present {min_present}: must be a finite number of seconds > 0")
    per, span = period_span(dataset, period)
    w0, w1 = window if window is not None else (0.0, span)
    rec = load_recorded(dataset, per, (w0, w1))
    rows = []
    for i, vid in enumerate(rec.ids):
        fit = _first_fit(rec, i, True, 0.0)
        if fit is None:
            continue
        t_fit = fit[0]
        present = float(rec.t[rec.starts[i + 1] - 1]) - t_fit
        if present >= min_present:
            rows.append((int(vid), round(w0 + max(t_fit - TAU0, 0.0), 1), present))
    return pd.DataFrame(rows, columns=["vehicle_id", "start", "present"])


def replace_specs(
    dataset: str | Path,
    controllers: Sequence[str],
    seeds: Sequence[int],
    *,
    period: str | None = None,
    window: tuple[float, float] | None = None,
    min_present: float = MIN_PRESENT,
    n_vehicles: int | None = None,
    overrides: Mapping[str, str] | None = None,
    end: float | None = None,
    sumo_args: Sequence[str] = (),
    handover: bool = False,
) -> list[RunSpec]:
    """One replay per replaceable vehicle (:func:`replace_candidates`) for every controller
    and seed, and one ``human`` run per vehicle (the first seed: it has no randomness)."""
    ds = Path(dataset).resolve()
    per, span = period_span(ds, period)
    w1 = window[1] if window is not None else span
    cand = replace_candidates(ds, per, window, min_present)
    if n_vehicles is not None:
        cand = cand.head(n_vehicles)
    if cand.empty:
        raise UserError(f"{dataset}: no recorded vehicle is on the mainline for "
                        f"{min_present:g} s of the window; lower --min-present")
    scen = _scenario_overrides(overrides or {})
    out: list[RunSpec] = []
    for row in cand.itertuples(index=False):
        inputs = {"mode": "replace", "data": str(ds), "period": per,
                  "replace": str(int(row.vehicle_id)), "side": "auto",
                  "window": f"{float(row.start):.1f}:{w1:.3f}", "handover": str(int(handover))}
        name = f"ngsim_{per}_replace{int(row.vehicle_id)}_t{float(row.start):.1f}"
        out += _specs(name, inputs, controllers, seeds, overrides or {}, end, sumo_args)
        out += _specs(name, {**inputs, "mode": HUMAN}, [HUMAN], [seeds[0]], scen, end, ())
    return out


def _scenario_overrides(overrides: Mapping[str, str]) -> dict[str, str]:
    from erpf_sumo.sim.params import ScenarioParams

    names = set(ScenarioParams.names())
    return {k: v for k, v in overrides.items() if ":" not in k and k in names}


# ------------------------------------------------------------------------- on the worker
def replay_config(spec: RunSpec, out: Path) -> ReplayConfig:
    """The :class:`ReplayConfig` of an NGSIM run spec."""
    from ngsim_import.replay import parse_window

    inp = dict(spec.inputs)
    leader = inp.get("leader")
    replace = inp.get("replace")
    return ReplayConfig(
        data=Path(inp["data"]),
        out=out,
        period=inp.get("period"),
        window=parse_window(inp.get("window")),
        leader=int(leader) if leader else None,
        replace=int(replace) if replace else None,
        controller=spec.controller,
        side=inp.get("side", "auto"),
        seed=spec.seed,
        end=None if spec.end is None or math.isinf(spec.end) else spec.end,
        overrides=dict(spec.overrides),
        sumo_args=spec.sumo_args,
        fit_start=True,
        handover=inp.get("handover") == "1",
    )


def run_spec(spec: RunSpec) -> Any:
    """Run function of NGSIM sweep specs: the replay (or, for ``human``, the recorded
    driver's metrics); returns an object with ``summary``, ``steps``, ``neighbours``."""
    mode = spec.input("mode")
    with tempfile.TemporaryDirectory(prefix="ngsim-run-") as tmp:
        cfg = replay_config(spec, Path(tmp))
        if mode == HUMAN:
            return human_result(cfg)
        if mode not in ("segment", "replace"):
            raise ValueError(f"{spec.key}: unknown NGSIM run mode {mode!r}")
        from ngsim_import.replay import run_replay

        res = run_replay(cfg)
        res.run.summary.update(_labels(dict(spec.inputs), res.info["window_start_s"],
                                       res.info["end_s"]))
        return res.run


def _labels(inp: Mapping[str, Any], start: float, end: float) -> dict[str, Any]:
    return {"ngsim_mode": "replace" if inp["mode"] == HUMAN else inp["mode"],
            "ngsim_period": inp.get("period"), "ngsim_data": inp["data"],
            "ngsim_vehicle": int(inp.get("replace") or inp.get("leader") or -1),
            "ngsim_handover": inp.get("handover") == "1",
            "replay_start_s": float(start), "replay_end_s": float(start + end)}


@dataclass
class HumanRun:
    """The recorded driver's run: ``summary`` as the runner's, ``steps`` per 0.1 s."""

    summary: dict[str, Any]
    steps: pd.DataFrame
    neighbours: pd.DataFrame | None = None
    warnings: list[str] = field(default_factory=list)


def human_result(cfg: ReplayConfig) -> HumanRun:
    """Metrics of the vehicle ``cfg.replace`` as recorded, over the same span as the ego's
    replay in its place (:func:`plan_replay`), by :func:`erpf_sumo.sim.metrics.summarise`.

    On the grid ``t = 0.1, 0.2, ... < end`` [s] of the replay: the recorded front position,
    velocity and acceleration (``ax``) interpolated; footprint centre half a length behind the
    front along the heading; clearance, overlap onsets (collisions) and longitudinal TTC to
    every other recorded vehicle present within the sensing radius, by the runner's own
    geometry (:mod:`erpf_sumo.sim.geometry`). ``accel`` is the recorded acceleration, the
    lateral "command" the recorded lateral speed; solve times are zero.
    """
    from erpf_sumo.sim import geometry
    from erpf_sumo.sim.metrics import summarise
    from erpf_sumo.sim.params import ScenarioParams

    if cfg.replace is None:
        raise ValueError("human_result needs the replaced vehicle (cfg.replace)")
    plan = plan_replay(cfg)
    rec, i = plan.rec, plan.anchor_index
    p = ScenarioParams().with_values(_scenario_overrides(cfg.overrides), "--set")
    t = TAU0 + 0.1 * np.arange(int(math.floor((plan.end - TAU0) / 0.1 + 1e-6)))
    t = t[t < plan.end - 1e-6]
    sl = slice(rec.starts[i], rec.starts[i + 1])
    assert rec.ax is not None
    fx, fy, vx, vy, acc = (np.interp(t, rec.t[sl], a[sl])
                           for a in (rec.x, rec.y, rec.vx, rec.vy, rec.ax))
    psi = np.where(np.hypot(vx, vy) < 0.5, 0.0, np.arctan2(vy, vx))
    length, width = float(rec.length[i]), float(rec.width[i])
    cx, cy = fx - 0.5 * length * np.cos(psi), fy - 0.5 * length * np.sin(psi)
    speed = np.hypot(vx, vy)
    # Every other vehicle on the grid (NaN where it is not in the window).
    others = [j for j in range(rec.ids.size) if j != i]
    ox = np.full((len(others), t.size), np.nan)
    oy, ovx, ovy = np.full_like(ox, np.nan), np.full_like(ox, np.nan), np.full_like(ox, np.nan)
    for r, j in enumerate(others):
        sj = slice(rec.starts[j], rec.starts[j + 1])
        tj = rec.t[sj]
        inside = (t >= tj[0] - 1e-6) & (t <= tj[-1] + 1e-6)
        for arr, src in ((ox, rec.x), (oy, rec.y), (ovx, rec.vx), (ovy, rec.vy)):
            arr[r, inside] = np.interp(t[inside], tj, src[sj])
    olen = rec.length[others]
    owid = rec.width[others]
    opsi = np.where(np.hypot(ovx, ovy) < 0.5, 0.0, np.arctan2(ovy, ovx))
    ocx = ox - 0.5 * olen[:, None] * np.cos(opsi)
    ocy = oy - 0.5 * olen[:, None] * np.sin(opsi)
    clear = np.full(t.size, np.inf)
    ttc = np.full(t.size, np.inf)
    collisions, overlapping = 0, np.zeros(len(others), dtype=bool)
    for k in range(t.size):
        near = np.isfinite(ocx[:, k]) & (np.hypot(ox[:, k] - fx[k], oy[:, k] - fy[k])
                                         <= SENSING_RADIUS)
        m = np.flatnonzero(near)
        c, over = geometry.clearance_and_overlap(
            (cx[k], cy[k], psi[k], length, width), ocx[m, k], ocy[m, k], opsi[m, k], olen[m],
            owid[m])
        now = np.zeros(len(others), dtype=bool)
        now[m] = over
        collisions += int(np.count_nonzero(now & ~overlapping))
        overlapping = now
        if m.size:
            clear[k] = float(c.min())
            ttc[k] = float(geometry.longitudinal_ttc(
                cx[k], cy[k], speed[k] * math.cos(psi[k]), length, width, ocx[m, k],
                ocy[m, k], ovx[m, k], olen[m], owid[m]).min())
    summary = summarise(
        t=t, x=cx, y=cy, v=speed, accel=acc, v_lat=vy, y_ref=np.full(t.size, cy[0]),
        solve_time_s=np.zeros(t.size), fallback=np.zeros(t.size, dtype=bool),
        x_final=float(cx[-1]), x_start=float(cx[0]), control_period=0.1, step_length=0.1,
        fine_clearance=clear, fine_ttc=ttc, collisions=collisions, sumo_collisions=0,
        v_ref=plan.v_ref, clearance_threshold=p.clearance_threshold,
        ttc_threshold=p.ttc_threshold, lane_tolerance=p.lane_tolerance,
    )
    summary = {"scenario": "recording", "controller": HUMAN, "seed": cfg.seed,
               "status": "completed", "error": "", **summary,
               "collisions_ego": collisions, "collisions_other": 0,
               "solve_time_median_ms": None, "solve_time_p95_ms": None,
               "solve_time_max_ms": None, "sim_time_s": float(t[-1] - t[0]),
               "replaced_id": cfg.replace, "leader_id": plan.leader,
               "window_start_s": plan.window[0], "window_end_s": plan.window[1],
               "ego_length_m": length, "ego_width_m": width}
    summary.update(_labels({"mode": HUMAN, "period": cfg.period, "data": str(cfg.data),
                            "replace": str(cfg.replace)}, plan.window[0], plan.end))
    steps = pd.DataFrame({"t": t, "x": cx, "y": cy, "v": speed, "psi": psi, "accel": acc,
                          "v_lat": vy, "min_clearance_m": clear, "min_ttc_s": ttc})
    return HumanRun(summary, steps)


__all__ = ["EGO_LENGTH", "HUMAN", "RUNNER", "HumanRun", "human_result", "replace_candidates",
           "replace_specs", "run_spec", "segment_specs"]
