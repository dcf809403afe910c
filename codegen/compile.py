"""Compile a written variant's C kernel, and the shared runtime that runs every kernel.

A variant is one ``gcc -shared`` of its kernel (``<module>_kernel.so``); the runtime
(``codegen/templates/runtime.pyx`` with ``rk.c``: argument checks, ``out=`` entry
points, the compiled Runge-Kutta loop) is built once per machine by Cython and gcc and
loads kernels with ``dlopen``.  No ``os.chdir`` and no ``sys.path`` changes; a failing
step raises :class:`CompileError` with the tool's own output and the file's path.
"""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

TEMPLATES = Path(__file__).resolve().parent / "templates"

CFLAGS = ["-O3", "-fPIC", "-fno-math-errno", "-std=gnu99"]
"""Compiler flags of every variant (measured: ``bench/bench_flags.py``, docs/performance.md).

* ``-O3``: results bit-identical to ``-O2``; the compiled dopri5 loop 16 % faster.
* ``-fno-math-errno`` lets gcc inline sqrt; it changes no result.
* no ``-march=native``: it enables FMA contraction, which changes results in the last
  bit (3.2e-4 relative on a 0.2 s trajectory of this sensitive model) and ties a build
  to one CPU.  The kernels' wider instruction set comes from :data:`ISA_FLAGS` instead
  (x86-64-v3 without contraction: bit-identical), the runtime stays at this baseline.
* never ``-ffast-math``: ``-ffinite-math-only`` removes the NaN/inf checks the compiled
  integrator stops on, reassociation changes the mesh deflections (sums of large
  rotations that cancel to um, see tests/test_codegen.py random_state), and linking it
  sets flush-to-zero for the whole process.
"""


ISA_FLAGS = {"x86-64-v3": ["-march=x86-64-v3", "-ffp-contract=off"]}
"""Kernel flags per instruction-set level (measured: ``bench/bench_flags.py``; the
in-process comparison in docs/performance.md).  ``x86-64-v3`` (AVX2, FMA, BMI; every
x86-64 CPU since about 2015) with ``-ffp-contract=off``: gcc may use the wider
instructions but never fuses a multiply and an add, so results stay bit-identical to
the baseline build (checked: rhs and Jacobian at 300 states, a 0.2 s trajectory) while
the rhs takes 0.85x and the Jacobian 0.90x as long (``floor`` becomes one instruction,
the VEX forms save register moves).  The level is chosen per machine (:func:`isa`) and
enters the variant's source key and code hash, and the kernel records it
(``ep_isa``): a Dask worker on a CPU without it computes another key and builds its own,
and a kernel copied onto such a CPU is refused when it is loaded, never run."""

def isa() -> str:
    """The instruction-set level kernels are built for on this machine: ``"x86-64-v3"``
    when this is an x86-64 machine whose CPU has it, else ``""`` (the compiler's
    baseline).  The CPU is asked by the runtime (``cpu_supports``, gcc's
    ``__builtin_cpu_supports``), the same test that refuses a kernel at load time, so
    the level has one definition.  ``EPICYCLE_ISA=baseline`` forces the baseline (for a
    cluster of mixed CPUs sharing one generated folder); the value is checked first."""
    import platform
    forced = os.environ.get("EPICYCLE_ISA", "")
    if forced not in ("", "baseline", "x86-64-v3"):
        raise ValueError(f"EPICYCLE_ISA = {forced!r}: must be 'baseline' or 'x86-64-v3' "
                         "(or unset: chosen from the CPU)")
    if forced == "baseline" or platform.machine().lower() not in ("x86_64", "amd64"):
        return ""
    has = runtime().cpu_supports("x86-64-v3")
    if forced == "x86-64-v3" and not has:
        raise ValueError("EPICYCLE_ISA = 'x86-64-v3': this CPU lacks it "
                         "(__builtin_cpu_supports)")
    return "x86-64-v3" if has else ""


def kernel_cflags(level: str | None = None) -> list[str]:
    """Flags of a variant's kernel: :data:`CFLAGS` and those of the ISA level."""
    level = isa() if level is None else level
    return CFLAGS + ISA_FLAGS.get(level, [])


class CompileError(RuntimeError):
    """A compile step failed; the message carries the compiler's output."""


