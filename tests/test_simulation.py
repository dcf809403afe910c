"""Simulation stage: kinematics, steady state, short runs of every fault kind, outputs,
validation before work, and failures that keep their partial results."""

import json
import math

import h5py
import numpy as np
import pytest
from conftest import ROOT

from epicycle.kinematics import fixed_axis_factors, planetary_frequencies
from epicycle.simulation import scenario as scn
from epicycle.simulation.integrate import SimulationError
from epicycle.simulation.output import read_attrs
from epicycle.simulation.run import frequencies, prepare, simulate

DEFAULT = ROOT / "scenarios" / "default.toml"


def short(sc, **sim):
    return sc.with_overrides(simulation={"run_in": 0.1, "duration": 0.1, **sim})


def test_cwru_fixed_axis_factors_to_four_digits():
    f = fixed_axis_factors(0.3126, 1.537, 9)
    # shared/data/cwru/README.md: BPFI 5.4152, BPFO 3.5848, FTF 0.39828, BSF 2.357
    assert round(f.bpfi, 4) == 5.4152
    assert round(f.bpfo, 4) == 3.5848
    assert abs(f.cage - 0.39828) < 5e-5
    assert round(f.ball_spin, 3) == 2.357


def test_planetary_frequencies_follow_eqs_29_to_34():
    f = planetary_frequencies(4.0, 87, 33, 7.938e-3, 33.5e-3, 8)
    g = 7.938 / 33.5
    f_o = 87 / 33 * 4.0
    assert f.f_o_c == pytest.approx(f_o)
    assert f.f_cg_c == pytest.approx(0.5 * (1 + g) * f_o)
    assert f.bpfi_c == pytest.approx(8 * f.f_cg_c)            # note 6: n_b f_cg^c
    assert f.bpfo_c == pytest.approx(8 * (f.f_o_c - f.f_cg_c))  # note 6
    assert f.bsf2_c == pytest.approx(33.5 / 7.938 * (1 - g * g) * f_o)
    assert f.f_mesh == pytest.approx(87 * 4.0)
    assert f.f_o == pytest.approx(abs(1 - 87 / 33) * 4.0)


@pytest.fixture(scope="module")
def healthy_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("sim") / "healthy.h5"
    sc = short(scn.load(DEFAULT))
    simulate(sc, path, progress=False, save_state=True)
    return sc, path


def test_steady_speed_ratio_and_load_sharing(healthy_run):
    sc, path = healthy_run
    g = sc.data["gearbox"]
    with h5py.File(path, "r") as fh:
        names = json.loads(fh["state"].attrs["names"])
        state = fh["state"][...]
        sun_mesh = fh["signals/mesh_force_sun"][...]
    w_in = state[:, names.index("u_th_motor")].mean()
    w_c = state[:, names.index("u_th_carrier")].mean()
    assert w_in / w_c == pytest.approx(1 + g["z_ring"] / g["z_sun"], rel=1e-3)
    share = sun_mesh.mean(axis=0)
    assert np.max(np.abs(share / share.mean() - 1)) < 0.01
    # the mean sun mesh force carries the load torque: T_s = T_load / ratio over 3 planets
    v, _ = scn.to_model(sc, scn.options(sc))
    assert share.mean() == pytest.approx(v["T_ff"] / (3 * v["rb_s"]), rel=0.01)


def test_carrier_frame_frequencies_match_the_simulated_speeds(healthy_run):
    sc, path = healthy_run
    with h5py.File(path, "r") as fh:
        names = json.loads(fh["state"].attrs["names"])
        state = fh["state"][...]
    w_c = state[:, names.index("u_th_carrier")].mean()
    w_p = state[:, names.index("u_th_planet1")].mean()
    f = frequencies(sc)
    assert f["f_c"] == pytest.approx(w_c / (2 * math.pi), rel=1e-3)
    assert f["f_o_c"] == pytest.approx(abs(w_p - w_c) / (2 * math.pi), rel=1e-3)


def test_result_file_attributes(healthy_run):
    sc, path = healthy_run
    a = read_attrs(path)
    for key in ("scenario_toml", "scenario_hash", "model_hash", "package_version", "integrator",
                "complete", "fs", "frequencies", "equilibrium"):
        assert key in a, key
    assert a["complete"] and a["scenario_hash"] == sc.content_hash
    assert a["equilibrium"]["max_abs_acceleration"] < 1e-3
    with h5py.File(path, "r") as fh:
        assert fh["signals/carrier_speed"].attrs["unit"] == "rad/s"
        assert fh["signals/bearing_contact_force"].shape[1:] == (3, 8)
        assert fh["time"].shape[0] == round(0.1 * a["fs"])


