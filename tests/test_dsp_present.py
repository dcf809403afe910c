"""The "present" rule of epicycle.dsp.bands.assess_faults on synthetic line spectra:
a Rayleigh noise floor (the magnitude of a noise spectrum) with lines planted at chosen
heights over it, so that every step of the rule (standing lines, attribution of shared
lines, the two patterns, required sidebands, parsimony, the reference rule) is checked
against a spectrum whose truth is known."""

import numpy as np
import pytest

from epicycle.dsp import FaultSpec, assess_faults
from epicycle.lines import DIAGNOSIS_ORDERS, diagnosis_families

DF = 0.125
F = np.arange(0, 4000) * DF          # 0..500 Hz


def spectrum(lines, seed=1, floor=1.0):
    """Rayleigh floor of median ``floor``; ``lines = {Hz: dB over the median}``."""
    rng = np.random.default_rng(seed)
    a = rng.rayleigh(floor / np.sqrt(2 * np.log(2)), F.size)
    for hz, db in lines.items():
        a[int(round(hz / DF))] = floor * 10 ** (db / 20)
    return a


def present(a, specs, **kw):
    res = assess_faults(F, a, specs, tolerance=0.0, line_db=12.0, **kw)
    return {r.fault for r in res if r.present}, {r.fault: r for r in res}


A = FaultSpec("a", 23.0, 3.0, 4, 1, required=True, slip=False)
B = FaultSpec("b", 37.0, 0.0, 4, 0, slip=False)


def test_noise_alone_has_nothing_present():
    for seed in range(5):
        got, _ = present(spectrum({}, seed), [A, B])
        assert got == set()


def test_two_harmonics_with_a_sideband_are_present_one_harmonic_is_not():
    got, _ = present(spectrum({23: 25, 46: 25, 26: 18, 37: 25}), [A, B])
    assert got == {"a"}          # b has one harmonic only
    got, res = present(spectrum({23: 25, 46: 25}), [A, B])
    assert got == set() and "sideband" in res["a"].reason      # a requires its sideband


def test_the_fundamental_with_both_sidebands_is_present_with_one_it_is_not():
    got, _ = present(spectrum({23: 20, 20: 15, 26: 15}), [A, B])
    assert got == {"a"}
    got, _ = present(spectrum({23: 20, 26: 15}), [A, B])
    assert got == set()
    # the pattern is the fundamental's only: a higher harmonic with both sidebands is not
    got, _ = present(spectrum({69: 20, 66: 15, 72: 15}), [A, B])
    assert got == set()


def test_a_shared_line_goes_to_the_family_with_its_own_support():
    # c's second harmonic (74) is also d's first harmonic; d has nothing else of its own
    c = FaultSpec("c", 37.0, 0.0, 4, 0, slip=False)
    d = FaultSpec("d", 74.0, 0.0, 4, 0, slip=False)
    got, res = present(spectrum({37: 25, 74: 25, 111: 25}), [c, d])
    assert got == {"c"}
    assert [b.peak_hz for b in res["d"].lost] == [74.0]


def test_a_reference_family_takes_lines_but_is_never_reported():
    shaft = FaultSpec("shaft", 37.0, 0.0, 6, 0, reference=True, slip=False)
    # b's four harmonics are shaft harmonics, and the shaft has two more of its own
    got, res = present(spectrum({37: 25, 74: 25, 111: 25, 148: 25, 185: 25, 222: 25}),
                       [B, shaft])
    assert "shaft" not in res and got == set()
    got, _ = present(spectrum({37: 25, 74: 25}), [B, FaultSpec("shaft", 37.0, 0.0, 2, 0,
                                                                reference=True, slip=False)])
    assert got == {"b"}                           # a tie goes to the fault family


def test_parsimony_masked_by():
    outer = FaultSpec("outer", 23.0, 5.0, 4, 1, extra=((5.0, 3, True),), required=True,
                      slip=False)
    tooth = FaultSpec("tooth", 5.0, 0.0, 8, 0, slip=False, masked_by=("outer",))
    lines = {23: 25, 46: 25, 18: 18, 28: 18, 5: 20, 10: 20, 15: 20, 35: 20, 40: 20}
    got, res = present(spectrum(lines), [outer, tooth])
    assert got == {"outer"} and "outer" in res["tooth"].reason
    got, _ = present(spectrum({5: 20, 10: 20, 15: 20, 35: 20, 40: 20}), [outer, tooth])
    assert got == {"tooth"}


