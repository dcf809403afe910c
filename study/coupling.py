"""The coupling ranking of the study as a measurement: line evidence against null
catalogues, coupling measures over realisations, controls and verdicts.

Everything model-specific here is *where lines can be* (the catalogue,
:mod:`epicycle.lines`); the statistics are :mod:`epicycle.dsp.coupling`'s, which know
nothing of the model.  Definitions and measured results: docs/lines.md, section 8.

* **Evidence positions** of a fault (:func:`evidence_positions`): its family's primary
  lines and its combination lines of mixing order <= :data:`MIX_ORDER` (one mesh
  harmonic with a first sideband, or two mesh harmonics): bounded mixing, so that the
  positions cover a small share of the band.
* **Null catalogues** (:func:`null_positions`): the same positions shifted by every
  offset of :data:`SHIFTS` (+/- 1-5 Hz in 0.1 Hz steps), the catalogue rebuilt with the
  kinematics perturbed by +/- :data:`PERTURB` (outer-race speed, cage factor and spin
  factor, each way and together: 26 sets), and the families of other fault kinds at the
  same kinematics (every other single fault of the study and the three tooth cracks);
  a null that holds every primary line of the fault's family contains the true
  catalogue and is left out.
* **Realisations** (study/scenarios.py ``describe_realisations``): cage phase, spall
  positions and waviness phases drawn per realisation, three operating points; each
  record analysed with :data:`NOISE_SEEDS` noise seeds at :data:`NOISE_SNR_DB` and
  over :data:`DURATIONS` (the whole record and its first half).
* **Verdict** (:func:`verdict`): a case ``agrees`` or ``disagrees`` with the paper when
  the discriminating measure names the same first fault in at least
  :data:`STABILITY` of the readings and its median p-value is below the significance
  level; otherwise ``inconclusive``.
"""

from __future__ import annotations

import math

import numpy as np

from epicycle.dsp import coupling as dc
from epicycle.lines import catalogue, fault_signatures

MIX_ORDER = 2
"""Largest mixing order of the evidence positions (docs/lines.md, section 8)."""

SHIFTS = tuple(round(s * d, 2) for d in np.arange(1.0, 5.0001, 0.05) for s in (1, -1))
"""Offsets of the shifted null catalogues, Hz: +/- 1-5 Hz in 0.05 Hz steps (162)."""

REPORTED_SHIFTS = (1.7, -1.7, 3.1, -3.1)
"""Offsets whose shifted-catalogue count fraction ``lines.json`` reports one by one (the
offsets of the review that found the old accounting passing a wrong catalogue), Hz."""

SHIFTED_LIMIT = 0.2
"""The share of a fault's fault-only lines a shifted catalogue may explain (issue 21's
target); offsets above it are listed in ``lines.json`` with their overlap with the true
positions."""

PERTURB = 0.02
"""Relative perturbation of the kinematics of the perturbed null catalogues."""

CONTROL_SHIFTS = (1.0, 1.7, 2.5, 3.1, 4.0, 5.0)
"""Offsets of the negative controls of the coupling measures, Hz (each both ways)."""

N_RANDOM = 3
"""Random position sets of the negative controls (as many positions as the true ones)."""

WEIGHTS = (0.1, 0.3, 1.0, 3.0, 10.0)
"""Weights ``w`` of the positive controls ``x_h + (x_A - x_h) + w (x_B - x_h)``."""

NOISE_SNR_DB = 20.0
"""SNR of the noise added to each record of a realisation (white, on the IAS; the noise
power is set from the healthy record of the set, so every record of a set has the same
sensor noise)."""

NOISE_SEEDS = (1, 2)
"""Noise seeds per simulated realisation."""

DURATIONS = (1.0, 0.5)
"""Fractions of each record analysed (the segmentations: the whole and its first half)."""

STABILITY = 0.8
"""Share of readings that must name the same first fault for a verdict."""

VERDICT_MEASURE = "retention"
"""The measure the verdict is decided by (the one that passes its controls)."""


# ---- positions ----------------------------------------------------------------------------

