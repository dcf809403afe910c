"""Figures: pipeline stages (paper Fig. 4), envelope spectra with fault-band markers
(Figs. 5-8), coherence with thresholds and characteristic positions (Figs. 9-16)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

_COLORS = {"inner": "tab:red", "outer": "tab:blue", "ball": "tab:green", "cage": "tab:purple",
           "planet_tooth": "tab:brown", "sun_tooth": "tab:olive", "ring_tooth": "tab:pink",
           "shaft": "tab:gray"}


def _color(name, i=0):
    for k, c in _COLORS.items():
        if k in name:
            return c
    return f"C{i % 10}"


def plot_pipeline(res, path=None, max_time_s: float | None = None):
    """Each stage of :func:`epicycle.dsp.benchmark` over time, and the envelope spectrum."""
    stages = [("raw signal", res.raw), ("linear-prediction residual", res.residual),
              ("MED output", res.deconvolved), ("selected band / IMF", res.band),
              ("Hilbert envelope", res.envelope)]
    stages = [(t, s) for t, s in stages if s is not None]
    fig, axes = plt.subplots(len(stages) + 1, 1, figsize=(9, 1.9 * (len(stages) + 1)),
                             constrained_layout=True)
    n = res.raw.size if max_time_s is None else min(res.raw.size, int(max_time_s * res.fs))
    t = np.arange(n) / res.fs
    for ax, (title, s) in zip(axes, stages):
        ax.plot(t, s[:n], lw=0.5, color="k")
        ax.set_title(title, fontsize=9, loc="left")
        ax.set_ylabel("amplitude")
    axes[-2].set_xlabel("time (s)")
    ax = axes[-1]
    ax.plot(res.frequencies, res.spectrum, lw=0.7, color="k")
    ax.set_xlim(0, min(res.fs / 2, 1000))
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("envelope amplitude")
    ax.set_title("envelope spectrum", fontsize=9, loc="left")
    return _finish(fig, path)


def plot_envelope_spectrum(f, amplitude, faults=(), *, ranking=None, fmax=None, title="",
                           path=None, unit="amplitude"):
    """Envelope spectrum with markers at every line of each fault (``k f`` solid, ``k f +/-
    l s`` of its first modulation dotted) and, with ``ranking`` (scores or assessments),
    each fault's score and whether it is detected or present."""
    fig, ax = plt.subplots(figsize=(9, 3.6), constrained_layout=True)
    fmax = fmax or min(f[-1], 5 * max((fl.frequency for fl in faults), default=f[-1] / 5))
    keep = f <= fmax
    ax.plot(f[keep], amplitude[keep], lw=0.7, color="k", label="envelope spectrum")
    top = float(np.max(amplitude[keep][1:])) if np.any(keep) else 1.0
    for i, fl in enumerate(faults):
        col = _color(fl.name, i)
        for k, l, c in fl.lines():
            if c > fmax:
                continue
            label = f"{fl.name} ({fl.frequency:.2f} Hz)" if (k, l) == (1, 0) else None
            if (k, l) == (1, 1):
                label = f"{fl.name} sidebands (+/- {fl.modulation:.2f} Hz)"
            ax.axvline(c, color=col, lw=0.9 if l == 0 else 0.5, ls="-" if l == 0 else ":",
                       alpha=0.8, label=label)
    if ranking:
        def status(r):
            if getattr(r, "present", False):
                return " (present)"
            return " (detected)" if r.detected else ""
        txt = "\n".join(f"{r.fault}: {r.score:.1f} dB{status(r)}" for r in ranking)
        ax.text(0.99, 0.97, txt, transform=ax.transAxes, ha="right", va="top", fontsize=8,
                bbox=dict(fc="white", ec="0.7"))
    ax.set_xlim(0, fmax)
    ax.set_ylim(0, 1.1 * top)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel(unit)
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    return _finish(fig, path)


