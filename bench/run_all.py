"""Run every benchmark that exists and write one JSON document.

Each ``bench/bench_*.py`` module exposes ``run() -> dict``. Results are medians and ratios
measured in the same process against a reference, never bare wall-time assertions.

Usage: ``python bench/run_all.py --out results/bench.json [--only risk,control]``
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ORDER = ("risk", "control", "frame", "ngsim", "sweep")


def _load(name: str):
    path = HERE / f"bench_{name}.py"
    if not path.exists():
        return None
    spec = importlib.util.spec_from_file_location(f"bench_{name}", path)
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _summary(name: str, mod, result: dict) -> str:
    """A readable block for one benchmark: the module's own table if it has one."""
    table = getattr(mod, "_table", None)
    if callable(table):
        return f"== {name} ==\n{table(result)}"
    lines = [f"== {name} =="]
    for key, val in result.items():
        if isinstance(val, dict):
            inner = ", ".join(
                f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in val.items()
            )
            lines.append(f"  {key}: {inner}")
        else:
            lines.append(f"  {key}: {val:.4g}" if isinstance(val, float) else f"  {key}: {val}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("results/bench.json"))
    ap.add_argument(
        "--only", default=",".join(ORDER), help="comma-separated subset of " + ",".join(ORDER)
    )
    args = ap.parse_args(argv)
    wanted = [n.strip() for n in args.only.split(",") if n.strip()]
    unknown = sorted(set(wanted) - set(ORDER))
    if unknown:
        ap.error(f"unknown benchmark(s) {unknown}; valid: {', '.join(ORDER)}")
    doc: dict[str, object] = {"created_unix": time.time(), "python": sys.version.split()[0]}
    for name in wanted:
        mod = _load(name)
        if mod is None:
            print(f"[bench] {name}: no bench/bench_{name}.py yet", file=sys.stderr)
            continue
        print(f"[bench] {name} ...", file=sys.stderr, flush=True)
        result = mod.run()
        print(_summary(name, mod, result), flush=True)
        # bench_control returns {"controllers": {...}}: keep that shape at top level.
        if name == "control" and "controllers" in result:
            doc["controllers"] = result["controllers"]
            doc.update({k: v for k, v in result.items() if k != "controllers"})
        else:
            doc[name] = result
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(doc, indent=2, default=float))
    tmp.replace(args.out)
    print(f"[bench] wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