def evidence_positions(cat, family: str, max_order: int = MIX_ORDER) -> np.ndarray:
    """Positions (Hz, sorted) of ``family``: primary lines and combination lines of order
    <= ``max_order``."""
    lines = cat.family(family, tier="combination")
    return np.sort([ln.frequency for ln in lines if ln.tier == "primary" or ln.order <= max_order])


def family_name(faults, n_balls: int) -> str:
    """The catalogue family of a single-fault table list."""
    sigs = fault_signatures(faults, n_balls)
    if len(sigs) != 1:
        raise ValueError(f"{len(sigs)} faults; a single fault is needed")
    return sigs[0][0]


def perturbed_frequencies(freqs: dict, n_balls: int, *, speed=1.0, cage=1.0, spin=1.0) -> dict:
    """The kinematic frequencies with the outer race's speed relative to the carrier
    (``f_o^c``, and every rate proportional to it: mesh, carrier, sun), the cage's
    (``f_cg^c``) and the ball spin's (``f_b^c``) each scaled; the defect frequencies
    follow (``BPFI^c = n_b f_cg^c``, ``BPFO^c = n_b (f_o^c - f_cg^c)``, ``2 f_b^c``)."""
    f = dict(freqs)
    for k in ("f_c", "f_mesh", "f_o", "f_s_c"):
        if k in f:
            f[k] = freqs[k] * speed
    fo, fcg, fb = freqs["f_o_c"] * speed, freqs["f_cg_c"] * cage, freqs["f_b_c"] * spin
    f.update(f_o_c=fo, f_cg_c=fcg, f_b_c=fb, bpfi_c=n_balls * fcg, bpfo_c=n_balls * (fo - fcg),
             bsf2_c=2 * fb)
    return f


def null_positions(freqs: dict, n_balls: int, faults, others, bounds, *, tol: float,
                   shifts=SHIFTS, perturb: float = PERTURB) -> dict:
    """``{name: Hz}`` of the null catalogues of a single fault (module docstring).

    ``others``: single-fault table lists of other kinds (their families at the same
    kinematics are nulls); ``tol``: the explanation tolerance (Hz), which also decides
    whether a perturbation moved the family at all."""
    cat = catalogue(freqs, n_balls, fault_signatures(faults, n_balls), bounds=bounds)
    fam = family_name(faults, n_balls)
    pos = evidence_positions(cat, fam)
    own = _primary(cat, fam)
    out = {f"shift {d:+.2f} Hz": pos + d for d in shifts}

    def wrong(other_cat, other_fam):
        # a wrong catalogue misses at least one of the family's primary lines: one that
        # holds them all (a perturbation the family does not depend on, a kind at the same
        # positions, or a superset such as the outer spall's lattice for an outer waviness
        # of order n_b) contains the true catalogue and would win by its coverage alone
        return not np.all(dc.near(own, evidence_positions(other_cat, other_fam), tol))

    steps = (1 - perturb, 1.0, 1 + perturb)
    for s in steps:
        for c in steps:
            for r in steps:
                if (s, c, r) == (1.0, 1.0, 1.0):
                    continue
                pf = perturbed_frequencies(freqs, n_balls, speed=s, cage=c, spin=r)
                pc = catalogue(pf, n_balls, fault_signatures(faults, n_balls), bounds=bounds)
                if wrong(pc, fam):
                    out[f"f_o^c x{s:g}, f_cg^c x{c:g}, f_b^c x{r:g}"] = evidence_positions(pc, fam)
    for other in others:
        ofam = family_name(other, n_balls)
        if ofam == fam:
            continue
        oc = catalogue(freqs, n_balls, fault_signatures(other, n_balls), bounds=bounds)
        if wrong(oc, ofam):
            out[f"kind {ofam}"] = evidence_positions(oc, ofam)
    return out


def _primary(cat, family):
    return np.sort([ln.frequency for ln in cat.family(family)])


def tooth_cracks() -> list:
    """The three tooth-crack tables used as other-kind nulls."""
    return [[{"kind": "tooth_crack", "gear": g, "stiffness_loss": 0.3,
              **({"planet": 1} if g == "planet" else {})}] for g in ("sun", "planet", "ring")]


