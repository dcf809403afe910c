"""The loop closed with the simulator: planet-bearing spalls simulated at an operating
point other than the default (50 rad/s of the outer race against 70, 80 N m against
120), recorded by a fixed sensor on the ring and as the carrier IAS, both with white
noise at 0 dB SNR, then diagnosed by ``diagnose --gearbox`` against a healthy record of
the same operating point.  The cases are the loop's (``epicycle.study.scenarios``
``build_loop``); ``python -m epicycle.study.experiments diagnosis`` runs all of them,
the distributed faults included (docs/results.md)."""

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT

from epicycle.diagnose import diagnose
from epicycle.study.scenarios import build_loop

CASES = ("healthy", "healthy-b", "loc-inner", "loc-outer", "loc-ball", "lcomb-io")


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    from epicycle.study.runner import run_study
    out = tmp_path_factory.mktemp("loop")
    # 8 s records, not the loop's 16 s: the fixture's six simulations were the suite's
    # longest step (212 s of 441); what 16 s adds is the fixed sensor's weaker spall of
    # the combined case (test_the_combined_spalls_are_both_present), measured by
    # ``python -m epicycle.study.experiments diagnosis`` (docs/results.md)
    scen = build_loop(CASES, record={"duration": 8.0})
    # the healthy gearbox at 15 % less load: a reference at another load (10 % reads
    # 1.21 on the sensor, at the rule's 1.2: docs/results.md item 19)
    from epicycle.study.scenarios import LOOP_OPERATING
    (d, other), = build_loop(["healthy"], record={"duration": 8.0},
                             operating={**LOOP_OPERATING,
                                        "load_torque": 0.85 * LOOP_OPERATING["load_torque"]})
    manifest = run_study(scen + [({**d, "id": "healthy-lighter"}, other)], out, workers=2,
                         progress=False)
    assert all(v["status"] == "complete" for v in manifest.values()), manifest
    gearbox = out / "gearbox.toml"
    # the gearbox for --gearbox: the healthy case's own scenario (one source)
    gearbox.write_text(scen[0][1].to_toml())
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
    present, res = _present(loop, f"loc-{fault}", channel, frame)
    assert present == {fault}, (fault, channel, res["ranking"][:3])
    assert res["ranking"][0]["fault"] == fault


@pytest.mark.slow
@pytest.mark.parametrize("channel, frame", CHANNELS)
def test_nothing_is_present_on_the_healthy_gearbox(loop, channel, frame):
    # a second healthy record (another noise seed) against the first
    present, res = _present(loop, "healthy-b", channel, frame)
    assert present == set(), res["ranking"][:3]


@pytest.mark.slow
@pytest.mark.parametrize("channel, frame", CHANNELS)
def test_the_combined_spalls_are_both_present(loop, channel, frame):
    """Inner + outer spalls on one planet bearing: both present, nothing else, from the
    carrier IAS; from the fixed sensor, at the fixture's 8 s, nothing but the truth and
    the inner spall among it (the outer spall's load-zone sidebands stand 9-10 dB over
    the floor there, 12 needed: the loop records 16 s, where both are present,
    docs/results.md)."""
    present, res = _present(loop, "lcomb-io", channel, frame)
    why = [(r["fault"], r["reason"]) for r in res["ranking"]]
    if channel == "carrier_speed":
        assert present == {"inner", "outer"}, why
    else:
        assert "inner" in present and present <= {"inner", "outer"}, why


@pytest.mark.slow
def test_without_a_reference_the_inner_race_is_not_claimed(loop):
    """In the carrier frame an inner-race fault sits on the healthy bearings' compliance
    lines: without a healthy reference it is never marked present, and says why."""
    out, gearbox = loop
    res = diagnose(out / "loc-inner.h5", channel="carrier_speed", gearbox=gearbox)
    inner = next(r for r in res["ranking"] if r["fault"] == "inner")
    assert not inner["present"] and "reference" in inner["reason"]


