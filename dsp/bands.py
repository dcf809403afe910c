"""Fault bands from characteristic frequencies, per-band metrics and a fault ranking.

A fault is described by its characteristic frequency ``f`` and, optionally, a
modulation frequency ``s``: its lines sit at ``k f + l s`` (``k = 1..harmonics``,
``|l| <= sidebands``), e.g. ``k BPFO^c +/- l f_o`` for a rotating outer race.  Slip moves
the real lines up to a few percent below the kinematic values, by the same factor for
every harmonic.  The search is therefore a harmonic comb: the factor ``beta`` in
``[1 - tol, 1 + tol]`` (steps of a fraction of a bin at the top harmonic) that maximises
the sum over ``k`` of the normalised amplitude at ``k beta f`` (+/- one bin) locates the
lines; a peak that does not sit on a common comb (a shaft harmonic next to one
harmonic only) does not count.

Per band: the peak amplitude, its location, the median of the spectrum in a
neighbourhood (``median_width_hz`` on each side, the band itself excluded), and the
ratio peak / median in dB.  The fault **score** is the mean of that ratio over the
central lines ``l = 0`` of the first ``harmonics`` harmonics; a fault is **detected**
when its score reaches ``threshold_db`` (default :data:`DETECTION_DB` = 15 dB: the
central lines stand on average 5.6 times above the local median amplitude).  On the
CWRU records the healthy record 97 scores at most 10.4 dB and the inner- and outer-race
records about 40 dB (tests/test_dsp_cwru.py); noise alone gives 5-8 dB.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import _checks

DETECTION_DB = 15.0
"""Default detection threshold of a fault score, dB (see the module docstring)."""


@dataclass(frozen=True)
class FaultSpec:
    """A candidate fault: name, characteristic and modulation frequencies (Hz)."""

    name: str
    frequency: float
    modulation: float = 0.0
    harmonics: int = 3
    sidebands: int = 0

    def lines(self):
        """``[(k, l, centre_hz)]`` of the fault's lines."""
        return [(k, l, k * self.frequency + l * self.modulation)
                for k in range(1, self.harmonics + 1)
                for l in range(-self.sidebands, self.sidebands + 1)
                if k * self.frequency + l * self.modulation > 0]


@dataclass
class BandMetric:
    fault: str
    k: int
    l: int
    centre_hz: float
    peak_hz: float
    peak: float
    median: float
    ratio_db: float


@dataclass
class FaultScore:
    fault: str
    score: float
    frequency_hz: float
    detected: bool
    bands: list = field(default_factory=list)


def band_metrics(f, amplitude, fault: FaultSpec, *, tolerance: float = 0.02,
                 median_width_hz: float | None = None) -> list[BandMetric]:
    """Metrics of every line of ``fault`` in the spectrum ``(f, amplitude)``."""
    f = np.asarray(f, dtype=float)
    a = _checks.signal(amplitude, "amplitude", min_length=8)
    if a.ndim != 1 or f.shape != a.shape:
        raise ValueError(f"f and amplitude must be 1-D of equal length, got {f.shape}, {a.shape}")
    _checks.fraction(tolerance, "tolerance", 0.0, 0.5)
    _checks.positive(fault.frequency, f"{fault.name}.frequency")
    df = f[1] - f[0]
    width = median_width_hz if median_width_hz is not None else max(20 * df,
                                                                     0.5 * fault.frequency)
    _checks.positive(width, "median_width_hz")
    k_max = fault.harmonics
    step = 0.5 * df / (k_max * fault.frequency)
    betas = np.arange(1 - tolerance, 1 + tolerance + step / 2, step) if tolerance > 0 \
        else np.array([1.0])
    norm = a / max(float(np.median(a[f > 0])), 1e-300)

    def peak_near(c):
        i = int(round(c / df))
        lo, hi = max(i - 1, 1), min(i + 1, f.size - 1)
        j = lo + int(np.argmax(a[lo:hi + 1]))
        return j

    comb = np.zeros(betas.size)
    for k in range(1, k_max + 1):
        idx = np.rint(k * fault.frequency * betas / df).astype(int)
        ok = idx < f.size - 1
        vals = np.zeros(betas.size)
        for off in (-1, 0, 1):
            ii = np.clip(idx + off, 1, f.size - 1)
            vals = np.maximum(vals, np.where(ok, norm[ii], 0.0))
        comb += vals
    beta = float(betas[int(np.argmax(comb))])
    out = []
    for k, l, c in fault.lines():
        centre = k * fault.frequency * beta + l * fault.modulation
        if centre + df > f[-1]:
            continue
        i = peak_near(centre)
        band = np.abs(f - centre) <= 1.5 * df
        near = (np.abs(f - centre) <= width) & ~band & (f > 0)
        med = float(np.median(a[near])) if np.any(near) else float(np.median(a))
        ratio = 20 * np.log10(a[i] / med) if med > 0 and a[i] > 0 else 0.0
        out.append(BandMetric(fault.name, k, l, c, float(f[i]), float(a[i]), med, float(ratio)))
    return out


def rank_faults(f, amplitude, faults, *, tolerance: float = 0.02, threshold_db: float = DETECTION_DB,
                median_width_hz: float | None = None) -> list[FaultScore]:
    """Score and rank candidate faults (best first); see the module docstring."""
    if not faults:
        raise ValueError("faults is empty")
    res = []
    for fs_ in faults:
        bands = band_metrics(f, amplitude, fs_, tolerance=tolerance,
                             median_width_hz=median_width_hz)
        central = [b for b in bands if b.l == 0]
        if not central:
            raise ValueError(f"fault {fs_.name}: no line of {fs_.frequency:.4g} Hz lies inside "
                             f"the spectrum (0..{f[-1]:.4g} Hz)")
        score = float(np.mean([b.ratio_db for b in central]))
        first = min(central, key=lambda b: b.k)
        res.append(FaultScore(fs_.name, score, first.peak_hz, score >= threshold_db, bands))
    res.sort(key=lambda r: r.score, reverse=True)
    return res
