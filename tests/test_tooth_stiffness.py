"""Mesh stiffness from the gears' geometry (model/tooth_stiffness.py) and its use.

Tiers: the section integrals against closed-form beam theory; the contact ratio read off
the computed stiffness curve against the involute formula; the mean mesh stiffness
against ISO 6336-1 method B, on the default gearbox and on held-out geometries; a root
crack's monotone loss; bad geometry refused with one line; and, in point-sampled
simulations, the recorded mesh stiffness equal to the computed curve (healthy, and with
a geometric crack) at the recorded mesh positions.
"""

import math

import h5py
import numpy as np
import pytest

from epicycle.model import tooth_stiffness as ts
from epicycle.model.reference import contact_ratio
from epicycle.model.symbols import table_numeric

DEG = math.pi / 180
M, B = 2.5e-3, 0.02


def _pair(z1, z2, internal=False, alpha=20 * DEG, module=M, **kw):
    g1 = ts.Gear(z1, module, alpha, B, bore_radius=0.3 * module * z1, **kw)
    g2 = ts.Gear(z2, module, alpha, B, internal=internal,
                 bore_radius=None if internal else 0.3 * module * z2, **kw)
    return g1, g2


def test_section_integrals_equal_beam_theory_for_a_prismatic_cantilever():
    e, nu, h, length, width = 2e11, 0.3, 2e-3, 8e-3, 0.01
    out = ts.section_compliance(lambda u: np.full_like(u, h), [length], [0.0], [0.0], e, nu,
                                width)
    inertia = (2 * h) ** 3 * width / 12
    assert out["bending"][0] == pytest.approx(length ** 3 / (3 * e * inertia), rel=1e-12)
    g = e / (2 * (1 + nu))
    assert out["shear"][0] == pytest.approx(1.2 * length / (g * 2 * h * width), rel=1e-12)
    assert out["axial"][0] == pytest.approx(0.0, abs=1e-30)
    # a force along the axis only compresses: L / (E A)
    out = ts.section_compliance(lambda u: np.full_like(u, h), [length], [0.0], [math.pi / 2],
                                e, nu, width)
    assert out["axial"][0] == pytest.approx(length / (e * 2 * h * width), rel=1e-12)
    assert out["bending"][0] == pytest.approx(0.0, abs=1e-20)


def test_quadrature_is_converged():
    g1, g2 = _pair(21, 33)
    t = ts.tooth(g1)
    r = np.linspace(max(t.r_form, g1.r_base) * 1.001, g1.r_tip, 7)
    a = ts.tooth_compliance(t, r)["total"]
    b = ts.tooth_compliance(t, r, points=2 * ts.QUADRATURE_POINTS)["total"]
    np.testing.assert_allclose(a, b, rtol=1e-6)


@pytest.mark.parametrize("z1,z2,internal,alpha,ha", [
    (21, 33, False, 20, 1.0), (33, 87, True, 20, 1.0),            # the default gearbox
    (17, 40, False, 20, 1.0), (25, 25, False, 25, 1.0), (30, 90, True, 20, 1.0), (20, 70, True, 20, 1.0),
    (24, 36, False, 20, 1.1), (19, 31, False, 20, 1.0), (31, 81, True, 20, 1.0)])
def test_contact_ratio_of_the_stiffness_curve_matches_the_involute_formula(z1, z2, internal,
                                                                          alpha, ha):
    g1, g2 = _pair(z1, z2, internal, alpha * DEG, addendum=ha)
    ms = ts.mesh_stiffness(g1, g2, 16384)
    formula = contact_ratio(z1, z2, internal, M, alpha * DEG, ha)
    # read off the curve: the share of the cycle where two pairs carry the load
    k = ms.stiffness
    single = np.median(k[k < 0.5 * (k.min() + k.max())])
    two = np.mean(k > 1.5 * single) if formula < 2 else None
    assert ms.contact_ratio == pytest.approx(formula, abs=1e-12)
    assert 1 + two == pytest.approx(formula, abs=1e-3), (1 + two, formula)


@pytest.mark.parametrize("z1,z2,internal,alpha", [
    (21, 33, False, 20), (33, 87, True, 20), (17, 40, False, 20), (25, 25, False, 25),
    (30, 90, True, 20), (20, 70, True, 20), (19, 31, False, 20), (31, 81, True, 20), (40, 80, False, 20)])
