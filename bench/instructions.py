"""Instructions per control step, and OSQP's share of them, counted by valgrind (callgrind).

``python bench/instructions.py erpf,mpc [6] [--steps 100]`` runs each controller in
:func:`bench_control.world` (``6`` neighbours) under callgrind twice, with 0 and with
``--steps`` control steps, and prints the difference per step (set-up and imports cancel
out) and the part of it inside OSQP (``osqp_solve`` and the data updates, inclusive).
Instruction counts do not depend on the machine's load, so two checkouts compared this
way (``PYTHONPATH=<checkout>``, the installed package otherwise) give a before / after on
a shared machine; times per
instruction still differ (Python's interpreter runs fewer instructions per cycle than
OSQP's factorisation), so a share of instructions is not a share of time. Needs valgrind
and ``callgrind_annotate`` on the PATH; about 20 s per controller.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

_OSQP = re.compile(r"^\s*([\d,]+) .*:osqp_(solve|update_data_vec|update_data_mat) ")
_CHILD = """
import sys
sys.path.insert(0, {bench!r})
from bench_control import world
from erpf_sumo.control import make_controller
ctrl = make_controller({name!r}); w = world({m}); ctrl.reset()
for _ in range({n}):
    obs = w.observe(); cmd = ctrl.step(obs); w.advance(cmd, ctrl.params.dt)
"""


def count(name: str, m: int, n: int) -> tuple[int, int]:
    """(total instructions, instructions inside OSQP) of a process making ``n`` steps."""
    code = _CHILD.format(bench=str(Path(__file__).resolve().parent), name=name, m=m, n=n)
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "cg.out")
        # run from the temporary directory: "-c" puts the working directory first on
        # sys.path, before PYTHONPATH's checkout
        env = dict(os.environ, PYTHONHASHSEED="0")
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                        sys.executable, "-c", code], check=True, capture_output=True,
                       cwd=tmp, env=env)
        ann = subprocess.run(["callgrind_annotate", "--inclusive=yes", out], check=True,
                             capture_output=True, text=True).stdout
    total = osqp = 0
    for line in ann.splitlines():
        if "PROGRAM TOTALS" in line:
            total = int(line.split()[0].replace(",", ""))
        hit = _OSQP.match(line)
        if hit:
            osqp += int(hit.group(1).replace(",", ""))
    return total, osqp


def main(argv: list[str]) -> int:
    args = [a for a in argv if not a.startswith("--")]
    if not args or shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        print(__doc__)
        return 2
    steps = 100
    if "--steps" in argv:
        steps = int(argv[argv.index("--steps") + 1])
        args = [a for a in args if a != str(steps)]
    m = int(args[1]) if len(args) > 1 else 6
    for name in args[0].split(","):
        t0, o0 = count(name, m, 0)
        t1, o1 = count(name, m, steps)
        step, osqp = (t1 - t0) / steps, (o1 - o0) / steps
        print(f"{name:<11} m={m}: {step / 1e6:.2f}M instructions per step, OSQP "
              f"{osqp / 1e6:.2f}M, step / OSQP {step / osqp:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
