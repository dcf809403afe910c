"""Running the study's scenarios as tasks on Dask distributed.

* Default: a :class:`distributed.LocalCluster` on this machine (``workers`` processes,
  one thread each); ``scheduler="tcp://host:port"`` runs the same tasks on an existing
  cluster unchanged.
* The generated code is built once, in the client, before any task starts; on a cluster
  given by ``scheduler`` it is shipped to every worker (:class:`ShipVariants`, a worker
  plugin: the compiled module and its metadata by content-hashed name, unpacked into
  the worker's own generated folder); a worker that still lacks it (another platform)
  builds it itself, and concurrent builds cannot collide (the variant folder appears by
  an atomic rename).
* Each task simulates into the worker's own temporary folder and returns the result
  file's bytes with their SHA-256; the client writes them atomically into the output
  folder (temporary file, verified: bytes, dataset checksums, scenario hash; then
  rename), so no worker writes into a client path it may not see, and appends the
  result's manifest entry to a journal (:data:`MANIFEST_LOG`; ``manifest.json`` is
  written whole at the start and the end of a run).  A result whose
  file exists, is complete, carries the scenario's content hash and whose every
  dataset matches its checksum is skipped, so an interrupted study resumes where it
  stopped; any other file there is recomputed and the manifest says why
  (``recomputed``).  The manifest is rebuilt from the files when it is missing,
  unreadable or behind them.
* A worker that dies mid-task has its task rescheduled by the scheduler (Dask's
  ``allowed-failures``), and an exception is retried (``retries``); a task is idempotent
  (same file, same content), so nothing is lost or duplicated.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from distributed.diagnostics.plugin import WorkerPlugin

from epicycle.simulation import scenario as scn

SCHEDULER_TIMEOUT = 20.0
"""Seconds a client waits for a scheduler to answer (``--scheduler``) before giving up."""

MAX_LOCAL_WORKERS = 64
"""Most worker processes of a local cluster (``--workers``): beyond the machine's cores
each one only adds memory and start-up time (a worker process holds about 150 MB)."""

WORKER_CONFIG = {"distributed.worker.profile.enabled": False}
"""Dask settings of the study's cluster: the statistical profiler samples every worker
thread's stack every 10 ms under the GIL, which the Python parts of a simulation (the
recording of every chunk) pay for (bench/bench_scheduler.py measures it)."""


def result_problem(path: Path, content_hash: str) -> str | None:
    """Why ``path`` is not a complete, undamaged result of the scenario, or None."""
    from epicycle.simulation.output import verify_result
    return verify_result(path, content_hash)


def result_is_valid(path: Path, content_hash: str) -> bool:
    """True if ``path`` is a complete result of the scenario with ``content_hash`` whose
    datasets all match their checksums."""
    return result_problem(path, content_hash) is None


def run_task(sid: str, data: dict, content_hash: str) -> dict:
    """One scenario, on a worker: simulate into the worker's own temporary folder and
    return the result file's bytes with their SHA-256 (the client writes them; no worker
    writes into a client path it may not see)."""
    import hashlib
    import shutil
    import socket
    import tempfile

    from epicycle.simulation.run import simulate

    sc = scn.from_dict(data, f"study:{sid}")
    if sc.content_hash != content_hash:
        raise RuntimeError(f"{sid}: scenario hash changed in transit")
    t0 = time.perf_counter()
    tmp = Path(tempfile.mkdtemp(prefix=f"epicycle-{sid}-"))
    try:
        path = simulate(sc, tmp / f"{sid}.h5", progress=False)
        blob = path.read_bytes()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return {"id": sid, "status": "complete", "hash": content_hash, "bytes": blob,
            "sha256": hashlib.sha256(blob).hexdigest(), "wall_s": time.perf_counter() - t0,
            "pid": os.getpid(), "host": socket.gethostname()}


def land_result(out_dir: Path, rec: dict) -> Path:
    """Write a task's result bytes into ``out_dir`` atomically and verify them: the bytes'
    SHA-256 as sent, then the result's own dataset checksums and scenario hash."""
    import hashlib
    path = out_dir / f"{rec['id']}.h5"
    if hashlib.sha256(rec["bytes"]).hexdigest() != rec["sha256"]:
        raise RuntimeError(f"{rec['id']}: result bytes changed in transit")
    tmp = out_dir / f".{path.name}.tmp-{os.getpid()}"
    try:
        tmp.write_bytes(rec["bytes"])
        problem = result_problem(tmp, rec["hash"])
        if problem is not None:
            raise RuntimeError(f"{rec['id']}: the result that arrived is {problem}")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


