"""Analysis of the study: envelope spectra, line accounting, fault-specific lines and the
coherence rankings.

Everything is computed from the result files (signal, ``frequencies`` and
``scenario_toml`` attributes), so ``report/lines.json`` can be recomputed from
``results/`` alone.

**Pipelines.**  Each scenario's carrier IAS goes through :func:`epicycle.dsp.benchmark`
with the steps of one of :data:`PIPELINES`: ``"envelope"`` (the Hilbert envelope of the
IAS) or ``"benchmark"`` (the paper's: linear prediction fitted on the *healthy*
scenario and applied to the faulty one, MED, EMD with the IMF chosen by kurtosis and
correlation, Hilbert envelope).  :data:`STUDY_PIPELINE` is the one the study reports
with; the choice was measured (docs/lines.md, and the report's pipeline comparison).

**Lines.**  Every line decision uses one spectrum, :func:`epicycle.dsp.peaks.line_spectrum`
of the envelope (Blackman-Harris, floor = median over 5 Hz - 1 kHz), and the catalogue
of the scenario's own faults (:mod:`epicycle.lines`):

* strong lines: :func:`epicycle.dsp.peaks.strong_lines` (> 20 x floor, within 40 dB of
  the strongest line); explained: a catalogue line within one bin;
* a fault's **fault-specific lines**: primary lines of its family that hold a line in
  the single-fault signal (> 5 x floor, +/- 1 bin) and are at least
  :data:`SPECIFIC_DB` above the same position in the healthy signal;
* the coupling of a combined case with its single faults is measured in
  :mod:`epicycle.study.coupling` (line evidence, measures, controls, verdicts).
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from epicycle.dsp import benchmark
from epicycle.dsp.bands import FaultSpec
from epicycle.dsp.peaks import largest_peaks, line_spectrum, strong_lines
from epicycle.lines import Bounds, catalogue, fault_signatures

PIPELINES = {
    "envelope": {"lp": False, "med": False, "band": None},
    "benchmark": {"lp": True, "med": True, "band": "emd", "oversample": 2},
}
"""Pipeline steps by name (``benchmark``: linear prediction fitted on the healthy record)."""

STUDY_PIPELINE = "envelope"
"""The pipeline of the study's spectra, lines and coherences (docs/lines.md: measured)."""

SPECIFIC_DB = 6.0
"""A fault-specific line stands at least this much above the healthy signal there, dB."""

BOUNDS = Bounds()
"""Catalogue orders of the study (defaults of :class:`epicycle.lines.Bounds`)."""

NPERSEG, NOVERLAP = 4096, 2048
"""Coherence segments for the study's 2 s records: 4096 samples (0.41 s, 2.4 Hz bins at
10 kHz) with 50 % overlap: 8 segments and a chance level near 0.4, below the 0.65
threshold.  Shorter records (test runs) use :func:`segments`."""

PAPER_DOMINANT = {
    "dcomb-io": ["outer"], "dcomb-ib": ["inner"], "dcomb-ob": ["outer"], "dcomb-iob": ["inner"],
    "lcomb-io": ["outer"], "lcomb-ib": ["inner"], "lcomb-ob": ["outer"],
    "lcomb-iob": ["inner", "outer"],
}
"""The paper's statement (sec. 5) of which single fault dominates each combined case
(for lcomb-iob: inner and outer "have an equivalent impact")."""


def segments(n: int) -> tuple[int, int]:
    """Segment length and overlap for a record of ``n`` samples: 4096/2048, or for short
    records the largest power of two giving at least 7 half-overlapping segments."""
    if n >= 4 * NPERSEG:
        return NPERSEG, NOVERLAP
    seg = 1 << int(np.floor(np.log2(max(n / 4, 8))))
    return seg, seg // 2


@dataclass
class ScenarioAnalysis:
    """One scenario, analysed: its pipeline result, line spectrum and catalogue."""

    id: str
    fs: float
    pipeline: object
    frequencies: dict
    faults: list
    n_balls: int
    spectrum: object
    catalogue: object
    strongest_hz: list = field(default_factory=list)
    """The five highest local maxima of the envelope spectrum in 5 Hz - 1 kHz (Hz)."""

    @property
    def envelope(self):
        return self.pipeline.envelope


