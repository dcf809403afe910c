"""Compiler flags measured, not assumed: the kernel of one variant under each flag set.

The constant-mesh variant with every fault kind on planet 1 (70 states) is built once;
its generated kernel source is then compiled with each flag set below and

1. **per call, side by side in one process** (``bench/kernel_ab.c``: every flag set's
   kernel linked into one program under its own symbol names, timed round robin, best
   of 500 rounds): rhs and Jacobian values at the seeded state of the test suite, and a
   bitwise comparison with the baseline (``-O3``) over 300 states;
2. **end to end**: 0.2 s simulated with the compiled dopri5 (``bench/rk_share.c`` with
   the template ``rk.c`` at the project's flags, as in the runtime, and the kernel at the
   flag set's), flag sets interleaved over three rounds, best kept; the recorded
   trajectory compared bit for bit (checksum) with the baseline's.

Machine speed drifts (up to 2-4x between phases on this machine): only the ratios of
part 1 are safe; part 2's are per round and move with the drift.

Run: ``.venv/bin/python bench/bench_flags.py`` (about 2 minutes once the variant is built).
"""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

FLAG_SETS = {
    "-O3 (the baseline)": ["-O3"],
    "-O2": ["-O2"],
    "-O3 -march=x86-64-v3 -ffp-contract=off (default on x86-64-v3 CPUs)":
        ["-O3", "-march=x86-64-v3", "-ffp-contract=off"],
    "-O3 -march=native (FMA contraction on)": ["-O3", "-march=native"],
    "-O3 -march=native -ffp-contract=off": ["-O3", "-march=native", "-ffp-contract=off"],
}
"""``-ffp-contract=off`` keeps the wider instruction set but forbids fusing a multiply and
an add into one FMA, the one change of rounding -march brings."""

ROUNDS = 3


def main():
    from seeded import kernel_source, seeded_all_faults

    from epicycle.codegen.compile import CFLAGS, TEMPLATES

    m, _, _, p, y = seeded_all_faults()
    k = m.module
    folder, module = kernel_source(m)
    src = folder / f"{module}.c"
    cc = os.environ.get("CC", "gcc")
    base = [f for f in CFLAGS if not f.startswith("-O")]
    names = list(FLAG_SETS)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        y.tofile(tmp / "y.bin")
        p.tofile(tmp / "p.bin")
        objs, gcc_s = [], {}
        for i, name in enumerate(names):
            obj = tmp / f"s{i}.o"
            ren = [f"-D{s}=s{i}_{s[3:]}" for s in ("ep_rhs", "ep_jac", "ep_outputs", "ep_prepare")]
            ren += [f"-D{s}=s{i}_{s}" for s in ("ep_abi", "ep_sizes", "ep_code_hash", "ep_isa",
                                                "ep_jac_indices", "ep_jac_indptr",
                                                "ep_prep_deps")]
            t0 = time.perf_counter()
            subprocess.run([cc, *base, *FLAG_SETS[name], *ren, f"-I{folder}", "-c", str(src),
                            "-o", str(obj)], check=True)
            gcc_s[name] = time.perf_counter() - t0
            objs.append(obj)
            # the same kernel alone, for the end-to-end harness
            subprocess.run([cc, *base, *FLAG_SETS[name], f"-I{folder}", "-c", str(src), "-o",
                            str(tmp / f"k{i}.o")], check=True)
            subprocess.run([cc, *CFLAGS, f"-I{TEMPLATES}", str(ROOT / "bench" / "rk_share.c"),
                            str(TEMPLATES / "rk.c"), str(tmp / f"k{i}.o"), "-o",
                            str(tmp / f"rk{i}"), "-lm"], check=True)
        ab = tmp / "kernel_ab"
        subprocess.run([cc, "-O2", f"-DNSETS={len(names)}", f"-DNSTATES={k.N_STATES}",
                        f"-DNNZ={k.NNZ}", f"-DNPREP={max(k.N_PREPARED, 1)}",
                        str(ROOT / "bench" / "kernel_ab.c"), *map(str, objs), "-o", str(ab),
                        "-lm"], check=True)
        out = subprocess.run([str(ab), str(tmp / "y.bin"), str(tmp / "p.bin"), str(k.N_PARAMS)],
                             check=True, capture_output=True, text=True).stdout
        per_call = [json.loads(line) for line in out.splitlines()]
        e2e = {}
        for _ in range(ROUNDS):
            for i, name in enumerate(names):
                r = json.loads(subprocess.run(
                    [str(tmp / f"rk{i}"), str(tmp / "y.bin"), str(tmp / "p.bin"),
                     str(k.N_STATES), str(k.N_PARAMS), str(k.N_PREPARED), "1", "0.1", "0.3",
                     "2000", "1"], check=True, capture_output=True, text=True).stdout)
                if name not in e2e or r["wall_s"] < e2e[name]["wall_s"]:
                    e2e[name] = r
    ref = per_call[0]
    print(f"{module}: {k.N_STATES} states, {k.NNZ} Jacobian values; base flags "
          f"{' '.join(base)}")
    print("\n| flags | gcc | rhs per call | Jacobian values | ratio to -O3 (rhs, Jacobian) | "
          "identical to -O3 (300 states; 0.2 s trajectory) | dopri5, 0.2 s | kernel share "
          "of dopri5 (timed in the run) |\n|---|---|---|---|---|---|---|---|")
    for i, name in enumerate(names):
        r, e = per_call[i], e2e[name]
        same_traj = e["checksum"] == e2e[names[0]]["checksum"]
        end_diff = max(abs(a - b) / max(abs(b), 1e-300)
                       for a, b in zip(e["end"], e2e[names[0]]["end"]))
        nd = r["states_differing"]
        same_calls = "yes" if nd == 0 else f"no ({nd} states)"
        same_run = "yes" if same_traj else f"no (end {end_diff:.1e} relative)"
        print(f"| {name} | {gcc_s[name]:.1f} s | {r['rhs_us']:.3f} us | {r['jac_us']:.3f} us | "
              f"{r['rhs_us'] / ref['rhs_us']:.2f}, {r['jac_us'] / ref['jac_us']:.2f} | "
              f"{same_calls}; {same_run} | {e['wall_s']:.3f} s | {e['kernel_share']:.3f} |")
    for i, name in enumerate(names):
        print(f"RATIO {name} / -O3: rhs {per_call[i]['rhs_us'] / ref['rhs_us']:.2f}, Jacobian "
              f"{per_call[i]['jac_us'] / ref['jac_us']:.2f}")


if __name__ == "__main__":
    main()
