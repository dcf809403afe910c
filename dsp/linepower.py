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


def pair_noise(power, reference, *, parts: bool = False):
    """The noise power per bin of a record's and its reference's power spectra: from
    both (a weight from one alone biases the difference), each's median read as an
    exponential's (the mean of two spectra is not exponential: its median is 21 %
    higher, which cost a quarter of the statistic).  ``parts``: also each spectrum's own
    (:func:`noise_power`), ``(noise, (record's, reference's))``, for
    :func:`matched_power_test`'s ``levels``."""
    rec = noise_power(np.asarray(power, dtype=float))
    ref = noise_power(np.asarray(reference, dtype=float))
    noise = 0.5 * (rec + ref)
    return (noise, (rec, ref)) if parts else noise


FLOOR_BINS = 200
"""Half-width (bins) of the window over which the reference's noise-only bins are
averaged into the floor a quiet bin's power is read against (:func:`quiet_floor`): wide,
so that the floor's own error, shared by the bins of one window, stays small beside a
bin's (a mean of ~400 bins is 5 % off)."""
QUIET_HEALTHY = 0.01
"""A bin is quiet where the template's healthy power is below this fraction of the
noise (the model decides, not the reference's level: a choice by the reference's own
bins would keep out its high noise and leave the statistic biased, measured 0.4-1.2
standard deviations low on the detection twins with a 3-times-the-noise rule) ..."""
FLOOR_OUTLIER = 10.0
"""... and the reference at the bin and its two neighbours below this many times the
noise power (a line the model does not have; pure noise exceeds it with probability
4.5e-5 a bin).  The floor is the mean of such reference bins (the mean of what is
left is the noise's, 0.05 % low)."""
FLOOR_LEVEL = 1.5
"""How far a local noise power (a 51-bin median) may stand from the floor for a bin to be
read against the floor (:func:`quiet_floor`): about two standard errors of that median
(20 % each); 10-14 % of the bins of pure coloured noise fall outside it."""


def quiet_floor(reference, healthy, record=None, *, levels=None):
    """``(quiet, floor, weight)``: the bins where the reference is noise alone, the noise
    floor to read a record's power against there, and an independent estimate of it for
    the statistic's weights.

    *floor*: the mean of the reference's bins where the template's healthy power is
    below :data:`QUIET_HEALTHY` of the reference's noise power (:func:`noise_power`) and
    the reference below :data:`FLOOR_OUTLIER` of it, within :data:`FLOOR_BINS` of each
    bin, over the bins of index 0 mod 4; *weight*: the same over those of index 2 mod 4
    (two bins apart: a Hann spectrum's power correlation there is 1/36).  *quiet*: such
    a bin whose neighbours are below :data:`FLOOR_OUTLIER` of the noise too, where the
    reference's local noise power is the floor's within :data:`FLOOR_LEVEL` (a spectrum
    whose level changes within the floor's window is read as it was) and, with
    ``record``, the record's local noise power is not above the floor by more than
    :data:`FLOOR_LEVEL` (measured: an outer spall's impacts raise the top sensor's
    spectrum 25-fold around 985 Hz, where a ring crack's template has little power; read
    against the reference's floor there, the ring crack stood z = 412 on that record).
    Every choice is the reference's or the model's but the last, a median of 51 of the
    record's bins.

    A mean, not a median: the median of a spectrum with lines stands above its noise (it
    cost the statistic about one standard deviation on the gearbox's records), and a
    mean of bins chosen by the model's healthy lines, not by their own level, is the
    noise's.  Two estimates from disjoint bins: ``c (P - F) / F^2`` with one ``F`` is
    biased by ``2 var(F) / F`` a bin (``E 1/F^2`` against ``E 1/F``: 0.2 standard
    deviations over 1000 bins), with ``F`` and ``G`` independent it is not.  Where fewer
    than 25 such bins of either set are near, no bin is quiet.  ``levels``: the record's
    and the reference's :func:`noise_power` when the caller has them (several templates
    against one record: the medians are most of the cost)."""
    from scipy.ndimage import maximum_filter1d, uniform_filter1d
    r = np.asarray(reference, dtype=float)
    h = np.maximum(np.asarray(healthy, dtype=float), 0.0)
    s = noise_power(r) if levels is None else np.asarray(levels[1], dtype=float)
    clear = h < QUIET_HEALTHY * s
    use = clear & (r < FLOOR_OUTLIER * s)
    m = 2 * FLOOR_BINS + 1
    index = np.arange(r.size) % 4
    means, enough = [], np.ones(r.size, dtype=bool)
    for phase in (0, 2):
        u = use & (index == phase)
        count = uniform_filter1d(u.astype(float), m, mode="nearest") * m
        total = uniform_filter1d(np.where(u, r, 0.0), m, mode="nearest") * m
        enough &= count >= 25
        means.append(np.where(count >= 25, total / np.maximum(count, 1.0), s))
    g = means[1]
    level = (s < FLOOR_LEVEL * g) & (s * FLOOR_LEVEL > g)
    if record is not None or levels is not None:
        rec = noise_power(np.asarray(record, dtype=float)) if levels is None else levels[0]
        level &= np.asarray(rec, dtype=float) < FLOOR_LEVEL * g
    quiet = clear & (maximum_filter1d(r, size=3, mode="nearest") < FLOOR_OUTLIER * s) \
        & enough & level
    return quiet, means[0], g


