"""Study throughput: the same scenarios on 1 and on 2 Dask workers (LocalCluster), side by
side in one run.  Target: 2 workers >= 1.8 x the throughput of 1.

Run: ``.venv/bin/python bench/bench_study.py`` (about 6 minutes).
"""

from __future__ import annotations

import tempfile
import time


def main(n=8, duration=1.5):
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
    # the machine's own limit for this workload, without Dask: the same integration in one
    # process, then in two processes at once
    import subprocess
    import sys
    code = ("import time\n"
            "from epicycle.simulation import scenario as scn\n"
            "from epicycle.simulation.run import prepare\n"
            "from epicycle.simulation.integrate import integrate, kinematic_state, "
            "static_equilibrium\n"
            "sc = scn.load('scenarios/default.toml')\n"
            "o, v, t, m, p = prepare(sc)\n"
            "y0, _ = static_equilibrium(m, p, kinematic_state(m, v))\n"
            "t0 = time.perf_counter()\n"
            "integrate(m, p, y0, t_start=0, t_end=1.0, record_from=0, fs=10000, progress=False)\n"
            "print(time.perf_counter() - t0)\n")
    from pathlib import Path
    root = Path(__file__).resolve().parent.parent

    def launch():
        return subprocess.Popen([sys.executable, "-c", code], cwd=root, stdout=subprocess.PIPE,
                                text=True)
    solo = float(launch().communicate()[0])
    pair = [launch(), launch()]
    both = [float(x.communicate()[0]) for x in pair]
    print(f"bare processes, 1 s simulated: alone {solo:.2f} s, two at once {both[0]:.2f} s and "
          f"{both[1]:.2f} s: machine limit of the throughput ratio {2 * solo / max(both):.2f}")


if __name__ == "__main__":
    main()
