"""Executing one run on a worker: call the run function, capture failures, encode the logs.

This is the function a process-pool or Dask worker runs. It never raises for a failing
run: the exception and its traceback travel back inside the :class:`RunOutcome` and are
stored with the run. The per-step and per-neighbour logs are encoded to Parquet bytes
here, on the worker, so that the client only writes bytes to disk.

The run function is injectable: any picklable callable ``run_fn(spec) -> result`` where
``result`` has ``summary`` (a JSON-able dict), ``steps`` (a DataFrame) and optionally
``neighbours`` (a DataFrame or None); a run whose function returns anything else (None, a
string) is recorded as failed, and so is one whose function raises, whatever it raises
(``SystemExit`` included) except ``KeyboardInterrupt``. A result that also has ``steps_table`` /
``neighbours_table`` (``pyarrow.Table``, as :class:`~erpf_sumo.sim.runner.RunResult` does)
is encoded from those, without a pandas round trip. A spec may name its own (``RunSpec.runner``,
``MODULE:FUNCTION``, imported on the worker: e.g. ``ngsim_import.sweep:run_spec`` for NGSIM
replays); otherwise the default, :func:`run_real`, drives SUMO through
``erpf_sumo.sim.runner.run_scenario``.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import signal
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from erpf_sumo.sweep.spec import RunSpec

RunFn = Callable[[RunSpec], Any]

OK = "ok"
FAILED = "failed"

# libsumo holds one simulation per process. Pool workers run one task at a time anyway;
# a Dask worker with several threads would run tasks concurrently in one process, so the
# runs of one process are serialised on this lock.
_PROCESS_LOCK = threading.Lock()


@dataclass(frozen=True)
class RunOutcome:
    """What a worker sends back for one run.

    Attributes
    ----------
    spec : RunSpec
    row : dict
        One row of the runs table: the run's summary fields plus the key columns
        (``run_key, scenario, controller, seed, param_hash, overrides``) and
        ``run_status`` ("ok" or "failed"), ``error``, ``traceback``, ``elapsed_s`` [s],
        ``host``, ``code`` (:func:`code_fingerprint`).
    steps : bytes or None
        Parquet-encoded per-step log (None when the run produced none).
    neighbours : bytes or None
        Parquet-encoded per-step, per-neighbour log.
    """

    spec: RunSpec
    row: dict[str, Any]
    steps: bytes | None
    neighbours: bytes | None

    @property
    def ok(self) -> bool:
        return self.row["run_status"] == OK


def run_real(spec: RunSpec) -> Any:
    """Run ``spec`` through SUMO with :func:`erpf_sumo.sim.runner.run_scenario`."""
    from pathlib import Path

    from erpf_sumo.scenarios import resolve_config
    from erpf_sumo.sim.runner import RunConfig, run_scenario

    config = Path(spec.config) if spec.config else resolve_config(spec.scenario)
    cfg = RunConfig(
        config=config,
        controller=spec.controller,
        ego_id=spec.ego_id,
        seed=spec.seed,
        end=spec.end,
        overrides=dict(spec.overrides),
        sumo_args=tuple(spec.sumo_args),
    )
    return run_scenario(cfg)


def load_runner(text: str) -> RunFn:
    """The function named by ``MODULE:FUNCTION`` (raises UserError when it is not one)."""
    import importlib

    from erpf_sumo.errors import UserError

    mod_name, sep, fn_name = text.partition(":")
    if not sep or not mod_name or not fn_name:
        raise UserError(f"--runner {text!r} is not MODULE:FUNCTION")
    try:
        mod = importlib.import_module(mod_name)
    except ImportError as exc:
        raise UserError(f"--runner: cannot import module {mod_name!r} ({exc})") from None
    fn = getattr(mod, fn_name, None)
    if not callable(fn):
        raise UserError(f"--runner: module {mod_name!r} has no function {fn_name!r}")
    return fn


@lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """12 hex digits of SHA-256 over the package's Python sources and the bundled scenario
    files: which code made a run. Not part of the run key (resuming across an edit keeps
    the old runs); the CLI and the report warn when a store mixes fingerprints."""
    import erpf_sumo

    pkg = Path(erpf_sumo.__file__).resolve().parent
    files = sorted(pkg.rglob("*.py"))
    for sub in ("sumo_nets", "routes"):
        d = pkg.parent / sub
        if d.is_dir():
            files += sorted(p for p in d.rglob("*") if p.is_file())
    h = hashlib.sha256()
    for f in files:
        h.update(str(f.relative_to(pkg.parent)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:12]


def key_columns(spec: RunSpec) -> dict[str, Any]:
    """The columns that identify a run, added to every table the store writes."""
    return {
        "run_key": spec.key,
        "scenario": spec.scenario,
        "controller": spec.controller,
        "seed": spec.seed,
        "param_hash": spec.param_hash,
        "overrides": spec.overrides_label(),
    }


class RunTimeout(Exception):
    """A run exceeded the sweep's per-run time limit."""


