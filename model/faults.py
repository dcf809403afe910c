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

import sympy as sp

from .component import ModelError
from .symbols import ParamInfo, Spall, check_identifier, param

FAULT_KINDS = ("inner_waviness", "outer_waviness", "ball_waviness", "inner_spall",
               "outer_spall", "ball_spall")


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
                             "spall, r_b - sqrt(r_b^2 - (B/2)^2))")
        if self.mask is not None:
            for s in self.mask:
                if values[s.name] not in (0.0, 1.0):
                    raise ValueError(f"{self.name}: parameter {s.name} = {values[s.name]!r} "
                                     "must be 0 or 1")


def spall_depth_limit(location: str, width: float, d_ball: float, d_pitch: float):
    """Deepest spall a ball can drop into, ``r_b - sqrt(r_b^2 - (B/2)^2)`` (m), and the
    spall's arc length ``B`` (m) for an angular ``width`` (rad) on the given surface."""
    radius = {"inner": (d_pitch - d_ball) / 2, "outer": (d_pitch + d_ball) / 2,
              "ball": d_ball / 2}[location]
    chord = width * radius
    rb = d_ball / 2
    limit = rb - math.sqrt(max(rb * rb - (chord / 2) ** 2, 0.0)) if chord < d_ball else rb
    return limit, chord


def make_fault(kind: str, prefix: str, n_balls: int, harmonics: int = 1) -> Fault:
    """Create a fault from its kind name (one of :data:`FAULT_KINDS`)."""
    if kind not in FAULT_KINDS:
        raise ModelError(f"{prefix}: fault kind {kind!r} is not one of {FAULT_KINDS}")
    location, what = kind.split("_")
    if what == "waviness":
        return Waviness(prefix, n_balls, location, harmonics)
    return LocalSpall(prefix, n_balls, location)
