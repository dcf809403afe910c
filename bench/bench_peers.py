"""Per-call and end-to-end side by side: epicycle's generated code against its peers.

The same derived expressions (the constant-mesh variant with every fault kind on planet
1: 70 states, 1017 Jacobian values) through:

* epicycle: the generated C kernel through the shared runtime, with and without ``out=``,
  and the batched ``rhs_many`` (per state);
* JiTCODE (``jitcode``) with symengine's CSE passed as helpers, parameters as
  ``control_pars`` (its default compiler flags, ``-Ofast -march=native``);
* numba ``@njit`` of the same CSE'd expressions, writing into preallocated arrays;
* symengine's LLVM ``Lambdify`` with ``cse=True``, the Hertz law as
  ``Piecewise((d**1.5, d > 0), (0, True))``.

Every path is first checked against the generated values (rhs and Jacobian, relative
to the largest value); a path that disagrees stops the bench.  Then per-call times
(best of 5) and the end-to-end time of 0.2 s simulated with dopri5 (epicycle's compiled
loop; JiTCODE's scipy ``dopri5`` on its compiled rhs; the generated rhs through scipy's
``solve_ivp(RK45)`` for reference).  The peers are the optional ``bench`` extra
(``pip install -e '.[bench]'``); a missing one is reported and skipped.

Run: ``.venv/bin/python bench/bench_peers.py`` (about 3 minutes; JiTCODE's build is
most of it).
"""

from __future__ import annotations

import importlib.util
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np
import symengine as se
import sympy as sp

ROOT = Path(__file__).resolve().parent.parent
ROUNDS = 15
"""Interleaved rounds of per-call timing (each path once per round; best of the rounds),
so that the machine's speed drifting over the run moves every path alike."""


def best(fn, number, repeat=5):
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


HZ15, HZ15D = sp.Function("HZ15"), sp.Function("HZ15D")


def spall_closed_form(u, w, tap, deriv=False):
    """The Tukey spall profile of ``epicycle.model.symbols.Spall`` (or its derivative) as a
    sympy Piecewise of the wrapped angle (for the peers, which cannot call ``ep_spall``)."""
    x = (u - 2 * sp.pi * sp.floor(u / (2 * sp.pi))) / w
    half = tap / 2
    if deriv:
        rise = sp.pi / (2 * half * w) * sp.sin(sp.pi * x / half)
        fall = -sp.pi / (2 * half * w) * sp.sin(sp.pi * (1 - x) / half)
        flat = sp.Integer(0)
    else:
        rise = (1 - sp.cos(sp.pi * x / half)) / 2
        fall = (1 - sp.cos(sp.pi * (1 - x) / half)) / 2
        flat = sp.Integer(1)
    return sp.Piecewise((0, x > 1), (rise, x < half), (fall, x > 1 - half), (flat, True))


def closed_form(expr):
    """Named functions -> closed forms every peer compiles (as a symengine expression).

    The Hertz law becomes ``Piecewise((d**1.5, d > 0), (0, True))`` (the closed form
    ``((d + |d|)/2)**1.5`` is distributed by symengine so that an open contact rounds
    slightly negative and LLVM returns NaN).  It is put in on the symengine side: in
    sympy, a Piecewise around an argument holding the spall's Piecewise folds into one
    condition per branch combination.
    """
    from epicycle.model.symbols import Hertz15, Hertz15D, Spall, SpallD

    spall = spall_closed_form

    e = se.sympify(expr.replace(Hertz15, HZ15).replace(Hertz15D, HZ15D)
                   .replace(Spall, lambda u, w, tap: spall(u, w, tap))
                   .replace(SpallD, lambda u, w, tap: spall(u, w, tap, True)))
    law = {"HZ15": lambda d: se.Piecewise((d ** se.Rational(3, 2), d > 0), (0, True)),
           "HZ15D": lambda d: se.Piecewise((se.sqrt(d), d > 0), (0, True))}
    sub = {f: law[f.get_name()](f.args[0]) for f in e.atoms(se.FunctionSymbol)
           if f.get_name() in law}
    return e.xreplace(sub) if sub else e


