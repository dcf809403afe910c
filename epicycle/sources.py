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


PACKAGE_DIRS = {"epicycle.model": "model", "epicycle.codegen": "codegen",
                "epicycle.simulation": "simulation", "epicycle.dsp": "dsp",
                "epicycle.study": "study", "epicycle.generated": "generated",
                "epicycle": "epicycle"}
"""Where each package of the project lives (``pyproject.toml`` ``package-dir``)."""


def module_path(name: str) -> Path | None:
    """The source file of a project module (``epicycle.model.faults`` ->
    ``model/faults.py``), or None for a module outside the project."""
    for pkg in sorted(PACKAGE_DIRS, key=len, reverse=True):
        if name == pkg or name.startswith(pkg + "."):
            rest = name[len(pkg):].lstrip(".").split(".") if name != pkg else []
            base = ROOT / PACKAGE_DIRS[pkg]
            for cand in (base.joinpath(*rest).with_suffix(".py") if rest else None,
                         base.joinpath(*rest, "__init__.py")):
                if cand is not None and cand.is_file():
                    return cand
            return None
    return None


def _package_of(path: Path) -> str | None:
    path = Path(path).resolve()
    for pkg, folder in PACKAGE_DIRS.items():
        if path.parent == (ROOT / folder).resolve():
            return pkg
    return None


_IMPORTS: dict = {}
"""``(path, mtime_ns, size) -> files`` of this process (as :data:`_DIGESTS`): a file's
imports are read again only when it changes."""


def imported_files(path) -> set:
    """The project's source files a Python file imports (at module level or inside a
    function; relative imports resolved; a name imported from a package counts as its
    submodule when there is one).  Read from the syntax tree: nothing is imported."""
    path = Path(path)
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size, str(ROOT))
    if key not in _IMPORTS:
        _IMPORTS[key] = _imported_files(path)
    return set(_IMPORTS[key])


def _imported_files(path: Path) -> set:
    pkg = _package_of(path)
    out = set()
    for node in ast.walk(ast.parse(path.read_bytes())):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                if pkg is None:
                    continue
                parts = pkg.split(".")
                base = parts[:len(parts) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            names = [mod] + [f"{mod}.{a.name}" for a in node.names]
        for n in names:
            p = module_path(n)
            if p is not None and p.resolve() != path.resolve():
                out.add(p)
    return out


def closure(paths) -> dict:
    """Every project source file reachable from ``paths`` by imports (them included):
    ``{name: Path}``, the name relative to the repository (``model/faults.py``) or, for a
    file outside it, its absolute path."""
    todo = [Path(p).resolve() for p in paths]
    seen: dict = {}
    while todo:
        p = todo.pop()
        try:
            name = p.relative_to(ROOT.resolve()).as_posix()
        except ValueError:
            name = str(p)
        if name in seen:
            continue
        seen[name] = p
        if p.suffix == ".py":
            todo.extend(q.resolve() for q in imported_files(p))
    return dict(sorted(seen.items()))
