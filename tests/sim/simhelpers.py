"""Test helpers: throw-away networks and scenarios built with netconvert in a tmp folder."""

from __future__ import annotations

import math
from pathlib import Path

from erpf_sumo.scenarios.build_nets import build_all

VTYPES = """
    <vType id="ego_t" length="5.0" width="2.0" minGap="0" maxSpeed="60" sigma="0"/>
    <vType id="hdv_t" length="5.0" width="2.0" minGap="2.5" maxSpeed="60" sigma="0"
           speedDev="0" laneChangeModel="SL2015"/>
    <vType id="hdv_sigma" length="5.0" width="2.0" minGap="2.5" maxSpeed="60" sigma="0.5"
           speedDev="0" laneChangeModel="SL2015"/>
"""


def make_net(folder: Path, name: str, lanes: int, width: float, x0: float = 0.0,
             y0: float = 0.0, angle_deg: float = 0.0, length: float = 3000.0,
             edge: str = "hw") -> Path:
    """A straight one-edge highway from (x0, y0) heading angle_deg (CCW from +x)."""
    src = folder / "src"
    src.mkdir(parents=True, exist_ok=True)
    a = math.radians(angle_deg)
    x1, y1 = x0 + length * math.cos(a), y0 + length * math.sin(a)
    (src / f"{name}.nod.xml").write_text(
        f'<nodes><node id="a" x="{x0}" y="{y0}"/><node id="b" x="{x1}" y="{y1}"/></nodes>\n')
    (src / f"{name}.edg.xml").write_text(
        f'<edges><edge id="{edge}" from="a" to="b" numLanes="{lanes}" speed="50" '
        f'width="{width}"/></edges>\n')
    (src / f"{name}.netccfg").write_text(f"""<configuration>
  <input><node-files value="{name}.nod.xml"/><edge-files value="{name}.edg.xml"/></input>
  <output><output-file value="../{name}.net.xml"/></output>
  <processing><offset.disable-normalization value="true"/></processing>
</configuration>
""")
    build_all(src)
    return folder / f"{name}.net.xml"


def make_scenario(folder: Path, name: str, net: Path, vehicles: str, end: float = 5.0,
                  step: float = 0.1) -> Path:
    """A .sumocfg + route file; ``vehicles`` is the XML of the <vehicle> elements."""
    route = folder / f"{name}.rou.xml"
    route.write_text(f'<routes>{VTYPES}    <route id="r" edges="hw"/>\n{vehicles}\n</routes>\n')
    cfg = folder / f"{name}.sumocfg"
    cfg.write_text(f"""<configuration>
  <input><net-file value="{net.name}"/><route-files value="{route.name}"/></input>
  <time><begin value="0"/><end value="{end}"/><step-length value="{step}"/></time>
</configuration>
""")
    return cfg


def ego_xml(pos: float, lane: int, speed: float, params: dict[str, object] | None = None,
            vid: str = "ego", checks: bool = False) -> str:
    ps = "".join(f'<param key="{k}" value="{v}"/>' for k, v in (params or {}).items())
    ins = "" if checks else ' insertionChecks="none"'
    return (f'    <vehicle id="{vid}" type="ego_t" route="r" depart="0" departPos="{pos}" '
            f'departLane="{lane}" departSpeed="{speed}"{ins}>{ps}</vehicle>')


def hdv_xml(vid: str, pos: float, lane: int, speed: float, vtype: str = "hdv_t") -> str:
    return (f'    <vehicle id="{vid}" type="{vtype}" route="r" depart="0" departPos="{pos}" '
            f'departLane="{lane}" departSpeed="{speed}" speedFactor="{speed / 50}" '
            'insertionChecks="none"/>')
