"""Model variants: build on demand (derive, generate, compile), cache and load.

:func:`get_variant` is what every layer calls for a compiled model (the simulation, the
study's workers, the tests); ``python codegen/build.py`` (:mod:`epicycle.codegen.build`)
is the script that builds the project's standard variants and the derived pages with it.

A variant is keyed by a content hash of the sources it can depend on
(:mod:`epicycle.codegen.cache`); an unchanged variant is loaded from ``generated/``
without any derivation, and a variant whose derived code did not change is derived again
but not recompiled.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from epicycle.codegen.cache import (
    StaleModuleError,
    file_hashes,
    generated_dir,
    read_meta,
    variant_hash,
)
from epicycle.model import features
from epicycle.model.planetary import ModelOptions

ALL_FAULTS = features.all_sites((1,))
"""Every registered kind's sites on planet 1 (and on the central gears)."""

STANDARD_VARIANTS = {
    "healthy": ModelOptions(housing=True),
}
"""The variant ``python codegen/build.py`` builds: the default scenario's 3-planet, 8-ball
model on a flexible housing (``scenarios/default.toml``, ``[model] housing = true``).
Every other variant is built when it is first needed (a scenario with faults, the
study's, which ``epicycle study`` builds before it starts; ``--all-faults`` builds the
one with every kind on planet 1): a new kind then rebuilds nothing until a scenario
uses it."""

ALL_FAULTS_VARIANT = ModelOptions(faults=ALL_FAULTS, housing=True)
"""Every registered kind on planet 1 on the default model (``--all-faults``; scenarios
with ``[model] variant = "all-faults"`` and faults on planet 1)."""


class CompiledModel:
    """A loaded variant: compiled functions plus the metadata to pack parameters.

    Attributes
    ----------
    module : Kernel
        The compiled kernel run by the shared runtime (``rhs``, ``rhs_many``, ``jac``,
        ``jac_sparse``, ``jac_values``, ``outputs``, ``outputs_many``, ``rhs_repeat``,
        ``RungeKutta``; codegen/templates/runtime.pyx).
    meta : dict
        Contents of ``meta.json`` (states, parameters, tables, outputs, pattern).
    folder : Path
    """

    def __init__(self, module, meta, folder, timings=None):
        self.module = module
        self.meta = meta
        self.folder = Path(folder)
        self.timings = timings or {}
        self.rhs = module.rhs
        self.jac = module.jac
        self.jac_sparse = module.jac_sparse
        self.jac_values = module.jac_values
        self.outputs = module.outputs
        self.outputs_many = module.outputs_many
        self.states = meta["states"]
        self.param_names = [p["name"] for p in meta["parameters"]]
        self.output_names = [o["name"] for o in meta["outputs"]]
        self.n_states = len(self.states)

    @property
    def options(self) -> ModelOptions:
        o = dict(self.meta["options"])
        return ModelOptions(**o)

    def pack(self, values: dict, tables=()) -> np.ndarray:
        """Runtime parameter vector ``p`` from named SI values and the tables."""
        missing = [n for n in self.param_names if n not in values]
        if missing:
            raise ValueError(f"{self.meta['module']}: no value for parameter(s) {missing[:5]}"
                             + (" ..." if len(missing) > 5 else ""))
        p = np.empty(self.meta["n_params"])
        for i, n in enumerate(self.param_names):
            v = float(values[n])
            if not np.isfinite(v):
                raise ValueError(f"parameter {n} = {values[n]!r} is not finite")
            p[i] = v
        if len(tables) != len(self.meta["tables"]):
            raise ValueError(f"{self.meta['module']}: {len(tables)} tables given, needs "
                             f"{[t['name'] for t in self.meta['tables']]}")
        for info, tab in zip(self.meta["tables"], tables):
            arr = np.asarray(tab, dtype=float)
            if arr.shape != (info["size"],):
                raise ValueError(f"table {info['name']}: shape {arr.shape} must be "
                                 f"({info['size']},)")
            p[info["offset"]:info["offset"] + info["size"]] = arr
        return p

    def state_index(self, name: str) -> int:
        return self.states.index(name)

    def output_index(self, name: str) -> int:
        return self.output_names.index(name)


_KERNELS: dict = {}


