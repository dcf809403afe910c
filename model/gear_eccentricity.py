"""An eccentric gear: a transmission error added to the deflection of the meshes it engages.

One registered kind, ``gear_eccentricity`` (:class:`GearEccentricity`), with a structural
key ``gear = "sun" | "planet" | "ring"``: the second mesh kind, and the first of the
mesh term protocol's additive shape (``deflection_error``, docs/extending.md; the tooth
crack is its stiffness-factor shape).  The gear's pitch circle is centred ``e``
(``eccentricity``, m) off its axis, in the direction ``phi_e`` (``phase``, rad) of the
gear's own body; the offset turns with the gear.  Projected on the line of action of a
mesh (angle ``phi_m`` in the frame, :meth:`~epicycle.model.connections.Mesh.line_of_action`),
it adds to the deflection ``delta = (x_c - x_p) cos(phi_m) + (y_c - y_p) sin(phi_m) + ...``:

* **sun**: ``+ e cos(th_s - th_f + phi_e - phi_m)`` on every sun-planet mesh (with
  ``phi_m = pi/2 - alpha_s + psi_i`` this is the ``e sin(th_s - th_c + phi_e + alpha_s -
  psi_i)`` of the literature);
* **ring**: ``+ e cos(th_r - th_f + phi_e - phi_m)`` on every ring-planet mesh;
* **planet** ``i``: ``- e cos(th_p - th_f + phi_e - phi_m)`` on its sun-planet and its
  ring-planet mesh (the planet is the mesh's second body).

``th_f`` is the frame angle (the carrier's with ``omega = "state"``).  The offset turns
once per revolution of the gear relative to the carrier, so its lines are the harmonics
of that rate (sun ``f_s^c``, planet ``f_o^c``, ring ``f_c``) and their mixing with the
mesh harmonics, in the same places as a tooth crack of that gear: the catalogue names
the family ``<gear>_eccentricity`` (:class:`~epicycle.model.gear_faults.GearLineSignature`
``family`` and ``description``).  The model's mesh is linear (no backlash): an
eccentricity larger than the mesh's static deflection (about 1 um at the default load)
would pull the teeth apart in a real gearbox; :meth:`GearEccentricity.check` refuses
more than :data:`ECCENTRICITY_LIMIT` of a module, and the docs say where the linear
mesh stops describing it.
"""

from __future__ import annotations

import sympy as sp

from .features import FeatureError, Key, SeveritySpec, register
from .gear_faults import GEAR_GENERATORS, GearKind, GearLineSignature
from .symbols import ParamInfo, param

ECCENTRICITY_LIMIT = 0.02
"""Largest eccentricity as a fraction of the module (50 um on the default 2.5 mm module;
ISO 1328 runout tolerances of medium-quality gears of this size are 10-40 um)."""


class EccentricityTerm:
    """The transmission error an eccentric gear puts on the meshes it engages.

    Parameters
    ----------
    prefix : str
        Prefix of the runtime parameters ``<prefix>_ecc`` (m) and ``<prefix>_phase`` (rad).
    gear : {"sun", "planet", "ring"}
    """

    kind = "gear_eccentricity"

    def __init__(self, prefix: str, gear: str, tex_label: str = ""):
        self.prefix, self.gear, self.name = prefix, gear, prefix
        self.params: dict[str, ParamInfo] = {}
        self.ecc = self._p("ecc", "m", f"{gear} eccentricity: offset of the pitch circle's "
                           "centre from the gear's axis", "nonnegative", "e", tex_label)
        self.phase = self._p("phase", "rad", f"{gear} eccentricity: direction of the offset "
                             "in the gear's body", "any", r"\phi_e", tex_label)

    def _p(self, suffix, unit, doc, domain, tex, tex_label):
        sym = param(f"{self.prefix}_{suffix}")
        if tex_label:
            tex = f"{tex}^{{({tex_label})}}"
        self.params[sym.name] = ParamInfo(sym, unit, doc, self.prefix, domain, tex)
        return sym

    def deflection_error(self, mesh, frame):
        """The offset projected on ``mesh``'s line of action (m; module docstring)."""
        body = mesh.planet if self.gear == "planet" else mesh.central
        sign = -1 if self.gear == "planet" else 1
        return sign * self.ecc * sp.cos(body.th - frame.angle + self.phase
                                        - mesh.line_of_action())


@register
class GearEccentricity(GearKind):
    """An eccentric sun, planet or ring."""

    what = "an eccentric {gear}"

    name = "gear_eccentricity"
    code = "ge"
    doc = ("an eccentric gear: its pitch circle's offset from its axis turns with it and adds "
           "a transmission error to the deflection of every mesh it engages (sun: every "
           "sun-planet mesh; planet: that planet's two meshes; ring: every ring-planet mesh)")
    keys = (GearKind.gear_key("the eccentric gear"),
            Key("eccentricity", float, "m", "offset of the pitch circle's centre from the "
                "gear's axis", lo=0.0, lo_open=True),
            Key("phase", float, "rad", "direction of the offset in the gear's body (at zero "
                "rotation)", default=0.0))

    severity = SeveritySpec(
        "eccentricity", (5e-6, 1e-5, 2e-5, 4e-5, 8e-5), {"phase": 0.0},
        "grid values beyond the linear mesh's bound (ECCENTRICITY_LIMIT of the module) are "
        "left out")

    def check(self, values, ctx):
        module = ctx.module
        if module and values["eccentricity"] > ECCENTRICITY_LIMIT * module:
            raise FeatureError("eccentricity", values["eccentricity"],
                               f"must be at most {ECCENTRICITY_LIMIT:g} of the module "
                               f"({ECCENTRICITY_LIMIT * module:.3g} m): beyond it the linear "
                               "mesh (no backlash) no longer describes the gearbox")

    def line_signature(self, values: dict, n_balls: int) -> GearLineSignature:
        gear = values.get("gear", "sun")
        g = GEAR_GENERATORS[gear]
        return GearLineSignature(
            gear, g, family=f"{gear}_eccentricity", fault=f"{gear}_gear",
            planet_multiples=False,
            description=f"eccentric {gear}: its offset turns once per {{g}} period and adds "
                        "a transmission error to its meshes: k {g}, and c f_mesh +/- k {g}")

    def parameter_values(self, site, values, options):
        pre = self.prefix(site)
        if values is None:   # the variant carries the term, the scenario none: e = 0 exactly
            return {f"{pre}_ecc": 0.0, f"{pre}_phase": 0.0}
        return {f"{pre}_ecc": values["eccentricity"], f"{pre}_phase": values["phase"]}

    def attach(self, site, handles, options):
        term = EccentricityTerm(self.prefix(site), site.part, self.tex_label(site))
        for mesh in self.engaged_meshes(site, handles):
            mesh.add_fault(term)
        return [term]

