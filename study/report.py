"""The study report: Markdown with PNG figures mirroring the paper's Figs. 4-16, the line
accounting, the line evidence and the coupling measures with their controls.

``report/index.md``: the model and its parameters; the recording; Fig. 4 (the paper's
pipeline, linear prediction fitted on the healthy record, on the inner-race waviness of
order 14); Figs. 5-8 (envelope spectra of the single faults with their fault-specific
lines and the paper's positions); the line accounting and the line evidence (against
null catalogues) of every single-fault scenario; Figs. 9-16 (each combined case: its
spectrum and the coherence with each single fault at that fault's unique lines); the
coupling measures over the realisations with their verdicts against the paper and the
controls; the pipeline comparison; the physical checks; with ``--full`` the 7 x 7
matrix of Fig. 17.

``report/lines.json``: ``{scenario_id: {"read", "holding", "strong", "explained",
"unexplained_hz", ..., "evidence"}}`` for every single-fault scenario
(:func:`epicycle.study.analysis.accounting`, :func:`epicycle.study.coupling.line_evidence`);
``report/ranking.json``: one entry per combined case with its ``verdict``, its
``measures`` and every reading; ``report/controls.json``: the positive and negative
controls (:func:`epicycle.study.coupling.study_couplings`).
"""

from __future__ import annotations

import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from epicycle.dsp.plots import plot_coherence, plot_line_spectrum, plot_pipeline  # noqa: E402

from . import analysis as an  # noqa: E402
from . import coupling as cp  # noqa: E402

FMAX_PLOT = 600.0
TARGET_HOLDING, TARGET_EXPLAINED = 0.9, 0.95
"""The line-accounting targets (holding/read, explained/strong) of every single fault."""

NAMES = {"inner": "inner race", "outer": "outer race", "ball": "ball"}
SINGLE_GROUPS = ("distributed", "localized")


def _img(name, caption):
    return f"![{caption}](figures/{name})\n\n*{caption}*\n"


def _paths(descs, results_dir):
    return {d["id"]: results_dir / f"{d['id']}.h5" for d in descs
            if (results_dir / f"{d['id']}.h5").exists()}


def line_sets(descs, sa, *, evidence: bool = False) -> tuple[dict, dict]:
    """``(accounting, specific)``: the lines.json entries and the fault-specific positions
    ``{single id: [Hz]}`` of every single-fault scenario present; with ``evidence`` each
    entry also carries its line evidence against the null catalogues
    (:func:`epicycle.study.coupling.line_evidence`)."""
    acc, specific = {}, {}
    healthy = sa.get("healthy")
    if healthy is None:
        return acc, specific
    singles = [d for d in descs if d["group"] in SINGLE_GROUPS and d["id"] in sa]
    for d in singles:
        acc[d["id"]] = an.accounting(sa[d["id"]], healthy)
        specific[d["id"]] = acc[d["id"]]["lines_hz"]
        if evidence:
            others = [sa[o["id"]].faults for o in singles if o["id"] != d["id"]]
            acc[d["id"]]["evidence"] = cp.line_evidence(sa[d["id"]], healthy,
                                                        others + cp.tooth_cracks(), an.BOUNDS)
    return acc, specific


def pipeline_summary(descs, sa) -> dict:
    """Line accounting of one pipeline's analysis."""
    acc, _ = line_sets(descs, sa)
    worst = min((a["explained"] / a["strong"] for a in acc.values() if a["strong"]), default=0.0)
    return {
        "strong": sum(a["strong"] for a in acc.values()),
        "explained": sum(a["explained"] for a in acc.values()),
        "explained_primary": sum(a["explained_primary"] for a in acc.values()),
        "worst_explained": worst,
        "meets_explained": sum(a["strong"] > 0 and a["explained"] >= TARGET_EXPLAINED * a["strong"]
                               for a in acc.values()),
        "singles": len(acc),
        "read": sum(a["read"] for a in acc.values()),
        "candidates": sum(a["candidates"] for a in acc.values()),
        "candidates_holding": sum(a["candidates_holding"] for a in acc.values()),
    }