def _run(cmd, what, path):
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise CompileError(f"{what} failed for {path} (exit {proc.returncode}):\n"
                           f"$ {' '.join(map(str, cmd))}\n{proc.stdout}{proc.stderr}")
    return proc


KERNEL_SUFFIX = "_kernel.so"


def kernel_path(folder: Path, module: str) -> Path:
    """The compiled kernel of a variant: ``<folder>/<module>_kernel.so``."""
    return Path(folder) / f"{module}{KERNEL_SUFFIX}"


def compile_variant(folder: Path, module: str, cc: str | None = None,
                    level: str | None = None) -> dict:
    """Build ``folder/<module>_kernel.so`` (the C kernel alone, run by :func:`runtime`)
    for the ISA ``level`` (default :func:`isa`, which the generated source records);
    returns the time of each step (s)."""
    folder = Path(folder)
    cc = cc or os.environ.get("CC", "gcc")
    t0 = time.perf_counter()
    target = kernel_path(folder, module)
    _run([cc, *kernel_cflags(level), "-shared", f"-I{folder}", str(folder / f"{module}.c"), "-o",
          str(target), "-lm"], cc, folder / f"{module}.c")
    return {"gcc compile + link": time.perf_counter() - t0}


RUNTIME_SOURCES = ("runtime.pyx", "rk.c", "rk.h")
_RUNTIME = None


def runtime_name() -> str:
    """``epicycle_runtime_<hash>``: the hash covers the runtime's sources, the compiler
    flags and the Python, numpy and Cython versions it is built for."""
    import hashlib

    import Cython
    import numpy
    h = hashlib.sha256()
    for name in RUNTIME_SOURCES:
        h.update((TEMPLATES / name).read_bytes())
    h.update(" ".join(CFLAGS + [numpy.__version__, Cython.__version__,
                                sysconfig.get_config_var("EXT_SUFFIX")]).encode())
    return f"epicycle_runtime_{h.hexdigest()[:12]}"


def runtime(root: Path | None = None, progress: bool = False):
    """The runtime module (built once into ``<generated>/<runtime_name()>/`` when
    missing: Cython, gcc, link, under a lock so that concurrent processes build it once,
    and renamed into place so that none sees half a folder)."""
    global _RUNTIME
    import importlib.util

    from .paths import generated_dir
    name = runtime_name()
    if _RUNTIME is not None and _RUNTIME.__name__ == name:
        return _RUNTIME
    root = Path(root or generated_dir())
    folder = root / name
    so = folder / f"{name}{sysconfig.get_config_var('EXT_SUFFIX')}"
    if not so.exists():
        import fcntl
        root.mkdir(parents=True, exist_ok=True)
        with open(root / f".lock-{name}", "a") as lock:   # one builder at a time
            fcntl.flock(lock, fcntl.LOCK_EX)
            try:
                if not so.exists():
                    _build_runtime(root, folder, name, progress)
            finally:
                fcntl.flock(lock, fcntl.LOCK_UN)
    if name in sys.modules:
        _RUNTIME = sys.modules[name]
        return _RUNTIME
    spec = importlib.util.spec_from_file_location(name, so)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    sys.modules[name] = mod
    _RUNTIME = mod
    return mod


def _build_runtime(root: Path, folder: Path, name: str, progress: bool) -> None:
    """Cython + gcc of the runtime into a temporary folder, renamed into place."""
    import shutil
    if progress:
        print("epicycle: building the runtime (once per machine, about 10 s) ...",
              file=sys.stderr, flush=True)
    tmp = root / f".tmp-{name}-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    for src in RUNTIME_SOURCES:
        text = (TEMPLATES / src).read_text()
        (tmp / (f"{name}.pyx" if src == "runtime.pyx" else src)).write_text(text)
    _build_extension(tmp, name)
    (tmp / "meta.json").write_text('{"runtime": true}\n')
    try:
        os.rename(tmp, folder)
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)   # another process finished first


def _build_extension(folder: Path, module: str, cc: str | None = None) -> dict:
    """Cython and gcc for ``folder/<module>.pyx`` with ``rk.c``: the runtime extension."""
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
    for src, flags in ((folder / "rk.c", []), (wrapper_c, ["-Wno-unused-function"])):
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
    target = folder / f"{module}{sysconfig.get_config_var('EXT_SUFFIX')}"
    _run([cc, "-shared", *map(str, objs), "-o", str(target), "-lm"], "link", target)
    return timings