def line_evidence(single, healthy, others, bounds) -> dict:
    """The line evidence of one single-fault analysis (``lines.json`` ``"evidence"``):
    the statistic, its null summary, the p-value, and the largest count fraction of the
    fault-only lines that a shifted catalogue explains."""
    fo = dc.fault_only_lines(single.spectrum, healthy.spectrum)
    fam = family_name(single.faults, single.n_balls)
    pos = evidence_positions(single.catalogue, fam)
    tol = dc.LINE_TOL_BINS * single.spectrum.resolution
    nulls = null_positions(single.frequencies, single.n_balls, single.faults, others, bounds,
                           tol=tol)
    ev = dc.line_evidence(fo, pos, nulls, tol=tol)
    out = ev.summary()
    shifted = {n: dc.near(fo.frequencies, p, tol).mean() if len(fo) else 0.0
               for n, p in nulls.items() if n.startswith("shift")}
    worst = max(shifted, key=shifted.get)
    cov = coverage(pos, tol, single.spectrum.band)
    # an offset whose copy explains more than SHIFTED_LIMIT: how often its shifted
    # positions fall on the true ones, over the chance rate (the coverage): far above 1,
    # the offset is a near-translation of the family's own lattice, which no position
    # test can tell from the true catalogue
    over = [{"offset_hz": float(n.split()[1]), "fraction": round(float(v), 4),
             "on_own_positions": round(float(dc.near(nulls[n], pos, tol).mean()
                                             / max(cov, 1e-12)), 1)}
            for n, v in shifted.items() if v > SHIFTED_LIMIT]
    out.update(shifted_count_fraction={"mean": round(float(np.mean(list(shifted.values()))), 4),
                                       "max": round(float(shifted[worst]), 4), "max_name": worst,
                                       "at": {n: round(float(shifted[n]), 4) for n in
                                              (f"shift {d:+.2f} Hz" for d in REPORTED_SHIFTS)
                                              if n in shifted},
                                       "over_limit": over},
               coverage=round(cov, 4),
               lines_hz=[round(float(x), 4) for x in fo.frequencies],
               explained_hz=[round(float(x), 4) for x in fo.frequencies[dc.near(fo.frequencies,
                                                                                pos, tol)]])
    return out


def coverage(positions, tol: float, band) -> float:
    """Share of ``band`` (Hz) within ``tol`` Hz of a position: the chance that a line
    placed at random in the band is "explained"."""
    lo, hi = band
    p = np.sort(np.asarray(positions, dtype=float))
    a, b = np.clip(p - tol, lo, hi), np.clip(p + tol, lo, hi)
    total, end = 0.0, lo
    for x, y in zip(a, b):
        x = max(x, end)
        if y > x:
            total += y - x
            end = y
    return total / (hi - lo) if hi > lo else 0.0


# ---- coupling ------------------------------------------------------------------------------

def case_coupling(combined, singles: dict, healthy, positions: dict, fs: float, *, seed=0):
    """:func:`epicycle.dsp.coupling.couple` of one case (envelopes), seeded bootstrap."""
    return dc.couple(combined, singles, healthy, positions, fs=fs,
                     rng=np.random.default_rng(seed))


def negative_controls(combined, singles, healthy, positions, fs, *, seed=0) -> dict:
    """Each measure's p-value with every position set shifted by each offset of
    :data:`CONTROL_SHIFTS` (both ways) and at :data:`N_RANDOM` random position sets."""
    rng = np.random.default_rng(seed)
    sets = {f"shift {s * d:+.1f} Hz": {k: np.asarray(v) + s * d for k, v in positions.items()}
            for d in CONTROL_SHIFTS for s in (1, -1)}
    for i in range(N_RANDOM):
        sets[f"random {i + 1}"] = {k: np.sort(rng.uniform(5.0, 1000.0, len(v)))
                                   for k, v in positions.items()}
    out = {}
    for name, pos in sets.items():
        res = case_coupling(combined, singles, healthy, pos, fs, seed=seed)
        out[name] = {m: {"p_value": round(r.p_value, 5), "significant": r.significant,
                         "order": r.order} for m, r in res.measures.items()}
    return out


def mixture(x_h, x_a, x_b, w):
    """``x_h + (x_A - x_h) + w (x_B - x_h)`` (raw records)."""
    return x_a + w * (x_b - x_h)


