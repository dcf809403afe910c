"""Coupling as a measurement (epicycle.dsp.coupling, epicycle.study.coupling): fault-only
lines, line evidence against wrong position sets, the measures' positive and negative
controls on signals whose answer is built in, the verdict rule, and ``epicycle couple``.

The synthetic records are envelopes made of lines: a healthy set, and per fault a set of
its own lines on a comb of its own spacing, so that what each measure must answer is
known exactly.  Seeds are fixed; tolerances say where they come from.
"""

import json

import numpy as np
import pytest

from epicycle.dsp import coupling as dc
from epicycle.dsp.peaks import line_spectrum

FS, T = 2000.0, 8.0
N = int(FS * T)
t = np.arange(N) / FS

HEALTHY_HZ = [50.0, 100.0, 150.0, 200.0, 250.0]
A_HZ = [37.3 * k for k in range(1, 9)]       # fault A: a comb at 37.3 Hz
B_HZ = [23.9 * k + 0.6 for k in range(1, 13)]   # fault B: another comb


def lines(freqs, amp, rng):
    return sum(amp * np.cos(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi)) for f in freqs)


@pytest.fixture(scope="module")
def records():
    rng = np.random.default_rng(7)
    h = 5.0 + lines(HEALTHY_HZ, 0.3, rng)
    da = lines(A_HZ, 0.05, rng)
    db = lines(B_HZ, 0.03, rng)
    noise = np.random.default_rng(8)
    def rec(x):
        return x + noise.normal(0, 1e-3, N)
    return {"h": rec(h), "a": rec(h + da), "b": rec(h + db), "da": da, "db": db, "h0": h}


def test_fault_only_lines_are_the_faults_own(records):
    """The strong lines of a fault record that the healthy record lacks are its own lines,
    to within one bin (1/T = 0.125 Hz), and none of the healthy lines."""
    sa, sh = line_spectrum(records["a"], fs=FS), line_spectrum(records["h"], fs=FS)
    fo = dc.fault_only_lines(sa, sh)
    got = fo.frequencies
    assert len(got) == len(A_HZ)
    assert np.all(dc.near(got, A_HZ, 1 / T))
    assert not np.any(dc.near(got, HEALTHY_HZ, 1 / T))


def test_line_evidence_passes_the_right_positions_and_fails_wrong_ones(records):
    sa, sh = line_spectrum(records["a"], fs=FS), line_spectrum(records["h"], fs=FS)
    fo = dc.fault_only_lines(sa, sh)
    nulls = {f"shift {d}": np.asarray(A_HZ) + d for d in dc.EVIDENCE_SHIFTS}
    right = dc.line_evidence(fo, A_HZ, nulls, tol=1 / T)
    assert right.statistic == pytest.approx(1.0) and right.p_value == pytest.approx(1 / 163)
    # another fault's positions, and the right ones shifted by 1.7 Hz: no evidence
    for wrong in (B_HZ, np.asarray(A_HZ) + 1.7):
        nulls = {d: np.asarray(wrong) + d for d in dc.EVIDENCE_SHIFTS}
        ev = dc.line_evidence(fo, wrong, nulls, tol=1 / T)
        assert ev.statistic == 0.0 and ev.p_value == 1.0


def _freqs():
    """The default gearbox's frequencies (21/33/87, 6204, outer race at 70 rad/s)."""
    from epicycle.kinematics import planetary_frequencies
    return planetary_frequencies(70.0 * 33 / 87 / (2 * np.pi), 87, 33, 7.938e-3, 33.5e-3, 8,
                                 0.0, z_sun=21).as_dict()


def _mix(r, w):
    return r["a"] + w * (r["b"] - r["h"])


