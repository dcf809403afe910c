"""The ``codegen/build.py`` script: build the project's standard variants and the derived
pages.

Usage::

    python codegen/build.py                 # the project's standard variants + docs
    python codegen/build.py --all-faults    # also the variant with every kind on planet 1
    python codegen/build.py --planets 4 --balls 9 --support ball --fault outer_spall:1
    python codegen/build.py --docs-only     # only the derived-equation pages in docs/
    python codegen/build.py --prune [--dry-run]   # remove variants of older sources

The variants themselves (keys, build on demand, loading) are
:mod:`epicycle.codegen.variants`.  A standard build whose inputs have not changed since
the last one (every source's digest, the machine, the built modules and pages still
there: :mod:`epicycle.codegen.stamp`) returns at once, without importing the model.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def variant_outputs(model) -> list:
    """The files a built variant is made of (the stamp checks they are still there)."""
    from epicycle.codegen.cache import key_path
    from epicycle.codegen.compile import kernel_path
    folder = model.folder
    keys = [key_path(k, folder.parent) for k in model.meta.get("source_keys", [])]
    return [kernel_path(folder, model.meta["module"]), folder / "meta.json"] + \
        [k for k in keys if k.exists()]


def _parse_fault(text: str):
    from epicycle.model import features
    try:
        return features.parse_site(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def main(argv=None) -> int:
    class Parser(argparse.ArgumentParser):   # usage errors on one line
        def error(self, message):
            self.exit(2, f"{self.prog}: error: {' '.join(message.split())} (see --help)\n")

    ap = Parser(prog="python codegen/build.py", description=__doc__,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--planets", type=int)
    ap.add_argument("--balls", type=int)
    ap.add_argument("--support", choices=["ball", "linear"])
    ap.add_argument("--omega", choices=["state", "nominal"])
    ap.add_argument("--fault", action="append", type=_parse_fault, default=[],
                    help="fault site KIND:PLANET or KIND:PART:PLANET, e.g. inner_spall:1, "
                    "tooth_crack:sun:0 (repeatable)")
    ap.add_argument("--all-faults", action="store_true", help="also build the variant with "
                    "every registered kind on planet 1 (otherwise built when first needed)")
    ap.add_argument("--no-cse", action="store_true", help="print expressions without CSE")
    ap.add_argument("--docs-only", action="store_true", help="only write the docs pages")
    ap.add_argument("--no-docs", action="store_true", help="do not write the docs pages")
    ap.add_argument("--prune", action="store_true", help="remove the variants no key of the "
                    "current sources refers to (built from older sources), their keys and old "
                    "runtimes, from the generated folder ($EPICYCLE_GENERATED_DIR or "
                    "generated/); nothing is built")
    ap.add_argument("--dry-run", action="store_true", help="with --prune: list, remove nothing")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    if args.dry_run and not args.prune:
        print("python codegen/build.py: error: --dry-run goes with --prune", file=sys.stderr)
        return 2
    custom = any(x is not None for x in (args.planets, args.balls, args.support, args.omega)) \
        or args.fault
    standard = not (custom or args.prune or args.docs_only or args.no_cse)
    args_key = json.dumps({"all_faults": args.all_faults, "docs": not args.no_docs})
    from epicycle.codegen import stamp
    if standard:
        if stamp.up_to_date(args_key):
            print(f"up to date (no source changed since the last build; {stamp.path()}): "
                  f"done in {time.perf_counter() - t0:.2f} s")
            return 0
    from epicycle.codegen.cache import generated_dir
    from epicycle.codegen.variants import (
        ALL_FAULTS_VARIANT,
        STANDARD_VARIANTS,
        get_variant,
        prune,
    )
    from epicycle.model.planetary import ModelOptions
    if args.prune:
        r = prune(dry_run=args.dry_run)
        verb = "would remove" if args.dry_run else "removed"
        print(f"{verb} {r['variants']} stale variant(s), {r['keys']} key(s), {r['runtimes']} "
              f"old runtime(s): {r['bytes'] / 1e6:.1f} MB from {generated_dir()}")
        for name in r["names"]:
            print(f"  {name}")
        return 0
    outputs = []
    if not args.docs_only:
        from epicycle.codegen.compile import isa
        try:
            isa()                       # EPICYCLE_ISA, checked before any derivation
        except ValueError as exc:
            print(f"python codegen/build.py: error: {exc}", file=sys.stderr)
            return 2
        if custom:
            kw = {k: v for k, v in (("planets", args.planets), ("balls", args.balls),
                                    ("support", args.support), ("omega", args.omega))
                  if v is not None}
            variants = {"custom": ModelOptions(faults=tuple(args.fault), **kw)}
            try:
                variants["custom"].check()
            except ValueError as exc:   # before any derivation: one line, status 2
                print(f"python codegen/build.py: error: {exc}", file=sys.stderr)
                return 2
        else:
            variants = dict(STANDARD_VARIANTS)
            if args.all_faults:
                variants["all-faults"] = ALL_FAULTS_VARIANT
        for name, opts in variants.items():
            m = get_variant(opts, use_cse=not args.no_cse, verbose=True)
            outputs += variant_outputs(m)
            print(f"{name:10s} {m.meta['module']}: {m.n_states} states, "
                  f"{m.meta['jacobian']['nnz']} Jacobian nonzeros, {len(m.output_names)} outputs")
    if not args.no_docs:
        from epicycle.model.document import write_docs
        written = write_docs()
        print(f"docs: {len(written)} page(s) {'written' if written else 'up to date'}")
        from epicycle.model.document import DOCS
        outputs += sorted(p for p in Path(DOCS).iterdir() if p.is_file())
    if standard:
        stamp.write(args_key, outputs)
    print(f"done in {time.perf_counter() - t0:.2f} s")
    return 0


if __name__ == "__main__":
    # run the package's copy of this module, so that there is one CompiledModel class
    from epicycle.codegen.build import main as _main
    sys.exit(_main())
