"""The standard build's stamp: what ``python codegen/build.py`` found when it last
completed, so that a build whose inputs have not changed returns without importing the
model (sympy, scipy: about 2 s) or deriving anything.

The stamp (``<generated>/keys/.standard-build.json``) records

* every source file the build reads (:func:`epicycle.codegen.cache.source_files` and
  ``epicycle/sources.py``): its modification time, size and digest (the syntax tree
  without the prose, :func:`epicycle.sources.digest`);
* the machine and the tools: the CPU's feature flags (they decide the kernels'
  instruction-set level), ``EPICYCLE_ISA``, the Python, numpy, sympy, symengine and
  Cython versions;
* the command's own arguments;
* what it produced: each variant's kernel, ``meta.json`` and key file, and each derived
  page (modification time and size).

A build is up to date when all of these are as recorded: a source whose time changed
but whose digest did not (a prose edit, a ``touch``) still counts as unchanged.  Any
difference, a missing output or an unreadable stamp runs the full build, which writes
the stamp again.  Nothing here imports the model.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import sys
from importlib import metadata
from pathlib import Path

from epicycle.sources import ROOT, digest

from .paths import generated_dir

NAME = ".standard-build.json"
TOOLS = ("numpy", "sympy", "symengine", "Cython")


def path() -> Path:
    return generated_dir() / "keys" / NAME


def _sources() -> dict:
    from .cache import source_files
    files = dict(source_files())
    files["epicycle/sources.py"] = ROOT / "epicycle" / "sources.py"
    return files


def _cpu_flags() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith(("flags", "Features")):
                    return hashlib.sha256(line.encode()).hexdigest()[:16]
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine() -> dict:
    tools = {}
    for t in TOOLS:
        try:
            tools[t] = metadata.version(t)
        except metadata.PackageNotFoundError:
            tools[t] = None
    return {"machine": platform.machine(), "cpu": _cpu_flags(),
            "isa_env": os.environ.get("EPICYCLE_ISA", ""), "python": sys.version, **tools}


def _stat(p: Path):
    st = p.stat()
    return [st.st_mtime_ns, st.st_size]


def write(args_key: str, outputs: list) -> None:
    """Record a completed standard build (``outputs``: the files it produced or found)."""
    files = {n: _stat(p) + [digest(p)] for n, p in _sources().items()}
    data = {"args": args_key, "machine": machine(), "files": files,
            "outputs": {str(p): _stat(Path(p)) for p in outputs}}
    target = path()
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{NAME}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, target)


def up_to_date(args_key: str) -> bool:
    """Whether the last standard build with these arguments saw the same inputs and its
    outputs are all still there, unchanged."""
    try:
        data = json.loads(path().read_text())
    except (OSError, ValueError):
        return False
    if not isinstance(data, dict) or data.get("args") != args_key \
            or data.get("machine") != machine():
        return False
    files, recorded = _sources(), data.get("files", {})
    if set(files) != set(recorded):
        return False
    for n, p in files.items():
        try:
            now = _stat(p)
        except OSError:
            return False
        if now != recorded[n][:2] and digest(p) != recorded[n][2]:
            return False
    for out, st in data.get("outputs", {}).items():
        try:
            if _stat(Path(out)) != st:
                return False
        except OSError:
            return False
    return bool(data.get("outputs"))