def test_the_reference_rule_and_needs_reference():
    inner = FaultSpec("inner", 37.0, 0.0, 4, 0, slip=False, needs_reference=True)
    a = spectrum({37: 25, 74: 25})
    got, res = present(a, [inner])
    assert got == set() and "reference" in res["inner"].reason
    ref = spectrum({37: 25, 74: 25}, seed=2)
    got, _ = present(a, [inner], reference=(F, ref))      # the healthy machine's lines
    assert got == set()
    got, _ = present(spectrum({37: 40, 74: 40}), [inner], reference=(F, ref))
    assert got == {"inner"}


def test_a_line_two_modulations_put_at_one_place_is_listed_once():
    s = FaultSpec("o", 24.0, 8.0, 4, 2, extra=((8.0, 3, True), (3.0, 1, False)))
    centres = [round(c, 9) for *_, c in s.all_lines()]
    assert len(centres) == len(set(centres))
    assert (1, 1, -1, 16.0) in s.all_lines()        # kept under the first modulation


FREQS = {"f_c": 3.0, "f_o_c": 7.96, "f_cg_c": 4.92, "bpfi_c": 39.37, "bpfo_c": 24.29,
         "bsf2_c": 31.7, "f_b_c": 15.85, "f_s_c": 12.5, "f_mesh": 262.6}


def _stage_one(frame="carrier"):
    """The registry families of the kinds without an unknown order (diagnose's first
    stage)."""
    fams = diagnosis_families(FREQS, 3, 8, frame=frame)
    return [f.spec for f in fams if not f.searched]


def test_ring_tooth_in_the_fixed_frame_needs_its_lines_alone():
    specs = _stage_one("fixed")
    ref = spectrum({}, seed=3)
    # one planet's fault passing the sensor: every carrier harmonic m f_c rises
    comb = {3.0 * m: 20 for m in range(1, 16)}
    got, _ = present(spectrum(comb), specs, reference=(F, ref))
    assert "ring_tooth_crack" not in got
    # a ring tooth: k N f_c rise, the harmonics between them do not
    got, _ = present(spectrum({9.0: 20, 18.0: 20, 27.0: 20}), specs, reference=(F, ref))
    assert "ring_tooth_crack" in got
    # without a reference the planet pass of a healthy gearbox is not a ring tooth
    got, res = present(spectrum({9.0: 20, 18.0: 20, 27.0: 20}), specs)
    assert "ring_tooth_crack" not in got and "reference" in res["ring_tooth_crack"].reason


def test_planet_tooth_is_masked_by_the_outer_race_from_the_line_sets():
    """No table says it: the planet tooth's lines f_o^c, 2 f_o^c, 3 f_o^c are lines of the
    outer race's family (its load-zone modulation), which is present and takes them."""
    specs = _stage_one()
    fo, bpfo = FREQS["f_o_c"], FREQS["bpfo_c"]
    lines = {k * bpfo + l * fo: 25 for k in range(1, 5) for l in (-2, -1, 0, 1, 2)}
    lines.update({m * fo: 25 for m in (1, 2, 3)})
    got, res = present(spectrum(lines), specs)
    assert "outer_spall" in got and not got & {"planet_tooth_crack", "planet_eccentricity"}
    # its lines alone (no outer race): the planet tooth is present (with the eccentric
    # planet as the alternative that makes the same lines)
    fam = next(f for f in diagnosis_families(FREQS, 3, 8) if "tooth_crack" in f.kinds
               and f.spec.frequency == fo)
    assert set(fam.kinds) == {"tooth_crack", "gear_eccentricity"}
    assert {fam.fault, *fam.alternatives} == {"planet_tooth", "planet_gear"}
    got, _ = present(spectrum({m * fo: 25 for m in range(1, 7)}), specs)
    assert fam.name in got and "outer_spall" not in got