def plot_line_spectrum(f, amplitude, marks=None, *, floor=None, fmax=None, fmin=0.0, title="",
                       path=None, unit="amplitude", labels=None):
    """A spectrum in dB with marked positions (e.g. the lines a reading uses).

    Parameters
    ----------
    marks : dict, optional
        ``{label: [Hz, ...]}``; each set is drawn as small triangles on the spectrum.
    floor : float, optional
        A reference level (e.g. the spectrum's median) drawn as a dotted line.
    labels : list of (Hz, str), optional
        Text annotations (e.g. the formulas of the strongest lines).
    """
    fig, ax = plt.subplots(figsize=(9, 3.6), constrained_layout=True)
    f = np.asarray(f, dtype=float)
    a = np.asarray(amplitude, dtype=float)
    fmax = fmax or f[-1]
    keep = (f >= fmin) & (f <= fmax)
    ref = float(np.max(a[keep])) if np.any(keep) and np.max(a[keep]) > 0 else 1.0
    db = 20 * np.log10(np.maximum(a, ref * 1e-8) / ref)
    ax.plot(f[keep], db[keep], lw=0.6, color="k", label="spectrum")
    if floor is not None and floor > 0:
        ax.axhline(20 * np.log10(floor / ref), color="0.5", ls=":", lw=1, label="floor (median)")
    for i, (label, pos) in enumerate((marks or {}).items()):
        pos = np.asarray([p for p in pos if fmin <= p <= fmax], dtype=float)
        if pos.size == 0:
            continue
        j = np.clip(np.round((pos - f[0]) / (f[1] - f[0])).astype(int), 0, f.size - 1)
        ax.plot(pos, db[j] + 3, "v", ms=4, color=_color(label, i), label=f"{label} ({pos.size})")
    for hz, text in labels or []:
        if fmin <= hz <= fmax:
            j = int(np.clip(round((hz - f[0]) / (f[1] - f[0])), 0, f.size - 1))
            ax.annotate(text, (hz, db[j]), xytext=(3, 4), textcoords="offset points", fontsize=6,
                        rotation=60, color="0.25")
    ax.set_xlim(fmin, fmax)
    ax.set_ylim(max(-100.0, float(np.min(db[keep])) - 3) if np.any(keep) else -100, 12)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel(f"{unit} (dB re strongest)")
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper right", fontsize=7)
    return _finish(fig, path)


def plot_coherence(res, reading=None, *, thresholds=(0.65, 0.85), fmax=None, title="",
                   path=None):
    """Coherence against frequency, thresholds, chance level and characteristic positions."""
    fig, ax = plt.subplots(figsize=(9, 3.2), constrained_layout=True)
    f, c = res.frequencies, res.coherence
    fmax = fmax or f[-1]
    keep = f <= fmax
    ax.plot(f[keep], c[keep], lw=0.7, color="0.3", label="coherence")
    for t, ls in zip(sorted(thresholds), ("--", "-.")):
        ax.axhline(t, color="tab:orange", ls=ls, lw=1, label=f"threshold {t}")
    ax.axhline(res.chance_level, color="0.5", ls=":", lw=1,
               label=f"chance level ({res.n_effective:.0f} averages, {int(res.alpha * 100)} %)")
    if reading is not None and reading.positions_hz.size:
        sel = reading.positions_hz <= fmax
        ax.plot(reading.positions_hz[sel], reading.values[sel], "v", color="tab:red", ms=5,
                label=f"{reading.name} lines: {reading.above.get(max(thresholds), 0)} > "
                      f"{max(thresholds)}, {reading.above.get(min(thresholds), 0)} > "
                      f"{min(thresholds)}")
    ax.set_xlim(0, fmax)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("magnitude-squared coherence")
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper right", fontsize=7)
    return _finish(fig, path)


def _finish(fig, path):
    if path is not None:
        fig.savefig(path, dpi=120)
        plt.close(fig)
        return path
    return fig
