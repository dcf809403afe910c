"""Fault coupling as a measurement: fault-only lines, line evidence against null
catalogues, and coupling measures with intervals and p-values.

Knows nothing of the model: positions come in as frequencies (Hz), records as
signals or :class:`~epicycle.dsp.peaks.LineSpectrum` objects.  The definitions
(docs/lines.md, "Coupling as a measurement"):

* **fault-only lines** of a single-fault record: its strong lines
  (:func:`~epicycle.dsp.peaks.strong_lines`: local maxima above 20 x floor, within
  40 dB of the strongest line) that the healthy record of the same operating point does
  not hold: the healthy amplitude within +/- 1 bin is at least :data:`FAULT_ONLY_DB`
  below.  They are what the fault adds at positions the healthy machine has no line.
  Each line's frequency is refined to a fraction of a bin
  (:func:`~epicycle.dsp.peaks.refine`), so that "at a position" can be tested more
  finely than the bin.
* **line evidence** (:func:`line_evidence`): the amplitude-weighted fraction of the
  fault-only lines that lie within :data:`LINE_TOL_BINS` of a bin of a set of positions
  (a catalogue), beside
  the same statistic for null position sets (wrong catalogues); ``p = (1 + #{null >=
  statistic}) / (1 + n_null)``.
* **coupling measures** (:func:`couple`): how much of each single fault's own signature
  is in a combined record, read at the single fault's *unique* lines (its fault-only
  lines near its positions and at least :data:`UNIQUE_BINS` bins from every other single
  fault's fault-only lines):

  - ``"retention"``: the least-squares factor ``a_j = sum |C| |S_j| / sum |S_j|^2`` of
    the combined spectrum ``C`` on the single spectrum ``S_j`` over those lines.  For a
    mixture ``x_h + (x_A - x_h) + w (x_B - x_h)`` it gives ``a_A = 1`` and ``a_B = w``
    to first order in the envelope (the faults' additions are small beside the healthy
    vibration), so the crossover of the order sits at ``w = 1``.
  - ``"coherence"``: the paper's (sec. 4.3): magnitude-squared coherence between the
    combined envelope and each single envelope, its mean over the same lines.

  Each score has a 95 % bootstrap interval over its lines (resampled with replacement,
  ``rng`` seeded), and the order a one-sided bootstrap p-value ``p_order``: the share of
  paired resamples in which the first fault does not score above the second.

  Reading at positions is a claim that the positions are the fault's lines, so it is
  tested first: each fault's positions must explain its fault-only lines better than
  the same positions shifted by every offset of :data:`EVIDENCE_SHIFTS` do
  (:func:`line_evidence`, ``p_evidence`` the largest over the faults).  The measure's
  ``p_value`` is ``max(p_order, p_evidence)``, and it is ``significant`` when every fault
  has at least :data:`MIN_LINES` unique lines and ``p_value < alpha``.  Positions off the
  lines (shifted, random) then give no significant ranking even where, by chance, they
  pick up a few genuine lines.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import _checks
from .coherence import msc
from .peaks import LineSpectrum, line_spectrum, refine, strong_lines

FAULT_ONLY_DB = 20.0
"""A fault-only line stands at least this much above the healthy record there, dB (at
20 dB the fault's own share of the line's amplitude is at least 90 %)."""

UNIQUE_BINS = 4
"""A unique line lies at least this many bins from every other single fault's
fault-only lines: the half-width of the 4-term Blackman-Harris main lobe, so that no
other fault's line leaks into its reading."""

LINE_TOL_BINS = 0.25
"""A fault-only line is at a position when its refined frequency lies within this many
bins of it.  The refinement places a line within 0.004 bin; on the study's records the
lines a true catalogue explains lie within 0.05 bin of its positions in 13 of 15 faults
(0.22 at most), and the chance that a wrong position set catches a line grows with the
tolerance (docs/lines.md, section 8: with one whole bin a copy of the outer spall's
positions shifted by 1.7 Hz caught 5 of its 16 fault-only lines, with a quarter bin none).
For measured records whose speed is known less well, widen it (``epicycle couple
--line-tol``)."""

