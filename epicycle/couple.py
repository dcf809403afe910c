"""``epicycle couple COMBINED --single NAME=FILE ... --reference HEALTHY``: the coupling
measures of any records (docs/lines.md section 8, :mod:`epicycle.dsp.coupling`).

The records: a combined-fault record, one record per single fault, and a healthy record
of the same machine and operating point, each read as ``epicycle diagnose`` reads
(epicycle HDF5, .mat, .npy, CSV), one channel, one sampling rate and one length.  Each
is analysed with the study's pipeline (the Hilbert envelope of the signal).

Where each single fault can put lines comes from the line catalogue
(:mod:`epicycle.lines`) of the gearbox's kinematics: an epicycle result states its
frequencies and its faults; for any other record the gearbox is ``--gearbox
SCENARIO.toml`` or ``--teeth ZS ZP ZR --bearing NAME --planets N`` with the speed
(``--carrier-rpm`` or ``--input-rpm``), and each single fault's kind is ``--kind
NAME=KIND[,KEY=VALUE...]`` (a registered fault kind and its keys, e.g.
``--kind wavy=outer_waviness,order=20,amp0=0,amp=8e-6``; a NAME that is itself a kind
with no required key needs no ``--kind``).
"""

from __future__ import annotations

import numpy as np

MEASURE = "retention"
"""The measure the command's verdict is read from (the one that passes its controls)."""


def kind_table(spec: str, flag: str = "--kind") -> dict:
    """A ``[[faults]]`` table from ``KIND[,KEY=VALUE...]``, every key through the
    registry's rule (no evaluation of the text: numbers by ``float``/``int``)."""
    from epicycle.model import features
    from epicycle.model.features import REQUIRED
    parts = [p.strip() for p in spec.split(",")]
    kind = features.get(parts[0])
    table = {"kind": kind.name}
    for p in parts[1:]:
        k, sep, v = p.partition("=")
        if not sep:
            raise ValueError(f"{flag} {spec!r}: {p!r} must look like KEY=VALUE")
        try:
            key = kind.key(k)
        except KeyError:
            raise ValueError(f"{flag} {spec!r}: {kind.name} has no key {k!r} (keys: "
                             f"{[x.name for x in kind.keys]})") from None
        try:
            val = key.type(v) if key.type is not float else float(v)
        except ValueError:
            raise ValueError(f"{flag} {spec!r}: {k} = {v!r} must be {key.type.__name__}") from None
        key.check(val)
        table[k] = val
    missing = [x.name for x in kind.keys if x.default is REQUIRED and x.name not in table
               and x.name != "planet"]
    if missing:
        raise ValueError(f"{flag} {spec!r}: {kind.name} needs {', '.join(missing)}")
    for x in kind.keys:
        if x.name not in table and x.default not in (REQUIRED, None):
            table[x.name] = x.default
    table.setdefault("planet", 1)
    return table


