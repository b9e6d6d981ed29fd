"""Per-neighbour window of past distances, keyed by vehicle id (the paper's d-bar)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


class DistanceHistory:
    """Ring buffers of the last ``n_history`` distances of each neighbour.

    Bookkeeping rules (see docs/risk.md):

    - First sight of an id: its window holds only the current sample, so dbar equals the
      current distance (the paper's Step 2).
    - The mean always includes the current sample and at most ``n_history`` samples.
    - An id not passed to ``update`` keeps its window. If it reappears within
      ``forget_after`` seconds of its last sample, the window continues (the samples it
      missed are simply absent). If it was unseen for longer, its slot is freed and it
      restarts as at first sight.
    - Calling ``update`` twice at the same ``t`` replaces that instant's sample instead of
      adding one (e.g. several planning passes in one control step).
    - Time going backwards raises ``ValueError`` (call ``reset()`` between runs).

    Storage is a preallocated (capacity, n_history) array; capacity only doubles when more
    distinct ids are alive at once than ever before, so steady operation allocates nothing
    but the returned (M,) array.

    Parameters
    ----------
    n_history : int
        Window length N_H [steps], >= 1.
    forget_after : float
        [s] Absence after which an id is forgotten, > 0.
    capacity : int
        Initial number of slots.
    """

    def __init__(self, n_history: int, forget_after: float, capacity: int = 16) -> None:
        if int(n_history) != n_history or n_history < 1:
            raise ValueError(f"n_history must be an integer >= 1, got {n_history!r}")
        if not forget_after > 0 or not np.isfinite(forget_after):
            raise ValueError(f"forget_after must be a finite number > 0, got {forget_after!r}")
        self.n_history = int(n_history)
        self.forget_after = float(forget_after)
        self._cap = max(int(capacity), 1)
        self._buf = np.zeros((self._cap, self.n_history))
        self._count = np.zeros(self._cap, dtype=np.int64)  # samples held (<= n_history)
        self._pos = np.zeros(self._cap, dtype=np.int64)  # index of the latest sample
        self._last_t = np.full(self._cap, -np.inf)
        self._slot: dict[str, int] = {}
        self._free: list[int] = list(range(self._cap - 1, -1, -1))
        self._t: float = -np.inf
        self._age0 = np.arange(self.n_history)  # ring offsets, for the window mask

    def reset(self) -> None:
        """Forget every id (keeps the allocated storage)."""
        self._count[:] = 0
        self._last_t[:] = -np.inf
        self._slot.clear()
        self._free = list(range(self._cap - 1, -1, -1))
        self._t = -np.inf

    def __len__(self) -> int:
        """Number of ids currently remembered."""
        return len(self._slot)

    def __contains__(self, vid: object) -> bool:
        return vid in self._slot

    def samples(self, vid: str) -> int:
        """Number of samples currently in ``vid``'s window (0 if unknown)."""
        slot = self._slot.get(vid)
        return 0 if slot is None else int(self._count[slot])

    def update(self, t: float, ids: Sequence[str], d: ArrayLike) -> FloatArray:
        """Add the distances observed at time ``t`` and return dbar for each id.

        Parameters
        ----------
        t : float [s]
            Current time (non-decreasing across calls).
        ids : sequence of str, length M
            Vehicle ids, unique.
        d : (M,) float [m]
            Current distances, finite.

        Returns
        -------
        dbar : (M,) float [m]
            Mean of each id's window including the current sample, aligned with ``ids``.
        """
        t = float(t)
        d = np.asarray(d, dtype=float).reshape(-1)
        m = len(ids)
        if d.shape != (m,):
            raise ValueError(f"d has shape {d.shape}, expected ({m},) to match ids")
        if not math.isfinite(t):
            raise ValueError(f"t must be finite, got {t!r}")
        if t < self._t:
            raise ValueError(
                f"time went backwards ({t} < {self._t}); call reset() before a new run"
            )
        if m and not np.isfinite(d).all():
            raise ValueError("d must be finite for every id")
        if len(set(ids)) != m:
            raise ValueError(f"ids must be unique, got {list(ids)!r}")
        self._t = t
        self._expire(t)

        get = self._slot.get
        slot_list = [get(vid) for vid in ids]
        if None in slot_list:
            for j, vid in enumerate(ids):
                if slot_list[j] is None:
                    slot = self._alloc()
                    self._slot[vid] = slot
                    self._count[slot] = 0
                    self._pos[slot] = self.n_history - 1
                    slot_list[j] = slot
        if m == 0:
            return np.zeros(0)
        slots = np.array(slot_list, dtype=np.int64)

        nh = self.n_history
        pos = self._pos[slots]
        cnt = self._count[slots]
        advance = self._last_t[slots] != t  # a second call at the same t replaces its sample
        if advance.all():
            pos += 1
            pos %= nh
            cnt += 1
            np.minimum(cnt, nh, out=cnt)
        else:
            pos = np.where(advance, (pos + 1) % nh, pos)
            cnt = np.where(advance, np.minimum(cnt + 1, nh), cnt)
        self._pos[slots] = pos
        self._count[slots] = cnt
        self._buf[slots, pos] = d
        self._last_t[slots] = t

        # The ring holds stale values beyond `count`: mask them out of the mean.
        rows = self._buf[slots]  # (M, n_history)
        if cnt.min() == nh:  # every window full: no stale values
            return np.sum(rows, axis=1) / cnt
        age = (pos[:, None] - self._age0) % nh
        valid = age < cnt[:, None]
        return np.sum(np.where(valid, rows, 0.0), axis=1) / cnt

    def _expire(self, t: float) -> None:
        if not self._slot:
            return
        # freed slots hold last_t = -inf, so the oldest sample of a remembered id is the
        # smallest finite last_t; one scan decides whether any id is due
        last = self._last_t
        if t - last[np.isfinite(last)].min() <= self.forget_after:
            return
        stale = [vid for vid, s in self._slot.items() if t - last[s] > self.forget_after]
        for vid in stale:
            s = self._slot.pop(vid)
            self._count[s] = 0
            self._last_t[s] = -np.inf
            self._free.append(s)

    def _alloc(self) -> int:
        if not self._free:
            old = self._cap
            self._cap = 2 * old
            self._buf = np.concatenate([self._buf, np.zeros((old, self.n_history))])
            self._count = np.concatenate([self._count, np.zeros(old, dtype=np.int64)])
            self._pos = np.concatenate([self._pos, np.zeros(old, dtype=np.int64)])
            self._last_t = np.concatenate([self._last_t, np.full(old, -np.inf)])
            self._free = list(range(self._cap - 1, old - 1, -1))
        return self._free.pop()
