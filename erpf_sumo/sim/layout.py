"""Seeded randomisation of a scenario's initial traffic: one plausible instance per seed.

A scenario file gives one nominal layout. For a Monte-Carlo study each seed should be a
different but plausible instance of the same situation, so before SUMO starts the runner
perturbs every HDV that departs with the ego:

- its initial longitudinal position by ``dx`` (``init_pos_jitter`` [m]),
- its initial speed *and* its desired speed by the same ``dv`` (``init_speed_jitter``
  [m/s]); the desired speed is ``speedFactor x`` the lane's speed limit, so the new
  ``speedFactor`` is ``speedFactor + dv / lane speed``.

``dx`` and ``dv`` are drawn uniformly from ``[-jitter, +jitter]`` or, with
``init_jitter_dist = "normal"``, from a normal distribution of standard deviation
``jitter / 2`` truncated at ``+-jitter`` (so the bounds hold for both). The ego is never
moved. Vehicles on the same lane keep their order, and every bumper-to-bumper gap between
consecutive vehicles of a lane (the ego included) stays at least
``min(init_min_gap, nominal gap)``, so footprints never overlap at the start and a leader
stays a leader. Front bumpers stay on their lane.

The draws are one vectorised call: ``CANDIDATES`` candidate layouts at once, of which the
first feasible one is taken. The generator therefore always advances by the same number of
draws, whatever is rejected, and the random-acceleration episodes that use the same
generator afterwards do not depend on how many candidates were rejected. If none is
feasible the jitter is too large for the scenario's spacing, and that is a UserError.

Seed 0 is the nominal layout (nothing is drawn), so ``erpf-sumo run SCENARIO`` shows the
scenario exactly as written; seeds 1, 2, ... are randomised.

The layout is applied by rewriting ``departPos``, ``departSpeed`` and ``speedFactor`` in
copies of the route files (SUMO then inserts each HDV exactly there); changing a vehicle
after insertion with ``vehicle.moveTo`` leaves its cached x-y position stale until the next
step (measured with libsumo 1.28), so the first observation would be wrong.
"""

from __future__ import annotations

import functools
import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.special import ndtr, ndtri

from erpf_sumo.errors import UserError

CANDIDATES = 64
"""Candidate layouts drawn per run; the first feasible one is used."""
_DEFAULT_LENGTH = 5.0  # [m] SUMO's default vehicle length (passenger)
_NORMAL_CUT = 2.0  # the normal draw has std jitter / 2, truncated at 2 std = +-jitter
_GAP_TOL = 1e-9  # [m]


@dataclass(frozen=True)
class Layout:
    """The vehicles departing with the ego, as the route files give them. Arrays are (n,).

    Attributes
    ----------
    ids : tuple[str, ...]
        Vehicle ids, the ego included.
    is_ego : ndarray of bool
    lane_key : ndarray of str
        ``edge_laneindex`` of the departure lane.
    pos : ndarray [m]
        ``departPos``: front bumper along the lane.
    length : ndarray [m]
        Vehicle length (from its vType, else SUMO's default 5 m).
    lane_length : ndarray [m]
    lane_speed : ndarray [m/s]
        Lane speed limit.
    speed : ndarray [m/s]
        ``departSpeed`` (NaN where the file has none: the speed is then left alone).
    speed_factor : ndarray
        ``speedFactor`` (NaN where the file has none: the desired speed is left alone).
    """

    ids: tuple[str, ...]
    is_ego: np.ndarray
    lane_key: np.ndarray
    pos: np.ndarray
    length: np.ndarray
    lane_length: np.ndarray
    lane_speed: np.ndarray
    speed: np.ndarray
    speed_factor: np.ndarray

    def pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """Index arrays (follower, leader) of consecutive vehicles on each lane, (P,)."""
        fol: list[int] = []
        lead: list[int] = []
        for key in np.unique(self.lane_key):
            idx = np.flatnonzero(self.lane_key == key)
            idx = idx[np.argsort(self.pos[idx], kind="stable")]
            fol += idx[:-1].tolist()
            lead += idx[1:].tolist()
        return np.asarray(fol, dtype=np.int64), np.asarray(lead, dtype=np.int64)


