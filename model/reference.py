"""Reference configurations shared by tests, docs, benchmarks and the default scenario.

* :func:`lin_parker` - the example system of Lin & Parker (1999), J. Vib. Acoust. 121,
  Table 1 (values quoted in ``shared/notes/paper-notes.md``).
* :func:`default_values` - the paper-like default gearbox: a single-stage planetary with
  3 planets on 6204 ball bearings (8 balls), sized so the outer race turns at about
  70 rad/s relative to the carrier (paper sec. 5).  Every value states its source or
  reasoning in :data:`DEFAULT_SOURCES`.

All values SI.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from epicycle.kinematics import carrier_speed_for_outer_race, gear_speeds

from .hertz import CATALOGUE, BallBearingGeometry, ball_stiffness
from .planetary import ModelOptions, equal_spacing

# --------------------------------------------------------------------------------------
# Lin & Parker (1999) example
# --------------------------------------------------------------------------------------

LIN_PARKER_FREQUENCIES_N3 = {
    "rotational": [0.0, 1475.7, 1930.3, 2658.3, 7462.8, 11775.3],
    "translational": [743.2, 1102.4, 1896.0, 2276.4, 6986.3, 9647.9],
}
"""Natural frequencies (Hz) of the Lin & Parker example for N = 3 (their Table 2)."""


def lin_parker_options(planets: int = 3) -> ModelOptions:
    """Linear planet support, constant mesh stiffness, Omega = 0, no drivetrain ends."""
    return ModelOptions(planets=planets, support="linear", omega="nominal", mesh="constant",
                        motor=False, load=False)


def lin_parker(planets: int = 3) -> dict:
    """Parameter values of the Lin & Parker example (SI).

    Masses sun/ring/carrier/planet 0.40/2.35/5.43/0.66 kg; I/r^2 0.39/3.00/6.29/0.61 kg
    with r the base radius (carrier: the radius of the planet centres, taken as half
    the quoted "base diameter" 176.8 mm); base diameters 77.4/275.0/176.8/100.3 mm;
    k_sp = k_rp = 5e8 N/m; all bearings 1e8 N/m; ring torsional 1e9 N/m (on u = r
    theta, so k_rt = 1e9 r_r^2 N m/rad); sun and carrier torsional 0; pressure angle
    24.6 deg; Omega = 0; no damping.
    """
    rb_s, rb_r, r_c, rb_p = 77.4e-3 / 2, 275.0e-3 / 2, 176.8e-3 / 2, 100.3e-3 / 2
    v = {
        "m_s": 0.40, "m_r": 2.35, "m_c": 5.43, "m_p": 0.66,
        "I_s": 0.39 * rb_s ** 2, "I_r": 3.00 * rb_r ** 2, "I_c": 6.29 * r_c ** 2,
        "I_p": 0.61 * rb_p ** 2,
        "rb_s": rb_s, "rb_r": rb_r, "rb_p": rb_p, "r_c": r_c,
        "alpha_s": math.radians(24.6), "alpha_r": math.radians(24.6),
        "k_sp": 5e8, "k_rp": 5e8, "c_sp": 0.0, "c_rp": 0.0,
        "k_s": 1e8, "k_r": 1e8, "k_c": 1e8, "k_pin": 1e8,
        "c_s": 0.0, "c_r": 0.0, "c_c": 0.0, "c_pin": 0.0,
        "k_rt": 1e9 * rb_r ** 2, "c_rt": 0.0, "k_st": 0.0, "c_st": 0.0,
        "k_ct": 0.0, "c_ct": 0.0,
        # tooth numbers only set the mesh phase (no effect with constant stiffness)
        "Z_s": 1.0, "Z_r": 1.0, "gamma_rs": 0.0, "Omega0": 0.0,
    }
    v.update(equal_spacing(planets))
    return v


# --------------------------------------------------------------------------------------
# The default gearbox
# --------------------------------------------------------------------------------------

STEEL = 7850.0  # kg/m^3

DEFAULT_SOURCES = {
    "Z_s, Z_r": "GEAR: assembly condition (Z_s + Z_r)/N integer, Z_r = Z_s + 2 Z_p",
    "rb_*, r_c": "standard involute geometry: r = m Z / 2, r_b = r cos(20 deg), r_c = r_s + r_p",
    "m_*, I_*": "steel discs/annuli of 20 mm face (rho = 7850 kg/m^3); carrier two 10 mm plates",
    "k_sp, k_rp tables": "ISO 6336 single-pair stiffness c' ~ 14 N/(mm um) x 20 mm face; "
                         "double-pair zones from the contact ratio (mesh_stiffness_table)",
    "c_sp, c_rp": "5 % of critical on the mesh's equivalent mass (Kahraman & Singh range 1-10 %)",
    "k_s, k_r, k_c": "1e8 N/m rolling-bearing supports (Lin & Parker's example value)",
    "k_rt": "ring bolted to the housing: 1e9 N/m on r_r theta_r (Lin & Parker)",
    "k_ball": "6204 geometry, Hamrock-Brewe contacts in series (eqs. 17-19 corrected)",
    "k_pin, k_bore": "press fits of inner race on pin and outer race in bore: 2e9 N/m",
    "m_spr, k_spr, c_spr": "Sawalhi & Randall (2008)-type sprung mass tuned to 6 kHz, 5 % damping",
    "clearance": "c of eq. 11 is the free radial travel from the centred position: 5 um, so "
                 "the radial internal clearance is 2c = 10 um (6204 normal group CN: 5-20 um)",
    "omega_ref": "motor speed that turns the outer race at 70 rad/s relative to the carrier",
    "T_load": "120 N m on the carrier: 0.59 kN radial load per planet bearing (T/(N r_c) = "
              "592.6 N from the meshes plus 32 N centrifugal at right angles; C_0 = 6.55 kN)",
    "I_m, I_load, k_in, k_out": "a 4 kW motor, a flexible coupling and a brake drum",
    "k_reg, c_reg": "speed loop of ~5 Hz bandwidth, damping ratio 0.7, on the reflected inertia",
}


def contact_ratio(z1, z2, internal, module, alpha, addendum=1.0):
    """Transverse contact ratio of a standard spur pair (no profile shift) whose addendum
    is ``addendum`` modules (the involute formula)."""
    r1, r2 = module * z1 / 2, module * z2 / 2
    rb1, rb2 = r1 * math.cos(alpha), r2 * math.cos(alpha)
    ra1 = r1 + addendum * module
    pb = math.pi * module * math.cos(alpha)
    if internal:  # z2 is the internal (ring) gear, addendum inwards
        ra2 = r2 - addendum * module
        a = r2 - r1
        return (math.sqrt(ra1 ** 2 - rb1 ** 2) - math.sqrt(ra2 ** 2 - rb2 ** 2)
                + a * math.sin(alpha)) / pb
    ra2 = r2 + addendum * module
    a = r1 + r2
    return (math.sqrt(ra1 ** 2 - rb1 ** 2) + math.sqrt(ra2 ** 2 - rb2 ** 2)
            - a * math.sin(alpha)) / pb


def mesh_stiffness_table(size, k_single, contact, smooth=0.04):
    """Mesh stiffness over one mesh cycle: the contact-ratio square wave, smoothed.

    Over a mesh cycle of unit length two tooth pairs are in contact for a fraction
    ``contact - 1`` and one pair for ``2 - contact``; each pair contributes
    ``k_single``.  The edges are smoothed by raised-cosine ramps of width ``smooth``
    (cycles), which keeps the Jacobian bounded.

    Returns
    -------
    ndarray, shape (size,)
        N/m at ``s = i / size``.
    """
    if not 1.0 < contact < 2.0:
        raise ValueError(f"contact ratio {contact!r} must lie in (1, 2) for this model")
    if not 0 < smooth < min(contact - 1, 2 - contact):
        raise ValueError(f"smooth = {smooth!r} must be > 0 and smaller than both contact zones")
    s = np.arange(size) / size
    double = contact - 1.0

    def ramp(x):  # 0 -> 1 over [-smooth/2, smooth/2]
        z = np.clip(x / smooth + 0.5, 0.0, 1.0)
        return 0.5 - 0.5 * np.cos(np.pi * z)

    # double contact on [0, double), rising edge at s = 0 (= 1), falling at s = double
    d = ramp(s) - ramp(s - double) + ramp(s - 1.0)
    return k_single * (1.0 + d)


GEOMETRY_DEFAULTS = {"addendum_coefficient": 1.0, "dedendum_coefficient": 1.25,
                     "fillet_radius_coefficient": 0.38, "youngs_modulus": 2.06e11,
                     "poisson_ratio": 0.3, "sun_bore_radius": None}
"""``[gearbox]`` keys of the tooth geometry (``[mesh] stiffness = "geometry"``): ISO 53
basic rack profile A (addendum 1 m, dedendum 1.25 m, root fillet 0.38 m), steel (ISO
6336-1's E = 206 GPa, nu = 0.3) and the sun's bore, m (``None``: :data:`SUN_BORE_FRACTION`
of the sun's pitch radius)."""
SUN_BORE_FRACTION = 0.4
"""The sun's bore radius over its pitch radius when not given: 10.5 mm for the default
26.25 mm sun (a 21 mm input shaft), and inside the root circle of any sun of 8 or more
teeth with the standard dedendum."""


def mesh_gears(spec: dict, planet_bore: float) -> dict:
    """The :class:`~epicycle.model.tooth_stiffness.Gear` records of a gearbox spec (sun,
    planet, ring); ``planet_bore`` (m) is the planet's bore, the bearing's outer-race seat."""
    from .tooth_stiffness import Gear
    g = {**GEOMETRY_DEFAULTS, **spec["gearbox"]}
    common = dict(module=g["module"], pressure_angle=g["pressure_angle"],
                  face_width=g["face_width"], addendum=g["addendum_coefficient"],
                  dedendum=g["dedendum_coefficient"], fillet=g["fillet_radius_coefficient"],
                  youngs_modulus=g["youngs_modulus"], poisson_ratio=g["poisson_ratio"])
    bore = g["sun_bore_radius"] if g["sun_bore_radius"] is not None \
        else SUN_BORE_FRACTION * g["module"] * g["z_sun"] / 2
    return {"sun": Gear(g["z_sun"], bore_radius=bore, **common),
            "planet": Gear(g["z_planet"], bore_radius=planet_bore, **common),
            "ring": Gear(g["z_ring"], internal=True, **common)}


def planet_bore_radius(spec: dict) -> float:
    """Radius of the planet's bore, m: the bearing's outer race (pitch radius plus half a
    ball) plus a ~2.2 mm race wall, at most 0.9 of the planet's pitch radius."""
    geo = bearing_geometry(spec["bearing"])
    r_p = spec["gearbox"]["module"] * spec["gearbox"]["z_planet"] / 2
    return min(0.5 * (geo.d_pitch + geo.d_ball) + 2.2e-3, 0.9 * r_p)


@functools.lru_cache(maxsize=32)
def _geometry_curves(sun, planet, ring, size, smoothing):
    from .tooth_stiffness import mesh_stiffness
    return (mesh_stiffness(sun, planet, size, "sun-planet", smoothing=smoothing),
            mesh_stiffness(planet, ring, size, "ring-planet", smoothing=smoothing))


def geometry_mesh_stiffness(spec: dict, size: int = 256):
    """Potential-energy mesh stiffness of the sun-planet and ring-planet meshes of a spec
    (:mod:`epicycle.model.tooth_stiffness`), ``(sun_planet, ring_planet)``
    :class:`~epicycle.model.tooth_stiffness.MeshStiffness``, each pair's engagement ramped
    over ``[mesh] smoothing`` cycles as the square wave's; computed once per geometry and
    table size in a process (about 0.2 s)."""
    gears = mesh_gears(spec, planet_bore_radius(spec))
    smooth = float(spec.get("mesh", {}).get("smoothing", 0.04))
    return _geometry_curves(gears["sun"], gears["planet"], gears["ring"], int(size), smooth)


DEFAULT_SPEC = {
    "gearbox": {"z_sun": 21, "z_planet": 33, "z_ring": 87, "module": 2.5e-3,
                "pressure_angle": math.radians(20.0), "face_width": 0.02, "density": STEEL,
                "mesh_damping_ratio": 0.05, "support_stiffness": 1e8,
                "support_damping_ratio": 0.02, "ring_torsional_stiffness": 1e9 * (2.5e-3 * 87 / 2) ** 2,
                "housing_mass": 25.0, "housing_stiffness": 5e7, "housing_damping_ratio": 0.05},
    "mesh": {"stiffness": "square-wave", "single_pair_stiffness": 14e9 * 0.02, "smoothing": 0.04,
             "sun_ring_phase": 0.0},
    "bearing": {"catalogue": "6204", "clearance": 5e-6, "conformity": 0.52, "m_inner": 0.04,
                "m_outer": 0.05, "m_sprung": 0.05, "sprung_frequency": 6000.0,
                "sprung_damping_ratio": 0.05, "k_pin": 2e9, "k_bore": 2e9, "cage0": 0.0},
    "operating": {"outer_race_speed": 70.0, "load_torque": 120.0, "motor_inertia": 0.012,
                  "load_inertia": 0.25, "input_shaft_stiffness": 2e4,
                  "output_shaft_stiffness": 8e4, "speed_loop_bandwidth": 5.0},
}
"""The default gearbox (sources in :data:`DEFAULT_SOURCES`); ``scenarios/default.toml`` is
its TOML form (a test keeps the two equal)."""


def bearing_geometry(b: dict) -> BallBearingGeometry:
    """Geometry from a bearing spec: a catalogue name or d_ball, d_pitch, n_balls."""
    if "catalogue" in b:
        if b["catalogue"] not in CATALOGUE:
            raise ValueError(f"bearing catalogue {b['catalogue']!r} unknown "
                             f"(known: {sorted(CATALOGUE)})")
        g = CATALOGUE[b["catalogue"]]
    else:
        g = BallBearingGeometry(d_ball=float(b["d_ball"]), d_pitch=float(b["d_pitch"]),
                                n_balls=int(b["n_balls"]))
    if "conformity" in b:
        g = BallBearingGeometry(g.d_ball, g.d_pitch, g.n_balls, b["conformity"], b["conformity"])
    return g


def gearbox_values(spec: dict, planets: int = 3, table_size: int = 256, mesh_model="table",
                   omega="state"):
    """SI parameter values and mesh tables of a gearbox described by ``spec``.

    ``spec`` has the sections ``gearbox``, ``mesh``, ``bearing``, ``operating`` of a
    scenario file (see ``scenarios/default.toml`` for every key, its unit and source).
    Masses and inertias follow from steel discs and annuli of the face width; damping
    from damping ratios on the equivalent masses; the motor's speed set-point from the
    outer race's speed relative to the carrier.

    Returns
    -------
    values : dict
    tables : list of ndarray
        ``[k_sp_table, k_rp_table]`` (N/m) unless the mesh stiffness is constant.
    """
    g, b, op, m = spec["gearbox"], spec["bearing"], spec["operating"], spec["mesh"]
    zs, zp, zr = g["z_sun"], g["z_planet"], g["z_ring"]
    mod, alpha, face = g["module"], g["pressure_angle"], g["face_width"]
    rho = g.get("density", STEEL)
    r_s, r_p, r_r = mod * zs / 2, mod * zp / 2, mod * zr / 2
    r_c = r_s + r_p
    geo = bearing_geometry(b)
    bore_r = planet_bore_radius(spec)
    v = {}
    v["m_s"] = math.pi * r_s ** 2 * face * rho
    v["I_s"] = 0.5 * v["m_s"] * r_s ** 2
    v["m_p"] = math.pi * (r_p ** 2 - bore_r ** 2) * face * rho
    v["I_p"] = 0.5 * v["m_p"] * (r_p ** 2 + bore_r ** 2)
    r_out = r_r + 16e-3
    v["m_r"] = math.pi * (r_out ** 2 - r_r ** 2) * face * rho
    v["I_r"] = 0.5 * v["m_r"] * (r_out ** 2 + r_r ** 2)
    r_car = r_c + 25e-3
    v["m_c"] = g.get("carrier_mass", math.pi * r_car ** 2 * 20e-3 * rho)
    v["I_c"] = g.get("carrier_inertia", 0.5 * v["m_c"] * r_car ** 2)
    v.update(rb_s=r_s * math.cos(alpha), rb_p=r_p * math.cos(alpha), rb_r=r_r * math.cos(alpha),
             r_c=r_c, alpha_s=alpha, alpha_r=alpha, Z_s=float(zs), Z_r=float(zr),
             gamma_rs=m.get("sun_ring_phase", 0.0))
    k_sup = g.get("support_stiffness", 1e8)
    zeta = g.get("support_damping_ratio", 0.02)
    v.update(k_s=k_sup, k_r=k_sup, k_c=k_sup,
             k_rt=g.get("ring_torsional_stiffness", 1e9 * r_r ** 2))
    # optional housing body (ModelOptions.housing): a 25 kg cast housing on isolators of
    # 5e7 N/m (225 Hz), 5 % damping
    v["m_h"] = g.get("housing_mass", 25.0)
    v["k_h"] = g.get("housing_stiffness", 5e7)
    v["c_h"] = 2 * g.get("housing_damping_ratio", 0.05) * math.sqrt(v["k_h"] * v["m_h"])
    v["k_pin"], v["k_bore"] = b.get("k_pin", 2e9), b.get("k_bore", 2e9)
    v["m_in"], v["m_out"] = b.get("m_inner", 0.04), b.get("m_outer", 0.05)
    v["m_spr"] = b.get("m_sprung", 0.05)
    v["k_ball"] = ball_stiffness(geo)
    v["clearance"] = b["clearance"]
    v.update(D_b=geo.d_ball, D_p=geo.d_pitch, alpha_b=geo.contact_angle, cage0=b.get("cage0", 0.0))
    v["k_spr"] = v["m_spr"] * (2 * math.pi * b.get("sprung_frequency", 6000.0)) ** 2
    v["c_spr"] = 2 * b.get("sprung_damping_ratio", 0.05) * math.sqrt(v["k_spr"] * v["m_spr"])
    k_single = m.get("single_pair_stiffness", 14e9 * face)
    ha = g.get("addendum_coefficient", 1.0)
    eps_sp = contact_ratio(zs, zp, False, mod, alpha, ha)
    eps_rp = contact_ratio(zp, zr, True, mod, alpha, ha)
    tables = []
    if m["stiffness"] == "geometry":
        tables = [c.stiffness.copy() for c in geometry_mesh_stiffness(spec, table_size)]
    elif m["stiffness"] == "square-wave":
        smooth = m.get("smoothing", 0.04)
        tables = [mesh_stiffness_table(table_size, k_single, eps_sp, smooth),
                  mesh_stiffness_table(table_size, k_single, eps_rp, smooth)]
    elif m["stiffness"] == "table":
        for key in ("sun_planet", "ring_planet"):
            raw = np.asarray(m[key], dtype=float)
            s_raw = np.arange(raw.size) / raw.size
            s_new = np.arange(table_size) / table_size  # periodic linear resampling
            tables.append(np.interp(s_new, s_raw, raw, period=1.0))
    k_sp_mean = float(np.mean(tables[0])) if tables else k_single * eps_sp
    k_rp_mean = float(np.mean(tables[1])) if tables else k_single * eps_rp
    if mesh_model == "constant" or m["stiffness"] == "constant":
        v["k_sp"], v["k_rp"] = k_sp_mean, k_rp_mean
        tables = []
    zm = g.get("mesh_damping_ratio", 0.05)
    m_eq_sp = 1 / (v["rb_s"] ** 2 / v["I_s"] + v["rb_p"] ** 2 / v["I_p"])
    m_eq_rp = 1 / (1 / v["m_r"] + v["rb_p"] ** 2 / v["I_p"])
    v["c_sp"] = 2 * zm * math.sqrt(k_sp_mean * m_eq_sp)
    v["c_rp"] = 2 * zm * math.sqrt(k_rp_mean * m_eq_rp)
    v["c_s"] = 2 * zeta * math.sqrt(k_sup * v["m_s"])
    v["c_r"] = 2 * zeta * math.sqrt(k_sup * v["m_r"])
    v["c_c"] = 2 * zeta * math.sqrt(k_sup * v["m_c"])
    v["c_rt"] = 2 * zeta * math.sqrt(v["k_rt"] * v["I_r"])
    v["c_pin"] = 2 * zeta * math.sqrt(v["k_pin"] * v["m_in"])
    v["c_bore"] = 2 * zeta * math.sqrt(v["k_bore"] * v["m_out"])
    ratio = gear_speeds(1.0, zs, zp, zr).sun     # sun (motor) per carrier speed, 1 + Z_r/Z_s
    omega_c = carrier_speed_for_outer_race(op["outer_race_speed"], zp, zr)
    v["omega_ref"] = ratio * omega_c
    v["T_load"] = op["load_torque"]
    v["c_load"] = 0.0
    v["T_ff"] = v["T_load"] / ratio
    v["I_m"] = op.get("motor_inertia", 0.012)
    v["I_load"] = op.get("load_inertia", 0.25)
    v["k_in"] = op.get("input_shaft_stiffness", 2e4)
    v["c_in"] = 2 * 0.05 * math.sqrt(v["k_in"] * v["I_m"])
    v["k_out"] = op.get("output_shaft_stiffness", 8e4)
    v["c_out"] = 2 * 0.05 * math.sqrt(v["k_out"] * v["I_load"])
    j_refl = v["I_m"] + v["I_s"] + (v["I_load"] + v["I_c"]) / ratio ** 2
    wn = 2 * math.pi * op.get("speed_loop_bandwidth", 5.0)
    v["k_reg"] = j_refl * wn ** 2
    v["c_reg"] = 2 * 0.7 * math.sqrt(v["k_reg"] * j_refl)
    v.update(equal_spacing(planets))
    if omega == "nominal":
        v["Omega0"] = omega_c
    return v, tables


def default_values(planets: int = 3) -> dict:
    """Parameter values of the default gearbox (SI), see :data:`DEFAULT_SOURCES`.

    Also holds the constant mesh stiffnesses ``k_sp``, ``k_rp`` (means of the tables) for
    ``mesh = "constant"`` variants; callers keep the keys their model declares.
    """
    v, tables = gearbox_values(DEFAULT_SPEC, planets)
    v["k_sp"], v["k_rp"] = float(np.mean(tables[0])), float(np.mean(tables[1]))
    return v


def default_tables(size: int = 256) -> list:
    """Mesh stiffness tables of the default gearbox, ``[k_sp_table, k_rp_table]``, N/m."""
    return gearbox_values(DEFAULT_SPEC, 3, size)[1]
