"""What a source file means to generated code and derived pages: a digest of its syntax
tree without the prose.

Layer-neutral (the standard library only): the code generator keys its variants on these
digests (:mod:`epicycle.codegen.cache`) and the derived pages of the model record them
(:mod:`epicycle.model.document`), so neither imports the other.
"""

from __future__ import annotations

import ast
import hashlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
"""The repository (``model/``, ``codegen/``, ``epicycle/`` are folders of it)."""

_DIGESTS: dict = {}
"""``(path, mtime_ns, size) -> digest`` of this process: a file is parsed again only when it
changes (a build asks for the digests several times; the syntax trees cost ~0.1 s a
pass)."""


def digest(path) -> str:
    """SHA-256 of what a source file means to the generated code: for Python, its syntax
    tree without docstrings, bare string statements and comments (an edit of the prose
    rebuilds and re-derives nothing); any other file (templates, C), its bytes."""
    path = Path(path)
    st = path.stat()
    key = (str(path), st.st_mtime_ns, st.st_size)
    if key not in _DIGESTS:
        _DIGESTS[key] = _digest(path)
    return _DIGESTS[key]


def _digest(path: Path) -> str:
    data = path.read_bytes()
    if path.suffix == ".py":
        try:
            tree = ast.parse(data)
        except SyntaxError:   # hashed as bytes: the build reports the error itself
            return hashlib.sha256(data).hexdigest()
        for node in ast.walk(tree):
            for field in ("body", "orelse", "finalbody"):
                body = getattr(node, field, None)
                if isinstance(body, list) and body:
                    kept = [b for b in body if not (isinstance(b, ast.Expr) and isinstance(
                        b.value, ast.Constant) and isinstance(b.value.value, str))]
                    setattr(node, field, kept or [ast.Pass()])
        data = ast.dump(tree, include_attributes=False).encode()
    return hashlib.sha256(data).hexdigest()