def positive_control(x_h, x_a, x_b, env, names, positions, fs, *, weights=WEIGHTS, seed=0):
    """The measures on mixtures of two single-fault records with known weights.

    ``env`` turns a raw record into the analysed envelope.  Returns ``{measure: {"w":
    [...], "order": [...], "ratio": [score_B / score_A], "significant": [...],
    "crossover": w at ratio 1 (log-interpolated) or None, "recovers": bool}}``:
    ``recovers`` when A ranks first (significantly) at every w <= 0.3 and B at every
    w >= 3.
    """
    a, b = names
    e_h, e_a, e_b = env(x_h), env(x_a), env(x_b)
    rows = {}
    for w in weights:
        res = case_coupling(env(mixture(x_h, x_a, x_b, w)), {a: e_a, b: e_b}, e_h,
                            {a: positions[a], b: positions[b]}, fs, seed=seed)
        for m, r in res.measures.items():
            row = rows.setdefault(m, {"w": [], "order": [], "ratio": [], "significant": [],
                                      "p_value": []})
            sa, sb = r.scores.get(a, 0.0), r.scores.get(b, 0.0)
            row["w"].append(w)
            row["order"].append(r.order)
            row["ratio"].append(round(sb / sa, 5) if sa > 0 else None)
            row["significant"].append(r.significant)
            row["p_value"].append(round(r.p_value, 5))
    for row in rows.values():
        row["crossover"] = _crossover(row["w"], row["ratio"])
        ok = True
        for w, o, s in zip(row["w"], row["order"], row["significant"]):
            if w <= 0.3:
                ok &= bool(s and o and o[0] == a)
            elif w >= 3:
                ok &= bool(s and o and o[0] == b)
        row["recovers"] = ok
    return rows


def _crossover(ws, ratios):
    pts = [(math.log(w), math.log(r)) for w, r in zip(ws, ratios) if r and r > 0]
    for (x0, y0), (x1, y1) in zip(pts, pts[1:]):
        if y0 <= 0 <= y1 or y1 <= 0 <= y0:
            if y1 == y0:
                return round(math.exp(x0), 4)
            return round(math.exp(x0 + (0 - y0) * (x1 - x0) / (y1 - y0)), 4)
    return None


# ---- verdicts ------------------------------------------------------------------------------

def summarise(readings: list, measure: str) -> dict:
    """One measure over a case's readings (``[{measure: MeasureResult.as_dict()}]``): the
    most frequent first fault, its share, the median p-value, the share of significant
    readings, and per fault the median score and its 2.5-97.5 % range over readings."""
    rs = [r[measure] for r in readings if measure in r]
    if not rs:
        return {"readings": 0}
    tops = [r["order"][0] for r in rs if r["order"]]
    top = max(set(tops), key=tops.count) if tops else None
    faults = sorted({f for r in rs for f in r["scores"]})
    scores = {f: [r["scores"].get(f, 0.0) for r in rs] for f in faults}
    med = {f: float(np.median(v)) for f, v in scores.items()}
    return {"readings": len(rs), "order": sorted(faults, key=lambda f: med[f], reverse=True),
            "top": top, "stability": round(tops.count(top) / len(rs), 4) if top else 0.0,
            "p_value": round(float(np.median([r["p_value"] for r in rs])), 5),
            "significant_share": round(float(np.mean([r["significant"] for r in rs])), 4),
            "scores": {f: round(v, 5) for f, v in med.items()},
            "interval": {f: [round(float(np.quantile(v, 0.025)), 5),
                             round(float(np.quantile(v, 0.975)), 5)] for f, v in scores.items()}}


def verdict(summary: dict, paper: list | None, alpha: float = dc.ALPHA) -> dict:
    """``{"verdict", "reason"}`` of one case from a measure's :func:`summarise`."""
    if not summary.get("readings"):
        return {"verdict": "inconclusive", "reason": "no readings"}
    stable = summary["stability"] >= STABILITY
    sig = summary["p_value"] < alpha
    nums = (f"first {summary['top']} in {summary['stability']:.0%} of {summary['readings']} "
            f"readings, median p = {summary['p_value']:.3g}")
    if not (stable and sig):
        why = [] if stable else [f"stability below {STABILITY:.0%}"]
        why += [] if sig else [f"median p >= {alpha:g}"]
        return {"verdict": "inconclusive", "reason": f"{nums} ({'; '.join(why)})"}
    if not paper:
        return {"verdict": "inconclusive", "reason": f"{nums}; the paper states no dominant fault"}
    if len(paper) == 1:
        agrees = summary["top"] == paper[0]
    else:   # "equivalent impact" of several: they must be the leading set
        agrees = set(summary["order"][:len(paper)]) == set(paper)
    return {"verdict": "agrees" if agrees else "disagrees", "reason": nums}


