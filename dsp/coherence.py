"""Magnitude-squared coherence read at characteristic positions (paper sec. 4.3).

``msc`` wraps :func:`scipy.signal.coherence` with an explicit segment length and
overlap that are never shrunk: a segment longer than the signal is an error.  The
chance level is the coherence that two independent signals exceed with probability
``alpha``: for ``K`` independent averages ``P(C > c) = (1 - c)^(K - 1)``, so
``c_alpha = 1 - alpha^(1/(K - 1))`` (Carter 1987); overlapping segments are converted to
an equivalent ``K`` with Welch's correlation correction for the window.

``fault_impact`` compares a combined-fault envelope signal with each single-fault
envelope signal: coherence at the single fault's own lines, counts above the "pass"
(0.65) and "outstanding" (0.85) thresholds, and a ranking: the larger share of
outstanding lines first, then of passing lines, then the higher mean coherence at the
lines.  Shares rather than raw counts, because faults have different numbers of lines
(a race fault with sidebands has five times the lines of one without); with
``normalize=False`` the raw counts rank, as the paper counted them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.signal import coherence, get_window

from . import _checks


@dataclass
class CoherenceResult:
    frequencies: np.ndarray
    coherence: np.ndarray
    n_segments: int
    n_effective: float
    chance_level: float
    alpha: float


def effective_averages(n_segments: int, nperseg: int, noverlap: int, window="hann") -> float:
    """Equivalent number of independent averages of a Welch estimate (Welch 1967)."""
    w = get_window(window, nperseg)
    step = nperseg - noverlap
    den = np.sum(w * w) ** 2
    s = 0.0
    for j in range(1, n_segments):
        shift = j * step
        if shift >= nperseg:
            break
        rho = np.sum(w[:nperseg - shift] * w[shift:]) ** 2 / den
        s += (1 - j / n_segments) * rho
    return n_segments / (1 + 2 * s)


def msc(x, y, *, fs: float, nperseg: int, noverlap: int, window: str = "hann",
        alpha: float = 0.05) -> CoherenceResult:
    """Magnitude-squared coherence of ``x`` and ``y`` with its chance level.

    Parameters
    ----------
    fs : float
        Sampling rate, Hz.
    nperseg, noverlap : int
        Segment length and overlap (samples); explicit, never adjusted.
    alpha : float
        Significance of the chance level (default 5 %).

    Returns
    -------
    CoherenceResult
        ``frequencies`` first, as scipy.
    """
    fs = _checks.positive(fs, "fs")
    x = _checks.signal(x, "x", min_length=4)
    y = _checks.signal(y, "y", min_length=4)
    if x.ndim != 1 or y.ndim != 1 or x.size != y.size:
        raise ValueError(f"x and y must be 1-D of equal length, got {x.shape} and {y.shape}")
    nperseg = _checks.integer(nperseg, "nperseg", 4)
    if nperseg > x.size:
        raise ValueError(f"nperseg = {nperseg} is longer than the signals ({x.size} samples)")
    noverlap = _checks.integer(noverlap, "noverlap", 0, nperseg - 1)
    _checks.fraction(alpha, "alpha", 0.0, 1.0, closed_high=False)
    f, c = coherence(x, y, fs=fs, window=window, nperseg=nperseg, noverlap=noverlap)
    k = 1 + (x.size - nperseg) // (nperseg - noverlap)
    if k < 2:
        raise ValueError(f"nperseg = {nperseg}, noverlap = {noverlap} give {k} segment of "
                         f"{x.size} samples; coherence needs at least 2 averages")
    k_eff = effective_averages(k, nperseg, noverlap, window)
    level = 1.0 - alpha ** (1.0 / (k_eff - 1.0)) if k_eff > 1 else 1.0
    return CoherenceResult(f, c, k, float(k_eff), float(level), alpha)


@dataclass
class PositionReading:
    name: str
    positions_hz: np.ndarray
    values: np.ndarray
    above: dict
    mean: float


def read_positions(res: CoherenceResult, positions, *, name: str = "", thresholds=(0.65, 0.85),
                   tolerance_bins: int = 1) -> PositionReading:
    """Coherence at the given frequencies (max within +/- ``tolerance_bins`` bins)."""
    pos = np.atleast_1d(np.asarray(positions, dtype=float))
    f, c = res.frequencies, res.coherence
    df = f[1] - f[0]
    tb = _checks.integer(tolerance_bins, "tolerance_bins", 0)
    vals = []
    used = []
    for p in pos:
        if p <= 0 or p > f[-1]:
            continue
        i = int(round(p / df))
        lo, hi = max(i - tb, 0), min(i + tb, f.size - 1)
        vals.append(float(np.max(c[lo:hi + 1])))
        used.append(p)
    vals = np.asarray(vals)
    above = {float(t): int(np.count_nonzero(vals > t)) for t in thresholds}
    return PositionReading(name, np.asarray(used), vals, above,
                           float(vals.mean()) if vals.size else 0.0)


@dataclass
class ImpactRanking:
    readings: list
    order: list = field(default_factory=list)
    coherences: dict = field(default_factory=dict)


def fault_impact(combined, singles: dict, positions: dict, *, fs: float, nperseg: int,
                 noverlap: int, thresholds=(0.65, 0.85), tolerance_bins: int = 1,
                 alpha: float = 0.05, normalize: bool = True) -> ImpactRanking:
    """Rank single faults by their coherence with the combined fault at their own lines.

    Parameters
    ----------
    combined : array
        Envelope signal of the combined fault.
    singles : dict
        ``{name: envelope signal}`` of each single fault.
    positions : dict
        ``{name: characteristic line frequencies (Hz)}`` of each single fault.
    """
    if set(singles) != set(positions):
        raise ValueError(f"singles {sorted(singles)} and positions {sorted(positions)} must name "
                         "the same faults")
    th = sorted(float(t) for t in thresholds)
    readings, cohs = [], {}
    for name, sig in singles.items():
        res = msc(combined, sig, fs=fs, nperseg=nperseg, noverlap=noverlap, alpha=alpha)
        cohs[name] = res
        readings.append(read_positions(res, positions[name], name=name, thresholds=th,
                                       tolerance_bins=tolerance_bins))
    def key(r):
        n = max(len(r.values), 1) if normalize else 1
        return tuple(r.above[t] / n for t in reversed(th)), r.mean

    order = [r.name for r in sorted(readings, key=key, reverse=True)]
    return ImpactRanking(readings, order, cohs)
