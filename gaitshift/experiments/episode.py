"""Embodied episodes: one MuJoCo body driven by the CPG controller, with metrics and saved outputs.

Units. ``omega`` is in the reduced model's units (omega_m, so ``--omega 1.5`` means the same
thing for the reduced and the embodied quadruped); the body's phase speed is sigma * omega rad/s
(sigma = ``EpisodeConfig.sigma``; default 7.913 for the quadruped, 4 for the biped, i.e. one model
time unit = 1/sigma s). Times, speeds and frequencies in the outputs are physical (s, m/s, Hz).

Continuation. ``run_segment(state, config)`` starts from the end state of the previous sweep point
(``state=None``: the ``home`` keyframe and seeded random phases) and returns the new end state and
the metrics, so a sweep is a loop over configs. Falls and divergence end a segment early and are
reported in the metrics, never raised.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import os
import typing
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Callable, Mapping, Sequence

import mujoco
import numpy as np

import gaitshift
from gaitshift.analysis import gait as gait_mod
from gaitshift.analysis import metrics as metrics_mod
from gaitshift.controllers.cpg import (FEEDBACK_MODES, HIP_MODES, ControllerParams, CPGController, bound_swing_factor,
                                      lift_factor)
from gaitshift.controllers.kernel import trunk_read
from gaitshift.errors import GaitshiftError
from gaitshift.output.files import atomic_path, ensure_dir, versions, write_json
from gaitshift.reduced import biped as reduced_biped, quadruped as reduced_quadruped
from gaitshift.reduced.biped import BipedParams
from gaitshift.reduced.quadruped import QuadrupedParams
from gaitshift.models.body import (DEFAULT_GAINS, Body, TrunkGains, check_lift_reach, check_weight, load_model,
                                   require_names, suspension_rows)
from gaitshift.models.names import SPECS, model_path

FALL_HEIGHT_FRACTION = 0.6
"""A fall: the root body below this fraction of its standing height ..."""
FALL_UPRIGHT_MIN = 0.5
"""... or its up axis tilted more than 60 degrees (z component below 0.5)."""
BAD_STATE_WARNINGS = tuple(int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                                            mujoco.mjtWarning.mjWARN_BADQACC))
"""A divergence: any of MuJoCo's bad-state warnings (or a non-finite height), read every period;
automatic reset is off (models.body.load_model), so the diverged state is what the episode ends in."""
CONTACT_FRACTION = 0.05
"""A foot touches the ground (for gait-from-contacts and duty factors) when its load exceeds this
fraction of its standing share M g / n: a small threshold that ignores numerical chatter."""


class _BodyDefault:
    """The constructor default of a per-body field: ``EpisodeConfig.__post_init__`` replaces it
    with the body's value, so no built config ever holds it."""

    def __repr__(self) -> str:
        return "<the body's default>"


BODY_DEFAULT: Any = _BodyDefault()


def per_body(**values: Any) -> Any:
    """A field whose default depends on the body: one value per body of models/names.SPECS (a
    body left out is an error at import, so every body's config comes out complete)."""
    if set(values) != set(SPECS):
        raise TypeError(f"per_body needs one value for each of {', '.join(SPECS)}, got {', '.join(values)}")
    return field(default=BODY_DEFAULT, metadata={"per_body": MappingProxyType(dict(values))})


def _gains(name: str) -> dict[str, float]:
    """The bodies' calibrated read-out gain ``name`` (models/body.py DEFAULT_GAINS)."""
    return {body: getattr(g, name) for body, g in DEFAULT_GAINS.items()}


