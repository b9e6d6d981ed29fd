"""What one run of a sweep is, how it is keyed, and how a sweep matrix is built.

A run is fully described by a :class:`RunSpec`. Its key, ``(scenario, controller, seed,
param_hash)``, is what the result store files the run under; ``param_hash`` is a hash of
every other field of the spec (config path, overrides, end time, extra SUMO arguments,
ego id), so that two sweeps with different ``--set`` values never overwrite or skip each
other's runs. The hash covers the *command-line* parameters only: after changing code or
default parameters, sweep into a fresh directory.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from itertools import product

from erpf_sumo.errors import UserError
from erpf_sumo.outputs import SEED_MAX, check_seed
from erpf_sumo.sim.overrides import parse_sets

# File-name-safe characters for the parts of a run key.
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]*$")


@dataclass(frozen=True)
class RunSpec:
    """One simulation run of a sweep. Picklable; sent as is to pool or Dask workers.

    Attributes
    ----------
    scenario : str
        Scenario name (one of ``erpf_sumo.scenarios.PAPER_SCENARIOS``, or a name for
        ``config``). File-name safe: letters, digits, ``_ . + -``.
    controller : str
        Controller name from the registry (``erpf_sumo.control.available()``).
    seed : int
        Seed of the run (SUMO ``--seed`` and the controller's generator), >= 0.
    overrides : tuple of (str, str)
        ``--set KEY=VALUE`` pairs, sorted by key, passed to the runner unchanged.
    end : float or None [s]
        Simulation end time; None: the scenario's own; ``math.inf``: until the ego reaches
        the end of its road.
    sumo_args : tuple of str
        Extra SUMO command-line arguments (what follows ``--`` on the CLI).
    config : str or None
        Path of a ``.sumocfg``; None: resolved from ``scenario`` on the worker.
    ego_id : str
        SUMO id of the controlled vehicle.
    runner : str or None
        ``MODULE:FUNCTION`` of the run function ``f(spec) -> result`` that executes this
        run on the worker (e.g. an NGSIM replay); None: the SUMO scenario runner.
    inputs : tuple of (str, str)
        What ``runner`` needs besides the fields above (e.g. dataset, leader, window),
        sorted by key; part of the run key.
    """

    scenario: str
    controller: str
    seed: int
    overrides: tuple[tuple[str, str], ...] = ()
    end: float | None = None
    sumo_args: tuple[str, ...] = ()
    config: str | None = None
    ego_id: str = "ego"
    runner: str | None = None
    inputs: tuple[tuple[str, str], ...] = ()
    _hash: str = field(default="", init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("scenario", "controller"):
            val = getattr(self, name)
            if not isinstance(val, str) or not _NAME_RE.match(val):
                raise ValueError(
                    f"RunSpec.{name} must be a non-empty name of letters, digits and _.+- "
                    f"(it names files), got {val!r}"
                )
        if (isinstance(self.seed, bool) or not isinstance(self.seed, int)
                or not 0 <= self.seed < SEED_MAX):
            raise ValueError(f"RunSpec.seed must be an integer from 0 to {SEED_MAX - 1} "
                             f"(SUMO's --seed is a 32-bit signed integer), got {self.seed!r}")
        if self.end is not None and not self.end > 0:  # nan and <= 0; inf: to the road's end
            raise ValueError(f"RunSpec.end must be a positive number of seconds or inf, got "
                             f"{self.end!r}")
        ov = tuple((str(k), str(v)) for k, v in self.overrides)
        keys = [k for k, _ in ov]
        if len(set(keys)) != len(keys):
            raise ValueError(f"RunSpec.overrides sets a key twice: {keys}")
        object.__setattr__(self, "overrides", tuple(sorted(ov)))
        object.__setattr__(self, "sumo_args", tuple(str(a) for a in self.sumo_args))
        if self.runner is not None and (not isinstance(self.runner, str)
                                        or not re.fullmatch(r"[\w.]+:\w+", self.runner)):
            raise ValueError(f"RunSpec.runner must be MODULE:FUNCTION, got {self.runner!r}")
        object.__setattr__(self, "inputs", tuple(sorted((str(k), str(v))
                                                        for k, v in self.inputs)))
        object.__setattr__(self, "_hash", _param_hash(self))

    @property
    def param_hash(self) -> str:
        """12 hex digits of SHA-256 over every field except ``seed``."""
        return self._hash

    @property
    def key(self) -> str:
        """Run key, also the stem of the run's files: ``scenario__controller__seedNNNNN__hash``."""
        return f"{self.scenario}__{self.controller}__seed{self.seed:05d}__{self.param_hash}"

    def params(self) -> dict[str, object]:
        """The hashed parameters, JSON-able (what makes two runs of one seed comparable)."""
        return {
            "scenario": self.scenario,
            "controller": self.controller,
            "config": self.config,
            "overrides": [list(p) for p in self.overrides],
            "end": self.end,
            "sumo_args": list(self.sumo_args),
            "ego_id": self.ego_id,
            # only when set, so that the keys of scenario runs do not depend on them
            **({"runner": self.runner} if self.runner else {}),
            **({"inputs": [list(p) for p in self.inputs]} if self.inputs else {}),
        }

    def input(self, name: str, default: str | None = None) -> str | None:
        """The value of ``name`` in :attr:`inputs` (``default`` when absent)."""
        return dict(self.inputs).get(name, default)

    def overrides_label(self) -> str:
        """``k1=v1,k2=v2`` (empty when no overrides): a readable name of the parameter set."""
        return ",".join(f"{k}={v}" for k, v in self.overrides)


def _param_hash(spec: RunSpec) -> str:
    blob = json.dumps(spec.params(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:12]


def build_matrix(
    scenarios: Sequence[str],
    controllers: Sequence[str],
    seeds: Iterable[int],
    *,
    overrides: Mapping[str, str] | None = None,
    vary: Mapping[str, Sequence[str]] | None = None,
    end: float | None = None,
    sumo_args: Sequence[str] = (),
    configs: Mapping[str, str] | None = None,
) -> list[RunSpec]:
    """Every (scenario, controller, parameter set, seed) combination, scenario-major.

    Parameters
    ----------
    scenarios, controllers : sequence of str
    seeds : iterable of int
    overrides : mapping, optional
        ``KEY -> VALUE`` applied to every run, and ``CONTROLLER:KEY -> VALUE`` applied to
        the runs of that controller only (so tuning one controller leaves the run keys of
        the others unchanged). A scoped key wins over the same unscoped key.
    vary : mapping, optional
        ``KEY -> [V1, V2, ...]`` (keys may be scoped as in ``overrides``): one parameter set
        per combination of values (Cartesian product), each on top of ``overrides``. A
        controller that a scoped key does not apply to gets one parameter set, not copies.
    end : float, optional [s]
    sumo_args : sequence of str
    configs : mapping, optional
        ``scenario -> .sumocfg path`` for scenarios that are not bundled.
    """
    seeds = list(seeds)
    vary = dict(vary or {})
    for key, values in vary.items():
        if not values:
            raise ValueError(f"vary: no values for {key!r}")
    combos = [dict(zip(vary, vals, strict=True)) for vals in product(*vary.values())]
    per_ctrl: dict[str, list[dict[str, str]]] = {}
    for c in controllers:
        sets: list[dict[str, str]] = []
        for combo in combos:
            ov = controller_overrides({**(overrides or {}), **combo}, c)
            if ov not in sets:
                sets.append(ov)
        per_ctrl[c] = sets
    configs = dict(configs or {})
    return [
        RunSpec(
            scenario=s,
            controller=c,
            seed=int(k),
            overrides=tuple(ov.items()),
            end=end,
            sumo_args=tuple(sumo_args),
            config=configs.get(s),
        )
        for s in scenarios
        for c in controllers
        for ov in per_ctrl[c]
        for k in seeds
    ]


def controller_overrides(overrides: Mapping[str, str], controller: str) -> dict[str, str]:
    """The overrides that apply to ``controller``: unscoped ``KEY`` and ``controller:KEY``."""
    out = {k: v for k, v in overrides.items() if ":" not in k}
    for k, v in overrides.items():
        scope, sep, key = k.partition(":")
        if sep and scope == controller:
            out[key] = v
    return out


def parse_seed_range(text: str) -> range:
    """``"A:B"`` -> ``range(A, B)`` (half-open, as in Python). Raises UserError."""
    m = re.fullmatch(r"\s*(\d+)\s*:\s*(\d+)\s*", text)
    if not m:
        raise UserError(
            f"--seed-range {text!r} is not A:B with integers 0 <= A < B (B excluded), e.g. 0:20"
        )
    a, b = int(m.group(1)), int(m.group(2))
    if b <= a:
        raise UserError(f"--seed-range {text!r} is empty: B must be larger than A (B excluded)")
    if b > SEED_MAX:
        raise UserError(f"--seed-range {text!r}: B can be at most {SEED_MAX} (B excluded), since "
                        f"a seed must be from 0 to {SEED_MAX - 1} (SUMO's --seed is a 32-bit "
                        "signed integer)")
    return range(check_seed(a, "--seed-range A"), b)


parse_overrides = parse_sets  # the one --set parser (erpf_sumo.sim.overrides)


def parse_vary(items: Sequence[str]) -> dict[str, list[str]]:
    """``["k=v1,v2", "ctrl:k=v1,v2", ...]`` from repeated ``--vary`` options. Raises UserError."""
    out: dict[str, list[str]] = {}
    for item in items:
        key, sep, values = item.partition("=")
        vals = [v.strip() for v in values.split(",") if v.strip()]
        try:
            (pkey,) = parse_overrides([f"{key}=x"]).keys()
        except UserError:
            pkey = ""
        if not sep or not pkey or not vals:
            raise UserError(
                f"--vary {item!r} is not KEY=V1,V2,... or CONTROLLER:KEY=V1,V2,... "
                "(e.g. --vary erpf:gamma=0.5,1,2)"
            )
        if pkey in out:
            raise UserError(f"--vary {pkey} is given twice; list all its values in one option")
        if len(set(vals)) != len(vals):
            raise UserError(f"--vary {pkey}: a value is listed twice ({','.join(vals)})")
        out[pkey] = vals
    return out
