"""The diagnosis of the four CWRU records (skipped when shared/data/cwru is absent).

Findings reported honestly: the inner (105) and outer (130) records rank their fault
first, inside the slip tolerance, and it is the only fault *present* (the confirmation
rule of epicycle.dsp.bands); the healthy record (97) has nothing present and no score
above the documented threshold; the ball record (222) ranks "ball" first, below the
15 dB detection threshold, with nothing present ("probably diagnosable" in Smith &
Randall 2015).
"""

import json
import subprocess
import sys

import pytest
from conftest import CWRU

from epicycle.diagnose import DETECTION_DB, diagnose

pytestmark = pytest.mark.skipif(not CWRU.is_dir(), reason="shared/data/cwru is not present")

RECORDS = {"105": ("12k_Drive_End_IR007_0_105.mat", 12000, "inner"),
           "130": ("12k_Drive_End_OR007@6_0_130.mat", 12000, "outer"),
           "222": ("12k_Drive_End_B021_0_222.mat", 12000, "ball"),
           "97": ("normal_0_97.mat", 48000, None)}


@pytest.mark.parametrize("rec", ["105", "130"])
def test_race_faults_rank_first_and_alone_present(rec):
    name, fs, truth = RECORDS[rec]
    out = diagnose(CWRU / name, fs=fs, bearing="6205")
    best = out["ranking"][0]
    assert best["fault"] == truth and best["detected"]
    assert abs(best["frequency_hz"] - best["expected_hz"]) <= out["tolerance"] * best["expected_hz"]
    # present means present: the other families' high scores come from shared lines
    assert out["present"] == [truth], [(r["fault"], r["reason"]) for r in out["ranking"]]
    assert len([c for c in best["confirming"] if c["modulation"] == 0]) >= 2


def test_healthy_record_has_nothing_present():
    name, fs, _ = RECORDS["97"]
    out = diagnose(CWRU / name, fs=fs, bearing="6205")
    assert all(r["score"] < DETECTION_DB for r in out["ranking"]), out["ranking"]
    assert out["present"] == []


def test_ball_record_report():
    name, fs, _ = RECORDS["222"]
    out = diagnose(CWRU / name, fs=fs, bearing="6205")
    best = out["ranking"][0]
    # what the pipeline finds (see the module docstring): ball first, not above threshold,
    # nothing present (its lines stand 12-15 dB, below the 20 dB of a confirmed line)
    assert best["fault"] == "ball"
    assert abs(best["frequency_hz"] - best["expected_hz"]) <= 0.02 * best["expected_hz"]
    assert out["present"] == []


def test_cli_json(tmp_path):
    name, fs, _ = RECORDS["105"]
    proc = subprocess.run([sys.executable, "-m", "epicycle.cli", "diagnose", str(CWRU / name),
                           "--fs", str(fs), "--bearing", "6205", "--json", "--figures",
                           str(tmp_path)], capture_output=True, text=True, check=True)
    out = json.loads(proc.stdout)
    assert out["ranking"][0]["fault"] == "inner"
    assert {"fault", "score", "frequency_hz"} <= set(out["ranking"][0])
    assert all((tmp_path / p.split("/")[-1]).exists() for p in out["figures"])


def test_contradicting_rpm_is_an_error():
    name, fs, _ = RECORDS["105"]
    with pytest.raises(ValueError, match="contradicts"):
        diagnose(CWRU / name, fs=fs, rpm=1500, bearing="6205")
