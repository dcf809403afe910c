"""C printer that maps the model's symbols onto array slots.

Every symbol printed must be a known slot (state ``y[i]``, derivative ``dy[i]``,
parameter ``p[i]``, time ``t``) or a CSE temporary; anything else is a
:class:`UnknownSymbolError` raised before any text is written (PyDy's practice).
Named functions print as calls into ``support.h``; ``Table(s, k)`` prints with the
runtime table's offset and length in ``p``.
"""

from __future__ import annotations

import sympy as sp
from sympy.printing.c import C99CodePrinter

from epicycle.model.symbols import NAMED_FUNCTIONS, Table, TableD


class UnknownSymbolError(ValueError):
    """An expression contains a symbol that is not an argument of the generated code."""


class SlotPrinter(C99CodePrinter):
    """Print sympy expressions as C with symbols replaced by array slots.

    Parameters
    ----------
    slots : dict
        ``{Symbol: "c text"}`` for states, parameters, accelerations and time.
    tables : list of (offset, size)
        Location of each runtime table inside ``p``.
    """

    def __init__(self, slots, tables=(), settings=None):
        super().__init__(settings or {})
        self.slots = dict(slots)
        self.tables = list(tables)

    def check(self, exprs, temporaries=()):
        known = set(self.slots) | set(temporaries)
        for e in exprs:
            free = e.free_symbols - known
            if free:
                raise UnknownSymbolError(
                    "expression uses symbol(s) that are not arguments of the generated code: "
                    + ", ".join(sorted(map(str, free))))

    def _print_Symbol(self, expr):
        if expr in self.slots:
            return self.slots[expr]
        return super()._print_Symbol(expr)

    def _print_Pi(self, expr):
        return "M_PI"

    def _print_Pow(self, expr):
        base, exp = expr.as_base_exp()
        if exp.is_Integer and 1 < abs(int(exp)) <= 4:
            b = self.parenthesize(base, 100)
            prod = "*".join([b] * abs(int(exp)))
            return f"({prod})" if exp > 0 else f"(1.0/({prod}))"
        if exp == -1:
            return f"(1.0/{self.parenthesize(base, 100)})"
        if exp == sp.Rational(1, 2):
            return f"sqrt({self._print(base)})"
        if exp == -sp.Rational(1, 2):
            return f"(1.0/sqrt({self._print(base)}))"
        return super()._print_Pow(expr)

    def _print_Function(self, expr):
        cls = type(expr)
        if cls in (Table, TableD):
            k = int(expr.args[1])
            off, size = self.tables[k]
            return f"{cls.c_name}({self._print(expr.args[0])}, p + {off}, {size})"
        if cls in NAMED_FUNCTIONS:
            return f"{cls.c_name}({', '.join(self._print(a) for a in expr.args)})"
        return super()._print_Function(expr)