FAULTS = {
    "inner_waviness": {"amp0": 1e-6, "amp": 8e-6, "order": 14},
    "outer_waviness": {"amp0": 1e-6, "amp": 8e-6, "order": 8},
    "ball_waviness": {"amp0": 1e-6, "amp": 8e-6, "order": 20, "ball": 1},
    "inner_spall": {"depth": 10e-6, "width": 0.05, "taper": 0.5},
    "outer_spall": {"depth": 20e-6, "width": 0.05, "taper": 0.5},
    "ball_spall": {"depth": 20e-6, "width": 0.3, "taper": 0.5, "ball": 1},
}


@pytest.mark.slow
@pytest.mark.parametrize("kind", list(FAULTS))
def test_short_run_of_each_fault_kind(kind, tmp_path):
    data = {"base": "default", "scenario": {"name": kind},
            "faults": [{"kind": kind, "planet": 1, **FAULTS[kind]}]}
    sc = short(scn.from_dict(data), duration=0.05)
    path = simulate(sc, tmp_path / f"{kind}.h5", progress=False, variant="all-faults")
    with h5py.File(path, "r") as fh:
        assert fh.attrs["complete"]
        assert np.all(np.isfinite(fh["signals/carrier_speed"][...]))
        force = fh["signals/bearing_contact_force"][...]
    # recorded signals are band-limited (anti-alias FIR, simulation/recording.py): where a
    # ball leaves the load zone or meets a spall its force rings slightly below zero;
    # measured at most 0.9 % of the peak ball load (ball spall), bound 2 %
    assert force.min() >= -0.02 * force.max()


def _bad(**change):
    data = {"base": "default", "scenario": {"name": "bad"}}
    for k, v in change.items():
        sec, key = k.split("__")
        if sec == "faults":
            data["faults"] = [v]
        else:
            data.setdefault(sec, {})[key] = v
    return data


@pytest.mark.parametrize("change,match", [
    ({"gearbox__z_ring": 88}, r"gearbox.z_ring = 88: must equal z_sun \+ 2 z_planet = 87"),
    ({"simulation__fs": -1.0}, r"simulation.fs = -1.0: must be a number > 0"),
    ({"operating__load_torque": float("nan")}, r"operating.load_torque = nan: must be a finite number"),
    ({"bearing__clearance": -1e-6}, r"bearing.clearance = -1e-06: must be a number >= 0 m"),
    ({"faults__x": {"kind": "inner_waviness", "amp0": 0.0, "amp": 1e-6, "order": 7.5}},
     r"faults\[0\].order = 7.5: must be a whole number"),
    ({"faults__x": {"kind": "outer_spall", "depth": 5e-4, "width": 0.05}},
     r"faults\[0\].depth = 0.0005: is deeper than a ball can drop into"),
    ({"faults__x": {"kind": "inner_spall", "depth": 1e-6, "width": 1.0}},
     r"faults\[0\].width = 1.0: exceeds the ball spacing 0.7854 rad"),
    ({"gearbox__teeth": 3}, r"gearbox.teeth = 3: unknown key"),
    ({"simulation__integrator": "Euler"}, r"simulation.integrator = 'Euler'"),
])
def test_bad_scenarios_fail_before_any_work(change, match, monkeypatch):
    import epicycle.codegen.variants as b

    def no_build(*a, **k):
        raise AssertionError("built before validation")

    monkeypatch.setattr(b, "get_variant", no_build)
    with pytest.raises(scn.ScenarioError, match=match):
        sc = scn.from_dict(_bad(**change))
        prepare(sc)


def test_missing_value_without_base_names_the_key():
    data = scn._read(DEFAULT)
    del data["gearbox"]["module"]
    with pytest.raises(scn.ScenarioError, match="gearbox.module = None: required value missing"):
        scn.from_dict(data)


def test_default_scenario_file_matches_the_reference_module():
    from epicycle.codegen.variants import STANDARD_VARIANTS
    from epicycle.model.reference import DEFAULT_SPEC
    assert scn.options(scn.load(DEFAULT)) == STANDARD_VARIANTS["healthy"]
    data = scn._read(DEFAULT)
    for sec, body in DEFAULT_SPEC.items():
        for k, v in body.items():
            assert data[sec][k] == pytest.approx(v) if isinstance(v, float) else data[sec][k] == v, \
                (sec, k)


def _line(x, fs, f0):
    """Amplitude of the line nearest f0 (Hann window, peak within +-2 bins)."""
    w = np.hanning(len(x))
    spec = np.abs(np.fft.rfft((x - x.mean()) * w)) * 2 / w.sum()
    f = np.fft.rfftfreq(len(x), 1 / fs)
    j = int(np.argmin(np.abs(f - f0)))
    return spec[j - 2:j + 3].max()


