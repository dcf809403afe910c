"""``epicycle simulate`` and ``epicycle frequencies``."""

from __future__ import annotations

import json

from .integrate import INTEGRATORS


def cmd_simulate(args) -> int:
    from .run import simulate
    from .scenario import load
    # the flags enter before validation, through their keys' rules (so that
    # --allow-aliasing can admit a file that validation alone would refuse)
    over = {k: v for k, v in (("duration", args.duration), ("integrator", args.integrator),
                              ("rtol", args.rtol),
                              ("allow_aliasing", True if args.allow_aliasing else None))
            if v is not None}
    flags = ", ".join(f"--{k.replace('_', '-')} {v!r}" for k, v in over.items())
    sc = load(args.scenario, overrides={"simulation": over} if over else None, flags=flags)
    path = simulate(sc, args.output, progress=not args.quiet, variant=args.variant,
                    save_state=args.save_state, force=args.force)
    from .output import read_attrs
    a = read_attrs(path)
    st = a["integrator"]
    print(f"{sc.name}: wrote {path} ({a['duration']:g} s at {a['fs']:g} Hz after "
          f"{a['run_in']:g} s run-in; {st['method']}, {st['nfev']} rhs / {st['njev']} Jacobian "
          f"calls, {st['wall_s']:.1f} s wall)")
    return 0


def cmd_frequencies(args) -> int:
    from epicycle.kinematics import gear_fault_frequencies

    from .run import frequencies
    from .scenario import load
    sc = load(args.scenario)
    f = frequencies(sc)
    f.update(gear_fault_frequencies(f, sc.planets))
    keys = ["f_c", "f_o_c", "f_cg_c", "f_b_c", "bpfo_c", "bpfi_c", "bsf2_c", "f_mesh", "f_o",
            "f_s_c", "sun_tooth_c", "planet_tooth_c", "ring_tooth_c"]
    if args.json:
        print(json.dumps({k: f[k] for k in keys}, indent=1))
        return 0
    doc = {"f_c": "carrier rotation", "f_o_c": "outer race rel. carrier (eq. 29)",
           "f_cg_c": "cage rel. carrier (eq. 30)", "f_b_c": "ball spin (eq. 31)",
           "bpfo_c": "outer race defect (eq. 32)", "bpfi_c": "inner race defect (eq. 33)",
           "bsf2_c": "ball defect 2 f_b (eq. 34)", "f_mesh": "gear mesh", "f_o":
           "planet absolute rotation", "f_s_c": "sun rel. carrier (a sun tooth meets a planet)",
           "sun_tooth_c": "sun tooth fault, N (f_s - f_c): it meets the N planets in turn",
           "planet_tooth_c": "planet tooth fault, f_p - f_c: it meets sun and ring once each",
           "ring_tooth_c": "ring tooth fault, N f_c: each planet passes it"}
    for k in keys:
        print(f"{k:14s} {f[k]:10.4f} Hz  {doc[k]}")
    return 0


LINES_FMAX = 1e5
"""Highest ``--fmax`` of ``epicycle lines``, Hz."""

ALIAS_FS_MAX = 2e5
"""Highest ``--alias-fs`` of ``epicycle lines``, Hz: the model holds nothing above its
highest natural frequency (about 37 kHz), so a point-sampled record faster than this
folds none of its lines into the band (and listing the folds of ever higher mesh
harmonics would take ever longer)."""


