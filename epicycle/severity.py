"""The size of a present fault, from its line power against the simulator at the
record's operating point (``epicycle diagnose --severity``, issue 22 item 3).

The method, for one present family of a planetary diagnosis with ``--gearbox``:

1. **The feature** (:mod:`epicycle.dsp.linepower`): the family's *line power* in the
   diagnosis's own squared envelope spectrum, at its confirming lines: for each line the
   power of the bins within :data:`LINE_BINS` of it less the noise power under them (the median of the bins
   within :data:`BACKGROUND_BINS` of it, the lines' own :data:`GUARD_BINS` left out,
   over the expected median of as many unit exponentials, :func:`expected_median`: the
   power of a spectrum bin of noise is exponentially distributed), summed over the
   lines.  Subtracting the
   noise mean makes the sum an unbiased estimate of the lines' power under additive noise
   (the squared envelope's signal-noise cross terms have no mean at a line); its
   variance is ``sum(2 a_i^2 s_i^2 + s_i^4)`` per bin (line power ``a_i^2``, noise power
   ``s_i^2``: a line plus complex Gaussian noise), times :data:`NOISE_CORRELATION` for
   the neighbouring bins of a line.
2. **The calibration curve**: the record's machine (the ``--gearbox`` scenario, run at
   the record's carrier speed, sampling rate and length, noise-free) simulated without
   the fault and with it at each value of the kind's :class:`SeveritySpec
   <epicycle.model.features.SeveritySpec>` grid, the kind's other keys at the spec's
   ``assumes`` (a spall's width, where an inner-race spall sits) and the family's own
   values (its gear, its estimated order); each run through the *same* pipeline as the
   record (the linear-prediction filter the diagnosis fitted, on the reference or on the
   record, applied unchanged; the same steps) and its line power read at the same lines.
   The runs are cached (:func:`calibration_dir`, one HDF5 result per run, keyed by the
   run's scenario and the compiled variant's source key): built on the first call, read
   afterwards.
3. **The estimate**: the record's line power on the curve (:func:`invert`: monotone
   cubic in the logs of size and power), its 95 %
   interval the curve's values at the line power +/- 1.96 of its standard deviation
   (``interval_95_noise``), widened by the curve's own error (:func:`curve_error`, each
   grid point read back from the others; ``curve_error``) in quadrature
   (``interval_95``).
   Below the healthy machine's line power the estimate is 0; above the curve's largest
   size it is only a lower bound (``estimate`` None, ``interval_95[1]`` None).

What the estimate assumes (said in its ``assumes`` and ``note``): the scenario's machine,
load and sensor; the kind's assumed values (``SeveritySpec.assumes``); the family's order
and gear.  The noise and the curve's read-back error enter the interval; the model's own
error (a measured machine's damping, transfer path and load) does not, so on a measured
record the interval is a lower bound of the uncertainty.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

from epicycle.dsp.linepower import (  # noqa: F401  (the feature, read here and in tests)
    BACKGROUND_BINS,
    GUARD_BINS,
    LINE_BINS,
    NOISE_CORRELATION,
    expected_median,
    line_power,
)

Z95 = 1.959963984540054
"""The two-sided 95 % point of the normal distribution."""
FORMAT = 1
"""Version of the cached calibration runs (part of their key)."""


def calibration_dir() -> Path:
    """Where calibration runs are cached: ``calibration/`` in the compiled variants' folder
    (:func:`epicycle.codegen.paths.generated_dir`, ``$EPICYCLE_GENERATED_DIR``)."""
    from epicycle.codegen.paths import generated_dir
    return generated_dir() / "calibration"


# --- the calibration --------------------------------------------------------------------

def calibration_table(kind, spec, values: dict, size: float) -> dict:
    """The ``[[faults]]`` table a calibration run simulates: the family's structural part
    and order (``values``), the spec's ``assumes``, ``spec.key = size``; planet 1 for a
    fault on a planet."""
    keys = {k.name: k for k in kind.keys}
    table = {"kind": kind.name}
    sk = kind.structural_key()
    if sk is not None and sk.name in values:
        table[sk.name] = values[sk.name]
    if "order" in values and "order" in keys:
        table["order"] = float(values["order"])
    table.update(spec.assumes)
    table[spec.key] = float(size)
    part = table.get(sk.name) if sk is not None else None
    if kind.target == "bearing" or part == "planet":
        table["planet"] = 1
    missing = [k for k, key in keys.items() if key.required and k not in table]
    if missing:
        raise ValueError(f"fault kind {kind.name!r}: its severity spec gives no value for the "
                         f"required key {missing[0]!r} (SeveritySpec.assumes)")
    return table


def calibration_data(sc, table: dict | None, *, fs: float, n: int, f_c: float,
                     carry: tuple = ()) -> dict:
    """The scenario sections of one calibration run: the gearbox ``sc`` at carrier speed
    ``f_c`` (Hz; the outer race's speed scaled to it), recording ``n`` samples at ``fs``
    noise-free, with the one fault ``table`` (or none).  ``carry``: kinds the run's
    variant compiles in beside the scenario's ``[model] kinds`` (an ``all-faults``
    variant that lists its kinds), so that a kind the record's gearbox file does not
    compile is calibrated, and its healthy run taken, on one variant that carries it
    (the eccentric planet beside the detection sweep's kinds: a member the diagnosis
    weighs, docs/results.md item 21)."""
    data = copy.deepcopy(sc.data)
    data.pop("base", None)
    model = data.get("model", {})
    if carry and model.get("variant") == "all-faults" and "kinds" in model:
        model["kinds"] = list(model["kinds"]) + [k for k in carry if k not in model["kinds"]]
    f_sc = sc.frequencies["f_c"]
    op = data["operating"]
    op["outer_race_speed"] = float(op["outer_race_speed"]) * f_c / f_sc
    sim = data["simulation"]
    sim.update(duration=n / fs, fs=float(fs))
    sim.pop("noise_snr_db", None)   # noise-free: the record's noise is in its line power's spread
    data["faults"] = [] if table is None else [dict(table)]
    data["scenario"] = {"name": "severity_calibration",
                        "description": "severity calibration run (epicycle.severity)"}
    return data


def _key(data: dict, variant_key: str) -> str:
    text = json.dumps({"format": FORMAT, "data": data, "variant": variant_key},
                      sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


_VARIANT_KEYS: dict = {}
"""The variant source key of each model's options, computed once in a process (walking
the sources' imports took 0.014 s a call, 40 % of a cached diagnosis with ``--matched``
that reads 70 templates).  A source edited under a running process is not seen, as the
compiled kernel it loaded is not reloaded either."""


def _variant_key(sc) -> str:
    from epicycle.codegen.variants import variant_name
    from epicycle.simulation import scenario as scn
    opts = scn.options(sc)
    k = json.dumps(opts.as_dict(), sort_keys=True, default=repr)
    if k not in _VARIANT_KEYS:
        _VARIANT_KEYS[k] = variant_name(opts)[1]
    return _VARIANT_KEYS[k]


def _run(sc) -> Path:
    """The cached result file of a calibration run, the validated scenario ``sc``
    (simulated when missing)."""
    from epicycle.simulation.run import simulate
    vkey = _variant_key(sc)
    folder = calibration_dir()
    path = folder / f"{_key(sc.data, vkey)}.h5"
    if path.exists():
        return path
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / f".{path.stem}.{os.getpid()}.tmp.h5"
    tmp.unlink(missing_ok=True)
    try:
        simulate(sc, tmp, progress=False)
        os.replace(tmp, path)   # atomic: a reader never sees half a file
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _grid(kind, spec, sc, values, fs, n, f_c):
    """``[(size, Scenario)]`` of the grid values the scenario's rules take (validated
    once, here), and ``[(size, reason)]`` of those they refuse."""
    from epicycle.simulation import scenario as scn
    ok, refused = [], []
    for s in spec.grid:
        data = calibration_data(sc, calibration_table(kind, spec, values, s), fs=fs, n=n,
                                f_c=f_c, carry=(kind.name,))
        try:
            ok.append((s, scn.from_dict(data, "severity calibration")))
        except ValueError as exc:
            refused.append((s, " ".join(str(exc).split(": ")[1:]) or str(exc)))
    return ok, refused


def estimate(sc, family, *, signal_power: float, signal_variance: float, n_lines: int,
             feature, fs: float, n: int, f_c: float, channel: str,
             progress: bool = True, kind: str | None = None,
             feature_name: str = "line_power") -> dict:
    """The severity entry of one present family (module docstring).

    Parameters
    ----------
    sc : epicycle.simulation.scenario.Scenario
        The record's gearbox.
    family : epicycle.lines.DiagnosisFamily
    signal_power, signal_variance : float
        The record's line power and its variance (:func:`line_power`).
    n_lines : int
        How many lines the record's power was read at.
    feature : callable
        ``feature(x) -> (power, variance, lines)`` of a calibration signal (the record's
        pipeline with its fitted filter, at where the calibration puts those lines: the
        catalogue's positions at ``f_c``).
    fs, n, f_c, channel
        The record's sampling rate (Hz), length, carrier speed (Hz) and the simulated
        channel it corresponds to.
    kind : str, optional
        Which of the family's kinds to size (default its first; several kinds make the
        lines of some families: an eccentric planet's and a cracked planet tooth's).
    feature_name : str
        What the feature is, the output's name for it: ``"line_power"`` (default), or
        ``"template_scale"`` for a fault the model-matched stage found
        (:func:`epicycle.dsp.linepower.matched_scale`: the record's change over its
        reference relative to the template run's, whose ``feature`` reads each run's
        on the same bins; 1 at the template's size).
    """
    from epicycle.model import features
    if kind is not None and kind not in family.kinds:
        raise ValueError(f"kind = {kind!r} is not one of the family's kinds {family.kinds}")
    kind = features.get(kind or family.kinds[0])
    spec = kind.severity_spec(sc.data)
    if spec is None:
        return {"key": None, "reason": f"fault kind {kind.name!r} declares no severity "
                "(FeatureKind.severity, docs/extending.md)"}
    unit = kind.key(spec.key).unit
    values = dict(family.values)
    try:
        grid, refused = _grid(kind, spec, sc, values, fs, n, f_c)
    except ValueError as exc:
        return {"key": spec.key, "unit": unit, "reason": str(exc)}
    if not grid:
        return {"key": spec.key, "unit": unit, "reason": "the scenario's rules refuse every "
                f"calibration value of {spec.key}: " + "; ".join(r for _, r in refused)}
    from epicycle.simulation import scenario as scn
    from epicycle.simulation.output import read_signal as read_result
    healthy = scn.from_dict(calibration_data(sc, None, fs=fs, n=n, f_c=f_c,
                                             carry=(kind.name,)), "severity calibration")
    runs = [(0.0, healthy)] + grid
    curve = []
    bar = _bar(len(runs), f"severity {family.name}", progress)
    try:
        for s, run_sc in runs:
            path = _run(run_sc)
            _, x = read_result(path, channel)
            power, _, _ = feature(np.asarray(x, dtype=float))
            curve.append((float(s), float(power), str(path)))
            bar.update(1)
    finally:
        bar.close()
    sizes = [c[0] for c in curve]
    powers = [c[1] for c in curve]
    fn = str(feature_name)
    out = {"key": spec.key, "unit": unit, "kind": kind.name, "feature": fn,
           fn: signal_power, f"{fn}_sigma": math.sqrt(max(signal_variance, 0.0)),
           "lines" if fn == "line_power" else "bins": n_lines,
           "curve": [{"value": s, fn: p} for s, p in zip(sizes, powers)],
           "assumes": {**calibration_table(kind, spec, values, 0.0), "channel": channel,
                       "carrier_rpm": 60.0 * f_c,
                       "load_torque": sc.data["operating"]["load_torque"]},
           "note": spec.note, "calibration": [c[2] for c in curve]}
    out["assumes"].pop(spec.key)
    if len(family.kinds) > 1:
        others = [k for k in family.kinds if k != kind.name]
        out["note"] += (f"; the family's lines are also {', '.join(others)}'s: sized as "
                        f"{kind.name}")
    if refused:
        out["left_out"] = [{"value": s, "reason": r} for s, r in refused]
    top = _rising(powers)
    if top < len(powers) - 1:
        out["note"] += (f"; the {fn.replace('_', ' ')} stops growing with {spec.key} beyond "
                        f"{sizes[top]:.4g} {unit}: the curve is read to there")
    sizes, powers = sizes[:top + 1], powers[:top + 1]
    if top == 0:
        out.update(estimate=None, interval_95=[None, None],
                   reason=f"the {fn.replace('_', ' ')} does not grow with {spec.key}: no size "
                   "can be read")
        return out
    sigma = out[f"{fn}_sigma"]
    est = invert(signal_power, sizes, powers)
    lo = invert(signal_power - Z95 * sigma, sizes, powers)
    hi = invert(signal_power + Z95 * sigma, sizes, powers)
    out["estimate"] = est
    # a lower end above the curve's top is only known to be at least that size
    out["interval_95_noise"] = [lo if lo is not None else sizes[-1], hi]
    err = curve_error(sizes, powers)
    out["curve_error"] = err
    out["interval_95"] = widen(est, out["interval_95_noise"], err)
    if est is None:
        out["reason"] = (f"the {fn.replace('_', ' ')} is above the calibration's at {spec.key} = "
                         f"{sizes[-1]:.4g} {unit}: the size is at least the interval's lower "
                         "end")
    return out


def template(sc, family, kind: str, *, fs: float, n: int, f_c: float, channel: str,
             progress: bool = True, size: float | None = None, carry: bool = False):
    """``(change, healthy, size, key)``: what the kind ``kind`` of ``family`` is predicted to
    add to the raw power spectrum of the record's channel (the calibration run at the
    middle value ``size`` of the kind's :class:`SeveritySpec` grid, or at ``size``, one
    of the grid's values, less the healthy run; both cached like the severity's, the
    same runs as its calibration curve), and the healthy run's power spectrum: the
    template of :func:`epicycle.dsp.linepower.matched_power_test`.  A ValueError naming
    the rule where the kind declares no severity or the scenario's rules refuse the run
    (a kind the scenario's variant does not carry, unless ``carry``: both runs then on
    the variant that carries it too, :func:`calibration_data`)."""
    from epicycle.model import features
    from epicycle.simulation import scenario as scn
    k = features.get(kind)
    spec = k.severity_spec(sc.data)
    if spec is None:
        raise ValueError(f"fault kind {kind!r} declares no severity (FeatureKind.severity)")
    extra = (kind,) if carry else ()
    if size is None:
        size = float(spec.grid[len(spec.grid) // 2])
    elif not any(abs(float(size) - g) <= 1e-12 * abs(g) for g in spec.grid):
        raise ValueError(f"size = {size!r} is not on fault kind {kind!r}'s calibration grid "
                         f"{tuple(spec.grid)} ({spec.key})")
    else:
        size = float(size)
    fault = scn.from_dict(calibration_data(sc, calibration_table(k, spec, dict(family.values),
                                                                 size),
                                           fs=fs, n=n, f_c=f_c, carry=extra),
                          "template run")
    healthy = scn.from_dict(calibration_data(sc, None, fs=fs, n=n, f_c=f_c, carry=extra),
                            "template run")
    bar = _bar(2, f"template {family.name} ({kind})", progress)
    spectra = []
    try:
        for run_sc in (fault, healthy):
            path = _run(run_sc)
            spectra.append(_power(str(path), path.stat().st_mtime_ns, channel, float(fs)))
            bar.update(1)
    finally:
        bar.close()
    return spectra[0] - spectra[1], spectra[1], size, spec.key


@functools.lru_cache(maxsize=160)
def _power(path: str, mtime_ns: int, channel: str, fs: float):
    """The raw power spectrum of one cached run's channel, kept in the process (a detection
    sweep reads the same templates for every trial of a record: 0.33 s each time before;
    160 of them, 0.64 MB each for an 8 s record at 20 kHz, 100 MB: a record's templates
    of the tooth faults, the spalls, the orders the order test tries and the inner
    race's 30 members with up to 6 of them at 5 more sizes, the member test's);
    keyed by the file's modification time too, so a rewritten run is read again."""
    from epicycle.dsp.envelope import amplitude_spectrum
    from epicycle.simulation.output import read_signal as read_result
    _, x = read_result(Path(path), channel)
    p = amplitude_spectrum(np.asarray(x, dtype=float), fs=fs)[1] ** 2
    p.setflags(write=False)
    return p


