"""The compiled Runge-Kutta loop (codegen/templates/rk.c), tier by tier.

* physics: a damped linear oscillator compiled through the whole code generator, against
  its closed-form solution; the global error must fall with the tolerance;
* alternative paths: the compiled Dormand-Prince and Bogacki-Shampine loops against
  scipy's RK45 and RK23 (the same formulas and step control, in Python) on the default
  gearbox: the same number of evaluations, and a difference far below their error;
* the integration driver: chunking does not change the result; a non-finite right-hand
  side stops the run with the samples recorded before it and the time reached;
* bad arguments are refused by name before any integration.
"""

import numpy as np
import pytest
from conftest import ROOT
from scipy.integrate import solve_ivp

from epicycle.codegen.cache import file_hashes
from epicycle.codegen.generate import generate
from epicycle.codegen.variants import compile_source
from epicycle.model import System
from epicycle.model.bodies import Body
from epicycle.model.connections import TranslationalSupport
from epicycle.model.frame import CarrierFrame
from epicycle.model.symbols import param
from epicycle.simulation import scenario as scn
from epicycle.simulation.integrate import (
    SimulationError,
    _atol,
    integrate,
    kinematic_state,
    static_equilibrium,
)
from epicycle.simulation.run import prepare

# oscillator: m = 2 kg, k = 8e4 N/m (f_n = 31.8 Hz), c = 40 N s/m (zeta = 0.05)
M, K, C = 2.0, 8.0e4, 40.0


@pytest.fixture(scope="module")
def oscillator(tmp_path_factory):
    frame = CarrierFrame("nominal")
    a = Body("a", mass=param("m_a"), dofs="xy")
    system = System(frame, [a, TranslationalSupport("sup", a, param("k"), param("c"))],
                    name="osc", options={"osc": True})
    folder = tmp_path_factory.mktemp("osc")
    src = generate(system, model_hash="2" * 64, file_hashes=file_hashes(), module="ep_osc_rk")
    mod = compile_source(src, folder)
    names = [p["name"] for p in src.meta["parameters"]]
    values = {"m_a": M, "k": K, "c": C}
    for n in names:
        values.setdefault(n, 0.0)           # the nominal frame's carrier speed: at rest
    p = np.array([values[n] for n in names])
    return mod, src.meta["states"], p


def exact(t, x0, v0):
    wn = np.sqrt(K / M)
    zeta = C / (2 * np.sqrt(K * M))
    wd = wn * np.sqrt(1 - zeta ** 2)
    e = np.exp(-zeta * wn * t)
    x = e * (x0 * np.cos(wd * t) + (v0 + zeta * wn * x0) / wd * np.sin(wd * t))
    return x


@pytest.mark.parametrize("method, order", [("dopri5", 5), ("bs23", 3)])
def test_oscillator_against_closed_form(oscillator, method, order):
    mod, states, p = oscillator
    ix = states.index("q_x_a")
    y0 = np.zeros(len(states))
    y0[ix] = 1e-3
    t = np.linspace(0.0, 0.5, 501)                 # 16 periods
    errors, steps = [], []
    for rtol in (1e-5, 1e-7, 1e-9):
        atol = np.full(len(states), rtol * 1e-3)
        rk = mod.RungeKutta(method, 0.0, y0, p, rtol, atol)
        Y, status = rk.advance(t[-1], t)
        assert status == 0 and Y.shape == (t.size, len(states))
        err = np.max(np.abs(Y[:, ix] - exact(t, 1e-3, 0.0))) / 1e-3
        errors.append(err)
        steps.append(rk.stats["naccept"])
    assert errors[0] < 1e-3
    assert errors[2] < errors[1] < errors[0]
    # four decades of tolerance: the global error of an error-per-step controller falls at
    # least as tol^(p/(p+1)) (10^3.3 for dopri5, 10^3 for bs23); measured ~1e4 for both
    assert errors[0] / errors[2] > 10 ** (4 * order / (order + 1))
    # and stays near the tolerance (measured: 3.2 rtol for dopri5, 23 rtol for bs23)
    assert all(e < 50 * r for e, r in zip(errors, (1e-5, 1e-7, 1e-9)))
    if method == "dopri5":
        # at 1e-5 the steps (2.1 ms on average) are longer than the 1 ms sampling, so
        # these samples come from the dense output between steps, not the step ends
        assert steps[0] < t.size - 1


@pytest.fixture(scope="module")
def gearbox():
    sc = scn.load(ROOT / "scenarios" / "default.toml")
    opts, values, tables, model, p = prepare(sc)
    y0, _ = static_equilibrium(model, p, kinematic_state(model, values))
    return model, p, y0, values, tables