MANIFEST_LOG = "manifest.log"
"""The manifest's append-only journal beside ``manifest.json``: one JSON line ``{"id": ...,
"entry": {...}}`` per landed result, so landing a result costs the same at the 10 000th
as at the first (``bench/bench_landing.py``).  ``manifest.json`` is written whole when a
run starts and when it ends (the journal is then emptied); a reader applies the journal
over it (:func:`read_manifest`)."""


def read_manifest(path: Path) -> dict:
    """The manifest with its journal applied, or ``{}`` when it is missing or not readable
    (it is then rebuilt from the result files, which are checked one by one in any case).
    A journal line that cannot be read (a run killed while appending) is left out."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        data = {}
    if not (isinstance(data, dict) and all(isinstance(v, dict) for v in data.values())):
        data = {}
    try:
        lines = (path.parent / MANIFEST_LOG).read_text().splitlines()
    except OSError:
        lines = []
    for line in lines:
        try:
            rec = json.loads(line)
            data[str(rec["id"])] = dict(rec["entry"])
        except (ValueError, KeyError, TypeError):
            continue
    return data


def _write_manifest(out_dir: Path, manifest: dict) -> None:
    """``manifest.json`` whole (atomically), then the journal emptied: a crash between the
    two leaves a journal whose lines the new manifest already holds."""
    tmp = out_dir / f".manifest.json.tmp-{os.getpid()}"
    tmp.write_text(json.dumps(manifest, indent=1, sort_keys=True))
    os.replace(tmp, out_dir / "manifest.json")
    (out_dir / MANIFEST_LOG).unlink(missing_ok=True)


def _append_manifest(out_dir: Path, sid: str, entry: dict) -> None:
    """One result's manifest entry appended to the journal (a constant cost)."""
    with open(out_dir / MANIFEST_LOG, "a") as fh:
        fh.write(json.dumps({"id": sid, "entry": entry}, sort_keys=True) + "\n")


class ShipVariants(WorkerPlugin):
    """A Dask worker plugin that gives every worker the client's compiled variants.

    Holds each variant folder's compiled module and metadata (zipped bytes, by module
    name: the name carries the content hash of every source it was built from); on each
    worker, present and future, :meth:`setup` unpacks a variant into the worker's own
    generated folder (``EPICYCLE_GENERATED_DIR`` or the package's ``generated/``) by an
    atomic rename, unless it is there already or the worker's Python/platform extension
    suffix differs (then the worker builds the variant itself on first use).
    """

    name = "epicycle-variants"
    idempotent = True

    def __init__(self, modules):
        import io
        import sysconfig
        import zipfile

        from epicycle.codegen.cache import generated_dir
        self.suffix = sysconfig.get_config_var("EXT_SUFFIX")
        self.blobs = {}
        for module in modules:
            folder = generated_dir() / module
            buf = io.BytesIO()
            with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
                for f in sorted(folder.iterdir()):
                    if f.is_file() and f.suffix not in (".o",):
                        z.write(f, f.name)
            self.blobs[module] = buf.getvalue()

    def setup(self, worker=None):
        import io
        import shutil
        import sysconfig
        import zipfile

        from epicycle.codegen.cache import generated_dir
        if sysconfig.get_config_var("EXT_SUFFIX") != self.suffix:
            return
        root = generated_dir()
        root.mkdir(parents=True, exist_ok=True)
        from epicycle.codegen.cache import attach, read_meta
        for module, blob in self.blobs.items():
            if not (root / module / "meta.json").exists():
                tmp = root / f".ship-{module}-{os.getpid()}"
                shutil.rmtree(tmp, ignore_errors=True)
                with zipfile.ZipFile(io.BytesIO(blob)) as z:
                    z.extractall(tmp)
                try:
                    os.rename(tmp, root / module)   # atomic, as a build's
                except OSError:
                    shutil.rmtree(tmp, ignore_errors=True)   # another process was first
            # the client's source keys name this module here too (a worker with other
            # sources computes another key and builds its own)
            meta = read_meta(root / module)
            for key in meta.get("source_keys", []):
                attach(key, module, root / module)


def prebuild(scenarios) -> list[str]:
    """Build (or load) every variant the scenarios need, once, in this process; the
    folders to ship: the shared runtime's and each variant's."""
    from epicycle.codegen.compile import runtime_name
    from epicycle.codegen.variants import get_variant
    seen, names = set(), [runtime_name()]
    for _, sc in scenarios:
        opts = scn.options(sc)
        if opts in seen:
            continue
        seen.add(opts)
        names.append(get_variant(opts).meta["module"])
    return names