def from_record(x, *, fs: float, sc, family, lines_hz, steps: dict, reference=None,
                channel: str = "carrier_speed", f_c: float | None = None,
                progress: bool = True, kind: str | None = None) -> dict:
    """The severity of ``family`` in the record ``x`` read at the lines ``lines_hz`` (Hz;
    e.g. the family's catalogue lines, :attr:`~epicycle.lines.DiagnosisFamily.lines_hz`),
    without a diagnosis deciding it is present: the record through the planetary
    diagnosis's pipeline (linear prediction fitted on ``reference`` if given, else on
    ``x``; ``steps`` the pipeline's, :func:`epicycle.diagnose.default_steps` ``(True)``
    for a planetary gearbox), then
    :func:`estimate`.  ``f_c`` (Hz) defaults to the scenario's carrier speed.  On a healthy
    record the estimate should be 0 with an interval from 0 (the control of
    ``python -m epicycle.study.experiments severity``)."""
    from epicycle.dsp.pipeline import benchmark
    x = np.asarray(x, dtype=float)
    res = benchmark(x, fs=fs, lp=True, reference=reference, **steps)
    model = res.lp.model
    lines = [float(h) for h in lines_hz]
    power, var, n_lines = line_power(res.frequencies, res.squared_spectrum, lines)

    def feature(y):
        r = benchmark(y, fs=fs, lp=lambda s: model.residual(s), **steps)
        return line_power(r.frequencies, r.squared_spectrum, lines)

    return estimate(sc, family, signal_power=power, signal_variance=var,
                    n_lines=n_lines, feature=feature, fs=fs,
                    n=x.size, f_c=sc.frequencies["f_c"] if f_c is None else f_c,
                    channel=channel, progress=progress, kind=kind)


