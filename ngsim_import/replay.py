"""Closed-loop replay of recorded NGSIM vehicles on the I-80 net, with a controlled ego.

Recorded vehicles enter, move and leave exactly as recorded: a :class:`RecordedTraffic`
step hook adds each one (``vehicle.add``) when its record starts, places it every SUMO step
with ``vehicle.moveToXY(keepRoute=2)`` at its position interpolated to the time after that
step (so SUMO shows it there once the step is done), with SUMO's speed and lane-change
logic off, and removes it when its record ends. They do not react to the ego, as in the
paper's evaluation. With ``sumo_traffic=True`` every recorded vehicle but the leader is
instead inserted at its first recorded state and then driven by SUMO (Krauss, SL2015), so
that traffic reacts to the ego around the leader that does not.

The ego starts ``gap`` metres (bumper to bumper) behind the chosen recorded leader, in its
lane, at its speed, driven by the chosen controller through the ordinary runner
(:func:`erpf_sumo.sim.runner.run_scenario`): same summary, metrics and Parquet logs as
``erpf-sumo run``. The scenario for the runner (``.sumocfg`` + ``.rou.xml`` with the ego and
its ``<param>``\\ s) is written into ``OUT/tmp``.

Time: simulation time ``tau`` [s] is time since the start of the replay window.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from erpf_sumo.errors import UserError
from erpf_sumo.sim import geometry
from ngsim_import.frame import LANE_WIDTH, SECTION_LENGTH

FloatArray = NDArray[np.float64]

MAIN_EDGE = "i80"
RAMP_EDGE = "i80_ramp"
N_MAIN = 6
EGO_LENGTH = 5.0  # [m]
EGO_WIDTH = 2.0  # [m]
_END_MARGIN = 8.0  # [m] the run stops before the ego could come this close to the net's end
_KEY = 1.0e6  # [s] key stride: longer than any record
_SLOW = 0.5  # [m/s] below this a recorded vehicle's heading is taken as along the road
SENSING_RADIUS = 100.0  # [m] the ego's sensing radius in a replay
HANDOVER_HORIZON = 2.0  # [s] look-ahead of the hand-over test
HANDOVER_GAP = 2.0  # [m] a follower closer than this to the ego's rear is handed over


def i80_net() -> Path:
    """``sumo_nets/i80.net.xml`` of this checkout."""
    from erpf_sumo.scenarios import nets_dir

    return nets_dir() / "i80.net.xml"


# ------------------------------------------------------------------------- recorded data
@dataclass(frozen=True)
class Recorded:
    """Recorded vehicles of one window, as concatenated per-vehicle arrays.

    Rows are sorted by vehicle, then time; ``starts[i]:starts[i+1]`` are vehicle ``ids[i]``.

    Attributes
    ----------
    ids : (V,) int
        NGSIM Vehicle_IDs.
    starts : (V+1,) int
    t : (n,) float [s]
        Time since the window start.
    x, y : (n,) float [m]
        Front centre, SUMO net frame.
    vx, vy : (n,) float [m/s]
    length, width : (V,) float [m]
    v_class : (V,) int
    lane_id : (n,) int
        Recorded NGSIM Lane_ID.
    t0 : float [s epoch]
        Window start.
    ax : (n,) float [m/s^2]
        Recorded (smoothed) longitudinal acceleration.
    """

    ids: NDArray[np.int64]
    starts: NDArray[np.int64]
    t: FloatArray
    x: FloatArray
    y: FloatArray
    vx: FloatArray
    vy: FloatArray
    length: FloatArray
    width: FloatArray
    v_class: NDArray[np.int64]
    lane_id: NDArray[np.int64]
    t0: float
    ax: FloatArray | None = None

    def index(self, vehicle_id: int) -> int:
        hit = np.flatnonzero(self.ids == vehicle_id)
        if hit.size == 0:
            raise UserError(
                f"vehicle {vehicle_id} is not in the replay window; vehicles there: "
                f"{', '.join(map(str, self.ids[:30]))}{' ...' if self.ids.size > 30 else ''}"
            )
        return int(hit[0])

    def span(self, i: int) -> tuple[float, float]:
        return float(self.t[self.starts[i]]), float(self.t[self.starts[i + 1] - 1])

    def state_at(self, i: int, tau: float) -> tuple[float, float, float, float]:
        """(x, y, vx, vy) of vehicle index ``i`` at ``tau``, linearly interpolated."""
        s = slice(self.starts[i], self.starts[i + 1])
        tt = self.t[s]
        return tuple(float(np.interp(tau, tt, a[s])) for a in (self.x, self.y, self.vx, self.vy))


def load_recorded(
    dataset: str | Path,
    period: str | None = None,
    window: tuple[float, float] | None = None,
    raw_positions: bool = False,
) -> Recorded:
    """Read the recorded vehicles of ``window`` (seconds of the period) from a dataset.

    Each vehicle keeps its longest track in the window (tracks are split at gaps).

    Parameters
    ----------
    raw_positions : bool
        Replay the recorded positions as measured instead of the smoothed ones.
    """
    from ngsim_import.dataset import load_window, open_dataset, resolve_period

    info = open_dataset(dataset)
    per = resolve_period(info, period)
    start, end = window if window is not None else (None, None)
    tab = load_window(dataset, period=per, start=start, end=end).to_pandas()
    if raw_positions:
        tab["x"], tab["y"] = tab["x_raw"], tab["y_raw"]
    # Longest track of each vehicle.
    sizes = tab.groupby(["vehicle_id", "track"]).size().rename("n").reset_index()
    best = sizes.sort_values(["vehicle_id", "n"], ascending=[True, False]).drop_duplicates(
        "vehicle_id"
    )
    tab = tab.merge(best[["vehicle_id", "track"]], on=["vehicle_id", "track"])
    tab = tab.sort_values(["vehicle_id", "t"], kind="stable").reset_index(drop=True)
    t0 = info.periods[per]["t_start"] + (start if start is not None else 0.0)
    veh = tab["vehicle_id"].to_numpy(np.int64)
    first = np.flatnonzero(np.concatenate([[True], veh[1:] != veh[:-1]]))
    starts = np.append(first, veh.size).astype(np.int64)
    return Recorded(
        ids=veh[first],
        starts=starts,
        t=tab["t"].to_numpy(float) - t0,
        x=tab["x"].to_numpy(float),
        y=tab["y"].to_numpy(float),
        vx=tab["vx"].to_numpy(float),
        vy=tab["vy"].to_numpy(float),
        length=tab["length"].to_numpy(float)[first],
        width=tab["width"].to_numpy(float)[first],
        v_class=tab["v_class"].to_numpy(np.int64)[first],
        lane_id=tab["lane_id"].to_numpy(np.int64),
        t0=float(t0),
        ax=tab["ax"].to_numpy(float),
    )


# ------------------------------------------------------------------------- the step hook
def sumo_id(vehicle_id: int) -> str:
    """SUMO id of a recorded vehicle."""
    return f"ngsim_{int(vehicle_id)}"


def _angle(vx: FloatArray, vy: FloatArray) -> FloatArray:
    """SUMO angle [deg, clockwise from north] of SUMO-frame velocities; along +x when slow."""
    slow = np.hypot(vx, vy) < _SLOW
    return np.where(slow, 90.0, np.mod(np.degrees(np.arctan2(vx, vy)), 360.0))


class RecordedTraffic:
    """StepHook moving recorded vehicles exactly as recorded (see the module docstring).

    Parameters
    ----------
    rec : Recorded
    driven : set of int
        Vehicle ids SUMO drives after inserting them at their first recorded state
        (``--sumo-traffic``); every other vehicle is replayed.
    log_positions : bool
        Keep, for every replayed vehicle and step, the requested and the actual SUMO
        position (:attr:`trace`).
    exclude : set of int
        Vehicle ids not to replay (the one the ego replaces).
    handover : bool
        A replayed vehicle that would run into the ego from behind is handed over to SUMO's
        car-following model for the rest of the run: when it is behind the ego, overlaps
        it laterally, and its recorded motion would bring its front within
        ``HANDOVER_GAP`` of the ego's rear within ``HANDOVER_HORIZON`` (ego at constant
        speed). From then on SUMO drives it (Krauss, minGap 2 m, no lane changes) and it
        is listed in :attr:`handed_over`.

    Notes
    -----
    ``before_step`` is called with ``ctx.time`` = now; a ``moveToXY`` issued now takes
    effect in the coming step, so the hook places each vehicle at its recorded state at
    ``ctx.time + ctx.step_length``.
    """

    def __init__(
        self,
        rec: Recorded,
        driven: set[int] | None = None,
        log_positions: bool = True,
        exclude: set[int] | None = None,
        handover: bool = False,
    ) -> None:
        self.rec = rec
        self.handover = handover
        self.driven = set(driven or ())
        self.log_positions = log_positions
        self.first = rec.t[rec.starts[:-1]]
        self.last = rec.t[rec.starts[1:] - 1]
        # One sorted key over all vehicles' samples: (vehicle index) * _KEY + t.
        self._key = np.repeat(np.arange(rec.ids.size), np.diff(rec.starts)) * _KEY + rec.t
        self.present: dict[int, str] = {}  # vehicle index -> "replayed" | "driven"
        # Vehicles never (or no longer) in the simulation: excluded ones from the start.
        self.done: set[int] = {i for i, v in enumerate(rec.ids) if int(v) in (exclude or ())}
        self._requested: dict[int, tuple[float, float, float]] = {}
        self._trace: list[tuple[float, int, float, float, float, float]] = []
        self.skipped: list[int] = []
        """Vehicle ids SUMO refused to add."""
        self.lost: list[int] = []
        """Replayed vehicle ids SUMO removed before their record ended."""
        self.handed_over: list[int] = []
        """Vehicle ids handed over to SUMO because they would have run into the ego."""

    # -- StepHook
    def on_start(self, ctx: Any) -> None:
        tc = ctx.traci
        tc.route.add("ngsim_main", [MAIN_EDGE])
        tc.route.add("ngsim_ramp", [RAMP_EDGE])
        for i, vid in enumerate(self.rec.ids):
            typ = f"ngsim_t_{int(vid)}"
            tc.vehicletype.copy("DEFAULT_VEHTYPE", typ)
            tc.vehicletype.setLength(typ, float(self.rec.length[i]))
            tc.vehicletype.setWidth(typ, float(self.rec.width[i]))
            tc.vehicletype.setMinGap(typ, 2.0 if int(vid) in self.driven else 0.0)
            cls = {1: "motorcycle", 3: "truck"}.get(int(self.rec.v_class[i]), "passenger")
            tc.vehicletype.setVehicleClass(typ, cls)
            tc.vehicletype.setColor(
                typ, (220, 120, 0, 255) if cls == "truck" else (150, 150, 150, 255)
            )
            tc.vehicletype.setMaxSpeed(typ, 40.0)

    def before_step(self, ctx: Any) -> None:
        tc = ctx.traci
        now = float(ctx.time)
        tau = now + float(ctx.step_length)
        live = set(tc.vehicle.getIDList()) | set(tc.simulation.getPendingVehicles())
        # A replayed vehicle SUMO removed on its own (it should not happen; e.g. a --set
        # collision action) is counted and no longer moved.
        for i in [i for i, kind in self.present.items() if kind == "replayed"]:
            if sumo_id(self.rec.ids[i]) not in live:
                del self.present[i]
                self._requested.pop(i, None)
                self.done.add(i)
                self.lost.append(int(self.rec.ids[i]))
        if self.log_positions and self._requested:
            for i, (tq, xq, yq) in self._requested.items():
                x, y = tc.vehicle.getPosition(sumo_id(self.rec.ids[i]))
                self._trace.append((tq, int(self.rec.ids[i]), xq, yq, float(x), float(y)))
        self._requested = {}
        eps = 1e-6
        active = np.flatnonzero((self.first <= tau + eps) & (self.last >= tau - eps))
        # Remove replayed vehicles whose record has ended.
        for i in [
            i for i, kind in self.present.items() if kind == "replayed" and self.last[i] < tau - eps
        ]:
            tc.vehicle.remove(sumo_id(self.rec.ids[i]))
            del self.present[i]
            self.done.add(i)
        if active.size == 0:
            return
        # Interpolate every active vehicle's state at tau (vectorised over vehicles).
        st, en = self.rec.starts[active], self.rec.starts[active + 1]
        j = np.searchsorted(self._key, active * _KEY + (tau - eps))
        j1 = np.minimum(j, en - 1)
        j0 = np.maximum(j1 - 1, st)
        t0, t1 = self.rec.t[j0], self.rec.t[j1]
        w = np.where(t1 > t0, np.clip((tau - t0) / np.where(t1 > t0, t1 - t0, 1.0), 0, 1), 1.0)

        def lerp(a: FloatArray) -> FloatArray:
            return (1 - w) * a[j0] + w * a[j1]

        x, y, vx, vy = (lerp(a) for a in (self.rec.x, self.rec.y, self.rec.vx, self.rec.vy))
        angle = _angle(vx, vy)
        speed = np.hypot(vx, vy)
        lane = self.rec.lane_id[j1]
        threat = self._threats(tc, ctx.ego_id, active, x, y, speed) if self.handover else None
        for k, i in enumerate(active):
            i = int(i)
            if i in self.done:
                continue
            vid = int(self.rec.ids[i])
            sid = sumo_id(vid)
            kind = self.present.get(i)
            if kind is None:
                on_ramp = lane[k] >= 7 or y[k] < 0.0
                driven = vid in self.driven and not on_ramp
                route = "ngsim_ramp" if on_ramp else "ngsim_main"
                lane_idx = 0 if on_ramp else int(np.clip(N_MAIN - lane[k], 0, N_MAIN - 1))
                try:
                    tc.vehicle.add(
                        sid,
                        route,
                        typeID=f"ngsim_t_{vid}",
                        depart="now",
                        departLane=str(lane_idx),
                        departPos=f"{max(float(x[k]), 0.0):.4f}",
                        departSpeed=f"{float(speed[k]):.4f}",
                    )
                except tc.TraCIException:
                    self.skipped.append(vid)
                    self.done.add(i)
                    continue
                if driven:  # SUMO drives it from here on
                    self.present[i] = "driven"
                    continue
                ctx.controlled_ids.add(sid)
                tc.vehicle.setSpeedMode(sid, 0)
                tc.vehicle.setLaneChangeMode(sid, 0)
                self.present[i] = "replayed"
            elif kind == "driven":
                continue
            elif threat is not None and threat[k]:
                self._hand_over(tc, sid, i)
                continue
            tc.vehicle.moveToXY(sid, "", -1, float(x[k]), float(y[k]), float(angle[k]), 2)
            tc.vehicle.setPreviousSpeed(sid, float(speed[k]))
            self._requested[i] = (tau, float(x[k]), float(y[k]))

    def _threats(
        self, tc: Any, ego_id: str, active: NDArray[np.int64], x: FloatArray, y: FloatArray,
        speed: FloatArray,
    ) -> NDArray[np.bool_]:
        """Which of the ``active`` vehicles (front x, y and speed at the coming step) would
        run into the ego's rear within HANDOVER_HORIZON if replayed on."""
        ex, ey = tc.vehicle.getPosition(ego_id)
        ev = float(tc.vehicle.getSpeed(ego_id))
        rear = float(ex) - float(tc.vehicle.getLength(ego_id))
        half_w = 0.5 * (float(tc.vehicle.getWidth(ego_id)) + self.rec.width[active])
        gap = rear - x
        closing = np.maximum(speed - ev, 0.0)
        return (
            (np.abs(y - float(ey)) < half_w)
            & (x < float(ex))
            & (gap - closing * HANDOVER_HORIZON < HANDOVER_GAP)
        )

    def _hand_over(self, tc: Any, sid: str, i: int) -> None:
        # It stays in ctx.controlled_ids: no random acceleration episodes, only Krauss.
        tc.vehicle.setSpeedMode(sid, 31)
        tc.vehicle.setMinGap(sid, 2.0)
        tc.vehicle.setSpeed(sid, -1)
        self.present[i] = "driven"
        self.handed_over.append(int(self.rec.ids[i]))

    # -- results
    @property
    def trace(self) -> pd.DataFrame:
        """Requested vs SUMO positions of replayed vehicles: ``t, vehicle_id, x_req, y_req,
        x_sumo, y_sumo`` [s, -, m, m, m, m] and ``error_m``."""
        df = pd.DataFrame(
            self._trace, columns=["t", "vehicle_id", "x_req", "y_req", "x_sumo", "y_sumo"]
        )
        df["error_m"] = np.hypot(df.x_sumo - df.x_req, df.y_sumo - df.y_req)
        return df


