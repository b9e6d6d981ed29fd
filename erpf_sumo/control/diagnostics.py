"""``Command.diagnostics`` of the MPC controllers, with entries that cost work filled on read.

A controller without risk in its cost (``mpc``, ``cbf``) needs the risk snapshot (distance
history, TTC, TWH, ellipses) only for the per-neighbour columns it reports (``eta``, ``ef``,
``a``, ``b``, ``ttc``, ``twh``, ``risk``, ``dbar``, ``d``, logged by the runner in
``neighbours.parquet``). It takes the snapshot when one of those entries is first read,
not in its control step. The snapshots update the risk model's distance history, so
:class:`DeferredSnapshots` takes every pending one in step order when any is needed: the
values are those an eager snapshot per step would give, bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, MutableMapping
from typing import Any


class PendingSnapshot:
    """The arguments of one ``RiskModel.snapshot`` call, and its result once taken."""

    __slots__ = ("args", "snap")

    def __init__(self, args: tuple[Any, ...]) -> None:
        self.args: tuple[Any, ...] | None = args
        self.snap: Any = None


class DeferredSnapshots:
    """A risk model's snapshots, one per control step, taken in order when first needed.

    Parameters
    ----------
    risk : RiskModel
        Its ``snapshot(*args)`` is called once per :meth:`defer`, in the order of the calls.
    limit : int
        At most this many pending snapshots are kept; beyond it they are all taken (memory
        stays bounded when nobody reads the diagnostics).
    """

    def __init__(self, risk: Any, limit: int = 1024) -> None:
        self.risk = risk
        self.limit = int(limit)
        self._pending: list[PendingSnapshot] = []

    def defer(self, args: tuple[Any, ...]) -> PendingSnapshot:
        """Queue ``risk.snapshot(*args)``; the returned record gets its ``snap`` on
        :meth:`take`."""
        if len(self._pending) >= self.limit:
            self.flush()
        rec = PendingSnapshot(args)
        self._pending.append(rec)
        return rec

    def flush(self) -> None:
        """Take every pending snapshot, oldest first."""
        pending, self._pending = self._pending, []
        for rec in pending:
            rec.snap = self.risk.snapshot(*rec.args)
            rec.args = None

    def take(self, rec: PendingSnapshot) -> Any:
        """The snapshot of ``rec`` (taking it, and every older pending one, if need be)."""
        if rec.args is not None:
            self.flush()
        return rec.snap

    def __len__(self) -> int:
        return len(self._pending)


class Diagnostics(MutableMapping[str, Any]):
    """A dict of diagnostics whose ``lazy`` keys get their values on the first read of any
    of them (``fill(data)`` sets them); the other keys, and the order of all keys, are
    known at once. Iterating over items, as the runner's logging does, reads them all."""

    __slots__ = ("_data", "_lazy", "_fill")

    def __init__(self, data: dict[str, Any], lazy: frozenset[str] = frozenset(),
                 fill: Callable[[dict[str, Any]], None] | None = None) -> None:
        self._data = data
        self._lazy = lazy
        self._fill = fill if lazy else None

    def _ready(self) -> None:
        fill, self._fill = self._fill, None
        if fill is not None:
            fill(self._data)

    def __getitem__(self, key: str) -> Any:
        if self._fill is not None and key in self._lazy:
            self._ready()
        return self._data[key]

    def __setitem__(self, key: str, value: Any) -> None:
        if self._fill is not None and key in self._lazy:
            self._ready()
        self._data[key] = value

    def __delitem__(self, key: str) -> None:
        if self._fill is not None and key in self._lazy:
            self._ready()
        del self._data[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __contains__(self, key: object) -> bool:
        return key in self._data

    @property
    def pending(self) -> bool:
        """True while the lazy values are not computed yet."""
        return self._fill is not None

    def __repr__(self) -> str:
        self._ready()
        return f"Diagnostics({self._data!r})"
