"""Where compiled variants live (imported by both the cache and the compiler)."""

from __future__ import annotations

import os
from pathlib import Path

_ROOT = Path(__file__).resolve().parent.parent


def generated_dir() -> Path:
    """Where variants are built: ``$EPICYCLE_GENERATED_DIR`` (a folder, created when
    missing; empty means unset) or the repo's ``generated/``."""
    env = os.environ.get("EPICYCLE_GENERATED_DIR")
    if env:
        path = Path(env)
        if path.exists() and not path.is_dir():
            raise ValueError(f"EPICYCLE_GENERATED_DIR={env!r} is a file, not a folder: name a "
                             "folder for the compiled variants (it is created), or unset it")
        return path
    return _ROOT / "generated"
