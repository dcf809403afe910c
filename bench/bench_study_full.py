"""The study with its realisations, end to end, on a LocalCluster: what ``epicycle study``
(the README's main job after the build) costs, phase by phase.

Target (issue 21): the study with its realisation sets (84 scenarios of 8.3 s simulated:
the paper's 24 and 4 x 15 realisations) and its analysis (line evidence, coupling
readings, controls, report) in at most 15 minutes on 2 workers of this machine.  Printed
side by side: the simulation and the analysis, and their sum against the budget.

Run: ``.venv/bin/python bench/bench_study_full.py [--workers 2] [-o DIR]`` (about 15
minutes; ``-o`` keeps the results and the report).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

BUDGET_S = 15 * 60


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("-o", "--output", help="keep results/ and report/ here (default: a temporary folder)")
    args = ap.parse_args(argv)
    from epicycle.study.report import write_report
    from epicycle.study.runner import prebuild, run_study
    from epicycle.study.scenarios import build_realisations, build_scenarios

    scen, real = build_scenarios(), build_realisations()
    prebuild(scen + real)   # the build is the README's first command, not the study's
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.output or tmp)
        t0 = time.perf_counter()
        m = run_study(scen + real, out / "results", workers=args.workers, progress=False)
        t_sim = time.perf_counter() - t0
        assert all(v["status"] == "complete" for v in m.values()), m
        t1 = time.perf_counter()
        write_report([d for d, _ in scen], out / "results", out / "report",
                     real_descs=[d for d, _ in real])
        t_rep = time.perf_counter() - t1
    n = len(scen) + len(real)
    print(f"simulation: {n} scenarios on {args.workers} workers in {t_sim:.1f} s "
          f"({t_sim / n * args.workers:.1f} s per scenario per worker)")
    print(f"analysis and report: {t_rep:.1f} s")
    print(f"RATIO study with realisations / 15-minute budget: {(t_sim + t_rep) / BUDGET_S:.2f} "
          f"({t_sim + t_rep:.0f} s; target <= 1)")


if __name__ == "__main__":
    main()
