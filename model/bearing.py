"""The planet ball bearing: Hertz ball-race contacts between inner and outer race.

Paper eqs. 10-13 with the corrections of the notes.  The inner race sits on the carrier
pin (a :class:`~epicycle.model.connections.PinSupport`), the outer race in the planet
bore (a :class:`~epicycle.model.connections.LinearLink`), and the balls are massless
Hertz springs whose angles follow the cage.  Ball ``j`` (``j = 1..n_b``) is at

    ``phi_j = 2 pi (j - 1) / n_b + kappa (th_p - th_c) + phi_0``,
    ``kappa = (1 + (D_b / D_p) cos(alpha_0)) / 2``,

the cage angle of eq. 13 with the inner race fixed to the carrier, written with the
planet's rotation relative to the carrier instead of ``omega t`` (note 4), so the balls
follow the simulated speeds.  The approach of ball ``j`` is

    ``delta_j = (x_in - x_out) cos(phi_j) + (y_in - y_out) sin(phi_j) - c - sum(faults)``

and the contact force ``k_b max(delta_j, 0)^1.5`` acts on the inner race along
``-(cos phi_j, sin phi_j)`` and on the outer race along ``+(cos phi_j, sin phi_j)``: the
signs follow from virtual work (the printed eqs. 6-7 carry ``-f_ib`` on the inner race and
``+f_ib`` on the outer race, which would make the contact pull instead of push).
"""

from __future__ import annotations

from dataclasses import replace

import sympy as sp

from epicycle.kinematics import cage_factor, gamma_ratio, spin_factor

from .component import Connection, Deflection, ModelError, Output
from .faults import Fault


class BallBearing(Connection):
    """Hertz ball contacts of one planet bearing.

    Parameters
    ----------
    name : str
    inner, outer : Body
        Inner race (on the pin) and outer race (in the planet bore), x and y.
    planet, carrier : Body
        Their rotations drive the cage and the rotating outer race.
    n_balls : int
        Number of balls (structural).
    k_b, clearance, d_ball, d_pitch, contact_angle, cage0 : Symbol
        Combined ball stiffness (N/m^1.5), free radial travel ``c`` from the centred
        position (m; eq. 11: half the radial internal clearance), ball diameter (m),
        pitch diameter (m), contact angle (rad), initial cage angle (rad).
    faults : list of Fault
    """

    def __init__(self, name, inner, outer, planet, carrier, *, n_balls, k_b, clearance, d_ball,
                 d_pitch, contact_angle, cage0, faults=()):
        super().__init__(name)
        if not isinstance(n_balls, int) or n_balls < 3:
            raise ModelError(f"{name}: number of balls {n_balls!r} must be an integer >= 3")
        self.inner, self.outer, self.planet, self.carrier = inner, outer, planet, carrier
        self.n_balls = n_balls
        self.k_b = self.declare(k_b, "N/m^1.5", "combined ball-race Hertz stiffness (eq. 17)")
        self.clearance = self.declare(clearance, "m", "free radial travel c from the centred "
                                      "position (half the radial internal clearance)",
                                      "nonnegative")
        self.d_ball = self.declare(d_ball, "m", "ball diameter D_b", "positive")
        self.d_pitch = self.declare(d_pitch, "m", "pitch diameter D_p", "positive")
        self.contact_angle = self.declare(contact_angle, "rad", "contact angle alpha_0", "acute")
        self.cage0 = self.declare(cage0, "rad", "initial cage angle")
        self.faults: list[Fault] = []
        for f in faults:
            self.add_fault(f)

    def add_fault(self, fault: Fault) -> None:
        """Attach a fault term (a registered kind's :meth:`attach` calls this)."""
        if any(f.kind == fault.kind for f in self.faults):
            raise ModelError(f"{self.name}: fault kind {fault.kind!r} given more than once")
        if fault.n_balls != self.n_balls:
            raise ModelError(f"{self.name}: fault {fault.name} is for {fault.n_balls} balls, "
                             f"bearing has {self.n_balls}")
        self.faults.append(fault)
        for info in fault.params.values():   # "declared by": this bearing, for the fault
            self._params[info.name] = replace(info, component=f"{self.name} ({fault.kind})")

    # kinematics -----------------------------------------------------------------------
    def gamma(self):
        return gamma_ratio(self.d_ball, self.d_pitch, sp.cos(self.contact_angle))

    def outer_angle(self):
        """Rotation of the outer race relative to the carrier, rad."""
        return self.planet.th - self.carrier.th

    def ball_angle(self, j):
        """Angular position of ball ``j`` (0-based) in the carrier frame, rad."""
        kappa = cage_factor(self.gamma())  # eq. 30, inner race fixed to the carrier
        return 2 * sp.pi * j / self.n_balls + kappa * self.outer_angle() + self.cage0

    def spin_angle(self):
        """Ball spin relative to the cage, rad (eq. 31 integrated)."""
        return spin_factor(self.d_ball, self.d_pitch, self.gamma()) * self.outer_angle()

    def approach(self, j, frame=None):
        phi = self.ball_angle(j)
        i, o = self.inner, self.outer
        delta = (i.x - o.x) * sp.cos(phi) + (i.y - o.y) * sp.sin(phi) - self.clearance
        for f in self.faults:
            delta = delta - f.approach_term(j, phi, self.outer_angle(), self.spin_angle())
        return delta

    def deflections(self, frame):
        i, o = self.inner, self.outer
        return [Deflection(f"b{j + 1}", self.approach(j), [i.x, i.y, o.x, o.y], self.k_b,
                           law="hertz") for j in range(self.n_balls)]

    def outputs(self, frame):
        res = super().outputs(frame)
        res.append(Output(f"cage_{self.name}", self.ball_angle(0) - self.cage0, "rad",
                          "cage angle in the carrier frame"))
        return res

    def check_values(self, values):
        db, dp = values[self.d_ball.name], values[self.d_pitch.name]
        if not (0 < db < dp):
            raise ValueError(f"{self.name}: ball diameter {self.d_ball.name} = {db!r} m must be "
                             f"> 0 and < pitch diameter {self.d_pitch.name} = {dp!r} m")
        if values[self.clearance.name] < 0:
            raise ValueError(f"{self.name}: clearance {self.clearance.name} = "
                             f"{values[self.clearance.name]!r} m must be >= 0")
        if not values[self.k_b.name] > 0:
            raise ValueError(f"{self.name}: {self.k_b.name} = {values[self.k_b.name]!r} must be > 0")
        geometry = {"d_ball": db, "d_pitch": dp}
        for f in self.faults:
            try:
                f.check_values(values, geometry)
            except ValueError as exc:
                raise ValueError(f"{self.name}: {exc}") from None