def test_housing_cancels_the_in_phase_mesh_forces(tmp_path):
    """Housing acceleration, default model (flexible housing).

    With Z_s/N and Z_r/N integers the three equally spaced planets mesh in phase, so
    their mesh forces at the mesh frequency point 120 deg apart and sum to zero on the
    housing (Parker & Lin 2004): the housing sees at f_mesh far less than one planet's
    mesh force alone would give it, although each mesh force has a strong f_mesh line.
    """
    sc = short(scn.load(DEFAULT), duration=0.2)
    assert sc.data["model"]["housing"] is True
    path = simulate(sc, tmp_path / "housing.h5", progress=False)
    f_mesh = frequencies(sc)["f_mesh"]
    m_h = sc.data["gearbox"]["housing_mass"]
    with h5py.File(path, "r") as fh:
        fs = fh.attrs["fs"]
        ax = fh["signals/housing_acceleration_x"][...]
        ay = fh["signals/housing_acceleration_y"][...]
        assert fh["signals/housing_acceleration_x"].attrs["unit"] == "m/s^2"
        mesh = fh["signals/mesh_force_sun"][...]
    assert np.all(np.isfinite(ax)) and np.std(ax) > 0
    one_planet = _line(mesh[:, 0], fs, f_mesh) / m_h     # m/s^2 if it acted alone
    assert one_planet > 0.01                    # measured: 0.026 m/s^2
    for a in (ax, ay):                          # measured: 1e-4 .. 2.3e-4 m/s^2
        assert _line(a, fs, f_mesh) < 0.02 * one_planet


class _Exploding:
    """A compiled model whose rhs turns non-finite after t_bad (to test failure handling)."""

    def __init__(self, model, t_bad):
        self._m, self.t_bad = model, t_bad

    def __getattr__(self, name):
        return getattr(self._m, name)

    def rhs(self, t, y, p):
        out = self._m.rhs(t, y, p)
        if t > self.t_bad:
            out[:] = np.nan
        return out


def test_failure_keeps_what_was_recorded(tmp_path, monkeypatch):
    import epicycle.codegen.variants as b
    real = b.get_variant
    monkeypatch.setattr(b, "get_variant", lambda *a, **k: _Exploding(real(*a, **k), 0.13))
    # the Python-level rhs wrapper only reaches scipy's solvers (the compiled loop calls
    # the C function; its failure path is tested in test_integrators.py)
    sc = short(scn.load(DEFAULT), chunk=0.01, integrator="odeint")
    target = tmp_path / "fail.h5"
    target.write_bytes(b"a complete result of an earlier run")
    with pytest.raises(SimulationError, match=r"t = 0.1[23]") as err:
        simulate(sc, target, progress=False, force=True)
    assert "recorded up to there" in str(err.value)
    # the partial result goes beside the target, which is left as it was
    assert target.read_bytes() == b"a complete result of an earlier run"
    path = tmp_path / "fail.partial.h5"
    assert str(path) in str(err.value)
    a = read_attrs(path)
    assert a["complete"] is False or a["complete"] == np.False_
    assert 0.1 <= a["t_reached"] < 0.14
    with h5py.File(path, "r") as fh:
        n = fh["time"].shape[0]
    assert 0 < n < round(0.1 * a["fs"])


def test_fixed_sensor_and_measurement_noise(tmp_path):
    """A [[sensors]] entry is recorded in m/s^2; noise goes to the recorded signals only
    (the dynamics, hence the noise-free part, are the same), at the stated SNR and
    reproducibly from the seed."""
    base = short(scn.load(DEFAULT), duration=0.2)
    sensors = [{"name": "top", "angle": 1.5707963, "width": 3.14159}]
    clean = base.with_overrides(sensors=sensors)
    noisy = base.with_overrides(sensors=sensors, simulation={"noise_snr_db": 0.0, "seed": 5})
    again = base.with_overrides(sensors=sensors, simulation={"noise_snr_db": 0.0, "seed": 5})
    paths = {}
    for tag, sc in (("clean", clean), ("noisy", noisy), ("again", again)):
        paths[tag] = simulate(sc, tmp_path / f"{tag}.h5", progress=False)
    with h5py.File(paths["clean"], "r") as a, h5py.File(paths["noisy"], "r") as b, \
            h5py.File(paths["again"], "r") as c:
        assert a["signals/sensor_top"].attrs["unit"] == "m/s^2"
        for name in ("sensor_top", "carrier_speed"):
            x, y, z = a["signals"][name][...], b["signals"][name][...], c["signals"][name][...]
            np.testing.assert_array_equal(y, z)                   # the seed reproduces it
            noise = y - x
            # 0 dB: noise variance = signal variance; 4000 samples give it to ~5 %
            assert np.var(noise) == pytest.approx(np.var(x), rel=0.1)
            assert abs(np.corrcoef(noise, x)[0, 1]) < 0.1           # white, independent
        assert b.attrs["noise_snr_db"] == 0.0 and b.attrs["seed"] == 5