def couple_files(combined, singles: dict, *, reference, channel=None, fs=None, kinds=None,
                 gearbox=None, teeth=None, bearing=None, geometry=None, planets=None,
                 carrier_rpm=None, input_rpm=None, line_tol=None, seed: int = 0) -> dict:
    """The coupling measures of files (the ``--json`` output); see the module docstring."""
    from epicycle.dsp import coupling as dc
    from epicycle.dsp.io import read_signal, resolve
    from epicycle.lines import catalogue, fault_signatures
    from epicycle.study.analysis import envelope
    from epicycle.study.coupling import evidence_positions, family_name
    kinds = dict(kinds or {})
    line_tol = dc.check_line_tol(dc.LINE_TOL_BINS if line_tol is None else line_tol,
                                 "--line-tol")   # before any file is read
    if not singles:
        raise ValueError("give at least one --single NAME=FILE")
    if reference is None:
        raise ValueError("--reference HEALTHY is needed: a fault's lines are those the healthy "
                         "record of the same machine and operating point does not hold")
    extra = sorted(set(kinds) - set(singles))
    if extra:
        raise ValueError(f"--kind {extra[0]}=...: no --single {extra[0]}=FILE")
    tables = {n: kind_table(k) for n, k in kinds.items()}
    files = {"combined": combined, "reference": reference, **{f"single {n}": p
                                                             for n, p in singles.items()}}
    from pathlib import Path
    seen = {}
    for k, p in files.items():
        key = Path(p).resolve()
        if key in seen:
            raise ValueError(f"{p} is given as {seen[key]} and as {k}: each record must be "
                             "another recording")
        seen[key] = k
    meas = {k: read_signal(p, channel=channel) for k, p in files.items()}
    for k, m in meas.items():
        fs = resolve(fs, m.fs, "fs", files[k])
    n = meas["combined"].signal.size
    for k, m in meas.items():
        if m.signal.size != n:
            raise ValueError(f"{files[k]} ({k}) has {m.signal.size} samples, {combined} {n}: the "
                             "records must have the same length")
    freqs = n_balls = None
    stated = {k: m.frequencies for k, m in meas.items() if m.frequencies}
    if gearbox is not None or teeth is not None:
        from epicycle.diagnose import planetary_kinematics
        machine = planetary_kinematics(combined, meas["combined"], gearbox=gearbox, teeth=teeth,
                                       bearing=bearing, geometry=geometry, planets=planets,
                                       input_rpm=input_rpm, carrier_rpm=carrier_rpm)
        freqs, n_balls = machine.frequencies, machine.n_balls
    elif stated:
        freqs = next(iter(stated.values()))
    else:
        raise ValueError("the records do not state the gearbox's kinematics: give --gearbox "
                         "SCENARIO.toml, or --teeth ZS ZP ZR --bearing NAME --planets N with "
                         "--carrier-rpm or --input-rpm")
    for k, f in stated.items():
        if abs(f["f_c"] - freqs["f_c"]) > 1e-6 * freqs["f_c"]:
            raise ValueError(f"{files[k]} ({k}) was recorded at carrier {60 * f['f_c']:g} rpm, "
                             f"the others at {60 * freqs['f_c']:g} rpm: one operating point is "
                             "needed")
    positions, described = {}, {}
    for name, path in singles.items():
        m = meas[f"single {name}"]
        faults = None
        if name in tables:
            faults = [tables[name]]
        elif m.scenario is not None:
            faults = list(m.scenario.get("faults", []))
            if len(faults) != 1:
                raise ValueError(f"--single {name}={path}: the record holds {len(faults)} "
                                 "faults; a single-fault record is needed (or give --kind "
                                 f"{name}=KIND)")
        else:
            try:
                faults = [kind_table(name, flag=f"--single {name}")]
            except ValueError as exc:
                raise ValueError(f"--single {name}={path}: the record does not state its fault, "
                                 f"and {name!r} is not a kind without required keys ({exc}); "
                                 f"give --kind {name}=KIND[,KEY=VALUE...]") from None
        nb = n_balls
        if nb is None and m.scenario is not None:
            from epicycle.simulation import scenario as scn
            nb = scn.geometry(m.scenario["bearing"]).n_balls
        if nb is None:
            raise ValueError(f"--single {name}: the number of balls is unknown; give --gearbox "
                             "or --bearing")
        cat = catalogue(freqs, nb, fault_signatures(faults, nb))
        fam = family_name(faults, nb)
        positions[name] = evidence_positions(cat, fam)
        described[name] = {"file": str(path), "family": fam, "positions": int(positions[name].size)}

    def env(x):   # the study's pipeline, one definition
        return envelope(x, fs)

    res = dc.couple(env(meas["combined"].signal),
                    {nm: env(meas[f"single {nm}"].signal) for nm in singles},
                    env(meas["reference"].signal), positions, fs=fs, line_tol_bins=line_tol,
                    rng=np.random.default_rng(seed))
    out = {"combined": str(combined), "reference": str(reference), "fs": fs,
           "channel": meas["combined"].channel, "singles": described, **res.as_dict()}
    m = res.measures[MEASURE]
    out["verdict"] = {"measure": MEASURE, "first": m.order[0] if m.significant else None,
                      "verdict": (f"{m.order[0]} first" if m.significant else "inconclusive"),
                      "p_value": round(m.p_value, 5), "reason": m.note or (
                          f"p = {m.p_value:.3g} (order {m.p_order:.3g}, evidence "
                          f"{m.p_evidence:.3g})")}
    return out
