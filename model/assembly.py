"""The assembly: orders, validates, derives and caches the equations of a model.

:class:`System` collects components, checks them before anything is derived, and
derives (once, cached until a component is added):

* the coordinates in a deterministic order (components in the order they were added,
  each component's coordinates in declaration order: x, y, th);
* the mass matrix ``M`` and force vector ``F`` of ``M(q) qdd = F(q, u, t)``;
* the accelerations ``qdd`` by forward substitution (``M`` is lower-triangular up to a
  row permutation for both frame modes, see :mod:`epicycle.model.frame`);
* the first-order state equations ``dy/dt = f(t, y)`` with ``y = [q, u]``;
* their Jacobian ``df/dy`` and its sparsity pattern;
* the output signals of every component.

It never branches on component types: bodies contribute inertia terms, every component
may contribute loads and outputs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from . import backend
from .component import Component, Coordinate, ModelError, Output
from .symbols import NAMED_FUNCTIONS, ParamInfo, Table, TableD, t, table_numeric, table_numeric_d


@dataclass(frozen=True)
class TableInfo:
    """A runtime table (e.g. mesh stiffness against mesh position)."""

    name: str
    size: int
    unit: str
    doc: str


@dataclass
class Derived:
    """Everything the assembly derives (all plain sympy objects, no functions of t).

    Attributes
    ----------
    q, u, qdd : list of Symbol
        Positions, velocities and accelerations, in coordinate order.
    M : sympy.Matrix
        Mass matrix (n x n).
    F : sympy.Matrix
        Force vector (n).
    accelerations : list of sympy expressions
        ``qdd`` as functions of ``q, u, t`` and the parameters.
    solve_order : list of int
        The order in which the forward substitution solved the rows.
    state : list of Symbol
        ``y = q + u``.
    rhs : sympy.Matrix
        ``f(t, y)`` (2n).
    jacobian : dict
        ``{(i, j): expr}`` nonzero entries of ``df/dy``.
    outputs : list of Output
        With accelerations expressed through the ``qdd`` symbols.
    """

    q: list
    u: list
    qdd: list
    M: sp.Matrix
    F: sp.Matrix
    accelerations: list
    solve_order: list
    state: list
    rhs: sp.Matrix
    jacobian: dict = field(default_factory=dict)
    outputs: list = field(default_factory=list)

    @property
    def sparsity(self) -> np.ndarray:
        n = len(self.state)
        pat = np.zeros((n, n), dtype=bool)
        for (i, j) in self.jacobian:
            pat[i, j] = True
        return pat


class System:
    """A model assembled from components.

    Parameters
    ----------
    frame : CarrierFrame
    components : iterable of Component
    tables : iterable of TableInfo
    name : str
    options : dict
        The structural options the model was built from (for provenance).
    """

    backend = "symengine"
    """Differentiation backend of :meth:`derive`: ``"symengine"`` (fast) or ``"sympy"``."""

    def __init__(self, frame, components=(), tables=(), name="model", options=None):
        self.frame = frame
        self.name = name
        self.options = dict(options or {})
        self.components: list[Component] = []
        self.tables: list[TableInfo] = list(tables)
        self._derived: Derived | None = None
        for c in components:
            self.add(c)

    # building ------------------------------------------------------------------------
    def add(self, component: Component) -> Component:
        if any(c.name == component.name for c in self.components):
            raise ModelError(f"{component.name}: a component of this name is already in the model")
        self.components.append(component)
        self._derived = None
        return component

    def component(self, name: str) -> Component:
        for c in self.components:
            if c.name == name:
                return c
        raise KeyError(f"no component named {name!r}")

    # ordered views ---------------------------------------------------------------------
    def coordinates(self) -> list[Coordinate]:
        return [q for c in self.components for q in c.coordinates()]

    def parameters(self) -> dict[str, ParamInfo]:
        out: dict[str, ParamInfo] = {}
        for c in self.components:
            for info in c.parameters():
                prev = out.get(info.name)
                if prev is not None and prev.unit != info.unit:
                    raise ModelError(f"{c.name}: parameter {info.name} declared in {info.unit}, "
                                     f"but {prev.component} declared it in {prev.unit}")
                out.setdefault(info.name, info)
        if self.frame.omega0 is not None:
            out.setdefault("Omega0", ParamInfo(self.frame.omega0, "rad/s",
                                               "nominal carrier speed of the frame", "frame"))
        return out

    @property
    def dof(self) -> int:
        return len(self.coordinates())

    # validation ------------------------------------------------------------------------
    def validate(self) -> None:
        """Check the model before anything is derived; raise :class:`ModelError`."""
        if not self.components:
            raise ModelError(f"{self.name}: the model has no components")
        for c in self.components:
            c.check()
        coords = self.coordinates()
        names = [q.name for q in coords]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ModelError(f"{self.name}: coordinates {sorted(dup)} are declared twice")
        if not coords:
            raise ModelError(f"{self.name}: the model has no coordinates")
        owned = {q.symbol: q for q in coords}
        with_eq = set()
        for c in self.components:
            for q in c.inertia(self.frame):
                if q not in owned:
                    raise ModelError(f"{c.name}: inertia term for {q} which no component owns")
                with_eq.add(q)
        missing = [q for q in coords if q.symbol not in with_eq]
        if missing:
            m = missing[0]
            raise ModelError(f"{m.component}: coordinate {m.name} has no equation (no inertia)")
        params = set(info.symbol for info in self.parameters().values())
        allowed = params | {t}
        for c in self.components:
            for load in c.loads(self.frame):
                if load.coordinate not in owned:
                    raise ModelError(f"{c.name}: load on {load.coordinate}, which is not a "
                                     "coordinate of the model")
                self._check_symbols(c.name, load.value, allowed, owned)
        for tab in self.tables:
            if tab.size < 4:
                raise ModelError(f"table {tab.name}: size {tab.size} must be >= 4")

    def _check_symbols(self, where, expr, allowed, owned):
        free = expr.free_symbols - allowed
        if free:
            raise ModelError(f"{where}: symbol(s) {sorted(map(str, free))} are neither declared "
                             "parameters nor time")
        from sympy.core.function import AppliedUndef
        strangers = {f for f in expr.atoms(AppliedUndef) if f not in owned}
        if strangers:
            raise ModelError(f"{where}: function(s) of time {sorted(map(str, strangers))} are not "
                             "coordinates of the model")
        for tab in expr.atoms(Table, TableD):
            k = int(tab.args[1])
            if not 0 <= k < len(self.tables):
                raise ModelError(f"{where}: refers to table {k}, the model has {len(self.tables)}")

    # derivation ------------------------------------------------------------------------
    def _replacements(self):
        coords = self.coordinates()
        q = [sp.Symbol(f"q_{c.name}") for c in coords]
        u = [sp.Symbol(f"u_{c.name}") for c in coords]
        a = [sp.Symbol(f"a_{c.name}") for c in coords]
        rep2, rep1, rep0 = {}, {}, {}
        for c, qs, us, as_ in zip(coords, q, u, a):
            rep2[c.symbol.diff(t, 2)] = as_
            rep1[c.symbol.diff(t)] = us
            rep0[c.symbol] = qs
        return q, u, a, (rep2, rep1, rep0)

    @staticmethod
    def _plain(expr, reps):
        for r in reps:
            expr = expr.xreplace(r)
        return expr

    def derive(self) -> Derived:
        """Derive (and cache) the equations; runs :meth:`validate` first."""
        if self._derived is not None:
            return self._derived
        self.validate()
        coords = self.coordinates()
        index = {c.symbol: i for i, c in enumerate(coords)}
        q, u, a, reps = self._replacements()
        fr = self.frame
        carrier_value = fr.angle_value(fr.carrier_angle)
        n = len(coords)
        lhs = [sp.Integer(0)] * n
        for c in self.components:
            for qq, term in c.inertia(fr).items():
                lhs[index[qq]] += term.subs(fr.angle, carrier_value)
        gen = [sp.Integer(0)] * n
        for c in self.components:
            for load in c.loads(fr):
                gen[index[load.coordinate]] += load.value
        lhs = [self._plain(sp.expand(e.doit()), reps) for e in lhs]
        gen = [self._plain(e.doit(), reps) for e in gen]
        M = sp.zeros(n, n)
        F = sp.zeros(n, 1)
        zero_a = {s: 0 for s in a}
        for i in range(n):
            poly = sp.expand(lhs[i])
            for j in range(n):
                coeff = poly.coeff(a[j])
                if coeff != 0:
                    M[i, j] = coeff
            rest = sp.expand(poly.xreplace(zero_a))
            if any(s in rest.free_symbols for s in a):
                raise ModelError(f"{coords[i].component}: inertia of {coords[i].name} is not "
                                 "linear in the accelerations")
            F[i] = gen[i] - rest
        acc, order = self._forward_solve(M, F, a, coords)
        state = q + u
        rhs = sp.Matrix(u + acc)
        if self.backend == "symengine":
            jac = backend.jacobian(list(rhs), state)
        else:
            jac = {}
            for i, e in enumerate(rhs):
                for j, s in enumerate(state):
                    if s in e.free_symbols:
                        d = sp.diff(e, s)
                        if d != 0:
                            jac[(i, j)] = d
        outputs = []
        for c in self.components:
            for o in c.outputs(fr):
                e = o.expr.subs(fr.angle, carrier_value).doit()
                outputs.append(Output(o.name, self._plain(e, reps), o.unit, o.doc))
        names = [o.name for o in outputs]
        dup = {x for x in names if names.count(x) > 1}
        if dup:
            raise ModelError(f"{self.name}: output names {sorted(dup)} are not unique")
        self._derived = Derived(q, u, a, M, F, acc, order, state, rhs, jac, outputs)
        return self._derived

    @staticmethod
    def _forward_solve(M, F, a, coords):
        """Solve ``M a = F`` symbolically when ``M`` is triangular up to permutation."""
        n = len(a)
        solved: dict[int, sp.Expr] = {}
        order = []
        rows = set(range(n))
        while rows:
            progress = False
            for i in sorted(rows):
                unknown = [j for j in range(n) if M[i, j] != 0 and j not in solved]
                if len(unknown) == 1:
                    j = unknown[0]
                    rest = sum((M[i, k] * solved[k] for k in range(n)
                                if M[i, k] != 0 and k != j), sp.Integer(0))
                    solved[j] = (F[i] - rest) / M[i, j]
                    order.append(j)
                    rows.remove(i)
                    progress = True
                    break
                if not unknown:
                    raise ModelError(f"{coords[i].component}: equation of {coords[i].name} has "
                                     "no acceleration left (singular mass matrix)")
            if not progress:
                i = min(rows)
                raise ModelError(f"{coords[i].component}: mass matrix couples the accelerations "
                                 "of several coordinates in the row of "
                                 f"{coords[i].name}; not triangular")
        return [solved[j] for j in range(n)], order

    # numbers ---------------------------------------------------------------------------
    def parameter_vector(self, values: dict) -> np.ndarray:
        """Parameter values (SI) in the order of :meth:`parameters`; raises on gaps."""
        params = self.parameters()
        missing = [k for k in params if k not in values]
        unknown = sorted(set(values) - set(params))
        if unknown:   # a misspelt name is named, with the parameter it probably meant
            import difflib
            close = difflib.get_close_matches(unknown[0], list(params), n=1, cutoff=0.6)
            raise ValueError(f"{self.name}: {unknown[0]!r} is not a parameter of the model"
                             + (f"; did you mean {close[0]!r}?" if close else "")
                             + (f" (and {len(unknown) - 1} more unknown)" if len(unknown) > 1
                                else "") + " (see docs/derived/coordinates.md)")
        if missing:
            info = params[missing[0]]
            raise ValueError(f"{info.component}: parameter {info.name} ({info.unit}, "
                             f"{info.doc}) has no value" +
                             (f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""))
        vec = np.array([float(values[k]) for k in params], dtype=float)
        bad = [k for k, v in zip(params, vec) if not np.isfinite(v)]
        if bad:
            raise ValueError(f"parameter {bad[0]} = {values[bad[0]]!r} is not finite")
        return vec

    def check_values(self, values: dict, tables=None) -> None:
        """Validate numeric values (SI) before any expensive work."""
        self.parameter_vector(values)
        for info in self.parameters().values():   # every parameter against its domain
            info.check(values[info.name])
        for c in self.components:
            c.check_values(values)
        tables = [] if tables is None else tables
        if len(tables) != len(self.tables):
            raise ValueError(f"{self.name}: {len(tables)} tables given, the model needs "
                             f"{len(self.tables)} ({[tb.name for tb in self.tables]})")
        for info, tab in zip(self.tables, tables):
            arr = np.asarray(tab, dtype=float)
            if arr.shape != (info.size,):
                raise ValueError(f"table {info.name}: shape {arr.shape} must be ({info.size},)")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"table {info.name}: contains non-finite values")

    def numeric_modules(self, tables):
        """lambdify modules mapping the named functions to numpy-level implementations."""
        tabs = [np.asarray(x, dtype=float) for x in tables]
        vec = lambda f: np.vectorize(f, otypes=[float])  # noqa: E731
        mods = {cls.__name__: vec(cls.numeric) for cls in NAMED_FUNCTIONS
                if cls not in (Table, TableD)}
        mods["Table"] = vec(lambda s, k: table_numeric(tabs[int(k)], s))
        mods["TableD"] = vec(lambda s, k: table_numeric_d(tabs[int(k)], s))
        return [mods, "numpy"]

    def dof_table(self) -> list[dict]:
        return [{"index": i, "name": c.name, "unit": c.unit, "component": c.component,
                 "description": c.doc} for i, c in enumerate(self.coordinates())]