# ------------------------------------------------------------------------- configuration
SIDES = ("left", "right", "auto")


@dataclass(frozen=True)
class ReplayConfig:
    """One replay.

    Attributes
    ----------
    data : Path
        Dataset directory (``erpf-sumo ngsim convert``).
    out : Path
        Output directory (summary.json, steps.parquet, neighbours.parquet,
        replay_trace.parquet, replay.json; the generated scenario in ``out/tmp``).
    period : str | None
    window : (float, float) | None [s]
        Seconds of the period; None: the whole period.
    leader : int | None
        Recorded Vehicle_ID the ego starts behind; None: the only vehicle, or the one present
        at the window start with the longest record in the window.
    controller : str
    replace : int | None
        Recorded Vehicle_ID the ego replaces: it starts at that vehicle's recorded front
        position, lane and speed, and the vehicle is not replayed; ``leader`` (default: the
        vehicle directly ahead in its lane) is then only the one the distance is logged to.
        ``v_ref`` defaults to the replaced vehicle's mean speed.
    side : {"left", "right", "auto"}
        Overtaking side: "left"/"right" send the ego to that adjacent lane (lane policy
        "fixed"); "auto" lets the behaviour layer choose (policy "overtake": left first,
        return home when past).
    gap : float [m]
        Initial bumper-to-bumper gap behind the leader.
    v_ref : float | None [m/s]
        Ego reference speed; None: 1.5 x the leader's window-mean speed, at least +3 m/s.
    sumo_traffic : bool
        Non-leader recorded vehicles are SUMO-driven after insertion.
    raw_positions : bool
        Replay measured instead of smoothed positions.
    seed : int
    end : float | None [s]
        Run length; None: the window, capped so the ego cannot reach the end of the net.
    overrides : Mapping[str, str]
        Scenario / controller parameters (as ``--set``).
    sumo_args : tuple[str, ...]
    fit_start : bool | None
        Start at the first recorded moment at or after the window start at which the ego
        fits behind the leader (or in the replaced vehicle's place) on the mainline; None:
        when no window is given.
    handover : bool
        A replayed vehicle that would run into the ego from behind is handed over to SUMO's
        car-following model (Krauss) from then on (see :class:`RecordedTraffic`).
    """

    data: Path
    out: Path
    period: str | None = None
    window: tuple[float, float] | None = None
    leader: int | None = None
    controller: str = "erpf"
    replace: int | None = None
    side: str = "auto"
    gap: float = 15.0
    v_ref: float | None = None
    sumo_traffic: bool = False
    raw_positions: bool = False
    seed: int = 0
    end: float | None = None
    overrides: Mapping[str, str] = field(default_factory=dict)
    sumo_args: tuple[str, ...] = ()
    fit_start: bool | None = None
    handover: bool = False

    @property
    def fits_start(self) -> bool:
        """Whether the replay starts when the ego first fits (see ``fit_start``)."""
        return self.window is None if self.fit_start is None else bool(self.fit_start)

    def __post_init__(self) -> None:
        object.__setattr__(self, "data", Path(self.data))
        object.__setattr__(self, "out", Path(self.out))
        object.__setattr__(self, "sumo_args", tuple(self.sumo_args))
        object.__setattr__(self, "overrides", dict(self.overrides))
        if self.side not in SIDES:
            raise UserError(f"--side {self.side!r}: choose one of {', '.join(SIDES)}")
        if not (math.isfinite(self.gap) and self.gap >= 0):
            raise UserError(f"--gap {self.gap}: must be >= 0 metres")
        if self.v_ref is not None and not (math.isfinite(self.v_ref) and self.v_ref > 0):
            raise UserError(f"--v-ref {self.v_ref}: must be > 0 m/s")
        if self.window is not None:
            a, b = self.window
            if not (math.isfinite(a) and math.isfinite(b) and b > a >= 0):
                raise UserError(f"--window {a}:{b}: need 0 <= START < END (seconds)")
        if self.end is not None and not (math.isfinite(self.end) and self.end > 0):
            raise UserError(f"end {self.end}: must be > 0 seconds")


