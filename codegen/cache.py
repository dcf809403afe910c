"""Content hashes, the generated-code folder, and the staleness check.

Two hashes, so that nothing stale ever runs and nothing unchanged is recompiled:

* the **source key** (:func:`variant_hash`) of a variant hashes the sources it can
  depend on (:func:`variant_sources`: the code generator and its templates, the core
  model and everything it imports, found from the syntax trees so that a new module is
  never missed, and the modules of the fault kinds the variant carries), the generator
  and numpy versions and the variant's structural options.  ``generated/keys/<key>.json``
  names the compiled module built (or found) for it: a lookup without any derivation.
* the **code hash** (:func:`code_hash`) hashes what is compiled: the printed kernels, the
  metadata the wrapper exposes, the options and the code generator's own sources
  (``codegen/``, templates, compiler flags).  It names the module
  (``ep_<tag>_<code hash[:10]>``).  After an edit the source key changes, the variant is
  derived again, and if its code hash is that of a module already built, that module is
  attached to the new key without recompiling (an edit to a component the variant does
  not use, a comment, a docstring).

Every compiled kernel is checked when it is loaded (:func:`check_fresh`): the code hash
compiled into it must match its ``meta.json``, and the current sources' key must be attached to
it; otherwise :class:`StaleModuleError` names the files that changed since it was last
attached.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from epicycle.sources import digest

from .paths import generated_dir  # noqa: F401 - the cache's folder, re-exported

GENERATOR_VERSION = "1.0"

_ROOT = Path(__file__).resolve().parent.parent
MODEL_DIR = _ROOT / "model"
CODEGEN_DIR = Path(__file__).resolve().parent

SHARED_SOURCES = ("epicycle/kinematics.py",)
"""Sources outside ``model/`` and ``codegen/`` that the model imports."""
REBUILD_COMMAND = "python codegen/build.py"


class StaleModuleError(ImportError):
    """A generated module does not match the current model sources."""


def source_files() -> dict[str, Path]:
    """Every file the generated code can depend on, keyed by its path in the repository."""
    files = {f"model/{p.name}": p for p in sorted(MODEL_DIR.glob("*.py"))}
    files.update({f"codegen/{p.name}": p for p in sorted(CODEGEN_DIR.glob("*.py"))})
    files.update({n: _ROOT / n for n in SHARED_SOURCES})
    for p in sorted((CODEGEN_DIR / "templates").iterdir()):
        if p.is_file():
            files[f"codegen/templates/{p.name}"] = p
    return files


def source_digest(path: Path) -> str:
    """:func:`epicycle.sources.digest`: a Python file's syntax tree without the prose,
    any other file's bytes."""
    return digest(path)


def file_hashes() -> dict[str, str]:
    return {k: source_digest(p) for k, p in source_files().items()}


CORE_SOURCES = ("model/__init__.py", "model/planetary.py")
"""Where a variant's derivation starts: every variant depends on these and on what they
import (:func:`epicycle.sources.closure`), and on the modules of the kinds it carries."""

def variant_sources(options: dict) -> list[str]:
    """The source files a variant's compiled code can depend on (names as in
    :func:`source_files`; a kind's module outside the repository by its absolute path):
    the code generator (``codegen/`` and its templates), the core model and what it
    imports, and the module of each kind the variant carries with what that imports.
    A module the variant does not reach (a kind it does not carry, the documentation
    writer) is not part of its key: adding a kind rebuilds only the variants that carry
    it."""
    from epicycle.model import features
    from epicycle.sources import closure
    names = sorted({(f[0] if isinstance(f, (list, tuple)) else f["kind"])
                    for f in options.get("faults", [])})
    roots = [_ROOT / n for n in CORE_SOURCES] + features.kind_files(names)
    files = list(closure(roots))   # each file's imports memoised on its mtime and size
    files += [k for k in source_files() if k.startswith("codegen/")]
    return sorted(set(files))


