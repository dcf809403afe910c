"""Measurements behind statements in docs/model.md and docs/lines.md.

``python -m epicycle.study.experiments regulation [-o DIR]``
    The motor's PI speed loop (``[operating] speed_loop_bandwidth``, 5 Hz by default)
    shapes the carrier IAS below ~10 Hz, where ``f_cg^c`` (6.89 Hz) and ``f_o^c`` (11.14
    Hz) lie: the raw IAS and the envelope at those lines, for loop bandwidths of 2, 5 and
    20 Hz, on the faults that put lines there.

``python -m epicycle.study.experiments omega [-o DIR]``
    The frame speed: ``Omega`` = the carrier's own speed (the paper's, the default) or a
    constant nominal speed (Lin & Parker).  The study's 24 scenarios are run both ways
    and compared on the study's own measures: the level of every single fault's
    fault-specific lines, the line accounting and the coupling orders.

``python -m epicycle.study.experiments diagnosis [-o DIR] [--speed W --load T]``
    The loop closed with the simulator (docs/results.md): every case of
    :func:`epicycle.study.scenarios.describe_loop` (healthy twice, single and combined
    spalls, single waviness of every order) simulated at an operating point other than
    the default, recorded as the carrier IAS and by a fixed sensor with white noise at
    0 dB SNR, and diagnosed by ``epicycle diagnose --gearbox`` against the healthy
    record: what is marked present, per case and channel.

``python -m epicycle.study.experiments shifts [-o DIR] [--results DIR]``
    The negative control of the coupling measures over every offset of +/- 1-5 Hz in
    0.1 Hz steps (the study's report reads 12 of them): the study's records (simulated
    into ``DIR/shifts-results`` unless ``--results`` names a study's ``results/``), every
    combined case, every single fault's positions shifted, both measures; how many
    readings are significant, and which.

``python -m epicycle.study.experiments cracks [-o DIR]``
    Tooth cracks of the sun, a planet and the ring with the square-wave mesh and a 30 %
    constant loss, with the potential-energy mesh and the same loss, and with the
    potential-energy mesh and a root crack of depth ratio 0.8 (docs/results.md): the
    crack family's share of the IAS difference and what ``diagnose --gearbox`` marks.

``python -m epicycle.study.experiments severity [-o DIR] [--duration S] [--seeds N]``
    The severity estimate (``epicycle diagnose --severity``, :mod:`epicycle.severity`)
    on records whose size is known: every single kind of the study at a size between the
    calibration's grid values, on the carrier IAS and the fixed sensor at 0 and +10 dB
    SNR, 10 noise realisations each, against the healthy twin.  Two readings: the
    diagnosis's own with ``--matched`` (the present entry of the true kind: its estimate
    and whether its 95 % interval holds the truth; a fault the model-matched stage found
    sized by its template scale) and the estimator given the true family (read at the
    family's catalogue lines whether or not the diagnosis names it), with the same
    computation on the healthy twin (the size must come out 0) and on records that break
    an assumption (another spall width, another load).

``python -m epicycle.study.experiments detectability --results SWEEP_DIR [-o DIR]``
    What any detector could do on a detection sweep's records (``epicycle sweep`` with a
    ``[detection]`` section; ``SWEEP_DIR`` its output folder): for each point and channel
    the fault's whole effect ``d = x - h`` (the noise-free record less its healthy twin)
    against white noise of the sweep's SNRs, as the deflection ``D^2 = sum(d^2) /
    sigma^2`` of the clairvoyant detector (the one that knows ``d`` exactly and reads the
    record less a reference with noise of its own: ``D^2 / 2``), and its probability of
    detection at a false-alarm probability of 0.05, ``Q(z_0.05 - sqrt(D^2 / 2))``.  No
    detector that does not know the waveform does better: where the bound is below 0.9
    the issue's target cannot be met on that record.  Beside it the sweep's measured
    ``pd`` (its ``detection.csv``).

Each writes ``DIR/<name>.md`` (a Markdown table) and ``DIR/<name>.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from epicycle.dsp.envelope import amplitude_spectrum
from epicycle.dsp.peaks import harmonic_share

from . import analysis as an
from .runner import run_study
from .scenarios import LOOP_OPERATING, build_loop, build_scenarios, describe, study_model


def _at(f, a, hz):
    j = int(round(hz / (f[1] - f[0])))
    return float(np.max(a[max(j - 1, 0):j + 2]))


def regulation(out: Path, bandwidths=(2.0, 5.0, 20.0), workers: int = 2) -> dict:
    """Line levels against the speed-loop bandwidth (see the module docstring)."""
    ids = ("healthy", "loc-outer", "loc-ball", "dist-ball-o20")
    base = {d["id"]: sc for d, sc in build_scenarios() if d["id"] in ids}
    scen = []
    for bw in bandwidths:
        for sid in ids:
            sc = base[sid].with_overrides(operating={"speed_loop_bandwidth": bw})
            scen.append(({"id": f"{sid}-bw{bw:g}", "group": "regulation"}, sc))
    res_dir = out / "regulation"
    run_study(scen, res_dir, workers=workers, progress=False)
    rows = {}
    for d, _ in scen:
        r = an.read_result(res_dir / f"{d['id']}.h5")
        fr = r["frequencies"]
        f, a, _ = amplitude_spectrum(r["x"], fs=r["fs"], window="blackmanharris")
        env = an.benchmark(r["x"], fs=r["fs"], **an.PIPELINES["envelope"]).envelope
        fe, ae, _ = amplitude_spectrum(env, fs=r["fs"], window="blackmanharris")
        lines = {"f_cg_c": fr["f_cg_c"], "2 f_cg_c": 2 * fr["f_cg_c"], "f_o_c": fr["f_o_c"],
                 "2 f_o_c": 2 * fr["f_o_c"], "BPFO_c": fr["bpfo_c"], "BPFI_c": fr["bpfi_c"]}
        rows[d["id"]] = {"raw": {k: _at(f, a, v) for k, v in lines.items()},
                         "envelope": {k: _at(fe, ae, v) for k, v in lines.items()},
                         "raw_rms_below_20hz": float(np.sqrt(np.sum(a[(f > 0.5) & (f < 20)] ** 2)
                                                             / 2))}
    md = ["# The speed loop and the IAS below 10 Hz", "",
          "`python -m epicycle.study.experiments regulation`: carrier IAS (raw, rad/s) and its "
          "envelope at the lines below 25 Hz, Blackman-Harris amplitude spectra of the study's "
          "2 s records, for speed-loop bandwidths of "
          + ", ".join(f"{b:g}" for b in bandwidths) + " Hz (default 5 Hz).", "",
          "| scenario | bandwidth (Hz) | raw f_cg^c | raw f_o^c | raw 2 f_o^c | raw BPFO^c | "
          "envelope f_cg^c | envelope f_o^c | envelope BPFO^c |", "|---|---|---|---|---|---|---|---|---|"]
    for sid in ids:
        for bw in bandwidths:
            r = rows[f"{sid}-bw{bw:g}"]
            md.append(f"| {sid} | {bw:g} | {r['raw']['f_cg_c']:.2e} | {r['raw']['f_o_c']:.2e} | "
                      f"{r['raw']['2 f_o_c']:.2e} | {r['raw']['BPFO_c']:.2e} | "
                      f"{r['envelope']['f_cg_c']:.2e} | {r['envelope']['f_o_c']:.2e} | "
                      f"{r['envelope']['BPFO_c']:.2e} |")
    md.append("")
    md += _ratios(rows, ids, bandwidths)
    _write(out, "regulation", md, rows)
    return rows


def _ratios(rows, ids, bandwidths):
    lo, mid, hi = bandwidths[0], bandwidths[len(bandwidths) // 2], bandwidths[-1]
    out = ["Change of each line between the slowest and the fastest loop, dB "
           f"({lo:g} Hz against {hi:g} Hz; {mid:g} Hz is the default):", ""]
    for sid in ids:
        a, b = rows[f"{sid}-bw{lo:g}"], rows[f"{sid}-bw{hi:g}"]
        parts = []
        for kind in ("raw", "envelope"):
            for k in ("f_cg_c", "f_o_c", "BPFO_c"):
                if a[kind][k] > 0 and b[kind][k] > 0:
                    parts.append(f"{kind} {k} {20 * np.log10(a[kind][k] / b[kind][k]):+.1f}")
        out.append(f"- {sid}: " + ", ".join(parts))
    out.append("")
    return out


def omega(out: Path, workers: int = 2) -> dict:
    """The study with ``Omega`` = state and = nominal, compared (module docstring)."""
    descs = describe()
    res = {}
    for mode in ("state", "nominal"):
        scen = [(d, sc.with_overrides(model={"omega": mode})) for d, sc in build_scenarios()]
        res_dir = out / f"omega-{mode}"
        t0 = time.perf_counter()
        run_study(scen, res_dir, workers=workers, progress=False)
        res[mode] = {"dir": res_dir, "wall_s": time.perf_counter() - t0,
                     "sa": an.analyse_all({d["id"]: res_dir / f"{d['id']}.h5" for d in descs})}
    from .coupling import VERDICT_MEASURE, study_couplings
    from .report import line_sets
    acc = {m: line_sets(descs, res[m]["sa"]) for m in res}
    fs = res["state"]["sa"]["healthy"].fs
    rk = {m: study_couplings(descs, res[m]["sa"], {d["id"]: res[m]["dir"] / f"{d['id']}.h5"
                                                   for d in descs},
                             envelope=lambda x: an.envelope(x, fs), controls=False)[0]
          for m in res}
    rows = {}
    for d in descs:
        if d["group"] not in ("distributed", "localized"):
            continue
        sid = d["id"]
        s, n = res["state"]["sa"][sid], res["nominal"]["sa"][sid]
        pos = acc["state"][1][sid] or [x for x in s.strongest_hz[:3]]
        diff = 20 * np.log10(np.maximum(n.spectrum.at(pos), 1e-300)
                             / np.maximum(s.spectrum.at(pos), 1e-300))
        xs = an.read_result(res["state"]["dir"] / f"{sid}.h5")["x"]
        xn = an.read_result(res["nominal"]["dir"] / f"{sid}.h5")["x"]
        rows[sid] = {"lines_read": len(pos), "median_db": float(np.median(diff)),
                     "max_abs_db": float(np.max(np.abs(diff))),
                     "ias_rms_ratio": float(np.std(xn) / np.std(xs)),
                     "explained": [acc[m][0][sid]["explained"] for m in ("state", "nominal")],
                     "strong": [acc[m][0][sid]["strong"] for m in ("state", "nominal")]}
    ranks = {r["case"]: {"state": r["measures"][VERDICT_MEASURE]["order"],
                         "nominal": q["measures"][VERDICT_MEASURE]["order"],
                         "verdict_state": r["verdict"], "verdict_nominal": q["verdict"]}
             for r, q in zip(rk["state"], rk["nominal"])}
    md = ["# Omega = carrier speed (state) against Omega = nominal", "",
          "`python -m epicycle.study.experiments omega`: the study's 24 scenarios run with the "
          "frame speed equal to the carrier's own speed (the paper's model, the default) and "
          "with a constant nominal speed; per single fault, the level change (nominal against "
          "state) of its envelope spectrum at its fault-specific lines, the ratio of the raw "
          "IAS fluctuation, and the line accounting of both.", "",
          "| scenario | lines | median change (dB) | largest change (dB) | IAS rms ratio | "
          "strong (state / nominal) | explained (state / nominal) |",
          "|---|---|---|---|---|---|---|"]
    for sid, r in rows.items():
        md.append(f"| {sid} | {r['lines_read']} | {r['median_db']:+.2f} | {r['max_abs_db']:.2f} | "
                  f"{r['ias_rms_ratio']:.4f} | {r['strong'][0]} / {r['strong'][1]} | "
                  f"{r['explained'][0]} / {r['explained'][1]} |")
    md += ["", f"| case | {VERDICT_MEASURE} order (state) | (nominal) | verdict (state) | "
           "(nominal) |", "|---|---|---|---|---|"]
    for case, r in ranks.items():
        md.append(f"| {case} | {' > '.join(r['state'])} | {' > '.join(r['nominal'])} | "
                  f"{r['verdict_state']} | {r['verdict_nominal']} |")
    same = sum(r["state"] == r["nominal"] for r in ranks.values())
    md += ["", f"Rankings unchanged in {same} of {len(ranks)} combined cases.", ""]
    data = {"singles": rows, "rankings": ranks}
    _write(out, "omega", md, data)
    return data


LOOP_CHANNELS = (("carrier_speed", "carrier"), ("sensor_top", "fixed"))
"""The loop's two measurements: the carrier IAS (carrier frame) and the fixed sensor."""


