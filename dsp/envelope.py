"""Step 5: Hilbert amplitude envelope, envelope spectrum and squared envelope spectrum.

``envelope`` is ``|x + j H(x)|`` (:func:`scipy.signal.hilbert`).  The spectra are the
one-sided amplitude spectra of the envelope (or of its square, the squared envelope
spectrum of Randall & Antoni) with the mean removed, so that a sinusoidal modulation
``A cos(2 pi f t)`` of the envelope shows as a line of height ``A`` at ``f``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import czt, get_window, hilbert

from . import _checks


def envelope(x, *, axis: int = -1) -> np.ndarray:
    """Amplitude envelope ``|analytic signal|`` of ``x``."""
    x = _checks.signal(x, "x", axis)
    return np.moveaxis(np.abs(hilbert(x, axis=-1)), -1, axis)


@dataclass
class Spectrum:
    """One-sided amplitude spectrum: ``frequencies`` (Hz), ``amplitude``; ``orders`` if a
    reference speed was given (frequency / reference)."""

    frequencies: np.ndarray
    amplitude: np.ndarray
    resolution: float
    orders: np.ndarray | None = None


def amplitude_spectrum(x, *, fs: float, window: str = "hann", resolution: float | None = None,
                       reference_hz: float | None = None, axis: int = -1,
                       grid_n: int | None = None):
    """One-sided amplitude spectrum of ``x`` (mean removed, window-corrected).

    Parameters
    ----------
    fs : float
        Sampling rate, Hz.
    window : str
        Window name for :func:`scipy.signal.get_window` (amplitude-corrected).
    resolution : float, optional
        Required frequency resolution, Hz; raises if the record is shorter than
        ``1 / resolution``.
    reference_hz : float, optional
        Reference speed (Hz) to express frequencies in orders.
    grid_n : int, optional
        Evaluate the spectrum on the grid of a record of ``grid_n`` samples (``k fs /
        grid_n``, ``grid_n // 2 + 1`` points) instead of its own: the windowed signal's
        transform sampled there by the chirp z-transform (:func:`scipy.signal.czt`), so
        that two records whose lengths differ a little are compared bin by bin at the
        same frequencies (a reference beside its record), not truncated or padded.

    Returns
    -------
    frequencies, amplitude, Spectrum
        ``f, a = spec.frequencies, spec.amplitude`` (scipy's "frequencies first").
    """
    fs = _checks.positive(fs, "fs")
    x = _checks.signal(x, "x", axis, min_length=4)
    n = x.shape[-1]
    df = fs / n       # the record's own resolution (also on another grid_n)
    if resolution is not None:
        resolution = _checks.positive(resolution, "resolution")
        if df > resolution * (1 + 1e-9):
            raise ValueError(f"x has {n} samples at fs = {fs} Hz, a resolution of {df:.4g} Hz; "
                             f"resolution = {resolution} Hz needs at least "
                             f"{int(np.ceil(fs / resolution))} samples")
    w = get_window(window, n)
    d = x - x.mean(axis=-1, keepdims=True)
    if grid_n is not None and (isinstance(grid_n, bool) or not (
            isinstance(grid_n, (int, np.integer)) and grid_n >= 4)):
        raise ValueError(f"grid_n = {grid_n!r} must be a whole number of samples >= 4")
    if grid_n is None or int(grid_n) == n:
        amp = np.abs(np.fft.rfft(d * w, axis=-1)) * 2.0 / np.sum(w)
        grid = n
    else:
        grid = int(grid_n)
        amp = np.abs(czt(d * w, m=grid // 2 + 1, w=np.exp(-2j * np.pi / grid), a=1.0,
                         axis=-1)) * 2.0 / np.sum(w)
    amp[..., 0] /= 2.0
    f = np.fft.rfftfreq(grid, 1.0 / fs)
    orders = None
    if reference_hz is not None:
        orders = f / _checks.positive(reference_hz, "reference_hz")
    spec = Spectrum(f, np.moveaxis(amp, -1, axis), df, orders)
    return f, spec.amplitude, spec


def envelope_spectrum(x, *, fs: float, squared: bool = False, **kw):
    """Spectrum of the envelope (``squared=True``: of the squared envelope).

    Returns ``(frequencies, amplitude, Spectrum)`` like :func:`amplitude_spectrum`.
    """
    env = envelope(x)
    if squared:
        env = env ** 2
    return amplitude_spectrum(env, fs=fs, **kw)
