"""A new bearing kind written from docs/extending.md alone, in a module of its own outside
the tree: a ball of another size (a constant ``mask_j * delta`` term of the approach).
With no edit anywhere else it validates, builds, simulates, and appears in the line
catalogue, the diagnosis families, ``diagnose --gearbox``'s ranking and the fault-terms
page.  Run in a subprocess with
its own generated folder, so the registry and the variant cache of the other tests never
see it."""

import json
import os
import subprocess
import sys
import textwrap

import pytest

PROBE = '''
from epicycle.model.faults import BALL_KEY, BearingKind, Fault, LineSignature, check_term
from epicycle.model.features import Key, register


class OffSizeBall(Fault):
    """Ball ``j`` smaller than the others by ``delta`` (m): its contacts open by delta."""

    def __init__(self, prefix, n_balls, location="ball", tex_label=""):
        super().__init__(prefix, n_balls, tex_label)
        self.location, self.kind = "ball", "offsize_ball"
        self.delta = self.parameter("delta", "m", "diameter deficit of the odd ball", r"\\delta")
        self.mask = [self.parameter(f"mask{j}", "1", f"1 if ball {j} is the odd one")
                     for j in range(1, n_balls + 1)]

    def approach_term(self, j, phi, theta_o, theta_b):
        return self.mask[j] * self.delta

    def check_values(self, values, geometry):
        check_term(self, {"delta": values[self.delta.name]}, {"delta": self.delta}, geometry)

    @classmethod
    def line_signature(cls, location, params, n_balls, harmonics=1):
        balls = params.get("balls", (1,))
        return LineSignature("ball", len(set(balls)) == n_balls, 0, 0, "waviness",
                             size_term=True)


@register
class OffSizeBallKind(BearingKind):
    name = "offsize_ball"
    code = "ob"
    doc = "one ball smaller than the others"
    location = "ball"
    term = OffSizeBall
    keys = (Key("delta", float, "m", "diameter deficit of the odd ball", lo=0.0, hi=5e-6),
            BALL_KEY)

    def parameter_values(self, site, values, options):
        v = {"delta": 0.0 if values is None else values["delta"],
             **self.ball_masks(values, options)}
        return {f"{self.prefix(site)}_{k}": x for k, x in v.items()}
'''

DRIVER = '''
import json, sys
from pathlib import Path
sys.path.insert(0, ".")
import offsize_probe  # noqa: F401  (registers the kind)
from epicycle.lines import diagnosis_families, scenario_catalogue
from epicycle.model.document import write_variant_docs
from epicycle.simulation import run, scenario as scn
from epicycle.simulation.output import read_attrs

data = {"base": "default", "scenario": {"name": "probe", "description": "kind probe"},
        "simulation": {"duration": 0.05, "run_in": 0.02},
        "model": {"planets": 1, "housing": False},   # a small variant: one compile of ~30 states
        "faults": [{"kind": "offsize_ball", "planet": 1, "delta": 2e-6, "ball": 3}]}
out = {}
try:
    scn.from_dict({**data, "faults": [{"kind": "offsize_ball", "planet": 1, "delta": 1.0}]},
                  "bad")
except scn.ScenarioError as exc:
    out["bad"] = str(exc)
sc = scn.from_dict(data, "probe")
cat = scenario_catalogue(sc)
out["catalogue"] = sorted(cat.families)
out["described"] = cat.families["offsize_ball"].description
fr = run.frequencies(sc)
geo = scn.geometry(sc.data["bearing"])
out["families"] = sorted({k for f in diagnosis_families(fr, 3, int(geo.n_balls))
                          for k in f.kinds})
pages = write_variant_docs(scn.options(sc), Path("pages"))
out["pages"] = {p.name: p.read_text() for p in pages}
run.simulate(sc, Path("probe.h5"), progress=False)
attrs = read_attrs(Path("probe.h5"))
out["complete"] = bool(attrs["complete"])
out["options"] = json.dumps(attrs["model_options"])
import contextlib, io
import numpy as np
from epicycle.cli import main
Path("probe.toml").write_text(
    'base = "default"\\n[scenario]\\nname = "probe"\\n[model]\\nplanets = 1\\n')
np.save("record.npy", np.random.default_rng(1).normal(0, 1, 40000))
buf = io.StringIO()
with contextlib.redirect_stdout(buf):
    out["diagnose_rc"] = main(["diagnose", "record.npy", "--fs", "5000", "--gearbox",
                               "probe.toml", "--json"])
res = json.loads(buf.getvalue())
out["diagnosed_kinds"] = sorted({k for r in res["ranking"] for k in r.get("kinds", [r["kind"]])})
print(json.dumps(out))
'''