def variant_hash(options: dict, hashes: dict | None = None, cse: bool = True) -> str:
    """The source key of a variant: its options and the digests of
    :func:`variant_sources` (``hashes``: :func:`file_hashes`, for a file outside the
    repository its own digest)."""
    hashes = file_hashes() if hashes is None else hashes
    import numpy  # the wrapper is compiled against numpy's C API

    from .compile import isa  # kernels are compiled for this machine's ISA level
    files = {n: hashes[n] if n in hashes else source_digest(Path(n) if Path(n).is_absolute()
                                                             else _ROOT / n)
             for n in variant_sources(options)}
    blob = json.dumps({"files": files, "options": options, "generator": GENERATOR_VERSION,
                       "cse": cse, "numpy": numpy.__version__, "isa": isa()}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


def code_hash(code: dict) -> str:
    """Hash of what a variant compiles: ``code`` (printed kernels and wrapper metadata,
    from :func:`epicycle.codegen.generate.generate`) plus the code generator's sources."""
    import numpy
    gen = {k: v for k, v in file_hashes().items() if k.startswith("codegen/")}
    blob = json.dumps({"code": code, "codegen": gen, "generator": GENERATOR_VERSION,
                       "numpy": numpy.__version__}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()


def key_path(key: str, root: Path | None = None) -> Path:
    """``generated/keys/<source key>.json``: the module attached to a source key."""
    return (root or generated_dir()) / "keys" / f"{key}.json"


def attached_module(key: str, root: Path | None = None) -> str | None:
    """The module name attached to a source key, or None."""
    try:
        return json.loads(key_path(key, root).read_text())["module"]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def attach(key: str, module: str, folder: Path, meta: dict | None = None,
           hashes: dict | None = None) -> None:
    """Attach ``module`` (built in ``folder``) to the source key ``key``.

    ``meta``: the freshly generated metadata (parameter docs and units may have changed
    while the code did not); it replaces the folder's meta.json, keeping its build
    timings and every source key attached before."""
    path = folder / "meta.json"
    old = read_meta(folder)
    new = dict(meta or old)
    new["source_keys"] = sorted(set(old.get("source_keys", [])) | {key})
    new["file_hashes"] = hashes if hashes is not None else new.get("file_hashes", {})
    for k in ("timings", "compiled"):
        if k in old:
            new[k] = old[k]
    _write_atomic(path, json.dumps(new, indent=1))
    _write_atomic(key_path(key, folder.parent), json.dumps({"module": module}))


def read_meta(folder) -> dict:
    """A generated folder's ``meta.json``; a damaged one is named, with the way out."""
    path = Path(folder) / "meta.json"
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not readable ({type(exc).__name__}: "
                         f"{' '.join(str(exc).split())}); delete the folder {Path(folder).name} and "
                         "rebuild with `python codegen/build.py`") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: not a variant's metadata; delete the folder and rebuild with "
                         "`python codegen/build.py`")
    return data


def check_fresh(module_name: str, module_file: str, compiled_hash: str) -> None:
    """Raise :class:`StaleModuleError` if a generated module does not match the sources.

    Called whenever a kernel is loaded (:func:`epicycle.codegen.variants._load`): the code
    hash compiled into it must be its meta.json's, and the key of the current sources (for its options) must
    be attached to it (:func:`attach`).
    """
    folder = Path(module_file).resolve().parent
    meta_path = folder / "meta.json"
    try:
        meta = read_meta(folder)
    except (OSError, ValueError) as exc:
        raise StaleModuleError(f"{module_name}: cannot read {meta_path} ({exc}); "
                               f"run `{REBUILD_COMMAND}`") from None
    if meta.get("code_hash") != compiled_hash:
        raise StaleModuleError(f"generated module {module_name}: meta.json does not belong to "
                               f"the compiled module (code hash); run `{REBUILD_COMMAND}`")
    current = file_hashes()
    key = variant_hash(meta.get("options", {}), current, cse=meta.get("cse", True))
    if attached_module(key, folder.parent) != module_name:
        recorded = meta.get("file_hashes", {})
        used = set(variant_sources(meta.get("options", {})))
        changed = sorted(k for k in (set(current) | set(recorded)) & used
                         if current.get(k) != recorded.get(k))
        raise StaleModuleError(
            f"generated module {module_name} is stale: {', '.join(changed) or 'its key'} "
            f"changed since it was built; run `{REBUILD_COMMAND}` (or load it with "
            "rebuild=True)")
