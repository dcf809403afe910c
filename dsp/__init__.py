"""Bearing diagnostics for any signal: the benchmark envelope pipeline, fault bands and
coherence.  Knows nothing of the model (works on measured data too)."""

from .bands import (
    BandMetric,
    FaultAssessment,
    FaultScore,
    FaultSpec,
    assess_faults,
    band_metrics,
    rank_faults,
)
from .coherence import fault_impact, msc, read_positions
from .emd import emd, select_imf
from .envelope import amplitude_spectrum, envelope, envelope_spectrum
from .kurtogram import kurtogram
from .med import med
from .pipeline import PipelineResult, benchmark
from .prediction import ar_fit, linear_prediction

__all__ = ["BandMetric", "FaultAssessment", "FaultScore", "FaultSpec", "PipelineResult",
           "amplitude_spectrum", "ar_fit", "assess_faults", "band_metrics", "benchmark", "emd",
           "envelope", "envelope_spectrum", "fault_impact", "kurtogram", "linear_prediction",
           "med", "msc", "rank_faults", "read_positions", "select_imf"]
