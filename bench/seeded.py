"""The benches' common subject: the constant-mesh variant with every fault kind on
planet 1 (70 states; constant mesh because the LLVM peer cannot index a runtime table)
at the seeded parameter values and state of the test suite (tests/test_codegen.py)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def seeded_all_faults():
    """``(m, system, v, p, y)``: the compiled variant, its system, the parameter values,
    the packed parameters and the state, from ``default_rng(7)``."""
    from epicycle.codegen.variants import ALL_FAULTS, get_variant
    from epicycle.model import ModelOptions, build
    sys.path.insert(0, str(ROOT / "tests"))
    from test_codegen import random_state, random_values  # seeded helpers of the test suite

    rng = np.random.default_rng(7)
    opts = ModelOptions(faults=ALL_FAULTS, mesh="constant")
    m = get_variant(opts)
    system = build(opts)
    v, _ = random_values(system, rng)
    p = m.pack(v, [])
    y = random_state(system, rng)
    return m, system, v, p, y


def kernel_source(m):
    """``(folder, module)`` of a compiled variant's generated kernel source."""
    path = Path(m.module.path)
    return path.parent, path.name[: -len("_kernel.so")]
