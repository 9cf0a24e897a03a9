"""Embodied episodes: one MuJoCo body driven by the CPG controller, with metrics and saved outputs.

Units. ``omega`` is in the reduced model's units (omega_m, so ``--omega 1.5`` means the same
thing for the reduced and the embodied quadruped); the body's phase speed is sigma * omega rad/s
(sigma = ``EpisodeConfig.sigma``, 10.5 by default, i.e. one model time unit = 1/sigma s). Times,
speeds and frequencies in the outputs are physical (s, m/s, Hz).

Continuation. ``run_segment(state, config)`` starts from the end state of the previous sweep point
(``state=None``: the ``home`` keyframe and seeded random phases) and returns the new end state and
the metrics, so a sweep is a loop over configs. Falls and divergence end a segment early and are
reported in the metrics, never raised.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

import gaitshift
from gaitshift.analysis import gait as gait_mod
from gaitshift.analysis import metrics as metrics_mod
from gaitshift.controllers.cpg import FEEDBACK_MODES, HIP_MODES, ControllerParams, CPGController
from gaitshift.errors import GaitshiftError
from gaitshift.models.body import DEFAULT_GAINS, Body, TrunkGains, load_model
from gaitshift.models.names import SPECS, model_path

FALL_HEIGHT_FRACTION = 0.6
"""A fall: the root body below this fraction of its standing height ..."""
FALL_UPRIGHT_MIN = 0.5
"""... or its up axis tilted more than 60 degrees (z component below 0.5)."""
CONTACT_FRACTION = 0.05
"""A foot touches the ground (for gait-from-contacts and duty factors) when its load exceeds this
fraction of its standing share M g / n: a small threshold that ignores numerical chatter."""

CONTACT_MIN_RUN_S = 0.03
CONTACT_MIN_RUN_STRIDE = 0.2
"""Contact debouncing for gait-from-contacts: air gaps and contact blips shorter than
max(CONTACT_MIN_RUN_S, CONTACT_MIN_RUN_STRIDE x the CPG stride period) are merged into their
surroundings. Feet bounce on touchdown: without it a stride gave up to ~5 touchdowns, with a fixed
30 ms the fore feet still touched down twice per trot stride."""

MODEL_DEFAULTS: dict[str, dict[str, Any]] = {
    # The notes' matched body: sigma 10.5 puts the trunk modes near the reduced springs in mapped
    # time; A, H, fore push and the gated hip as in embodied-notes sections 3-4.
    "quadruped": {"sigma": 10.5, "hip_amplitude": 0.2, "lift_height": 0.05, "fore_push": 0.15,
                  "hip_mode": "gated"},
    # The biped steps slower (sigma 4: 0.8-1.6 Hz strides over its walk range) with a small lift
    # and sweep; faster, higher or wider stepping tipped it over sideways (docs/embodied.md).
    # Phase-driven hip: the gated hip drifts to -1.5 A while standing, which tips a biped forward.
    "biped": {"sigma": 4.0, "hip_amplitude": 0.1, "lift_height": 0.03, "fore_push": 0.0,
              "hip_mode": "phase"},
}


@dataclass(frozen=True)
class EpisodeConfig:
    """One embodied episode or sweep point. Frozen: derive variants with dataclasses.replace."""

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
    """Override the packaged MJCF (same names required, see gaitshift/models/names.py)."""
    sigma: float | None = None
    """Time scale (1/s): omega_rad_s = sigma * omega. None = the model's default (MODEL_DEFAULTS)."""
    gain_roll: float | None = None
    """Trunk read-out gains (per rad); None = the calibrated default of the body (models/body.py)."""
    gain_pitch: float | None = None
    gain_twist: float | None = None
    m: float = 2.0
    """The reduced model's m (standing load m/n per leg)."""
    hip_amplitude: float | None = None
    """A (rad). None = model default."""
    lift_height: float | None = None
    """H (m). None = model default."""
    fore_push: float | None = None
    """rad, fore-leg backward offset in contact. None = model default (0 for the biped)."""
    hip_mode: str | None = None
    """'gated' (contact-gated hip) or 'phase' (-A cos theta). None = model default."""
    transient: float = 0.5
    """Fraction of the duration discarded before metrics (gaits, speeds) are computed."""
    record: bool = True
    """Keep the trajectory arrays (False: metrics only, for sweeps)."""

    def __post_init__(self) -> None:
        if self.model not in SPECS:
            raise GaitshiftError(f"unknown model {self.model!r}; valid: {', '.join(SPECS)}")
        if self.feedback not in FEEDBACK_MODES:
            raise GaitshiftError(f"unknown feedback {self.feedback!r}; valid: {', '.join(FEEDBACK_MODES)}")
        for name in ("omega", "duration", "control_period", "sigma", "m", "hip_amplitude",
                     "lift_height"):
            v = getattr(self, name)
            if v is None and name in MODEL_DEFAULTS[self.model]:
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise GaitshiftError(f"{name} must be a finite number >= 0, got {v!r}")
        for name in ("duration", "control_period", "sigma"):
            v = getattr(self, name)
            if v is not None and v <= 0:
                raise GaitshiftError(f"{name} must be > 0, got {v!r}")
        if self.hip_mode is not None and self.hip_mode not in HIP_MODES:
            raise GaitshiftError(f"unknown hip_mode {self.hip_mode!r}; valid: {', '.join(HIP_MODES)}")
        for name in ("gain_roll", "gain_pitch", "gain_twist", "fore_push"):
            v = getattr(self, name)
            if v is not None and (not isinstance(v, (int, float)) or not math.isfinite(v)):
                raise GaitshiftError(f"{name} must be a finite number or None, got {v!r}")
        if not 0.0 <= self.transient < 1.0:
            raise GaitshiftError(f"transient must be in [0, 1), got {self.transient!r}")

    def gains(self) -> TrunkGains:
        d = DEFAULT_GAINS[self.model]
        return TrunkGains(
            k_roll=d.k_roll if self.gain_roll is None else float(self.gain_roll),
            k_pitch=d.k_pitch if self.gain_pitch is None else float(self.gain_pitch),
            k_twist=d.k_twist if self.gain_twist is None else float(self.gain_twist))

    def resolved(self, name: str) -> Any:
        """A field's value, or the model's default where it is None."""
        v = getattr(self, name)
        return MODEL_DEFAULTS[self.model][name] if v is None else v

    @property
    def omega_rad_s(self) -> float:
        return float(self.resolved("sigma")) * float(self.omega)

    def controller_params(self) -> ControllerParams:
        r = self.resolved
        return ControllerParams(omega_m=float(self.omega), sigma=float(r("sigma")), m=float(self.m),
                                feedback=self.feedback, hip_amplitude=float(r("hip_amplitude")),
                                lift_height=float(r("lift_height")), fore_push=float(r("fore_push")),
                                hip_mode=str(r("hip_mode")))


