"""The batched closed loop: n embodied episodes stepped together in C by ``mujoco.batch.Batch``.

Every control period has the same small named steps for all simulations at once:

- **read + control + record + terminate** (``_period``, one compiled call over every simulation):
  read the trunk state (g_x, g_y, psi from the trunk bodies' attitude, CoM, height, upright) and
  the foot loads from the batch's live arrays, low-pass it if the trunk filter is on, record the
  row, judge a fall or a divergence (that simulation stops; the others go on), and run the CPG
  update (``controllers.kernel.control_step``, the very function the single loop uses), which
  writes the joint targets into the batch's ``ctrl`` rows;
- **step** (``Batch.step(ids, nstep, stage=mjSTAGE_VEL)``): the physics substeps of every running
  simulation on the batch's threads, ending with the position/velocity stages at the new state,
  as ``mj_step1`` does, so the next read sees the current state at no extra cost (a persistent
  batch continues its next step from them).

A batch of one is bit-identical to the plain single-MjData loop (``episode.simulate_reference``,
tested), and a batch of n gives each simulation the numbers it gives alone (tested): nothing is
shared between simulations but the model and the threads.

numba caches ``_period`` beside this file and does not notice edits to the kernel it calls
(``controllers/kernel.py``): after editing that file, delete ``__pycache__/*.nbi`` / ``*.nbc`` here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import mujoco
import numpy as np
from mujoco.batch import Batch
import numba
from numba import njit

from ..controllers import kernel as _k
from ..controllers.cpg import CPGController
from ..reduced.oscillator import leg_load
from ..errors import GaitshiftError
from ..models.body import Body
from ..models.names import SPECS

RUNNING, DONE, FELL, DIVERGED = 0, 1, 2, 3


@njit(cache=True, nogil=True)
def _period(k, status, n_ctrl, ramp, lift_scale, k_done, fall_time,
            trunk, root, twist_adr, touch_adr, fall_h, up_min, dt,
            time, xmat, xpos, com, qpos, qvel, sensordata, af, av, badqacc,
            first_touch, use_first_touch, feet_buf,
            gains, filt, fw, fc, fg, fv, fwd, cxy,
            theta, hip, contact, loads, params, ax, ay, apsi, fore, ctrl, hip_act, lift_act,
            t_rec, theta_rec, load_rec, foot_rec, cont_rec, af_rec, av_rec, ctrl_rec, scal_rec,
            qpos_rec, qvel_rec, record, hip_body, reach, drop_buf):
    """One control period of every running simulation (see the module docstring); the same
    arithmetic, in the same order, as ``episode.simulate_reference``. Returns how many still run."""
    n_sim = status.shape[0]
    running = 0
    n = theta.shape[1]
    n_trunk = trunk.shape[0]
    for i in range(n_sim):
        if status[i] != RUNNING:
            continue
        # read: attitude -> load-shift state, CoM, height, upright
        roll = 0.0
        pitch = 0.0
        for b in range(n_trunk):
            x = xmat[i, trunk[b]]
            roll += math.atan2(x[7], x[8])
            pitch += math.asin(max(-1.0, min(1.0, -x[6])))
        g_x = gains[i, 0] * (roll / n_trunk)
        g_y = gains[i, 1] * (pitch / n_trunk)
        psi = gains[i, 2] * (qpos[i, twist_adr] if twist_adr >= 0 else 0.0)
        cx, cy = com[i, root, 0], com[i, root, 1]
        z, up = xpos[i, root, 2], xmat[i, root, 8]
        # the filter state before this row's update: a segment's last row is read again as the
        # first row of its continuation, which must not update the filter twice
        f0, f1, f2, v0, v1, v2 = fg[i, 0], fg[i, 1], fg[i, 2], fv[i, 0], fv[i, 1], fv[i, 2]
        if filt[i, 0] or filt[i, 1] or filt[i, 2]:
            # semi-implicit Euler in physical time: v += dt (-c v + w2 (meas - g)); g += dt v
            fv[i, 0] += dt * (-fc[i, 0] * fv[i, 0] + fw[i, 0] * (g_x - fg[i, 0])); fg[i, 0] += dt * fv[i, 0]
            fv[i, 1] += dt * (-fc[i, 1] * fv[i, 1] + fw[i, 1] * (g_y - fg[i, 1])); fg[i, 1] += dt * fv[i, 1]
            fv[i, 2] += dt * (-fc[i, 2] * fv[i, 2] + fw[i, 2] * (psi - fg[i, 2])); fg[i, 2] += dt * fv[i, 2]
            # the channels not filtered keep the body's own reading (the filter state still runs)
            if filt[i, 0]:
                g_x = fg[i, 0]
            if filt[i, 1]:
                g_y = fg[i, 1]
            if filt[i, 2]:
                psi = fg[i, 2]
        feet = feet_buf[i]
        for j in range(n):
            # a continued segment starts from the previous one's last foot loads (as the single
            # loop, which restores sensordata), then reads the touch sensors
            feet[j] = first_touch[i, j] if (k == 0 and use_first_touch[i]) else sensordata[i, touch_adr + j]
        # record
        t_rec[i, k] = time[i]
        for j in range(n):
            theta_rec[i, k, j] = theta[i, j]
            foot_rec[i, k, j] = feet[j]
        hx, hy = xmat[i, root, 0], xmat[i, root, 3]
        nrm = math.sqrt(hx * hx + hy * hy)
        if nrm > 1e-9:
            hx, hy = hx / nrm, hy / nrm
        else:
            hx, hy = 1.0, 0.0
        fwd[i] += (cx - cxy[i, 0]) * hx + (cy - cxy[i, 1]) * hy
        cxy[i, 0], cxy[i, 1] = cx, cy
        scal_rec[i, k, 0], scal_rec[i, k, 1], scal_rec[i, k, 2], scal_rec[i, k, 3] = g_x, g_y, psi, fwd[i]
        af_rec[i, k] = af[i]
        av_rec[i, k] = av[i]
        if record:
            qpos_rec[i, k] = qpos[i]
            qvel_rec[i, k] = qvel[i]
        k_done[i] = k + 1
        # terminate: a fall or a divergence is this simulation's outcome
        stop = False
        if k > 0:
            if not math.isfinite(z) or (k % 10 == 0 and badqacc[i] > 0):
                status[i] = DIVERGED
                stop = True
            elif z < fall_h or up < up_min:
                status[i] = FELL
                fall_time[i] = time[i]
                stop = True
        if stop or k == n_ctrl[i]:
            if not stop:
                status[i] = DONE
            fg[i, 0], fg[i, 1], fg[i, 2], fv[i, 0], fv[i, 1], fv[i, 2] = f0, f1, f2, v0, v1, v2
            p = params[i]
            for j in range(n):
                if p[_k.P_TEGOTAE] > 0.5:
                    load_rec[i, k, j] = p[_k.P_TEGOTAE_K] * feet[j]
                else:
                    load_rec[i, k, j] = leg_load(p[_k.P_BASE], ax[j], g_x, ay[j], g_y, apsi[j], psi)
                cont_rec[i, k, j] = contact[i, j]
            continue
        # control
        if ramp[i] > 0 and k <= ramp[i]:
            lift_scale[i] = k / ramp[i]
        drop = drop_buf[i]
        for j in range(n):
            drop[j] = reach[j] - xpos[i, hip_body[j], 2]
        _k.control_step(theta[i], hip[i], contact[i], loads[i], params[i], ax, ay, apsi, fore, feet,
                        g_x, g_y, psi, dt, lift_scale[i], ctrl[i], hip_act, lift_act, drop)
        for j in range(n):
            load_rec[i, k, j] = loads[i, j]
            cont_rec[i, k, j] = contact[i, j]
        ctrl_rec[i, k] = ctrl[i]
        running += 1
    return running


@dataclass
class _Sim:
    """One simulation's constants and its controller (built exactly as the single loop builds it)."""

    config: Any
    n_ctrl: int
    cpg: CPGController
    ramp: int