def test_every_registered_kind_is_a_diagnosis_candidate():
    from epicycle.model import features
    fams = diagnosis_families(FREQS, 3, 8)
    kinds = {k for f in fams for k in f.kinds}
    assert kinds == {n for n, k in features.kinds().items() if hasattr(k, "line_signature")}
    # waviness is searched over its orders, each order one family
    orders = sorted(f.order for f in fams if f.kinds == ("outer_waviness",))
    assert orders == list(range(DIAGNOSIS_ORDERS[0], DIAGNOSIS_ORDERS[1] + 1))


@pytest.mark.parametrize("order", [6, 12, 19])
def test_the_waviness_order_is_estimated(order):
    """Outer waviness of a known order planted at its catalogue lines: the search names
    that order (and the kind), and a healthy floor names none."""
    from epicycle.diagnose import _ranking, assess_families
    fams = {f.name: f for f in diagnosis_families(FREQS, 3, 8)}
    fam = fams[f"outer_waviness_{order}"]
    lines = {hz: 25 for *_, hz in fam.spec.all_lines() if 0 < hz < F[-1]}
    res = assess_families(F, spectrum(lines), fams, tolerance=0.0, line_db=12.0)
    specs = {f.name: f.spec for f in fams.values()}
    rows = _ranking(res, specs, fams, lambda b: {}, F[1] - F[0])
    got = [r for r in rows if r["present"]]
    assert [(r["fault"], r["kind"], r.get("order")) for r in got] == \
        [("outer", "outer_waviness", order)], [(r["family"], r["reason"]) for r in rows[:5]]
    res = assess_families(F, spectrum({}), fams, tolerance=0.0, line_db=12.0)
    assert not any(r.present for r in res)
    # the same lines moved off the lattice by 1.7 Hz: that order is not named
    shifted = {hz + 1.7: 25 for hz in lines}
    res = assess_families(F, spectrum(shifted), fams, tolerance=0.0, line_db=12.0)
    assert not any(r.present and r.fault == fam.name for r in res)


@pytest.mark.parametrize("bad", [0.0, -3.0, float("nan")])
def test_bad_line_threshold_is_refused(bad):
    with pytest.raises(ValueError, match="line_db"):
        assess_faults(F, spectrum({}), [A], line_db=bad)


def test_one_peak_is_not_two_harmonics():
    """A fundamental below the resolution puts its first harmonics on one bin
    (|5 f_o^c - BPFI^c| = 0.4 Hz in 0.5 Hz bins): one standing peak, not two harmonics."""
    s = FaultSpec("tiny", 0.05, 0.0, 3, 0, slip=False)   # k f within one bin of 0.125 Hz
    got, res = present(spectrum({0.125: 30}), [s])
    assert "tiny" not in got and res["tiny"].reason.startswith("1 of its harmonics")


def test_the_harmonic_sum_test_holds_its_false_alarm_rate_and_finds_a_thin_comb():
    from scipy.stats import gamma

    from epicycle.dsp.bands import COMB_P, comb_test
    s = FaultSpec("thin", 9.0, 0.0, 4, 0, slip=False, comb=40)
    stats = []
    for seed in range(400):
        stat, thr, _ = comb_test(F, spectrum({}, seed=seed), s)
        stats.append(stat)
    # noise: Gamma(K, 1) (K the harmonics read: 40, the last one's median window inside)
    k = 40
    assert thr == pytest.approx(gamma.isf(COMB_P, k))
    assert np.mean(stats) == pytest.approx(k, rel=0.05)
    assert max(stats) < thr
    # forty harmonics each 7 dB over the floor: none stands 12 dB, the sum passes
    lines = {9.0 * j: 7 for j in range(1, 41)}
    got, res = present(spectrum(lines, seed=5), [s], comb=True)
    assert "thin" in got and "sum of its 40 harmonics" in res["thin"].reason
    got, _ = present(spectrum(lines, seed=5), [s])          # the test is opt-in
    assert "thin" not in got
    # the same lines in the healthy reference: nothing rises, nothing is present
    got, _ = present(spectrum(lines, seed=5), [s], comb=True,
                     reference=(F, spectrum(lines, seed=6)))
    assert "thin" not in got