def diagnosis(out: Path, workers: int = 2, operating: dict | None = None,
              record: dict | None = None) -> dict:
    """The diagnosis loop (module docstring): ``{case: {channel: outcome}}``."""
    from epicycle.diagnose import diagnose
    op = {**LOOP_OPERATING, **(operating or {})}
    scen = build_loop(operating=op, record=record)
    res_dir = out / "diagnosis"
    t0 = time.perf_counter()
    run_study(scen, res_dir, workers=workers, progress=True)
    t_sim = time.perf_counter() - t0
    gearbox = res_dir / "gearbox.toml"
    gearbox.write_text(next(sc for d, sc in scen if d["id"] == "healthy").to_toml())
    rows = {}
    for d, _sc in scen:
        if d["id"] == "healthy":
            continue
        rows[d["id"]] = {"truth": d["truth"], "group": d["group"]}
        for channel, frame in LOOP_CHANNELS:
            r = diagnose(res_dir / f"{d['id']}.h5", channel=channel, gearbox=gearbox,
                         frame=frame, reference=res_dir / "healthy.h5")
            named = [{"fault": x["fault"], "kind": x["kind"], "order": x.get("order")}
                     for x in r["ranking"] if x["present"]]
            kinds = {f["kind"] for f in d["faults"]}
            rows[d["id"]][channel] = {
                "present": r["present"], "first": r["ranking"][0]["family"],
                "correct": set(r["present"]) == set(d["truth"]),
                "named": named,
                # the location, the kind and (waviness) the order all right
                "kind_correct": set(r["present"]) == set(d["truth"])
                and {n["kind"] for n in named} <= kinds | {None}
                and all(n["order"] in (None, d.get("order")) for n in named),
                "missed": {x["fault"]: x["reason"] for x in r["ranking"]
                           if x["fault"] in d["truth"] and not x["present"]
                           and x["fault"] not in r["present"]}}
    rec = scen[0][1].data["simulation"]
    md = ["# The diagnosis loop", "",
          "`python -m epicycle.study.experiments diagnosis`: each case simulated at "
          f"{op['outer_race_speed']:g} rad/s (outer race against the carrier) and "
          f"{op['load_torque']:g} N m, {rec['duration']:g} s at {rec['fs']:g} Hz, white noise "
          f"at {rec['noise_snr_db']:g} dB SNR, diagnosed with `epicycle diagnose --gearbox` "
          "against the healthy record (`healthy-b` is a second healthy record, another noise "
          f"seed). Simulation {t_sim:.0f} s (0 when the results were already there).", "",
          "| case | truth | carrier IAS: present | first | fixed sensor: present | first |",
          "|---|---|---|---|---|---|"]

    def cell(o):
        txt = ", ".join(f"{n['fault']} ({n['kind']}" + (f", N = {n['order']})" if n["order"]
                                                         else ")") for n in o["named"]) \
            or "nothing"
        return txt if o["kind_correct"] else f"**{txt}**"

    for sid, r in rows.items():
        md.append(f"| {sid} | {', '.join(r['truth']) or 'none'} | {cell(r['carrier_speed'])} | "
                  f"{r['carrier_speed']['first']} | {cell(r['sensor_top'])} | "
                  f"{r['sensor_top']['first']} |")
    spalls = [r for r in rows.values() if r["group"] != "distributed"]
    dist = [r for r in rows.values() if r["group"] == "distributed"]
    for channel, _ in LOOP_CHANNELS:
        ok = sum(r[channel]["kind_correct"] for r in spalls)
        md.append("")
        md.append(f"{channel}: {ok} of {len(spalls)} healthy and spall cases exactly right "
                  "(bold: not exactly the truth: location, kind and order).")
        loc = sum(r[channel]["correct"] for r in dist)
        full = sum(r[channel]["kind_correct"] for r in dist)
        md.append(f"{channel}: distributed faults: location alone right in {loc} of {len(dist)}, "
                  f"location, kind and order right in {full} of {len(dist)}.")
    md.append("")
    md.append("Missed faults and why:")
    md.append("")
    for sid, r in rows.items():
        for channel, _ in LOOP_CHANNELS:
            for fault, why in r[channel]["missed"].items():
                md.append(f"- {sid}, {channel}: {fault}: {why}")
    md.append("")
    _write(out, "diagnosis", md, rows)
    return rows