def check_line_tol(value, name: str = "line_tol_bins") -> float:
    """The position tolerance's rule, in bins: a number in (0, 1] (beyond one bin the
    refinement is thrown away and neighbouring positions merge)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value <= 1:
        raise ValueError(f"{name} {value!r} must be a number of bins in (0, 1]")
    return float(value)


MIN_LINES = 3
"""Fewest unique lines per fault for a measure to rank (below it: not significant)."""

ALPHA = 0.05
"""Significance level of a ranking."""

N_BOOT = 2000
"""Bootstrap resamples of the intervals and p-values."""

EVIDENCE_SHIFTS = tuple(round(s * d, 2) for d in np.arange(1.0, 5.0001, 0.05) for s in (1, -1))
"""Offsets (Hz) of the shifted position sets against which a fault's positions must
explain its fault-only lines before a measure reads them (+/- 1-5 Hz in 0.05 Hz steps:
162 sets, smallest p-value 1/163)."""

MEASURES = ("retention", "coherence")
"""The coupling measures, in the order they are reported (the first discriminates)."""


@dataclass
class FaultOnlyLines:
    """Fault-only lines of a record: ``frequencies`` (Hz, refined to a fraction of a bin),
    ``amplitudes`` (the record's, at the line's bin) and ``healthy`` (the healthy record's
    amplitude within +/- 1 bin)."""

    frequencies: np.ndarray
    amplitudes: np.ndarray
    healthy: np.ndarray

    def __len__(self):
        return int(self.frequencies.size)


def _same_grid(a: LineSpectrum, b: LineSpectrum, names=("spectrum", "healthy")):
    if a.frequencies.size != b.frequencies.size or not np.isclose(a.resolution, b.resolution,
                                                                   rtol=1e-9, atol=0):
        raise ValueError(f"{names[0]} ({a.frequencies.size} bins of {a.resolution:.6g} Hz) and "
                         f"{names[1]} ({b.frequencies.size} bins of {b.resolution:.6g} Hz) must "
                         "have the same frequency grid: records of equal length and fs")


def fault_only_lines(spec: LineSpectrum, healthy: LineSpectrum, *,
                     margin_db: float = FAULT_ONLY_DB) -> FaultOnlyLines:
    """The strong lines of ``spec`` that ``healthy`` does not hold (module docstring).

    Parameters
    ----------
    spec, healthy : LineSpectrum
        Fault and healthy records' line spectra on the same grid.
    margin_db : float
        How far the healthy amplitude must lie below the line, dB.
    """
    _same_grid(spec, healthy)
    _checks.positive(margin_db, "margin_db")
    f = strong_lines(spec)
    if f.size == 0:
        return FaultOnlyLines(np.array([]), np.array([]), np.array([]))
    a = spec.at(f, 0)
    h = np.nan_to_num(healthy.at(f, 1))
    keep = h * 10 ** (margin_db / 20) <= a
    order = np.argsort(f[keep])
    return FaultOnlyLines(refine(spec, f[keep][order]), a[keep][order], h[keep][order])


def near(freqs, positions, tol: float) -> np.ndarray:
    """Boolean per frequency: a position lies within ``tol`` Hz of it."""
    freqs = np.atleast_1d(np.asarray(freqs, dtype=float))
    pos = np.sort(np.atleast_1d(np.asarray(positions, dtype=float)))
    if pos.size == 0 or freqs.size == 0:
        return np.zeros(freqs.shape, dtype=bool)
    i = np.searchsorted(pos, freqs)
    left = np.abs(freqs - pos[np.clip(i - 1, 0, pos.size - 1)])
    right = np.abs(pos[np.clip(i, 0, pos.size - 1)] - freqs)
    return np.minimum(left, right) <= tol + 1e-12


def explained_fraction(lines: FaultOnlyLines, positions, tol: float) -> float:
    """Amplitude-weighted fraction of ``lines`` within ``tol`` Hz of a position (0 when
    there are no lines)."""
    if len(lines) == 0:
        return 0.0
    hit = near(lines.frequencies, positions, tol)
    return float(np.sum(lines.amplitudes[hit]) / np.sum(lines.amplitudes))


@dataclass
class LineEvidence:
    """Line evidence of one fault against null catalogues (:func:`line_evidence`)."""

    statistic: float
    n_lines: int
    explained: int
    null: dict
    p_value: float

    def summary(self) -> dict:
        v = np.array(list(self.null.values())) if self.null else np.array([0.0])
        worst = max(self.null, key=self.null.get) if self.null else None
        return {"statistic": round(self.statistic, 4), "fault_only_lines": self.n_lines,
                "explained": self.explained, "p_value": round(self.p_value, 5),
                "null": {"n": len(self.null), "mean": round(float(v.mean()), 4),
                         "q95": round(float(np.quantile(v, 0.95)), 4),
                         "max": round(float(v.max()), 4), "max_name": worst}}


def line_evidence(lines: FaultOnlyLines, positions, nulls: dict, *, tol: float) -> LineEvidence:
    """How much better ``positions`` explain ``lines`` than each null position set does.

    Parameters
    ----------
    lines : FaultOnlyLines
    positions : array_like
        The catalogue's positions, Hz.
    nulls : dict
        ``{name: positions}`` of wrong catalogues (shifted, perturbed kinematics, another
        fault kind).
    tol : float
        Explained within this many Hz (usually one bin).

    Returns
    -------
    LineEvidence
        ``p_value = (1 + #{null >= statistic}) / (1 + len(nulls))``; 1 with no lines.
    """
    _checks.positive(tol, "tol")
    stat = explained_fraction(lines, positions, tol)
    null = {name: explained_fraction(lines, pos, tol) for name, pos in nulls.items()}
    if len(lines) == 0:
        p = 1.0
    else:
        p = (1 + sum(v >= stat - 1e-12 for v in null.values())) / (1 + len(null))
    n_hit = int(np.count_nonzero(near(lines.frequencies, positions, tol))) if len(lines) else 0
    return LineEvidence(stat, len(lines), n_hit, null, float(p))


# ---- coupling measures -------------------------------------------------------------------

@dataclass
class MeasureResult:
    """One coupling measure of one combined record.

    Attributes
    ----------
    name : str
    order : list
        Faults, strongest first.
    scores, interval : dict
        ``{fault: value}`` and ``{fault: (lo, hi)}`` (95 % bootstrap over its lines).
    p_value : float
        ``max(p_order, p_evidence)``.
    p_order : float
        One-sided bootstrap p-value that the first fault does not score above the second.
    p_evidence : float
        Largest line-evidence p-value of the faults' positions against shifted positions.
    significant : bool
    lines : dict
        ``{fault: [Hz]}``: the unique lines read.
    note : str
        Why the measure does not rank, when it does not.
    """

    name: str
    order: list
    scores: dict
    interval: dict
    p_value: float
    significant: bool
    lines: dict = field(default_factory=dict)
    note: str = ""
    p_order: float = 1.0
    p_evidence: float = 1.0

    def as_dict(self) -> dict:
        return {"order": list(self.order),
                "scores": {k: round(float(v), 5) for k, v in self.scores.items()},
                "interval": {k: [round(float(a), 5), round(float(b), 5)]
                             for k, (a, b) in self.interval.items()},
                "p_value": round(float(self.p_value), 5), "significant": bool(self.significant),
                "p_order": round(float(self.p_order), 5),
                "p_evidence": round(float(self.p_evidence), 5),
                "lines": {k: len(v) for k, v in self.lines.items()}, "note": self.note}


@dataclass
class CouplingResult:
    """:func:`couple`'s answer: ``measures`` by name, the unique lines of each fault,
    every single fault's fault-only lines and its positions' line evidence."""

    measures: dict
    unique: dict
    fault_only: dict
    evidence: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"measures": {k: m.as_dict() for k, m in self.measures.items()},
                "unique_lines_hz": {k: [round(float(x), 4) for x in v]
                                    for k, v in self.unique.items()},
                "evidence": {k: {"statistic": round(e.statistic, 4), "p_value": round(e.p_value, 5),
                                 "fault_only_lines": e.n_lines, "explained": e.explained}
                             for k, e in self.evidence.items()}}


def unique_lines(fault_only: dict, positions: dict, tol: float, exclusion: float) -> dict:
    """``{fault: Hz}``: each fault's fault-only lines within ``tol`` of its positions and
    at least ``exclusion`` Hz from every other fault's fault-only lines."""
    out = {}
    for name, fo in fault_only.items():
        f = fo.frequencies[near(fo.frequencies, positions[name], tol)]
        for other, fo2 in fault_only.items():
            if other != name and f.size:
                f = f[~near(f, fo2.frequencies, exclusion)]
        out[name] = f
    return out


def _ratio_of_sums(x, y):
    den = np.sum(y * y, axis=-1)
    return np.where(den > 0, np.sum(x * y, axis=-1) / np.where(den > 0, den, 1.0), 0.0)


def _mean(x, y):
    return np.mean(x, axis=-1)


_STATISTICS = {"retention": _ratio_of_sums, "coherence": _mean}


def _rank(name, values: dict, lines: dict, rng, n_boot, alpha, p_evidence) -> MeasureResult:
    """Scores, intervals, order and p-value of one measure from per-line values
    ``{fault: (x, y)}`` (the statistic of :data:`_STATISTICS`)."""
    stat = _STATISTICS[name]
    scores, interval, boots = {}, {}, {}
    for fault, (x, y) in values.items():
        if x.size == 0:
            scores[fault], interval[fault] = 0.0, (0.0, 0.0)
            boots[fault] = np.zeros(n_boot)
            continue
        scores[fault] = float(stat(x, y))
        idx = rng.integers(0, x.size, size=(n_boot, x.size))
        b = stat(x[idx], y[idx])
        boots[fault] = b
        interval[fault] = (float(np.quantile(b, 0.025)), float(np.quantile(b, 0.975)))
    order = sorted(scores, key=lambda k: scores[k], reverse=True)
    few = [k for k, (x, _) in values.items() if x.size < MIN_LINES]
    if len(order) < 2:
        return MeasureResult(name, order, scores, interval, 1.0, False, lines,
                             "fewer than two faults", 1.0, p_evidence)
    p_order = float((1 + np.count_nonzero(boots[order[0]] <= boots[order[1]])) / (1 + n_boot))
    p = max(p_order, p_evidence)
    notes = []
    if few:
        notes.append(f"{', '.join(few)}: fewer than {MIN_LINES} unique lines; the measure does "
                     "not rank")
        p = 1.0
    if p_evidence >= alpha:
        notes.append(f"the positions do not explain the fault-only lines better than shifted "
                     f"positions (p_evidence = {p_evidence:.3g})")
    return MeasureResult(name, order, scores, interval, p, p < alpha and not few, lines,
                         "; ".join(notes), p_order, p_evidence)


def couple(combined, singles: dict, healthy, positions: dict, *, fs: float,
           nperseg: int | None = None, noverlap: int | None = None,
           margin_db: float = FAULT_ONLY_DB, tol_bins: int = 1,
           line_tol_bins: float = LINE_TOL_BINS, unique_bins: int = UNIQUE_BINS,
           measures=MEASURES, alpha: float = ALPHA, n_boot: int = N_BOOT,
           evidence_shifts=EVIDENCE_SHIFTS,
           rng: np.random.Generator | None = None) -> CouplingResult:
    """Coupling measures of a combined record against its single-fault records.

    Parameters
    ----------
    combined : array_like, 1-D
        Envelope signal of the combined-fault record.
    singles : dict
        ``{fault: envelope signal}`` of each single-fault record (same length and fs).
    healthy : array_like, 1-D
        Envelope signal of the healthy record of the same operating point.
    positions : dict
        ``{fault: Hz}``: where each single fault can put lines (its catalogue family).
    fs : float
        Sampling rate, Hz.
    nperseg, noverlap : int, optional
        Coherence segments (default: ``n // 4`` rounded down to a power of two, half
        overlap: 7 segments).
    margin_db, tol_bins, unique_bins
        Fault-only margin (dB), the half-width over which a line's amplitude is read and
        the unique-line exclusion (bins).
    line_tol_bins : float
        A fault-only line is at a position within this many bins (:data:`LINE_TOL_BINS`).
    evidence_shifts : sequence of float
        Offsets (Hz) of the shifted positions each fault's positions are tested against
        (default :data:`EVIDENCE_SHIFTS`).
    measures : sequence of str
        Any of :data:`MEASURES`.
    rng : numpy.random.Generator, optional
        Bootstrap generator (default: seeded 0, so a result is reproducible).

    Returns
    -------
    CouplingResult
    """
    fs = _checks.positive(fs, "fs")
    if not singles:
        raise ValueError("singles must name at least one single-fault record")
    if set(singles) != set(positions):
        raise ValueError(f"singles {sorted(singles)} and positions {sorted(positions)} must name "
                         "the same faults")
    bad = [m for m in measures if m not in MEASURES]
    if bad:
        raise ValueError(f"measures {bad} unknown; choose from {list(MEASURES)}")
    tol_bins = _checks.integer(tol_bins, "tol_bins", 0)
    line_tol_bins = check_line_tol(line_tol_bins, "line_tol_bins =")
    unique_bins = _checks.integer(unique_bins, "unique_bins", 0)
    n_boot = _checks.integer(n_boot, "n_boot", 10)
    _checks.fraction(alpha, "alpha", 0.0, 1.0, closed_high=False)
    rng = np.random.default_rng(0) if rng is None else rng
    c = _checks.signal(combined, "combined", min_length=64)
    h = _checks.signal(healthy, "healthy", min_length=64)
    sig = {k: _checks.signal(v, f"singles[{k!r}]", min_length=64) for k, v in singles.items()}
    for k, v in [("healthy", h)] + [(f"singles[{k!r}]", v) for k, v in sig.items()]:
        if v.shape != c.shape:
            raise ValueError(f"{k} has {v.size} samples, combined {c.size}: the records must "
                             "have the same length and fs")
    spec_c = line_spectrum(c, fs=fs)
    spec_h = line_spectrum(h, fs=fs)
    spec = {k: line_spectrum(v, fs=fs) for k, v in sig.items()}
    df = spec_c.resolution
    fo = {k: fault_only_lines(s, spec_h, margin_db=margin_db) for k, s in spec.items()}
    tol = line_tol_bins * df
    uniq = unique_lines(fo, positions, tol, unique_bins * df)
    evidence = {k: line_evidence(fo[k], positions[k],
                                 {d: np.asarray(positions[k], dtype=float) + d
                                  for d in evidence_shifts}, tol=tol)
                for k in spec}
    p_ev = max(ev.p_value for ev in evidence.values())
    out = {}
    if "retention" in measures:
        vals = {k: (np.nan_to_num(spec_c.at(f, tol_bins)), np.nan_to_num(spec[k].at(f, tol_bins)))
                for k, f in uniq.items()}
        out["retention"] = _rank("retention", vals, uniq, rng, n_boot, alpha, p_ev)
    if "coherence" in measures:
        if nperseg is None:
            nperseg = 1 << int(np.floor(np.log2(max(c.size / 4, 8))))
        noverlap = nperseg // 2 if noverlap is None else noverlap
        vals = {}
        for k, f in uniq.items():
            res = msc(c, sig[k], fs=fs, nperseg=nperseg, noverlap=noverlap)
            cdf = res.frequencies[1] - res.frequencies[0]
            i = np.clip(np.round(f / cdf).astype(int), 0, res.frequencies.size - 1)
            v = res.coherence[i] if f.size else np.array([])
            vals[k] = (np.asarray(v, dtype=float), np.ones_like(v, dtype=float))
        out["coherence"] = _rank("coherence", vals, uniq, rng, n_boot, alpha, p_ev)
    return CouplingResult(out, uniq, fo, evidence)