@dataclass(frozen=True)
class EpisodeState:
    """Everything a continuation needs: MuJoCo state plus the controller's phases and hip targets."""

    model: str
    time: float
    qpos: np.ndarray
    qvel: np.ndarray
    act: np.ndarray
    ctrl: np.ndarray
    theta: tuple[float, ...]
    hip: tuple[float, ...]


@dataclass(frozen=True)
class EpisodeResult:
    config: EpisodeConfig
    metrics: dict[str, Any]
    trajectory: dict[str, np.ndarray]
    end_state: EpisodeState
    versions: dict[str, str] = field(default_factory=dict)


def versions() -> dict[str, str]:
    return {"mujoco": mujoco.__version__, "numpy": np.__version__, "gaitshift": gaitshift.__version__}


def control_substeps(control_period: float, timestep: float) -> int:
    """Physics steps per control update; a period that is not a whole multiple is an error."""
    n = round(control_period / timestep)
    if n < 1 or abs(n * timestep - control_period) > 1e-9 * max(control_period, timestep):
        raise GaitshiftError(f"control_period {control_period!r} s is not a whole multiple of the "
                             f"physics timestep {timestep!r} s; use a multiple such as {max(n, 1) * timestep:g}")
    return n


def _load(config: EpisodeConfig) -> mujoco.MjModel:
    path = config.model_file if config.model_file is not None else str(model_path(config.model))
    if config.model_file is not None and not os.path.isfile(path):
        raise GaitshiftError(f"model_file {path!r} does not exist")
    return load_model(path)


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
    res = _simulate(config, state)
    return res.end_state, res.metrics


def run_episode(config: EpisodeConfig, state: EpisodeState | None = None) -> EpisodeResult:
    """Simulate one episode from a fresh start (or ``state``) and compute its metrics."""
    return _simulate(config, state)