def test_mean_mesh_stiffness_within_40_percent_of_iso6336(z1, z2, internal, alpha):
    g1, g2 = _pair(z1, z2, internal, alpha * DEG)
    ms = ts.mesh_stiffness(g1, g2, 512)
    iso = ts.iso6336_mesh_stiffness(z1, z2, ms.contact_ratio, internal, alpha * DEG) * 1e9 * B
    assert 0.6 < ms.mean / iso < 1.4, (ms.mean, iso)
    # the single-pair stiffness at the pitch point against ISO's c' (theoretical, C_M = 1:
    # c'_th = c' / (C_M C_B)), within the same band
    path = ts.path_of_contact(g1, g2)
    xi = g1.r_base * math.tan(g1.pressure_angle) - path.start
    k_pitch = ts.pair_stiffness(path, np.array([xi]))[0]
    c_th = ts.iso6336_single_stiffness(z1, z2, internal, alpha * DEG) / (
        0.8 * (1 - 0.02 * (20 - alpha)) * (1 + 0.5 * (1.2 - 1.25))) * 1e9 * B
    assert 0.6 < k_pitch / c_th < 1.4, (k_pitch, c_th)


def test_a_root_crack_lowers_the_stiffness_more_the_deeper_it_is():
    g1, g2 = _pair(21, 33)
    losses = []
    for d in (0.1, 0.25, 0.5, 0.75, 1.0):
        c = ts.mesh_stiffness(g1, g2, 256, crack=ts.Crack(d), crack_on=1).cracked
        assert np.all(c["stiffness"] <= c["healthy"] * (1 + 1e-12))
        losses.append(1 - c["stiffness"].mean() / c["healthy"].mean())
    assert all(b > a for a, b in zip(losses, losses[1:])), losses
    # a crack at a steeper angle cuts deeper into the section at the same depth
    steep = ts.mesh_stiffness(g1, g2, 256, crack=ts.Crack(0.5, 70 * DEG), crack_on=1).cracked
    shallow = ts.mesh_stiffness(g1, g2, 256, crack=ts.Crack(0.5, 20 * DEG), crack_on=1).cracked
    assert steep["stiffness"].mean() < shallow["stiffness"].mean()
    # the ratio is 1 outside the cracked tooth's passage
    r = ts.crack_ratio(g1, g2, ts.Crack(0.5), 1, np.array([-0.3, 1.7, 2.5]))
    np.testing.assert_array_equal(r, 1.0)


@pytest.mark.parametrize("kw,match", [
    ({"addendum": 1.9}, "interference|comes to a point"),
    ({"addendum": 2.6, "dedendum": 2.7}, "point|interference"),
    ({"fillet": 1.5}, "fillet"),
    ({"poisson_ratio": 0.6}, "poisson_ratio"),
])
def test_impossible_geometry_is_refused_with_one_line(kw, match):
    with pytest.raises(ts.GeometryError, match=match) as info:
        g1, g2 = _pair(21, 33, **kw)
        ts.mesh_stiffness(g1, g2, 64)
    assert "\n" not in str(info.value)


# --------------------------------------------------------------------------------------
# the model reads what was computed
# --------------------------------------------------------------------------------------

ROOT = __import__("pathlib").Path(__file__).resolve().parent.parent


def _run(tmp_path, faults=()):
    from epicycle.simulation import run
    from epicycle.simulation import scenario as scn
    sc = scn.load(ROOT / "scenarios" / "default.toml").with_overrides(
        mesh={"stiffness": "geometry"},
        simulation={"duration": 0.15, "run_in": 0.05, "oversample": 1})
    if faults:
        data = dict(sc.data)
        data["faults"] = list(faults)
        sc = scn.from_dict(data, sc.source)
    path = run.simulate(sc, tmp_path / "geo.h5", progress=False, save_state=True)
    _, values, tables, model, p = run.prepare(sc, "minimal")
    with h5py.File(path) as fh:
        ys = np.asarray(fh["state"])
        k_sun = np.asarray(fh["signals/mesh_stiffness_sun"])
        k_ring = np.asarray(fh["signals/mesh_stiffness_ring"])
    th = {b: ys[:, model.states.index(f"q_th_{b}")] for b in ("sun", "ring", "carrier")}
    return sc, values, tables, th, k_sun, k_ring


