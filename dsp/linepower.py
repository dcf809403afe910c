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