def read_result(path) -> dict:
    """Signal and metadata of a study result file."""
    with h5py.File(path, "r") as fh:
        x = np.asarray(fh["signals/carrier_speed"])
        fs = float(fh["signals"].attrs["fs"])
        freqs = json.loads(fh.attrs["frequencies"])
        scen = tomllib.loads(fh.attrs["scenario_toml"])
    from epicycle.simulation.scenario import geometry
    return {"x": x - x.mean(), "fs": fs, "frequencies": freqs,
            "faults": scen.get("faults", []), "n_balls": geometry(scen["bearing"]).n_balls,
            "harmonics": scen.get("model", {}).get("harmonics", 1)}


def analyse_scenario(path, sid: str, pipeline: str = STUDY_PIPELINE, reference=None,
                     bounds: Bounds = BOUNDS) -> ScenarioAnalysis:
    """Analyse one result file; ``reference`` is the healthy signal (for the linear
    prediction of the ``benchmark`` pipeline)."""
    r = read_result(path)
    steps = dict(PIPELINES[pipeline])
    if steps["lp"] and reference is not None:
        res = benchmark(r["x"], fs=r["fs"], reference=reference, **steps)
    else:
        res = benchmark(r["x"], fs=r["fs"], **steps)
    spec = line_spectrum(res.envelope, fs=r["fs"])
    cat = catalogue(r["frequencies"], r["n_balls"], fault_signatures(r["faults"], r["n_balls"],
                                                                      harmonics=r["harmonics"]),
                    bounds=bounds)
    strongest = [float(v) for v in largest_peaks(spec, 5)]
    return ScenarioAnalysis(sid, r["fs"], res, r["frequencies"], r["faults"], r["n_balls"],
                            spec, cat, strongest)


def analyse_all(paths: dict, pipeline: str = STUDY_PIPELINE, healthy: str = "healthy") -> dict:
    """``{id: ScenarioAnalysis}`` for ``{id: path}``; the healthy scenario first, its raw
    signal the reference of the linear prediction."""
    out = {}
    ref = None
    if healthy in paths:
        ref = read_result(paths[healthy])["x"]
        out[healthy] = analyse_scenario(paths[healthy], healthy, pipeline, ref)
    for sid, p in paths.items():
        if sid != healthy:
            out[sid] = analyse_scenario(p, sid, pipeline, ref)
    return out


def fault_family(sa: ScenarioAnalysis) -> str:
    """The family (fault kind) of a single-fault scenario."""
    if len(sa.faults) != 1:
        raise ValueError(f"{sa.id}: {len(sa.faults)} faults; a single fault is needed")
    return sa.faults[0]["kind"]


def specific_lines(single: ScenarioAnalysis, healthy: ScenarioAnalysis):
    """``(candidates, read)``: the fault family's primary lines in the band that stand
    :data:`SPECIFIC_DB` above the healthy signal, and those of them that hold a line."""
    fam = fault_family(single)
    lo, hi = single.spectrum.band
    lines = [ln for ln in single.catalogue.family(fam) if lo <= ln.frequency <= hi]
    if not lines:
        return [], []
    pos = np.array([ln.frequency for ln in lines])
    a_s = np.nan_to_num(single.spectrum.at(pos))
    a_h = np.nan_to_num(healthy.spectrum.at(pos))
    specific = a_s >= a_h * 10 ** (SPECIFIC_DB / 20)
    holds = single.spectrum.holds(pos)
    cand = [ln for ln, s in zip(lines, specific) if s]
    read = [ln for ln, s, h in zip(lines, specific, holds) if s and h]
    return cand, read


