"""The study: scenario generation, the Dask runner (resume, worker death), and the
physical validation of the simulated fault signatures."""

import os
import signal

import numpy as np
import pytest

from epicycle.study.scenarios import build_scenarios, describe


def test_the_papers_set_and_the_49_combinations():
    small = describe()
    assert len(small) == 24
    groups = [d["group"] for d in small]
    assert groups.count("distributed") == 12 and groups.count("localized") == 3
    assert groups.count("combined distributed") == 4 == groups.count("combined localized")
    full = describe(full=True)
    mix = [d for d in full if d["group"] == "distributed x localized"]
    assert len(mix) == 49 == (2 ** 3 - 1) ** 2
    ids = [d["id"] for d in full]
    assert len(ids) == len(set(ids))
    assert all(s in ids for d in full for s in d["singles"])


def test_ids_and_hashes_are_stable():
    a = {d["id"]: sc.content_hash for d, sc in build_scenarios()}
    b = {d["id"]: sc.content_hash for d, sc in build_scenarios()}
    assert a == b and len(set(a.values())) == len(a)
    c = {d["id"]: sc.content_hash for d, sc in build_scenarios(duration=1.0)}
    assert all(a[k] != c[k] for k in a)


@pytest.mark.slow
def test_runner_survives_a_killed_worker_and_resumes(tmp_path, monkeypatch):
    from epicycle.study import runner

    scen = [x for x in build_scenarios(duration=0.2, run_in=0.05)
            if x[0]["id"] in ("healthy", "loc-outer", "loc-inner", "dist-ball-o8")]
    killed = []

    def kill_busy_worker(rec, client):
        if killed:
            return
        busy = [w for w, tasks in client.processing().items() if tasks]
        if not busy:
            return
        pids = client.run(os.getpid, workers=busy[:1])
        for pid in pids.values():
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    manifest = runner.run_study(scen, tmp_path, workers=2, progress=False,
                                on_result=kill_busy_worker)
    assert killed, "no worker was busy to be killed"
    assert all(v["status"] == "complete" for v in manifest.values()), manifest
    files = sorted(p.name for p in tmp_path.iterdir())
    assert files == sorted([f"{d['id']}.h5" for d, _ in scen] + ["manifest.json"])
    for d, sc in scen:
        assert runner.result_is_valid(tmp_path / f"{d['id']}.h5", sc.content_hash)

    import distributed
    monkeypatch.setattr(distributed, "LocalCluster",
                        lambda *a, **k: (_ for _ in ()).throw(AssertionError("resimulated")))
    again = runner.run_study(scen, tmp_path, workers=2, progress=False)
    assert all(v["status"] == "complete" for v in again.values())
    monkeypatch.undo()

    # damage inside one file (attributes intact) and truncate the manifest: the resumed
    # study finds the damage by the checksums, recomputes that file only, says why, and
    # rebuilds the manifest from the files
    import h5py
    victim = tmp_path / "loc-outer.h5"
    with h5py.File(victim, "r+") as fh:
        fh["signals/carrier_speed"][10:20] = 0.0
    assert not runner.result_is_valid(victim, dict((d["id"], sc) for d, sc in scen)[
        "loc-outer"].content_hash)
    (tmp_path / "manifest.json").write_text('{"healthy": {"sta')
    stamps = {p.name: p.stat().st_mtime_ns for p in tmp_path.glob("*.h5")}
    third = runner.run_study(scen, tmp_path, workers=1, progress=False)
    assert all(v["status"] == "complete" for v in third.values()), third
    assert "checksum" in third["loc-outer"]["recomputed"]
    assert [k for k, v in third.items() if "recomputed" in v] == ["loc-outer"]
    changed = [p.name for p in tmp_path.glob("*.h5") if p.stat().st_mtime_ns != stamps[p.name]]
    assert changed == ["loc-outer.h5"]
    for d, sc in scen:
        assert runner.result_is_valid(tmp_path / f"{d['id']}.h5", sc.content_hash)


def test_invalid_scenario_stops_the_study_before_work(tmp_path):
    from epicycle.simulation import scenario as scn
    from epicycle.study import runner
    bad = scn.from_dict({"base": "default", "scenario": {"name": "bad"}}).data
    bad["faults"] = [{"kind": "inner_spall", "planet": 1, "depth": 1e-6, "width": 0.05}]
    sc = scn.from_dict(bad)
    sc.data["faults"][0]["depth"] = 1.0  # bypass the file check: the model check must catch it
    with pytest.raises(scn.ScenarioError, match="depth"):
        runner.run_study([({"id": "bad", "group": "x"}, sc)], tmp_path, progress=False)
    assert not (tmp_path / "bad.h5").exists()


# ---- physical validation: the study's single faults, their lines ------------------------

SINGLES = [d["id"] for d in describe() if d["group"] in ("distributed", "localized")]