def run_batch(configs: Sequence[Any], states: Sequence[Any] | None = None, *, nthread: int = 0,
              on_progress: Callable[[int, int], None] | None = None) -> list[Any]:
    """Simulate every (config, start state) pair together; one ``EpisodeResult`` each, in order.

    All configs must use the same body (model file) and control period; durations, omega, seeds,
    gains and controller settings may differ. ``states[i]`` None = a fresh start from the home
    keyframe with seeded random phases. ``nthread`` 0 = every CPU.
    """
    from . import episode as ep
    if not configs:
        return []
    states = list(states) if states is not None else [None] * len(configs)
    if len(states) != len(configs):
        raise ValueError("one start state per config")
    c0 = configs[0]
    for c in configs[1:]:
        if (c.model, c.model_file, c.control_period, c.record) != (c0.model, c0.model_file, c0.control_period, c0.record):
            raise GaitshiftError("a batch shares one body, model file, control period and record setting")
    spec = SPECS[c0.model]
    model = ep._load(c0)
    dt_phys = float(model.opt.timestep)
    nsub = ep.control_substeps(c0.control_period, dt_phys)
    dt = nsub * dt_phys
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    n, nsim = spec.n_legs, len(configs)
    probe = Body(model, mujoco.MjData(model), spec, configs[0].gains())  # names checked once
    ids = _layout(model, spec)

    batch = Batch(model, nsim, nthread=nthread, persistent=True)
    fresh = [i for i, s in enumerate(states) if s is None]
    if fresh:
        if key < 0:
            raise GaitshiftError("model has no 'home' keyframe")
        batch.reset(ids=fresh, keyframe=key, stage=mujoco.mjtStage.mjSTAGE_VEL)
    cont = [i for i, s in enumerate(states) if s is not None]
    qpos, qvel, act, ctrl = (batch.bind(f) for f in ("qpos", "qvel", "act", "ctrl"))
    warm, btime = batch.bind("qacc_warmstart"), batch.bind("time")
    first_touch = np.zeros((nsim, n))
    use_first_touch = np.zeros(nsim, dtype=np.bool_)
    if cont:
        batch.reset(ids=cont, stage=mujoco.mjtStage.mjSTAGE_NONE)
        for i in cont:
            s = states[i]
            if s.model != configs[i].model:
                raise GaitshiftError(f"state is for {s.model!r}, config for {configs[i].model!r}")
            if s.qpos.shape != (model.nq,) or s.qvel.shape != (model.nv,) or s.ctrl.shape != (model.nu,):
                raise GaitshiftError("state does not fit this model (qpos/qvel/ctrl sizes differ); "
                                     "continue only with the model file that produced it")
            qpos[i], qvel[i], act[i], ctrl[i], warm[i], btime[i] = s.qpos, s.qvel, s.act, s.ctrl, s.qacc_warmstart, s.time
            first_touch[i] = s.sensordata[ids["touch_adr"]:ids["touch_adr"] + n]
            use_first_touch[i] = True
        batch.forward(ids=cont, stage=mujoco.mjtStage.mjSTAGE_VEL)

    xmat, xpos, com, sensordata = (batch.bind(f) for f in ("xmat", "xpos", "subtree_com", "sensordata"))
    af, av = batch.bind("actuator_force"), batch.bind("actuator_velocity")
    sims = []
    for i, (c, s) in enumerate(zip(configs, states)):
        if s is None:
            theta0 = [float(v) for v in np.random.default_rng(c.seed).uniform(0.0, 2.0 * np.pi, n)]
            hip0 = None
        else:
            theta0, hip0 = list(s.theta), list(s.hip)
        cpg = CPGController(spec, c.controller_params(), theta0, probe.weight, hip0)
        cpg.bind(ctrl[i], sensordata[i, ids["touch_adr"]:ids["touch_adr"] + n], probe.hip_act, probe.lift_act)
        sims.append(_Sim(c, int(round(c.duration / dt)), cpg,
                         int(round(c.start_ramp / dt)) if s is None else 0))
    T = max(s.n_ctrl for s in sims) + 1
    rec = bool(c0.record)
    theta = np.stack([s.cpg._k_theta for s in sims])
    hip = np.stack([s.cpg._k_hip for s in sims])
    contact = np.zeros((nsim, n), dtype=np.bool_)
    loads = np.zeros((nsim, n))
    params = np.stack([s.cpg._k_p for s in sims])
    ax, ay, apsi, fore = sims[0].cpg._k_arrays
    gains = np.array([[g.k_roll, g.k_pitch, g.k_twist] for g in (c.gains() for c in configs)])
    filt, fw, fc, fg, fv = _filters(configs, states, xmat, qpos, ids, gains)
    records = {
        "t": np.zeros((nsim, T)), "theta": np.zeros((nsim, T, n)), "load": np.zeros((nsim, T, n)),
        "foot": np.zeros((nsim, T, n)), "cont": np.zeros((nsim, T, n), dtype=bool),
        "af": np.zeros((nsim, T, model.nu)), "av": np.zeros((nsim, T, model.nu)),
        "ctrl": np.zeros((nsim, T, model.nu)), "scal": np.zeros((nsim, T, 4)),
        "qpos": np.zeros((nsim, T, model.nq) if rec else (nsim, 1, model.nq)),
        "qvel": np.zeros((nsim, T, model.nv) if rec else (nsim, 1, model.nv)),
    }
    status = np.zeros(nsim, dtype=np.int64)
    n_ctrl = np.array([s.n_ctrl for s in sims], dtype=np.int64)
    ramp = np.array([s.ramp for s in sims], dtype=np.int64)
    lift_scale = np.ones(nsim)
    k_done = np.zeros(nsim, dtype=np.int64)
    fall_time = np.full(nsim, np.nan)
    fwd = np.zeros(nsim)
    cxy = np.array(com[:, ids["root"], :2])
    bad = int(mujoco.mjtWarning.mjWARN_BADQACC)
    feet_buf = np.zeros((nsim, n))
    trunk = np.asarray(ids["trunk"], dtype=np.int64)
    hip_act, lift_act = sims[0].cpg._k_hip_act, sims[0].cpg._k_lift_act
    fall_h = ep.FALL_HEIGHT_FRACTION * spec.standing_height
    every = ep.PROGRESS_EVERY
    no_warnings = np.zeros(nsim, dtype=batch.warning.dtype)
    rest = (status, n_ctrl, ramp, lift_scale, k_done, fall_time,
            trunk, ids["root"], ids["twist_adr"], ids["touch_adr"], fall_h, ep.FALL_UPRIGHT_MIN, dt,
            btime, xmat, xpos, com, qpos, qvel, sensordata, af, av)
    rest2 = (first_touch, use_first_touch, feet_buf,
             gains, filt, fw, fc, fg, fv, fwd, cxy,
             theta, hip, contact, loads, params, ax, ay, apsi, fore, ctrl, hip_act, lift_act,
             records["t"], records["theta"], records["load"], records["foot"], records["cont"],
             records["af"], records["av"], records["ctrl"], records["scal"], records["qpos"],
             records["qvel"], rec, np.asarray(probe.hip_bodies, dtype=np.int64),
             np.asarray(probe.leg_reach, dtype=float), np.zeros((nsim, n)))
    period = _compiled(_period, (0,) + rest + (no_warnings,) + rest2)
    vel = mujoco.mjtStage.mjSTAGE_VEL
    for k in range(T):
        # the warning counters are read where the divergence test looks at them (every 10th period)
        badqacc = np.ascontiguousarray(batch.warning[:, bad, 1]) if k % 10 == 0 else no_warnings
        running = period(k, *rest, badqacc, *rest2)
        if on_progress is not None and k % every == 0:
            on_progress(k, T - 1)
        if running == 0:
            break
        if running == nsim:  # the common case; an id list costs ~10 us a call
            batch.step(nstep=nsub, stage=vel)
        else:
            batch.step(ids=np.flatnonzero(status == RUNNING), nstep=nsub, stage=vel)

    out = []
    for i, sim in enumerate(sims):
        cpg = sim.cpg
        cpg._k_theta, cpg._k_hip, cpg._k_contact, cpg._k_loads = theta[i], hip[i], contact[i], loads[i]
        cpg.unbind()
        data = batch.get_data(i)
        kd = int(k_done[i])
        g_last = records["scal"][i, kd - 1, :3]
        filter_state = (tuple(fg[i]) + tuple(fv[i])) if filt[i].any() else (tuple(float(v) for v in g_last) + (0.0, 0.0, 0.0))
        diverged = status[i] == DIVERGED or int(data.warning[bad].number) > 0
        out.append(ep._result(
            sim.config, spec, probe.weight, dt, data, cpg, filter_state,
            t_rec=records["t"][i], theta_rec=records["theta"][i], load_rec=records["load"][i],
            foot_rec=records["foot"][i], cont_rec=records["cont"][i], af_rec=records["af"][i],
            av_rec=records["av"][i], ctrl_rec=records["ctrl"][i], scal=records["scal"][i, :kd],
            qpos_rec=records["qpos"][i] if rec else None, qvel_rec=records["qvel"][i] if rec else None,
            k_done=kd, fell=status[i] == FELL, fall_time=None if status[i] != FELL else float(fall_time[i]),
            diverged=bool(diverged)))
    return out


