"""The line catalogue (epicycle/lines.py).

Tiers: formulas and bookkeeping; the selection rules against the model's own equations
(the quasi-static force of one planet bearing computed from the symbolic approach terms
of ``BallBearing.approach``, whatever the catalogue's derivation says); aliases of a
point-sampled record; the command line."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp
from conftest import ROOT
from scipy.signal import resample_poly

from epicycle.kinematics import planetary_frequencies
from epicycle.lines import Bounds, aliases, catalogue, fault_signatures, formula
from epicycle.model import ModelOptions, build
from epicycle.model.symbols import Spall

FREQS = planetary_frequencies(70.0 * 33 / 87 / (2 * math.pi), 87, 33, 7.938e-3, 33.5e-3, 8)


def test_formulas_read_as_written():
    assert formula((("bpfo_c", 2), ("f_o_c", -1))) == "2 BPFO^c - 1 f_o^c"
    assert formula((("f_mesh", 1), ("bpfi_c", -5))) == "1 f_mesh - 5 BPFI^c"
    cat = catalogue(FREQS, 8, fault_signatures([{"kind": "outer_spall"}], 8))
    ln = cat.explain(FREQS.bpfo_c * 2 - FREQS.f_o_c, 1e-6)
    assert ln.formula == "2 BPFO^c - 1 f_o^c" and ln.family == "outer_spall" and ln.tier == "primary"
    # a mixing product written in the shortest basis: f_mesh - 5 BPFO^c, not -40 f_o^c + ...
    ln = cat.explain(FREQS.f_mesh - 5 * FREQS.bpfo_c, 1e-6)
    assert "BPFO^c" in ln.formula and "40" not in ln.formula


def test_inner_race_faults_add_no_position():
    """A defect fixed in the carrier frame shares the healthy compliance lines."""
    healthy = catalogue(FREQS, 8)
    for kind in ("inner_spall", "inner_waviness"):
        cat = catalogue(FREQS, 8, fault_signatures([{"kind": kind, "order": 14, "amp0": 1e-6}], 8))
        fam = cat.family(kind)
        assert fam and all(abs(ln.frequency / FREQS.bpfi_c - round(ln.frequency / FREQS.bpfi_c))
                           < 1e-9 for ln in fam)
        assert {round(x.frequency, 6) for x in cat.lines} == {round(x.frequency, 6)
                                                              for x in healthy.lines}


def test_odd_ball_waviness_leaves_only_the_size_term():
    odd = catalogue(FREQS, 8, fault_signatures([{"kind": "ball_waviness", "order": 7,
                                                 "amp0": 1e-6, "ball": 1}], 8))
    fam = odd.family("ball_waviness")
    assert fam and all(dict(ln.terms).keys() == {"f_cg_c"} for ln in fam)
    even = catalogue(FREQS, 8, fault_signatures([{"kind": "ball_waviness", "order": 20,
                                                  "amp0": 0.0, "ball": 1}], 8))
    assert any(dict(ln.terms).get("f_b_c") == 20 for ln in even.family("ball_waviness"))


def test_fixed_frame_shifts_by_the_carrier_rotation():
    car = catalogue(FREQS, 8, bounds=Bounds(fmax=200))
    fix = catalogue(FREQS, 8, frame="fixed", bounds=Bounds(fmax=200))
    b = FREQS.bpfi_c
    assert car.explain(b + FREQS.f_c, 1e-6) is None
    assert fix.explain(b + FREQS.f_c, 1e-6).formula == "1 BPFI^c + 1 f_c"


def test_aliases_of_a_point_sampled_record():
    """73.5 Hz of the old study: the 27th mesh harmonic folded at fs = 10 kHz."""
    fold = dict((round(v, 3), t) for v, t in aliases(FREQS, 10000.0, fmax=400))
    assert fold[round(abs(27 * FREQS.f_mesh - 1e4), 3)] == "|27 f_mesh - 1 fs|"
    assert round(abs(28 * FREQS.f_mesh - 1e4), 3) in fold       # 294.1 Hz
    assert all(v <= 400 for v in fold)


def test_bad_bounds_and_frequencies_are_refused():
    with pytest.raises(ValueError, match="fmax"):
        catalogue(FREQS, 8, bounds=Bounds(fmax=-1))
    with pytest.raises(ValueError, match="mesh_order"):
        catalogue(FREQS, 8, bounds=Bounds(mesh_order=-2))
    with pytest.raises(ValueError, match="frame"):
        catalogue(FREQS, 8, frame="rotating")
    bad = FREQS.as_dict()
    bad["f_mesh"] = float("nan")
    with pytest.raises(ValueError, match="f_mesh"):
        catalogue(bad, 8)


# ---- the selection rules against the model's equations --------------------------------

FAULTS = {
    "inner_waviness": {"amp0": 1e-6, "amp": 2e-6, "order": 14},
    "outer_waviness": {"amp0": 1e-6, "amp": 2e-6, "order": 20},
    "ball_waviness": {"amp0": 1e-6, "amp": 2e-6, "order": 20, "ball": 1},
    "inner_spall": {"depth": 4e-6, "width": 0.05, "start": 4.6874, "taper": 0.5},
    "outer_spall": {"depth": 4e-6, "width": 0.05, "start": 0.0, "taper": 0.5},
    "ball_spall": {"depth": 4e-6, "width": 0.3, "start": 0.0, "taper": 0.5, "ball": 1},
}


def _bearing_force(kind, params, t, f_rel):
    """Force of the planet-1 bearing on its outer race along the load, from the model's
    own approach terms: the inner race held at a static offset e (the simulated
    equilibrium, 16.5 um towards -y), the outer race turning at f_rel relative to the
    carrier, every angle from ``BallBearing`` itself."""
    system = build(ModelOptions(planets=1, faults=((kind, 1),)))
    b = system.handles.bearings[0]
    s = sp.Symbol("s")                      # outer race angle relative to the carrier
    e, phi_l = 16.5e-6, -math.pi / 2
    rep = {b.inner.x: e * math.cos(phi_l), b.inner.y: e * math.sin(phi_l),
           b.outer.x: 0, b.outer.y: 0, b.planet.th: s, b.carrier.th: 0}
    values = {"clearance": 5e-6, "D_b": 7.938e-3, "D_p": 33.5e-3, "alpha_b": 0.0, "cage0": 0.0}
    pre = f"p1_{kind}_"
    for k, v in params.items():
        if k != "ball":
            values[pre + k] = v
    values[pre + "phase1"] = 0.0
    for j in range(1, 9):
        values[pre + f"mask{j}"] = 1.0 if j == params.get("ball", 0) else 0.0
    syms = {p.symbol: values[n] for n, p in system.parameters().items() if n in values}
    angle = 2 * np.pi * f_rel * t
    force = np.zeros_like(t)
    spall = np.vectorize(Spall.numeric, otypes=[float])
    for j in range(8):
        delta = b.approach(j).xreplace(rep).xreplace(syms)
        phi = b.ball_angle(j).xreplace(rep).xreplace(syms)
        fd = sp.lambdify(s, delta, modules=[{"Spall": spall}, "numpy"])
        fp = sp.lambdify(s, phi, "numpy")
        d = np.broadcast_to(fd(angle), t.shape)
        q = np.where(d > 0, np.abs(d) ** 1.5, 0.0)
        # Hertz law (eq. 10); the force component along the load direction
        force += q * np.cos(np.broadcast_to(fp(angle), t.shape) - phi_l)
    return force


@pytest.mark.parametrize("kind", list(FAULTS))
def test_selection_rules_hold_for_the_models_own_approach_terms(kind):
    """Every line of the quasi-static bearing force (within 40 dB of the strongest) lies
    on the fault's catalogue lattice; the catalogue covers little of the band at this
    resolution, so this can fail; and a wrong family's lattice does not explain them."""
    # a spall passes a ball in ~1 ms: the force is computed at 16x the analysis rate and
    # decimated with an anti-alias FIR, or its harmonics above 1 kHz would fold
    fs, duration, q = 2000.0, 40.0, 16
    t = np.arange(int(fs * q * duration)) / (fs * q)
    x = resample_poly(_bearing_force(kind, FAULTS[kind], t, FREQS.f_o_c), 1, q)
    w = np.blackman(x.size)
    a = np.abs(np.fft.rfft((x - x.mean()) * w)) * 2 / w.sum()
    f = np.fft.rfftfreq(x.size, 1 / fs)
    band = (f > 1.0) & (f < 800.0)   # below the transition band of the decimation filter
    from scipy.signal import find_peaks
    idx, _ = find_peaks(a)
    idx = idx[band[idx] & (a[idx] > a[band].max() * 1e-2)]
    df = f[1]
    bounds = Bounds(fmax=900.0, sidebands=3, mesh_order=0, mixing_sidebands=12)
    fault = {"kind": kind, **FAULTS[kind]}
    cat = catalogue(FREQS, 8, fault_signatures([fault], 8), bounds=bounds)
    unexplained = [round(f[i], 2) for i in idx if cat.explain(f[i], 2 * df) is None]
    assert len(idx) >= 3 and not unexplained, (kind, unexplained)
    assert cat.coverage(1.0, 800.0, df, tol_bins=2) < 0.35
    wrong = {"outer_waviness": "inner_waviness", "outer_spall": "inner_spall",
             "ball_waviness": "inner_waviness", "ball_spall": "outer_spall"}.get(kind)
    if wrong:
        other = catalogue(FREQS, 8, fault_signatures([{**fault, "kind": wrong}], 8),
                          bounds=bounds)
        missed = [f[i] for i in idx if other.explain(f[i], 2 * df) is None]
        assert missed, f"the {wrong} lattice explains every {kind} line: the test is blind"


# ---- command line ------------------------------------------------------------------------

def test_lines_command_json(tmp_path):
    sc = tmp_path / "o.toml"
    sc.write_text('base = "default"\n[scenario]\nname = "o"\n[[faults]]\nkind = "outer_spall"\n'
                  'planet = 1\ndepth = 10e-6\nwidth = 0.05\n')
    out = subprocess.run([sys.executable, "-m", "epicycle.cli", "lines", str(sc), "--fmax", "100",
                          "--json", "--alias-fs", "10000"], capture_output=True, text=True,
                         cwd=ROOT, check=True)
    d = json.loads(out.stdout)
    assert {"mesh", "compliance", "outer_spall"} <= set(d["families"])
    hz = [ln["frequency_hz"] for ln in d["lines"]]
    assert all(0 < v <= 100 for v in hz) and any(abs(v - FREQS.bpfo_c) < 1e-6 for v in hz)
    assert any(a["formula"] == "|27 f_mesh - 1 fs|" for a in d["aliases"])
    bad = subprocess.run([sys.executable, "-m", "epicycle.cli", "lines", str(sc), "--fmax",
                          "-5"], capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and "fmax" in bad.stderr and "Traceback" not in bad.stderr