@dataclass(frozen=True)
class Jitter:
    """A drawn layout: offsets per vehicle of :class:`Layout` (zero for the ego). (n,).

    Attributes
    ----------
    dx : ndarray [m]
        Added to ``departPos``.
    dv : ndarray [m/s]
        Added to ``departSpeed`` and to the desired speed.
    pos, speed, speed_factor : ndarray
        The resulting ``departPos`` [m], ``departSpeed`` [m/s] and ``speedFactor``.
    """

    dx: np.ndarray
    dv: np.ndarray
    pos: np.ndarray
    speed: np.ndarray
    speed_factor: np.ndarray


def _unit_draws(rng: np.random.Generator, shape: tuple[int, ...], dist: str) -> np.ndarray:
    """Draws in [-1, 1]: uniform, or a normal of std 1/2 truncated at +-1 (inverse CDF)."""
    u = rng.random(shape)
    if dist == "uniform":
        return 2.0 * u - 1.0
    lo, hi = ndtr(-_NORMAL_CUT), ndtr(_NORMAL_CUT)
    return ndtri(lo + u * (hi - lo)) / _NORMAL_CUT


def draw_jitter(layout: Layout, pos_jitter: float, speed_jitter: float, min_gap: float,
                dist: str, rng: np.random.Generator) -> Jitter:
    """Draw one feasible randomised layout.

    Parameters
    ----------
    layout : Layout
    pos_jitter : float [m]
        Bound of ``|dx|``.
    speed_jitter : float [m/s]
        Bound of ``|dv|``.
    min_gap : float [m]
        Smallest bumper gap between consecutive vehicles of a lane after the jitter (or the
        nominal gap where that is smaller).
    dist : {"uniform", "normal"}
    rng : numpy.random.Generator
        Advanced by exactly ``2 x CANDIDATES x n`` draws.

    Returns
    -------
    Jitter

    Raises
    ------
    UserError
        None of the candidates keeps every lane's order and gaps.
    """
    n = len(layout.ids)
    hdv = ~layout.is_ego
    k = CANDIDATES
    dx = _unit_draws(rng, (k, n), dist) * pos_jitter * hdv
    dv = _unit_draws(rng, (k, n), dist) * speed_jitter * hdv
    pos = layout.pos + dx  # (K, n)
    fol, lead = layout.pairs()
    nominal_gap = layout.pos[lead] - layout.length[lead] - layout.pos[fol]
    need = np.minimum(min_gap, nominal_gap) - _GAP_TOL
    gap = pos[:, lead] - layout.length[lead] - pos[:, fol]  # (K, P)
    lo = np.minimum(layout.length, layout.pos)  # rear bumper on the lane, unless nominal is not
    hi = np.maximum(layout.lane_length, layout.pos)
    ok = np.all(gap >= need, axis=1) & np.all((pos >= lo) & (pos <= hi), axis=1)
    if not ok.any():
        raise UserError(
            f"init_pos_jitter={pos_jitter} m is too large for this scenario's spacing: none of "
            f"{k} random layouts keeps every lane's order with bumper gaps >= "
            f"init_min_gap={min_gap} m and every vehicle on its lane; lower init_pos_jitter "
            "or init_min_gap"
        )
    i = int(np.argmax(ok))
    dvi = dv[i]
    speed = np.where(np.isnan(layout.speed), layout.speed, np.maximum(layout.speed + dvi, 0.0))
    sf = layout.speed_factor + dvi / layout.lane_speed
    sf = np.where(np.isnan(layout.speed_factor), layout.speed_factor, np.maximum(sf, 0.01))
    return Jitter(dx[i], dvi, pos[i], speed, sf)


