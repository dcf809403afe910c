"""Spectral-kurtosis band selection (alternative to EMD in the pipeline).

The STFT-based kurtogram of Antoni & Randall (2006): for each window length ``Nw`` the
spectral kurtosis ``SK(f) = <|X(t, f)|^4> / <|X(t, f)|^2>^2 - 2`` is computed from the
short-time Fourier transform (:class:`scipy.signal.ShortTimeFFT`, Hann window, 75 %
overlap); the (``Nw``, ``f``) pair with the largest SK names the band
``[f - fs/Nw, f + fs/Nw]`` (the Hann main lobe), which is then isolated with a
4th-order Butterworth band-pass run forwards and backwards
(:func:`scipy.signal.sosfiltfilt`).  This is the STFT kurtogram, not Antoni's 1/3-binary
filter-bank "fast kurtogram"; both select the band of maximal impulsiveness.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import ShortTimeFFT, butter, sosfiltfilt
from scipy.signal.windows import hann

from . import _checks


@dataclass
class Kurtogram:
    """Spectral kurtosis per window length; the selected band and filtered signal."""

    window_lengths: np.ndarray
    frequencies: list
    sk: list
    best_window: int
    center_hz: float
    band_hz: tuple
    filtered: np.ndarray
    max_sk: float


def kurtogram(x, *, fs: float, window_lengths=(16, 32, 64, 128, 256, 512),
              axis: int = -1) -> Kurtogram:
    """Select the most impulsive band of ``x`` by spectral kurtosis and filter to it."""
    fs = _checks.positive(fs, "fs")
    x = _checks.signal(x, "x", axis, min_length=64)
    if x.ndim != 1:
        raise ValueError(f"x must be 1-D, got shape {x.shape}")
    lengths = np.asarray([_checks.integer(int(n), "window_lengths", 8) for n in window_lengths])
    if np.any(lengths * 4 > x.size):
        raise ValueError(f"window_lengths {lengths.tolist()} need at least 4 windows; x has "
                         f"{x.size} samples")
    d = x - x.mean()
    freqs, sks = [], []
    best = (-np.inf, 0, 0.0)
    for nw in lengths:
        stft = ShortTimeFFT(hann(int(nw), sym=False), hop=max(1, int(nw) // 4), fs=fs)
        X = stft.stft(d)
        p2 = np.mean(np.abs(X) ** 2, axis=-1)
        p4 = np.mean(np.abs(X) ** 4, axis=-1)
        sk = np.where(p2 > 0, p4 / np.where(p2 > 0, p2, 1) ** 2 - 2.0, 0.0)
        f = stft.f
        keep = (f > fs / nw) & (f < fs / 2 - fs / nw)  # bands that fit inside (0, fs/2)
        sk = np.where(keep, sk, -np.inf)
        freqs.append(f)
        sks.append(sk)
        k = int(np.argmax(sk))
        if sk[k] > best[0]:
            best = (float(sk[k]), int(nw), float(f[k]))
    max_sk, nw, fc = best
    if not np.isfinite(max_sk):
        raise ValueError("kurtogram: no band fits; use shorter window_lengths or a higher fs")
    half = fs / nw
    lo, hi = max(fc - half, 1e-3 * fs), min(fc + half, 0.499 * fs)
    sos = butter(4, [lo, hi], btype="bandpass", fs=fs, output="sos")
    filtered = sosfiltfilt(sos, d)
    return Kurtogram(lengths, freqs, sks, nw, fc, (lo, hi), filtered, max_sk)
