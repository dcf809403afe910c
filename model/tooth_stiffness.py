"""Mesh stiffness of spur gears from their geometry: the potential-energy method.

A tooth is a non-uniform cantilever on the gear body.  Loaded by a unit force along the
line of action at a point of its flank, it stores the energy of bending, shear and axial
compression of its sections and of the fillet-foundation (gear body) deflection; the
two flanks in contact add the Hertzian energy.  Each energy gives a compliance, the
compliances of one tooth pair add in series and the pairs in contact add in parallel:

    ``1/k_pair = 1/k_h + sum_(gears) (1/k_b + 1/k_s + 1/k_a + 1/k_f)``,
    ``k_mesh(s) = sum_(pairs in contact at s) k_pair``.

* **bending, shear, axial compression** (Yang & Lin 1987, J. Mech. Trans. Autom. Des.
  109, 189-196; Tian 2004, MSc thesis, U. Alberta): with ``u`` the distance of a section
  from the root section along the tooth's centreline, ``h(u)`` its half-thickness, ``F``
  the unit force at the contact point ``(u_c, h_c)`` making the angle ``alpha_1`` with
  the section (``F_y = cos alpha_1`` bends, ``F_u = sin alpha_1`` compresses):
  ``1/k_b = int_0^u_c [(u_c - u) cos alpha_1 - h_c sin alpha_1]^2 / (E I(u)) du``,
  ``1/k_s = int 1.2 cos^2 alpha_1 / (G A(u)) du``, ``1/k_a = int sin^2 alpha_1 / (E A(u)) du``,
  ``I = (2h)^3 L / 12``, ``A = 2 h L``, ``G = E / (2 (1 + nu))``.  The integrals are taken
  numerically over the actual section (Gauss-Legendre), so one routine serves the
  external and the internal (ring) tooth, the fillet and a cracked section.
* **profile**: the involute from the base circle (or the root) to the tip; below the base
  circle a radial flank (Tian's assumption for teeth whose root circle lies inside the
  base circle); a root fillet of radius ``rho_f = fillet m`` tangent to the flank and the
  root circle (ISO 53 basic rack: ``rho_fP = 0.38 m``, dedendum ``1.25 m``).  The ring's
  tooth is the internal involute (half-angle ``pi/(2z) - inv(alpha_0) + inv(alpha_r)``)
  with its root outside.
* **Hertz**: ``1/k_h = 4 (1 - nu^2) / (pi E L)`` (Yang & Lin 1987; independent of the
  contact position and of the load in this linear form).
* **fillet foundation** (Sainsot, Velex & Duverger 2004, J. Mech. Des. 126, 748-752):
  ``1/k_f = cos^2 alpha_1 / (E L) [L* (u_f/S_f)^2 + M* (u_f/S_f) + P* (1 + Q* tan^2 alpha_1)]``
  with ``u_f`` the distance from the root section to where the force line crosses the
  centreline, ``S_f`` the root chord, and ``L*, M*, P*, Q*`` their polynomial fits in
  ``h_f = r_f / r_int`` (root over bore radius) and the root half-angle ``theta_f``.  The
  fit is for a solid external gear body; the ring's tooth stands on its rim, taken as an
  elastic half-plane (Weber's coefficients, the limit Sainsot's fit was built from; the
  rim's bending as a ring belongs to the ring support of the lumped model).  An
  external gear without a bore radius gets no foundation term.
* **root crack** (Tian 2004; Wu, Zuo & Parey 2008, J. Sound Vib. 317, 1005-1017): a
  straight crack from the root of the loaded (tension) side at the angle ``nu`` to the
  centreline, of depth ``q = depth_ratio h_R`` (``h_R``: the half-thickness of the root
  section, where the fillet meets the flank); the cracked side of every section keeps at
  most ``h_q = h_R - q sin nu``
  (the limiting line through the crack tip parallel to the centreline):
  ``A = (min(h, h_q) + h) L``, ``I = (min(h, h_q) + h)^3 L / 12``.  Hertz and foundation
  are unchanged.  Valid while the crack stays on its side of the centreline
  (``depth_ratio sin nu < 1``).

Mesh position ``s`` (mesh cycles) follows :mod:`epicycle.model.reference`'s square wave:
tooth pair ``j`` comes into contact at ``s = j`` at the start of the path of contact
(the driven gear's tip) and leaves at ``s = j + epsilon``; two pairs share the load on
``[0, epsilon - 1)`` of each cycle.  Gear 1 of a pair is the external driver (the sun of
a sun-planet mesh, the planet of a ring-planet mesh).  All SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

E_STEEL = 2.06e11
"""Young's modulus of steel, Pa (ISO 6336-1's reference value for its c' formulas)."""
NU_STEEL = 0.3
"""Poisson's ratio of steel."""
QUADRATURE_POINTS = 96
"""Gauss-Legendre points per section integral (each of the two segments, fillet and flank:
relative change below 1e-6 against 192, tests/test_tooth_stiffness.py)."""