# ---- readings over realisations ----------------------------------------------------------

def noisy(x, sigma: float, rng) -> np.ndarray:
    """``x`` plus white Gaussian noise of standard deviation ``sigma``."""
    return x + rng.normal(0.0, sigma, x.size) if sigma > 0 else x


def set_readings(raw: dict, fs: float, positions: dict, cases: dict, set_id: str, *,
                 seeds=NOISE_SEEDS, durations=DURATIONS, snr_db: float = NOISE_SNR_DB,
                 envelope=None) -> dict:
    """Every reading of one realisation set: ``{case: [reading]}``.

    Parameters
    ----------
    raw : dict
        ``{base id: raw IAS}`` of the set's records (``"healthy"`` among them).
    positions : dict
        ``{single base id: Hz}`` (:func:`evidence_positions` at the set's kinematics).
    cases : dict
        ``{combined base id: {fault name: single base id}}``.
    envelope : callable
        Raw record -> analysed envelope (the study's pipeline).

    Each reading adds independent noise (``snr_db`` below the healthy record's power,
    one draw per record and seed) and analyses the first ``duration`` fraction of every
    record: ``{"set", "seed", "duration", "measures": {name: MeasureResult.as_dict()}}``.
    """
    import zlib
    sigma = float(np.std(raw["healthy"])) * 10 ** (-snr_db / 20) if snr_db is not None else 0.0
    out = {c: [] for c in cases}
    for seed in seeds:
        noisy_raw = {k: noisy(x, sigma, np.random.default_rng(
            [seed, zlib.crc32(f"{set_id}/{k}".encode())])) for k, x in raw.items()}
        for frac in durations:
            n = int(round(frac * raw["healthy"].size))
            env = {k: envelope(x[:n]) for k, x in noisy_raw.items()}
            for case, names in cases.items():
                res = case_coupling(env[case], {f: env[s] for f, s in names.items()},
                                    env["healthy"], {f: positions[s] for f, s in names.items()},
                                    fs, seed=seed)
                out[case].append({"set": set_id, "seed": seed, "duration": frac,
                                  "measures": {m: r.as_dict() for m, r in res.measures.items()}})
    return out


# ---- the study's coupling analysis -----------------------------------------------------------

COMBINED = ("combined distributed", "combined localized", "distributed x localized")


