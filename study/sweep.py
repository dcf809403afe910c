"""Parameter sweeps: ``epicycle sweep SWEEP.toml [--scheduler ADDRESS] [--workers N] [-o DIR]``.

A sweep file (TOML, parsed, never evaluated)::

    [sweep]
    name = "speed-depth"
    base = "outer.toml"        # a scenario file (relative to the sweep file), or a
                               # name in scenarios/ ("default")
    mode = "product"           # every combination of the axes, or "zip" (same lengths)
    metric = "bpfo_c_db"       # the table column the plot shows (default: first line)

    [axes]                     # dotted scenario keys: section.key or faults[i].key
    "operating.outer_race_speed" = [40.0, 70.0, 100.0]
    "faults[0].depth" = [5e-6, 10e-6, 20e-6]

Every point is a scenario (the base with the axes' values), validated before any work
with the scenario rules (a bad value is named with its point and axis), with a stable
id (``p<index>-<content hash>``).  The points run as the study's tasks
(:func:`study.runner.run_study`: resumable, results travel back to the client, tqdm
bar).  Then ``DIR/sweep.csv`` holds one row per point: the axes' values, the status,
the characteristic lines of the carrier IAS's squared envelope spectrum at f_o^c,
f_cg^c, BPFO^c, BPFI^c, 2 f_b^c from the result's own kinematics (each line's amplitude,
``<line>_amp``, and its height over the median of +/- 50 bins, ``<line>_db``) and the
diagnosis (``epicycle diagnose --gearbox`` of the point: each fault family's score and
whether it is present); ``DIR/sweep.png`` plots the metric over one axis (a line) or
two (a map).
"""

from __future__ import annotations

import copy
import itertools
import math
import re
from pathlib import Path

from epicycle.simulation import scenario as scn

LINES = ("f_o_c", "f_cg_c", "bpfo_c", "bpfi_c", "bsf2_c")
"""Characteristic lines of the table (keys of the result's ``frequencies``)."""

MAX_POINTS = 100_000
_PATH = re.compile(r"^(?:(faults|sensors)\[(\d+)\]|([a-z_]+))\.([a-z_0-9]+)$")
_TABLE = re.compile(r"^(faults|sensors)\[(\d+)\]$")
"""An axis that replaces a whole ``[[faults]]``/``[[sensors]]`` entry: its values are
tables (a fault of each kind, each with its own keys)."""


class SweepError(ValueError):
    """A sweep file that breaks a rule; the message names the key, the value and the rule."""


def _canonical(path: str) -> str:
    """One spelling per scenario key: ``faults[00].depth`` is ``faults[0].depth``."""
    whole = _TABLE.match(path)
    if whole:
        return f"{whole.group(1)}[{int(whole.group(2))}]"
    table, index, section, key = _PATH.match(path).groups()
    return f"{table}[{int(index)}].{key}" if table else f"{section}.{key}"


def _apply(data: dict, path: str, value):
    whole = _TABLE.match(path)
    if whole:
        items = data.setdefault(whole.group(1), [])
        i = int(whole.group(2))
        if i > len(items):
            raise SweepError(f"axes.{path!r}: the base has {len(items)} [[{whole.group(1)}]] "
                             "entries")
        if i == len(items):
            items.append(copy.deepcopy(value))
        else:
            items[i] = copy.deepcopy(value)
        return
    m = _PATH.match(path)
    table, index, section, key = m.groups()
    if section is not None:
        data.setdefault(section, {})[key] = value
        return
    items = data.get(table, [])
    if int(index) >= len(items):
        raise SweepError(f"axes.{path!r}: the base has {len(items)} [[{table}]] entries")
    items[int(index)][key] = value