def curve_error(sizes, powers) -> float | None:
    """The calibration curve's own error, relative (a standard deviation of the log of
    the size): each interior point of its log-log part left out and read back from the
    rest (:func:`invert`), the root mean square of the log ratios.  The point's
    neighbours are then twice the grid's spacing apart, so this overstates the error of
    the curve through every point; it stands for the errors the noise does not make (the
    interpolation, the record's deterministic difference from the calibration run, the
    line set), which held the noise-only interval from the truth in 14 of 60 spall trials
    and every ball waviness trial (docs/results.md, "Severity").  None with fewer than
    three points of positive size."""
    sizes = [float(v) for v in sizes]
    powers = [float(v) for v in powers]
    start = 1 if sizes and sizes[0] == 0.0 else 0
    idx = list(range(start + 1, len(sizes) - 1))
    if len(sizes) - start < 3 or not idx:
        return None
    logs = []
    for j in idx:
        rest_s = sizes[start:j] + sizes[j + 1:]
        rest_p = powers[start:j] + powers[j + 1:]
        back = invert(powers[j], rest_s, rest_p)
        if back is None or back <= 0.0:
            continue
        logs.append(math.log(back / sizes[j]))
    if not logs:
        return None
    return float(math.sqrt(sum(v * v for v in logs) / len(logs)))