def parse_window(text: str | None) -> tuple[float, float] | None:
    """``"START:END"`` (seconds) -> (start, end); None stays None."""
    if text is None:
        return None
    a, sep, b = text.partition(":")
    try:
        if not sep:
            raise ValueError
        return float(a), float(b)
    except ValueError:
        raise UserError(f"--window {text!r}: expected START:END in seconds, e.g. 40:75") from None


@dataclass
class ReplayResult:
    """A replay's outcome: the runner's result plus the replay's own records."""

    run: Any
    leader_id: int | None
    trace: pd.DataFrame
    leader_distance: pd.DataFrame
    info: dict[str, Any]


def _leader_ahead(rec: Recorded, ai: int, tau: float, lane: int) -> int | None:
    """Recorded vehicle nearest ahead of vehicle index ``ai`` in its lane at ``tau``."""
    x0 = rec.state_at(ai, tau)[0]
    best, best_x = None, math.inf
    for i in range(rec.ids.size):
        a, b = rec.starts[i], rec.starts[i + 1]
        if i == ai or not (rec.t[a] <= tau <= rec.t[b - 1]):
            continue
        xi = rec.state_at(i, tau)[0]
        li = int(rec.lane_id[a + min(np.searchsorted(rec.t[a:b], tau), b - a - 1)])
        if li == lane and x0 < xi < best_x:
            best, best_x = int(rec.ids[i]), xi
    return best