def test_a_distributed_fault_in_the_signal_s_own_lines_is_read_from_the_raw_spectrum():
    """Outer waviness puts its lines in the signal itself (the carrier IAS), which the
    squared envelope of the prediction residual may not show: with a reference the raw
    spectrum is read too, and the entry says so; the same lines in the reference are the
    healthy machine's, and nothing is present."""
    from epicycle.diagnose import assess_families
    fams = {f.name: f for f in diagnosis_families(FREQS, 3, 8)}
    fam = fams["outer_waviness_12"]
    lines = {hz: 25 for *_, hz in fam.spec.all_lines() if 0 < hz < F[-1]}
    healthy = spectrum({}, seed=7)
    kw = dict(tolerance=0.0, line_db=12.0)
    res = assess_families(F, spectrum({}, seed=2), fams, reference=(F, healthy),
                          raw=(spectrum(lines, seed=3), spectrum({}, seed=4)), **kw)
    got = [(r.fault, r.spectrum) for r in res if r.present]
    assert got == [("outer_waviness_12", "raw")], got
    res = assess_families(F, spectrum({}, seed=2), fams, reference=(F, healthy),
                          raw=(spectrum(lines, seed=3), spectrum(lines, seed=4)), **kw)
    assert not any(r.present for r in res)


def test_the_healthy_machine_s_lines_give_way_to_a_stronger_distributed_fault():
    """The inner race's k BPFI^c are the bearing's varying-compliance lines, which a wavy
    ball raises too: beside a ball waviness present with a higher score the inner family
    is not named; alone, with the same lines, it is."""
    from epicycle.diagnose import assess_families
    fams = {f.name: f for f in diagnosis_families(FREQS, 3, 8)}
    ball = {hz: 30 for *_, hz in fams["ball_waviness_14"].spec.all_lines() if 0 < hz < F[-1]}
    inner = {k * FREQS["bpfi_c"]: 14 for k in (2, 3)}
    kw = dict(tolerance=0.0, line_db=12.0, reference=(F, spectrum({}, seed=9)))
    from epicycle.diagnose import _ranking
    res = assess_families(F, spectrum({**ball, **inner}, seed=8), fams, **kw)
    got = {r.fault: r for r in res}
    rows = _ranking(res, {f.name: f.spec for f in fams.values()}, fams, lambda b: {}, DF)
    assert [(r["kind"], r.get("order")) for r in rows if r["present"]] == \
        [("ball_waviness", 14)]
    assert not got["inner_spall"].present
    assert "varying-compliance" in got["inner_spall"].reason
    res = assess_families(F, spectrum(inner, seed=8), fams, **kw)
    assert [r.fault for r in res if r.present] == ["inner_spall"]


def test_the_banded_harmonic_sum_holds_its_false_alarm_rate_and_finds_power_in_one_band():
    """Banded (``comb_band``), the sum is also taken band by band, each at COMB_P over
    the number of tests: on noise no test passes (400 realisations); nine harmonics of
    one band 8 dB over the floor pass it, though the 40-harmonic sum does not."""
    from epicycle.dsp.bands import comb_test
    banded = FaultSpec("thin", 9.0, 0.0, 4, 0, slip=False, comb=40, comb_band=10)
    whole = FaultSpec("thin", 9.0, 0.0, 4, 0, slip=False, comb=40)
    for seed in range(400):
        stat, thr, _ = comb_test(F, spectrum({}, seed=seed), banded)
        assert stat < thr
    lines = {9.0 * j: 8 for j in range(21, 30)}
    a = spectrum(lines, seed=5)
    stat, thr, found = comb_test(F, a, banded)
    assert stat > thr and {b.k for b in found} <= set(range(21, 31))
    stat, thr, _ = comb_test(F, a, whole)
    assert stat < thr


def test_a_stronger_line_s_window_skirt_is_not_a_harmonic():
    """A 56 dB line two bins from each harmonic, its skirt 25 dB there (a Hann window's
    side lobe): the harmonics add nothing; the same 25 dB on the harmonics' own bins
    alone pass."""
    from epicycle.dsp.bands import comb_test
    s = FaultSpec("thin", 9.0, 0.0, 4, 0, slip=False, comb=20)
    skirt = spectrum({}, seed=3)
    own = skirt.copy()
    for j in range(1, 21):
        i = int(round(9.0 * j / DF))
        skirt[i + 2] = 10 ** (56 / 20)
        skirt[i] = own[i] = 10 ** (25 / 20)
    stat, thr, _ = comb_test(F, skirt, s)
    assert stat < thr
    stat, thr, _ = comb_test(F, own, s)
    assert stat > thr