def run_study(scenarios, out_dir, *, workers: int = 2, scheduler: str | None = None,
              progress: bool = True, retries: int = 2, on_result=None) -> dict:
    """Run ``scenarios`` (``[(description, Scenario)]``); returns the manifest.

    Parameters
    ----------
    on_result : callable, optional
        Called with each task record as it completes (tests use it to kill a worker).
    """
    import dask
    from distributed import Client, LocalCluster, as_completed

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for _, sc in scenarios:  # validate everything before any work
        prepare_check(sc)
    modules = prebuild(scenarios)
    manifest_path = out_dir / "manifest.json"
    manifest = read_manifest(manifest_path)
    todo = []
    for d, sc in scenarios:   # the files decide, whatever the manifest said
        h = sc.content_hash
        entry = {"hash": h, "file": f"{d['id']}.h5", "group": d["group"]}
        problem = result_problem(out_dir / f"{d['id']}.h5", h)
        if problem is None:
            old = manifest.get(d["id"], {})
            manifest[d["id"]] = {**(old if old.get("hash") == h else {}), **entry,
                                 "status": "complete"}
        else:
            manifest[d["id"]] = {**entry, "status": "pending"}
            if problem != "missing":
                manifest[d["id"]]["recomputed"] = f"the file there was {problem}"
            todo.append((d["id"], sc))
    _write_manifest(out_dir, manifest)
    if not todo:
        return manifest
    cluster = None
    if scheduler:
        probe_scheduler(scheduler, SCHEDULER_TIMEOUT)
        client = Client(scheduler, timeout=SCHEDULER_TIMEOUT)
    else:
        # one thread per worker process, and single-threaded BLAS inside it, so that N
        # workers use N cores without oversubscription
        one = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
        with dask.config.set(WORKER_CONFIG):   # dashboard on a free port: studies may overlap
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", silence_logs=40, env=one)
        client = Client(cluster)
    bar = None
    try:
        if scheduler:   # a remote cluster may not see this machine's generated folder
            client.register_plugin(ShipVariants(modules))
        futures = {client.submit(run_task, sid, sc.data, sc.content_hash,
                                 key=f"epicycle-{sid}-{sc.content_hash[:12]}", retries=retries,
                                 pure=False): sid for sid, sc in todo}
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=len(scenarios), initial=len(scenarios) - len(todo),
                       unit="scenario", desc="study")
        for fut in as_completed(futures):
            sid = futures[fut]
            try:
                rec = fut.result()
                fut.release()   # the bytes are not kept on the cluster once landed
                land_result(out_dir, rec)
                manifest[sid].update(status="complete", wall_s=rec.get("wall_s"),
                                     sha256=rec["sha256"], worker=f"{rec['host']}:{rec['pid']}")
                rec = {k: v for k, v in rec.items() if k != "bytes"}
            except Exception as exc:  # noqa: BLE001 - a failed scenario is recorded, not fatal
                manifest[sid].update(status="failed", message=str(exc)[:2000])
                rec = {"id": sid, "status": "failed", "message": str(exc)}
            _append_manifest(out_dir, sid, manifest[sid])
            if bar is not None:
                bar.update(1)
            if on_result is not None:
                on_result(rec, client)
    finally:
        if bar is not None:
            bar.close()
        _write_manifest(out_dir, manifest)   # whole again, the journal emptied
        client.close()
        if cluster is not None:
            cluster.close()
    return manifest


def probe_scheduler(address: str, timeout: float) -> None:
    """Ask the scheduler at ``address`` who it is, within ``timeout`` seconds in all: a
    port that accepts TCP and never answers (where ``distributed.Client`` would wait for
    ever) is refused in one line naming ``--scheduler``."""
    import asyncio

    from distributed.comm import connect

    async def ask():
        comm = await connect(address, timeout=timeout)
        try:
            await comm.write({"op": "identity"})
            reply = await comm.read()
        finally:
            await comm.close()
        if not isinstance(reply, dict) or "type" not in reply:
            raise OSError(f"not a Dask scheduler (it answered {str(reply)[:80]!r})")

    try:
        asyncio.run(asyncio.wait_for(ask(), timeout))
    except (OSError, TimeoutError, asyncio.TimeoutError, ValueError, TypeError) as exc:
        raise ValueError(f"--scheduler {address}: no Dask scheduler answered within "
                         f"{timeout:g} s ({type(exc).__name__}: {' '.join(str(exc).split())[:120]}"
                         "); start one with `dask scheduler` or drop --scheduler") from None


def prepare_check(sc) -> None:
    """Validate a scenario's numbers against the model before any work."""
    from epicycle.simulation.run import prepare
    prepare(sc, build=False)