def cmd_lines(args) -> int:
    from epicycle.lines import Bounds, aliases, scenario_catalogue

    from .scenario import load
    if args.fmax > LINES_FMAX:
        raise ValueError(f"--fmax {args.fmax:g} must be at most {LINES_FMAX:g} Hz (above the "
                         "model's highest natural frequencies no line is resolved)")
    if args.alias_fs is not None and args.alias_fs > ALIAS_FS_MAX:
        raise ValueError(f"--alias-fs {args.alias_fs:g} must be at most {ALIAS_FS_MAX:g} Hz (a "
                         "point-sampled record faster than that folds no line of the model)")
    sc = load(args.scenario)
    cat = scenario_catalogue(sc, frame=args.frame, bounds=Bounds(fmax=args.fmax))
    tiers = ("primary",) if args.tier == "primary" else ("primary", "combination")
    lines = sorted((ln for ln in cat.lines if ln.tier in tiers), key=lambda ln: ln.frequency)
    fold = aliases(cat.frequencies, args.alias_fs, fmax=args.fmax) if args.alias_fs else []
    if args.json:
        d = cat.as_dict()
        d["lines"] = [ln.as_dict() for ln in lines]
        d["families"] = {k: {"description": v.description,
                             "lines_hz": [round(ln.frequency, 6) for ln in v.lines]}
                         for k, v in cat.families.items()}
        d["aliases"] = [{"frequency_hz": v, "formula": t} for v, t in fold]
        print(json.dumps(d, indent=1))
        return 0
    f = cat.frequencies
    print(f"{sc.name}: {len(lines)} {args.tier} lines up to {args.fmax:g} Hz, {args.frame} "
          f"frame (f_o^c {f['f_o_c']:.4f}, f_cg^c {f['f_cg_c']:.4f}, f_b^c {f['f_b_c']:.4f}, "
          f"BPFI^c {f['bpfi_c']:.4f}, BPFO^c {f['bpfo_c']:.4f}, f_mesh {f['f_mesh']:.4f} Hz)")
    for name, fam in cat.families.items():
        print(f"  family {name}: {fam.description}")
    print(f"{'Hz':>10s}  {'family':14s} {'tier':11s} {'order':>5s}  formula")
    for ln in lines:
        print(f"{ln.frequency:10.3f}  {ln.family:14s} {ln.tier:11s} {ln.order:5d}  {ln.formula}")
    if fold:
        print(f"point-sampled at {args.alias_fs:g} Hz, these lines above fs/2 fold into the band:")
        for v, t in fold:
            print(f"{v:10.3f}  {t}")
    return 0


def _positive(text):
    v = float(text)
    if not (v > 0 and v < float("inf")):
        raise ValueError
    return v


def register(sub):
    p = sub.add_parser("simulate", help="simulate a scenario TOML file into HDF5")
    p.add_argument("scenario")
    p.add_argument("-o", "--output", required=True, help="result file (HDF5); an existing one "
                   "is replaced only with --force")
    p.add_argument("--force", action="store_true", help="replace an existing output file")
    p.add_argument("--allow-aliasing", action="store_true", help="accept fs below 2.56 x the "
                   "mesh frequency (simulation.allow_aliasing)")
    p.add_argument("--duration", type=float, help="recorded length, s (overrides the file)")
    p.add_argument("--integrator", choices=list(INTEGRATORS))
    p.add_argument("--rtol", type=float)
    p.add_argument("--variant", help="compiled variant: minimal or all-faults "
                   "(simulation.scenario.VARIANTS)")
    p.add_argument("--save-state", action="store_true", help="also store the full state")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_simulate)
    p = sub.add_parser("lines", help="the line catalogue of a scenario: where its gearbox and "
                       "faults put lines, with formula and family (docs/lines.md)")
    p.add_argument("scenario")
    p.add_argument("--fmax", type=_positive, default=1000.0, help="highest line, Hz (1000)")
    p.add_argument("--frame", choices=["carrier", "fixed"], default="carrier",
                   help="frame of the signal (fixed: lines shifted by the carrier rotation)")
    p.add_argument("--tier", choices=["primary", "all"], default="primary",
                   help="primary lines only (default) or also the mixing combinations")
    p.add_argument("--alias-fs", type=_positive, metavar="HZ",
                   help="also list where lines above HZ/2 fold in a point-sampled record")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_lines)
    p = sub.add_parser("frequencies", help="characteristic frequencies of a scenario (Hz)")
    p.add_argument("scenario")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_frequencies)