@contextmanager
def _time_limit(seconds: float | None) -> Iterator[None]:
    """Raise :class:`RunTimeout` in this thread after ``seconds`` of wall time.

    SIGALRM-based, so only in a process's main thread (pool workers); elsewhere (Dask
    worker threads) no limit is applied. A run stuck inside one C call is interrupted
    when that call returns to Python.
    """
    if not seconds or threading.current_thread() is not threading.main_thread():
        yield
        return

    def _raise(signum: int, frame: object) -> None:
        raise RunTimeout(f"the run exceeded the time limit of {seconds:g} s (--timeout)")

    previous = signal.signal(signal.SIGALRM, _raise)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def execute_run(
    spec: RunSpec, run_fn: RunFn | None = None, timeout_s: float | None = None
) -> RunOutcome:
    """Run one spec and package the result; never raises for a failing run.

    Parameters
    ----------
    spec : RunSpec
    run_fn : callable, optional
        ``run_fn(spec) -> result`` (see module docstring); default :func:`run_real`.
    timeout_s : float, optional [s]
        Per-run wall-time limit (pool workers only); a run over it is recorded as failed
        with ``RunTimeout`` and the traceback of where it was.
    """
    t0 = time.perf_counter()
    with _PROCESS_LOCK:
        try:
            fn = run_fn or (load_runner(spec.runner) if spec.runner else run_real)
            with _time_limit(timeout_s):
                result = fn(spec)
            error = tb = None
        except KeyboardInterrupt:  # the user stops the sweep
            raise
        except BaseException as exc:  # any other failure (SystemExit too) is recorded
            result = getattr(exc, "partial", None)  # SimulationError carries the partial log
            error = f"{type(exc).__name__}: {exc}"
            tb = traceback.format_exc()
            _close_libsumo_quietly()
    elapsed = time.perf_counter() - t0
    if error is None:
        error = _not_a_result(result)
        if error is not None:
            result = None

    row: dict[str, Any] = {}
    summary = getattr(result, "summary", None) if result is not None else None
    if summary is not None and error is None:
        row.update({str(k): _jsonable_scalar(v) for k, v in dict(summary).items()})
    if "scenario" in row and row["scenario"] != spec.scenario:
        row["scenario_config"] = row["scenario"]
    row.update(key_columns(spec))
    row.update(
        {
            "run_status": OK if error is None else FAILED,
            "error": error,
            "traceback": tb,
            "elapsed_s": float(elapsed),
            "host": socket.gethostname(),
            "code": code_fingerprint(),
        }
    )
    steps = neighbours = None
    if result is not None:
        try:
            from erpf_sumo.sim.logs import as_table

            steps = _encode_table(as_table(result, "steps"), spec)
            neighbours = _encode_table(as_table(result, "neighbours"), spec)
        except Exception as exc:
            if error is None:
                row["run_status"] = FAILED
                row["error"] = f"could not encode the run's logs: {type(exc).__name__}: {exc}"
                row["traceback"] = traceback.format_exc()
            steps = neighbours = None
    return RunOutcome(spec=spec, row=row, steps=steps, neighbours=neighbours)


def _not_a_result(result: Any) -> str | None:
    """Why ``result`` is not what a run function must return (None when it is)."""
    if isinstance(getattr(result, "summary", None), Mapping) and (
            hasattr(result, "steps") or hasattr(result, "steps_table")):
        return None
    what = "None" if result is None else f"a {type(result).__name__} ({str(result)[:60]!r})"
    return (f"the runner returned {what}, not a result with .summary (a dict), .steps and "
            "optionally .neighbours")


def _encode_table(table: Any, spec: RunSpec) -> bytes | None:
    """Parquet bytes of a log with the run's key columns first (zstd)."""
    if table is None:
        return None
    import pyarrow as pa
    import pyarrow.parquet as pq

    keys = key_columns(spec)
    n = table.num_rows
    names, arrays = [], []
    for name, value in keys.items():
        typ = pa.int64() if isinstance(value, int) else pa.string()
        names.append(name)
        arrays.append(pa.repeat(pa.scalar(value, type=typ), n))
    for name in table.column_names:
        if name not in keys:
            names.append(name)
            arrays.append(table.column(name))
    buf = io.BytesIO()
    pq.write_table(pa.Table.from_arrays(arrays, names=names), buf, compression="zstd")
    return buf.getvalue()


def _jsonable_scalar(v: Any) -> Any:
    """Summary values as Parquet-friendly scalars: numbers, bools, strings, None; else JSON."""
    if v is None or isinstance(v, (bool, str)):
        return v
    if isinstance(v, int):
        return int(v)
    if isinstance(v, float):
        return float(v)
    try:  # numpy scalars
        import numpy as np

        if isinstance(v, np.bool_):
            return bool(v)
        if isinstance(v, np.integer):
            return int(v)
        if isinstance(v, np.floating):
            return float(v)
    except ImportError:  # pragma: no cover - numpy is a dependency
        pass
    if isinstance(v, (list, tuple, dict)):
        return json.dumps(v, default=_json_default)
    return str(v)


def _json_default(o: Any) -> Any:
    if isinstance(o, float) and not math.isfinite(o):
        return str(o)
    try:
        return o.item()
    except AttributeError:
        return str(o)


def _close_libsumo_quietly() -> None:
    # A run that raised may leave its simulation open; the next run in this worker
    # process must be able to start one.
    mod = sys.modules.get("libsumo")
    if mod is None:
        return
    try:
        mod.close()
    except Exception:  # nothing was open
        pass
