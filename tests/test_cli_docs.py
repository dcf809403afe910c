"""Command line (JSON outputs, errors) and the documentation build."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from epicycle.model.reference import LIN_PARKER_FREQUENCIES_N3

ROOT = Path(__file__).resolve().parent.parent


def run(*args, check=True):
    proc = subprocess.run([sys.executable, "-m", "epicycle.cli", *args], capture_output=True,
                          text=True, cwd=ROOT)
    if check and proc.returncode != 0:
        raise AssertionError(proc.stderr)
    return proc


def test_model_json_default():
    out = json.loads(run("model", "--json").stdout)
    assert out["dof"] == 35 == len(out["coordinates"])
    assert out["coordinates"][0] == "th_motor"


@pytest.mark.parametrize("support,planets,dof", [("linear", 4, 9 + 12 + 2),
                                                 ("ball", 5, 9 + 40 + 2)])
def test_model_json_options(support, planets, dof):
    out = json.loads(run("model", "--json", "--support", support, "--planets",
                         str(planets)).stdout)
    assert out["dof"] == dof


def test_model_bad_option_is_a_clear_error():
    proc = run("model", "--planets", "0", check=False)
    assert proc.returncode == 2
    assert "planets = 0" in proc.stderr and "Traceback" not in proc.stderr


def test_modal_json_lin_parker():
    out = json.loads(run("modal", str(ROOT / "configs" / "lin_parker.toml"), "--json").stdout)
    f = sorted(out["frequencies_hz"])
    assert len(f) == 18
    want = sorted(LIN_PARKER_FREQUENCIES_N3["rotational"]
                  + 2 * LIN_PARKER_FREQUENCIES_N3["translational"])
    for g, w in zip(f, want):
        assert abs(g - w) <= 0.005 * max(w, 1.0)


def test_modal_config_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[model]\nplanets = 3\nwheels = 2\n")
    proc = run("modal", str(bad), check=False)
    assert proc.returncode == 2 and "wheels" in proc.stderr
    bad.write_text("[model]\nsupport = 'linear'\n[parameters]\nm_s = 'heavy'\n")
    proc = run("modal", str(bad), check=False)
    assert proc.returncode == 2 and "m_s" in proc.stderr
    proc = run("modal", str(tmp_path / "missing.toml"), check=False)
    assert proc.returncode == 2 and "does not exist" in proc.stderr


def test_derived_docs_are_current_and_build_without_warnings(tmp_path):
    from epicycle.model.document import write_docs
    written = write_docs(tmp_path / "derived", force=True)
    for page in written:
        committed = ROOT / "docs" / "derived" / page.name
        assert committed.read_text() == page.read_text(), (
            f"docs/derived/{page.name} is out of date: run python codegen/build.py")
    sphinx = shutil.which("sphinx-build", path=str(Path(sys.executable).parent))
    assert sphinx, "sphinx-build not installed (pip install -e '.[test]')"
    proc = subprocess.run([sphinx, "-W", "-q", "-b", "html", str(ROOT / "docs"),
                           str(tmp_path / "html")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    html = (tmp_path / "html" / "derived" / "equations.html").read_text()
    assert "math notranslate" in html  # equations are rendered as math