def write_report(descs, results_dir, report_dir, *, timings=None, scenario_data=None,
                 compare_pipelines: bool = True, real_descs=(), controls: bool = True,
                 evidence: bool = True) -> Path:
    """Analyse every result in ``results_dir``; write ``report_dir/index.md``,
    ``lines.json``, ``ranking.json`` and ``controls.json``.

    ``real_descs``: the realisation sets' descriptions
    (:func:`epicycle.study.scenarios.describe_realisations`); every complete set present
    adds its readings to the coupling measures; ``evidence`` and ``controls`` switch the
    line evidence and the controls off (tests)."""
    results_dir, report_dir = Path(results_dir), Path(report_dir)
    figs = report_dir / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    paths = _paths(descs, results_dir)
    if not paths:
        raise FileNotFoundError(f"no study results in {results_dir}")
    sa = an.analyse_all(paths, an.STUDY_PIPELINE)
    acc, specific = line_sets(descs, sa, evidence=evidence)
    fs = next(iter(sa.values())).fs
    rows, ctl = cp.study_couplings(descs, sa, {**paths, **_paths(real_descs, results_dir)},
                                   real_descs, envelope=lambda x: an.envelope(x, fs),
                                   controls=controls)
    summaries = {an.STUDY_PIPELINE: pipeline_summary(descs, sa)}
    if compare_pipelines:
        for name in an.PIPELINES:
            if name not in summaries:
                summaries[name] = pipeline_summary(descs, an.analyse_all(paths, name))
    t_analysis = time.perf_counter() - t0
    any_sa = next(iter(sa.values()))
    f = any_sa.frequencies
    md = ["# epicycle study: fault coupling in a planet bearing", "",
          "Reproduction of S. Xue, C. Wang, I. Howard et al., *The diagnostic analysis of the "
          "fault coupling effects in planet bearing* (Eng. Failure Analysis, 2019) with the "
          "model of `docs/model.md`.  Generated by `epicycle study`; every number below is "
          "computed from the simulations in this run.  Lines and their selection rules: "
          "`docs/lines.md`.", ""]
    md += _model_section(f, scenario_data, results_dir, next(iter(paths.values())))
    md += _fig4(sa, paths, figs)
    md += _single_figures(descs, sa, acc, figs)
    md += _accounting_section(descs, acc)
    md += _evidence_section(descs, acc)
    md += _combined_figures(descs, sa, rows, figs)
    md += _ranking_section(rows, ctl)
    md += _pipeline_section(summaries)
    mix = [r for r in rows if r["group"] == "distributed x localized"]
    if mix:
        md += _coupling_matrix(mix, figs)
    md += _checks_section(descs, sa, acc)
    if timings:
        md += ["## Run", ""] + [f"- {k}: {v}" for k, v in timings.items()]
        md.append(f"- analysis and report: {t_analysis:.1f} s")
        md.append("")
    path = report_dir / "index.md"
    tmp = path.with_name(".index.md.tmp")
    tmp.write_text("\n".join(md) + "\n")
    tmp.replace(path)
    an.save_json(report_dir / "lines.json", acc)
    an.save_json(report_dir / "ranking.json",
                 [{k: v for k, v in r.items() if not k.startswith("_")} for r in rows])
    if ctl:
        an.save_json(report_dir / "controls.json", ctl)
    return path


# ---- sections ---------------------------------------------------------------------------