def _families():
    return {f.name: f for f in diagnosis_families(FREQS, 3, 8)}


def _lines(fam, db, top=None):
    return {hz: db for *_, hz in fam.spec.all_lines() if 0 < hz < (top or F[-1])}


def test_between_the_spectra_impacts_on_the_envelope_keep_the_raw_claims_out():
    """An outer spall's impacts on the envelope and a waviness order's lines in the raw
    spectrum: the spall is present, the order is not, and says why; the same raw lines
    with an envelope that confirms only a family without impacts: the raw spectrum's
    verdict is taken and the envelope's claim is not."""
    from epicycle.diagnose import assess_families
    fams = _families()
    kw = dict(tolerance=0.0, line_db=12.0, reference=(F, spectrum({}, seed=9)))
    wavy = _lines(fams["outer_waviness_12"], 25)
    raw = (spectrum(wavy, seed=3), spectrum({}, seed=4))
    spall = {k * FREQS["bpfo_c"] + l * FREQS["f_o_c"]: 25 for k in (1, 2, 3) for l in (-1, 0, 1)}
    res = {r.fault: r for r in assess_families(F, spectrum(spall, seed=2), fams, raw=raw,
                                               **kw)}
    assert [n for n, r in res.items() if r.present] == ["outer_spall"]
    assert "impacts" in res["outer_waviness_12"].reason
    ecc = {k * FREQS["f_s_c"]: 25 for k in (1, 2, 3)}
    res = {r.fault: r for r in assess_families(F, spectrum(ecc, seed=2), fams, raw=raw,
                                               **kw)}
    assert [(n, r.spectrum) for n, r in res.items() if r.present] == \
        [("outer_waviness_12", "raw")]
    assert "envelope only" in res["sun_eccentricity"].reason
    # the control: the envelope's family alone, no raw lines, stands
    res = assess_families(F, spectrum(ecc, seed=2), fams,
                          raw=(spectrum({}, seed=3), spectrum({}, seed=4)), **kw)
    assert [r.fault for r in res if r.present] == ["sun_eccentricity"]


def test_beside_a_spall_a_family_without_impacts_is_not_claimed_on_the_envelope():
    """The 4th-6th planet harmonics beside a strong outer spall (the measured case):
    only the spall; the same harmonics alone are the planet's family."""
    from epicycle.diagnose import assess_families
    fams = _families()
    kw = dict(tolerance=0.0, line_db=12.0, reference=(F, spectrum({}, seed=9)))
    planet = {k * FREQS["f_o_c"]: 17 for k in (4, 5, 6)}
    spall = {k * FREQS["bpfo_c"] + l * FREQS["f_o_c"]: 30 for k in (1, 2, 3, 4)
             for l in (-1, 0, 1)}
    res = {r.fault: r for r in assess_families(F, spectrum({**spall, **planet}, seed=2),
                                               fams, **kw)}
    assert [n for n, r in res.items() if r.present] == ["outer_spall"]
    assert "impacts" in res["planet_eccentricity"].reason
    res = assess_families(F, spectrum(planet, seed=2), fams, **kw)
    assert [r.fault for r in res if r.present] == ["planet_eccentricity"]


def test_a_harmonic_sum_verdict_gives_way_to_a_stronger_order():
    """A ball waviness of order 14, strong in the raw spectrum, with weak lines on a
    tooth crack's comb: the order is present and the comb's verdict gives way; the comb's
    lines alone are the crack."""
    from epicycle.diagnose import assess_families
    fams = _families()
    crack = fams["sun_tooth_crack"]
    comb = {k * crack.spec.frequency: 11 for k in range(1, 12)}   # below line_db (12)
    ball = _lines(fams["ball_waviness_14"], 30)
    kw = dict(tolerance=0.0, line_db=12.0, reference=(F, spectrum({}, seed=9)))
    env = spectrum({}, seed=2)
    res = {r.fault: r for r in assess_families(
        F, env, fams, raw=(spectrum({**comb, **ball}, seed=3), spectrum({}, seed=4)), **kw)}
    got = [n for n, r in res.items() if r.present]
    # (orders 14 and 28 of one kind: the ranking keeps the best, _ranking)
    assert got and all(n.startswith("ball_waviness_") for n in got), got
    assert not res["sun_tooth_crack"].present
    assert "given way" in res["sun_tooth_crack"].reason, res["sun_tooth_crack"].reason
    res = assess_families(F, env, fams, raw=(spectrum(comb, seed=3), spectrum({}, seed=4)),
                          **kw)
    assert [r.fault for r in res if r.present] == ["sun_tooth_crack"]


