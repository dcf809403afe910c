"""Scenario files (TOML): gearbox, bearing, faults, operating point, integration.

A scenario is read with :mod:`tomllib` (never evaluated), checked key by key against
:data:`SCHEMA`, merged over its ``base`` (``base = "default"`` names
``scenarios/default.toml``, whose every value states its source), validated as a whole,
and turned into model options and SI parameter values by :func:`to_model`.  Every
problem raises :class:`ScenarioError` naming the key, the value and the rule, before
any build or integration.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

from epicycle.kinematics import (
    arrangement_problems,
    carrier_speed_for_outer_race,
    planetary_frequencies,
)
from epicycle.model import features
from epicycle.model.features import Context, FeatureError
from epicycle.model.hertz import CATALOGUE, BallBearingGeometry
from epicycle.model.planetary import ModelOptions
from epicycle.model.reference import (
    GEOMETRY_DEFAULTS,
    bearing_geometry,
    contact_ratio,
    gearbox_values,
    geometry_mesh_stiffness,
)

from . import schema
from .schema import MAX_RUN_IN, MAX_SAMPLES, MESH_STIFFNESS, SECTIONS, VARIANTS  # noqa: F401

SCENARIO_DIR = Path(__file__).resolve().parent.parent / "scenarios"


class ScenarioError(ValueError):
    """A scenario value that breaks a rule; the message names key, value and rule."""


_NUM = (int, float)


def _check_tooth_geometry(data, err):
    """The ``[gearbox]`` tooth-geometry keys (model/reference.py GEOMETRY_DEFAULTS): their
    ranges (:func:`_check_tooth_ranges`), and with ``stiffness = "geometry"`` the geometry
    itself (a tooth that comes to a point, a fillet that does not fit, interference),
    before anything is built."""
    g = {**GEOMETRY_DEFAULTS, **data["gearbox"]}
    if data["mesh"].get("stiffness") == "geometry":
        from epicycle.model.tooth_stiffness import GeometryError
        try:
            geometry_mesh_stiffness({"gearbox": data["gearbox"], "bearing": data["bearing"]}, 16)
        except (GeometryError, ValueError) as e:
            named = [k for k in GEOMETRY_DEFAULTS if k in str(e)]
            key = f"gearbox.{named[0]}" if named else "gearbox.z_sun, z_planet, z_ring, module"
            value = g[named[0]] if named else "..."
            err(key, value, f"gives no potential-energy mesh stiffness (mesh.stiffness = "
                f"\"geometry\"): {e}")


def _check_tooth_ranges(data, err):
    """The tooth-geometry rules across keys (each key's own range is in the schema)."""
    g = {**GEOMETRY_DEFAULTS, **data["gearbox"]}
    if not g["addendum_coefficient"] < g["dedendum_coefficient"]:
        err("gearbox.dedendum_coefficient", g["dedendum_coefficient"],
            f"must exceed the addendum ({g['addendum_coefficient']:g} modules: a tip clearance) "
            "and be at most 2 modules")
    r_root = g["module"] * (g["z_sun"] / 2 - g["dedendum_coefficient"])
    if g["sun_bore_radius"] is not None and not 0 < g["sun_bore_radius"] < r_root:
        err("gearbox.sun_bore_radius", g["sun_bore_radius"], f"must be > 0 and below the sun's "
            f"root radius {r_root:.6g} m")


CLEARANCE_LIMIT = 0.02
"""Largest free radial travel ``c`` of a ball bearing, as a fraction of its ball diameter
(ISO 5753 group C5 of a 20 mm bore is 30-48 um of radial internal clearance, 2c, on 8 mm
balls: c / D_b ~ 0.003; 0.02 leaves 6x that, beyond which the contact model of eq. 11 no
longer describes a rolling bearing)."""

SENSOR_KEYS = {"name": str, "angle": _NUM, "width": _NUM, "mass": _NUM}
SENSOR_MASS = (1e-3, 1e5)
"""Plausible effective masses of a sensor's force path, kg (1 g to 100 t: the signal is
the path's force over it, and a mass outside overflows or vanishes)."""
"""``[[sensors]]``: a fixed sensor on the ring (simulation/output.py sensor_signals)."""



def fault_keys(kind: str) -> dict:
    """``[[faults]]`` keys of a registered kind and their types (model/features.py)."""
    return features.get(kind).key_types()


def _merge(base, over):
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def read_toml(path: Path, what: str = "scenario file", error=None) -> dict:
    """A TOML file's tables (parsed, never evaluated); one-line errors naming the file."""
    error = error or ScenarioError
    path = Path(path)
    if path.is_dir():
        raise error(f"{what} {str(path)!r} is a folder, not a file")
    if not path.is_file():
        raise error(f"{what} {str(path)!r} does not exist")
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not a UTF-8 text file (byte {exc.start}); a TOML {what} is needed"
                    + (" (this is an HDF5 result)" if path.read_bytes()[:8] == b"\x89HDF\r\n\x1a\n"
                       else "")) from None
    except OSError as exc:
        raise error(f"{path}: cannot be read ({exc.strerror})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML ({exc})") from None