# Sainsot, Velex & Duverger (2004), Table: X* = A/theta_f^2 + B h_f^2 + C h_f/theta_f
# + D/theta_f + E h_f + F for X* in L*, M*, P*, Q*.
_SAINSOT = {
    "L": (-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045),
    "M": (60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086),
    "P": (-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236),
    "Q": (-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904),
}


class GeometryError(ValueError):
    """A gear geometry the potential-energy model cannot describe: names the quantity,
    its value and the rule."""


def involute(a):
    """``inv(a) = tan(a) - a``."""
    return np.tan(a) - a


@dataclass(frozen=True)
class Gear:
    """One spur gear of a mesh (SI).

    Parameters
    ----------
    teeth : int
    module : float
        m.
    pressure_angle : float
        rad, of the standard basic rack (no profile shift).
    face_width : float
        m.
    addendum, dedendum, fillet : float
        Addendum, dedendum and root fillet radius as multiples of the module (ISO 53
        profile A: 1, 1.25, 0.38).
    internal : bool
        An internal gear (the ring): addendum inwards, root outside.
    bore_radius : float or None
        m; radius of the bore (the body's inner radius ``r_int`` of the fillet-foundation
        term); ``None``: no foundation term.
    youngs_modulus, poisson_ratio : float
        Pa, 1.
    """

    teeth: int
    module: float
    pressure_angle: float
    face_width: float
    addendum: float = 1.0
    dedendum: float = 1.25
    fillet: float = 0.38
    internal: bool = False
    bore_radius: float | None = None
    youngs_modulus: float = E_STEEL
    poisson_ratio: float = NU_STEEL

    @property
    def r(self):
        return self.module * self.teeth / 2

    @property
    def r_base(self):
        return self.r * math.cos(self.pressure_angle)

    @property
    def r_tip(self):
        return self.r - self.addendum * self.module if self.internal \
            else self.r + self.addendum * self.module

    @property
    def r_root(self):
        return self.r + self.dedendum * self.module if self.internal \
            else self.r - self.dedendum * self.module

    def half_angle(self, radius):
        """Half-angle of the tooth at ``radius`` (rad), involute part."""
        a = np.arccos(np.clip(self.r_base / np.asarray(radius, dtype=float), -1.0, 1.0))
        base = math.pi / (2 * self.teeth)
        inv0 = float(involute(self.pressure_angle))
        if self.internal:
            return base - inv0 + involute(a)
        return base + inv0 - involute(a)


@dataclass
class Tooth:
    """A tooth's section: half-thickness ``h`` against ``u`` (m from the root section along
    the centreline), the flank's radius at each ``u``, the root half-angle and the
    radius where the fillet meets the involute (the lowest point of the active profile)."""

    gear: Gear
    u: np.ndarray
    h: np.ndarray
    radius: np.ndarray
    theta_root: float
    r_form: float
    u_form: float
    x_root: float

    @property
    def h_root(self):
        """Half the root chord (where the fillet meets the root circle), m."""
        return float(self.h[0])

    @property
    def h_form(self):
        """Half-thickness where the fillet meets the flank (the tooth's root section, where
        a root crack starts), m."""
        return float(self.h_at(self.u_form))

    def local(self, radius):
        """Contact point at ``radius`` on the flank: ``(u_c, h_c, alpha_1)``."""
        g = self.gear
        radius = np.asarray(radius, dtype=float)
        beta = g.half_angle(radius)
        alpha = np.arccos(g.r_base / radius)
        x = radius * np.cos(beta)
        u_c = self.x_root - x if g.internal else x - self.x_root
        alpha_1 = alpha + beta if g.internal else alpha - beta
        return u_c, radius * np.sin(beta), alpha_1

    def h_at(self, u):
        return np.interp(u, self.u, self.h)


