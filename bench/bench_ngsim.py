"""NGSIM import benchmark: throughput [rows/s] and peak memory of ``ngsim convert``.

The benchmark writes its own NGSIM-layout file (the data portal's CSV with header, all 25
columns, Location ``i-80``) of ``N_ROWS`` rows into a temporary directory: synthetic
vehicles driving through the 503 m section at 10 Hz with NGSIM-like measurement noise. It
then converts it (read, SI units, frame mapping, cleaning, Savitzky-Golay, Parquet) in a
child process, twice:

* plainly, for the throughput and the child's peak resident memory
  (``resource.getrusage(RUSAGE_CHILDREN).ru_maxrss``, which includes Arrow's buffers);
* under ``tracemalloc``, for the peak of Python-tracked allocations (numpy arrays, not
  Arrow's memory pool).

Targets: >= 1,000,000 rows/s and peak RSS < 1 GB. On a shared machine the wall-clock rate
depends on the other jobs; ``cpu_s_per_million_rows`` (the child's CPU time, all its threads,
user + system) is the load-independent cost: below 2 CPU-s per million rows, two free cores
can reach the target.

Usage: ``python bench/bench_ngsim.py [--rows N]``; ``run()`` returns the numbers as a dict.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

N_ROWS = 5_000_000
FRAMES_PER_VEHICLE = 1000  # 100 s at 10 Hz
TARGET_ROWS_PER_S = 1_000_000
TARGET_PEAK_BYTES = 1 << 30

HEADER = [
    "Vehicle_ID",
    "Frame_ID",
    "Total_Frames",
    "Global_Time",
    "Local_X",
    "Local_Y",
    "Global_X",
    "Global_Y",
    "v_length",
    "v_Width",
    "v_Class",
    "v_Vel",
    "v_Acc",
    "Lane_ID",
    "O_Zone",
    "D_Zone",
    "Int_ID",
    "Section_ID",
    "Direction",
    "Movement",
    "Preceding",
    "Following",
    "Space_Headway",
    "Time_Headway",
    "Location",
]


def generate(path: Path, n_rows: int, seed: int = 0) -> int:
    """Write a synthetic NGSIM data-portal CSV of at least ``n_rows`` rows; returns rows."""
    import pyarrow as pa
    import pyarrow.csv as pcsv

    rng = np.random.default_rng(seed)
    n_veh = -(-n_rows // FRAMES_PER_VEHICLE)
    per_block = 500  # vehicles per written block (bounded generator memory)
    with pcsv.CSVWriter(
        path,
        _schema(pa),
        write_options=pcsv.WriteOptions(include_header=True, quoting_style="none"),
    ) as w:
        for v0 in range(0, n_veh, per_block):
            nv = min(per_block, n_veh - v0)
            w.write_table(_block(pa, rng, v0, nv))
    return n_veh * FRAMES_PER_VEHICLE


def _schema(pa):  # noqa: ANN001, ANN202
    types = {c: pa.float64() for c in HEADER}
    for c in (
        "Vehicle_ID",
        "Frame_ID",
        "Total_Frames",
        "Global_Time",
        "v_Class",
        "Lane_ID",
        "O_Zone",
        "D_Zone",
        "Int_ID",
        "Section_ID",
        "Preceding",
        "Following",
    ):
        types[c] = pa.int64()
    for c in ("Direction", "Movement", "Location"):
        types[c] = pa.string()
    return pa.schema([(c, types[c]) for c in HEADER])


def _block(pa, rng: np.random.Generator, v0: int, nv: int):  # noqa: ANN001, ANN202
    f = FRAMES_PER_VEHICLE
    n = nv * f
    vid = np.repeat(np.arange(v0 + 1, v0 + nv + 1), f)
    k = np.tile(np.arange(f), nv)
    start = np.repeat(rng.integers(0, 8000, nv), f)
    frame = start + k
    speed = np.repeat(rng.uniform(3.0, 20.0, nv), f)  # [ft/s]..: keep well below 50 m/s
    lane = np.repeat(rng.integers(1, 7, nv), f)
    t = k * 0.1
    y = 5.0 + speed * t + 0.5 * np.sin(0.3 * t) + rng.normal(0, 0.15, n)  # [ft]
    x = (lane - 0.5) * 12.0 + rng.normal(0, 0.2, n)
    cols = {
        "Vehicle_ID": vid,
        "Frame_ID": frame,
        "Total_Frames": np.full(n, f),
        "Global_Time": 1113433134900 + frame * 100,
        "Local_X": np.round(x, 3),
        "Local_Y": np.round(y, 3),
        "Global_X": np.round(6042000 + x, 3),
        "Global_Y": np.round(2133000 + y, 3),
        "v_length": np.full(n, 15.0),
        "v_Width": np.full(n, 6.0),
        "v_Class": np.full(n, 2),
        "v_Vel": np.round(speed, 2),
        "v_Acc": np.round(rng.normal(0, 1, n), 2),
        "Lane_ID": lane,
        "O_Zone": np.zeros(n, np.int64),
        "D_Zone": np.zeros(n, np.int64),
        "Int_ID": np.zeros(n, np.int64),
        "Section_ID": np.zeros(n, np.int64),
        "Direction": np.full(n, "2", dtype=object),
        "Movement": np.full(n, "1", dtype=object),
        "Preceding": np.zeros(n, np.int64),
        "Following": np.zeros(n, np.int64),
        "Space_Headway": np.zeros(n),
        "Time_Headway": np.zeros(n),
        "Location": np.full(n, "i-80", dtype=object),
    }
    sch = _schema(pa)
    return pa.table({c: pa.array(cols[c], sch.field(c).type) for c in HEADER}, schema=sch)


_CHILD = r"""
import json, sys, time, tracemalloc
from ngsim_import.dataset import convert
trace = sys.argv[3] == "1"
if trace:
    tracemalloc.start()