@dataclass(frozen=True)
class EpisodeConfig:
    """One embodied episode or sweep point, complete: every field holds a value of its type.

    Body-dependent defaults are written once, in the field (``per_body``); ``__post_init__`` fills
    them from ``model``, so ``EpisodeConfig(model="biped")``, ``make_config`` and a config loaded
    from a config.json all come out complete (a constructor hook rather than a factory: no second
    way to build a config can forget the defaults, and ``dataclasses.replace`` and pickling, which
    pass every field, leave them alone). Frozen: derive variants with ``make_config(base, ...)``,
    which refuses a change of body (the base's body defaults would come along).

    Adding a setting: one field here, with its type, default (``per_body(quadruped=..., biped=...)``
    where the bodies differ) and docstring; the controller reads it in ``controller_params``. Its
    ``--set`` parsing, checks, config.json and the loading of older files follow from the type.
    """

    model: str = "quadruped"
    """'quadruped' or 'biped'."""
    omega: float = 1.5
    """Intrinsic phase speed in reduced units omega_m (rad/s on the body = sigma * omega)."""
    duration: float = 20.0
    """Simulated seconds."""
    seed: int = 0
    """Seeds the random initial phases (uniform on [0, 2 pi)) of a fresh start."""
    feedback: str = "trunk"
    """'trunk': N_i from the measured g_x, g_y, psi; 'tegotae': N_i from the measured foot loads."""
    control_period: float = 0.01
    """s; must be a whole multiple of the model's timestep (2 ms in the packaged models)."""
    model_file: str | None = None
    """An MJCF to use instead of the packaged body (same names required, see
    gaitshift/models/names.py). None is a meaning, not a gap: the packaged body of the installed
    version (a path would tie a config.json to one checkout). A body of your own may need its own
    read-out gains (``gaitshift fit`` recalibrates them); the default gains are the packaged body's."""
    sigma: float = per_body(quadruped=7.913, biped=4.0)
    """Time scale (1/s): omega_rad_s = sigma * omega. Quadruped 7.913, from a fit of sigma with the
    bound's swing feed-forward (docs/embodied.md 12.20-12.21): over nine seeds every transition within
    10 % of the reduced model's in eight (three at 8.1, where the pronk held two cells too low going
    down) at the same agreement; 8.1 before (the best of 7.6-8.61 without that feed-forward, 12.10;
    8.61 before that, 12.8): strides from 1.0 Hz (trot at omega_m 1) to 6.3 Hz (pronk at 5).
    Biped 4: it steps slower (0.8-1.6 Hz strides over its walk range); faster stepping tipped it
    over sideways (docs/embodied.md)."""
    gain_roll: float = per_body(**_gains("k_roll"))
    """Trunk read-out gains (per rad, at the full lift H): the body's calibrated DEFAULT_GAINS
    (models/body.py)."""
    gain_pitch: float = per_body(**_gains("k_pitch"))
    gain_twist: float = per_body(**_gains("k_twist"))
    m: float = 2.0
    """The reduced model's m (standing load m/n per leg)."""
    hip_amplitude: float = per_body(quadruped=0.159, biped=0.08)
    """A (rad). Quadruped 0.159 (fit). The biped's sweep is small: wider stepping tipped it over
    sideways, and 0.08 (was 0.1) makes the first hop cell (omega_m 2.6 up) settle into a clean hop
    (flight >= 0.10) in seeds 0-4 rather than a shuffle."""
    lift_height: float = per_body(quadruped=0.0771, biped=0.05)
    """H (m). Quadruped 7.71 cm (fit). Biped 5 cm (was 4): with 4 cm the hop going down lost its
    flight below omega_m 2.6; above omega_m 2.28 the lift shrinks (lift_omega_ref) to what it was."""
    fore_push: float = per_body(quadruped=0.025, biped=0.0)
    """rad, fore-leg backward offset in contact (embodied-notes sections 3-4). Quadruped 0.025 (fit;
    the old 0.15 held the fore feet back and lagged the hind pair into a 'pronk with a lag'); the
    biped has no fore legs."""
    hip_mode: str = per_body(quadruped="gated", biped="hop_gated")
    """'gated' (contact-gated hip), 'phase' (-A cos theta) or 'hop_gated' (controllers.cpg.HIP_MODES).
    The biped's is hop-gated: the gated hip drifts to -1.5 A while standing, which tips a biped forward."""
    amp_omega_ref: float = per_body(quadruped=20.0, biped=7.2)
    """rad/s above which the hip amplitude shrinks as amp_omega_ref / omega. Biped 7.2 (omega_m
    1.8): a smaller sweep into the hop keeps the hopping feet together."""
    lift_omega_ref: float = per_body(quadruped=0.0, biped=9.12)
    """rad/s above which the foot lift shrinks as lift_omega_ref / omega (0: never; the read-out
    gains are scaled up by the same factor, controllers.cpg.lift_factor). Biped 9.12 (omega_m
    2.28): 5 cm x 9.12 = 4 cm x 11.4, the lift the hop had before, while the walk below 2.28
    steps with up to 5 cm; at omega_m 3.8 a 4 cm lift landed each foot twice a stride, 3 cm once."""
    trunk_filter: str = per_body(quadruped="roll+twist", biped="off")
    """Which measured channels pass through second-order low-passes with the reduced springs' k
    and gamma in mapped time (unit static gain): g'' = -gamma g' + k (g_meas - g), the springs'
    lag put back in software for a body whose own mode is too stiff (FILTER_CHOICES: off, roll,
    pitch, twist, their '+' pairs, all). Quadruped roll+twist: its twist hinge is stiff so that a
    diagonal pair's lifted corners do not collapse (a soft hinge kept every trot foot on the
    ground), and its roll has no lag of its own; its pitch is left to the body, whose falling front
    or rear already lags more than the k_y spring (docs/embodied.md). Biped off: its pelvis spring
    does the filtering in hardware, and the filter made fresh starts fall more (omega_m 3: 10 of
    10 seeds vs 1 of 10). Old configs' true / false read as every channel the body has (quadruped all, biped roll) / off."""
    pitch_filter_share: float = per_body(quadruped=0.0, biped=0.0)
    """Share s of g_y read through the pitch spring's software filter (trunk_filter's low-pass with
    k_y and gamma_y in mapped time), the rest read directly: g_y = (1 - s) g_measured + s g_filtered.
    It lags the pitch channel by a part of the spring's lag and, with unit static gain, leaves the
    calibration as it is. 0: the body's own pitch (the packaged bodies); 1 is trunk_filter with
    pitch. With a pitch tendon stiff enough to put the pronk's lower edge where the reduced
    model's is, the bound held past the grid's top; a share of 0.1 brings it back to 4.8-5.0, the
    lower edge at 3.2-3.4, but agreement going down pays (docs/embodied.md 12.19). Where
    trunk_filter includes pitch, 0."""
    stance_push: float = per_body(quadruped=0.370, biped=0.0)
    """Leg extension in stance as a fraction of H: the lift target is stance_push H sin theta while
    sin theta < 0 (controllers.cpg). Quadruped 0.370 (fit, docs/embodied.md 12.8): the stance legs push
    the trunk up a little, so the swing feet clear; it also weakens the standstill's feedback to
    that fraction of Eq. (2)'s (every leg stands in stance), so the body stands to a higher omega_m
    than the reduced model (reduced.stability, stance_forcing; docs/embodied.md 12.7); biped 0: its
    hop comes from the lift alone."""
    swing_clear: float = per_body(quadruped=0.312, biped=0.0)
    """Swing-clearance term (m of lift per m of drop): in swing the lift target adds swing_clear
    times how far the hip sits below its reach, so a foot does not land early because the trunk
    corner above it sags. Quadruped 0.312 (fit): larger values (0.5-1) let the trunk fall onto the
    lifted corners (7 of 24 sweep points fell at 1); biped 0."""
    swing_clear_omega_ref: float = per_body(quadruped=0.0, biped=0.0)
    """rad/s below which the swing-clearance term shrinks as omega / swing_clear_omega_ref (0: never;
    ``controllers.cpg.swing_clear_factor``). The term keeps a swinging foot off a trunk corner that
    sags under it, so a fast swing does not land early; in a slow stride that foot has time to land on
    the corner and catch the trunk, and the whole term lets the trunk tip further onto each lifted
    corner, the lean that holds the quadruped's low end one-sided (docs/embodied.md 12.14). 0 in the
    packaged bodies: with it the quadruped walks by its feet at omega_m 0.8, where the reduced model
    trots, and agrees with it less (12.14)."""
    lift_feedforward: float = per_body(quadruped=0.014, biped=0.0)
    """Fraction (0-1) of the suspension tendons' spring force on the commanded lifts that the lift
    targets cancel (``models.body.suspension_rows``): a bound's lift pattern stretches the pitch
    tendon, which pushes the swing pair back down and pulls the stance pair up (docs/embodied.md
    section 12.6); 0: off. Quadruped 0.014 (fit, section 12.8; 0.065 before the bar feet, 12.7);
    biped 0: no tendon couples its lifts. The static calibration moves with it, so the
    gains must be recalibrated for any other value, 0 included (``calibrate_gains(..., lift_feedforward=)``;
    ``fit`` does)."""
    trot_stride: float = per_body(quadruped=0.9, biped=0.0)
    """The trot's stride (k): the hip sweep, its rates and its limits, is lengthened by 1 + k s c_trot,
    c_trot = (1 + cos(LF - RH)) (1 + cos(RF - LH)) (1 - cos(LF - RF)) / 8 read from the CPG's phases
    each control period (1 in a trot's, 0 in a bound's, a pronk's or a pace's) and s the share
    ``controllers.cpg.trot_stride_factor`` gives between trot_stride_from and trot_stride_to. So the
    trot's stride lengthens with its speed, as an animal's does, while the bound and the pronk keep
    the sweep their bands were fitted with (a wider sweep at every omega lost the trot's slow end
    and the pronk: docs/embodied.md 12.9, 12.11; one scheduled by omega alone lost the bound going
    down at omega_m 2.0: 12.16). Quadruped 0.9, the smallest of those tried (0.7, 0.9, 1.1) whose
    fastest trot passed 1 body length/s in nine seeds: 1.03-1.07 (0.64 without) at the same nine-seed
    agreement (12.16; seven of nine with the bound's swing feed-forward at sigma 8.1, 12.20; at the
    packaged 7.913 three of nine, the others at 0.94-0.998, and 1.0 lost agreement in two, 12.21;
    eight of nine with the roll leveling, 12.22, and nine with the ramp below at 7.913's cells,
    12.25); 0: off. A quadruped only. Above about 1.4 (fore legs, with their push) to 1.5 the packaged body's
    back limit, -1.5 A (1 + trot_stride), passes the hips' ctrlrange (0.6 rad), where MuJoCo clamps
    the target. A config.json without it (written before it) runs with it at 0
    (``BEFORE_FIELD``)."""
    trot_stride_from: float = per_body(quadruped=9.50, biped=0.0)
    trot_stride_to: float = per_body(quadruped=17.41, biped=0.0)
    """rad/s: the trot's stride lengthening is 0 up to trot_stride_from and full from trot_stride_to.
    Quadruped 9.50 and 17.41, omega_m 1.2 and 2.2 at the packaged sigma 7.913: from one cell above the
    trot's first (1.0) to its last, where the bound takes over, so that last cell gets the whole
    lengthening (with it at every omega the slow trot is lost, 12.16). They were 9.72 and 17.82, the
    same cells at the sigma 8.1 they were fitted at; at 7.913 those sat at 1.23-2.25 and the top cell
    got 0.95 of it. Over 15 seeds the fastest trot is then 1.1 % faster (paired, +0.011 +- 0.006 body
    lengths/s) and past 1 body length/s in 15 (14 before), at the same agreement; on the 0.1 grid
    the trot ends at 2.3 going up, one cell early (docs/embodied.md 12.25). In rad/s, as the other
    references: a body at another sigma keeps them at the same stride frequencies."""
    bound_swing_feedforward: float = per_body(quadruped=0.5024, biped=0.0)
    """The bound's swing feed-forward (0-1): in a bound's phases each swinging leg cancels this
    fraction of the suspension tendons' force on its commanded lift, in place of lift_feedforward,
    read from the CPG's phases as c_bound = (1 + cos(LF - RF)) (1 + cos(LH - RH)) (1 - cos(LF - LH)) / 8
    each control period (1 in a bound's, 0 in a trot's, a pace's or a pronk's) and scheduled by omega
    between bound_swing_from and bound_swing_to (``controllers.cpg.bound_swing_factor``). The pitch
    tendon presses a slow bound's swinging pair onto the floor (docs/embodied.md 12.13); this lifts
    it higher, so the slow bound's feet clear the floor (the lowest foot 2.0-2.3 cm, median over the
    bound cells, against 1.0-1.1) with a bound's duty factor; they stay inverted. Quadruped 0.5024,
    from a fit with sigma and bound_swing_to (12.20-12.21; 0.4 at sigma 8.1 before): at the same
    agreement over nine seeds, every duty in range in 84-87 % of the named cells (73-76 % without)
    and every foot clear in 41-44 of 48 (37-40). The same on the swinging legs at every omega lost
    the pronk (12.13, 12.20). 0: off; a fraction between 0 and lift_feedforward lowers the
    swinging legs' share below lift_feedforward. A quadruped only;
    independent of lift_feedforward (with that 0 it still acts on a bound's swinging legs). The
    static calibration has no bound's phases, so the gains stand. A config.json without it (written
    before it) runs with it at 0 (``BEFORE_FIELD``)."""
    bound_swing_from: float = per_body(quadruped=16.0, biped=0.0)
    bound_swing_to: float = per_body(quadruped=23.59, biped=0.0)
    """rad/s: the bound's swing feed-forward is whole up to bound_swing_from and 0 from
    bound_swing_to. Quadruped 16 (omega_m 2.0 at sigma 8.1, the bound's lowest cell going down; 2.02
    at 7.913) and 23.59 (3.0, the fit's, 12.21; 25.7 at sigma 8.1 before): the slow, inverted
    bound, and not the fast one, whose loss of stability makes the pronk (with the feed-forward
    whole at every omega the bound held to 5 and no pronk formed, 12.20)."""
    roll_leveling: float = per_body(quadruped=0.04, biped=0.0)
    """Roll leveling (m of lift per unit of g_x; 0: off), a posture reflex outside the oscillator:
    every lift target moves by roll_leveling x s x g_mean x c_trot x a_x,i, with g_mean the g_x the
    CPG reads low-passed over roll_leveling_tau, s the share ``controllers.cpg.ramp`` gives between
    roll_leveling_from and roll_leveling_to and c_trot = (1 + cos(LF - RH)) (1 + cos(RF - LH)) (1 -
    cos(LF - RF)) / 8 from the CPG's phases (1 in a trot's, 0 in a bound's, a pronk's or a pace's, as
    for trot_stride). So while the phases are a trot's the legs on the side the trunk sags toward
    extend and the others shorten, as the vestibulospinal reflex of Kimura's Tekken extends the legs
    of the lower side. It levels the trot's mean lean onto one side (g_x -0.066 at omega_m 1.6 without
    it) and leaves its stride-by-stride roll, which the CPG reads, nearly whole. Ungated, it cost the
    bound's top cell (4.4 going up read "other" in nine seeds of nine of one probe, 29 of 45 in five
    others; docs/embodied.md 12.22). Quadruped 0.04: from four probes of the gated reflex on nine
    seeds each (12.22). The static calibration holds no leveling (its roll pattern is the lean it
    would cancel), so the gains stand. A quadruped only. A config.json without it (written before it)
    runs with it at 0 (``BEFORE_FIELD``)."""
    roll_leveling_tau: float = per_body(quadruped=4.0, biped=4.0)
    """s: the time constant of the roll leveling's low-pass (forward-Euler steps of dt / tau), 4-9 of
    the trot's strides, so a trot's roll, which changes sign each stride, is averaged out. Quadruped
    4 (2 in the other three probes, 12.22)."""
    roll_leveling_from: float = per_body(quadruped=7.1, biped=0.0)
    roll_leveling_to: float = per_body(quadruped=7.9, biped=0.0)
    """rad/s: the roll leveling's share is 0 up to roll_leveling_from and whole from
    roll_leveling_to. Quadruped 7.1 and 7.9 (omega_m 0.9 and 1.0, the trot's first cell): below
    7.1 the low end leans onto one side while the other steps, and leveling that lean turns it into
    a pace of the phases whose feet stand (12.22)."""
    swing_hold: float = per_body(quadruped=0.0, biped=0.0)
    """The loaded swing hold (0-1; 0: off), a reflex outside the oscillator: while a leg's phase
    swings and its foot is still loaded (the gated hip's contact test), that share of its lift
    target is withheld, x the share between swing_hold_from and swing_hold_to. A loaded foot cannot
    lift; shortening its leg only sinks the trunk onto it, and the CPG reads that tilt as the leg in
    swing. That is what holds the quadruped's low end in its one-sided state (one side's oscillators
    halted under a trunk that leans onto the other side, whose lifts sink it; docs/embodied.md
    12.27). At 1 the state is gone at omega_m 0.6, but no gait locks there and the body stands at
    0.4; on the packaged body the compare protocol loses agreement in three seed-directions
    (three cells in seed 2's down sweep, 0.76), so it is off; with the whole-grid fit's trial 29
    of 12.27 the feet clear the floor and keep their duty in range more often."""
    swing_hold_from: float = per_body(quadruped=7.1, biped=0.0)
    swing_hold_to: float = per_body(quadruped=7.9, biped=0.0)
    """rad/s: the loaded swing hold is whole up to swing_hold_from and 0 from swing_hold_to.
    Quadruped 7.1 and 7.9 (omega_m 0.9 and 1.0, the trot's first cell): the slow strides, and not the
    trot, whose swinging feet unload within the stride. Biped 0 and 0: it was never measured on the
    biped, so a biped that sets swing_hold must set its schedule too (refused otherwise)."""
    pitch_reflex: float = per_body(quadruped=0.0, biped=0.0)
    """The pitch reflex, R rad of hip target per rad of trunk pitch on each loaded leg: a nose-down
    trunk moves the loaded feet back, so the stance legs give the trunk a pitch stiffness that does
    not act through the swinging legs, as the pitch suspension tendon does (docs/embodied.md 12.13;
    an attitude control through the stance hips, as in Raibert's hopping machines). It reads the
    pitch from the g_y the CPG reads, g_y / K_pitch with K_pitch the gain in force at that omega
    (``gains``; g_y low-passed where trunk_filter includes pitch, in part by pitch_filter_share),
    and the static calibration, which runs with it, from the trunk itself: the two agree at rest. 0: off (the packaged bodies). The
    gains must be recalibrated for any other value (``calibrate_gains(..., pitch_reflex=)``; ``fit``
    does)."""
    start_ramp: float = 1.0
    """s over which the foot lift ramps from 0 to H on a fresh start (a continuation inside it
    resumes it, EpisodeState.start_ramp; one after it starts at H): seeded random phases can put
    every foot into swing at t = 0, and a biped dropped that way falls (1 of 3 seeds did without
    the ramp)."""
    transient: float = 0.5
    """Fraction of the duration discarded before metrics (gaits, speeds) are computed."""
    record: bool = True
    """Keep the trajectory arrays (False: metrics only, for sweeps)."""

    def __post_init__(self) -> None:
        if self.model not in SPECS:
            raise GaitshiftError(f"unknown model {self.model!r}; valid: {', '.join(SPECS)}")
        for f in dataclasses.fields(self):
            if getattr(self, f.name) is BODY_DEFAULT:
                object.__setattr__(self, f.name, f.metadata["per_body"][self.model])
        # trunk_filter was a switch: true / false (JSON or text) read as every channel the body has / off
        tf = self.trunk_filter
        if isinstance(tf, str) and tf.strip().lower() in _TRUE + _FALSE:
            tf = tf.strip().lower() in _TRUE
        if isinstance(tf, bool):
            object.__setattr__(self, "trunk_filter", ("roll" if self.model == "biped" else "all") if tf else "off")
        for name, kind in FIELD_TYPES.items():
            object.__setattr__(self, name, _checked(name, kind, getattr(self, name)))
        for name, (allowed, why) in NOT_APPLICABLE.get(self.model, {}).items():
            if getattr(self, name) not in allowed:
                raise GaitshiftError(f"{name} = {getattr(self, name)!r} does not apply to the {self.model} ({why}); "
                                     f"leave it at {' or '.join(repr(a) for a in allowed)}")
        if self.pitch_reflex != 0.0 and self.gain_pitch == 0.0:
            raise GaitshiftError(
                f"pitch_reflex {self.pitch_reflex:g} reads the trunk's pitch through gain_pitch, which is 0: "
                f"set gain_pitch to the gain calibrate_gains gives with pitch_reflex={self.pitch_reflex:g} "
                "(--set gain_pitch=...), or pitch_reflex=0")
        if self.pitch_filter_share != 0.0 and FILTER_CHANNELS[self.trunk_filter][1]:
            raise GaitshiftError(
                f"pitch_filter_share {self.pitch_filter_share:g} with trunk_filter {self.trunk_filter!r}, which "
                "already reads all of g_y through the filter: set pitch_filter_share=0, or a trunk_filter "
                "without pitch")
        # each scheduled reflex, where it is on: its schedule's two references in rad/s must rise
        for switch, ref, what in (("trot_stride", "trot_stride", "the trot's stride lengthens"),
                                  ("roll_leveling", "roll_leveling", "the roll leveling's share rises"),
                                  ("bound_swing_feedforward", "bound_swing", "the bound's swing feed-forward fades out"),
                                  ("swing_hold", "swing_hold", "the loaded swing hold fades out")):
            lo, hi = getattr(self, f"{ref}_from"), getattr(self, f"{ref}_to")
            if getattr(self, switch) > 0.0 and not hi > lo:
                raise GaitshiftError(f"{ref}_to ({hi:g} rad/s) must exceed {ref}_from ({lo:g} rad/s): {what} "
                                     f"between them; set both, or {switch}=0")
        if self.bound_swing_feedforward > 0.0 and 0.0 < self.lift_feedforward < MIN_FEEDFORWARD:
            raise GaitshiftError(
                f"lift_feedforward {self.lift_feedforward:g} is too small for bound_swing_feedforward, which "
                f"scales its rows by the ratio of the two: set lift_feedforward to 0 or at least "
                f"{MIN_FEEDFORWARD:g}")
        updates = self.duration / self.control_period
        if updates < MIN_CONTROL_UPDATES * (1 - 1e-9):
            raise GaitshiftError(
                f"duration {self.duration:g} s holds {updates:.3g} control periods of {self.control_period:g} s; "
                f"an episode needs at least {MIN_CONTROL_UPDATES}: give it at least "
                f"{MIN_CONTROL_UPDATES * self.control_period:g} s, or a shorter control period (a whole "
                f"multiple of the body's physics step)")
        # phase advance of the fastest oscillator per control update: sigma (omega + m) period
        rate = self.sigma * (self.omega + self.m)
        if rate * self.control_period > MAX_PHASE_PER_UPDATE:
            raise GaitshiftError(
                f"omega {self.omega:g} and m {self.m:g} at sigma {self.sigma:g} 1/s move the "
                f"CPG phase up to {rate * self.control_period:.3g} rad per control update of {self.control_period:g} s "
                f"(at most {MAX_PHASE_PER_UPDATE:.2f}); lower omega, sigma or m, or the control period")

    def preflight(self) -> dict[str, Any]:
        """Everything checkable without simulating: the model file loads and its names fit, the
        control period is a whole number of physics steps; returns the episode's sizes
        (physics and control steps, estimated trajectory bytes) for size limits."""
        model = _load(self)  # (its names and weight checked there)
        self.check_lift_reach(model)
        dt_phys = float(model.opt.timestep)
        nsub = control_substeps(self.control_period, dt_phys)
        n_ctrl = int(round(self.duration / (nsub * dt_phys)))
        n = SPECS[self.model].n_legs
        # per recorded control update: the float arrays of the loop (and their trajectory copies)
        row = 8 * (5 * n + 3 * model.nu + (model.nq + model.nv if self.record else 0) + 8) * 2 + 160
        return {"timestep": dt_phys, "substeps": nsub, "control_steps": n_ctrl,
                "physics_steps": n_ctrl * nsub, "bytes": (n_ctrl + 1) * row}

    def check_lift_reach(self, model: mujoco.MjModel | None = None) -> None:
        """The lift H and the stance extension inside the body's lift servos' ctrlrange
        (``models.body.check_lift_reach``); every end of a sweep or corner of a fit is checked, since
        lift_height and stance_push can be swept or searched."""
        check_lift_reach(model if model is not None else _load(self), SPECS[self.model], self.lift_height,
                         self.stance_push)

    def gains(self) -> TrunkGains:
        g = TrunkGains(k_roll=self.gain_roll, k_pitch=self.gain_pitch, k_twist=self.gain_twist)
        f = lift_factor(self.lift_omega_ref, self.omega_rad_s)
        # calibrated at the full lift H; the gains scale as 1 / lift
        return g if f == 1.0 else TrunkGains(g.k_roll / f, g.k_pitch / f, g.k_twist / f)

    @property
    def omega_rad_s(self) -> float:
        return self.sigma * self.omega

    def _pitch_reflex_per_g_y(self) -> float:
        """The controller's hip offset per unit of g_y: -R / K_pitch, K_pitch the gain in force at
        this omega (``gains``; nonzero wherever R is, __post_init__)."""
        return -self.pitch_reflex / self.gains().k_pitch if self.pitch_reflex != 0.0 else 0.0

    def controller_params(self, model: mujoco.MjModel, lift_act: list[int]) -> ControllerParams:
        """The controller's constants for this config on ``model`` (whose lift servos are
        ``lift_act``): the lift feed-forward is read from the body's own tendons."""
        return ControllerParams(omega_m=self.omega, sigma=self.sigma, m=self.m, feedback=self.feedback,
                                hip_amplitude=self.hip_amplitude, lift_height=self.lift_height,
                                fore_push=self.fore_push, hip_mode=self.hip_mode,
                                amp_omega_ref=self.amp_omega_ref, lift_omega_ref=self.lift_omega_ref,
                                stance_push=self.stance_push, swing_clear=self.swing_clear,
                                swing_clear_omega_ref=self.swing_clear_omega_ref,
                                trot_stride=self.trot_stride, trot_stride_from=self.trot_stride_from,
                                trot_stride_to=self.trot_stride_to,
                                bound_swing_from=self.bound_swing_from, bound_swing_to=self.bound_swing_to,
                                roll_leveling=self.roll_leveling, roll_leveling_tau=self.roll_leveling_tau,
                                roll_leveling_from=self.roll_leveling_from, roll_leveling_to=self.roll_leveling_to,
                                swing_hold=self.swing_hold, swing_hold_from=self.swing_hold_from,
                                swing_hold_to=self.swing_hold_to,
                                pitch_reflex=self._pitch_reflex_per_g_y(), **self._feedforward(model, lift_act))

    def _feedforward(self, model: mujoco.MjModel, lift_act: list[int]) -> dict[str, Any]:
        """The lift feed-forward's rows and the bound's swing gain on them: rows scaled by
        lift_feedforward and a swinging leg of a bound's phases multiplied by 1 + (f / lift_feedforward
        - 1) s_b c_bound; with lift_feedforward 0, rows scaled by f, 0 outside a bound's swinging legs
        and s_b c_bound on them (none where s_b is 0 at this omega, so nothing is added)."""
        ff, f = self.lift_feedforward, self.bound_swing_feedforward
        if ff > 0.0:
            return {"bound_swing_gain": f / ff - 1.0 if f > 0.0 else 0.0,
                    "lift_coupling": lift_coupling(model, lift_act, ff)}
        if f == 0.0 or bound_swing_factor(self.bound_swing_from, self.bound_swing_to, self.omega_rad_s) == 0.0:
            return {"bound_swing_gain": 0.0, "lift_coupling": ()}
        return {"bound_swing_gain": 1.0, "feedforward_base": 0.0, "lift_coupling": lift_coupling(model, lift_act, f)}


