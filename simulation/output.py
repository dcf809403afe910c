"""HDF5 result files (h5py), written atomically.

Layout (readable from MATLAB with ``h5read`` and from Python with h5py)::

    /                     attrs: format, package_version, scenario_name, scenario_hash,
                          scenario_toml, model_hash, module, complete, message,
                          t_reached, fs, integrator (JSON), equilibrium (JSON),
                          frequencies (JSON, Hz)
    /time                 (n,)  s, time of each sample (after the run-in)
    /signals/<name>       (n,) or (n, planets[, balls]) with attrs unit, description
    /state                (n, n_states) only with save_state=True; attrs names

Signals: ``carrier_speed`` (the paper's IAS, rad/s), ``ring_acceleration_x/y``
(fixed frame, m/s^2), ``housing_force_x/y`` (force from the ring support into the
housing, fixed frame, N), ``housing_acceleration_x/y`` (fixed frame, m/s^2; only with
``[model] housing = true``, otherwise the housing is rigid ground),
``bearing_contact_force`` (N, per planet and ball), ``race_displacement`` (inner minus
outer race, carrier frame, m, per planet and x/y), ``mesh_force_sun``,
``mesh_force_ring`` (N, per planet), ``sprung_acceleration`` (fixed-frame y... see the
description attribute).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import h5py
import numpy as np

FORMAT = "epicycle-result-1"


def signals_from_states(model, t, ys, p):
    """Named signals (arrays, unit, description) from recorded states."""
    out = model.outputs_many(t, ys, p) if len(t) else np.empty((0, len(model.output_names)))
    col = {n: out[:, i] for i, n in enumerate(model.output_names)}
    idx = {s: i for i, s in enumerate(model.states)}
    opts = model.options
    th_c = ys[:, idx["q_th_carrier"]]
    c, s = np.cos(th_c), np.sin(th_c)
    sig = {"carrier_speed": (ys[:, idx["u_th_carrier"]], "rad/s",
                             "carrier instantaneous angular speed (IAS)"),
           "ring_acceleration_x": (col["ax_ring"], "m/s^2", "ring acceleration, fixed-frame X"),
           "ring_acceleration_y": (col["ay_ring"], "m/s^2", "ring acceleration, fixed-frame Y")}
    if "ax_housing" in col:
        sig["housing_acceleration_x"] = (col["ax_housing"], "m/s^2",
                                         "housing acceleration, fixed-frame X")
        sig["housing_acceleration_y"] = (col["ay_housing"], "m/s^2",
                                         "housing acceleration, fixed-frame Y")
    fx, fy = col["F_ring_support_x"], col["F_ring_support_y"]
    sig["housing_force_x"] = (c * fx - s * fy, "N", "ring support force on the housing, fixed X")
    sig["housing_force_y"] = (s * fx + c * fy, "N", "ring support force on the housing, fixed Y")
    n_p = opts.planets
    sig["mesh_force_sun"] = (np.stack([col[f"F_sp{i}_mesh"] for i in range(1, n_p + 1)], axis=1),
                             "N", "sun-planet mesh force, per planet")
    sig["mesh_force_ring"] = (np.stack([col[f"F_rp{i}_mesh"] for i in range(1, n_p + 1)], axis=1),
                              "N", "ring-planet mesh force, per planet")
    if opts.support == "ball":
        nb = opts.balls
        sig["bearing_contact_force"] = (
            np.stack([np.stack([col[f"F_bearing{i}_b{j}"] for j in range(1, nb + 1)], axis=1)
                      for i in range(1, n_p + 1)], axis=1), "N",
            "ball contact force, per planet and ball")
        rel = []
        for i in range(1, n_p + 1):
            rel.append(np.stack([ys[:, idx[f"q_x_inner{i}"]] - ys[:, idx[f"q_x_outer{i}"]],
                                 ys[:, idx[f"q_y_inner{i}"]] - ys[:, idx[f"q_y_outer{i}"]]], axis=1))
        sig["race_displacement"] = (np.stack(rel, axis=1), "m",
                                    "inner minus outer race displacement, carrier frame, (x, y)")
        sig["sprung_acceleration"] = (
            np.stack([col[f"ay_sprung{i}"] for i in range(1, n_p + 1)], axis=1), "m/s^2",
            "sprung mass acceleration, fixed-frame Y component of its motion")
    return sig


def write_result(path, *, t, signals, attrs, state=None, state_names=None) -> Path:
    """Write a result file atomically (temporary file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with h5py.File(tmp, "w") as fh:
            fh.attrs["format"] = FORMAT
            for k, v in attrs.items():
                fh.attrs[k] = json.dumps(v) if isinstance(v, (dict, list)) else v
            fh.create_dataset("time", data=np.asarray(t, dtype=float))
            fh["time"].attrs["unit"] = "s"
            g = fh.create_group("signals")
            g.attrs["fs"] = attrs.get("fs", 0.0)
            for name, (data, unit, doc) in signals.items():
                ds = g.create_dataset(name, data=np.asarray(data, dtype=float),
                                      compression="gzip", compression_opts=4)
                ds.attrs["unit"] = unit
                ds.attrs["description"] = doc
            if state is not None:
                ds = fh.create_dataset("state", data=state, compression="gzip")
                ds.attrs["names"] = json.dumps(state_names)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def read_attrs(path) -> dict:
    """Root attributes, JSON ones decoded."""
    with h5py.File(path, "r") as fh:
        out = {}
        for k, v in fh.attrs.items():
            if isinstance(v, bytes):
                v = v.decode()
            if isinstance(v, str) and v[:1] in "{[":
                try:
                    v = json.loads(v)
                except ValueError:
                    pass
            out[k] = v
        return out


def read_signal(path, name):
    with h5py.File(path, "r") as fh:
        return np.asarray(fh["time"]), np.asarray(fh["signals"][name])
