"""Evaluation of the symbolic model by sympy itself (the reference for generated code).

:func:`evaluate` substitutes numbers for every symbol (``xreplace`` with
:class:`sympy.Float` at the requested precision) and lets sympy evaluate the result;
the named functions evaluate themselves on numbers, the tables through
:func:`~epicycle.model.symbols.table_numeric`.  Nothing here is generated code: it is the
independent path that the compiled kernels are tested against.
"""

from __future__ import annotations

import sympy as sp

from .symbols import Table, TableD, t, table_numeric, table_numeric_d


def substitution(derived, system, y, values, tables, time=0.0, prec=30):
    """``{symbol: Float}`` for states, parameters, ``pi`` and ``t``."""
    rep = {s: sp.Float(float(v), prec) for s, v in zip(derived.state, y)}
    params = system.parameters()
    for name, info in params.items():
        rep[info.symbol] = sp.Float(float(values[name]), prec)
    rep[t] = sp.Float(float(time), prec)
    rep[sp.pi] = sp.pi.evalf(prec)
    return rep


def evaluate(expr, rep, tables, prec=30, extra=None):
    """Numeric value of ``expr`` (float) under the substitution ``rep``."""
    e = expr.xreplace(rep)
    if extra:
        e = e.xreplace(extra)

    def tab(node):
        s = float(node.args[0].evalf(prec))
        vals = tables[int(node.args[1])]
        f = table_numeric if isinstance(node, Table) else table_numeric_d
        return sp.Float(f(vals, s), prec)

    if e.has(Table, TableD):
        e = e.replace(lambda n: isinstance(n, (Table, TableD)), tab)
    return float(e.evalf(prec))


class Reference:
    """The derived expressions compiled once for fast evaluation at ``prec`` digits.

    ``sympy.lambdify`` prints the rhs, the Jacobian entries and the outputs (with
    sympy's own common-subexpression elimination) as one Python function over mpmath
    numbers; the named functions evaluate as in :func:`evaluate` (their double-precision
    definitions), the tables through :func:`~epicycle.model.symbols.table_numeric`.  It
    shares no code with the C printer, the symengine CSE or the generated kernels, and
    replaces the per-point ``xreplace``/``evalf`` of :func:`evaluate` (about 30x faster on
    the test variants), so every generated-against-symbolic comparison can keep its 200
    points.

    Call :meth:`values` with the state, parameter values, tables and time.
    """

    def __init__(self, derived, system, jac_keys, prec: int = 30):
        import mpmath

        from .symbols import Hertz15, Hertz15D, Spall, SpallD
        self.prec = prec
        self._mp = mpmath
        self._tables = []
        self.param_names = list(system.parameters())
        params = [system.parameters()[n].symbol for n in self.param_names]
        self.n_rhs = len(derived.rhs)
        self.n_jac = len(jac_keys)
        exprs = list(derived.rhs) + [derived.jacobian[k] for k in jac_keys]
        out_exprs = [o.expr for o in derived.outputs]
        mp = mpmath

        def named(fn):
            return lambda *a: mp.mpf(fn(*[float(x) for x in a]))

        def table(s, k):
            return mp.mpf(table_numeric(self._tables[int(k)], float(s)))

        def table_d(s, k):
            return mp.mpf(table_numeric_d(self._tables[int(k)], float(s)))

        mods = [{"Hertz15": named(Hertz15.numeric), "Hertz15D": named(Hertz15D.numeric),
                 "Spall": named(Spall.numeric), "SpallD": named(SpallD.numeric),
                 "Table": table, "TableD": table_d}, "mpmath"]
        args = [t] + list(derived.state) + params
        self._f = sp.lambdify(args, exprs, modules=mods, cse=True)
        self._g = sp.lambdify(args + list(derived.qdd), out_exprs, modules=mods, cse=True)
        self.n_q = len(derived.q)

    def values(self, y, values: dict, tables, time: float = 0.0, bits: int | None = None):
        """``(rhs, jacobian_values, outputs)`` as float arrays.

        ``bits``: evaluate at that binary precision instead of ``prec`` digits (53: an
        evaluation in double precision with sympy's own operation order, which shows how
        precisely double arithmetic can give each entry at this point)."""
        import numpy as np
        mp = self._mp
        ctx = mp.workprec(bits) if bits else mp.workdps(self.prec)
        with ctx:
            self._tables = [list(map(float, tab)) for tab in tables]
            args = [mp.mpf(float(time))] + [mp.mpf(float(v)) for v in y] + \
                [mp.mpf(float(values[n])) for n in self.param_names]
            res = self._f(*args)
            rhs = res[:self.n_rhs]
            acc = rhs[self.n_q:]
            outs = self._g(*(args + list(acc)))
            return (np.array([float(v) for v in rhs]),
                    np.array([float(v) for v in res[self.n_rhs:]]),
                    np.array([float(v) for v in outs]))
