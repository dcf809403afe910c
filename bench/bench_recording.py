"""Cost of recording without aliasing: point samples (oversample = 1) against the
anti-aliased recorder (oversample = "auto": dense output at 5 x fs, Kaiser FIR,
decimation), side by side in one run, interleaved.

    .venv/bin/python bench/bench_recording.py [--repeat 3] [--duration 2.0]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import h5py


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--duration", type=float, default=2.0)
    args = ap.parse_args()
    from epicycle.simulation.run import simulate
    from epicycle.study.scenarios import build_scenarios
    sc = {d["id"]: s for d, s in build_scenarios(duration=args.duration)}["loc-outer"]
    modes = {"point samples": 1, "anti-aliased": "auto"}
    times = {k: [] for k in modes}
    with tempfile.TemporaryDirectory() as tmp:
        simulate(sc, Path(tmp) / "warm.h5", progress=False, duration=0.05)  # load the variant
        for _ in range(args.repeat):
            for name, ov in modes.items():
                path = Path(tmp) / f"{ov}.h5"
                t0 = time.perf_counter()
                simulate(sc.with_overrides(simulation={"oversample": ov}), path, progress=False,
                         force=True)
                times[name].append(time.perf_counter() - t0)
                with h5py.File(path, "r") as fh:
                    rec = json.loads(fh.attrs["recording"])
                    integ = json.loads(fh.attrs["integrator"])
        print(f"loc-outer, {args.duration:g} s recorded at 10 kHz (+0.3 s run-in), "
              f"{args.repeat} interleaved runs; last: {rec['filter']}")
        for name, ts in times.items():
            print(f"  {name:14s} best {min(ts):.2f} s, all {', '.join(f'{t:.2f}' for t in ts)}")
        ratio = min(times["anti-aliased"]) / min(times["point samples"])
        print(f"  anti-aliased / point samples (best of each): {ratio:.2f}; integrator wall "
              f"{integ['wall_s']:.2f} s of the last run")


if __name__ == "__main__":
    main()