def run_probe(folder, module: str, probe: str, driver: str) -> dict:
    """Write the kind's module and its driver into ``folder`` and run the driver in a
    subprocess with its own generated folder; the JSON it prints last."""
    (folder / f"{module}.py").write_text(textwrap.dedent(probe))
    (folder / "driver.py").write_text(textwrap.dedent(driver))
    env = {**os.environ, "EPICYCLE_GENERATED_DIR": str(folder / "generated")}
    proc = subprocess.run([sys.executable, "driver.py"], cwd=folder, env=env,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_a_bearing_kind_from_the_docs_alone(tmp_path):
    res = run_probe(tmp_path, "offsize_probe", PROBE, DRIVER)
    # its keys' rules, in one line naming the key
    assert "faults[0].delta" in res["bad"] and "5e-06" in res["bad"]
    assert "offsize_ball" in res["catalogue"]
    assert res["described"].startswith("offsize_ball (one ball smaller than the others)")
    assert "offsize_ball" in res["families"]
    faults_page = "\n".join(t for n, t in res["pages"].items() if "fault" in n)
    assert "p1_offsize_ball_delta" in faults_page
    assert res["complete"] and "offsize_ball" in res["options"]
    assert res["diagnose_rc"] == 0 and "offsize_ball" in res["diagnosed_kinds"]


MESH_PROBE = '''
import sympy as sp

from epicycle.model.features import FeatureError, Key, register
from epicycle.model.gear_faults import GEAR_GENERATORS, GearKind, GearLineSignature
from epicycle.model.symbols import ParamInfo, param


class OvalTerm:
    """A two-lobed pitch curve: a transmission error ``a cos 2(th - th_f + phi - phi_m)``."""

    kind = "gear_ovality"

    def __init__(self, prefix, gear):
        self.name, self.gear, self.params = prefix, gear, {}
        self.amp = self._p(prefix + "_amp", "m", "half the difference of the diameters",
                           "nonnegative")
        self.phase = self._p(prefix + "_phase", "rad", "direction of the long axis", "any")

    def _p(self, name, unit, doc, domain):
        sym = param(name)
        self.params[name] = ParamInfo(sym, unit, doc, self.name, domain, name)
        return sym

    def deflection_error(self, mesh, frame):
        body = mesh.planet if self.gear == "planet" else mesh.central
        sign = -1 if self.gear == "planet" else 1
        return sign * self.amp * sp.cos(2 * (body.th - frame.angle + self.phase
                                             - mesh.line_of_action()))


@register
class GearOvality(GearKind):
    name = "gear_ovality"
    code = "gv"
    doc = "an oval gear: a two-lobed transmission error on the meshes it engages"
    what = "an oval {gear}"
    keys = (GearKind.gear_key("the oval gear"),
            Key("amplitude", float, "m", "half the difference of the diameters", lo=0.0,
                lo_open=True),
            Key("phase", float, "rad", "direction of the long axis", default=0.0))

    def check(self, values, ctx):
        if ctx.planet_load and ctx.mesh_stiffness:
            static = ctx.planet_load / ctx.mesh_stiffness[0]
            if values["amplitude"] > 2 * static:
                raise FeatureError("amplitude", values["amplitude"],
                                   f"must be at most twice the static mesh deflection "
                                   f"({2 * static:.3g} m)")

    def line_signature(self, values, n_balls):
        gear = values.get("gear", "sun")
        return GearLineSignature(gear, GEAR_GENERATORS[gear], family=f"{gear}_ovality",
                                 fault=f"{gear}_gear", planet_multiples=False,
                                 description="oval {gear}: lines at 2k {g}".replace(
                                     "{gear}", gear))

    def parameter_values(self, site, values, options):
        pre = self.prefix(site)
        if values is None:
            return {pre + "_amp": 0.0, pre + "_phase": 0.0}
        return {pre + "_amp": values["amplitude"], pre + "_phase": values["phase"]}

    def attach(self, site, handles, options):
        term = OvalTerm(self.prefix(site), site.part)
        for mesh in self.engaged_meshes(site, handles):
            mesh.add_fault(term)
        return [term]
'''

MESH_DRIVER = '''
import contextlib, io, json, sys
from pathlib import Path
import numpy as np
sys.path.insert(0, ".")
from epicycle.codegen.cache import variant_sources
from epicycle.codegen.variants import variant_name
from epicycle.model.planetary import ModelOptions
healthy = ModelOptions(planets=1)
key_before = variant_name(healthy)[1]
import oval_probe  # noqa: F401  (registers the kind)
from epicycle.cli import main
from epicycle.lines import diagnosis_families, scenario_catalogue
from epicycle.model.document import write_variant_docs
from epicycle.simulation import run, scenario as scn
from epicycle.simulation.output import read_attrs

fault = {"kind": "gear_ovality", "gear": "sun", "amplitude": 3e-7}
data = {"base": "default", "scenario": {"name": "oval", "description": "mesh kind probe"},
        "simulation": {"duration": 0.05, "run_in": 0.02},
        "model": {"planets": 1, "housing": False}, "faults": [fault]}
out = {"key_kept": variant_name(healthy)[1] == key_before}
carrying = ModelOptions(planets=1, faults=(("gear_ovality", 0, "sun"),))
out["probe_in_key"] = any(s.endswith("oval_probe.py") for s in variant_sources(carrying.as_dict()))
out["probe_not_in_healthy"] = not any(s.endswith("oval_probe.py")
                                      for s in variant_sources(healthy.as_dict()))
try:
    scn.from_dict({**data, "faults": [{**fault, "amplitude": 1e-3}]}, "bad")
except scn.ScenarioError as exc:
    out["bad"] = str(exc)
sc = scn.from_dict(data, "oval")
out["catalogue"] = sorted(scenario_catalogue(sc).families)
fr = run.frequencies(sc)
out["families"] = sorted({k for f in diagnosis_families(fr, 1, 8) for k in f.kinds})
pages = write_variant_docs(scn.options(sc), Path("pages"))
out["pages"] = {p.name: p.read_text() for p in pages}
from epicycle.model.document import write_docs
out["features_page"] = {p.name: p.read_text() for p in write_docs(Path("derived"))
                        }.get("features.md", "")
run.simulate(sc, Path("oval.h5"), progress=False)
attrs = read_attrs(Path("oval.h5"))
out["complete"] = bool(attrs["complete"])
import tomllib
Path("oval.toml").write_text(
    'base = "default"\\n[scenario]\\nname = "oval"\\n[model]\\nplanets = 1\\nhousing = false\\n')
fs, n = 5000.0, 40000
rng = np.random.default_rng(1)
np.save("record.npy", rng.normal(0, 1, n))
buf = io.StringIO()
with contextlib.redirect_stdout(buf):
    rc = main(["diagnose", "record.npy", "--fs", str(fs), "--gearbox", "oval.toml", "--json"])
res = json.loads(buf.getvalue())
out["diagnose_rc"] = rc
out["diagnosed_kinds"] = sorted({k for r in res["ranking"] for k in r.get("kinds", [r["kind"]])})
out["diagnosed_present"] = res["present"]
print(json.dumps(out))
'''


@pytest.mark.slow
def test_an_additive_mesh_kind_from_the_docs_alone(tmp_path):
    """A mesh kind of the additive shape (a transmission error), written from
    docs/extending.md in a module outside the tree: its bad value is refused through the
    Context's load and mesh stiffness, it builds and simulates, it is in the catalogue,
    the diagnosis families, ``diagnose --gearbox``'s ranking, the fault-terms page and
    the features page;
    and registering it changes no key of a variant that does not carry it."""
    res = run_probe(tmp_path, "oval_probe", MESH_PROBE, MESH_DRIVER)
    assert res["key_kept"] and res["probe_in_key"] and res["probe_not_in_healthy"]
    assert "faults[0].amplitude" in res["bad"] and "static mesh deflection" in res["bad"]
    assert "sun_ovality" in res["catalogue"]
    assert "gear_ovality" in res["families"]
    faults_page = "\n".join(t for n, t in res["pages"].items() if "fault" in n)
    assert "sun_gear_ovality_amp" in faults_page
    assert "gear_ovality" in res["features_page"] and "two-lobed" in res["features_page"]
    assert res["complete"]
    assert res["diagnose_rc"] == 0 and "gear_ovality" in res["diagnosed_kinds"]
    assert not res["diagnosed_present"]       # white noise: nothing is present
