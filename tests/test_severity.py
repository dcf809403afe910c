"""Severity (``epicycle diagnose --severity``, :mod:`epicycle.severity`).

Tiers: the line-power statistics against their closed form on synthetic lines in noise
(mean and spread over realisations); the inversion against a curve whose answer is
built in; end to end, a spall of known depth between the calibration's grid values
simulated and sized, the healthy record sized 0 at the same lines, the calibration
read from its cache the second time; bad arguments refused in one line.
"""

import math

import numpy as np
import pytest
from conftest import ROOT

from epicycle import severity as sev
from epicycle.dsp.envelope import amplitude_spectrum


def _lines_in_noise(rng, amps, freqs, sigma, fs=2000.0, n=8000):
    t = np.arange(n) / fs
    x = sum(a * np.cos(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
            for a, f in zip(amps, freqs))
    return x + rng.normal(0.0, sigma, n)


def test_line_power_is_unbiased_in_noise_and_its_spread_is_predicted(rng):
    fs = 2000.0
    freqs = [52.3, 131.1, 247.77, 400.0]   # on and off the bins (0.25 Hz)
    amps = [0.05, 0.03, 0.04, 0.02]
    f, a, _ = amplitude_spectrum(_lines_in_noise(rng, amps, freqs, 0.0), fs=fs, window="hann")
    clean, _, n = sev.line_power(f, a, freqs)
    assert n == 4
    powers, sigmas = [], []
    for _ in range(400):
        f, a, _ = amplitude_spectrum(_lines_in_noise(rng, amps, freqs, 1.0), fs=fs,
                                     window="hann")
        p, v, _ = sev.line_power(f, a, freqs)
        powers.append(p)
        sigmas.append(math.sqrt(v))
    powers = np.array(powers)
    # noise 1.0 against lines of 0.02-0.05 (noise power 0.2-1.3 of the lines' per line):
    # the mean within 3 standard errors of the noise-free lines' power
    assert abs(powers.mean() - clean) < 3 * powers.std() / math.sqrt(powers.size)
    assert 0.75 < np.median(sigmas) / powers.std() < 1.35
    # a line set placed off the lines reads noise only: zero on average
    off = [v + 7.3 for v in freqs]
    p_off = [sev.line_power(*amplitude_spectrum(_lines_in_noise(rng, amps, freqs, 1.0), fs=fs,
                                                window="hann")[:2], off)[0]
             for _ in range(200)]
    assert abs(np.mean(p_off)) < 3 * np.std(p_off) / math.sqrt(len(p_off))
    # the median's finite-sample factor: ln 2 in the limit, the order statistics' mean
    assert sev.expected_median(10 ** 5) == pytest.approx(math.log(2), rel=1e-4)
    m = rng.exponential(size=(20000, 46))
    assert np.median(m, axis=1).mean() == pytest.approx(sev.expected_median(46), rel=0.005)


def test_invert_recovers_a_power_law_and_says_where_the_curve_ends():
    sizes = [0.0, 2.5e-6, 5e-6, 7.5e-6, 1e-5, 1.25e-5]
    powers = [1e-3] + [3.0 * (s / 1e-6) ** 3.4 for s in sizes[1:]]
    for s in (3e-6, 6.2e-6, 1.1e-5):
        assert sev.invert(3.0 * (s / 1e-6) ** 3.4, sizes, powers) == pytest.approx(s, rel=1e-3)
    assert sev.invert(0.0, sizes, powers) == 0.0
    assert sev.invert(2 * powers[-1], sizes, powers) is None
    # between the healthy point and the first size: linear in the root of the power
    mid = (math.sqrt(powers[0]) + math.sqrt(powers[1])) / 2
    assert sev.invert(mid ** 2, sizes, powers) == pytest.approx(1.25e-6, rel=1e-3)
    assert sev._rising([1.0, 2.0, 3.0, 2.5, 4.0]) == 2
    assert sev._rising([1.0, 1.0]) == 0
    # a noise-corrected power can be negative at the smallest sizes (measured: the
    # severity experiment stopped on it in curve_error's read-back): the log-log part
    # starts at the first positive point, linear in the root of the power below it
    low = [-2e-3, -1e-3] + powers[2:]
    assert sev.invert(powers[3], sizes, low) == pytest.approx(sizes[3], rel=1e-3)
    assert 2.5e-6 < sev.invert(0.25 * powers[2], sizes, low) < 5e-6
    assert 0.0 <= sev.invert(-1.5e-3, sizes, low) <= 2.5e-6   # no power: not told apart
    assert sev.curve_error(sizes, low) is not None
    assert sev.curve_error([0.0, 1e-6, 2e-6, 3e-6], [-1.0, -0.5, -0.2, 1.0]) is not None


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    from epicycle.simulation import scenario as scn
    from epicycle.study.runner import run_study
    from epicycle.study.scenarios import LOOP_OPERATING, LOOP_SENSOR, study_model
    out = tmp_path_factory.mktemp("severity")

    def sc(name, faults):
        return scn.from_dict({"base": "default", "scenario": {"name": name},
                              "model": study_model(), "operating": dict(LOOP_OPERATING),
                              "simulation": {"run_in": 0.3, "duration": 2.0, "fs": 20000.0},
                              "sensors": [dict(LOOP_SENSOR)], "faults": faults}, name)
    healthy = sc("healthy", [])
    spall = sc("spall", [{"kind": "outer_spall", "planet": 1, "depth": 7e-6, "width": 0.05,
                          "taper": 0.5}])
    crack = sc("crack", [{"kind": "tooth_crack", "gear": "planet", "planet": 1,
                          "stiffness_loss": 0.3}])
    manifest = run_study([({"id": "healthy", "group": "h"}, healthy),
                          ({"id": "spall", "group": "f"}, spall),
                          ({"id": "crack", "group": "f"}, crack)], out, workers=2,
                         progress=False)
    assert all(v["status"] == "complete" for v in manifest.values()), manifest
    gearbox = out / "gearbox.toml"
    gearbox.write_text(healthy.to_toml())
    return out, gearbox, healthy


@pytest.fixture(scope="module")
def cal_dir(tmp_path_factory):
    """One calibration cache for the module's tests (the healthy run is shared)."""
    return tmp_path_factory.mktemp("calibration")


@pytest.mark.slow
def test_a_spall_between_the_grid_values_is_sized_and_the_healthy_record_is_zero(
        records, cal_dir, monkeypatch):
    from epicycle.diagnose import default_steps, diagnose
    from epicycle.lines import diagnosis_families
    from epicycle.simulation.output import read_signal
    out, gearbox, healthy = records
    tmp_path = cal_dir / "spall"
    monkeypatch.setattr(sev, "calibration_dir", lambda: tmp_path / "cal")
    r = diagnose(out / "spall.h5", channel="carrier_speed", gearbox=gearbox,
                 reference=out / "healthy.h5", severity=True, progress=False)
    row = next(e for e in r["ranking"] if e["present"])
    assert row["kind"] == "outer_spall"
    s = row["severity"]
    assert s["key"] == "depth" and s["unit"] == "m"
    # the record is noise-free: what is left is the curve's interpolation
    assert s["estimate"] == pytest.approx(7e-6, rel=0.03)
    lo, hi = s["interval_95"]
    assert lo <= s["estimate"] <= hi
    assert s["assumes"]["width"] == 0.05 and s["assumes"]["carrier_rpm"] == pytest.approx(
        r["carrier_rpm"])
    assert [c["value"] for c in s["curve"]][:2] == [0.0, 2.5e-6]
    powers = [c["line_power"] for c in s["curve"]]
    assert powers == sorted(powers)   # the spall's lines grow with its depth
    cached = sorted((tmp_path / "cal").glob("*.h5"))
    assert len(cached) == len(s["curve"])
    # the second time the runs come from the cache: no simulation
    import epicycle.simulation.run as run

    def no_simulation(*a, **k):
        raise AssertionError("simulated again")
    monkeypatch.setattr(run, "simulate", no_simulation)
    again = diagnose(out / "spall.h5", channel="carrier_speed", gearbox=gearbox,
                     reference=out / "healthy.h5", severity=True, progress=False)
    assert next(e for e in again["ranking"] if e["present"])["severity"]["estimate"] == \
        s["estimate"]
    # the control: the healthy record at the family's own lines is sized 0
    fam = next(f for f in diagnosis_families(healthy.frequencies, 3, healthy.geometry.n_balls)
               if f.name == "outer_spall")
    _, h = read_signal(out / "healthy.h5", "carrier_speed")
    e = sev.from_record(h, fs=20000.0, sc=healthy, family=fam,
                        lines_hz=[v for v in fam.lines_hz if v < 1000], steps=default_steps(True),
                        reference=h, progress=False)
    assert e["estimate"] == 0.0 and e["interval_95"][0] == 0.0


@pytest.mark.slow
def test_a_fault_the_matched_stage_finds_is_sized_by_its_template_scale(
        records, cal_dir, monkeypatch):
    """A 7 um outer spall (between the grid's 5 and 7.5 um, the template at 10 um) on the
    carrier IAS of a 2 s record at 0 dB SNR, claimed by the model-matched stage: its
    change over the reference relative to the template's, on the calibration runs' same
    scale, sizes it with an interval that holds 7 um and not the template's 10 um; the
    healthy record under other noise reads an interval from 0; each calibration run's
    scale is 0 healthy, 1 at the template's size, growing with depth."""
    from epicycle import diagnose as dg
    from epicycle.dsp.bands import FaultAssessment
    from epicycle.lines import diagnosis_families
    from epicycle.simulation.output import read_signal
    out, _, healthy = records
    monkeypatch.setattr(sev, "calibration_dir", lambda: cal_dir / "spall" / "cal")
    fam = next(f for f in diagnosis_families(healthy.frequencies, 3, healthy.geometry.n_balls)
               if f.name == "outer_spall")
    _, x = read_signal(out / "spall.h5", "carrier_speed")
    _, h = read_signal(out / "healthy.h5", "carrier_speed")
    x, h = x - x.mean(), h - h.mean()
    sigma = math.sqrt(np.mean(h ** 2))
    g = np.random.default_rng(3)
    rec, ref, h2 = (v + g.normal(0.0, sigma, v.size) for v in (x, h, h))

    def size(signal):
        a = FaultAssessment("outer_spall", 0.0, 0.0, True, True, "", spectrum="matched",
                            detail={"kind": "outer_spall"})
        raw = (amplitude_spectrum(signal, fs=20000.0)[1], amplitude_spectrum(ref, fs=20000.0)[1])
        return dg._matched_severity(a, fam, raw, healthy, healthy.frequencies["f_c"],
                                    20000.0, signal.size, "carrier_speed", False)
    s = size(rec)
    assert s["feature"] == "template_scale" and s["kind"] == "outer_spall"
    curve = {c["value"]: c["template_scale"] for c in s["curve"]}
    assert curve[0.0] == 0.0 and curve[1e-05] == pytest.approx(1.0, abs=1e-9)
    assert list(curve.values()) == sorted(curve.values())
    lo, hi = s["interval_95"]
    assert lo <= 7e-6 <= hi < 1e-05 and s["estimate"] == pytest.approx(7e-6, rel=0.15)
    assert s["template_scale"] > 4.0 * s["template_scale_sigma"]
    quiet = size(h2)
    assert quiet["interval_95"][0] == 0.0 and (quiet["estimate"] or 0.0) < 2.5e-6


class _Done:
    def __init__(self, rc, stderr):
        self.returncode, self.stderr = rc, stderr


def _cli(*args):
    import io
    from contextlib import redirect_stderr, redirect_stdout

    from epicycle.cli import main
    err = io.StringIO()
    with redirect_stderr(err), redirect_stdout(io.StringIO()):
        try:
            rc = main(list(args))
        except SystemExit as exc:
            rc = exc.code
    return _Done(rc, err.getvalue())


def test_severity_needs_a_gearbox_and_a_known_channel(tmp_path, rng):
    x = tmp_path / "x.npy"
    np.save(x, rng.normal(size=20000))
    p = _cli("diagnose", str(x), "--fs", "20000", "--rpm", "1800", "--bearing", "6205",
             "--severity")
    assert p.returncode == 2 and "--severity needs --gearbox" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr
    p = _cli("diagnose", str(x), "--fs", "20000", "--rpm", "1800", "--bearing", "6205",
             "--calibration-channel", "carrier_speed")
    assert p.returncode == 2 and "only with --severity" in p.stderr
    p = _cli("diagnose", str(x), "--fs", "20000", "--gearbox",
             str(ROOT / "scenarios" / "default.toml"), "--severity", "--calibration-channel",
             "sensor_nowhere")
    assert p.returncode == 2 and "'sensor_nowhere'" in p.stderr and "records" in p.stderr
    assert "Traceback" not in p.stderr


def test_the_matched_power_test_is_standard_normal_without_the_fault(rng):
    """The statistic of :func:`epicycle.dsp.linepower.matched_power_test` on complex
    Gaussian spectra with healthy lines: mean 0 and a spread of at most 1 without the
    fault (300 draws); with it, near its predicted deflection; a template of other bins
    (the wrong fault) reads the fault as nothing."""
    from epicycle.dsp.linepower import NOISE_CORRELATION, matched_power_test
    n = 4000
    healthy = np.zeros(n)
    healthy[100::300] = 50.0
    change = np.zeros(n)
    change[50::37] = 0.3
    wrong = np.roll(change, 13)

    def power(lines):
        z = (rng.normal(size=n) + 1j * rng.normal(size=n)) / math.sqrt(2.0)
        return np.abs(np.sqrt(lines) + z) ** 2

    for one_sided in (True, False):
        null = np.array([matched_power_test(power(healthy), power(healthy), change, healthy,
                                            one_sided=one_sided)[0] for _ in range(300)])
        assert abs(null.mean()) < 0.2 and null.std() < 1.0     # standard error 0.05
        faulty = [matched_power_test(power(healthy + change), power(healthy), change, healthy,
                                     one_sided=one_sided)[0] for _ in range(100)]
        # the deflection sqrt(sum c^2 / v / NOISE_CORRELATION), v = 2 s^2 + 4 H s (s = 1),
        # one-sided v = s^2 where the reference is noise alone (every bin of the change)
        v = np.where(healthy > 0, 2 + 4 * healthy, 1.0 if one_sided else 2.0)
        expected = math.sqrt(np.sum(change ** 2 / v) / NOISE_CORRELATION)
        assert np.median(faulty) == pytest.approx(expected, rel=0.2)
        other = [matched_power_test(power(healthy + change), power(healthy), wrong, healthy,
                                    one_sided=one_sided)[0] for _ in range(100)]
        assert abs(np.mean(other)) < 0.3


def test_the_level_ratio_tells_a_reference_at_another_load(rng):
    """:func:`epicycle.dsp.linepower.level_ratio` on complex Gaussian spectra with
    healthy lines: the record's and its reference's lines of one machine read 1 with the
    log's spread as stated or less (|log| / sd above 3 in under 1 % of 200 draws); the same lines
    1.3 times stronger read 1.3 beyond its spread.  Bad shapes and counts are refused
    naming the rule."""
    from epicycle.dsp.linepower import level_ratio, pair_noise
    n = 4000
    healthy = np.zeros(n)
    healthy[200::350] = np.linspace(400.0, 40.0, healthy[200::350].size)

    def power(lines):
        z = (rng.normal(size=n) + 1j * rng.normal(size=n)) / math.sqrt(2.0)
        return np.abs(np.sqrt(lines) + z) ** 2

    zs = []
    for _ in range(200):
        p, r = power(healthy), power(healthy)
        ratio, sd = level_ratio(p, r, healthy, pair_noise(p, r))
        zs.append(math.log(ratio) / sd)
    # independent bins here, where the stated sd counts a Hann window's neighbours
    # (NOISE_CORRELATION): the spread 1 / sqrt(1.5) = 0.82 expected
    assert np.mean(np.abs(zs) > 3.0) < 0.01 and 0.65 < np.std(zs) < 1.0
    assert abs(np.mean(zs)) < 0.2
    p, r = power(1.3 * healthy), power(healthy)
    noise = pair_noise(p, r)
    ratio, sd = level_ratio(p, r, healthy, noise)
    assert ratio == pytest.approx(1.3, rel=0.05) and math.log(ratio) > 3 * sd
    p = power(healthy)
    with pytest.raises(ValueError, match="one length"):
        level_ratio(p[:-1], r, healthy, noise)
    with pytest.raises(ValueError, match="count"):
        level_ratio(p, r, healthy, noise, count=0)


def test_the_level_ratio_at_the_mesh_lines_moves_with_load_not_with_one_line(rng):
    """:func:`epicycle.dsp.linepower.level_ratio_at` at a machine's mesh lines
    (:func:`epicycle.kinematics.mesh_lines_hz`) on complex Gaussian spectra: the same
    lines read 1 within their spread; every line 1.3 times stronger (a load) reads 1.3
    far beyond it; one strong line changed 4 times (a fault's line on a mesh harmonic)
    moves the ratio but its scatter keeps it within 3 spreads; candidates outside the
    spectrum are none; bad shapes are refused naming the rule."""
    from epicycle.dsp.linepower import level_ratio_at, pair_noise
    from epicycle.kinematics import mesh_lines_hz
    fs, n = 2000.0, 8001          # 0.125 Hz bins
    df = fs / 2 / (n - 1)
    hz = mesh_lines_hz(97.0, 3.0, fs / 2)
    assert hz[0] == 97.0 - 9.0 and 97.0 * 10 + 9.0 in hz and max(hz) < fs / 2
    assert len([v for v in hz if abs(v - 2 * 97.0) <= 9.0]) == 7
    bins = [int(round(v / df)) for v in hz]
    lines = np.zeros(n)
    lines[bins] = np.linspace(900.0, 60.0, len(bins))

    def power(scale=1.0, extra=None):
        z = (rng.normal(size=n) + 1j * rng.normal(size=n)) / math.sqrt(2.0)
        p = lines * scale
        if extra is not None:
            p = p.copy()
            p[extra[0]] *= extra[1]
        return np.abs(np.sqrt(p) + z) ** 2

    devs = []
    for _ in range(100):
        p, r = power(), power()
        ratio, sd, used = level_ratio_at(p, r, pair_noise(p, r), bins)
        assert len(used) == 8 and set(used) <= set(bins)
        devs.append(abs(math.log(ratio)) / sd)
    assert np.mean(np.array(devs) > 3.0) < 0.02
    p, r = power(1.3), power()
    ratio, sd, _ = level_ratio_at(p, r, pair_noise(p, r), bins)
    assert ratio == pytest.approx(1.3, rel=0.03) and math.log(ratio) > 5 * sd
    p, r = power(extra=(bins[0], 4.0)), power()
    ratio, sd, used = level_ratio_at(p, r, pair_noise(p, r), bins)
    assert used[0] == bins[0] and ratio > 1.2 and abs(math.log(ratio)) / sd < 3.0
    assert level_ratio_at(p, r, pair_noise(p, r), [n + 5, 1]) == (1.0, math.inf, [])
    with pytest.raises(ValueError, match="one length"):
        level_ratio_at(p[:-1], r, pair_noise(p, r), bins)
    with pytest.raises(ValueError, match="f_mesh"):
        mesh_lines_hz(-1.0, 3.0, 1000.0)
    with pytest.raises(ValueError, match="sidebands"):
        mesh_lines_hz(97.0, 3.0, 1000.0, sidebands=-1)


def test_the_one_sided_statistic_gains_where_the_reference_is_noise_and_stays_unbiased(rng):
    """Where the reference is noise alone the one-sided statistic reads the record
    against the noise floor: sqrt(2) more deflection on a change in quiet bins, none
    lost where the change sits on healthy lines; a record raised over a band by another
    fault not read against the reference's floor there; unbiased on coloured noise (a floor
    that falls 10 dB across the band) and with lines the model does not have in both
    the record and the reference (FLOOR_OUTLIER keeps them out of the quiet bins, their
    power is in the variance)."""
    from epicycle.dsp.linepower import matched_power_test, quiet_floor
    n = 6000
    level = 10 ** (-np.linspace(0.0, 1.0, n))          # coloured noise power
    healthy = np.zeros(n)
    healthy[150::400] = 40.0
    unmodelled = np.zeros(n)
    unmodelled[275::500] = 60.0                        # in both spectra, not in `healthy`
    change = np.zeros(n)
    change[60::23] = 0.25 * level[60::23]

    def power(lines):
        z = (rng.normal(size=n) + 1j * rng.normal(size=n)) / math.sqrt(2.0)
        return np.abs(np.sqrt(lines) + np.sqrt(level) * z) ** 2

    q, floor, weight = quiet_floor(power(healthy + unmodelled), healthy,
                                   power(healthy + unmodelled))
    assert not q[275::500].any() and not q[150::400].any() and q.mean() > 0.8
    inner = slice(300, n - 300)
    for f in (floor, weight):      # ~100 bins a window: 10 % each, ~13 windows
        assert np.mean(f[inner] / level[inner]) == pytest.approx(1.0, abs=0.1)
    null = np.array([matched_power_test(power(healthy + unmodelled),
                                        power(healthy + unmodelled), change, healthy)[0]
                     for _ in range(200)])
    assert abs(null.mean()) < 0.2 and 0.8 < null.std() < 1.2
    gain = [np.median([matched_power_test(power(healthy + change), power(healthy), change,
                                          healthy, one_sided=o)[0] for _ in range(100)])
            for o in (True, False)]
    assert gain[0] / gain[1] == pytest.approx(math.sqrt(2.0), rel=0.15)
    # another fault's broadband power in the record (a spall's impacts exciting a
    # resonance: 25 times the noise over 300 bins) is not read as the template's
    band = np.zeros(n)
    band[2000:2300] = 24.0 * level[2000:2300]
    raised = [matched_power_test(power(healthy + band), power(healthy), change, healthy,
                                 one_sided=o)[0] for o in (True, False) for _ in range(20)]
    assert np.median(raised[:20]) < 2.0 and np.median(raised[:20]) < np.median(raised[20:]) + 1.0


def test_a_template_predicts_lines_where_it_adds_power_above_the_noise():
    """predicted_lines: a bin (within one) where the template's change is PREDICTED_SD
    standard deviations of the record-less-reference difference or more; not where it
    is smaller, nor away from it; the same noise given to matched_power_test gives the
    same statistic as its own."""
    from epicycle.dsp.linepower import PREDICTED_SD, matched_power_test, pair_noise, predicted_lines
    n = 2000
    healthy = np.zeros(n)
    healthy[700] = 20.0
    noise = np.ones(n)
    change = np.zeros(n)
    change[100] = 1.1 * PREDICTED_SD * math.sqrt(2.0)          # v = 2 s^2 at s = 1
    change[300] = 0.9 * PREDICTED_SD * math.sqrt(2.0)
    change[700] = 1.1 * PREDICTED_SD * math.sqrt(2.0)          # v = 2 + 4 H: too small
    assert predicted_lines(change, healthy, noise, [100, 101, 99, 102, 300, 700, 1500]) == \
        [True, True, True, False, False, False, False]
    rng = np.random.default_rng(3)
    p, r = rng.exponential(size=n), rng.exponential(size=n)
    assert matched_power_test(p, r, change, healthy) == \
        matched_power_test(p, r, change, healthy, noise=pair_noise(p, r))
    noise, levels = pair_noise(p, r, parts=True)
    assert matched_power_test(p, r, change, healthy) == \
        matched_power_test(p, r, change, healthy, noise=noise, levels=levels)


def test_the_strongest_changes_are_what_noise_cannot_make_and_a_template_explains_them(rng):
    """:func:`~epicycle.dsp.linepower.strongest_changes`: noise alone puts a bin over its
    threshold in a few records in 100 and CHANGE_MIN bins in none; gains far above it
    are found, strongest first; a template that puts
    power at them explains them all, one that puts power elsewhere none of them, and
    below CHANGE_MIN changes the share is not read."""
    from epicycle.dsp.linepower import (
        CHANGE_BINS,
        CHANGE_MIN,
        explained_changes,
        strongest_changes,
    )
    n = 20001
    healthy = np.zeros(n)
    counts = [strongest_changes(rng.exponential(size=n), rng.exponential(size=n),
                                healthy).size for _ in range(100)]
    # measured 2-4 % of records with one (300 realisations at 20001 and 80001 bins: the
    # floor's estimated spread makes the tail heavier than the bound), none with CHANGE_MIN
    assert sum(c > 0 for c in counts) <= 8 and max(counts) < CHANGE_MIN
    rec, ref = rng.exponential(size=n), rng.exponential(size=n)
    gained = np.arange(1000, 1000 + 40 * 37, 37)             # 40 lines, 60 times the noise
    rec[gained] += 60.0 + np.arange(40)
    found = strongest_changes(rec, ref, healthy)
    assert found.size == CHANGE_BINS and set(found) <= set(gained)
    left = sorted(set(gained) - set(found))      # the strongest 20 of the 40 are taken
    assert rec[found].mean() > rec[left].mean() + 10.0
    right, wrong = np.zeros(n), np.zeros(n)
    right[gained] = 60.0
    wrong[gained + 5] = 60.0
    assert explained_changes(rec, ref, right, healthy) == (1.0, CHANGE_BINS)
    assert explained_changes(rec, ref, wrong, healthy) == (0.0, CHANGE_BINS)
    rec2 = rng.exponential(size=n)
    rec2[gained[:CHANGE_MIN - 1]] += 60.0
    assert explained_changes(rec2, ref, right, healthy) == (None, CHANGE_MIN - 1)


def test_a_template_explains_the_record_at_the_records_size(rng):
    """:func:`epicycle.diagnose._explained` reads a template at the record's size where
    the record's change is the larger: a template with the record's pattern but 30 times
    weaker (its lines under the noise at its own size, so
    :func:`~epicycle.dsp.linepower.explained_changes` alone finds none of the record's
    strongest changes where it puts power) explains them all at the fitted scale; a
    template at other bins stays refused (its scale is about 0, never raised to more
    than its own size), and one stronger than the record is not scaled down."""
    from epicycle import diagnose as dg
    from epicycle.dsp.linepower import CHANGE_BINS, explained_changes, pair_noise
    n = 20001
    healthy = np.zeros(n)
    rec, ref = rng.exponential(size=n), rng.exponential(size=n)
    strong = np.arange(1000, 1000 + 40 * 37, 37)
    rec[strong] += 60.0
    noise, levels = pair_noise(rec, ref, parts=True)
    weak_right, wrong, loud = np.zeros(n), np.zeros(n), np.zeros(n)
    weak_right[strong] = 2.0
    wrong[strong + 5] = 2.0
    loud[strong] = 600.0
    assert explained_changes(rec, ref, weak_right, healthy, noise=noise,
                             levels=levels) == (0.0, CHANGE_BINS)
    share, count, scale = dg._explained((weak_right, healthy), rec, ref, noise, levels)
    assert (share, count) == (1.0, CHANGE_BINS) and 20.0 < scale < 40.0
    share, _, scale = dg._explained((wrong, healthy), rec, ref, noise, levels)
    assert share == 0.0 and scale == 1.0
    share, _, scale = dg._explained((loud, healthy), rec, ref, noise, levels)
    assert share == 1.0 and scale == 1.0


def test_the_matched_stage_claims_the_template_that_explains_the_record(monkeypatch, rng):
    """The model-matched stage's choice, on synthetic spectra with the simulator's
    templates replaced by known ones (:func:`epicycle.diagnose._matched`).  The record
    gains 60 times the noise at 30 lines and 8 times at 200 others.  A template at the
    200 weak gains only reads the higher statistic but puts no power at the 30 strongest
    changes: refused, and the next, at the 30 lines (and 300 where nothing changed), is
    claimed.  A weak entry present by a harmonic sum whose lines that template does not
    predict gives way because its own template reads nothing (before, it kept the
    matched verdict out); with the record's strongest gains moved off every template,
    nothing is claimed."""
    from epicycle import diagnose as dg
    from epicycle.dsp.bands import BandMetric, FaultAssessment
    from epicycle.lines import diagnosis_families
    from epicycle.simulation import scenario as scn
    sc = scn.load(ROOT / "scenarios" / "default.toml")
    freqs = dict(sc.frequencies)       # the scenario's own kinematics
    f_c = freqs["f_c"]
    families = {f.name: f for f in diagnosis_families(
        freqs, sc.data["model"]["planets"], sc.geometry.n_balls, frame="carrier")}
    n_bins, fs = 40001, 10000.0
    strong = np.arange(2000, 2000 + 30 * 101, 101)
    weak_gain = np.arange(9000, 9000 + 200 * 53, 53)
    empty = np.arange(25000, 25000 + 300 * 41, 41)
    comb_lines = np.arange(5003, 5003 + 6 * 11, 11)

    def spectra(gains):
        rec, ref = rng.exponential(size=n_bins), rng.exponential(size=n_bins)
        for bins, g in gains:
            rec[bins] += g
        return np.sqrt(rec), np.sqrt(ref)

    changes = {"outer_spall": [(weak_gain, 8.0)], "ball_spall": [(strong, 60.0), (empty, 60.0)],
               "ring_tooth_crack": [(np.arange(30000, 30100), 5.0)]}

    def template(sc_, fam, kind, size=None, **kw):
        if kind == "inner_waviness":
            raise ValueError("no order")
        c = np.zeros(n_bins)
        for bins, g in changes.get(fam.name, []):
            # the kind's smallest calibrated size (diagnose._seen) adds a hundredth
            c[bins] = g * (1.0 if size is None else 0.01)
        return c, np.zeros(n_bins), 1.0 if size is None else size, "size"
    monkeypatch.setattr(sev, "template", template)

    def ranking(comb=False):
        out = [FaultAssessment(name, 0.0, 1.0, False, False, "") for name in families]
        if comb:
            x = next(a for a in out if a.fault == "ring_tooth_crack")
            x.present, x.spectrum, x.by_comb, x.reason = True, "raw", True, "a harmonic sum"
            x.confirming = [BandMetric(x.fault, 1, 0, i * fs / 80000, i * fs / 80000, 1.0,
                                       0.25, 12.0) for i in comb_lines]
        return out

    def run(gains, comb=False):
        r = ranking(comb)
        out = dg._matched(r, families, spectra(gains), sc, f_c, fs, 80000, "carrier_speed",
                          None, "carrier", False)
        return out, sorted(a.fault for a in r if a.present)
    gains = [(strong, 60.0), (weak_gain, 8.0)]
    out, present = run(gains)
    z = {t["family"]: t for t in out["tests"]}
    assert z["outer_spall"]["z"] > z["ball_spall"]["z"] > out["threshold"]
    assert z["outer_spall"]["explains"]["share"] == 0.0
    assert z["ball_spall"]["explains"]["share"] == 1.0
    assert "outer_spall" in out["refused"] and present == ["ball_spall"]
    # a weak harmonic-sum entry whose own template reads nothing gives way
    out, present = run(gains, comb=True)
    z = {t["family"]: t for t in out["tests"]}
    assert z["ring_tooth_crack"]["z"] < out["threshold"] and present == ["ball_spall"]
    # the strongest gains where no template puts power: nothing is claimed
    out, present = run([(strong + 7, 60.0), (weak_gain, 8.0)])
    assert present == [] and "outer_spall" in out["refused"]


@pytest.mark.slow
def test_a_planet_crack_no_line_test_finds_is_found_by_the_model_matched_test(
        records, cal_dir, monkeypatch):
    """A 0.3 planet crack on the carrier IAS of a 2 s record at +10 dB SNR: no family is
    present by its lines; ``--matched`` names the planet's family from the simulator's
    template, the sun's and ring's templates read much less; the healthy
    record under other noise: nothing, every test below it."""
    from epicycle.diagnose import diagnose
    from epicycle.simulation.output import read_signal
    out, gearbox, _ = records
    monkeypatch.setattr(sev, "calibration_dir", lambda: cal_dir / "spall" / "cal")
    _, x = read_signal(out / "crack.h5", "carrier_speed")
    _, h = read_signal(out / "healthy.h5", "carrier_speed")
    x, h = x - x.mean(), h - h.mean()
    sigma = math.sqrt(np.mean(h ** 2) / 10.0)
    g = np.random.default_rng(0)
    for name, sig in (("x", x), ("r", h), ("h2", h)):
        np.save(out / f"{name}.npy", sig + g.normal(0.0, sigma, sig.size))
    kw = dict(fs=20000.0, gearbox=gearbox, reference=out / "r.npy", progress=False)
    lines = diagnose(out / "x.npy", **kw)
    assert lines["present"] == [] and "matched" not in lines
    kw["calibration_channel"] = "carrier_speed"
    r = diagnose(out / "x.npy", matched=True, **kw)
    m = r["matched"]
    z = {t["family"]: t["z"] for t in m["tests"]}
    # every tooth fault's and every spall's template (the inner race's waviness has no
    # order to simulate at: left out, saying why)
    assert set(z) == {"planet_eccentricity", "sun_tooth_crack", "ring_tooth_crack",
                      "inner_spall", "outer_spall", "ball_spall"}
    assert "inner_waviness" in {x["kind"] for x in m["left_out"]}
    assert max(z[k] for k in ("inner_spall", "outer_spall", "ball_spall")) < \
        z["planet_eccentricity"] / 2
    assert z["planet_eccentricity"] > m["threshold"] + 3
    # the wrong gears' templates read much less (the ring's shares the ring-planet mesh's
    # lines with the planet's: 3.2 here, over the threshold of MATCHED_P = 1e-2 but far
    # below the planet's; only the best test is claimed)
    assert z["sun_tooth_crack"] < m["threshold"]
    assert z["ring_tooth_crack"] < z["planet_eccentricity"] / 2, z
    # the planet's family holds the eccentric planet too: the member test weighs both
    # (the eccentricity on a variant that carries it: the gearbox file does not) and
    # names the crack, on the planet's tooth, alone
    row = next(e for e in r["ranking"] if e["family"] == "planet_eccentricity")
    t = r["member_test"]["planet_eccentricity"]
    assert row["kind"] == "tooth_crack" and row["fault"] == "planet_tooth", t
    assert "alternatives" not in row and "kinds" not in row
    z_m = {}
    for x in t["tests"]:
        z_m[x["kind"]] = max(z_m.get(x["kind"], -np.inf), x["z"])
    assert z_m["tooth_crack"] > t["threshold"] > z_m["gear_eccentricity"]
    assert [e["family"] for e in r["ranking"] if e["present"]] == ["planet_eccentricity"]
    row = next(e for e in r["ranking"] if e["present"])
    assert (row["family"], row["spectrum"], row["kind"]) == \
        ("planet_eccentricity", "matched", "tooth_crack")
    assert r["present"] == ["planet_gear"] or r["present"] == ["planet_tooth"]
    healthy = diagnose(out / "h2.npy", matched=True, **kw)
    assert healthy["present"] == []
    assert all(t["z"] < healthy["matched"]["threshold"] for t in healthy["matched"]["tests"])


def test_matched_needs_a_gearbox_and_a_reference(tmp_path, rng):
    x = tmp_path / "x.npy"
    np.save(x, rng.normal(size=20000))
    p = _cli("diagnose", str(x), "--fs", "20000", "--gearbox",
             str(ROOT / "scenarios" / "default.toml"), "--matched")
    assert p.returncode == 2 and "--matched needs --gearbox" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr


def test_the_curve_s_read_back_error_widens_the_interval():
    """curve_error: nil on an exact power law (the log-log cubic reads every point back),
    the log ratio's rms where a point sits off its neighbours' curve; widen adds it in
    quadrature to each side of the noise's interval and leaves a 0 estimate, a missing
    error and an open end alone."""
    sizes = [0.0, 1.0, 2.0, 4.0, 8.0, 12.0, 16.0]
    assert sev.curve_error(sizes, [0.1] + [s ** 2 for s in sizes[1:]]) < 1e-9
    kinked = [0.1, 1.0, 4.0, 16.0, 80.0, 150.0, 250.0]
    err = sev.curve_error(sizes, kinked)
    # by hand: 4 read back from 2 and 8 on the cubic through the others, ...
    backs = [math.log(sev.invert(kinked[j], sizes[1:j] + sizes[j + 1:],
                                 kinked[1:j] + kinked[j + 1:]) / sizes[j]) for j in (2, 3, 4, 5)]
    assert err == pytest.approx(math.sqrt(np.mean(np.square(backs))))
    assert 0.01 < err < 0.5
    assert sev.curve_error([0.0, 1.0, 2.0], [0.0, 1.0, 4.0]) is None   # no interior point
    lo, hi = sev.widen(6.0, [5.9, 6.1], 0.03)
    assert lo < 5.9 and hi > 6.1
    assert math.log(6.0 / lo) == pytest.approx(math.hypot(math.log(6.0 / 5.9),
                                                          sev.Z95 * 0.03))
    assert sev.widen(6.0, [5.9, 6.1], None) == [5.9, 6.1]
    assert sev.widen(0.0, [0.0, 1.0], 0.1) == [0.0, 1.0]
    assert sev.widen(6.0, [5.0, None], 0.1)[1] is None


def test_the_matched_scale_reads_a_fault_of_another_size_than_the_templates(rng):
    """:func:`epicycle.dsp.linepower.matched_scale` on complex Gaussian spectra: a fault
    at 0.4 and 2.5 times the template's power reads that scale without bias, its stated
    standard deviation the spread's (independent bins here: 1 / sqrt(1.5) of it, as
    :func:`test_the_level_ratio_tells_a_reference_at_another_load` says), which the
    variance without the fault's beat with the noise understates; the template's
    projection of a run reads its scale exactly (1 for the template run, 0 healthy); a
    template of other bins reads the fault as nothing."""
    from epicycle.dsp.linepower import NOISE_CORRELATION, matched_scale
    n = 4000
    healthy = np.zeros(n)
    healthy[100::300] = 50.0
    change = np.zeros(n)
    change[50::37] = 2.0
    change[100::300] += 6.0          # some of the fault's power on the healthy lines
    wrong = np.roll(change, 13)

    def power(lines):
        z = (rng.normal(size=n) + 1j * rng.normal(size=n)) / math.sqrt(2.0)
        return np.abs(np.sqrt(lines) + z) ** 2

    spreads = []
    for size in (0.4, 2.5):
        reads = [matched_scale(power(healthy + size * change), power(healthy), change,
                               healthy) for _ in range(200)]
        a = np.array([r[0] for r in reads])
        sd = np.sqrt([r[1] for r in reads])
        assert abs(np.mean(a) - size) < 4.0 * np.std(a) / math.sqrt(a.size)
        assert 0.85 < np.std((a - size) / sd) * math.sqrt(NOISE_CORRELATION) < 1.15
        spreads.append((np.std(a), np.mean(sd)))
        project = reads[0][3]
        assert project(healthy + change) == pytest.approx(1.0, abs=1e-12)
        assert project(healthy) == pytest.approx(0.0, abs=1e-12)
        assert project(healthy + size * change) == pytest.approx(size, rel=1e-12)
    # the fault's beat with the noise: the spread, and the stated one, doubles from the
    # smaller fault to the larger (the variance without the fault would not move)
    assert spreads[1][0] > 1.5 * spreads[0][0] and spreads[1][1] > 1.5 * spreads[0][1]
    other = [matched_scale(power(healthy + change), power(healthy), wrong, healthy)[0]
             for _ in range(100)]
    assert abs(np.mean(other)) < 0.05
    with pytest.raises(ValueError, match="lengths"):
        matched_scale(power(healthy)[:-1], power(healthy), change, healthy)
    with pytest.raises(ValueError, match="bins"):
        matched_scale(power(healthy), power(healthy), change, healthy)[3](healthy[:-1])


def test_the_order_of_a_present_waviness_is_the_best_template_s(monkeypatch, rng):
    """The model-matched order test (:func:`epicycle.diagnose._matched_order`) on
    synthetic spectra with the simulator's templates replaced by known ones: order 22 is
    present by its lines, 14, 28 and the merged odd orders score best of the rest.  The record gains at
    order 14's template's bins (28's template holds every other one of them, a
    sub-lattice; 22's sits where the record gains a little): 14 becomes the one present
    order, 22 is withdrawn saying why.  On a record with no gain no test passes and the
    line verdict stands; where the record's strongest gains lie off every template the
    best is refused and the line verdict stands too."""
    from epicycle import diagnose as dg
    from epicycle.dsp.bands import FaultAssessment
    from epicycle.lines import diagnosis_families
    from epicycle.simulation import scenario as scn
    sc = scn.load(ROOT / "scenarios" / "default.toml")
    freqs = dict(sc.frequencies)
    families = {f.name: f for f in diagnosis_families(
        freqs, sc.data["model"]["planets"], sc.geometry.n_balls, frame="carrier")}
    n_bins, fs = 40001, 10000.0
    lattice = np.arange(3000, 3000 + 40 * 211, 211)
    beside = np.arange(20011, 20011 + 40 * 97, 97)
    strong = np.arange(31000, 31000 + 30 * 61, 61)
    changes = {14: [(lattice, 20.0)], 28: [(lattice[::2], 20.0)], 22: [(beside, 20.0)]}

    def template(sc_, fam, kind, **kw):
        c = np.zeros(n_bins)
        for bins, g in changes.get(fam.order, []):
            c[bins] = g
        return c, np.zeros(n_bins), 1.0, "amp"
    monkeypatch.setattr(sev, "template", template)
    scores = {22: 13.0, 14: 18.0, 28: 17.0, None: 16.0}   # None: the odd orders' family

    def ranking():
        out = []
        for name, fam in families.items():
            if fam.kinds == ("ball_waviness",):
                out.append(FaultAssessment(name, scores.get(fam.order, 1.0), 1.0, False,
                                           fam.order == 22, "its lines stand"))
        return out

    def run(gains):
        rec, ref = rng.exponential(size=n_bins), rng.exponential(size=n_bins)
        for bins, g in gains:
            rec[bins] += g
        r = ranking()
        out = dg._matched_order(r, families, (np.sqrt(rec), np.sqrt(ref)), sc,
                                freqs["f_c"], fs, 80000, "carrier_speed", None, "carrier",
                                False)
        run.last = {families[a.fault].order: a for a in r}
        return out["ball_waviness"], {families[a.fault].order: a for a in r if a.present}
    entry, present = run([(lattice, 15.0), (beside, 1.0)])
    z = {t["order"]: t["z"] for t in entry["tests"]}
    # and the divisors of those among the searched orders (2 and 4: their lines hold
    # every even order's), whose templates here add nothing
    assert set(z) == {22, 14, 28, None, 2, 4} and entry["chosen"] == 14
    assert z[14] > z[28] > z[22] > entry["threshold"] > max(z[None], z[2], z[4])
    assert list(present) == [14] and "model-matched" in present[14].reason
    assert "not the order by the model-matched test" in run.last[22].reason
    entry, present = run([])
    assert entry["chosen"] is None and list(present) == [22]
    entry, present = run([(strong, 60.0), (lattice, 3.0)])
    assert entry["chosen"] is None and "refused" in entry and list(present) == [22]


def test_the_member_of_a_shared_family_is_the_best_template_s(monkeypatch, rng):
    """The model-matched member test (:func:`epicycle.diagnose._matched_members`) on
    synthetic spectra with the simulator's templates replaced by known ones, for the
    inner race's family (an inner spall and inner waviness at each order: the race is
    fixed in the carrier, so their lines coincide).  The record gains at the bins of
    order 14's template at 4 um; at the kind's middle size (8 um) order 14's template
    also puts power where the record gains none, and order 16's covers three quarters
    of the record's gains, so 16 reads best there, 14 within :data:`MEMBER_NEAR` of it:
    tried at every size, 14 at 4 um is chosen and the entry names ``inner_waviness``,
    its order and no ``kinds``.  A record gaining at the spall's template names the
    spall; one with no gain, or a family with a kind whose runs all fail, stays
    undecided and keeps both kinds."""
    from epicycle import diagnose as dg
    from epicycle.dsp.bands import FaultAssessment
    from epicycle.lines import diagnosis_families
    from epicycle.simulation import scenario as scn
    sc = scn.load(ROOT / "scenarios" / "default.toml")
    freqs = dict(sc.frequencies)
    families = {f.name: f for f in diagnosis_families(
        freqs, sc.data["model"]["planets"], sc.geometry.n_balls, frame="carrier")}
    inner = next(f for f in families.values() if f.fault == "inner")
    assert {m[0] for m in inner.members} == {"inner_spall", "inner_waviness"}
    assert sorted(m[1] for m in inner.members if m[1] is not None) == list(range(2, 31))
    n_bins, fs = 40001, 10000.0
    lattice = np.arange(3000, 3000 + 40 * 211, 211)
    beside = np.arange(20011, 20011 + 40 * 97, 97)
    spall = np.arange(31000, 31000 + 30 * 61, 61)
    failing = set()

    def changes(kind, order, size):
        if kind == "inner_spall":
            return [(spall, 20.0)]
        if order == 14:   # more lines at the larger sizes, fewer at the smaller
            return ([(lattice, 20.0)] + ([(beside, 20.0)] if size > 5e-6 else []) if size > 3e-6
                    else [(lattice[:35], 20.0)])
        if order == 16:
            return [(lattice[:30], 20.0)]
        return []

    def template(sc_, fam, kind, *, size=None, **kw):
        if kind in failing:
            raise ValueError(f"fault kind {kind!r}: the scenario's rules refuse it")
        from epicycle.model import features
        spec = features.get(kind).severity_spec(sc_.data)
        size = float(spec.grid[len(spec.grid) // 2]) if size is None else size
        c = np.zeros(n_bins)
        for bins, g in changes(kind, fam.values.get("order") and int(fam.values["order"]),
                               size):
            c[bins] = g
        return c, np.zeros(n_bins), size, spec.key
    monkeypatch.setattr(sev, "template", template)

    def run(gains):
        rec, ref = rng.exponential(size=n_bins), rng.exponential(size=n_bins)
        for bins, g in gains:
            rec[bins] += g
        r = [FaultAssessment(inner.name, 20.0, 1.0, True, True, "its lines stand")]
        tested, chosen = dg._matched_members(r, families, (np.sqrt(rec), np.sqrt(ref)), sc,
                                             freqs["f_c"], fs, 80000, "carrier_speed", None,
                                             "carrier", False)
        rows = dg._ranking(r, {f.name: f.spec for f in families.values()}, families,
                           lambda b: {}, fs / 80000, chosen)
        return tested[inner.name], chosen, r[0], rows[0]
    entry, chosen, a, row = run([(lattice, 15.0)])
    first = {(t["kind"], t["order"]): t["z"] for t in entry["tests"]
             if t["template"] == {"amp": 8e-06}}
    assert first[("inner_waviness", 16)] > first[("inner_waviness", 14)] \
        >= dg.MEMBER_NEAR * first[("inner_waviness", 16)]
    assert entry["chosen"]["kind"] == "inner_waviness" and entry["chosen"]["order"] == 14
    assert entry["chosen"]["template"] == {"amp": 4e-06}
    assert chosen[inner.name][:3] == ("inner_waviness", 14, "inner")
    assert row["kind"] == "inner_waviness" and row["order"] == 14 and "kinds" not in row
    assert "member test inner_waviness of order 14" in a.reason
    # 30 members at the middle size, then 14 and 16 at the five other sizes
    assert len(entry["tests"]) == 30 + 2 * 5
    entry, chosen, _, row = run([(spall, 15.0)])
    assert entry["chosen"]["kind"] == "inner_spall" and row["kind"] == "inner_spall"
    assert "order" not in row
    entry, chosen, _, row = run([])
    assert entry["chosen"] is None and not chosen and "undecided" in entry["reason"]
    assert row["kinds"] == ["inner_spall", "inner_waviness"]
    failing.add("inner_waviness")
    entry, chosen, _, row = run([(lattice, 15.0)])
    assert entry["chosen"] is None and "inner_waviness could not be simulated" in entry["reason"]
    assert len(entry["left_out"]) == 29 and "kinds" in row


def test_a_calibration_run_carries_the_kind_it_simulates():
    """``severity.calibration_data(carry=)``: a kind the gearbox file's ``all-faults``
    variant does not list (the eccentric planet beside the detection sweep's kinds) is
    compiled into the run's variant, for its fault run and its healthy run alike, so
    that the scenario's rules take it; a kind already listed changes nothing (the same
    cached runs)."""
    from epicycle.model import features
    from epicycle.simulation import scenario as scn
    sc = scn.load(ROOT / "scenarios" / "detection_base.toml")
    kinds = sc.data["model"]["kinds"]
    assert "gear_eccentricity" not in kinds
    k = features.get("gear_eccentricity")
    spec = k.severity_spec(sc.data)
    table = sev.calibration_table(k, spec, {"gear": "planet"}, spec.grid[0])
    f_c = sc.frequencies["f_c"]
    with pytest.raises(ValueError, match="must be among model.kinds"):
        scn.from_dict(sev.calibration_data(sc, table, fs=20000.0, n=4000, f_c=f_c), "run")
    for t in (table, None):
        d = sev.calibration_data(sc, t, fs=20000.0, n=4000, f_c=f_c,
                                 carry=("gear_eccentricity",))
        assert d["model"]["kinds"] == list(kinds) + ["gear_eccentricity"]
        scn.from_dict(d, "run")
    assert sev.calibration_data(sc, None, fs=2e4, n=4000, f_c=f_c, carry=("tooth_crack",)) \
        == sev.calibration_data(sc, None, fs=2e4, n=4000, f_c=f_c)


def test_the_model_check_lets_an_unseen_fault_give_way(monkeypatch, rng):
    """The model check (:func:`epicycle.diagnose._matched_check`) and the stages after it
    (:func:`epicycle.diagnose._model_stages`) on synthetic spectra, the simulator's
    templates replaced by known ones (the kind's smallest calibrated size adds a
    hundredth of the middle one's power).  A ball spall present by its lines whose
    template puts power where the record gains none is unconfirmed and gives way to a
    ring crack whose template the record's gains are; the same spall with its own gains
    is confirmed and stays, the crack not tested; a spall template that shares a few of
    the crack's bins passes its statistic but reads a scale below its smallest
    calibrated size's and is unconfirmed too; two faults whose gains are both there
    (a combination) both stay; beside a confirmed outer spall that explains the record,
    an unconfirmed ball spall gives way."""
    from epicycle import diagnose as dg
    from epicycle.dsp.bands import BandMetric, FaultAssessment
    from epicycle.lines import diagnosis_families
    from epicycle.simulation import scenario as scn
    sc = scn.load(ROOT / "scenarios" / "default.toml")
    freqs = dict(sc.frequencies)
    families = {f.name: f for f in diagnosis_families(
        freqs, sc.data["model"]["planets"], sc.geometry.n_balls, frame="carrier")}
    n_bins, fs = 40001, 10000.0
    spall = np.arange(2000, 2000 + 30 * 101, 101)
    crack = np.arange(9000, 9000 + 60 * 53, 53)
    outer = np.arange(25000, 25000 + 30 * 41, 41)
    changes = {"ball_spall": [(spall, 40.0)], "ring_tooth_crack": [(crack, 40.0)],
               "outer_spall": [(outer, 40.0)]}

    def template(sc_, fam, kind, size=None, **kw):
        c = np.zeros(n_bins)
        for bins, g in changes.get(fam.name, []):
            c[bins] = g * (1.0 if size is None else 0.01)
        return c, np.zeros(n_bins), 1.0 if size is None else size, "size"
    monkeypatch.setattr(sev, "template", template)

    def run(gains, present=("ball_spall",)):
        rec, ref = rng.exponential(size=n_bins), rng.exponential(size=n_bins)
        for bins, g in gains:
            rec[bins] += g
        r = [FaultAssessment(name, 20.0 if name in present else 0.0, 1.0, name in present,
                             name in present, "its lines stand" if name in present else "",
                             spectrum="envelope")
             for name in families]
        for a in r:   # its confirming line: where its own template, not the crack's, is
            if a.present:
                hz = spall[0] * fs / 80000
                a.confirming = [BandMetric(a.fault, 1, 0, hz, hz, 1.0, 0.1, 22.0)]
        _, check, matched, _, _ = dg._model_stages(r, families, (np.sqrt(rec), np.sqrt(ref)),
                                                   sc, freqs["f_c"], fs, 80000,
                                                   "carrier_speed", None, "carrier", False)
        return check, matched, sorted(a.fault for a in r if a.present), r
    check, matched, present, r = run([(crack, 30.0)])
    assert check["ball_spall"]["confirmed"] is False
    assert present == ["ring_tooth_crack"]
    assert matched is not None and "ring_tooth_crack" in {t["family"] for t in matched["tests"]}
    spall_a = next(a for a in r if a.fault == "ball_spall")
    assert "unconfirmed by its simulation" in spall_a.reason
    # its own fault in the record: confirmed, and the model-matched stage does not run
    check, matched, present, _ = run([(spall, 30.0)])
    assert check["ball_spall"]["confirmed"] is True and matched is None
    assert present == ["ball_spall"]
    # a strong template sharing a few of the crack's bins: its statistic passes (the
    # crack's power there), its scale does not
    changes["ball_spall"] = [(spall, 400.0), (crack[:10], 40.0)]
    check, matched, present, r = run([(crack, 30.0)])
    t = check["ball_spall"]["tests"][0]
    assert t["z"] > check["ball_spall"]["threshold"] and t["scale"] < t["floor"]
    assert check["ball_spall"]["confirmed"] is False and present == ["ring_tooth_crack"]
    assert "below 0.5 x" in next(a for a in r if a.fault == "ball_spall").reason
    changes["ball_spall"] = [(spall, 40.0)]
    # a combination: both faults' gains, both confirmed, both kept
    check, _, present, _ = run([(spall, 30.0), (outer, 30.0)], ("ball_spall", "outer_spall"))
    assert check["ball_spall"]["confirmed"] and check["outer_spall"]["confirmed"]
    assert present == ["ball_spall", "outer_spall"]
    # beside a confirmed outer spall that explains the record, the unseen ball spall goes
    check, _, present, _ = run([(outer, 30.0)], ("ball_spall", "outer_spall"))
    assert check["ball_spall"]["confirmed"] is False
    assert check["ball_spall"]["gave_way_to"] == "outer_spall" and present == ["outer_spall"]
