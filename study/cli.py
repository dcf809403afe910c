"""``epicycle study``: build, simulate (Dask), analyse, report."""

from __future__ import annotations

import time
from pathlib import Path


def check_resolution(scen) -> None:
    """Refuse records too short to resolve the lines the study reads (before any work):
    the rule of :func:`epicycle.dsp.peaks.check_resolution` (the diagnosis's too), with
    the closest distinct lines the single-ball faults' ``l f_cg^c`` sidebands."""
    from epicycle.dsp.peaks import check_resolution as rule
    from epicycle.simulation.run import frequencies
    for _, sc in scen:
        sim = sc.data["simulation"]
        rule(int(round(sim["duration"] * sim["fs"])), sim["fs"], frequencies(sc)["f_cg_c"],
             "f_cg^c, the cage sidebands", flag=f"--duration {sim['duration']:g}")


def check_scheduler(address: str, timeout: float = 5.0) -> None:
    """Refuse a scheduler address that is malformed or does not answer, before any work."""
    import socket
    from urllib.parse import urlsplit
    if not address.strip():
        raise ValueError("--scheduler '' is empty: give an address tcp://HOST:PORT, or drop "
                         "--scheduler to run on a local cluster")
    try:
        u = urlsplit(address if "://" in address else f"tcp://{address}")
        host, port = u.hostname, u.port
    except ValueError:
        host = port = None
        u = urlsplit("tcp://")
    if u.scheme not in ("tcp", "tls") or not host or not port:
        raise ValueError(f"--scheduler {address!r} must be an address tcp://HOST:PORT")
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as exc:
        raise ValueError(f"--scheduler {address}: no scheduler answers there ({exc.strerror or exc}"
                         "); start one with `dask scheduler` or drop --scheduler") from None


def check_run_args(args) -> None:
    """The options every run on the cluster takes (study, sweep): ``--workers``, ``-o``
    and ``--scheduler``, checked before any work."""
    from epicycle.files import check_output_folder

    from .runner import MAX_LOCAL_WORKERS
    if args.workers is not None and not 1 <= args.workers <= MAX_LOCAL_WORKERS:
        raise ValueError(f"--workers {args.workers} must be in 1..{MAX_LOCAL_WORKERS} (worker "
                         "processes of the local cluster)")
    check_output_folder(args.output, flag="-o")
    if args.scheduler is not None:
        check_scheduler(args.scheduler)


def cmd_study(args) -> int:
    from .report import write_report
    from .runner import run_study
    from .scenarios import build_realisations, build_scenarios

    t0 = time.perf_counter()
    for name in ("duration", "run_in"):
        v = getattr(args, name)
        if v is not None and not (v == v and v >= 0 and v != float("inf")):
            raise ValueError(f"--{name.replace('_', '-')} {v!r} must be a finite number of seconds >= 0")
    check_run_args(args)
    scen = build_scenarios(full=args.full, duration=args.duration, run_in=args.run_in,
                           mesh=args.mesh)
    real = [] if args.no_realisations else build_realisations(duration=args.duration,
                                                              run_in=args.run_in, mesh=args.mesh)
    check_resolution(scen + real)
    out = Path(args.output)
    results = out / "results"
    manifest = run_study(scen + real, results, workers=args.workers, scheduler=args.scheduler,
                         progress=not args.quiet)
    t_sim = time.perf_counter() - t0
    failed = {k: v for k, v in manifest.items() if v["status"] != "complete"}
    descs = [d for d, _ in scen]
    t1 = time.perf_counter()
    path = write_report(descs, results, out / "report", scenario_data=True,
                        real_descs=[d for d, _ in real], timings={
        "scenarios": f"{len(scen)} + {len(real)} realisations ({len(failed)} failed)",
        "workers": args.scheduler or f"LocalCluster, {args.workers} processes",
        "build + simulation wall time": f"{t_sim:.1f} s"})
    total = len(scen) + len(real)
    print(f"study: {total - len(failed)}/{total} scenarios complete ({len(real)} of them "
          f"realisations) in {t_sim:.1f} s; "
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
    p.add_argument("--duration", type=float,
                   help="recorded seconds (default 8 s: study.scenarios.STUDY_DURATION)")
    p.add_argument("--no-realisations", action="store_true",
                   help="skip the realisation sets (the coupling readings then come from the "
                        "study's own records only)")
    p.add_argument("--run-in", type=float, help="run-in seconds (default: the scenario's)")
    p.add_argument("--mesh", choices=["square-wave", "geometry"], help="[mesh] stiffness of "
                   "every scenario (default: the default scenario's square wave; geometry: "
                   "the potential-energy stiffness of the gears, docs/model.md)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_study)