# ---------------------------------------------------------------------------- files
@functools.lru_cache(maxsize=8)
def _net_lanes(net_file: str, mtime: float) -> dict[str, tuple[float, float]]:
    """``lane id -> (length [m], speed limit [m/s])`` of a .net.xml (cached per file)."""
    del mtime  # part of the cache key only
    out: dict[str, tuple[float, float]] = {}
    for _, el in ET.iterparse(net_file):
        if el.tag == "lane" and el.get("id"):
            out[el.get("id", "")] = (float(el.get("length", "nan")),
                                     float(el.get("speed", "nan")))
        elif el.tag in ("connection", "junction"):
            el.clear()
    return out


def _num(raw: str | None) -> float:
    try:
        return float(raw) if raw is not None else math.nan
    except ValueError:
        return math.nan


def read_layout(route_roots: list[tuple[Path, ET.Element]], net_file: Path, ego_id: str,
                ego_depart: float) -> tuple[Layout, list[ET.Element]]:
    """The vehicles of the route files departing with the ego (depart <= the ego's).

    Returns
    -------
    (Layout, list of the matching ``<vehicle>`` elements, in the Layout's order)

    Raises
    ------
    UserError
        Such a vehicle has a non-numeric departPos or departLane, a route whose first edge
        is unknown, or a lane the net does not have (the message names file and vehicle).
    """
    lanes = _net_lanes(str(net_file), net_file.stat().st_mtime)
    vtypes: dict[str, ET.Element] = {}
    routes: dict[str, str] = {}
    for _, root in route_roots:
        for vt in root.iter("vType"):
            vtypes[vt.get("id", "")] = vt
        for r in root.iter("route"):
            if r.get("id"):
                routes[r.get("id", "")] = r.get("edges", "")
    ids: list[str] = []
    rows: list[tuple[bool, str, float, float, float, float, float, float]] = []
    elems: list[ET.Element] = []
    for path, root in route_roots:
        for veh in root.iter("vehicle"):
            vid = veh.get("id", "")
            depart = _num(veh.get("depart", "0"))
            if not depart <= ego_depart + 1e-9:  # later, or 'triggered' / 'containerTriggered'
                continue
            pos, lane = _num(veh.get("departPos")), veh.get("departLane", "")
            if math.isnan(pos) or not lane.isdigit():
                raise UserError(
                    f"{path}: vehicle {vid!r} needs a numeric departPos and departLane for "
                    f"init_pos_jitter / init_speed_jitter (got departPos="
                    f"{veh.get('departPos')!r}, departLane={veh.get('departLane')!r}); set "
                    "them, or --set init_pos_jitter=0 --set init_speed_jitter=0"
                )
            inner = veh.find("route")
            edges = inner.get("edges", "") if inner is not None else \
                routes.get(veh.get("route", ""), "")
            if not edges.split():
                raise UserError(f"{path}: vehicle {vid!r}: route {veh.get('route')!r} not "
                                "found in the route files (needed to randomise the layout)")
            lane_id = f"{edges.split()[0]}_{lane}"
            if lane_id not in lanes:
                raise UserError(f"{path}: vehicle {vid!r} departs on lane {lane_id!r}, which "
                                f"{net_file} does not have")
            vt = vtypes.get(veh.get("type", ""))
            length = _num(vt.get("length")) if vt is not None else math.nan
            ids.append(vid)
            rows.append((vid == ego_id, lane_id, pos,
                         _DEFAULT_LENGTH if math.isnan(length) else length,
                         *lanes[lane_id], _num(veh.get("departSpeed")),
                         _num(veh.get("speedFactor"))))
            elems.append(veh)
    cols = list(zip(*rows, strict=True)) if rows else [()] * 8
    layout = Layout(
        tuple(ids), np.asarray(cols[0], dtype=bool), np.asarray(cols[1], dtype=str),
        *(np.asarray(c, dtype=float) for c in cols[2:]),
    )
    return layout, elems


