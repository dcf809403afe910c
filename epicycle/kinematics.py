"""Rolling-bearing and planetary kinematics: characteristic frequencies (Hz).

Pure functions with no dependence on the model, shared by the simulation stage (the
``epicycle frequencies`` command) and the DSP stage (fault bands of measured data).

Conventions: ``gamma = D_b cos(alpha) / D_p``; speeds are signed rotation frequencies
of the inner race, the outer race and the cage; every defect frequency is the magnitude
of a relative speed times the number of events per relative revolution.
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
    for name, val in (("d_ball", d_ball), ("d_pitch", d_pitch)):
        if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
            raise ValueError(f"{name} = {val!r} must be a positive finite number")
    if d_ball >= d_pitch:
        raise ValueError(f"d_ball = {d_ball!r} must be smaller than d_pitch = {d_pitch!r}")
    if not (isinstance(n_balls, int) and n_balls >= 1):
        raise ValueError(f"n_balls = {n_balls!r} must be a positive integer")
    g = d_ball * math.cos(contact_angle) / d_pitch
    f_cage = 0.5 * (1 - g) * f_inner + 0.5 * (1 + g) * f_outer
    rel = abs(f_outer - f_inner)
    spin = d_pitch / (2 * d_ball) * (1 - g * g) * rel
    ref = 0.0 if f_ref is None else f_ref
    return BearingFrequencies(cage=abs(f_cage - ref), ball_spin=spin, bsf2=2 * spin,
                              bpfo=n_balls * abs(f_outer - f_cage),
                              bpfi=n_balls * abs(f_cage - f_inner))


def fixed_axis_factors(d_ball, d_pitch, n_balls, contact_angle=0.0) -> BearingFrequencies:
    """Defect frequencies per unit shaft speed, inner race turning, outer race fixed."""
    return bearing_frequencies(d_ball, d_pitch, n_balls, f_inner=1.0, f_outer=0.0,
                               contact_angle=contact_angle)


@dataclass(frozen=True)
class PlanetaryFrequencies:
    """Characteristic frequencies of a planet bearing seen from the carrier (Hz).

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

    def as_dict(self):
        return asdict(self)


def planetary_frequencies(f_carrier: float, z_ring: int, z_planet: int, d_ball: float,
                          d_pitch: float, n_balls: int, contact_angle: float = 0.0,
                          f_ring: float = 0.0) -> PlanetaryFrequencies:
    """Planet-bearing frequencies for a planetary with a fixed (or turning) ring.

    The planet's speed relative to the carrier is ``-(Z_r/Z_p)(f_c - f_r)``; the inner
    race is fixed to the carrier, so in the carrier frame it is stationary
    (paper-notes item 6).
    """
    if not (z_ring > 0 and z_planet > 0):
        raise ValueError(f"tooth numbers z_ring = {z_ring!r}, z_planet = {z_planet!r} must be > 0")
    f_o_rel = -(z_ring / z_planet) * (f_carrier - f_ring)
    b = bearing_frequencies(d_ball, d_pitch, n_balls, f_inner=0.0, f_outer=f_o_rel,
                            contact_angle=contact_angle)
    return PlanetaryFrequencies(
        f_c=abs(f_carrier), f_o=abs(f_carrier + f_o_rel), f_o_c=abs(f_o_rel), f_cg_c=b.cage,
        f_b_c=b.ball_spin, bpfo_c=b.bpfo, bpfi_c=b.bpfi, bsf2_c=b.bsf2,
        f_mesh=abs(z_ring * (f_carrier - f_ring)))
