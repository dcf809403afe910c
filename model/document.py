"""Write the derived-equation pages of ``docs/`` from the symbolic model.

``python -m epicycle.model.document`` (also run by ``python codegen/build.py``) writes
``docs/derived/*.md``: the coordinate table, every equation of motion of the default
model (inertia terms = sum of loads, each load as ``-F dDelta/dq`` of a named force),
every force law with its deflection, the contact law, each fault term, the list of
parameters, and the registry of fault kinds (``features.md``, from
:mod:`epicycle.model.features`).  ``epicycle document [--fault KIND[:PART]:PLANET ...]
[-o DIR]`` (:func:`write_variant_docs`) writes the same pages for any variant.  Pages
carry a hash of the model sources (and options) and are rewritten only when it changes.

Notation: every symbol is printed from its name by one rule
(:func:`epicycle.model.symbols.tex_symbol`: ``k_sp`` -> :math:`k_{\\mathrm{sp}}`,
coordinates ``th_carrier`` -> :math:`\\theta_{\\mathrm{carrier}}`, time arguments
dropped), or from the symbol a parameter declares (fault parameters: the paper's symbol
with the site as superscript, :math:`\\Pi_p^{(1,\\mathrm{ow})}`).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import sympy as sp
from sympy.printing.latex import LatexPrinter

from . import features
from .component import Connection
from .planetary import ModelOptions, build
from .symbols import t, tex_symbol

DOCS = Path(__file__).resolve().parent.parent / "docs" / "derived"


class _Latex(LatexPrinter):
    names: dict = {}

    def _print_Symbol(self, e, style="plain"):
        name = e.name
        if "\\" in name or "{" in name:   # already LaTeX (coordinates, page symbols)
            return name
        return self.names.get(name) or tex_symbol(name)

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


_NAMES: dict = {}
"""Declared LaTeX of the parameters of the page being written (:func:`_use_names`)."""


def _use_names(system) -> None:
    _NAMES.clear()
    _NAMES.update({p.name: p.tex for p in system.parameters().values() if p.tex})


def latex(e) -> str:
    pr = _Latex({"mul_symbol": "dot"})
    pr.names = _NAMES
    return pr.doprint(e)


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
    """LaTeX of a coordinate (one notation: :func:`tex_symbol`), with an accent on its base."""
    tex = tex_symbol(name)
    if not accent:
        return tex
    base, sep, rest = tex.partition("_{")
    return rf"{accent}{{{base}}}" + (sep + rest if sep else "")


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
    """What the pages depend on: the model's sources (and the kinematics it imports), as
    :func:`epicycle.sources.digest` reads them, and this file's bytes."""
    from epicycle.sources import ROOT, digest
    files = sorted((ROOT / "model").glob("*.py")) + [ROOT / "epicycle" / "kinematics.py"]
    blob = "".join(sorted(f"{p.relative_to(ROOT)}{digest(p)}" for p in files))
    blob += hashlib.sha256(Path(__file__).read_bytes()).hexdigest()
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _equations_page(system, title, intro) -> str:
    _use_names(system)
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
        k = _plain(system, comp.substitute_frame(d.k, fr))
        if d.law == "hertz":
            law = rf"{latex(k)} \left[\delta\right]_+^{{3/2}}"
        else:
            law = rf"\left({latex(k)}\right)\,\delta" if isinstance(k, sp.Add) else \
                rf"{latex(k)}\,\delta"
            law += rf" + {latex(d.c)}\,\dot\delta" if d.c is not None else ""
            if d.preload != 0:
                law += f" + {latex(d.preload)}"
        lines += [f"- `{comp.name}` / `{d.label}` ({type(comp).__name__}):", "", "$$",
                  rf"{latex(fsym)} = {law},\qquad \delta = {latex(delta)}", "$$", ""]
    for comp, load in other:
        lines += [f"- `{comp.name}` on `{load.coordinate.func.__name__}`:", "", "$$",
                  latex(_plain(system, load.value)), "$$", ""]
    return "\n".join(lines) + "\n"


def _stamp_line(stamp):
    return f"<!-- generated by epicycle.model.document, model hash {stamp}; do not edit -->"