def _flank_points(g: Gear, r_lo, r_hi, n):
    """(x, y) of the loaded flank between two radii (tooth centreline along x)."""
    r = np.linspace(r_lo, r_hi, n)
    beta = np.where(r >= g.r_base, g.half_angle(np.maximum(r, g.r_base)),
                    math.pi / (2 * g.teeth) + float(involute(g.pressure_angle)))
    return r * np.cos(beta), r * np.sin(beta), r


def tooth(g: Gear, n: int = 1500) -> Tooth:
    """The tooth section of gear ``g`` (profile, fillet, root), see the module docstring."""
    for name, v in (("teeth", g.teeth), ("module", g.module), ("face_width", g.face_width),
                    ("youngs_modulus", g.youngs_modulus)):
        if not v > 0:
            raise GeometryError(f"{name} = {v!r} must be > 0")
    if not 0 <= g.poisson_ratio < 0.5:
        raise GeometryError(f"poisson_ratio = {g.poisson_ratio!r} must be in [0, 0.5)")
    if g.internal and g.r_tip <= g.r_base:
        raise GeometryError(f"internal gear of {g.teeth} teeth: tip radius {g.r_tip:.6g} m must "
                            f"lie outside its base circle {g.r_base:.6g} m (an involute ring "
                            "tooth needs it)")
    rho = g.fillet * g.module
    r_f, r_a = g.r_root, g.r_tip
    # the flank from the root to the tip; its points outside the fillet are the profile
    lo, hi = (r_a, r_f) if g.internal else (r_f, r_a)
    fx, fy, fr = _flank_points(g, lo, hi, n)
    if np.any(fy <= 0):
        raise GeometryError(f"gear of {g.teeth} teeth: the tooth comes to a point below its "
                            f"tip (half-thickness <= 0 at {fr[fy <= 0][0]:.6g} m): addendum "
                            f"{g.addendum!r} modules (addendum_coefficient) is too long")
    if rho > 0:
        rc = r_f - rho if g.internal else r_f + rho   # fillet centre radius

        def gap(phi):
            cx, cy = rc * math.cos(phi), rc * math.sin(phi)
            return float(np.min(np.hypot(fx - cx, fy - cy))) - rho

        phi_in = float(g.half_angle(max(rc, g.r_base))) if rc >= g.r_base else \
            math.pi / (2 * g.teeth) + float(involute(g.pressure_angle))
        phi_mid = math.pi / g.teeth    # middle of the tooth space
        if gap(phi_mid) <= 0:
            raise GeometryError(f"fillet radius {g.fillet!r} modules ({rho:.4g} m, "
                                f"fillet_radius_coefficient) must fit the tooth space of the "
                                f"{'internal ' if g.internal else ''}gear of {g.teeth} teeth")
        phi_c = brentq(gap, phi_in, phi_mid, xtol=1e-13)
        cx, cy = rc * math.cos(phi_c), rc * math.sin(phi_c)
        d = np.hypot(fx - cx, fy - cy)
        i_t = int(np.argmin(d))
        tx, ty = fx[i_t], fy[i_t]
        rx, ry = r_f * math.cos(phi_c), r_f * math.sin(phi_c)
        a0 = math.atan2(ry - cy, rx - cx)
        a1 = math.atan2(ty - cy, tx - cx)
        da = (a1 - a0 + math.pi) % (2 * math.pi) - math.pi
        ang = a0 + da * np.linspace(0.0, 1.0, 400)
        ax, ay = cx + rho * np.cos(ang), cy + rho * np.sin(ang)
        keep = (fr > fr[i_t]) if not g.internal else (fr < fr[i_t])   # flank past the fillet
        x = np.concatenate([ax, fx[keep]])
        y = np.concatenate([ay, fy[keep]])
        rad = np.concatenate([np.hypot(ax, ay), fr[keep]])
        theta_root, r_form = phi_c, float(fr[i_t])
    else:
        x, y, rad = fx, fy, fr
        theta_root, r_form = float(math.atan2(fy[0], fx[0])), float(fr[0])
    x_root = float(x[0])
    u = (x_root - x) if g.internal else (x - x_root)
    order = np.argsort(u, kind="stable")
    u, y, rad = u[order], y[order], rad[order]
    u, idx = np.unique(u, return_index=True)
    y, rad = y[idx], rad[idx]
    u_form = float(np.interp(r_form, rad, u)) if not g.internal else \
        float(np.interp(-r_form, -rad, u))
    return Tooth(g, u, y, rad, theta_root, r_form, u_form, x_root)