@pytest.mark.parametrize("w", [0.1, 0.3, 3.0, 10.0])
def test_retention_recovers_the_built_in_weights(records, w):
    """Positive control: in ``x_h + (x_A - x_h) + w (x_B - x_h)`` the retention of A is 1
    and of B is w (these envelopes are linear in the lines, so exactly, up to the noise:
    1e-3 rms against lines of 0.03-0.05, a few per cent), and the order follows w."""
    res = dc.couple(_mix(records, w), {"A": records["a"], "B": records["b"]}, records["h"],
                    {"A": A_HZ, "B": B_HZ}, fs=FS)
    m = res.measures["retention"]
    assert m.scores["A"] == pytest.approx(1.0, rel=0.05)
    assert m.scores["B"] == pytest.approx(w, rel=0.05)
    assert m.order[0] == ("A" if w < 1 else "B") and m.significant, m


def test_coherence_cannot_see_the_weights(records):
    """The paper's measure: coherence at a fault's own lines is near 1 whatever its weight
    (0.95-1.0 here), so at w = 10 it does not put B first significantly: it fails the
    positive control (the reason the study's verdict uses retention)."""
    res = dc.couple(_mix(records, 10.0), {"A": records["a"], "B": records["b"]}, records["h"],
                    {"A": A_HZ, "B": B_HZ}, fs=FS)
    c = res.measures["coherence"]
    assert min(c.scores.values()) > 0.9
    assert not (c.order[0] == "B" and c.significant), c


@pytest.mark.parametrize("shift", [1.0, 1.7, 3.1, 5.0, -2.5])
def test_positions_off_the_lines_give_no_significant_ranking(records, shift):
    """Negative control: positions shifted off the lines read nothing."""
    res = dc.couple(_mix(records, 10.0), {"A": records["a"], "B": records["b"]}, records["h"],
                    {"A": np.asarray(A_HZ) + shift, "B": np.asarray(B_HZ) + shift}, fs=FS)
    for m in res.measures.values():
        assert not m.significant and m.p_value > 0.05, m


def test_random_positions_that_catch_a_few_lines_are_not_significant(records):
    """Dense random positions (6000 in 5-900 Hz: a third of the band within
    ``LINE_TOL_BINS`` of one) catch
    genuine lines by chance, and the order read at them is clear (p_order small); their
    shifted copies explain the lines as well, so the line evidence fails and the ranking
    is not significant."""
    rng = np.random.default_rng(3)
    pos = {"A": np.sort(rng.uniform(5, 900, 6000)), "B": np.sort(rng.uniform(5, 900, 6000))}
    res = dc.couple(_mix(records, 10.0), {"A": records["a"], "B": records["b"]}, records["h"],
                    pos, fs=FS)
    m = res.measures["retention"]
    assert min(len(v) for v in res.unique.values()) >= dc.MIN_LINES
    assert m.p_order < 0.01
    assert not m.significant and m.p_evidence > 0.05, m


def test_couple_refuses_inconsistent_records(records):
    with pytest.raises(ValueError, match="same length"):
        dc.couple(records["a"][:-10], {"A": records["a"]}, records["h"], {"A": A_HZ}, fs=FS)
    with pytest.raises(ValueError, match="same faults"):
        dc.couple(records["a"], {"A": records["a"]}, records["h"], {"B": A_HZ}, fs=FS)
    with pytest.raises(ValueError, match="measures"):
        dc.couple(records["a"], {"A": records["a"]}, records["h"], {"A": A_HZ}, fs=FS,
                  measures=("energy",))


# ---- the verdict rule ---------------------------------------------------------------------

def _reading(order, p, scores):
    return {"retention": {"order": order, "p_value": p, "significant": p < 0.05,
                          "scores": scores}}


