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


class OneLineParser(argparse.ArgumentParser):
    """argparse with usage errors on one line (``--help`` still shows the usage)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())} (see {self.prog} "
                  "--help)\n")


def make_parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true",
                        help="show the full traceback of an unexpected error")
    ap = OneLineParser(prog="epicycle", description="Planetary gearbox and planet "
                       "bearing fault simulation and diagnostics.", parents=[common])
    sub = ap.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    _add = sub.add_parser

    def add_parser(*a, **kw):  # every subcommand takes --debug too
        kw.setdefault("parents", []).append(common)
        return _add(*a, **kw)
    sub.add_parser = add_parser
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
    for modname in ("epicycle.simulation.cli", "epicycle.dsp.cli", "epicycle.study.cli",
                    "epicycle.study.sweep"):
        try:
            mod = __import__(modname, fromlist=["register"])
        except ModuleNotFoundError as exc:
            if exc.name and modname.startswith(exc.name):
                continue
            raise
        out.append(mod.register)
    return out


def one_line(exc: BaseException) -> str:
    """The message of ``exc`` on one line (OS errors with the file they concern)."""
    if isinstance(exc, OSError) and exc.strerror:
        where = f": {exc.filename}" if exc.filename else ""
        text = f"{exc.strerror}{where}"
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())


def main(argv=None) -> int:
    """Run a subcommand; every failure ends in one line on stderr and a nonzero status.

    Errors of the user's input (``ValueError`` and its subclasses, ``OSError``, failed
    runs) print the message, status 2; anything unexpected prints its type and message
    with a hint to rerun with ``--debug`` (which shows the traceback), status 1; Ctrl-C
    prints one line, status 130 (what was written so far is kept: results are renamed
    into place only when complete, and the study's manifest after each file).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["build"]:   # every argument goes to codegen/build.py unparsed
        from epicycle.codegen.build import main as build_main
        return build_main([a for a in argv[1:] if a != "--debug"])
    args = make_parser().parse_args(argv)
    args.debug = "--debug" in argv  # before or after the subcommand
    name = f"epicycle {args.command}"
    try:
        return args.func(args)
    except BrokenPipeError:  # output piped into a reader that stopped (e.g. `| head`)
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        if args.debug:
            raise
        print(f"{name}: interrupted; complete results are kept, an unfinished one is not "
              "written over them", file=sys.stderr)
        return 130
    except (ValueError, OSError, RuntimeError) as exc:
        if args.debug:
            raise
        print(f"{name}: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - one line instead of a traceback
        if args.debug:
            raise
        print(f"{name}: unexpected error: {type(exc).__name__}: {one_line(exc)} (rerun with "
              "--debug for the traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
