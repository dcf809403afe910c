"""``epicycle study``: build, simulate (Dask), analyse, report."""

from __future__ import annotations

import time
from pathlib import Path


def cmd_study(args) -> int:
    from .report import write_report
    from .runner import run_study
    from .scenarios import build_scenarios

    t0 = time.perf_counter()
    scen = build_scenarios(full=args.full, duration=args.duration, run_in=args.run_in)
    out = Path(args.output)
    results = out / "results"
    manifest = run_study(scen, results, workers=args.workers, scheduler=args.scheduler,
                         progress=not args.quiet)
    t_sim = time.perf_counter() - t0
    failed = {k: v for k, v in manifest.items() if v["status"] != "complete"}
    descs = [d for d, _ in scen]
    t1 = time.perf_counter()
    path = write_report(descs, results, out / "report", scenario_data=True, timings={
        "scenarios": f"{len(scen)} ({len(failed)} failed)",
        "workers": args.scheduler or f"LocalCluster, {args.workers} processes",
        "build + simulation wall time": f"{t_sim:.1f} s"})
    print(f"study: {len(scen) - len(failed)}/{len(scen)} scenarios complete in {t_sim:.1f} s; "
          f"report {path} written in {time.perf_counter() - t1:.1f} s; total "
          f"{time.perf_counter() - t0:.1f} s")
    for k, v in failed.items():
        print(f"  failed: {k}: {v.get('message', v['status'])}")
    return 1 if failed else 0


def register(sub):
    p = sub.add_parser("study", help="run the paper's study (and --full: the 49 combinations)")
    p.add_argument("--full", action="store_true", help="add the 49 distributed x localized cases")
    p.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes")
    p.add_argument("--scheduler", help="address of an existing Dask scheduler")
    p.add_argument("-o", "--output", default=".", help="output folder (results/ and report/)")
    p.add_argument("--duration", type=float, help="recorded seconds (default: the scenario's 2 s)")
    p.add_argument("--run-in", type=float, help="run-in seconds (default: the scenario's)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_study)
