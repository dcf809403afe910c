"""DSP benchmark: the whole pipeline on 100 000 and 1 000 000 samples, time per step;
and PyEMD's default stopping criteria against the bounded Cauchy rule.

Run: ``.venv/bin/python bench/bench_dsp.py`` (about 2 minutes).
Targets: pipeline under 5 s for 1e5 samples and under 60 s for 1e6.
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
    for n in (10_000, 100_000):
        x, _ = gear_plus_bearing(np.random.default_rng(1), n=n)
        t0 = time.perf_counter()
        emd(x, max_imfs=8)
        ours = time.perf_counter() - t0
        dflt = pyemd_default_time(n)
        rows.append((f"EMD {n} samples: Cauchy rule, <= 50 sifts / PyEMD defaults",
                     f"{ours:.2f} s / " + (f"{dflt:.2f} s" if dflt is not None
                                            else "> 120 s (stopped)")))
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:{width}s}  {v}")


if __name__ == "__main__":
    main()