def lift_coupling(model: mujoco.MjModel, lift_act: list[int], fraction: float) -> tuple:
    """``ControllerParams.lift_coupling`` for a feed-forward of ``fraction`` (0: none)."""
    if fraction == 0.0:
        return ()
    return tuple((c, tuple(fraction * v for v in b)) for c, b in suspension_rows(model, lift_act))


MAX_SEED = 2**63 - 1
MAX_SETTING = 1e6
"""Numeric settings beyond this magnitude are refused (no body or controller is meaningful there)."""
MIN_CONTROL_UPDATES = 10
MIN_FEEDFORWARD = 1e-6
"""The smallest nonzero lift_feedforward beside bound_swing_feedforward (their ratio scales the rows)."""
MAX_PHASE_PER_UPDATE = 1.5
"""rad: the CPG update (one explicit step per control period) must resolve each stride."""

NOT_APPLICABLE: dict[str, dict[str, tuple[tuple[Any, ...], str]]] = {
    "biped": {"gain_pitch": ((0.0,), "Eq. (3)-(4) have no g_y"), "gain_twist": ((0.0,), "Eq. (3)-(4) have no psi"),
              "fore_push": ((0.0,), "it has no fore legs"),
              "lift_feedforward": ((0.0,), "no suspension tendon couples its lifts"),
              "pitch_reflex": ((0.0,), "Eq. (3)-(4) have no g_y"),
              "pitch_filter_share": ((0.0,), "Eq. (3)-(4) have no g_y"),
              "trot_stride": ((0.0,), "a biped does not trot"),
              "trot_stride_from": ((0.0,), "a biped does not trot"),
              "trot_stride_to": ((0.0,), "a biped does not trot"),
              "bound_swing_feedforward": ((0.0,), "a biped does not bound"),
              "bound_swing_from": ((0.0,), "a biped does not bound"),
              "bound_swing_to": ((0.0,), "a biped does not bound"),
              "roll_leveling": ((0.0,), "it levels a trot's roll, and a biped does not trot"),
              "roll_leveling_tau": ((4.0,), "it levels a trot's roll, and a biped does not trot"),
              "roll_leveling_from": ((0.0,), "it levels a trot's roll, and a biped does not trot"),
              "roll_leveling_to": ((0.0,), "it levels a trot's roll, and a biped does not trot"),
              "trunk_filter": (("off", "roll"), "it has no pitch or twist channel")},
}
"""Settings that mean nothing for a body, with the values they may hold: a user who sets one is
told so, instead of a run that silently ignores it."""
FIELD_TYPES: dict[str, Any] = typing.get_type_hints(EpisodeConfig)
"""Each field's type (float, int, bool, str or str | None): what --set converts to and checks."""
FILTER_CHANNELS: dict[str, tuple[bool, bool, bool]] = {
    "off": (False, False, False), "roll": (True, False, False), "pitch": (False, True, False),
    "twist": (False, False, True), "roll+pitch": (True, True, False), "roll+twist": (True, False, True),
    "pitch+twist": (False, True, True), "all": (True, True, True)}