def _faults_page(stamp, system, title="Contact law and fault terms") -> str:
    """Every fault term of ``system``: bearing approach terms and mesh-stiffness factors."""
    _use_names(system)
    th = sp.Symbol(r"\theta_o")
    tb = sp.Symbol(r"\theta_b")
    ph = sp.Symbol(r"\phi_j")
    lines = [_stamp_line(stamp), "", f"# {title}", ""]
    bearings = [b for b in system.handles.bearings if b.faults] or system.handles.bearings[:1]
    if bearings:
        b = bearings[0]
        lines += ["Ball $j$ of a bearing has approach", "", "$$",
                  r"\delta_j = (x_\mathrm{in} - x_\mathrm{out})\cos\phi_j + (y_\mathrm{in} - "
                  r"y_\mathrm{out})\sin\phi_j - c - \sum_\mathrm{faults} w_j", "$$", "",
                  "and contact force $k_b [\\delta_j]_+^{3/2}$ (paper eq. 10).  The angles are "
                  f"derived from the state (shown for `{b.name}`):", "", "$$",
                  rf"\phi_j = {latex(_plain(system, b.ball_angle(sp.Symbol('j') - 1)))}", "$$",
                  "", "$$", rf"\theta_o = {latex(_plain(system, b.outer_angle()))},\qquad "
                  rf"\theta_b = {latex(_plain(system, b.spin_angle()))}", "$$", ""]
    terms = [(b, f) for b in system.handles.bearings for f in b.faults]
    if terms:
        lines += ["## Bearing fault terms $w_j$ (subtracted from the approach)", ""]
    for b, f in terms:
        term = f.approach_term(0, ph, th, tb)
        lines += [f"- **{f.kind}** on `{b.name}` (parameters "
                  + ", ".join(f"${latex(info.symbol)}$ `{n}`" for n, info in f.params.items())
                  + "):", "", "$$", f"w_j = {latex(term)}", "$$", ""]
    meshes = [m for m in system.handles.meshes if m.faults]
    if meshes:
        lines += ["## Mesh terms of gear faults", "",
                  "A gear fault multiplies the stiffness of each mesh it engages "
                  "(model/gear_faults.py) and/or adds a transmission error to its deflection "
                  "along the line of action (model/gear_eccentricity.py):", ""]
    for m in meshes:
        eq = [r"\begin{aligned}"]
        if any(callable(getattr(f, "factor", None)) for f in m.faults):
            factors = [(rf"\left({latex(e)}\right)" if isinstance(e, sp.Add) else latex(e))
                       for e in (_plain(system, f) for f in sp.Mul.make_args(m.stiffness()))]
            eq.append(rf"k_{{\mathrm{{{m.name}}}}} &= {factors[0]}")
            eq += [rf"\\ &\quad \cdot {x}" for x in factors[1:]]   # one factor per line
        errors = [f.deflection_error(m, system.frame) for f in m.faults
                  if callable(getattr(f, "deflection_error", None))]
        for i, e in enumerate(errors):
            sep = r"\\ " if len(eq) > 1 else ""
            lhs = rf"\delta_{{\mathrm{{{m.name}}}}} &\mathrel{{+}}= " if i == 0 else r"&\quad + "
            eq.append(sep + lhs + latex(_plain(system, e)))
        eq.append(r"\end{aligned}")
        lines += [f"- `{m.name}` ({m.kind}-planet mesh of {m.planet.doc}; "
                  + ", ".join(f"{f.kind} `{f.name}`" for f in m.faults) + "):", "", "$$",
                  *eq, "$$", ""]
    if not terms and not meshes:
        lines += ["This variant has no fault terms.", ""]
    lines += [r"$\mathrm{Tukey}(u, w, r)$ is the Tukey window of width $w$ and taper ratio "
              r"$r$ at the angle $u \bmod 2\pi$ past the defect's leading edge "
              "(0 outside the defect).", ""]
    return "\n".join(lines) + "\n"


def _parameter_rows(system) -> list[str]:
    _use_names(system)
    rows = ["| parameter | symbol | unit | meaning | declared by |", "|---|---|---|---|---|"]
    for p in system.parameters().values():
        rows.append(f"| `{p.name}` | ${latex(p.symbol)}$ | {p.unit} | {p.doc} | {p.component} |")
    return rows


def _dof_rows(system) -> list[str]:
    rows = ["| # | coordinate | symbol | unit | component | description |",
            "|---|---|---|---|---|---|"]
    for r in system.dof_table():
        rows.append(f"| {r['index']} | `{r['name']}` | ${_tex_name(r['name'])}$ | {r['unit']} | "
                    f"{r['component']} | {r['description']} |")
    return rows


def _coordinates_page(stamp) -> str:
    lines = [_stamp_line(stamp), "", "# Coordinates and parameters", ""]
    for label, opts in (("Default model (3 planets, 8-ball bearings)", ModelOptions()),
                        ("Lin & Parker model (3 planets, linear support)",
                         ModelOptions(support="linear", omega="nominal", mesh="constant",
                                      motor=False, load=False))):
        system = build(opts)
        lines += [f"## {label}: {system.dof} degrees of freedom", "", *_dof_rows(system), ""]
    system = build(ModelOptions(faults=features.all_sites((1,))))
    lines += ["## Parameters of the default model with every fault kind on planet 1", "",
              *_parameter_rows(system)]
    lines += ["", "Runtime tables: " + ", ".join(f"`{tb.name}` ({tb.size} values, {tb.unit})"
                                                  for tb in system.tables), ""]
    return "\n".join(lines) + "\n"