def test_a_modulation_comb_s_extent():
    """comb_extent: nothing on noise; a comb of 40 harmonics runs to 40 (its fifth band of
    8); a comb made only of another family's lines (every 4th harmonic) runs nowhere once
    those are left out."""
    from epicycle.dsp.bands import comb_extent
    s = 3.1
    for seed in range(100):
        assert comb_extent(F, spectrum({}, seed=seed), s) == 0
    for seed in range(5):
        a = spectrum({l * s: 15.0 for l in range(1, 41)}, seed=seed)
        assert comb_extent(F, a, s) == 40
    every4 = spectrum({l * s: 20.0 for l in range(4, 61, 4)}, seed=2)
    assert comb_extent(F, every4, s) >= 56
    mine = {int(round(l * s / DF)) for l in range(4, 61, 4)}
    assert comb_extent(F, every4, s, exclude=mine) == 0


def test_lines_on_a_comb_as_far_as_it_runs_and_not_standing_out_of_it():
    """on_comb: a line on a harmonic of a family's listed modulation beyond its list is
    the family's where the comb runs there, not where it stops or where the line stands
    10 dB over its neighbours; a family with no listed modulation has no comb."""
    from epicycle.dsp.bands import BandMetric, on_comb
    s = 3.1
    fam = FaultSpec("ball", 40.0, s, 3, 1, extra=((s, 3, True),), slip=False)
    plain = FaultSpec("plain", 40.0, s, 3, 1, slip=False)
    comb = {l * s: 15.0 for l in range(1, 41)}

    def line(hz, a):
        return BandMetric("x", 1, 0, hz, hz, a[int(round(hz / DF))], 1.0, 20.0)

    a = spectrum(comb, seed=3)
    on = [line(12 * s, a), line(36 * s, a), line(40.0 + 20 * s, a)]  # a sideband of 40 Hz
    assert on_comb(F, a, on, fam, centres=[40.0])
    assert not on_comb(F, a, on, plain, centres=[40.0])
    assert not on_comb(F, a, [line(12 * s + 1.5, a)], fam)          # off the grid
    loud = spectrum({**comb, 12 * s: 30.0}, seed=3)
    assert not on_comb(F, loud, [line(12 * s, loud)], fam)          # stands out of it
    short = spectrum({l * s: 15.0 for l in range(1, 4)} | {36 * s: 15.0}, seed=3)
    assert not on_comb(F, short, [line(36 * s, short)], fam,
                       exclude={int(round(36 * s / DF))})            # the comb stops at 3


def test_a_family_on_a_present_family_s_running_comb_is_not_claimed_beside_it():
    """The measured case in miniature (a ball fault's cage comb of 64 harmonics held the
    inner race's every fourth): lines at every 4th harmonic of a present family's
    modulation, which runs through them, are that family's; without the running comb
    they are their own family's."""
    s = 3.1
    ball = FaultSpec("ball", 55.0, s, 3, 1, extra=((s, 3, True),), required=True,
                     slip=False)
    inner = FaultSpec("inner", 4 * s, 0.0, 4, 0, slip=False)
    own = {k * 55.0 + l * s: 25.0 for k in (1, 2, 3) for l in (-1, 0, 1)}
    comb = {l * s: 24.0 - 0.2 * l for l in range(1, 41)}
    got, res = present(spectrum({**own, **comb}, seed=4), [ball, inner])
    assert got == {"ball"} and "also ball's" in res["inner"].reason, res["inner"].reason
    lines = {k * 4 * s: 22.0 for k in range(1, 5)}
    got, _ = present(spectrum({**own, **{l * s: 24.0 for l in (1, 2, 3)}, **lines}, seed=4),
                     [ball, inner])
    assert got == {"ball", "inner"}


