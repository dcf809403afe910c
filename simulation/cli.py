"""``epicycle simulate`` and ``epicycle frequencies``."""

from __future__ import annotations

import json

from .integrate import INTEGRATORS


def cmd_simulate(args) -> int:
    from .run import simulate
    from .scenario import load
    sc = load(args.scenario)
    path = simulate(sc, args.output, duration=args.duration, progress=not args.quiet,
                    variant=args.variant, save_state=args.save_state,
                    integrator=args.integrator, rtol=args.rtol)
    from .output import read_attrs
    a = read_attrs(path)
    st = a["integrator"]
    print(f"{sc.name}: wrote {path} ({a['duration']:g} s at {a['fs']:g} Hz after "
          f"{a['run_in']:g} s run-in; {st['method']}, {st['nfev']} rhs / {st['njev']} Jacobian "
          f"calls, {st['wall_s']:.1f} s wall)")
    return 0


def cmd_frequencies(args) -> int:
    from .run import frequencies
    from .scenario import load
    f = frequencies(load(args.scenario))
    keys = ["f_c", "f_o_c", "f_cg_c", "f_b_c", "bpfo_c", "bpfi_c", "bsf2_c", "f_mesh", "f_o"]
    if args.json:
        print(json.dumps({k: f[k] for k in keys}, indent=1))
        return 0
    doc = {"f_c": "carrier rotation", "f_o_c": "outer race rel. carrier (eq. 29)",
           "f_cg_c": "cage rel. carrier (eq. 30)", "f_b_c": "ball spin (eq. 31)",
           "bpfo_c": "outer race defect (eq. 32)", "bpfi_c": "inner race defect (eq. 33)",
           "bsf2_c": "ball defect 2 f_b (eq. 34)", "f_mesh": "gear mesh", "f_o":
           "planet absolute rotation"}
    for k in keys:
        print(f"{k:8s} {f[k]:10.4f} Hz  {doc[k]}")
    return 0


def register(sub):
    p = sub.add_parser("simulate", help="simulate a scenario TOML file into HDF5")
    p.add_argument("scenario")
    p.add_argument("-o", "--output", required=True)
    p.add_argument("--duration", type=float, help="recorded length, s (overrides the file)")
    p.add_argument("--integrator", choices=list(INTEGRATORS))
    p.add_argument("--rtol", type=float)
    p.add_argument("--variant", choices=["minimal", "all-faults"])
    p.add_argument("--save-state", action="store_true", help="also store the full state")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_simulate)
    p = sub.add_parser("frequencies", help="characteristic frequencies of a scenario (Hz)")
    p.add_argument("scenario")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_frequencies)
