"""Run a scenario: validate, build, equilibrium, run-in, record, write HDF5.

:func:`simulate` is what ``epicycle simulate SCENARIO.toml -o run.h5`` calls.  All
checks happen before any build or integration; a failure during the run writes what was
recorded, marked ``complete = False`` with the time reached, and raises.
"""

from __future__ import annotations

import time
from functools import lru_cache
from pathlib import Path

import numpy as np

import epicycle

from . import recording
from . import scenario as scn
from .integrate import SimulationError, integrate, kinematic_state, likely_cause, static_equilibrium
from .output import add_noise, planet_forces, signals_from_states, write_result


@lru_cache(maxsize=8)
def _system(opts):
    from epicycle.model import build as build_model
    return build_model(opts)


def prepare(sc: scn.Scenario, variant: str | None = None, build: bool = True):
    """Options, values, tables, the compiled model and the parameter vector.

    Every numeric value is checked by the model's components (spall depth, waviness
    order, masses ...) before the compiled model is built or loaded.
    """
    from epicycle.codegen.variants import get_variant

    opts = scn.options(sc, variant)
    values, tables = scn.to_model(sc, opts)
    system = _system(opts)
    known = system.parameters()
    unknown = sorted(set(sc.data["parameters"]) - set(known))
    if unknown:
        raise scn.ScenarioError(f"{sc.source}: parameters.{unknown[0]} is not a parameter of the "
                                f"model{scn._nearest(unknown[0], known)} (see "
                                "docs/derived/coordinates.md)")
    values = {k: v for k, v in values.items() if k in known}
    try:
        system.check_values(values, tables)
    except ValueError as exc:
        raise scn.ScenarioError(f"{sc.source}: {exc}") from None
    model = get_variant(opts) if build else None
    p = model.pack(values, tables) if model is not None else None
    return opts, values, tables, model, p


def frequencies(sc: scn.Scenario) -> dict:
    """Characteristic frequencies of the scenario (Hz), keys as ``epicycle frequencies``."""
    return dict(sc.frequencies)   # derived once, when the scenario was validated


def recording_plan(model, p, y0, fs: float, oversample) -> dict:
    """Internal rate and anti-alias filter of a run (see :mod:`.recording`).

    ``oversample = "auto"`` takes the smallest factor for which nothing below the highest
    natural frequency of the model linearised at ``y0`` folds into the output band.
    """
    f_top = recording.highest_natural_frequency(model.jac(0.0, y0, p))
    q = recording.oversampling_factor(f_top, fs) if oversample == "auto" else int(oversample)
    filt = recording.design(q)
    return {"filter": filt, "q": q, "f_top": f_top, "margin": filt.half / fs,
            "info": {"fs": float(fs), "oversample": q, "internal_rate": float(q * fs),
                     "highest_natural_frequency": f_top, "filter": filt.description,
                     "taps": int(filt.taps.size),
                     "stopband_attenuation_db": recording.achieved_attenuation_db(filt)}}