def load_sweep(path) -> tuple[dict, list]:
    """Read and validate a sweep file; ``(spec, [(description, Scenario), ...])``."""
    path = Path(path)
    data = scn.read_toml(path, what="sweep file", error=SweepError)
    unknown = set(data) - {"sweep", "axes", "detection"}
    if unknown:
        raise SweepError(f"{path}: unknown section(s) {sorted(unknown)} (allowed: sweep, axes, "
                         "detection)")
    sw, axes = data.get("sweep", {}), data.get("axes", {})
    for k in sw:
        if k not in ("name", "base", "mode", "metric"):
            raise SweepError(f"{path}: sweep.{k}: unknown key (allowed: base, metric, mode, name)")
    name = sw.get("name", path.stem)
    if not isinstance(name, str) or not name.replace("-", "_").isidentifier():
        raise SweepError(f"{path}: sweep.name = {name!r} must be an identifier")
    mode = sw.get("mode", "product")
    if mode not in ("product", "zip"):
        raise SweepError(f"{path}: sweep.mode = {mode!r} must be 'product' or 'zip'")
    base = sw.get("base")
    if not isinstance(base, str) or not base:
        raise SweepError(f"{path}: sweep.base must name a scenario file (or a scenarios/ name)")
    base_path = (path.parent / base) if base.endswith(".toml") else scn.SCENARIO_DIR / f"{base}.toml"
    try:
        base_sc = scn.load(base_path)
    except scn.ScenarioError as exc:
        raise SweepError(f"{path}: sweep.base: {exc}") from None
    detection = None
    if "detection" in data:
        from . import detection as det
        try:
            detection = det.parse(data["detection"], str(path), base_sc)
        except ValueError as exc:
            raise SweepError(str(exc)) from None
    if not isinstance(axes, dict) or not axes:
        raise SweepError(f"{path}: [axes] must give at least one axis, e.g. "
                         '"operating.outer_race_speed" = [40.0, 70.0]')
    canonical = {}
    for k, vals in axes.items():
        if isinstance(vals, dict):
            inner = next(iter(vals), "key")
            raise SweepError(f"{path}: axes.{k!r}: a table, not a list: a dotted key must be "
                             f'quoted, e.g. "{k}.{inner}" = [...]')
        if not (_PATH.match(k) or _TABLE.match(k)):
            raise SweepError(f"{path}: axes.{k!r}: not a scenario key (section.key, "
                             "faults[i].key, or faults[i] with whole tables)")
        if not isinstance(vals, list) or not vals:
            raise SweepError(f"{path}: axes.{k!r} = {vals!r} must be a non-empty list of values")
        c = _canonical(k)
        if c in canonical:
            raise SweepError(f"{path}: axes {canonical[c]!r} and {k!r} name one key ({c}): one "
                             "axis per key")
        canonical[c] = k
        kinds = {"number" if isinstance(v, (int, float)) and not isinstance(v, bool) else
                 type(v).__name__ for v in vals}
        if _TABLE.match(k):
            if kinds != {"dict"}:
                raise SweepError(f"{path}: axes.{k!r}: the values of a whole-entry axis must "
                                 "be tables, e.g. [{kind = \"outer_spall\", depth = 1e-5, "
                                 "width = 0.05}]")
        elif len(kinds) != 1 or kinds - {"number", "str", "bool"}:
            raise SweepError(f"{path}: axes.{k!r} = {vals!r}: the values of an axis must be all "
                             "numbers, all text or all booleans")
        if len({repr(v) for v in vals}) != len(vals):
            raise SweepError(f"{path}: axes.{k!r} = {vals!r} repeats a value")
    names = list(axes)
    if mode == "zip":
        sizes = {k: len(v) for k, v in axes.items()}
        if len(set(sizes.values())) != 1:
            raise SweepError(f"{path}: mode = 'zip' needs axes of one length, got {sizes}")
        n = next(iter(sizes.values()))
    else:
        n = math.prod(len(v) for v in axes.values())
    if n > MAX_POINTS:
        raise SweepError(f"{path}: {n} points (mode {mode!r}); at most {MAX_POINTS}")
    combos = list(zip(*axes.values())) if mode == "zip" else list(itertools.product(*axes.values()))
    metric = sw.get("metric", f"{LINES[2]}_db")
    columns = [f"{ln}_{q}" for q in ("amp", "db") for ln in LINES]
    families = _families(base_sc)
    allowed = columns + [f"{q}_{f}" for q in ("score", "present") for f in families]
    if not isinstance(metric, str) or metric not in allowed:
        import difflib
        close = difflib.get_close_matches(str(metric), allowed, n=1, cutoff=0.6)
        raise SweepError(f"{path}: sweep.metric = {metric!r} must be one of {allowed}"
                         + (f"; did you mean {close[0]!r}?" if close else ""))
    points, twins = [], {}
    for i, combo in enumerate(combos):
        d = copy.deepcopy(base_sc.data)
        for k, v in zip(names, combo):
            _apply(d, k, v)
        try:
            where = ", ".join(f"{k} = {v!r}" for k, v in zip(names, combo))
            sc = scn.from_dict(d, f"{path} point {i} ({where})")
        except scn.ScenarioError as exc:
            raise SweepError(str(exc)) from None
        from .cli import check_resolution
        try:
            check_resolution([(None, sc)])
        except ValueError as exc:
            raise SweepError(f"{path} point {i} ({where}): {exc}") from None
        pid = f"p{i:05d}-{sc.content_hash[:8]}"
        desc = {"id": pid, "group": "sweep",
                "values": {k: _axis_value(v) for k, v in zip(names, combo)}}
        if detection is not None:
            if not sc.data.get("faults"):
                raise SweepError(f"{path} point {i} ({where}): a detection sweep's point needs "
                                 "its [[faults]] (the truth); the healthy twins are added")
            from .detection import twin
            tw = scn.from_dict(twin(sc.data), f"{path} point {i} (healthy twin)")
            desc["twin"] = f"h-{tw.content_hash[:10]}"
            twins.setdefault(desc["twin"], tw)
        points.append((desc, sc))
    return {"name": name, "mode": mode, "metric": metric, "axes": names,
            "source": str(path), "detection": detection, "twins": twins}, points