def _pick_leader(rec: Recorded) -> int:
    if rec.ids.size == 1:
        return int(rec.ids[0])
    first = rec.t[rec.starts[:-1]]
    n = np.diff(rec.starts)
    at_start = first <= first.min() + 1e-6
    cand = np.flatnonzero(at_start)
    return int(rec.ids[cand[np.argmax(n[cand])]])


def _write_scenario(tmp: Path, end: float, ego: dict[str, str], params: dict[str, str]) -> Path:
    tmp.mkdir(parents=True, exist_ok=True)
    rou = tmp / "replay.rou.xml"
    attrs = " ".join(f"{k}={quoteattr(v)}" for k, v in ego.items())
    plines = "\n".join(
        f"        <param key={quoteattr(k)} value={quoteattr(v)}/>" for k, v in params.items()
    )
    rou.write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        "<!-- Generated by erpf-sumo replay: the ego only; recorded vehicles are added by the "
        "replay hook. -->\n<routes>\n"
        f'    <vType id="ego_t" vClass="passenger" length="{EGO_LENGTH}" width="{EGO_WIDTH}" '
        'minGap="0" maxSpeed="60" accel="5" decel="9" emergencyDecel="9" sigma="0" '
        'color="0,160,160"/>\n'
        f'    <route id="ego_r" edges="{MAIN_EDGE}"/>\n'
        f'    <vehicle id="ego" type="ego_t" route="ego_r" depart="0" {attrs} '
        'insertionChecks="none">\n'
        f"{plines}\n    </vehicle>\n</routes>\n"
    )
    cfg = tmp / "replay.sumocfg"
    cfg.write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n<configuration>\n    <input>\n'
        f"        <net-file value={quoteattr(str(i80_net()))}/>\n"
        '        <route-files value="replay.rou.xml"/>\n    </input>\n    <time>\n'
        f'        <begin value="0"/>\n        <end value="{end:.3f}"/>\n'
        '        <step-length value="0.1"/>\n    </time>\n    <processing>\n'
        '        <lateral-resolution value="0.25"/>\n'
        '        <collision.action value="warn"/>\n'
        '        <collision.mingap-factor value="0"/>\n    </processing>\n</configuration>\n'
    )
    return cfg


