"""Landing 10 000 results at the client: the cost per result stays constant.

Issue 22 item 5: the client's landing (``study.runner.land_result``: atomic write, bytes
and dataset checksums verified; then the manifest entry) was the first limit of a
10 000-point sweep, the manifest being rewritten whole after each file (O(n) per
result).  The manifest now appends one journal line per result
(``study.runner.MANIFEST_LOG``) and is written whole at the start and the end of a run.

One real result file (the default scenario, 0.05 s) is landed ``N`` times under distinct
ids through ``land_result``; side by side in one run:

1. **journal** (the runner's way): ``_append_manifest`` after each file, all ``N``;
   the time per file of the first and the last 1000;
2. **whole rewrite** (the old way): ``_write_manifest`` after each file, for 1000 files on
   an empty manifest and for 1000 files on a manifest that already holds ``N - 1000``
   entries (the end of the run; the middle is not needed to see the slope).

Run: ``.venv/bin/python bench/bench_landing.py [--results N]`` (about two minutes at the
default N = 10 000; the landed files are deleted as it goes, the disk needs only a few MB).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
WINDOW = 1000


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--results", type=int, default=10_000)
    n = ap.parse_args(argv).results
    if n < 2 * WINDOW:
        raise SystemExit(f"--results {n} must be at least {2 * WINDOW}")
    from epicycle.simulation import run
    from epicycle.simulation import scenario as scn
    from epicycle.study import runner

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        sc = scn.load(ROOT / "scenarios" / "default.toml").with_overrides(
            simulation={"duration": 0.05, "run_in": 0.02})
        blob = run.simulate(sc, tmp / "one.h5", progress=False).read_bytes()
        sha = hashlib.sha256(blob).hexdigest()

        def rec(i):
            return {"id": f"p{i:05d}", "hash": sc.content_hash, "bytes": blob, "sha256": sha}

        def entry(i):
            return {"hash": sc.content_hash, "file": f"p{i:05d}.h5", "group": "point",
                    "status": "complete", "wall_s": 2.8, "sha256": sha, "worker": "host:1234"}

        def land(out, i, manifest, way):
            path = runner.land_result(out, rec(i))
            manifest[f"p{i:05d}"] = entry(i)
            if way == "journal":
                runner._append_manifest(out, f"p{i:05d}", manifest[f"p{i:05d}"])
            else:
                runner._write_manifest(out, manifest)
            path.unlink()          # keep the disk small; the landing itself is measured

        # 1. the journal, every result
        out = tmp / "journal"
        out.mkdir()
        manifest = {}
        runner._write_manifest(out, manifest)
        times = []
        t_all = time.perf_counter()
        for i in range(n):
            t0 = time.perf_counter()
            land(out, i, manifest, "journal")
            times.append(time.perf_counter() - t0)
        t_all = time.perf_counter() - t_all
        runner._write_manifest(out, manifest)
        back = runner.read_manifest(out / "manifest.json")
        assert back == manifest and len(back) == n
        first, last = sum(times[:WINDOW]) / WINDOW, sum(times[-WINDOW:]) / WINDOW
        # 2. the whole rewrite, at the start and at the end of a run
        rew = {}
        for label, start in (("start", 0), ("end", n - WINDOW)):
            out = tmp / f"rewrite-{label}"
            out.mkdir()
            manifest = {f"p{i:05d}": entry(i) for i in range(start)}
            runner._write_manifest(out, manifest)
            t0 = time.perf_counter()
            for i in range(start, start + WINDOW):
                land(out, i, manifest, "rewrite")
            rew[label] = (time.perf_counter() - t0) / WINDOW
        size = len(json.dumps(manifest, indent=1, sort_keys=True))
    print(f"result file: {len(blob) / 1e3:.0f} kB; {n} results landed with the journal in "
          f"{t_all:.1f} s ({n / t_all:.0f} files/s)")
    print(f"journal:       {first * 1e3:.2f} ms per file over the first {WINDOW}, "
          f"{last * 1e3:.2f} ms over the last {WINDOW}: last / first = {last / first:.2f}")
    print(f"whole rewrite: {rew['start'] * 1e3:.2f} ms per file at the start, "
          f"{rew['end'] * 1e3:.2f} ms at {n - WINDOW}-{n} entries (manifest {size / 1e6:.1f} "
          f"MB): end / start = {rew['end'] / rew['start']:.1f}")
    print(f"at the end of a {n}-result run: whole rewrite / journal = {rew['end'] / last:.1f}")


if __name__ == "__main__":
    main()
