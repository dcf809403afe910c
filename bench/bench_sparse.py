"""Dense against sparse (derived pattern) Jacobian in scipy's BDF and Radau, side by side.

Run: ``.venv/bin/python bench/bench_sparse.py`` (about 1 minute).
"""

from __future__ import annotations

import time
from pathlib import Path

from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parent.parent


def main(t_end=0.03):
    from epicycle.simulation import scenario as scn
    from epicycle.simulation.integrate import _atol, kinematic_state, static_equilibrium
    from epicycle.simulation.run import prepare

    sc = scn.load(ROOT / "scenarios" / "default.toml")
    _, values, _, m, p = prepare(sc)
    y0, _ = static_equilibrium(m, p, kinematic_state(m, values))
    nnz = m.meta["jacobian"]["nnz"]
    print(f"Jacobian: {m.n_states} x {m.n_states}, {nnz} nonzeros "
          f"({100 * nnz / m.n_states ** 2:.0f} % dense)")
    for method in ("BDF", "Radau"):
        res = {}
        for kind, jac in (("dense", m.jac), ("sparse", m.jac_sparse)):
            t0 = time.perf_counter()
            sol = solve_ivp(m.rhs, (0, t_end), y0, method=method, jac=jac, args=(p,),
                            rtol=1e-6, atol=_atol(m))
            res[kind] = time.perf_counter() - t0
            assert sol.success
        print(f"{method}: dense {res['dense']:.2f} s, sparse {res['sparse']:.2f} s for {t_end} s "
              f"simulated: RATIO dense/sparse {res['dense'] / res['sparse']:.2f}")


if __name__ == "__main__":
    main()
