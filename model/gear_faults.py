"""Gear tooth faults: a cracked tooth loses a fraction of the mesh stiffness while in mesh.

One registered kind, ``tooth_crack`` (:class:`ToothCrack`), with a structural key
``gear = "sun" | "planet" | "ring"``.  Its term (:class:`CrackTerm`) multiplies the
stiffness of one mesh (:class:`~epicycle.model.connections.Mesh`) by

    ``1 - L * Spall(u, w, taper)``,

the Tukey window of :class:`~epicycle.model.symbols.Spall` (``taper = 0``: a
rectangle), where ``L`` is the fraction of mesh stiffness lost (``stiffness_loss``),
``w`` the angular width (rad of the cracked gear's rotation relative to the carrier)
and ``u`` the angle of the cracked tooth past the point where the window opens; the
tooth is at the mesh's pitch point in the middle of the window.  All angles are in the
carrier frame (the planets' pitch points sit at ``psi_i``):

* **sun** tooth at ``start`` on the sun: ``u = (th_s - th_c) + start - psi_i + w/2`` on
  every sun-planet mesh ``i`` (it meets each planet once per sun revolution relative to
  the carrier: lines at multiples of ``f_s - f_c``, ``N (f_s - f_c)`` in phase);
* **planet** tooth of planet ``i``: the planet turns at ``th_p - th_c`` relative to the
  carrier; its tooth meets the ring at the outward pitch point (direction ``psi_i``)
  and the sun half a revolution later (``psi_i + pi``):
  ``u = psi_i [+ pi] - (th_p - th_c + start) + w/2`` on ring-planet [sun-planet] mesh
  ``i`` (lines at multiples of ``f_p - f_c``);
* **ring** tooth at ``start`` on the ring: ``u = psi_i - (th_r - th_c + start) + w/2``
  on every ring-planet mesh ``i`` (each planet passes it once per carrier revolution
  relative to the ring: multiples of ``f_c``).

The mesh force stays ``k(t) delta`` (as for the tabulated stiffness): the loss changes
the stiffness, not a potential.  The mesh stiffness outputs ``k_sp<i>``/``k_rp<i>``
(recorded as ``/signals/mesh_stiffness_sun``/``_ring``) include the loss.  The model
of a crack as a stiffness loss over one tooth's engagement follows Chaari, Fakhfakh &
Haddar (2009), Eur. J. Mech. A 28, 461-468, and the planetary crack studies built on
it (e.g. Liang, Zuo & Pandey 2014, Mech. Mach. Theory 76, 20-38), in their simplest
form: a constant fraction.

**Geometric form.**  With ``depth_ratio`` (and ``crack_angle``) instead of
``stiffness_loss``, the crack is a root crack of that depth and angle
(:class:`~epicycle.model.tooth_stiffness.Crack`): the factor on each mesh is the ratio of
the cracked to the healthy potential-energy mesh stiffness
(:func:`~epicycle.model.tooth_stiffness.crack_ratio`) over the cracked tooth's passage
(``epsilon`` tooth periods, through the pitch point at ``u = w/2``), 1 elsewhere.  It is a
runtime table over one revolution of the cracked gear relative to the carrier
(:data:`CRACK_TABLE_SIZE` points), read at ``u / 2 pi``; every variant's crack term is

    ``(1 - L Spall(u, w, taper)) * Table(u / 2 pi, k)``

with ``L = 0`` in the geometric form and a table of ones in the constant form (exactly
the constant-loss window).  The ratio comes from the gears' geometry whatever
``[mesh] stiffness`` says (with ``"geometry"`` the product is the cracked mesh's
potential-energy stiffness; with the square wave it applies the geometry's fractional
loss to it).  The passage is placed by the kinematic relation between the cracked gear's
rotation and the mesh position (planet: the rolling relations with zero initial angles,
exact up to the elastic deflections, about 1e-4 of a tooth period) and snapped to the
mesh table's pair whose pitch passage is nearest (pairs come into contact at whole mesh
positions), so that the factor's steps fall where the table's do.  A planet tooth
meets the sun and the ring on opposite flanks; the crack is applied to both meshes as a
crack of the loaded side (for the mesh in which it is on the compression side, where a
closed crack carries load, this overstates the loss).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import sympy as sp

from .features import FeatureError, FeatureKind, Key, SeveritySpec, register
from .symbols import ParamInfo, Spall, Table, param

GEARS = ("sun", "planet", "ring")
CRACK_TABLE_SIZE = 4096
"""Points of a geometric crack's table over one revolution of the cracked gear relative
to the carrier (47 per ring tooth period of the default 87-tooth ring; Catmull-Rom
between them)."""


@dataclass(frozen=True)
class GearLineSignature:
    """Where a gear tooth fault can put lines (the catalogue of :mod:`epicycle.lines`).

    The cracked tooth meets its meshes once per revolution of its gear relative to the
    carrier, so the stiffness loss is periodic in ``generator`` (a key of
    :class:`epicycle.kinematics.PlanetaryFrequencies`): sun ``f_s_c``, planet ``f_o_c``,
    ring ``f_c``; its lines are the harmonics ``k generator`` (with equally spaced
    planets those at multiples of ``N`` carry most of the power for the sun and the ring,
    the others remain through the planets' mesh phasing), and their mixing with the mesh
    harmonics ``c f_mesh +/- k generator``.
    """

    gear: str
    generator: str
    family: str | None = None
    """The catalogue's family name (default ``<gear>_<kind>``)."""
    description: str | None = None
    """The family's description in the catalogue; ``{g}`` stands for the generator's
    symbol (default: a generic gear fault's)."""
    fault: str | None = None
    """Where the diagnosis says the fault is (default ``<gear>_tooth``)."""
    planet_multiples: bool = True
    """On a gear every planet meets (sun, ring), the power sits at the multiples of ``N``
    of the generator: a stiffness loss each planet's mesh meets in turn, equally spaced
    (False: every harmonic, e.g. an offset that is one sinusoid per revolution)."""
    location = "gear"

    @property
    def site(self) -> str:
        """The diagnosis' fault location."""
        return self.fault or f"{self.gear}_tooth"


class CrackTerm:
    """The stiffness factor a cracked tooth puts on one mesh.

    Parameters
    ----------
    prefix : str
        Prefix of the runtime parameters ``<prefix>_loss`` (1), ``_width`` (rad),
        ``_start`` (rad), ``_taper`` (1).
    gear : {"sun", "planet", "ring"}
    """

    kind = "tooth_crack"

    def __init__(self, prefix: str, gear: str, tex_label: str = "", tables=None):
        self.prefix, self.gear, self.tex_label = prefix, gear, tex_label
        self.tables = dict(tables or {})   # mesh kind ("sun"/"ring") -> runtime table index
        self.name = f"{prefix}"
        self.params: dict[str, ParamInfo] = {}
        self.loss = self._p("loss", "1", f"{gear} tooth crack: fraction of mesh stiffness lost "
                            "while the cracked tooth is in mesh", "nonnegative", "L")
        self.width = self._p("width", "rad", f"{gear} tooth crack: angular width of the window "
                             f"({gear} rotation relative to the carrier)", "positive", "w")
        self.start = self._p("start", "rad", f"{gear} tooth crack: angle of the cracked tooth",
                             "any", r"\phi_s")
        self.taper = self._p("taper", "1", f"{gear} tooth crack: Tukey taper of the window",
                             "nonnegative", "r_T")

    def _p(self, suffix, unit, doc, domain, tex):
        sym = param(f"{self.prefix}_{suffix}")
        if self.tex_label:
            tex = f"{tex}^{{({self.tex_label})}}"
        self.params[sym.name] = ParamInfo(sym, unit, doc, self.prefix, domain, tex)
        return sym

    def tooth_angle(self, mesh):
        """``u`` of the module docstring for ``mesh`` (rad)."""
        c, psi, w = mesh.carrier.th, mesh.psi, self.width / 2
        if self.gear == "sun":
            return (mesh.central.th - c) + self.start - psi + w
        if self.gear == "ring":
            return psi - (mesh.central.th - c + self.start) + w
        side = sp.pi if mesh.kind == "sun" else 0
        return psi + side - (mesh.planet.th - c + self.start) + w

    def factor(self, mesh):
        """The mesh-stiffness factor ``(1 - L Spall(u, w, taper)) Table(u / 2 pi, k)``
        (dimensionless; module docstring)."""
        u = self.tooth_angle(mesh)
        f = 1 - self.loss * Spall(u, self.width, self.taper)
        if mesh.kind in self.tables:
            f = f * Table(u / (2 * sp.pi), sp.Integer(self.tables[mesh.kind]))
        return f


GEAR_GENERATORS = {"sun": "f_s_c", "planet": "f_o_c", "ring": "f_c"}
"""The rate (a key of :class:`epicycle.kinematics.PlanetaryFrequencies`) at which a gear
turns relative to the carrier: a fault fixed on that gear meets its meshes at it."""


class GearKind(FeatureKind):
    """Base of the kinds that sit on a gear (structural key ``gear``): a fault of the sun
    or the ring meets every planet (site planet 0), a planet's sits on that planet (1..N)
    and acts on its two meshes.  Subclasses set :attr:`what` (``"a {gear} tooth"``)."""

    what = "a {gear} gear fault"
    """How the errors name the fault on a gear (``{gear}``: sun, planet, ring)."""
    target = "mesh"

    @staticmethod
    def gear_key(doc: str) -> Key:
        """The structural ``gear`` key every gear kind has (sun, planet or ring; default
        sun)."""
        return Key("gear", str, "", doc, choices=GEARS, structural=True, default="sun")

    def site_planet(self, table, part):
        return table.get("planet", 1) if part == "planet" else 0

    def on_planet(self, site):
        return site.part == "planet"

    def check_site(self, site, options):
        super().check_site(site, options)
        from .component import ModelError
        if site.part == "planet" and not 1 <= site.planet <= options.planets:
            raise ModelError(f"options: fault {self.name} on planet {site.planet!r}, the model "
                             f"has planets 1..{options.planets}")
        if site.part != "planet" and site.planet != 0:
            raise ModelError(f"options: {self.what.format(gear=site.part)} meets every planet: "
                             f"its site has planet 0, not {site.planet!r}")

    def validate(self, table, ctx):
        gear = table.get("gear", "sun")
        if "planet" in table and gear != "planet":
            raise FeatureError("planet", table["planet"], f"applies to gear = \"planet\" only "
                               f"({self.what.format(gear=gear)} meets every planet)")
        return super().validate(table, ctx)

    def prefix(self, site):
        return f"p{site.planet}_{self.name}" if site.part == "planet" else \
            f"{site.part}_{self.name}"

    def tex_label(self, site):
        return (f"{site.planet}," if site.part == "planet" else "") + \
            r"\mathrm{" + site.part + "}"

    def tag(self, site):
        return f"{self.code}{site.part[0]}{site.planet if site.part == 'planet' else ''}"

    @staticmethod
    def engaged_meshes(site, handles):
        """The meshes a fault on this site acts on: every sun-planet mesh (sun), that
        planet's two (planet), every ring-planet mesh (ring)."""
        return [m for m in handles.meshes
                if (site.part == "sun" and m.kind == "sun")
                or (site.part == "ring" and m.kind == "ring")
                or (site.part == "planet" and m.planet is handles.planets[site.planet - 1])]


@register
class ToothCrack(GearKind):
    """A cracked tooth on the sun, a planet or the ring."""

    what = "a {gear} tooth crack"

    name = "tooth_crack"
    code = "tc"
    doc = ("a cracked gear tooth: the meshes it engages lose a fraction of their stiffness "
           "while it is in mesh (sun: every sun-planet mesh; planet: that planet's two meshes; "
           "ring: every ring-planet mesh)")
    keys = (GearKind.gear_key("the cracked gear"),
            Key("stiffness_loss", float, "1", "fraction of the mesh stiffness lost while the "
                "cracked tooth is in mesh (the constant form; or give depth_ratio)",
                default=None, lo=0.0, hi=1.0, lo_open=True, hi_open=True),
            Key("depth_ratio", float, "1", "crack depth over the tooth's half-thickness at the "
                "root (the geometric form, a potential-energy root crack: Tian 2004, Wu, Zuo & "
                "Parey 2008; or give stiffness_loss)", default=None, lo=0.0, hi=1.0,
                lo_open=True),
            Key("crack_angle", float, "rad", "angle between the root crack and the tooth's "
                "centreline (geometric form)", default=math.radians(45.0), lo=0.0,
                hi=math.pi / 2, lo_open=True, hi_open=True),
            Key("width", float, "rad", "window width in the cracked gear's rotation relative "
                "to the carrier; default one tooth's mesh period 2 pi / Z of that gear",
                default=None, lo=0.0, lo_open=True, hi=2 * math.pi),
            Key("start", float, "rad", "angle of the cracked tooth on its gear (the window "
                "is centred on the pitch point when the tooth is there)", default=0.0),
            Key("taper", float, "1", "Tukey taper of the window (0: the rectangle of a "
                "constant loss; > 0 smooths its edges)", default=0.0, lo=0.0, hi=1.0))

    severity = SeveritySpec(
        "stiffness_loss", (0.05, 0.1, 0.2, 0.3, 0.4, 0.5), {"taper": 0.0},
        "the constant-loss form over one tooth's mesh period (the stiffness a crack of "
        "unknown depth removes)")
    severity_geometric = SeveritySpec(
        "depth_ratio", (0.2, 0.4, 0.6, 0.8, 1.0), {"taper": 0.0},
        "a root crack at 45 deg to the tooth's centreline (the potential-energy form)")

    def severity_spec(self, data):
        """By depth with the geometric mesh stiffness (``[mesh] stiffness =
        "geometry"``), else by the constant form's stiffness loss."""
        geometric = (data.get("mesh") or {}).get("stiffness") == "geometry"
        return self.severity_geometric if geometric else self.severity

    def resolve(self, table, ctx):
        out = super().resolve(table, ctx)
        if out.get("width") is None:
            z = ctx.teeth.get(out["gear"])
            if z is None:
                raise FeatureError("width", None, f"needs the {out['gear']}'s tooth number for "
                                   "its default (give width)")
            out["width"] = 2 * math.pi / z
        return out

    def check(self, values, ctx):
        if (values.get("stiffness_loss") is None) == (values.get("depth_ratio") is None):
            raise FeatureError("stiffness_loss", values.get("stiffness_loss"),
                               "or depth_ratio: give exactly one (a constant loss, or a root "
                               "crack of that depth over the root half-thickness)")
        z = ctx.teeth.get(values["gear"])
        if z is not None and values["width"] >= 2 * math.pi / z * 3:
            raise FeatureError("width", values["width"], f"must be below three tooth periods "
                               f"of the {values['gear']} ({3 * 2 * math.pi / z:.4g} rad): a crack "
                               "acts on one tooth's engagement")

    def line_signature(self, values: dict, n_balls: int) -> GearLineSignature:
        """The crack's :class:`GearLineSignature` from its scenario values."""
        gear = values.get("gear", "sun")
        g = GEAR_GENERATORS[gear]
        return GearLineSignature(gear, g, family=f"{gear}_tooth_crack",
                                 description=f"{gear} tooth fault: the cracked tooth meets its "
                                 "meshes once per {g} period: k {g}, and c f_mesh +/- k {g}")

    def parameter_values(self, site, values, options):
        pre = self.prefix(site)
        if values is None:   # the variant carries the term, the scenario no crack: factor 1
            return {f"{pre}_loss": 0.0, f"{pre}_width": 0.1, f"{pre}_start": 0.0,
                    f"{pre}_taper": 0.0}
        loss = values["stiffness_loss"] if values.get("stiffness_loss") is not None else 0.0
        return {f"{pre}_loss": loss, f"{pre}_width": values["width"],
                f"{pre}_start": values["start"], f"{pre}_taper": values["taper"]}

    @staticmethod
    def sides(site):
        """The meshes the site's crack acts on: ``(mesh kind, cracked gear is gear 1 or 2 of
        that pair)`` (gear 1 is the sun of a sun-planet and the planet of a ring-planet)."""
        return {"sun": [("sun", 1)], "ring": [("ring", 2)],
                "planet": [("sun", 2), ("ring", 1)]}[site.part]

    def tables(self, site, options):
        from .assembly import TableInfo
        pre = self.prefix(site)
        return [TableInfo(f"{pre}_{kind}_table", CRACK_TABLE_SIZE, "1",
                          f"{site.part} tooth crack: factor on the {kind}-planet mesh stiffness "
                          f"over one revolution of the {site.part} relative to the carrier")
                for kind, _ in self.sides(site)]

    def table_values(self, site, values, options, spec, model_values):
        import numpy as np
        n = CRACK_TABLE_SIZE
        if values is None or values.get("depth_ratio") is None:
            return [np.ones(n) for _ in self.sides(site)]
        from .reference import mesh_gears, planet_bore_radius
        from .tooth_stiffness import Crack, crack_ratio, path_of_contact
        gears = mesh_gears(spec, planet_bore_radius(spec))
        crack = Crack(values["depth_ratio"], values["crack_angle"])
        z = gears[site.part].teeth
        u = 2 * math.pi * np.arange(n) / n
        x = np.mod(u - values["width"] / 2 + math.pi, 2 * math.pi) - math.pi  # past the pitch point
        out = []
        for kind, on in self.sides(site):
            g1, g2 = (gears["sun"], gears["planet"]) if kind == "sun" else \
                (gears["planet"], gears["ring"])
            s_pitch = path_of_contact(g1, g2).pitch_position
            # the mesh position at which the cracked tooth is at the pitch point, and the
            # pair of the mesh table (pairs come into contact at whole s) it belongs to:
            # the passage is that pair's, so the factor's steps fall on the table's
            s_star = self._pitch_position(site, kind, values, model_values, gears)
            j0 = round(s_star - s_pitch)
            out.append(crack_ratio(g1, g2, crack, on, x * z / (2 * math.pi) + s_star - j0,
                                   float(spec["mesh"].get("smoothing", 0.04))))
        return out

    @staticmethod
    def _pitch_position(site, kind, values, v, gears):
        """The mesh position ``s`` (cycles, :meth:`~epicycle.model.connections.Mesh.position`)
        at which the cracked tooth passes the pitch point (``u = w/2``) on the ``kind``-planet
        mesh, from the rolling relations with zero initial angles (module docstring)."""
        zs, zp, zr = gears["sun"].teeth, gears["planet"].teeth, gears["ring"].teeth
        start, gamma, two_pi = values["start"], v.get("gamma_rs", 0.0), 2 * math.pi
        if site.part == "sun":
            return -zs * start / two_pi
        if site.part == "ring":
            return zr * start / two_pi + gamma
        psi = v[f"psi_{site.planet}"]
        if kind == "sun":   # th_p - th_c = -(Z_s/Z_p)(th_s - th_c)
            return (-zp * (psi + math.pi - start) - zs * psi) / two_pi
        return (-zp * (psi - start) + zr * psi) / two_pi + gamma   # Z_r (th_r - th_c) = Z_p (...)

    def attach(self, site, handles, options):
        idx = {kind: handles.add_table(info)
               for (kind, _), info in zip(self.sides(site), self.tables(site, options))}
        term = CrackTerm(self.prefix(site), site.part, self.tex_label(site), idx)
        for mesh in self.engaged_meshes(site, handles):
            mesh.add_fault(term)
        return [term]
