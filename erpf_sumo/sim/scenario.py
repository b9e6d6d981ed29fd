"""Reading a scenario from its files: the .sumocfg, its route files and the ego's <param>s.

This is plain XML reading done before SUMO starts, so that a missing file, malformed XML
or a missing ego gets a message naming the file and line instead of a SUMO traceback.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from erpf_sumo.errors import UserError

# Generic vehicle <param> keys that SUMO itself interprets (devices such as SSM, model
# parameters): left to SUMO, never treated as scenario or controller parameters.
SUMO_PARAM_PREFIXES = ("device.", "has.", "junctionModel.", "carFollowModel.",
                       "laneChangeModel.", "lc")


@dataclass(frozen=True)
class ScenarioFiles:
    """What the runner needs to know about a scenario before starting SUMO.

    Attributes
    ----------
    config : Path
        The .sumocfg.
    net_file : Path | None
    route_files : tuple[Path, ...]
    end : float | None [s]
        ``<time><end>`` of the config.
    step_length : float | None [s]
        ``<time><step-length>`` of the config (SUMO's default is 1 s).
    ego_id : str
    ego_depart : float [s]
    ego_params : dict[str, str]
        The ego's ``<param key value>`` entries.
    ego_attrs : dict[str, str]
        The ego's XML attributes (departPos, departSpeed, departLane, ...).
    vehicle_ids : tuple[str, ...]
        Every ``<vehicle>`` id in the route files.
    ego_file : Path | None
        The route file that defines the ego.
    """

    config: Path
    net_file: Path | None
    route_files: tuple[Path, ...]
    end: float | None
    step_length: float | None
    ego_id: str
    ego_depart: float
    ego_params: dict[str, str] = field(default_factory=dict)
    ego_attrs: dict[str, str] = field(default_factory=dict)
    vehicle_ids: tuple[str, ...] = ()
    ego_file: Path | None = None


def _parse_xml(path: Path, what: str) -> ET.Element:
    if not path.is_file():
        raise UserError(f"{what} {str(path)!r} not found")
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as exc:
        line, col = exc.position
        # The expat message repeats the position ("...: line 3, column 4"): drop that part.
        what = str(exc).rsplit(": line ", 1)[0]
        raise UserError(f"{path}: malformed XML at line {line}, column {col + 1}: {what}") \
            from None


def _value(root: ET.Element, tag: str) -> str | None:
    el = root.find(f".//{tag}")
    return None if el is None else el.get("value")


def _float(path: Path, tag: str, raw: str | None) -> float | None:
    if raw is None:
        return None
    try:
        val = float(raw)
    except ValueError:
        raise UserError(f"{path}: <{tag} value={raw!r}> is not a number") from None
    if not math.isfinite(val):
        raise UserError(f"{path}: <{tag} value={raw!r}> is not finite")
    return val


def read_scenario(config: Path, ego_id: str = "ego") -> ScenarioFiles:
    """Parse ``config`` and its route files and find the ego.

    Raises
    ------
    UserError
        Missing file, malformed XML (file, line and column), no route files, no vehicle
        named ``ego_id`` (the message lists the vehicles found), non-numeric depart.
    """
    config = Path(config)
    root = _parse_xml(config, "SUMO config")
    if root.tag != "configuration":
        raise UserError(f"{config}: not a SUMO config (root element <{root.tag}>, "
                        "expected <configuration>)")
    base = config.parent
    net = _value(root, "net-file")
    routes = _value(root, "route-files")
    if not routes:
        raise UserError(f"{config}: no <route-files>; the ego {ego_id!r} must be defined in one")
    route_files = tuple(base / r.strip() for r in routes.split(",") if r.strip())
    net_file = base / net if net else None
    if net_file is not None and not net_file.is_file():
        raise UserError(f"{config}: net-file {str(net_file)!r} not found")
    end = _float(config, "end", _value(root, "end"))
    step = _float(config, "step-length", _value(root, "step-length"))

    ego = None
    ids: list[str] = []
    for rf in route_files:
        rroot = _parse_xml(rf, f"route file (from {config})")
        for veh in rroot.iter("vehicle"):
            vid = veh.get("id", "")
            ids.append(vid)
            if vid == ego_id:
                ego = (rf, veh)
    if ego is None:
        listed = ", ".join(ids[:20]) or "none"
        raise UserError(
            f"no vehicle {ego_id!r} in {', '.join(str(r) for r in route_files)} "
            f"(vehicles found: {listed}); name the ego with --ego ID"
        )
    rf, veh = ego
    depart_raw = veh.get("depart", "0")
    try:
        depart = float(depart_raw)
    except ValueError:
        raise UserError(f"{rf}: ego {ego_id!r} needs a numeric depart time, got "
                        f"{depart_raw!r}") from None
    params: dict[str, str] = {}
    for p in veh.findall("param"):
        key, val = p.get("key"), p.get("value")
        if key is None or val is None:
            raise UserError(f"{rf}: ego {ego_id!r} has a <param> without key or value")
        if not key.startswith(SUMO_PARAM_PREFIXES):  # SUMO's own params are SUMO's business
            params[key] = val
    return ScenarioFiles(config, net_file, route_files, end, step, ego_id, depart, params,
                         dict(veh.attrib), tuple(ids), rf)
