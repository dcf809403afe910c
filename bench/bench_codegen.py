"""Benchmark of the generated code against the naive and the best peer paths.

Measured side by side in one run, on the default 3-planet, 8-ball model with every fault
kind present:

* generated C kernel through the shared runtime (``epicycle.codegen``);
* ``sympy.lambdify`` with numpy (the path a user writes first), named functions given
  as Python functions;
* symengine's LLVM ``Lambdify`` of the same expressions (named functions rewritten as
  closed-form Piecewise/Abs expressions, which LLVM compiles).

The LLVM peer cannot index a runtime table, so the side-by-side comparison uses the
``mesh = "constant"`` variant; the tabulated-mesh variant's generated timing is printed
as well.  Also: cold and warm build times, generated code size.

Run: ``.venv/bin/python bench/bench_codegen.py`` (about 3 minutes).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np
import symengine as se
import sympy as sp

ROOT = Path(__file__).resolve().parent.parent


def _best(fn, number, repeat=5):
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def main():
    from epicycle.codegen.variants import ALL_FAULTS, get_variant
    from epicycle.model import ModelOptions, build
    from epicycle.model.reference import default_tables
    sys.path.insert(0, str(ROOT / "tests"))
    from test_codegen import random_state, random_values  # seeded helpers of the test suite

    rng = np.random.default_rng(7)
    report = []

    # ---- build times: cold in an empty folder, warm = the no-op second build ----------
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, EPICYCLE_GENERATED_DIR=tmp)
        code = ("from epicycle.codegen.variants import get_variant, ALL_FAULTS\n"
                "from epicycle.model import ModelOptions\n"
                "m = get_variant(ModelOptions(faults=ALL_FAULTS), verbose=True)\n")
        t0 = time.perf_counter()
        cold = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, check=True)
        t_cold = time.perf_counter() - t0
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                       check=True)
        t_warm_load = time.perf_counter() - t0
    subprocess.run([sys.executable, str(ROOT / "codegen" / "build.py")], check=True,
                   capture_output=True)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, str(ROOT / "codegen" / "build.py")], check=True,
                   capture_output=True)
    t_noop = time.perf_counter() - t0
    report.append(("cold build, all-faults variant (process wall time)", f"{t_cold:.1f} s"))
    report.append(("load of an already built variant (process wall time)", f"{t_warm_load:.2f} s"))
    report.append(("second `python codegen/build.py`, nothing changed", f"{t_noop:.2f} s"))
    print(cold.stdout)
    for k, val in report:
        print(f"{k}  {val}", flush=True)

    # ---- per-call timings ---------------------------------------------------------------
    from epicycle.model import features
    for mesh in ("constant", "table"):
        opts = ModelOptions(faults=ALL_FAULTS, mesh=mesh)
        if mesh == "constant":   # the LLVM peer cannot index a runtime table: the sites
            # whose kind reads none (the geometric tooth crack's factor is a table)
            opts = ModelOptions(faults=tuple(s for s in ALL_FAULTS
                                             if not features.get(s.kind).tables(s, opts)),
                                mesh=mesh)
        m = get_variant(opts)
        system = build(opts)
        d = system.derive()
        v, tabs = random_values(system, rng)
        if mesh == "table":   # the default mesh tables, the kinds' own tables after them
            tabs = list(default_tables()) + list(tabs[2:])
        p = m.pack(v, tabs)
        y = random_state(system, rng)
        t_rhs = _best(lambda: m.rhs(0.1, y, p), 20000)
        t_jac = _best(lambda: m.jac_values(0.1, y, p), 5000)
        t_jacd = _best(lambda: m.jac(0.1, y, p), 5000)
        size = sum((m.folder / f).stat().st_size for f in os.listdir(m.folder)
                   if f.endswith((".c", ".h")))
        report.append((f"[{mesh} mesh] generated source size (kernel .c/.h)",
                       f"{size / 1024:.0f} KiB, {m.meta['jacobian']['nnz']} Jacobian nonzeros"))
        report.append((f"[{mesh} mesh] generated rhs per call", f"{t_rhs * 1e6:.2f} us"))
        report.append((f"[{mesh} mesh] generated jacobian per call (CSC values)",
                       f"{t_jac * 1e6:.2f} us"))
        report.append((f"[{mesh} mesh] generated jacobian per call (dense)",
                       f"{t_jacd * 1e6:.2f} us"))
        if mesh != "constant":
            continue
        params = list(system.parameters().values())
        args = d.state + [q.symbol for q in params] + [sp.Symbol("t")]
        x = list(y) + [v[q.name] for q in params] + [0.1]
        check_rhs = m.rhs(0.1, y, p)
        # lambdify-numpy: the naive path
        mods = system.numeric_modules(tabs)
        t0 = time.perf_counter()
        f_np = sp.lambdify(args, list(d.rhs), modules=mods)
        keys = sorted(d.jacobian, key=lambda ij: (ij[1], ij[0]))
        j_np = sp.lambdify(args, [d.jacobian[k] for k in keys], modules=mods)
        t_lam_build = time.perf_counter() - t0
        assert np.allclose(np.asarray(f_np(*x), float), check_rhs, rtol=1e-9, atol=1e-9)
        t_np_rhs = _best(lambda: f_np(*x), 50, 3)
        t_np_jac = _best(lambda: j_np(*x), 10, 3)
        # symengine LLVM Lambdify: the best peer available here
        t0 = time.perf_counter()
        # the peers' one closed form (bench/bench_peers.py): the Hertz law as a Piecewise,
        # since ((d + |d|)/2)**1.5 rounds slightly negative for an open contact and the
        # LLVM backend returns NaN there
        from bench_peers import closed_form
        rhs_cf = [closed_form(e) for e in d.rhs]
        jac_cf = [closed_form(d.jacobian[k]) for k in keys]
        se_args = [se.sympify(a) for a in args]
        # cse=True returns NaN with Piecewise here (symengine 0.15 LLVM backend); measured
        # without it, which is the peer's best working configuration
        f_llvm = se.Lambdify(se_args, rhs_cf, backend="llvm", cse=False, opt_level=3)
        j_llvm = se.Lambdify(se_args, jac_cf, backend="llvm", cse=False, opt_level=3)
        t_llvm_build = time.perf_counter() - t0
        xa = np.array(x, dtype=float)
        def rel(a, b):
            a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
            return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))

        err_rhs = rel(f_llvm(xa), check_rhs)
        err_jac = rel(j_llvm(xa), m.jac_values(0.1, y, p))
        report.append(("LLVM vs generated, max |difference| / max |value| (rhs, jac)",
                       f"{err_rhs:.1e}, {err_jac:.1e}"))
        if not max(err_rhs, err_jac) <= 1e-9:   # NaN included: a peer computing NaN fails
            raise AssertionError(f"the LLVM peer computes other numbers ({err_rhs}, {err_jac})")
        t_llvm_rhs = _best(lambda: f_llvm(xa), 20000)
        t_llvm_jac = _best(lambda: j_llvm(xa), 5000)
        report += [
            ("lambdify-numpy rhs per call", f"{t_np_rhs * 1e6:.0f} us"),
            ("lambdify-numpy jacobian per call", f"{t_np_jac * 1e6:.0f} us"),
            ("symengine LLVM rhs per call", f"{t_llvm_rhs * 1e6:.2f} us"),
            ("symengine LLVM jacobian per call", f"{t_llvm_jac * 1e6:.2f} us"),
            ("lambdify build / LLVM build time", f"{t_lam_build:.1f} s / {t_llvm_build:.1f} s"),
            ("RATIO rhs: lambdify-numpy / generated (target >= 500)", f"{t_np_rhs / t_rhs:.0f}"),
            ("RATIO jac: lambdify-numpy / generated (target >= 500)", f"{t_np_jac / t_jac:.0f}"),
            ("RATIO rhs: LLVM / generated (target >= 1)", f"{t_llvm_rhs / t_rhs:.2f}"),
            ("RATIO jac: LLVM / generated (target >= 1)", f"{t_llvm_jac / t_jac:.2f}"),
        ]
    width = max(len(k) for k, _ in report)
    for k, val in report:
        print(f"{k:{width}s}  {val}")
    return report


if __name__ == "__main__":
    main()