def _model_section(f, scenario_data, results_dir, any_path):
    import json

    import h5py
    md = ["## Model and parameters", "",
          "35-DOF planetary (3 planets on 6204 ball bearings with 8 balls, motor, load), frame "
          "turning with the carrier, tabulated mesh stiffness; signal: carrier IAS.  The "
          "default scenario `scenarios/default.toml` documents every value and its source; "
          "the planet-bearing load is 0.59 kN (T/(N r_c) = 592.6 N plus 32 N centrifugal), "
          "the free radial travel c = 5 um (radial internal clearance 2c = 10 um).", "",
          "| characteristic frequency (carrier frame) | Hz |", "|---|---|"]
    for k, label in (("f_c", "carrier f_c"), ("f_o_c", "outer race rel. carrier f_o^c"),
                     ("f_o", "planet absolute f_o"), ("f_cg_c", "cage f_cg^c"),
                     ("f_b_c", "ball spin f_b^c"), ("bpfo_c", "BPFO^c"), ("bpfi_c", "BPFI^c"),
                     ("bsf2_c", "2 f_b^c"), ("f_mesh", "mesh")):
        md.append(f"| {label} | {f[k]:.3f} |")
    md.append("")
    if scenario_data is not None:
        md += ["Fault parameters: distributed single faults `Pi_0 = 1 um, Pi_p = 8 um`, orders "
               "4, 8, 14, 20; combined distributed `Pi_0 = 0, Pi_p = 8 um`, order 20; spalls "
               "as in `study/scenarios.py` (`SPALL`).", ""]
    with h5py.File(any_path, "r") as fh:
        rec = json.loads(fh.attrs["recording"]) if "recording" in fh.attrs else None
    if rec:
        md += ["Recording (`simulation/recording.py`): the integrator's dense output at "
               f"{rec['internal_rate']:.0f} Hz ({rec['oversample']} x the output rate; the "
               f"model's highest natural frequency is {rec['highest_natural_frequency']:.0f} Hz), "
               f"{rec['filter']}, decimated to {rec['fs']:.0f} Hz: no recorded signal holds "
               "folded content.", ""]
    return md


def _fig4(sa, paths, figs):
    sid = "dist-inner-o14"
    if sid not in paths or "healthy" not in paths:
        return []
    ref = an.read_result(paths["healthy"])["x"]
    full = an.analyse_scenario(paths[sid], sid, "benchmark", ref)
    plot_pipeline(full.pipeline, figs / "fig04_pipeline.png", max_time_s=0.5)
    sel = full.pipeline.selection
    return ["## Fig. 4: the paper's pipeline on the inner-race waviness, order 14", "",
            _img("fig04_pipeline.png", "Stages of the benchmark pipeline (carrier IAS): linear "
                 "prediction fitted on the healthy record, MED, EMD/IMF, envelope"),
            f"Linear prediction of order {full.pipeline.lp.model.order} (fitted on the healthy "
            f"scenario); MED filter of {full.pipeline.med.filter.size} taps; IMF "
            f"{sel.index + 1} of {full.pipeline.emd.imfs.shape[0]} chosen (kurtosis "
            f"{sel.kurtosis[sel.index]:.1f}, correlation {sel.correlation[sel.index]:.2f}).  "
            "Strongest envelope lines: "
            + ", ".join(_named(full, x) for x in full.strongest_hz[:3])
            + f"; with the study's pipeline (`{an.STUDY_PIPELINE}`): "
            + ", ".join(_named(sa[sid], x) for x in sa[sid].strongest_hz[:3]) + ".", ""]


def _named(s, hz):
    ln = s.catalogue.explain(hz, s.spectrum.resolution)
    return f"{hz:.1f} Hz ({ln.formula})" if ln else f"{hz:.1f} Hz (not in the catalogue)"


def _single_figures(descs, sa, acc, figs):
    md = []
    for n_fig, group, locs in ((5, "distributed", ["inner"]), (6, "distributed", ["outer"]),
                               (7, "distributed", ["ball"]),
                               (8, "localized", ["inner", "outer", "ball"])):
        title = (f"single distributed faults, {NAMES[locs[0]]}" if group == "distributed"
                 else "single localized faults")
        md += [f"## Fig. {n_fig}: {title}", ""]
        for d in descs:
            if d["group"] != group or d.get("location") not in locs or d["id"] not in sa:
                continue
            s, a = sa[d["id"]], acc.get(d["id"])
            name = f"fig{n_fig:02d}_{d['id']}.png"
            marks = {"fault-specific lines (read)": a["lines_hz"] if a else [],
                     "paper's positions": an.paper_positions(s)}
            labels = [(x, _named(s, x).split("(", 1)[1].rstrip(")")) for x in s.strongest_hz[:3]]
            plot_line_spectrum(s.spectrum.frequencies, s.spectrum.amplitude, marks,
                               floor=s.spectrum.floor, fmax=FMAX_PLOT, fmin=2.0, labels=labels,
                               title=f"{d['id']}: envelope spectrum of the IAS", path=figs / name,
                               unit="envelope amplitude")
            what = (f"{NAMES[d['location']]} waviness, order {d['order']}" if group == "distributed"
                    else f"localized {NAMES[d['location']]} fault")
            md.append(_img(name, f"{what}; strongest lines "
                                 + ", ".join(_named(s, x) for x in s.strongest_hz[:3])))
    return md