@pytest.mark.parametrize("method, peer", [("dopri5", "RK45"), ("bs23", "RK23")])
def test_compiled_loop_matches_scipy_same_formulas(gearbox, method, peer):
    model, p, y0, *_ = gearbox
    atol = _atol(model)
    t = np.arange(0, 51) * 1e-4
    rk = model.module.RungeKutta(method, 0.0, y0, p, 1e-6, atol)
    Y, status = rk.advance(t[-1], t)
    assert status == 0
    sol = solve_ivp(model.rhs, (0, t[-1]), y0, method=peer, rtol=1e-6, atol=atol, args=(p,),
                    t_eval=t)
    ref = solve_ivp(model.rhs, (0, t[-1]), y0, method="DOP853", rtol=1e-12, atol=atol * 1e-5,
                    args=(p,), t_eval=t)
    # measured: identical evaluation counts (4232, 2891), errors equal to 7 digits (106,
    # 834 atol) and differences of 2e-5 and 0.07 atol; the bounds leave room for the
    # round-off of a different summation order to change a step decision
    assert abs(rk.stats["nfev"] - sol.nfev) <= 0.02 * sol.nfev
    err_c = np.max(np.abs(Y - ref.y.T) / atol)
    err_s = np.max(np.abs(sol.y.T - ref.y.T) / atol)
    diff = np.max(np.abs(Y - sol.y.T) / atol)
    assert err_c <= 1.1 * err_s + 1.0
    assert diff < 0.05 * err_s + 1.0, (diff, err_s)


def test_chunks_do_not_change_the_result(gearbox):
    model, p, y0, *_ = gearbox
    kw = dict(t_start=0.0, t_end=0.01, record_from=0.002, fs=20000, progress=False)
    one = integrate(model, p, y0, chunk=0.01, **kw)
    many = integrate(model, p, y0, chunk=0.0013, **kw)
    assert one.complete and many.complete and one.t.size == many.t.size == 160
    np.testing.assert_allclose(one.t, many.t)
    ref = solve_ivp(model.rhs, (0, 0.01), y0, method="DOP853", rtol=1e-12,
                    atol=_atol(model) * 1e-5, args=(p,), t_eval=one.t)
    err = np.max(np.abs(one.y - ref.y.T) / _atol(model))
    assert np.max(np.abs(one.y - many.y) / _atol(model)) < max(2 * err, 1.0)


def test_non_finite_rhs_stops_with_partial_result(gearbox):
    model, p, y0, values, tables = gearbox
    info = model.meta["tables"][0]
    bad = p.copy()
    bad[info["offset"] + info["size"] // 2] = np.nan      # one mesh-stiffness entry
    with pytest.raises(SimulationError, match=r"dopri5 stopped at t = .*NaN") as err:
        integrate(model, bad, y0, t_start=0.0, t_end=0.02, record_from=0.0, fs=100000,
                  progress=False, chunk=0.01)
    res = err.value.result
    assert not res.complete and res.t.size > 0 and np.all(np.isfinite(res.y))
    assert 0.0 < res.stats["t_reached"] < 0.02
    assert res.t[-1] <= res.stats["t_reached"]


@pytest.mark.parametrize("kw, match", [
    (dict(method="rk4"), "method 'rk4' is not one of"),
    (dict(rtol=-1.0), "rtol must be a positive"),
    (dict(atol=-1.0), "atol must be positive"),
    (dict(hmax=float("nan")), "hmax must be >= 0"),
])
def test_bad_arguments_are_refused_by_name(gearbox, kw, match):
    model, p, y0, *_ = gearbox
    args = dict(method="dopri5", rtol=1e-6, atol=_atol(model), hmax=0.0)
    args.update(kw)
    if np.isscalar(args["atol"]):
        args["atol"] = np.full(model.n_states, args["atol"])
    with pytest.raises(ValueError, match=match):
        model.module.RungeKutta(args["method"], 0.0, y0, p, args["rtol"], args["atol"],
                                args["hmax"])


def test_output_times_outside_the_step_are_refused(gearbox):
    model, p, y0, *_ = gearbox
    rk = model.module.RungeKutta("dopri5", 0.0, y0, p, 1e-6, _atol(model))
    with pytest.raises(ValueError, match="t_out must be ascending"):
        rk.advance(1e-3, [2e-4, 1e-4])
    with pytest.raises(ValueError, match="t_out must be ascending"):
        rk.advance(1e-3, [2e-3])
