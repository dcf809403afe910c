"""``epicycle mesh-stiffness``: the mesh stiffness a scenario's model uses, and the gears'.

For each mesh (sun-planet, ring-planet): the contact ratio, the stiffness over one mesh
cycle the model reads (``angle`` = 2 pi s, ``stiffness``), its mean, minimum and maximum,
the potential-energy stiffness of the gears' geometry beside it
(:mod:`epicycle.model.tooth_stiffness`) and ISO 6336-1's ``c_gamma_alpha`` for the same
pair; with a tooth crack, the stiffness over the cracked tooth's passage and its
``cracked_mean`` against the healthy mean there.  ``--plot FILE`` draws the curves.
"""

from __future__ import annotations

import json
import math

import numpy as np

MESHES = (("sun", "sun-planet", "sun", "planet", False), ("ring", "ring-planet", "planet", "ring", True))


def mesh_report(sc) -> dict:
    """The report of scenario ``sc`` (a loaded :class:`~epicycle.simulation.scenario.Scenario`)."""
    from epicycle.model import features
    from epicycle.model.reference import (
        contact_ratio,
        geometry_mesh_stiffness,
        mesh_gears,
        planet_bore_radius,
    )
    from epicycle.model.tooth_stiffness import Crack, crack_ratio, iso6336_mesh_stiffness, path_of_contact
    from epicycle.simulation import scenario as scn

    d = sc.data
    opts = scn.options(sc)
    values, tables = scn.to_model(sc, opts)
    g = d["gearbox"]
    size = opts.table_size
    geo = geometry_mesh_stiffness(d, size)
    gears = mesh_gears(d, planet_bore_radius(d))
    mode = d["mesh"]["stiffness"]
    ha = g["addendum_coefficient"]
    out = {"scenario": d["scenario"]["name"], "stiffness_model": mode, "meshes": {}}
    cracks = [f for f in d.get("faults", []) if f["kind"] == "tooth_crack"]
    ctx = sc.context
    for i, (kind, name, z1, z2, internal) in enumerate(MESHES):
        eps = contact_ratio(g[f"z_{z1}"], g[f"z_{z2}"], internal, g["module"],
                            g["pressure_angle"], ha)
        if mode == "constant":
            k = np.full(size, values["k_sp" if kind == "sun" else "k_rp"])
        else:
            k = np.asarray(tables[i], dtype=float)
        s = np.arange(size) / size
        iso = iso6336_mesh_stiffness(g[f"z_{z1}"], g[f"z_{z2}"], eps, internal,
                                     g["pressure_angle"],
                                     g.get("dedendum_coefficient", 1.25)) * 1e9 * g["face_width"]
        rec = {"contact_ratio": eps, "geometry_contact_ratio": geo[i].contact_ratio,
               "angle": (2 * np.pi * s).tolist(), "stiffness": k.tolist(),
               "mean": float(k.mean()), "min": float(k.min()), "max": float(k.max()),
               "geometry_mean": geo[i].mean, "iso6336_c_gamma_alpha": iso}
        for f in cracks:
            kd = features.get("tooth_crack")
            vals = kd.validate({x: y for x, y in f.items() if x != "kind"}, ctx)
            site = kd.site(f)
            sides = dict(kd.sides(site))
            if kind not in sides:
                continue
            gear_z = gears[vals["gear"]].teeth
            a, b = (gears["sun"], gears["planet"]) if kind == "sun" else \
                (gears["planet"], gears["ring"])
            path = path_of_contact(a, b)
            if vals.get("depth_ratio") is not None:
                crack = Crack(vals["depth_ratio"], vals["crack_angle"])
                xs = np.linspace(-0.5, path.contact_ratio + 0.5, 8 * size)
                ratio = crack_ratio(a, b, crack, sides[kind], xs,
                                    float(d["mesh"].get("smoothing", 0.04)))
            else:   # the constant loss over its window, centred on the pitch point
                s_pitch = path.pitch_position
                half = vals["width"] * gear_z / (4 * math.pi)
                xs = np.linspace(s_pitch - half - 0.5, s_pitch + half + 0.5, 8 * size)
                ratio = np.where(np.abs(xs - s_pitch) < half, 1 - vals["stiffness_loss"], 1.0)
            healthy = np.interp(xs % 1.0, s, k, period=1.0)
            cracked = healthy * ratio
            inside = ratio < 1
            rec.setdefault("cracks", []).append({
                "gear": vals["gear"], "form": "geometry" if vals.get("depth_ratio") else "constant",
                "s": xs.tolist(), "healthy": healthy.tolist(), "cracked": cracked.tolist(),
                "cracked_mean": float(cracked[inside].mean()) if inside.any() else float("nan"),
                "healthy_mean": float(healthy[inside].mean()) if inside.any() else float("nan"),
                "passage_cycles": float(np.ptp(xs[inside])) if inside.any() else 0.0})
            rec["cracked_mean"] = rec["cracks"][-1]["cracked_mean"]
        out["meshes"][name] = rec
    return out