@pytest.mark.parametrize("sensor, match", [
    ({"angle": 1.0}, "sensors\\[0\\].name = None"),
    ({"name": "a b", "angle": 1.0}, "must be an identifier"),
    ({"name": "s", "angle": 1.0, "width": 7.0}, "width = 7.0: must be in"),
    ({"name": "s", "angle": 1.0, "mass": 0.0}, r"mass = 0.0: must be in \[0.001, 100000\] kg"),
    ({"name": "s", "angle": 1.0, "gain": 2.0}, "unknown key"),
])
def test_bad_sensors_are_refused_by_name(sensor, match):
    data = {"base": "default", "scenario": {"name": "bad"}, "sensors": [sensor]}
    with pytest.raises(scn.ScenarioError, match=match):
        scn.from_dict(data)


def test_ctrl_c_keeps_the_target_and_writes_the_partial_beside_it(tmp_path, monkeypatch):
    """Ctrl-C during the run: status 130, one line, the existing result untouched, what was
    recorded in run.partial.h5 (marked incomplete)."""
    import contextlib
    import io

    import epicycle.simulation.run as run
    from epicycle.cli import main
    real = run.integrate

    def interrupted(model, p, y0, *, t_start, t_end, t_record, sink, **kw):
        n = len(t_record) // 3   # a third of the record, then the user presses Ctrl-C
        real(model, p, y0, t_start=t_start, t_end=float(t_record[n]), t_record=t_record[:n + 1],
             sink=sink, **kw)
        raise KeyboardInterrupt

    monkeypatch.setattr(run, "integrate", interrupted)
    scen = tmp_path / "s.toml"
    scen.write_text('base = "default"\n[simulation]\nduration = 0.2\nrun_in = 0.05\n')
    target = tmp_path / "run.h5"
    target.write_bytes(b"an earlier complete result")
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = main(["simulate", str(scen), "-o", str(target), "--force", "--quiet"])
    assert rc == 130
    assert len(err.getvalue().strip().splitlines()) == 1, err.getvalue()
    assert target.read_bytes() == b"an earlier complete result"
    part = tmp_path / "run.partial.h5"
    a = read_attrs(part)
    assert not a["complete"] and "interrupted" in a["message"]
    with h5py.File(part, "r") as fh:
        assert 0 < fh["time"].shape[0] < round(0.2 * a["fs"])


def test_model_kinds_narrow_the_all_faults_variant():
    """``[model] kinds`` with ``variant = "all-faults"`` compiles in those kinds only; a
    kind that is not registered, or a fault of a kind left out, is refused by name."""
    from epicycle.model import features
    base = {"base": "default", "model": {"variant": "all-faults",
                                         "kinds": ["outer_spall", "tooth_crack"]}}
    sc = scn.from_dict({**base, "faults": [{"kind": "outer_spall", "planet": 1,
                                            "depth": 1e-5, "width": 0.05}]})
    assert scn.options(sc).faults == features.all_sites((1,), ["outer_spall", "tooth_crack"])
    with pytest.raises(scn.ScenarioError, match=r"model.kinds = 'outer_spal'.*did you mean"):
        scn.from_dict({"base": "default", "model": {"variant": "all-faults",
                                                    "kinds": ["outer_spal"]}})
    with pytest.raises(scn.ScenarioError, match=r"faults\[0\].kind = 'inner_spall': must be "
                       "among model.kinds"):
        scn.from_dict({**base, "faults": [{"kind": "inner_spall", "planet": 1,
                                           "depth": 1e-5, "width": 0.05}]})


def test_one_simulate_derives_the_geometry_and_the_frequencies_once(tmp_path, monkeypatch):
    """A scenario is resolved once: loading it derives the bearing geometry and the
    frequencies (its checks need them); simulating it reads them from the
    :class:`~epicycle.simulation.scenario.Scenario`, and the scenario is frozen."""
    import dataclasses
    import functools

    counts = {"geometry": 0, "frequencies": 0, "validate": 0}

    def counted(mod, name, label):
        f = getattr(mod, name)

        @functools.wraps(f)
        def g(*a, **k):
            counts[label] += 1
            return f(*a, **k)
        monkeypatch.setattr(mod, name, g)
    counted(scn, "bearing_geometry", "geometry")
    counted(scn, "planetary_frequencies", "frequencies")
    counted(scn, "validate", "validate")
    sc = short(scn.load(DEFAULT), duration=0.02, run_in=0.01)
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.geometry = None
    before = dict(counts)
    simulate(sc, tmp_path / "once.h5", progress=False)
    assert counts == before, (before, counts)
    assert sc.frequencies["f_mesh"] > 0 and sc.geometry.n_balls == 8
