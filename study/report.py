"""The study report: Markdown with PNG figures mirroring the paper's Figs. 4-16, the line
accounting and both rankings.

``report/index.md``: the model and its parameters; the recording; Fig. 4 (the paper's
pipeline, linear prediction fitted on the healthy record, on the inner-race waviness of
order 14); Figs. 5-8 (envelope spectra of the single faults with their fault-specific
lines and the paper's positions); the line accounting of every single-fault scenario;
Figs. 9-16 (each combined case: its spectrum and the coherence with each single fault
at that fault's lines); the fault-impact ranking at the fault-specific lines and, beside
it, at the paper's positions, each against the paper's statements; the pipeline
comparison; the physical checks; with ``--full`` the 7 x 7 matrix of Fig. 17.

``report/lines.json``: ``{scenario_id: {"read", "holding", "strong", "explained",
"unexplained_hz", ...}}`` for every single-fault scenario
(:func:`epicycle.study.analysis.accounting`); ``report/ranking.json``: one entry per
combined case with both rankings and the lines read.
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


def singles_of(d) -> dict:
    """``{name: single scenario id}`` of a combined case (names: locations, or ``d-``/``l-``
    prefixed locations for the distributed x localized cases)."""
    if d["group"] == "distributed x localized":
        names = [f"d-{x}" for x in d["distributed"]] + [f"l-{x}" for x in d["localized"]]
    else:
        names = list(d["locations"])
    return dict(zip(names, d["singles"]))


def line_sets(descs, sa) -> tuple[dict, dict]:
    """``(accounting, specific)``: the lines.json entries and the fault-specific positions
    ``{single id: [Hz]}`` of every single-fault scenario present."""
    acc, specific = {}, {}
    healthy = sa.get("healthy")
    if healthy is None:
        return acc, specific
    for d in descs:
        if d["group"] in SINGLE_GROUPS and d["id"] in sa:
            acc[d["id"]] = an.accounting(sa[d["id"]], healthy)
            specific[d["id"]] = acc[d["id"]]["lines_hz"]
    return acc, specific


def rankings(descs, sa, specific) -> list:
    """One record per combined case present: both rankings, counts and the lines read."""
    rows = []
    for d in descs:
        if d["group"] not in ("combined distributed", "combined localized",
                              "distributed x localized") or d["id"] not in sa:
            continue
        names = singles_of(d)
        if not all(s in sa and s in specific for s in names.values()):
            continue
        singles = {n: sa[s] for n, s in names.items()}
        rk = an.impact(sa[d["id"]], singles, {n: specific[s] for n, s in names.items()})
        rkp = an.impact(sa[d["id"]], singles,
                        {n: an.paper_positions(sa[s]) for n, s in names.items()})
        rows.append({
            "case": d["id"], "group": d["group"], "ranking": rk.order,
            "agreement": an.agreement(d["id"], rk.order),
            "ranking_paper_positions": rkp.order,
            "agreement_paper_positions": an.agreement(d["id"], rkp.order),
            "paper": an.PAPER_DOMINANT.get(d["id"]),
            "lines": {n: {"single": s, "lines_hz": specific[s]} for n, s in names.items()},
            "counts": {r.name: {"above_0.85": r.above[0.85], "above_0.65": r.above[0.65],
                                "read": int(len(r.values)), "mean": round(r.mean, 3)}
                       for r in rk.readings},
            "counts_paper_positions": {r.name: {"above_0.85": r.above[0.85],
                                                "above_0.65": r.above[0.65],
                                                "read": int(len(r.values)),
                                                "mean": round(r.mean, 3)}
                                       for r in rkp.readings},
            "_impact": rk})
    return rows


def pipeline_summary(descs, sa) -> dict:
    """Line accounting and ranking agreement of one pipeline's analysis."""
    acc, specific = line_sets(descs, sa)
    rows = rankings([d for d in descs if d["group"] != "distributed x localized"], sa, specific)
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
        "agree": sum(r["agreement"] == "agrees" for r in rows),
        "agree_paper_positions": sum(r["agreement_paper_positions"] == "agrees" for r in rows),
        "cases": len(rows),
    }


