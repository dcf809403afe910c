"""Content hashes, the generated-code folder, and the staleness check.

A variant's key hashes: every Python source under ``model/`` and ``codegen/`` (found by
glob, so that a new module is never missed), the shared kinematics
(``epicycle/kinematics.py``, which the bearing's cage and spin angles come from), the
templates, the generator version, the numpy version (the wrapper uses numpy's C API) and
the variant's structural options.  The per-file
hashes are kept in the variant's ``meta.json`` so that a stale module can say which file
changed.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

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


def file_hashes() -> dict[str, str]:
    return {k: hashlib.sha256(p.read_bytes()).hexdigest() for k, p in source_files().items()}


def variant_hash(options: dict, hashes: dict | None = None, cse: bool = True) -> str:
    hashes = file_hashes() if hashes is None else hashes
    import numpy  # the wrapper is compiled against numpy's C API
    blob = json.dumps({"files": hashes, "options": options, "generator": GENERATOR_VERSION,
                       "cse": cse, "numpy": numpy.__version__}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


def generated_dir() -> Path:
    """Where variants are built: ``$EPICYCLE_GENERATED_DIR`` or the repo's ``generated/``."""
    env = os.environ.get("EPICYCLE_GENERATED_DIR")
    if env:
        return Path(env)
    return _ROOT / "generated"


def check_fresh(module_name: str, module_file: str, model_hash: str) -> None:
    """Raise :class:`StaleModuleError` if a generated module's sources changed.

    Called by every generated module when it is imported.
    """
    meta_path = Path(module_file).resolve().parent / "meta.json"
    try:
        meta = json.loads(meta_path.read_text())
    except (OSError, ValueError) as exc:
        raise StaleModuleError(f"{module_name}: cannot read {meta_path} ({exc}); "
                               f"run `{REBUILD_COMMAND}`") from None
    current = file_hashes()
    recorded = meta.get("file_hashes", {})
    changed = sorted(k for k in set(current) | set(recorded) if current.get(k) != recorded.get(k))
    if changed or meta.get("model_hash") != model_hash:
        raise StaleModuleError(
            f"generated module {module_name} is stale: {', '.join(changed) or 'meta.json'} "
            f"changed since it was built; run `{REBUILD_COMMAND}` (or load it with "
            "rebuild=True)")