def rel(a, b):
    a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def numba_source(name, reps, outs, n_y, n_p):
    """Python source of ``name(t, y, p, out)`` from CSE'd sympy expressions."""
    from sympy.printing.pycode import pycode
    lines = [f"def {name}(t, y, p, out):"]
    lines += [f"    y{i} = y[{i}]" for i in range(n_y)]
    lines += [f"    p{i} = p[{i}]" for i in range(n_p)]
    for sym, e in reps:
        lines.append(f"    {sym} = {pycode(e, fully_qualified_modules=True)}")
    for i, e in enumerate(outs):
        lines.append(f"    out[{i}] = {pycode(e, fully_qualified_modules=True)}")
    return "\n".join(lines) + "\n"


def main():
    from seeded import seeded_all_faults

    m, system, v, p, y = seeded_all_faults()
    d = system.derive()
    params = list(system.parameters().values())
    assert np.array_equal(p, [v[q.name] for q in params]), "packed parameters are not in order"
    n, n_p = len(d.state), len(params)
    keys = sorted(d.jacobian, key=lambda ij: (ij[1], ij[0]))   # CSC order, as JAC_INDICES
    ref_rhs, ref_jac = m.rhs(0.1, y, p), m.jac_values(0.1, y, p)
    t_sym = sp.Symbol("t")
    rows, e2e = [], {}

    # ---- epicycle ------------------------------------------------------------------------
    out, jout = np.empty(n), np.empty(len(keys))
    ys = np.tile(y, (1000, 1))
    ts = np.full(1000, 0.1)
    outs = np.empty_like(ys)
    calls = {"epicycle": {
        "rhs": (lambda: m.rhs(0.1, y, p), 20000, 1),
        "rhs out=": (lambda: m.rhs(0.1, y, p, out), 20000, 1),
        "rhs_many (per state)": (lambda: m.module.rhs_many(ts, ys, p, outs), 20, 1000),
        "kernel in a C loop": (lambda: m.module.rhs_repeat(0.1, y, p, 10000), 2, 10000),
        "jac values": (lambda: m.jac_values(0.1, y, p), 10000, 1),
        "jac values out=": (lambda: m.jac_values(0.1, y, p, jout), 10000, 1)}}

    # the CSE'd expressions every peer gets (symengine's cse, as the generated code)
    state_se = [se.Symbol(f"y{i}") for i in range(n)]
    par_se = [se.Symbol(f"p{i}") for i in range(n_p)]
    to_se = dict(zip([se.sympify(s) for s in d.state], state_se))
    to_se.update(zip([se.sympify(q.symbol) for q in params], par_se))
    t0 = time.perf_counter()
    rhs_se = [closed_form(e).xreplace(to_se) for e in d.rhs]
    jac_se = [closed_form(d.jacobian[k]).xreplace(to_se) for k in keys]
    t_se = se.Symbol("t")
    if se.sympify(t_sym) != t_se:
        raise AssertionError("time symbol")
    rows.append(("closed forms for the peers", f"{time.perf_counter() - t0:.1f} s"))

    # ---- symengine LLVM, cse=True ----------------------------------------------------------
    try:
        t0 = time.perf_counter()
        args = state_se + par_se + [t_se]
        f_llvm = se.Lambdify(args, rhs_se, backend="llvm", cse=True, opt_level=3)
        j_llvm = se.Lambdify(args, jac_se, backend="llvm", cse=True, opt_level=3)
        rows.append(("symengine LLVM build (cse=True)", f"{time.perf_counter() - t0:.1f} s"))
        xa = np.concatenate([y, p, [0.1]])
        err = (rel(f_llvm(xa), ref_rhs), rel(j_llvm(xa), ref_jac))
        rows.append(("symengine LLVM agreement (rhs, jac)", f"{err[0]:.1e}, {err[1]:.1e}"))
        if max(err) > 1e-12:
            raise AssertionError(f"symengine LLVM computes other numbers: {err}")
        calls["symengine LLVM (cse)"] = {"rhs": (lambda: f_llvm(xa), 20000, 1),
                                         "jac values": (lambda: j_llvm(xa), 10000, 1)}
    except ImportError as exc:   # pragma: no cover - symengine without LLVM
        rows.append(("symengine LLVM", f"unavailable ({exc})"))

    # ---- numba of the CSE'd expressions ----------------------------------------------------
    if importlib.util.find_spec("numba") is None:
        rows.append(("numba", "unavailable (pip install -e '.[bench]')"))
    else:
        import numba
        t0 = time.perf_counter()
        src = []
        for name, exprs in (("rhs", rhs_se), ("jac", jac_se)):
            reps, red = se.cse(exprs)
            src.append(numba_source(name, [(sp.Symbol(str(a)), sp.sympify(b)) for a, b in reps],
                                    [sp.sympify(e) for e in red], n, n_p))
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "peer_numba.py"
            path.write_text("import math\n\n" + "\n\n".join(src))
            spec = importlib.util.spec_from_file_location("peer_numba", path)
            mod = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(mod)
        f_nb, j_nb = numba.njit(mod.rhs), numba.njit(mod.jac)
        o1, o2 = np.empty(n), np.empty(len(keys))
        f_nb(0.1, y, p, o1)
        j_nb(0.1, y, p, o2)
        rows.append(("numba build (first calls)", f"{time.perf_counter() - t0:.1f} s"))
        err = (rel(o1, ref_rhs), rel(o2, ref_jac))
        rows.append(("numba agreement (rhs, jac)", f"{err[0]:.1e}, {err[1]:.1e}"))
        if max(err) > 1e-12:
            raise AssertionError(f"numba computes other numbers: {err}")
        calls["numba njit (cse)"] = {"rhs out=": (lambda: f_nb(0.1, y, p, o1), 20000, 1),
                                     "jac values out=": (lambda: j_nb(0.1, y, p, o2), 10000, 1)}

    # ---- JiTCODE with CSE helpers ----------------------------------------------------------
    if importlib.util.find_spec("jitcode") is None:
        rows.append(("JiTCODE", "unavailable (pip install -e '.[bench]')"))
    else:
        from jitcode import jitcode
        from jitcode import t as jt
        from jitcode import y as jy
        t0 = time.perf_counter()
        sub = {state_se[i]: jy(i) for i in range(n)}
        sub[t_se] = jt
        reps, red = se.cse(rhs_se)
        helpers = [(a, b.xreplace(sub)) for a, b in reps]
        ode = jitcode([e.xreplace(sub) for e in red], helpers=helpers, n=n,
                      control_pars=par_se, verbose=False)
        with tempfile.TemporaryDirectory() as tmp:
            ode.generate_f_C(simplify=False, do_cse=False, chunk_size=100)
            ode.compile_C(modulename="peer_jitcode", omp=False)
            ode.set_integrator("dopri5", nsteps=10 ** 9, interpolate=False, rtol=1e-6,
                               atol=1e-9)
            ode.set_parameters(*p)
            ode.set_initial_value(y, 0.1)
            f_jc = ode.f
            rows.append(("JiTCODE build (CSE helpers)", f"{time.perf_counter() - t0:.1f} s"))
            err = rel(f_jc(0.1, y), ref_rhs)
            rows.append(("JiTCODE agreement (rhs)", f"{err:.1e}"))
            if err > 1e-12:
                raise AssertionError(f"JiTCODE computes other numbers: {err}")
            calls["JiTCODE (cse helpers)"] = {"rhs": (lambda: f_jc(0.1, y), 20000, 1)}
            # end to end: 0.2 s simulated from the same state, dopri5 at rtol 1e-6
            t_out = 0.1 + np.arange(1, 2001) / 1e4
            t0 = time.perf_counter()
            for tt in t_out:
                ode.integrate(tt)
            e2e["JiTCODE dopri5 (scipy ode, compiled rhs)"] = time.perf_counter() - t0
            y_jc = ode.y.copy()

    # ---- end to end, epicycle ---------------------------------------------------------------
    from scipy.integrate import solve_ivp
    t_out = 0.1 + np.arange(1, 2001) / 1e4
    atol = np.full(n, 1e-9)
    t0 = time.perf_counter()
    rk = m.module.RungeKutta("dopri5", 0.1, y, p, 1e-6, atol)
    y_rk, status = rk.advance(float(t_out[-1]), t_out)
    e2e["epicycle dopri5 (compiled loop)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    sol = solve_ivp(lambda t, yy: m.rhs(t, yy, p), (0.1, float(t_out[-1])), y, method="RK45",
                    rtol=1e-6, atol=1e-9, t_eval=t_out)
    e2e["generated rhs through solve_ivp(RK45)"] = time.perf_counter() - t0
    if "JiTCODE dopri5 (scipy ode, compiled rhs)" in e2e:
        rows.append(("end states, JiTCODE vs epicycle dopri5 (relative)",
                     f"{rel(y_jc, y_rk[-1]):.1e}"))
    rows.append(("end states, solve_ivp vs epicycle dopri5 (relative)",
                 f"{rel(sol.y[:, -1], y_rk[-1]):.1e}"))

    # ---- per call, interleaved: every path once per round, best of ROUNDS ---------------------
    timing = {path: {c: float("inf") for c in cs} for path, cs in calls.items()}
    for _ in range(ROUNDS):
        for path, cs in calls.items():
            for c, (fn, number, per) in cs.items():
                sec = timeit.timeit(fn, number=number) / number / per
                timing[path][c] = min(timing[path][c], sec)

    # ---- report ------------------------------------------------------------------------------
    print(f"{m.meta['module']}: {n} states, {len(keys)} Jacobian values, {n_p} parameters")
    for k, val in rows:
        print(f"  {k}: {val}")
    print("\n| path | call | per call |\n|---|---|---|")
    for path, calls in timing.items():
        for call, sec in calls.items():
            print(f"| {path} | {call} | {sec * 1e6:.3f} us |")
    print("\n| end to end, 0.2 s simulated, rtol 1e-6 | wall |\n|---|---|")
    for k, sec in e2e.items():
        print(f"| {k} | {sec:.3f} s |")
    ep = timing["epicycle"]
    print()
    if "JiTCODE (cse helpers)" in timing:
        jc = timing["JiTCODE (cse helpers)"]["rhs"]
        print(f"RATIO rhs per call, epicycle / JiTCODE-with-CSE (target <= 0.8): "
              f"{ep['rhs'] / jc:.2f} (with out=: {ep['rhs out='] / jc:.2f})")
    if "numba njit (cse)" in timing:
        nb = timing["numba njit (cse)"]["jac values out="]
        print(f"RATIO Jacobian values per call, epicycle / numba (target <= 0.8): "
              f"{ep['jac values'] / nb:.2f} (with out=: {ep['jac values out='] / nb:.2f})")
    if "symengine LLVM (cse)" in timing:
        ll = timing["symengine LLVM (cse)"]
        print(f"RATIO per call, symengine LLVM (cse) / epicycle: rhs {ll['rhs'] / ep['rhs']:.2f}, "
              f"Jacobian {ll['jac values'] / ep['jac values']:.2f}")
    print(f"C kernel share of epicycle's rhs call: {ep['kernel in a C loop'] / ep['rhs']:.2f}")


if __name__ == "__main__":
    main()
