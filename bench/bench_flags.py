"""Compiler flags measured, not assumed: -O2 against -O3 (the default) and -march=native
(with and without FMA contraction).

Each flag set builds the same variant (every fault kind on planet 1, constant mesh: 70
states) in its own folder, in its own process, then times, side by side in one run:
the C kernel in a C loop (``rhs_repeat``), the Jacobian values through the wrapper,
and 0.2 s simulated with the compiled dopri5.  The results of each flag set are compared
with -O2's: bitwise, and as the largest relative difference.

Run: ``.venv/bin/python bench/bench_flags.py`` (about 4 minutes: five builds, then
three interleaved rounds of timing).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

FLAG_SETS = {"-O2": ["-O2"], "-O3 (default)": ["-O3"], "-O2 -march=native": ["-O2", "-march=native"],
             "-O3 -march=native": ["-O3", "-march=native"],
             "-O3 -march=native -ffp-contract=off": ["-O3", "-march=native", "-ffp-contract=off"]}
"""``-ffp-contract=off`` keeps the native instruction set (AVX2 here) but forbids fusing a
multiply and an add into one FMA, the one change of rounding -march=native brings."""

CHILD = r"""
import json, sys, time, timeit
import numpy as np
import epicycle.codegen.compile as comp
opt = json.loads(sys.argv[1])
comp.CFLAGS = [f for f in comp.CFLAGS if not f.startswith("-O")] + opt
from epicycle.codegen.build import ALL_FAULTS, get_variant
from epicycle.model import ModelOptions, build
sys.path.insert(0, sys.argv[3] + "/tests")
from test_codegen import random_state, random_values
rng = np.random.default_rng(7)
opts = ModelOptions(faults=ALL_FAULTS, mesh="constant")
t0 = time.perf_counter()
m = get_variant(opts)
t_build = time.perf_counter() - t0
system = build(opts)
v, _ = random_values(system, rng)
p = m.pack(v, [])
y = random_state(system, rng)
best = lambda f, n: min(timeit.repeat(f, number=n, repeat=7)) / n
jout = np.empty(m.module.NNZ)
t_out = 0.1 + np.arange(1, 2001) / 1e4
stats = {}
def run():
    rk = m.module.RungeKutta("dopri5", 0.1, y, p, 1e-6, np.full(m.n_states, 1e-9))
    out = rk.advance(float(t_out[-1]), t_out)[0]
    stats.update(rk.stats)
    return out
res = {"build_s": t_build,
       "kernel_us": best(lambda: m.module.rhs_repeat(0.1, y, p, 10000), 30) / 10000 * 1e6,
       "jac_us": best(lambda: m.jac_values(0.1, y, p, jout), 20000) * 1e6,
       "dopri5_s": min(timeit.repeat(run, number=1, repeat=3))}
res["nfev"] = stats["nfev"]
np.savez(sys.argv[2], rhs=m.rhs(0.1, y, p), jac=m.jac_values(0.1, y, p), end=run()[-1])
print(json.dumps(res))
"""


ROUNDS = 3
"""Each flag set's process runs once per round, flag sets interleaved; the best of the
rounds is kept (the first round also builds, and its build time is reported)."""


def main():
    results, arrays = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for rnd in range(ROUNDS):
            for i, (name, flags) in enumerate(FLAG_SETS.items()):
                env = dict(os.environ, EPICYCLE_GENERATED_DIR=str(Path(tmp) / f"gen{i}"))
                npz = Path(tmp) / f"r{i}.npz"
                proc = subprocess.run([sys.executable, "-c", CHILD, json.dumps(flags), str(npz),
                                       str(ROOT)], env=env, capture_output=True, text=True)
                if proc.returncode != 0:
                    raise SystemExit(f"{name}: failed\n{proc.stderr[-2000:]}")
                r = json.loads(proc.stdout.strip().splitlines()[-1])
                if rnd == 0:
                    results[name] = r
                    arrays[name] = dict(np.load(npz))
                else:
                    for k in ("kernel_us", "jac_us", "dopri5_s"):
                        results[name][k] = min(results[name][k], r[k])
    base = arrays["-O2"]
    print("| flags | build | kernel rhs | Jacobian values | dopri5, 0.2 s | kernel share of "
          "dopri5 (estimate: calls x kernel at one state / wall; bench_rk.py times it in the "
          "run) | identical to -O2 | largest relative difference (rhs, jac, end state) |")
    print("|---|---|---|---|---|---|---|---|")
    for name, r in results.items():
        a = arrays[name]
        same = all(np.array_equal(a[k], base[k]) for k in base)
        diff = [float(np.max(np.abs(a[k] - base[k])) / np.max(np.abs(base[k]))) for k in
                ("rhs", "jac", "end")]
        print(f"| {name} | {r['build_s']:.1f} s | {r['kernel_us']:.3f} us | {r['jac_us']:.3f} us "
              f"| {r['dopri5_s']:.3f} s | {r['nfev'] * r['kernel_us'] * 1e-6 / r['dopri5_s']:.2f} "
              f"| {'yes' if same else 'no'} | "
              f"{diff[0]:.1e}, {diff[1]:.1e}, {diff[2]:.1e} |")
    o2 = results["-O2"]
    for name, r in results.items():
        print(f"RATIO {name} / -O2: kernel {r['kernel_us'] / o2['kernel_us']:.2f}, Jacobian "
              f"{r['jac_us'] / o2['jac_us']:.2f}, dopri5 {r['dopri5_s'] / o2['dopri5_s']:.2f}")


if __name__ == "__main__":
    main()
