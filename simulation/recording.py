"""Recording without aliasing: oversampled dense output, an anti-alias FIR, decimation.

A simulated signal is a continuous function of time; sampling it at the output rate
``fs`` folds everything above ``fs/2`` back into the band (a point-sampled 10 kHz record
of the default gearbox carries the 6 kHz sprung-mass resonance at 4 kHz and the 27th
and 28th mesh harmonics at 73.5 and 294 Hz).  The recorder therefore

1. samples the integrator's dense output at an internal rate ``q fs``, with ``q``
   chosen so that nothing below the model's highest natural frequency folds into the
   output band (:func:`oversampling_factor`);
2. computes the recorded signals (forces, accelerations, fixed-frame rotations) at that
   rate, since they are nonlinear functions of the state;
3. filters every signal with a linear-phase Kaiser FIR (passband to ``0.45 fs``,
   stopband from ``0.5 fs``, 80 dB: what lies above the output Nyquist frequency is
   attenuated by 80 dB before it can fold) and keeps every ``q``-th sample.

The filter is applied zero-phase (centred), in blocks, as the integration proceeds:
:class:`Decimator` holds the filter's history between blocks, so memory does not grow
with the record and a run that stops keeps every output sample it completed.  The
integration starts ``margin`` seconds before the first output sample and ends as long
after the last, so no output sample sees a filter edge.

``q = 1`` records point samples with no filter (aliasing allowed, for comparison).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy.signal import firwin, kaiser_beta

PASSBAND = 0.45
"""Passband edge of the anti-alias filter, as a fraction of the output rate."""
STOPBAND = 0.5
"""Stopband edge (the output Nyquist frequency), fraction of the output rate."""
ATTENUATION_DB = 80.0
"""Stopband attenuation, dB."""
FOLD_MARGIN = 1.1
"""Safety factor on the highest natural frequency when choosing the internal rate."""


@dataclass(frozen=True)
class DecimationFilter:
    """A linear-phase FIR for decimation by ``q``: ``2 half q + 1`` taps, unit DC gain.

    ``half`` is the filter's half-length in output samples (the margin it needs on each
    side of an output sample).
    """

    q: int
    taps: np.ndarray
    half: int

    @property
    def description(self) -> str:
        if self.q == 1:
            return "point samples at the output rate (no anti-alias filter)"
        return (f"Kaiser FIR, {self.taps.size} taps at {self.q}x the output rate, passband "
                f"0-{PASSBAND:g} fs, stopband from {STOPBAND:g} fs, {ATTENUATION_DB:g} dB, "
                "zero phase")


def design(q: int) -> DecimationFilter:
    """The anti-alias filter for decimation by ``q`` (see the module docstring)."""
    if not (isinstance(q, int) and not isinstance(q, bool) and q >= 1):
        raise ValueError(f"oversample = {q!r} must be an integer >= 1")
    if q == 1:
        return DecimationFilter(1, np.ones(1), 0)
    width = (STOPBAND - PASSBAND) / q            # transition width, fraction of the internal Nyquist x 0.5
    n = int(math.ceil((ATTENUATION_DB - 7.95) / (2.285 * 2 * math.pi * width)))  # Kaiser's estimate
    half = max(1, int(math.ceil(n / (2 * q))))
    taps = firwin(2 * half * q + 1, 0.5 * (PASSBAND + STOPBAND) / q * 2,
                  window=("kaiser", kaiser_beta(ATTENUATION_DB)))
    taps /= taps.sum()
    return DecimationFilter(q, taps, half)


def achieved_attenuation_db(filt: DecimationFilter, n_grid: int = 1 << 16) -> float:
    """Worst response (dB) of ``filt`` above the stopband edge (a check of the design)."""
    if filt.q == 1:
        return 0.0
    h = np.fft.rfft(filt.taps, n_grid)
    f = np.fft.rfftfreq(n_grid) * filt.q  # in units of the output rate
    return float(20 * np.log10(np.max(np.abs(h[f >= STOPBAND])) / abs(h[0])))


def oversampling_factor(f_top: float, fs: float) -> int:
    """Smallest ``q`` with ``q fs - fs/2 > FOLD_MARGIN f_top``: internal samples of content
    up to the highest natural frequency ``f_top`` (Hz) never fold below ``fs/2``."""
    if not (math.isfinite(f_top) and f_top >= 0):
        raise ValueError(f"highest natural frequency {f_top!r} Hz must be finite and >= 0")
    return max(1, int(math.floor((FOLD_MARGIN * f_top + 0.5 * fs) / fs)) + 1)


def highest_natural_frequency(jacobian: np.ndarray) -> float:
    """``max |Im(lambda)| / 2 pi`` of a linearised first-order system, Hz."""
    lam = np.linalg.eigvals(np.asarray(jacobian, dtype=float))
    lam = lam[np.isfinite(lam)]
    return float(np.max(np.abs(lam.imag)) / (2 * math.pi)) if lam.size else 0.0


class Decimator:
    """Zero-phase FIR decimation of a stream of blocks (rows are samples).

    Output sample ``n`` is centred on internal sample ``(n + half) q`` of the stream
    (the stream starts ``half`` output periods before the first output sample).
    """

    def __init__(self, filt: DecimationFilter):
        self.filt = filt
        self._buf = None       # internal samples not yet fully used
        self._start = 0        # stream index of _buf[0]
        self.n_out = 0         # output samples emitted so far

    def push(self, block: np.ndarray) -> np.ndarray:
        """Append internal samples; return the output samples that became complete."""
        block = np.asarray(block, dtype=float)
        q, half = self.filt.q, self.filt.half
        if q == 1:
            self.n_out += len(block)
            return block.copy()
        buf = block if self._buf is None else np.concatenate([self._buf, block], axis=0)
        length = 2 * half * q + 1
        end = self._start + len(buf)                 # stream index one past the last sample
        # output n needs stream samples n q .. n q + 2 half q
        n_last = (end - length) // q                 # last output whose window is complete
        if n_last < self.n_out:
            self._buf = buf
            return np.empty((0,) + buf.shape[1:])
        lo = self.n_out * q - self._start            # window start of the first new output
        hi = n_last * q + length - self._start
        seg = buf[lo:hi]
        # every q-th window of the FIR, one dot product each (the taps are symmetric);
        # 3x faster than scipy.signal.upfirdn on these blocks and bit-identical to it
        windows = sliding_window_view(seg, length, axis=0)[::q]
        out = np.einsum("i...k,k->i...", windows, self.filt.taps)
        self.n_out = n_last + 1
        keep_from = self.n_out * q - self._start     # first sample the next output needs
        self._buf = buf[keep_from:]
        self._start += keep_from
        return out


class SignalRecorder:
    """Sink for :func:`epicycle.simulation.integrate.integrate`: computes the named signals
    of each block of internal samples and decimates them.

    Parameters
    ----------
    compute : callable
        ``compute(t, ys) -> {name: (array (n, ...), unit, doc)}``.
    filt : DecimationFilter
    n_out : int
        Output samples wanted; later ones are dropped.
    keep_state : bool
        Also decimate and keep the state itself.
    """

    def __init__(self, compute, filt: DecimationFilter, n_out: int, keep_state: bool = False):
        self.compute, self.filt, self.n_out, self.keep_state = compute, filt, n_out, keep_state
        self._dec: dict = {}
        self._parts: dict = {}
        self.meta: dict = {}
        self.last_state = None

    def __call__(self, t, ys):
        if len(t) == 0:
            return
        self.last_state = np.array(ys[-1], dtype=float)
        sig = self.compute(t, ys)
        if self.keep_state:
            sig = {**sig, "__state__": (ys, "SI", "state")}
        for name, (arr, unit, doc) in sig.items():
            arr = np.asarray(arr, dtype=float)
            if name not in self._dec:
                self._dec[name] = Decimator(self.filt)
                self._parts[name] = []
                self.meta[name] = (unit, doc)
            out = self._dec[name].push(arr)
            if len(out):
                self._parts[name].append(out)

    @property
    def samples(self) -> int:
        """Output samples completed so far (the same for every signal)."""
        if not self._dec:
            return 0
        return min(min(d.n_out for d in self._dec.values()), self.n_out)

    def result(self):
        """``(signals, state)``: ``{name: (array, unit, doc)}`` cut to the samples
        completed, and the decimated state (or None)."""
        n = self.samples
        out, state = {}, None
        for name, parts in self._parts.items():
            arr = np.concatenate(parts, axis=0)[:n] if parts else np.empty((0,))
            if name == "__state__":
                state = arr
                continue
            out[name] = (arr, *self.meta[name])
        return out, state
