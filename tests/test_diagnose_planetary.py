"""The loop closed with the simulator: planet-bearing spalls simulated at an operating
point other than the default (50 rad/s of the outer race against 70, 80 N m against
120), recorded by a fixed sensor on the ring and as the carrier IAS, both with white
noise at 0 dB SNR, then diagnosed by ``diagnose --gearbox`` against a healthy record of
the same operating point (docs/results.md: the measured outcomes of every case)."""

import copy
import json
import subprocess
import sys

import pytest
from conftest import ROOT

from epicycle.dsp.cli import diagnose
from epicycle.simulation import scenario as scn

OPERATING = {"outer_race_speed": 50.0, "load_torque": 80.0}
SPALLS = {
    "inner": {"kind": "inner_spall", "planet": 1, "depth": 10e-6, "width": 0.05, "start": 4.6874},
    "outer": {"kind": "outer_spall", "planet": 1, "depth": 10e-6, "width": 0.05},
    "ball": {"kind": "ball_spall", "planet": 1, "depth": 10e-6, "width": 0.3, "ball": 1},
}
CASES = {"healthy": [], "inner": ["inner"], "outer": ["outer"], "ball": ["ball"],
         "inner+outer": ["inner", "outer"]}
GEARBOX_TOML = f"""base = "default"
[scenario]
name = "loop_gearbox"
[model]
housing = false
[operating]
outer_race_speed = {OPERATING['outer_race_speed']}
load_torque = {OPERATING['load_torque']}
"""


def scenario(name, seed):
    data = {"base": "default", "scenario": {"name": name.replace("+", "_")},
            "model": {"variant": "all-faults", "housing": False}, "operating": OPERATING,
            # 8 s at 20 kHz: the sensor keeps the bearings' 6 kHz sprung-mass path
            "simulation": {"run_in": 0.3, "duration": 8.0, "fs": 20000.0, "noise_snr_db": 0.0,
                           "seed": seed},
            "sensors": [{"name": "top", "angle": 1.5707963, "width": 3.14159}],
            "faults": [copy.deepcopy(SPALLS[k]) for k in CASES[name]]}
    return scn.from_dict(data)


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    from epicycle.study.runner import run_study
    out = tmp_path_factory.mktemp("loop")
    scen = [({"id": name, "group": "loop"}, scenario(name, seed))
            for seed, name in enumerate(CASES, start=11)]
    manifest = run_study(scen, out, workers=2, progress=False)
    assert all(v["status"] == "complete" for v in manifest.values()), manifest
    gearbox = out / "gearbox.toml"
    gearbox.write_text(GEARBOX_TOML)
    return out, gearbox


def _present(loop, name, channel, frame):
    out, gearbox = loop
    res = diagnose(out / f"{name}.h5", channel=channel, gearbox=gearbox, frame=frame,
                   reference=out / "healthy.h5")
    return set(res["present"]), res


SINGLES = ["inner", "outer", "ball"]
CHANNELS = [("carrier_speed", "carrier"), ("sensor_top", "fixed")]


@pytest.mark.slow
@pytest.mark.parametrize("channel, frame", CHANNELS)
@pytest.mark.parametrize("fault", SINGLES)
def test_single_spalls_are_present_and_alone(loop, fault, channel, frame):
    present, res = _present(loop, fault, channel, frame)
    assert present == {fault}, (fault, channel, res["ranking"][:3])
    assert res["ranking"][0]["fault"] == fault


@pytest.mark.slow
@pytest.mark.parametrize("channel, frame", CHANNELS)
def test_nothing_is_present_on_the_healthy_gearbox(loop, channel, frame):
    out, gearbox = loop
    # a second healthy record (another noise seed) against the first
    other = out / "healthy2.h5"
    from epicycle.simulation.run import simulate
    if not other.exists():
        simulate(scenario("healthy", 99), other, progress=False)
    res = diagnose(other, channel=channel, gearbox=gearbox, frame=frame,
                   reference=out / "healthy.h5")
    assert res["present"] == [], res["ranking"][:3]


@pytest.mark.slow
def test_the_combined_case_from_the_carrier_ias(loop):
    present, res = _present(loop, "inner+outer", "carrier_speed", "carrier")
    assert present == {"inner", "outer"}, res["ranking"][:3]


@pytest.mark.slow
def test_the_combined_case_from_the_fixed_sensor_marks_nothing_false(loop):
    """Measured: the fixed sensor at 0 dB SNR finds the inner spall of the combined case
    and misses the outer one (its harmonics stand 16-19 dB above the floor but lack the
    required f_o^c sidebands); what it marks present must be true."""
    present, res = _present(loop, "inner+outer", "sensor_top", "fixed")
    assert "inner" in present and present <= {"inner", "outer"}, res["ranking"][:3]


@pytest.mark.slow
def test_without_a_reference_the_inner_race_is_not_claimed(loop):
    """In the carrier frame an inner-race fault sits on the healthy bearings' compliance
    lines: without a healthy reference it is never marked present, and says why."""
    out, gearbox = loop
    res = diagnose(out / "inner.h5", channel="carrier_speed", gearbox=gearbox)
    inner = next(r for r in res["ranking"] if r["fault"] == "inner")
    assert not inner["present"] and "reference" in inner["reason"]


@pytest.mark.slow
def test_command_line_with_teeth_and_figures(loop, tmp_path):
    out, _ = loop
    proc = subprocess.run(
        [sys.executable, "-m", "epicycle.cli", "diagnose", str(out / "outer.h5"), "--channel",
         "carrier_speed", "--teeth", "21", "33", "87", "--bearing", "6204", "--planets", "3",
         "--reference", str(out / "healthy.h5"), "--json", "--figures", str(tmp_path)],
        capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    assert res["present"] == ["outer"] and res["frame"] == "carrier"
    top = res["ranking"][0]
    assert top["fault"] == "outer" and top["confirming"]
    assert all(c["ratio_db"] >= res["line_threshold_db"] for c in top["confirming"])
    assert all((tmp_path / p.split("/")[-1]).exists() for p in res["figures"])
    bad = subprocess.run([sys.executable, "-m", "epicycle.cli", "diagnose", str(out / "outer.h5"),
                          "--channel", "carrier_speed", "--teeth", "21", "33", "80", "--planets",
                          "3"], capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and "ZR" in bad.stderr and "Traceback" not in bad.stderr
