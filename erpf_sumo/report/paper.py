"""The paper's reported numbers, kept as data in ``erpf_sumo/data/paper_results.json``."""

from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources
from typing import Any

# Metric keys a controller entry may carry, with how they read in a table.
_LABELS = {
    "mean_speed_mps": "speed ≈{:g} m/s",
    "collisions": "collisions {:g}",
    "collisions_mean": "collisions {:g}/run",
    "min_clearance_m": "min clearance {:g} m",
}
_RANGE_KEYS = ("collisions_min", "collisions_max")


@lru_cache(maxsize=1)
def paper_results() -> dict[str, Any]:
    """The parsed JSON (validated: every metric key is known and numeric)."""
    text = resources.files("erpf_sumo").joinpath("data", "paper_results.json").read_text("utf-8")
    doc = json.loads(text)
    for scen, entry in doc.get("scenarios", {}).items():
        for ctrl, metrics in entry.get("controllers", {}).items():
            for k, v in metrics.items():
                if k not in _LABELS and k not in _RANGE_KEYS:
                    raise ValueError(
                        f"paper_results.json: scenarios.{scen}.controllers.{ctrl}: unknown "
                        f"metric {k!r}; known: {', '.join([*_LABELS, *_RANGE_KEYS])}"
                    )
                if not isinstance(v, (int, float)):
                    raise ValueError(
                        f"paper_results.json: scenarios.{scen}.controllers.{ctrl}.{k} must be "
                        f"a number, got {v!r}"
                    )
    return doc


def paper_metrics(scenario: str, controller: str) -> dict[str, float]:
    """The paper's numbers for one scenario and controller ({} where it gives none)."""
    scen = paper_results().get("scenarios", {}).get(scenario, {})
    return dict(scen.get("controllers", {}).get(controller, {}))


def paper_text(scenario: str, controller: str) -> str:
    """The paper's numbers as a short table cell, e.g. ``collisions 3/run (0–6)``."""
    m = paper_metrics(scenario, controller)
    runs = paper_results().get("scenarios", {}).get(scenario, {}).get("runs", 1)
    parts = []
    for key, fmt in _LABELS.items():
        if key in m:
            s = fmt.format(m[key])
            if key.startswith("collisions") and "collisions_min" in m and "collisions_max" in m:
                s += f" ({m['collisions_min']:g}–{m['collisions_max']:g})"
            if key.startswith("collisions") and runs > 1:
                s += f" over {runs} runs"
            parts.append(s)
    return "; ".join(parts)


def paper_note(scenario: str) -> str:
    return str(paper_results().get("scenarios", {}).get(scenario, {}).get("note", ""))
