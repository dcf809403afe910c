"""Linearisation about an operating point and modal analysis of the linear model.

:func:`linearize` gives ``M, C, K`` of ``M dq'' + C dq' + K dq = 0`` about
``(q0, u0, t0)`` (``C`` includes the gyroscopic Coriolis terms, ``K`` the
centripetal softening and, for Hertz contacts, the tangent stiffness at ``q0``).
:func:`modes` solves the undamped eigenproblem ``K phi = omega^2 M phi`` and groups
repeated frequencies; :func:`classify` sorts planetary modes into Lin & Parker's
rotational, translational and planet families.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import sympy as sp

from . import backend


@dataclass
class Linearization:
    """Numeric ``M, C, K`` (n x n) and the coordinate names."""

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    names: list


def linearize(system, values: dict, tables=(), q0=None, u0=None, t0: float = 0.0):
    """Linearise ``system`` about ``(q0, u0, t0)`` (defaults: zero state).

    Parameters
    ----------
    values : dict
        SI parameter values by name.
    tables : list of arrays
        Runtime tables (for ``mesh = "table"`` models).
    """
    system.check_values(values, list(tables))
    d = system.derive()
    n = len(d.q)
    q0 = np.zeros(n) if q0 is None else np.asarray(q0, float)
    u0 = np.zeros(n) if u0 is None else np.asarray(u0, float)
    kq = backend.jacobian(list(d.F), d.q)
    ku = backend.jacobian(list(d.F), d.u)
    mm = {(i, j): d.M[i, j] for i in range(n) for j in range(n) if d.M[i, j] != 0}
    params = list(system.parameters().values())
    args = d.state + [p.symbol for p in params] + [sp.Symbol("t")]
    mods = system.numeric_modules(tables)
    x = list(q0) + list(u0) + [values[p.name] for p in params] + [t0]
    out = []
    for entries, sign in ((mm, 1.0), (ku, -1.0), (kq, -1.0)):
        mat = np.zeros((n, n))
        if entries:
            keys = list(entries)
            f = sp.lambdify(args, [entries[k] for k in keys], modules=mods)
            vals = np.asarray(f(*x), dtype=float).reshape(-1)
            for (i, j), v in zip(keys, vals):
                mat[i, j] = sign * v
        out.append(mat)
    return Linearization(out[0], out[1], out[2], [c.name for c in system.coordinates()])


@dataclass
class Modes:
    """Undamped natural frequencies (Hz, ascending) and mode shapes (columns)."""

    frequencies_hz: np.ndarray
    shapes: np.ndarray
    names: list

    def groups(self, rtol: float = 1e-6, atol_hz: float = 1e-3):
        """Indices of (nearly) repeated frequencies, as a list of lists."""
        out, cur = [], [0]
        f = self.frequencies_hz
        for i in range(1, len(f)):
            if abs(f[i] - f[cur[0]]) <= max(atol_hz, rtol * abs(f[cur[0]])):
                cur.append(i)
            else:
                out.append(cur)
                cur = [i]
        out.append(cur)
        return out


def modes(lin: Linearization) -> Modes:
    """Solve ``K phi = omega^2 M phi``; negative round-off eigenvalues give 0 Hz."""
    w2, vecs = sla.eig(lin.K, lin.M)
    scale = max(np.max(np.abs(w2)), 1.0)
    # a non-symmetric (Newton-Euler, rotating-frame) pencil gives round-off imaginary parts
    if np.any(np.abs(np.imag(w2)) > 1e-8 * scale):
        raise ValueError("modal analysis: complex eigenvalues; the linear model is not "
                         "conservative-symmetric (use a state-space analysis)")
    order = np.argsort(w2.real)
    w2 = w2.real[order]
    w2[np.abs(w2) < 1e-9 * scale] = 0.0
    if np.any(w2 < 0):
        raise ValueError(f"modal analysis: negative stiffness eigenvalue {w2.min():.3g}; the "
                         "operating point is unstable")
    return Modes(np.sqrt(w2) / (2 * np.pi), np.real(vecs[:, order]), lin.names)


def classify(m: Modes, central=("sun", "ring", "carrier"), tol: float = 1e-6):
    """Lin & Parker family of each frequency group.

    Returns a list of ``(frequency_hz, multiplicity, family)`` with family
    ``"rotational"`` (central members do not translate), ``"translational"`` (central
    members do not rotate), ``"planet"`` (central members do not move) or ``"mixed"``.
    """
    idx_tr = [i for i, n in enumerate(m.names)
              if any(n == f"{a}_{c}" for c in central for a in ("x", "y"))]
    idx_rot = [i for i, n in enumerate(m.names) if any(n == f"th_{c}" for c in central)]
    res = []
    for g in m.groups():
        v = m.shapes[:, g]
        v = v / np.linalg.norm(v, axis=0, keepdims=True)
        tr = float(np.max(np.linalg.norm(v[idx_tr], axis=0)))
        rot = float(np.max(np.linalg.norm(v[idx_rot], axis=0)))
        if tr < tol and rot < tol:
            fam = "planet"
        elif tr < tol:
            fam = "rotational"
        elif rot < tol:
            fam = "translational"
        else:
            fam = "mixed"
        res.append((float(m.frequencies_hz[g[0]]), len(g), fam))
    return res
