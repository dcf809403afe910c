"""The carrier frame: translations written in a frame that rotates with the carrier.

A body's position in the fixed frame is ``R = Rot(theta_f) (X0 + x, Y0 + y)``, where
``(x, y)`` are its coordinates in the rotating frame, ``(X0, Y0)`` its nominal position
in that frame (the pin position for a planet and its bearing, zero for the central
members) and ``theta_f`` the frame angle.  :meth:`CarrierFrame.acceleration` derives the
inertial acceleration expressed in the rotating frame by differentiating ``R`` twice
(never by typing the result); it contains the Coriolis ``2 Omega v``, centripetal
``Omega^2 r`` and Euler ``Omega_dot r`` terms of the paper's eqs. 2-16.

Two modes (model option ``omega``):

``"state"`` (default, as the paper)
    ``theta_f`` is the carrier's own rotation ``theta_c``: ``Omega = thetadot_c`` and
    ``Omega_dot = thetaddot_c``.  The Euler terms then put ``thetaddot_c`` into every
    translational equation, so the mass matrix is not constant and not symmetric: it
    has a column of entries ``-m (y + Y0)``, ``m (x + X0)`` under ``theta_c``.  With the
    carrier's own equation written for the carrier body alone (Newton-Euler), the
    matrix stays lower-triangular after ordering, and the assembly solves it
    symbolically by forward substitution.
``"nominal"``
    ``theta_f = Omega0 t`` with a constant parameter ``Omega0`` (Lin & Parker): the mass
    matrix is constant and diagonal; the carrier's rotation relative to the frame,
    ``theta_c - Omega0 t``, then appears in the pin positions.
"""

from __future__ import annotations

import sympy as sp

from .component import ModelError
from .symbols import coordinate, param, t

OMEGA_MODES = ("state", "nominal")
_GENERIC = (sp.Function("X_generic")(t), sp.Function("Y_generic")(t))
_TEMPLATES: dict = {}


class CarrierFrame:
    """Frame rotating with the carrier.

    Parameters
    ----------
    mode : {"state", "nominal"}
        How the frame angle is defined (see module docstring).

    Attributes
    ----------
    angle : sympy expression
        The frame angle ``theta_f(t)`` used while loads are formed; it is replaced by
        :meth:`angle_value` after the partial derivatives of the loads are taken.
    """

    def __init__(self, mode: str = "state"):
        if mode not in OMEGA_MODES:
            raise ValueError(f"frame: omega mode {mode!r} is not one of {OMEGA_MODES}")
        self.mode = mode
        self.angle = coordinate("theta_f")
        self.omega0 = param("Omega0") if mode == "nominal" else None
        self.carrier_angle = None

    def angle_value(self, carrier_angle):
        """The expression that replaces ``theta_f``: ``theta_c(t)`` or ``Omega0 t``."""
        if self.mode == "state":
            if carrier_angle is None:
                raise ModelError("frame: omega = 'state' needs the carrier's rotation "
                                 "(frame.carrier_angle is not set)")
            return carrier_angle
        return self.omega0 * t

    def rotation(self, angle):
        """2x2 rotation matrix."""
        return sp.Matrix([[sp.cos(angle), -sp.sin(angle)], [sp.sin(angle), sp.cos(angle)]])

    def acceleration(self, x, y, x0=0, y0=0):
        """Inertial acceleration of a point expressed in the rotating frame.

        Parameters
        ----------
        x, y : sympy expressions of t
            Coordinates of the point in the rotating frame, m (may be another body's
            coordinate, e.g. the sprung mass follows its outer race in x).
        x0, y0 : sympy expressions
            Nominal position of the point in the rotating frame, m.

        Returns
        -------
        sympy.Matrix
            ``(a_x, a_y)`` in the rotating frame, m/s^2, containing ``theta_f(t)``.
        """
        gx, gy = _GENERIC
        template = self._template()
        rep = {gx: x0 + x, gy: y0 + y}
        return template.applyfunc(lambda e: sp.expand(e.subs(rep).doit()))

    def _template(self):
        """Rotating-frame acceleration of a generic point ``(X(t), Y(t))``, derived once."""
        key = self.angle
        if key not in _TEMPLATES:
            gx, gy = _GENERIC
            rot = self.rotation(self.angle)
            a_fixed = (rot * sp.Matrix([gx, gy])).diff(t, 2)
            a_rot = rot.T * a_fixed
            _TEMPLATES[key] = a_rot.applyfunc(lambda e: sp.expand(sp.trigsimp(sp.expand(e))))
        return _TEMPLATES[key]

    def to_fixed(self, vec):
        """Rotate a frame vector into the fixed frame (for output signals)."""
        return self.rotation(self.angle) * vec