def shifts(out: Path, workers: int = 2, results: Path | None = None) -> dict:
    """The coupling measures at positions shifted by every offset of +/- 1-5 Hz."""
    from .coupling import COMBINED, case_coupling, evidence_positions, family_name
    from .scenarios import singles_of
    descs = [d for d in describe() if d["group"] in ("healthy", "distributed", "localized")
             or d["group"] in COMBINED]
    if results is None:
        results = out / "shifts-results"
        run_study([x for x in build_scenarios() if x[0]["id"] in {d["id"] for d in descs}],
                  results, workers=workers, progress=False)
    sa = an.analyse_all({d["id"]: Path(results) / f"{d['id']}.h5" for d in descs
                         if (Path(results) / f"{d['id']}.h5").exists()})
    offsets = [round(s * d, 1) for d in np.arange(1.0, 5.0001, 0.1) for s in (1, -1)]
    rows, sig = {}, {}
    for d in descs:
        if d["group"] not in COMBINED or d["id"] not in sa:
            continue
        names = singles_of(d)
        pos = {n: evidence_positions(sa[s].catalogue, family_name(sa[s].faults, sa[s].n_balls))
               for n, s in names.items()}
        env = {n: sa[s].envelope for n, s in names.items()}
        rows[d["id"]] = {}
        for off in offsets:
            res = case_coupling(sa[d["id"]].envelope, env, sa["healthy"].envelope,
                                {n: p + off for n, p in pos.items()}, sa["healthy"].fs)
            rows[d["id"]][off] = {m: round(r.p_value, 5) for m, r in res.measures.items()}
            for m, r in res.measures.items():
                if r.significant:
                    sig.setdefault(m, []).append(f"{d['id']} {off:+.1f} Hz")
    n = sum(len(v) for v in rows.values())
    md = ["# The coupling measures at shifted positions", "",
          f"`python -m epicycle.study.experiments shifts`: {len(rows)} combined cases x "
          f"{len(offsets)} offsets (+/- 1-5 Hz, 0.1 Hz steps) = {n} readings per measure, "
          "noise-free whole records.", "", "| measure | significant readings | which |",
          "|---|---|---|"]
    for m in ("retention", "coherence"):
        md.append(f"| {m} | {len(sig.get(m, []))} of {n} | {', '.join(sig.get(m, [])) or '-'} |")
    md.append("")
    data = {"offsets_hz": offsets, "p_values": rows, "significant": sig}
    _write(out, "shifts", md, data)
    return data


