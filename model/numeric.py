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