def _fmt(x: float) -> str:
    return repr(round(float(x), 6))


def write_randomised_routes(route_files: tuple[Path, ...], net_file: Path, ego_id: str,
                            ego_depart: float, out_dir: Path, *, pos_jitter: float,
                            speed_jitter: float, min_gap: float, dist: str,
                            hdv_sigma: float, ego_type: str, rng: np.random.Generator | None
                            ) -> tuple[list[Path], Layout | None, Jitter | None]:
    """Copies of ``route_files`` in ``out_dir`` with the drawn layout and HDV sigma applied.

    Parameters
    ----------
    rng : numpy.random.Generator or None
        None: keep the nominal layout (only ``hdv_sigma`` is applied).
    hdv_sigma : float
        Krauss ``sigma`` written into every vType except ``ego_type``; NaN leaves them.

    Returns
    -------
    (new route file paths, Layout or None, Jitter or None)
    """
    roots = [(p, ET.parse(p).getroot()) for p in route_files]
    layout = jit = None
    if rng is not None:
        layout, elems = read_layout(roots, net_file, ego_id, ego_depart)
        jit = draw_jitter(layout, pos_jitter, speed_jitter, min_gap, dist, rng)
        for j, veh in enumerate(elems):
            if layout.is_ego[j]:
                continue
            veh.set("departPos", _fmt(jit.pos[j]))
            if not math.isnan(jit.speed[j]):
                veh.set("departSpeed", _fmt(jit.speed[j]))
            if not math.isnan(jit.speed_factor[j]):
                veh.set("speedFactor", _fmt(jit.speed_factor[j]))
    if not math.isnan(hdv_sigma):
        for _, root in roots:
            for vt in root.iter("vType"):
                if vt.get("id") != ego_type:
                    vt.set("sigma", _fmt(hdv_sigma))
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, (p, root) in enumerate(roots):
        dst = out_dir / f"{i:02d}_{p.name}"
        ET.ElementTree(root).write(dst, encoding="UTF-8", xml_declaration=True)
        paths.append(dst)
    return paths, layout, jit


def randomised_route_files(files: Any, params: Any, seed: int, sumo_args: Sequence[str],
                           rng: np.random.Generator, out_dir: Path
                           ) -> tuple[list[Path], Layout | None, Jitter | None]:
    """Route-file copies in ``out_dir`` with this seed's layout, or ``[]`` when the run uses
    the scenario's files as they are (seed 0, no jitter and no ``hdv_sigma``).

    ``files`` is the scenario's :class:`~erpf_sumo.sim.scenario.ScenarioFiles`, ``params``
    its :class:`~erpf_sumo.sim.params.ScenarioParams`; ``rng`` is drawn from only when the
    layout is randomised.

    Raises
    ------
    UserError
        Route files given after ``--`` (they cannot be randomised), or no ``<net-file>``.
    """
    randomise = seed > 0 and params.randomises_layout
    if not randomise and math.isnan(params.hdv_sigma):
        return [], None, None
    given = {a.split("=", 1)[0] for a in sumo_args if a.startswith("-")}
    if given & {"-r", "--route-files"}:
        raise UserError("route files given after -- cannot be randomised: put them in the "
                        "config's <route-files>, or --set init_pos_jitter=0 --set "
                        "init_speed_jitter=0 (and leave hdv_sigma unset)")
    if files.net_file is None:
        raise UserError(f"{files.config}: no <net-file>; init_pos_jitter, "
                        "init_speed_jitter and hdv_sigma need it (or set them to 0 / nan)")
    return write_randomised_routes(
        files.route_files, files.net_file, files.ego_id, files.ego_depart, out_dir,
        pos_jitter=params.init_pos_jitter, speed_jitter=params.init_speed_jitter,
        min_gap=params.init_min_gap, dist=params.init_jitter_dist,
        hdv_sigma=params.hdv_sigma, ego_type=files.ego_attrs.get("type", ""),
        rng=rng if randomise else None)
