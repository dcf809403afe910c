"""DSP benchmark: the whole pipeline on 100 000 and 1 000 000 samples, time per step;
``epicycle diagnose`` end to end on 1 000 000 samples (a fixed-axis bearing with its
defaults LP + MED + EMD, and a planetary gearbox with LP + envelope and a healthy
reference); and PyEMD's default stopping criteria against the bounded Cauchy rule.

Run: ``.venv/bin/python bench/bench_dsp.py`` (about 2 minutes).
Targets: pipeline under 5 s for 1e5 samples and under 60 s for 1e6; ``diagnose`` of 1e6
samples under 30 s.
"""

from __future__ import annotations

import multiprocessing as mp
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))


def _pyemd_default(n, q):
    from PyEMD import EMD
    from test_dsp_synthetic import gear_plus_bearing
    x, _ = gear_plus_bearing(np.random.default_rng(1), n=n)
    t0 = time.perf_counter()
    EMD().emd(x, max_imf=8)
    q.put(time.perf_counter() - t0)


def pyemd_default_time(n, limit=120.0):
    q = mp.Queue()
    p = mp.Process(target=_pyemd_default, args=(n, q))
    p.start()
    p.join(limit)
    if p.is_alive():
        p.terminate()
        return None
    return q.get()


def diagnose_rows(gear_plus_bearing, fs):
    """``diagnose`` end to end on files of 1e6 samples (the read, the pipeline, the
    assessment of every family)."""
    import tempfile

    from epicycle.diagnose import diagnose
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        x, _ = gear_plus_bearing(np.random.default_rng(2), n=1_000_000, noise=0.1)
        ref, _ = gear_plus_bearing(np.random.default_rng(3), n=1_000_000, noise=0.1)
        np.save(f"{tmp}/x.npy", x)
        np.save(f"{tmp}/ref.npy", ref)
        t0 = time.perf_counter()
        out = diagnose(f"{tmp}/x.npy", fs=fs, rpm=60 * 87.3 / 5.4152)
        rows.append(("diagnose, fixed-axis bearing (LP + MED + EMD), 1e6 samples",
                     f"{time.perf_counter() - t0:.2f} s  [{out['timings_s']}]"))
        t0 = time.perf_counter()
        out = diagnose(f"{tmp}/x.npy", fs=fs, teeth=(21, 33, 87), bearing="6204", planets=3,
                       carrier_rpm=253.5, reference=f"{tmp}/ref.npy")
        rows.append(("diagnose, planetary with a healthy reference (LP + envelope), 1e6 samples",
                     f"{time.perf_counter() - t0:.2f} s  [{out['timings_s']}]"))
    return rows


def main():
    from test_dsp_synthetic import FS, gear_plus_bearing

    from epicycle.dsp import benchmark, emd

    rows = []
    for n in (100_000, 1_000_000):
        x, _ = gear_plus_bearing(np.random.default_rng(0), n=n, noise=0.1)
        t0 = time.perf_counter()
        res = benchmark(x, fs=FS)
        total = time.perf_counter() - t0
        steps = ", ".join(f"{k} {v:.2f} s" for k, v in res.timings.items())
        rows.append((f"pipeline (LP + MED + EMD + envelope), {n} samples",
                     f"{total:.2f} s  [{steps}]"))
        t0 = time.perf_counter()
        benchmark(x, fs=FS, band="kurtogram")
        rows.append((f"pipeline with kurtogram instead of EMD, {n} samples",
                     f"{time.perf_counter() - t0:.2f} s"))
    rows += diagnose_rows(gear_plus_bearing, FS)
    for n in (10_000, 100_000):
        x, _ = gear_plus_bearing(np.random.default_rng(1), n=n)
        t0 = time.perf_counter()
        emd(x, max_imfs=8)
        ours = time.perf_counter() - t0
        dflt = pyemd_default_time(n)
        rows.append((f"EMD {n} samples: Cauchy rule, <= 10 sifts / PyEMD defaults",
                     f"{ours:.2f} s / " + (f"{dflt:.2f} s" if dflt is not None
                                            else "> 120 s (stopped)")))
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:{width}s}  {v}")


if __name__ == "__main__":
    main()