@dataclass
class ReplayPlan:
    """Where and how a replay starts, decided from the recording alone (no SUMO).

    Attributes
    ----------
    rec : Recorded
        The recorded vehicles from the replay's start (``tau = 0``).
    window : (float, float) [s]
        Seconds of the period replayed: ``window[0]`` is the recording's ``tau = 0``.
    anchor : int
        The leader the ego starts behind, or the vehicle it replaces.
    leader : int | None
        The vehicle the distance is logged to.
    lane : int
        The anchor's NGSIM lane at the start.
    ego_front, v0 : float [m], [m/s]
        The ego's front position and speed at ``TAU0``.
    v_ref : float [m/s]
    end : float [s]
        Run length.
    params : dict
        The ego's ``<param>`` values.
    """

    rec: Recorded
    window: tuple[float, float]
    anchor: int
    leader: int | None
    lane: int
    ego_front: float
    v0: float
    v_ref: float
    end: float
    params: dict[str, str]

    @property
    def anchor_index(self) -> int:
        return self.rec.index(self.anchor)


TAU0 = 0.1  # [s] the ego is in the simulation after the first SUMO step


START_CLEARANCE = 1.0  # [m] the ego starts at least this far from every recorded footprint
START_HORIZON = 2.0  # [s] ... and in its lane also this long after, at constant speeds
ENTRY_SEARCH = 100.0  # [m] a record starting further into the section resumes after a gap
_ENTRY_AFTER = 1.0  # [s] a record starting this long after the replay's start is an entry


def entry_front(rec: Recorded, skip: int | None = None) -> float:
    """[m] how far into the section recorded vehicles appear: the largest front position at
    which a mainline record starts, more than 1 s after the replay's start, within the first
    ``ENTRY_SEARCH`` m (vehicle index ``skip`` aside); 0 when none does.

    A recorded vehicle appears where the camera first saw it, with its whole footprint, and
    nothing of it is known before; an ego whose footprint lies there can be overlapped by a
    vehicle that was not there a step before, which no driver could avoid. The replay
    therefore starts the ego with its rear beyond this point."""
    first = rec.starts[:-1]
    enters = ((rec.t[first] > TAU0 + _ENTRY_AFTER) & (rec.lane_id[first] <= N_MAIN)
              & (rec.y[first] >= 0.0) & (rec.x[first] <= ENTRY_SEARCH))
    if skip is not None:
        enters[skip] = False
    return float(rec.x[first][enters].max()) if enters.any() else 0.0