"""trunk_filter values and the channels each low-passes: (g_x = roll, g_y = pitch, psi = twist)."""
FILTER_CHOICES = tuple(FILTER_CHANNELS)
CHOICES: dict[str, tuple[str, ...]] = {"model": tuple(SPECS), "feedback": FEEDBACK_MODES, "hip_mode": HIP_MODES,
                                       "trunk_filter": FILTER_CHOICES}
# (low, low included, high, high included) of the numbers with a range; other numbers: any finite
RANGES: dict[str, tuple[float, bool, float, bool]] = {
    "omega": (0.0, True, math.inf, True), "duration": (0.0, False, math.inf, True),
    "control_period": (0.0, False, math.inf, True), "sigma": (0.0, False, math.inf, True),
    "m": (0.0, True, math.inf, True), "hip_amplitude": (0.0, True, math.inf, True),
    "lift_height": (0.0, True, math.inf, True), "amp_omega_ref": (0.0, True, math.inf, True),
    "lift_omega_ref": (0.0, True, math.inf, True), "start_ramp": (0.0, True, math.inf, True),
    "swing_clear_omega_ref": (0.0, True, math.inf, True),
    "stance_push": (0.0, True, 1.0, True), "swing_clear": (0.0, True, math.inf, True),
    "lift_feedforward": (0.0, True, 1.0, True), "transient": (0.0, True, 1.0, False),
    "pitch_reflex": (0.0, True, math.inf, True),
    "pitch_filter_share": (0.0, True, 1.0, True),
    "trot_stride": (0.0, True, math.inf, True), "trot_stride_from": (0.0, True, math.inf, True),
    "trot_stride_to": (0.0, True, math.inf, True),
    "bound_swing_feedforward": (0.0, True, 1.0, True), "bound_swing_from": (0.0, True, math.inf, True),
    "bound_swing_to": (0.0, True, math.inf, True),
    "roll_leveling": (0.0, True, math.inf, True), "roll_leveling_tau": (0.0, False, math.inf, True),
    "roll_leveling_from": (0.0, True, math.inf, True), "roll_leveling_to": (0.0, True, math.inf, True),
    "swing_hold": (0.0, True, 1.0, True), "swing_hold_from": (0.0, True, math.inf, True),
    "swing_hold_to": (0.0, True, math.inf, True),
}
UNBOUNDED = ("duration",)
"""Numbers exempt from MAX_SETTING (an episode's length has its own size limits)."""
EPISODE_TIMING = ("duration", "control_period", "start_ramp", "transient")
NUMERIC_FIELDS = tuple(n for n, t in FIELD_TYPES.items() if t is float and n not in EPISODE_TIMING)
"""EpisodeConfig fields a sweep may vary (numbers that keep their meaning from point to point)."""
_TRUE, _FALSE = ("true", "yes", "on", "1"), ("false", "no", "off", "0")