def _read(path: Path) -> dict:
    return read_toml(path)


@dataclass(frozen=True)
class Scenario:
    """A scenario resolved once: the merged, validated TOML data with the schema's
    defaults filled in (read it, do not change it: :meth:`with_overrides` makes another),
    its source, and what validation derived from it: the planet bearing's
    ``geometry``, the characteristic ``frequencies`` (Hz, keys as ``epicycle
    frequencies``) and the fault checks' ``context``.  Every consumer reads these; none
    derives them again."""

    data: dict
    source: str
    geometry: BallBearingGeometry
    frequencies: MappingProxyType
    context: Context

    @property
    def name(self) -> str:
        return self.data["scenario"]["name"]

    @property
    def planets(self) -> int:
        return self.data["model"]["planets"]

    @property
    def faults(self) -> tuple:
        """The ``[[faults]]`` tables (validated, each with its kind's keys)."""
        return tuple(self.data.get("faults", []))

    @property
    def sites(self) -> tuple:
        """Where each fault sits (:class:`~epicycle.model.features.FaultSite`)."""
        return tuple(features.get(f["kind"]).site(f) for f in self.faults)

    @property
    def sensors(self) -> tuple:
        """The ``[[sensors]]`` tables."""
        return tuple(self.data.get("sensors", []))

    @property
    def operating(self) -> dict:
        """The operating point: ``outer_race_speed`` (rad/s, the outer race against the
        carrier), ``load_torque`` (N m) and the carrier's speed ``carrier_speed``
        (rad/s), from the frequencies validation derived."""
        op = self.data["operating"]
        return {"outer_race_speed": op["outer_race_speed"], "load_torque": op["load_torque"],
                "carrier_speed": 2 * math.pi * self.frequencies["f_c"]}

    def options(self, variant: str | None = None) -> ModelOptions:
        """The model options of this scenario (:func:`options`)."""
        return options(self, variant)

    @property
    def content_hash(self) -> str:
        blob = json.dumps(self.data, sort_keys=True, default=float)
        return hashlib.sha256(blob.encode()).hexdigest()

    def to_toml(self) -> str:
        return dumps_toml(self.data)

    def with_overrides(self, **sections) -> Scenario:
        return from_dict(_merge(self.data, sections), self.source)


def load(path, base_dir: Path | None = None, overrides: dict | None = None,
         flags: str = "") -> Scenario:
    """Read, merge over the base, apply ``overrides`` (``{section: {key: value}}``: the
    command line's flags, through the same rules as the file's values) and validate a
    scenario file, once.  ``flags`` names the overriding flags in error messages."""
    path = Path(path)
    data = _read(path)
    if overrides:
        data = _merge(data, overrides)
    try:
        return from_dict(data, str(path), base_dir or SCENARIO_DIR)
    except ScenarioError as exc:
        if flags and overrides:
            raise ScenarioError(f"{flags}: {exc}") from None
        raise


def from_dict(data: dict, source: str = "<dict>", base_dir: Path | None = None) -> Scenario:
    data = copy.deepcopy(data)
    base = data.pop("base", None)
    if base is not None:
        if not isinstance(base, str) or not base.isidentifier():
            raise ScenarioError(f"{source}: base = {base!r} must name a file in scenarios/")
        data = _merge(_read((base_dir or SCENARIO_DIR) / f"{base}.toml"), data)
        data.pop("base", None)
    r = validate(data, source)
    return Scenario(data, source, r.geometry, MappingProxyType(r.frequencies), r.context)


def _type_ok(v, t):
    if isinstance(t, tuple) and t is not _NUM:
        return any(_type_ok(v, x) for x in t)
    if t is _NUM:
        return isinstance(v, _NUM) and not isinstance(v, bool)
    if t is int:
        return isinstance(v, int) and not isinstance(v, bool)
    return isinstance(v, t)


