"""The scheduler's efficiency: Dask with 2 workers against 2 bare processes, same tasks.

Both run the study's task (``study.runner.run_task``: simulate into a private temporary
folder, return the file's bytes) and the client lands every result
(``runner.land_result``: atomic write, verified), so the difference is the scheduling,
serialisation and transfer of Dask against a ``multiprocessing`` pool.  Both sides are
warm (processes started, the variant loaded by one task each) before the clock starts;
the two are measured alternately, ROUNDS times, best of each kept.  This machine's two
vCPUs do not scale floating-point work past about 1.4x, so the ratio measures the
scheduler, not the hardware.

Run: ``.venv/bin/python bench/bench_scheduler.py [--tasks N] [--duration S]`` (about 3
minutes).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import tempfile
import time
from pathlib import Path

ROUNDS = 3


def _one(args):
    from epicycle.study.runner import run_task
    return run_task(*args)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tasks", type=int, default=12)
    ap.add_argument("--duration", type=float, default=0.5, help="simulated seconds per task")
    ap.add_argument("--profile", action="store_true", help="keep Dask's statistical profiler on "
                    "(the study turns it off: study.runner.WORKER_CONFIG)")
    args = ap.parse_args()
    import dask

    from epicycle.study.runner import WORKER_CONFIG
    if not args.profile:
        dask.config.set(WORKER_CONFIG)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from distributed import Client, LocalCluster, wait

    from epicycle.study.runner import land_result, prebuild
    from epicycle.study.scenarios import build_scenarios
    scen = [x for x in build_scenarios(duration=args.duration, run_in=0.05)
            if x[0]["group"] in ("single", "healthy")]
    scen = (scen * (args.tasks // len(scen) + 1))[:args.tasks]
    prebuild(scen)
    tasks = [(f"{d['id']}-{i}", sc.data, sc.content_hash) for i, (d, sc) in enumerate(scen)]
    warm = [tasks[0], tasks[1]]
    one = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
    times = {"bare processes": [], "dask": []}
    with tempfile.TemporaryDirectory() as tmp, mp.get_context("spawn").Pool(2) as pool, \
            LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                         dashboard_address=None, silence_logs=40, env=one) as cluster, \
            Client(cluster) as client:
        out = Path(tmp)
        list(pool.imap_unordered(_one, warm))
        wait([client.submit(_one, t, pure=False) for t in warm])
        for _ in range(ROUNDS):
            t0 = time.perf_counter()
            for rec in pool.imap_unordered(_one, tasks):
                land_result(out, rec)
            times["bare processes"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            from distributed import as_completed
            futs = [client.submit(_one, t, pure=False) for t in tasks]
            for fut in as_completed(futs):
                land_result(out, fut.result())
                fut.release()
            times["dask"].append(time.perf_counter() - t0)
        size = sum(p.stat().st_size for p in out.glob("*.h5")) / len(list(out.glob("*.h5")))
    print(f"{len(tasks)} tasks of {args.duration:g} s simulated each (+0.05 s run-in), result "
          f"files of {size / 1e6:.1f} MB, 2 processes / 2 workers x 1 thread, {ROUNDS} rounds "
          "alternating")
    for k, v in times.items():
        print(f"  {k:15s} best {min(v):.2f} s ({len(tasks) / min(v):.2f} tasks/s); all "
              f"{', '.join(f'{x:.2f}' for x in v)}")
    print(f"  Dask profiler {'on' if args.profile else 'off'}")
    eff = min(times["bare processes"]) / min(times["dask"])
    print(f"RATIO Dask throughput / bare processes (target >= 0.95): {eff:.3f}")


if __name__ == "__main__":
    main()
