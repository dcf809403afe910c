"""Output safety and result integrity, for every command that writes or reads files.

Rules (docs/results.md, "Files: what is never lost"):

* an output named by the user (``-o FILE``) that exists is replaced only with
  ``--force``, and never when it is also an input of the same command (same file,
  followed through links);
* an output folder (``-o DIR``, ``--figures DIR``) must be a folder, or not exist yet,
  and be writable; inside it a command replaces only the files it writes itself (its
  results, figures, report) and touches nothing else;
* results are written to a temporary file in the target's folder and renamed into
  place only when complete; a run that fails writes what it computed to
  :func:`partial_path` beside the target, never over a complete result;
* each dataset of a result carries a SHA-256 checksum of its values (float64, C order,
  little-endian) in the ``checksums`` attribute; :func:`verify_checksums` recomputes
  them, so a file damaged inside (same size, attributes intact) is found.

This module knows nothing of the model: :mod:`epicycle.dsp` uses it to check an
epicycle result it reads, :mod:`epicycle.simulation` to write one.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np


class OutputError(ValueError):
    """An output path that would lose or corrupt a file; the message says what to change."""


def _same(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _writable_folder(folder: Path, flag: str, shown) -> None:
    probe = folder
    while not probe.exists():   # the nearest existing ancestor must be a writable folder
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise OutputError(f"{flag} {shown}: {probe} is a file, not a folder")
    if probe.exists() and not os.access(probe, os.W_OK | os.X_OK):
        raise OutputError(f"{flag} {shown}: folder {probe} is not writable")


def check_output_file(path, *, inputs=(), force: bool = False, flag: str = "-o") -> Path:
    """Check that ``path`` may be written; return it as a :class:`Path`.

    Raises :class:`OutputError` (one line naming the flag, the path and the rule) when
    the path is a folder, an input of the command, an existing file without ``force``,
    or inside a folder that cannot be written.
    """
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{flag} {path}: is a folder; give a file name")
    for i in inputs:
        if i is not None and (_same(path, Path(i)) or path.resolve() == Path(i).resolve()):
            raise OutputError(f"{flag} {path}: is also an input of this command; write the "
                              "output to another file")
    if path.exists() and not force:
        raise OutputError(f"{flag} {path}: exists; pass --force to replace it (nothing was "
                          "written)")
    _writable_folder(path.parent, flag, path)
    return path


def check_output_folder(path, *, flag: str = "-o") -> Path:
    """Check that ``path`` is, or can become, a writable folder."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{flag} {path}: is a file; give a folder")
    _writable_folder(path, flag, path)
    return path


def check_input_file(path, *, what: str = "file") -> Path:
    """An input that must be an existing, readable file (not a folder)."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{what} {str(path)!r} is a folder, not a file")
    if not path.is_file():
        raise ValueError(f"{what} {str(path)!r} does not exist")
    if not os.access(path, os.R_OK):
        raise ValueError(f"{what} {str(path)!r} is not readable")
    return path


def partial_path(path) -> Path:
    """Where a failed run's partial result goes: ``run.h5`` -> ``run.partial.h5``."""
    path = Path(path)
    return path.with_name(f"{path.stem}.partial{path.suffix}")


def array_checksum(data) -> str:
    """SHA-256 of an array's values as float64, C order, little-endian."""
    arr = np.ascontiguousarray(np.asarray(data, dtype="<f8"))
    h = hashlib.sha256(str(arr.shape).encode())
    h.update(arr.tobytes())
    return h.hexdigest()


def verify_checksums(fh, names=None) -> str | None:
    """Check datasets of an open :mod:`h5py` file against its ``checksums`` attribute.

    Returns None when every checked dataset matches, else one line saying what does not
    (no checksums, a dataset missing, a mismatch, a dataset that cannot be read).
    ``names``: the datasets to check (default: all the attribute lists).
    """
    raw = fh.attrs.get("checksums")
    if raw is None:
        return "it carries no checksums (written before result format 2)"
    try:
        sums = json.loads(raw)
    except (TypeError, ValueError):
        return "its checksums attribute is not readable"
    for name in (sums if names is None else names):
        if name not in sums:
            return f"dataset {name} has no checksum"
        if name not in fh:
            return f"dataset {name} is missing"
        try:
            got = array_checksum(fh[name][...])
        except (OSError, ValueError, TypeError) as exc:
            return f"dataset {name} cannot be read ({' '.join(str(exc).split())})"
        if got != sums[name]:
            return f"dataset {name} does not match its checksum (the file is damaged)"
    return None