def plot(report: dict, path) -> None:
    """Healthy and cracked mesh stiffness, as the field's papers show them."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 1, figsize=(8, 6.5), constrained_layout=True)
    for ax, (name, rec) in zip(axes, report["meshes"].items()):
        s = np.asarray(rec["angle"]) / (2 * np.pi)
        k = np.asarray(rec["stiffness"])
        ss = np.concatenate([s - 1, s, s + 1, s + 2])
        ax.plot(ss, np.tile(k, 4) / 1e8, color="0.2", lw=1.4, label=f"{name} ({report['stiffness_model']})")
        for c in rec.get("cracks", []):
            x = np.asarray(c["s"])
            ax.plot(x, np.asarray(c["cracked"]) / 1e8, color="C3", lw=1.4,
                    label=f"cracked {c['gear']} tooth ({c['form']}): passage mean "
                          f"{c['cracked_mean'] / 1e8:.3g} vs {c['healthy_mean'] / 1e8:.3g}")
        ax.axhline(rec["iso6336_c_gamma_alpha"] / 1e8, color="C0", ls="--", lw=1,
                   label=f"ISO 6336 c_gamma_alpha x b = {rec['iso6336_c_gamma_alpha'] / 1e8:.3g}")
        ax.set_xlim(-1, 3)
        ax.set_xlabel("mesh position s (mesh cycles)")
        ax.set_ylabel("stiffness (1e8 N/m)")
        ax.set_title(f"{name} mesh: contact ratio {rec['contact_ratio']:.4f}, mean "
                     f"{rec['mean'] / 1e8:.4g}e8 N/m")
        ax.legend(fontsize=8, loc="lower right")
        ax.grid(alpha=0.3)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def cmd_mesh_stiffness(args) -> int:
    from pathlib import Path

    from epicycle.simulation import scenario as scn
    sc = scn.load(args.scenario)
    if args.plot is not None:
        p = Path(args.plot)
        if p.suffix.lower() not in (".png", ".pdf", ".svg"):
            raise ValueError(f"--plot {args.plot!r} must end in .png, .pdf or .svg")
        if not p.parent.exists():
            raise ValueError(f"--plot {args.plot!r}: folder {str(p.parent)!r} does not exist")
    rep = mesh_report(sc)
    if args.plot is not None:
        plot(rep, args.plot)
    if args.json:
        print(json.dumps(rep, indent=1))
        return 0
    print(f"{rep['scenario']}: mesh stiffness model {rep['stiffness_model']!r}")
    for name, r in rep["meshes"].items():
        line = (f"  {name}: contact ratio {r['contact_ratio']:.4f}; mean {r['mean']:.4g} N/m "
                f"(min {r['min']:.4g}, max {r['max']:.4g}); geometry mean {r['geometry_mean']:.4g}; "
                f"ISO 6336 c_gamma_alpha b {r['iso6336_c_gamma_alpha']:.4g}")
        print(line)
        for c in r.get("cracks", []):
            print(f"    cracked {c['gear']} tooth ({c['form']}): mean over its passage "
                  f"{c['cracked_mean']:.4g} N/m against {c['healthy_mean']:.4g} healthy "
                  f"({1 - c['cracked_mean'] / c['healthy_mean']:.1%} lower)")
    return 0


def register(sub):
    p = sub.add_parser("mesh-stiffness", help="mesh stiffness of a scenario's meshes: contact "
                       "ratio, the curve over a mesh cycle, the geometry's and ISO 6336's "
                       "values, a crack's passage")
    p.add_argument("scenario")
    p.add_argument("--json", action="store_true")
    p.add_argument("--plot", metavar="FILE", help="write the figure (.png, .pdf, .svg)")
    p.set_defaults(func=cmd_mesh_stiffness)