def _checked(name: str, kind: Any, v: Any) -> Any:
    """``v`` as a value of the field's type (an int where a float is meant becomes that float), or
    a one-line GaitshiftError that says what the field takes."""
    if kind is bool:
        if not isinstance(v, bool):
            raise GaitshiftError(f"{name} must be true or false, got {v!r}")
        return v
    if kind is int:  # the seed
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= MAX_SEED:
            raise GaitshiftError(f"{name} must be a whole number from 0 to {MAX_SEED}, got {v!r}")
        return v
    if kind is float:
        lo, lo_in, hi, hi_in = RANGES.get(name, (-math.inf, True, math.inf, True))
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                or not (v >= lo if lo_in else v > lo) or not (v <= hi if hi_in else v < hi):
            if math.isinf(lo):
                want = "a finite number"
            elif math.isinf(hi):
                want = f"a finite number {'>=' if lo_in else '>'} {lo:g}"
            else:
                want = f"in {'[' if lo_in else '('}{lo:g}, {hi:g}{']' if hi_in else ')'}"
            raise GaitshiftError(f"{name} must be {want}, got {v!r}")
        if name not in UNBOUNDED and abs(v) > MAX_SETTING:
            raise GaitshiftError(f"{name} = {v:g} is out of range (|{name}| <= {MAX_SETTING:g})")
        return float(v)
    if name in CHOICES:
        if v not in CHOICES[name]:
            raise GaitshiftError(f"unknown {name} {v!r}; valid: {', '.join(CHOICES[name])}")
        return v
    if kind == (str | None):  # model_file
        if v is not None and not isinstance(v, str):
            raise GaitshiftError(f"{name} must be a path, got {v!r}")
        return v
    raise TypeError(f"EpisodeConfig.{name}: no check for its type {kind!r}")  # a new field's type: add one


def parse_settings(texts: Mapping[str, str]) -> dict[str, Any]:
    """``--set NAME=TEXT`` values converted by each field's type (bool: true/false, yes/no, on/off,
    1/0; int; float; a choice or a path as given). An unknown name, or text that is not of the
    field's type, is a one-line GaitshiftError; ranges and choices are checked by EpisodeConfig."""
    _check_names(texts, "episode setting")
    out: dict[str, Any] = {}
    for name, text in texts.items():
        kind = FIELD_TYPES[name]
        t = text.strip()
        if kind is bool:
            if t.lower() not in _TRUE + _FALSE:
                raise GaitshiftError(f"--set {name}={text}: {name} must be true or false")
            out[name] = t.lower() in _TRUE
        elif kind is int or kind is float:
            try:
                out[name] = int(t, 10) if kind is int else float(t)
            except ValueError:
                raise GaitshiftError(f"--set {name}={text}: {name} must be "
                                     f"{'a whole number' if kind is int else 'a number'}") from None
        else:
            out[name] = t
    return out


BEFORE_FIELD: dict[str, Any] = {"trot_stride": 0.0, "bound_swing_feedforward": 0.0, "roll_leveling": 0.0}
"""Fields a config.json written before them lacks, with the value its episodes ran with, where
today's default differs: such a file reproduces its own numbers (the trot's stride, packaged since
docs/embodied.md 12.16, the bound's swing feed-forward, since 12.20, and the roll leveling, since
12.22, were not there before)."""


def stored_settings(stored: Mapping[str, Any]) -> dict[str, Any]:
    """The settings of a config.json's "config" object: null means the body's default (files
    written before every field had a value left the body-dependent ones null); a field the file
    predates takes the value it ran with (``BEFORE_FIELD``); unknown names are an error."""
    _check_names(stored, "setting in the file")
    return {**{k: v for k, v in BEFORE_FIELD.items() if k not in stored},
            **{k: v for k, v in stored.items() if v is not None}}


def _check_names(values: Mapping[str, Any], what: str) -> None:
    unknown = [k for k in values if k not in FIELD_TYPES]
    if unknown:
        raise GaitshiftError(f"unknown {what} {unknown[0]!r}; valid: {', '.join(FIELD_TYPES)}")


def make_config(base: EpisodeConfig | None = None, **values: Any) -> EpisodeConfig:
    """EpisodeConfig from the body's defaults (or ``base``) with ``values`` set; unknown names are a
    GaitshiftError listing the valid ones. A base keeps its body: another ``model`` is refused
    (the base's body defaults would come along); build the other body's config afresh."""
    _check_names(values, "episode setting")
    if base is None:
        return EpisodeConfig(**values)
    if values.get("model", base.model) != base.model:
        raise GaitshiftError(f"a {base.model} config cannot become a {values['model']} one; "
                             f"build it with make_config(model={values['model']!r}, ...)")
    return dataclasses.replace(base, **values)


@dataclass(frozen=True)
class EpisodeState:
    """Everything a continuation needs: MuJoCo state plus the controller's phases and hip targets."""

    model: str
    time: float
    qpos: np.ndarray
    qvel: np.ndarray
    act: np.ndarray
    ctrl: np.ndarray
    qacc_warmstart: np.ndarray
    """The constraint solver's warm start: carried so a continued segment is bit-identical to one
    uninterrupted run."""
    sensordata: np.ndarray
    """Carried because the touch sensors are acceleration-stage: after mj_step1 they still hold
    the values of the last mj_step2, which a restore cannot recompute."""
    theta: tuple[float, ...]
    hip: tuple[float, ...]
    trunk_filter: tuple[float, ...] = ()
    """(g_x, g_y, psi, and their rates) of the software trunk filter, when it is on."""
    roll_leveling: float = 0.0
    """The roll leveling's low-passed g_x (``EpisodeConfig.roll_leveling``; 0 where it is off)."""
    start_ramp: tuple[float, float] = (0.0, 0.0)
    """(s of the fresh start's lift ramp run so far, s in that ramp) where the state was saved inside
    it, so a continuation resumes the ramp where it stopped (one uninterrupted run's numbers, at any
    control period); (0, 0) once it is over."""
    seed: int = 0
    """The seed of the fresh start this state continues (its random phases). A continued segment
    uses no randomness; a sweep passes the seed on so every row of a lane names its start."""


@dataclass(frozen=True)
class EpisodeResult:
    config: EpisodeConfig
    metrics: dict[str, Any]
    trajectory: dict[str, np.ndarray]
    end_state: EpisodeState
    versions: dict[str, str] = field(default_factory=dict)
    body_sha256: str | None = None
    """The MJCF's digest as it was when the episode began (``body_digest``; None: read at saving)."""


def control_substeps(control_period: float, timestep: float) -> int:
    """Physics steps per control update; a period that is not a whole multiple is an error."""
    n = round(control_period / timestep)
    if n < 1 or abs(n * timestep - control_period) > 1e-9 * max(control_period, timestep):
        raise GaitshiftError(f"control_period {control_period!r} s is not a whole multiple of the "
                             f"physics timestep {timestep!r} s; use a multiple such as {max(n, 1) * timestep:g}")
    return n


def body_digest(config: EpisodeConfig) -> str:
    """sha256 of the MJCF file the episode runs (its model_file, or the packaged body's): the one
    input a config.json does not hold, so outputs and point stores carry it."""
    path = config.model_file if config.model_file is not None else str(model_path(config.model))
    if not os.path.isfile(path):
        raise GaitshiftError(f"model_file {path!r} " + ("is a folder; give an MJCF file" if os.path.isdir(path)
                                                        else "does not exist"))
    try:
        with open(path, "rb") as fh:
            return hashlib.sha256(fh.read()).hexdigest()
    except OSError as exc:
        raise GaitshiftError(f"model_file {path!r} cannot be read ({exc.strerror}); give an MJCF file that exists") from None


def stored_sha256(data: Mapping[str, Any]) -> str | None:
    """A config.json's "body_sha256" (None in a file from before outputs carried it)."""
    sha = data.get("body_sha256")
    return sha if isinstance(sha, str) else None


