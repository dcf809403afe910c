"""Step 3: empirical mode decomposition through PyEMD, with a Cauchy-type stopping rule.

PyEMD (distribution ``EMD-signal``, import ``PyEMD``; the PyPI package ``pyemd`` is an
unrelated library) decides when a sifted component is an IMF with three tests whose
sums grow with the signal length (a scaled variance ``sum(dh^2)/range`` and a
pointwise ``sum((dh/h)^2)``) and a sign test on every extremum.  On long signals those
tests rarely pass and each IMF runs to ``MAX_ITERATION = 1000`` sifts
(``bench/bench_dsp.py`` measures it).  Here the sifting stops on the Cauchy-type
criterion of Huang et al. (1998), which is normalised by the energy and so does not
depend on the length,

    ``SD = sum (h_{k-1} - h_k)^2 / sum h_{k-1}^2 < sd_threshold``,

bounded by ``max_sifts`` sifts per IMF and ``max_imfs`` IMFs: the work is then a fixed
number of O(N) spline passes, whatever N.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PyEMD import EMD

from . import _checks

MAX_SIFTS = 10
"""Sifts per IMF at most.  PyEMD accepts a sifted component only when the Cauchy test
*and* its extrema/zero-crossing test pass; on impulsive residuals (MED output) the second
rarely does, so every IMF used to run to the cap (measured: 144 of 147 Cauchy tests
passed, 49 sifts per IMF at a cap of 50).  Ten sifts is the fixed sifting number Huang
et al. (2003, "A confidence limit for the empirical mode decomposition and Hilbert
spectral analysis", Proc. R. Soc. A 459) found to give stable IMFs; it costs a fifth of
the old cap (bench/bench_dsp.py)."""


class _CauchyEMD(EMD):
    """PyEMD's EMD with the Cauchy-type (energy-normalised) IMF test only."""

    def __init__(self, sd_threshold, max_sifts):
        super().__init__(spline_kind="cubic", nbsym=2, MAX_ITERATION=max_sifts)
        self.sd_threshold = sd_threshold

    def check_imf(self, imf_new, imf_old, eMax, eMin):
        den = float(np.sum(imf_old * imf_old))
        if den <= 0.0:
            return True
        diff = imf_new - imf_old
        return float(np.sum(diff * diff)) / den < self.sd_threshold


@dataclass
class EMDResult:
    """IMFs (``n_imfs x N``, highest frequency first) and the residue."""

    imfs: np.ndarray
    residue: np.ndarray


def emd(x, *, max_imfs: int = 8, sd_threshold: float = 0.2, max_sifts: int = MAX_SIFTS,
        axis: int = -1) -> EMDResult:
    """Decompose ``x`` into intrinsic mode functions.

    Parameters
    ----------
    x : array_like, 1-D
    max_imfs : int
        At most this many IMFs (the rest stays in the residue).
    sd_threshold : float
        Cauchy-type stopping threshold; Huang et al. recommend 0.2-0.3.
    max_sifts : int
        Hard bound on sifts per IMF (default :data:`MAX_SIFTS`).
    """
    x = _checks.signal(x, "x", axis, min_length=16)
    if x.ndim != 1:
        raise ValueError(f"x must be 1-D, got shape {x.shape}")
    max_imfs = _checks.integer(max_imfs, "max_imfs", 1)
    sd = _checks.positive(sd_threshold, "sd_threshold")
    sifts = _checks.integer(max_sifts, "max_sifts", 1)
    engine = _CauchyEMD(sd, sifts)
    t = np.arange(x.size, dtype=float)
    engine.emd(x, t, max_imf=max_imfs)
    imfs, residue = engine.get_imfs_and_residue()
    imfs = np.atleast_2d(imfs)
    if imfs.shape[0] > max_imfs:  # PyEMD may return the residue as an extra row
        residue = residue + imfs[max_imfs:].sum(axis=0)
        imfs = imfs[:max_imfs]
    return EMDResult(np.asarray(imfs), np.asarray(residue))


@dataclass
class IMFSelection:
    """Chosen IMF, its index, and the scores of every IMF."""

    imf: np.ndarray
    index: int
    kurtosis: np.ndarray
    correlation: np.ndarray
    score: np.ndarray


def select_imf(imfs, x, *, min_correlation: float = 0.1) -> IMFSelection:
    """Choose the IMF that carries the impulses (step 4).

    Rule: among IMFs whose absolute correlation with the decomposed signal ``x`` is at
    least ``min_correlation`` (they are a real part of the signal, not a spline
    artefact), take the one with the largest ``kurtosis x |correlation|``; if none passes
    the correlation floor, the most correlated IMF.  Kurtosis rewards impulsiveness,
    correlation rewards energy share.

    Returns
    -------
    IMFSelection
    """
    imfs = np.atleast_2d(np.asarray(imfs, dtype=float))
    x = _checks.signal(x, "x")
    if imfs.shape[-1] != x.shape[-1]:
        raise ValueError(f"imfs have {imfs.shape[-1]} samples, x has {x.shape[-1]}")
    _checks.fraction(min_correlation, "min_correlation")
    kurt = np.asarray(_checks.kurtosis(imfs, axis=-1), dtype=float)
    xc = x - x.mean()
    ic = imfs - imfs.mean(axis=-1, keepdims=True)
    den = np.linalg.norm(ic, axis=-1) * np.linalg.norm(xc)
    corr = np.where(den > 0, ic @ xc / np.where(den > 0, den, 1.0), 0.0)
    score = kurt * np.abs(corr)
    ok = np.abs(corr) >= min_correlation
    if np.any(ok):
        idx = int(np.argmax(np.where(ok, score, -np.inf)))
    else:
        idx = int(np.argmax(np.abs(corr)))
    return IMFSelection(imfs[idx], idx, kurt, corr, score)