def _axis_value(v):
    """A point's value of an axis as the table shows it (a whole table: its keys)."""
    if isinstance(v, dict):
        return " ".join(f"{k}={x}" for k, x in v.items())
    return v


def _column(entry: dict) -> str:
    """A diagnosis ranking entry's column name: its family, or for a kind searched over
    orders (one entry, the best order) the kind."""
    return entry["kind"] if "orders_searched" in entry else entry["family"]


def _families(sc) -> list:
    """The column names of the diagnosis in the sweep's table (what ``diagnose --gearbox``
    reports: each family, one per kind searched over orders)."""
    from epicycle.lines import diagnosis_families
    out = []
    for f in diagnosis_families(dict(sc.frequencies), sc.planets, int(sc.geometry.n_balls)):
        name = f.kinds[0] if f.searched else f.name
        if name not in out:
            out.append(name)
    return out


def line_heights(path) -> dict:
    """Each characteristic line in the carrier IAS's squared envelope spectrum
    (Blackman-Harris line spectrum, largest value within +/- 1 bin): its amplitude
    (``<line>_amp``, (rad/s)^2) and its height over the median of +/- 50 bins
    (``<line>_db``, the diagnosis' standing measure)."""
    import numpy as np

    from epicycle.dsp.envelope import envelope
    from epicycle.dsp.peaks import amplitude_at, line_spectrum
    from epicycle.simulation.output import read_attrs, read_signal
    a = read_attrs(path)
    _, x = read_signal(path, "carrier_speed")
    env = envelope(x - np.mean(x)) ** 2
    spec = line_spectrum(env, fs=float(a["fs"]), band=(1.0, 0.45 * float(a["fs"])))
    f, amp = spec.frequencies, spec.amplitude
    df = f[1] - f[0]
    out = {}
    for ln in LINES:
        fr = float(a["frequencies"][ln])
        j = int(round(fr / df))
        floor = float(np.median(amp[max(j - 50, 1):j + 51]))
        peak = float(amplitude_at(f, amp, [fr])[0])
        out[f"{ln}_amp"] = peak
        out[f"{ln}_db"] = round(20 * math.log10(peak / floor), 2) if floor > 0 else float("nan")
    return out


def analyse(spec: dict, points: list, results: Path, manifest: dict, out: Path) -> Path:
    """Write ``out/sweep.csv`` (one row per point) and the metric plot; return the CSV."""
    from epicycle.diagnose import diagnose
    rows = []
    faults, ordered = [], []
    gear_dir = out / "points"
    gear_dir.mkdir(parents=True, exist_ok=True)
    for d, sc in points:
        row = {"id": d["id"], **{k: v for k, v in d["values"].items()},
               "status": manifest.get(d["id"], {}).get("status", "missing")}
        if row["status"] == "complete":
            path = results / f"{d['id']}.h5"
            row.update(line_heights(path))
            gearbox = gear_dir / f"{d['id']}.toml"
            gearbox.write_text(sc.to_toml())
            r = diagnose(path, channel="carrier_speed", gearbox=gearbox)
            for x in r["ranking"]:
                col = _column(x)
                if col not in faults:
                    faults.append(col)
                row[f"score_{col}"] = x["score"]
                row[f"present_{col}"] = x["present"]
                if "order" in x:
                    row[f"order_{col}"] = x["order"]
                    if col not in ordered:
                        ordered.append(col)
        rows.append(row)
    cols = ["id", *spec["axes"], "status", *[f"{ln}_amp" for ln in LINES],
            *[f"{ln}_db" for ln in LINES],
            *[f"score_{f}" for f in faults], *[f"present_{f}" for f in faults],
            *[f"order_{f}" for f in ordered]]
    from .analysis import write_table
    csv_path = write_table(rows, cols, out / "sweep.csv")
    plot(spec, rows, out / "sweep.png")
    return csv_path


