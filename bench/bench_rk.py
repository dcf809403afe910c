"""The C kernel's share of the compiled Runge-Kutta loop's wall time, measured in the run.

The constant-mesh variant with every fault kind on planet 1 (70 states), 0.2 s simulated
from the seeded state of the test suite at rtol 1e-6, atol 1e-9 (as ``bench_peers.py``).
A small C harness (``bench/rk_share.c``) is compiled against the template
``codegen/templates/rk.c`` (with the runtime's flags, ``CFLAGS``) and the variant's
generated kernel source (with a kernel's flags, ``kernel_cflags``); it times every rhs
call inside the run with the time-stamp counter and subtracts the cost of an empty
timed call.  The estimate the earlier benches used (rhs calls x the kernel's cost at
one state in a C loop, over the wall time) is printed beside it: the kernel costs more
along a trajectory (contacts open and close, the angles grow) than at the seeded state.

Run: ``.venv/bin/python bench/bench_rk.py`` (about a minute once the variant is built).
"""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
import timeit
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ROUNDS = 5


def main():
    from seeded import kernel_source, seeded_all_faults

    from epicycle.codegen.compile import CFLAGS, TEMPLATES, kernel_cflags

    m, _, _, p, y = seeded_all_faults()
    k = m.module
    folder, module = kernel_source(m)
    cc = os.environ.get("CC", "gcc")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        y.tofile(tmp / "y.bin")
        p.tofile(tmp / "p.bin")
        exe = tmp / "rk_share"
        # the kernel with a variant's flags (kernel_cflags), the loop with the runtime's
        subprocess.run([cc, *kernel_cflags(k.ISA), f"-I{folder}", "-c", str(folder / f"{module}.c"),
                        "-o", str(tmp / "kernel.o")], check=True)
        subprocess.run([cc, *CFLAGS, f"-I{TEMPLATES}", str(ROOT / "bench" / "rk_share.c"),
                        str(TEMPLATES / "rk.c"), str(tmp / "kernel.o"), "-o", str(exe), "-lm"],
                       check=True)
        kernel_us = min(timeit.repeat(lambda: k.rhs_repeat(0.1, y, p, 10000), number=3,
                                      repeat=7)) / 30000 * 1e6
        for name, method in k.RK_METHODS.items():
            out = subprocess.run([str(exe), str(tmp / "y.bin"), str(tmp / "p.bin"),
                                  str(k.N_STATES), str(k.N_PARAMS), str(k.N_PREPARED),
                                  str(method), "0.1", "0.3", "2000", str(ROUNDS)],
                                 check=True, capture_output=True, text=True).stdout
            r = json.loads(out)
            if r["status"] != 0 or r["written"] != 2000:
                raise SystemExit(f"{name}: the run stopped early: {r}")
            rows.append((name, r, r["nfev"] * kernel_us * 1e-6 / r["wall_s"]))
    print(f"{Path(k.path).name}: {k.N_STATES} states, {k.N_PREPARED} prepared values")
    print(f"kernel flags: {' '.join(kernel_cflags(k.ISA))}; loop (rk.c) flags: {' '.join(CFLAGS)}")
    print(f"kernel at the seeded state, C loop: {kernel_us:.3f} us")
    print("\n| method | wall, 0.2 s | rhs calls | kernel share, timed in the run | "
          "estimate: calls x kernel at one state / wall |\n|---|---|---|---|---|")
    for name, r, est in rows:
        print(f"| {name} | {r['wall_s']:.3f} s | {r['nfev']} | **{r['kernel_share']:.3f}** | "
              f"{est:.3f} |")
    for name, r, _ in rows:
        print(f"RATIO kernel share of {name} (target >= 0.80): {r['kernel_share']:.3f}")


if __name__ == "__main__":
    main()
