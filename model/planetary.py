"""Builder of the single-stage planetary gearbox with its planet bearings.

:func:`build` turns :class:`ModelOptions` (the structural options) into an assembled
:class:`~epicycle.model.assembly.System`.  Every numerical value is a runtime
parameter; only the options below change the structure of the equations.

Coordinate order (documented, deterministic): motor ``th_motor``; sun ``x, y, th``;
ring ``x, y, th``; carrier ``x, y, th``; planets ``1..N`` ``x, y, th``; then, for ball
bearings, for each planet: inner race ``x, y``, outer race ``x, y``, sprung mass ``y``;
last the load ``th_load``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import sympy as sp

from . import features
from .assembly import System, TableInfo
from .bearing import BallBearing
from .bodies import Body
from .component import ModelError
from .connections import (
    LinearLink,
    LoadTorque,
    Mesh,
    PinSupport,
    SpeedRegulatedDrive,
    TorsionalCoupling,
    TorsionalSupport,
    TranslationalSupport,
)
from .features import FaultSite
from .frame import OMEGA_MODES, CarrierFrame
from .symbols import param

SUPPORTS = ("ball", "linear")
MESH_MODELS = ("table", "constant")
OPTION_RANGES = {"balls": (3, 100), "harmonics": (1, 8), "table_size": (4, 65536)}
"""Allowed integer ranges of options (``ModelOptions.check`` and the scenario rules)."""


@dataclass(frozen=True)
class ModelOptions:
    """Structural options of the planetary model.

    Parameters
    ----------
    planets : int
        Number of planets N (>= 1; their angles are runtime parameters ``psi_i``).
    balls : int
        Balls per planet bearing n_b (ball support only).
    support : {"ball", "linear"}
        Planet support: the paper's 5-DOF ball bearing, or a linear isotropic
        spring-damper between planet and carrier pin (Lin & Parker).
    omega : {"state", "nominal"}
        Frame speed: the carrier's own speed (paper) or a constant ``Omega0``.
    mesh : {"table", "constant"}
        Mesh stiffness: runtime table of the mesh position, or a constant.
    motor, load : bool
        Include the input motor (eq. 1) and the output load (eqs. 14, 16).
    faults : tuple of FaultSite
        Fault terms present: typed records (kind, planet, part) of the registered kinds
        (:mod:`epicycle.model.features`; ``[kind, planet]`` lists are converted).  Their
        amplitudes are runtime parameters, so one variant serves every scenario with
        the same fault sites (a zero amplitude removes a fault).
    harmonics : int
        Waviness harmonics l = 1..harmonics (eqs. 20-22).
    table_size : int
        Points of each mesh-stiffness table.
    housing : bool
        Add a housing body (x, y) that carries the sun, ring and carrier supports and
        stands on its own isolators, so that a housing acceleration can be recorded
        (2 more DOF; the paper's model has none: its supports go to ground).
    """

    planets: int = 3
    balls: int = 8
    support: str = "ball"
    omega: str = "state"
    mesh: str = "table"
    motor: bool = True
    load: bool = True
    faults: tuple = ()
    harmonics: int = 1
    table_size: int = 256
    housing: bool = False

    def __post_init__(self):
        sites = tuple(FaultSite.coerce(f) for f in self.faults)
        for f in sites:
            if not isinstance(f.kind, str) or isinstance(f.planet, bool) \
                    or not isinstance(f.planet, int) or not isinstance(f.part, str):
                raise ModelError(f"options: fault {f.as_list()!r} must be [kind (text), planet "
                                 "(integer)] or [kind, planet, part (text)]")
        object.__setattr__(self, "faults", tuple(sorted(sites)))

    def check(self):
        for name in ("motor", "load", "housing"):
            v = getattr(self, name)
            if not isinstance(v, bool):
                raise ModelError(f"options: {name} = {v!r} must be true or false (a boolean, "
                                 "not a string or number)")
        for name in ("planets", "balls", "harmonics", "table_size"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int):
                raise ModelError(f"options: {name} = {v!r} must be an integer")
        if not isinstance(self.planets, int) or self.planets < 1:
            raise ModelError(f"options: planets = {self.planets!r} must be an integer >= 1")
        if self.support not in SUPPORTS:
            raise ModelError(f"options: support = {self.support!r} must be one of {SUPPORTS}")
        if self.omega not in OMEGA_MODES:
            raise ModelError(f"options: omega = {self.omega!r} must be one of {OMEGA_MODES}")
        if self.mesh not in MESH_MODELS:
            raise ModelError(f"options: mesh = {self.mesh!r} must be one of {MESH_MODELS}")
        for name, (lo, hi) in OPTION_RANGES.items():
            v = getattr(self, name)
            if (name != "balls" or self.support == "ball") and not lo <= v <= hi:
                raise ModelError(f"options: {name} = {v!r} must be an integer in {lo}..{hi}")
        for site in self.faults:
            features.get(site.kind).check_site(site, self)
        if len(set(self.faults)) != len(self.faults):
            dup = next(f for f in self.faults if self.faults.count(f) > 1)
            raise ModelError(f"options: fault {dup.label()} given more than once")

    def as_dict(self):
        d = asdict(self)
        d["faults"] = [f.as_list() for f in self.faults]
        return d

    @property
    def tag(self) -> str:
        """Short identifier of the variant (used in generated module names)."""
        f = "h" if not self.faults else "f" + "".join(
            features.get(s.kind).tag(s) for s in self.faults)
        return (f"n{self.planets}_{self.support}{self.balls if self.support == 'ball' else ''}"
                f"_{self.omega[0]}{self.mesh[0]}{'m' if self.motor else ''}"
                f"{'l' if self.load else ''}{'H' if self.housing else ''}_{f}")


@dataclass
class Handles:
    """The bodies of a built model, by role (for analyses and tests)."""

    sun: Body
    ring: Body
    carrier: Body
    planets: list
    motor: Body | None = None
    load: Body | None = None
    bearings: list = field(default_factory=list)
    meshes: list = field(default_factory=list)
    tables: list = field(default_factory=list)
    """The model's runtime tables (:class:`~epicycle.model.assembly.TableInfo`), in order."""

    def add_table(self, info) -> int:
        """Register a runtime table a kind's term reads (``Table(s, k)``); its index ``k``.
        The kind's :meth:`~epicycle.model.features.FeatureKind.table_values` gives its
        values, in the order of :meth:`~epicycle.model.features.FeatureKind.tables`."""
        if any(t.name == info.name for t in self.tables):
            raise ModelError(f"table {info.name!r} registered twice")
        self.tables.append(info)
        return len(self.tables) - 1


def build(options: ModelOptions | None = None) -> System:
    """Assemble the planetary model described by ``options``.

    Returns
    -------
    System
        With attribute ``handles`` (:class:`Handles`).
    """
    o = options or ModelOptions()
    o.check()
    n = o.planets
    frame = CarrierFrame(o.omega)
    P = param
    comps = []
    motor = None
    if o.motor:
        motor = Body("motor", inertia=P("I_m"), dofs="th", doc="motor")
        comps.append(motor)
    sun = Body("sun", mass=P("m_s"), inertia=P("I_s"), doc="sun")
    ring = Body("ring", mass=P("m_r"), inertia=P("I_r"), doc="ring")
    carrier = Body("carrier", mass=P("m_c"), inertia=P("I_c"), doc="carrier")
    comps += [sun, ring, carrier]
    frame.carrier_angle = carrier.th
    r_c = P("r_c")
    psis = [P(f"psi_{i}") for i in range(1, n + 1)]
    planets = []
    for i in range(n):
        x0, y0 = r_c * sp.cos(psis[i]), r_c * sp.sin(psis[i])
        planets.append(Body(f"planet{i + 1}", mass=P("m_p"), inertia=P("I_p"), x0=x0, y0=y0,
                            doc=f"planet {i + 1}"))
    comps += planets
    bearing_bodies = []
    if o.support == "ball":
        for i in range(n):
            x0, y0 = r_c * sp.cos(psis[i]), r_c * sp.sin(psis[i])
            inner = Body(f"inner{i + 1}", mass=P("m_in"), dofs="xy", x0=x0, y0=y0,
                         doc=f"planet {i + 1} bearing inner race")
            outer = Body(f"outer{i + 1}", mass=P("m_out"), dofs="xy", x0=x0, y0=y0,
                         doc=f"planet {i + 1} bearing outer race")
            sprung = Body(f"sprung{i + 1}", mass=P("m_spr"), dofs="y", x0=x0, y0=y0,
                          follow={"x": outer.x}, doc=f"planet {i + 1} bearing sprung mass")
            bearing_bodies.append((inner, outer, sprung))
            comps += [inner, outer, sprung]
    load = None
    if o.load:
        load = Body("load", inertia=P("I_load"), dofs="th", doc="output load")
        comps.append(load)
    housing = None
    if o.housing:
        housing = Body("housing", mass=P("m_h"), dofs="xy", doc="housing")
        comps.append(housing)

    tables = []
    if o.mesh == "table":
        tables = [TableInfo("k_sp_table", o.table_size, "N/m",
                            "sun-planet mesh stiffness over one mesh cycle"),
                  TableInfo("k_rp_table", o.table_size, "N/m",
                            "ring-planet mesh stiffness over one mesh cycle")]
    # connections
    for name, body, k, c in (("sun_support", sun, "k_s", "c_s"), ("ring_support", ring, "k_r", "c_r"),
                             ("carrier_support", carrier, "k_c", "c_c")):
        if housing is None:
            comps.append(TranslationalSupport(name, body, P(k), P(c)))
        else:
            comps.append(LinearLink(name, body, housing, k=P(k), c=P(c),
                                    doc=f"{body.doc} bearing in the housing"))
    comps.append(TorsionalSupport("ring_torsion", ring, P("k_rt"), P("c_rt")))
    if housing is not None:
        comps.append(TranslationalSupport("housing_support", housing, P("k_h"), P("c_h")))
    if o.support == "linear":
        # Lin & Parker also allow a torsional support of sun and carrier.
        comps.append(TorsionalSupport("sun_torsion", sun, P("k_st"), P("c_st")))
        comps.append(TorsionalSupport("carrier_torsion", carrier, P("k_ct"), P("c_ct")))
    meshes = []
    for i, pl in enumerate(planets):
        tab_s = 0 if o.mesh == "table" else None
        tab_r = 1 if o.mesh == "table" else None
        ks = None if tab_s is not None else P("k_sp")
        kr = None if tab_r is not None else P("k_rp")
        m1 = Mesh(f"sp{i + 1}", "sun", sun, pl, carrier, psi=psis[i], alpha=P("alpha_s"),
                  rb_central=P("rb_s"), rb_planet=P("rb_p"), teeth=P("Z_s"), c=P("c_sp"),
                  k=ks, table=tab_s)
        m2 = Mesh(f"rp{i + 1}", "ring", ring, pl, carrier, psi=psis[i], alpha=P("alpha_r"),
                  rb_central=P("rb_r"), rb_planet=P("rb_p"), teeth=P("Z_r"), c=P("c_rp"),
                  k=kr, table=tab_r, gamma=P("gamma_rs"))
        meshes += [m1, m2]
    comps += meshes
    bearings = []
    for i, pl in enumerate(planets):
        if o.support == "linear":
            comps.append(PinSupport(f"pin{i + 1}", carrier, pl, psi=psis[i], r_c=r_c,
                                    k=P("k_pin"), c=P("c_pin")))
            continue
        inner, outer, sprung = bearing_bodies[i]
        comps.append(PinSupport(f"pin{i + 1}", carrier, inner, psi=psis[i], r_c=r_c,
                                k=P("k_pin"), c=P("c_pin")))
        comps.append(LinearLink(f"bore{i + 1}", outer, pl, k=P("k_bore"), c=P("c_bore"),
                                doc="outer race to planet bore"))
        comps.append(LinearLink(f"spr{i + 1}", outer, sprung, k=P("k_spr"), c=P("c_spr"),
                                axes="y", doc="sprung mass"))
        b = BallBearing(f"bearing{i + 1}", inner, outer, pl, carrier, n_balls=o.balls,
                        k_b=P("k_ball"), clearance=P("clearance"), d_ball=P("D_b"),
                        d_pitch=P("D_p"), contact_angle=P("alpha_b"), cage0=P("cage0"))
        bearings.append(b)
        comps.append(b)
    if motor is not None:
        comps.append(TorsionalCoupling("input_shaft", motor, sun, P("k_in"), P("c_in")))
        comps.append(SpeedRegulatedDrive("drive", motor, P("omega_ref"), P("k_reg"), P("c_reg"),
                                         P("T_ff")))
    if load is not None:
        comps.append(TorsionalCoupling("output_shaft", carrier, load, P("k_out"), P("c_out")))
        comps.append(LoadTorque("load_torque", load, P("T_load"), P("c_load")))
    handles = Handles(sun, ring, carrier, planets, motor, load, bearings, meshes, tables)
    for site in o.faults:   # each registered kind adds its own terms
        features.get(site.kind).attach(site, handles, o)
    system = System(frame, comps, tables=tables, name=f"planetary_{o.tag}", options=o.as_dict())
    system.handles = handles
    system.model_options = o
    return system


def expected_dof(planets: int, support: str, motor: bool = True, load: bool = True,
                 housing: bool = False) -> int:
    """DOF count by hand (docs/model.md): 9 central + 3 N planets (+5 N bearings) + ends
    (+2 for the optional housing)."""
    per_planet = 3 + (5 if support == "ball" else 0)
    return 9 + per_planet * planets + int(motor) + int(load) + 2 * int(housing)


def equal_spacing(n: int) -> dict:
    """Planet angles ``psi_i = 2 pi (i - 1) / N``, rad."""
    return {f"psi_{i + 1}": 2 * math.pi * i / n for i in range(n)}
