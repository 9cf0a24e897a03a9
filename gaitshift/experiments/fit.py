"""``gaitshift fit``: search body and controller parameters against the contact-judged measures.

A candidate is a set of *knobs*: EpisodeConfig fields (sigma, lift height, hip amplitude, ...) and
MJCF quantities (a tendon's or a joint's stiffness and damping, the kp of a group of position
actuators). For each candidate the MJCF is rewritten with MuJoCo's ``MjSpec`` into the trial's
folder, the trunk read-out gains are **recalibrated** on it by the package's own static method (the
gains are never fitted), and the body is swept up and down over a coarse omega_m grid with
continuation, through the sweep executors (serial, local workers, Dask), ``replicates`` independent
up/down pairs at once. The score is what the embodied issues judge a body by:

    score = mean over replicates of the agreement with the reduced model judged from the foot
            contacts + 0.25 x (fraction of stepping cells whose contact gait is the CPG gait)
            - duty_weight (0.25) x (fraction of named contact gaits with a foot outside the
              animal duty range)
            - clearance_weight (0.25) x (fraction of stepping cells with a foot that lands less than
              once a stride or lifts less than 1 cm)
            - inverted_weight (0) x (fraction of named stepping cells whose feet invert their
              phases: down while the phase swings, fidelity.feet_inverted)
            - (fraction of points that fell or diverged)
            - speed_weight (0) x (the trot's shortfall from 1 body length/s, as a fraction: of the
              mean over the trot cells, or with speed_measure "fastest" of each replicate's
              fastest trot cell, averaged, the compare report's "fastest trot")

Optuna's TPE sampler proposes candidates (seeded) in rounds of ``batch``, swept together: their
lanes step in the same batches, each candidate on its own MjModel and with the random streams it
draws alone, so a candidate scores the same in any round. The study lives in ``OUT/study.db``
(SQLite), every trial's body in ``OUT/trials/HASH/`` and every round's points in
``OUT/rounds/HASH/store``, so rerunning the same command after an interruption resumes: finished
trials are kept, and a half-run round's trials are proposed again in the same order and pick up
their saved points. At the
end the ``validate_top`` best trials by training score are judged again on validation replicates
(``validation_seed``) and the best there is the fit's best (the top of many trials on a few
replicates also picks their luck). Every candidate is judged against one reduced reference, per
cell the majority of ``reference_draws`` reduced sweeps from fixed seeds (``OUT/reference.csv``),
so scores compare across fits; ``validation_replicates`` sets how many replicates the validation and
the held-out judgement use (0: as training). The best is evaluated once more on held-out replicates (a third seed)
beside the packaged body, and written as ``OUT/best/body.xml`` plus ``OUT/best/config.json`` (the EpisodeConfig, in the
same form as a run's config.json) for ``run --model-file``/``--config``, ``sweep`` and ``compare``.
"""
from __future__ import annotations

import dataclasses
import fnmatch
import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import mujoco
import numpy as np

from ..analysis import fidelity
from ..analysis.compare import by_contacts, contacts_match_cpg
from ..analysis.transitions import agreement, gait_table, majority_gaits
from ..errors import GaitshiftError
from ..models.body import load_model, missing_names
from .calibration import calibrate_gains
from ..models.names import SPECS, model_path
from ..output.files import ensure_dir, versions, write_csv, write_json, write_text
from .embodied_runner import EmbodiedRunnerSpec, spec_identity, threads_for
from .executor import SweepJob, run_sweep
from .sweep import Lane, continuation, grid, lanes_for

KINDS = ("config", "tendon", "joint", "actuators", "foot")
ATTRS = {"tendon": ("stiffness", "damping"), "joint": ("stiffness", "damping"), "actuators": ("kp", "kv"),
         "foot": ("halfwidth",)}


@dataclass(frozen=True)
class Knob:
    """One searched quantity: ``config:FIELD``, ``tendon:NAME:stiffness|damping``,
    ``joint:NAME:stiffness|damping``, ``actuators:NAME:kp|kv`` or ``foot:NAME:halfwidth`` (the
    foot geom NAME, and the touch site of that name, as a capsule along the hip axis y of that
    half-length: a bar that gives three-leg support a static margin; 0 = the sphere). NAME is a
    glob: every element whose name matches it gets the value (``joint:*_ankle:stiffness`` sets
    both ankles)."""

    path: str
    low: float
    high: float
    log: bool = False

    @property
    def parts(self) -> list[str]:
        return self.path.split(":")

    def validate(self) -> None:
        parts = self.parts
        if parts[0] not in KINDS or len(parts) != (2 if parts[0] == "config" else 3):
            raise GaitshiftError(f"knob {self.path!r}: write config:FIELD, tendon:NAME:stiffness|damping, "
                                 "joint:NAME:stiffness|damping, actuators:PATTERN:kp|kv or foot:NAME:halfwidth")
        if parts[0] != "config" and parts[2] not in ATTRS[parts[0]]:
            raise GaitshiftError(f"knob {self.path!r}: {parts[0]} attribute must be one of "
                                 f"{', '.join(ATTRS[parts[0]])}")
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low < self.high) \
                or (self.log and self.low <= 0):
            raise GaitshiftError(f"knob {self.path!r}: needs finite low < high (and low > 0 on a log scale)")
        # a stiffness, a damping, a servo gain or a foot's half-width below 0 is no body (half-width
        # 0 is a point foot; below it MuJoCo's capsule feet would silently become spheres)
        if parts[0] != "config" and self.low < 0:
            raise GaitshiftError(f"knob {self.path!r}: {parts[2]} must be >= 0 (low {self.low:g}); "
                                 "give a range from 0 up")
        if parts[0] == "config":
            from .episode import NUMERIC_FIELDS
            if parts[1] not in NUMERIC_FIELDS:
                raise GaitshiftError(f"knob {self.path!r}: {parts[1]!r} is not a numeric episode setting; "
                                     f"name one of {', '.join(f for f in NUMERIC_FIELDS if f not in FIT_DECIDED)}")


def parse_knob(text: str) -> Knob:
    """``PATH=LOW:HIGH`` or ``PATH=LOW:HIGH:log`` (the command line's ``--knob``) as a checked Knob."""
    path, eq, rng = text.partition("=")
    parts = rng.split(":")
    if not eq or len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] != "log"):
        raise GaitshiftError(f"--knob {text!r}: write PATH=LOW:HIGH or PATH=LOW:HIGH:log, e.g. "
                             "tendon:susp_roll:stiffness=80:200:log")
    try:
        low, high = float(parts[0]), float(parts[1])
    except ValueError:
        raise GaitshiftError(f"--knob {text!r}: LOW and HIGH must be numbers") from None
    knob = Knob(path.strip(), low, high, log=len(parts) == 3)
    knob.validate()
    return knob


