"""Write the derived-equation pages of ``docs/`` from the symbolic model.

``python -m epicycle.model.document`` (also run by ``python codegen/build.py``) writes
``docs/derived/*.md``: the coordinate table, every equation of motion of the default
model (inertia terms = sum of loads, each load as ``-F dDelta/dq`` of a named force),
every force law with its deflection, the contact law, each fault term, and the list of
parameters.  Pages carry a hash of the model sources and are rewritten only when that
changes.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import sympy as sp
from sympy.printing.latex import LatexPrinter

from . import features
from .component import Connection
from .planetary import ModelOptions, build
from .symbols import t

DOCS = Path(__file__).resolve().parent.parent / "docs" / "derived"


class _Latex(LatexPrinter):
    def _print_Hertz15(self, e):
        return rf"\left[{self._print(e.args[0])}\right]_+^{{3/2}}"

    def _print_Hertz15D(self, e):
        return rf"\left[{self._print(e.args[0])}\right]_+^{{1/2}}"

    def _print_Spall(self, e):
        return r"\mathrm{Tukey}\left(" + ", ".join(self._print(a) for a in e.args) + r"\right)"

    def _print_SpallD(self, e):
        return r"\mathrm{Tukey}'\left(" + ", ".join(self._print(a) for a in e.args) + r"\right)"

    def _print_Table(self, e):
        return rf"k_{{\mathrm{{tab}}{int(e.args[1])}}}\left({self._print(e.args[0])}\right)"

    _print_TableD = _print_Table


def latex(e) -> str:
    return _Latex({"mul_symbol": "dot"}).doprint(e)


def _plain(system, expr):
    """Coordinates q(t) -> q, q' -> \\dot q, q'' -> \\ddot q for printing."""
    rep = {}
    for c in system.coordinates():
        q = c.symbol
        rep[q.diff(t, 2)] = sp.Symbol(_tex_name(c.name, r"\ddot"))
        rep[q.diff(t)] = sp.Symbol(_tex_name(c.name, r"\dot"))
    e = expr.xreplace(rep)
    rep0 = {c.symbol: sp.Symbol(_tex_name(c.name)) for c in system.coordinates()}
    return e.xreplace(rep0)


def _tex_name(name, accent=""):
    base, _, sub = name.partition("_")
    base = {"th": r"\theta"}.get(base, base)
    if accent:
        base = rf"{accent}{{{base}}}"
    return rf"{base}_{{\mathrm{{{_esc(sub)}}}}}" if sub else base


def _split(expr, per_line=3):
    """LaTeX of a sum broken into lines of ``per_line`` terms (for aligned)."""
    terms = list(sp.Add.make_args(expr)) if isinstance(expr, sp.Add) else [expr]
    out = []
    for i in range(0, len(terms), per_line):
        chunk = latex(sp.Add(*terms[i:i + per_line], evaluate=False))
        if i and not chunk.startswith("-"):
            chunk = "+ " + chunk
        out.append(chunk)
    return out


def _esc(name):
    return name.replace("_", r"\_")


def _hash() -> str:
    from epicycle.codegen.cache import file_hashes
    blob = "".join(sorted(f"{k}{v}" for k, v in file_hashes().items()))
    blob += hashlib.sha256(Path(__file__).read_bytes()).hexdigest()
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _equations_page(system, title, intro) -> str:
    fr = system.frame
    carrier_value = fr.angle_value(fr.carrier_angle)
    forces = {}
    per_coord = {c.symbol: [] for c in system.coordinates()}
    other = []
    for comp in system.components:
        if isinstance(comp, Connection):
            for d in comp.deflections(fr):
                fsym = sp.Symbol(rf"F_{{\mathrm{{{_esc(comp.name)}}},\mathrm{{{_esc(d.label)}}}}}")
                forces[fsym] = (comp, d)
                for q in d.ports:
                    g = comp.substitute_frame(sp.diff(d.delta, q), fr)
                    per_coord[q].append(-fsym * g)
        else:
            for load in comp.loads(fr):
                per_coord[load.coordinate].append(load.value)
                other.append((comp, load))
    lines = [f"# {title}", "", intro, "",
             "Each equation reads *inertia term = sum of generalised forces*.  The inertia "
             "terms come from the carrier-frame helper; each force $F$ below acts through "
             r"$-F\,\partial\delta/\partial q$ of its deflection $\delta$ (virtual work).", "",
             "## Equations of motion", ""]
    for c in system.coordinates():
        inertia = sum(v for comp in system.components
                      for q, v in comp.inertia(fr).items() if q == c.symbol)
        inertia = sp.expand(inertia.subs(fr.angle, carrier_value).doit())
        rhs = sum(per_coord[c.symbol], sp.Integer(0))
        left = _split(_plain(system, inertia))
        right = _split(_plain(system, rhs), 2)
        eq = [r"\begin{aligned}", "& " + " ".join(left) + r" \\", r"&= " + right[0]]
        eq += [rf"\\ &\quad {x}" for x in right[1:]]
        eq.append(r"\end{aligned}")
        lines += [f"**{c.name}** ({c.doc}, {c.unit}):", "", "$$", *eq, "$$", ""]
    lines += ["## Force laws and deflections", ""]
    for fsym, (comp, d) in forces.items():
        delta = _plain(system, comp.substitute_frame(d.delta, fr))
        if d.law == "hertz":
            law = rf"{latex(d.k)} \left[\delta\right]_+^{{3/2}}"
        else:
            law = rf"{latex(d.k)}\,\delta" + (rf" + {latex(d.c)}\,\dot\delta" if d.c is not None
                                               else "")
            if d.preload != 0:
                law += f" + {latex(d.preload)}"
        lines += [f"- `{comp.name}` / `{d.label}` ({type(comp).__name__}):", "", "$$",
                  rf"{latex(fsym)} = {law},\qquad \delta = {latex(delta)}", "$$", ""]
    for comp, load in other:
        lines += [f"- `{comp.name}` on `{load.coordinate.func.__name__}`:", "", "$$",
                  latex(_plain(system, load.value)), "$$", ""]
    return "\n".join(lines) + "\n"


