"""Study throughput: the same scenarios on 1 and on 2 Dask workers (LocalCluster), side by
side in one run.  Target: 2 workers >= 1.8 x the throughput of 1.

Run: ``.venv/bin/python bench/bench_study.py`` (about 4 minutes).
"""

from __future__ import annotations

import tempfile
import time


def main(n=8, duration=0.6):
    from epicycle.study.runner import prebuild, run_study
    from epicycle.study.scenarios import build_scenarios

    scen = build_scenarios(duration=duration, run_in=0.1)[:n]
    prebuild(scen)
    times = {}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            m = run_study(scen, tmp, workers=workers, progress=False)
            times[workers] = time.perf_counter() - t0
            assert all(v["status"] == "complete" for v in m.values())
        print(f"{workers} worker(s): {n} scenarios in {times[workers]:.1f} s "
              f"({n / times[workers] * 60:.1f} scenarios/min)")
    print(f"RATIO throughput 2 workers / 1 worker: {times[1] / times[2]:.2f} (target >= 1.8)")


if __name__ == "__main__":
    main()
