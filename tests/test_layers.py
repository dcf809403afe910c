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


PACKAGES = {"model": "epicycle.model", "codegen": "epicycle.codegen",
            "simulation": "epicycle.simulation", "dsp": "epicycle.dsp",
            "study": "epicycle.study", "epicycle": "epicycle"}


def _modules(root: Path = ROOT) -> dict:
    out = {}
    for folder, pkg in PACKAGES.items():
        for p in sorted((root / folder).glob("*.py")):
            out[pkg if p.stem == "__init__" else f"{pkg}.{p.stem}"] = p
    return out


def _graph(mods: dict) -> dict:
    """Module -> the project's modules it imports (at module level or in a function;
    relative imports resolved).  A submodule's import of its own package's ``__init__``
    is left out: Python runs the package first whatever the submodule imports."""
    inits = set(PACKAGES.values())
    g = {}
    for name, path in mods.items():
        pkg = name if path.stem == "__init__" else name.rsplit(".", 1)[0]
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                found.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg.split(".")[:len(pkg.split(".")) - node.level + 1]
                    m = ".".join(base + ([node.module] if node.module else []))
                else:
                    m = node.module
                found.add(m)
                found.update(f"{m}.{a.name}" for a in node.names)
        g[name] = {m for m in found if m in mods and m != name and m not in inits}
    return g


def _cycles(g: dict) -> list:
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(g[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def test_no_import_loop():
    assert _cycles(_graph(_modules())) == []


def test_the_loop_check_finds_a_planted_loop(tmp_path):
    for folder in PACKAGES:
        (tmp_path / folder).mkdir()
    (tmp_path / "codegen" / "a.py").write_text("def f():\n    from .b import g\n")
    (tmp_path / "codegen" / "b.py").write_text("from epicycle.codegen.a import f\n")
    assert _cycles(_graph(_modules(tmp_path))) == [["epicycle.codegen.a", "epicycle.codegen.b"]]


LOWER_LAYERS = {   # the pipeline flows one way: model -> codegen -> simulation -> study
    "epicycle.model": ("epicycle.codegen", "epicycle.simulation", "epicycle.study",
                       "epicycle.dsp", "epicycle.diagnose", "epicycle.couple", "epicycle.cli"),
    "epicycle.codegen": ("epicycle.simulation", "epicycle.study", "epicycle.dsp",
                         "epicycle.diagnose", "epicycle.couple"),
    "epicycle.simulation": ("epicycle.study", "epicycle.diagnose", "epicycle.couple"),
}


def test_no_layer_imports_a_later_one():
    g = _graph(_modules())
    bad = [f"{n} -> {d}" for n, deps in g.items() for layer, later in LOWER_LAYERS.items()
           if n == layer or n.startswith(layer + ".")
           for d in deps if any(d == x or d.startswith(x + ".") for x in later)]
    assert not bad, bad


SCRIPTS = {"epicycle.cli": (), "epicycle.codegen.build": ("epicycle.cli",)}
"""Command-line modules and the only modules that may import them: the libraries
(``epicycle.diagnose``, ``epicycle.couple``, the variant loader
``epicycle.codegen.variants``) are what every layer imports."""


def test_libraries_are_not_imported_from_command_line_modules():
    g = _graph(_modules())
    bad = [f"{n} -> {d}" for n, deps in g.items() for d in deps
           if d in SCRIPTS and n not in SCRIPTS[d]]
    assert not bad, bad
    for lib in ("diagnose", "couple"):
        src = (ROOT / "epicycle" / f"{lib}.py").read_text()
        assert "argparse" not in src and "def register(" not in src, lib
    assert "def get_variant(" in (ROOT / "codegen" / "variants.py").read_text()
    assert "def get_variant(" not in (ROOT / "codegen" / "build.py").read_text()