def _accounting_section(descs, acc):
    md = ["## Line accounting of the single faults", "",
          "Definitions (`epicycle.dsp.peaks`, `docs/lines.md`): the floor is the median of "
          "the envelope spectrum (Blackman-Harris window) over 5 Hz - 1 kHz; a position "
          "*holds* a line when the spectrum within +/- 1 bin is above 5 x floor; a *strong* "
          "line is a local maximum above 20 x floor and within 40 dB of the strongest line; "
          "it is *explained* when a catalogue line of the scenario's faults lies within one "
          "bin.  *Read*: the fault-specific lines, the fault family's primary catalogue lines "
          f"that hold a line and stand {an.SPECIFIC_DB:g} dB above the healthy signal (so "
          "they all hold: the informative number is how many of the family's candidates "
          "hold).  *Coverage*: the fraction of the band's bins within one bin of a catalogue "
          "line, i.e. the chance that an arbitrary line would count as explained; where it "
          "is near 1 the explained count says nothing.", "",
          "| scenario | read (holding) | candidates: holding | strong | explained (primary) | "
          "coverage (primary) | paper's positions: holding | unexplained (Hz) |",
          "|---|---|---|---|---|---|---|---|"]
    for d in descs:
        a = acc.get(d["id"])
        if a is None:
            continue
        unexplained = ", ".join(f"{x:g}" for x in a["unexplained_hz"]) or "-"
        md.append(f"| {d['id']} | {a['read']} ({a['holding']}) | {a['candidates_holding']} of "
                  f"{a['candidates']} | {a['strong']} | {a['explained']} ({a['explained_primary']})"
                  f" | {a['coverage']:.2f} ({a['coverage_primary']:.2f}) | {a['paper']['holding']}"
                  f" of {a['paper']['read']} | {unexplained} |")
    md.append("")
    ok_e = [k for k, a in acc.items()
            if a["strong"] and a["explained"] >= TARGET_EXPLAINED * a["strong"]]
    ok_h = [k for k, a in acc.items()
            if a["read"] == 0 or a["holding"] >= TARGET_HOLDING * a["read"]]
    md += [f"Targets: explained/strong >= {TARGET_EXPLAINED} in {len(ok_e)} of {len(acc)} "
           f"single-fault scenarios; holding/read >= {TARGET_HOLDING} in {len(ok_h)} of "
           f"{len(acc)}.  Written to `lines.json`.", ""]
    return md


