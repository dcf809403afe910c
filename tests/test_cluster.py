"""The study and a sweep on a real Dask cluster: a separately started scheduler, two
workers that cannot see the client's folders, results travelling back to the client.

The test starts ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1.
Each worker runs in its own mount namespace (``unshare -m``) with a tmpfs mounted over
the client's output folder and over the project's ``generated/`` folder, so it cannot
write a result where the client would see it, nor load the client's compiled code: it
uses its own generated folder (``EPICYCLE_GENERATED_DIR``, empty: the client ships the
compiled variant, ``study.runner.ShipVariants``) and its own temporary folder.  A worker is killed mid-study;
the scheduler reschedules its task.  The test stops exactly the processes it started.
Skipped where ``unshare`` cannot create a mount namespace (not root).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import ROOT

DASK = Path(sys.executable).with_name("dask")


def _can_unshare() -> bool:
    if shutil.which("unshare") is None or not DASK.exists():
        return False
    proc = subprocess.run(["unshare", "-m", "--propagation", "private", "true"],
                          capture_output=True)
    return proc.returncode == 0


pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not _can_unshare(), reason="needs unshare -m (root) and dask")]


def _start(cmd, log, **kw):
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                            **kw)


def _stop(procs):
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def test_study_on_a_separate_scheduler_with_isolated_workers(tmp_path):
    from epicycle.study import runner
    from epicycle.study.scenarios import build_scenarios

    scen = [x for x in build_scenarios(duration=0.2, run_in=0.05)
            if x[0]["id"] in ("healthy", "loc-outer", "loc-inner", "loc-ball", "lcomb-io")]
    client_root = tmp_path / "client"
    out = client_root / "results"
    out.mkdir(parents=True)
    modules = runner.prebuild(scen)          # the client's compiled code
    sched_file = tmp_path / "scheduler.json"
    log = (tmp_path / "cluster.log").open("w")
    procs = []
    try:
        procs.append(_start([str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0",
                             "--no-dashboard", "--scheduler-file", str(sched_file)], log))
        for _ in range(300):
            if sched_file.exists() and sched_file.stat().st_size:
                break
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        workers = []
        for i in range(2):
            home = tmp_path / f"worker{i}"
            gen, tmp = home / "generated", home / "tmp"
            tmp.mkdir(parents=True)
            hide = f"mount -t tmpfs none {client_root} && mount -t tmpfs none {ROOT / 'generated'}"
            cmd = ["unshare", "-m", "--propagation", "private", "sh", "-c",
                   f"{hide} && exec {DASK} worker --nworkers 1 --nthreads 1 --no-dashboard "
                   f"--local-directory {home / 'dask'} --scheduler-file {sched_file}"]
            env = dict(os.environ, EPICYCLE_GENERATED_DIR=str(gen), TMPDIR=str(tmp),
                       OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
            procs.append(_start(cmd, log, cwd=home, env=env))
            workers.append(home)
        from distributed import Client
        with Client(address, timeout=60) as c:
            c.wait_for_workers(2, timeout=120)
            # the workers really cannot see the client's folders
            seen = c.run(lambda p: os.listdir(p), str(client_root))
            assert all(v == [] for v in seen.values()), seen
        killed = []

        def kill_one(rec, client):
            if killed:
                return
            busy = [w for w, tasks in client.processing().items() if tasks]
            if busy:
                pid = client.run(os.getpid, workers=busy[:1])
                for p in pid.values():
                    os.kill(p, signal.SIGKILL)
                    killed.append(p)

        manifest = runner.run_study(scen, out, scheduler=address, progress=False,
                                    on_result=kill_one)
        assert all(v["status"] == "complete" for v in manifest.values()), manifest
        assert sorted(p.name for p in out.iterdir()) == sorted(
            [f"{d['id']}.h5" for d, _ in scen] + ["manifest.json"])
        for d, sc in scen:
            assert runner.result_is_valid(out / f"{d['id']}.h5", sc.content_hash)
            assert manifest[d["id"]]["sha256"]
        # nothing left on the workers' side: no result file; a temporary folder only where
        # a task was killed mid-run (a SIGKILLed process cannot clean up; it is the
        # worker's own disk)
        left = [d for home in workers for d in (home / "tmp").glob("epicycle-*")]
        for home in workers:
            assert not list(home.rglob("*.h5")), list(home.rglob("*.h5"))
        assert killed, "no worker was busy to be killed"
        assert len(left) <= len(killed), left
        # a small sweep through the same scheduler: its results land in the client's folder
        import csv

        from epicycle.cli import main
        (tmp_path / "base.toml").write_text(
            'base = "default"\n[simulation]\nduration = 0.85\nrun_in = 0.05\n[[faults]]\n'
            'kind = "outer_spall"\ndepth = 1.0e-5\nwidth = 0.05\n')
        (tmp_path / "sweep.toml").write_text(
            '[sweep]\nbase = "base.toml"\nmode = "zip"\n[axes]\n'
            '"operating.outer_race_speed" = [50.0, 80.0]\n"faults[0].depth" = [5e-6, 1e-5]\n')
        sweep_out = client_root / "sweep"
        assert main(["sweep", str(tmp_path / "sweep.toml"), "--scheduler", address, "-o",
                     str(sweep_out), "--quiet"]) == 0
        rows = list(csv.DictReader((sweep_out / "sweep.csv").open()))
        assert [r["status"] for r in rows] == ["complete", "complete"]
        man = runner.read_manifest(sweep_out / "results" / "manifest.json")
        for r in rows:
            assert runner.result_is_valid(sweep_out / "results" / f"{r['id']}.h5",
                                          man[r["id"]]["hash"])
        # the workers got the client's compiled variant (shipped), and built nothing
        for home in workers:
            for mod in modules:
                assert (home / "generated" / mod / "meta.json").exists()
            assert not list((home / "generated").glob(".tmp-*"))
    finally:
        _stop(procs)
        log.close()
    assert all(p.poll() is not None for p in procs)
