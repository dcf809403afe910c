"""Rolling-bearing and planetary kinematics: speed ratios and characteristic frequencies.

The one source of kinematics of the project.  The symbolic planet bearing
(:mod:`epicycle.model.bearing`) takes its cage and spin factors from :func:`cage_factor`
and :func:`spin_factor`, the operating point (:mod:`epicycle.simulation`) its speeds
from :func:`gear_speeds`, the line catalogue (:mod:`epicycle.lines`) and the DSP stage
(fault bands of measured data) their frequencies from :func:`planetary_frequencies` and
:func:`bearing_frequencies`.  Nothing here depends on the model.

Conventions: ``gamma = D_b cos(alpha) / D_p``; speeds are signed rotation frequencies
of the inner race, the outer race and the cage; every defect frequency is the magnitude
of a relative speed times the number of events per relative revolution.  The factor
functions accept floats or sympy expressions (they only use ``+ - * /``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

CATALOGUE = {
    "6205": (0.3126 * 0.0254, 1.537 * 0.0254, 9),
    "6204": (7.938e-3, 33.5e-3, 8),
}
"""Catalogue bearings: (ball diameter m, pitch diameter m, balls).  6205: the CWRU
drive-end bearing (shared/data/cwru/README.md); 6204: 8 balls of 5/16 in on a 33.5 mm
pitch circle (SKF catalogue dimensions, widely used in the diagnostics literature)."""


def gamma_ratio(d_ball, d_pitch, cos_alpha=1.0):
    """``gamma = D_b cos(alpha) / D_p`` (pass ``cos(alpha)``, a float or an expression)."""
    return d_ball * cos_alpha / d_pitch


def cage_factor(gamma, *, inner_fixed: bool = True):
    """Cage speed per unit speed of the turning race (paper eq. 13).

    ``f_cage = (1 - gamma)/2 f_i + (1 + gamma)/2 f_o``; with the inner race fixed (a
    planet bearing seen from the carrier) the cage turns at ``(1 + gamma)/2`` of the outer
    race (eq. 30), with the outer race fixed at ``(1 - gamma)/2`` of the inner race.
    """
    return (1 + gamma) / 2 if inner_fixed else (1 - gamma) / 2


def spin_factor(d_ball, d_pitch, gamma):
    """Ball spin relative to the cage per unit race-to-race speed (eq. 31):
    ``D_p / (2 D_b) (1 - gamma^2)``."""
    return d_pitch / (2 * d_ball) * (1 - gamma ** 2)


@dataclass(frozen=True)
class BearingFrequencies:
    """Characteristic frequencies of a rolling bearing, Hz.

    Attributes
    ----------
    cage : |f_cage - f_ref|: cage speed relative to the frame of the caller (FTF).
    ball_spin : ball spin relative to the cage (BSF).
    bsf2 : 2 x BSF (a ball defect hits both races once per spin).
    bpfo : ball pass frequency on the outer race, n_b |f_o - f_cage|.
    bpfi : ball pass frequency on the inner race, n_b |f_cage - f_i|.
    """

    cage: float
    ball_spin: float
    bsf2: float
    bpfo: float
    bpfi: float

    def as_dict(self):
        return asdict(self)


def _check_geometry(d_ball, d_pitch, n_balls):
    for name, val in (("d_ball", d_ball), ("d_pitch", d_pitch)):
        if not (isinstance(val, (int, float)) and not isinstance(val, bool)
                and math.isfinite(val) and val > 0):
            raise ValueError(f"{name} = {val!r} must be a positive finite number")
    if d_ball >= d_pitch:
        raise ValueError(f"d_ball = {d_ball!r} must be smaller than d_pitch = {d_pitch!r}")
    if not (isinstance(n_balls, int) and not isinstance(n_balls, bool) and n_balls >= 1):
        raise ValueError(f"n_balls = {n_balls!r} must be a positive integer")


def bearing_frequencies(d_ball: float, d_pitch: float, n_balls: int, *, f_inner: float = 0.0,
                        f_outer: float = 0.0, contact_angle: float = 0.0,
                        f_ref: float | None = None) -> BearingFrequencies:
    """Defect frequencies of a bearing whose races turn at ``f_inner``, ``f_outer`` (Hz).

    Parameters
    ----------
    d_ball, d_pitch : float
        Ball and pitch diameters, m (any common unit).
    n_balls : int
    f_inner, f_outer : float
        Signed race rotation frequencies in the observer's frame, Hz.
    contact_angle : float
        rad.
    f_ref : float, optional
        Frame the cage speed is reported against (default: the non-rotating observer).

    Notes
    -----
    Cage: ``f_cage = (1 - gamma)/2 f_i + (1 + gamma)/2 f_o`` (paper eq. 13);
    ball spin relative to the cage: ``D_p/(2 D_b) (1 - gamma^2) |f_o - f_i|`` (eq. 31).
    With the outer race fixed this gives the textbook fixed-axis factors; with the inner
    race fixed (a planet bearing seen from the carrier) eqs. 30-34.
    """
    _check_geometry(d_ball, d_pitch, n_balls)
    for name, val in (("f_inner", f_inner), ("f_outer", f_outer)):
        if not math.isfinite(val):
            raise ValueError(f"{name} = {val!r} must be a finite frequency (Hz)")
    g = gamma_ratio(d_ball, d_pitch, math.cos(contact_angle))
    f_cage = cage_factor(g, inner_fixed=False) * f_inner + cage_factor(g) * f_outer
    rel = abs(f_outer - f_inner)
    spin = spin_factor(d_ball, d_pitch, g) * rel
    ref = 0.0 if f_ref is None else f_ref
    return BearingFrequencies(cage=abs(f_cage - ref), ball_spin=spin, bsf2=2 * spin,
                              bpfo=n_balls * abs(f_outer - f_cage),
                              bpfi=n_balls * abs(f_cage - f_inner))


def fixed_axis_factors(d_ball, d_pitch, n_balls, contact_angle=0.0) -> BearingFrequencies:
    """Defect frequencies per unit shaft speed, inner race turning, outer race fixed."""
    return bearing_frequencies(d_ball, d_pitch, n_balls, f_inner=1.0, f_outer=0.0,
                               contact_angle=contact_angle)


@dataclass(frozen=True)
class GearSpeeds:
    """Rotation speeds of a single-stage planetary (any unit, signed, fixed frame).

    ``planet_rel`` is the planet's speed relative to the carrier (the outer race of a
    planet bearing relative to its inner race); ``sun_rel`` the sun's.
    """

    carrier: float
    sun: float
    planet: float
    ring: float
    planet_rel: float
    sun_rel: float


def gear_speeds(carrier: float, z_sun: int, z_planet: int, z_ring: int,
                ring: float = 0.0) -> GearSpeeds:
    """Willis' equation for a planetary with ``z_ring = z_sun + 2 z_planet``.

    Relative to the carrier the train is an ordinary gear train: the planet turns at
    ``-(Z_r/Z_p)(w_c - w_r)`` (paper-notes item 6), the sun at ``+(Z_r/Z_s)(w_c - w_r)``.
    """
    for name, z in (("z_sun", z_sun), ("z_planet", z_planet), ("z_ring", z_ring)):
        if not (isinstance(z, (int, float)) and not isinstance(z, bool) and z > 0):
            raise ValueError(f"tooth number {name} = {z!r} must be > 0")
    rel = carrier - ring
    planet_rel = -(z_ring / z_planet) * rel
    sun_rel = (z_ring / z_sun) * rel
    return GearSpeeds(carrier=carrier, sun=carrier + sun_rel, planet=carrier + planet_rel,
                      ring=ring, planet_rel=planet_rel, sun_rel=sun_rel)


def carrier_speed_for_outer_race(outer_race_rel: float, z_planet: int, z_ring: int) -> float:
    """Carrier speed that turns the planet (outer race) at ``|outer_race_rel|`` relative
    to the carrier, ring fixed: ``w_c = w_o^c Z_p / Z_r``."""
    return abs(outer_race_rel) * z_planet / z_ring


@dataclass(frozen=True)
class PlanetaryFrequencies:
    """Characteristic frequencies of a planet bearing and its gears seen from the carrier (Hz).

    Keys follow the ``epicycle frequencies --json`` output.
    """

    f_c: float       # carrier absolute rotation
    f_o: float       # planet (outer race) absolute rotation, |1 - Z_r/Z_p| f_c
    f_o_c: float     # outer race relative to the carrier, (Z_r/Z_p) f_c (eq. 29, note 6)
    f_cg_c: float    # cage relative to the carrier (eq. 30)
    f_b_c: float     # ball spin (eq. 31)
    bpfo_c: float    # outer race defect (eq. 32)
    bpfi_c: float    # inner race defect (eq. 33)
    bsf2_c: float    # ball defect, 2 f_b^c (eq. 34)
    f_mesh: float    # gear mesh frequency Z_r f_c
    f_s_c: float     # sun relative to the carrier, (Z_r/Z_s) f_c

    def as_dict(self):
        return asdict(self)


def planetary_frequencies(f_carrier: float, z_ring: int, z_planet: int, d_ball: float,
                          d_pitch: float, n_balls: int, contact_angle: float = 0.0,
                          f_ring: float = 0.0, z_sun: int | None = None) -> PlanetaryFrequencies:
    """Planet-bearing frequencies for a planetary with a fixed (or turning) ring.

    The planet's speed relative to the carrier is ``-(Z_r/Z_p)(f_c - f_r)``; the inner
    race is fixed to the carrier, so in the carrier frame it is stationary
    (paper-notes item 6).  ``z_sun`` defaults to ``z_ring - 2 z_planet``.
    """
    if z_sun is None:
        z_sun = z_ring - 2 * z_planet
    if not math.isfinite(f_carrier):
        raise ValueError(f"f_carrier = {f_carrier!r} must be a finite frequency (Hz)")
    sp_ = gear_speeds(f_carrier, z_sun, z_planet, z_ring, f_ring)
    b = bearing_frequencies(d_ball, d_pitch, n_balls, f_inner=0.0, f_outer=sp_.planet_rel,
                            contact_angle=contact_angle)
    return PlanetaryFrequencies(
        f_c=abs(f_carrier), f_o=abs(sp_.planet), f_o_c=abs(sp_.planet_rel), f_cg_c=b.cage,
        f_b_c=b.ball_spin, bpfo_c=b.bpfo, bpfi_c=b.bpfi, bsf2_c=b.bsf2,
        f_mesh=abs(z_ring * (f_carrier - f_ring)), f_s_c=abs(sp_.sun_rel))


def gear_fault_frequencies(freqs, planets: int) -> dict:
    """Tooth-fault frequencies of a planetary in the carrier frame (Hz).

    ``freqs``: a :class:`PlanetaryFrequencies` or its :meth:`~PlanetaryFrequencies.as_dict`.

    * ``sun_tooth_c = N (f_s - f_c)``: a sun tooth meets each of the ``N`` planets once per
      sun revolution relative to the carrier (equally spaced planets: in turn, ``N`` times);
    * ``planet_tooth_c = f_p - f_c`` (``f_o^c``): a planet tooth meets its sun and its ring
      once each per planet revolution relative to the carrier;
    * ``ring_tooth_c = N f_c``: each planet passes a ring tooth once per carrier revolution
      (fixed ring).
    """
    f = freqs.as_dict() if hasattr(freqs, "as_dict") else dict(freqs)
    if not (isinstance(planets, int) and planets >= 1):
        raise ValueError(f"planets = {planets!r} must be an integer >= 1")
    return {"sun_tooth_c": planets * f["f_s_c"], "planet_tooth_c": f["f_o_c"],
            "ring_tooth_c": planets * f["f_c"]}


# ---- the transfer path of a fixed sensor --------------------------------------------------

SENSOR_WIDTH = math.pi
"""Default angular width of a fixed sensor's transfer-path window, rad (a planet is
heard over half a revolution of the carrier; ``[[sensors]] width``)."""

WINDOW_DB = 20.0
"""A carrier harmonic of the window counts when it stands within this many dB of the
window's mean (its 0th harmonic): at 20 dB its lines are a tenth of the carrier-frame
line's amplitude, as far as the fixed-frame catalogue and diagnosis families reach."""