CRACK_FORMS = {
    "square-wave, loss 0.3": ("square-wave", {"stiffness_loss": 0.3}),
    "geometry, loss 0.3": ("geometry", {"stiffness_loss": 0.3}),
    "geometry, depth 0.8": ("geometry", {"depth_ratio": 0.8}),
}
"""The tooth-crack forms compared by ``cracks``: the mesh model and the crack's keys."""


def cracks(out: Path, workers: int = 2, record: dict | None = None,
           snrs=(20.0, 0.0)) -> dict:
    """Each tooth crack (sun, planet, ring) in each form of :data:`CRACK_FORMS` at the
    loop's operating point (:data:`~epicycle.study.scenarios.LOOP_OPERATING`), against the
    healthy record of the same mesh model.  Noise-free records give the signature: the
    share of the carrier-IAS difference's power on the cracked gear's family (its
    tooth-meeting harmonics, one bin) and the difference's rms; records with white noise
    at each SNR of ``snrs`` give what ``epicycle diagnose --gearbox`` marks on the carrier
    IAS and the fixed sensor with that reference."""
    import zlib

    from epicycle.diagnose import diagnose
    from epicycle.kinematics import gear_fault_frequencies
    from epicycle.simulation import run
    from epicycle.simulation import scenario as scn

    from .scenarios import LOOP_RECORD, LOOP_SENSOR
    rec = {**LOOP_RECORD, "duration": 8.0, **(record or {})}
    cases = []
    for mode in ("square-wave", "geometry"):
        cases.append(({"id": f"healthy-{mode}", "mode": mode, "group": "healthy"}, []))
    for gear in ("sun", "planet", "ring"):
        for form, (mode, keys) in CRACK_FORMS.items():
            cid = f"{gear}-{form.replace(', ', '-').replace(' ', '-')}"
            cases.append(({"id": cid, "mode": mode, "gear": gear, "form": form,
                           "group": "crack"}, [{"kind": "tooth_crack", "gear": gear, **keys}]))

    def build(snr):
        scen = []
        for d, faults in cases:
            data = {"base": "default",
                    "scenario": {"name": d["id"].replace("-", "_").replace(".", "")},
                    "model": study_model(),
                    "mesh": {"stiffness": d["mode"]}, "operating": dict(LOOP_OPERATING),
                    "simulation": {"run_in": 0.3, **rec, "noise_snr_db": snr,
                                   "seed": (11 + zlib.crc32(d["id"].encode())) % 2 ** 32},
                    "sensors": [dict(LOOP_SENSOR)], "faults": faults}
            scen.append((d, scn.from_dict(data, f"cracks:{d['id']}")))
        return scen

    t0 = time.perf_counter()
    sets = {"clean": build(200.0), **{f"{snr:g} dB": build(snr) for snr in snrs}}
    for name, scen in sets.items():
        run_study(scen, out / "cracks" / name.replace(" ", ""), workers=workers, progress=True)
    t_sim = time.perf_counter() - t0
    rows = {}
    clean_dir = out / "cracks" / "clean"
    for d, sc in sets["clean"]:
        if "gear" not in d:
            continue
        x, fs = _signal(clean_dir / f"{d['id']}.h5", "carrier_speed")
        h, _ = _signal(clean_dir / f"healthy-{d['mode']}.h5", "carrier_speed")
        freqs = gear_fault_frequencies(run.frequencies(sc), planets=3)
        row = {"gear": d["gear"], "form": d["form"],
               "family_share": harmonic_share(x - h, fs, freqs[f"{d['gear']}_tooth_c"])[0],
               "difference_rms": float(np.std(x - h)), "healthy_rms": float(np.std(h))}
        for name, scen in sets.items():
            if name == "clean":
                continue
            res_dir = out / "cracks" / name.replace(" ", "")
            gearbox = res_dir / f"gearbox-{d['mode']}.toml"
            gearbox.write_text(next(c for e, c in scen if e["id"] == f"healthy-{d['mode']}")
                               .to_toml())
            for channel, frame in LOOP_CHANNELS:
                r = diagnose(res_dir / f"{d['id']}.h5", channel=channel, gearbox=gearbox,
                             frame=frame, reference=res_dir / f"healthy-{d['mode']}.h5")
                truth = f"{d['gear']}_tooth"
                named = [{"fault": x["fault"], "kind": x["kind"], "order": x.get("order"),
                          "alternatives": x.get("alternatives", [])}
                         for x in r["ranking"] if x["present"]]
                # right: one present entry, the crack's location or, where positions
                # cannot tell (an eccentric planet makes the planet tooth's lines), among
                # its alternatives
                row[f"{name} {channel}"] = {
                    "present": r["present"], "first": r["ranking"][0]["family"],
                    "named": named,
                    "correct": len(named) == 1 and truth in [named[0]["fault"],
                                                             *named[0]["alternatives"]],
                    "kind_correct": len(named) == 1 and truth in [
                        named[0]["fault"], *named[0]["alternatives"]]}
        rows[d["id"]] = row
    diag = [n for n in sets if n != "clean"]
    md = ["# Tooth cracks with the geometric mesh stiffness", "",
          "`python -m epicycle.study.experiments cracks`: each crack at "
          f"{LOOP_OPERATING['outer_race_speed']:g} rad/s and {LOOP_OPERATING['load_torque']:g} "
          f"N m, {rec['duration']:g} s at {rec['fs']:g} Hz.  Signature from noise-free records: "
          "the rms of the carrier-IAS difference from the healthy record of the same mesh "
          "model and its power share within one bin of the cracked gear's tooth-meeting "
          "harmonics; `diagnose --gearbox` (carrier IAS; fixed sensor) against the healthy "
          f"record at {', '.join(diag)} SNR (bold: not exactly the crack).  Simulation "
          f"{t_sim:.0f} s.", "",
          "| crack | form | IAS difference rms (rad/s) | family share | "
          + " | ".join(f"{n}: IAS / sensor" for n in diag) + " |",
          "|---|---|---|---|" + "---|" * len(diag)]

    def cell(o):
        txt = ", ".join(n["fault"] + (f" (or {', '.join(n['alternatives'])})"
                                      if n["alternatives"] else "") for n in o["named"]) \
            or "nothing"
        return txt if o["correct"] else f"**{txt}**"

    for r in rows.values():
        md.append(f"| {r['gear']} | {r['form']} | {r['difference_rms']:.3g} | "
                  f"{r['family_share']:.2f} | "
                  + " | ".join(f"{cell(r[f'{n} carrier_speed'])} / {cell(r[f'{n} sensor_top'])}"
                               for n in diag) + " |")
    md.append("")
    _write(out, "cracks", md, rows)
    return rows


