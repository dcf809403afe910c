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

from epicycle.files import array_checksum, verify_checksums
from epicycle.kinematics import SENSOR_WIDTH, transfer_window

FORMAT = "epicycle-result-2"


hann_window = transfer_window   # one definition, shared with the line catalogue


def planet_forces(model, col, p):
    """Each planet's forces for the sensors, carrier frame: ``(fx, fy, f_spr)`` with its
    force on the ring side, the ring-mesh force on the ring ``-F (cos, sin)(pi/2 + alpha_r
    + psi_i)`` plus its bearing's ball loads ``sum_j Q_j (cos, sin)(phi_j)``, and the force
    of its bearing's sprung-mass spring (along y; 0 without ball bearings) (N; arrays over
    the samples in ``col``)."""
    pv = dict(zip(model.param_names, p))
    opts = model.options
    out = []
    for i in range(1, opts.planets + 1):
        phi = np.pi / 2 + pv["alpha_r"] + pv[f"psi_{i}"]
        f = -np.asarray(col[f"F_rp{i}_mesh"], dtype=float)
        fx, fy = f * np.cos(phi), f * np.sin(phi)
        if opts.support == "ball":
            cage = np.asarray(col[f"cage_bearing{i}"], dtype=float) + pv["cage0"]
            for j in range(opts.balls):
                a = 2 * np.pi * j / opts.balls + cage
                q = np.asarray(col[f"F_bearing{i}_b{j + 1}"], dtype=float)
                fx = fx + q * np.cos(a)
                fy = fy + q * np.sin(a)
        spr = np.asarray(col[f"F_spr{i}_y"], dtype=float) if f"F_spr{i}_y" in col else 0.0 * fx
        out.append((fx, fy, spr))
    return out


def sensor_signals(model, col, ys, p, sensors, static=None):
    """Fixed sensors on the ring (``[[sensors]]``): the planet-pass transfer-path model.

    Two paths from each planet, both weighted by a Hann window of the planet's angular
    distance to the sensor (McFadden & Smith 1985, "An explanation for the asymmetry of
    the modulation sidebands about the tooth meshing frequency in epicyclic gear
    vibration"; the window Inalpolat & Kahraman 2009 use too) and projected on the
    sensor's radial direction ``n_s`` in the fixed frame:

    * the planet's dynamic force on the ring side (:func:`planet_forces` minus its value
      at the static equilibrium, ``static``: a constant load moving round the ring is a
      slow deflection, not vibration) over the path's effective mass (default the ring's);
    * the vibration of its bearing's sprung mass, the dynamic force of its spring over its
      mass (along the carrier frame's y axis): the bearing's high-frequency resonance,
      where Sawalhi & Randall (2008) take the measured response of their bearing model.

    ``a_s = sum_i w(psi_i + theta_c - angle) n_s . R(theta_c) [(F_i - F_i,static)/m
    + (F_spr,i - F_spr,i,static)/m_spr e_y]`` (m/s^2).  Record at ``fs`` above twice the
    sprung-mass resonance (6 kHz by default) to keep that path: below it the anti-alias
    filter removes it.
    """
    if not sensors:
        return {}
    idx = {s: i for i, s in enumerate(model.states)}
    pv = dict(zip(model.param_names, p))
    th_c = ys[:, idx["q_th_carrier"]]
    c, s = np.cos(th_c), np.sin(th_c)
    forces = planet_forces(model, col, p)
    if static is not None:
        forces = [(fx - sx, fy - sy, fs_ - ss) for (fx, fy, fs_), (sx, sy, ss)
                  in zip(forces, static)]
    m_spr = pv.get("m_spr", 1.0)
    out = {}
    for sen in sensors:
        angle, width = float(sen["angle"]), float(sen.get("width", SENSOR_WIDTH))
        mass = float(sen.get("mass", pv["m_r"]))
        n = np.array([np.cos(angle), np.sin(angle)])
        acc = np.zeros(len(th_c))
        for i, (fx, fy, f_spr) in enumerate(forces, start=1):
            w = hann_window(pv[f"psi_{i}"] + th_c - angle, width)
            ax, ay = fx / mass, fy / mass + f_spr / m_spr
            gx, gy = c * ax - s * ay, s * ax + c * ay      # fixed frame
            acc += w * (n[0] * gx + n[1] * gy)
        out[f"sensor_{sen['name']}"] = (acc, "m/s^2", f"fixed sensor {sen['name']} at "
                                        f"{angle:.4g} rad on the ring, Hann transfer path of "
                                        f"{width:.4g} rad, path mass {mass:.4g} kg: dynamic "
                                        "planet forces and bearing sprung masses")
    return out