def _simulate(config: EpisodeConfig, state: EpisodeState | None) -> EpisodeResult:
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
        key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
        if key < 0:
            raise GaitshiftError("model has no 'home' keyframe")
        mujoco.mj_resetDataKeyframe(model, data, key)
        rng = np.random.default_rng(config.seed)
        theta0 = [float(v) for v in rng.uniform(0.0, 2.0 * np.pi, n)]
        hip0 = None
    else:
        if state.model != config.model:
            raise GaitshiftError(f"state is for {state.model!r}, config for {config.model!r}")
        mujoco.mj_resetData(model, data)
        data.qpos[:] = state.qpos
        data.qvel[:] = state.qvel
        data.act[:] = state.act
        data.ctrl[:] = state.ctrl
        data.time = state.time
        theta0, hip0 = list(state.theta), list(state.hip)
    mujoco.mj_forward(model, data)
    ctrl_p = config.controller_params()
    cpg = CPGController(spec, ctrl_p, theta0, body.weight, hip0)

    # Preallocated records, one row per control update (the state *before* the update).
    rec = config.record
    T = n_ctrl + 1
    t_rec = np.zeros(T)
    theta_rec = np.zeros((T, n))
    load_rec = np.zeros((T, n))
    foot_rec = np.zeros((T, n))
    g_rec = np.zeros((T, 3))
    cont_rec = np.zeros((T, n), dtype=bool)
    x_rec = np.zeros(T)
    qpos_rec = np.zeros((T, model.nq)) if rec else None
    qvel_rec = np.zeros((T, model.nv)) if rec else None

    ctrl = data.ctrl
    hip_act, lift_act = body.hip_act, body.lift_act
    act_force, act_vel = data.actuator_force, data.actuator_velocity
    fall_h = FALL_HEIGHT_FRACTION * spec.standing_height
    work = 0.0
    fell, diverged, fall_time = False, False, None
    x0 = body.com_x()
    k_done = 0
    for k in range(T):
        g_x, g_y, psi = body.trunk_state()
        feet = body.foot_loads()
        t_rec[k] = data.time
        theta_rec[k] = cpg.theta
        foot_rec[k] = feet
        g_rec[k] = (g_x, g_y, psi)
        x_rec[k] = body.com_x() - x0
        if rec:
            qpos_rec[k] = data.qpos
            qvel_rec[k] = data.qvel
        k_done = k + 1
        if k == n_ctrl:
            load_rec[k] = cpg.model_loads(g_x, g_y, psi, feet)
            break
        cpg.update(g_x, g_y, psi, feet, dt, ctrl, hip_act, lift_act)
        load_rec[k] = cpg.loads
        cont_rec[k] = cpg.contact
        mujoco.mj_step(model, data, nstep=nsub)
        # Positive actuator work, sampled once per control period (a documented estimate).
        p = act_force * act_vel
        work += float(p[p > 0.0].sum()) * dt
        z = body.height()
        if not math.isfinite(z) or data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
            diverged = True
            break
        if z < fall_h or body.upright() < FALL_UPRIGHT_MIN:
            fell, fall_time = True, float(data.time)
            break
    sl = slice(0, k_done)
    traj = {
        "time": t_rec[sl], "theta": theta_rec[sl], "sin_theta": np.sin(theta_rec[sl]),
        "model_loads": load_rec[sl], "foot_loads": foot_rec[sl],
        "g_x": g_rec[sl, 0], "g_y": g_rec[sl, 1], "psi": g_rec[sl, 2],
        "contact": foot_rec[sl] > CONTACT_FRACTION * body.weight / n,
        "gated_contact": cont_rec[sl], "com_x": x_rec[sl],
    }
    traj["forward_speed"] = np.gradient(x_rec[sl], t_rec[sl]) if k_done > 1 else np.zeros(k_done)
    if rec:
        traj["qpos"] = qpos_rec[sl]
        traj["qvel"] = qvel_rec[sl]
    end = EpisodeState(config.model, float(data.time), data.qpos.copy(), data.qvel.copy(),
                       data.act.copy(), data.ctrl.copy(), tuple(cpg.theta), tuple(cpg.hip))
    metrics = _metrics(config, spec, body.weight, traj, work, fell, fall_time, diverged,
                       _warning_counts(data), dt)
    if not rec:
        traj = {}
    return EpisodeResult(config, metrics, traj, end, versions())


def debounce(flags: np.ndarray, min_run: int) -> np.ndarray:
    """Remove runs (of either value) shorter than ``min_run`` samples in each column of a boolean
    (time, legs) array: first fill short air gaps, then drop short contact blips."""
    out = np.array(flags, dtype=bool, copy=True)
    if min_run <= 1:
        return out
    for value in (False, True):
        for j in range(out.shape[1]):
            col = out[:, j]
            edges = np.flatnonzero(np.diff(col.astype(np.int8))) + 1
            starts = np.concatenate([[0], edges])
            ends = np.concatenate([edges, [col.size]])
            for a, b in zip(starts, ends):
                # interior runs only: the window's ends are not known to be short
                if col[a] == value and b - a < min_run and a > 0 and b < col.size:
                    col[a:b] = not value
    return out