@dataclass(frozen=True)
class Crack:
    """A straight root crack of the loaded side (module docstring).

    ``depth_ratio``: crack depth over the tooth's half-thickness at the root section
    (where the fillet meets the flank, :attr:`Tooth.h_form`), in (0, 1]; ``angle``: rad
    between the crack and the tooth's centreline, in (0, pi/2).
    """

    depth_ratio: float
    angle: float = math.radians(45.0)

    def check(self):
        if not 0 < self.depth_ratio <= 1:
            raise GeometryError(f"depth_ratio = {self.depth_ratio!r} must be in (0, 1]")
        if not 0 < self.angle < math.pi / 2:
            raise GeometryError(f"angle = {self.angle!r} must be in (0, pi/2) rad")


def _gauss(a, b, n):
    x, w = np.polynomial.legendre.leggauss(n)
    a, b = np.asarray(a, dtype=float)[..., None], np.asarray(b, dtype=float)[..., None]
    return 0.5 * (b - a) * x + 0.5 * (b + a), 0.5 * (b - a) * w


def tooth_compliance(t: Tooth, radius, crack: Crack | None = None,
                     points: int = QUADRATURE_POINTS) -> dict:
    """Compliances (m/N) of tooth ``t`` for a unit force at flank radii ``radius``.

    Returns a dict of arrays: ``bending``, ``shear``, ``axial``, ``foundation`` (zero
    without a bore radius or for an internal gear) and ``total``.
    """
    g = t.gear
    radius = np.atleast_1d(np.asarray(radius, dtype=float))
    u_c, h_c, a1 = t.local(radius)
    h_q = None
    if crack is not None:
        crack.check()
        h_q = t.h_form * (1 - crack.depth_ratio * math.sin(crack.angle))
    out = section_compliance(t.h_at, u_c, h_c, a1, g.youngs_modulus, g.poisson_ratio,
                             g.face_width, h_q=h_q, knot=t.u_form, points=points)
    found = np.zeros_like(u_c)
    if g.internal:
        found = foundation_compliance(t, u_c, h_c, a1, half_plane=True)
    elif g.bore_radius is not None:
        found = foundation_compliance(t, u_c, h_c, a1)
    out["foundation"] = found
    out["total"] = out["bending"] + out["shear"] + out["axial"] + found
    return out


def section_compliance(h_at, u_c, h_c, alpha_1, youngs, poisson, width, h_q=None, knot=None,
                       points: int = QUADRATURE_POINTS) -> dict:
    """Bending, shear and axial compliances (m/N) of a cantilever of half-thickness
    ``h_at(u)`` (m, ``u`` from its root) under a unit force at ``(u_c, h_c)`` at the angle
    ``alpha_1`` to its sections (module docstring); ``h_q`` limits the cracked side, ``knot``
    splits the integral where the profile has a kink."""
    u_c = np.atleast_1d(np.asarray(u_c, dtype=float))
    h_c = np.broadcast_to(np.asarray(h_c, dtype=float), u_c.shape)
    a1 = np.broadcast_to(np.asarray(alpha_1, dtype=float), u_c.shape)
    shear_mod = youngs / (2 * (1 + poisson))
    knot = 0.0 if knot is None else knot
    total = {"bending": 0.0, "shear": 0.0, "axial": 0.0}
    for lo, hi in ((np.zeros_like(u_c), np.minimum(u_c, knot)), (np.minimum(u_c, knot), u_c)):
        uq, wq = _gauss(lo, hi, points)
        h = h_at(uq)
        h_top = h if h_q is None else np.minimum(h, h_q)
        height = h + h_top
        area = height * width
        inertia = height ** 3 * width / 12
        c, s = np.cos(a1)[:, None], np.sin(a1)[:, None]
        lever = (u_c[:, None] - uq) * c - h_c[:, None] * s
        total["bending"] = total["bending"] + np.sum(wq * lever ** 2 / (youngs * inertia), axis=1)
        total["shear"] = total["shear"] + np.sum(wq * 1.2 * c ** 2 / (shear_mod * area), axis=1)
        total["axial"] = total["axial"] + np.sum(wq * s ** 2 / (youngs * area), axis=1)
    return {k: np.asarray(v) for k, v in total.items()}