def _combined_figures(descs, sa, rows, figs):
    from epicycle.dsp.coherence import msc, read_positions
    md = []
    by_case = {r["case"]: r for r in rows}
    n_fig = 9
    for group in ("combined distributed", "combined localized"):
        for d in descs:
            if d["group"] != group or d["id"] not in by_case:
                continue
            r = by_case[d["id"]]
            s = sa[d["id"]]
            name = f"fig{n_fig:02d}_{d['id']}_spectrum.png"
            marks = {f"{n} unique lines": v["unique_lines_hz"] for n, v in r["lines"].items()}
            plot_line_spectrum(s.spectrum.frequencies, s.spectrum.amplitude, marks,
                               floor=s.spectrum.floor, fmax=FMAX_PLOT, fmin=2.0,
                               title=f"{d['id']}: envelope spectrum", path=figs / name,
                               unit="envelope amplitude")
            md += [f"## Fig. {n_fig}: {group}, {' + '.join(d['locations'])}", "",
                   _img(name, f"{d['id']}: envelope spectrum with each single fault's unique "
                              "lines (its fault-only lines at its positions, away from the "
                              "others')")]
            n = s.envelope.size
            seg = 1 << int(np.floor(np.log2(max(n / 4, 8))))
            for fault, v in r["lines"].items():
                res = msc(s.envelope, sa[v["single"]].envelope, fs=s.fs, nperseg=seg,
                          noverlap=seg // 2)
                rd = read_positions(res, v["unique_lines_hz"], name=fault, tolerance_bins=0)
                cname = f"fig{n_fig:02d}_{d['id']}_coh_{fault}.png"
                plot_coherence(res, rd, fmax=FMAX_PLOT,
                               title=f"{d['id']}: coherence with the single {fault} fault",
                               path=figs / cname)
                ret = r["measures"]["retention"]["base"]["scores"].get(fault, 0.0)
                md.append(_img(cname, f"coherence with the {fault} fault at its unique lines: "
                                      f"{rd.above[0.85]} > 0.85, {rd.above[0.65]} > 0.65 of "
                                      f"{len(rd.values)}; retention {ret:.2f}"))
            n_fig += 1
    return md


def _evidence_section(descs, acc):
    md = ["## Line evidence of the single faults", "",
          "Fault-only lines: strong lines of the single-fault record that the healthy record "
          f"does not hold (>= {cp.dc.FAULT_ONLY_DB:g} dB below).  Statistic: the "
          "amplitude-weighted fraction of them whose refined frequency lies within "
          f"{cp.dc.LINE_TOL_BINS:g} bin of the fault's catalogue "
          f"positions (primary tier and mixing order <= {cp.MIX_ORDER}).  Nulls: the same "
          "positions shifted by +/- 1-5 Hz (0.05 Hz steps), the kinematics perturbed by "
          f"+/- {cp.PERTURB:.0%} (outer race, cage, spin; those that move the family's "
          "primary lines), and the families of other fault kinds; p = (1 + #null >= "
          "statistic) / (1 + nulls).  Shifted: the count fraction of the fault-only lines a "
          "shifted catalogue explains: the mean over the offsets, the largest at +/- 1.7 and "
          "+/- 3.1 Hz, and the worst offset; an offset whose copy explains more than "
          f"{cp.SHIFTED_LIMIT:g} is listed below the table with how often its shifted positions "
          "fall on the true ones over the chance rate (far above 1: a near-translation of "
          "the family's own lattice).", "",
          "| scenario | fault-only lines | explained | statistic | nulls: mean / q95 / max (which) "
          "| p | shifted: mean / at 1.7, 3.1 Hz / worst (offset) | coverage |",
          "|---|---|---|---|---|---|---|---|"]
    for d in descs:
        e = acc.get(d["id"], {}).get("evidence")
        if e is None:
            continue
        n, sh = e["null"], e["shifted_count_fraction"]
        md.append(f"| {d['id']} | {e['fault_only_lines']} | {e['explained']} | "
                  f"{e['statistic']:.3f} | {n['mean']:.3f} / {n['q95']:.3f} / {n['max']:.3f} "
                  f"({n['max_name']}) | {e['p_value']:.4f} | {sh['mean']:.3f} / "
                  f"{max(sh['at'].values(), default=0.0):.3f} / {sh['max']:.3f} "
                  f"({sh['max_name']}) | {e['coverage']:.3f} |")
    md.append("")
    for d in descs:
        e = acc.get(d["id"], {}).get("evidence")
        over = (e or {}).get("shifted_count_fraction", {}).get("over_limit", [])
        if over:
            md.append(f"* {d['id']}: " + ", ".join(
                f"{o['offset_hz']:+.2f} Hz explains {o['fraction']:.2f} (its positions on the "
                f"true ones {o['on_own_positions']:g} x chance)" for o in over))
    md.append("")
    return md


def _ranking_section(rows, ctl):
    main = [r for r in rows if r["group"] != "distributed x localized"]
    if not main:
        return []
    sets = sorted({s for r in main for s in r["sets"]})
    md = ["## Coupling as a measurement: measures, controls, verdicts", "",
          "Each single fault is read at its *unique lines* (its fault-only lines at its "
          "positions, at least 4 bins from every other single fault's fault-only lines).  "
          "`retention`: the least-squares factor of the combined spectrum on the single "
          "spectrum over those lines (1: the single fault's signature is all there); "
          "`coherence`: the paper's, mean magnitude-squared coherence of the combined and "
          "single envelopes at them.  A reading's p-value is the larger of the order's "
          "bootstrap p (first vs second fault) and the positions' line evidence against "
          "shifted positions (`epicycle.dsp.coupling`).  Readings: realisation sets "
          f"{', '.join(sets)} (cage phase, spall positions, waviness phases; operating points "
          f"A/B/C), each with noise seeds {list(cp.NOISE_SEEDS)} at {cp.NOISE_SNR_DB:g} dB SNR "
          f"and durations {list(cp.DURATIONS)} of the record.  Verdict (by "
          f"`{cp.VERDICT_MEASURE}`): the same first fault in >= {cp.STABILITY:.0%} of the "
          "readings and median p < 0.05, else inconclusive.", "",
          "| case | paper: dominant | measure | order (median score [2.5-97.5 % over readings]) "
          "| first fault: share of readings | median p | significant readings | verdict |",
          "|---|---|---|---|---|---|---|---|"]
    for r in main:
        for m, v in r["measures"].items():
            if not v.get("readings"):
                md.append(f"| {r['case']} | {' = '.join(r['paper'] or ['-'])} | {m} | - | - | - "
                          f"| - | {v['verdict']} |")
                continue
            order = " > ".join(f"{f} {v['scores'][f]:.2f} [{v['interval'][f][0]:.2f}-"
                               f"{v['interval'][f][1]:.2f}]" for f in v["order"])
            md.append(f"| {r['case']} | {' = '.join(r['paper'] or ['-'])} | {m} | {order} | "
                      f"{v['top']} {v['stability']:.0%} of {v['readings']} | {v['p_value']:.3g} "
                      f"| {v['significant_share']:.0%} | **{v['verdict']}** |")
    counts = {}
    for r in main:
        counts[r["verdict"]] = counts.get(r["verdict"], 0) + 1
    md += ["", f"Verdicts ({cp.VERDICT_MEASURE}): "
           + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) + f" of {len(main)}.  "
           "Every reading is in `ranking.json`.", ""]
    if ctl:
        summ = ctl["summary"]
        md += ["### Controls", "",
               "Negative: the positions of every single fault shifted by +/- "
               f"{', '.join(f'{x:g}' for x in cp.CONTROL_SHIFTS)} Hz and {cp.N_RANDOM} random "
               "position sets, on each combined case (noise-free, whole record).  Positive: "
               "mixtures `x_h + (x_A - x_h) + w (x_B - x_h)` of two single-fault records of "
               f"one family, w in {list(cp.WEIGHTS)}; recovered when A ranks first "
               "significantly at w <= 0.3 and B at w >= 3; crossover: the w at which B's "
               "score reaches A's (log-interpolated).", "",
               "| measure | negative: significant readings | positive: pairs recovered | "
               "crossover range | pairs without a crossover |", "|---|---|---|---|---|"]
        for m, v in summ.items():
            cr = v["crossover_range"]
            md.append(f"| {m} | {v['negative_significant']} of {v['negative_readings']} | "
                      f"{v['positive_recovered']} of {v['positive_pairs']} | "
                      f"{f'{cr[0]:.2f}-{cr[1]:.2f}' if cr else '-'} | {v['crossover_missing']} |")
        md += ["", "Per pair and offset: `controls.json`.", ""]
    return md