def widen(estimate, interval, error) -> list:
    """The noise's 95 % interval ``[lo, hi]`` around ``estimate`` with the curve's relative
    ``error`` (:func:`curve_error`) added in quadrature to each side's log half-width;
    unchanged where there is no estimate, no error or an end at 0 or unbounded."""
    lo, hi = interval
    if estimate is None or not estimate or error is None:
        return [lo, hi]
    e = Z95 * float(error)

    def side(end, sign):
        if end is None or end <= 0.0:
            return end
        d = abs(math.log(end / estimate))
        return float(estimate * math.exp(sign * math.sqrt(d * d + e * e)))
    return [side(lo, -1.0), side(hi, 1.0)]


def _rising(powers) -> int:
    """Index of the last point of the curve's first rising run (the curve is read to it)."""
    top = 0
    for i in range(1, len(powers)):
        if powers[i] <= powers[top]:
            break
        top = i
    return top


def invert(power: float, sizes, powers) -> float | None:
    """The size at which the (increasing) curve ``powers(sizes)`` reaches ``power``: a
    monotone cubic (``scipy.interpolate.PchipInterpolator``) through the log of the size
    against the log of the power, which a power law (line power ~ size^q, q about 2 for a
    linear response, more for a spall the balls start to drop into) makes straight; from
    a healthy first point (size 0), or any first points whose power is not positive (the
    noise-corrected power of a small size can be), to the first positive one, linear in
    the root of the power.  0 below the curve's first point, None above its last."""
    from scipy.interpolate import PchipInterpolator
    sizes = np.asarray(sizes, dtype=float)
    powers = np.asarray(powers, dtype=float)
    if power <= powers[0]:
        return float(sizes[0])
    if power > powers[-1]:
        return None
    # the log-log part starts at the first point of positive size and power (the curve
    # rises, so every later point is one too)
    start = next((i for i in range(sizes.size) if sizes[i] > 0.0 and powers[i] > 0.0),
                 sizes.size - 1)
    if start and power <= powers[start]:
        r = np.sqrt(np.maximum(powers[:start + 1], 0.0))
        return float(np.interp(math.sqrt(max(power, 0.0)), r, sizes[:start + 1]))
    lp, ls = np.log(powers[start:]), np.log(sizes[start:])
    if lp.size == 1:
        return float(sizes[start])
    return float(np.exp(PchipInterpolator(lp, ls)(math.log(power))))