def _nesting(spall_hz, order, s):
    """The nesting rule's two families: a ball spall at ``spall_hz`` (catalogue ``k f + l
    s``, ``k`` to the top, ``|l| <= 3``) and a ball waviness of ``order`` at ``order
    spall_hz``, both with a listed modulation comb of ``s``; and the waviness's lines,
    32 dB (its three harmonics and first sidebands)."""
    from epicycle.lines import DiagnosisFamily
    top = order * spall_hz
    spall = FaultSpec("p_spall", spall_hz, s, 4, 1, extra=((s, 3, True),), required=True,
                      slip=False)
    wavy = FaultSpec(f"w_{order}", top, s, 3, 1, extra=((s, 3, True),), required=True,
                     slip=False)
    cat = tuple(k * spall_hz + l * s for k in range(1, int(400 / spall_hz))
                for l in range(-3, 4))
    fams = {"p_spall": DiagnosisFamily(spall, "ball", ("ball_spall",), lines_hz=cat,
                                       impulsive=True, impacts=True),
            f"w_{order}": DiagnosisFamily(wavy, "ball", ("ball_waviness",), order, (order,),
                                          lines_hz=tuple(k * top + l * s for k in (1, 2, 3)
                                                         for l in (-1, 0, 1)))}
    return fams, {k * top + l * s: 32.0 for k in (1, 2, 3) for l in (-1, 0, 1)}


def test_a_searched_order_beats_a_present_family_whose_lines_are_its_own():
    """Stage 2's nesting rule (the measured case: a ball waviness of order 14 on the ball
    spall's catalogue lines, the spall's own lines on the waviness's running cage comb):
    the order, scoring higher, stands and the family gives way; where the comb stops the
    family's lines are not the order's and the order is not claimed beside it."""
    from epicycle.diagnose import assess_families
    s = 2.0
    fams, w = _nesting(10.0, 7, s)
    kw = dict(tolerance=0.0, line_db=12.0, reference=(F, spectrum({}, seed=9)))
    p = {k * 10.0 + l * s: 18.0 for k in (1, 2, 3, 4) for l in (-1, 0, 1)}
    comb = {l * s: 18.0 for l in range(1, 61)}
    res = {r.fault: r for r in assess_families(F, spectrum({**comb, **w, **p}, seed=5), fams,
                                               **kw)}
    assert res["w_7"].present and not res["p_spall"].present, \
        (res["w_7"].reason, res["p_spall"].reason)
    assert "w_7" in res["p_spall"].reason
    res = {r.fault: r for r in assess_families(
        F, spectrum({**{l * s: 18.0 for l in (1, 2, 3)}, **w, **p}, seed=5), fams, **kw)}
    assert res["p_spall"].present and not res["w_7"].present
    assert "also p_spall's" in res["w_7"].reason


def test_an_order_beats_a_family_whose_lines_off_its_comb_would_not_stand_alone():
    """The nesting rule counts what is left of the family off the order's lines and
    running comb (dsp.bands.off_comb) by the presence rule (stands_alone; measured: one
    sideband of a ball spall's third harmonic, 12 dB over the median, off a ball
    waviness's cage comb of 64 harmonics, kept the spall named): one off-comb sideband
    is not enough, two off-comb harmonics are."""
    from epicycle.diagnose import assess_families
    from epicycle.dsp.bands import BandMetric, stands_alone
    s = 2.0
    fams, w = _nesting(7.0, 10, s)
    kw = dict(tolerance=0.0, line_db=12.0, reference=(F, spectrum({}, seed=9)))
    # the spall's even harmonics (14, 28 Hz) and their sidebands are on the comb of 2 Hz
    p = {k * 7.0 + l * s: 18.0 for k in (2, 4) for l in (-1, 0, 1)}
    comb = {l * s: 18.0 for l in range(1, 61)}
    one_off = {21.0 + s: 18.0}                   # a sideband of the third harmonic
    res = {r.fault: r for r in assess_families(
        F, spectrum({**comb, **w, **p, **one_off}, seed=5), fams, **kw)}
    assert res["w_10"].present and not res["p_spall"].present, \
        (res["w_10"].reason, res["p_spall"].reason)
    two_off = {7.0: 18.0, 21.0: 18.0}            # the first and third harmonics
    res = {r.fault: r for r in assess_families(
        F, spectrum({**comb, **w, **p, **two_off}, seed=5), fams, **kw)}
    assert res["p_spall"].present and not res["w_10"].present, \
        (res["w_10"].reason, res["p_spall"].reason)

    def line(k, mod, l):
        hz = 7.0 * k + l * s
        return BandMetric("x", k, l, hz, hz, 10.0, 1.0, 20.0, mod=mod)

    assert not stands_alone([line(3, 1, 1)], DF)
    assert stands_alone([line(1, 0, 0), line(3, 0, 0)], DF)
    assert stands_alone([line(1, 0, 0), line(1, 1, -1), line(1, 1, 1)], DF)
    assert not stands_alone([line(1, 0, 0), line(1, 1, 1)], DF)


