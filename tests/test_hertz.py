"""Hertz contact stiffness and the Stribeck load distribution."""

import math

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import brentq

from epicycle.model import ModelOptions, build
from epicycle.model.hertz import (
    CATALOGUE,
    BallBearingGeometry,
    _exact_stiffness,
    ball_stiffness,
    contact_stiffness,
    curvature,
    series,
)


def test_exact_solution_reduces_to_sphere_on_sphere():
    # (4/3) E* sqrt(R) is the closed form for a circular contact whose gap is
    # (x^2 + y^2) / (2 R) (Johnson eq. 4.23; sphere of radius R on a flat)
    e_star, r1 = 1.1e11, 0.004
    k = _exact_stiffness(r1, r1 * (1 + 1e-7), e_star)
    assert k == pytest.approx(4 / 3 * e_star * math.sqrt(r1), rel=1e-6)


@pytest.mark.parametrize("name", ["6204", "6205"])
@pytest.mark.parametrize("race", ["inner", "outer"])
def test_hamrock_brewe_agrees_with_exact_elliptic_solution(name, race):
    g = CATALOGUE[name]
    hb = contact_stiffness(g, race, "hamrock-brewe")
    ex = contact_stiffness(g, race, "exact")
    # Hamrock & Brewe quote their fits to a few percent; paper-notes: "about 1 %"
    assert hb == pytest.approx(ex, rel=0.03)


def test_series_combination_of_two_equal_contacts():
    # two equal springs Q = K d^1.5 in series share the load: d_total = 2 d -> K / 2^1.5
    assert series(1e10, 1e10) == pytest.approx(1e10 / 2 ** 1.5, rel=1e-12)


def test_series_combination_against_direct_solution():
    g = CATALOGUE["6204"]
    ki, ko = contact_stiffness(g, "inner"), contact_stiffness(g, "outer")
    q = 500.0
    d = (q / ki) ** (2 / 3) + (q / ko) ** (2 / 3)
    assert q / d ** 1.5 == pytest.approx(ball_stiffness(g), rel=1e-12)
    # the printed eq. 17 gives an absurd value (paper-notes item 3)
    printed = 1 / ((1 / ki) ** 1.5 + (1 / ko) ** 1.5) ** 1.5
    assert printed > 1e20


def test_6204_curvature_is_conformal_groove():
    rx, ry = curvature(CATALOGUE["6204"], "inner")
    assert ry > 10 * rx


def test_bad_geometry_is_an_error():
    with pytest.raises(ValueError, match="d_ball"):
        ball_stiffness(BallBearingGeometry(d_ball=0.04, d_pitch=0.03, n_balls=8))


def test_stribeck_maximum_ball_load():
    """Zero clearance, radial load F_r: Q_max -> 4.37 F_r / Z for large Z (Stribeck)."""
    z = 60
    system = build(ModelOptions(planets=1, balls=z))
    b = system.component("bearing1")
    x = sp.Symbol("x")
    k_b = 1e10
    fixed = {b.inner.y: 0, b.outer.x: 0, b.outer.y: 0, b.planet.th: 0, b.carrier.th: 0,
             b.clearance: 0, b.cage0: 0, b.d_ball: 0.008, b.d_pitch: 0.034,
             b.contact_angle: 0, b.k_b: k_b}
    mods = system.numeric_modules([])
    # the model's own contact law k_b [delta]_+^1.5 of each ball, as a function of x_inner
    laws = [b.force(d, system.frame).subs(fixed).subs(b.inner.x, x)
            for d in b.deflections(system.frame)]
    f = sp.lambdify(x, laws, modules=mods)
    phis = 2 * np.pi * np.arange(z) / z

    def radial(xv):
        q = np.asarray(f(xv), dtype=float)
        return np.sum(q * np.cos(phis)), q.max()

    f_r = 5000.0
    xv = brentq(lambda s: radial(s)[0] - f_r, 1e-9, 1e-3, xtol=1e-16)
    q_max = radial(xv)[1]
    assert q_max * z / f_r == pytest.approx(4.37, rel=0.02)
