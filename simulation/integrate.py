"""Operating point and time integration of a compiled variant.

* :func:`kinematic_state` - the rigid-body motion at the kinematic speed ratios;
* :func:`static_equilibrium` - the quasi-static deflections under load at that motion
  (solved by Newton iterations with the generated Jacobian, not guessed);
* :func:`integrate` - run-in then recording, in chunks, with the compiled Runge-Kutta
  loop of the generated module (``dopri5``, ``bs23``), or scipy's ``solve_ivp`` (Radau,
  BDF, LSODA) or ``odeint`` with the generated Jacobian; terminal progress, and a failure
  that keeps what was recorded.

The default, ``dopri5``, is the Dormand-Prince 5(4) loop compiled into every variant
(``codegen/templates/rk.c``): on the default model it is 6-8x faster than the best scipy
path (``odeint``) and more accurate at the same tolerance, because the model is only
mildly stiff (largest |lambda| 2.3e5 1/s, the pin and contact modes near 37 kHz, lightly
damped) and the step is limited by stability at about 12 us, where a Python-level
solver pays ~1-2 us of overhead per call on a 0.5 us right-hand side
(``docs/performance.md``).  Much stiffer variants (stiffer contacts, lighter bodies)
would be better served by ``odeint``/``LSODA``, which switch to BDF.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import odeint, solve_ivp
from scipy.optimize import least_squares, root

from epicycle.kinematics import gear_speeds

#: compiled in the generated module (codegen/templates/rk.h)
COMPILED = ("dopri5", "bs23")
INTEGRATORS = (*COMPILED, "odeint", "LSODA", "BDF", "Radau")


class SimulationError(RuntimeError):
    """The integration stopped; ``result`` holds what was recorded up to there."""

    def __init__(self, message, result=None):
        super().__init__(message)
        self.result = result


def kinematic_state(model, values) -> np.ndarray:
    """State of the rigid train turning at the kinematic ratios (translations zero).

    The motor turns at ``omega_ref``; carrier, sun and planets at the speeds of Willis'
    equation (:func:`epicycle.kinematics.gear_speeds`, written with the base radii the
    model's mesh deflections use); ring fixed.
    """
    n = model.n_states // 2
    y = np.zeros(model.n_states)
    unit = gear_speeds(1.0, values["rb_s"], values["rb_p"], values["rb_r"])
    w_c = values["omega_ref"] / unit.sun
    speeds = {"th_carrier": w_c, "th_load": w_c, "th_sun": unit.sun * w_c,
              "th_motor": unit.sun * w_c, "th_ring": 0.0}
    for i, name in enumerate(model.states[:n]):
        coord = name[2:]
        if coord.startswith("th_planet"):
            y[n + i] = unit.planet * w_c
        elif coord in speeds:
            y[n + i] = speeds[coord]
    return y


EQUILIBRIUM_ACCELERATION = 1e-6
"""Largest acceleration (m/s^2 or rad/s^2) the Levenberg-Marquardt equilibrium may leave
before the trust-region method is tried instead (both reach 1e-9..1e-10 on the default
gearbox's variants)."""


def static_equilibrium(model, p, y_kin, t0=0.0, *, tol=1e-12, max_nfev=5000):
    """Positions that make every acceleration zero at the kinematic velocities.

    Solves ``qdd(q, u_kin, t0) = 0`` for ``q`` (angles as offsets from the kinematic
    positions at ``t0``) with a trust-region least-squares method on the generated
    Jacobian (robust where ball contacts open and the Jacobian is singular), scaled by
    the physical size of each coordinate.

    Returns
    -------
    y0 : ndarray
        Equilibrium state.
    info : dict
        Residual norm, iterations.
    """
    n = model.n_states // 2
    y = y_kin.copy()
    y[:n] = y_kin[n:] * t0

    def resid(q):
        yy = y.copy()
        yy[:n] = q
        return model.rhs(t0, yy, p)[n:]

    def jac(q):
        yy = y.copy()
        yy[:n] = q
        return model.jac(t0, yy, p)[n:, :n]

    scale = np.array([1e-3 if s.startswith("q_th") else 1e-5 for s in model.states[:n]])

    def solve(method, x0):
        res = least_squares(resid, x0, jac=jac, x_scale=scale, xtol=tol, ftol=tol, gtol=tol,
                            max_nfev=max_nfev, method=method)
        polished = root(resid, res.x, jac=jac, method="hybr")  # Newton-type polish
        x = polished.x if polished.success else res.x
        return res, x, float(np.max(np.abs(resid(x))))

    # Levenberg-Marquardt (MINPACK) first: the same root as the trust-region method to
    # 1e-16 at a fifth of its cost (its iterations need no SVD); the trust-region method
    # where it does not reach an equilibrium (docs/performance.md, "Mesh stiffness from
    # the geometry")
    res, x, acc = solve("lm", y[:n])
    if not (res.status > 0 and acc <= EQUILIBRIUM_ACCELERATION):
        res, x, acc = solve("trf", y[:n])
    y[:n] = x
    return y, {"max_abs_acceleration": acc, "nfev": int(res.nfev),
               "status": int(res.status), "message": res.message}


@dataclass
class RunResult:
    """Recorded samples and integrator statistics."""

    t: np.ndarray
    y: np.ndarray
    complete: bool
    message: str
    stats: dict = field(default_factory=dict)


def _atol(model, scale=1.0):
    n = model.n_states // 2
    out = np.empty(model.n_states)
    for i, s in enumerate(model.states):
        rot = s[2:].startswith("th_")
        if i < n:
            out[i] = 1e-9 if rot else 1e-11
        else:
            out[i] = 1e-6 if rot else 1e-7
    return out * scale


def integrate(model, p, y0, *, t_start: float, t_end: float, record_from: float | None = None,
              fs: float | None = None, t_record=None, sink=None, method: str = "dopri5",
              rtol: float = 1e-6, atol_scale: float = 1.0, chunk: float = 0.05,
              progress: bool = True, max_step: float | None = None):
    """Integrate from ``t_start`` to ``t_end``, recording the state at given times.

    Parameters
    ----------
    record_from, fs : float
        Record at ``fs`` (Hz) from ``record_from`` (s) to ``t_end``; or give
    t_record : array_like
        Explicit, increasing recording times within ``[t_start, t_end]``.
    sink : callable, optional
        ``sink(t_block, y_block)`` receives the recorded samples chunk by chunk (e.g. a
        :class:`~epicycle.simulation.recording.SignalRecorder`); the result then holds
        no samples of its own.  Without a sink the samples are returned.

    Returns
    -------
    RunResult
    Raises
    ------
    SimulationError
        With ``.result`` holding the samples recorded before the failure (and the sink
        holding every block it received).
    """
    if method not in INTEGRATORS:
        raise ValueError(f"integrator {method!r} is not one of {INTEGRATORS}")
    if t_record is None:
        if record_from is None or fs is None:
            raise ValueError("give t_record, or record_from and fs")
        n_rec = int(round((t_end - record_from) * fs))
        t_rec = record_from + np.arange(n_rec) / fs
    else:
        t_rec = np.asarray(t_record, dtype=float)
        if t_rec.ndim != 1 or (t_rec.size and (np.any(np.diff(t_rec) <= 0) or t_rec[0] < t_start
                                              or t_rec[-1] > t_end + 1e-12)):
            raise ValueError("t_record must be increasing and lie within [t_start, t_end]")
        n_rec = t_rec.size
    atol = _atol(model, atol_scale)
    stats = {"nfev": 0, "njev": 0, "nlu": 0, "chunks": 0, "method": method, "rtol": rtol,
             "atol_scale": atol_scale}
    # the compiled functions are handed to the solvers directly (args=(p,)): no Python
    # wrapper per call, which is most of scipy's overhead (docs/performance.md)
    fun, fjac = model.rhs, model.jac

    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=round(t_end - t_start, 6), unit="s(sim)", desc=method,
                   bar_format="{desc}: {n:.3f}/{total:.3f} s simulated [{elapsed}<{remaining}, "
                              "{rate_fmt}]", mininterval=1.0)
    ys = np.empty((0 if sink is not None else n_rec, model.n_states))
    filled = 0

    def store(block):
        nonlocal filled
        if sink is not None:
            sink(t_rec[filled:filled + len(block)], block)
        else:
            ys[filled:filled + len(block)] = block
        filled += len(block)

    t = t_start
    y = np.asarray(y0, dtype=float).copy()
    wall0 = time.perf_counter()
    rk = None
    if method in COMPILED:
        if not hasattr(model, "module") or not hasattr(model.module, "RungeKutta"):
            raise ValueError(f"integrator {method!r} needs a compiled variant with the "
                             "RungeKutta loop; rebuild it with `python codegen/build.py`")
        rk = model.module.RungeKutta(method, t, y, p, rtol, atol, max_step or 0.0)
    try:
        while t < t_end - 1e-12:
            t1 = min(t + chunk, t_end)
            sel = (t_rec > t + 1e-12) & (t_rec <= t1 + 1e-12) if t > t_start else \
                (t_rec >= t) & (t_rec <= t1 + 1e-12)
            teval = t_rec[sel]
            if rk is not None:
                # a sample within 1e-12 s beyond a chunk end (round-off) goes with it
                yrec, status = rk.advance(max(t1, teval[-1]) if teval.size else t1, teval)
                st = rk.stats
                stats["nfev"], stats["naccept"], stats["nreject"] = (
                    st["nfev"], st["naccept"], st["nreject"])
                if status != 0 or not np.all(np.isfinite(yrec)):
                    good = np.all(np.isfinite(yrec), axis=1)
                    n_good = int(np.argmin(good)) if not np.all(good) else len(yrec)
                    store(yrec[:n_good])
                    t = rk.t
                    why = model.module.RK_STATUS.get(status, "non-finite state")
                    raise SimulationError(f"{method} stopped at t = {rk.t:.6g} s: {why}")
                y = rk.y
            elif method == "odeint":
                grid = np.concatenate([[t], teval, [t1]]) if teval.size else np.array([t, t1])
                grid = np.unique(grid)
                sol, info = odeint(fun, y, grid, args=(p,), Dfun=fjac, tfirst=True, rtol=rtol,
                                   atol=atol, full_output=True, mxstep=500000,
                                   hmax=max_step or 0.0)
                ok = info["message"] == "Integration successful."
                values = sol
                times = grid
                stats["nfev"] += int(info["nfe"][-1])
                stats["njev"] += int(info["nje"][-1])
                if not ok or not np.all(np.isfinite(sol)):
                    raise SimulationError(f"odeint failed near t = {t:.6g} s: {info['message']}")
                keep = np.isin(times, teval)
                yrec = values[keep]
                y = values[-1]
            else:
                grid = np.unique(np.concatenate([teval, [t1]]))
                kw = dict(method=method, t_eval=grid, rtol=rtol, atol=atol, jac=fjac, args=(p,))
                if max_step:
                    kw["max_step"] = max_step
                sol = solve_ivp(fun, (t, t1), y, **kw)
                stats["nlu"] += int(getattr(sol, "nlu", 0) or 0)
                stats["nfev"] += int(sol.nfev)
                stats["njev"] += int(sol.njev)
                if sol.status < 0:
                    t_fail = float(sol.t[-1]) if sol.t.size else t
                    raise SimulationError(f"{method} failed at t = {t_fail:.6g} s: {sol.message}")
                if not np.all(np.isfinite(sol.y)):
                    raise SimulationError(f"non-finite state near t = {t:.6g} s")
                keep = np.isin(sol.t, teval)
                yrec = sol.y[:, keep].T
                y = sol.y[:, -1]
            store(yrec)
            stats["chunks"] += 1
            if bar is not None:
                bar.update(round(t1 - t, 6))
            t = t1
    except SimulationError as exc:
        stats.update(wall_s=time.perf_counter() - wall0, t_reached=t)
        exc.result = RunResult(t_rec[:filled], ys[:filled], False, str(exc), stats)
        exc.result.stats["samples"] = filled
        raise
    finally:
        if bar is not None:
            bar.close()
    stats.update(wall_s=time.perf_counter() - wall0, t_reached=t, samples=filled)
    return RunResult(t_rec[:filled], ys[:filled], True, "complete", stats)


def likely_cause(model, y) -> str:
    """A short diagnosis of a failed state (for error messages)."""
    n = model.n_states // 2
    if not np.all(np.isfinite(y)):
        bad = [model.states[i] for i in np.flatnonzero(~np.isfinite(y))[:3]]
        return f"non-finite state components {bad}: the run diverged (check stiffness/damping)"
    big = [model.states[i] for i in range(n) if not model.states[i].startswith("q_th")
           and abs(y[i]) > 1e-3]
    if big:
        return (f"translations {big[:3]} exceed 1 mm: the structure has lost stability (a support "
                "too soft, or a fault larger than the clearance allows)")
    return "stiff transient the step control could not pass; try a tighter tolerance"