def foundation_compliance(t: Tooth, u_c, h_c, alpha_1, half_plane: bool = False):
    """Fillet-foundation compliance, m/N (module docstring): Sainsot et al. (2004) for an
    external gear on its bore; with ``half_plane`` Weber's elastic half-plane (Weber &
    Banaschek 1953 as restated by Sainsot et al. 2004, eq. 1: ``L = 16.67/pi``, ``M = 2 (1 -
    nu)/pi``, ``P = 1.534``, ``Q = 0.4167``), the internal gear's rim seen as a body much
    thicker than the tooth."""
    g = t.gear
    u_f = u_c - h_c * np.tan(alpha_1)      # force line crosses the centreline
    ratio = u_f / (2 * t.h_root)
    scale = np.cos(alpha_1) ** 2 / (g.youngs_modulus * g.face_width)
    if half_plane:
        return scale * (16.67 / math.pi * ratio ** 2 + 2 * (1 - g.poisson_ratio) / math.pi * ratio
                        + 1.534 * (1 + 0.4167 * np.tan(alpha_1) ** 2))
    h_f = t.gear.r_root / g.bore_radius
    theta = t.theta_root
    if not h_f > 1:
        raise GeometryError(f"bore_radius = {g.bore_radius!r} m must be below the root radius "
                            f"{g.r_root:.6g} m")

    def coef(k):
        a, b, c, d, e_, f = _SAINSOT[k]
        return a / theta ** 2 + b * h_f ** 2 + c * h_f / theta + d / theta + e_ * h_f + f

    return scale * (coef("L") * ratio ** 2 + coef("M") * ratio
                    + coef("P") * (1 + coef("Q") * np.tan(alpha_1) ** 2))


def hertz_compliance(g1: Gear, g2: Gear) -> float:
    """Hertzian compliance of the contact, m/N: ``4 (1 - nu^2) / (pi E L)`` with the
    common face width and, for two materials, the mean of ``(1 - nu^2)/E``."""
    width = min(g1.face_width, g2.face_width)
    c = 0.5 * ((1 - g1.poisson_ratio ** 2) / g1.youngs_modulus
               + (1 - g2.poisson_ratio ** 2) / g2.youngs_modulus)
    return 4 * c / (math.pi * width)


@dataclass
class Path:
    """Path of contact of a pair: contact radius on each gear at ``xi`` (m along the line
    of action from the start of contact), its length and the base pitch."""

    g1: Gear
    g2: Gear
    start: float    # distance of the start of contact from gear 1's tangency point, m
    length: float
    base_pitch: float
    offset: float   # a sin(alpha): the tangency points' separation (signed for internal)

    @property
    def contact_ratio(self):
        return self.length / self.base_pitch

    @property
    def pitch_position(self):
        """Mesh cycles from a pair's coming into contact to its passing the pitch point."""
        return (self.g1.r_base * math.tan(self.g1.pressure_angle) - self.start) / self.base_pitch

    def radii(self, xi):
        rho1 = self.start + np.asarray(xi, dtype=float)
        rho2 = (rho1 + self.offset) if self.g2.internal else (self.offset - rho1)
        return np.hypot(self.g1.r_base, rho1), np.hypot(self.g2.r_base, rho2)


