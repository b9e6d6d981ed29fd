"""Range checks shared by the parameter dataclasses, so that every group words its errors
alike: ``<label> must be > 0, got <value>``, where the label names the field the way its
group is set (``parameter 'gamma'`` for ``--set gamma=...``, ``RiskParams.d_safe``, ...).

A non-finite value fails every check (``got nan`` says why).
"""

from __future__ import annotations

import math
from collections.abc import Callable

Label = Callable[[str], str]


def parameter(name: str) -> str:
    """The default label: ``parameter 'name'``."""
    return f"parameter {name!r}"


def dotted(owner: str) -> Label:
    """A label ``Owner.name`` for the fields of dataclass ``owner``."""
    return lambda name: f"{owner}.{name}"


def _check(obj: object, names: tuple[str, ...], label: Label, ok: Callable[[float], bool],
           what: str) -> None:
    for n in names:
        v = getattr(obj, n)
        if not (math.isfinite(v) and ok(v)):
            raise ValueError(f"{label(n)} must be {what}, got {v!r}")


def finite(obj: object, *names: str, label: Label = parameter) -> None:
    """Every field in ``names`` of ``obj`` is a finite number."""
    _check(obj, names, label, lambda v: True, "finite")


def positive(obj: object, *names: str, label: Label = parameter) -> None:
    """Every field in ``names`` of ``obj`` is finite and > 0."""
    _check(obj, names, label, lambda v: v > 0, "> 0")


def non_negative(obj: object, *names: str, label: Label = parameter) -> None:
    """Every field in ``names`` of ``obj`` is finite and >= 0."""
    _check(obj, names, label, lambda v: v >= 0, ">= 0")
