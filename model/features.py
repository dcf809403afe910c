"""The registry of model features: every fault kind declares itself here, once.

A *kind* (:class:`FeatureKind`) is one class in one module under ``model/``: its name,
what it attaches to (a planet bearing, the gear meshes), its TOML keys with unit,
default, range and meaning (:class:`Key`), its value checks, the model terms it adds
and the runtime parameter values it takes.  Every other layer reads the registry:

* ``[[faults]]`` tables of a scenario (``simulation/scenario.py``): the allowed keys,
  their types, ranges and defaults, the kind's own checks, the runtime values;
* :class:`~epicycle.model.planetary.ModelOptions` ``faults``: typed :class:`FaultSite`
  records (kind, planet, part), the variant tag, the checks of a site;
* ``python codegen/build.py --fault KIND[:PART]:PLANET``, ``epicycle document
  --fault ...`` and the ``all-faults`` variant (:func:`all_sites`);
* the derived pages (``docs/derived/features.md``).

A module registers its kinds with :func:`register` when it is imported; :func:`kinds`
imports every module of the ``model`` package first, so that a new module is found
without being listed anywhere (docs/extending.md walks through the tooth crack).
"""

from __future__ import annotations

import importlib
import math
import pkgutil
from dataclasses import dataclass, field

from .component import ModelError

REQUIRED = object()
"""Default of a key that a scenario must give."""


class FeatureError(ValueError):
    """A feature value that breaks a rule: ``key``, ``value`` and ``rule``."""

    def __init__(self, key: str, value, rule: str):
        super().__init__(f"{key} = {value!r} {rule}")
        self.key, self.value, self.rule = key, value, rule


@dataclass(frozen=True)
class Key:
    """One TOML key of a feature.

    Parameters
    ----------
    name : str
        The key in the ``[[faults]]`` table.
    type : {float, int, str}
    unit : str
        SI unit (``"1"`` dimensionless, ``""`` for text).
    doc : str
        Meaning, with its source where it has one.
    default
        Value when the key is absent; :data:`REQUIRED` if it must be given; ``None`` if
        the kind computes it (the kind's :meth:`FeatureKind.resolve` says how).
    lo, hi : float, optional
        Range; ``lo_open``/``hi_open`` make an end exclusive.
    whole : bool
        A number that must be whole (lobes of a waviness).
    choices : tuple
        Allowed values of a text key.
    structural : bool
        The value selects the equations (which meshes a crack acts on): it is part of
        the compiled variant (:attr:`FaultSite.part`), not a runtime parameter.
    """

    name: str
    type: type
    unit: str
    doc: str
    default: object = REQUIRED
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    whole: bool = False
    choices: tuple = ()
    structural: bool = False

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def rule(self) -> str:
        """The key's rule as text (docs and error messages)."""
        if self.type is bool:
            return "must be true or false"
        if self.type is list:
            return "must be an array"
        if self.choices and self.type is str:
            return f"must be one of {list(self.choices)}"
        parts = []
        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {self.lo:g}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {self.hi:g}")
        what = "a whole number" if self.whole or self.type is int else "a number"
        text = f"must be {what}" + (f" {' and '.join(parts)}" if parts else "") + \
            (f" {self.unit}" if self.unit not in ("", "1") and parts else "")
        if self.choices:   # a number that also takes these words
            text += " or " + " or ".join(repr(c) for c in self.choices)
        return text

    def check(self, value) -> None:
        """Raise :class:`FeatureError` if ``value`` breaks the key's type or range.

        ``type`` is ``float``, ``int``, ``str``, ``bool`` or ``list`` (an array whose
        elements the owner checks); a number key with ``choices`` also takes those words
        (``oversample = "auto"``)."""
        if self.type is bool:
            if not isinstance(value, bool):
                raise FeatureError(self.name, value, self.rule())
            return
        if self.type is list:
            if not isinstance(value, list):
                raise FeatureError(self.name, value, self.rule())
            return
        if self.type is not str and self.choices and isinstance(value, str):
            if value not in self.choices:
                raise FeatureError(self.name, value, self.rule())
            return
        if self.type is str:
            if not isinstance(value, str):
                raise FeatureError(self.name, value, "must be text")
            if self.choices and value not in self.choices:
                raise FeatureError(self.name, value, self.rule())
            return
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise FeatureError(self.name, value, "must be a finite number" if self.type is float
                               else "must be an integer")
        if self.type is int and not isinstance(value, int):
            raise FeatureError(self.name, value, "must be an integer")
        if not math.isfinite(value):
            raise FeatureError(self.name, value, "must be a finite number")
        bad = (self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo)) \
            or (self.hi is not None and (value >= self.hi if self.hi_open else value > self.hi)) \
            or (self.whole and not float(value).is_integer())
        if bad:
            raise FeatureError(self.name, value, self.rule())