def _faults_page(stamp) -> str:
    system = build(ModelOptions(planets=1, faults=features.all_sites((1,))))
    b = system.handles.bearings[0]
    th = sp.Symbol(r"\theta_o")
    tb = sp.Symbol(r"\theta_b")
    ph = sp.Symbol(r"\phi_j")
    lines = [f"<!-- generated by epicycle.model.document, model hash {stamp}; do not edit -->",
             "", "# Contact law and fault terms", "",
             "Ball $j$ of a bearing has approach", "", "$$",
             r"\delta_j = (x_\mathrm{in} - x_\mathrm{out})\cos\phi_j + (y_\mathrm{in} - "
             r"y_\mathrm{out})\sin\phi_j - c - \sum_\mathrm{faults} w_j", "$$", "",
             "and contact force $k_b [\\delta_j]_+^{3/2}$ (paper eq. 10).  The angles are "
             "derived from the state:", "", "$$",
             rf"\phi_j = {latex(_plain(system, b.ball_angle(sp.Symbol('j') - 1)))}", "$$", "",
             "$$", rf"\theta_o = {latex(_plain(system, b.outer_angle()))},\qquad "
             rf"\theta_b = {latex(_plain(system, b.spin_angle()))}", "$$", "",
             "## Fault terms $w_j$ (subtracted from the approach)", ""]
    for f in b.faults:
        term = f.approach_term(0, ph, th, tb)
        lines += [f"- **{f.kind}** (parameters "
                  + ", ".join(f"`{p}`" for p in f.params) + "):", "", "$$",
                  f"w_j = {latex(term)}", "$$", ""]
    lines += [r"$\mathrm{Tukey}(u, w, r)$ is the Tukey window of width $w$ and taper ratio "
              r"$r$ at the angle $u \bmod 2\pi$ past the defect's leading edge "
              "(0 outside the defect).", ""]
    return "\n".join(lines) + "\n"


def _coordinates_page(stamp) -> str:
    lines = [f"<!-- generated by epicycle.model.document, model hash {stamp}; do not edit -->",
             "", "# Coordinates and parameters", ""]
    for label, opts in (("Default model (3 planets, 8-ball bearings)", ModelOptions()),
                        ("Lin & Parker model (3 planets, linear support)",
                         ModelOptions(support="linear", omega="nominal", mesh="constant",
                                      motor=False, load=False))):
        system = build(opts)
        lines += [f"## {label}: {system.dof} degrees of freedom", "",
                  "| # | coordinate | unit | component | description |", "|---|---|---|---|---|"]
        for r in system.dof_table():
            lines.append(f"| {r['index']} | `{r['name']}` | {r['unit']} | {r['component']} | "
                         f"{r['description']} |")
        lines.append("")
    system = build(ModelOptions(faults=features.all_sites((1,))))
    lines += ["## Parameters of the default model with every fault kind on planet 1", "",
              "| parameter | unit | meaning | declared by |", "|---|---|---|---|"]
    for p in system.parameters().values():
        lines.append(f"| `{p.name}` | {p.unit} | {p.doc} | {p.component} |")
    lines += ["", "Runtime tables: " + ", ".join(f"`{tb.name}` ({tb.size} values, {tb.unit})"
                                                  for tb in system.tables), ""]
    return "\n".join(lines) + "\n"


def write_docs(folder: Path | None = None, force: bool = False) -> list[Path]:
    """Write the derived pages; returns the files written (none if up to date)."""
    folder = Path(folder or DOCS)
    stamp = _hash()
    marker = folder / ".hash"
    if not force and marker.exists() and marker.read_text().strip() == stamp:
        return []
    folder.mkdir(parents=True, exist_ok=True)
    pages = {
        "coordinates.md": _coordinates_page(stamp),
        "equations.md": (f"<!-- generated by epicycle.model.document, model hash {stamp}; "
                         "do not edit -->\n\n" + _equations_page(
                             build(ModelOptions()), "Equations of motion (default model)",
                             "The default model: 3 planets on 8-ball bearings, frame speed "
                             r"$\Omega = \dot\theta_c$ (omega = 'state'), tabulated mesh "
                             "stiffness, motor and load.  Coordinates are written without "
                             "their time argument.")),
        "faults.md": _faults_page(stamp),
    }
    written = []
    for name, text in pages.items():
        path = folder / name
        path.write_text(text)
        written.append(path)
    marker.write_text(stamp + "\n")
    return written


if __name__ == "__main__":
    for p in write_docs(force=True):
        print(p)