def test_verdict_needs_stability_and_significance():
    from epicycle.study.coupling import summarise, verdict
    stable = [_reading(["inner", "outer"], 0.01, {"inner": 1.0, "outer": 0.5})] * 9 + [
        _reading(["outer", "inner"], 0.3, {"inner": 0.5, "outer": 0.6})]
    s = summarise(stable, "retention")
    assert s["top"] == "inner" and s["stability"] == 0.9 and s["p_value"] == 0.01
    assert verdict(s, ["inner"])["verdict"] == "agrees"
    assert verdict(s, ["outer"])["verdict"] == "disagrees"
    flip = [_reading(["inner", "outer"], 0.01, {"inner": 1.0, "outer": 0.5})] * 6 + [
        _reading(["outer", "inner"], 0.01, {"inner": 0.5, "outer": 0.6})] * 4
    assert verdict(summarise(flip, "retention"), ["inner"])["verdict"] == "inconclusive"
    weak = [_reading(["inner", "outer"], 0.2, {"inner": 1.0, "outer": 0.9})] * 10
    v = verdict(summarise(weak, "retention"), ["inner"])
    assert v["verdict"] == "inconclusive" and "median p" in v["reason"]
    both = [_reading(["outer", "inner", "ball"], 0.01, {"inner": 0.9, "outer": 1.0,
                                                        "ball": 0.2})] * 10
    assert verdict(summarise(both, "retention"), ["inner", "outer"])["verdict"] == "agrees"


def test_null_catalogues_exclude_the_true_one():
    """A perturbation the family does not depend on (the ball spin for an outer-race
    spall) or a kind at the same positions (inner waviness for an inner spall) gives the
    true catalogue again: it is not used as a null."""
    from epicycle.lines import Bounds
    from epicycle.study.coupling import null_positions, tooth_cracks
    from epicycle.study.scenarios import SPALL, WAVINESS_SINGLE
    fr, nb = _freqs(), 8
    outer = [{"kind": "outer_spall", "planet": 1, **SPALL["outer"]}]
    nulls = null_positions(fr, nb, outer, [], Bounds(), tol=0.125)
    assert not any("f_o^c x1, f_cg^c x1," in k for k in nulls)   # spin alone: excluded
    assert "f_o^c x1.02, f_cg^c x1, f_b^c x1" in nulls
    inner = [{"kind": "inner_spall", "planet": 1, **SPALL["inner"]}]
    wavy = [{"kind": "inner_waviness", "planet": 1, "order": 20, **WAVINESS_SINGLE}]
    nulls = null_positions(fr, nb, inner, [wavy] + tooth_cracks(), Bounds(), tol=0.125)
    assert "kind inner_waviness" not in nulls and "kind sun_tooth_crack" in nulls
    # a superset: every line of the outer waviness of order n_b = 8 lies on the outer
    # spall's lattice, so the spall is no wrong catalogue for it
    o8 = [{"kind": "outer_waviness", "planet": 1, "order": 8, **WAVINESS_SINGLE}]
    assert "kind outer_spall" not in null_positions(fr, nb, o8, [outer], Bounds(), tol=0.125)


def test_inner_family_carries_its_mesh_mixing():
    """An inner-race fault's combination lines are the compliance lines mixed with the
    mesh (c f_mesh + a BPFI^c), listed under its own family too."""
    from epicycle.lines import catalogue, fault_signatures
    from epicycle.study.scenarios import SPALL
    fr, nb = _freqs(), 8
    cat = catalogue(fr, nb, fault_signatures([{"kind": "inner_spall", "planet": 1,
                                               **SPALL["inner"]}], nb))
    mix = [ln for ln in cat.family("inner_spall", tier="combination") if ln.tier == "combination"]
    target = fr["f_mesh"] - 5 * fr["bpfi_c"]
    assert any(abs(ln.frequency - target) < 1e-6 for ln in mix)


# ---- the command ---------------------------------------------------------------------------

def _raw(envelope):
    """A record whose Hilbert envelope is ``envelope``: an amplitude-modulated carrier."""
    return envelope * np.cos(2 * np.pi * 700.0 * t)