@pytest.mark.slow
def test_command_line_with_teeth_and_figures(loop, tmp_path):
    out, _ = loop
    proc = subprocess.run(
        [sys.executable, "-m", "epicycle.cli", "diagnose", str(out / "loc-outer.h5"), "--channel",
         "carrier_speed", "--teeth", "21", "33", "87", "--bearing", "6204", "--planets", "3",
         "--reference", str(out / "healthy.h5"), "--json", "--figures", str(tmp_path)],
        capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    assert res["present"] == ["outer"] and res["frame"] == "carrier"
    top = res["ranking"][0]
    assert top["fault"] == "outer" and top["confirming"]
    # a confirming line stands line_db above the local median, or PAIR_DB lower when it is
    # one of both first sidebands of a harmonic (dsp.bands module docstring)
    from epicycle.dsp.bands import PAIR_DB
    # 0.005: the JSON rounds ratio_db to 0.01 dB
    assert all(c["ratio_db"] >= res["line_threshold_db"] - PAIR_DB - 0.005
               for c in top["confirming"])
    assert any(c["ratio_db"] >= res["line_threshold_db"] for c in top["confirming"])
    assert all((tmp_path / p.split("/")[-1]).exists() for p in res["figures"])
    bad = subprocess.run([sys.executable, "-m", "epicycle.cli", "diagnose", str(out / "loc-outer.h5"),
                          "--channel", "carrier_speed", "--teeth", "21", "33", "80", "--planets",
                          "3", "--bearing", "6204"], capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and "ZR" in bad.stderr and "Traceback" not in bad.stderr


@pytest.mark.slow
@pytest.mark.parametrize("channel, frame", CHANNELS)
def test_a_reference_of_another_length_is_read_at_the_records_frequencies(loop, tmp_path,
                                                                          channel, frame):
    """A reference 0.5 % shorter than its record (the rule allows 1 %): its raw spectrum
    is evaluated at the record's frequencies (``diagnose.raw_spectra``), so a healthy
    record still shows nothing and a spall only itself.  Before (the reference's own
    grid read bin by bin against the record's: 5 Hz apart at 1 kHz), a healthy record
    on the detection sweep's gearbox read as three tooth faults, on the IAS and the
    sensor alike, and ``--matched`` stopped on numpy's broadcasting error."""
    from epicycle.simulation.output import read_signal
    out, gearbox = loop
    _, h = read_signal(out / "healthy.h5", channel)
    np.save(tmp_path / "short.npy", h[: int(h.size * 0.995)])
    kw = dict(fs=20000.0, gearbox=gearbox, frame=frame, progress=False,
              reference=tmp_path / "short.npy")
    for name, truth in (("healthy-b", set()), ("loc-outer", {"outer"})):
        _, x = read_signal(out / f"{name}.h5", channel)
        np.save(tmp_path / f"{name}.npy", x)
        assert set(diagnose(tmp_path / f"{name}.npy", **kw)["present"]) == truth, name


@pytest.mark.slow
@pytest.mark.parametrize("channel, frame", CHANNELS)
def test_a_reference_at_another_load_is_refused(loop, tmp_path, channel, frame):
    """The healthy gearbox at 15 % less load as the reference of a healthy record of the
    gearbox at its load, both as bare samples (no file states the load, as on a measured
    machine): the mesh's lines stand apart beyond the rule (diagnose.check_reference_level),
    a one-line error naming the rule; the reference at the record's load passes; the
    check can be turned off (``--any-reference-level``: the diagnosis then runs, and
    reads the difference of load as it may, docs/results.md item 17)."""
    import numpy as np

    from epicycle.diagnose import LEVEL_TOLERANCE
    from epicycle.simulation.output import read_signal
    out, gearbox = loop
    for name in ("healthy-b", "healthy", "healthy-lighter"):
        _, x = read_signal(out / f"{name}.h5", channel)
        np.save(tmp_path / f"{name}.npy", x)
    kw = dict(fs=20000.0, gearbox=gearbox, frame=frame, progress=False)
    with pytest.raises(ValueError, match="mesh's 8 strongest lines") as exc:
        diagnose(tmp_path / "healthy-b.npy", reference=tmp_path / "healthy-lighter.npy", **kw)
    ratio = float(str(exc.value).split(" stand ")[1].split(" times")[0])
    assert ratio > LEVEL_TOLERANCE and "load" in str(exc.value)
    assert diagnose(tmp_path / "healthy-b.npy", reference=tmp_path / "healthy.npy",
                    **kw)["present"] == []
    diagnose(tmp_path / "healthy-b.npy", reference=tmp_path / "healthy-lighter.npy",
             level_check=False, **kw)
    proc = subprocess.run(
        [sys.executable, "-m", "epicycle.cli", "diagnose", str(tmp_path / "healthy-b.npy"),
         "--fs", "20000", "--gearbox", str(gearbox), "--frame", frame, "--reference",
         str(tmp_path / "healthy-lighter.npy")], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2 and "--reference" in proc.stderr and "1.2 either way" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