def _features_page(stamp) -> str:
    """The registry (model/features.py): every kind with its TOML keys and rules."""
    lines = [_stamp_line(stamp), "", "# Fault kinds (the registry)", "",
             "Every `[[faults]]` table of a scenario names one of these kinds.  Each is one "
             "class in one module under `model/` (docs/extending.md); the scenario schema, "
             "its checks, the compiled variant's fault sites, `--fault` on the command line "
             "and this page are read from the registry.  Common keys: `kind`, and `planet` "
             "(1..N) where the fault sits on one planet.", ""]
    for name, k in features.kinds().items():
        sk = k.structural_key()
        site = k.all_sites([1])[0]
        lines += [f"## `{name}` ({k.target})", "", k.doc[:1].upper() + k.doc[1:] + ".", "",
                  f"Defined in `model/{type(k).__module__.rsplit('.', 1)[-1]}.py` "
                  f"(`{type(k).__name__}`); command-line site e.g. `--fault {site.label()}`"
                  + (f"; `{sk.name}` selects the equations (part of the variant)" if sk else "")
                  + ".", "",
                  "| key | type | unit | default | rule | meaning |", "|---|---|---|---|---|---|"]
        for key in k.keys:
            default = "required" if key.required else ("computed" if key.default is None
                                                       else f"`{key.default!r}`")
            lines.append(f"| `{key.name}` | {key.type.__name__} | {key.unit or '-'} | {default} "
                         f"| {key.rule()} | {key.doc} |")
        lines.append("")
    return "\n".join(lines) + "\n"


def _variant_hash(options) -> str:
    import json
    return hashlib.sha256((_hash() + json.dumps(options.as_dict(), sort_keys=True))
                          .encode()).hexdigest()[:16]


VARIANT_PAGES = ("coordinates.md", "equations.md", "faults.md")
"""The pages of one variant (:func:`variant_pages`)."""


def variant_pages(options: ModelOptions) -> dict:
    """The derived pages (name -> Markdown) of one model variant."""
    stamp = _variant_hash(options)
    system = build(options)
    o = options
    title = f"variant `{o.tag}`"
    sites = ", ".join(f"`{s.label()}`" for s in o.faults) or "none"
    intro = (f"Model options: {o.planets} planets, support `{o.support}`"
             + (f" ({o.balls} balls)" if o.support == "ball" else "")
             + f", frame speed `{o.omega}`, mesh stiffness `{o.mesh}`, motor {o.motor}, "
             f"load {o.load}, housing {o.housing}; fault sites {sites}.  Coordinates are "
             "written without their time argument.")
    _use_names(system)
    pages = {
        "coordinates.md": "\n".join([_stamp_line(stamp), "", f"# Coordinates and parameters: "
                                     f"{title}", "", intro, "",
                                     f"## {system.dof} degrees of freedom", "",
                                     *_dof_rows(system), "", "## Parameters", "",
                                     *_parameter_rows(system), ""]) + "\n",
        "equations.md": _stamp_line(stamp) + "\n\n" + _equations_page(
            system, f"Equations of motion: {title}", intro),
        "faults.md": _faults_page(stamp, system, f"Contact law and fault terms: {title}"),
    }
    assert tuple(pages) == VARIANT_PAGES
    return pages


def write_variant_docs(options: ModelOptions, folder) -> list[Path]:
    """Write the pages of one variant into ``folder`` (created); the files written."""
    options.check()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for name, text in variant_pages(options).items():
        path = folder / name
        tmp = path.with_name(f".{name}.tmp")
        tmp.write_text(text)
        tmp.replace(path)
        out.append(path)
    return out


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
        "equations.md": (_stamp_line(stamp) + "\n\n" + _equations_page(
            build(ModelOptions()), "Equations of motion (default model)",
            "The default model: 3 planets on 8-ball bearings, frame speed "
            r"$\Omega = \dot\theta_{\mathrm{carrier}}$ (omega = 'state'), tabulated mesh "
            "stiffness, motor and load.  Coordinates are written without their time "
            "argument; other variants: `epicycle document --fault KIND[:PART]:PLANET`.")),
        "faults.md": _faults_page(stamp, build(ModelOptions(planets=1,
                                                            faults=features.all_sites((1,))))),
        "features.md": _features_page(stamp),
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
