"""Symbols, parameters and the named (non-polynomial) functions of the model.

The equations of motion are built from three kinds of atoms:

* coordinates: ``sympy.physics.mechanics.dynamicsymbols`` (functions of time ``t``),
  replaced by plain symbols (``q_*``, ``u_*``) once the equations are formed;
* parameters: plain real :class:`sympy.Symbol` objects registered with a unit, a
  description and a source (:class:`ParamInfo`); every parameter is a runtime input
  of the generated code;
* named functions: the non-smooth or tabulated pieces of the physics (Hertz contact,
  spall depth profile, tabulated mesh stiffness).  Each one is a :class:`sympy.Function`
  subclass with an exact numeric evaluation in Python and an ``fdiff`` that returns
  another named function, so that differentiation stays symbolic and the code printer
  maps each to one C function in ``codegen/templates/support.h``.
"""

from __future__ import annotations

import keyword
import math
import re
from dataclasses import dataclass

import sympy as sp
from sympy.physics.mechanics import dynamicsymbols

t = dynamicsymbols._t
"""Time, s (the symbol that ``dynamicsymbols`` are functions of)."""

_IDENT = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def check_identifier(name: str, what: str = "name") -> str:
    """Return ``name`` if it is a safe identifier for generated code, else raise.

    Generated C and Cython code is built only from names that pass this check.
    """
    if not isinstance(name, str) or not _IDENT.match(name) or keyword.iskeyword(name):
        raise ValueError(f"{what} {name!r} is not a valid identifier (letters, digits, '_', "
                         "starting with a letter)")
    if len(name) > 80:
        raise ValueError(f"{what} {name!r} is longer than 80 characters")
    return name


DOMAINS = ("any", "positive", "nonnegative", "acute")
"""The value domains a parameter can declare (:class:`ParamInfo`)."""

UNIT_DOMAINS = {"kg": "positive", "kg m^2": "positive", "N/m": "nonnegative",
                "N/m^1.5": "nonnegative", "N m/rad": "nonnegative", "N s/m": "nonnegative",
                "N m s/rad": "nonnegative"}
"""The domain a parameter of this unit gets when its declaration names none: a mass or an
inertia is positive, a stiffness or a damping coefficient non-negative."""


@dataclass(frozen=True)
class ParamInfo:
    """Metadata of one model parameter.

    Parameters
    ----------
    symbol : sympy.Symbol
        The parameter's symbol (its name is the key in parameter dictionaries).
    unit : str
        SI unit, e.g. ``"N/m"``; ``"1"`` for dimensionless.
    doc : str
        What the parameter is.
    component : str
        Name of the component that declared it.
    domain : str
        The values it may take (:data:`DOMAINS`): ``"positive"`` (masses, inertias,
        radii, lengths), ``"nonnegative"`` (stiffness, damping, clearance), ``"acute"``
        (an angle in [0, pi/2) rad, e.g. a pressure or contact angle), ``"any"``.
    tex : str
        LaTeX symbol for the derived pages (fault parameters: the paper's symbol with
        the site as superscript, e.g. ``\\Pi_p^{(1,\\mathrm{ow})}``); empty: from the name.
    """

    symbol: sp.Symbol
    unit: str
    doc: str
    component: str
    domain: str = "any"
    tex: str = ""
    """LaTeX of the symbol in the derived pages (empty: from its name, :func:`tex_symbol`)."""

    def check(self, value) -> None:
        """Raise ``ValueError`` naming the parameter, the value and its domain's rule."""
        v = float(value)
        where = f"{self.component}: parameter {self.name} = {value!r} ({self.unit}, {self.doc})"
        if self.domain == "positive" and not v > 0:
            raise ValueError(f"{where} must be > 0")
        if self.domain == "nonnegative" and not v >= 0:
            raise ValueError(f"{where} must be >= 0")
        if self.domain == "acute" and not 0 <= v < math.pi / 2:
            hint = (f"; it looks like degrees ({v:g} deg = {math.radians(v):.6g} rad)"
                    if math.pi / 2 <= v <= 90 else "")
            raise ValueError(f"{where} must be an angle in [0, pi/2) rad{hint}")

    @property
    def name(self) -> str:
        return self.symbol.name