def _load(folder: Path, module: str, progress: bool = False):
    """The variant's :class:`Kernel` (the shared runtime running ``<module>_kernel.so``),
    checked fresh against the current sources (:func:`epicycle.codegen.cache.check_fresh`)
    every time it is loaded anew."""
    from epicycle.codegen.cache import REBUILD_COMMAND, check_fresh
    from epicycle.codegen.compile import kernel_path, runtime
    path = kernel_path(folder, module)
    if module in _KERNELS:
        return _KERNELS[module]
    if not path.exists():
        raise ImportError(f"cannot load {path}: no such kernel; run `{REBUILD_COMMAND}`")
    kernel = runtime(progress=progress).Kernel(str(path))
    check_fresh(module, str(path), kernel.CODE_HASH)
    _KERNELS[module] = kernel
    return kernel



def variant_name(options: ModelOptions, use_cse: bool = True, hashes=None) -> tuple[str, str]:
    """``(tag, source key)`` of a variant: the key covers the options and every source
    file (:func:`epicycle.codegen.cache.variant_hash`)."""
    h = variant_hash(options.as_dict(), hashes, cse=use_cse)
    return f"ep_{options.tag}{'' if use_cse else '_nocse'}", h


def _say(progress, text):
    if progress:
        print(f"epicycle: {text}", file=sys.stderr, flush=True)


def get_variant(options: ModelOptions | None = None, *, rebuild: bool = True, use_cse=True,
                verbose: bool = False, progress: bool | None = None) -> CompiledModel:
    """Load the compiled variant for ``options``, building it when needed.

    A source key attached to a built module loads it without any derivation.  Otherwise
    the variant is derived and printed; if its code hash names a module already built
    (the edit did not change what this variant compiles) that module is attached to the
    new key and loaded, else it is compiled (:mod:`epicycle.codegen.cache`).

    Parameters
    ----------
    rebuild : bool
        If False and the variant is missing or stale, raise :class:`StaleModuleError`
        instead of building.
    progress : bool, optional
        Say on stderr what a build on demand is doing (derive, compile: seconds to a
        minute), whether stderr is a terminal or a log file; default True (False: say
        nothing).  Loading a built variant says nothing.
    """
    from epicycle.codegen.cache import attached_module

    options = options or ModelOptions()
    options.check()
    if progress is None:
        progress = True
    hashes = file_hashes()
    tag, key = variant_name(options, use_cse, hashes)
    root = generated_dir()
    from epicycle.codegen.compile import kernel_path
    module = attached_module(key, root)
    if module and kernel_path(root / module, module).exists() \
            and (root / module / "meta.json").exists():
        meta = read_meta(root / module)
        return CompiledModel(_load(root / module, module, progress), meta, root / module)
    if not rebuild:
        raise StaleModuleError(f"no up-to-date build of variant {options.tag} "
                               f"(source key {key[:10]} not in {root / 'keys'}); run "
                               "`python codegen/build.py`")
    with _build_lock(root, key):
        # another process (a Dask worker, a parallel test) may have built it meanwhile
        module = attached_module(key, root)
        if module and kernel_path(root / module, module).exists():
            meta = read_meta(root / module)
            return CompiledModel(_load(root / module, module, progress), meta, root / module)
        return _build(options, key, hashes, root, use_cse, verbose, progress)


@contextlib.contextmanager
def _build_lock(root: Path, key: str):
    """One builder per source key at a time (an advisory ``flock`` on
    ``<generated>/keys/.lock-<key>``): concurrent processes wait for it, then load its
    result instead of deriving and compiling the same variant again."""
    import fcntl
    path = root / "keys" / f".lock-{key[:20]}"
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _build(options, key, hashes, root, use_cse, verbose, progress) -> CompiledModel:
    """Derive, print and compile (or reuse by code hash) one variant; see get_variant."""
    from epicycle.codegen.cache import attach
    from epicycle.codegen.compile import compile_variant, kernel_path
    from epicycle.codegen.generate import generate, write
    from epicycle.model import build as build_model
    t_start = time.perf_counter()
    _say(progress, f"variant {options.tag}: sources changed or not built; deriving the "
         "equations and Jacobian ...")
    system = build_model(options)
    src = generate(system, model_hash=key, file_hashes=hashes, use_cse=use_cse)
    timings = dict(src.timings)
    module = src.module
    folder = root / module
    so = kernel_path(folder, module)
    if so.exists() and (folder / "meta.json").exists() \
            and read_meta(folder).get("code_hash") == src.meta["code_hash"]:
        attach(key, module, folder, src.meta, hashes)   # same code: no recompilation
        timings["total"] = time.perf_counter() - t_start
        _say(progress, f"variant {options.tag}: derived code unchanged, {module} reused "
             f"(not recompiled; {timings['total']:.1f} s)")
        meta = read_meta(folder)
        return CompiledModel(_load(folder, module, progress), meta, folder, timings)
    _say(progress, f"variant {options.tag}: derived in {time.perf_counter() - t_start:.1f} s; "
         f"compiling {module} (a few seconds) ...")
    root.mkdir(parents=True, exist_ok=True)
    tmp = root / f".tmp-{module}-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    write(src, tmp)
    timings.update(compile_variant(tmp, module, level=src.meta["isa"]))
    try:
        os.rename(tmp, folder)  # atomic: concurrent builders never see half a folder
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)  # another process finished first
    attach(key, module, folder, None, hashes)
    timings["total"] = time.perf_counter() - t_start
    size = sum((folder / f).stat().st_size for f in src.files)
    timings["generated source bytes"] = size
    meta = read_meta(folder)
    _say(progress and not verbose, f"variant {options.tag}: built {module} in "
         f"{timings['total']:.1f} s")
    if verbose:
        print(f"built {module} in {timings['total']:.1f} s ({size / 1024:.0f} KiB of source)")
        for k, v in timings.items():
            if k not in ("total", "generated source bytes"):
                print(f"    {k:32s} {v:7.2f} s")
    return CompiledModel(_load(folder, module, progress), meta, folder, timings)