def simulate(sc: scn.Scenario, out_path, *, duration: float | None = None, progress: bool = True,
             variant: str | None = None, save_state: bool = False, integrator: str | None = None,
             rtol: float | None = None, force: bool = False,
             allow_aliasing: bool | None = None):
    """Simulate ``sc`` and write ``out_path``; returns the path.

    Parameters
    ----------
    duration, integrator, rtol : optional
        Override ``simulation.duration`` (s), ``.integrator`` and ``.rtol``; they go
        through the same rules as the scenario's keys.
    variant : {"minimal", "all-faults"}, optional
        Which compiled variant runs the scenario (see :func:`scenario.options`).
    force : bool
        Replace ``out_path`` if it exists (never when it is the scenario file itself).

    A run that fails writes what it recorded to :func:`epicycle.files.partial_path`
    (``run.partial.h5``), marked ``complete = False``, and leaves ``out_path`` as it was.
    """
    from epicycle.files import check_output_file, partial_path
    over = {k: v for k, v in (("duration", duration), ("integrator", integrator),
                              ("rtol", rtol), ("allow_aliasing", allow_aliasing))
            if v is not None}
    if over:
        try:
            sc = sc.with_overrides(simulation=over)
        except scn.ScenarioError as exc:
            flags = ", ".join(f"--{k.replace('_', '-')} {v!r}" for k, v in over.items())
            raise scn.ScenarioError(f"{flags}: {exc}") from None
    if variant is not None and variant not in scn.VARIANTS:
        raise scn.ScenarioError(f"--variant {variant!r} must be one of {scn.VARIANTS}")
    out_path = check_output_file(out_path, inputs=[sc.source], force=force)
    sim = dict(sc.data["simulation"])
    opts, values, tables, model, p = prepare(sc, variant)
    t_wall = time.perf_counter()
    run_in, dur, fs = sim["run_in"], sim["duration"], sim["fs"]
    y_kin = kinematic_state(model, values)
    y_eq, _ = static_equilibrium(model, p, y_kin)
    plan = recording_plan(model, p, y_eq, fs, sim["oversample"])
    q, half = plan["q"], plan["filter"].half
    # output samples n = 0..n_out-1 at run_in + n/fs; the filter needs `half` output
    # periods of internal samples on each side, so the run starts early enough (from a
    # static equilibrium at that time) and ends that much after the record
    n_out = int(round(dur * fs))
    t_first = run_in - half / fs
    t_start = min(0.0, t_first)
    y0, eq = (y_eq, _) if t_start == 0.0 else static_equilibrium(model, p, y_kin, t0=t_start)
    n_int = (n_out - 1 + 2 * half) * q + 1
    t_int = t_first + np.arange(n_int) / (q * fs)
    sensors = sc.data.get("sensors", [])
    static = None
    if sensors:   # each planet's static force (carrier frame): the sensors see the rest
        eq_out = model.outputs(0.0, y_eq, p)
        static = [(float(fx[0]), float(fy[0]), float(np.atleast_1d(fs_)[0])) for fx, fy, fs_
                  in planet_forces(model, {n: np.atleast_1d(v)
                                           for n, v in zip(model.output_names, eq_out)}, p)]
    recorder = recording.SignalRecorder(
        lambda t, ys: signals_from_states(model, t, ys, p, sensors, static), plan["filter"],
        n_out, keep_state=save_state)
    snr = sim.get("noise_snr_db")

    def finished():  # the decimated signals, with the measurement noise if asked for
        signals, state = recorder.result()
        if snr is not None:
            signals = add_noise(signals, snr, sim["seed"])
        return signals, state

    attrs = {"package_version": epicycle.__version__, "scenario_name": sc.name,
             "scenario_hash": sc.content_hash, "scenario_toml": sc.to_toml(),
             "model_hash": model.meta["code_hash"], "module": model.meta["module"],
             "model_options": opts.as_dict(), "fs": float(fs), "run_in": float(run_in),
             "duration": float(dur), "equilibrium": eq, "frequencies": frequencies(sc),
             "recording": plan["info"], "noise_snr_db": "none" if snr is None else float(snr),
             "seed": int(sim["seed"])}
    t_out = run_in + np.arange(n_out) / fs
    try:
        res = integrate(model, p, y0, t_start=t_start, t_end=float(t_int[-1]), t_record=t_int,
                        sink=recorder, method=sim["integrator"], rtol=sim["rtol"],
                        chunk=sim["chunk"], progress=progress,
                        max_step=sim.get("max_step"))
    except KeyboardInterrupt:   # keep what was recorded, beside the target
        signals, state = finished()
        n = recorder.samples
        attrs.update(complete=False, message="interrupted (Ctrl-C)",
                     t_reached=float(t_out[n - 1]) if n else float(t_start), integrator={})
        write_result(partial_path(out_path), t=t_out[:n] - run_in, signals=signals,
                     attrs=attrs, state=state if save_state else None,
                     state_names=model.states if save_state else None)
        raise
    except SimulationError as exc:
        part = exc.result
        cause = likely_cause(model, recorder.last_state if recorder.last_state is not None
                             else y0)
        signals, state = finished()
        n = recorder.samples
        attrs.update(complete=False, message=f"{exc}; likely cause: {cause}",
                     t_reached=float(part.stats.get("t_reached", 0.0)), integrator=part.stats)
        part_path = partial_path(out_path)
        write_result(part_path, t=t_out[:n] - run_in, signals=signals, attrs=attrs,
                     state=state if save_state else None,
                     state_names=model.states if save_state else None)
        raise SimulationError(f"{sc.name}: {exc}; likely cause: {cause}. The {n} "
                              f"samples recorded up to there are in {part_path} "
                              f"(complete = False); {out_path} was not written", part) from None
    res.stats["wall_total_s"] = time.perf_counter() - t_wall
    attrs.update(complete=True, message=res.message, t_reached=float(res.stats["t_reached"]),
                 integrator=res.stats)
    signals, state = finished()
    if recorder.samples != n_out:  # pragma: no cover - a bookkeeping error, never expected
        raise RuntimeError(f"recorder produced {recorder.samples} of {n_out} samples")
    bad = {k: v for k, v in signals.items() if not np.all(np.isfinite(np.asarray(v[0])))}
    if bad:   # a record with an overflowed sample is never marked complete
        name, (x, *_) = next(iter(bad.items()))
        i = int(np.argmax(~np.isfinite(np.asarray(x))))
        attrs.update(complete=False, message=f"signal {name} holds non-finite samples (the "
                     f"first at t = {t_out[i]:.6g} s)")
        part_path = partial_path(out_path)
        write_result(part_path, t=t_out - run_in, signals=signals, attrs=attrs,
                     state=state if save_state else None,
                     state_names=model.states if save_state else None)
        raise SimulationError(f"{sc.name}: signal {name} holds {int(np.count_nonzero(~np.isfinite(x)))}"
                              f" non-finite samples (the first at t = {t_out[i]:.6g} s: an overflow; "
                              f"check the values that scale it, e.g. a sensor's mass); the record "
                              f"is in {part_path} (complete = False); {out_path} was not written",
                              res) from None
    return write_result(out_path, t=t_out - run_in, signals=signals, attrs=attrs,
                        state=state if save_state else None,
                        state_names=model.states if save_state else None)


def simulate_file(path, out_path, **kw) -> Path:
    return simulate(scn.load(path), out_path, **kw)