_ENTRIES: dict[tuple, Callable[..., int]] = {}


def _compiled(fn: Any, args: tuple) -> Callable[..., int]:
    """The compiled entry point of a numba function for these argument types: calling it skips
    the dispatcher's type resolution (~1-2 us of the ~60-argument call, every control period).
    Remembered by a cheap key of the types (class, dtype, ndim, layout): numba.typeof on the ~60
    arguments cost ~2 ms a batch."""
    key = (fn,) + tuple((type(a), a.dtype.str, a.ndim, a.flags.c_contiguous, a.flags.f_contiguous)
                        if isinstance(a, np.ndarray) else type(a) for a in args)
    entry = _ENTRIES.get(key)
    if entry is None:
        entry = _ENTRIES[key] = fn.compile(tuple(numba.typeof(a) for a in args))
    return entry


def _layout(model: mujoco.MjModel, spec: Any) -> dict[str, Any]:
    """Indices the compiled period reads (the names were checked by ``Body``)."""
    B, J, S = mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_SENSOR
    touch = mujoco.mj_name2id(model, S, spec.touch_sensor(spec.leg_names[0]))
    return {"trunk": [mujoco.mj_name2id(model, B, b) for b in spec.trunk_bodies],
            "root": mujoco.mj_name2id(model, B, spec.root_body),
            "twist_adr": int(model.jnt_qposadr[mujoco.mj_name2id(model, J, spec.twist_joint)]) if spec.twist_joint else -1,
            "touch_adr": int(model.sensor_adr[touch])}


