"""DSP on synthetic signals with known answers (seeded), and bad input."""

import numpy as np
import pytest

from epicycle.dsp import (
    FaultSpec,
    amplitude_spectrum,
    benchmark,
    emd,
    envelope_spectrum,
    kurtogram,
    linear_prediction,
    med,
    msc,
    rank_faults,
    select_imf,
)
from epicycle.dsp._checks import kurtosis
from epicycle.dsp.coherence import fault_impact, read_positions

FS = 20000.0
RATE = 87.3       # impulse rate, Hz
TONES = (300.0, 600.0, 900.0)


def gear_plus_bearing(rng, n=100_000, noise=0.02):
    """Gear tones + impulses through a 3 kHz resonance + white noise."""
    t = np.arange(n) / FS
    tones = sum(np.sin(2 * np.pi * f * t + i) for i, f in enumerate(TONES))
    imp = np.zeros(n)
    times = np.arange(0.01, t[-1], 1 / RATE)
    imp[np.rint(times * FS).astype(int)] = 1.0
    tt = np.arange(200) / FS
    ring = np.exp(-tt / 4e-4) * np.sin(2 * np.pi * 3000 * tt)
    bearing = 0.5 * np.convolve(imp, ring)[:n]
    return tones + bearing + noise * rng.standard_normal(n), bearing


def _line(f, a, f0):
    i = int(round(f0 / (f[1] - f[0])))
    return a[i - 2:i + 3].max()


def test_linear_prediction_removes_the_tones_by_30_db(rng):
    x, _ = gear_plus_bearing(rng)
    res = linear_prediction(x)
    f, a0, _ = amplitude_spectrum(x, fs=FS)
    _, a1, _ = amplitude_spectrum(res.residual, fs=FS)
    for tone in TONES:
        drop = 20 * np.log10(_line(f, a0, tone) / _line(f, a1, tone))
        assert drop >= 30, (tone, drop)
    assert res.model.order in res.orders
    assert res.kurtosis[list(res.orders).index(res.model.order)] == res.kurtosis.max()


def test_lp_fitted_on_reference_applies_to_another_signal(rng):
    x, _ = gear_plus_bearing(rng)
    ref = x - gear_plus_bearing(rng)[1]  # the same gear signal without the bearing part
    res = linear_prediction(x, order=40, reference=ref)
    assert res.model.order == 40 and res.residual.shape == x.shape


def test_med_raises_kurtosis_and_keeps_the_impulse_period(rng):
    x, _ = gear_plus_bearing(rng, noise=0.1)
    z = linear_prediction(x).residual
    out = med(z, filter_length=30)
    assert out.kurtosis_history[-1] > kurtosis(z[100:]) * 1.5
    f, a, _ = envelope_spectrum(out.filtered, fs=FS)
    df = f[1] - f[0]
    band = (f > 20) & (f < 1.5 * RATE)  # the impulse train's fundamental
    assert abs(f[band][np.argmax(a[band])] - RATE) <= df


def test_envelope_spectrum_finds_the_impulse_rate_to_one_bin(rng):
    x, _ = gear_plus_bearing(rng)
    res = benchmark(x, fs=FS)
    f, a = res.frequencies, res.spectrum
    band = (f > 20) & (f < 1.5 * RATE)
    assert abs(f[band][np.argmax(a[band])] - RATE) <= f[1] - f[0]
    rk = rank_faults(f, res.squared_spectrum, [FaultSpec("true", RATE), FaultSpec("false", 61.7)])
    assert rk[0].fault == "true" and rk[0].detected and not rk[1].detected


def test_kurtogram_finds_the_resonance_band(rng):
    x, _ = gear_plus_bearing(rng)
    k = kurtogram(linear_prediction(x).residual, fs=FS)
    lo, hi = k.band_hz
    assert lo < 3000 < hi


def test_envelope_of_pure_am_recovers_the_modulation():
    t = np.arange(40_000) / FS  # 2 s: 13 Hz and 1 kHz fall on bins
    x = (1 + 0.5 * np.cos(2 * np.pi * 13.0 * t)) * np.cos(2 * np.pi * 1000.0 * t)
    f, a, spec = envelope_spectrum(x, fs=FS, window="boxcar")
    i = np.argmax(a[1:]) + 1
    assert f[i] == pytest.approx(13.0, abs=spec.resolution)
    assert a[i] == pytest.approx(0.5, rel=1e-3)  # boxcar, integer number of periods
    f2, _, s2 = envelope_spectrum(x, fs=FS, reference_hz=13.0)
    assert s2.orders[i] == pytest.approx(1.0, abs=1e-9)