def _footprints_at(rec: Recorded, tau: float, skip: int) -> tuple[FloatArray, ...]:
    """Footprints (centre x, y, heading, length, width) and speed along the road of every
    recorded vehicle present at ``tau`` or whose record starts within 1 s after it (at its
    first position), vehicle index ``skip`` aside."""
    first, last = rec.t[rec.starts[:-1]], rec.t[rec.starts[1:] - 1]
    near = np.flatnonzero((first <= tau + _ENTRY_AFTER) & (last >= tau))
    near = near[near != skip]
    pos = [rec.state_at(int(j), max(tau, float(first[j]))) for j in near]
    x, y, vx, vy = (np.array([p[k] for p in pos], dtype=float).reshape(-1) for k in range(4))
    h = np.where(np.hypot(vx, vy) < _SLOW, 0.0, np.arctan2(vy, vx))
    length, width = rec.length[near], rec.width[near]
    return x - 0.5 * length * np.cos(h), y - 0.5 * length * np.sin(h), h, length, width, vx


def _start_front(rec: Recorded, i: int, tau: float, replace: bool, gap: float,
                 entry: float) -> float | None:
    """The ego's front position [m] at ``tau`` for vehicle index ``i`` (behind it, or in its
    place), or None where the ego does not fit there (:func:`_fit_at`)."""
    return _fit_at(rec, i, tau, replace, gap, entry)[0]


def _fit_at(rec: Recorded, i: int, tau: float, replace: bool, gap: float,
            entry: float) -> tuple[float | None, str]:
    """(the ego's front position [m] at ``tau`` for vehicle index ``i``, behind it or in its
    place, "") where the ego fits there, else (None, why it does not).

    Behind a leader the ego keeps ``gap`` m to the vehicle directly ahead of it in the
    leader's lane (the leader, or the last recorded vehicle between). It fits when the
    vehicle is on the mainline, the ego's rear is beyond the section's entry (``entry``,
    :func:`entry_front`) and its footprint, at the lane centre, keeps ``START_CLEARANCE``
    to every recorded one, also after ``START_HORIZON`` s for the vehicles ahead and
    behind it in its lane (the ego at its starting speed, the vehicle's, constant):
    a recorded follower closing in from a short gap would run into it."""
    x, y, vx_i, vy_i = rec.state_at(i, tau)
    sl = slice(rec.starts[i], rec.starts[i + 1])
    lane = int(rec.lane_id[sl][min(np.searchsorted(rec.t[sl], tau - 1e-9),
                                   sl.stop - sl.start - 1)])
    if lane > N_MAIN or y < 0.0:
        return None, f"the vehicle is on the on-ramp (NGSIM lane {lane})"
    y_c = (N_MAIN - lane + 0.5) * LANE_WIDTH
    cx, cy, h, length, width, vx = _footprints_at(rec, tau, i)
    lane_mates = np.abs(cy - y_c) < 0.5 * (EGO_WIDTH + width)  # in the ego's lane
    front = x
    if not replace:
        # walking back from the leader's rear: the first space in its lane that holds the
        # ego with START_CLEARANCE to both ends; the ego keeps `gap` to the vehicle ahead
        # of it, or sits in the middle of a shorter space
        in_lane = lane_mates & (cx < x)
        fronts = np.sort(cx[in_lane] + 0.5 * length[in_lane])[::-1]
        rears = dict(zip(cx[in_lane] + 0.5 * length[in_lane], cx[in_lane] - 0.5 * length[in_lane],
                         strict=True))
        ahead_rear = x - float(rec.length[i])
        for f in (*fronts, -np.inf):
            space = ahead_rear - f
            if space >= EGO_LENGTH + 2.0 * START_CLEARANCE:
                front = ahead_rear - min(gap, 0.5 * (space - EGO_LENGTH))
                break
            ahead_rear = min(ahead_rear, rears[f]) if np.isfinite(f) else ahead_rear
    rear = front - EGO_LENGTH
    if rear < max(entry, 0.0):
        where = (f"where recorded vehicles enter the section ({entry:.1f} m)" if entry > 0.0
                 else "the section's start (0 m)")
        return None, f"its rear would be at {rear:.1f} m, before {where}"
    if cx.size:
        ego = (front - 0.5 * EGO_LENGTH, y_c, 0.0, EGO_LENGTH, EGO_WIDTH)
        clr = geometry.clearance(ego, cx, cy, h, length, width)
        if float(clr.min()) < START_CLEARANCE:
            return None, (f"it would be {float(clr.min()):.2f} m from a recorded vehicle "
                          f"(at least {START_CLEARANCE:g} m needed)")
        v0 = math.hypot(vx_i, vy_i)
        dx = cx - (front - 0.5 * EGO_LENGTH)
        bumper = np.abs(dx) - 0.5 * (EGO_LENGTH + length)  # bumper-to-bumper gaps
        closing = np.where(dx >= 0.0, v0 - vx, vx - v0)
        if np.any(lane_mates & (bumper - np.maximum(closing, 0.0) * START_HORIZON
                                < START_CLEARANCE)):
            return None, (f"a recorded vehicle in its lane would close to within "
                          f"{START_CLEARANCE:g} m of it within {START_HORIZON:g} s")
    return float(front), ""


