"""Fast differentiation and CSE through symengine, with exact round trips to sympy.

Measured on this machine (docs/performance.md, ``python bench/bench_derive.py``): the
Jacobian of the default 35-DOF model takes about 8 s with ``sympy.diff`` and under
0.1 s with symengine; sympy's ``cse`` of the same outputs takes tens of seconds while
symengine's takes under a second.  The model keeps sympy as its language (printing,
docs, reference evaluation); symengine does the two heavy steps.

The named functions (:mod:`epicycle.model.symbols`) travel to symengine as undefined
functions of the same name; their derivatives come back as ``Derivative``/``Subs``
objects, which :func:`from_symengine` maps onto the derivative classes (``fdiff``).
"""

from __future__ import annotations

import symengine as se
import sympy as sp

from .symbols import NAMED_FUNCTIONS

_BY_NAME = {cls.__name__: cls for cls in NAMED_FUNCTIONS}
_PLACEHOLDER = {cls: sp.Function(cls.__name__ + "_ph") for cls in NAMED_FUNCTIONS}
_FROM_PLACEHOLDER = {ph.__name__: cls for cls, ph in _PLACEHOLDER.items()}


def to_symengine(expr):
    """sympy expression -> symengine expression (named functions as placeholders)."""
    e = expr.replace(lambda x: type(x) in _PLACEHOLDER,
                     lambda x: _PLACEHOLDER[type(x)](*x.args))
    return se.sympify(e)


def from_symengine(expr):
    """symengine expression -> sympy expression with the model's named functions."""
    e = sp.sympify(expr)
    return _restore(e)


def _restore(e):
    if e.is_Atom:
        return e
    if isinstance(e, sp.Subs):
        inner, variables, points = e.args
        inner = _restore_derivative(inner)
        points = [_restore(pt) for pt in points]
        return _restore(inner).xreplace(dict(zip(variables, points)))
    if isinstance(e, sp.Derivative):
        return _restore(_restore_derivative(e))
    args = [_restore(a) for a in e.args]
    name = getattr(e.func, "__name__", "")
    if name in _FROM_PLACEHOLDER:
        return _FROM_PLACEHOLDER[name](*args)
    return e.func(*args)


def _restore_derivative(d):
    """``Derivative(F_ph(x, ...), x)`` -> the named function's ``fdiff`` (first argument)."""
    if not isinstance(d, sp.Derivative):
        return d
    f = d.expr
    name = getattr(f.func, "__name__", "")
    if name not in _FROM_PLACEHOLDER or len(d.variable_count) != 1:
        raise ValueError(f"cannot map derivative {d} back to a named function")
    var, count = d.variable_count[0]
    if count != 1 or f.args[0] != var or any(var in a.free_symbols for a in f.args[1:]):
        raise ValueError(f"derivative {d} is not a first derivative in the first argument")
    cls = _FROM_PLACEHOLDER[name]
    return cls(*f.args).fdiff(1)


def jacobian(exprs, variables):
    """Nonzero entries ``{(i, j): d exprs[i] / d variables[j]}`` (sympy in, sympy out)."""
    se_vars = [se.sympify(v) for v in variables]
    out = {}
    for i, e in enumerate(exprs):
        ee = to_symengine(e)
        free = ee.free_symbols
        for j, v in enumerate(se_vars):
            if v in free:
                d = ee.diff(v)
                if d != 0:
                    out[(i, j)] = from_symengine(d)
    return out


def cse(exprs):
    """Common-subexpression elimination of all ``exprs`` together.

    Returns ``(replacements, reduced)`` like :func:`sympy.cse`, in sympy objects.
    """
    se_exprs = [to_symengine(e) for e in exprs]
    reps, reduced = se.cse(se_exprs)
    reps = [(from_symengine(a), from_symengine(b)) for a, b in reps]
    reduced = [from_symengine(r) for r in reduced]
    return reps, reduced
