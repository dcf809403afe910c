"""Analysis of the study: envelope spectra, characteristic lines, coherence rankings.

Each scenario's carrier IAS goes through :func:`epicycle.dsp.benchmark` with the steps
of :data:`STUDY_PIPELINE`.  The paper's full pipeline (linear prediction, MED, EMD + IMF
selection, Hilbert envelope) is drawn for one case (Fig. 4), but it is not the default
here, for a measured reason: on the noise-free simulated IAS the linear-prediction
residual is dominated, in every scenario including the healthy one, by impulses at the
gear-mesh rate (the stiffness steps of the tabulated mesh, Fig. 4) whose envelope
spectrum puts the mesh line (367.6 Hz) and a 73.5 Hz line (f_mesh - 294 Hz, the
carrier-load torsional mode; most likely their beat) far above the bearing lines; the
Hilbert envelope of the IAS itself shows the bearing lines (measured on 1 s runs:
LP+MED+EMD puts 73-74 Hz first in 6 of 8 cases; the plain envelope puts k n_b f_cg^c
first for inner waviness, f_o^c/BPFO^c for the outer spall, 2 f_b^c and its cage sidebands
for the ball spall; see the closing note of the study issue).  Re-measured with the
compiled Dormand-Prince integrator on the study's 2 s records: the full pipeline now puts
the right lines first for the three localized faults (f_o^c, BPFO^c; BPFI^c, 2 BPFI^c;
f_cg^c, 2 f_b^c and its cage sidebands, also with white noise at 10 dB SNR added), but
73.5 Hz first for the healthy case and for all four inner-waviness orders, and it agrees
with the paper in 4 of 8 combined cases against 5 of 8 for the plain envelope; so the
plain envelope stays the study's default.

For each combined fault, the coherence between its envelope signal and the envelope
signal of each of its single faults is read at that single fault's characteristic lines
(:func:`epicycle.dsp.fault_impact`); the counts above 0.65 and 0.85 rank the single
faults, and the ranking is compared, line by line, with the paper's
statements (sec. 5).  Nothing here is tuned to agree with the paper.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from epicycle.dsp import benchmark, fault_impact
from epicycle.dsp.bands import FaultSpec, band_metrics

STUDY_PIPELINE = {"lp": False, "med": False, "band": None}
"""Pipeline steps used for the study's spectra and coherence (see the module docstring)."""

PAPER_PIPELINE = {"lp": True, "med": True, "band": "emd"}

NPERSEG, NOVERLAP = 4096, 2048
"""Coherence segments for the study's 2 s records: 4096 samples (0.41 s, 2.4 Hz bins at
10 kHz) with 50 % overlap: 8 segments and a chance level near 0.4, below the 0.65
threshold.  Shorter records (test runs) use :func:`segments`."""


def segments(n: int) -> tuple[int, int]:
    """Segment length and overlap for a record of ``n`` samples: 4096/2048, or for short
    records the largest power of two giving at least 7 half-overlapping segments."""
    if n >= 4 * NPERSEG:
        return NPERSEG, NOVERLAP
    seg = 1 << int(np.floor(np.log2(max(n / 4, 8))))
    return seg, seg // 2

PAPER_DOMINANT = {
    "dcomb-io": ["outer"], "dcomb-ib": ["inner"], "dcomb-ob": ["outer"], "dcomb-iob": ["inner"],
    "lcomb-io": ["outer"], "lcomb-ib": ["inner"], "lcomb-ob": ["outer"],
    "lcomb-iob": ["inner", "outer"],
}
"""The paper's statement (sec. 5) of which single fault dominates each combined case
(for lcomb-iob: inner and outer "have an equivalent impact")."""


def fault_lines(kind: str, location: str, f: dict, harmonics: int = 4) -> FaultSpec:
    """Characteristic lines of a fault (paper secs. 4.3.1-4.3.2), as a FaultSpec."""
    if location == "inner":
        return FaultSpec("inner", f["bpfi_c"], f["f_o_c"] if kind == "localized" else 0.0,
                         harmonics, 1 if kind == "localized" else 0)
    if location == "outer":
        # distributed: the paper's k n_b (f_o^c - f_cg^c) +/- l f_o (Fig. 6); localized: the
        # defect turns through the load zone at f_o^c, so its sidebands are l f_o^c (Fig. 8b)
        return FaultSpec("outer", f["bpfo_c"], f["f_o"] if kind == "distributed" else f["f_o_c"],
                         harmonics, 2)
    return FaultSpec("ball", f["bsf2_c"], f["f_cg_c"], harmonics, 2)


@dataclass
class ScenarioAnalysis:
    id: str
    fs: float
    pipeline: object
    frequencies: dict
    strongest_hz: list = field(default_factory=list)


def analyse_scenario(path: Path, sid: str, pipeline: dict | None = None) -> ScenarioAnalysis:
    with h5py.File(path, "r") as fh:
        x = np.asarray(fh["signals/carrier_speed"])
        fs = float(fh["signals"].attrs["fs"])
        import json
        freqs = json.loads(fh.attrs["frequencies"])
    res = benchmark(x - x.mean(), fs=fs, **(STUDY_PIPELINE if pipeline is None else pipeline))
    f, a = res.frequencies, res.spectrum
    band = (f > 2) & (f < 0.8 * freqs["f_mesh"])  # bearing lines, below the gear mesh
    top = np.argsort(a[band])[-5:][::-1]
    return ScenarioAnalysis(sid, fs, res, freqs, [float(f[band][i]) for i in top])


def line_check(sa: ScenarioAnalysis, spec: FaultSpec):
    """Band metrics of the fault's central lines in the scenario's envelope spectrum."""
    return band_metrics(sa.pipeline.frequencies, sa.pipeline.spectrum, spec, tolerance=0.0)


def impact(combined: ScenarioAnalysis, singles: dict, kinds: dict):
    """Fault-impact ranking of a combined case against its single faults.

    ``singles`` and ``kinds`` are keyed by a name that ends in the fault's location
    (``"outer"``, or ``"d-outer"`` / ``"l-outer"`` when both families appear).
    """
    f = combined.frequencies
    positions = {}
    sig = {}
    for name, sa in singles.items():
        spec = fault_lines(kinds[name], name.split("-")[-1], f)
        positions[name] = [c for _, _, c in spec.lines() if c < 0.45 * combined.fs]
        sig[name] = sa.pipeline.envelope
    seg, ov = segments(combined.pipeline.envelope.size)
    return fault_impact(combined.pipeline.envelope, sig, positions, fs=combined.fs,
                        nperseg=seg, noverlap=ov)


def agreement(sid: str, order: list) -> str:
    """'agrees' / 'disagrees' with the paper's dominant fault, or '-' if none stated."""
    want = PAPER_DOMINANT.get(sid)
    if want is None:
        return "-"
    if len(want) == 1:
        return "agrees" if order[0] == want[0] else "disagrees"
    return "agrees" if set(order[:len(want)]) == set(want) else "disagrees"
