"""The compiled RK4 against scipy's solve_ivp (DOP853, rtol 1e-10) on the plain numpy equations."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gaitshift.reduced.models import get_model
from gaitshift.reduced.simulate import RunSettings, simulate

# RK4 at dt = 0.01 has a local error ~ dt^5 |y^(5)|; over 100 time units on a stable limit cycle the
# phase error grows at most linearly, giving ~1e-7 here. 1e-5 leaves margin for the non-smooth
# KIK push (g has corners, where RK4 drops to lower order) without hiding a wrong term, which
# shows up at O(1) within a few time units.
TOL = 1e-5


def _reference(model, params, x0, t_eval):
    sol = solve_ivp(lambda t, s: model.rhs(s, params), (0.0, t_eval[-1]), x0, method="DOP853",
                    rtol=1e-10, atol=1e-12, t_eval=t_eval)
    assert sol.success
    return sol.y.T


@pytest.mark.parametrize("name,values", [
    ("quadruped", {"omega": 0.6}), ("quadruped", {"omega": 1.5}), ("quadruped", {"omega": 3.0}),
    ("biped", {"omega": 1.5}), ("biped", {"omega": 3.0}),
    ("kik", {}), ("kik", {"k": 0.7, "phase_source": "leg"}),
    ("kik", {"k": 0.9, "phase_offset": np.radians(165.0)}), ("kik", {"k": 1.5, "phase_source": "leg",
                                                              "phase_offset": np.radians(240.0)}),
])
def test_kernel_matches_solve_ivp_over_100_time_units(name, values):
    model = get_model(name)
    params = model.make_params(**values)
    x0 = model.initial_state(np.random.default_rng(3))
    settings = RunSettings(t_transient=0.0, t_measure=100.0, dt=0.01, sample_dt=0.5)
    batch = simulate(model, [params], x0[None], settings)
    ref = _reference(model, params, x0, batch.t[1:])
    got = batch.states[0, 1:]
    assert np.max(np.abs(got - ref)) < TOL
    # and the end state (one step past the last sample)
    end_ref = _reference(model, params, x0, np.array([0.0, 100.0]))[-1]
    assert np.max(np.abs(batch.end_state[0] - end_ref)) < TOL


def test_lanes_are_independent_and_order_free():
    model = get_model("quadruped")
    ps = [model.make_params(omega=w) for w in (0.6, 1.5, 3.0)]
    x0 = np.stack([model.initial_state(np.random.default_rng(i)) for i in range(3)])
    s = RunSettings(t_transient=10.0, t_measure=10.0)
    together = simulate(model, ps, x0, s)
    alone = simulate(model, ps[1:2], x0[1:2], s)
    np.testing.assert_array_equal(together.states[1], alone.states[0])
    np.testing.assert_array_equal(together.end_state[1], alone.end_state[0])


def test_deterministic():
    model = get_model("biped")
    p = [model.make_params(omega=2.0)]
    x0 = model.initial_state(np.random.default_rng(0))[None]
    a = simulate(model, p, x0)
    b = simulate(model, p, x0)
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.acc, b.acc)


def test_phase_window_must_be_whole_steps():
    from gaitshift.errors import GaitshiftError
    with pytest.raises(GaitshiftError, match="whole number of steps"):
        RunSettings(t_transient=1.005, dt=0.01).steps()


def test_fourth_order_convergence():
    """Halving dt cuts the error against the reference ~16x (RK4 is fourth order)."""
    model = get_model("quadruped")
    params = model.make_params(omega=4.6, gamma_x=1.0)
    x0 = model.initial_state(np.random.default_rng(5))
    ref = _reference(model, params, x0, np.array([0.0, 20.0]))[-1]
    errs = []
    for dt in (0.04, 0.02):
        b = simulate(model, [params], x0[None], RunSettings(0.0, 20.0, dt=dt, sample_dt=dt))
        errs.append(np.max(np.abs(b.end_state[0] - ref)))
    assert 10.0 < errs[0] / errs[1] < 24.0


def test_accumulator_samples_are_running_sums():
    """acc_samples[j] is the accumulator before measured step j * every: its last increment plus the
    remaining steps' sum is the final accumulator: KIK's running sum of Y' times dt is Y's growth
    (to the left-Riemann error of the sum, ~dt/T = 1e-3 relative)."""
    model = get_model("kik")
    params = model.make_params()
    x0 = model.initial_state(np.random.default_rng(0))
    b = simulate(model, [params], x0[None], RunSettings(t_transient=50.0, t_measure=20.0, dt=0.01, sample_dt=0.05))
    assert b.acc_samples[0, 0, 0] == 0.0
    dY = (b.states[0, -1, 6] - b.states[0, 0, 6])
    assert b.acc_samples[0, -1, 0] * b.dt == pytest.approx(dY, rel=1e-3)
    # the window's own steps after the last sample complete the final sum
    assert b.acc[0, 0] * b.dt == pytest.approx(b.end_state[0, 6] - b.states[0, 0, 6], rel=1e-3)


def test_kik_speed_is_smooth_in_k_with_one_interior_maximum():
    """Whole-stride means (README, "Definitions"): v(k) for KIK on a 0.05 grid changes direction once.
    With fixed-window means it changed direction 17 times over these 35 points (a jitter of +-0.004)."""
    from gaitshift.experiments.sweep import continuation, grid, lanes_for
    from gaitshift.reduced.simulate import ReducedRunner
    runner = ReducedRunner(get_model("kik"))
    rows = continuation(runner, "k", lanes_for(grid(0.3, 2.0, 0.05), False, None), seed=0, progress=False)
    v = np.array([r["v"] for r in rows])
    turns = np.flatnonzero(np.diff(np.sign(np.diff(v))) != 0)
    assert turns.size == 1
    assert 0 < int(np.argmax(v)) < v.size - 1
