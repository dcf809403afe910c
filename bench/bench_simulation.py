"""Simulation benchmark: wall time per simulated second, per integrator, for the default
healthy and all-faults scenarios; the share of time inside the generated code; and the
same short run with a lambdify-numpy RHS and Jacobian for the ratio.

Run: ``.venv/bin/python bench/bench_simulation.py`` (about 6 minutes).
Targets: the default integrator spends >= 50 % of its time in generated code; a run is
>= 100 x faster than with the lambdify baseline.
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
    from epicycle.model import build
    from epicycle.simulation import scenario as scn
    from epicycle.simulation.integrate import INTEGRATORS, integrate, kinematic_state, static_equilibrium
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
        t_rhs = per_call(lambda: model.rhs(0.0, y0, p), 20000)
        t_jac = per_call(lambda: model.jac(0.0, y0, p), 5000)
        for method in INTEGRATORS:
            r = integrate(model, p, y0, t_start=0.0, t_end=sim_time, record_from=0.0, fs=10000,
                          method=method, rtol=1e-6, progress=False, chunk=sim_time)
            wall = r.stats["wall_s"]
            inside = r.stats["nfev"] * t_rhs + r.stats["njev"] * t_jac
            rows.append((f"{label}: {method}", f"{wall / sim_time:7.2f} s per simulated s, "
                         f"{r.stats['nfev']} rhs + {r.stats['njev']} jac calls, "
                         f"{100 * inside / wall:5.1f} % in generated code"))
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
        t0 = time.perf_counter()
        integrate(Lambdified, p, y0, t_start=0.0, t_end=short, record_from=0.0, fs=10000,
                  method="odeint", rtol=1e-6, progress=False, chunk=short)
        wall_np = time.perf_counter() - t0
        t0 = time.perf_counter()
        integrate(model, p, y0, t_start=0.0, t_end=short, record_from=0.0, fs=10000,
                  method="odeint", rtol=1e-6, progress=False, chunk=short)
        wall_gen = time.perf_counter() - t0
        rows.append((f"healthy: odeint, {short} s run, lambdify-numpy / generated",
                     f"{wall_np:.1f} s / {wall_gen:.3f} s = RATIO {wall_np / wall_gen:.0f} "
                     "(target >= 100)"))
        rows.append(("generated rhs / jacobian per call", f"{t_rhs * 1e6:.2f} us / "
                                                          f"{t_jac * 1e6:.2f} us"))
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:{width}s}  {v}")


if __name__ == "__main__":
    main()