@dataclass(frozen=True)
class SeveritySpec:
    """How a kind's size is estimated from a record (``epicycle diagnose --severity``).

    The diagnosis simulates the record's machine with the fault at each ``grid`` value of
    ``key`` (the others at ``assumes``, else their defaults) and reads the fault family's
    line power in each run (:mod:`epicycle.severity`).

    Attributes
    ----------
    key : str
        The key that sizes the fault (a spall's ``depth``, a waviness's ``amp``, a crack's
        ``stiffness_loss``), in its SI unit.
    grid : tuple of float
        The calibration values, increasing; values the scenario's rules refuse (a spall
        deeper than a ball drops into) are left out and the output says so.
    assumes : dict
        Values of the kind's other keys the calibration takes (a spall's width, where an
        inner-race spall sits); what a measured record's estimate assumes.
    note : str
        What the estimate assumes beyond ``assumes``, in words.
    """

    key: str
    grid: tuple
    assumes: dict = field(default_factory=dict)
    note: str = ""


@dataclass(frozen=True, order=True)
class FaultSite:
    """Where one fault term sits in a model variant (a structural option).

    ``kind`` names a registered kind, ``planet`` the planet (1..N; 0 for a fault on a
    central gear, which meets every planet), ``part`` the value of the kind's
    structural key (``"sun"`` for a sun tooth crack; ``""`` if it has none).
    """

    kind: str
    planet: int = 0
    part: str = ""

    @classmethod
    def coerce(cls, value) -> FaultSite:
        """A site from a :class:`FaultSite`, ``(kind, planet)`` or ``(kind, planet,
        part)`` (lists in JSON and TOML), or a dict with those keys."""
        if isinstance(value, FaultSite):
            return value
        if isinstance(value, dict):
            return cls(value.get("kind"), value.get("planet", 0), value.get("part", ""))
        if isinstance(value, (list, tuple)) and len(value) in (2, 3):
            return cls(*value)
        raise ModelError(f"options: fault {value!r} must be [kind, planet] or "
                         "[kind, planet, part]")

    def as_list(self) -> list:
        return [self.kind, self.planet, self.part] if self.part else [self.kind, self.planet]

    def label(self) -> str:
        """``KIND[:PART]:PLANET`` as on the command line."""
        return ":".join([self.kind] + ([self.part] if self.part else []) + [str(self.planet)])


@dataclass
class Context:
    """What a kind's checks may use: the bearing geometry (``d_ball``, ``d_pitch`` m,
    ``n_balls``), the planets, the gear tooth numbers (``teeth``: sun, planet, ring), the
    module, the load each planet carries (:attr:`planet_load`), the mean mesh stiffness
    (:attr:`mesh_stiffness`), and a scenario-level limit on the approach a waviness may
    take (:attr:`approach_limit`, ``(limit, clearance, Hertz approach)`` in m).  The last
    two are computed on first use; any of them is ``None`` when unknown, as in a
    component's own check."""

    n_balls: int | None = None
    d_ball: float | None = None
    d_pitch: float | None = None
    planets: int | None = None
    teeth: dict = field(default_factory=dict)
    module: float | None = None
    """The gears' module, m (``[gearbox] module``)."""
    planet_load: float | None = None
    """The tangential mesh load each planet carries, N: the load torque over the planets
    and the carrier radius, ``T_load / (N r_c)`` (also the radial load of its bearing)."""
    approach_fn: object = None
    mesh_stiffness_fn: object = None
    _approach: object = None
    _mesh: object = None

    @property
    def approach_limit(self):
        if self._approach is None and self.approach_fn is not None:
            self._approach = self.approach_fn()
        return self._approach

    @property
    def mesh_stiffness(self):
        """The mean mesh stiffness of the scenario's mesh model, ``(sun-planet,
        ring-planet)`` in N/m (computed on first use; ``None`` when unknown)."""
        if self._mesh is None and self.mesh_stiffness_fn is not None:
            self._mesh = self.mesh_stiffness_fn()
        return self._mesh