def add_noise(signals: dict, snr_db: float, seed: int) -> dict:
    """Each recorded channel plus white Gaussian noise at ``snr_db`` (signal variance over
    noise variance, per channel), from a generator seeded by ``seed`` and the signal's
    name (reproducible, independent between signals)."""
    import zlib
    out = {}
    for name, (arr, unit, doc) in signals.items():
        arr = np.asarray(arr, dtype=float)
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(name.encode())]))
        flat = arr.reshape(len(arr), -1)
        sd = np.std(flat, axis=0) * 10 ** (-snr_db / 20)
        noisy = flat + rng.standard_normal(flat.shape) * sd
        out[name] = (noisy.reshape(arr.shape), unit, f"{doc} (+ white noise, SNR {snr_db:g} dB)")
    return out


def signals_from_states(model, t, ys, p, sensors=(), static=None):
    """Named signals (arrays, unit, description) from recorded states; ``sensors`` and
    ``static`` (each planet's static force, carrier frame) for :func:`sensor_signals`."""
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
    sig["mesh_stiffness_sun"] = (np.stack([col[f"k_sp{i}"] for i in range(1, n_p + 1)], axis=1),
                                 "N/m", "sun-planet mesh stiffness (gear faults included), "
                                 "per planet")
    sig["mesh_stiffness_ring"] = (np.stack([col[f"k_rp{i}"] for i in range(1, n_p + 1)], axis=1),
                                  "N/m", "ring-planet mesh stiffness (gear faults included), "
                                  "per planet")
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
    sig.update(sensor_signals(model, col, ys, p, sensors, static))
    return sig


def write_result(path, *, t, signals, attrs, state=None, state_names=None) -> Path:
    """Write a result file atomically (temporary file in the same folder, then rename).

    Every dataset's SHA-256 (:func:`epicycle.files.array_checksum`) goes into the
    ``checksums`` attribute, so :func:`verify_result` finds damage inside the file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    sums = {}
    try:
        with h5py.File(tmp, "w") as fh:
            fh.attrs["format"] = FORMAT
            for k, v in attrs.items():
                fh.attrs[k] = json.dumps(v) if isinstance(v, (dict, list)) else v
            t = np.asarray(t, dtype=float)
            fh.create_dataset("time", data=t)
            fh["time"].attrs["unit"] = "s"
            sums["time"] = array_checksum(t)
            g = fh.create_group("signals")
            g.attrs["fs"] = attrs.get("fs", 0.0)
            for name, (data, unit, doc) in signals.items():
                data = np.asarray(data, dtype=float)
                ds = g.create_dataset(name, data=data, compression="gzip", compression_opts=4)
                ds.attrs["unit"] = unit
                ds.attrs["description"] = doc
                sums[f"signals/{name}"] = array_checksum(data)
            if state is not None:
                ds = fh.create_dataset("state", data=state, compression="gzip")
                ds.attrs["names"] = json.dumps(state_names)
                sums["state"] = array_checksum(state)
            fh.attrs["checksums"] = json.dumps(sums, sort_keys=True)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def verify_result(path, content_hash: str | None = None) -> str | None:
    """Why ``path`` is not a usable complete result, or None when it is.

    Checks that it is an HDF5 file of :data:`FORMAT`, complete, of the scenario with
    ``content_hash`` (when given), and that every dataset matches its checksum.
    """
    path = Path(path)
    if not path.is_file():
        return "missing"
    try:
        with h5py.File(path, "r") as fh:
            if fh.attrs.get("format", "") != FORMAT:
                return f"not a {FORMAT} file (format {fh.attrs.get('format', 'none')!r})"
            if not bool(fh.attrs.get("complete", False)):
                return "marked incomplete"
            if content_hash is not None and fh.attrs.get("scenario_hash", "") != content_hash:
                return "of another scenario (content hash differs)"
            return verify_checksums(fh)
    except OSError as exc:
        return f"not a readable HDF5 file ({' '.join(str(exc).split())})"
    except Exception as exc:  # noqa: BLE001 - damaged metadata raises KeyError, ValueError...
        return (f"damaged ({type(exc).__name__}: {' '.join(str(exc).split())[:200]}): its "
                "metadata cannot be read")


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