SEVERITY_CASES = (
    ("inner spall 7 um", {"kind": "inner_spall", "planet": 1, "depth": 7e-6, "width": 0.05,
                          "start": 1.5 * np.pi - 0.025, "taper": 0.5}, {}),
    ("outer spall 7 um", {"kind": "outer_spall", "planet": 1, "depth": 7e-6, "width": 0.05,
                          "taper": 0.5}, {}),
    ("ball spall 7 um", {"kind": "ball_spall", "planet": 1, "depth": 7e-6, "width": 0.3,
                         "taper": 0.5, "ball": 1}, {}),
    ("inner waviness 6 um, N 14", {"kind": "inner_waviness", "planet": 1, "order": 14,
                                   "amp0": 0.0, "amp": 6e-6}, {}),
    ("outer waviness 6 um, N 14", {"kind": "outer_waviness", "planet": 1, "order": 14,
                                   "amp0": 0.0, "amp": 6e-6}, {}),
    ("ball waviness 6 um, N 14", {"kind": "ball_waviness", "planet": 1, "order": 14,
                                  "amp0": 0.0, "amp": 6e-6, "ball": 1}, {}),
    ("sun crack 0.25", {"kind": "tooth_crack", "gear": "sun", "stiffness_loss": 0.25}, {}),
    ("planet crack 0.25", {"kind": "tooth_crack", "gear": "planet", "planet": 1,
                           "stiffness_loss": 0.25}, {}),
    ("ring crack 0.25", {"kind": "tooth_crack", "gear": "ring", "stiffness_loss": 0.25}, {}),
    # assumptions broken: a wider spall than the calibration's 0.05 rad; a heavier load
    ("outer spall 7 um, 0.08 rad wide", {"kind": "outer_spall", "planet": 1, "depth": 7e-6,
                                         "width": 0.08, "taper": 0.5}, {}),
    ("outer spall 7 um, load 120 N m", {"kind": "outer_spall", "planet": 1, "depth": 7e-6,
                                        "width": 0.05, "taper": 0.5},
     {"operating": {"load_torque": 120.0}}),
)
"""``(label, fault table, other sections of the record)`` of ``severity``: sizes between
the calibration grid's values; the last two break what the calibration assumes."""