def study_couplings(descs, sa: dict, paths: dict, real_descs=(), *, envelope,
                    controls: bool = True, progress=None) -> tuple[list, dict]:
    """The coupling records of every combined case present, and the controls.

    Parameters
    ----------
    descs : list
        The study's descriptions (study/scenarios.py ``describe``).
    sa : dict
        ``{id: ScenarioAnalysis}`` of the study's records (the ``A0`` set).
    paths : dict
        ``{id: result file}`` of every record present, realisations included.
    real_descs : list
        ``describe_realisations()``; a set counts when all its files are present.
    envelope : callable
        Raw IAS -> the study pipeline's envelope.

    Returns
    -------
    rows, controls
        ``rows``: one record per combined case (``ranking.json``); ``controls``: the
        positive and negative controls (``controls.json``).
    """
    from .analysis import PAPER_DOMINANT, analyse_scenario, read_result
    from .scenarios import singles_of
    healthy = sa.get("healthy")
    if healthy is None:
        return [], {}
    fs = healthy.fs
    group = {d["id"]: d["group"] for d in descs}
    cases = {d["id"]: singles_of(d) for d in descs if d["group"] in COMBINED and d["id"] in sa
             and all(s in sa for s in d["singles"])}
    needed = sorted({s for names in cases.values() for s in names.values()})
    pos = {s: evidence_positions(sa[s].catalogue, family_name(sa[s].faults, sa[s].n_balls))
           for s in needed}
    paper_cases = {c: n for c, n in cases.items() if group[c] != "distributed x localized"}
    readings = {c: [] for c in cases}
    sets = ["A0"]
    raw = {k: read_result(paths[k])["x"] for k in ["healthy", *needed, *paper_cases]}
    for c, rs in set_readings(raw, fs, pos, paper_cases, "A0", envelope=envelope).items():
        readings[c] += rs
    by_set = {}
    for d in real_descs:
        by_set.setdefault(d["set"], []).append(d)
    for set_id, ds in sorted(by_set.items()):
        ids = {d["base_id"]: d["id"] for d in ds}
        if not all(i in paths for i in ids.values()):
            continue
        sets.append(set_id)
        set_cases = {c: n for c, n in paper_cases.items() if c in ids}
        set_needed = sorted({s for n in set_cases.values() for s in n.values()})
        set_pos = {}
        for s in set_needed:
            a = analyse_scenario(paths[ids[s]], ids[s])
            set_pos[s] = evidence_positions(a.catalogue, family_name(a.faults, a.n_balls))
        set_raw = {k: read_result(paths[ids[k]])["x"] for k in ["healthy", *set_needed, *set_cases]}
        fs_set = read_result(paths[ids["healthy"]])["fs"]
        for c, rs in set_readings(set_raw, fs_set, set_pos, set_cases, set_id,
                                  envelope=envelope).items():
            readings[c] += rs
        if progress:
            progress(set_id)
    rows, neg = [], {}
    for c, names in cases.items():
        base = case_coupling(sa[c].envelope, {n: sa[s].envelope for n, s in names.items()},
                             healthy.envelope, {n: pos[s] for n, s in names.items()}, fs)
        if controls and c in paper_cases:
            neg[c] = negative_controls(sa[c].envelope, {n: sa[s].envelope for n, s in names.items()},
                                       healthy.envelope, {n: pos[s] for n, s in names.items()}, fs)
        paper = PAPER_DOMINANT.get(c)
        rd = [r["measures"] for r in readings[c]]
        measures = {}
        for m in dc.MEASURES:
            summ = summarise(rd, m) if rd else {"readings": 0}
            v = verdict(summ, paper)
            measures[m] = {**summ, **v, "base": base.measures[m].as_dict()}
        rows.append({"case": c, "group": group[c],
                     "paper": paper, "verdict": measures[VERDICT_MEASURE]["verdict"],
                     "reason": measures[VERDICT_MEASURE]["reason"],
                     "verdict_measure": VERDICT_MEASURE, "measures": measures,
                     "sets": sets if rd else [],
                     "lines": {n: {"single": s, "unique_lines_hz": [round(float(x), 4) for x in
                                                                    base.unique[n]]}
                               for n, s in names.items()},
                     "readings": readings[c], "_base": base})
    ctl = {"negative": neg, "positive": {}} if controls else {}
    if controls:
        groups = {}
        for c, names in paper_cases.items():
            groups.setdefault(group[c], set()).update(names.values())
        for members in groups.values():
            for a in sorted(members):
                for b in sorted(members):
                    if a != b:
                        ctl["positive"][f"{a} + w {b}"] = positive_control(
                            raw["healthy"], raw[a], raw[b], envelope, (a, b), pos, fs)
        ctl["summary"] = control_summary(ctl)
    return rows, ctl


def control_summary(ctl: dict) -> dict:
    """Counts of the controls per measure: negative readings significant (of all), and
    positive pairs recovered (of all) with the range of their crossovers."""
    out = {}
    for m in dc.MEASURES:
        neg = [v[m]["significant"] for case in ctl.get("negative", {}).values()
               for v in case.values() if m in v]
        pos = [v[m] for v in ctl.get("positive", {}).values() if m in v]
        cross = [p["crossover"] for p in pos if p["crossover"] is not None]
        out[m] = {"negative_significant": int(sum(neg)), "negative_readings": len(neg),
                  "positive_recovered": int(sum(p["recovers"] for p in pos)),
                  "positive_pairs": len(pos),
                  "crossover_range": [min(cross), max(cross)] if cross else None,
                  "crossover_missing": len(pos) - len(cross)}
    return out