def transfer_window(delta, width):
    """Transfer-path weight of a planet ``delta`` rad from a sensor (McFadden & Smith
    1985): ``cos^2(pi delta / width)`` within ``|delta| <= width / 2``, 0 beyond."""
    import numpy as np
    d = np.angle(np.exp(1j * np.asarray(delta, dtype=float)))     # wrapped to (-pi, pi]
    return np.where(np.abs(d) <= width / 2, np.cos(np.pi * d / width) ** 2, 0.0)


MESH_SIDEBANDS = 3
"""How many carrier sidebands each side of a mesh harmonic :func:`mesh_lines_hz` lists."""


def mesh_lines_hz(f_mesh: float, f_c: float, top_hz: float,
                  sidebands: int = MESH_SIDEBANDS) -> list:
    """The gear mesh's lines below ``top_hz`` (Hz): its harmonics ``m f_mesh`` (``m >=
    1``) and their carrier sidebands ``m f_mesh + j f_c``, ``|j| <= sidebands`` (a fixed
    sensor hears a planet's mesh through the transfer-path window that turns with the
    carrier; equally spaced, sequentially phased planets also cancel some harmonics and
    leave their sidebands), sorted.  What a reference at another load moves together
    (``epicycle.diagnose.check_reference_level``)."""
    for name, v in (("f_mesh", f_mesh), ("f_c", f_c), ("top_hz", top_hz)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r} Hz must be a positive number")
    if not (isinstance(sidebands, int) and sidebands >= 0):
        raise ValueError(f"sidebands = {sidebands!r} must be a whole number >= 0")
    out = set()
    m = 1
    while m * f_mesh - sidebands * f_c < top_hz:
        for j in range(-sidebands, sidebands + 1):
            v = m * f_mesh + j * f_c
            if 0 < v < top_hz:
                out.add(float(v))
        m += 1
    return sorted(out)


