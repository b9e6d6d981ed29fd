"""Scenario parameters: the settings that travel with a scenario as ``<param>`` on the ego.

In a route file::

    <vehicle id="ego" ...>
        <param key="v_ref" value="30"/>
        <param key="lane_policy" value="fixed"/>
        <param key="target_lane" value="1"/>
    </vehicle>

``erpf-sumo run --set KEY=VALUE`` overrides any of them by name.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from erpf_sumo.checks import finite, non_negative, positive
from erpf_sumo.control.params import CLEARANCE_GOAL

LANE_POLICIES = ("keep", "fixed", "overtake")
HDV_MODELS = ("sumo", "constant")
JITTER_DISTS = ("uniform", "normal")


def _label(name: str) -> str:
    return f"scenario parameter {name!r}"


@dataclass(frozen=True)
class ScenarioParams:
    """Typed, validated scenario settings (all may be set by ``<param>`` or ``--set``)."""

    v_ref: float = float("nan")
    """[m/s] Reference speed of the ego. NaN: the speed limit where the ego starts times its
    vType's speedFactor. The ego keeps to each lane's limit unless v_ref is set above it
    (then the limits are scaled by v_ref / the limit where it starts)."""
    home_lane: int = -1
    """SUMO lane index (0 = rightmost) on the first edge of the ego's route of the lane it
    keeps and returns to (followed along the route as lanes are added or renumbered).
    -1: its departLane."""
    lane_policy: str = "overtake"
    """'keep' (stay in the home lane), 'fixed' (go to ``target_lane`` and stay), or
    'overtake' (leave the home lane for a free adjacent lane when a slower leader blocks,
    return when past it by ``return_gap``)."""
    target_lane: int = -1
    """SUMO lane index on the first edge of the ego's route for lane_policy 'fixed'."""
    return_gap: float = 10.0
    """[m] Bumper-to-bumper gap ahead of the overtaken vehicle before returning home."""
    block_headway: float = 3.0
    """[s] A slower leader blocks when its bumper gap is below max(v_ego, v_ref, 1 m/s) x
    this headway."""
    block_speed_margin: float = 1.0
    """[m/s] A leader blocks only if it is slower than v_ref by more than this."""
    free_gap_front: float = 15.0
    """[m] A target lane is free if no vehicle's bumper gap ahead of the ego is below this."""
    free_gap_rear: float = 10.0
    """[m] ... nor behind it below this (plus headway x closing speed of a faster follower)."""
    lane_end_time: float = 8.0
    """[s] A lane that ends ahead (a lane drop, the end of an acceleration lane, a lane the
    route leaves) is left for the nearest lane that continues once its end is within
    max(lane_end_distance, v_ego x this)."""
    lane_end_distance: float = 80.0
    """[m] ... and at the latest at this distance before its end."""
    control_period: float = 0.1
    """[s] Controller period; a whole multiple of the SUMO step length."""
    sensing_radius: float = 100.0
    """[m] Radius of the context subscription around the ego (the vehicles it senses)."""
    hdv_model: str = "sumo"
    """'sumo': HDVs use SUMO's car-following and sublane lane changing and react to the ego;
    'constant': as in the paper's MATLAB study, HDVs keep their speed and lane, blind to
    everyone (they may drive through each other)."""
    hdv_accel_rate: float = 0.0
    """[1/s] Rate of random acceleration episodes per HDV (Poisson); 0 switches them off."""
    hdv_accel_max: float = 2.0
    """[m/s^2] Episode acceleration drawn uniformly from [-max, +max]."""
    hdv_accel_duration: float = 1.0
    """[s] Duration of one random acceleration episode."""
    init_pos_jitter: float = 0.0
    """[m] Bound of the random offset added to each HDV's initial longitudinal position
    (seeds > 0 only; seed 0 is the nominal layout). Vehicles keep their order on each lane
    and at least ``init_min_gap`` between bumpers; the ego is never moved. 0: off."""
    init_speed_jitter: float = 0.0
    """[m/s] Bound of the random offset added to each HDV's initial and desired speed (the
    same offset to both; seeds > 0 only). 0: off."""
    init_jitter_dist: str = "uniform"
    """'uniform' on [-jitter, +jitter], or 'normal' with std jitter/2 truncated at +-jitter."""
    init_min_gap: float = 2.5
    """[m] Smallest bumper-to-bumper gap between consecutive vehicles of a lane after the
    position jitter (or the nominal gap, where that is smaller)."""
    hdv_sigma: float = float("nan")
    """Krauss driver imperfection written into every HDV vType of the route files, in
    [0, 1]; NaN keeps the vTypes' own sigma."""
    clearance_threshold: float = CLEARANCE_GOAL
    """[m] Metric: time with footprint clearance below this is reported."""
    ttc_threshold: float = 1.5
    """[s] Metric: time with TTC below this is reported."""
    lane_tolerance: float = 0.25
    """[m] Metric: a lane change is complete once |y - target centre| is below this."""
    x_origin: float = 0.0
    """[m] Distance along the ego's route (from the start of its first edge) of road-frame
    x = 0 (so that vehicles behind the ego have x > 0 when that is convenient)."""
    lateral_resolution: float = 0.25
    """[m] SUMO sublane resolution (``--lateral-resolution``)."""

    def __post_init__(self) -> None:
        if not (math.isnan(self.v_ref) or (math.isfinite(self.v_ref) and self.v_ref >= 0)):
            raise ValueError(f"scenario parameter 'v_ref' must be >= 0, got {self.v_ref!r}")
        positive(self, "control_period", "sensing_radius", "hdv_accel_duration",
                 "lane_end_time", "lane_end_distance",
                 "ttc_threshold", "lane_tolerance", "lateral_resolution", "block_headway",
                 label=_label)
        non_negative(self, "return_gap", "block_speed_margin", "free_gap_front",
                     "free_gap_rear", "hdv_accel_rate", "hdv_accel_max", "clearance_threshold",
                     "init_pos_jitter", "init_speed_jitter", "init_min_gap", label=_label)
        finite(self, "x_origin", label=_label)
        if self.lane_policy not in LANE_POLICIES:
            raise ValueError(
                f"scenario parameter 'lane_policy' must be one of {', '.join(LANE_POLICIES)}, "
                f"got {self.lane_policy!r}"
            )
        if self.hdv_model not in HDV_MODELS:
            raise ValueError(
                f"scenario parameter 'hdv_model' must be one of {', '.join(HDV_MODELS)}, "
                f"got {self.hdv_model!r}"
            )
        if self.init_jitter_dist not in JITTER_DISTS:
            raise ValueError(
                f"scenario parameter 'init_jitter_dist' must be one of {', '.join(JITTER_DISTS)},"
                f" got {self.init_jitter_dist!r}"
            )
        if not (math.isnan(self.hdv_sigma) or 0.0 <= self.hdv_sigma <= 1.0):
            raise ValueError(f"scenario parameter 'hdv_sigma' must be in [0, 1] (or nan to keep "
                             f"the vTypes' sigma), got {self.hdv_sigma!r}")
        if self.lane_policy == "fixed" and self.target_lane < 0:
            raise ValueError("lane_policy 'fixed' needs scenario parameter 'target_lane' >= 0")
        if self.home_lane < -1:
            raise ValueError(f"scenario parameter 'home_lane' must be >= 0, got {self.home_lane}")

    @property
    def randomises_layout(self) -> bool:
        """Whether seeds > 0 perturb the initial HDV positions or speeds."""
        return self.init_pos_jitter > 0 or self.init_speed_jitter > 0

    @staticmethod
    def names() -> list[str]:
        """Every parameter name, in declaration order."""
        return [f.name for f in fields(ScenarioParams)]

    def with_values(self, values: Mapping[str, Any], source: str = "--set") -> ScenarioParams:
        """A copy with ``values`` (strings or typed) applied.

        Raises
        ------
        ValueError
            Unknown name (the message lists the valid ones), unparsable or invalid value;
            the message names ``source``.
        """
        kinds = {f.name: f.type for f in fields(ScenarioParams)}
        parsed: dict[str, Any] = {}
        for key, raw in values.items():
            if key not in kinds:
                raise ValueError(
                    f"{source}: unknown scenario parameter {key!r}; valid: {', '.join(kinds)}"
                )
            parsed[key] = _parse(key, kinds[key], raw, source)
        try:
            return dataclasses.replace(self, **parsed)
        except ValueError as exc:
            raise ValueError(f"{source}: {exc}") from None


def param_docs() -> dict[str, tuple[Any, str]]:
    """Each parameter's default and the first sentence of its docstring (for --list-params)."""
    import ast
    import inspect

    tree = ast.parse(inspect.getsource(ScenarioParams))
    body = tree.body[0].body  # type: ignore[attr-defined]
    docs: dict[str, str] = {}
    for node, nxt in zip(body, body[1:], strict=False):
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and \
                isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant):
            docs[node.target.id] = " ".join(str(nxt.value.value).split())
    default = ScenarioParams()
    return {f.name: (getattr(default, f.name), docs.get(f.name, "")) for f in fields(default)}


def _parse(key: str, kind: Any, raw: Any, source: str) -> Any:
    kind = kind if isinstance(kind, str) else kind.__name__
    try:
        if kind == "float":
            return float(raw)
        if kind == "int":
            if isinstance(raw, str):
                return int(raw.strip())
            if isinstance(raw, float) and not raw.is_integer():
                raise ValueError
            return int(raw)
        return str(raw)
    except (TypeError, ValueError):
        raise ValueError(f"{source}: scenario parameter {key!r} needs a {kind}, got {raw!r}") \
            from None