def write_report(descs, results_dir, report_dir, *, timings=None, scenario_data=None,
                 compare_pipelines: bool = True) -> Path:
    """Analyse every result in ``results_dir``; write ``report_dir/index.md``,
    ``lines.json`` and ``ranking.json``."""
    results_dir, report_dir = Path(results_dir), Path(report_dir)
    figs = report_dir / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    paths = _paths(descs, results_dir)
    if not paths:
        raise FileNotFoundError(f"no study results in {results_dir}")
    sa = an.analyse_all(paths, an.STUDY_PIPELINE)
    acc, specific = line_sets(descs, sa)
    rows = rankings(descs, sa, specific)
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
    md += _combined_figures(descs, sa, rows, figs)
    md += _ranking_section(rows)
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
            marks = {f"{n} lines": v["lines_hz"] for n, v in r["lines"].items()}
            plot_line_spectrum(s.spectrum.frequencies, s.spectrum.amplitude, marks,
                               floor=s.spectrum.floor, fmax=FMAX_PLOT, fmin=2.0,
                               title=f"{d['id']}: envelope spectrum", path=figs / name,
                               unit="envelope amplitude")
            md += [f"## Fig. {n_fig}: {group}, {' + '.join(d['locations'])}", "",
                   _img(name, f"{d['id']}: envelope spectrum with each single fault's "
                              "fault-specific lines")]
            for rd in r["_impact"].readings:
                cname = f"fig{n_fig:02d}_{d['id']}_coh_{rd.name}.png"
                plot_coherence(r["_impact"].coherences[rd.name], rd, fmax=FMAX_PLOT,
                               title=f"{d['id']}: coherence with the single {rd.name} fault",
                               path=figs / cname)
                md.append(_img(cname, f"coherence with the {rd.name} fault at its fault-specific "
                                      f"lines: {rd.above[0.85]} > 0.85, {rd.above[0.65]} > 0.65 "
                                      f"of {len(rd.values)}"))
            n_fig += 1
    return md


def _counts(c):
    return "; ".join(f"{k}: {v['above_0.85']}/{v['above_0.65']}/{v['read']} (mean {v['mean']:.2f})"
                     for k, v in c.items())


def _ranking_section(rows):
    main = [r for r in rows if r["group"] != "distributed x localized"]
    md = ["## Fault-impact ranking against the paper", "",
          "Counts are lines above 0.85 / above 0.65 / lines read; faults are ranked by the "
          "share of their lines above 0.85, then above 0.65, then by mean coherence "
          "(`epicycle.dsp.coherence.fault_impact`).  Left: at each single fault's "
          "fault-specific lines (the lines that fault puts into its own signal); right: at "
          "the positions the paper's text names, most of which hold no line (see the line "
          "accounting).", "",
          "| case | paper: dominant | at fault-specific lines | agreement | counts | at the "
          "paper's positions | agreement | counts |", "|---|---|---|---|---|---|---|---|"]
    for r in main:
        md.append(f"| {r['case']} | {' = '.join(r['paper'] or ['-'])} | {' > '.join(r['ranking'])} "
                  f"| {r['agreement']} | {_counts(r['counts'])} | "
                  f"{' > '.join(r['ranking_paper_positions'])} | {r['agreement_paper_positions']} "
                  f"| {_counts(r['counts_paper_positions'])} |")
    n1 = sum(r["agreement"] == "agrees" for r in main)
    n2 = sum(r["agreement_paper_positions"] == "agrees" for r in main)
    wins = {}
    for r in main:
        if r["ranking"]:
            wins[r["ranking"][0]] = wins.get(r["ranking"][0], 0) + 1
    md += ["", f"At the fault-specific lines {n1} of {len(main)} combined cases agree with the "
               f"paper's dominant fault; at the paper's positions {n2} of {len(main)}.  Dominant "
               f"fault counts at the fault-specific lines: {wins} (paper: outer > inner > ball "
               "for both families).  Written to `ranking.json`.", ""]
    return md


def _pipeline_section(summaries):
    md = ["## Pipelines compared", "",
          "`envelope`: the Hilbert envelope of the carrier IAS; `benchmark`: the paper's "
          "pipeline with the linear-prediction filter fitted on the healthy record "
          "(Randall & Antoni's benchmark method), MED and EMD with the IMF chosen by kurtosis "
          f"and correlation.  The study reports with `{an.STUDY_PIPELINE}` "
          "(docs/lines.md gives the reason).", "",
          "| pipeline | strong lines | explained | of them primary | worst explained/strong | "
          f"singles >= {TARGET_EXPLAINED} | fault-specific read | candidates holding | "
          "agrees with paper (fault-specific / paper's positions) |",
          "|---|---|---|---|---|---|---|---|---|"]
    for name, s in summaries.items():
        md.append(f"| {name} | {s['strong']} | {s['explained']} | {s['explained_primary']} | "
                  f"{s['worst_explained']:.2f} | {s['meets_explained']} of {s['singles']} | "
                  f"{s['read']} | {s['candidates_holding']} of {s['candidates']} | "
                  f"{s['agree']} / {s['agree_paper_positions']} of {s['cases']} |")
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
        if not r["ranking"]:
            continue
        dom[i, j] = r["ranking"][0]
        c = r["counts"][r["ranking"][0]]
        score[i, j] = c["above_0.65"] / max(c["read"], 1)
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
    fig.colorbar(im, label="fraction of its fault-specific lines with coherence > 0.65")
    fig.savefig(figs / "fig17_coupling_matrix.png", dpi=120)
    plt.close(fig)
    counts = {}
    for v in dom.ravel():
        if v:
            counts[v] = counts.get(v, 0) + 1
    return ["## Fig. 17: the 49 distributed x localized combinations", "",
            _img("fig17_coupling_matrix.png", "Dominant single fault (d- distributed, l- "
                                              "localized) of each combination, read at the "
                                              "fault-specific lines"),
            f"Dominant fault counts: {counts}.", ""]