def located_config(data: Mapping[str, Any], config_path: str | os.PathLike) -> dict[str, Any]:
    """A config.json's "config" object with its relative ``model_file`` located
    (``locate_model_file``), as `run --config` and `render` read it."""
    fields = dict(data["config"])
    if isinstance(fields.get("model_file"), str):
        fields["model_file"] = locate_model_file(fields["model_file"], config_path, stored_sha256(data))
    return fields


def body_change(data: Mapping[str, Any], config: EpisodeConfig) -> str | None:
    """"sha256 <then>, now <now>" where the body ``config`` runs on is not the one a config.json
    recorded (its body_sha256); None where it is, or where the file records none."""
    then = stored_sha256(data)
    if then is None:
        return None
    now = body_digest(config)
    return None if now == then else f"sha256 {then[:12]}, now {now[:12]}"


def locate_model_file(stored: str, config_path: str | os.PathLike, sha256: str | None = None) -> str:
    """The MJCF a config.json's relative ``model_file`` names. It was written as typed, relative to
    the folder the command ran in, which a later command need not share: the path as it stands, then
    under the config's folder and each folder above it (a run's --out usually lies below where it
    was started), the first file whose sha256 is the stored ``body_sha256``, else the first that
    exists (an edited body: the caller's note says it changed); the stored path where none exists
    (the error that follows names it)."""
    if os.path.isabs(stored):
        return stored
    here = Path(config_path).resolve().parent
    candidates = [Path(stored)] + [d / stored for d in (here, *here.parents)]
    found = [c for c in candidates if c.is_file()]
    for c in found:
        with open(c, "rb") as fh:
            if sha256 is None or hashlib.sha256(fh.read()).hexdigest() == sha256:
                return str(c)
    return str(found[0]) if found else stored


def _load(config: EpisodeConfig) -> mujoco.MjModel:
    """The episode's compiled body, shared read-only: a sweep loads the same MJCF for every
    point, and compiling it cost ~8 ms of a 10 s point's ~130 ms. Keyed by the file's contents,
    so an edited file is compiled again; callers never change the model (a Batch copies it)."""
    path = config.model_file if config.model_file is not None else str(model_path(config.model))
    return _compiled_model(path, body_digest(config), config.model)


@functools.lru_cache(maxsize=160)  # a fit round holds up to 64 candidates' bodies
def _compiled_model(path: str, digest: str, kind: str) -> mujoco.MjModel:
    """The compiled body, checked once as a ``kind`` body: what it lacks is named before what it
    weighs (a refused file is not cached, so it is named again on every try)."""
    model = load_model(path)
    require_names(model, SPECS[kind])
    check_weight(model, SPECS[kind])
    return model


def _warning_counts(data: mujoco.MjData) -> dict[str, int]:
    out = {}
    for name, w in mujoco.mjtWarning.__members__.items():
        if name == "mjNWARNING":
            continue
        n = int(data.warning[int(w)].number)
        if n:
            out[name] = n
    return out


def run_segment(state: EpisodeState | None, config: EpisodeConfig) -> tuple[EpisodeState, dict[str, Any]]:
    """One sweep point: simulate ``config`` from ``state`` (None = fresh start); (end state, metrics)."""
    res = run_episode(config, state)
    return res.end_state, res.metrics


def run_episode(config: EpisodeConfig, state: EpisodeState | None = None, *,
                on_progress: Callable[[int, int], None] | None = None) -> EpisodeResult:
    """Simulate one episode from a fresh start (or ``state``) and compute its metrics: a batch of
    one in the batched engine (``engine.run_batch``; bit-identical to ``simulate_reference``).
    ``on_progress(done, total)`` is called every ``PROGRESS_EVERY`` control updates."""
    from .engine import run_batch
    digest = body_digest(config)
    return dataclasses.replace(run_batch([config], [state], nthread=1, on_progress=on_progress)[0],
                               body_sha256=digest)


RAMP_KICK = 1e-2
"""rad: the Gaussian phase kick between a ramp's segments (the sweeps' default perturbation)."""


def ramp_values(start: float, stop: float, step: float) -> list[float]:
    """omega_m of a ramp episode's segments: start -> stop by step, then back down to start."""
    from .sweep import grid
    up = list(grid(start, stop, step))
    return up + up[-2::-1]


def run_ramp(config: EpisodeConfig, omegas: list[float], *,
             on_progress: Callable[[int, int], None] | None = None) -> EpisodeResult:
    """One continuous episode whose omega_m steps through ``omegas`` (each segment
    config.duration / len(omegas) s, continuing from the last): the source's sweep as a film.

    The trajectory is the segments' concatenated (each segment's last row, which the next one's
    first repeats with its control update, dropped; forward distance accumulated), with ``omega_m`` per row and
    ``caption_time``/``caption_text`` (each segment's start, its omega_m and the gaits read from its
    contacts and phases) for the video. ``metrics["ramp"]`` holds every segment's metrics; a fall
    ends the ramp there.
    """
    if not omegas:
        raise GaitshiftError("a ramp needs at least one omega_m")
    seg = config.duration / len(omegas)
    state: EpisodeState | None = None
    parts: list[dict[str, np.ndarray]] = []
    segments: list[dict[str, Any]] = []
    captions: list[tuple[float, str]] = []
    result = None
    offset = 0.0
    for i, w in enumerate(omegas):
        cfg = dataclasses.replace(config, omega=float(w), duration=seg)
        result = run_episode(cfg, state)
        traj = dict(result.trajectory)
        m = result.metrics
        if traj:
            if parts:
                # the seam: the previous segment's last row is this one's first (same time, pose and
                # loads) without its control update (ctrl 0, contact flags a period old): keep this one
                parts[-1] = {k: v[:-1] for k, v in parts[-1].items()}
            traj["forward_distance"] = traj["forward_distance"] + offset
            offset = float(traj["forward_distance"][-1]) if traj["forward_distance"].size else offset
            traj["omega_m"] = np.full(traj["time"].shape, float(w))
            parts.append(traj)
            captions.append((float(result.trajectory["time"][0]),
                             f"omega_m {w:g}   contacts: {m.get('gait_contacts')}   phases: {m.get('gait_cpg')}"))
        segments.append({"omega_m": float(w), **{k: m.get(k) for k in (
            "gait_cpg", "gait_contacts", "forward_speed_m_s", "flight_fraction_contacts",
            "duty_factor_contacts", "stride_frequency_hz", "fell", "diverged")}})
        if on_progress is not None:
            on_progress(i + 1, len(omegas))
        if m.get("fell") or m.get("diverged"):
            break
        # the sweeps' seeded phase kick between points, so a symmetric state can leave an
        # unstable branch here too
        kick = np.random.default_rng([config.seed, 0, i + 1]).normal(0.0, RAMP_KICK, len(result.end_state.theta))
        state = dataclasses.replace(result.end_state,
                                    theta=tuple(float(t) for t in np.asarray(result.end_state.theta) + kick))
    traj = {k: np.concatenate([p_[k] for p_ in parts]) for k in parts[0]} if parts else {}
    if traj:
        traj["caption_time"] = np.array([c[0] for c in captions])
        traj["caption_text"] = np.array([c[1] for c in captions])
    metrics = {"model": config.model, "ramp": segments, "segment_s": seg, "seed": int(config.seed),
               "fell": any(x["fell"] for x in segments), "diverged": any(x["diverged"] for x in segments)}
    return EpisodeResult(config, metrics, traj, result.end_state, versions(), result.body_sha256)


def filter_coefficients(config: EpisodeConfig) -> tuple[list[float], list[float]]:
    """The trunk filter's (rad/s)^2 stiffnesses and 1/s dampings in physical time: the reduced
    springs' k and gamma mapped by sigma (Eq. (2) / (5); the biped's y and psi are unused)."""
    sg = config.sigma
    if config.model == "quadruped":
        qp = QuadrupedParams()
        kk, gg = (qp.k_x, qp.k_y, qp.k_psi), (qp.gamma_x, qp.gamma_y, qp.gamma_psi)
    else:
        bp = BipedParams()
        kk, gg = (bp.k_x, 1.0, 1.0), (bp.gamma_x, 1.0, 1.0)
    return [k_ * sg * sg for k_ in kk], [g_ * sg for g_ in gg]


def filter_shares(config: EpisodeConfig) -> tuple[float, float, float]:
    """(roll, pitch, twist): the share of g_x, g_y, psi read through the trunk filter (1 for the
    channels trunk_filter names, pitch_filter_share for an unnamed pitch, else 0)."""
    roll, pitch, twist = FILTER_CHANNELS[config.trunk_filter]
    return float(roll), (1.0 if pitch else config.pitch_filter_share), float(twist)


PROGRESS_EVERY = 200
"""Control updates between progress reports (2 s of body time at 10 ms)."""


