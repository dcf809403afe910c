"""Reading measured signals: .mat, .csv, .npy and HDF5.

:func:`read_signal` returns a :class:`Measurement` with the samples, the sampling rate
and the shaft speed when the file states them (CWRU .mat files carry ``X<rec>RPM``;
epicycle HDF5 results carry ``fs`` attributes).  Whatever the file does not state must be
given; a value given and also stated by the file must agree, or it is an error.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from epicycle.files import check_input_file, verify_checksums

MAX_ABS = 1e100
"""Largest sample magnitude read: the envelope pipeline squares and sums samples (a
squared envelope of 1e6 samples of 1e151 already overflows), so far larger values are an
error of unit or scaling, refused by name."""


@dataclass
class Measurement:
    """One channel of a file, and what the file states about it.

    ``frequencies``: the kinematic frequencies an epicycle result file records (its
    ``frequencies`` attribute, Hz), else None; ``scenario``: the scenario it records (its
    ``scenario_toml`` attribute, parsed as TOML data), else None.
    """

    signal: np.ndarray
    fs: float | None
    rpm: float | None
    channel: str
    source: str
    frequencies: dict | None = None
    scenario: dict | None = None


def _pick(names, channel, path):
    if channel is not None:
        if channel not in names:
            raise ValueError(f"{path}: channel {channel!r} not found; available: {sorted(names)}")
        return channel
    de = [n for n in names if n.endswith("DE_time")]
    if len(de) == 1:
        return de[0]
    if len(names) == 1:
        return names[0]
    raise ValueError(f"{path}: several channels {sorted(names)}; choose one with --channel")


def read_signal(path, *, channel: str | None = None) -> Measurement:
    """Read one channel of a measured signal file."""
    path = check_input_file(path, what="signal file")
    suffix = path.suffix.lower()
    if suffix not in (".mat", ".npy", ".csv", ".h5", ".hdf5"):
        raise ValueError(f"{path}: unsupported file type {suffix!r} (use .mat, .csv, .npy, .h5)")
    if path.stat().st_size == 0:
        raise ValueError(f"{path}: the file is empty")
    try:
        meas = _read(path, suffix, channel)
    except ValueError:
        raise
    except Exception as exc:  # noqa: BLE001 - a damaged file of any kind: one line, the cause
        raise ValueError(f"{path}: not a readable {suffix} file ({type(exc).__name__}: "
                         f"{' '.join(str(exc).split())})") from None
    sig = meas.signal
    if sig.ndim != 1 or sig.size < 16:
        raise ValueError(f"{path}: channel {meas.channel!r} has {sig.size} samples; a signal of "
                         "at least 16 is needed")
    bad = ~np.isfinite(sig)
    if bad.any():
        raise ValueError(f"{path}: channel {meas.channel!r} has {int(bad.sum())} non-finite "
                         f"samples (NaN or inf), the first at index {int(np.argmax(bad))}; they "
                         "are not filled in silently: remove or repair them")
    peak = float(np.max(np.abs(sig)))
    if peak > MAX_ABS:
        raise ValueError(f"{path}: channel {meas.channel!r} reaches {peak:.3g}: above {MAX_ABS:g} "
                         "the squared envelope overflows double precision; rescale the record "
                         "(its unit is free), it is not scaled silently")
    return meas


def _read(path: Path, suffix: str, channel) -> Measurement:
    fs = rpm = freqs = scen = None
    if suffix == ".mat":
        from scipy.io import loadmat
        data = {k: v for k, v in loadmat(path).items() if not k.startswith("__")}
        arrays = {k: v for k, v in data.items() if isinstance(v, np.ndarray)
                  and v.dtype.kind in "fiu" and v.size > 16}
        if not arrays:
            raise ValueError(f"{path}: no numeric signal (an array of more than 16 samples) in "
                             f"the file; it holds {sorted(data) or 'nothing'}")
        name = _pick(list(arrays), channel, path)
        sig = np.asarray(arrays[name], dtype=float).ravel()
        rpm_keys = [k for k in data if k.endswith("RPM")]
        if rpm_keys:
            rpm = float(np.asarray(data[rpm_keys[0]]).ravel()[0])
    elif suffix == ".npy":
        sig = np.load(path, allow_pickle=False)
        name = channel or "signal"
        if sig.ndim != 1:
            raise ValueError(f"{path}: array of shape {sig.shape}; a 1-D signal is needed")
    elif suffix == ".csv":
        import csv
        with path.open(newline="") as fh:
            rows = [r for r in csv.reader(fh) if r]
        if not rows:
            raise ValueError(f"{path}: no rows")
        header = rows[0]
        numeric = all(_is_float(c) for c in header)
        body = rows if numeric else rows[1:]
        cols = [f"col{i}" for i in range(len(header))] if numeric else [h.strip() for h in header]
        name = _pick(cols, channel, path)
        j = cols.index(name)
        short = [i for i, r in enumerate(body) if len(r) <= j]
        if short:
            raise ValueError(f"{path}: row {short[0] + (1 if numeric else 2)} has no column "
                             f"{name!r} (truncated file?)")
        try:
            sig = np.array([float(r[j]) for r in body])
        except ValueError as exc:
            raise ValueError(f"{path}: column {name!r} is not numeric ({exc})") from None
    elif suffix in (".h5", ".hdf5"):
        import json

        import h5py
        with h5py.File(path, "r") as fh:
            names = []
            fh.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset)
                          and o.ndim == 1 and o.size > 16 and n != "time" else None)
            if channel is not None and channel not in names and f"signals/{channel}" in names:
                channel = f"signals/{channel}"   # epicycle results: signals by their name
            name = _pick(names, channel, path)
            if "frequencies" in fh.attrs:
                try:
                    freqs = json.loads(fh.attrs["frequencies"])
                except (TypeError, ValueError):
                    freqs = None
            if "scenario_toml" in fh.attrs:
                import tomllib
                try:
                    scen = tomllib.loads(fh.attrs["scenario_toml"])
                except (TypeError, ValueError):
                    scen = None
            ds = fh[name]
            sig = np.asarray(ds[...], dtype=float)
            fmt = fh.attrs.get("format", "")
            fmt = fmt.decode() if isinstance(fmt, bytes) else str(fmt)
            if fmt.startswith("epicycle-result") and fmt != "epicycle-result-1":
                if not bool(fh.attrs.get("complete", False)):
                    raise ValueError(f"{path}: an incomplete epicycle result (a failed run's "
                                     "partial record); rerun the simulation")
                problem = verify_checksums(fh, [name])
                if problem is not None:
                    raise ValueError(f"{path}: {problem}")
            for holder in (ds, ds.parent, fh):
                if fs is None and "fs" in holder.attrs:
                    fs = float(holder.attrs["fs"])
                if rpm is None and "rpm" in holder.attrs:
                    rpm = float(holder.attrs["rpm"])
    return Measurement(np.asarray(sig, dtype=float), fs, rpm, name, str(path), freqs, scen)


def _is_float(text):
    try:
        float(text)
        return True
    except ValueError:
        return False


def resolve(given, stated, name, path):
    """The value to use: given and stated must agree (1e-6 relative) if both exist."""
    if given is not None and stated is not None and abs(given - stated) > 1e-6 * abs(stated):
        raise ValueError(f"--{name} {given} contradicts the file {path}, which says {stated}")
    value = given if given is not None else stated
    if value is None:
        raise ValueError(f"{path} does not state the {name}; give --{name}")
    return float(value)
