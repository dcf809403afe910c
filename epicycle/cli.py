"""The ``epicycle`` command line.

Subcommands: ``model`` (DOF table), ``modal`` (natural frequencies of a configuration),
``build`` (same as ``python codegen/build.py``), and those the later stages add.
"""

from __future__ import annotations

import argparse
import json
import sys


def _fault(text):
    from epicycle.codegen.build import _parse_fault
    return _parse_fault(text)


def cmd_model(args) -> int:
    from epicycle.model import ModelOptions, build
    opts = ModelOptions(planets=args.planets, balls=args.balls, support=args.support,
                        omega=args.omega, faults=tuple(args.fault))
    system = build(opts)
    system.validate()
    table = system.dof_table()
    if args.json:
        print(json.dumps({"dof": len(table), "coordinates": [r["name"] for r in table],
                          "table": table, "options": opts.as_dict()}, indent=1))
        return 0
    print(f"{system.name}: {len(table)} degrees of freedom ({2 * len(table)} states)")
    print(f"{'#':>3}  {'coordinate':14s} {'unit':4s}  {'component':10s} description")
    for r in table:
        print(f"{r['index']:3d}  {r['name']:14s} {r['unit']:4s}  {r['component']:10s} "
              f"{r['description']}")
    return 0


def cmd_modal(args) -> int:
    from epicycle.model import build
    from epicycle.model.config import load_config
    from epicycle.model.modal import classify, linearize, modes
    opts, values, tables = load_config(args.config)
    system = build(opts)
    tab_list = [tables[t.name] for t in system.tables if t.name in tables]
    lin = linearize(system, values, tab_list)
    m = modes(lin)
    if args.json:
        print(json.dumps({"frequencies_hz": [float(f) for f in m.frequencies_hz],
                          "groups": [{"frequency_hz": f, "multiplicity": k, "family": fam}
                                     for f, k, fam in classify(m)]}, indent=1))
        return 0
    print(f"{system.name}: {len(m.frequencies_hz)} natural frequencies")
    print(f"{'frequency (Hz)':>15s}  multiplicity  family")
    for f, k, fam in classify(m):
        print(f"{f:15.2f}  {k:12d}  {fam}")
    return 0


def cmd_build(args) -> int:
    from epicycle.codegen.build import main
    return main(args.rest)


def make_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="epicycle", description="Planetary gearbox and planet "
                                 "bearing fault simulation and diagnostics.")
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("model", help="print the DOF table of a model variant")
    p.add_argument("--planets", type=int, default=3)
    p.add_argument("--balls", type=int, default=8)
    p.add_argument("--support", choices=["ball", "linear"], default="ball")
    p.add_argument("--omega", choices=["state", "nominal"], default="state")
    p.add_argument("--fault", action="append", type=_fault, default=[],
                   help="fault KIND:PLANET, e.g. outer_spall:1 (repeatable)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_model)
    p = sub.add_parser("modal", help="natural frequencies of a TOML model configuration")
    p.add_argument("config")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_modal)
    p = sub.add_parser("build", help="build generated code (python codegen/build.py)")
    p.add_argument("rest", nargs=argparse.REMAINDER)
    p.set_defaults(func=cmd_build)
    for register in _extensions():
        register(sub)
    return ap


def _extensions():
    """Subcommands contributed by later pipeline stages (simulation, dsp, study)."""
    out = []
    for modname in ("epicycle.simulation.cli", "epicycle.dsp.cli", "epicycle.study.cli"):
        try:
            mod = __import__(modname, fromlist=["register"])
        except ModuleNotFoundError as exc:
            if exc.name and modname.startswith(exc.name):
                continue
            raise
        out.append(mod.register)
    return out


def main(argv=None) -> int:
    args = make_parser().parse_args(argv)
    try:
        return args.func(args)
    except BrokenPipeError:  # output piped into a reader that stopped (e.g. `| head`)
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (ValueError, FileNotFoundError, RuntimeError) as exc:
        print(f"epicycle {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
