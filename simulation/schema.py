"""The scenario schema: every key of every section as a :class:`~epicycle.model.features.Key`
record, the same records the registry of fault kinds uses (type, SI unit, meaning,
default, range, choices).

One declarative table, read by everything that checks or fills a scenario: the file's
values, the command line's flags and a Python caller's overrides all pass through
:func:`epicycle.simulation.scenario.validate`, which applies each key's own rule from
here and then the rules that involve several keys (the gear arrangement, contact ratios,
the bearing's geometry, the sampling rate against the mesh frequency, the faults'
kinds).  A key's default fills the scenario when it is absent (``None``: absent means
"computed" or "off", as the key's doc says; :data:`~epicycle.model.features.REQUIRED`:
the file or its base must give it).  Values and sources: ``scenarios/default.toml``.
"""

from __future__ import annotations

from epicycle.model.features import REQUIRED, Key
from epicycle.model.frame import OMEGA_MODES
from epicycle.model.planetary import OPTION_RANGES
from epicycle.model.reference import DEFAULT_SPEC, GEOMETRY_DEFAULTS

from .integrate import INTEGRATORS  # one list of integrators

_G, _B, _O, _M = (DEFAULT_SPEC[k] for k in ("gearbox", "bearing", "operating", "mesh"))
"""The model's own defaults (model/reference.py): one source for the schema and the model."""

VARIANTS = ("minimal", "all-faults")
"""Compiled variants a scenario can run on (:func:`epicycle.simulation.scenario.options`)."""

MESH_STIFFNESS = ("square-wave", "geometry", "table", "constant")
"""``[mesh] stiffness``: the contact-ratio square wave, the potential-energy stiffness of
the gears' geometry (:mod:`epicycle.model.tooth_stiffness`), a user table, a constant."""

MAX_SAMPLES = 2e7
"""Most output samples per signal of one run (``duration * fs``): about 30 signals of
8 bytes each are held in memory before they are written."""

MAX_RUN_IN = 100.0
"""Longest run-in, s."""


def _range(name):
    lo, hi = OPTION_RANGES[name]
    return {"lo": lo, "hi": hi}


def _pos(name, unit, doc, default=REQUIRED, **kw):
    return Key(name, float, unit, doc, default=default, lo=0.0, lo_open=True, **kw)


def _nonneg(name, unit, doc, default=REQUIRED, **kw):
    return Key(name, float, unit, doc, default=default, lo=0.0, **kw)


def _ratio(name, doc, default=REQUIRED):
    return Key(name, float, "1", doc + " (fraction of critical; 1 and above is overdamped)",
               default=default, lo=0.0, hi=1.0, hi_open=True)


