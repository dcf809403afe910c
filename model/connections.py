"""Connections between bodies: supports, couplings, gear meshes and the planet pin.

Each connection writes its deflection once (with the frame angle ``theta_f``); the
loads on both sides follow from :meth:`epicycle.model.component.Connection.loads`.
"""

from __future__ import annotations

from dataclasses import replace

import sympy as sp

from .component import Component, Connection, Deflection, Load, ModelError, Output
from .symbols import Table, t


class TranslationalSupport(Connection):
    """Isotropic spring-damper from a body's centre to the housing (frame x and y).

    Parameters
    ----------
    body : Body
    k : Symbol, N/m
    c : Symbol, N s/m
    """

    def __init__(self, name, body, k, c):
        super().__init__(name)
        self.body = body
        self.k = self.declare(k, "N/m", f"{body.doc}: translational support stiffness")
        self.c = self.declare(c, "N s/m", f"{body.doc}: translational support damping")

    def deflections(self, frame):
        return [Deflection("x", self.body.x, [self.body.x], self.k, self.c),
                Deflection("y", self.body.y, [self.body.y], self.k, self.c)]


class TorsionalSupport(Connection):
    """Torsional spring-damper from a body's rotation to the housing (ring, eq. 15)."""

    def __init__(self, name, body, k, c):
        super().__init__(name)
        self.body = body
        self.k = self.declare(k, "N m/rad", f"{body.doc}: torsional support stiffness")
        self.c = self.declare(c, "N m s/rad", f"{body.doc}: torsional support damping")

    def deflections(self, frame):
        return [Deflection("th", self.body.th, [self.body.th], self.k, self.c)]


class TorsionalCoupling(Connection):
    """Shaft coupling between two rotations (eq. 1 motor-sun, eq. 14 carrier-load)."""

    def __init__(self, name, a, b, k, c):
        super().__init__(name)
        self.a, self.b = a, b
        self.k = self.declare(k, "N m/rad", f"{a.doc}-{b.doc} coupling stiffness")
        self.c = self.declare(c, "N m s/rad", f"{a.doc}-{b.doc} coupling damping")

    def deflections(self, frame):
        return [Deflection("th", self.a.th - self.b.th, [self.a.th, self.b.th], self.k, self.c)]


class SpeedRegulatedDrive(Connection):
    """Input torque of a speed-regulated motor (the ``T_in`` of eq. 1).

    ``T_in = T_ff + k_reg (omega_ref t - theta_m) + c_reg (omega_ref - thetadot_m)``: a
    proportional-integral speed loop written on the angle error, so that it needs no
    extra state.  ``T_ff`` is the feed-forward (load) torque, so that the equilibrium
    angle error is zero.
    """

    def __init__(self, name, motor, omega_ref, k_reg, c_reg, t_ff):
        super().__init__(name)
        self.motor = motor
        self.omega_ref = self.declare(omega_ref, "rad/s", "motor speed set-point")
        self.k = self.declare(k_reg, "N m/rad", "speed loop integral gain (angle stiffness)")
        self.c = self.declare(c_reg, "N m s/rad", "speed loop proportional gain")
        self.t_ff = self.declare(t_ff, "N m", "feed-forward input torque")

    def deflections(self, frame):
        return [Deflection("th", self.motor.th - self.omega_ref * t, [self.motor.th], self.k,
                           self.c, preload=-self.t_ff)]


class LoadTorque(Component):
    """Resisting torque of the output load (``T_out`` of eq. 16): constant plus viscous."""

    def __init__(self, name, body, torque, viscous):
        super().__init__(name)
        self.body = body
        self.torque = self.declare(torque, "N m", "load torque")
        self.viscous = self.declare(viscous, "N m s/rad", "load viscous coefficient")

    def loads(self, frame):
        return [Load(self.body.th, -self.torque - self.viscous * self.body.th.diff(t),
                     self.name)]