HEALTHY_LINES = 5
"""How many of the healthy spectrum's strongest lines :func:`level_ratio` compares."""


def level_ratio(power, reference, healthy, noise, *, count: int = HEALTHY_LINES):
    """``(ratio, sd)``: how much stronger a record's power spectrum is than its
    reference's at the ``count`` strongest lines of a healthy spectrum (``healthy``,
    e.g. the model's healthy run at the record's operating point; its local maxima above
    the first bins), the exponential of the inverse-variance mean of the lines' log power
    ratios (each line the bins within :data:`LINE_BINS` of it), and the standard deviation
    of that log: from the noise (``noise``, per bin: a line's relative variance ``2
    NOISE_CORRELATION s^2 / P`` in each spectrum), or the standard error of the lines'
    log ratios where that is larger.  A ratio away from 1 beyond the
    noise says the record and the reference differ at the machine's strongest lines: a
    reference at another load (the 50 rad/s twin against the same machine at 72 N m:
    1.17-1.39 at 0 and +10 dB), or the fault itself where those lines are its own (a 10 um
    inner spall on the carrier IAS of another gearbox: 0.73), which is why the diagnosis
    does not refuse a reference by it (docs/results.md, "what present means", item 17)."""
    p = np.asarray(power, dtype=float)
    r = np.asarray(reference, dtype=float)
    h = np.asarray(healthy, dtype=float)
    s = np.asarray(noise, dtype=float)
    if not (p.shape == r.shape == h.shape == s.shape) or p.ndim != 1:
        raise ValueError(f"power, reference, healthy and noise must be 1-D of one length, "
                         f"got {p.shape}, {r.shape}, {h.shape}, {s.shape}")
    if not (isinstance(count, int) and count >= 1):
        raise ValueError(f"count = {count!r} must be a whole number >= 1")
    w = LINE_BINS
    peaks = np.flatnonzero((h[1:-1] > h[:-2]) & (h[1:-1] >= h[2:])) + 1
    peaks = peaks[(peaks > 2 * w + 1) & (peaks < h.size - w - 1)]
    peaks = peaks[np.argsort(h[peaks])[::-1][:count]]
    return _log_mean_ratio(p, r, s, peaks)


def _log_mean_ratio(p, r, s, peaks):
    """:func:`level_ratio`'s ``(ratio, sd)`` at the line bins ``peaks``."""
    w = LINE_BINS
    logs, var = [], []
    for i in peaks:
        a, b = p[i - w:i + w + 1].sum(), r[i - w:i + w + 1].sum()
        n2 = s[i - w:i + w + 1].mean()
        if a <= 0 or b <= 0:
            continue
        logs.append(math.log(a / b))
        var.append(2.0 * NOISE_CORRELATION * n2 * (1.0 / a + 1.0 / b))
    if not logs:
        return 1.0, math.inf
    wts = 1.0 / np.maximum(np.asarray(var), 1e-300)
    mean = float(np.sum(wts * np.asarray(logs)) / np.sum(wts))
    sd = float(math.sqrt(1.0 / np.sum(wts)))
    if len(logs) > 1:
        # the lines' own scatter, where larger: a load moves them together, while the
        # noise, the reference's selection of its peaks and a fault's changes move them
        # apart (an 8 um race waviness at -10 dB on the IAS read 1.19 at 5.2 noise
        # standard deviations, 1.4 of its scatter's)
        sd = max(sd, float(np.std(logs, ddof=1) / math.sqrt(len(logs))))
    return math.exp(mean), sd