@pytest.fixture(scope="module")
def single_runs(tmp_path_factory):
    """The healthy case, the 15 single faults and one combined case (lcomb-io), as the
    study runs them but recorded for 2 s (the study records 8 s; the line-accounting
    targets below were set on 2 s records)."""
    from epicycle.study import runner
    scen = [x for x in build_scenarios(duration=2.0)
            if x[0]["id"] in SINGLES + ["healthy", "lcomb-io"]]
    out = tmp_path_factory.mktemp("singles")
    runner.run_study(scen, out, workers=2, progress=False)
    from epicycle.study.analysis import analyse_all
    return out, analyse_all({d["id"]: out / f"{d['id']}.h5" for d, _ in scen})


@pytest.mark.slow
@pytest.mark.parametrize("sid", SINGLES)
def test_the_three_strongest_lines_are_catalogue_lines(single_runs, sid):
    """Every single fault's three strongest envelope lines sit within one bin of a line of
    the catalogue of its own faults (docs/lines.md)."""
    sa = single_runs[1][sid]
    top = sa.strongest_hz[:3]
    assert len(top) == 3
    for f in top:
        assert sa.catalogue.explain(f, sa.spectrum.resolution) is not None, (sid, f)


@pytest.mark.slow
def test_a_stationary_inner_defect_changes_only_the_compliance_lines(single_runs):
    """An inner-race spall (fixed in the carrier frame) raises the healthy bearing's
    k BPFI^c lines; it adds no f_o^c sideband the paper's text assigns it."""
    sa = single_runs[1]
    s, h = sa["loc-inner"], sa["healthy"]
    fr = s.frequencies
    bpfi = np.array([k * fr["bpfi_c"] for k in range(1, 6)])
    assert np.all(s.spectrum.at(bpfi) > 10 * h.spectrum.at(bpfi))     # measured: 30-1000x
    side = np.concatenate([bpfi - fr["f_o_c"], bpfi + fr["f_o_c"]])
    assert not np.any(s.spectrum.holds(side) & (s.spectrum.at(side) > 0.1 * s.spectrum.at(
        np.concatenate([bpfi, bpfi]))))


@pytest.mark.slow
def test_lines_json_is_recomputed_from_the_result_files(single_runs, tmp_path):
    """The report's lines.json equals the accounting recomputed from results/ alone, and
    the study's targets hold (explained/strong >= 0.95, holding/read >= 0.9)."""
    import json

    from epicycle.study import analysis as an
    from epicycle.study.report import write_report
    out, _ = single_runs
    descs = [d for d in describe() if d["id"] in SINGLES + ["healthy"]]
    write_report(descs, out, tmp_path / "report", compare_pipelines=False, evidence=False)
    lines = json.loads((tmp_path / "report" / "lines.json").read_text())
    assert sorted(lines) == sorted(SINGLES)
    fresh = an.analyse_all({d["id"]: out / f"{d['id']}.h5" for d in descs})
    for sid in SINGLES:
        again = an.accounting(fresh[sid], fresh["healthy"])
        assert lines[sid] == json.loads(json.dumps(again)), sid
        a = lines[sid]
        assert {"read", "holding", "strong", "explained", "unexplained_hz"} <= set(a)
        assert a["strong"] > 0 and a["explained"] >= 0.95 * a["strong"], (sid, a)
        assert a["holding"] >= 0.9 * a["read"], (sid, a)
        assert len(a["unexplained_hz"]) == a["strong"] - a["explained"]


def test_study_runs_one_variant_with_its_own_kinds():
    """Every study scenario (the paper's cases, the realisations, the diagnosis loop) runs
    on one variant: the paper's rigid-ground model with the study's kinds on planet 1,
    derived from its cases; a kind it does not use (the eccentric gear) is not compiled
    in, so a new kind does not rebuild the study."""
    from epicycle.model import features
    from epicycle.model.planetary import ModelOptions
    from epicycle.simulation import scenario as scn
    from epicycle.study.scenarios import build_loop, build_realisations, study_kinds
    cases = build_scenarios(full=True) + build_realisations() + build_loop()
    opts = {scn.options(sc) for _, sc in cases}
    kinds = study_kinds()
    assert opts == {ModelOptions(faults=features.all_sites((1,), kinds))}
    used = {f["kind"] for _, sc in cases for f in sc.data.get("faults", [])}
    assert used <= set(kinds) and "gear_eccentricity" not in kinds
    assert set(kinds) == used | {"tooth_crack"}


def test_manifest_journal_is_applied_and_a_torn_line_left_out(tmp_path):
    """The runner appends one journal line per landed result (study/runner.py
    MANIFEST_LOG); a reader applies it over manifest.json, a line torn by a kill is left
    out, and writing the manifest whole empties the journal."""
    from epicycle.study import runner
    runner._write_manifest(tmp_path, {"a": {"status": "pending"}, "b": {"status": "pending"}})
    runner._append_manifest(tmp_path, "a", {"status": "complete", "sha256": "x"})
    with open(tmp_path / runner.MANIFEST_LOG, "a") as fh:
        fh.write('{"id": "b", "entry": {"status": "compl')   # killed mid-line
    m = runner.read_manifest(tmp_path / "manifest.json")
    assert m == {"a": {"status": "complete", "sha256": "x"}, "b": {"status": "pending"}}
    runner._write_manifest(tmp_path, m)
    assert not (tmp_path / runner.MANIFEST_LOG).exists()
    assert runner.read_manifest(tmp_path / "manifest.json") == m