GREEK = {"alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "kappa",
         "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "phi", "chi", "psi", "omega",
         "Gamma", "Delta", "Theta", "Lambda", "Pi", "Sigma", "Phi", "Psi", "Omega"}


def tex_symbol(name: str) -> str:
    """Readable LaTeX of a parameter or coordinate name: the part before the first ``_``
    is the base (Greek names as letters, ``th`` as theta), the rest a roman subscript with
    its underscores kept as commas: ``k_sp`` -> ``k_{\\mathrm{sp}}``, ``omega_ref`` ->
    ``\\omega_{\\mathrm{ref}}``, ``rb_s`` -> ``\\mathrm{rb}_{\\mathrm{s}}``."""
    base, *subs = name.split("_")
    if base == "th":
        base = "theta"
    if base in GREEK:
        b = "\\" + base
    elif len(base) == 1:
        b = base
    else:
        b = r"\mathrm{" + base + "}"
    if not subs:
        return b
    return b + "_{\\mathrm{" + ",".join(subs) + "}}"


def param(name: str) -> sp.Symbol:
    """Create a real parameter symbol with a validated name."""
    return sp.Symbol(check_identifier(name, "parameter name"))


def coordinate(name: str):
    """Create a generalised coordinate as a function of time."""
    return dynamicsymbols(check_identifier(name, "coordinate name"))


# --------------------------------------------------------------------------------------
# Named functions
# --------------------------------------------------------------------------------------


class NamedFunction(sp.Function):
    """Base of the model's named functions.

    Subclasses set ``c_name`` (the C function in ``support.h``), ``nargs`` and
    implement :meth:`numeric` (exact double evaluation) and, where needed, ``fdiff``.
    They evaluate themselves when every argument is a number.
    """

    c_name: str = ""
    is_real = True

    @classmethod
    def numeric(cls, *args: float) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    @classmethod
    def eval(cls, *args):
        if all(a.is_Number for a in args):
            return sp.Float(cls.numeric(*[float(a) for a in args]), 17)
        return None


class Hertz15(NamedFunction):
    """Hertz point-contact law ``max(delta, 0)**1.5`` (paper eq. 10, contact state gamma).

    The argument is the ball-race approach in m; the result is in m^1.5.
    """

    nargs = 1
    c_name = "ep_hertz15"

    @classmethod
    def numeric(cls, d):
        return d * math.sqrt(d) if d > 0.0 else 0.0

    def fdiff(self, argindex=1):
        return sp.Rational(3, 2) * Hertz15D(self.args[0])


class Hertz15D(NamedFunction):
    """``sqrt(max(delta, 0))``: derivative of :class:`Hertz15` divided by 1.5."""

    nargs = 1
    c_name = "ep_hertz15_d"

    @classmethod
    def numeric(cls, d):
        return math.sqrt(d) if d > 0.0 else 0.0

    def fdiff(self, argindex=1):
        # Only needed for second derivatives, which the generator never forms.
        raise sp.ArgumentIndexError(self, argindex)


def _wrap(u: float) -> float:
    """Angle reduced to [0, 2 pi)."""
    w = math.fmod(u, 2.0 * math.pi)
    return w + 2.0 * math.pi if w < 0.0 else w


def tukey_profile(u: float, width: float, taper: float) -> float:
    """Tukey window over ``0 <= u <= width`` (0 outside), ``taper`` = tapered fraction.

    This is the shape of ``scipy.signal.windows.tukey(n, alpha=taper)`` evaluated at the
    continuous position ``u / width``; ``taper = 0`` is a rectangle, ``1`` a Hann window.
    """
    if u < 0.0 or u > width or width <= 0.0:
        return 0.0
    x = u / width
    if taper <= 0.0:
        return 1.0
    half = taper / 2.0
    if x < half:
        return 0.5 * (1.0 - math.cos(math.pi * x / half))
    if x > 1.0 - half:
        return 0.5 * (1.0 - math.cos(math.pi * (1.0 - x) / half))
    return 1.0