@pytest.mark.slow
def test_recorded_mesh_stiffness_is_the_computed_curve(tmp_path):
    from epicycle.simulation.mesh_stiffness import mesh_report
    sc, v, tables, th, k_sun, k_ring = _run(tmp_path)
    rep = mesh_report(sc)["meshes"]
    np.testing.assert_array_equal(tables[0], rep["sun-planet"]["stiffness"])
    np.testing.assert_array_equal(tables[1], rep["ring-planet"]["stiffness"])
    two_pi = 2 * math.pi
    for i in range(3):
        psi = v[f"psi_{i + 1}"]
        s_sun = v["Z_s"] * (th["sun"] - th["carrier"] - psi) / two_pi
        s_ring = v["Z_r"] * (th["carrier"] - th["ring"] + psi) / two_pi + v["gamma_rs"]
        exp_s = np.array([table_numeric(tables[0], x) for x in s_sun])
        exp_r = np.array([table_numeric(tables[1], x) for x in s_ring])
        np.testing.assert_allclose(k_sun[:, i], exp_s, rtol=1e-9)
        np.testing.assert_allclose(k_ring[:, i], exp_r, rtol=1e-9)


@pytest.mark.slow
def test_recorded_stiffness_with_a_geometric_sun_crack(tmp_path):
    start = 0.4
    sc, v, tables, th, k_sun, _ = _run(tmp_path, [{"kind": "tooth_crack", "gear": "sun",
                                                    "depth_ratio": 0.8, "start": start}])
    assert len(tables) == 3 and tables[2].size == 4096
    assert tables[2].min() < 0.95 and tables[2].max() == 1.0
    width = v["sun_tooth_crack_width"]
    assert v["sun_tooth_crack_loss"] == 0.0
    two_pi = 2 * math.pi
    seen = 0
    for i in range(3):
        psi = v[f"psi_{i + 1}"]
        s_sun = v["Z_s"] * (th["sun"] - th["carrier"] - psi) / two_pi
        u = th["sun"] - th["carrier"] + start - psi + width / 2
        exp = np.array([table_numeric(tables[0], x) * table_numeric(tables[2], y / two_pi)
                        for x, y in zip(s_sun, u)])
        np.testing.assert_allclose(k_sun[:, i], exp, rtol=1e-9)
        seen += np.sum(exp < 0.99 * np.array([table_numeric(tables[0], x) for x in s_sun]))
    assert seen > 10   # the crack's passage was recorded


@pytest.mark.parametrize("gear,start", [("sun", 0.0), ("sun", 0.37), ("ring", 0.11),
                                        ("planet", 0.0), ("planet", 0.5)])
def test_geometric_crack_passage_falls_on_the_mesh_tables_pairs(gear, start):
    """The crack's factor leaves 1 where its pair comes into contact: at a whole mesh
    position less half the engagement ramp (pairs of the mesh table engage at whole s),
    on every mesh it acts on, for any ``start``."""
    from epicycle.model import features
    from epicycle.model.features import FaultSite
    from epicycle.simulation import scenario as scn
    sc = scn.load(ROOT / "scenarios" / "default.toml").with_overrides(
        mesh={"stiffness": "geometry"})
    data = dict(sc.data)
    data["faults"] = [{"kind": "tooth_crack", "gear": gear, "depth_ratio": 0.8, "start": start}]
    sc = scn.from_dict(data, sc.source)
    kind = features.get("tooth_crack")
    site = FaultSite("tooth_crack", 1 if gear == "planet" else 0, gear)
    opts = scn.options(sc)
    v, _ = scn.to_model(sc, opts)
    vals = kind.validate({k: x for k, x in data["faults"][0].items() if k != "kind"},
                         scn.fault_context(sc.data, scn.geometry(sc.data["bearing"])))
    tables = kind.table_values(site, vals, opts, sc.data, v)
    gears = {"sun": v["Z_s"], "ring": v["Z_r"], "planet": (v["Z_r"] - v["Z_s"]) / 2}
    smooth = sc.data["mesh"].get("smoothing", 0.04)
    u = 2 * math.pi * np.arange(tables[0].size) / tables[0].size
    for (mesh_kind, _), tab in zip(kind.sides(site), tables):
        s_star = kind._pitch_position(site, mesh_kind, vals, v, {
            k: ts.Gear(int(z), M, 20 * DEG, B) for k, z in gears.items()})
        s = s_star + (np.mod(u - vals["width"] / 2 + math.pi, 2 * math.pi) - math.pi) \
            * gears[gear] / (2 * math.pi)
        below = s[tab < 1 - 1e-9]
        first = below.min()
        # the ramp starts half its width before the whole position (one table step of slack)
        step = gears[gear] / tab.size
        assert abs(first + smooth / 2 - round(first + smooth / 2)) < step + 1e-9, (mesh_kind, first)