def _pipeline_section(summaries):
    md = ["## Pipelines compared", "",
          "`envelope`: the Hilbert envelope of the carrier IAS; `benchmark`: the paper's "
          "pipeline with the linear-prediction filter fitted on the healthy record "
          "(Randall & Antoni's benchmark method), MED and EMD with the IMF chosen by kurtosis "
          f"and correlation.  The study reports with `{an.STUDY_PIPELINE}` "
          "(docs/lines.md gives the reason).", "",
          "| pipeline | strong lines | explained | of them primary | worst explained/strong | "
          f"singles >= {TARGET_EXPLAINED} | fault-specific read | candidates holding |",
          "|---|---|---|---|---|---|---|---|"]
    for name, s in summaries.items():
        md.append(f"| {name} | {s['strong']} | {s['explained']} | {s['explained_primary']} | "
                  f"{s['worst_explained']:.2f} | {s['meets_explained']} of {s['singles']} | "
                  f"{s['read']} | {s['candidates_holding']} of {s['candidates']} |")
    md.append("")
    return md


def _checks_section(descs, sa, acc):
    md = ["## Physical checks", ""]
    checks = []
    for d in descs:
        if d["group"] not in SINGLE_GROUPS or d["id"] not in sa:
            continue
        s = sa[d["id"]]
        top = s.strongest_hz[:3]
        names = [s.catalogue.explain(x, s.spectrum.resolution) for x in top]
        checks.append((f"{d['id']}: the three strongest lines are catalogue lines ("
                       + ", ".join(f"{x:.1f} Hz = {ln.formula}" if ln else f"{x:.1f} Hz = ?"
                                   for x, ln in zip(top, names)) + ")",
                       len(top) == 3 and all(names)))
        if d.get("location") == "inner" and "healthy" in sa:
            fam = s.catalogue.family(d["faults"][0]["kind"])
            pos = [ln.frequency for ln in fam if ln.frequency < 500]
            gain = np.nanmax(s.spectrum.at(pos) / np.maximum(sa["healthy"].spectrum.at(pos), 1e-300))
            checks.append((f"{d['id']}: a stationary inner-race defect changes the compliance "
                           f"lines k BPFI^c (largest gain over healthy below 500 Hz: "
                           f"{20 * np.log10(gain):.1f} dB)", gain > 1.0))
    for text, ok in checks:
        md.append(f"- {'PASS' if ok else 'FAIL'}: {text}")
    md.append("")
    return md