def path_of_contact(g1: Gear, g2: Gear) -> Path:
    """The path of contact of external gear ``g1`` with gear ``g2`` (external or the ring)
    at the standard centre distance (no profile shift)."""
    if g1.internal:
        raise GeometryError("gear 1 of a pair must be external (the ring is gear 2)")
    if abs(g1.module - g2.module) > 1e-12 or abs(g1.pressure_angle - g2.pressure_angle) > 1e-12:
        raise GeometryError("the two gears of a mesh need one module and one pressure angle")
    alpha = g1.pressure_angle
    a = (g2.r - g1.r) if g2.internal else (g1.r + g2.r)
    off = a * math.sin(alpha)
    end = math.sqrt(g1.r_tip ** 2 - g1.r_base ** 2)
    tip2 = math.sqrt(g2.r_tip ** 2 - g2.r_base ** 2)
    start = (tip2 - off) if g2.internal else (off - tip2)
    pb = math.pi * g1.module * math.cos(alpha)
    if start < 0:
        raise GeometryError(f"teeth {g1.teeth}/{g2.teeth}: the path of contact starts inside "
                            "gear 1's base circle (involute interference)")
    return Path(g1, g2, start, end - start, pb, off)


@dataclass
class MeshStiffness:
    """Mesh stiffness of one pair over a mesh cycle (and a cracked tooth's passage)."""

    name: str
    contact_ratio: float
    s: np.ndarray             # mesh position, cycles, on [0, 1)
    stiffness: np.ndarray     # N/m
    pair: dict                # one pair's stiffness over its passage: xi_cycles, stiffness
    cracked: dict | None = None

    @property
    def mean(self):
        return float(np.mean(self.stiffness))


def pair_stiffness(path: Path, xi, crack: Crack | None = None, crack_on: int = 1,
                   teeth: tuple | None = None):
    """Stiffness (N/m) of one tooth pair at ``xi`` (m along the path), with an optional
    crack on gear ``crack_on`` (1 or 2)."""
    t1, t2 = teeth if teeth is not None else (tooth(path.g1), tooth(path.g2))
    r1, r2 = path.radii(xi)
    for t, r, name in ((t1, r1, "1"), (t2, r2, "2")):
        lo = t.r_form if t.gear.internal else max(t.r_form, t.gear.r_base)
        bad = (r < lo - 1e-12) if not t.gear.internal else (r > lo + 1e-12)
        if np.any(bad):
            raise GeometryError(f"gear {name} ({t.gear.teeth} teeth): contact reaches radius "
                                f"{float(r[bad][0]):.6g} m, beyond the involute's end at the "
                                f"fillet ({lo:.6g} m): the mate's tip cuts into the fillet")
    c1 = tooth_compliance(t1, r1, crack if crack_on == 1 else None)["total"]
    c2 = tooth_compliance(t2, r2, crack if crack_on == 2 else None)["total"]
    return 1.0 / (hertz_compliance(path.g1, path.g2) + c1 + c2)


def _engagement(x, eps, smoothing):
    """Share of the load a pair at ``x`` cycles into its passage takes up: 1 on ``[0,
    epsilon)``, raised-cosine ramps of width ``smoothing`` (cycles) centred on its two ends
    (as the square wave's, :func:`epicycle.model.reference.mesh_stiffness_table`)."""
    if smoothing <= 0:
        return ((x >= 0) & (x < eps)).astype(float)

    def ramp(z):
        z = np.clip(z / smoothing + 0.5, 0.0, 1.0)
        return 0.5 - 0.5 * np.cos(np.pi * z)

    return ramp(x) - ramp(x - eps)


def _pair_sum(path, s, teeth, smoothing, skip=None, crack=None, crack_on=1):
    """``sum_j k_pair(s - j) engagement(s - j)`` over the pairs in contact at ``s``."""
    eps = path.contact_ratio
    k = np.zeros_like(s)
    reach = int(math.ceil(eps + smoothing)) + 1
    for j in range(-reach, reach + 1):
        if j == skip:
            continue
        x = s - j
        w = _engagement(x, eps, smoothing)
        on = w > 0
        if np.any(on):
            xi = np.clip(x[on], 0.0, eps * (1 - 1e-12)) * path.base_pitch
            k[on] += w[on] * pair_stiffness(path, xi, crack if j == 0 else None, crack_on,
                                            teeth=teeth)
    return k