FIT_DECIDED = {"omega": "the grid sets omega (--from/--to/--step)",
               "gain_roll": "each candidate's gains are calibrated on its own body",
               "gain_pitch": "each candidate's gains are calibrated on its own body",
               "gain_twist": "each candidate's gains are calibrated on its own body"}
"""Episode settings a fit sets itself, so a knob on one would search nothing."""

# The trot speeds ``--speed-weight`` can score (FitConfig.speed_measure).
SPEED_MEASURES = ("mean", "fastest")

# Ranges around the packaged bodies' values (docs/embodied.md gives each value's reason).
SPACES: dict[str, tuple[Knob, ...]] = {
    # issue 13's search: the controller's lift map and sweep, the stiff twist hinge, the pitch and
    # roll suspension, the servos and the bar feet, around the body packaged since docs/embodied.md
    # 12.8 (the second bar-feet fit's space, with the fore push; section 12 gives what each one does);
    # sigma around the packaged 7.913 (12.21; 8.1 from 12.10, the best of 7.6-8.61 without the
    # bound's swing feed-forward);
    # the twist hinge 120-280 N m/rad, so the packaged 150 is inside it (12.17; 150-340 frees the trot's feet, 12.1)
    "quadruped": (
        Knob("foot:*_foot:halfwidth", 0.01, 0.032),
        Knob("config:sigma", 7.6, 8.8),
        Knob("config:lift_height", 0.066, 0.08),
        Knob("config:hip_amplitude", 0.13, 0.20),
        Knob("config:fore_push", 0.0, 0.05),
        Knob("config:stance_push", 0.20, 0.45),
        Knob("config:swing_clear", 0.20, 0.35),
        Knob("joint:twist:stiffness", 120.0, 280.0, log=True),
        Knob("tendon:susp_pitch:stiffness", 500.0, 900.0, log=True),
        Knob("tendon:susp_roll:stiffness", 60.0, 140.0, log=True),
        Knob("tendon:susp_roll:damping", 15.0, 35.0, log=True),
        Knob("actuators:*_lift:kp", 1200.0, 1800.0, log=True),
        Knob("actuators:*_hip:kp", 130.0, 200.0, log=True),
        Knob("config:lift_feedforward", 0.0, 0.1),
    ),
    # sigma stays 4: the pelvis roll spring is sized from it, k = (2 sigma)^2 I (biped.xml)
    "biped": (
        Knob("config:lift_height", 0.03, 0.06),
        Knob("config:hip_amplitude", 0.05, 0.15),
        Knob("joint:[LR]_roll:stiffness", 250.0, 800.0, log=True),  # not pelvis_roll
        Knob("joint:*_ankle:stiffness", 100.0, 400.0, log=True),
        Knob("joint:*_ankle:damping", 8.0, 50.0, log=True),
        Knob("actuators:*_lift:kp", 6000.0, 24000.0, log=True),
    ),
}