class Mesh(Connection):
    """Sun-planet or ring-planet gear mesh along its line of action (eqs. 3-5).

    The deflection along the line of action, with base radii and rotations relative to
    the frame (paper-notes item 7; the frame angle replaces the printed
    ``r_c theta_c cos(alpha)``, which equals it because ``r_c cos(alpha) = r_bs + r_bp``):

    * sun:  ``(x_s - x_p) cos(phi) + (y_s - y_p) sin(phi) + r_bs (th_s - th_f) + r_bp (th_p - th_f)``,
      ``phi = pi/2 - alpha + psi``;
    * ring: ``(x_r - x_p) cos(phi) + (y_r - y_p) sin(phi) + r_br (th_r - th_f) - r_bp (th_p - th_f)``,
      ``phi = pi/2 + alpha + psi``.

    The stiffness is ``Table(s, table)`` (N/m, runtime table of the mesh position
    ``s`` in mesh cycles) or a constant.  Mesh position, counted in tooth passings and
    increasing with carrier rotation: sun ``s = Z_s (th_s - th_c - psi) / 2 pi``; ring
    ``s = Z_r (th_c - th_r + psi) / 2 pi + gamma_rs``.  The planet angle ``psi`` gives the
    per-planet mesh phasing (Parker & Lin 2004), ``gamma_rs`` the sun-ring phase.
    """

    def __init__(self, name, kind, central, planet, carrier, *, psi, alpha, rb_central,
                 rb_planet, teeth, c, k=None, table=None, gamma=None):
        super().__init__(name)
        if kind not in ("sun", "ring"):
            raise ModelError(f"{name}: mesh kind {kind!r} is not 'sun' or 'ring'")
        if (k is None) == (table is None):
            raise ModelError(f"{name}: give exactly one of a constant stiffness or a table")
        self.kind, self.central, self.planet, self.carrier = kind, central, planet, carrier
        self.psi = self.declare(psi, "rad", f"{planet.doc}: angular position on the carrier")
        self.alpha = self.declare(alpha, "rad", "operating pressure angle", "acute")
        self.rb_c = self.declare(rb_central, "m", f"{central.doc}: base radius", "positive")
        self.rb_p = self.declare(rb_planet, "m", "planet base radius", "positive")
        self.teeth = self.declare(teeth, "1", f"{central.doc}: number of teeth", "positive")
        self.c = self.declare(c, "N s/m", f"{kind}-planet mesh damping")
        self.gamma = self.declare(gamma, "1", "sun-ring mesh phase, cycles") \
            if gamma is not None else sp.Integer(0)
        self.table = table
        self.k_const = self.declare(k, "N/m", f"{kind}-planet mesh stiffness") \
            if k is not None else None
        self.faults = []

    def add_fault(self, term) -> None:
        """Attach a mesh term (a registered kind's :meth:`attach` calls this).

        The mesh term protocol (docs/extending.md): a term has ``name``, ``kind``,
        ``params`` (its :class:`~epicycle.model.symbols.ParamInfo` by name) and one or both
        of

        * ``factor(mesh)``: a dimensionless factor on the mesh stiffness (a tooth crack);
        * ``deflection_error(mesh, frame)``: a displacement (m) added to the mesh's
          deflection along its line of action, positive where it compresses the mesh
          more (a transmission error: an eccentric gear, a profile error).
        """
        if any(f.name == term.name for f in self.faults):
            raise ModelError(f"{self.name}: fault {term.name!r} given more than once")
        if not (callable(getattr(term, "factor", None))
                or callable(getattr(term, "deflection_error", None))):
            raise ModelError(f"{self.name}: mesh term {term.name!r} ({type(term).__name__}) "
                             "defines neither factor(mesh) nor deflection_error(mesh, frame)")
        self.faults.append(term)
        for info in term.params.values():   # "declared by": this mesh, for the fault
            self._params[info.name] = replace(info, component=f"{self.name} ({term.kind})")

    def line_of_action(self):
        """Angle (rad, in the frame) of the mesh's line of action: ``pi/2 - alpha + psi``
        (sun) or ``pi/2 + alpha + psi`` (ring); the deflection is the central gear's
        displacement relative to the planet's along it."""
        if self.kind == "sun":
            return sp.pi / 2 - self.alpha + self.psi
        return sp.pi / 2 + self.alpha + self.psi

    def position(self):
        """Mesh position ``s`` in mesh cycles (dimensionless)."""
        two_pi = 2 * sp.pi
        if self.kind == "sun":
            return self.teeth * (self.central.th - self.carrier.th - self.psi) / two_pi
        return self.teeth * (self.carrier.th - self.central.th + self.psi) / two_pi + self.gamma

    def stiffness(self):
        """Mesh stiffness (N/m): the table or the constant, times each fault's factor."""
        k = Table(self.position(), sp.Integer(self.table)) if self.table is not None \
            else self.k_const
        for f in self.faults:
            if callable(getattr(f, "factor", None)):
                k = k * f.factor(self)
        return k

    def deflections(self, frame):
        c, p, f = self.central, self.planet, frame.angle
        if self.kind == "sun":
            phi = sp.pi / 2 - self.alpha + self.psi
            rot = self.rb_c * (c.th - f) + self.rb_p * (p.th - f)
        else:
            phi = sp.pi / 2 + self.alpha + self.psi
            rot = self.rb_c * (c.th - f) - self.rb_p * (p.th - f)
        delta = (c.x - p.x) * sp.cos(phi) + (c.y - p.y) * sp.sin(phi) + rot
        for term in self.faults:   # transmission errors along the line of action
            if callable(getattr(term, "deflection_error", None)):
                delta = delta + term.deflection_error(self, frame)
        ports = [c.x, c.y, c.th, p.x, p.y, p.th]
        return [Deflection("mesh", delta, ports, self.stiffness(), self.c)]

    def outputs(self, frame):
        res = super().outputs(frame)
        res.append(Output(f"k_{self.name}", self.stiffness(), "N/m",
                          f"{self.kind}-planet mesh stiffness"))
        return res