def _bar(total, what, progress):
    from tqdm import tqdm
    return tqdm(total=total, desc=what, unit="run", file=sys.stderr, disable=not progress,
                leave=False)


def record_channels(data: dict) -> list:
    """The one-dimensional signals a scenario's result records (the channels a
    calibration can be read on; simulation/output.py)."""
    out = ["carrier_speed", "ring_acceleration_x", "ring_acceleration_y",
           "housing_force_x", "housing_force_y"]
    if data["model"].get("housing"):
        out += ["housing_acceleration_x", "housing_acceleration_y"]
    return out + [f"sensor_{s['name']}" for s in data.get("sensors", [])]


def calibration_channel(data: dict, record_channel, given, frame: str) -> str:
    """The simulated channel a record corresponds to: ``given`` (``--calibration-channel``),
    else the record's own channel name when the scenario records it, else the carrier IAS
    for a carrier-frame record and the scenario's one sensor for a fixed-frame one; a
    one-line error otherwise."""
    known = record_channels(data)
    if given is not None:
        if given not in known:
            raise ValueError(f"--calibration-channel {given!r} is not a channel the gearbox "
                             f"scenario records ({known})")
        return given
    if record_channel in known:
        return record_channel
    if frame == "carrier":
        return "carrier_speed"
    sensors = [c for c in known if c.startswith("sensor_")]
    if len(sensors) == 1:
        return sensors[0]
    raise ValueError(f"--severity: the record's channel {record_channel!r} is not one the "
                     f"gearbox scenario records; name the one it corresponds to with "
                     f"--calibration-channel (one of {known})")
