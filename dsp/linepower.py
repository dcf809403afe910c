"""The power of a set of lines above a spectrum's noise floor, with its variance: a
feature read the same way in a measured record and in simulated ones (the severity
estimate, :mod:`epicycle.severity`).  Model-free: works on any amplitude spectrum.

For each line the power of the bins within :data:`LINE_BINS` of it less the noise power
under them (the median of the bins within :data:`BACKGROUND_BINS` of it, the lines' own
:data:`GUARD_BINS` left out, over the expected median of as many unit exponentials,
:func:`expected_median`: the power of a spectrum bin of noise is exponentially
distributed), summed over the lines.  Subtracting the noise mean makes the sum an
unbiased estimate of the lines' power under additive noise; its variance is
``sum(2 a_i^2 s_i^2 + s_i^4)`` per bin (line power ``a_i^2``, noise power ``s_i^2``: a line
plus complex Gaussian noise), times :data:`NOISE_CORRELATION` for the neighbouring bins of
a line.
"""

from __future__ import annotations

import math

import numpy as np

BACKGROUND_BINS = 25
"""Half-width (bins) of the window in which a line's noise power is read."""
GUARD_BINS = 2
"""Bins on each side of a line left out of every line's noise window."""
LINE_BINS = 1
"""Bins on each side of a line's nearest bin summed into its power."""
NOISE_CORRELATION = 1.5
"""Variance factor of a sum of ``2 LINE_BINS + 1`` neighbouring bins of a Hann-windowed
spectrum over independent bins: power correlation 1/4 at one bin, 1/36 at two (the
squared correlation of the window's spectral kernel), ``(3 + 4/4 + 2/36) / 3``."""


