"""The pipeline's layers as the README states them: ``dsp`` knows nothing of the model
(it works on any measured signal), checked on the imports of its source."""

import ast
from pathlib import Path

from conftest import ROOT

MODEL_AWARE = ("epicycle.model", "epicycle.simulation", "epicycle.study", "epicycle.codegen",
               "epicycle.generated", "epicycle.lines", "epicycle.kinematics",
               "epicycle.diagnose", "epicycle.couple", "epicycle.cli")


def _imports(path: Path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module


def test_dsp_imports_nothing_of_the_model():
    bad = {f"{p.name}: {m}" for p in sorted((ROOT / "dsp").glob("*.py")) for m in _imports(p)
           if m.startswith(MODEL_AWARE)}
    assert not bad, sorted(bad)


def test_the_check_sees_a_model_import(tmp_path):
    """The test above can fail: a module importing the catalogue is caught."""
    p = tmp_path / "x.py"
    p.write_text("def f():\n    from epicycle.lines import catalogue\n")
    assert any(m.startswith(MODEL_AWARE) for m in _imports(p))
