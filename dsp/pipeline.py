"""Step 6: the whole benchmark pipeline in one call (paper appendix, Fig. A1).

linear prediction -> MED -> band isolation (EMD + IMF selection, or the kurtogram) ->
Hilbert envelope -> envelope spectrum.  Every step can be switched off (``False``) or
replaced by a callable with the same signature; every intermediate result is returned,
so the paper's Fig. 4 can be drawn from it (:func:`epicycle.dsp.plots.plot_pipeline`).

MED (a cubic update) and EMD (splines through extrema) are nonlinear in the samples: a
component at ``f`` near the Nyquist frequency makes products at ``2 f`` or ``f1 + f2``
that fold back around ``fs``.  On the 10 kHz carrier IAS of the study the 12th and 13th
mesh harmonics (4.4 and 4.8 kHz) fold to ``|27 f_mesh - fs| = 73.5 Hz`` and its
harmonics, which then dominate the envelope; at ``fs = 12 kHz`` the same products land at
``|33 f_mesh - fs| = 132.4 Hz``.  ``oversample = q`` runs the nonlinear steps (MED, band
isolation, envelope) at ``q fs`` (:func:`scipy.signal.resample_poly`) and brings the
results back to ``fs``; ``q = 2`` leaves room for every sum of two in-band components.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.signal import resample_poly

from . import _checks
from .emd import emd as _emd
from .emd import select_imf
from .envelope import amplitude_spectrum, envelope
from .kurtogram import kurtogram
from .med import med as _med
from .prediction import linear_prediction


@dataclass
class PipelineResult:
    """Every intermediate of the pipeline (``None`` where a step was skipped)."""

    fs: float
    raw: np.ndarray
    residual: np.ndarray | None = None
    lp: object = None
    med: object = None
    deconvolved: np.ndarray | None = None
    emd: object = None
    selection: object = None
    kurtogram: object = None
    band: np.ndarray | None = None
    envelope: np.ndarray | None = None
    frequencies: np.ndarray | None = None
    spectrum: np.ndarray | None = None
    squared_spectrum: np.ndarray | None = None
    timings: dict = field(default_factory=dict)


def benchmark(x, *, fs: float, lp=True, med=True, band="emd", lp_options=None,
              med_options=None, emd_options=None, kurtogram_options=None,
              reference=None, resolution: float | None = None, oversample: int = 1,
              axis: int = -1) -> PipelineResult:
    """Run the benchmark envelope pipeline on ``x``.

    Parameters
    ----------
    x : array_like, 1-D
    fs : float
        Sampling rate, Hz.
    lp, med : bool or callable
        Linear prediction and minimum entropy deconvolution; a callable ``f(x)``
        returning an array replaces the step.
    band : {"emd", "kurtogram", None} or callable
        How the impulsive band is isolated.
    reference : array_like, optional
        Healthy signal on which the linear-prediction model is fitted.
    resolution : float, optional
        Required envelope-spectrum resolution, Hz (raises if ``x`` is too short).
    oversample : int
        Run MED, the band isolation and the envelope at ``oversample * fs`` (see the
        module docstring; 1: at ``fs``).  The MED filter keeps its duration (its length
        is scaled).  Returned signals are at ``fs``.
    """
    fs = _checks.positive(fs, "fs")
    x = _checks.signal(x, "x", axis, min_length=64)
    if x.ndim != 1:
        raise ValueError(f"x must be 1-D, got shape {x.shape}")
    if resolution is not None and fs / x.size > resolution * (1 + 1e-9):
        raise ValueError(f"x ({x.size} samples at {fs} Hz) is too short for resolution = "
                         f"{resolution} Hz; it needs {int(np.ceil(fs / resolution))} samples")
    if band not in ("emd", "kurtogram", None, False) and not callable(band):
        raise ValueError(f"band = {band!r} must be 'emd', 'kurtogram', None or a callable")
    q = _checks.integer(oversample, "oversample", 1, 16)
    out = PipelineResult(fs=fs, raw=x)
    tm = out.timings
    sig = x - x.mean()
    t0 = time.perf_counter()
    if callable(lp):
        sig = np.asarray(lp(sig), dtype=float)
        out.residual = sig
    elif lp:
        out.lp = linear_prediction(sig, reference=reference, **(lp_options or {}))
        sig = out.residual = out.lp.residual
    tm["linear prediction"] = time.perf_counter() - t0
    n = sig.size

    def down(y):  # a signal at q fs back to fs (anti-aliased), length n
        return y if q == 1 else resample_poly(y, 1, q)[:n]

    fs_work = q * fs
    if q > 1:
        sig = resample_poly(sig, q, 1)
    t0 = time.perf_counter()
    if callable(med):
        sig = np.asarray(med(sig), dtype=float)
        out.deconvolved = down(sig)
    elif med:
        opts = dict(med_options or {})
        opts["filter_length"] = opts.get("filter_length", 30) * q
        out.med = _med(sig, **opts)
        sig = out.med.filtered
        out.deconvolved = down(sig)
    tm["MED"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    if callable(band):
        sig = np.asarray(band(sig), dtype=float)
    elif band == "emd":
        out.emd = _emd(sig, **(emd_options or {}))
        tm["EMD"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        out.selection = select_imf(out.emd.imfs, sig)
        sig = out.selection.imf
        tm["IMF selection"] = time.perf_counter() - t0
    elif band == "kurtogram":
        out.kurtogram = kurtogram(sig, fs=fs_work, **(kurtogram_options or {}))
        sig = out.kurtogram.filtered
        tm["kurtogram"] = time.perf_counter() - t0
    out.band = down(sig)
    t0 = time.perf_counter()
    out.envelope = down(envelope(sig))
    f, a, _ = amplitude_spectrum(out.envelope, fs=fs)
    _, a2, _ = amplitude_spectrum(out.envelope ** 2, fs=fs)
    out.frequencies, out.spectrum, out.squared_spectrum = f, a, a2
    tm["envelope + spectra"] = time.perf_counter() - t0
    return out