def _truth_family(families, table):
    """The diagnosis family of a fault table (its kind, location and order)."""
    from epicycle.model import features
    kind = features.get(table["kind"])
    where = kind.location if kind.target == "bearing" else f"{table['gear']}_tooth"
    for fam in families.values():
        # a kind that shares a family without orders (inner waviness: the inner race's
        # k BPFI^c for every order) is that family
        if table["kind"] in fam.kinds and where in (fam.fault, *fam.alternatives) and (
                not fam.searched or int(table["order"]) in fam.orders):
            return fam
    raise ValueError(f"no diagnosis family for {table}")


def severity(out: Path, workers: int = 2, duration: float = 8.0, snrs=(0.0, 10.0),
             seeds: int = 10, cases=SEVERITY_CASES) -> dict:
    """The severity experiment (module docstring): ``{case: {channel snr: outcome}}``."""
    import math
    import zlib

    from epicycle.diagnose import default_steps, diagnose
    from epicycle.lines import diagnosis_families, sensor_width
    from epicycle.severity import from_record
    from epicycle.simulation import scenario as scn

    from .scenarios import LOOP_SENSOR
    base = {"base": "default", "model": study_model(), "operating": dict(LOOP_OPERATING),
            "simulation": {"run_in": 0.3, "duration": float(duration), "fs": 20000.0},
            "sensors": [dict(LOOP_SENSOR)]}

    def scenario(name, faults, over):
        data = json.loads(json.dumps(base))
        for sec, vals in over.items():
            data[sec] = {**data.get(sec, {}), **vals}
        data["scenario"] = {"name": name}
        data["faults"] = faults
        return scn.from_dict(data, f"severity:{name}")

    healthy = scenario("healthy", [], {})
    scen = [({"id": "healthy", "group": "healthy"}, healthy)]
    for i, (_, table, over) in enumerate(cases):
        scen.append(({"id": f"case{i}", "group": "fault"}, scenario(f"case{i}", [table], over)))
    t0 = time.perf_counter()
    rdir = out / "severity-results"
    run_study(scen, rdir, workers=workers, progress=True)
    t_sim = time.perf_counter() - t0
    gearbox = out / "severity-gearbox.toml"
    gearbox.write_text(healthy.to_toml())
    fr = dict(healthy.frequencies)
    geo = healthy.geometry
    rows = {}
    t1 = time.perf_counter()
    for i, (label, table, _) in enumerate(cases):
        kind = table["kind"]
        key = next(k for k in ("depth", "amp", "stiffness_loss") if k in table)
        truth = table[key]
        row = {"label": label, "key": key, "truth": truth}
        for channel, frame in LOOP_CHANNELS:
            x, fs = _signal(rdir / f"case{i}.h5", channel)
            h, _ = _signal(rdir / "healthy.h5", channel)
            x, h = x - x.mean(), h - h.mean()
            fams = {f.name: f for f in diagnosis_families(
                fr, healthy.planets, geo.n_balls, frame=frame,
                sensor_width=sensor_width(healthy.data))}
            fam = _truth_family(fams, table)
            lines = [v for v in fam.lines_hz if v < 1000.0]
            if kind != fam.kinds[0] and "order" in table and not fam.searched:
                # the family has no order (inner waviness shares the inner race's
                # k BPFI^c with the spall): a waviness cannot be calibrated without one
                row[channel] = f"no order: sized as {fam.kinds[0]}"
                continue
            for snr in snrs:
                sigma = math.sqrt(float(np.mean(h ** 2)) / 10 ** (snr / 10))
                cell = {"diagnosed": [], "given": [], "healthy": []}
                for seed in range(seeds):
                    rng = np.random.default_rng([seed, zlib.crc32(label.encode()),
                                                 int(snr * 10) + 1000])
                    xs = x + rng.normal(0.0, sigma, x.size)
                    hs = h + rng.normal(0.0, sigma, h.size)
                    hr = h + rng.normal(0.0, sigma, h.size)   # the reference
                    work = out / "severity-work"
                    work.mkdir(parents=True, exist_ok=True)
                    np.save(work / "x.npy", xs)
                    np.save(work / "r.npy", hr)
                    r = diagnose(work / "x.npy", fs=fs, gearbox=gearbox, frame=frame,
                                 reference=work / "r.npy", severity=True, matched=True,
                                 calibration_channel=channel, progress=False)
                    hit = next((e for e in r["ranking"] if e["present"] and kind in
                                e.get("kinds", [e["kind"]])), None)
                    s = hit.get("severity") if hit else None
                    if s is not None and s.get("kind") != kind:
                        s = None   # sized as another kind of the family: not this size
                    cell["diagnosed"].append(None if s is None else
                                             {"estimate": s.get("estimate"),
                                              "interval": s.get("interval_95"),
                                              "interval_noise": s.get("interval_95_noise"),
                                              "order": hit.get("order"),
                                              "spectrum": hit.get("spectrum")})
                    for name, sig in (("given", xs), ("healthy", hs)):
                        e = from_record(sig, fs=fs, sc=healthy, family=fam, lines_hz=lines,
                                        steps=default_steps(True), reference=hr,
                                        channel=channel, progress=False, kind=kind)
                        cell[name].append({"estimate": e.get("estimate"),
                                           "interval": e.get("interval_95"),
                                           "interval_noise": e.get("interval_95_noise")})
                row[f"{channel} {snr:g} dB"] = cell
        rows[label] = row
    t_diag = time.perf_counter() - t1

    def covers(o, v, key="interval"):
        lo, hi = o.get(key) or (None, None)
        return lo is not None and lo <= v and (hi is None or v <= hi)

    def summary(trials, truth):
        got = [t for t in trials if t is not None and t["interval"][0] is not None]
        est = [t["estimate"] for t in got if t["estimate"] is not None]
        if not got:
            return "-"
        med = f"{np.median(est) / truth:.2f}" if est else ">top"
        # the widened interval's coverage, then the noise-only interval's
        by_template = sum(t.get("spectrum") == "matched" for t in got)
        return (f"{med} ({sum(covers(t, truth) for t in got)}/{len(got)}; "
                f"{sum(covers(t, truth, 'interval_noise') for t in got)})"
                + (f" m{by_template}" if by_template else ""))

    heads = [f"{c} {snr:g} dB" for c, _ in LOOP_CHANNELS for snr in snrs]
    md = ["# Severity against known sizes", "",
          f"`python -m epicycle.study.experiments severity --duration {duration:g}`: each "
          f"fault at {LOOP_OPERATING['outer_race_speed']:g} rad/s, "
          f"{LOOP_OPERATING['load_torque']:g} N m (the gearbox file's; the last two records "
          f"break an assumption), {duration:g} s at 20 kHz, {seeds} noise realisations per "
          "cell, against the healthy twin under other noise.  A cell: the median estimate "
          "over the truth (the trials in which one was made) and in how many of them the "
          "95 % interval holds the truth (after `;` the noise-only interval's count, "
          "`interval_95_noise`).  *diagnosed*: the present entry of the true kind "
          "(`diagnose --matched --severity`; `-`: never present; `mK`: K of the trials found "
          "by the model-matched stage, sized by their template scale); *given*: the "
          "estimator at the true "
          "family's catalogue lines below 1 kHz; *healthy*: the same on the healthy twin "
          "(the truth is 0: the share of intervals from 0).  Simulation "
          f"{t_sim:.0f} s, calibration and estimates {t_diag:.0f} s.", "",
          "| fault | reading | " + " | ".join(heads) + " |", "|---|---|" + "---|" * len(heads)]
    for r in rows.values():
        if any(h not in r for h in heads):
            md.append(f"| {r['label']} | - | " + " | ".join(
                r.get(c, "") for c, _ in LOOP_CHANNELS for _ in snrs) + " |")
            continue
        for name in ("diagnosed", "given"):
            md.append(f"| {r['label']} | {name} | "
                      + " | ".join(summary(r[h][name], r["truth"]) for h in heads) + " |")
        md.append(f"| {r['label']} | healthy | " + " | ".join(
            f"{sum(t['interval'][0] == 0.0 for t in r[h]['healthy'])}/"
            f"{len(r[h]['healthy'])}" for h in heads) + " |")
    md.append("")
    _write(out, "severity", md, rows)
    return rows