def test_a_family_keeps_its_modulation_round_a_line_the_order_shares():
    """The lines off the order count the family's sideband pair round any of its standing
    harmonics, the harmonic itself shared (measured: an outer spall on the fixed sensor
    at 50 rad/s, ``2 BPFO^c`` on an outer waviness of order 7 whose harmonics are
    ``BPFO^c -/+ f_o^c`` and ``2 BPFO^c`` within the slip, ``2 BPFO^c +/- f_o^c`` standing
    off it: the waviness was named in 10 trials); one sideband each side of two
    harmonics is not the pattern."""
    from epicycle.diagnose import assess_families
    from epicycle.dsp.bands import BandMetric, stands_alone
    from epicycle.lines import DiagnosisFamily
    f0, s, m = 20.0, 7.0, 37.0          # the spall's BPFO^c and f_o^c; the order's sidebands
    spall = FaultSpec("p_spall", f0, s, 4, 2, required=True, slip=False)
    wavy = FaultSpec("w_7", 2 * f0, m, 3, 1, slip=False)     # no modulation comb
    top = tuple(k * 2 * f0 + l * m for k in (1, 2, 3) for l in (-1, 0, 1))
    # the spall's catalogue holds the order's every line (as a fixed sensor's carrier
    # sidebands make it dense), so that the order's confirming lines are all the spall's
    cat = tuple(k * f0 + l * s for k in range(1, 9) for l in range(-2, 3)) + top
    fams = {"p_spall": DiagnosisFamily(spall, "outer", ("outer_spall",), impulsive=True,
                                       impacts=True, lines_hz=cat),
            "w_7": DiagnosisFamily(wavy, "outer", ("outer_waviness",), 7, (7,),
                                   lines_hz=top)}
    kw = dict(tolerance=0.0, line_db=12.0, reference=(F, spectrum({}, seed=9)))
    # the order's harmonics (the spall's second, fourth and sixth) and sidebands, 30 dB
    shared = {hz: 30.0 for hz in top}
    for own, named in (({33.0: 18.0, 47.0: 18.0}, "p_spall"),   # 2 f0 -/+ s
                       ({33.0: 18.0, 73.0: 18.0}, "w_7")):      # 2 f0 - s, 4 f0 - s
        res = {r.fault: r for r in assess_families(
            F, spectrum({**shared, **own}, seed=5), fams, **kw)}
        other = "w_7" if named == "p_spall" else "p_spall"
        assert res[named].present and not res[other].present, \
            (own, res[named].reason, res[other].reason)
        assert named in res[other].reason, res[other].reason   # given way to it

    def line(k, mod, l):
        hz = f0 * k + l * s
        return BandMetric("x", k, l, hz, hz, 10.0, 1.0, 20.0, mod=mod)

    pair = [line(4, 0, 0), line(2, 1, -1), line(2, 1, 1)]
    assert not stands_alone(pair, DF)                   # the presence rule: k = 1 only
    assert stands_alone(pair, DF, anchors={2, 4})       # round a shared harmonic
    assert not stands_alone(pair[:2], DF, anchors={2, 4})
    assert not stands_alone(pair, DF, anchors={4})      # not round a standing harmonic
