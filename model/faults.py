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

from . import features
from .component import ModelError
from .features import Context, FeatureError, FeatureKind, Key, SeveritySpec, register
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

    def __init__(self, prefix: str, n_balls: int, tex_label: str = ""):
        self.prefix = check_identifier(prefix, "fault prefix")
        self.n_balls = n_balls
        self.tex_label = tex_label
        self.params: dict[str, ParamInfo] = {}

    @property
    def name(self):
        """The term's name: its parameter prefix (``p<planet>_<kind>``)."""
        return self.prefix

    def parameter(self, suffix, unit, doc, tex=""):
        """Declare the runtime parameter ``<prefix>_<suffix>`` (unit, description, LaTeX
        symbol for the pages); returns its sympy symbol."""
        sym = param(f"{self.prefix}_{suffix}")
        if tex and self.tex_label:
            tex = f"{tex}^{{({self.tex_label})}}"
        self.params[sym.name] = ParamInfo(sym, unit, doc, self.name, tex=tex)
        return sym

    def approach_term(self, j, phi, theta_o, theta_b):  # pragma: no cover - abstract
        raise NotImplementedError

    def check_values(self, values, geometry):
        """Numeric validation; ``geometry`` has ``d_ball``, ``d_pitch`` (m)."""

    @classmethod
    def line_signature(cls, location: str, params: dict, n_balls: int,
                       harmonics: int = 1) -> LineSignature:
        """The fault's :class:`LineSignature` from its scenario values (``order``,
        ``amp0``, ``balls``: the set of faulty balls for a ball fault) and the model's
        waviness ``harmonics``."""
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

    def __init__(self, prefix, n_balls, location, harmonics=1, tex_label=""):
        super().__init__(prefix, n_balls, tex_label)
        if location not in ("inner", "outer", "ball"):
            raise ModelError(f"{prefix}: waviness location {location!r} unknown")
        if not isinstance(harmonics, int) or harmonics < 1:
            raise ModelError(f"{prefix}: waviness harmonics {harmonics!r} must be an integer >= 1")
        self.location = location
        self.kind = f"{location}_waviness"
        self.harmonics = harmonics
        self.amp0 = self.parameter("amp0", "m", "waviness initial amplitude Pi_0", r"\Pi_0")
        self.amp = self.parameter("amp", "m", "waviness amplitude Pi_p", r"\Pi_p")
        self.order = self.parameter("order", "1", "number of waviness lobes N", "N")
        self.phases = [self.parameter(f"phase{l}", "rad", f"phase of waviness harmonic {l}",
                               rf"\alpha_{{{l}}}") for l in range(1, harmonics + 1)]
        self.mask = ([self.parameter(f"mask{j}", "1", f"1 if ball {j} is wavy, else 0", rf"\beta_{{{j}}}")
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
    def line_signature(cls, location, params, n_balls, harmonics=1):
        order = int(params["order"])
        if location == "inner":
            return LineSignature("inner", True, 0, 0, "waviness")
        if location == "outer":
            return LineSignature("outer", True, order, 0, "waviness")
        balls = params.get("balls", (1,))
        # eq. 22: the two contact points half a spin apart cancel every harmonic l N that
        # is odd; an odd order keeps its even harmonics (2N, ...) when the model has them
        step = order if order % 2 == 0 else (2 * order if harmonics >= 2 else 0)
        return LineSignature("ball", len(set(balls)) == n_balls, 0, step, "waviness",
                             size_term=params.get("amp0", 0.0) > 0 or order % 2 == 1)

    def check_values(self, values, geometry):
        keys = {"amp0": self.amp0, "amp": self.amp, "order": self.order}
        check_term(self, {k: values[sym.name] for k, sym in keys.items()}, keys, geometry)
        for sym in self.mask or ():
            if values[sym.name] not in (0.0, 1.0):
                raise ValueError(f"{self.name}: parameter {sym.name} = {values[sym.name]!r} "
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

    def __init__(self, prefix, n_balls, location, tex_label=""):
        super().__init__(prefix, n_balls, tex_label)
        if location not in ("inner", "outer", "ball"):
            raise ModelError(f"{prefix}: spall location {location!r} unknown")
        self.location = location
        self.kind = f"{location}_spall"
        self.depth = self.parameter("depth", "m", "spall depth C_d", "C_d")
        self.start = self.parameter("start", "rad", "angular position of the spall's leading edge",
                             r"\phi_s")
        self.width = self.parameter("width", "rad", "angular width of the spall", r"\Delta\phi")
        self.taper = self.parameter("taper", "1", "Tukey taper ratio of the depth profile", "r_T")
        self.mask = ([self.parameter(f"mask{j}", "1", f"1 if ball {j} carries the spall, else 0",
                              rf"\beta_{{{j}}}")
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
    def line_signature(cls, location, params, n_balls, harmonics=1):
        if location == "inner":
            return LineSignature("inner", True, 0, 0, "spall")
        if location == "outer":
            return LineSignature("outer", True, 1, 0, "spall")
        balls = params.get("balls", (1,))
        return LineSignature("ball", len(set(balls)) == n_balls, 0, 2, "spall")

    def check_values(self, values, geometry):
        keys = {"depth": self.depth, "width": self.width, "taper": self.taper}
        check_term(self, {k: values[sym.name] for k, sym in keys.items()}, keys, geometry)
        for sym in self.mask or ():
            if values[sym.name] not in (0.0, 1.0):
                raise ValueError(f"{self.name}: parameter {sym.name} = {values[sym.name]!r} "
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




def check_term(term, key_values, key_syms, geometry):
    """A term's runtime values through its kind's rules (the scenario's rules too);
    the error names the parameter.  Public: a new term's ``check_values`` calls it with
    ``{key: value}``, ``{key: its ParamInfo symbol}`` and the geometry dict."""
    kind = features.get(term.kind)
    ctx = Context(n_balls=term.n_balls, d_ball=geometry["d_ball"], d_pitch=geometry["d_pitch"])
    try:
        for name, v in key_values.items():
            kind.key(name).check(v)
        kind.check(key_values, ctx)
    except FeatureError as exc:
        sym = key_syms.get(exc.key)
        label = sym.name if sym is not None else f"{term.prefix}_{exc.key}"
        raise ValueError(f"{term.name}: parameter {label} = {exc.value!r} {exc.rule}") from None


# --------------------------------------------------------------------------------------
# The registered kinds (model/features.py): one class per kind, keys and rules here.
# Public bases for a new bearing kind in its own module: BearingKind (a term of a planet
# bearing), WavinessKind, SpallKind, and BALL_KEY for a fault on one ball.

BALL_KEY = Key("ball", int, "1", "which ball carries the fault (1..n_b), ball kinds only",
                default=1, lo=1)


class BearingKind(FeatureKind):
    """A fault of one planet bearing: a term of its ball-race approach."""

    target = "bearing"
    location = ""
    term = None

    def check_site(self, site, options):
        super().check_site(site, options)
        if not isinstance(site.planet, int) or not 1 <= site.planet <= options.planets:
            raise ModelError(f"options: fault {site.kind} on planet {site.planet!r}, the model "
                             f"has planets 1..{options.planets}")
        if options.support != "ball":
            raise ModelError(f"options: fault {site.kind} needs support = 'ball' (it is a "
                             "term of a ball bearing)")

    def check(self, values, ctx):
        if "ball" in values and ctx.n_balls is not None and not values["ball"] <= ctx.n_balls:
            raise FeatureError("ball", values["ball"], f"must be in 1..{ctx.n_balls}")

    def make_term(self, prefix, options, tex_label=""):
        return self.term(prefix, options.balls, self.location, tex_label=tex_label)

    def attach(self, site, handles, options):
        term = self.make_term(self.prefix(site), options, self.tex_label(site))
        handles.bearings[site.planet - 1].add_fault(term)
        return [term]

    def ball_masks(self, values, options):
        """``{mask<j>: 0 or 1}`` of a ball kind (1 on the chosen ball; none for a race)."""
        if self.location != "ball":
            return {}
        chosen = values["ball"] if values else 0
        return {f"mask{j}": 1.0 if j == chosen else 0.0 for j in range(1, options.balls + 1)}

    def line_signature(self, values: dict, n_balls: int, harmonics: int = 1) -> LineSignature:
        """The fault's :class:`LineSignature` from its scenario values and the model's
        waviness ``harmonics``."""
        params = dict(values)
        if "ball" in params:
            params.setdefault("balls", (params["ball"],))
        return self.term.line_signature(self.location, params, n_balls, harmonics)


class WavinessKind(BearingKind):
    term = Waviness
    pattern = "waviness"
    keys = (Key("amp0", float, "m", "initial waviness amplitude Pi_0 (eqs. 20-22)", lo=0.0),
            Key("amp", float, "m", "waviness amplitude Pi_p (eqs. 20-22)", lo=0.0),
            Key("order", float, "1", "number of waviness lobes N", lo=1.0, whole=True),
            Key("phase", float, "rad", "phase alpha_l of every waviness harmonic", default=0.0))
    severity = SeveritySpec(
        "amp", (1e-6, 2e-6, 4e-6, 8e-6, 12e-6, 16e-6), {"amp0": 0.0, "phase": 0.0},
        "the order the diagnosis estimated, no zeroth term (Pi_0 = 0); measured waviness "
        "amplitudes are 0.1-10 um (waviness_limit)")

    def make_term(self, prefix, options, tex_label=""):
        return Waviness(prefix, options.balls, self.location, options.harmonics, tex_label)

    def check(self, values, ctx):
        super().check(values, ctx)
        if ctx.approach_limit is not None:
            limit, c, delta = ctx.approach_limit
            total = values["amp0"] + values["amp"]
            if total > limit:
                raise FeatureError("amp0 + amp", total, f"exceeds {limit:.3g} m = "
                                   f"{limit / (c + delta):g} x (clearance "
                                   f"{c:.3g} m + Hertz approach {delta:.3g} m of the most loaded "
                                   "ball): contacts beyond the Hertz law (scenario.waviness_limit)")

    def parameter_values(self, site, values, options):
        masks = self.ball_masks(values, options)
        if values is None:   # carried by the variant, absent from the scenario: zero amplitude
            values = {**self.resolve({}, None), "amp0": 0.0, "amp": 0.0, "order": 1.0}
        v = {"amp0": values["amp0"], "amp": values["amp"], "order": float(values["order"])}
        for h in range(1, options.harmonics + 1):
            v[f"phase{h}"] = values["phase"]
        v.update(masks)
        return {f"{self.prefix(site)}_{k}": x for k, x in v.items()}


class SpallKind(BearingKind):
    term = LocalSpall
    pattern = "spall"
    keys = (Key("depth", float, "m", "spall depth C_d (eq. 24), at most what a ball can drop "
                "into (spall_depth_limit)", lo=0.0),
            Key("width", float, "rad", "angular width of the spall (on a ball: of ball "
                "rotation)", lo=0.0, lo_open=True),
            Key("start", float, "rad", "angular position of the leading edge", default=0.0),
            Key("taper", float, "1", "Tukey taper ratio of the depth profile (Liu et al. 2012)",
                default=0.5, lo=0.0, hi=1.0))
    severity = SeveritySpec(
        "depth", (2.5e-6, 5e-6, 7.5e-6, 10e-6, 12.5e-6, 15e-6),
        {"width": 0.05, "start": 0.0, "taper": 0.5},
        "a spall 0.05 rad wide (the study's, study/scenarios.py SPALL) with a Tukey taper of "
        "0.5; past the depth a ball drops into (spall_depth_limit) the response no longer "
        "grows with depth, only with width")

    def check(self, values, ctx):
        super().check(values, ctx)
        width, depth = values["width"], values["depth"]
        if ctx.n_balls is not None and self.location != "ball" \
                and width >= 2 * math.pi / ctx.n_balls:
            raise FeatureError("width", width, f"exceeds the ball spacing "
                               f"{2 * math.pi / ctx.n_balls:.4g} rad")
        if self.location == "ball" and width >= math.pi:
            raise FeatureError("width", width, "must be < pi rad of ball rotation")
        if ctx.d_ball is None:
            return
        limit, chord = spall_depth_limit(self.location, width, ctx.d_ball, ctx.d_pitch)
        if not depth <= limit:
            raise FeatureError("depth", depth, f"is deeper than a ball can drop into a "
                               f"{chord * 1e3:.3g} mm wide spall ({limit:.4g} m on the curved "
                               f"{self.location} surface, model/faults.py spall_depth_limit)")

    def parameter_values(self, site, values, options):
        masks = self.ball_masks(values, options)
        if values is None:   # carried by the variant, absent from the scenario: zero depth
            values = {**self.resolve({}, None), "depth": 0.0, "width": 0.1}
        v = {k: values[k] for k in ("depth", "width", "start", "taper")}
        v.update(masks)
        return {f"{self.prefix(site)}_{k}": x for k, x in v.items()}


@register
class InnerWaviness(WavinessKind):
    name, code, location = "inner_waviness", "iw", "inner"
    doc = "sinusoidal waviness of the inner race (eq. 20), fixed in the carrier frame"


@register
class OuterWaviness(WavinessKind):
    name, code, location = "outer_waviness", "ow", "outer"
    doc = "sinusoidal waviness of the outer race (eq. 21), turning with the planet"


@register
class BallWaviness(WavinessKind):
    name, code, location = "ball_waviness", "bw", "ball"
    doc = "waviness (or a size error, Pi_0) of one ball (eq. 22), at both of its contacts"
    keys = WavinessKind.keys + (BALL_KEY,)
    severity = SeveritySpec("amp", WavinessKind.severity.grid,
                            {"amp0": 0.0, "phase": 0.0, "ball": 1},
                            WavinessKind.severity.note + "; on one ball")


@register
class InnerSpall(SpallKind):
    name, code, location = "inner_spall", "is", "inner"
    doc = "localized spall on the inner race (eqs. 23-24)"
    # the inner race does not turn in the carrier frame: its spall is placed in the load
    # zone of a planet its meshes push forward (the balls at phi = 3 pi/2 carry the load;
    # a stationary defect outside it gives no signal), as the study's (study/scenarios.py)
    severity = SeveritySpec(
        "depth", SpallKind.severity.grid,
        {"width": 0.05, "start": 1.5 * math.pi - 0.025, "taper": 0.5},
        SpallKind.severity.note + "; centred in the load zone (phi = 3 pi/2): a spall "
        "elsewhere on the fixed inner race gives weaker lines, so the estimate is then a "
        "lower bound")


@register
class OuterSpall(SpallKind):
    name, code, location = "outer_spall", "os", "outer"
    doc = "localized spall on the outer race (eqs. 23-24), turning with the planet"


@register
class BallSpall(SpallKind):
    name, code, location = "ball_spall", "bs", "ball"
    doc = "localized spall on one ball (eqs. 23-24), meeting both races once per spin"
    keys = SpallKind.keys + (BALL_KEY,)
    severity = SeveritySpec(
        "depth", SpallKind.severity.grid, {"width": 0.3, "start": 0.0, "taper": 0.5, "ball": 1},
        "a spall 0.3 rad of ball rotation wide (1.2 mm, the study's) with a Tukey taper of 0.5 "
        "on one ball")


def bearing_kinds() -> tuple:
    """Names of the registered kinds that are planet-bearing faults."""
    return tuple(n for n, k in features.kinds().items() if k.target == "bearing")


def line_signature(kind: str, params: dict, n_balls: int) -> LineSignature:
    """The :class:`LineSignature` of a bearing fault of ``kind`` with scenario values."""
    k = features.get(kind)
    if not hasattr(k, "line_signature"):
        raise ModelError(f"fault kind {kind!r} has no bearing line signature")
    return k.line_signature(params, n_balls)