def detectability(out: Path, sweep: Path, pfa: float = 0.05) -> list:
    """The clairvoyant bound on a detection sweep's records (module docstring)."""
    import csv

    import h5py
    from scipy.stats import norm

    from epicycle.simulation import scenario as scn

    from .detection import twin
    points = sorted((sweep / "points").glob("p*.toml"))
    if not points:
        raise ValueError(f"--results {sweep}: no points/p*.toml there (a detection sweep's "
                         "output folder is needed)")
    measured = {}
    table = sweep / "detection.csv"
    if table.exists():
        with table.open() as fh:
            for r in csv.DictReader(fh):
                measured[(r["id"], r["kind"], r["channel"], float(r["snr_db"]))] = r
    snrs = sorted({k[3] for k in measured}) or [-10.0, 0.0, 10.0]
    z = norm.isf(pfa)
    rows = []
    for p in points:
        sc = scn.load(p)
        tid = f"h-{scn.from_dict(twin(sc.data), str(p)).content_hash[:10]}"
        rec, hrec = sweep / "results" / f"{p.stem}.h5", sweep / "results" / f"{tid}.h5"
        if not (rec.exists() and hrec.exists()):
            continue
        with h5py.File(rec) as fh:
            # the channels a diagnosis reads (the sweep's own, or the IAS and the sensors)
            channels = sorted(c for c in fh["signals"] if c == "carrier_speed"
                              or c.startswith("sensor_"))
        if measured:
            channels = [c for c in channels if any(k[2] == c for k in measured)]
        for ch in channels:
            x, _ = _signal(rec, ch)
            h, _ = _signal(hrec, ch)
            x, h = x - x.mean(), h - h.mean()
            d2 = float(np.sum((x - h) ** 2) / np.mean(h ** 2))   # at 0 dB
            for f in sc.data["faults"]:
                for snr in snrs:
                    dd = d2 * 10 ** (snr / 10) / 2                   # noisy reference
                    m = measured.get((p.stem, f["kind"], ch, snr), {})
                    rows.append({"id": p.stem, "fault": " ".join(
                        f"{k}={v}" for k, v in f.items() if k not in ("planet", "taper",
                                                                      "start", "amp0")),
                        "speed": sc.data["operating"]["outer_race_speed"], "channel": ch,
                        "snr_db": snr, "deflection": dd,
                        "pd_bound": float(norm.sf(z - np.sqrt(dd))),
                        "pd": float(m["pd"]) if m.get("pd") not in (None, "") else None})
    md = [f"Clairvoyant detection bound at PFA {pfa:g} (`python -m epicycle.study.experiments "
          f"detectability --results {sweep}`): deflection D^2/2 of the record less a noisy "
          "reference, the bound on PD, the sweep's measured PD.", "",
          "| fault | speed | channel | SNR dB | D^2/2 | PD bound | PD measured |",
          "|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['fault']} | {r['speed']:g} | {r['channel']} | {r['snr_db']:g} | "
                  f"{r['deflection']:.3g} | {r['pd_bound']:.3f} | "
                  f"{'' if r['pd'] is None else format(r['pd'], '.2f')} |")
    _write(out, "detectability", md, rows)
    return rows