@dataclass(frozen=True)
class FitConfig:
    """What ``fit`` searches and how each candidate is judged (one complete config per fit)."""

    body: str = "quadruped"
    model_file: str | None = None
    """A user's own MJCF body (the names of gaitshift/models/names.py); None = the packaged one."""
    knobs: tuple[Knob, ...] | None = None
    """None = ``SPACES[body]``."""
    trials: int = 60
    start: float = 0.2
    stop: float = 5.0
    step: float = 0.4
    """The coarse omega_m grid each candidate is swept over, up and down."""
    segment_duration: float = 12.0
    slow_duration: float = 24.0
    """Seconds per point (below omega_m 0.9: ``slow_duration``) at the body's default sigma; a
    candidate with another sigma is held ``sigma_ref`` / sigma times as long, so that every
    candidate is judged over the same model time (as compare matches the reduced run's). Metrics
    from the second half."""
    replicates: int = 3
    """Independent up/down lane pairs per candidate (their own seeded starts and kicks)."""
    loop: bool = False
    """Each replicate's down sweep continues from its up sweep's end state (a hysteresis loop, as
    ``compare --loop``) instead of starting fresh at the top; the reduced reference is swept the same way."""
    seed: int = 0
    """Seeds the sampler and the training replicates."""
    holdout_seed: int = 1000
    """Seeds the held-out replicates the best candidate is judged on at the end."""
    validate_top: int = 8
    """The best ``validate_top`` training trials are judged again on new replicates
    (``validation_replicates`` of them, ``validation_seed``) and the best there is the fit's best: picking the top of many trials on a
    few replicates also picks their luck (docs/embodied.md 12.7: a training best of 0.69 held out
    at 0.61, while the body packaged since then was 5th by training and 1st of 8 on validation).
    1: the training best."""
    validation_seed: int = 2000
    validation_replicates: int = 0
    """Replicates of the validation and of the held-out judgement (0: ``replicates``, as training).
    More than training picks less luck: two replicates of one held-out seed have ranked a best above
    the packaged body that then agreed less on nine compare seeds (docs/embodied.md 12.14, 12.16)."""
    reference_draws: int = 5
    """The reduced reference every candidate is judged against: at each cell, the gait most of this
    many reduced sweeps show (seeds 0 ... reference_draws - 1, the same in every fit, so scores
    compare across fits; a tie goes to the lowest seed's gait). A single draw reads a transitional
    cell by luck: on the fit's 0.4 grid the reduced model bounds at omega_m 4.6 going up from seed 1
    and reads 'other' there from seeds 0 and 2 (docs/embodied.md 12.15)."""
    feedback: str = "trunk"
    duty_weight: float = 0.25
    """Score weight of the fraction of named contact gaits with a foot outside the animal duty range."""
    speed_weight: float = 0.0
    """Score weight of the trot's shortfall from fidelity.TROT_SPEED_BL body lengths / s (0: speed unscored)."""
    speed_measure: str = "mean"
    """The trot speed speed_weight scores: "mean" over the trot cells (an animal's slow trot counts
    against it, so the shortfall never vanishes), or "fastest", each replicate's fastest trot cell,
    averaged over the replicates (the compare report's "fastest trot", issue 13's point 5 as
    docs/embodied.md 12.21 counts it)."""
    clearance_weight: float = 0.25
    """Score weight of the fraction of stepping cells with a foot that does not step clear
    (``fidelity.feet_short``: fewer than 1 touchdown a stride (fidelity.TOUCHDOWNS_MIN), or swing peaks below 1 cm)."""
    inverted_weight: float = 0.0
    """Score weight of the fraction of named stepping cells whose feet invert their phases
    (``fidelity.feet_inverted``). 0 by default: the packaged body's slow bound is inverted
    (docs/embodied.md 12.12), and a weight rewards a candidate for turning such a bound into an
    unnamed cell, which the agreement already counts."""
    batch: int = 4
    """Candidates proposed and swept together: their lanes step in the same batches (each on its own
    MjModel), each with the numbers it gives alone."""

    def __post_init__(self) -> None:
        if self.body not in SPACES:
            raise GaitshiftError(f"unknown body {self.body!r}; valid: {', '.join(SPACES)}")
        for name in ("trials", "replicates", "batch", "validate_top", "reference_draws"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise GaitshiftError(f"--{name.replace('_', '-')} must be a whole number >= 1, got {v!r}")
        for name in ("seed", "holdout_seed", "validation_seed", "validation_replicates"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise GaitshiftError(f"--{name.replace('_', '-')} must be a whole number >= 0, got {v!r}")
        if self.seed == self.holdout_seed:
            raise GaitshiftError("--holdout-seed must differ from --seed (held-out replicates are new starts)")
        if self.validation_seed in (self.seed, self.holdout_seed):
            raise GaitshiftError("--validation-seed must differ from --seed and --holdout-seed (its replicates "
                                 "are new starts)")
        if self.speed_measure not in SPEED_MEASURES:
            raise GaitshiftError(f"--speed-measure must be one of {', '.join(SPEED_MEASURES)}, "
                                 f"got {self.speed_measure!r}")
        for name in ("speed_weight", "duty_weight", "clearance_weight", "inverted_weight"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise GaitshiftError(f"--{name.replace('_', '-')} must be a finite number >= 0, got {v}")
        for name in ("segment_duration", "slow_duration"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise GaitshiftError(f"--{name.replace('_', '-')} must be a positive number of seconds, got {v}")
        values = grid(self.start, self.stop, self.step)
        from .episode import make_config
        for k in self.space:
            k.validate()
            if k.parts[0] == "config":
                if k.parts[1] in FIT_DECIDED:
                    raise GaitshiftError(f"knob {k.path!r}: {FIT_DECIDED[k.parts[1]]}; search another setting")
                # each end alone first: a value the setting never takes is named as the knob's
                for v in (k.low, k.high):
                    try:
                        make_config(model=self.body, **{k.parts[1]: v})
                    except GaitshiftError as exc:
                        raise GaitshiftError(f"knob {k.path!r}: {exc}") from None
        self._check_config_corners((min(values), max(values)))

    def _check_config_corners(self, omegas: tuple[float, float]) -> None:
        """Every corner of the config knobs' box (each knob at its low or its high end; one knob at
        a time past 8 knobs) at the grid's lowest and highest omega, with a trial's feedback and
        hold (shorter at a higher sigma), is a config the body takes, so no trial is refused
        mid-study (a sigma knob's top end at the grid's top can move the CPG phase too far per
        control update, or hold a point for too few control periods)."""
        import itertools
        runner = runner_spec(self, "serial", 1).build()  # each corner as a trial builds its points
        knobs = [k for k in self.space if k.parts[0] == "config"]
        if len(knobs) <= 8:
            corners = [dict(zip(knobs, ends)) for ends in itertools.product(*((k.low, k.high) for k in knobs))]
        else:
            corners = [{k: v} for k in knobs for v in (k.low, k.high)]
        for corner in corners:
            for w in omegas:
                try:
                    # (the lift too: a clamped one would be calibrated and run as another H)
                    runner.config_for({"omega": w, **{k.parts[1]: v for k, v in corner.items()}}, 0).check_lift_reach()
                except GaitshiftError as exc:
                    at = ", ".join(f"{k.path}={v:g}" for k, v in corner.items())
                    raise GaitshiftError(f"the knobs at {at} and omega {w:g} (the grid's "
                                         f"{'top' if w == omegas[1] else 'bottom'}): {exc} (in a fit: narrow "
                                         "those knobs' ranges or the grid)") from None

    @property
    def space(self) -> tuple[Knob, ...]:
        return self.knobs if self.knobs is not None else SPACES[self.body]

    @property
    def grid(self) -> tuple[float, ...]:
        return grid(self.start, self.stop, self.step)

    @property
    def sigma_ref(self) -> float:
        """The body's default sigma: the one the durations are given at."""
        from .episode import EpisodeConfig
        return EpisodeConfig(model=self.body).sigma

    @property
    def slowest_sigma(self) -> float:
        """The lowest sigma a candidate can have (a sigma knob's low end, else ``sigma_ref``): its
        points are held longest."""
        return min([k.low for k in self.space if k.path == "config:sigma"] + [self.sigma_ref])

    @property
    def trial_seconds(self) -> float:
        """Body seconds of the longest trial (at ``slowest_sigma``), for the size check."""
        spec = runner_spec(self, "serial", 1)
        return sum(spec.seconds(w, self.slowest_sigma) for lane in replicate_lanes(self.grid, self.replicates)
                   for w in lane.values)

    @property
    def judging_key(self) -> list[str]:
        """What a validation or held-out store's folder name adds for ``judging``: the replicate
        count where it differs from training's (so stores made before the option keep their key)."""
        reps = self.judging.replicates
        return [f"reps{reps}"] if reps != self.replicates else []

    @property
    def judging(self) -> FitConfig:
        """This config with the validation's and the held-out judgement's replicates."""
        return dataclasses.replace(self, replicates=self.validation_replicates or self.replicates)


# ---------------------------------------------------------------------------------------------
# Candidates: an MJCF and an episode config


def body_xml(cfg: FitConfig, values: dict[str, float]) -> str:
    """The body's MJCF with the knobs' MJCF values applied; a name the model lacks is an error
    naming it (what a user's own MJCF must have to be fitted with these knobs)."""
    path = cfg.model_file or str(model_path(cfg.body))
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except (ValueError, OSError) as exc:
        raise GaitshiftError(f"cannot load MJCF model {path!r}: {' '.join(str(exc).split())}") from None
    # the rewritten file lives in another folder: keep the model's assets where they are
    base = Path(path).resolve().parent
    for attr in ("meshdir", "texturedir"):
        d = getattr(spec, attr)
        setattr(spec, attr, str(base / d) if d and not os.path.isabs(d) else (d or str(base)))
    for knob in cfg.space:
        kind, *rest = knob.parts
        if kind == "config":
            continue
        name, attr = rest
        value = float(values[knob.path])
        if kind in ("tendon", "joint"):
            elems = {e.name: e for e in (spec.tendons if kind == "tendon" else spec.joints)}
            hits = [e for n, e in elems.items() if n and fnmatch.fnmatch(n, name)]
            if not hits:
                raise GaitshiftError(f"knob {knob.path!r}: the model {path!r} has no {kind} named {name!r}; "
                                     f"it has {', '.join(sorted(n for n in elems if n)) or 'none'}")
            for e in hits:
                arr = getattr(e, attr)
                arr[0] = value
                setattr(e, attr, arr)
        elif kind == "foot":
            _set_foot_halfwidth(spec, name, value, path)
        else:
            acts = [a for a in spec.actuators if fnmatch.fnmatch(a.name, name)]
            if not acts:
                raise GaitshiftError(f"knob {knob.path!r}: no actuator of {path!r} matches {name!r}")
            for a in acts:
                gain, bias = a.gainprm, a.biasprm
                if attr == "kp":
                    gain[0], bias[1] = value, -value
                else:
                    bias[2] = -value
                a.gainprm, a.biasprm = gain, bias
    return spec.to_xml()


def _set_foot_halfwidth(spec: mujoco.MjSpec, pattern: str, w: float, path: str) -> None:
    """Sphere or capsule feet (and their touch sites) matching ``pattern`` become capsules of the
    same radius along y, half-length w, centred where the foot was; w = 0 makes them spheres."""
    geoms = [g for g in spec.geoms if g.name and fnmatch.fnmatch(g.name, pattern)]
    if not geoms:
        raise GaitshiftError(f"knob foot:{pattern}:halfwidth: the model {path!r} has no geom named {pattern!r}")
    sites = {x.name: x for x in spec.sites if x.name}
    for g in geoms:
        if g.type not in (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_CAPSULE):
            raise GaitshiftError(f"knob foot:{pattern}:halfwidth: geom {g.name!r} of {path!r} is not a sphere "
                                 "or capsule foot")
        for e in [g] + ([sites[g.name]] if g.name in sites else []):
            ends = np.asarray(e.fromto, dtype=float)
            if not np.isnan(ends[0]):  # a fromto capsule: its centre, and the fromto dropped
                e.pos, e.fromto = 0.5 * (ends[:3] + ends[3:]), [np.nan, 0.0, 0.0, 0.0, 0.0, 0.0]
            size = e.size
            if w <= 0.0:
                e.type = mujoco.mjtGeom.mjGEOM_SPHERE
            else:
                # the capsule's axis (its z) onto y, the quaternion as to_xml writes it (6 digits, as
                # quadruped.xml's bars): a rewritten body compiles the same feet as the packaged one
                e.type, size[1], e.quat = mujoco.mjtGeom.mjGEOM_CAPSULE, w, [0.707107, 0.707107, 0.0, 0.0]
            e.size = size


def check_body(cfg: FitConfig) -> None:
    """A user's MJCF must have what the controller and the read-out need (names.py), and must
    compile with the knobs applied: each missing piece is named."""
    spec = SPECS[cfg.body]
    path = cfg.model_file or str(model_path(cfg.body))
    missing = missing_names(load_model(path), spec)
    if missing:
        raise GaitshiftError(f"{path} cannot be fitted as a {cfg.body}: it lacks {', '.join(missing)} "
                             "(see gaitshift/models/names.py for the names a body needs)")
    mid = {k.path: (k.low * k.high) ** 0.5 if k.log else 0.5 * (k.low + k.high) for k in cfg.space}
    body_xml(cfg, mid)
    # no knob sets the physics step, so the body's own must divide the control period
    from .episode import control_substeps, make_config
    control_substeps(make_config(model=cfg.body).control_period, float(load_model(path).opt.timestep))


def sample(trial: Any, knob: Knob) -> float:
    return float(trial.suggest_float(knob.path, knob.low, knob.high, log=knob.log))


@dataclass(frozen=True)
class Candidate:
    values: dict[str, float]
    xml_path: str
    overrides: dict[str, Any]
    """EpisodeConfig fields of the candidate: its knobs, its MJCF, its calibrated gains."""


def make_candidate(cfg: FitConfig, values: dict[str, float], folder: Path) -> Candidate:
    """Write the candidate's MJCF into ``folder`` and calibrate its read-out gains on it."""
    from . import episode
    folder = ensure_dir(folder)
    xml_path = folder / "body.xml"
    write_text(xml_path, body_xml(cfg, values))
    config_fields = {k.parts[1]: float(values[k.path]) for k in cfg.space if k.parts[0] == "config"}
    base = episode.make_config(model=cfg.body, feedback=cfg.feedback, **config_fields)
    gains = calibrate_gains(load_model(str(xml_path)), SPECS[cfg.body], lift_height=base.lift_height,
                            lift_feedforward=base.lift_feedforward, pitch_reflex=base.pitch_reflex)
    overrides = dict(config_fields, model_file=str(xml_path), feedback=cfg.feedback,
                     gain_roll=gains.k_roll, gain_pitch=gains.k_pitch, gain_twist=gains.k_twist)
    episode.make_config(**overrides, model=cfg.body)  # every value valid before any simulation
    return Candidate(dict(values), str(xml_path), overrides)


# ---------------------------------------------------------------------------------------------
# Judging a candidate


def replicate_lanes(values: Sequence[float], replicates: int, loop: bool = False) -> list[Lane]:
    """A lane over the grid and its return lane for each replicate (labelled by omega's direction,
    ``sweep.lanes_for``): lane ids 2r and 2r + 1 name each one's own random stream (fresh
    start phases, continuation kicks); with ``loop`` the return lane continues from the first's end."""
    pair = lanes_for(values, True, loop=loop)  # lanes 0 and 1, as a sweep of the grid numbers them
    return [dataclasses.replace(lane, id=2 * r + lane.id, follows=None if lane.follows is None else 2 * r + lane.follows)
            for r in range(replicates) for lane in pair]


def reference_rows(cfg: FitConfig) -> list[dict[str, Any]]:
    """The reduced model's gaits on the fit's grid, up and down (what a body is judged against):
    per cell, the majority of ``cfg.reference_draws`` sweeps from seeds 0, 1, ..."""
    from ..reduced.models import get_model
    from ..reduced.simulate import ReducedRunner
    runner = ReducedRunner(get_model(cfg.body))
    lanes = replicate_lanes(cfg.grid, 1, cfg.loop)
    draws = [continuation(runner, "omega", lanes, seed=s, progress=False) for s in range(cfg.reference_draws)]
    return majority_gaits(draws, "omega")


def trot_speed(body: Sequence[dict[str, Any]]) -> float:
    """Mean forward speed (body lengths / s) over the cells whose contact gait is a trot; 0 where
    none is."""
    v = fidelity.trot_speeds(body)
    return float(np.mean(v)) if v else 0.0


def fastest_trot_speed(per_replicate: Sequence[Sequence[dict[str, Any]]]) -> float:
    """Each replicate's fastest trot cell (body lengths / s; 0 where it has no trot), averaged."""
    fast = [fidelity.fastest_trot(rows) for rows in per_replicate]
    return float(np.mean([f[0] if f else 0.0 for f in fast])) if fast else 0.0


def score(reduced: Sequence[dict[str, Any]], body: Sequence[dict[str, Any]], speed_weight: float = 0.0,
          duty_weight: float = 0.25, clearance_weight: float = 0.25,
          inverted_weight: float = 0.0, speed_measure: str = "mean") -> dict[str, float]:
    """The fit's measures of one candidate's rows (all replicates; lane // 2 names a replicate).
    ``duty_weight`` weighs the fraction of named contact gaits with a foot outside fidelity.ANIMAL_DUTY;
    ``clearance_weight`` the fraction of stepping cells with a foot that does not step clear;
    ``inverted_weight`` the fraction of named stepping cells whose feet invert their phases;
    ``speed_weight`` > 0 also takes off that weight x the trot's shortfall from fidelity.TROT_SPEED_BL (as
    a fraction of it), the trot's speed read as ``speed_measure`` says (FitConfig.speed_measure)."""
    reps = sorted({int(r["lane"]) // 2 for r in body})
    per = [[r for r in body if int(r["lane"]) // 2 == k] for k in reps]
    contact = [agreement(reduced, by_contacts(rows), "omega", "omega") for rows in per]
    cpg = [agreement(reduced, rows, "omega", "omega") for rows in per]
    match = contacts_match_cpg(body)
    bad = sum(1 for r in body if r["gait"] in ("fell", "diverged")) / max(len(body), 1)
    frac = match["fraction"] if math.isfinite(match["fraction"]) else 0.0
    duty = fidelity.duty_outside(body)
    short = fidelity.feet_short(body)
    inverted = fidelity.feet_inverted(body)
    v_trot, v_fast = trot_speed(body), fastest_trot_speed(per)
    slow = max(0.0, 1.0 - (v_fast if speed_measure == "fastest" else v_trot) / fidelity.TROT_SPEED_BL)
    return {"score": float(np.mean(contact)) + 0.25 * frac - duty_weight * duty - clearance_weight * short
            - inverted_weight * inverted - bad - speed_weight * slow,
            "trot_speed_bl_s": v_trot, "fastest_trot_bl_s": v_fast,
            "agreement_contacts": float(np.mean(contact)), "agreement_contacts_min": float(np.min(contact)),
            "agreement_cpg": float(np.mean(cpg)), "contacts_match_cpg": frac, "duty_outside": duty,
            "feet_short": short, "feet_inverted": inverted, "fall_fraction": bad}


def candidate_lanes(cfg: FitConfig, candidates: Sequence[Candidate]) -> list[Lane]:
    """Every candidate's up/down replicate lanes in one list, its own config (MJCF, knobs, gains)
    held on them: candidate j's lanes are numbered from 2 x replicates x j (their stored points)
    and draw the random streams of lanes 0 ... 2 x replicates - 1, the ones they draw alone."""
    per = 2 * cfg.replicates
    # the body file absolute: a Dask worker runs in a folder of its own
    return [Lane(per * j + lane.id, lane.direction, lane.values,
                 fixed=dict(cand.overrides, model_file=str(Path(cand.xml_path).resolve())), stream=lane.id,
                 follows=None if lane.follows is None else per * j + lane.follows)
            for j, cand in enumerate(candidates) for lane in replicate_lanes(cfg.grid, cfg.replicates, cfg.loop)]


def evaluate(cfg: FitConfig, candidates: Sequence[Candidate], reduced: Sequence[dict[str, Any]], store_dir: Path,
             seed: int, *, executor: str, workers: int | None, scheduler: str | None
             ) -> list[tuple[dict[str, float], list[dict[str, Any]]]]:
    """Sweep the candidates together (resuming from ``store_dir``) and score each: (measures,
    rows) per candidate, its rows numbered as if it had run alone. Candidates whose bodies cannot
    share one batch (feet of another shape: ``engine.batch_key``) are swept in groups, each in its
    own store below ``store_dir``."""
    from .engine import batch_key
    keys = [batch_key(load_model(c.xml_path), SPECS[cfg.body]) for c in candidates]
    groups = list(dict.fromkeys(keys))
    judged: dict[int, tuple[dict[str, float], list[dict[str, Any]]]] = {}
    for g, key in enumerate(groups):
        idx = [j for j, k in enumerate(keys) if k == key]
        where = store_dir if len(groups) == 1 else store_dir / f"group{g}"  # one group: the plain store
        judged.update(zip(idx, _evaluate_batch(cfg, [candidates[j] for j in idx], reduced, where, seed,
                                               executor=executor, workers=workers, scheduler=scheduler)))
    return [judged[j] for j in range(len(candidates))]


def runner_spec(cfg: FitConfig, executor: str, workers: int | None) -> EmbodiedRunnerSpec:
    """How every candidate's points are run: the fit's holds, at the body's default sigma."""
    return EmbodiedRunnerSpec(model=cfg.body, segment_duration=cfg.segment_duration,
                              slow_duration=cfg.slow_duration, sigma_ref=cfg.sigma_ref,
                              overrides={"feedback": cfg.feedback}, nthread=threads_for(executor, workers))


def _evaluate_batch(cfg: FitConfig, candidates: Sequence[Candidate], reduced: Sequence[dict[str, Any]],
                    store_dir: Path, seed: int, *, executor: str, workers: int | None, scheduler: str | None
                    ) -> list[tuple[dict[str, float], list[dict[str, Any]]]]:
    spec = runner_spec(cfg, executor, workers)
    bodies = [dict(c.overrides, body_sha256=hashlib.sha256(Path(c.xml_path).read_bytes()).hexdigest())
              for c in candidates]
    identity = {"fit": cfg.body, "grid": list(cfg.grid), "seed": seed, "replicates": cfg.replicates,
                "spec": spec_identity(spec), "candidates": bodies}
    job = SweepJob(spec, "omega", seed, 1e-2, str(Path(store_dir).resolve()), identity)  # (absolute: as above)
    rows = run_sweep(job, candidate_lanes(cfg, candidates), executor=executor, workers=workers,
                     scheduler=scheduler, progress=False)
    per = 2 * cfg.replicates
    out = []
    for j in range(len(candidates)):
        own = [dict(r, lane=int(r["lane"]) - per * j) for r in rows if per * j <= int(r["lane"]) < per * (j + 1)]
        out.append((score(reduced, own, cfg.speed_weight, cfg.duty_weight, cfg.clearance_weight,
                          cfg.inverted_weight, cfg.speed_measure), own))
    return out


# ---------------------------------------------------------------------------------------------
# The search


def run_fit(out: str | os.PathLike, cfg: FitConfig, *, executor: str = "serial", workers: int | None = None,
            scheduler: str | None = None, progress: bool = True,
            echo: Callable[[str], None] = print) -> dict[str, Any]:
    """Run (or resume) the study, then pick the best of the best few on validation replicates and
    judge it on held-out replicates."""
    import optuna
    from tqdm import tqdm

    check_body(cfg)
    out = ensure_dir(out)
    _claim(out, cfg)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = f"sqlite:///{(out / 'study.db').resolve()}"
    # (its sampler is set, seeded, at every round below)
    study = optuna.create_study(study_name=f"gaitshift-fit-{cfg.body}", storage=storage, direction="maximize",
                                load_if_exists=True)
    reduced = reference_rows(cfg)
    write_csv(out / "reference.csv", reduced)
    # the packaged body first (trial 0), so every study starts from the known point
    if not study.trials:
        study.enqueue_trial({k.path: _default_value(cfg, k) for k in cfg.space}, user_attrs={"baseline": True},
                            skip_if_exists=True)
        if "clipped" in (label := baseline_label(cfg)):
            echo(f"note: trial 0, the baseline, is {label}")
    # a trial killed half-way stays RUNNING in the study: run its parameters again, in the same
    # order (its round's sweep resumes from its store), rather than leaving a hole
    for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        study.tell(t.number, state=optuna.trial.TrialState.FAIL)
        study.enqueue_trial(t.params, user_attrs={"baseline": True} if t.user_attrs.get("baseline") else None)
    # a candidate body that cannot be built (its calibration fails: it does not roll, it diverges)
    # is a failed trial marked "refused", counted as done, and the search goes on
    done = sum(t.state == optuna.trial.TrialState.COMPLETE or "refused" in t.user_attrs for t in study.trials)
    bar = tqdm(total=cfg.trials, initial=done, desc=f"fit {cfg.body}", unit="trial", disable=not progress)

    try:
        while done < cfg.trials:
            # a round: up to ``batch`` proposals (the enqueued first), swept together. The sampler
            # is seeded afresh each round from the seed and the trials done, so a fit stopped and
            # resumed (or run again with more --trials) proposes what one uninterrupted run does
            study.sampler = optuna.samplers.TPESampler(
                seed=int(np.random.SeedSequence([cfg.seed, done]).generate_state(1)[0]))
            asked = [study.ask() for _ in range(min(cfg.batch, cfg.trials - done))]
            trials, cands, folders = [], [], []
            for t in asked:
                v = {k.path: sample(t, k) for k in cfg.space}
                folder = _trial_folder(v)
                try:
                    cands.append(make_candidate(cfg, v, out / "trials" / folder))
                except GaitshiftError as exc:
                    if t.user_attrs.get("baseline"):  # the body the fit is judged against (left RUNNING: a resume tries it again)
                        raise GaitshiftError(f"trial 0, the baseline ({baseline_label(cfg)}), cannot be built: {exc}") from None
                    t.set_user_attr("refused", str(exc))
                    study.tell(t, state=optuna.trial.TrialState.FAIL)
                    echo(f"note: trial {t.number} refused ({exc})")
                    continue
                trials.append(t)
                folders.append(folder)
            judged = evaluate(cfg, cands, reduced, out / "rounds" / _folder_of(folders) / "store", cfg.seed,
                              executor=executor, workers=workers, scheduler=scheduler) if cands else []
            for trial, (measures, _) in zip(trials, judged):
                for k, v in measures.items():
                    trial.set_user_attr(k, v)
                study.tell(trial, measures["score"])
            done += len(asked)
            bar.update(len(asked))
            bar.set_postfix(best=f"{_best(study):.3f}")
    finally:
        bar.close()
    return _finish(out, cfg, study, reduced, executor=executor, workers=workers, scheduler=scheduler, echo=echo)


def _claim(out: Path, cfg: FitConfig) -> None:
    """A fit folder holds one fit: resuming with another body, space, grid, seed or score is
    refused (``trials`` may grow, and ``batch``, ``validate_top``, ``validation_seed`` and
    ``validation_replicates`` change: none moves a trial's numbers). A folder from before the score's weights were settings reads as
    their defaults."""
    # trials, batch and the validation choose among the trials, they move no trial's numbers
    ident = json.dumps(dict(_config_dict(cfg), trials=None, batch=None, validate_top=None, validation_seed=None,
                            validation_replicates=None), sort_keys=True, default=str)
    path = out / "fit_identity.json"
    if path.exists():
        # a folder from before clearance (or inversion) was measured scored it 0
        # (and one from before --loop swept its down lanes fresh); one from before reference_draws
        # was judged against one reduced draw with the fit's seed: no default reads as that
        held = dict({"batch": None, "duty_weight": 0.25, "speed_weight": 0.0, "speed_measure": "mean",
                     "clearance_weight": 0.0,
                     "inverted_weight": 0.0, "validate_top": None, "validation_seed": None, "loop": False,
                     "validation_replicates": None},
                    **json.loads(path.read_text()))
        if "reference_draws" not in held:
            raise GaitshiftError(f"{out} holds a fit from before --reference-draws (its trials were judged "
                                 "against one reduced sweep drawn with the fit's seed), which no setting "
                                 "resumes; use a new --out")
        if json.dumps(held, sort_keys=True, default=str) != ident:
            raise GaitshiftError(f"{out} holds a different fit (another body, knob, grid, seed, score or "
                                 "reference); "
                                 "use a new --out, or the same settings to resume it")
    else:
        write_text(path, ident)


def _default_value(cfg: FitConfig, knob: Knob) -> float:
    """The packaged body's (or the user's MJCF's) current value of a knob, clipped into its range."""
    return float(min(max(_current_value(cfg, knob), knob.low), knob.high))


def baseline_label(cfg: FitConfig, detail: bool = True) -> str:
    """What trial 0 is: the packaged body (or the user's MJCF), or, where a knob's range leaves out
    its current value, that body clipped into the ranges, which the label names (``detail``) or
    says it is."""
    who = "your body" if cfg.model_file else "the packaged body"
    out = [f"{k.path} {v:g} -> {min(max(v, k.low), k.high):g}" for k in cfg.space
           for v in (_current_value(cfg, k),) if not k.low <= v <= k.high]
    if not out:
        return who
    return f"{who} (clipped into the knobs' ranges: {'; '.join(out)})" if detail else f"{who}, clipped"


def _current_value(cfg: FitConfig, knob: Knob) -> float:
    """The packaged body's (or the user's MJCF's) current value of a knob."""
    from . import episode
    kind, *rest = knob.parts
    if kind == "config":
        v = getattr(episode.make_config(model=cfg.body), rest[0])
    else:
        m = load_model(cfg.model_file or str(model_path(cfg.body)))
        name, attr = rest
        if kind == "tendon":
            i = _first(m, mujoco.mjtObj.mjOBJ_TENDON, m.ntendon, name)
            v = m.tendon_stiffness[i] if attr == "stiffness" else m.tendon_damping[i]
        elif kind == "joint":
            j = _first(m, mujoco.mjtObj.mjOBJ_JOINT, m.njnt, name)
            v = m.jnt_stiffness[j] if attr == "stiffness" else m.dof_damping[m.jnt_dofadr[j]]
        elif kind == "foot":
            g = _first(m, mujoco.mjtObj.mjOBJ_GEOM, m.ngeom, name)
            v = m.geom_size[g, 1] if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE else 0.0
        else:
            ids = [i for i in range(m.nu) if fnmatch.fnmatch(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) or "", name)]
            v = m.actuator_gainprm[ids[0], 0] if attr == "kp" else -m.actuator_biasprm[ids[0], 2]
    return float(v)


def _first(m: mujoco.MjModel, obj: mujoco.mjtObj, n: int, pattern: str) -> int:
    """The first element whose name matches the glob ``pattern``."""
    return next(i for i in range(n) if fnmatch.fnmatch(mujoco.mj_id2name(m, obj, i) or "", pattern))


def _folder_of(folders: Sequence[str]) -> str:
    """A round's (or a held-out pair's) folder: named by its candidates, in order (the order
    numbers their lanes)."""
    return hashlib.sha1("/".join(folders).encode()).hexdigest()[:12]


def _trial_folder(values: dict[str, float]) -> str:
    """A trial's folder is named by its parameters (a re-run trial finds its own body)."""
    return hashlib.sha1(json.dumps(values, sort_keys=True).encode()).hexdigest()[:12]


def _best(study: Any) -> float:
    try:
        return float(study.best_value)
    except ValueError:
        return -math.inf


def _finish(out: Path, cfg: FitConfig, study: Any, reduced: Sequence[dict[str, Any]], *, executor: str,
            workers: int | None, scheduler: str | None, echo: Callable[[str], None]) -> dict[str, Any]:
    import optuna
    from . import episode
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    refused = [t for t in study.trials if "refused" in t.user_attrs]
    if not complete and refused:
        raise GaitshiftError(f"no trial of the fit in {out} could be run: {len(refused)} candidate bodies were "
                             f"refused, trial {refused[0].number} because {refused[0].user_attrs['refused']}; "
                             "narrow the knobs' ranges (a new --out)")
    trials_rows = [{"trial": t.number, **{k: t.params[k] for k in sorted(t.params)}, **t.user_attrs}
                   for t in complete]
    write_csv(out / "trials.csv", trials_rows)
    best, validation = _validated_best(out, cfg, complete, reduced, executor=executor, workers=workers,
                                       scheduler=scheduler)
    baseline = next((t for t in complete if t.user_attrs.get("baseline")), None)
    values = dict(best.params)
    cand = make_candidate(cfg, values, out / "best")
    base_cand = make_candidate(cfg, dict(baseline.params) if baseline else
                               {k.path: _default_value(cfg, k) for k in cfg.space}, out / "baseline")
    # keyed by the two bodies and their settings (a config knob is not in the MJCF): a resumed fit
    # with another best judges it in a store of its own
    pair = [Path(c.xml_path).read_bytes() + json.dumps({k: v for k, v in c.overrides.items() if k != "model_file"},
                                                       sort_keys=True, default=str).encode() for c in (cand, base_cand)]
    holdout_store = out / "holdout" / _folder_of([hashlib.sha1(b).hexdigest() for b in pair]
                                                 + cfg.judging_key) / "store"
    (held, held_rows), (base_held, _) = evaluate(
        cfg.judging, [cand, base_cand], reduced, holdout_store, cfg.holdout_seed,
        executor=executor, workers=workers, scheduler=scheduler)
    write_csv(out / "best" / "holdout_sweep.csv", held_rows)
    best_config = episode.make_config(model=cfg.body, **cand.overrides)
    write_json(out / "best" / "config.json", {"config": dataclasses.asdict(best_config), "versions": versions(),
                                              "seed": cfg.seed, "body_sha256": episode.body_digest(best_config),
                                              "fit": {"trial": best.number, "values": values}})
    summary = {"best_trial": best.number, "train": dict(best.user_attrs), "validation": validation, "holdout": held,
               "baseline_train": dict(baseline.user_attrs) if baseline else None, "baseline_holdout": base_held,
               "values": values, "gains": {k: cand.overrides[k] for k in ("gain_roll", "gain_pitch", "gain_twist")},
               "trials": len(complete)}
    write_json(out / "fit.json", {"config": _config_dict(cfg), "versions": versions(), "seed": cfg.seed,
                                  "summary": summary})
    _report(out, cfg, summary, reduced)
    picked = next((v for v in validation if v["trial"] == best.number), None)
    how = (f" (the best of the {len(validation)} best by training on the validation replicates: score "
           f"{picked['score']:.3f}, contact agreement {picked['agreement_contacts']:.2f})" if picked else "")
    echo(f"fit {cfg.body}: {len(complete)} trials; best #{best.number}{how}; training score {best.value:.3f} "
         f"(contact agreement {best.user_attrs.get('agreement_contacts', math.nan):.2f}); held-out: score "
         f"{held['score']:.3f}, contact agreement {held['agreement_contacts']:.2f} ({baseline_label(cfg, detail=False)} "
         f"{base_held['agreement_contacts']:.2f}); body {out / 'best' / 'body.xml'}")
    return summary


def _validated_best(out: Path, cfg: FitConfig, complete: Sequence[Any], reduced: Sequence[dict[str, Any]], *,
                    executor: str, workers: int | None, scheduler: str | None) -> tuple[Any, list[dict[str, Any]]]:
    """The trial the fit reports: of the ``validate_top`` best by training score, the best on the
    validation replicates (ties: the better training score); and each one's validation measures."""
    ranked = sorted(complete, key=lambda t: (-t.value, t.number))[:cfg.validate_top]
    if not ranked:
        raise GaitshiftError(f"no trial of the fit in {out} completed; run it again (it resumes) or look at "
                             "its trials for the error")
    if len(ranked) < 2:
        return ranked[0], []
    folders = [_trial_folder(dict(t.params)) for t in ranked]
    # each trial's own folder: the same body and gains as in training, not a second copy
    cands = [make_candidate(cfg, dict(t.params), out / "trials" / f) for t, f in zip(ranked, folders)]
    # keyed by the seed too: a resumed fit may judge the same trials on other replicates
    store = out / "validation" / _folder_of([f"seed{cfg.validation_seed}", *folders, *cfg.judging_key]) / "store"
    judged = evaluate(cfg.judging, cands, reduced, store, cfg.validation_seed, executor=executor, workers=workers,
                      scheduler=scheduler)
    rows = [{"trial": t.number, "train_score": t.value, **m} for t, (m, _) in zip(ranked, judged)]
    pick = max(range(len(ranked)), key=lambda i: (rows[i]["score"], -i))
    return ranked[pick], rows


def _config_dict(cfg: FitConfig) -> dict[str, Any]:
    d = dataclasses.asdict(cfg)
    d["knobs"] = [dataclasses.asdict(k) for k in cfg.space]
    return d


def _count(n: int, word: str) -> str:
    """'1 replicate', '3 replicates'."""
    return f"{n} {word}{'' if n == 1 else 's'}"


def _report(out: Path, cfg: FitConfig, s: dict[str, Any], reduced: Sequence[dict[str, Any]]) -> None:
    # a biped does not trot: its report has no trot-speed columns (they would read 0)
    trots = cfg.body == "quadruped"
    ncol = 11 if trots else 9

    def row(name: str, m: dict[str, float] | None) -> str:
        if not m:
            return f"| {name} |" + " – |" * (ncol - 1)
        speed = (f"{m.get('trot_speed_bl_s', math.nan):.2f} | {m.get('fastest_trot_bl_s', math.nan):.3f} | "
                 if trots else "")
        return (f"| {name} | {m['score']:.3f} | {m['agreement_contacts']:.2f} (min {m['agreement_contacts_min']:.2f}) | "
                f"{m['agreement_cpg']:.2f} | {m['contacts_match_cpg']:.2f} | {m.get('duty_outside', math.nan):.2f} | "
                f"{m.get('feet_short', math.nan):.2f} | {m.get('feet_inverted', math.nan):.2f} | "
                f"{speed}{m['fall_fraction']:.2f} |")
    lines = [f"# gaitshift fit {cfg.body}", "",
             f"{_count(s['trials'], 'trial')} (Optuna TPE, seed {cfg.seed}); grid ω_m {cfg.start:g}–{cfg.stop:g} by "
             f"{cfg.step:g}, up and down{' (a loop: each down sweep continues from its up sweep)' if cfg.loop else ''}, "
             f"{_count(cfg.replicates, 'replicate')}, {cfg.segment_duration:g} s per point "
             f"({cfg.slow_duration:g} s below 0.9). Held-out: {_count(cfg.judging.replicates, 'new replicate')} (seed "
             f"{cfg.holdout_seed}). Judged against the reduced model's gaits, per cell the majority of "
             f"{_count(cfg.reference_draws, 'reduced sweep')} ("
             f"{'seeds 0–' + str(cfg.reference_draws - 1) if cfg.reference_draws > 1 else 'seed 0'}; "
             "`reference.csv`):", "",
             "```", *gait_table(reduced, "omega"), "```", "",
             "| candidate | score | agreement (contacts) | agreement (CPG) | contact gait = CPG gait | "
             "duty outside animal range | feet not stepping clear | feet inverted | "
             + ("trot speed (BL/s) | fastest trot (BL/s) | " if trots else "") + "falls |",
             "|" + "---|" * ncol,
             row(f"best (trial {s['best_trial']}), training", s["train"]),
             row("best, held-out", s["holdout"]),
             row(f"{baseline_label(cfg)}, training", s["baseline_train"]),
             row(f"{baseline_label(cfg)}, held-out", s["baseline_holdout"]), ""]
    if s.get("validation"):
        lines += [f"The best is, of the {len(s['validation'])} best trials by training score, the best on "
                  f"{_count(cfg.judging.replicates, 'validation replicate')} (seed {cfg.validation_seed}):", "",
                  "| trial | training score | validation score | agreement (contacts) | duty outside | feet short |",
                  "|---|---|---|---|---|---|"]
        lines += [f"| {v['trial']}{' (best)' if v['trial'] == s['best_trial'] else ''} | {v['train_score']:.3f} | "
                  f"{v['score']:.3f} | {v['agreement_contacts']:.2f} (min {v['agreement_contacts_min']:.2f}) | "
                  f"{v['duty_outside']:.2f} | {v['feet_short']:.2f} |" for v in s["validation"]]
        lines += [""]
    lines += ["## Best values", "", "| knob | value |", "|---|---|"]
    lines += [f"| `{k}` | {v:.4g} |" for k, v in sorted(s["values"].items())]
    lines += [f"| calibrated `{k}` | {v:.4g} |" for k, v in s["gains"].items()]
    lines += ["", "`best/body.xml` and `best/config.json` hold the body and its episode config.", ""]
    write_text(out / "report.md", "\n".join(lines))