def plot(spec: dict, rows: list, path: Path) -> Path:
    """The metric over one axis (line) or two (map); other axes: one line per value."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    metric, axes = spec["metric"], spec["axes"]
    ok = [r for r in rows if r.get(metric, "") != ""]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    if len(axes) >= 2 and spec["mode"] == "product":
        xs = sorted({r[axes[0]] for r in ok})
        ys = sorted({r[axes[1]] for r in ok})
        grid = np.full((len(ys), len(xs)), np.nan)
        for r in ok:
            grid[ys.index(r[axes[1]]), xs.index(r[axes[0]])] = float(r[metric])
        im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
        ax.set_xticks(range(len(xs)), [_label(v) for v in xs])
        ax.set_yticks(range(len(ys)), [_label(v) for v in ys])
        ax.set_xlabel(axes[0])
        ax.set_ylabel(axes[1])
        fig.colorbar(im, ax=ax, label=metric)
        for (i, j), v in np.ndenumerate(grid):
            if np.isfinite(v):
                ax.text(j, i, f"{v:.1f}", ha="center", va="center", color="w", fontsize=8)
    else:
        xs = [r[axes[0]] for r in ok]
        if any(isinstance(v, (str, bool)) for v in xs):   # a text axis: categories
            ax.set_xticks(range(len(xs)), [_label(v) for v in xs])
            xs = list(range(len(xs)))
        ax.plot(xs, [float(r[metric]) for r in ok], "o-")
        ax.set_xlabel(axes[0])
        ax.set_ylabel(metric)
        ax.grid(alpha=0.3)
    ax.set_title(f"sweep {spec['name']}: {metric}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _label(v) -> str:
    return f"{v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)


MARKER = ".epicycle-sweep"
"""A file in a sweep's output folder naming the sweep that wrote its table and plot."""


def check_outputs(out: Path, source: str, force: bool) -> None:
    """Refuse to replace a ``sweep.csv``/``sweep.png`` that this sweep did not write
    (no marker, or another sweep's), unless ``--force``."""
    mine = (out / MARKER).read_text().strip() if (out / MARKER).is_file() else None
    for name in ("sweep.csv", "sweep.png", "detection.csv", "detection.png"):
        if (out / name).exists() and mine != str(Path(source).resolve()) and not force:
            raise ValueError(f"-o {out}: {name} exists and was not written by this sweep "
                             f"({'written by ' + mine if mine else 'not by epicycle sweep'}); "
                             "choose another -o or pass --force to replace it")


def cmd_sweep(args) -> int:
    from .cli import check_run_args
    from .runner import run_study
    check_run_args(args)
    spec, points = load_sweep(args.sweep)
    out = Path(args.output)
    check_outputs(out, spec["source"], args.force)
    results = out / "results"
    twins = [({"id": tid, "group": "healthy twin"}, sc) for tid, sc in spec["twins"].items()]
    manifest = run_study(points + twins, results, workers=args.workers,
                         scheduler=args.scheduler, progress=not args.quiet)
    (out / MARKER).write_text(str(Path(spec["source"]).resolve()) + "\n")
    csv_path = analyse(spec, points, results, manifest, out)
    failed = [k for k, v in manifest.items() if v["status"] != "complete"]
    print(f"sweep {spec['name']}: {len(points) + len(twins) - len(failed)}/"
          f"{len(points) + len(twins)} runs complete; table {csv_path}, plot {out / 'sweep.png'}")
    if spec["detection"] is not None:
        from . import detection as det
        ok = [(d, sc) for d, sc in points if manifest.get(d["id"], {}).get("status") == "complete"
              and manifest.get(d["twin"], {}).get("status") == "complete"]
        rows = det.run(spec, ok, spec["twins"], results, out, workers=args.workers,
                       progress=not args.quiet)
        det.write(rows, spec["axes"], out / "detection.csv")
        det.plot(det.read(out / "detection.csv"), spec["detection"]["channels"],
                 out / "detection.png",
                 next((a for a in spec["axes"] if a.startswith("faults[") and "." not in a),
                      None))
        print(f"detection: {len(rows)} conditions of {len(ok)} points; table "
              f"{out / 'detection.csv'}, plot {out / 'detection.png'}")
    for k in failed:
        print(f"  failed: {k}: {manifest[k].get('message', manifest[k]['status'])}")
    return 1 if failed else 0


def register(sub):
    p = sub.add_parser("sweep", help="a parameter sweep over a base scenario (SWEEP.toml)")
    p.add_argument("sweep", help="sweep file (TOML: [sweep] base, mode, metric; [axes])")
    p.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes")
    p.add_argument("--scheduler", help="address of an existing Dask scheduler")
    p.add_argument("-o", "--output", default="sweep", help="output folder")
    p.add_argument("--force", action="store_true",
                   help="replace a sweep.csv/sweep.png in -o that this sweep did not write")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_sweep)
