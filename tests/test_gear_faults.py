"""Gear tooth cracks (model/gear_faults.py) from TOML, against kinematics and the model.

Two checks per gear, on the default gearbox (scenarios/<gear>_tooth_crack.toml, 30 %
stiffness loss over one tooth's mesh period):

* the carrier-IAS difference from the healthy run (same compiled variant, same run) puts
  most of its power (>= 0.8) on the harmonics of the cracked gear's tooth-meeting
  frequency from ``epicycle.kinematics`` (sun ``N (f_s - f_c)``, planet ``f_p - f_c``,
  ring ``N f_c``), where a random line would land with a chance of < 0.25 (the
  family's coverage of the spectrum, stated per gear), and much less on the other
  gears' families; its five strongest lines below the catalogue's ``fmax`` are lines of
  the crack's own family in the scenario's catalogue (``epicycle lines``);
* in point-sampled records (``oversample = 1``) the recorded mesh stiffness of every
  affected mesh is exactly ``(1 - loss)`` times the crack-free stiffness at the same
  states inside the window the tooth angles of the docstring predict (computed here
  from the recorded rotations with numpy), and exactly the crack-free stiffness
  outside it; the unaffected meshes never change.
"""

import math

import h5py
import numpy as np
import pytest
from scipy.signal import get_window

from epicycle.dsp.peaks import harmonic_share
from epicycle.kinematics import gear_fault_frequencies
from epicycle.simulation import run
from epicycle.simulation import scenario as scn

ROOT = __import__("pathlib").Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.slow
SHORT = {"duration": 1.0, "run_in": 0.3}


def _ias(path):
    with h5py.File(path) as fh:
        return np.asarray(fh["signals/carrier_speed"]), float(fh.attrs["fs"])


@pytest.fixture(scope="module")
def healthy(tmp_path_factory):
    out = tmp_path_factory.mktemp("gear") / "healthy.h5"
    sc = scn.load(ROOT / "scenarios" / "default.toml").with_overrides(simulation=SHORT)
    return run.simulate(sc, out, variant="all-faults", progress=False)


@pytest.mark.parametrize("gear", ["sun", "planet", "ring"])
def test_crack_power_sits_on_its_gears_tooth_frequency(gear, healthy, tmp_path):
    sc = scn.load(ROOT / "scenarios" / f"{gear}_tooth_crack.toml").with_overrides(
        simulation=SHORT)
    path = run.simulate(sc, tmp_path / "crack.h5", variant="all-faults", progress=False)
    c, fs = _ias(path)
    h, _ = _ias(healthy)
    d = c - h
    assert np.std(d) > 1e-3 * np.std(h)   # the crack does something
    freqs = gear_fault_frequencies(run.frequencies(sc), planets=3)
    own = freqs[f"{gear}_tooth_c"]
    frac, cover = harmonic_share(d, fs, own)
    assert cover < 0.25, (gear, cover)
    assert frac >= 0.8, (gear, own, frac)
    for other in {"sun", "planet", "ring"} - {gear}:
        f_o, cov_o = harmonic_share(d, fs, freqs[f"{other}_tooth_c"])
        assert f_o < 0.5 * frac, (gear, other, f_o)
    # the catalogue (epicycle lines) places the crack's strongest lines in its own family
    from epicycle.lines import scenario_catalogue
    cat = scenario_catalogue(sc)
    spec = np.abs(np.fft.rfft((d - d.mean()) * get_window("hann", len(d))))
    f = np.fft.rfftfreq(len(d), 1 / fs)
    peaks = [i for i in range(2, len(spec) - 1) if spec[i] > spec[i - 1]
             and spec[i] >= spec[i + 1] and f[i] < cat.bounds.fmax]
    for i in sorted(peaks, key=lambda i: -spec[i])[:5]:
        ln = cat.explain(f[i], 1.5 * (f[1] - f[0]))
        assert ln is not None and ln.family == f"{gear}_tooth_crack", (gear, f[i], ln)
    if gear == "sun":   # the number: f_s - f_c = 17.507 Hz in the default gearbox
        assert freqs["sun_tooth_c"] / 3 == pytest.approx(17.507, abs=1e-3)
        frac1, cover1 = harmonic_share(d, fs, freqs["sun_tooth_c"] / 3)
        assert frac1 >= 0.8 and cover1 < 0.25, (frac1, cover1)


def _tooth_angles(gear, th, psi, start, width):
    """Carrier-frame tooth angle past the window opening, per mesh (model/gear_faults.py
    docstring), from the recorded rotations."""
    c = th["carrier"]
    if gear == "sun":
        return {f"sp{i + 1}": th["sun"] - c + start - psi[i] + width / 2 for i in range(3)}
    if gear == "ring":
        return {f"rp{i + 1}": psi[i] - (th["ring"] - c + start) + width / 2 for i in range(3)}
    rel = th["planet1"] - c + start
    return {"rp1": psi[0] - rel + width / 2, "sp1": psi[0] + math.pi - rel + width / 2}


@pytest.mark.parametrize("gear", ["sun", "planet", "ring"])
def test_recorded_mesh_stiffness_drops_by_exactly_the_loss_inside_the_window(gear, tmp_path):
    loss, start = 0.3, 0.4
    sc = scn.load(ROOT / "scenarios" / f"{gear}_tooth_crack.toml")
    sc = sc.with_overrides(simulation={"duration": 0.3, "run_in": 0.05, "oversample": 1})
    data = dict(sc.data)
    data["faults"] = [dict(sc.data["faults"][0], start=start)]
    sc = scn.from_dict(data, sc.source)
    path = run.simulate(sc, tmp_path / "crack.h5", variant="all-faults", progress=False,
                        save_state=True)
    _, values, tables, model, p = run.prepare(sc, "all-faults")
    with h5py.File(path) as fh:
        t = np.asarray(fh["time"]) + sc.data["simulation"]["run_in"]
        ys = np.asarray(fh["state"])
        k_sun = np.asarray(fh["signals/mesh_stiffness_sun"])
        k_ring = np.asarray(fh["signals/mesh_stiffness_ring"])
    names = model.states
    th = {b: ys[:, names.index(f"q_th_{b}")] for b in ("sun", "ring", "carrier", "planet1")}
    psi = [values[f"psi_{i}"] for i in (1, 2, 3)]
    pre = "p1_tooth_crack" if gear == "planet" else f"{gear}_tooth_crack"
    width = values[f"{pre}_width"]
    z = sc.data["gearbox"][f"z_{gear}"]
    assert width == pytest.approx(2 * math.pi / z)   # the default: one tooth's mesh period
    p0 = p.copy()
    p0[model.param_names.index(f"{pre}_loss")] = 0.0
    out0 = model.outputs_many(t, ys, p0)
    angles = _tooth_angles(gear, th, psi, start, width)
    for kind, rec in (("sp", k_sun), ("rp", k_ring)):
        for i in range(3):
            mesh = f"{kind}{i + 1}"
            k0 = out0[:, model.output_index(f"k_{mesh}")]
            ratio = rec[:, i] / k0
            if mesh not in angles:
                np.testing.assert_array_equal(rec[:, i], k0)
                continue
            u = np.mod(angles[mesh], 2 * math.pi)
            clear = (np.abs(u) > 1e-9) & (np.abs(u - width) > 1e-9)
            inside = (u < width) & clear
            outside = (u > width) & clear
            assert inside.sum() > 10 and outside.sum() > 10 * inside.sum() / 3
            np.testing.assert_allclose(ratio[inside], 1 - loss, rtol=1e-12)
            np.testing.assert_allclose(ratio[outside], 1.0, rtol=1e-12)
