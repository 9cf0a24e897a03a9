"""Embodied episodes: one MuJoCo body driven by the CPG controller, with metrics and saved outputs.

Units. ``omega`` is in the reduced model's units (omega_m, so ``--omega 1.5`` means the same
thing for the reduced and the embodied quadruped); the body's phase speed is sigma * omega rad/s
(sigma = ``EpisodeConfig.sigma``; default 10.5 for the quadruped, 4 for the biped, i.e. one model
time unit = 1/sigma s). Times, speeds and frequencies in the outputs are physical (s, m/s, Hz).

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
from gaitshift.output.files import atomic_path, ensure_dir, versions, write_json
from gaitshift.reduced.biped import BipedParams
from gaitshift.reduced.quadruped import QuadrupedParams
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
                  "hip_mode": "gated", "amp_omega_ref": 20.0, "trunk_filter": False},
    # The biped steps slower (sigma 4: 0.8-1.6 Hz strides over its walk range) with a small lift
    # and sweep; faster, higher or wider stepping tipped it over sideways (docs/embodied.md).
    # Phase-driven hip: the gated hip drifts to -1.5 A while standing, which tips a biped forward.
    "biped": {"sigma": 4.0, "hip_amplitude": 0.1, "lift_height": 0.04, "fore_push": 0.0,
              "hip_mode": "phase", "amp_omega_ref": 20.0, "trunk_filter": False},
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
    amp_omega_ref: float | None = None
    """rad/s above which the hip amplitude shrinks as amp_omega_ref / omega. None = model default."""
    trunk_filter: bool | None = None
    """Pass the measured g_x, g_y, psi through second-order low-passes with the reduced springs'
    k and gamma in mapped time (unit static gain): g'' = -gamma g' + k (g_meas - g). This puts the
    springs' lag back in software for a body whose own modes are too stiff (the biped's roll mode
    sits at 11 model units vs the reduced 2). None = model default: off for both. On the biped
    it made fresh starts fall more (omega_m 3: 10 of 10 seeds vs 1 of 10), docs/embodied.md."""
    start_ramp: float = 1.0
    """s over which the foot lift ramps from 0 to H on a fresh start (not on a continuation):
    seeded random phases can put every foot into swing at t = 0, and a biped dropped that way
    falls (1 of 3 seeds did without the ramp)."""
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
                     "lift_height", "amp_omega_ref"):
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
        if not (math.isfinite(self.start_ramp) and self.start_ramp >= 0):
            raise GaitshiftError(f"start_ramp must be a finite number >= 0, got {self.start_ramp!r}")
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
                                hip_mode=str(r("hip_mode")),
                                amp_omega_ref=float(r("amp_omega_ref")))


NUMERIC_FIELDS = ("omega", "sigma", "m", "gain_roll", "gain_pitch", "gain_twist", "hip_amplitude",
                  "lift_height", "fore_push", "amp_omega_ref")
"""EpisodeConfig fields a sweep may vary (numbers that keep their meaning from point to point)."""


def make_config(base: EpisodeConfig | None = None, **values: Any) -> EpisodeConfig:
    """EpisodeConfig from defaults (or ``base``) with ``values`` set; unknown names are a
    GaitshiftError listing the valid ones (what --set and sweeps pass through)."""
    names = [f.name for f in dataclasses.fields(EpisodeConfig)]
    unknown = [k for k in values if k not in names]
    if unknown:
        raise GaitshiftError(f"unknown episode setting {unknown[0]!r}; valid: {', '.join(names)}")
    return dataclasses.replace(base, **values) if base is not None else EpisodeConfig(**values)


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


@dataclass(frozen=True)
class EpisodeResult:
    config: EpisodeConfig
    metrics: dict[str, Any]
    trajectory: dict[str, np.ndarray]
    end_state: EpisodeState
    versions: dict[str, str] = field(default_factory=dict)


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
        theta0, hip0 = list(state.theta), list(state.hip)
    # Loop invariant: the kinematics and sensors in data match qpos/qvel (mj_step1 done), so the
    # controller reads the current state, not the one a physics step earlier.
    mujoco.mj_step1(model, data)
    ctrl_p = config.controller_params()
    cpg = CPGController(spec, ctrl_p, theta0, body.weight, hip0)

    # Records, one row per control update (the state *before* the update): preallocated arrays
    # filled by array-to-array copies (no per-step allocation) plus a list of scalar tuples.
    rec = config.record
    T = n_ctrl + 1
    t_rec = np.zeros(T)
    theta_rec = np.zeros((T, n))
    load_rec = np.zeros((T, n))
    foot_rec = np.zeros((T, n))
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
    fall_h = FALL_HEIGHT_FRACTION * spec.standing_height
    fell, diverged, fall_time = False, False, None
    # Forward distance: CoM displacement projected on the current heading, accumulated per
    # control period, so a body that turns is still measured along its own forward axis.
    fwd, cx_prev, cy_prev = 0.0, body.com_x(), body.com_y()
    ramp_steps = int(round(config.start_ramp / dt)) if state is None else 0
    mj_step, mj_step1, mj_step2 = mujoco.mj_step, mujoco.mj_step1, mujoco.mj_step2
    snapshot, heading, step = body.snapshot, body.heading, cpg.step_bound
    isfinite = math.isfinite
    filt = bool(config.resolved("trunk_filter"))
    sg = float(config.resolved("sigma"))
    if spec.kind == "quadruped":
        qp = QuadrupedParams()
        kk, gg = (qp.k_x, qp.k_y, qp.k_psi), (qp.gamma_x, qp.gamma_y, qp.gamma_psi)
    else:
        bp = BipedParams()
        kk, gg = (bp.k_x, 1.0, 1.0), (bp.gamma_x, 1.0, 1.0)
    fw = [k_ * sg * sg for k_ in kk]        # (rad/s)^2 in physical time
    fc = [g_ * sg for g_ in gg]             # 1/s
    g0 = body.trunk_state() if state is None else state.trunk_filter
    fg, fv = list(g0[:3]), (list(g0[3:]) if len(g0) > 3 else [0.0, 0.0, 0.0])
    k_done = 0
    for k in range(T):
        g_x, g_y, psi, cx, cy, z, up = snapshot()
        if filt:
            # semi-implicit Euler in physical time: v += dt (-c v + w2 (meas - g)); g += dt v
            fv[0] += dt * (-fc[0] * fv[0] + fw[0] * (g_x - fg[0])); fg[0] += dt * fv[0]
            fv[1] += dt * (-fc[1] * fv[1] + fw[1] * (g_y - fg[1])); fg[1] += dt * fv[1]
            fv[2] += dt * (-fc[2] * fv[2] + fw[2] * (psi - fg[2])); fg[2] += dt * fv[2]
            g_x, g_y, psi = fg[0], fg[1], fg[2]
        t_rec[k] = data.time
        theta_rec[k] = theta_a
        foot_rec[k] = touch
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
        stop = False
        if k > 0:
            if not isfinite(z) or (k % 10 == 0 and warn_badqacc.number):
                diverged = stop = True
            elif z < fall_h or up < FALL_UPRIGHT_MIN:
                fell, stop, fall_time = True, True, float(data.time)
        if stop or k == n_ctrl:
            load_rec[k] = cpg.model_loads(g_x, g_y, psi, touch.tolist())
            cont_rec[k] = cont_a
            break
        if ramp_steps and k <= ramp_steps:
            cpg.lift_scale = k / ramp_steps
        step(g_x, g_y, psi, dt)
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
    if warn_badqacc.number:
        diverged = True
    # Positive actuator work: power sampled once per control period (a documented estimate:
    # the samples are the actuator forces and velocities at the control instants).
    pw = af_rec[:k_done] * av_rec[:k_done]
    work = float(np.sum(pw[pw > 0.0])) * dt
    scal = np.asarray(scal_l, dtype=float).reshape(-1, 4)
    g_rec = scal[:, :3]
    x_rec = scal[:, 3]
    sl = slice(0, k_done)
    traj = {
        "time": t_rec[sl], "theta": theta_rec[sl], "sin_theta": np.sin(theta_rec[sl]),
        "model_loads": load_rec[sl], "foot_loads": foot_rec[sl],
        "g_x": g_rec[sl, 0], "g_y": g_rec[sl, 1], "psi": g_rec[sl, 2],
        "contact": foot_rec[sl] > CONTACT_FRACTION * body.weight / n,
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
                       tuple(cpg.theta), tuple(cpg.hip), tuple(fg) + tuple(fv))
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
    dist = float(traj["forward_distance"][w][-1] - traj["forward_distance"][w][0])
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


def save(result: EpisodeResult, out_dir: str | os.PathLike) -> Path:
    """Write config.json, metrics.json and trajectory.npz into out_dir, each atomically."""
    out = ensure_dir(out_dir)
    write_json(out / "config.json", {"config": dataclasses.asdict(result.config), "versions": result.versions,
                                      "seed": result.config.seed})
    write_json(out / "metrics.json", dict(result.metrics, versions=result.versions, seed=result.config.seed))
    with atomic_path(out / "trajectory.npz") as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, **result.trajectory)
    return out
