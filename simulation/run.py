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
from epicycle.kinematics import planetary_frequencies

from . import scenario as scn
from .integrate import SimulationError, integrate, kinematic_state, likely_cause, static_equilibrium
from .output import signals_from_states, write_result


@lru_cache(maxsize=8)
def _system(opts):
    from epicycle.model import build as build_model
    return build_model(opts)


def prepare(sc: scn.Scenario, variant: str | None = None, build: bool = True):
    """Options, values, tables, the compiled model and the parameter vector.

    Every numeric value is checked by the model's components (spall depth, waviness
    order, masses ...) before the compiled model is built or loaded.
    """
    from epicycle.codegen.build import get_variant

    opts = scn.options(sc, variant)
    values, tables = scn.to_model(sc, opts)
    system = _system(opts)
    known = system.parameters()
    unknown = sorted(set(sc.data["parameters"]) - set(known))
    if unknown:
        raise scn.ScenarioError(f"{sc.source}: [parameters] {unknown} are not parameters of the "
                                f"model (see docs/derived/coordinates.md)")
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
    d = sc.data
    g = d["gearbox"]
    geo = scn.geometry(d["bearing"])
    omega_c = d["operating"]["outer_race_speed"] * g["z_planet"] / g["z_ring"]
    f = planetary_frequencies(omega_c / (2 * np.pi), g["z_ring"], g["z_planet"], geo.d_ball,
                              geo.d_pitch, geo.n_balls, geo.contact_angle)
    return f.as_dict()


def simulate(sc: scn.Scenario, out_path, *, duration: float | None = None, progress: bool = True,
             variant: str | None = None, save_state: bool = False, integrator: str | None = None,
             rtol: float | None = None):
    """Simulate ``sc`` and write ``out_path``; returns the path.

    Parameters
    ----------
    duration : float, optional
        Recorded length (s), overriding ``simulation.duration``.
    variant : {"minimal", "all-faults"}, optional
        Which compiled variant runs the scenario (see :func:`scenario.options`).
    """
    sim = dict(sc.data["simulation"])
    if duration is not None:
        if not (isinstance(duration, (int, float)) and np.isfinite(duration) and duration > 0):
            raise scn.ScenarioError(f"--duration {duration!r} must be a positive number of seconds")
        sim["duration"] = float(duration)
    if integrator is not None:
        if integrator not in scn.INTEGRATORS:
            raise scn.ScenarioError(f"integrator {integrator!r} must be one of {scn.INTEGRATORS}")
        sim["integrator"] = integrator
    if rtol is not None:
        sim["rtol"] = float(rtol)
    opts, values, tables, model, p = prepare(sc, variant)
    t_wall = time.perf_counter()
    y_kin = kinematic_state(model, values)
    y0, eq = static_equilibrium(model, p, y_kin)
    run_in, dur, fs = sim["run_in"], sim["duration"], sim["fs"]
    attrs = {"package_version": epicycle.__version__, "scenario_name": sc.name,
             "scenario_hash": sc.content_hash, "scenario_toml": sc.to_toml(),
             "model_hash": model.meta["model_hash"], "module": model.meta["module"],
             "model_options": opts.as_dict(), "fs": float(fs), "run_in": float(run_in),
             "duration": float(dur), "equilibrium": eq, "frequencies": frequencies(sc)}
    try:
        res = integrate(model, p, y0, t_start=0.0, t_end=run_in + dur, record_from=run_in,
                        fs=fs, method=sim["integrator"], rtol=sim["rtol"],
                        chunk=sim.get("chunk", 0.05), progress=progress,
                        max_step=sim.get("max_step"))
    except SimulationError as exc:
        part = exc.result
        cause = likely_cause(model, part.y[-1] if len(part.y) else y0)
        attrs.update(complete=False, message=f"{exc}; likely cause: {cause}",
                     t_reached=float(part.stats.get("t_reached", 0.0)), integrator=part.stats)
        write_result(out_path, t=part.t - run_in, signals=signals_from_states(model, part.t,
                                                                               part.y, p),
                     attrs=attrs)
        raise SimulationError(f"{sc.name}: {exc}; likely cause: {cause}. The {len(part.t)} "
                              f"samples recorded up to there are in {out_path} "
                              "(complete = False)", part) from None
    res.stats["wall_total_s"] = time.perf_counter() - t_wall
    attrs.update(complete=True, message=res.message, t_reached=float(res.stats["t_reached"]),
                 integrator=res.stats)
    signals = signals_from_states(model, res.t, res.y, p)
    return write_result(out_path, t=res.t - run_in, signals=signals, attrs=attrs,
                        state=res.y if save_state else None,
                        state_names=model.states if save_state else None)


def simulate_file(path, out_path, **kw) -> Path:
    return simulate(scn.load(path), out_path, **kw)