def window_harmonics(width: float = SENSOR_WIDTH, within_db: float = WINDOW_DB,
                     max_order: int = 60) -> tuple:
    """The carrier harmonics ``m >= 1`` of a sensor's transfer-path window whose Fourier
    coefficient stands within ``within_db`` of the 0th: a carrier-frame line ``f`` is
    heard at ``f + m f_c`` for these ``+/- m``.  For the Hann window of width pi: 1, 2,
    3 (-1.4, -6.0, -15.4 dB; the 4th is zero, the 5th -32 dB)."""
    import numpy as np
    if not (isinstance(width, (int, float)) and math.isfinite(width) and 0 < width <= 2 * math.pi):
        raise ValueError(f"sensor width = {width!r} rad must be in (0, 2 pi]")
    if not (math.isfinite(within_db) and within_db > 0):
        raise ValueError(f"within_db = {within_db!r} must be a positive number of dB")
    n = 1 << 16
    th = (np.arange(n) / n - 0.5) * 2 * np.pi
    c = np.abs(np.fft.rfft(transfer_window(th, width)))[:max_order + 1] / n
    keep = c[1:] >= c[0] * 10 ** (-within_db / 20)
    return tuple(int(m) for m in np.nonzero(keep)[0] + 1)


def arrangement_problems(z_sun: int, z_planet: int, z_ring: int, planets: int) -> list:
    """Why ``planets`` equally spaced planets of these tooth numbers cannot be assembled:
    ``[(what, value, rule)]``, empty when they can.  The rules: concentric gears
    (``Z_r = Z_s + 2 Z_p``), equal spacing (``(Z_s + Z_r) / N`` whole) and room for the
    planets (adjacent tip circles of diameter ``m (Z_p + 2)`` on the circle of centres of
    radius ``m (Z_s + Z_p) / 2`` may not overlap; the module cancels)."""
    out = []
    if z_ring != z_sun + 2 * z_planet:
        out.append(("z_ring", z_ring, f"must equal z_sun + 2 z_planet = {z_sun + 2 * z_planet} "
                    "(concentric gears)"))
    if planets < 1:
        out.append(("planets", planets, "must be >= 1"))
        return out
    if (z_sun + z_ring) % planets:
        out.append(("z_sun + z_ring", z_sun + z_ring, f"must be divisible by the {planets} "
                    "planets for equally spaced planets"))
    spacing = (z_sun + z_planet) * math.sin(math.pi / planets)
    if planets > 1 and spacing <= z_planet + 2:
        out.append(("planets", planets, f"do not fit: planet tip circles of diameter "
                    f"{z_planet + 2} modules overlap on the circle of centres of diameter "
                    f"{z_sun + z_planet} modules (spacing {spacing:.4g} modules)"))
    return out
