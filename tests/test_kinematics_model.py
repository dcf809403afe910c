"""Rigid rotation of the whole train at the kinematic ratios loads nothing."""

import numpy as np
import pytest

from epicycle.model import ModelOptions, build
from epicycle.model.numeric import evaluate, substitution
from epicycle.model.reference import default_tables, default_values


@pytest.mark.parametrize("omega", ["state", "nominal"])
def test_rigid_rotation_gives_zero_mesh_deflection_and_bearing_force(omega):
    system = build(ModelOptions(omega=omega))
    d = system.derive()
    v = default_values()
    v["Omega0"] = 3.0
    z_s, z_r = v["Z_s"], v["Z_r"]
    wc = 3.0
    tt = 0.37
    speeds = {"th_carrier": wc, "th_sun": (1 + z_r / z_s) * wc, "th_motor": (1 + z_r / z_s) * wc,
              "th_load": wc, "th_ring": 0.0}
    rb = v["rb_r"] / v["rb_p"]
    for i in (1, 2, 3):
        speeds[f"th_planet{i}"] = wc - rb * wc  # = (1 - Z_r/Z_p) wc
    names = [c.name for c in system.coordinates()]
    y = np.zeros(2 * len(names))
    for k, n in enumerate(names):
        if n in speeds:
            y[k] = speeds[n] * tt
            y[len(names) + k] = speeds[n]
    tabs = default_tables()
    rep = substitution(d, system, y, v, tabs, tt)
    by_name = {o.name: o for o in d.outputs}
    for i in (1, 2, 3):
        for mesh in (f"sp{i}", f"rp{i}"):
            f = evaluate(by_name[f"F_{mesh}_mesh"].expr, rep, tabs)
            assert abs(f) < 1e-6, (mesh, f)  # N; mesh stiffness ~5e8 N/m -> deflection < 1e-14 m
        for j in range(1, 9):
            assert evaluate(by_name[f"F_bearing{i}_b{j}"].expr, rep, tabs) == 0.0
