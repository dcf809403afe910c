"""``epicycle diagnose FILE``: the benchmark pipeline on a measured signal."""

from __future__ import annotations

import json
from pathlib import Path

from epicycle.kinematics import CATALOGUE, bearing_frequencies

from .bands import DETECTION_DB, FaultSpec, rank_faults
from .io import read_signal, resolve
from .pipeline import benchmark

BEARINGS = CATALOGUE  # (ball diameter, pitch diameter, balls), shared with the model

def diagnose(path, *, channel=None, fs=None, rpm=None, bearing="6205", geometry=None,
             band="emd", tolerance=0.02, threshold_db=DETECTION_DB, figures=None):
    """Run the pipeline on a file and rank inner/outer/ball/cage faults.

    Returns a dict (the ``--json`` output).
    """
    meas = read_signal(path, channel=channel)
    fs = resolve(fs, meas.fs, "fs", path)
    rpm = resolve(rpm, meas.rpm, "rpm", path)
    if geometry is not None:
        d_ball, d_pitch, n_balls = geometry
    else:
        if bearing not in BEARINGS:
            raise ValueError(f"--bearing {bearing!r} unknown; known: {sorted(BEARINGS)} (or give "
                             "--geometry D_BALL D_PITCH N_BALLS)")
        d_ball, d_pitch, n_balls = BEARINGS[bearing]
    fr = rpm / 60.0
    bf = bearing_frequencies(d_ball, d_pitch, int(n_balls), f_inner=fr, f_outer=0.0)
    faults = [FaultSpec("inner", bf.bpfi, fr, 3, 2), FaultSpec("outer", bf.bpfo, 0.0, 3, 0),
              FaultSpec("ball", bf.bsf2, bf.cage, 3, 2), FaultSpec("cage", bf.cage, 0.0, 3, 0)]
    res = benchmark(meas.signal, fs=fs, band=band)
    ranking = rank_faults(res.frequencies, res.squared_spectrum, faults, tolerance=tolerance,
                          threshold_db=threshold_db)
    out = {
        "file": str(path), "channel": meas.channel, "fs": fs, "rpm": rpm, "band": band,
        "detection_threshold_db": threshold_db, "tolerance": tolerance,
        "characteristic_hz": {"bpfi": bf.bpfi, "bpfo": bf.bpfo, "bsf2": bf.bsf2,
                              "ftf": bf.cage, "shaft": fr},
        "ranking": [{"fault": r.fault, "score": round(r.score, 3),
                     "frequency_hz": round(r.frequency_hz, 4), "detected": r.detected,
                     "expected_hz": next(f.frequency for f in faults if f.name == r.fault)}
                    for r in ranking],
        "timings_s": {k: round(v, 3) for k, v in res.timings.items()},
    }
    if figures:
        from .plots import plot_envelope_spectrum, plot_pipeline
        folder = Path(figures)
        folder.mkdir(parents=True, exist_ok=True)
        stem = Path(path).stem
        out["figures"] = [
            str(plot_pipeline(res, folder / f"{stem}_pipeline.png", max_time_s=0.5)),
            str(plot_envelope_spectrum(res.frequencies, res.squared_spectrum, faults,
                                       ranking=ranking, title=f"{stem}: squared envelope spectrum",
                                       path=folder / f"{stem}_envelope.png",
                                       unit="squared-envelope amplitude"))]
    return out


def cmd_diagnose(args) -> int:
    geometry = None
    if args.geometry:
        d_ball, d_pitch, n = args.geometry
        geometry = (float(d_ball), float(d_pitch), int(n))
    out = diagnose(args.file, channel=args.channel, fs=args.fs, rpm=args.rpm,
                   bearing=args.bearing, geometry=geometry, band=args.band,
                   tolerance=args.tolerance, threshold_db=args.threshold_db,
                   figures=args.figures)
    if args.json:
        print(json.dumps(out, indent=1))
        return 0
    print(f"{out['file']} [{out['channel']}], fs = {out['fs']:g} Hz, {out['rpm']:g} rpm, "
          f"band isolation: {out['band']}")
    print(f"{'fault':8s} {'score (dB)':>10s} {'line (Hz)':>10s} {'expected':>9s}  detected")
    for r in out["ranking"]:
        print(f"{r['fault']:8s} {r['score']:10.1f} {r['frequency_hz']:10.2f} "
              f"{r['expected_hz']:9.2f}  {'yes' if r['detected'] else 'no'}")
    for f in out.get("figures", []):
        print(f"figure: {f}")
    return 0


def register(sub):
    p = sub.add_parser("diagnose", help="envelope diagnosis of a measured bearing signal")
    p.add_argument("file")
    p.add_argument("--channel")
    p.add_argument("--fs", type=float, help="sampling rate, Hz (if the file does not say)")
    p.add_argument("--rpm", type=float, help="shaft speed, rpm (if the file does not say)")
    p.add_argument("--bearing", default="6205", help=f"catalogue bearing: {sorted(BEARINGS)}")
    p.add_argument("--geometry", nargs=3, metavar=("D_BALL", "D_PITCH", "N_BALLS"),
                   help="bearing geometry instead of --bearing (same length unit)")
    p.add_argument("--band", choices=["emd", "kurtogram"], default="emd")
    p.add_argument("--tolerance", type=float, default=0.02, help="relative slip tolerance")
    p.add_argument("--threshold-db", type=float, default=DETECTION_DB)
    p.add_argument("--figures", help="folder for the figures")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_diagnose)