class PinSupport(Connection):
    """Isotropic spring-damper between a carrier pin and the body mounted on it.

    The pin sits at radius ``r_c`` and angle ``psi`` on the carrier.  Its position in the
    frame is ``(x_c, y_c) + Rot(th_c - th_f) r_c (cos psi, sin psi)`` minus the nominal
    position, so with ``omega = "state"`` the pin moves only with the carrier's
    translation (eq. 9 as printed) and the carrier torque of eq. 14 comes from
    ``d(delta)/d(th_c)`` before ``th_f`` is replaced; with ``omega = "nominal"`` the
    carrier rotation moves the pin tangentially (Lin & Parker).  Used both for the
    linear planet support (Lin & Parker) and for the bearing inner race (eq. 9).
    """

    def __init__(self, name, carrier, body, *, psi, r_c, k, c):
        super().__init__(name)
        self.carrier, self.body = carrier, body
        self.psi = self.declare(psi, "rad", f"{body.doc}: pin angle on the carrier")
        self.r_c = self.declare(r_c, "m", "carrier pin radius (centre distance)", "positive")
        self.k = self.declare(k, "N/m", f"{body.doc}: pin support stiffness")
        self.c = self.declare(c, "N s/m", f"{body.doc}: pin support damping")

    def deflections(self, frame):
        rel = self.carrier.th - frame.angle
        px = self.carrier.x + self.r_c * (sp.cos(self.psi + rel) - sp.cos(self.psi))
        py = self.carrier.y + self.r_c * (sp.sin(self.psi + rel) - sp.sin(self.psi))
        cx, cy, cth = self.carrier.x, self.carrier.y, self.carrier.th
        b = self.body
        return [Deflection("x", b.x - px, [b.x, cx, cth], self.k, self.c),
                Deflection("y", b.y - py, [b.y, cy, cth], self.k, self.c)]


class LinearLink(Connection):
    """Isotropic (or single-axis) spring-damper between two translating bodies.

    Used for the outer race in the planet bore (``k_bp``, eq. 7) and the sprung mass
    (``k_br``, eqs. 7-8, y only).
    """

    def __init__(self, name, a, b, *, k, c, axes="xy", doc="link"):
        super().__init__(name)
        self.a, self.b, self.axes = a, b, axes
        self.k = self.declare(k, "N/m", f"{doc} stiffness")
        self.c = self.declare(c, "N s/m", f"{doc} damping")

    def deflections(self, frame):
        out = []
        for ax in self.axes:
            qa, qb = getattr(self.a, ax), getattr(self.b, ax)
            out.append(Deflection(ax, qa - qb, [qa, qb], self.k, self.c))
        return out