def expected_median(m: int) -> float:
    """The expected sample median of ``m`` independent unit exponentials (the order
    statistics' means, ``E X_(k) = sum_{i=m-k+1}^{m} 1/i``): what a spectrum's median over
    ``m`` noise bins is of their mean power (``ln 2`` as ``m`` grows; 1.6 % above it at
    ``m = 46``, which dividing by ``ln 2`` would leave as a bias)."""
    def order_mean(k):
        return float(sum(1.0 / i for i in range(m - k + 1, m + 1)))
    if m % 2:
        return order_mean((m + 1) // 2)
    return 0.5 * (order_mean(m // 2) + order_mean(m // 2 + 1))


def line_power(f, spectrum, lines_hz) -> tuple[float, float, int]:
    """``(power, variance, lines)``: the lines' power above the noise (module docstring,
    step 1) in an amplitude spectrum ``spectrum`` at frequencies ``f`` (Hz, uniform): for
    each of ``lines_hz`` the bins within :data:`LINE_BINS` of its nearest bin (a line off
    a bin's centre spreads over its neighbours: the window's scalloping is summed back
    in; each bin counted once; lines outside ``(0, f[-1])`` left out)."""
    f = np.asarray(f, dtype=float)
    p = np.asarray(spectrum, dtype=float) ** 2
    df = f[1] - f[0]
    n = p.size
    centres = sorted({int(round(h / df)) for h in lines_hz if 0 < h < f[-1]})
    centres = [b for b in centres if LINE_BINS < b < n - LINE_BINS]
    guard = np.zeros(n, dtype=bool)
    for b in centres:
        guard[max(0, b - GUARD_BINS):b + GUARD_BINS + 1] = True
    taken = set()
    total = var = 0.0
    for b in centres:
        own = [k for k in range(b - LINE_BINS, b + LINE_BINS + 1) if k not in taken]
        if not own:
            continue
        taken.update(own)
        lo, hi = max(1, b - BACKGROUND_BINS), min(n, b + BACKGROUND_BINS + 1)
        window = p[lo:hi][~guard[lo:hi]]
        if window.size < 5:   # crowded by lines: the wider window's bins off the lines
            lo, hi = max(1, b - 4 * BACKGROUND_BINS), min(n, b + 4 * BACKGROUND_BINS + 1)
            window = p[lo:hi][~guard[lo:hi]]
            if window.size < 5:
                window = p[lo:hi]
        noise = float(np.median(window)) / expected_median(window.size)
        excess = float(p[own].sum()) - len(own) * noise
        total += excess
        # a line plus complex Gaussian noise, per bin; neighbouring bins of a Hann
        # spectrum are correlated (power correlation 1/4 at one bin): NOISE_CORRELATION
        var += NOISE_CORRELATION * (2.0 * max(excess, 0.0) * noise + len(own) * noise ** 2)
    return total, var, len(centres)


TEMPLATE_BINS = 1000
"""How many bins a model-matched test reads (:func:`matched_power_test`): those where the
template's change of power is largest against the noise."""
PREDICTED_SD = 3.0
"""A template predicts a line at a bin where the power it adds there is this many
standard deviations of the record-less-reference difference (:func:`predicted_lines`)."""


def noise_power(power, half_width: int = BACKGROUND_BINS):
    """Each bin's noise power: the median of the ``2 half_width + 1`` bins around it over
    :func:`expected_median` of as many unit exponentials (a line among them moves a
    median little)."""
    from scipy.ndimage import median_filter
    p = np.asarray(power, dtype=float)
    m = 2 * half_width + 1
    return median_filter(p, size=m, mode="nearest") / expected_median(m)


def pair_noise(power, reference):
    """The noise power per bin of a record's and its reference's power spectra: from
    both (a weight from one alone biases the difference), each's median read as an
    exponential's (the mean of two spectra is not exponential: its median is 21 %
    higher, which cost a quarter of the statistic)."""
    return 0.5 * (noise_power(np.asarray(power, dtype=float))
                  + noise_power(np.asarray(reference, dtype=float)))


def predicted_lines(change, healthy, noise, bins_at, *, sd: float = None):
    """Which of the bins ``bins_at`` (indices) a template predicts a line at: the
    predicted change of power there, within one bin, is ``sd`` (default
    :data:`PREDICTED_SD`) standard deviations of the record-less-reference difference
    (:func:`matched_power_test`'s ``v``) or more."""
    sd = PREDICTED_SD if sd is None else float(sd)
    c = np.asarray(change, dtype=float)
    h = np.maximum(np.asarray(healthy, dtype=float), 0.0)
    s = np.asarray(noise, dtype=float)
    v = 2.0 * s ** 2 + 4.0 * h * s
    ratio = np.zeros_like(c)
    ok = v > 0
    ratio[ok] = c[ok] / np.sqrt(v[ok])
    out = []
    for i in bins_at:
        lo, hi = max(int(i) - 1, 0), min(int(i) + 2, c.size)
        out.append(bool(lo < hi and np.max(ratio[lo:hi]) >= sd))
    return out


def matched_power_test(power, reference, change, healthy, *, bins: int = TEMPLATE_BINS,
                       noise=None):
    """``(z, bins)``: a model-matched test of a power spectrum against a reference's.

    ``change`` is the power a fault is predicted to add per bin (a simulated faulty record's
    power spectrum less the healthy one's, ``healthy``: noise-free, the record's length and
    rate); ``power`` and ``reference`` are the record's and its healthy reference's power
    spectra (squared amplitude spectra, the same bins).  Per bin, the difference
    ``P - R`` has under no fault mean 0 and variance ``v = 2 s^2 + 4 H s`` (``s`` the
    noise power, the mean of the two spectra's :func:`noise_power`; ``H`` the healthy line power: a
    line plus complex Gaussian noise, twice), times :data:`NOISE_CORRELATION` for a Hann
    window's neighbouring bins; the statistic weights it by the predicted change,
    ``z = sum(c (P - R) / v) / sqrt(NOISE_CORRELATION sum(c^2 / v))`` over the ``bins``
    bins of largest ``c^2 / v``: about standard normal without the fault, and with it
    centred on ``sqrt(sum(c^2 / v))`` times the fault's size relative to the template's
    (power-domain matched filter: phase-free, so a record needs no common angular origin
    with the simulation).  ``noise``: :func:`pair_noise` of ``power`` and ``reference``
    when the caller has it (several templates against one record)."""
    p = np.asarray(power, dtype=float)
    r = np.asarray(reference, dtype=float)
    c = np.asarray(change, dtype=float)
    h = np.maximum(np.asarray(healthy, dtype=float), 0.0)
    if not (p.shape == r.shape == c.shape == h.shape):
        raise ValueError(f"power spectra of different lengths: {p.shape}, {r.shape}, "
                         f"{c.shape}, {h.shape}")
    s = pair_noise(p, r) if noise is None else np.asarray(noise, dtype=float)
    v = 2.0 * s ** 2 + 4.0 * h * s
    ok = v > 0
    score = np.zeros_like(c)
    score[ok] = c[ok] ** 2 / v[ok]
    score[0] = 0.0
    k = min(int(bins), int(np.count_nonzero(score)))
    if k == 0:
        return 0.0, 0
    idx = np.argpartition(score, -k)[-k:]
    norm = math.sqrt(NOISE_CORRELATION * float(np.sum(score[idx])))
    z = float(np.sum(c[idx] * (p[idx] - r[idx]) / v[idx])) / norm
    return z, k