LEVEL_LINES = 8
"""How many of the candidate lines :func:`level_ratio_at` compares."""


def level_ratio_at(power, reference, noise, bins, *, count: int = LEVEL_LINES):
    """``(ratio, sd, used)``: :func:`level_ratio` at the ``count`` strongest of the
    candidate line bins ``bins`` (indices; e.g. a machine's mesh harmonics and their
    sidebands, which the caller's kinematics give), chosen by the record's and the
    reference's power together (a choice by either one alone would bias the ratio
    towards it), and the bins used, strongest first.  ``(1.0, inf, [])`` where no
    candidate lies inside the spectrum."""
    p = np.asarray(power, dtype=float)
    r = np.asarray(reference, dtype=float)
    s = np.asarray(noise, dtype=float)
    if not (p.shape == r.shape == s.shape) or p.ndim != 1:
        raise ValueError(f"power, reference and noise must be 1-D of one length, got "
                         f"{p.shape}, {r.shape}, {s.shape}")
    if not (isinstance(count, int) and count >= 1):
        raise ValueError(f"count = {count!r} must be a whole number >= 1")
    w = LINE_BINS
    cand = np.unique(np.asarray(bins, dtype=int))
    cand = cand[(cand > 2 * w + 1) & (cand < p.size - w - 1)]
    if cand.size == 0:
        return 1.0, math.inf, []
    both = np.array([p[i - w:i + w + 1].sum() + r[i - w:i + w + 1].sum() for i in cand])
    top = cand[np.argsort(both)[::-1][:count]]
    ratio, sd = _log_mean_ratio(p, r, s, top)
    return ratio, sd, [int(i) for i in top]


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


def _difference(p, r, h, s, one_sided: bool = True, levels=None):
    """``(d, v)``: the record's power less the reference's per bin and its variance
    without a fault, as :func:`matched_power_test` reads them (``s`` the noise power,
    ``h`` the model's healthy power)."""
    v = 2.0 * s ** 2 + 4.0 * h * s
    d = p - r
    if one_sided:
        quiet, fl, weight = quiet_floor(r, h, p, levels=levels)
        # a line the reference has and the model not: its power (the reference's
        # excess) in the difference's variance, as the model's healthy lines are
        # (where it stands FLOOR_OUTLIER over the noise: a weight chosen by the
        # reference's own noise would bias the difference)
        line = (r >= FLOOR_OUTLIER * s) & (h < QUIET_HEALTHY * s)
        v = np.where(line, np.maximum(v, 2.0 * s ** 2 + 4.0 * (r - s) * s), v)
        v = np.where(quiet, weight ** 2, v)
        d = np.where(quiet, p - fl, d)
    return d, v


CHANGE_BINS = 20
"""How many of the record's strongest changes over its reference a winning template must
account for (:func:`strongest_changes`, :func:`explained_changes`)."""
CHANGE_FALSE = 0.01
"""Expected number of bins of a record that noise alone puts over the threshold of
:func:`strongest_changes` by its tail bound; measured on noise alone, 2-4 % of records
have one such bin (300 realisations at 20001 and 80001 bins: the floor's spread is
estimated, which makes the tail heavier than the bound) and none has :data:`CHANGE_MIN`."""
CHANGE_MIN = 3
"""Fewer significant changes than this and a template's share of them is not read (a
weak fault's changes are all below the threshold: the matched statistic alone decides)."""
EXPLAINED = 0.5
"""The share of the record's strongest changes a template must put power at (within a
bin, :func:`predicted_lines`) for its test to be claimed (:func:`explained_changes`)."""