def test_emd_is_complete_and_bounded(rng):
    x = rng.standard_normal(20_000) + np.sin(np.arange(20_000) / 50)
    res = emd(x, max_imfs=6, max_sifts=10)
    assert res.imfs.shape[0] <= 6
    np.testing.assert_allclose(res.imfs.sum(axis=0) + res.residue, x, atol=1e-8)
    sel = select_imf(res.imfs, x)
    assert 0 <= sel.index < res.imfs.shape[0]
    assert sel.score[sel.index] == max(s for s, c in zip(sel.score, sel.correlation)
                                       if abs(c) >= 0.1)


def test_coherence_of_a_signal_with_itself_is_one(rng):
    x = rng.standard_normal(40_000)
    r = msc(x, x, fs=FS, nperseg=1024, noverlap=512)
    np.testing.assert_allclose(r.coherence, 1.0, atol=1e-12)


def test_independent_noises_stay_below_the_chance_level(rng):
    x, y = rng.standard_normal(200_000), rng.standard_normal(200_000)
    r = msc(x, y, fs=FS, nperseg=1024, noverlap=512, alpha=0.05)
    frac = np.mean(r.coherence > r.chance_level)
    # 5 % of bins exceed it by definition; allow sampling scatter of that 5 %
    assert frac < 0.08, frac
    assert 0 < r.chance_level < 0.05


def test_fault_impact_ranks_the_shared_component_first(rng):
    n = 100_000
    t = np.arange(n) / FS
    a = np.sin(2 * np.pi * 50 * t) + 0.3 * rng.standard_normal(n)
    b = np.sin(2 * np.pi * 70 * t) + 0.3 * rng.standard_normal(n)
    combined = np.sin(2 * np.pi * 50 * t) + 0.005 * np.sin(2 * np.pi * 70 * t) \
        + 0.3 * rng.standard_normal(n)
    rank = fault_impact(combined, {"a": a, "b": b}, {"a": [50, 100], "b": [70, 140]}, fs=FS,
                        nperseg=4000, noverlap=2000)
    assert rank.order[0] == "a"
    r = read_positions(rank.coherences["a"], [50.0], name="a")
    assert r.values[0] > 0.85


def test_a_spectrum_on_another_records_grid(rng):
    """``grid_n``: a record's spectrum evaluated at another length's frequencies (a
    reference 0.5 % shorter beside its record) is the record's own transform sampled
    there: on its own length the FFT's to 1e-9; a tone between the two grids' bins stands
    at the longer grid's bin, at its amplitude within the window's scalloping (1.5 % at
    a third of a bin; on the shorter record's own grid its index is 10 off at 1 kHz)."""
    n = 40_000
    t = np.arange(n) / FS
    tone = 1000.0 + 0.3 * FS / n        # 0.3 of a bin of the long grid off its line
    x = np.sin(2 * np.pi * tone * t) + 0.01 * rng.standard_normal(n)
    f, a, _ = amplitude_spectrum(x, fs=FS)
    _, same, _ = amplitude_spectrum(x, fs=FS, grid_n=n)
    assert np.allclose(same, a, rtol=0, atol=1e-9 * a.max())
    short = x[: n - 200]
    fg, ag, _ = amplitude_spectrum(short, fs=FS, grid_n=n)
    fo, ao, _ = amplitude_spectrum(short, fs=FS)
    assert fg.shape == f.shape and np.array_equal(fg, f)
    assert np.argmax(ag) == np.argmax(a)
    assert abs(ag.max() / a.max() - 1) < 0.02
    assert abs(np.argmax(ao) - np.argmax(a)) >= 2      # why a bin-by-bin reading needs it
    with pytest.raises(ValueError, match="grid_n = 2 must be a whole number"):
        amplitude_spectrum(x, fs=FS, grid_n=2)
    with pytest.raises(ValueError, match="grid_n = '40000' must be a whole number"):
        amplitude_spectrum(x, fs=FS, grid_n="40000")


def test_bad_input_is_a_clear_error(rng):
    x = rng.standard_normal(1000)
    bad = x.copy()
    bad[10] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        benchmark(bad, fs=FS)
    with pytest.raises(ValueError, match="fs = 0"):
        amplitude_spectrum(x, fs=0)
    with pytest.raises(ValueError, match="fs = -1"):
        msc(x, x, fs=-1, nperseg=100, noverlap=50)
    with pytest.raises(ValueError, match="nperseg = 2000 is longer"):
        msc(x, x, fs=FS, nperseg=2000, noverlap=100)
    with pytest.raises(ValueError, match="resolution"):
        amplitude_spectrum(x, fs=FS, resolution=1.0)
    with pytest.raises(ValueError, match="too short for resolution"):
        benchmark(x, fs=FS, resolution=1.0)
    with pytest.raises(ValueError, match="filter_length"):
        med(x, filter_length=1)
    with pytest.raises(ValueError, match="band"):
        benchmark(x, fs=FS, band="wavelets")
