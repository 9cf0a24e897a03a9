"""Where the in-phase orbit (the quadruped's pronk, the biped's hop) is stable: Floquet multipliers
checked against an invariant, the plain equations and a first-order theory derived by hand.

The derivation (README, "Where the pronk and the hop are stable"): on the orbit every leg has phase
phi with phi' = omega - N0 cos phi and the trunk rests. A perturbation along a mode's leg pattern A
(delta theta = u A) obeys u' = N0 sin(phi) u - cos(phi) g and g'' + gamma g' + k g = -(A.A) cos(phi) u.
Averaged over a stride (phi ~ Omega t, Omega^2 = omega^2 - N0^2; N0 sin phi averages to zero in the
log because its integral over a period is [ln(omega - N0 cos phi)] = 0), u grows at
(A.A / 2) |H| cos(chi) = (A.A / 2) (k - Omega^2) / ((k - Omega^2)^2 + gamma^2 Omega^2), H the spring's
response at Omega: the orbit loses a mode where Omega falls below sqrt(k), omega^2 = k + N0^2.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gaitshift.reduced import stability
from gaitshift.reduced.models import get_model

QUAD, BIPED = get_model("reduced-quadruped"), get_model("reduced-biped")


def _at(model, omega, **values):
    return dataclasses.replace(model.make_params(**values), omega=omega)


def _averaged(a2, k, gamma, omega, n0):
    o2 = omega * omega - n0 * n0
    return a2 / 2 * (k - o2) / ((k - o2) ** 2 + gamma * gamma * o2)


@pytest.mark.parametrize("model, omega", [(QUAD, 2.0), (QUAD, 4.6), (BIPED, 3.0)])
def test_multipliers_obey_liouville(model, omega):
    """The product of all multipliers is exp(integral of the Jacobian's trace over a period): the
    trace is sum_i N0 sin(phi) - sum of the springs' dampings, and the first integrates to zero, so
    the non-trivial multipliers (the trivial one is 1) multiply to exp(-sum gamma T). Rounding-level."""
    p = _at(model, omega)
    r = stability.in_phase_stability(model, p)
    gammas = [v for k, v in dataclasses.asdict(p).items() if k.startswith("gamma")]
    assert np.prod([abs(mu) for mu, _ in r.multipliers]) == pytest.approx(math.exp(-sum(gammas) * r.period), rel=1e-6)
    assert len(r.multipliers) == len(model.state_names) - 1


@pytest.mark.parametrize("model, omega, pattern", [(QUAD, 3.0, "bound"), (QUAD, 3.91, "bound"), (QUAD, 4.15, "bound"),
                                                   (QUAD, 2.0, "pace"), (QUAD, 1.5, "trot"), (BIPED, 2.0, "walk")])
def test_floquet_rate_is_the_plain_equations_growth(model, omega, pattern):
    """The leading multiplier of each pattern against the growth of that pattern's perturbation in the
    nonlinear equations (solve_ivp, no Jacobian): the two agree to 5 digits where the leading
    multiplier is real and well apart from the next (these cases; 1e-4 relative leaves room for the
    fit). Where the next is close (the biped at omega 3: 0.42 against 0.62) the once-a-period fit of
    the mixture is 0.5 % off."""
    p = _at(model, omega)
    floquet = stability.in_phase_stability(model, p).rate(pattern)
    assert stability.in_phase_simulated_growth(model, p, pattern) == pytest.approx(floquet, rel=1e-4)


@pytest.mark.parametrize("pattern, k, gamma", [("bound", "k_y", "gamma_y"), ("pace", "k_x", "gamma_x"),
                                               ("trot", "k_psi", "gamma_psi")])
def test_rates_approach_the_averaged_theory_at_high_omega(pattern, k, gamma):
    """The first-order (averaged) rate neglects terms of higher order in N0 / omega and in the spring's
    response: 4.8 % off for the bound at omega 3, 0.4-0.8 % at omega 8 (tolerance 2 %)."""
    p = _at(QUAD, 8.0)
    r = stability.in_phase_stability(QUAD, p)
    assert r.rate(pattern) == pytest.approx(_averaged(4.0, getattr(p, k), getattr(p, gamma), 8.0, p.m / 4), rel=0.02)


@pytest.mark.parametrize("k_y", [10.0, 16.0, 22.0])
def test_the_pronk_is_stable_above_the_pitch_springs_resonance(k_y):
    """The pronk loses its stability to a bound where the stride frequency meets the pitch spring's,
    omega = sqrt(k_y + N0^2) at first order (4.0311 for the source's k_y 16; Floquet 4.0297): within
    0.2 %, the averaged rate's error is what shifts its zero, and it is small there. A bound grows
    just below, nothing just above."""
    p = QUAD.make_params(k_y=k_y)
    edge = stability.in_phase_edge(QUAD, p).omega
    assert edge == pytest.approx(math.sqrt(k_y + (p.m / 4) ** 2), rel=2e-3)
    below = stability.in_phase_stability(QUAD, dataclasses.replace(p, omega=0.98 * edge))
    above = stability.in_phase_stability(QUAD, dataclasses.replace(p, omega=1.02 * edge))
    assert below.leading_pattern == "bound" and not below.stable and above.stable


def test_the_biped_hop_is_stable_above_its_lateral_resonance():
    """The biped's hop against a walk: first order sqrt(k_x + N0^2) = 2.236 for the defaults, Floquet
    2.2157 (0.9 % below: the biped's spring is less damped, gamma_x 1, so its response and the
    first-order error are larger; tolerance 2 %); B1's down sweep leaves the hop at 2.15, below it."""
    p = BIPED.make_params()
    edge = stability.in_phase_edge(BIPED, p).omega
    assert edge == pytest.approx(math.sqrt(p.k_x + (p.m / 2) ** 2), rel=0.02)
    assert 2.15 < edge and stability.in_phase_stability(BIPED, dataclasses.replace(p, omega=0.97 * edge)).leading_pattern == "walk"


def test_no_orbit_where_the_legs_stop_and_none_analysed_next_to_it():
    """At or below the resting load N0 the phases stop at the standstill: no in-phase orbit. Within
    5 % above it the stride slows without bound and the variational equations stall (200 s at
    1.02 N0): refused in one line, as a pattern the orbit has no multiplier for is."""
    from gaitshift.errors import GaitshiftError
    with pytest.raises(GaitshiftError, match="no in-phase orbit for omega = 0.5"):
        stability.in_phase_period(QUAD, _at(QUAD, 0.5))
    with pytest.raises(GaitshiftError, match="within 5% of m/4 = 0.5"):
        stability.in_phase_stability(QUAD, _at(QUAD, 0.51))
    with pytest.raises(GaitshiftError, match="no multiplier of pattern 'walk'; this orbit's: bound, pace, trot"):
        stability.in_phase_stability(QUAD, _at(QUAD, 3.0)).rate("walk")


def test_the_edge_says_why_there_is_none():
    """k_y 200 puts the first-order edge at sqrt(200.25) = 14.2, above the scan's top (10): unstable
    there; m 44 leaves no orbit below 10 (N0 = 11)."""
    assert stability.in_phase_edge(QUAD, QUAD.make_params(k_y=200.0)).status == "unstable"
    assert stability.in_phase_edge(QUAD, QUAD.make_params(m=44.0)).status == "no orbit"


def test_degenerate_springs_name_both_patterns():
    """With gamma_x = gamma_psi (and k_x = k_psi) the pace's and the trot's springs are one (models.md's
    symmetry note), their multipliers coincide and the eigenvectors mix: named together."""
    r = stability.in_phase_stability(QUAD, _at(QUAD, 1.5, gamma_x=2.0))
    assert r.leading_pattern == "pace+trot" and "bound" in {p for _, p in r.multipliers}


# --- any gait's orbit, by shooting on a Poincare section ----------------------------------------

def _section_phase(model, omega, orbit_state, leg, duration=600.0):
    """Simulate the plain equations (solve_ivp) from an orbit's state kicked by 1e-3 on every leg but
    the first, and return leg ``leg``'s phase (cycles, [0, 1)) at leg 1's first 2 pi crossing after
    ``duration``: on the section an orbit's phases are fixed, so it stays near the orbit's own value
    while the gait holds and moves away when it is left."""
    from scipy.integrate import solve_ivp
    x0 = np.array(orbit_state, dtype=float)
    x0[1:len(model.leg_names)] += 1e-3
    p = _at(model, omega)
    sol = solve_ivp(lambda t, s: model.rhs(s, p), (0.0, duration), x0, method="DOP853", rtol=1e-9, atol=1e-12)
    x = sol.y[:, -1]
    k = math.ceil(x[0] / (2 * math.pi))
    def ev(_t, state):
        return state[0] - 2 * math.pi * k
    ev.terminal, ev.direction = True, 1.0
    y = solve_ivp(lambda t, s: model.rhs(s, p), (0.0, 100.0), x, method="DOP853", rtol=1e-9, atol=1e-12, events=ev).y_events[0][0]
    return float(((y[leg] - y[0]) / (2 * math.pi)) % 1.0)


def _cycles_apart(a, b):
    d = abs(a - b) % 1.0
    return min(d, 1.0 - d)


@pytest.mark.parametrize("omega", [3.0, 4.6])
def test_the_return_maps_multipliers_are_the_floquet_ones(omega):
    """Two methods on the pronk: the section's return map (Newton, central differences of whole
    strides) and the monodromy of the variational equations give the same multipliers and period."""
    p = _at(QUAD, omega)
    orbit = stability.gait_orbit(QUAD, p, np.zeros(len(QUAD.state_names)))
    floquet = stability.in_phase_stability(QUAD, p)
    assert [abs(m) for m in orbit.multipliers] == pytest.approx([abs(m) for m, _ in floquet.multipliers], abs=1e-6)
    assert orbit.period == pytest.approx(floquet.period, rel=1e-9)


def test_the_biped_walks_and_hops_where_their_orbits_are_stable():
    """The walk's orbit turns unstable going up at 2.67 and the hop's going down at 2.216 (the
    Floquet edge of the in-phase orbit, found here by continuation instead: same to 1e-2, the
    bisection's tolerance). Checked by the plain equations from the walk's orbit: just below its edge
    they stay on it, just above they fall into the hop (leg 2 in phase with leg 1)."""
    p = BIPED.make_params()
    walk = stability.gait_edge(BIPED, p, "walk", 1.5, "up", step=0.2, tol=1e-2)
    hop = stability.gait_edge(BIPED, p, "hop", 3.5, "down", step=0.2, tol=1e-2)
    assert walk.reason == hop.reason == "unstable"
    assert hop.omega == pytest.approx(stability.in_phase_edge(BIPED, p).omega, abs=1e-2)
    assert 2.5 < walk.omega < 2.8 and hop.omega < walk.omega  # a bistable range between them
    w = walk.omega - 0.05
    orbit = stability.gait_orbit(BIPED, _at(BIPED, w), stability.settled_guess(BIPED, _at(BIPED, w), "walk"))
    own = orbit.relative_phases()[1]
    assert _cycles_apart(_section_phase(BIPED, w, orbit.state, 1), own) < 0.01
    assert _cycles_apart(_section_phase(BIPED, walk.omega + 0.05, orbit.state, 1), 0.0) < 0.02  # the hop


def test_the_quadrupeds_trot_turns_unstable_before_its_sweep_leaves_it():
    """The trot's orbit is stable up to 2.288; the plain equations from it stay on it 0.05 below, and
    0.15 above (multiplier 1.28 a stride) they leave the now unstable orbit for the bound within 600
    model time units. The sweep's trot -> bound going up comes later (the first bound at 2.4 on Q6's
    0.05 grid): just past the edge the multiplier is barely above 1, and a point lasts 200 units."""
    p = QUAD.make_params()
    edge = stability.gait_edge(QUAD, p, "trot", 1.5, "up", step=0.2, tol=1e-2)
    assert edge.reason == "unstable" and 2.2 < edge.omega < 2.35
    w = edge.omega - 0.05
    orbit = stability.gait_orbit(QUAD, _at(QUAD, w), stability.settled_guess(QUAD, _at(QUAD, w), "trot"))
    # RF against LF: in antiphase in the trot, in phase in the bound the trot gives way to
    assert _cycles_apart(_section_phase(QUAD, w, orbit.state, 1), orbit.relative_phases()[1]) < 0.01
    # above the edge the trot's orbit still exists, unstable (Newton finds it from the one below)
    unstable = stability.gait_orbit(QUAD, _at(QUAD, edge.omega + 0.15), np.asarray(orbit.state))
    assert abs(unstable.multipliers[0]) > 1.2
    assert _cycles_apart(_section_phase(QUAD, edge.omega + 0.15, unstable.state, 1), 0.0) < 0.05


def test_a_gaits_sides_in_worker_processes_are_the_serial_ones():
    """stability --gaits runs each gait's side as a task (stability.gait_side) on worker processes:
    the biped's hop followed down, and its walk's start with m 6 (no walk there), give in two
    spawned workers exactly what they give here, in the tasks' order."""
    import os
    from gaitshift.experiments.executor import run_tasks
    tasks = [("reduced-biped", BIPED.make_params(), "hop", 3.5, "down", 1e-2),
             ("reduced-biped", BIPED.make_params(m=6.0), "walk", 1.5, "up", 1e-2)]
    here = [stability.gait_side(*t) for t in tasks]
    seen = []
    there = run_tasks(stability.gait_side, tasks, workers=2, on_done=seen.append)
    assert there == here and sorted(seen) == [0, 1]
    assert isinstance(here[0], stability.GaitEdge) and here[0].reason == "unstable"
    assert "no walk to follow" in here[1]
    pids = run_tasks(os.getpid, [(), (), ()], workers=2)
    assert os.getpid() not in pids  # they did run elsewhere
    with pytest.raises(ValueError):
        run_tasks(math.sqrt, [(4.0,), (-1.0,)], workers=2)  # a task's error reaches the caller
    assert run_tasks(math.sqrt, [(4.0,), (9.0,)], workers=1) == [2.0, 3.0]
    from gaitshift.errors import GaitshiftError
    with pytest.raises(GaitshiftError, match="a worker died"):
        run_tasks(os._exit, [(1,), (1,)], workers=2)  # a worker that dies is one line, not a traceback