def test_couple_command_on_npy_records(tmp_path, records, capsys):
    """``epicycle couple`` end to end on files that state nothing: kinds given by
    ``--kind``, kinematics by ``--teeth``/``--bearing``/``--planets``/``--carrier-rpm``;
    the records' lines are placed at the catalogue positions of the two kinds, so the
    built-in answer (B at 10 x its single weight) must come out."""
    from epicycle.cli import main
    from epicycle.lines import catalogue, fault_signatures
    from epicycle.study.coupling import evidence_positions
    from epicycle.study.scenarios import SPALL
    f = _freqs()
    pos = {}
    for k in ("outer_spall", "ball_spall"):
        cat = catalogue(f, 8, fault_signatures([{"kind": k, "planet": 1, **SPALL[k[:-6]]}], 8))
        p = [ln.frequency for ln in cat.family(k) if 20 < ln.frequency < 400]
        pos[k] = np.asarray(p[:: max(len(p) // 10, 1)][:10])
        assert set(np.round(pos[k], 6)) <= set(np.round(evidence_positions(cat, k), 6))
    rng = np.random.default_rng(5)
    h = 5.0 + lines(HEALTHY_HZ, 0.3, rng)
    da, db = lines(pos["outer_spall"], 0.05, rng), lines(pos["ball_spall"], 0.03, rng)
    files = {}
    for name, x in (("h", h), ("a", h + da), ("b", h + db), ("c", h + da + 10 * db)):
        files[name] = tmp_path / f"{name}.npy"
        np.save(files[name], _raw(x))
    spec = "depth=1e-5,width=0.05"
    args = ["couple", str(files["c"]), "--single", f"o={files['a']}", "--single",
            f"b={files['b']}", "--reference", str(files["h"]), "--fs", str(FS),
            "--kind", f"o=outer_spall,{spec}", "--kind", "b=ball_spall,depth=1e-5,width=0.3",
            "--teeth", "21", "33", "87", "--bearing", "6204", "--planets", "3",
            "--carrier-rpm", repr(f["f_c"] * 60), "--json"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    m = out["measures"]["retention"]
    assert m["order"] == ["b", "o"] and m["significant"]
    assert m["scores"]["b"] == pytest.approx(10.0, rel=0.05)   # built in: 10
    assert out["verdict"]["first"] == "b"
    # the same records with the kinds swapped: the positions hold no fault-only line
    swapped = [a.replace("o=outer_spall", "o=X").replace("b=ball_spall", "b=outer_spall")
               .replace("o=X", "o=ball_spall") for a in args]
    assert main(swapped) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"]["verdict"] == "inconclusive"


@pytest.mark.parametrize("extra, match", [
    (["--single", "a=A"], "--reference HEALTHY is needed"),
    (["--single", "a=A", "--single", "a=B", "--reference", "H"], "given twice"),
    (["--single", "a", "--reference", "H"], "NAME=VALUE"),
    (["--single", "a=A", "--reference", "C"], "each record must be another recording"),
    (["--single", "a=A", "--reference", "H", "--kind", "b=outer_spall"], "no --single b"),
    (["--single", "a=A", "--reference", "H", "--kind", "a=outer_spal"], "did you mean"),
    (["--single", "a=A", "--reference", "H", "--kind", "a=outer_spall"], "needs depth, width"),
    (["--single", "a=A", "--reference", "H", "--kind", "a=outer_spall,depth=-1,width=0.05"],
     "depth"),
])
def test_couple_command_refuses_bad_arguments_in_one_line(tmp_path, capsys, extra, match):
    from epicycle.cli import main
    x = np.cos(np.arange(4096) * 0.3)
    for n in ("A", "B", "C", "H"):
        np.save(tmp_path / f"{n}.npy", x)
    args = ["couple", str(tmp_path / "C.npy")] + [
        e.replace("=A", f"={tmp_path / 'A.npy'}").replace("=B", f"={tmp_path / 'B.npy'}")
        if e.startswith(("a=", "b=")) and not e.startswith(("a=outer", "b=outer")) else
        (str(tmp_path / f"{e}.npy") if e in ("H", "C") else e) for e in extra]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and match in err, err


# ---- item 4: the transfer path and the waviness harmonics ---------------------------------

def test_fixed_frame_shifts_follow_the_sensor_window():
    """The Hann window of pi has carrier harmonics 1-3 within 20 dB (-1.4, -6.0, -15.4
    dB; the 4th is zero); the fixed-frame catalogue then shifts every line by +/- 1..3
    f_c, a narrow window by more, and an explicit ``fixed_shifts`` still rules."""
    from epicycle.kinematics import window_harmonics
    from epicycle.lines import Bounds, catalogue, fault_signatures
    assert window_harmonics(np.pi) == (1, 2, 3)
    assert window_harmonics(2 * np.pi) == (1,)
    assert len(window_harmonics(np.pi / 2)) > 3
    f = _freqs()
    sig = fault_signatures([{"kind": "outer_spall", "planet": 1, "depth": 1e-5, "width": 0.05}], 8)
    cat = catalogue(f, 8, sig, frame="fixed")
    base = f["bpfo_c"]
    for m in (1, 2, 3):
        assert cat.explain(base + m * f["f_c"], 1e-6) is not None
        assert cat.explain(base - m * f["f_c"], 1e-6) is not None
    one = catalogue(f, 8, sig, frame="fixed", bounds=Bounds(fixed_shifts=1))
    two = {ln.formula for ln in cat.family("outer_spall")}
    assert "1 BPFO^c + 2 f_c" in two and "1 BPFO^c + 2 f_c" not in {
        ln.formula for ln in one.family("outer_spall")}


def test_odd_ball_waviness_keeps_its_second_harmonic_with_two_harmonics():
    """With [model] harmonics >= 2 the 2N term of an odd-order ball waviness survives the
    two-contact sum (sin(2N u) + sin(2N (u + pi)) = 2 sin(2N u))."""
    from epicycle.lines import fault_signatures
    f = {"kind": "ball_waviness", "planet": 1, "order": 7, "amp0": 0.0, "amp": 1e-6, "ball": 1}
    assert fault_signatures([f], 8)[0][1].spin_step == 0
    assert fault_signatures([f], 8, harmonics=2)[0][1].spin_step == 14


@pytest.mark.parametrize("offset", [0.0, 0.13, 0.27, 0.41, 0.5])
def test_refine_places_a_line_within_a_fraction_of_a_bin(offset):
    """A line anywhere in its bin, with a neighbour 4.4 bins away (the study's closest
    clusters, 0.55 Hz at 8 s), is placed within 0.005 bin: the 4-term Blackman-Harris
    main lobe is nearly Gaussian, so its log is nearly a parabola."""
    from epicycle.dsp.peaks import refine, strong_lines
    f0 = (1000 + offset) / T
    x = np.cos(2 * np.pi * f0 * t) + 0.3 * np.cos(2 * np.pi * (f0 + 0.55) * t)
    spec = line_spectrum(x, fs=FS)
    top = strong_lines(spec)[0]
    assert abs(top - f0) > 0.01 / T or offset == 0.0
    assert abs(refine(spec, [top])[0] - f0) < 0.005 / T


def test_positions_half_a_bin_off_are_not_the_lines(records):
    """The fault-only lines are refined, so a position set 0.45 bin off the true lines
    (which a whole-bin tolerance would accept) explains none of them, and the true set
    explains all."""
    sa, sh = line_spectrum(records["a"], fs=FS), line_spectrum(records["h"], fs=FS)
    fo = dc.fault_only_lines(sa, sh)
    tol = dc.LINE_TOL_BINS / T
    assert dc.explained_fraction(fo, A_HZ, tol) == pytest.approx(1.0)
    off = np.asarray(A_HZ) + 0.45 / T
    assert dc.explained_fraction(fo, off, 1 / T) == pytest.approx(1.0)
    assert dc.explained_fraction(fo, off, tol) == 0.0


def test_coverage_is_the_share_of_the_band_near_a_position():
    from epicycle.study.coupling import coverage
    assert coverage([10.0, 20.0], 0.5, (0.0, 100.0)) == pytest.approx(0.02)
    assert coverage([10.0, 10.4], 0.5, (0.0, 100.0)) == pytest.approx(0.014)   # overlap once
    assert coverage([0.1], 0.5, (0.0, 100.0)) == pytest.approx(0.006)          # clipped