class FeatureKind:
    """Base class of a registered fault kind.

    Subclasses set the class attributes and implement :meth:`attach` and
    :meth:`parameter_values`; :meth:`check` holds the rules that involve more than
    one key or the geometry (each key's own range is in its :class:`Key`).
    """

    name = ""
    """The ``kind`` value in TOML (an identifier)."""
    target = ""
    """``"bearing"`` (a term of a planet bearing's approach) or ``"mesh"``."""
    code = ""
    """Two letters for the variant tag."""
    doc = ""
    keys: tuple = ()
    """The kind's own :class:`Key` records (``kind`` and ``planet`` are common)."""
    severity: SeveritySpec | None = None
    """How its size is estimated from a record (:class:`SeveritySpec`); ``None``: the
    diagnosis names the kind but gives no size."""

    def severity_spec(self, data: dict) -> SeveritySpec | None:
        """The :class:`SeveritySpec` for a scenario's sections ``data`` (a kind whose
        sizing key depends on the model, as a crack's on the mesh model, overrides)."""
        return self.severity

    # --- keys ---------------------------------------------------------------------------
    def key(self, name: str) -> Key:
        for k in self.keys:
            if k.name == name:
                return k
        raise KeyError(name)

    def key_types(self) -> dict:
        return {"kind": str, "planet": int, **{k.name: k.type for k in self.keys}}

    def structural_key(self) -> Key | None:
        return next((k for k in self.keys if k.structural), None)

    # --- sites --------------------------------------------------------------------------
    def site(self, table: dict) -> FaultSite:
        """The :class:`FaultSite` of a validated ``[[faults]]`` table."""
        sk = self.structural_key()
        part = table.get(sk.name, sk.default) if sk else ""
        return FaultSite(self.name, self.site_planet(table, part), part)

    def site_planet(self, table: dict, part: str) -> int:
        return table.get("planet", 1)

    def on_planet(self, site: FaultSite) -> bool:
        """Whether the site sits on one planet (then ``planet`` must be 1..N); a fault of a
        central gear meets every planet (planet 0)."""
        return True

    def all_sites(self, planets: list[int]) -> list[FaultSite]:
        """The sites of this kind in an ``all-faults`` variant with faults on ``planets``."""
        sk = self.structural_key()
        parts = sk.choices if sk else ("",)
        out = []
        for part in parts:
            for p in planets:
                s = FaultSite(self.name, self.site_planet({"planet": p}, part), part)
                if s not in out:
                    out.append(s)
        return out

    def check_site(self, site: FaultSite, options) -> None:
        """Structural check of a site in a variant; raise :class:`ModelError`."""
        sk = self.structural_key()
        if sk is not None and site.part not in sk.choices:
            raise ModelError(f"options: fault {site.kind}: {sk.name} {site.part!r} must be one "
                             f"of {list(sk.choices)}")
        if sk is None and site.part:
            raise ModelError(f"options: fault {site.kind} takes no part ({site.part!r})")

    def tag(self, site: FaultSite) -> str:
        return f"{self.code}{site.part[:1]}{site.planet}"

    def tex_label(self, site: FaultSite) -> str:
        """Superscript of the site's parameters in the derived pages: ``1,\\mathrm{os}``."""
        where = [str(site.planet)] if self.on_planet(site) else []
        return ",".join(where + [r"\mathrm{" + (site.part or self.code) + "}"])

    def prefix(self, site: FaultSite) -> str:
        """Prefix of the site's runtime parameter names."""
        return f"p{site.planet}_{site.kind}"

    # --- values -------------------------------------------------------------------------
    def resolve(self, table: dict, ctx: Context) -> dict:
        """Every key's value: the table's, else the default (computed ones filled in)."""
        out = {}
        for k in self.keys:
            if k.name in table:
                out[k.name] = table[k.name]
            elif not k.required:
                out[k.name] = k.default
        return out

    def validate(self, table: dict, ctx: Context) -> dict:
        """Check a ``[[faults]]`` table (without ``kind``/``planet``); the resolved values.

        Raises :class:`FeatureError` naming the key."""
        for k in self.keys:
            if k.name in table:
                k.check(table[k.name])
            elif k.required:
                raise FeatureError(k.name, None, f"is required for {self.name}")
        values = self.resolve(table, ctx)
        self.check(values, ctx)
        return values

    def check(self, values: dict, ctx: Context) -> None:
        """Rules across keys and the geometry; raise :class:`FeatureError`."""

    def parameter_values(self, site: FaultSite, values: dict | None, options) -> dict:
        """Runtime parameter values of the site; ``values`` are the resolved keys, or
        ``None`` when the variant carries the site but the scenario has no such fault
        (the term is then switched off exactly)."""
        raise NotImplementedError  # pragma: no cover - abstract

    def attach(self, site: FaultSite, handles, options) -> list:
        """Add the site's terms to the model's components; the terms."""
        raise NotImplementedError  # pragma: no cover - abstract

    def tables(self, site: FaultSite, options) -> list:
        """Runtime tables the site's terms read (:class:`~epicycle.model.assembly.TableInfo`),
        registered by :meth:`attach` through ``handles.add_table`` in this order; none by
        default."""
        return []

    def table_values(self, site: FaultSite, values: dict | None, options, spec: dict,
                     model_values: dict) -> list:
        """Values of :meth:`tables` for one scenario, same order: ``values`` are the
        resolved keys (``None``: the variant carries the site, the scenario has no such
        fault: tables that switch it off), ``spec`` the scenario's sections, ``model_values``
        the model's parameter values (``psi_i``, ``Z_s``, ...)."""
        return []


