"""The bundled scenario library and how scenario names resolve to ``.sumocfg`` files.

Networks (``sumo_nets/*.net.xml``) are built by netconvert from the plain node/edge files
in ``sumo_nets/src/`` (``make nets``); scenarios are ``sumo_nets/NAME.sumocfg`` with their
vehicles and ego ``<param>`` settings in ``routes/NAME.rou.xml``. An installed package
carries them as ``erpf_sumo/_bundled/sumo_nets`` and ``erpf_sumo/_bundled/routes`` (copied
there by the build, ``setup.py``); a checkout uses its own.
"""

from __future__ import annotations

from pathlib import Path

from erpf_sumo.errors import UserError

PAPER_SCENARIOS: tuple[str, ...] = (
    "lane_change",
    "overtake",
    "benchmark_overtake",
    "uncertain_hdvs",
    "highway3",
)
"""The paper's scenarios, in the paper's order; ``highway3`` is the default for ``make run``."""

ROAD_SCENARIOS: tuple[str, ...] = ("curve", "merge", "lane_drop")
"""Scenarios on real-road networks: a curve, an on-ramp merge, a lane drop."""

STRESS_SCENARIOS: tuple[str, ...] = ("stress_wall", "stress_brake", "stress_queue",
                                      "stress_cutin", "stress_stopped")
"""Emergencies, each avoidable by braking: stopped cars across all lanes, a leader braking
at 8 m/s^2 between cars, the tail of a slow queue, a cut-in at a short gap, a stopped car
in the ego's lane."""

SCENARIO_GROUPS: dict[str, tuple[str, ...]] = {"paper": PAPER_SCENARIOS, "roads": ROAD_SCENARIOS,
                                               "stress": STRESS_SCENARIOS}
"""Names that stand for a set of bundled scenarios (``sweep --scenarios roads``)."""

DEFAULT_SCENARIO = "highway3"

EGO_LENGTH = 5.0
"""[m] the ego's length in every bundled scenario (its vType in ``routes/*.rou.xml``);
what a figure assumes for a run whose logs do not carry the ego's size."""
EGO_WIDTH = 2.0
"""[m] the ego's width in every bundled scenario."""

REPLAY_NETS: tuple[str, ...] = ("i80",)
"""Bundled networks without a ``.sumocfg``: their traffic is an NGSIM recording
(``erpf-sumo replay``), so they are no ``erpf-sumo run`` scenario."""


_PACKAGE = Path(__file__).resolve().parents[1]


def data_root() -> Path:
    """The folder holding ``sumo_nets/`` and ``routes/``: the checkout this package is in,
    else the installed package's ``_bundled/``."""
    checkout = _PACKAGE.parent
    if (checkout / "sumo_nets").is_dir() and (checkout / "routes").is_dir():
        return checkout
    return _PACKAGE / "_bundled"


def nets_dir() -> Path:
    """The bundled networks and scenarios (``sumo_nets/``)."""
    return data_root() / "sumo_nets"


def bundled() -> list[str]:
    """Names of every bundled scenario (``sumo_nets/*.sumocfg``), sorted."""
    return sorted(p.stem for p in nets_dir().glob("*.sumocfg"))


def resolve_config(name_or_path: str | Path) -> Path:
    """Resolve a scenario argument to a ``.sumocfg`` path.

    An existing path is returned as is; ``nets/NAME.sumocfg``, ``NAME.sumocfg`` and
    ``NAME`` resolve to the bundled ``sumo_nets/NAME.sumocfg``.

    Raises
    ------
    UserError
        Nothing found; the message names every place tried and the bundled scenarios.
    """
    arg = Path(name_or_path)
    tried = [arg]
    if arg.is_file():
        return arg
    name = arg.name[: -len(".sumocfg")] if arg.name.endswith(".sumocfg") else arg.name
    if len(arg.parts) == 1 or (len(arg.parts) == 2 and arg.parts[0] in ("nets", "sumo_nets")):
        cand = nets_dir() / f"{name}.sumocfg"
        tried.append(cand)
        if cand.is_file():
            return cand
        if name in REPLAY_NETS and (nets_dir() / f"{name}.net.xml").is_file():
            raise UserError(
                f"{name!r} is the NGSIM network sumo_nets/{name}.net.xml, driven by recorded "
                f"traffic: replay it with `erpf-sumo replay DATASET --leader ID` (see "
                f"`erpf-sumo replay --help`); `erpf-sumo run` takes one of: {', '.join(bundled())}"
            )
    raise UserError(
        f"scenario {str(name_or_path)!r} not found (tried {', '.join(map(str, tried))}); "
        f"give a .sumocfg path or one of the bundled scenarios: {', '.join(bundled())}"
    )
