"""The study's scenarios, generated from a compact description.

The paper's set (24 with the healthy case):

* healthy;
* single distributed faults on the inner race, outer race and ball, waviness orders 4,
  8, 14 and 20, ``Pi_0 = 1 um``, ``Pi_p = 8 um`` (sec. 4.3.1);
* single localized faults on the inner race, outer race and ball (sec. 4.3.2);
* the 4 combined distributed cases (``Pi_0 = 0``, ``Pi_p = 8 um``, order 20, sec. 4.3.3)
  and the 4 combined localized cases (sec. 4.3.4).

Beyond the paper (``--full``): the 49 distributed x localized combinations of its
Fig. 17, every non-empty set of distributed faults with every non-empty set of
localized faults.

Each scenario has a stable id (``dist-inner-o14``, ``loc-outer``, ``dcomb-io``,
``lcomb-iob``, ``mix-d_io-l_b``) and a content hash of its merged data.  Spall sizes,
which the paper does not give, are documented in :data:`SPALL`.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from epicycle.model import features
from epicycle.simulation import scenario as scn

LOCATIONS = ("inner", "outer", "ball")
SHORT = {"inner": "i", "outer": "o", "ball": "b"}
ORDERS = (4, 8, 14, 20)
WAVINESS_SINGLE = {"amp0": 1e-6, "amp": 8e-6}      # paper sec. 4.2
WAVINESS_COMBINED = {"amp0": 0.0, "amp": 8e-6, "order": 20}  # paper sec. 4.3.3 / 5
SPALL = {
    "inner": {"depth": 10e-6, "width": 0.05, "start": 4.6874, "taper": 0.5},
    "outer": {"depth": 10e-6, "width": 0.05, "start": 0.0, "taper": 0.5},
    "ball": {"depth": 10e-6, "width": 0.3, "start": 0.0, "taper": 0.5, "ball": 1},
}
"""Spalls (not given by the paper): 0.05 rad wide on the races (0.64 mm on the inner,
1.04 mm on the outer race), 0.3 rad of ball rotation (1.2 mm) on ball 1, all 10 um deep
(within what a 7.9 mm ball can drop into), Tukey taper 0.5.  The inner race does not
turn in the carrier frame, so its spall is placed in the load zone: the mesh forces push
the planet forward, so the balls at ``phi = -pi/2`` (3 pi/2) carry the load; the spall
spans 3 pi/2 -/+ 0.025 rad (a stationary defect outside the load zone gives no signal)."""


def _waviness(loc, **kw):
    f = {"kind": f"{loc}_waviness", "planet": 1, **kw}
    if loc == "ball":
        f["ball"] = 1
    return f


def _spall(loc):
    return {"kind": f"{loc}_spall", "planet": 1, **SPALL[loc]}


def _subsets():
    return [c for r in (1, 2, 3) for c in combinations(LOCATIONS, r)]


def _tag(locs):
    return "".join(SHORT[x] for x in locs)


def describe(full: bool = False) -> list[dict]:
    """The compact description: ``[{id, group, faults, singles}]``.

    ``singles`` lists, for a combined case, the ids of the single-fault scenarios it is
    compared with (coherence, sec. 4.3).
    """
    out = [{"id": "healthy", "group": "healthy", "faults": [], "singles": []}]
    for loc in LOCATIONS:
        for order in ORDERS:
            out.append({"id": f"dist-{loc}-o{order}", "group": "distributed",
                        "faults": [_waviness(loc, order=order, **WAVINESS_SINGLE)],
                        "singles": [], "location": loc, "order": order})
    for loc in LOCATIONS:
        out.append({"id": f"loc-{loc}", "group": "localized", "faults": [_spall(loc)],
                    "singles": [], "location": loc})
    for locs in _subsets():
        if len(locs) < 2:
            continue
        out.append({"id": f"dcomb-{_tag(locs)}", "group": "combined distributed",
                    "faults": [_waviness(x, **WAVINESS_COMBINED) for x in locs],
                    "singles": [f"dist-{x}-o20" for x in locs], "locations": list(locs)})
    for locs in _subsets():
        if len(locs) < 2:
            continue
        out.append({"id": f"lcomb-{_tag(locs)}", "group": "combined localized",
                    "faults": [_spall(x) for x in locs],
                    "singles": [f"loc-{x}" for x in locs], "locations": list(locs)})
    if full:
        for d in _subsets():
            for loc in _subsets():
                out.append({"id": f"mix-d_{_tag(d)}-l_{_tag(loc)}", "group": "distributed x localized",
                            "faults": [_waviness(x, **WAVINESS_COMBINED) for x in d]
                            + [_spall(x) for x in loc],
                            "singles": [f"dist-{x}-o20" for x in d] + [f"loc-{x}" for x in loc],
                            "distributed": list(d), "localized": list(loc)})
    return out


STUDY_DURATION = 8.0
"""Seconds recorded per study scenario: 0.125 Hz bins, so that the Blackman-Harris main
lobe (+/- 4 bins, +/- 0.5 Hz) separates the clusters of lines 0.49-0.58 Hz apart
(``3 f_o^c - BPFO^c`` and its kin, docs/lines.md section 2)."""

OPERATING_POINTS = {
    "A": {"outer_race_speed": 70.0, "load_torque": 120.0},
    "B": {"outer_race_speed": 50.0, "load_torque": 80.0},
    "C": {"outer_race_speed": 90.0, "load_torque": 160.0},
}
"""The realisations' operating points: A the default (paper sec. 5), B the diagnosis
loop's, C faster and more loaded."""

