"""Step 1: linear prediction (paper eqs. A1-A2; Randall & Antoni 2011, sec. 3.1).

An autoregressive model ``x(n) = -sum_k a(k) x(n - k) + e(n)`` is fitted by the
Yule-Walker equations, solved with the Levinson-Durbin recursion
(:func:`scipy.linalg.solve_toeplitz`).  The residual ``z = x - y`` (eq. A2) keeps the
unpredictable part: bearing impulses and noise, without the gear tones.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import solve_toeplitz
from scipy.signal import lfilter

from . import _checks


@dataclass
class ARModel:
    """Autoregressive model: ``coefficients = [1, a(1), ..., a(p)]`` (prediction-error filter)."""

    coefficients: np.ndarray
    order: int
    noise_variance: float

    def residual(self, x):
        """Prediction error ``z(n) = x(n) + sum_k a(k) x(n - k)`` (eq. A2)."""
        z = lfilter(self.coefficients, [1.0], np.asarray(x, dtype=float), axis=-1)
        z[..., :self.order] = 0.0  # the filter's start-up samples are not predictions
        return z


@dataclass
class LinearPredictionResult:
    """Residual, fitted model and the order search (``orders``, residual ``kurtosis``)."""

    residual: np.ndarray
    model: ARModel
    orders: np.ndarray = field(default_factory=lambda: np.array([], dtype=int))
    kurtosis: np.ndarray = field(default_factory=lambda: np.array([]))


def autocorrelation(x, max_lag: int) -> np.ndarray:
    """Biased autocorrelation ``r[0..max_lag]`` of ``x`` minus its mean (by FFT)."""
    d = x - x.mean()
    n = d.size
    nfft = 1 << int(np.ceil(np.log2(2 * n - 1)))
    spec = np.fft.rfft(d, nfft)
    return np.fft.irfft(spec * np.conj(spec), nfft)[:max_lag + 1] / n


def ar_fit(x, order: int, r=None) -> ARModel:
    """Yule-Walker AR fit of order ``order`` (biased autocorrelation, Levinson-Durbin).

    ``r``: the autocorrelation of ``x`` to at least lag ``order``
    (:func:`autocorrelation`), when fitting several orders to one signal."""
    x = _checks.signal(x, "x", min_length=3)
    if x.ndim != 1:
        raise ValueError(f"x must be 1-D for an AR fit, got shape {x.shape}")
    order = _checks.integer(order, "order", 1, x.size - 2)
    if r is None or len(r) < order + 1:
        r = autocorrelation(x, order)
    r = r[:order + 1]
    if r[0] <= 0:
        raise ValueError("x has zero variance; an AR model cannot be fitted")
    a = solve_toeplitz(r[:order], -r[1:order + 1])
    coeffs = np.concatenate([[1.0], a])
    var = float(r[0] + np.dot(a, r[1:order + 1]))
    return ARModel(coeffs, order, var)


def linear_prediction(x, *, order: int | None = None, orders=None, reference=None,
                      axis: int = -1) -> LinearPredictionResult:
    """Remove the predictable (deterministic) part of ``x``.

    Parameters
    ----------
    x : array_like
        Signal (1-D along ``axis``).
    order : int, optional
        AR order.  If omitted, the order in ``orders`` that maximises the kurtosis of the
        residual is used (Randall & Antoni's rule).
    orders : sequence of int, optional
        Candidate orders; default ``5, 10, ..., 100`` (capped at a tenth of the length).
    reference : array_like, optional
        Healthy reference signal: the model is fitted on it and applied to ``x``.
    axis : int

    Returns
    -------
    LinearPredictionResult
    """
    x = np.moveaxis(_checks.signal(x, "x", axis, min_length=16), -1, axis)
    if x.ndim != 1:
        raise ValueError(f"x must be 1-D, got shape {x.shape}")
    fit_on = x if reference is None else _checks.signal(reference, "reference", min_length=16)
    if order is not None:
        model = ar_fit(fit_on, order)
        return LinearPredictionResult(model.residual(x), model)
    if orders is None:
        cap = max(1, min(100, fit_on.size // 10))
        orders = [k for k in range(5, 101, 5) if k <= cap] or [cap]
    orders = np.asarray([_checks.integer(int(k), "orders", 1, fit_on.size - 2)
                         for k in orders], dtype=int)
    if orders.size == 0:
        raise ValueError("orders is empty")
    kurt = np.empty(orders.size)
    models = []
    r = autocorrelation(fit_on, int(orders.max()))   # once for every candidate order
    for i, k in enumerate(orders):
        m = ar_fit(fit_on, int(k), r)
        models.append(m)
        kurt[i] = _checks.kurtosis(m.residual(x)[int(k):])
    best = int(np.argmax(kurt))
    model = models[best]
    return LinearPredictionResult(model.residual(x), model, orders, kurt)
