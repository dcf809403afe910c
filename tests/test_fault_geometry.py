"""The spall-depth limit against a direct geometric computation: a ball lowered onto a
curved race (or a race pressed onto a spalled ball) until it touches the intact surface,
found by bisection over densely sampled surface points, not by the closed form."""

import math

import numpy as np
import pytest

from epicycle.model.faults import spall_depth_limit

D_BALL, D_PITCH = 7.938e-3, 33.5e-3          # 6204
R_B = D_BALL / 2
R_IN, R_OUT = (D_PITCH - D_BALL) / 2, (D_PITCH + D_BALL) / 2


def _clear(center, points, r):
    """True if a circle of radius r at center does not overlap any of the points."""
    return np.min(np.hypot(points[:, 0] - center[0], points[:, 1] - center[1])) >= r


def _bisect(ok, lo, hi, n=50):
    """Largest x in [lo, hi] with ok(x), for ok monotone (True below, False above)."""
    for _ in range(n):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def _race_points(radius, half_width, n=200001):
    """The intact race surface: the circle outside the spall (|angle| >= half_width)."""
    a = np.linspace(half_width, math.pi, n)
    a = np.concatenate([a, -a])
    return np.stack([radius * np.sin(a), radius * np.cos(a)], axis=1)


def direct_race_drop(location, width):
    h = width / 2
    if location == "inner":   # ball outside a convex race, centre lowered towards it
        pts = _race_points(R_IN, h)
        d_min = R_IN + R_B - _bisect(lambda s: _clear((0.0, R_IN + R_B - s), pts, R_B), 0.0, 1e-3)
        return R_IN + R_B - d_min
    pts = _race_points(R_OUT, h)  # ball inside a concave race, centre moved outwards
    return _bisect(lambda s: _clear((0.0, R_OUT - R_B + s), pts, R_B), 0.0, 1e-3)


def direct_ball_drop(width):
    """A spalled ball against each race: the race circle pressed onto the ball until it
    touches the ball's intact surface; the smaller approach of the two contacts."""
    h = width / 2
    a = np.linspace(h, math.pi, 200001)
    a = np.concatenate([a, -a])
    ball = np.stack([R_B * np.sin(a), R_B * np.cos(a)], axis=1)   # intact ball surface

    def outer_ok(s):          # concave race of radius R_OUT enclosing the ball
        c = (0.0, R_B - R_OUT - s)
        return np.max(np.hypot(ball[:, 0] - c[0], ball[:, 1] - c[1])) <= R_OUT

    def inner_ok(s):          # convex race of radius R_IN touching from outside
        return _clear((0.0, R_B + R_IN - s), ball, R_IN)

    return min(_bisect(outer_ok, 0.0, 1e-3), _bisect(inner_ok, 0.0, 1e-3))


@pytest.mark.parametrize("width", [0.01, 0.05, 0.1, 0.2])
@pytest.mark.parametrize("location", ["inner", "outer"])
def test_race_spall_limit_is_the_drop_of_a_ball_into_a_curved_race(location, width):
    closed, _ = spall_depth_limit(location, width, D_BALL, D_PITCH)
    direct = direct_race_drop(location, width)
    # the sampled surface (2e5 points over pi) resolves the edge to ~1e-8 m
    assert closed == pytest.approx(direct, abs=2e-8), (closed, direct)


@pytest.mark.parametrize("width", [0.1, 0.3, 0.6])
def test_ball_spall_limit_is_the_smaller_drop_of_its_two_contacts(width):
    closed, _ = spall_depth_limit("ball", width, D_BALL, D_PITCH)
    assert closed == pytest.approx(direct_ball_drop(width), abs=2e-8)


def test_published_values_of_the_review():
    """The review's figures for a 0.05 rad spall on the 6204: 16.87 um inner, 27.46 um outer
    (against 12.88 um and 33.94 um from the flat-surface sagitta)."""
    inner, _ = spall_depth_limit("inner", 0.05, D_BALL, D_PITCH)
    outer, _ = spall_depth_limit("outer", 0.05, D_BALL, D_PITCH)
    assert inner == pytest.approx(16.87e-6, abs=0.01e-6)
    assert outer == pytest.approx(27.46e-6, abs=0.01e-6)
    flat = lambda chord: R_B - math.sqrt(R_B ** 2 - (chord / 2) ** 2)  # noqa: E731
    assert flat(0.05 * R_IN) < inner and flat(0.05 * R_OUT) > outer