def strongest_changes(power, reference, healthy, *, noise=None, levels=None,
                      count: int = CHANGE_BINS, p: float = CHANGE_FALSE) -> np.ndarray:
    """The bins (at most ``count``, strongest first) where the record's power stands over
    its reference's by more than noise explains: the difference of
    :func:`matched_power_test` over its standard deviation, ``e = d / sqrt(v)``, above
    ``t = ln(M / p) - 1`` for ``M`` bins.  A quiet bin's ``e`` is an exponential less
    its mean, ``P(e > t) = exp(-(t + 1))``, the heaviest of the bins' tails (where both
    spectra hold noise, ``d`` is a difference of two exponentials, Laplace,
    ``P = exp(-sqrt(2) t) / 2``), so noise alone puts about ``p`` bins over ``t`` on
    average (a few times more where the floor's spread is estimated low:
    :data:`CHANGE_FALSE`)."""
    pw = np.asarray(power, dtype=float)
    r = np.asarray(reference, dtype=float)
    h = np.maximum(np.asarray(healthy, dtype=float), 0.0)
    s = pair_noise(pw, r) if noise is None else np.asarray(noise, dtype=float)
    d, v = _difference(pw, r, h, s, True, levels)
    e = np.zeros_like(d)
    ok = v > 0
    e[ok] = d[ok] / np.sqrt(v[ok])
    e[:2] = 0.0                      # 0 Hz and its neighbour: the mean's, not a line
    t = math.log(e.size / float(p)) - 1.0
    over = np.flatnonzero(e > t)
    return over[np.argsort(e[over])[::-1][:int(count)]]


def explained_changes(power, reference, change, healthy, *, noise=None, levels=None):
    """``(share, n)``: of the record's ``n`` strongest changes over its reference
    (:func:`strongest_changes`), the share where the template ``change`` puts power
    (:func:`predicted_lines`); ``share`` is None below :data:`CHANGE_MIN` changes.  A
    template a test finds (its power where the record gains power) but that puts none
    where the record gains the most is the wrong fault's: measured on the detection
    sweep's outer waviness at 50 rad/s on the housing sensors, whose order the lines miss
    (the inner spall's template z = 20-32, 0 of the 20 strongest changes), against the
    held-out outer and ball spalls there (z = 91-259, 0.9-1.0 of them)."""
    pw = np.asarray(power, dtype=float)
    r = np.asarray(reference, dtype=float)
    if noise is None or levels is None:
        noise, levels = pair_noise(pw, r, parts=True)
    bins = strongest_changes(pw, r, healthy, noise=noise, levels=levels)
    if bins.size < CHANGE_MIN:
        return None, int(bins.size)
    return float(np.mean(predicted_lines(change, healthy, noise, bins))), int(bins.size)