t = time.perf_counter()
c = time.process_time()
rep = convert(sys.argv[1], sys.argv[2])
el = time.perf_counter() - t
cpu = time.process_time() - c
peak = tracemalloc.get_traced_memory()[1] if trace else None
print(json.dumps({"elapsed_s": el, "cpu_s": cpu, "rows": rep.rows_read,
                  "rows_out": rep.clean["rows_out"], "tracemalloc_peak_bytes": peak}))
"""


def _child(src: Path, out: Path, trace: bool) -> tuple[dict, int]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, str(src), str(out), "1" if trace else "0"],
        capture_output=True,
        text=True,
        check=True,
    )
    after = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    # ru_maxrss [KiB on Linux] is the max over waited-for children: it can only be
    # attributed to this child when it rose; the first child here is the plain run.
    return json.loads(proc.stdout.strip().splitlines()[-1]), max(before, after) * 1024


def run(n_rows: int = N_ROWS) -> dict:
    """Generate, convert, and return throughput and memory figures.

    The machine may be shared: ``load_average_1min`` and ``rows_per_cpu_s`` (rows per
    second of the child's own CPU time, both threads) say how much of the wall time was ours.
    """
    with tempfile.TemporaryDirectory(prefix="bench_ngsim_") as tmp:
        src = Path(tmp) / "ngsim_portal.csv"
        t0 = time.perf_counter()
        rows = generate(src, n_rows)
        gen_s = time.perf_counter() - t0
        size = src.stat().st_size
        plain, rss = _child(src, Path(tmp) / "ds_plain", trace=False)
        traced, _ = _child(src, Path(tmp) / "ds_traced", trace=True)
        out_bytes = sum(
            p.stat().st_size for p in (Path(tmp) / "ds_plain").rglob("*") if p.is_file()
        )
    rps = plain["rows"] / plain["elapsed_s"]
    cpu_per_m = plain["cpu_s"] / plain["rows"] * 1e6
    return {
        "load_average_1min": os.getloadavg()[0],
        "cpus": os.cpu_count(),
        "rows": rows,
        "file_bytes": size,
        "generate_s": gen_s,
        "convert_s": plain["elapsed_s"],
        "convert_cpu_s": plain["cpu_s"],
        "rows_per_cpu_s": plain["rows"] / plain["cpu_s"],
        "cpu_s_per_million_rows": cpu_per_m,
        "rows_per_s": rps,
        "mb_per_s": size / plain["elapsed_s"] / 1e6,
        "peak_rss_bytes": rss,
        "tracemalloc_peak_bytes": traced["tracemalloc_peak_bytes"],
        "convert_traced_s": traced["elapsed_s"],
        "dataset_bytes": out_bytes,
        "rows_out": plain["rows_out"],
        "target_rows_per_s": TARGET_ROWS_PER_S,
        "target_peak_bytes": TARGET_PEAK_BYTES,
        "meets_throughput": bool(rps >= TARGET_ROWS_PER_S),
        "meets_memory": bool(rss < TARGET_PEAK_BYTES),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=N_ROWS, help=f"rows (default {N_ROWS:,})")
    args = ap.parse_args(argv)
    res = run(args.rows)
    print(json.dumps(res, indent=2))
    print(
        f"{res['rows']:,} rows: {res['rows_per_s'] / 1e6:.2f} M rows/s wall, "
        f"{res['cpu_s_per_million_rows']:.2f} CPU-s per million rows, "
        f"peak RSS {res['peak_rss_bytes'] / 2**20:.0f} MiB (load average "
        f"{res['load_average_1min']:.1f} on {res['cpus']} CPUs)",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
