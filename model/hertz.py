"""Hertz point-contact stiffness of a ball bearing from its geometry (paper eqs. 17-19).

Each ball touches the inner and the outer race; each contact obeys
``Q = K delta^1.5``.  :func:`contact_stiffness` gives ``K`` for one contact, either by the
Hamrock-Brewe approximations that eqs. 18-19 use (``method="hamrock-brewe"``) or from
the exact Hertz solution with complete elliptic integrals (``method="exact"``).
:func:`ball_stiffness` combines the two contacts in series:
``k_b = (K_i^(-2/3) + K_o^(-2/3))^(-3/2)`` (paper-notes item 3; the printed eq. 17 is
wrong).

References: B.J. Hamrock, D.E. Brewe, "Simplified solution for stresses and
deformations", J. Lubrication Technology 105 (1983) 171-177; K.L. Johnson, Contact
Mechanics (1985), sec. 4.2; T.A. Harris, Rolling Bearing Analysis (2001), ch. 6.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from epicycle.kinematics import CATALOGUE as _BEARINGS


@dataclass(frozen=True)
class BallBearingGeometry:
    """Geometry and materials of a radial deep-groove ball bearing (SI).

    Attributes
    ----------
    d_ball : float
        Ball diameter D_b, m.
    d_pitch : float
        Pitch diameter D_p, m.
    n_balls : int
    f_inner, f_outer : float
        Groove conformities r_groove / D_b (typically 0.51-0.53).
    contact_angle : float
        rad (0 for a radial deep-groove bearing).
    e_ball, nu_ball, e_race, nu_race : float
        Young's moduli (Pa) and Poisson ratios; bearing steel 208 GPa, 0.3 by default.
    """

    d_ball: float
    d_pitch: float
    n_balls: int
    f_inner: float = 0.52
    f_outer: float = 0.52
    contact_angle: float = 0.0
    e_ball: float = 208e9
    nu_ball: float = 0.3
    e_race: float = 208e9
    nu_race: float = 0.3

    def check(self):
        if not (0 < self.d_ball < self.d_pitch):
            raise ValueError(f"bearing geometry: d_ball = {self.d_ball!r} m must be > 0 and < "
                             f"d_pitch = {self.d_pitch!r} m")
        for name in ("f_inner", "f_outer"):
            v = getattr(self, name)
            if not v > 0.5:
                raise ValueError(f"bearing geometry: {name} = {v!r} must be > 0.5 (groove radius "
                                 "larger than the ball's)")
        if not (isinstance(self.n_balls, int) and self.n_balls >= 3):
            raise ValueError(f"bearing geometry: n_balls = {self.n_balls!r} must be an integer >= 3")


def curvature(g: BallBearingGeometry, race: str):
    """Effective radii ``(R_x, R_y)`` (m) of the ball-race contact.

    ``R_x``: rolling direction; ``R_y``: transverse (groove) direction.
    """
    g.check()
    rb = g.d_ball / 2
    gam = g.d_ball * math.cos(g.contact_angle) / g.d_pitch
    if race == "inner":
        r_race = g.d_ball * (1 - gam) / (2 * gam)  # race radius in rolling direction
        inv_rx = 1 / rb + 1 / r_race
        inv_ry = 1 / rb - 1 / (g.f_inner * g.d_ball)
    elif race == "outer":
        r_race = g.d_ball * (1 + gam) / (2 * gam)
        inv_rx = 1 / rb - 1 / r_race
        inv_ry = 1 / rb - 1 / (g.f_outer * g.d_ball)
    else:
        raise ValueError(f"race = {race!r} must be 'inner' or 'outer'")
    return 1 / inv_rx, 1 / inv_ry


def effective_modulus(g: BallBearingGeometry) -> float:
    """``E' = 2 / ((1 - nu1^2)/E1 + (1 - nu2^2)/E2)``, Pa (Hamrock-Brewe's E')."""
    return 2.0 / ((1 - g.nu_ball ** 2) / g.e_ball + (1 - g.nu_race ** 2) / g.e_race)


def contact_stiffness(g: BallBearingGeometry, race: str, method: str = "hamrock-brewe") -> float:
    """Hertz stiffness ``K`` (N/m^1.5) of one ball-race contact, ``Q = K delta^1.5``."""
    rx, ry = curvature(g, race)
    e_prime = effective_modulus(g)
    if method == "hamrock-brewe":
        ratio = ry / rx
        r_eff = 1 / (1 / rx + 1 / ry)
        k_e = 1.0339 * ratio ** 0.636          # ellipticity a/b
        xi = 1.0003 + 0.5968 / ratio           # complete elliptic integral of the 2nd kind
        zeta = 1.5277 + 0.6023 * math.log(ratio)  # ... of the 1st kind
        return math.pi * k_e * e_prime * math.sqrt(r_eff * xi / (4.5 * zeta ** 3))
    if method == "exact":
        return _exact_stiffness(rx, ry, e_prime / 2)
    raise ValueError(f"method = {method!r} must be 'hamrock-brewe' or 'exact'")


def _exact_stiffness(rx, ry, e_star):
    """Exact Hertz stiffness for curvature sums ``A = 1/(2 R_big)`` < ``B = 1/(2 R_small)``.

    With the contact ellipse's eccentricity ``e`` solving
    ``B/A = (E(e)/(1 - e^2) - K(e)) / (K(e) - E(e))`` (Johnson eq. 4.37), the load and
    approach of the Hertz pressure ``p0 sqrt(1 - x^2/a^2 - y^2/b^2)`` give
    ``K = (2/3) pi E* sqrt(K - E) / (sqrt(A) e K^1.5)``; for a circle this is
    ``(4/3) E* sqrt(R)``.
    """
    r_small, r_big = min(rx, ry), max(rx, ry)
    ratio = r_big / r_small
    a_sum = 1 / (2 * r_big)
    if abs(ratio - 1) < 1e-12:
        return 4.0 / 3.0 * e_star * math.sqrt(rx)

    def f(e):
        m = e * e
        kk, ee = ellipk(m), ellipe(m)
        return (ee / (1 - m) - kk) / (kk - ee) - ratio

    e = brentq(f, 1e-4, 1 - 1e-14, xtol=1e-15, rtol=1e-14, maxiter=500)
    kk, ee = ellipk(e * e), ellipe(e * e)
    return 2.0 / 3.0 * math.pi * e_star * math.sqrt(kk - ee) / (math.sqrt(a_sum) * e * kk ** 1.5)


def series(k_inner: float, k_outer: float) -> float:
    """Two Hertz contacts in series: ``(K_i^(-2/3) + K_o^(-2/3))^(-3/2)``, N/m^1.5."""
    return (k_inner ** (-2.0 / 3.0) + k_outer ** (-2.0 / 3.0)) ** -1.5


def ball_stiffness(g: BallBearingGeometry, method: str = "hamrock-brewe") -> float:
    """Combined ball stiffness ``k_b`` of eq. 17 (corrected), N/m^1.5."""
    return series(contact_stiffness(g, "inner", method), contact_stiffness(g, "outer", method))


#: Catalogue bearings (geometry from :data:`epicycle.kinematics.CATALOGUE`), with the
#: default conformity and bearing-steel materials.
CATALOGUE = {name: BallBearingGeometry(d_ball=db, d_pitch=dp, n_balls=n)
             for name, (db, dp, n) in _BEARINGS.items()}
