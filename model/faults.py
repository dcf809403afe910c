"""Bearing faults: each contributes a term to the ball-race approach of one bearing.

A fault is a small object with :meth:`Fault.approach_term`, called by
:class:`epicycle.model.bearing.BallBearing` for every ball ``j``; the term is subtracted
from the approach of eq. 11 (it opens the gap).  Angles passed in (all in the carrier
frame, rad):

``phi``
    angular position of ball ``j`` (cage angle, eq. 12 with the note-4 correction);
``theta_o``
    rotation of the outer race (the planet) relative to the carrier;
``theta_b``
    spin angle of the balls relative to the cage.

Distributed faults are sinusoidal waviness (eqs. 20-22); localized faults are spalls
whose depth follows a Tukey profile across their width (eqs. 23-24).  Any set of faults
can be attached to any bearing, distributed and localized together (Fig. 17).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import sympy as sp

from .component import ModelError
from .symbols import ParamInfo, Spall, check_identifier, param


@dataclass(frozen=True)
class LineSignature:
    """Which angles a fault's approach term depends on, and with which harmonics.

    This is what the line catalogue (:mod:`epicycle.lines`) derives the fault's lines
    from (docs/lines.md derives the rules).  Every term is a function of the ball angle
    ``phi_j`` (cage), the outer-race angle ``theta_o`` and the ball spin angle
    ``theta_b``, all proportional to the planet's rotation relative to the carrier.

    Attributes
    ----------
    location : {"inner", "outer", "ball"}
    all_balls : bool
        True if every ball meets the defect alike (race faults, or a ball fault on every
        ball): the sum over the balls keeps only multiples of ``n_b`` in the cage index,
        so the cage enters as ``n_b f_cg^c = BPFI^c``; False for a fault on some balls,
        whose passage through the load zone modulates at every multiple of ``f_cg^c``.
    outer_step : int
        The term carries harmonics ``m * outer_step`` of ``theta_o`` (0: does not turn
        with the outer race; N: outer waviness of order N; 1: an outer spall, every
        harmonic).
    spin_step : int
        Harmonics ``m * spin_step`` of ``theta_b`` (0: none; N: ball waviness of even
        order N; 2: a ball spall, which meets the two races half a spin apart).
    pattern : {"waviness", "spall"}
        A sinusoidal pattern (few harmonics of its step) or a localized one (every
        harmonic of its step: an impulse train).
    size_term : bool
        A ball-subset fault with a constant part (``Pi_0`` of eq. 22: a smaller ball),
        which alone is modulated by the load zone at multiples of ``f_cg^c``.
    """

    location: str
    all_balls: bool
    outer_step: int
    spin_step: int
    pattern: str
    size_term: bool = False


class Fault:
    """Base class: a named set of parameters and an approach term."""

    kind = ""
    location = ""  # "inner" | "outer" | "ball"

    def __init__(self, prefix: str, n_balls: int):
        self.prefix = check_identifier(prefix, "fault prefix")
        self.n_balls = n_balls
        self.params: dict[str, ParamInfo] = {}

    @property
    def name(self):
        return f"{self.prefix}_{self.kind}"

    def _p(self, suffix, unit, doc):
        sym = param(f"{self.prefix}_{suffix}")
        self.params[sym.name] = ParamInfo(sym, unit, doc, self.name)
        return sym

    def approach_term(self, j, phi, theta_o, theta_b):  # pragma: no cover - abstract
        raise NotImplementedError

    def check_values(self, values, geometry):
        """Numeric validation; ``geometry`` has ``d_ball``, ``d_pitch`` (m)."""

    @classmethod
    def line_signature(cls, location: str, params: dict, n_balls: int) -> LineSignature:
        """The fault's :class:`LineSignature` from its scenario values (``order``,
        ``amp0``, ``balls``: the set of faulty balls for a ball fault)."""
        raise NotImplementedError  # pragma: no cover - abstract


class Waviness(Fault):
    """Sinusoidal waviness of a race or of the balls (eqs. 20-22).

    ``w = Pi0 + sum_l Pi_p sin(l N u + alpha_l)``, ``l = 1..harmonics``, with
    ``u = phi`` (inner race, stationary in the carrier frame, eq. 20), ``u = phi -
    theta_o`` (outer race, turning with the planet, eq. 21) or, for balls, the sum at the
    two contact points ``u = theta_b`` and ``theta_b + pi`` (eq. 22) weighted by a
    per-ball mask (1 for a wavy ball, 0 for a perfect one).

    Parameters (runtime): ``<prefix>_amp0`` (Pi0, m), ``<prefix>_amp`` (Pi_p, m),
    ``<prefix>_order`` (N, waviness lobes, a whole number), ``<prefix>_phase<l>`` (rad),
    balls also ``<prefix>_mask<j>`` (1).
    """

    def __init__(self, prefix, n_balls, location, harmonics=1):
        super().__init__(prefix, n_balls)
        if location not in ("inner", "outer", "ball"):
            raise ModelError(f"{prefix}: waviness location {location!r} unknown")
        if not isinstance(harmonics, int) or harmonics < 1:
            raise ModelError(f"{prefix}: waviness harmonics {harmonics!r} must be an integer >= 1")
        self.location = location
        self.kind = f"{location}_waviness"
        self.harmonics = harmonics
        self.amp0 = self._p("amp0", "m", "waviness initial amplitude Pi_0")
        self.amp = self._p("amp", "m", "waviness amplitude Pi_p")
        self.order = self._p("order", "1", "number of waviness lobes N")
        self.phases = [self._p(f"phase{l}", "rad", f"phase of waviness harmonic {l}")
                       for l in range(1, harmonics + 1)]
        self.mask = ([self._p(f"mask{j}", "1", f"1 if ball {j} is wavy, else 0")
                      for j in range(1, n_balls + 1)] if location == "ball" else None)

    def _series(self, u):
        return sum(self.amp * sp.sin(l * self.order * u + a)
                   for l, a in enumerate(self.phases, start=1))

    def approach_term(self, j, phi, theta_o, theta_b):
        if self.location == "inner":
            return self.amp0 + self._series(phi)
        if self.location == "outer":
            return self.amp0 + self._series(phi - theta_o)
        return self.mask[j] * (self.amp0 + self._series(theta_b) + self._series(theta_b + sp.pi))

    @classmethod
    def line_signature(cls, location, params, n_balls):
        order = int(params["order"])
        if location == "inner":
            return LineSignature("inner", True, 0, 0, "waviness")
        if location == "outer":
            return LineSignature("outer", True, order, 0, "waviness")
        balls = params.get("balls", (1,))
        # eq. 22: the two contact points half a spin apart cancel every odd order
        return LineSignature("ball", len(set(balls)) == n_balls, 0,
                             order if order % 2 == 0 else 0, "waviness",
                             size_term=params.get("amp0", 0.0) > 0 or order % 2 == 1)

    def check_values(self, values, geometry):
        n = values[self.order.name]
        if not (math.isfinite(n) and n >= 1 and float(n).is_integer()):
            raise ValueError(f"{self.name}: parameter {self.order.name} = {n!r} must be a whole "
                             "number of lobes >= 1")
        for s in (self.amp0, self.amp):
            if values[s.name] < 0:
                raise ValueError(f"{self.name}: parameter {s.name} = {values[s.name]!r} must be >= 0")
        if self.mask is not None:
            for s in self.mask:
                if values[s.name] not in (0.0, 1.0):
                    raise ValueError(f"{self.name}: parameter {s.name} = {values[s.name]!r} "
                                     "must be 0 or 1")


class LocalSpall(Fault):
    """Line spall on the inner race, the outer race or one ball (eqs. 23-24).

    The approach of a ball inside the defect is reduced by ``depth * Spall(u, width,
    taper)``: a Tukey profile over the defect's angular ``width``.  ``u`` is the ball
    angle past the leading edge: ``phi - start`` on the inner race (fixed in the carrier
    frame), ``phi - theta_o - start`` on the outer race (turning with the planet), and on
    a ball its spin angle at the outer contact, ``theta_b - start``, and at the inner
    contact, ``theta_b - start - pi`` (masked to the faulty ball).

    Parameters (runtime): ``<prefix>_depth`` (C_d, m), ``<prefix>_start`` (rad),
    ``<prefix>_width`` (rad; on a ball, of ball rotation), ``<prefix>_taper`` (1, the
    Tukey ratio), balls also ``<prefix>_mask<j>``.
    """

    def __init__(self, prefix, n_balls, location):
        super().__init__(prefix, n_balls)
        if location not in ("inner", "outer", "ball"):
            raise ModelError(f"{prefix}: spall location {location!r} unknown")
        self.location = location
        self.kind = f"{location}_spall"
        self.depth = self._p("depth", "m", "spall depth C_d")
        self.start = self._p("start", "rad", "angular position of the spall's leading edge")
        self.width = self._p("width", "rad", "angular width of the spall")
        self.taper = self._p("taper", "1", "Tukey taper ratio of the depth profile")
        self.mask = ([self._p(f"mask{j}", "1", f"1 if ball {j} carries the spall, else 0")
                      for j in range(1, n_balls + 1)] if location == "ball" else None)

    def approach_term(self, j, phi, theta_o, theta_b):
        prof = lambda u: Spall(u, self.width, self.taper)  # noqa: E731
        if self.location == "inner":
            return self.depth * prof(phi - self.start)
        if self.location == "outer":
            return self.depth * prof(phi - theta_o - self.start)
        return self.mask[j] * self.depth * (prof(theta_b - self.start)
                                            + prof(theta_b - self.start - sp.pi))

    @classmethod
    def line_signature(cls, location, params, n_balls):
        if location == "inner":
            return LineSignature("inner", True, 0, 0, "spall")
        if location == "outer":
            return LineSignature("outer", True, 1, 0, "spall")
        balls = params.get("balls", (1,))
        return LineSignature("ball", len(set(balls)) == n_balls, 0, 2, "spall")

    def check_values(self, values, geometry):
        width = values[self.width.name]
        depth = values[self.depth.name]
        taper = values[self.taper.name]
        spacing = 2 * math.pi / self.n_balls
        if not (width > 0):
            raise ValueError(f"{self.name}: parameter {self.width.name} = {width!r} must be > 0")
        if self.location != "ball" and width >= spacing:
            raise ValueError(f"{self.name}: spall width {width:.4g} rad exceeds ball spacing "
                             f"{spacing:.4g} rad ({self.width.name})")
        if self.location == "ball" and width >= math.pi:
            raise ValueError(f"{self.name}: ball spall width {width:.4g} rad must be < pi "
                             f"({self.width.name})")
        if not (0.0 <= taper <= 1.0):
            raise ValueError(f"{self.name}: parameter {self.taper.name} = {taper!r} must be in [0, 1]")
        limit, chord = spall_depth_limit(self.location, width, geometry["d_ball"],
                                         geometry["d_pitch"])
        if not (0.0 <= depth <= limit):
            raise ValueError(f"{self.name}: spall depth {self.depth.name} = {depth!r} m exceeds "
                             f"what a ball can drop into ({limit:.4g} m for a {chord:.4g} m wide "
                             f"spall on the {self.location} {'' if self.location == 'ball' else 'race'}"
                             ", curved-race geometry, model/faults.py spall_depth_limit)")
        if self.mask is not None:
            for s in self.mask:
                if values[s.name] not in (0.0, 1.0):
                    raise ValueError(f"{self.name}: parameter {s.name} = {values[s.name]!r} "
                                     "must be 0 or 1")


def spall_depth_limit(location: str, width: float, d_ball: float, d_pitch: float):
    """Deepest spall a ball can drop into (m), and the spall's arc length (m).

    A ball of radius ``r_b`` bridging a spall of angular ``width`` ``2 h`` rests on its
    two edges; the approach it gains over the intact surface is the limit (deeper
    material is never touched).  With the race radii at the groove bottom,
    ``R_i = (D_p - D_b)/2`` (convex) and ``R_o = (D_p + D_b)/2`` (concave):

    * inner race: ``R_i (1 - cos h) + r_b - sqrt(r_b^2 - R_i^2 sin^2 h)``;
    * outer race: ``r_b - sqrt(r_b^2 - R_o^2 sin^2 h) - R_o (1 - cos h)``;
    * ball (``2 h`` of ball rotation), against each race: ``r_b (1 - cos h) -/+ (R -
      sqrt(R^2 - r_b^2 sin^2 h))`` (concave outer race: minus; convex inner race: plus);
      the model applies one depth at both contacts, so the smaller of the two.

    The flat-surface sagitta ``r_b - sqrt(r_b^2 - (B/2)^2)`` (the reading notes' rule)
    ignores the race curvature: for a 0.05 rad spall on a 6204 it gives 12.9 um (inner,
    0.64 mm arc) and 33.9 um (outer, 1.04 mm arc), against 16.9 um and 27.5 um: it
    refused reachable inner depths and accepted unreachable outer ones.  A spall the ball does not
    bridge (half-chord >= r_b) is limited to the ball radius, beyond which the point
    contact of eq. 11 means nothing.
    """
    rb = d_ball / 2
    r_in, r_out = (d_pitch - d_ball) / 2, (d_pitch + d_ball) / 2
    h = width / 2
    radius = {"inner": r_in, "outer": r_out, "ball": rb}[location]
    chord = width * radius
    if location == "ball":
        s = rb * math.sin(h)
        if s >= rb or h >= math.pi / 2:
            return rb, chord
        sag = rb * (1 - math.cos(h))
        outer = sag - (r_out - math.sqrt(r_out ** 2 - s * s))
        inner = sag + (r_in - math.sqrt(r_in ** 2 - s * s))
        return min(outer, inner), chord
    s = radius * math.sin(h)
    if s >= rb:
        return rb, chord
    edge = rb - math.sqrt(rb * rb - s * s)
    curve = radius * (1 - math.cos(h))
    return (edge + curve if location == "inner" else edge - curve), chord


KINDS = {
    "inner_waviness": (Waviness, "inner"), "outer_waviness": (Waviness, "outer"),
    "ball_waviness": (Waviness, "ball"), "inner_spall": (LocalSpall, "inner"),
    "outer_spall": (LocalSpall, "outer"), "ball_spall": (LocalSpall, "ball"),
}
"""The fault kinds: name -> (class, location).  Every layer takes its list from here."""

FAULT_KINDS = tuple(KINDS)


def fault_class(kind: str):
    """``(class, location)`` of a fault kind; raises ModelError for an unknown kind."""
    if kind not in KINDS:
        raise ModelError(f"fault kind {kind!r} is not one of {FAULT_KINDS}")
    return KINDS[kind]


def make_fault(kind: str, prefix: str, n_balls: int, harmonics: int = 1) -> Fault:
    """Create a fault from its kind name (one of :data:`FAULT_KINDS`)."""
    if kind not in KINDS:
        raise ModelError(f"{prefix}: fault kind {kind!r} is not one of {FAULT_KINDS}")
    cls, location = KINDS[kind]
    if cls is Waviness:
        return Waviness(prefix, n_balls, location, harmonics)
    return cls(prefix, n_balls, location)


def line_signature(kind: str, params: dict, n_balls: int) -> LineSignature:
    """The :class:`LineSignature` of a fault of ``kind`` with scenario values ``params``."""
    cls, location = fault_class(kind)
    return cls.line_signature(location, params, n_balls)
