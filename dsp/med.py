"""Step 2: minimum entropy deconvolution (Wiggins 1978; paper eq. A5 and its solution).

The FIR filter ``f`` of length ``L`` maximises the kurtosis
``sum w^4 / (sum w^2)^2`` of ``w = f * z``.  Setting the gradient to zero gives the
fixed-point iteration

    ``f = (sum w^2 / sum w^4) (Z0 Z0^T)^-1 Z0 w^3``,

where ``Z0 Z0^T`` is the Toeplitz autocorrelation matrix of ``z`` (solved with
:func:`scipy.linalg.solve_toeplitz`) and ``Z0 w^3`` the cross-correlation of ``w^3``
with ``z``.  The scale of ``f`` does not change the kurtosis; it is normalised to unit
energy at every iteration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_toeplitz
from scipy.signal import fftconvolve, lfilter

from . import _checks


@dataclass
class MEDResult:
    """Filtered signal, the filter, the kurtosis after each iteration, convergence."""

    filtered: np.ndarray
    filter: np.ndarray
    kurtosis_history: np.ndarray
    converged: bool


def med(z, *, filter_length: int = 30, max_iter: int = 30, tol: float = 1e-3,
        axis: int = -1) -> MEDResult:
    """Minimum entropy deconvolution of ``z``.

    Parameters
    ----------
    z : array_like
        Signal (typically the linear-prediction residual), 1-D.
    filter_length : int
        FIR length L (default 30, as Randall & Antoni's examples).
    max_iter : int
        Iteration limit.
    tol : float
        Stop when the relative change of kurtosis between iterations is below ``tol``.

    Returns
    -------
    MEDResult
        ``filtered`` has the length of ``z``; its first ``L - 1`` samples (filter
        start-up) are set to zero.
    """
    z = _checks.signal(z, "z", axis, min_length=8)
    if z.ndim != 1:
        raise ValueError(f"z must be 1-D, got shape {z.shape}")
    L = _checks.integer(filter_length, "filter_length", 2, z.size // 2)
    max_iter = _checks.integer(max_iter, "max_iter", 1)
    tol = _checks.positive(tol, "tol")
    n = z.size
    r = fftconvolve(z, z[::-1], mode="full")[n - 1:n - 1 + L]
    r[0] *= 1 + 1e-10  # tiny diagonal loading: keeps the Toeplitz system non-singular
    f = np.zeros(L)
    f[L // 2] = 1.0
    history = []
    converged = False
    for _ in range(max_iter):
        w = lfilter(f, [1.0], z)
        w[:L - 1] = 0.0
        history.append(float(_checks.kurtosis(w[L - 1:])))
        b = fftconvolve(w ** 3, z[::-1], mode="full")[n - 1:n - 1 + L]
        f = solve_toeplitz(r, b)
        norm = np.linalg.norm(f)
        if not np.isfinite(norm) or norm == 0:
            raise ValueError("MED: the filter update is degenerate (z has no energy?)")
        f /= norm
        if len(history) > 1 and abs(history[-1] - history[-2]) <= tol * abs(history[-2]):
            converged = True
            break
    w = lfilter(f, [1.0], z)
    w[:L - 1] = 0.0
    history.append(float(_checks.kurtosis(w[L - 1:])))
    return MEDResult(w, f, np.asarray(history), converged)
