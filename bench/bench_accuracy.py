"""Is the integration tolerance enough?  The outer-spall scenario is run with the default
rtol and with half of it (atol halved too); the envelope spectrum of the carrier IAS is
compared at the characteristic lines (BPFO^c harmonics and their f_o^c sidebands, and the
three largest lines).

Run: ``.venv/bin/python bench/bench_accuracy.py`` (about 2 minutes).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def main(duration=1.0):
    from epicycle.dsp import envelope_spectrum
    from epicycle.simulation import scenario as scn
    from epicycle.simulation.integrate import integrate, kinematic_state, static_equilibrium
    from epicycle.simulation.run import frequencies, prepare

    sc = scn.load(ROOT / "scenarios" / "default.toml").with_overrides(
        scenario={"name": "outer_spall"},
        faults=[{"kind": "outer_spall", "planet": 1, "depth": 10e-6, "width": 0.05}])
    opts, values, tables, model, p = prepare(sc)
    y0, _ = static_equilibrium(model, p, kinematic_state(model, values))
    fr = frequencies(sc)
    spectra = {}
    for rtol, scale in ((1e-6, 1.0), (5e-7, 0.5)):
        r = integrate(model, p, y0, t_start=0.0, t_end=0.3 + duration, record_from=0.3,
                      fs=10000, rtol=rtol, atol_scale=scale, progress=False)
        w = r.y[:, model.state_index("u_th_carrier")]
        f, a, _ = envelope_spectrum(w - w.mean(), fs=10000)
        spectra[rtol] = (f, a)
        print(f"rtol {rtol:g}: {r.stats['nfev']} rhs calls, {r.stats['wall_s']:.1f} s wall")
    f, a1 = spectra[1e-6]
    _, a2 = spectra[5e-7]
    lines = [k * fr["bpfo_c"] + l * fr["f_o_c"] for k in (1, 2, 3) for l in (-1, 0, 1)]
    df = f[1] - f[0]
    worst = 0.0
    for c in lines:
        i = int(round(c / df))
        j = i - 2 + int(np.argmax(a1[i - 2:i + 3]))
        rel = abs(a1[j] - a2[j]) / a1[j]
        worst = max(worst, rel)
        print(f"line {c:7.2f} Hz: amplitude {a1[j]:.4e} vs {a2[j]:.4e} (rtol halved): "
              f"{100 * rel:.3f} %")
    top = np.argsort(a1[1:])[-3:] + 1
    for j in top:
        print(f"largest line {f[j]:7.2f} Hz: {100 * abs(a1[j] - a2[j]) / a1[j]:.3f} %")
    print(f"WORST relative change of a characteristic line: {100 * worst:.3f} %")


if __name__ == "__main__":
    main()
