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


# ---- physical validation: short simulations, envelope lines --------------------------

@pytest.fixture(scope="module")
def physics_runs(tmp_path_factory):
    from epicycle.study import runner
    wanted = {"dist-inner-o4", "dist-inner-o8", "dist-inner-o14", "dist-inner-o20", "loc-inner",
              "loc-outer", "loc-ball"}
    scen = [x for x in build_scenarios(duration=1.0, run_in=0.2) if x[0]["id"] in wanted]
    out = tmp_path_factory.mktemp("physics")
    runner.run_study(scen, out, workers=2, progress=False)
    from epicycle.study.analysis import analyse_scenario
    return {d["id"]: analyse_scenario(out / f"{d['id']}.h5", d["id"]) for d, _ in scen}


def _top(sa, fmax, n=3):
    """The n highest spectral peaks (local maxima, so one line is not counted twice)."""
    from scipy.signal import find_peaks
    f, a = sa.pipeline.frequencies, sa.pipeline.spectrum
    band = (f > 3) & (f < fmax)
    fb, ab = f[band], a[band]
    idx, _ = find_peaks(ab)
    return fb[idx[np.argsort(ab[idx])[::-1][:n]]], f[1] - f[0]


@pytest.mark.slow
@pytest.mark.parametrize("order", [4, 8, 14, 20])
def test_inner_waviness_lines_fall_at_multiples_of_nb_fcg(physics_runs, order):
    """Whatever the order, the strongest lines sit at k n_b f_cg^c (paper Fig. 5) or at the
    same spacing around the gear mesh frequency (f_mesh - k n_b f_cg^c, the modulation of
    the mesh by the ball passes)."""
    sa = physics_runs[f"dist-inner-o{order}"]
    base, mesh = sa.frequencies["bpfi_c"], sa.frequencies["f_mesh"]
    lines, df = _top(sa, 0.8 * mesh)
    family = [k * base for k in range(1, 8)] + [mesh - k * base for k in range(1, 8)]
    for peak in lines:
        assert min(abs(peak - c) for c in family) <= df, (peak, base)


@pytest.mark.slow
def test_localized_inner_fault_at_bpfi(physics_runs):
    sa = physics_runs["loc-inner"]
    lines, df = _top(sa, 1.5 * sa.frequencies["bpfi_c"], 1)
    assert abs(lines[0] - sa.frequencies["bpfi_c"]) <= df


@pytest.mark.slow
def test_localized_outer_fault_at_bpfo_with_fo_sidebands(physics_runs):
    sa = physics_runs["loc-outer"]
    fr = sa.frequencies
    df = sa.pipeline.frequencies[1]
    # BPFO^c harmonics k = 0..2 with their f_o^c sidebands (k = 0: the rotation of the
    # defect with the outer race itself, the modulation of paper Fig. 8b)
    lines = {k * fr["bpfo_c"] + l * fr["f_o_c"] for k in (0, 1, 2) for l in range(-3, 4)
             if k * fr["bpfo_c"] + l * fr["f_o_c"] > 0}
    peaks, _ = _top(sa, 2.5 * fr["bpfo_c"])
    for peak in peaks:
        assert min(abs(peak - c) for c in lines) <= df, peak


@pytest.mark.slow
def test_localized_ball_fault_at_2fb_with_cage_sidebands(physics_runs):
    sa = physics_runs["loc-ball"]
    fr = sa.frequencies
    f, a = sa.pipeline.frequencies, sa.pipeline.spectrum
    df = f[1] - f[0]
    lines = {fr["bsf2_c"] + l * fr["f_cg_c"] for l in (-2, -1, 0, 1, 2)}
    band = (f > 0.5 * fr["bsf2_c"]) & (f < 1.5 * fr["bsf2_c"])
    peak = f[band][np.argmax(a[band])]  # the strongest line around 2 f_b^c
    assert min(abs(peak - c) for c in lines) <= df, peak


def test_study_runs_the_papers_model_prebuilt_by_codegen():
    """Every study scenario uses the one variant ``python codegen/build.py`` prebuilds:
    the paper's rigid-ground model with every fault kind."""
    from epicycle.codegen.build import STANDARD_VARIANTS
    from epicycle.simulation import scenario as scn
    opts = {scn.options(sc) for _, sc in build_scenarios(full=True)}
    assert opts == {STANDARD_VARIANTS["study"]}
