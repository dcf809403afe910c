"""Rigid bodies: gears, carrier, bearing races, sprung masses, motor and load inertias.

Translations are coordinates in the carrier frame (m), rotations are absolute angles
(rad, counter-clockwise positive for every body, as the paper's eqs. 2-16).
"""

from __future__ import annotations

import sympy as sp

from .component import Component, ModelError, Output
from .symbols import t


class Body(Component):
    """A planar rigid body.

    Parameters
    ----------
    name : str
        Body name; coordinates are ``x_<name>``, ``y_<name>``, ``th_<name>``.
    mass : sympy.Symbol, optional
        Mass, kg (required when the body translates).
    inertia : sympy.Symbol, optional
        Polar moment of inertia about its centre, kg m^2 (required when it rotates).
    dofs : str
        Which of ``"x"``, ``"y"``, ``"th"`` the body owns, e.g. ``"xyth"``, ``"xy"``,
        ``"y"``, ``"th"``.
    x0, y0 : sympy expressions
        Nominal position in the carrier frame, m (planets: the pin at ``r_c``).
    follow : dict, optional
        Translations the body does not own but moves with, e.g. ``{"x": x_outer}`` for
        a sprung mass that is free only in y.
    """

    def __init__(self, name, *, mass=None, inertia=None, dofs="xyth", x0=0, y0=0,
                 follow=None, doc=""):
        super().__init__(name)
        self.doc = doc or name
        self.x0, self.y0 = sp.sympify(x0), sp.sympify(y0)
        self.follow = dict(follow or {})
        self.owns = {"x": "x" in dofs.replace("th", ""), "y": "y" in dofs.replace("th", ""),
                     "th": "th" in dofs}
        if not any(self.owns.values()):
            raise ModelError(f"{name}: a body needs at least one of x, y, th")
        self.mass = self.declare(mass, "kg", f"mass of {self.doc}") if mass is not None else None
        self.inertia_sym = (self.declare(inertia, "kg m^2", f"polar inertia of {self.doc}")
                            if inertia is not None else None)
        self.x = self.add_coordinate(f"x_{name}", "m", f"{self.doc}: x in carrier frame") \
            if self.owns["x"] else self.follow.get("x", sp.Integer(0))
        self.y = self.add_coordinate(f"y_{name}", "m", f"{self.doc}: y in carrier frame") \
            if self.owns["y"] else self.follow.get("y", sp.Integer(0))
        self.th = self.add_coordinate(f"th_{name}", "rad", f"{self.doc}: absolute rotation") \
            if self.owns["th"] else None

    def check(self):
        if (self.owns["x"] or self.owns["y"]) and self.mass is None:
            raise ModelError(f"{self.name}: translating body has no mass parameter")
        if self.owns["th"] and self.inertia_sym is None:
            raise ModelError(f"{self.name}: rotating body has no inertia parameter")

    def check_values(self, values):
        for sym in (self.mass, self.inertia_sym):
            if sym is not None and not values[sym.name] > 0:
                raise ValueError(f"{self.name}: parameter {sym.name} = {values[sym.name]!r} "
                                 "must be > 0")

    def inertia(self, frame):
        out = {}
        if self.owns["x"] or self.owns["y"]:
            acc = frame.acceleration(self.x, self.y, self.x0, self.y0)
            if self.owns["x"]:
                out[self.x] = self.mass * acc[0]
            if self.owns["y"]:
                out[self.y] = self.mass * acc[1]
        if self.owns["th"]:
            out[self.th] = self.inertia_sym * self.th.diff(t, 2)
        return out

    def outputs(self, frame):
        res = []
        if self.owns["x"] or self.owns["y"]:
            acc = frame.acceleration(self.x, self.y, self.x0, self.y0)
            fixed = frame.to_fixed(acc)
            res.append(Output(f"ax_{self.name}", fixed[0], "m/s^2",
                              f"{self.doc}: acceleration, fixed-frame X"))
            res.append(Output(f"ay_{self.name}", fixed[1], "m/s^2",
                              f"{self.doc}: acceleration, fixed-frame Y"))
        return res