def matched_power_test(power, reference, change, healthy, *, bins: int = TEMPLATE_BINS,
                       noise=None, one_sided: bool = True, levels=None):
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
    when the caller has it (several templates against one record), ``levels`` its parts
    (``pair_noise(..., parts=True)``).

    ``one_sided`` (default): in the bins where the reference is noise alone
    (:func:`quiet_floor`) the difference is ``P - F`` against the noise floor ``F``
    there with variance ``G^2`` (``G`` read from other bins than ``F``; elsewhere the
    healthy power in ``v`` is at least the reference's excess over its noise where it
    stands :data:`FLOOR_OUTLIER` over it, a line the model does not have): the
    reference's own noise, which doubles the difference's variance, is left out where it
    carries nothing to subtract (the model's healthy power decides which bins, so the
    choice is independent of either spectrum's noise).  Measured on the detection
    sweep's records before it was taken (docs/results.md, "what present means", item
    14; the level check of :func:`quiet_floor` came after): a 0.3 ring crack at 70 rad/s
    on the carrier IAS at 0 dB, 3.3 on average over 10 realisations, stands 4.3 (9 of
    10 above the threshold); in the detection sweep 0.80 -> 0.97 found at 40-70 rad/s."""
    p, r, c, h = _spectra(power, reference, change, healthy)
    idx, d, v, _ = _matched_bins(p, r, c, h, bins, noise, one_sided, levels)
    if idx.size == 0:
        return 0.0, 0
    norm = math.sqrt(NOISE_CORRELATION * float(np.sum(c[idx] ** 2 / v[idx])))
    z = float(np.sum(c[idx] * d[idx] / v[idx])) / norm
    return z, int(idx.size)


def _spectra(power, reference, change, healthy):
    """The four spectra of :func:`matched_power_test` as float arrays (the healthy one
    clipped at 0), refused unless of one length."""
    p = np.asarray(power, dtype=float)
    r = np.asarray(reference, dtype=float)
    c = np.asarray(change, dtype=float)
    h = np.maximum(np.asarray(healthy, dtype=float), 0.0)
    if not (p.shape == r.shape == c.shape == h.shape):
        raise ValueError(f"power spectra of different lengths: {p.shape}, {r.shape}, "
                         f"{c.shape}, {h.shape}")
    return p, r, c, h


def _matched_bins(p, r, c, h, bins, noise, one_sided, levels):
    """``(idx, d, v, s)`` of :func:`matched_power_test`: the bins of largest ``c^2 / v``
    (at most ``bins``), the difference, its variance without a fault and the noise
    power."""
    s = pair_noise(p, r) if noise is None else np.asarray(noise, dtype=float)
    d, v = _difference(p, r, h, s, one_sided, levels)
    ok = v > 0
    score = np.zeros_like(c)
    score[ok] = c[ok] ** 2 / v[ok]
    score[0] = 0.0
    k = min(int(bins), int(np.count_nonzero(score)))
    idx = np.argpartition(score, -k)[-k:] if k else np.zeros(0, dtype=int)
    return idx, d, v, s


def matched_scale(power, reference, change, healthy, *, bins: int = TEMPLATE_BINS,
                  noise=None, one_sided: bool = True, levels=None):
    """``(scale, variance, bins, project)``: how large the record's change over its
    reference is relative to the template's, the least-squares ``a`` of
    ``P - R = a c`` over the bins and with the weights of :func:`matched_power_test`,
    ``a = sum(c (P - R) / v) / sum(c^2 / v)`` (its ``z`` is ``a`` over its standard
    deviation without a fault), what sizes a fault the model-matched stage found
    (``epicycle diagnose --matched --severity``; docs/results.md).

    ``variance`` is the scale's with the fault: ``NOISE_CORRELATION sum(c^2 w / v^2) /
    sum(c^2 / v)^2``, each bin's variance ``w = v + 2 max(a c, 0) s`` (the fault's line,
    in the record alone, beats with the record's noise, ``s`` the noise power, as a
    healthy line does in both spectra: without it a strong fault's interval is too
    narrow).  ``project(p)`` reads another power spectrum
    ``p`` of the record's bins (a noise-free calibration run's) the same way against
    ``healthy``: ``sum(c (p - healthy) / v) / sum(c^2 / v)`` on the same bins, 1 for the
    template run itself, 0 for the healthy one.  ``bins`` is how many were read (0: no
    bin of the template carries power; ``scale`` 0)."""
    p, r, c, h = _spectra(power, reference, change, healthy)
    idx, d, v, s = _matched_bins(p, r, c, h, bins, noise, one_sided, levels)
    if idx.size == 0:
        return 0.0, 0.0, 0, lambda q: 0.0
    ci, vi = c[idx], v[idx]
    g = float(np.sum(ci ** 2 / vi))
    a = float(np.sum(ci * d[idx] / vi)) / g
    w = vi + 2.0 * np.maximum(a * ci, 0.0) * s[idx]
    var = NOISE_CORRELATION * float(np.sum(ci ** 2 * w / vi ** 2)) / g ** 2
    hi = np.asarray(healthy, dtype=float)[idx]

    def project(q):
        q = np.asarray(q, dtype=float)
        if q.shape != p.shape:
            raise ValueError(f"power spectrum of {q.size} bins, the record's {p.size}")
        return float(np.sum(ci * (q[idx] - hi) / vi)) / g
    return a, var, int(idx.size), project
