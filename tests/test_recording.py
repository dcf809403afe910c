"""Recording without aliasing (simulation/recording.py): the filter, the streaming
decimator against a direct computation, and the simulated records against an
independently decimated faster recording."""

import json

import h5py
import numpy as np
import pytest
from conftest import ROOT
from scipy.signal import decimate, welch

from epicycle.simulation import recording
from epicycle.simulation import scenario as scn
from epicycle.simulation.run import simulate


@pytest.mark.parametrize("q", [2, 5, 8])
def test_filter_meets_its_specification(q):
    filt = recording.design(q)
    assert filt.taps.size == 2 * filt.half * q + 1
    assert np.allclose(filt.taps, filt.taps[::-1])              # linear phase
    assert filt.taps.sum() == pytest.approx(1.0, abs=1e-12)     # unit DC gain
    # stopband: 80 dB designed; Kaiser's length estimate gives it within about 1 dB
    assert recording.achieved_attenuation_db(filt) < -78.0
    h = np.abs(np.fft.rfft(filt.taps, 1 << 16))
    f = np.fft.rfftfreq(1 << 16) * q
    passband = h[f <= recording.PASSBAND]
    assert np.max(np.abs(20 * np.log10(passband))) < 0.01       # ripple ~ 10^(-80/20)


def test_streaming_decimator_equals_the_direct_convolution():
    rng = np.random.default_rng(7)
    filt = recording.design(4)
    n_out = 300
    x = rng.standard_normal(((n_out - 1 + 2 * filt.half) * 4 + 1, 3))
    dec = recording.Decimator(filt)
    parts, i = [], 0
    while i < len(x):                      # blocks of random length, some shorter than the filter
        k = int(rng.integers(1, 400))
        parts.append(dec.push(x[i:i + k]))
        i += k
    y = np.concatenate(parts)
    assert y.shape == (n_out, 3)
    direct = np.stack([np.convolve(x[:, c], filt.taps, mode="valid")[::4] for c in range(3)], 1)
    np.testing.assert_allclose(y, direct, rtol=0, atol=1e-13)


def test_oversampling_rule():
    # nothing below f_top may fold below fs/2: q fs - fs/2 > 1.1 f_top
    for f_top, fs in ((36950.0, 1e4), (36950.0, 4e4), (100.0, 1e4), (0.0, 1e3)):
        q = recording.oversampling_factor(f_top, fs)
        assert q * fs - fs / 2 > recording.FOLD_MARGIN * f_top
        assert q == 1 or (q - 1) * fs - fs / 2 <= recording.FOLD_MARGIN * f_top
    with pytest.raises(ValueError, match="oversample"):
        recording.design(0)


def _band_db(x, fs, lo=3500.0, hi=4500.0):
    f, p = welch(x - x.mean(), fs=fs, nperseg=2048)
    return 10 * np.log10(np.sum(p[(f >= lo) & (f <= hi)]))


@pytest.mark.slow
def test_records_hold_no_folded_content(tmp_path):
    """The default scenario at 10 kHz and at 40 kHz decimated by 4 with scipy's own FIR
    decimator agree within 3 dB in 3.5-4.5 kHz of the sprung-mass acceleration (the
    6 kHz bearing resonance folds to 4 kHz in a point-sampled 10 kHz record).  The
    point-sampled record (oversample = 1) is the control: it must not agree."""
    base = scn.load(ROOT / "scenarios" / "default.toml")

    def record(tag, **sim):
        sc = base.with_overrides(simulation={"run_in": 0.1, "duration": 0.4, **sim})
        path = simulate(sc, tmp_path / f"{tag}.h5", progress=False)
        with h5py.File(path, "r") as fh:
            return (np.asarray(fh["signals/sprung_acceleration"])[:, 0],
                    json.loads(fh.attrs["recording"]))

    x10, rec10 = record("10k", fs=10000.0)
    x40, rec40 = record("40k", fs=40000.0)
    xp, recp = record("point", fs=10000.0, oversample=1)
    assert rec10["oversample"] >= 5 and rec40["oversample"] >= 2 and recp["oversample"] == 1
    ref = decimate(x40, 4, ftype="fir")
    assert ref.shape == x10.shape
    d_aa = abs(_band_db(x10, 1e4) - _band_db(ref, 1e4))
    d_point = abs(_band_db(xp, 1e4) - _band_db(ref, 1e4))
    assert d_aa < 3.0, d_aa              # measured 0.1 dB
    assert d_point > 6.0, d_point        # measured 13 dB: the folded resonance