def simulate_reference(config: EpisodeConfig, state: EpisodeState | None,
                       on_progress: Callable[[int, int], None] | None = None) -> EpisodeResult:
    """The plain closed loop on one MjData (mj_step1 / mj_step2): the reference the batched
    engine is tested against, bit for bit."""
    spec = SPECS[config.model]
    model = _load(config)
    data = mujoco.MjData(model)
    dt_phys = float(model.opt.timestep)
    nsub = control_substeps(config.control_period, dt_phys)
    dt = nsub * dt_phys
    n_ctrl = int(round(config.duration / dt))
    body = Body(model, data, spec, config.gains())
    n = spec.n_legs

    if state is None:
        mujoco.mj_resetDataKeyframe(model, data, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home"))
        rng = np.random.default_rng(config.seed)
        theta0 = [float(v) for v in rng.uniform(0.0, 2.0 * np.pi, n)]
        hip0, leveling0 = None, 0.0
    else:
        if state.model != config.model:
            raise GaitshiftError(f"state is for {state.model!r}, config for {config.model!r}")
        if state.qpos.shape != (model.nq,) or state.qvel.shape != (model.nv,) \
                or state.ctrl.shape != (model.nu,):
            raise GaitshiftError("state does not fit this model (qpos/qvel/ctrl sizes differ); "
                                 "continue only with the model file that produced it")
        mujoco.mj_resetData(model, data)
        data.qpos[:] = state.qpos
        data.qvel[:] = state.qvel
        data.act[:] = state.act
        data.ctrl[:] = state.ctrl
        data.qacc_warmstart[:] = state.qacc_warmstart
        data.sensordata[:] = state.sensordata
        data.time = state.time
        theta0, hip0, leveling0 = list(state.theta), list(state.hip), state.roll_leveling
    # Loop invariant: the kinematics and sensors in data match qpos/qvel (mj_step1 done), so the
    # controller reads the current state, not the one a physics step earlier.
    mujoco.mj_step1(model, data)
    ctrl_p = config.controller_params(model, body.lift_act)
    cpg = CPGController(spec, ctrl_p, theta0, body.weight, hip0, leveling0)

    # Records, one row per control update (the state *before* the update): preallocated arrays
    # filled by array-to-array copies (no per-step allocation) plus a list of scalar tuples.
    rec = config.record
    T = n_ctrl + 1
    t_rec = np.zeros(T)
    theta_rec = np.zeros((T, n))
    load_rec = np.zeros((T, n))
    foot_rec = np.zeros((T, n))
    sole_rec = np.zeros((T, n))
    cont_rec = np.zeros((T, n), dtype=bool)
    af_rec = np.zeros((T, model.nu))
    av_rec = np.zeros((T, model.nu))
    ctrl_rec = np.zeros((T, model.nu))
    qpos_rec = np.zeros((T, model.nq)) if rec else None
    qvel_rec = np.zeros((T, model.nv)) if rec else None
    scal_l: list[tuple[float, float, float, float]] = []     # g_x, g_y, psi, forward distance

    ctrl = data.ctrl
    touch = body.touch
    cpg.bind(ctrl, touch, body.hip_act, body.lift_act)
    theta_a, load_a, cont_a = cpg._k_theta, cpg._k_loads, cpg._k_contact
    act_force, act_vel = data.actuator_force, data.actuator_velocity
    warn_badqacc = data.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)]
    bad_state = [data.warning[w] for w in BAD_STATE_WARNINGS]
    fall_h = FALL_HEIGHT_FRACTION * spec.standing_height
    fell, diverged, fall_time = False, False, None
    # Forward distance: CoM displacement projected on the current heading, accumulated per
    # control period, so a body that turns is still measured along its own forward axis.
    fwd, cx_prev, cy_prev = 0.0, body.com_x(), body.com_y()
    ramp_from, ramp_steps = start_ramp_periods(config, state, dt)
    mj_step, mj_step1, mj_step2 = mujoco.mj_step, mujoco.mj_step1, mujoco.mj_step2
    snapshot, heading, step, soles = body.snapshot, body.heading, cpg.step_bound, body.sole_heights
    drop_a = np.zeros(n)
    isfinite = math.isfinite
    share = filter_shares(config)
    filt = any(share)
    fw, fc = filter_coefficients(config)
    g0 = body.trunk_state() if state is None else state.trunk_filter
    fg, fv = list(g0[:3]), (list(g0[3:]) if len(g0) > 3 else [0.0, 0.0, 0.0])
    k_done = 0
    for k in range(T):
        g_x, g_y, psi, cx, cy, z, up = snapshot()
        before = (list(fg), list(fv))  # a continuation reads this row again: update the filter once
        if filt:
            # semi-implicit Euler in physical time: v += dt (-c v + w2 (meas - g)); g += dt v
            fv[0] += dt * (-fc[0] * fv[0] + fw[0] * (g_x - fg[0])); fg[0] += dt * fv[0]
            fv[1] += dt * (-fc[1] * fv[1] + fw[1] * (g_y - fg[1])); fg[1] += dt * fv[1]
            fv[2] += dt * (-fc[2] * fv[2] + fw[2] * (psi - fg[2])); fg[2] += dt * fv[2]
            g_x, g_y, psi = (trunk_read(share[0], g_x, fg[0]), trunk_read(share[1], g_y, fg[1]),
                             trunk_read(share[2], psi, fg[2]))
        t_rec[k] = data.time
        theta_rec[k] = theta_a
        foot_rec[k] = touch
        sole_rec[k] = soles()
        hx, hy = heading()
        fwd += (cx - cx_prev) * hx + (cy - cy_prev) * hy
        cx_prev, cy_prev = cx, cy
        scal_l.append((g_x, g_y, psi, fwd))
        af_rec[k] = act_force
        av_rec[k] = act_vel
        if rec:
            qpos_rec[k] = data.qpos
            qvel_rec[k] = data.qvel
        k_done = k + 1
        if on_progress is not None and k % PROGRESS_EVERY == 0:
            on_progress(k, n_ctrl)
        stop = False
        if k > 0:
            if not isfinite(z) or bad_state[0].number + bad_state[1].number + bad_state[2].number:
                diverged = stop = True
            elif z < fall_h or up < FALL_UPRIGHT_MIN:
                fell, stop, fall_time = True, True, float(data.time)
        if stop or k == n_ctrl:
            fg, fv = before
            load_rec[k] = cpg.model_loads(g_x, g_y, psi, touch.tolist())
            cont_rec[k] = cont_a
            break
        if ramp_steps and k + ramp_from <= ramp_steps:
            cpg.lift_scale = (k + ramp_from) / ramp_steps
        drop_a[:] = body.hip_drops()
        step(g_x, g_y, psi, dt, drop_a)
        load_rec[k] = load_a
        cont_rec[k] = cont_a
        ctrl_rec[k] = ctrl
        # mj_step1 + mj_step2 is mj_step; splitting it keeps the loop invariant at no extra cost.
        mj_step2(model, data)
        if nsub > 1:
            mj_step(model, data, nstep=nsub - 1)
        mj_step1(model, data)
    cpg.unbind()
    if not filt:
        # keep the filter state meaningful should a later segment switch the filter on
        fg, fv = [g_x, g_y, psi], [0.0, 0.0, 0.0]
    scal = np.asarray(scal_l, dtype=float).reshape(-1, 4)
    return _result(config, spec, body.weight, dt, data, cpg, tuple(fg) + tuple(fv), (ramp_from, ramp_steps),
                   t_rec=t_rec, theta_rec=theta_rec, load_rec=load_rec, foot_rec=foot_rec, sole_rec=sole_rec,
                   cont_rec=cont_rec, af_rec=af_rec, av_rec=av_rec, ctrl_rec=ctrl_rec, scal=scal, qpos_rec=qpos_rec,
                   qvel_rec=qvel_rec, k_done=k_done, fell=fell, fall_time=fall_time,
                   diverged=diverged or bool(warn_badqacc.number))


def start_ramp_periods(config: EpisodeConfig, state: EpisodeState | None, dt: float) -> tuple[int, int]:
    """(the start ramp's control periods already run, periods in it) for a segment: a fresh start's
    whole ramp, a continuation's rest of one (EpisodeState.start_ramp, in seconds, read at this
    segment's control period dt), or (0, 0): no ramp."""
    if state is None:
        return 0, int(round(config.start_ramp / dt))
    done, total = (int(round(x / dt)) for x in state.start_ramp)
    return (done, total) if done < total else (0, 0)


