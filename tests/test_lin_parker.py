"""Lin & Parker (1999) modal structure and example frequencies.

Tolerance: the issue asks for 0.5 % against the published table, which is printed to
0.1 Hz; the eigen-solution itself is accurate to ~1e-12.
"""

import numpy as np
import pytest

from epicycle.model import build
from epicycle.model.modal import classify, linearize, modes
from epicycle.model.reference import LIN_PARKER_FREQUENCIES_N3, lin_parker, lin_parker_options


def _classified(n):
    system = build(lin_parker_options(n))
    return classify(modes(linearize(system, lin_parker(n))))


@pytest.mark.parametrize("n", [3, 4, 5])
def test_modal_structure(n):
    groups = _classified(n)
    fam = {"rotational": [], "translational": [], "planet": [], "mixed": []}
    for f, k, family in groups:
        fam[family].append((f, k))
    assert not fam["mixed"]
    assert len(fam["rotational"]) == 6 and all(k == 1 for _, k in fam["rotational"])
    assert len(fam["translational"]) == 6 and all(k == 2 for _, k in fam["translational"])
    if n == 3:
        assert not fam["planet"]
    else:
        assert len(fam["planet"]) == 3 and all(k == n - 3 for _, k in fam["planet"])
    assert sum(k for _, k, _ in groups) == 3 * (n + 3)


def test_example_frequencies_n3():
    groups = _classified(3)
    for family in ("rotational", "translational"):
        got = sorted(f for f, _, fam in groups if fam == family)
        want = LIN_PARKER_FREQUENCIES_N3[family]
        assert len(got) == len(want)
        for g, w in zip(got, want):
            if w == 0.0:
                assert g < 1e-3
            else:
                assert abs(g - w) / w < 0.005, (family, g, w)


def test_state_frame_at_zero_speed_gives_the_same_frequencies():
    """omega = 'state' (Omega = thetadot_c) linearised at rest equals the nominal frame.

    The two frames describe the same physics only for a geometrically consistent
    gearbox, r_c cos(alpha) = rb_s + rb_p = rb_r - rb_p; Lin & Parker's example is not
    (88.4 mm vs 88.85 and 87.35 mm), so the ring and carrier radii are made consistent
    here.  Tolerance: eigenvalues of two different but equivalent matrix pencils, float
    round-off only.
    """
    from dataclasses import replace
    values = lin_parker(3)
    values["rb_r"] = values["rb_s"] + 2 * values["rb_p"]
    values["r_c"] = (values["rb_s"] + values["rb_p"]) / np.cos(values["alpha_s"])
    f_nom = modes(linearize(build(lin_parker_options(3)), values)).frequencies_hz
    values.pop("Omega0")
    system = build(replace(lin_parker_options(3), omega="state"))
    f_state = modes(linearize(system, values)).frequencies_hz
    np.testing.assert_allclose(f_state, f_nom, rtol=1e-8, atol=1e-6)