def mesh_stiffness(g1: Gear, g2: Gear, size: int = 256, name: str = "mesh",
                   crack: Crack | None = None, crack_on: int = 1,
                   passage_points: int = 512, smoothing: float = 0.0) -> MeshStiffness:
    """Mesh stiffness of ``g1`` with ``g2`` at ``s = i / size`` (module docstring); with a
    crack, also the stiffness over the cracked tooth's passage ``s in [0, epsilon)`` (pair 0
    is the cracked one) against the healthy mesh there.  ``smoothing`` (cycles) ramps each
    pair's engagement and release over that width, as the square wave does (0: the
    step of an ideal involute pair)."""
    path = path_of_contact(g1, g2)
    eps = path.contact_ratio
    teeth = (tooth(g1), tooth(g2))
    s = np.arange(size) / size
    # every pair whose passage (with its ramps) reaches [0, 1), the next cycle's rising
    # ramp before s = 1 included
    k = _pair_sum(path, s, teeth, smoothing)
    xs = np.linspace(0.0, eps, passage_points, endpoint=False)
    kp = pair_stiffness(path, xs * path.base_pitch, teeth=teeth)
    out = MeshStiffness(name, eps, s, k, {"xi_cycles": xs, "stiffness": kp})
    if crack is not None:
        kc = pair_stiffness(path, xs * path.base_pitch, crack, crack_on, teeth=teeth)
        healthy = np.interp(xs % 1.0, s, k, period=1.0)
        out.cracked = {"s": xs, "stiffness": healthy - kp + kc, "healthy": healthy,
                       "pair_healthy": kp, "pair_cracked": kc,
                       "gear": crack_on, "depth_ratio": crack.depth_ratio, "angle": crack.angle}
    return out


def crack_ratio(g1: Gear, g2: Gear, crack: Crack, crack_on: int, s, smoothing: float = 0.0):
    """``k_cracked(s) / k_healthy(s)`` of the mesh at ``s`` (cycles since the cracked pair
    came into contact; 1 outside its passage): the factor a geometric tooth crack puts
    on the mesh stiffness (:mod:`epicycle.model.gear_faults`), with the same engagement
    ``smoothing`` as the mesh's table."""
    path = path_of_contact(g1, g2)
    teeth = (tooth(g1), tooth(g2))
    s = np.asarray(s, dtype=float)
    out = np.ones_like(s)
    w = _engagement(s, path.contact_ratio, smoothing)
    on = w > 0
    if not np.any(on):
        return out
    sub = s[on]
    healthy = _pair_sum(path, sub, teeth, smoothing)
    cracked = _pair_sum(path, sub, teeth, smoothing, crack=crack, crack_on=crack_on)
    out[on] = cracked / healthy
    return out


# --------------------------------------------------------------------------------------
# ISO 6336-1 method B (reference values for the validation)
# --------------------------------------------------------------------------------------

_ISO_C = (0.04723, 0.15551, 0.25791, -0.00635, -0.11654, -0.00193, -0.24188, 0.00529, 0.00182)


def iso6336_single_stiffness(z1: int, z2: int, internal: bool = False, pressure_angle=None,
                             dedendum: float = 1.25) -> float:
    """ISO 6336-1 method B single stiffness ``c'`` of a solid spur pair without profile
    shift, N/(mm um) per mm of face width (= 1e9 N/m per m): ``c' = C_M C_R C_B / q'``
    with ``q' = C1 + C2/z1 + C3/z2`` (mm um/N), ``C_M = 0.8``, ``C_R = 1``, ``C_B = [1 +
    0.5 (1.2 - h_fP/m)][1 - 0.02 (20 - alpha_deg)]``; an internal gear takes ``z2 ->
    infinity``.  At the standard's full load (``F_t/b >= 100 N/mm``)."""
    c1, c2, c3 = _ISO_C[:3]
    q = c1 + c2 / z1 + (0.0 if internal else c3 / z2)
    alpha_deg = 20.0 if pressure_angle is None else math.degrees(pressure_angle)
    c_b = (1 + 0.5 * (1.2 - dedendum)) * (1 - 0.02 * (20.0 - alpha_deg))
    return 0.8 * 1.0 * c_b / q


def iso6336_mesh_stiffness(z1, z2, contact_ratio, internal=False, pressure_angle=None,
                           dedendum=1.25) -> float:
    """ISO 6336-1 mean mesh stiffness ``c_gamma_alpha = c' (0.75 epsilon_alpha + 0.25)``,
    N/(mm um) per mm of face width."""
    return iso6336_single_stiffness(z1, z2, internal, pressure_angle, dedendum) * \
        (0.75 * contact_ratio + 0.25)

