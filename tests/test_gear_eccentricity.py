"""An eccentric gear (model/gear_eccentricity.py): the mesh term protocol's additive shape.

Tiers: the derived deflection of each mesh against the projection written by hand (and
the stiffness untouched: the term is not a factor); the protocol refuses a term of
neither shape; the registry's checks; the catalogue's family from the kind; in
simulations, the IAS difference from healthy linear in a small eccentricity.
"""

import h5py
import numpy as np
import pytest
import sympy as sp

from epicycle.model import ModelOptions, build
from epicycle.model.component import ModelError
from epicycle.model.features import FaultSite

ROOT = __import__("pathlib").Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("gear,planet", [("sun", 0), ("ring", 0), ("planet", 1)])
def test_deflection_gains_the_projected_offset(gear, planet):
    """Each engaged mesh's deflection is the healthy one plus the offset projected on its
    line of action, written here by hand; the other meshes are unchanged."""
    site = FaultSite("gear_eccentricity", planet, gear)
    healthy = build(ModelOptions(planets=3))
    ecc = build(ModelOptions(planets=3, faults=(site,)))
    pre = f"p{planet}_gear_eccentricity" if gear == "planet" else f"{gear}_gear_eccentricity"
    e, ph = sp.Symbol(f"{pre}_ecc"), sp.Symbol(f"{pre}_phase")
    seen = 0
    for m0, m1 in zip(healthy.handles.meshes, ecc.handles.meshes):
        diff = sp.simplify(m1.deflections(ecc.frame)[0].delta
                           - m0.deflections(healthy.frame)[0].delta)
        engaged = (gear == "sun" and m1.kind == "sun") or (gear == "ring" and m1.kind == "ring") \
            or (gear == "planet" and m1.planet is ecc.handles.planets[0])
        if not engaged:
            assert diff == 0, (m1.name, diff)
            continue
        seen += 1
        body = m1.planet if gear == "planet" else m1.central
        sign = -1 if gear == "planet" else 1
        phi = (sp.pi / 2 - m1.alpha + m1.psi) if m1.kind == "sun" else \
            (sp.pi / 2 + m1.alpha + m1.psi)
        expected = sign * e * sp.cos(body.th - ecc.frame.angle + ph - phi)
        assert sp.simplify(diff - expected) == 0, (m1.name, diff)
        # the stiffness is untouched: the term is not a factor
        assert sp.simplify(m1.stiffness() - m0.stiffness()) == 0
    assert seen == {"sun": 3, "ring": 3, "planet": 2}[gear]


def test_a_mesh_term_of_neither_shape_is_refused():
    m = build(ModelOptions(planets=1)).handles.meshes[0]

    class Odd:
        name, kind, params = "odd", "odd", {}
    with pytest.raises(ModelError, match="neither factor"):
        m.add_fault(Odd())


@pytest.mark.parametrize("table,key", [
    ({"gear": "sun", "eccentricity": 0.0}, "eccentricity"),
    ({"gear": "sun", "eccentricity": 1e-3}, "eccentricity"),        # 0.4 of the module
    ({"gear": "sun", "planet": 2, "eccentricity": 1e-6}, "planet"),
    ({"gear": "moon", "eccentricity": 1e-6}, "gear"),
])
def test_bad_values_are_refused_by_key(table, key):
    from epicycle.simulation import scenario as scn
    data = {"base": "default", "scenario": {"name": "e"},
            "faults": [{"kind": "gear_eccentricity", **table}]}
    with pytest.raises(scn.ScenarioError, match=f"faults\\[0\\].{key}"):
        scn.from_dict(data)


def test_the_catalogue_names_the_family_from_the_kind():
    from epicycle.lines import scenario_catalogue
    from epicycle.simulation import scenario as scn
    sc = scn.load(ROOT / "scenarios" / "default.toml")
    data = dict(sc.data)
    data["faults"] = [{"kind": "gear_eccentricity", "gear": "planet", "planet": 1,
                       "eccentricity": 5e-6}]
    cat = scenario_catalogue(scn.from_dict(data, sc.source))
    assert "planet_eccentricity" in cat.families
    assert "eccentric planet" in cat.families["planet_eccentricity"].description
    assert "f_o^c" in cat.families["planet_eccentricity"].description


@pytest.mark.slow
def test_eccentric_sun_in_simulation(tmp_path):
    """The response to an offset below the mesh's static deflection (about 1 um here) is
    linear in it: doubling 0.5 um doubles the IAS difference from healthy (measured
    2.08x; above 1 um the bearing contacts make it grow faster: 2.3x from 1 to 2 um)."""
    from epicycle.simulation import run
    from epicycle.simulation import scenario as scn
    base = scn.load(ROOT / "scenarios" / "default.toml").with_overrides(
        simulation={"duration": 1.0, "run_in": 0.3, "oversample": 1})

    def sim(faults, name):
        data = dict(base.data)
        data["faults"] = faults
        sc = scn.from_dict(data, base.source)
        path = run.simulate(sc, tmp_path / f"{name}.h5", variant="all-faults", progress=False)
        with h5py.File(path) as fh:
            return (np.asarray(fh["signals/carrier_speed"]),
                    np.asarray(fh["signals/mesh_stiffness_sun"]))

    h, k_h = sim([], "healthy")
    x1, k_1 = sim([{"kind": "gear_eccentricity", "gear": "sun", "eccentricity": 0.5e-6}], "e1")
    x2, _ = sim([{"kind": "gear_eccentricity", "gear": "sun", "eccentricity": 1e-6}], "e2")
    assert np.std(x1 - h) > 1e-4 * np.std(h)
    assert np.std(x2 - h) / np.std(x1 - h) == pytest.approx(2.0, rel=0.1)
    assert k_1.shape == k_h.shape and np.all(np.isfinite(k_1))