SECTIONS: dict[str, tuple[Key, ...]] = {
    "scenario": (
        Key("name", str, "", "identifier of the scenario (letters, digits, '_', '-'); names "
            "its result file"),
        Key("description", str, "", "one line of text", default=None),
    ),
    "model": (
        Key("planets", int, "1", "number of planets, equally spaced", default=3, lo=1),
        Key("balls", int, "1", "balls per planet bearing: must agree with [bearing] (given "
            "by the bearing when absent)", default=None, **_range("balls")),
        Key("omega", str, "", "frame speed: 'state' (the carrier's, the paper's) or "
            "'nominal' (constant, Lin & Parker)", default="state", choices=OMEGA_MODES),
        Key("harmonics", int, "1", "waviness harmonics l of eq. 20", default=1,
            **_range("harmonics")),
        Key("table_size", int, "1", "points per mesh-stiffness cycle", default=256,
            **_range("table_size")),
        Key("variant", str, "", "compiled variant: 'minimal' (the faults listed) or "
            "'all-faults' (every kind on the planets with faults)", default="minimal",
            choices=VARIANTS),
        Key("kinds", list, "", "with variant = 'all-faults': the kinds compiled in (default: "
            "every registered kind)", default=None),
        Key("housing", bool, "", "a housing body on isolators carries the supports",
            default=False),
    ),
    "gearbox": (
        Key("z_sun", int, "1", "sun teeth", lo=8),
        Key("z_planet", int, "1", "planet teeth", lo=8),
        Key("z_ring", int, "1", "ring teeth", lo=8),
        _pos("module", "m", "standard module of every gear"),
        Key("pressure_angle", float, "rad", "involute pressure angle, 10-45 deg"),
        _pos("face_width", "m", "face width of every gear"),
        _pos("density", "kg/m^3", "gear material: masses and inertias of the discs and annuli",
             default=_G["density"]),
        _ratio("mesh_damping_ratio", "mesh damping on the mesh's equivalent mass",
               _G["mesh_damping_ratio"]),
        _pos("support_stiffness", "N/m", "sun, ring and carrier bearings",
             default=_G["support_stiffness"]),
        _ratio("support_damping_ratio", "supports, pins and bore fits", _G["support_damping_ratio"]),
        _pos("ring_torsional_stiffness", "N m/rad", "ring's torsional support (1e9 N/m on the "
             "ring's pitch radius when absent)", default=None),
        _pos("carrier_mass", "kg", "carrier (computed from the geometry when absent)",
             default=None),
        _pos("carrier_inertia", "kg m^2", "carrier (computed when absent)", default=None),
        _pos("housing_mass", "kg", "housing body ([model] housing = true)", default=_G["housing_mass"]),
        _pos("housing_stiffness", "N/m", "isolators under the housing", default=_G["housing_stiffness"]),
        _ratio("housing_damping_ratio", "isolators under the housing", _G["housing_damping_ratio"]),
        Key("addendum_coefficient", float, "1", "addendum in modules",
            default=GEOMETRY_DEFAULTS["addendum_coefficient"],
            lo=0.5, hi=1.5),
        Key("dedendum_coefficient", float, "1", "dedendum in modules (above the addendum, "
            "at most 2)", default=GEOMETRY_DEFAULTS["dedendum_coefficient"], lo=0.0, lo_open=True, hi=2.0),
        Key("fillet_radius_coefficient", float, "1", "root fillet radius of the rack in "
            "modules (ISO 53: 0.25-0.4)", default=GEOMETRY_DEFAULTS["fillet_radius_coefficient"],
            lo=0.0, hi=0.6),
        Key("youngs_modulus", float, "Pa", "of the gears",
            default=GEOMETRY_DEFAULTS["youngs_modulus"],
            lo=1e9, hi=1e12),
        Key("poisson_ratio", float, "1", "of the gears",
            default=GEOMETRY_DEFAULTS["poisson_ratio"], lo=0.0, hi=0.5,
            hi_open=True),
        _pos("sun_bore_radius", "m", "the sun's bore (the tooth's foundation; computed "
             "when absent)", default=None),
    ),
    "mesh": (
        Key("stiffness", str, "", "mesh stiffness model", choices=MESH_STIFFNESS),
        _pos("single_pair_stiffness", "N/m", "one tooth pair's stiffness of the square "
              "wave (ISO 6336 c' times the face width when absent)", default=None),
        _nonneg("smoothing", "1", "raised-cosine edges of the double-contact zones, cycles",
                default=_M["smoothing"]),
        Key("sun_planet", list, "N/m", "stiffness over one mesh cycle (stiffness = 'table')",
            default=None),
        Key("ring_planet", list, "N/m", "stiffness over one mesh cycle (stiffness = 'table')",
            default=None),
        Key("sun_ring_phase", float, "1", "cycles between the sun and ring meshes of a "
            "planet", default=_M["sun_ring_phase"]),
    ),
    "bearing": (
        Key("catalogue", str, "", "catalogue bearing, or 'custom' with d_ball, d_pitch, "
            "n_balls (absent: custom)", default=None),
        _pos("d_ball", "m", "ball diameter (catalogue = 'custom')", default=None),
        _pos("d_pitch", "m", "pitch diameter (catalogue = 'custom')", default=None),
        Key("n_balls", int, "1", "balls (catalogue = 'custom')", default=None, lo=3, hi=100),
        _nonneg("clearance", "m", "c of eq. 11, the free radial travel"),
        _pos("conformity", "1", "groove radius over ball diameter", default=_B["conformity"]),
        _pos("m_inner", "kg", "inner race with its share of the pin", default=_B["m_inner"]),
        _pos("m_outer", "kg", "outer race", default=_B["m_outer"]),
        _pos("m_sprung", "kg", "sprung mass (Sawalhi & Randall 2008)", default=_B["m_sprung"]),
        _pos("sprung_frequency", "Hz", "the bearing's high-frequency resonance",
             default=_B["sprung_frequency"]),
        _ratio("sprung_damping_ratio", "sprung mass", _B["sprung_damping_ratio"]),
        _pos("k_pin", "N/m", "inner race press fit on the pin", default=_B["k_pin"]),
        _pos("k_bore", "N/m", "outer race press fit in the planet bore", default=_B["k_bore"]),
        _nonneg("cage0", "rad", "initial cage angle", default=_B["cage0"]),
    ),
    "operating": (
        _pos("outer_race_speed", "rad/s", "the outer race's speed relative to the carrier"),
        _nonneg("load_torque", "N m", "on the carrier"),
        _pos("motor_inertia", "kg m^2", "the motor", default=_O["motor_inertia"]),
        _pos("load_inertia", "kg m^2", "the load (brake drum)", default=_O["load_inertia"]),
        _pos("input_shaft_stiffness", "N m/rad", "coupling to the sun", default=_O["input_shaft_stiffness"]),
        _pos("output_shaft_stiffness", "N m/rad", "carrier to the load",
             default=_O["output_shaft_stiffness"]),
        _pos("speed_loop_bandwidth", "Hz", "motor speed regulation",
             default=_O["speed_loop_bandwidth"]),
    ),
    "simulation": (
        Key("run_in", float, "s", "simulated and discarded after the static equilibrium",
            lo=0.0, hi=MAX_RUN_IN),
        _pos("duration", "s", "recorded"),
        _pos("fs", "Hz", "output rate", hi=1e7),
        Key("integrator", str, "", "integrator", choices=INTEGRATORS),
        Key("rtol", float, "1", "relative tolerance", lo=1e-12, hi=1e-2),
        _pos("chunk", "s", "per integration chunk (progress, partial results)", default=0.05),
        _pos("max_step", "s", "largest integrator step", default=None),
        Key("oversample", int, "1", "internal rate over fs ('auto': nothing below the "
            "model's highest natural frequency folds; 1: point samples)", default="auto",
            lo=1, hi=64, choices=("auto",)),
        Key("noise_snr_db", float, "dB", "white noise added to every signal", default=None,
            lo=-40.0, hi=200.0),
        Key("seed", int, "1", "noise seed", default=0, lo=0, hi=2 ** 63 - 1),
        Key("allow_aliasing", bool, "", "allow fs below 2.56 x the mesh frequency",
            default=False),
    ),
}
"""Every section's keys.  ``[parameters]`` (raw model parameters, SI, any name of
``docs/derived/coordinates.md``), ``[[sensors]]`` and ``[[faults]]`` (the registry's
kinds) have their own rules."""


def keys(section: str) -> dict[str, Key]:
    return {k.name: k for k in SECTIONS[section]}


def defaults(section: str) -> dict:
    """The defaults of a section's keys that have one (not ``None`` nor required)."""
    return {k.name: k.default for k in SECTIONS[section]
            if k.default is not REQUIRED and k.default is not None}