def _coupling_matrix(mix, figs):
    tags = ["i", "o", "b", "io", "ib", "ob", "iob"]
    full = {"i": ["inner"], "o": ["outer"], "b": ["ball"], "io": ["inner", "outer"],
            "ib": ["inner", "ball"], "ob": ["outer", "ball"], "iob": ["inner", "outer", "ball"]}
    dom = np.full((7, 7), "", dtype=object)
    score = np.zeros((7, 7))
    for r in mix:
        dpart, lpart = r["case"].split("-")[1:3]
        i, j = tags.index(dpart[2:]), tags.index(lpart[2:])
        base = r["measures"][cp.VERDICT_MEASURE]["base"]
        if not base["order"]:
            continue
        dom[i, j] = base["order"][0] + ("" if base["significant"] else "?")
        score[i, j] = base["scores"][base["order"][0]] / max(sum(base["scores"].values()), 1e-300)
    fig, ax = plt.subplots(figsize=(7.5, 6.5), constrained_layout=True)
    im = ax.imshow(score, cmap="viridis", vmin=0, vmax=1)
    for i in range(7):
        for j in range(7):
            ax.text(j, i, dom[i, j], ha="center", va="center", fontsize=7,
                    color="w" if score[i, j] < 0.6 else "k")
    ax.set_xticks(range(7), ["+".join(full[t]) for t in tags], rotation=45, ha="right", fontsize=8)
    ax.set_yticks(range(7), ["+".join(full[t]) for t in tags], fontsize=8)
    ax.set_xlabel("localized faults (spalls)")
    ax.set_ylabel("distributed faults (waviness)")
    ax.set_title("dominant single fault of each distributed x localized combination")
    fig.colorbar(im, label=f"share of the first fault's {cp.VERDICT_MEASURE} (? = not significant)")
    fig.savefig(figs / "fig17_coupling_matrix.png", dpi=120)
    plt.close(fig)
    counts = {}
    for v in dom.ravel():
        if v:
            counts[v] = counts.get(v, 0) + 1
    return ["## Fig. 17: the 49 distributed x localized combinations", "",
            _img("fig17_coupling_matrix.png", "First single fault (d- distributed, l- "
                                              f"localized) of each combination by "
                                              f"{cp.VERDICT_MEASURE}, one noise-free reading "
                                              "(no realisations: not a verdict)"),
            f"Dominant fault counts: {counts}.", ""]