def tukey_profile_d(u: float, width: float, taper: float) -> float:
    """Derivative of :func:`tukey_profile` with respect to ``u``."""
    if u < 0.0 or u > width or width <= 0.0 or taper <= 0.0:
        return 0.0
    x = u / width
    half = taper / 2.0
    if x < half:
        return 0.5 * math.pi / (half * width) * math.sin(math.pi * x / half)
    if x > 1.0 - half:
        return -0.5 * math.pi / (half * width) * math.sin(math.pi * (1.0 - x) / half)
    return 0.0


class Spall(NamedFunction):
    """Spall depth profile (paper eqs. 23-24 with the Tukey shape of Liu et al. 2012).

    ``Spall(u, width, taper)``: ``u`` is the angle (rad) of the contact past the
    defect's leading edge, reduced modulo 2 pi; the result is the fraction (0..1) of
    the full defect depth at that position: a Tukey window of angular ``width`` (rad)
    and taper ratio ``taper``.  It is the switch beta_j of eq. 24 with a smoothed edge.
    """

    nargs = 3
    c_name = "ep_spall"

    @classmethod
    def numeric(cls, u, width, taper):
        return tukey_profile(_wrap(u), width, taper)

    def fdiff(self, argindex=1):
        if argindex != 1:
            raise sp.ArgumentIndexError(self, argindex)
        return SpallD(*self.args)


class SpallD(NamedFunction):
    """Derivative of :class:`Spall` with respect to its first argument, 1/rad."""

    nargs = 3
    c_name = "ep_spall_d"

    @classmethod
    def numeric(cls, u, width, taper):
        return tukey_profile_d(_wrap(u), width, taper)

    def fdiff(self, argindex=1):
        raise sp.ArgumentIndexError(self, argindex)


class Table(NamedFunction):
    """Periodic tabulated function ``Table(s, k)`` of a mesh position ``s`` (period 1).

    ``k`` (an integer) names runtime table number ``k`` of the model (see
    :attr:`epicycle.model.assembly.System.tables`).  Interpolation is the periodic
    Catmull-Rom cubic on a uniform grid (C1-continuous).  The table values are runtime
    parameters, so the function has no numeric value on its own; the reference
    evaluator substitutes it (:func:`table_numeric`).
    """

    nargs = 2
    c_name = "ep_table"

    @classmethod
    def eval(cls, *args):
        return None

    def fdiff(self, argindex=1):
        if argindex != 1:
            raise sp.ArgumentIndexError(self, argindex)
        return TableD(*self.args)


class TableD(NamedFunction):
    """Derivative of :class:`Table` with respect to the mesh position ``s``."""

    nargs = 2
    c_name = "ep_table_d"

    @classmethod
    def eval(cls, *args):
        return None

    def fdiff(self, argindex=1):
        raise sp.ArgumentIndexError(self, argindex)


def _catmull(values, s):
    n = len(values)
    x = (s - math.floor(s)) * n
    i = int(math.floor(x))
    f = x - i
    if i >= n:  # s rounding to exactly 1.0
        i, f = 0, 0.0
    p0, p1, p2, p3 = (values[(i - 1) % n], values[i % n], values[(i + 1) % n],
                      values[(i + 2) % n])
    return n, f, p0, p1, p2, p3


def table_numeric(values, s: float) -> float:
    """Periodic Catmull-Rom interpolation of ``values`` (uniform on [0, 1)) at ``s``."""
    _, f, p0, p1, p2, p3 = _catmull(values, s)
    return 0.5 * ((2 * p1) + (-p0 + p2) * f + (2 * p0 - 5 * p1 + 4 * p2 - p3) * f * f
                  + (-p0 + 3 * p1 - 3 * p2 + p3) * f * f * f)


def table_numeric_d(values, s: float) -> float:
    """Derivative of :func:`table_numeric` with respect to ``s``."""
    n, f, p0, p1, p2, p3 = _catmull(values, s)
    return 0.5 * n * ((-p0 + p2) + 2 * (2 * p0 - 5 * p1 + 4 * p2 - p3) * f
                      + 3 * (-p0 + 3 * p1 - 3 * p2 + p3) * f * f)


NAMED_FUNCTIONS = (Hertz15, Hertz15D, Spall, SpallD, Table, TableD)