def compile_source(src, folder: Path):
    """Write, compile and attach a generated source (:func:`epicycle.codegen.generate.generate`)
    into ``folder`` and load it; for systems assembled by hand (tests, experiments).  The
    module is attached to the key of the current sources, so that it imports as fresh."""
    from epicycle.codegen.cache import attach
    from epicycle.codegen.compile import compile_variant
    from epicycle.codegen.generate import write
    folder = Path(folder)
    write(src, folder)
    compile_variant(folder, src.module, level=src.meta["isa"])
    attach(variant_hash(src.meta["options"], file_hashes(), cse=src.meta["cse"]), src.module,
           folder)
    return _load(folder, src.module)


def stale_variants(root: Path | None = None) -> dict:
    """What ``--prune`` removes from the generated folder: ``{"variants": [folder, ...],
    "keys": [file, ...], "runtimes": [folder, ...]}``.

    A variant folder is current when the key of the current sources for its own options
    (:func:`epicycle.codegen.cache.variant_hash`) is attached to it; every other one was
    built from sources that no longer exist (no key can refer to it again).  A key file
    is stale when its module is gone or stale; a runtime folder when its name is not the
    current runtime's (:func:`epicycle.codegen.compile.runtime_name`)."""
    from epicycle.codegen.cache import attached_module
    from epicycle.codegen.compile import runtime_name
    root = generated_dir() if root is None else Path(root)
    hashes = file_hashes()
    out = {"variants": [], "keys": [], "runtimes": []}
    keep = set()
    for folder in sorted(p for p in root.glob("ep_*") if p.is_dir()):
        try:
            meta = read_meta(folder)
            key = variant_hash(meta["options"], hashes, cse=meta.get("cse", True))
        except (ValueError, KeyError, TypeError):
            out["variants"].append(folder)     # damaged or foreign metadata: not loadable
            continue
        if attached_module(key, root) == folder.name:
            keep.add(folder.name)
        else:
            out["variants"].append(folder)
    for f in sorted((root / "keys").glob("*.json")) if (root / "keys").is_dir() else []:
        if attached_module(f.stem, root) not in keep:
            out["keys"].append(f)
    current = runtime_name()
    out["runtimes"] = [p for p in sorted(root.glob("epicycle_runtime_*"))
                       if p.is_dir() and p.name != current]
    return out


def prune(root: Path | None = None, dry_run: bool = False) -> dict:
    """Remove :func:`stale_variants` (nothing else: only ``ep_*`` folders, ``keys/*.json``
    and old ``epicycle_runtime_*`` folders of the generated folder); the counts and the
    bytes freed."""
    found = stale_variants(root)
    freed = 0
    for kind in ("variants", "runtimes"):
        for folder in found[kind]:
            freed += sum(f.stat().st_size for f in folder.rglob("*") if f.is_file())
            if not dry_run:
                shutil.rmtree(folder, ignore_errors=True)
    for f in found["keys"]:
        freed += f.stat().st_size
        if not dry_run:
            f.unlink(missing_ok=True)
    return {k: len(v) for k, v in found.items()} | {"bytes": freed,
                                                    "names": [p.name for p in found["variants"]]}