def _first_fit(rec: Recorded, i: int, replace: bool, gap: float
               ) -> tuple[float, float] | None:
    """First recorded time [s] of vehicle index ``i`` at which the ego fits behind it (or
    in its place), :func:`_start_front`, and the ego's front position [m] there; None if
    never."""
    entry = entry_front(rec, skip=i if replace else None)
    sl = slice(rec.starts[i], rec.starts[i + 1])
    front = rec.x[sl] if replace else rec.x[sl] - float(rec.length[i]) - gap
    cheap = (rec.lane_id[sl] <= N_MAIN) & (rec.y[sl] >= 0.0) & \
        (front - EGO_LENGTH >= max(entry, 0.0)) & (front >= EGO_LENGTH)
    for tau in rec.t[sl][cheap]:
        front = _start_front(rec, i, float(tau), replace, gap, entry)
        if front is not None:
            return float(tau), front
    return None


def plan_replay(cfg: ReplayConfig) -> ReplayPlan:
    """Decide the replay's start, the ego's initial state, v_ref and the run length.

    With ``cfg.fits_start`` (the default without a window), the replay starts at the first
    recorded moment at or after the window start at which the anchor is on the mainline and
    the ego fits behind it (or, with ``replace``, in its place).

    Raises
    ------
    UserError
        Bad dataset, window, leader, side; an ego that never fits.
    """
    from ngsim_import.dataset import open_dataset, resolve_period

    rec = load_recorded(cfg.data, cfg.period, cfg.window, cfg.raw_positions)
    info = open_dataset(cfg.data)
    per = resolve_period(info, cfg.period)
    span = float(info.periods[per]["t_end"] - info.periods[per]["t_start"])
    window = cfg.window if cfg.window is not None else (0.0, span)
    replace = cfg.replace is not None
    # The anchor is the vehicle the ego starts from: behind the leader, or in its place.
    anchor = (
        cfg.replace
        if replace
        else (cfg.leader if cfg.leader is not None else _pick_leader(rec))
    )
    ai = rec.index(anchor)
    fit = _first_fit(rec, ai, replace, cfg.gap) if cfg.fits_start else None
    if cfg.fits_start:
        if fit is None:
            where = "in its place" if replace else f"{cfg.gap:g} m behind it"
            raise UserError(
                f"the ego never fits {where} while vehicle {anchor} is on the mainline in "
                f"the window (its front reaches {rec.x[rec.starts[ai + 1] - 1]:.1f} m of the "
                "section); pick another vehicle" + ("" if replace else " or reduce --gap")
            )
        shift = max(fit[0] - TAU0, 0.0)
        if shift > 1e-9:
            window = (window[0] + shift, window[1])
            if window[1] - window[0] <= TAU0:
                raise UserError(f"the ego fits near vehicle {anchor} only at the end of the "
                                "window; choose a longer window")
            rec = load_recorded(cfg.data, cfg.period, window, cfg.raw_positions)
            ai = rec.index(anchor)
    t_first, t_last = rec.span(ai)
    if t_last - t_first < 1.0:
        raise UserError(f"vehicle {anchor} is in the window for {t_last - t_first:.1f} s only")
    if t_first > TAU0 + 1e-6:
        w0 = window[0] + t_first
        raise UserError(
            f"vehicle {anchor} enters the window {t_first:.1f} s after its start; start the "
            f"window when it is there (--window {w0:.1f}:...), or leave out --window"
        )
    x, y, vx, vy = rec.state_at(ai, TAU0)
    sl = slice(rec.starts[ai], rec.starts[ai + 1])
    lane = int(rec.lane_id[sl][min(np.searchsorted(rec.t[sl], TAU0), sl.stop - sl.start - 1)])
    if lane > N_MAIN or y < 0:
        raise UserError(
            f"vehicle {anchor} is on the on-ramp at the window start; pick a later window "
            "or leave out --window"
        )
    home = N_MAIN - lane  # SUMO lane index (0 = rightmost = NGSIM lane 6)
    v0 = float(max(np.hypot(vx, vy), 0.0))
    v_mean = float(np.mean(np.hypot(rec.vx[sl], rec.vy[sl])))
    # where the search found room (the reloaded window lacks the samples before its start)
    spot, why = (fit[1], "") if fit is not None else _fit_at(
        rec, ai, TAU0, replace, cfg.gap, entry_front(rec, skip=ai if replace else None))
    if replace:
        leader = cfg.leader if cfg.leader is not None else _leader_ahead(rec, ai, TAU0, lane)
        if leader is not None:
            rec.index(leader)
        v_ref = cfg.v_ref if cfg.v_ref is not None else max(v_mean, 1.0)
    else:
        leader = anchor
        v_ref = cfg.v_ref if cfg.v_ref is not None else max(1.5 * v_mean, v_mean + 3.0)
    if spot is None:
        where = "in the place of" if replace else "behind"
        gap = "" if replace else f" with --gap {cfg.gap:g}"
        raise UserError(
            f"the ego does not fit {where} vehicle {anchor} at the window start{gap}: {why}; "
            "start the window later, or leave out --window (the replay then starts when the "
            "ego fits)" + ("" if replace else ", or reduce --gap")
        )
    ego_front = spot
    params: dict[str, str] = {
        "v_ref": f"{v_ref:.4f}",
        "home_lane": str(home),
        "x_origin": "0",
        "control_period": "0.1",
        "sensing_radius": f"{SENSING_RADIUS:g}",
    }
    if cfg.side == "auto":
        params["lane_policy"] = "overtake"
    else:
        target = home + 1 if cfg.side == "left" else home - 1
        if not 0 <= target < N_MAIN:
            raise UserError(
                f"--side {cfg.side}: vehicle {anchor} is in NGSIM lane {lane}, which has no "
                f"lane to its {cfg.side}"
            )
        params["lane_policy"] = "fixed"
        params["target_lane"] = str(target)
    window_len = float(rec.t[sl][-1])  # the anchor's record ends (it leaves the section)
    # Risk-aware controllers may pass the leader above v_ref: allow 30 % over it.
    cap = (SECTION_LENGTH - _END_MARGIN - ego_front) / max(1.3 * v_ref, v0, 1e-3)
    end = min(window_len, cap) if cfg.end is None else cfg.end
    end = math.floor(end * 10 + 1e-9) / 10
    if end < 1.0:
        raise UserError(f"the replay would last {end:.1f} s only; choose a longer window")
    return ReplayPlan(rec, (float(window[0]), float(window[1])), int(anchor), leader, lane,
                      ego_front, v0, v_ref, end, params)