_REGISTRY: dict[str, FeatureKind] = {}
_DISCOVERED = False


def register(kind_cls):
    """Class decorator: register one instance of a :class:`FeatureKind` subclass."""
    inst = kind_cls()
    if not inst.name.isidentifier():
        raise ModelError(f"feature kind name {inst.name!r} must be an identifier")
    if inst.name in _REGISTRY and type(_REGISTRY[inst.name]).__qualname__ != kind_cls.__qualname__:
        raise ModelError(f"feature kind {inst.name!r} is registered twice "
                         f"({type(_REGISTRY[inst.name]).__module__}, {kind_cls.__module__})")
    codes = {k.code: n for n, k in _REGISTRY.items() if n != inst.name}
    if inst.code in codes:
        raise ModelError(f"feature kind {inst.name!r}: tag code {inst.code!r} is taken by "
                         f"{codes[inst.code]!r}")
    _REGISTRY[inst.name] = inst
    return kind_cls


def _discover():
    global _DISCOVERED
    if _DISCOVERED:
        return
    import epicycle.model as pkg
    for mod in sorted(m.name for m in pkgutil.iter_modules(pkg.__path__)):
        importlib.import_module(f"epicycle.model.{mod}")
    _DISCOVERED = True


def kinds() -> dict[str, FeatureKind]:
    """Every registered kind, by name (in a fixed order: target, then name)."""
    _discover()
    return dict(sorted(_REGISTRY.items(), key=lambda kv: (kv[1].target, kv[0])))


def kind_names() -> tuple:
    return tuple(kinds())


def get(name) -> FeatureKind:
    """The kind of that name; :class:`ModelError` listing the kinds otherwise."""
    ks = kinds()
    if name not in ks:
        import difflib
        close = difflib.get_close_matches(str(name), list(ks), n=1, cutoff=0.6)
        raise ModelError(f"fault kind {name!r} is not one of {tuple(ks)}"
                         + (f"; did you mean {close[0]!r}?" if close else ""))
    return ks[name]


def all_sites(planets=(1,), names=None) -> tuple:
    """Every kind's sites on ``planets`` (or those of the kinds ``names``): the
    ``all-faults`` variant."""
    ks = kinds()
    chosen = ks.values() if names is None else [get(n) for n in names]
    out = []
    for k in chosen:
        out += k.all_sites(sorted(planets))
    return tuple(sorted(set(out)))


def kind_files(names) -> list:
    """The source files of the modules that define the kinds ``names`` (a kind's terms
    are in its module and what it imports; the code generator keys a variant on them,
    :func:`epicycle.codegen.cache.variant_sources`)."""
    import sys
    from pathlib import Path
    out = []
    for n in sorted(set(names)):
        mod = sys.modules.get(type(get(n)).__module__)
        f = getattr(mod, "__file__", None)
        if f and Path(f) not in out:
            out.append(Path(f))
    return out


def parse_site(text: str) -> FaultSite:
    """``KIND:PLANET`` or ``KIND:PART:PLANET`` (command lines); ``ValueError`` naming it."""
    parts = text.split(":")
    if len(parts) not in (2, 3) or not parts[-1].strip().lstrip("-").isdigit():
        raise ValueError(f"--fault {text!r} must look like KIND:PLANET or KIND:PART:PLANET, "
                         "e.g. outer_spall:1 or tooth_crack:sun:0")
    kind = get(parts[0])
    site = FaultSite(parts[0], int(parts[-1]), parts[1] if len(parts) == 3 else "")
    sk = kind.structural_key()
    if sk is not None and not site.part:
        raise ValueError(f"--fault {text!r}: {kind.name} needs its {sk.name} "
                         f"({'|'.join(sk.choices)}), e.g. {kind.name}:{sk.choices[0]}:"
                         f"{kind.site_planet({'planet': 1}, sk.choices[0])}")
    return site