def accounting(single: ScenarioAnalysis, healthy: ScenarioAnalysis) -> dict:
    """Line accounting of one single-fault scenario (the ``report/lines.json`` entry)."""
    spec = single.spectrum
    df = spec.resolution
    cand, read = specific_lines(single, healthy)
    strong = strong_lines(spec)
    expl = [single.catalogue.explain(f, df) for f in strong]
    paper = paper_positions(single)
    paper = [p for p in paper if spec.band[0] <= p <= spec.band[1]]
    return {
        "read": len(read), "holding": int(np.count_nonzero(spec.holds([ln.frequency for ln in read])))
        if read else 0,
        "candidates": len(cand),
        "candidates_holding": int(np.count_nonzero(spec.holds([ln.frequency for ln in cand])))
        if cand else 0,
        "strong": int(strong.size), "explained": int(sum(e is not None for e in expl)),
        "explained_primary": int(sum(e is not None and e.tier == "primary" for e in expl)),
        "unexplained_hz": [round(float(f), 3) for f, e in zip(strong, expl) if e is None],
        "coverage": round(single.catalogue.coverage(*spec.band, df), 4),
        "coverage_primary": round(_primary_coverage(single, df), 4),
        "paper": {"read": len(paper),
                  "holding": int(np.count_nonzero(spec.holds(paper))) if paper else 0},
        "resolution_hz": round(df, 6),
        "lines_hz": [round(ln.frequency, 4) for ln in read],
        "strongest": [{"hz": round(float(f), 3), "formula": e.formula if e else None,
                       "family": e.family if e else None} for f, e in zip(strong[:5], expl[:5])],
    }


def _primary_coverage(sa, df):
    from epicycle.lines import Catalogue
    prim = [ln for ln in sa.catalogue.lines if ln.tier == "primary"]
    c = Catalogue(prim, sa.catalogue.families, sa.catalogue.frequencies, sa.catalogue.frame,
                  sa.catalogue.bounds)
    return c.coverage(*sa.spectrum.band, df)


# ---- the paper's positions -------------------------------------------------------------

def paper_spec(kind: str, location: str, f: dict, harmonics: int = 4) -> FaultSpec:
    """The characteristic lines the paper's text names (secs. 4.3.1-4.3.2), as a
    FaultSpec: inner ``k BPFI^c`` (localized: +/- ``f_o^c``), outer ``k BPFO^c`` +/- ``l
    f_o`` (distributed, Fig. 6) or ``f_o^c`` (localized, Fig. 8b), ball ``k 2 f_b^c``
    +/- ``l f_cg^c``."""
    if location == "inner":
        return FaultSpec("inner", f["bpfi_c"], f["f_o_c"] if kind == "localized" else 0.0,
                         harmonics, 1 if kind == "localized" else 0)
    if location == "outer":
        return FaultSpec("outer", f["bpfo_c"], f["f_o"] if kind == "distributed" else f["f_o_c"],
                         harmonics, 2)
    return FaultSpec("ball", f["bsf2_c"], f["f_cg_c"], harmonics, 2)


def paper_positions(sa: ScenarioAnalysis) -> list:
    """The paper's positions for a single-fault scenario (Hz)."""
    from epicycle.model import features
    kind = features.get(fault_family(sa))
    spec = paper_spec("distributed" if kind.pattern == "waviness" else "localized",
                      kind.location, sa.frequencies)
    return [c for _, _, c in spec.lines()]


# ---- the envelope of the study's pipeline ----------------------------------------------

def envelope(x, fs: float, pipeline: str = STUDY_PIPELINE):
    """The envelope the study analyses, of a raw IAS record (a pipeline without linear
    prediction: the coupling readings add noise and cut records, so they cannot use a
    filter fitted on another record)."""
    steps = dict(PIPELINES[pipeline])
    if steps["lp"]:
        raise ValueError(f"pipeline {pipeline!r} fits its linear prediction on the healthy "
                         "record; the coupling readings need one without")
    return benchmark(x, fs=fs, **steps).envelope


def write_table(rows: list, cols: list, path: Path) -> Path:
    """Write ``rows`` (dicts) as CSV with the columns ``cols`` (a missing value empty),
    atomically: a reader never sees half a table."""
    import csv
    tmp = path.with_name(f".{path.name}.tmp")
    with tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for row in rows:
            w.writerow({c: row.get(c, "") for c in cols})
    tmp.replace(path)
    return path


def save_json(path: Path, data) -> Path:
    """Write JSON atomically (temporary file, then rename)."""
    import os
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=1, sort_keys=True))
    os.replace(tmp, path)
    return path