def _result(config: EpisodeConfig, spec: Any, weight: float, dt: float, data: mujoco.MjData, cpg: CPGController,
            filter_state: tuple[float, ...], ramp: tuple[int, int], *, t_rec: np.ndarray, theta_rec: np.ndarray, load_rec: np.ndarray,
            foot_rec: np.ndarray, sole_rec: np.ndarray, cont_rec: np.ndarray, af_rec: np.ndarray, av_rec: np.ndarray,
            ctrl_rec: np.ndarray, scal: np.ndarray, qpos_rec: np.ndarray | None, qvel_rec: np.ndarray | None,
            k_done: int, fell: bool, fall_time: float | None, diverged: bool) -> EpisodeResult:
    """The records of one finished episode -> its trajectory, end state and metrics (shared by the
    reference loop and the batched engine)."""
    n = spec.n_legs
    rec = config.record
    # Positive actuator work: power sampled once per control period (a documented estimate:
    # the samples are the actuator forces and velocities at the control instants).
    pw = af_rec[:k_done] * av_rec[:k_done]
    work = float(np.sum(pw[pw > 0.0])) * dt
    # the last row is the next segment's first: the ramp's period there, if it is still running
    at = ramp[0] + k_done - 1
    ramp_left = (at * dt, ramp[1] * dt) if 0 < ramp[1] and at < ramp[1] else (0.0, 0.0)
    g_rec = scal[:, :3]
    x_rec = scal[:, 3]
    sl = slice(0, k_done)
    traj = {
        "time": t_rec[sl], "theta": theta_rec[sl], "sin_theta": np.sin(theta_rec[sl]),
        "model_loads": load_rec[sl], "foot_loads": foot_rec[sl], "sole_height": sole_rec[sl],
        "g_x": g_rec[sl, 0], "g_y": g_rec[sl, 1], "psi": g_rec[sl, 2],
        "contact": foot_rec[sl] > CONTACT_FRACTION * weight / n,
        "gated_contact": cont_rec[sl], "forward_distance": x_rec[sl],
    }
    traj["forward_speed"] = np.gradient(x_rec[sl], t_rec[sl]) if k_done > 1 else np.zeros(k_done)
    traj["ctrl"] = ctrl_rec[sl]
    if rec:
        traj["qpos"] = qpos_rec[sl]
        traj["qvel"] = qvel_rec[sl]
    end = EpisodeState(config.model, float(data.time), data.qpos.copy(), data.qvel.copy(),
                       data.act.copy(), data.ctrl.copy(), data.qacc_warmstart.copy(),
                       data.sensordata.copy(),
                       tuple(cpg.theta), tuple(cpg.hip), tuple(float(v) for v in filter_state), cpg.leveling,
                       ramp_left, int(config.seed))
    metrics = _metrics(config, spec, weight, traj, work, fell, fall_time, diverged,
                       _warning_counts(data), dt)
    if not rec:
        traj = {}
    return EpisodeResult(config, metrics, traj, end, versions())


def _f(x: float) -> float | None:
    """JSON-safe float: NaN/inf become None."""
    x = float(x)
    return x if math.isfinite(x) else None


def _gait_summary(cls: gait_mod.GaitClass) -> dict[str, Any]:
    return {"gait": cls.gait,
            "relative_phase": [_f(gait_mod.wrap_phase(v, gait_mod.STORED_DIGITS)) for v in cls.relative_phase],
            "locking": [_f(v) for v in cls.locking],
            "onset_counts": [int(v) for v in cls.onset_counts]}


def _metrics(config: EpisodeConfig, spec, weight: float, traj: dict[str, np.ndarray], work: float,
             fell: bool, fall_time: float | None, diverged: bool, warnings: dict[str, int],
             dt: float) -> dict[str, Any]:
    """Metrics of the measured window; every mean is over a whole number of the reference leg's
    (leg 0's) CPG strides (``metrics.stride_window``), as in the reduced models."""
    t = traj["time"]
    n_samples = t.size
    start = int(round(config.transient * n_samples))
    w = slice(start, n_samples)
    tw, th = t[w], traj["theta"][w]
    legs = spec.kind
    out: dict[str, Any] = {
        "model": spec.kind, "omega_m": float(config.omega),
        "omega_rad_s": config.omega_rad_s, "sigma": config.sigma, "seed": int(config.seed),
        "feedback": config.feedback, "simulated_s": _f(t[-1] - t[0]) if n_samples else 0.0,
        "window_s": [_f(tw[0]) if tw.size else None, _f(tw[-1]) if tw.size else None],
        "fell": bool(fell), "fall_time": fall_time, "diverged": bool(diverged),
        "mujoco_warnings": warnings,
    }
    if tw.size < 3:
        out.update({"gait_cpg": None, "gait_contacts": None})
        return out
    cpg_onsets = [gait_mod.stance_onsets(tw, th[:, i]) for i in range(spec.n_legs)]
    window = metrics_mod.stride_window(cpg_onsets[0], tw[0], tw[-1])
    f_cpg = float(metrics_mod.stride_frequency(tw, th, window))
    period = 1.0 / f_cpg if f_cpg > 0 else 0.0
    con = gait_mod.footfall_contacts(traj["contact"][w], dt, period)
    stance = metrics_mod.in_stance(th)
    td = [gait_mod.touchdowns(tw, con[:, i]) for i in range(spec.n_legs)]
    g_cpg = gait_mod.classify(cpg_onsets, legs)
    g_con = gait_mod.classify(td, legs)
    span = window[1] - window[0]
    dist = float(metrics_mod.at(tw, traj["forward_distance"][w], window[1])
                 - metrics_mod.at(tw, traj["forward_distance"][w], window[0]))
    v = dist / span if span > 0 else 0.0
    work_w = work * (span / max(float(t[-1] - t[0]), dt))  # whole-episode work scaled to the window
    out.update({
        "window_strides_s": [_f(window[0]), _f(window[1])],
        "gait_cpg": g_cpg.gait, "gait_contacts": g_con.gait,
        "gait_cpg_detail": _gait_summary(g_cpg), "gait_contacts_detail": _gait_summary(g_con),
        "duty_factor_cpg": [_f(v_) for v_ in metrics_mod.duty_factor(tw, stance, window)],
        "duty_factor_contacts": [_f(v_) for v_ in metrics_mod.duty_factor(tw, con, window)],
        "touchdowns_per_stride": [_f(v_) for v_ in metrics_mod.touchdowns_per_stride(td, f_cpg, window, cpg_onsets, (float(tw[0]), float(tw[-1])))],
        "swing_clearance_m": [_f(v_) for v_ in metrics_mod.swing_clearance(tw, con, traj["sole_height"][w], window)],
        "contact_in_stance": [_f(v_) for v_ in metrics_mod.contact_in_stance(tw, con, stance, window)],
        "flight_fraction_cpg": _f(metrics_mod.flight_fraction(tw, stance, window)),
        "flight_fraction_contacts": _f(metrics_mod.flight_fraction(tw, con, window)),
        "stride_frequency_hz": _f(f_cpg),
        "stride_frequency_contacts_hz": _f(metrics_mod.stride_frequency_from_onsets(td)),
        "forward_speed_m_s": _f(v),
        "forward_speed_body_lengths_s": _f(v / spec.body_length),
        "froude": _f(v * v / (9.81 * spec.leg_length)),
        "positive_work_j": _f(work),
        "cost_of_transport": _f(work_w / (weight * abs(dist))) if abs(dist) > 1e-3 else None,
        "mean_abs_g": {k: _f(metrics_mod.window_mean(tw, np.abs(traj[k][w]), window)) for k in ("g_x", "g_y", "psi")},
    })
    sin_w = traj["sin_theta"][w]
    echo = {name: metrics_mod.springs_echo(tw, traj[name][w], metrics_mod.spring_response(
        tw, sin_w @ forcing, k, c, config.sigma), window) for name, (forcing, k, c) in SPRINGS[legs].items()}
    out["springs_rms_ratio"] = {name: _f(e[0]) for name, e in echo.items()}
    out["springs_correlation"] = {name: _f(e[1]) for name, e in echo.items()}
    return out


_QP, _BP = QuadrupedParams(), BipedParams()
SPRINGS: dict[str, dict[str, tuple[np.ndarray, float, float]]] = {
    "quadruped": {"g_x": (reduced_quadruped.FORCING_X, _QP.k_x, _QP.gamma_x),
                  "g_y": (reduced_quadruped.FORCING_Y, _QP.k_y, _QP.gamma_y),
                  "psi": (reduced_quadruped.FORCING_PSI, _QP.k_psi, _QP.gamma_psi)},
    "biped": {"g_x": (reduced_biped.FORCING_X, _BP.k_x, _BP.gamma_x)},
}
"""Per body and trunk channel the reduced model's spring (forcing row, k, damping) at the source's
values: what the body's read-out is compared with (``metrics.springs_echo``)."""


# ----------------------------------------------------------------------------------------------
# Saving


def save(result: EpisodeResult, out_dir: str | os.PathLike, omega_ramp: Sequence[float] | None = None) -> Path:
    """Write trajectory.npz, metrics.json and config.json into out_dir, each atomically; a ramp
    episode's segments' omega_m go into config.json as "omega_ramp" (absent for one omega), so the
    run is replayed from that file as it ran. config.json, which says what the folder holds, goes
    first and comes back last: a save cut short leaves no config beside another run's files."""
    out = ensure_dir(out_dir)
    ramp = {} if omega_ramp is None else {"omega_ramp": [float(w) for w in omega_ramp]}
    try:
        (out / "config.json").unlink(missing_ok=True)
        with atomic_path(out / "trajectory.npz") as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(fh, **result.trajectory)
        write_json(out / "metrics.json", dict(result.metrics, versions=result.versions, seed=result.config.seed))
        write_json(out / "config.json", {"config": dataclasses.asdict(result.config), "versions": result.versions,
                                          "seed": result.config.seed, **ramp,
                                          "body_sha256": result.body_sha256 or body_digest(result.config)})
    except OSError as e:
        raise GaitshiftError(f"saving the run into {out} failed ({e.strerror or e}: {e.filename or ''}); "
                             "free space or fix the folder and run again") from None
    return out