REALISATIONS = {"A": 3, "B": 1, "C": 1}
"""Simulated realisations per operating point (each analysed with 2 noise seeds and 2
durations, study/coupling.py): 5 realisations x 2 seeds = 10 readings of each
segmentation; the A0 set is the study's own records."""

REALISATION_IDS = ("healthy", "dist-inner-o20", "dist-outer-o20", "dist-ball-o20", "loc-inner",
                   "loc-outer", "loc-ball")
"""The single-fault and healthy scenarios every realisation set repeats beside the
combined cases."""


def realisation_values(set_id: str) -> dict:
    """The drawn values of one realisation set (``"A0"``: the study's own, undrawn):
    ``cage0``, the spalls' ``start`` and the waviness ``phase`` (rad).  The inner spall
    stays in the load zone (3 pi/2 +/- 0.15 rad; elsewhere a stationary defect gives no
    signal), the outer race and ball spalls anywhere."""
    import zlib
    if set_id == "A0":
        return {}
    rng = np.random.default_rng(zlib.crc32(set_id.encode()))
    two_pi = 2 * np.pi
    return {"cage0": float(rng.uniform(0, two_pi)),
            "start": {"inner": float(SPALL["inner"]["start"] + rng.uniform(-0.15, 0.15)),
                      "outer": float(rng.uniform(0, two_pi)), "ball": float(rng.uniform(0, two_pi))},
            "phase": {loc: float(rng.uniform(0, two_pi)) for loc in LOCATIONS}}


def describe_realisations(realisations: dict | None = None) -> list[dict]:
    """The realisation sets' scenarios: for every set (operating point and index, except
    ``A0``, the study's own records) the healthy case, the six single faults the combined
    cases are compared with, and the eight combined cases; ids ``<id>--<set>``."""
    base = [d for d in describe() if d["id"] in REALISATION_IDS or d["group"] in
            ("combined distributed", "combined localized")]
    out = []
    for op, n in (REALISATIONS if realisations is None else realisations).items():
        if op not in OPERATING_POINTS:
            raise ValueError(f"realisations: operating point {op!r} is not one of "
                             f"{sorted(OPERATING_POINTS)}")
        for r in range(n):
            set_id = f"{op}{r}"
            if set_id == "A0":
                continue
            v = realisation_values(set_id)
            for d in base:
                faults = []
                for f in d["faults"]:
                    f = dict(f)
                    kind = features.get(f["kind"])
                    if kind.pattern == "spall":
                        f["start"] = v["start"][kind.location]
                    else:
                        f["phase"] = v["phase"][kind.location]
                    faults.append(f)
                out.append({**d, "id": f"{d['id']}--{set_id}", "base_id": d["id"],
                            "set": set_id, "faults": faults, "cage0": v["cage0"],
                            "operating": OPERATING_POINTS[op],
                            "singles": [f"{s}--{set_id}" for s in d["singles"]]})
    return out


def singles_of(d) -> dict:
    """``{name: single scenario id}`` of a combined case (names: locations, or ``d-``/``l-``
    prefixed locations for the distributed x localized cases)."""
    if d["group"] == "distributed x localized":
        names = [f"d-{x}" for x in d["distributed"]] + [f"l-{x}" for x in d["localized"]]
    else:
        names = list(d["locations"])
    return dict(zip(names, d["singles"]))


def build_realisations(realisations: dict | None = None, *, duration: float | None = None,
                       run_in: float | None = None,
                       mesh: str | None = None) -> list[tuple[dict, scn.Scenario]]:
    """``[(description, Scenario)]`` of :func:`describe_realisations`."""
    return _build(describe_realisations(realisations), duration, run_in, mesh)


def build_scenarios(full: bool = False, *, duration: float | None = None,
                    run_in: float | None = None,
                    mesh: str | None = None) -> list[tuple[dict, scn.Scenario]]:
    """``[(description, Scenario)]``, every scenario merged over ``scenarios/default.toml``
    (recorded for :data:`STUDY_DURATION` unless ``duration`` says otherwise; ``mesh``: the
    ``[mesh] stiffness`` model, the default's square wave unless given)."""
    return _build(describe(full), duration, run_in, mesh)


CRACK_KIND = "tooth_crack"
"""The gear fault kind the study's experiments add to its bearing faults (the cracks
experiment, the diagnosis of gear faults)."""


