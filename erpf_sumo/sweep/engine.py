"""Running a sweep: a local process pool or a Dask cluster, resumable, failure-tolerant.

Every run executes in a worker *process* (libsumo holds one simulation per process), via
:func:`erpf_sumo.sweep.execute.execute_run`; the client writes each outcome to the
:class:`~erpf_sumo.sweep.store.ResultStore` as soon as it arrives, so a sweep killed at
any point keeps every run that finished, and re-running the same sweep skips them.

Local pool
    :class:`concurrent.futures.ProcessPoolExecutor` on the ``forkserver`` start method
    (``spawn`` where forkserver does not exist): fork after libsumo is loaded is unsafe.
    A worker process runs many runs one after the other (libsumo start/close repeats
    cleanly; ``max_tasks_per_child`` recycles workers if ever needed). At most ``workers``
    runs are in flight, so when a worker process dies (a crash inside SUMO, an OOM kill)
    the suspects are known: each is re-run alone in a fresh process; the one that kills
    its process again is recorded as failed, the innocent ones are recorded normally.

Dask
    ``scheduler="tcp://HOST:PORT"`` (or a ``distributed.Client``) submits the same
    ``execute_run`` calls to a Dask distributed cluster; results come back to the client,
    which writes them, so the store needs no shared file system. Start workers with
    ``--nthreads 1``: runs in one worker process are serialised on a lock anyway.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import sys
import time
import traceback
import uuid
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from erpf_sumo.errors import UserError
from erpf_sumo.outputs import check_out_dir
from erpf_sumo.sweep.execute import FAILED, RunFn, RunOutcome, execute_run, key_columns
from erpf_sumo.sweep.spec import RunSpec
from erpf_sumo.sweep.store import ResultStore, StoreWriteError


@dataclass(frozen=True)
class SweepSummary:
    """What a call of :func:`run_sweep` did.

    Attributes
    ----------
    out : Path
        The store directory.
    total : int
        Distinct runs asked for.
    skipped : int
        Runs already in the store (finished, or failed and not retried).
    done : int
        Runs executed now that succeeded.
    failed : int
        Runs executed now that failed (recorded with error and traceback).
    failed_keys : tuple of str
    damaged : dict
        ``run_key -> reason`` of the runs of ``specs`` that were stored but whose files
        could not be read (see :meth:`ResultStore.scan`); they were run again and are
        counted in ``done`` or ``failed``.
    elapsed_s : float [s]
        Wall time of the whole call.
    workers : int or None
        Local pool size (None with a Dask scheduler).
    scheduler : str or None
    """

    out: Path
    total: int
    skipped: int
    done: int
    failed: int
    failed_keys: tuple[str, ...]
    elapsed_s: float
    workers: int | None
    scheduler: str | None
    damaged: dict[str, str] = field(default_factory=dict)

    @property
    def executed(self) -> int:
        return self.done + self.failed

    @property
    def runs_per_s(self) -> float:
        """Executed runs per second of wall time (0 when nothing ran)."""
        return self.executed / self.elapsed_s if self.executed and self.elapsed_s > 0 else 0.0


def run_sweep(
    specs: Iterable[RunSpec],
    out: str | os.PathLike[str],
    *,
    workers: int | None = None,
    scheduler: Any = None,
    run_fn: RunFn | None = None,
    retry_failed: bool = False,
    progress: bool = True,
    max_tasks_per_child: int | None = None,
    timeout_s: float | None = None,
    on_outcome: Callable[[RunOutcome], None] | None = None,
) -> SweepSummary:
    """Execute the runs of ``specs`` not yet in the store at ``out``.

    Parameters
    ----------
    specs : iterable of RunSpec
        Duplicates (same key) are run once.
    out : path
        Store directory (see :mod:`erpf_sumo.sweep.store`).
    workers : int, optional
        Local pool size; default ``os.cpu_count()``. Ignored with ``scheduler``.
    scheduler : str or distributed.Client, optional
        ``tcp://HOST:PORT`` of a Dask scheduler (or a connected client): run there.
    run_fn : callable, optional
        Picklable ``run_fn(spec) -> result`` (see :mod:`erpf_sumo.sweep.execute`);
        default: the SUMO runner.
    retry_failed : bool
        Also re-run the runs stored as failed. Finished runs are never re-run.
    progress : bool
        Show a tqdm progress bar (runs done, failed, ETA) on stderr.
    max_tasks_per_child : int, optional
        Recycle a local worker process after this many runs (default: never).
    timeout_s : float, optional [s]
        Per-run wall-time limit on the local pool: a run over it is stored as failed
        (``RunTimeout``, with the traceback of where it was). Not applied on Dask.
    on_outcome : callable, optional
        Called with each :class:`RunOutcome` after it is stored.

    Returns
    -------
    SweepSummary

    Raises
    ------
    UserError
        Bad arguments, or (:class:`StoreWriteError`) a file of the store could not be
        written: the sweep stops (the pool's workers end with their current run), every
        run stored before stays stored, and running the same sweep again resumes.
    """
    t0 = time.perf_counter()
    unique: dict[str, RunSpec] = {}
    for s in specs:
        unique.setdefault(s.key, s)
    if workers is not None and workers < 1:
        raise UserError(f"--workers must be at least 1, got {workers}")
    if timeout_s is not None and not timeout_s > 0:
        raise UserError(f"--timeout must be a positive number of seconds, got {timeout_s}")
    if run_fn is not None:
        try:
            pickle.dumps(run_fn)
        except Exception as exc:
            raise UserError(
                f"the run function {run_fn!r} cannot be sent to worker processes ({exc}); "
                "define it at the top level of an importable module"
            ) from exc
    check_out_dir(out)
    store = ResultStore(out).open()
    with _exclusive(store.root):
        scan = store.scan()
        status = scan.statuses
        pending = [
            s for s in unique.values()
            if status.get(s.key) is None or (retry_failed and status[s.key] == FAILED)
        ]
        damaged = {}
        for path, reason in scan.damaged.items():
            if path.stem in unique:
                damaged.setdefault(path.stem, f"{path.parent.name}/{path.name}: {reason}")
        counts = {"done": 0, "failed": 0}
        failed_keys: list[str] = []
        client, own_client = (_connect(scheduler) if scheduler is not None and pending
                              else (None, False))
        sched_name = None
        if scheduler is not None:
            sched_name = str(getattr(getattr(client, "scheduler", None), "address", None)
                             or getattr(scheduler, "scheduler_address", scheduler))
        bar = _progress_bar(len(pending), progress)

        def record(outcome: RunOutcome) -> None:
            try:
                store.write(outcome)
            except StoreWriteError as exc:
                stored = len(unique) - len(pending) + counts["done"] + counts["failed"]
                raise UserError(
                    f"{exc}; the sweep stopped with {stored} of its {len(unique)} runs stored "
                    "(that run and the runs in flight are not); free disk space or make "
                    f"{store.root} writable, then run the same command again to resume"
                ) from None
            if outcome.ok:
                counts["done"] += 1
            else:
                counts["failed"] += 1
                failed_keys.append(outcome.spec.key)
            if bar is not None:
                bar.set_postfix(done=counts["done"], failed=counts["failed"], refresh=False)
                bar.update(1)
            if on_outcome is not None:
                on_outcome(outcome)

        finished = False
        try:
            if pending:
                if client is not None:
                    _run_dask(pending, client, run_fn, record)
                else:
                    n = min(workers or os.cpu_count() or 1, len(pending))
                    _run_local(pending, n, run_fn, max_tasks_per_child, record, timeout_s)
            finished = True
        finally:
            if bar is not None:
                bar.close()
            if own_client:
                client.close()
            try:
                store.consolidate()
            except StoreWriteError as exc:
                # readers unify the schemas anyway; only a sweep that finished says so
                if finished:
                    raise UserError(
                        f"{exc}; every run is stored, but the runs files could not be given "
                        f"one schema; free disk space or make {store.root} writable and run "
                        "the same command again (nothing is re-run)"
                    ) from None
    return SweepSummary(
        out=store.root,
        total=len(unique),
        skipped=len(unique) - len(pending),
        done=counts["done"],
        failed=counts["failed"],
        failed_keys=tuple(failed_keys),
        elapsed_s=time.perf_counter() - t0,
        workers=None if scheduler is not None else (workers or os.cpu_count()),
        scheduler=sched_name,
        damaged=damaged,
    )


# ---------------------------------------------------------------------- local pool
# Imported once by the forkserver, before it forks the workers: each worker starts with them
# loaded instead of importing them itself (about 2 s of CPU per worker here). Not libsumo:
# a fork after libsumo is loaded is unsafe, and none of these imports it.
FORKSERVER_PRELOAD = ("__main__", "erpf_sumo.sweep.execute", "erpf_sumo.sim.runner",
                      "erpf_sumo.control", "erpf_sumo.scenarios", "pyarrow.parquet")


def _context() -> mp.context.BaseContext:
    if "forkserver" not in mp.get_all_start_methods():
        return mp.get_context("spawn")
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(list(FORKSERVER_PRELOAD))  # once started, the server keeps its own
    return ctx


def _run_local(
    pending: Sequence[RunSpec],
    workers: int,
    run_fn: RunFn | None,
    max_tasks_per_child: int | None,
    record: Callable[[RunOutcome], None],
    timeout_s: float | None = None,
) -> None:
    main_file = getattr(sys.modules.get("__main__"), "__file__", None)
    if main_file and not os.path.exists(main_file):
        raise UserError(
            f"worker processes re-import the main module, and {main_file!r} is not a file "
            "(a script piped on stdin?); run the sweep from a script file or `erpf-sumo sweep`"
        )
    ctx = _context()
    queue = deque(pending)
    while queue:
        suspects: list[RunSpec] = []
        size = min(workers, len(queue))
        pool = ProcessPoolExecutor(
            max_workers=size, mp_context=ctx,
            max_tasks_per_child=max_tasks_per_child,
        )
        inflight: dict[Any, RunSpec] = {}
        task = (run_fn, timeout_s)
        try:
            _refill(pool, queue, inflight, size, task)
            while inflight:
                done, _ = wait(inflight, return_when=FIRST_COMPLETED)
                outcomes = [_collect(fut, inflight.pop(fut), suspects) for fut in done]
                if not suspects:
                    # the freed workers start their next runs while this process stores
                    # the finished ones (writing a run's files takes tens of ms)
                    _refill(pool, queue, inflight, size, task)
                for outcome in outcomes:
                    if outcome is not None:
                        record(outcome)
                if suspects:  # the pool is broken: every run still in flight fails too
                    done, _ = wait(inflight)
                    for fut in done:
                        outcome = _collect(fut, inflight.pop(fut), suspects)
                        if outcome is not None:
                            record(outcome)
                    break
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown(wait=True, cancel_futures=True)
        for spec in suspects:  # alone in a fresh process: only the culprit dies again
            record(_run_isolated(spec, run_fn, ctx, timeout_s))


def _refill(pool: ProcessPoolExecutor, queue: deque[RunSpec], inflight: dict[Any, RunSpec],
            size: int, task: tuple[RunFn | None, float | None]) -> None:
    """Submit runs from ``queue`` until ``size`` are in flight."""
    while queue and len(inflight) < size:
        spec = queue.popleft()
        try:
            fut = pool.submit(execute_run, spec, *task)
        except BrokenProcessPool:  # a worker died: the runs in flight say which
            queue.appendleft(spec)
            return
        inflight[fut] = spec


def _collect(fut: Any, spec: RunSpec, suspects: list[RunSpec]) -> RunOutcome | None:
    """The outcome of a finished future; None (and ``spec`` added to ``suspects``) when its
    worker process died."""
    try:
        return fut.result()
    except BrokenProcessPool:
        suspects.append(spec)
        return None
    except Exception as exc:  # e.g. the result could not be unpickled
        return failed_outcome(spec, exc)


def _run_isolated(spec: RunSpec, run_fn: RunFn | None, ctx: mp.context.BaseContext,
                  timeout_s: float | None = None) -> RunOutcome:
    with ProcessPoolExecutor(max_workers=1, mp_context=ctx) as pool:
        fut = pool.submit(execute_run, spec, run_fn, timeout_s)
        try:
            return fut.result()
        except BrokenProcessPool as exc:
            return failed_outcome(
                spec, exc,
                message="the worker process running this run died (killed, or crashed inside "
                "SUMO); it died again when re-run alone",
            )
        except Exception as exc:
            return failed_outcome(spec, exc)


def failed_outcome(spec: RunSpec, exc: BaseException, message: str | None = None) -> RunOutcome:
    """A failed :class:`RunOutcome` for a run whose worker could not report back."""
    text = f"{type(exc).__name__}: {exc}"
    row: dict[str, Any] = dict(key_columns(spec))
    row.update(
        {
            "run_status": FAILED,
            "error": f"{message}: {text}" if message else text,
            "traceback": "".join(traceback.format_exception(type(exc), exc, exc.__traceback__)),
            "elapsed_s": float("nan"),
            "host": None,
            "code": None,
        }
    )
    return RunOutcome(spec=spec, row=row, steps=None, neighbours=None)


# ---------------------------------------------------------------------- Dask
def _connect(scheduler: Any) -> tuple[Any, bool]:
    """A Dask client for ``scheduler`` (an address, a cluster or a client); True if ours."""
    try:
        from distributed import Client
    except ImportError as exc:
        raise UserError(
            "--scheduler needs Dask distributed, which is not installed; install the extra: "
            "pip install 'erpf-sumo[distributed]'"
        ) from exc
    if isinstance(scheduler, Client):
        return scheduler, False
    address = getattr(scheduler, "scheduler_address", scheduler)
    try:
        return Client(address, timeout="10s"), True
    except (OSError, TimeoutError, ValueError) as exc:
        raise UserError(
            f"could not connect to the Dask scheduler at {address!r} ({exc}); start one "
            "with `dask scheduler` and workers with `dask worker ADDRESS --nthreads 1`, "
            "or check the address (tcp://HOST:PORT)"
        ) from exc


def _run_dask(
    pending: Sequence[RunSpec],
    client: Any,
    run_fn: RunFn | None,
    record: Callable[[RunOutcome], None],
) -> None:
    from distributed import as_completed

    tag = uuid.uuid4().hex[:8]
    by_key = {f"erpf-run-{s.key}-{tag}": s for s in pending}
    futures = client.map(
        execute_run, list(by_key.values()), run_fn=run_fn, key=list(by_key), pure=False
    )
    try:
        for fut in as_completed(futures):
            spec = by_key[fut.key]
            try:
                outcome = fut.result()
            except Exception as exc:  # the worker died (KilledWorker) or lost the result
                outcome = failed_outcome(spec, exc, message="the Dask task failed")
            record(outcome)
            fut.release()
    except BaseException:
        client.cancel(futures)
        raise


# ---------------------------------------------------------------------- helpers
def _progress_bar(total: int, enabled: bool) -> Any:
    if not enabled or total == 0:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="run", desc="sweep", file=sys.stderr, dynamic_ncols=True,
                smoothing=0.1)


class _exclusive:
    """An advisory lock on ``DIR/.lock``: two sweeps must not write one store at once."""

    def __init__(self, root: Path) -> None:
        self.path = root / ".lock"
        self.fh: Any = None

    def __enter__(self) -> _exclusive:
        try:
            import fcntl
        except ImportError:  # not POSIX: no lock
            return self
        try:
            self.fh = open(self.path, "a+")
        except OSError as exc:
            raise UserError(
                f"cannot create the lock file {self.path} ({exc.strerror or exc}); "
                "make the store writable or choose another --out"
            ) from None
        try:
            fcntl.flock(self.fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            self.fh.close()
            self.fh = None
            raise UserError(
                f"another sweep is writing to {self.path.parent}; wait for it to finish or use "
                "another --out"
            ) from exc
        return self

    def __exit__(self, *exc: object) -> None:
        if self.fh is not None:
            import fcntl

            fcntl.flock(self.fh, fcntl.LOCK_UN)
            self.fh.close()