def _signal(path, channel):
    import h5py
    with h5py.File(path) as fh:
        return np.asarray(fh[f"signals/{channel}"], dtype=float), float(fh.attrs["fs"])


def _write(out, name, md, data):
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.md").write_text("\n".join(md) + "\n")
    (out / f"{name}.json").write_text(json.dumps(data, indent=1, sort_keys=True))
    print("\n".join(md))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m epicycle.study.experiments",
                                 description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("experiment", choices=["regulation", "omega", "diagnosis", "shifts",
                                           "cracks", "severity", "detectability"])
    ap.add_argument("--duration", type=float, default=8.0,
                    help="severity: record length, s")
    ap.add_argument("--seeds", type=int, default=10,
                    help="severity: noise realisations per cell")
    ap.add_argument("--results", help="shifts: a study's results/ folder to read; "
                    "detectability: a detection sweep's output folder")
    ap.add_argument("-o", "--output", default="experiments", help="output folder")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--speed", type=float, default=LOOP_OPERATING["outer_race_speed"],
                    help="diagnosis: outer-race speed against the carrier, rad/s")
    ap.add_argument("--load", type=float, default=LOOP_OPERATING["load_torque"],
                    help="diagnosis: load torque, N m")
    args = ap.parse_args(argv)
    if args.workers < 1:
        print(f"experiments: error: --workers {args.workers} must be >= 1", file=sys.stderr)
        return 2
    out = Path(args.output)
    if args.experiment == "diagnosis":
        try:
            diagnosis(out, workers=args.workers,
                      operating={"outer_race_speed": args.speed, "load_torque": args.load})
        except ValueError as exc:   # a scenario error names the parameter and the rule
            print(f"experiments: error: {exc}", file=sys.stderr)
            return 2
        return 0
    if args.experiment == "cracks":
        cracks(out, workers=args.workers)
        return 0
    if args.experiment == "severity":
        if not 1.0 <= args.duration <= 60.0:
            print(f"experiments: error: --duration {args.duration!r} must be in [1, 60] s",
                  file=sys.stderr)
            return 2
        if not 1 <= args.seeds <= 1000:
            print(f"experiments: error: --seeds {args.seeds!r} must be in 1..1000",
                  file=sys.stderr)
            return 2
        severity(out, workers=args.workers, duration=args.duration, seeds=args.seeds)
        return 0
    if args.experiment == "detectability":
        if not args.results or not Path(args.results).is_dir():
            print(f"experiments: error: detectability needs --results SWEEP_DIR, a detection "
                  f"sweep's output folder (got {args.results!r})", file=sys.stderr)
            return 2
        try:
            detectability(out, Path(args.results))
        except ValueError as exc:
            print(f"experiments: error: {exc}", file=sys.stderr)
            return 2
        return 0
    if args.experiment == "shifts":
        shifts(out, workers=args.workers, results=Path(args.results) if args.results else None)
        return 0
    {"regulation": regulation, "omega": omega}[args.experiment](out, workers=args.workers)
    return 0


if __name__ == "__main__":
    sys.exit(main())
