"""Simulation benchmark: wall time per simulated second, per integrator, for the default
healthy and all-faults scenarios; the error of each against a tight reference; the share
of time inside the generated code; and the same short run with a lambdify-numpy RHS.

Run: ``.venv/bin/python bench/bench_simulation.py`` (about 8 minutes).
Targets: the default integrator spends >= 50 % of its time in generated code; a run is
>= 100 x faster than with the lambdify baseline; a compiled loop is kept only if it beats
the best scipy path by >= 3 x at equal accuracy.

"In generated code" counts calls x the cost of one call of the C kernel (timed in a C
loop, ``rhs_repeat``; the Jacobian through its Python wrapper, which overstates it) over
the wall time.  For the compiled loops the remainder is the Runge-Kutta arithmetic of
``rk.c``, which is compiled into the same module: their whole wall time is in the
generated extension.  The error is max |y - y_ref| / atol over the recorded samples,
y_ref from scipy's DOP853 at rtol 1e-11.
"""

from __future__ import annotations

import time
import timeit
from pathlib import Path

import numpy as np
import sympy as sp

ROOT = Path(__file__).resolve().parent.parent


def per_call(fn, number):
    return min(timeit.repeat(fn, number=number, repeat=3)) / number


def main(sim_time=0.2):
    from scipy.integrate import solve_ivp

    from epicycle.model import build
    from epicycle.simulation import scenario as scn
    from epicycle.simulation.integrate import (
        COMPILED,
        INTEGRATORS,
        _atol,
        integrate,
        kinematic_state,
        static_equilibrium,
    )
    from epicycle.simulation.run import prepare

    base = scn.load(ROOT / "scenarios" / "default.toml")
    faulty = base.with_overrides(scenario={"name": "all_faults"}, faults=[
        {"kind": "inner_waviness", "planet": 1, "amp0": 0.0, "amp": 8e-6, "order": 20},
        {"kind": "outer_waviness", "planet": 1, "amp0": 0.0, "amp": 8e-6, "order": 20},
        {"kind": "ball_waviness", "planet": 1, "amp0": 0.0, "amp": 8e-6, "order": 20},
        {"kind": "inner_spall", "planet": 1, "depth": 10e-6, "width": 0.05},
        {"kind": "outer_spall", "planet": 1, "depth": 10e-6, "width": 0.05},
        {"kind": "ball_spall", "planet": 1, "depth": 10e-6, "width": 0.3}])
    rows = []
    for label, sc in (("healthy", base), ("all faults", faulty)):
        opts, values, tables, model, p = prepare(sc)
        y0, _ = static_equilibrium(model, p, kinematic_state(model, values))
        n_c = 200000
        t0 = time.perf_counter()
        model.module.rhs_repeat(0.0, y0, p, n_c)
        t_rhs = (time.perf_counter() - t0) / n_c
        t_rhs_py = per_call(lambda: model.rhs(0.0, y0, p), 20000)
        t_jac = per_call(lambda: model.jac(0.0, y0, p), 5000)
        atol = _atol(model)
        t_rec = np.arange(int(round(sim_time * 10000))) / 10000
        ref = solve_ivp(model.rhs, (0.0, sim_time), y0, method="DOP853", rtol=1e-11,
                        atol=atol * 1e-5, args=(p,), t_eval=t_rec)
        walls = {}
        for method in INTEGRATORS:
            r = integrate(model, p, y0, t_start=0.0, t_end=sim_time, record_from=0.0, fs=10000,
                          method=method, rtol=1e-6, progress=False, chunk=sim_time)
            wall = r.stats["wall_s"]
            walls[method] = wall
            err = np.max(np.abs(r.y - ref.y.T) / atol)
            inside = r.stats["nfev"] * t_rhs + r.stats.get("njev", 0) * t_jac
            rows.append((f"{label}: {method}", f"{wall / sim_time:7.2f} s per simulated s, "
                         f"error {err:7.1f} atol, {r.stats['nfev']} rhs + "
                         f"{r.stats.get('njev', 0)} jac calls, "
                         f"{100 * inside / wall:5.1f} % in generated code"))
        best = min((m for m in walls if m not in COMPILED), key=walls.get)
        rows.append((f"{label}: best scipy ({best}) / dopri5",
                     f"{walls[best] / walls['dopri5']:.1f} x (target >= 3 at equal accuracy)"))
        if label != "healthy":
            continue
        # lambdify-numpy baseline on a short run (the same odeint path)
        system = build(opts)
        d = system.derive()
        params = list(system.parameters().values())
        args = d.state + [q.symbol for q in params] + [sp.Symbol("t")]
        mods = system.numeric_modules(tables)
        f_np = sp.lambdify(args, list(d.rhs), modules=mods)
        keys = list(d.jacobian)
        j_np = sp.lambdify(args, [d.jacobian[k] for k in keys], modules=mods)
        pv = [values[q.name] for q in params]
        n = len(d.state)
        rows_i = np.array([k[0] for k in keys])
        cols_i = np.array([k[1] for k in keys])

        class Lambdified:
            n_states = n
            states = model.states

            @staticmethod
            def rhs(t, y, _p):
                return np.asarray(f_np(*y, *pv, t), dtype=float)

            @staticmethod
            def jac(t, y, _p):
                J = np.zeros((n, n))
                J[rows_i, cols_i] = np.asarray(j_np(*y, *pv, t), dtype=float)
                return J

        short = 0.005
        for method, peer in (("odeint", "odeint"), ("dopri5", "RK45")):
            t0 = time.perf_counter()
            if peer == "odeint":
                integrate(Lambdified, p, y0, t_start=0.0, t_end=short, record_from=0.0,
                          fs=10000, method="odeint", rtol=1e-6, progress=False, chunk=short)
            else:      # the same formulas and step control, scipy's Python loop
                solve_ivp(Lambdified.rhs, (0.0, short), y0, method="RK45", rtol=1e-6,
                          atol=_atol(model), args=(p,), t_eval=np.arange(50) / 10000)
            wall_np = time.perf_counter() - t0
            t0 = time.perf_counter()
            integrate(model, p, y0, t_start=0.0, t_end=short, record_from=0.0, fs=10000,
                      method=method, rtol=1e-6, progress=False, chunk=short)
            wall_gen = time.perf_counter() - t0
            rows.append((f"healthy: {short} s run, lambdify-numpy {peer} / generated {method}",
                         f"{wall_np:.1f} s / {wall_gen:.4f} s = RATIO {wall_np / wall_gen:.0f} "
                         "(target >= 100)"))
        rows.append(("generated rhs per call: C kernel / through the Python wrapper",
                     f"{t_rhs * 1e6:.2f} us / {t_rhs_py * 1e6:.2f} us"))
        rows.append(("generated jacobian per call (dense, through the wrapper)",
                     f"{t_jac * 1e6:.2f} us"))
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:{width}s}  {v}")


if __name__ == "__main__":
    main()