def _trunk_state(xmat: np.ndarray, qpos: np.ndarray, ids: dict[str, Any], gains: np.ndarray) -> tuple[float, ...]:
    """(g_x, g_y, psi) of one simulation, as ``Body.trunk_state`` computes it (plain floats)."""
    roll = pitch = 0.0
    for b in ids["trunk"]:
        x = xmat[b]
        roll += math.atan2(x[7], x[8])
        pitch += math.asin(max(-1.0, min(1.0, -x[6])))
    n = float(len(ids["trunk"]))
    twist = float(qpos[ids["twist_adr"]]) if ids["twist_adr"] >= 0 else 0.0
    return gains[0] * (roll / n), gains[1] * (pitch / n), gains[2] * twist


def _filters(configs: Sequence[Any], states: Sequence[Any], xmat: np.ndarray, qpos: np.ndarray,
             ids: dict[str, Any], gains: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per-simulation trunk-filter flags, (rad/s)^2 and 1/s coefficients, and start states (a
    fresh start: the measured state, at rest; a continuation: the state it ended with)."""
    from . import episode as ep
    nsim = len(configs)
    filt = np.array([ep.filtered_channels(c) for c in configs], dtype=np.bool_).reshape(nsim, 3)
    fw, fc = np.zeros((nsim, 3)), np.zeros((nsim, 3))
    fg, fv = np.zeros((nsim, 3)), np.zeros((nsim, 3))
    for i, (c, s) in enumerate(zip(configs, states)):
        fw[i], fc[i] = ep.filter_coefficients(c)
        g0 = _trunk_state(xmat[i], qpos[i], ids, gains[i]) if s is None else tuple(s.trunk_filter)
        fg[i] = g0[:3]
        fv[i] = g0[3:] if len(g0) > 3 else (0.0, 0.0, 0.0)
    return filt, fw, fc, fg, fv
