"""Compile a written variant folder into an importable extension module.

Runs ``cython`` on the wrapper and ``gcc`` on the kernel and the wrapper's C file (in
parallel), then links them.  No ``os.chdir`` and no ``sys.path`` changes; a failing
step raises :class:`CompileError` with the tool's own output and the file's path.
"""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

CFLAGS = ["-O3", "-fPIC", "-fno-math-errno", "-std=gnu99"]
"""Compiler flags of every variant (measured: ``bench/bench_flags.py``, docs/performance.md).

* ``-O3``: results bit-identical to ``-O2``; the compiled dopri5 loop 16 % faster.
* ``-fno-math-errno`` lets gcc inline sqrt; it changes no result.
* no ``-march=native``: it enables FMA contraction, which changes results in the last
  bit (5.8e-16 on the rhs, 3e-4 on a 0.2 s trajectory of this sensitive model) and ties a
  build to one CPU (a Dask worker on another machine could not load it); the Jacobian
  would be 25 % faster.
* never ``-ffast-math``: ``-ffinite-math-only`` removes the NaN/inf checks the compiled
  integrator stops on, reassociation changes the mesh deflections (sums of large
  rotations that cancel to um, see tests/test_codegen.py random_state), and linking it
  sets flush-to-zero for the whole process.
"""


class CompileError(RuntimeError):
    """A compile step failed; the message carries the compiler's output."""


def _run(cmd, what, path):
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise CompileError(f"{what} failed for {path} (exit {proc.returncode}):\n"
                           f"$ {' '.join(map(str, cmd))}\n{proc.stdout}{proc.stderr}")
    return proc


def compile_variant(folder: Path, module: str, cc: str | None = None) -> dict:
    """Build ``folder/<module><EXT_SUFFIX>``; returns the time of each step (s)."""
    folder = Path(folder)
    cc = cc or os.environ.get("CC", "gcc")
    timings = {}
    pyx = folder / f"{module}.pyx"
    wrapper_c = folder / f"{module}_wrap.c"
    t0 = time.perf_counter()
    _run([sys.executable, "-m", "cython", "-3", str(pyx), "-o", str(wrapper_c)],
         "cython", pyx)
    timings["cython"] = time.perf_counter() - t0
    include = sysconfig.get_paths()["include"]
    import numpy
    np_include = numpy.get_include()
    t0 = time.perf_counter()
    objs, procs = [], []
    sources = [(folder / f"{module}.c", []), (folder / "rk.c", []),
               (wrapper_c, ["-Wno-unused-function"])]
    for src, flags in sources:
        obj = src.with_suffix(".o")
        cmd = [cc, *CFLAGS, *flags, f"-I{include}", f"-I{np_include}", f"-I{folder}",
               "-DNPY_NO_DEPRECATED_API=NPY_1_7_API_VERSION", "-c", str(src), "-o", str(obj)]
        procs.append((subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                       text=True), cmd, src))
        objs.append(obj)
    for p, cmd, src in procs:
        out, err = p.communicate()
        if p.returncode != 0:
            raise CompileError(f"{cc} failed for {src} (exit {p.returncode}):\n"
                               f"$ {' '.join(cmd)}\n{out}{err}")
    timings["gcc compile"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    target = folder / f"{module}{sysconfig.get_config_var('EXT_SUFFIX')}"
    _run([cc, "-shared", *map(str, objs), "-o", str(target), "-lm"], "link", target)
    timings["link"] = time.perf_counter() - t0
    return timings