def _f(x: float) -> float | None:
    """JSON-safe float: NaN/inf become None."""
    x = float(x)
    return x if math.isfinite(x) else None


def _gait_summary(cls: gait_mod.GaitClass) -> dict[str, Any]:
    return {"gait": cls.gait,
            "relative_phase": [_f(v) for v in cls.relative_phase],
            "locking": [_f(v) for v in cls.locking],
            "onset_counts": [int(v) for v in cls.onset_counts]}


def _metrics(config: EpisodeConfig, spec, weight: float, traj: dict[str, np.ndarray], work: float,
             fell: bool, fall_time: float | None, diverged: bool, warnings: dict[str, int],
             dt: float) -> dict[str, Any]:
    t = traj["time"]
    n_samples = t.size
    start = int(round(config.transient * n_samples))
    w = slice(start, n_samples)
    tw, th = t[w], traj["theta"][w]
    legs = spec.kind
    out: dict[str, Any] = {
        "model": spec.kind, "omega_m": float(config.omega),
        "omega_rad_s": config.omega_rad_s, "sigma": float(config.resolved("sigma")), "seed": int(config.seed),
        "feedback": config.feedback, "simulated_s": _f(t[-1] - t[0]) if n_samples else 0.0,
        "window_s": [_f(tw[0]) if tw.size else None, _f(tw[-1]) if tw.size else None],
        "fell": bool(fell), "fall_time": fall_time, "diverged": bool(diverged),
        "mujoco_warnings": warnings,
    }
    if tw.size < 3:
        out.update({"gait_cpg": None, "gait_contacts": None})
        return out
    cpg_onsets = [gait_mod.stance_onsets(tw, th[:, i]) for i in range(spec.n_legs)]
    f_cpg = float(metrics_mod.stride_frequency(tw, th))
    min_run_s = max(CONTACT_MIN_RUN_S, CONTACT_MIN_RUN_STRIDE / f_cpg if f_cpg > 0 else 0.0)
    con = debounce(traj["contact"][w], int(round(min_run_s / dt)))
    td = [gait_mod.touchdowns(tw, con[:, i]) for i in range(spec.n_legs)]
    g_cpg = gait_mod.classify(cpg_onsets, legs)
    g_con = gait_mod.classify(td, legs)
    span = float(tw[-1] - tw[0])
    dist = float(traj["com_x"][w][-1] - traj["com_x"][w][0])
    v = dist / span if span > 0 else 0.0
    work_w = work * (span / max(float(t[-1] - t[0]), dt))  # whole-episode work scaled to the window
    out.update({
        "gait_cpg": g_cpg.gait, "gait_contacts": g_con.gait,
        "gait_cpg_detail": _gait_summary(g_cpg), "gait_contacts_detail": _gait_summary(g_con),
        "duty_factor_cpg": [_f(v_) for v_ in metrics_mod.duty_factor(metrics_mod.in_stance(th))],
        "duty_factor_contacts": [_f(v_) for v_ in metrics_mod.duty_factor(con)],
        "stride_frequency_hz": _f(metrics_mod.stride_frequency(tw, th)),
        "stride_frequency_contacts_hz": _f(metrics_mod.stride_frequency_from_onsets(td)),
        "forward_speed_m_s": _f(v),
        "forward_speed_body_lengths_s": _f(v / spec.body_length),
        "froude": _f(v * v / (9.81 * spec.leg_length)),
        "positive_work_j": _f(work),
        "cost_of_transport": _f(work_w / (weight * abs(dist))) if abs(dist) > 1e-3 else None,
        "mean_abs_g": {k: _f(np.mean(np.abs(traj[k][w]))) for k in ("g_x", "g_y", "psi")},
    })
    return out


# ----------------------------------------------------------------------------------------------
# Saving


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _atomic_write(path: Path, write) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def save(result: EpisodeResult, out_dir: str | os.PathLike) -> Path:
    """Write config.json, metrics.json and trajectory.npz into out_dir, each atomically."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise GaitshiftError(f"cannot create output directory {str(out)!r}: {exc.strerror}") from None
    cfg = {"config": dataclasses.asdict(result.config), "versions": result.versions,
           "seed": result.config.seed}
    met = dict(result.metrics, versions=result.versions, seed=result.config.seed)

    def js(obj):
        return lambda fh: fh.write(json.dumps(obj, indent=2, default=_json_default).encode())

    _atomic_write(out / "config.json", js(cfg))
    _atomic_write(out / "metrics.json", js(met))
    _atomic_write(out / "trajectory.npz", lambda fh: np.savez_compressed(fh, **result.trajectory))
    return out
