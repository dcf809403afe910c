"""Spectral lines of any signal: a high-dynamic-range amplitude spectrum, the lines it
holds, and the amplitude at given positions.

The envelope spectrum of a simulated (noise-free) signal spans 80-100 dB between its
strongest lines and the floor between them.  With a Hann window the sidelobes of a line
(-31 dB at 2.5 bins, -41 dB at 3.5 bins, ...) then stand many times above the median
and pass any "peak above k x median" test, so a 4-term Blackman-Harris window (sidelobes
below -92 dB; main lobe +/- 4 bins) is the default here: a local maximum is then a line,
not a window artefact.  Definitions (docs/lines.md):

* the **floor** of a spectrum is its median over a band (default 5 Hz - 1 kHz);
* a position **holds a line** when the amplitude within +/- ``tol_bins`` bins of it is
  above ``hold_factor`` x floor (default 5);
* a **strong line** is a local maximum above ``strong_factor`` x floor (default 20) and
  within ``dynamic_range_db`` of the strongest line of the band (default 40 dB: the
  median of a noise-free spectrum is the leakage floor, which falls as the record grows,
  so the median rule alone counts ever weaker intermodulation products; 40 dB is the
  range of a good measured envelope spectrum).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import find_peaks

from . import _checks
from .envelope import amplitude_spectrum

LINE_WINDOW = "blackmanharris"
BAND = (5.0, 1000.0)
HOLD_FACTOR = 5.0
STRONG_FACTOR = 20.0
DYNAMIC_RANGE_DB = 40.0


@dataclass
class LineSpectrum:
    """An amplitude spectrum with its floor (median over ``band``)."""

    frequencies: np.ndarray
    amplitude: np.ndarray
    band: tuple
    floor: float

    @property
    def resolution(self) -> float:
        return float(self.frequencies[1] - self.frequencies[0])

    def at(self, positions, tol_bins: int = 1) -> np.ndarray:
        """Largest amplitude within +/- ``tol_bins`` bins of each position (NaN outside)."""
        return amplitude_at(self.frequencies, self.amplitude, positions, tol_bins=tol_bins)

    def holds(self, positions, *, factor: float = HOLD_FACTOR, tol_bins: int = 1) -> np.ndarray:
        """Boolean per position: a line stands there (see the module docstring)."""
        a = self.at(positions, tol_bins)
        return np.nan_to_num(a, nan=0.0) > factor * self.floor


def line_spectrum(x, *, fs: float, band=BAND, window: str = LINE_WINDOW) -> LineSpectrum:
    """One-sided amplitude spectrum of ``x`` (mean removed) for line work.

    Parameters
    ----------
    x : array_like, 1-D
        Typically an envelope signal.
    fs : float
        Sampling rate, Hz.
    band : (float, float)
        Band of the floor (median), Hz.
    window : str
        :func:`scipy.signal.get_window` name (default 4-term Blackman-Harris).
    """
    fs = _checks.positive(fs, "fs")
    lo, hi = _band(band, fs)
    f, a, _ = amplitude_spectrum(x, fs=fs, window=window)
    sel = (f >= lo) & (f <= hi)
    if np.count_nonzero(sel) < 8:
        raise ValueError(f"band = {band!r} Hz holds {np.count_nonzero(sel)} bins of "
                         f"{f[1]:.4g} Hz; at least 8 are needed")
    return LineSpectrum(f, a, (lo, hi), float(np.median(a[sel])))


def strong_lines(spec: LineSpectrum, *, factor: float = STRONG_FACTOR,
                 dynamic_range_db: float = DYNAMIC_RANGE_DB) -> np.ndarray:
    """Frequencies (Hz) of the strong lines of ``spec``, strongest first."""
    _checks.positive(factor, "factor")
    _checks.positive(dynamic_range_db, "dynamic_range_db")
    f, a = spec.frequencies, spec.amplitude
    lo, hi = spec.band
    idx, _ = find_peaks(a)
    idx = idx[(f[idx] >= lo) & (f[idx] <= hi)]
    if idx.size == 0:
        return np.array([])
    top = float(np.max(a[idx]))
    keep = (a[idx] > factor * spec.floor) & (a[idx] >= top * 10 ** (-dynamic_range_db / 20))
    idx = idx[keep]
    return f[idx[np.argsort(a[idx])[::-1]]]


def refine(spec: LineSpectrum, freqs) -> np.ndarray:
    """Each line's frequency (Hz) to a fraction of a bin: the vertex of the parabola
    through the log amplitudes of its bin and the two beside it.

    ``freqs`` are bin frequencies of local maxima (as :func:`strong_lines` gives).  The
    4-term Blackman-Harris main lobe is close to a Gaussian, whose logarithm is a
    parabola: a line anywhere in its bin is placed within 0.004 bin of its frequency,
    also beside a line 4.4 bins away (tests/test_coupling.py).  A line at the edge of the
    spectrum keeps its bin frequency.
    """
    f = np.atleast_1d(np.asarray(freqs, dtype=float))
    df = spec.resolution
    k = np.rint((f - spec.frequencies[0]) / df).astype(int)
    out = f.copy()
    ok = (k >= 1) & (k <= spec.frequencies.size - 2)
    if not np.any(ok):
        return out
    la = np.log(np.maximum(spec.amplitude, np.finfo(float).tiny))
    lo, mid, hi = la[k[ok] - 1], la[k[ok]], la[k[ok] + 1]
    curv = lo - 2 * mid + hi
    d = np.where(curv < 0, 0.5 * (lo - hi) / np.where(curv < 0, curv, -1.0), 0.0)
    out[ok] = spec.frequencies[k[ok]] + np.clip(d, -0.5, 0.5) * df
    return out


def largest_peaks(spec: LineSpectrum, n: int = 3) -> np.ndarray:
    """The ``n`` highest local maxima of ``spec`` in its band (Hz, strongest first),
    whatever their level."""
    n = _checks.integer(n, "n", 1)
    f, a = spec.frequencies, spec.amplitude
    idx, _ = find_peaks(a)
    idx = idx[(f[idx] >= spec.band[0]) & (f[idx] <= spec.band[1])]
    return f[idx[np.argsort(a[idx])[::-1][:n]]]


def amplitude_at(f, amplitude, positions, *, tol_bins: int = 1) -> np.ndarray:
    """Largest ``amplitude`` within +/- ``tol_bins`` bins of each position (NaN outside
    ``f``)."""
    f = np.asarray(f, dtype=float)
    a = np.asarray(amplitude, dtype=float)
    tol_bins = _checks.integer(tol_bins, "tol_bins", 0)
    pos = np.atleast_1d(np.asarray(positions, dtype=float))
    df = f[1] - f[0]
    out = np.full(pos.shape, np.nan)
    for i, p in enumerate(pos):
        if not (f[0] <= p <= f[-1]):
            continue
        j = int(round((p - f[0]) / df))
        lo, hi = max(j - tol_bins, 0), min(j + tol_bins, f.size - 1)
        out[i] = float(np.max(a[lo:hi + 1]))
    return out


def _band(band, fs):
    try:
        lo, hi = (float(v) for v in band)
    except (TypeError, ValueError):
        raise ValueError(f"band = {band!r} must be (low, high) in Hz") from None
    if not (0 <= lo < hi <= fs / 2):
        raise ValueError(f"band = {band!r} Hz must satisfy 0 <= low < high <= fs/2 = {fs / 2:g}")
    return lo, hi


MIN_BINS = 4
"""A record must put at least this many bins between the closest distinct lines it is
read at (a cage sideband spacing): with the 4-term Blackman-Harris window's main lobe of
+/- 4 bins, 4 bins keep the lines apart at their -6 dB points."""


def check_resolution(n: int, fs: float, spacing_hz: float, spacing_name: str, *,
                     flag: str = "the record") -> None:
    """Refuse a record of ``n`` samples at ``fs`` that resolves lines ``spacing_hz`` apart
    with fewer than :data:`MIN_BINS` bins, naming the duration it needs."""
    T = n / fs
    need = MIN_BINS / spacing_hz
    if T < need * (1 - 1e-9):
        raise ValueError(f"{flag}: {T:.4g} s ({n} samples at {fs:g} Hz) gives {1 / T:.3g} Hz bins; "
                         f"the lines read are {spacing_hz:.4g} Hz apart ({spacing_name}) and need "
                         f"at least {MIN_BINS} bins between them: a record of >= {need:.4g} s "
                         f"({int(np.ceil(need * fs))} samples)")


def harmonic_share(x, fs: float, base: float, low: float = 0.5) -> tuple[float, float]:
    """Share of the power of ``x`` (above ``low`` Hz, Hann window) within one bin of the
    harmonics ``k base`` (k >= 1), and the share of the spectrum's bins those cover (the
    share a signal without that family would have by chance)."""
    from scipy.signal import get_window
    x = np.asarray(x, dtype=float)
    x = x - x.mean()
    p = np.abs(np.fft.rfft(x * get_window("hann", len(x)))) ** 2
    f = np.fft.rfftfreq(len(x), 1 / fs)
    k = np.round(f / base)
    near = (k >= 1) & (np.abs(f - k * base) <= f[1] - f[0])
    band = f > low
    return float(p[near & band].sum() / p[band].sum()), float(near[band].mean())
