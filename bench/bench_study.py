"""Study throughput: the same scenarios on 1 and on 2 Dask workers (LocalCluster), side by
side in one run.  Target: 2 workers >= 1.8 x the throughput of 1.

Two reference measurements follow: the integration as bare processes (no Dask), and the
generated C kernel alone in a C loop, each run alone and then two at once; they show what
this machine's two cores give this workload whatever the scheduler.

Run: ``.venv/bin/python bench/bench_study.py`` (about 3 minutes).
"""

from __future__ import annotations

import tempfile
import time


def main(n=24, duration=2.0, run_in=0.3):
    from epicycle.study.runner import prebuild, run_study
    from epicycle.study.scenarios import build_scenarios

    scen = build_scenarios(duration=duration, run_in=run_in)[:n]   # the study's own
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
    # the same with nothing but the generated C kernel in a C loop (no Python, no solver,
    # no memory traffic): what two cores of this machine give floating-point-bound code
    code = ("import time, numpy as np\n"
            "from epicycle.simulation import scenario as scn\n"
            "from epicycle.simulation.run import prepare\n"
            "o, v, t, m, p = prepare(scn.load('scenarios/default.toml'))\n"
            "y = np.zeros(m.n_states)\n"
            "t0 = time.perf_counter()\n"
            "m.module.rhs_repeat(0.0, y, p, 3000000)\n"
            "print(time.perf_counter() - t0)\n")
    solo = float(launch().communicate()[0])
    pair = [launch(), launch()]
    both = [float(x.communicate()[0]) for x in pair]
    print(f"C kernel only (3e6 rhs calls in a C loop): alone {solo:.2f} s, two at once "
          f"{both[0]:.2f} s and {both[1]:.2f} s: ratio {2 * solo / max(both):.2f}")


if __name__ == "__main__":
    main()