def study_kinds() -> tuple:
    """The kinds the study's variant compiles in: those of its cases and its diagnosis
    loop, and the tooth crack.  A kind added to the registry does not join it (nor
    rebuild it) until a study case uses it."""
    used = {f["kind"] for d in describe(full=True) + describe_loop() for f in d["faults"]}
    return tuple(sorted(used | {CRACK_KIND}))


def study_model() -> dict:
    """The ``[model]`` table of every study scenario: the paper's model, one variant for
    all of them (the study's kinds on planet 1, absent faults switched off) and no
    housing body (the paper's gearbox stands on rigid ground; with the housing the same
    IAS lines appear, but some amplitudes change by up to 2x, so the study would no
    longer be the paper's system)."""
    return {"variant": "all-faults", "kinds": list(study_kinds()), "housing": False}


def _build(descs, duration, run_in, mesh=None):
    out = []
    for d in descs:
        sim = {"duration": STUDY_DURATION}
        if duration is not None:
            sim["duration"] = duration
        if run_in is not None:
            sim["run_in"] = run_in
        data = {"base": "default", "scenario": {"name": d["id"].replace("-", "_"),
                                                "description": d["group"]},
                "model": study_model(), "faults": d["faults"],
                "simulation": sim}
        if "operating" in d:
            data["operating"] = dict(d["operating"])
        if "cage0" in d:
            data["bearing"] = {"cage0": d["cage0"]}
        if mesh is not None:
            data["mesh"] = {"stiffness": mesh}
        out.append((d, scn.from_dict(data, f"study:{d['id']}")))
    return out


# --- the diagnosis loop: simulated measurements for ``epicycle diagnose --gearbox`` -----

LOOP_OPERATING = {"outer_race_speed": 50.0, "load_torque": 80.0}
"""The loop's operating point, other than the default's (70 rad/s, 120 N m): outer race
at 50 rad/s relative to the carrier, 80 N m of load (docs/results.md)."""

LOOP_SENSOR = {"name": "top", "angle": 1.5707963267948966, "width": 3.141592653589793}
"""The loop's fixed sensor: on the ring at 90 degrees, a Hann transfer-path window of pi
(McFadden & Smith 1985), recorded as ``/signals/sensor_top``."""

LOOP_RECORD = {"duration": 16.0, "fs": 20000.0, "noise_snr_db": 0.0}
"""16 s at 20 kHz (the sensor keeps the bearings' 6 kHz sprung-mass path) with white
noise at 0 dB SNR.  At 8 s the weaker spall of inner + outer is missed on the fixed
sensor (its load-zone sidebands stand 9-10 dB over the floor, 12 needed); 16 s doubles
the lines' height over the noise floor per bin (+3 dB, docs/results.md)."""


def describe_loop() -> list[dict]:
    """The loop's cases: two healthy records (``healthy``, the reference, and
    ``healthy-b``, another noise seed), the three single spalls, the four combined
    spalls, and the single distributed faults (waviness, orders :data:`ORDERS`)."""
    out = [{"id": "healthy", "group": "healthy", "faults": [], "truth": []},
           {"id": "healthy-b", "group": "healthy", "faults": [], "truth": []}]
    for locs in _subsets():
        group = "localized" if len(locs) == 1 else "combined localized"
        tag = f"loc-{locs[0]}" if len(locs) == 1 else f"lcomb-{_tag(locs)}"
        out.append({"id": tag, "group": group, "faults": [_spall(x) for x in locs],
                    "truth": list(locs)})
    for loc in LOCATIONS:
        for order in ORDERS:
            out.append({"id": f"dist-{loc}-o{order}", "group": "distributed",
                        "faults": [_waviness(loc, order=order, **WAVINESS_SINGLE)],
                        "truth": [loc], "order": order})
    return out


def build_loop(ids=None, *, operating: dict | None = None, record: dict | None = None,
               seed: int = 11) -> list[tuple[dict, scn.Scenario]]:
    """``[(description, Scenario)]`` of the loop's cases (all, or those in ``ids``).

    Every case records the carrier IAS and :data:`LOOP_SENSOR` at :data:`LOOP_RECORD`
    and the operating point ``operating`` (default :data:`LOOP_OPERATING`); each case's
    noise seed is ``seed`` plus a hash of its id (independent of which cases are built).
    """
    import zlib
    descs = describe_loop()
    known = [d["id"] for d in descs]
    if ids is not None:
        bad = [i for i in ids if i not in known]
        if bad:
            raise ValueError(f"loop cases {bad} are not among {known}")
        descs = [d for d in descs if d["id"] in ids]
    rec = {**LOOP_RECORD, **(record or {})}
    out = []
    for d in descs:
        data = {"base": "default", "scenario": {"name": d["id"].replace("-", "_"),
                                                "description": f"diagnosis loop: {d['group']}"},
                "model": study_model(),
                "operating": dict(operating or LOOP_OPERATING),
                "simulation": {"run_in": 0.3, **rec,
                               "seed": (seed + zlib.crc32(d["id"].encode())) % 2 ** 32},
                "sensors": [dict(LOOP_SENSOR)], "faults": d["faults"]}
        out.append((d, scn.from_dict(data, f"loop:{d['id']}")))
    return out
