"""Issue 11, the biped's walk <-> hop switch judged by its foot contacts, with the biped's default
controller settings (written out here too, so a change of default shows up as a failure here):

- lift 5 cm, shrinking as 9.12 / omega above 9.12 rad/s (omega_m 2.28), which is the old lift above
  omega_m 2.85 (4 cm x 11.4 = 5 cm x 9.12), with the roll gain calibrated at 5 cm (-3.47);
- hip amplitude 0.08, shrinking as 7.2 / omega above 7.2 rad/s (omega_m 1.8).

With these, `gaitshift compare biped --from 0.4 --to 3.8 --step 0.2 --both-directions` (seeds 0-4)
gives a contact hop from 2.6 going up and down to 2.2 going down (reduced model: 2.75 and 2.15), with
both feet off the ground together for 10.3-18 % of the stride in every hop cell. With the old
settings the hop going down lost its flight below 2.6 (contacts read "stand" at 2.4 and 2.2) and the
first hop going up had 0.02-0.11 flight depending on the seed.
"""
from __future__ import annotations

import pytest

from gaitshift.experiments.episode import EpisodeConfig, run_segment

DEFAULTS = {"lift_height": 0.05, "lift_omega_ref": 9.12, "gain_roll": -3.47,
            "hip_amplitude": 0.08, "amp_omega_ref": 7.2}
FLIGHT_MIN = 0.10
"""The issue's hop criterion: both feet off the ground together for >= 10 % of the cycle."""


def test_these_are_the_bodys_defaults():
    c = EpisodeConfig(model="biped")
    assert {k: getattr(c, k) for k in DEFAULTS} == DEFAULTS


def _continue(seed: int, steps: tuple[tuple[float, float], ...]) -> list[dict]:
    state, out = None, []
    for omega, duration in steps:
        state, m = run_segment(state, EpisodeConfig(model="biped", omega=omega, duration=duration, seed=seed,
                                                    record=False, **DEFAULTS))
        assert not m["fell"] and not m["diverged"], (omega, m)
        out.append(m)
    return out


@pytest.mark.parametrize("seed", [0, 1])
def test_biped_hop_keeps_its_flight_down_to_2_2(seed):
    """Continuation 3.0 -> 2.6 -> 2.2 (20, 20, 30 s): a hop by the contacts at every step, still with
    >= 10 % flight at 2.2, within 10 % of the reduced hop -> walk switch (2.15). Measured 0.103-0.104
    at 2.2 (the old settings: "stand", 0 flight, already at 2.6)."""
    ms = _continue(seed, ((3.0, 20.0), (2.6, 20.0), (2.2, 30.0)))
    for m in ms:
        assert m["gait_cpg"] == "hop" and m["gait_contacts"] == "hop"
        assert m["flight_fraction_contacts"] >= FLIGHT_MIN


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_biped_walk_turns_into_a_hop_with_flight_at_2_6(seed):
    """Continuation 2.0 -> 2.4 -> 2.6 (20, 20, 30 s): a contact walk with real stepping at 2.0 (each
    foot in the air > 15 % of the time, forward > 0.05 m/s; measured duty 0.73-0.74, 0.08 m/s), then a
    contact hop at 2.6, within 10 % of the reduced walk -> hop switch (2.75), with >= 10 % flight
    (measured 0.122-0.126; the old settings: 0.03-0.09, or "stand")."""
    walk, _, hop = _continue(seed, ((2.0, 20.0), (2.4, 20.0), (2.6, 30.0)))
    assert walk["gait_cpg"] == "walk" and walk["gait_contacts"] == "walk"
    assert max(walk["duty_factor_contacts"]) < 0.85
    assert walk["forward_speed_m_s"] > 0.05
    assert hop["gait_cpg"] == "hop" and hop["gait_contacts"] == "hop"
    assert hop["flight_fraction_contacts"] >= FLIGHT_MIN