def run_replay(cfg: ReplayConfig, progress: bool = False) -> ReplayResult:
    """Replay a window with a controlled ego behind a recorded leader (or in a recorded
    vehicle's place); see :func:`plan_replay` for where it starts.

    Raises
    ------
    UserError
        Bad dataset, window, leader, side or parameters.
    erpf_sumo.sim.runner.SimulationError
        The run failed after it started (``.partial`` holds the logs).
    """
    from erpf_sumo.sim.runner import RunConfig, run_scenario

    if not i80_net().is_file():
        raise UserError(f"{i80_net()} is missing; build it with `make nets`")
    plan = plan_replay(cfg)
    rec, leader, end = plan.rec, plan.leader, plan.end
    ego_attrs = {
        "departPos": f"{plan.ego_front:.4f}",
        "departLane": str(N_MAIN - plan.lane),
        "departSpeed": f"{plan.v0:.4f}",
    }
    scen_cfg = _write_scenario(cfg.out / "tmp", end, ego_attrs, plan.params)
    driven = (
        {int(v) for v in rec.ids if int(v) not in (leader, cfg.replace)}
        if cfg.sumo_traffic
        else set()
    )
    hook = RecordedTraffic(
        rec, driven=driven, exclude={cfg.replace} if cfg.replace is not None else None,
        handover=cfg.handover,
    )
    run_cfg = RunConfig(
        config=scen_cfg,
        controller=cfg.controller,
        seed=cfg.seed,
        end=end,
        overrides=cfg.overrides,
        sumo_args=cfg.sumo_args,
    )
    result = run_scenario(run_cfg, hooks=[hook], progress=progress)
    lid = sumo_id(leader) if leader is not None else ""
    nb = result.neighbours
    dist = (
        nb[nb["id"] == lid][["t", "distance_m", "clearance_m", "x", "y"]].reset_index(drop=True)
        if len(nb) and leader is not None
        else pd.DataFrame(columns=["t", "distance_m", "clearance_m", "x", "y"])
    )
    trace = hook.trace
    info = {
        "data": str(cfg.data),
        "window_start_epoch_s": rec.t0,
        "window": list(plan.window),
        "window_start_s": plan.window[0],
        "window_end_s": plan.window[1],
        "leader_id": leader,
        "leader_sumo_id": lid,
        "replaced_id": cfg.replace,
        "leader_lane_id": plan.lane,
        "side": cfg.side,
        "v_ref_mps": plan.v_ref,
        "end_s": end,
        "recorded_vehicles": int(rec.ids.size),
        "sumo_driven": sorted(driven),
        "handed_over": hook.handed_over,
        "skipped_vehicles": hook.skipped,
        "lost_vehicles": hook.lost,
        "replay_position_error_max_m": float(trace.error_m.max()) if len(trace) else 0.0,
        "leader_min_distance_m": float(dist.distance_m.min()) if len(dist) else None,
        "leader_min_clearance_m": float(dist.clearance_m.min()) if len(dist) else None,
        "config": {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(cfg).items()},
    }
    result.summary.update(
        {
            k: info[k]
            for k in (
                "leader_id",
                "replaced_id",
                "side",
                "window_start_s",
                "window_end_s",
                "replay_position_error_max_m",
                "leader_min_distance_m",
                "leader_min_clearance_m",
            )
        }
    )
    result.summary["handed_over"] = len(hook.handed_over)
    return ReplayResult(result, leader, trace, dist, info)


def write_replay(res: ReplayResult, out: Path) -> None:
    """The runner's outputs plus ``replay_trace.parquet`` and ``replay.json``, all moved into
    ``out`` only once every file is written (:func:`erpf_sumo.outputs.atomic_dir`)."""
    from erpf_sumo.outputs import atomic_dir
    from erpf_sumo.sim.runner import write_outputs

    with atomic_dir(out) as tmp:
        write_outputs(res.run, tmp)
        res.trace.to_parquet(tmp / "replay_trace.parquet", index=False)
        (tmp / "replay.json").write_text(json.dumps(res.info, indent=2, default=str) + "\n")
