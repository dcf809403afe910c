"""Base classes: components declare coordinates and parameters and return their loads.

A :class:`Component` never sees the assembly.  Bodies return their inertia terms
(``mass x acceleration`` for each of their own coordinates); connections return
:class:`Load` objects (generalised forces on the coordinates they act on), derived by
the principle of virtual work from a scalar deflection: ``Q_q = -F * d(delta)/dq``
for every coordinate ``q`` the connection acts on ("ports").  A deflection is written
once; the stiffness, damping and Jacobian terms all follow from it by differentiation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from .symbols import DOMAINS, UNIT_DOMAINS, Hertz15, ParamInfo, check_identifier, coordinate, param, t


class ModelError(ValueError):
    """A model that cannot be assembled; the message names the component."""


@dataclass(frozen=True)
class Coordinate:
    """A generalised coordinate owned by a component.

    Attributes
    ----------
    symbol : sympy function of t
    unit : str
        ``"m"`` or ``"rad"``.
    doc : str
    component : str
    """

    symbol: sp.Expr
    unit: str
    doc: str
    component: str

    @property
    def name(self) -> str:
        return self.symbol.func.__name__


@dataclass(frozen=True)
class Load:
    """Generalised force ``value`` (N or N m) on ``coordinate``, from ``source``."""

    coordinate: sp.Expr
    value: sp.Expr
    source: str


@dataclass(frozen=True)
class Output:
    """A signal the generated code can compute from the state."""

    name: str
    expr: sp.Expr
    unit: str
    doc: str


class Component:
    """A piece of the model with its own coordinates, parameters and loads.

    Parameters
    ----------
    name : str
        Identifier; used in coordinate and parameter names and in error messages.
    """

    def __init__(self, name: str):
        self.name = check_identifier(name, "component name")
        self._params: dict[str, ParamInfo] = {}
        self._coords: list[Coordinate] = []

    # declarations ---------------------------------------------------------------------
    def declare(self, sym_or_name, unit: str, doc: str, domain: str | None = None) -> sp.Symbol:
        """Declare (or reuse) a parameter used by this component.

        ``domain`` (:data:`~epicycle.model.symbols.DOMAINS`) defaults by unit
        (:data:`~epicycle.model.symbols.UNIT_DOMAINS`: masses and inertias positive,
        stiffness and damping non-negative), else ``"any"``; every value is checked
        against it before any build.
        """
        sym = param(sym_or_name) if isinstance(sym_or_name, str) else sym_or_name
        domain = domain or UNIT_DOMAINS.get(unit, "any")
        if domain not in DOMAINS:
            raise ModelError(f"{self.name}: parameter {sym.name}: domain {domain!r} is not one "
                             f"of {DOMAINS}")
        self._params[sym.name] = ParamInfo(sym, unit, doc, self.name, domain)
        return sym

    def add_coordinate(self, name: str, unit: str, doc: str):
        q = coordinate(name)
        self._coords.append(Coordinate(q, unit, doc, self.name))
        return q

    def coordinates(self) -> list[Coordinate]:
        return list(self._coords)

    def parameters(self) -> list[ParamInfo]:
        return list(self._params.values())

    # physics hooks --------------------------------------------------------------------
    def inertia(self, frame) -> dict:
        """``{coordinate: mass x acceleration}`` for the component's own coordinates."""
        return {}

    def loads(self, frame) -> list[Load]:
        return []

    def outputs(self, frame) -> list[Output]:
        return []

    def check(self) -> None:
        """Structural validation; raise :class:`ModelError` naming the component."""

    def check_values(self, values: dict) -> None:
        """Validation of numeric parameter values (SI); raise ``ValueError``."""

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r})"


@dataclass
class Deflection:
    """A scalar deflection with its force law, produced by a connection.

    Attributes
    ----------
    label : str
        Identifier of this deflection within the connection (for outputs).
    delta : sympy expression
        The deflection, m (or rad), written with the frame angle ``theta_f(t)``.
    ports : list
        Coordinates the resulting force acts on.
    k : sympy expression
        Stiffness: N/m (linear), N/m^1.5 (hertz), N m/rad (torsional).
    c : sympy expression or None
        Viscous damping, N s/m or N m s/rad.
    law : {"linear", "hertz"}
    preload : sympy expression
        Force added to the law (N), e.g. a feed-forward torque.
    """

    label: str
    delta: sp.Expr
    ports: list
    k: sp.Expr
    c: sp.Expr | None = None
    law: str = "linear"
    preload: sp.Expr = field(default_factory=lambda: sp.Integer(0))


class Connection(Component):
    """A component that connects coordinates through scalar deflections.

    Subclasses implement :meth:`deflections`; loads and force outputs follow.
    """

    def deflections(self, frame) -> list[Deflection]:  # pragma: no cover - abstract
        raise NotImplementedError

    def force(self, d: Deflection, frame):
        """The force of deflection ``d`` with ``theta_f`` replaced (N or N m)."""
        delta = self.substitute_frame(d.delta, frame)
        if d.law == "linear":
            f = d.k * delta
            if d.c is not None:
                f = f + d.c * sp.diff(delta, t)
        elif d.law == "hertz":
            f = d.k * Hertz15(delta)
            if d.c is not None:
                raise ModelError(f"{self.name}: hertz contact {d.label} takes no damping")
        else:
            raise ModelError(f"{self.name}: unknown force law {d.law!r} in {d.label}")
        return f + d.preload

    @staticmethod
    def substitute_frame(expr, frame):
        return expr.subs(frame.angle, frame.angle_value(frame.carrier_angle))

    def loads(self, frame) -> list[Load]:
        out = []
        for d in self.deflections(frame):
            f = self.force(d, frame)
            for q in d.ports:
                g = sp.diff(d.delta, q)
                if g == 0:
                    raise ModelError(f"{self.name}: deflection {d.label} does not depend on "
                                     f"its port {q.func.__name__}")
                out.append(Load(q, -f * self.substitute_frame(g, frame), self.name))
        return out

    def outputs(self, frame) -> list[Output]:
        res = []
        for d in self.deflections(frame):
            unit = "N m" if all(str(q.func.__name__).startswith("th_") for q in d.ports) else "N"
            res.append(Output(f"F_{self.name}_{d.label}", self.force(d, frame), unit,
                              f"force of {self.name} {d.label}"))
        return res