def _nearest(name, known) -> str:
    """``"; did you mean 'x'?"`` for the closest known name, or ``""``."""
    import difflib
    close = difflib.get_close_matches(str(name), [str(k) for k in known], n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


SPEED_FACTOR_LIMIT = 1.0e6
"""Highest speed factor ``n d_m`` of a planet bearing, rpm x mm: the outer race's speed
against the carrier times the pitch diameter.  Oil-lubricated deep-groove ball bearings
are rated up to about 0.5-1e6 in rolling-bearing practice (the ``n d_m`` speed factor of
manufacturers' catalogues); above 1e6 the model's premises (no centrifugal ball loads,
no gyroscopic moments, no cage slip, no lubricant film) no longer hold."""

FS_PER_MESH = 2.56
"""``simulation.fs`` must be at least this many times the mesh frequency (the analyser
convention: the mesh line inside the band below the anti-alias filter's edge), unless
``simulation.allow_aliasing = true``."""

WAVINESS_LIMIT = 2.0
"""Waviness amplitude ``amp0 + amp`` at most this many times the clearance plus the Hertz
approach of the most loaded ball (module docstring of :func:`waviness_limit`)."""


def waviness_limit(data: dict, geo) -> tuple[float, float, float]:
    """``(limit, clearance, hertz approach)`` for a race's waviness amplitude, m.

    The most loaded ball of a planet bearing under its static radial load ``F_r = T / (N
    r_c)`` carries ``Q = 5 F_r / n_b`` (Stribeck's approximation) and
    approaches by ``(Q / K)^(2/3)`` (the model's Hertz stiffness ``K``); a waviness of more
    than :data:`WAVINESS_LIMIT` times ``c + delta`` drives contacts far past that, into
    forces the Hertz law of a smooth elastic contact does not describe (1 mm on a 5 um
    clearance gives 3e5 N).  Measured waviness amplitudes are 0.1-10 um.
    """
    from epicycle.model.hertz import ball_stiffness
    g = data["gearbox"]
    planets = data["model"]["planets"]
    r_c = g["module"] * (g["z_sun"] + g["z_planet"]) / 2
    f_r = data["operating"]["load_torque"] / (planets * r_c)
    q = 5 * f_r / geo.n_balls
    delta = (q / ball_stiffness(geo)) ** (2 / 3) if q > 0 else 0.0
    c = data["bearing"]["clearance"]
    return WAVINESS_LIMIT * (c + delta), c, delta


def _check_keys(data: dict, err) -> None:
    """Each section's keys through their :class:`~epicycle.model.features.Key` records
    (:mod:`epicycle.simulation.schema`): known, of their type, in their range, present
    when required; the defaults filled in."""
    known = list(SECTIONS) + ["parameters", "faults", "sensors"]
    for sec in data:
        if sec not in known:
            err(f"[{sec}]", "...", f"unknown section{_nearest(sec, known)} (allowed: "
                f"{sorted(known)})")
    for sec in list(SECTIONS) + ["parameters"]:
        if sec not in data:
            err(f"[{sec}]", None, "section missing (or set base = \"default\")")
        if not isinstance(data[sec], dict):
            err(f"[{sec}]", data[sec], "must be a table")
    for k, v in data["parameters"].items():   # raw model parameters (names: the model's)
        if not _type_ok(v, _NUM) or not math.isfinite(v):
            err(f"parameters.{k}", v, "must be a finite number (SI)")
    for sec, keys in SECTIONS.items():
        table = data[sec]
        by_name = schema.keys(sec)
        for k, v in table.items():
            if k not in by_name:
                err(f"{sec}.{k}", v, f"unknown key{_nearest(k, by_name)} (allowed: "
                    f"{sorted(by_name)})")
            try:
                by_name[k].check(v)
            except FeatureError as exc:
                err(f"{sec}.{k}", v, exc.rule)
        for key in keys:
            if key.required and key.name not in table:
                err(f"{sec}.{key.name}", None, "required value missing")
        for k, v in schema.defaults(sec).items():
            table.setdefault(k, v)


def validate(data: dict, source: str = "<dict>") -> Resolved:
    """Check every key, type and rule (each key's own from the schema, then those that
    involve several); fill the schema's defaults into ``data``; return what the checks
    derived (the bearing geometry, the frequencies), so that nothing derives them again.
    Raise :class:`ScenarioError`."""
    def err(key, value, rule):
        raise ScenarioError(f"{source}: {key} = {value!r}: {rule}")

    _check_keys(data, err)
    name = data["scenario"]["name"]
    if not name.replace("-", "_").isidentifier():
        err("scenario.name", name, "must be an identifier (letters, digits, '_', '-')")
    g = data["gearbox"]
    planets = data["model"]["planets"]
    # concentric gears, equal spacing, room for the planets: one rule set, shared with
    # the diagnosis (epicycle.kinematics.arrangement_problems)
    for what, value, rule in arrangement_problems(g["z_sun"], g["z_planet"], g["z_ring"], planets):
        key = {"z_ring": "gearbox.z_ring", "planets": "model.planets"}.get(what, f"gearbox.{what}")
        if what == "z_sun + z_ring":
            rule = rule.replace(f"the {planets} planets", f"model.planets = {planets}")
        err(key, value, rule)
    m_ = data["model"]
    if "kinds" in m_:
        ks = m_["kinds"]
        names = features.kind_names()
        if m_["variant"] != "all-faults":
            err("model.kinds", ks, "goes with model.variant = \"all-faults\" (the kinds it "
                "compiles in)")
        if not ks or not all(isinstance(k, str) for k in ks) or len(set(ks)) != len(ks):
            err("model.kinds", ks, "must be a non-empty list of distinct kind names")
        for k in ks:
            if k not in names:
                err("model.kinds", k, f"is not a fault kind{_nearest(k, names)} (kinds: "
                    f"{list(names)})")
        for i, f in enumerate(data.get("faults", [])):
            if isinstance(f, dict) and f.get("kind") in names and f["kind"] not in ks:
                err(f"faults[{i}].kind", f["kind"], f"must be among model.kinds {ks} (the "
                    "variant would not carry it)")
    pa = g["pressure_angle"]
    if not math.radians(10) <= pa <= math.radians(45):
        hint = (f" (it looks like degrees: {pa:g} deg = {math.radians(pa):.6g} rad)"
                if 10 <= pa <= 45 else "")
        err("gearbox.pressure_angle", pa, "must be an involute pressure angle in [10, 45] deg = "
            f"[{math.radians(10):.4f}, {math.radians(45):.4f}] rad{hint}")
    m = data["mesh"]
    _check_tooth_ranges(data, err)
    if m["stiffness"] == "square-wave":   # model/reference.py mesh_stiffness_table
        try:
            ha = g["addendum_coefficient"]
            eps = {"sun": contact_ratio(g["z_sun"], g["z_planet"], False, g["module"],
                                        g["pressure_angle"], ha),
                   "ring": contact_ratio(g["z_planet"], g["z_ring"], True, g["module"],
                                         g["pressure_angle"], ha)}
        except ValueError:
            eps = {"sun": float("nan"), "ring": float("nan")}
        for name, e in eps.items():
            if not 1 < e < 2:
                err("gearbox.z_sun, z_planet, z_ring, pressure_angle", "...", f"give a {name}-planet "
                    f"contact ratio of {e:.4g}; the square-wave mesh needs it in (1, 2) (or use "
                    "mesh.stiffness = 'table')")
        smooth = m["smoothing"]
        room = min(min(e - 1, 2 - e) for e in eps.values())
        if not 0 < smooth < room:
            err("mesh.smoothing", smooth, f"must be in (0, {room:.4g}) cycles: smaller than both "
                "contact zones of the mesh cycle")
    if m["stiffness"] == "geometry":   # each pair's engagement ramp (tooth_stiffness)
        ha = g["addendum_coefficient"]
        try:
            eps = [contact_ratio(g["z_sun"], g["z_planet"], False, g["module"],
                                 g["pressure_angle"], ha),
                   contact_ratio(g["z_planet"], g["z_ring"], True, g["module"],
                                 g["pressure_angle"], ha)]
        except ValueError:
            eps = []
        room = min([min(e % 1.0, 1 - e % 1.0) for e in eps] or [0.5])
        smooth = m["smoothing"]
        if not 0 <= smooth < room:
            err("mesh.smoothing", smooth, f"must be in [0, {room:.4g}) cycles: smaller than "
                "the zones where the number of pairs in contact is constant")
    if m["stiffness"] == "table":
        for k in ("sun_planet", "ring_planet"):
            tab = m.get(k)
            if not tab or not all(_type_ok(x, _NUM) and math.isfinite(x) and x > 0 for x in tab):
                err(f"mesh.{k}", tab, "a table of positive stiffness values (N/m) is required")
            if len(tab) < 4:
                err(f"mesh.{k}", f"{len(tab)} values", "needs at least 4 values")
    b = data["bearing"]
    own = [k for k in ("d_ball", "d_pitch", "n_balls") if k in b]
    if b.get("catalogue", "custom") != "custom":
        if b["catalogue"] not in CATALOGUE:
            err("bearing.catalogue", b["catalogue"], f"unknown{_nearest(b['catalogue'], CATALOGUE)}"
                f" (known: {sorted(CATALOGUE)}, or \"custom\" with d_ball, d_pitch, n_balls)")
        if own:
            cat = CATALOGUE[b["catalogue"]]
            err(f"bearing.{own[0]}", b[own[0]], f"conflicts with bearing.catalogue = "
                f"{b['catalogue']!r} ({cat.n_balls} balls of {cat.d_ball * 1e3:.4g} mm on "
                f"{cat.d_pitch * 1e3:.4g} mm): set catalogue = \"custom\" to give the geometry "
                "yourself")
    elif len(own) < 3:
        err("bearing", "...", "give catalogue, or catalogue = \"custom\" with all of d_ball, "
            f"d_pitch, n_balls (missing: {sorted(set(('d_ball', 'd_pitch', 'n_balls')) - set(own))})")
    geo = geometry(b)
    try:
        geo.check()
    except ValueError as exc:
        err("bearing", "geometry", str(exc))
    if not 0 <= b["clearance"] <= CLEARANCE_LIMIT * geo.d_ball:
        err("bearing.clearance", b["clearance"], f"must be in [0, {CLEARANCE_LIMIT:g} x the ball "
            f"diameter] = [0, {CLEARANCE_LIMIT * geo.d_ball:.3g}] m (the free radial travel c of "
            "eq. 11, in m: a few um for this size, e.g. 5e-6)")
    if "balls" in m_ and m_["balls"] != geo.n_balls:
        err("model.balls", m_["balls"], f"contradicts the bearing's {geo.n_balls} balls ("
            f"bearing.{'n_balls' if 'n_balls' in b else 'catalogue'} = "
            f"{b.get('n_balls', b.get('catalogue'))!r}); give the number of balls in [bearing]")
    _check_tooth_geometry(data, err)   # after the bearing: the planet's bore is its seat
    op = data["operating"]
    ndm = op["outer_race_speed"] * 60 / (2 * math.pi) * geo.d_pitch * 1e3
    if ndm > SPEED_FACTOR_LIMIT:
        err("operating.outer_race_speed", op["outer_race_speed"], f"gives a speed factor n d_m = "
            f"{ndm:.3g} rpm mm above {SPEED_FACTOR_LIMIT:.0e} (a ball bearing's limit, "
            f"scenario.SPEED_FACTOR_LIMIT): at most "
            f"{SPEED_FACTOR_LIMIT / (geo.d_pitch * 1e3) * 2 * math.pi / 60:.4g} rad/s for this "
            "bearing")
    s = data["simulation"]
    if s["duration"] * s["fs"] < 64:
        err("simulation.duration * fs", s["duration"] * s["fs"], "must give >= 64 samples")
    if s["duration"] * s["fs"] > MAX_SAMPLES:
        err("simulation.duration * fs", s["duration"] * s["fs"], f"is more than {MAX_SAMPLES:.0e} "
            "samples per signal (memory: about 30 signals of 8 bytes each); split the record")
    omega_c = carrier_speed_for_outer_race(op["outer_race_speed"], g["z_planet"], g["z_ring"])
    freqs = planetary_frequencies(omega_c / (2 * math.pi), g["z_ring"], g["z_planet"],
                                  geo.d_ball, geo.d_pitch, geo.n_balls, geo.contact_angle,
                                  z_sun=g["z_sun"]).as_dict()
    f_mesh = freqs["f_mesh"]
    if s["fs"] < FS_PER_MESH * f_mesh and not s["allow_aliasing"]:
        err("simulation.fs", s["fs"], f"is below {FS_PER_MESH} x the mesh frequency "
            f"{f_mesh:.5g} Hz = {FS_PER_MESH * f_mesh:.5g} Hz: the mesh line would not be recorded "
            "(raise fs, or set simulation.allow_aliasing = true)")
    def check_table(where, table, keys, what):
        """Unknown keys and wrong types in one [[sensors]]/[[faults]] table."""
        for k, v in table.items():
            if k not in keys:
                err(f"{where}.{k}", v, f"unknown key{what}{_nearest(k, keys)} (allowed: "
                    f"{sorted(keys)})")
            if not _type_ok(v, keys[k]) or (keys[k] is _NUM and not math.isfinite(v)):
                err(f"{where}.{k}", v, "must be a finite number" if keys[k] is _NUM else
                    f"must be of type {keys[k].__name__}")

    sensors = data.get("sensors", [])
    if not isinstance(sensors, list):
        err("sensors", sensors, "must be an array of tables [[sensors]]")
    names = set()
    for i, sen in enumerate(sensors):
        where = f"sensors[{i}]"
        if not isinstance(sen, dict):
            err(where, sen, "must be a table with name, angle (rad), width (rad), mass (kg)")
        check_table(where, sen, SENSOR_KEYS, "")
        for k in ("name", "angle"):
            if k not in sen:
                err(f"{where}.{k}", None, "required for a sensor")
        if not str(sen["name"]).isidentifier():
            err(f"{where}.name", sen["name"], "must be an identifier (letters, digits, '_')")
        if sen["name"] in names:
            err(f"{where}.name", sen["name"], "a second sensor of that name")
        names.add(sen["name"])
        if "width" in sen and not 0 < sen["width"] <= 2 * math.pi:
            err(f"{where}.width", sen["width"], "must be in (0, 2 pi] rad (the window's full width)")
        if "mass" in sen and not SENSOR_MASS[0] <= sen["mass"] <= SENSOR_MASS[1]:
            err(f"{where}.mass", sen["mass"], f"must be in [{SENSOR_MASS[0]:g}, "
                f"{SENSOR_MASS[1]:g}] kg (the effective mass of the sensor's force path)")
        if abs(sen["angle"]) > 2 * math.pi:
            err(f"{where}.angle", sen["angle"], "must be in [-2 pi, 2 pi] rad"
                + (f" ({sen['angle']:g} looks like degrees: {math.radians(sen['angle']):.6g} rad)"
                   if abs(sen["angle"]) <= 360 else ""))
    faults = data.get("faults", [])
    if not isinstance(faults, list):
        err("faults", faults, "must be an array of tables [[faults]]")
    ctx = fault_context(data, geo)
    seen = set()
    for i, f in enumerate(faults):
        where = f"faults[{i}]"
        if not isinstance(f, dict):
            err(where, f, "must be a table with kind, planet and the kind's parameters")
        kind_name = f.get("kind")
        if kind_name not in features.kinds():
            err(f"{where}.kind", kind_name, f"must be one of {features.kind_names()}"
                f"{_nearest(str(kind_name), features.kind_names())}")
        kind = features.get(kind_name)
        check_table(where, f, {k: _NUM if t is float else t for k, t in kind.key_types().items()},
                    f" for {kind_name}")
        try:
            kind.validate({k: v for k, v in f.items() if k != "kind"}, ctx)
        except FeatureError as exc:
            err(f"{where}.{exc.key}", exc.value, exc.rule)
        site = kind.site(f)
        if kind.on_planet(site) and not 1 <= site.planet <= planets:
            err(f"{where}.planet", site.planet, f"must be in 1..{planets}")
        if site in seen:
            err(f"{where}", kind_name, f"a second {site.label()} (kind"
                f"{'' if not site.part else ', ' + site.part}, planet)")
        seen.add(site)
    return Resolved(geo, freqs, ctx)


@dataclass(frozen=True)
class Resolved:
    """What validating a scenario derives (:func:`validate`), kept on the
    :class:`Scenario` so that no consumer derives it again."""

    geometry: BallBearingGeometry
    frequencies: dict
    context: Context


def mean_mesh_stiffness(data: dict) -> tuple:
    """Mean stiffness of the scenario's sun-planet and ring-planet meshes, N/m, of its
    mesh model (the tables the model reads, over one mesh cycle)."""
    import numpy as np

    from epicycle.model.reference import gearbox_values
    _, tables = gearbox_values(data, data["model"]["planets"], 256)
    return tuple(float(np.mean(t)) for t in tables)


def fault_context(data: dict, geo) -> Context:
    """The :class:`~epicycle.model.features.Context` of a scenario's fault checks."""
    g = data["gearbox"]
    planets = data["model"]["planets"]
    r_c = g["module"] * (g["z_sun"] + g["z_planet"]) / 2
    load = data.get("operating", {}).get("load_torque")
    return Context(n_balls=geo.n_balls, d_ball=geo.d_ball, d_pitch=geo.d_pitch,
                   planets=planets,
                   teeth={"sun": g["z_sun"], "planet": g["z_planet"], "ring": g["z_ring"]},
                   module=g["module"],
                   planet_load=None if load is None else load / (planets * r_c),
                   approach_fn=lambda: waviness_limit(data, geo),
                   mesh_stiffness_fn=lambda: mean_mesh_stiffness(data))


def _own_bearing(b: dict) -> dict:
    """``catalogue = "custom"`` means: the geometry is the table's own d_ball, d_pitch,
    n_balls (the model's reader takes a missing catalogue that way)."""
    return {k: v for k, v in b.items() if not (k == "catalogue" and v == "custom")}


def geometry(b: dict) -> BallBearingGeometry:
    try:
        return bearing_geometry(_own_bearing(b))
    except (KeyError, ValueError, TypeError) as exc:
        raise ScenarioError(f"bearing: {exc}") from None


def options(sc: Scenario, variant: str | None = None) -> ModelOptions:
    """Model options; ``variant = "all-faults"`` puts every fault kind (or the kinds of
    ``[model] kinds``) on planet 1 (one build serves every single-planet fault scenario;
    absent faults get zero amplitude)."""
    d = sc.data
    m = d["model"]
    variant = variant or m["variant"]
    sites = [features.get(f["kind"]).site(f) for f in d.get("faults", [])]
    if variant == "all-faults":
        planets_with = {s.planet for s in sites if features.get(s.kind).on_planet(s)} or {1}
        faults = features.all_sites(planets_with, m.get("kinds"))
    elif variant == "minimal":
        faults = tuple(sites)
    else:
        raise ScenarioError(f"{sc.source}: model.variant = {variant!r} must be one of {VARIANTS}")
    return ModelOptions(planets=m["planets"], balls=sc.geometry.n_balls, omega=m["omega"],
                        mesh="constant" if d["mesh"]["stiffness"] == "constant" else "table",
                        harmonics=m["harmonics"], table_size=m["table_size"],
                        faults=faults, housing=m["housing"])


def to_model(sc: Scenario, opts: ModelOptions):
    """SI parameter values and tables of the model described by ``opts``.

    Returns
    -------
    values : dict
    tables : list of ndarray
    """
    d = sc.data
    d = {**d, "bearing": _own_bearing(d["bearing"])}
    v, tables = gearbox_values(d, opts.planets, opts.table_size, opts.mesh, opts.omega)
    # faults: every fault site of the variant gets values; absent ones are switched off
    ctx = sc.context
    given = {}
    for f in d.get("faults", []):
        kind = features.get(f["kind"])
        given[kind.site(f)] = kind.resolve({k: x for k, x in f.items() if k != "kind"}, ctx)
    for site in opts.faults:
        v.update(features.get(site.kind).parameter_values(site, given.get(site), opts))
    for k, val in d["parameters"].items():
        v[k] = float(val)
    tables = list(tables)
    for site in opts.faults:   # the kinds' own tables follow the mesh tables, in site order
        tables += features.get(site.kind).table_values(site, given.get(site), opts, d, v)
    return v, tables


def dumps_toml(data: dict) -> str:
    """Minimal TOML writer for scenario data (tables, arrays of tables, scalars, lists)."""
    def val(x):
        if isinstance(x, bool):
            return "true" if x else "false"
        if isinstance(x, str):
            return json.dumps(x)
        if isinstance(x, float):
            return repr(x)
        if isinstance(x, list):
            return "[" + ", ".join(val(e) for e in x) + "]"
        return str(x)

    lines = []
    for sec, body in data.items():
        if sec in ("faults", "sensors"):
            continue
        lines.append(f"[{sec}]")
        for k, x in body.items():
            lines.append(f"{k} = {val(x)}")
        lines.append("")
    for table in ("faults", "sensors"):
        for f in data.get(table, []):
            lines.append(f"[[{table}]]")
            for k, x in f.items():
                lines.append(f"{k} = {val(x)}")
            lines.append("")
    return "\n".join(lines)
