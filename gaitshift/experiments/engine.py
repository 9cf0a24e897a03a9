"""The batched closed loop: n embodied episodes stepped together in C by ``mujoco.batch.Batch``.

Every control period has the same small named steps for every simulation:

- **read + control + record + terminate** (``_period_one``, compiled): read the trunk state (g_x,
  g_y, psi from the trunk bodies' attitude, CoM, height, upright) and the foot loads, low-pass it
  if the trunk filter is on, record the row, judge a fall or a divergence (that simulation stops;
  the others go on), and run the CPG update (``controllers.kernel.control_step``, the very
  function the single loop uses), which writes the joint targets into the simulation's ``ctrl``;
- **step**: the physics substeps of the period.

Two ways to run them, with the same numbers bit for bit (tested):

- **in C** (default): the period is MuJoCo's control callback (``_control``, compiled to a C
  function by numba and installed with ``mujoco.set_mjcb_control``), which MuJoCo calls inside
  every ``mj_step`` on the batch's threads. One ``Batch.step(nstep=…)`` then runs hundreds of
  periods with no Python in between: the controller costs about 1 µs of a period's ~120 µs of
  physics, and two threads run two simulations with nothing to wait for.
- **from Python** (``stepping="python"``, and the fallback where ``mjlayout`` finds that this
  MuJoCo lays out mjData differently): one compiled ``_period`` call over the batch's live arrays,
  then ``Batch.step(nstep=substeps, stage=mjSTAGE_VEL)``, every period.

A batch of one is bit-identical to the plain single-MjData loop (``episode.simulate_reference``,
tested), and a batch of n gives each simulation the numbers it gives alone (tested): nothing is
shared between simulations but the threads and, unless each has its own (a fit's candidates,
``Batch.set_models``), the model.

numba caches the compiled period and callback beside this file and does not notice edits to what
they call or freeze (``controllers/kernel.py``, ``models/body.USERDATA_SLOTS``, the offsets and
warning numbers here): after editing those, delete ``__pycache__/*.nbi`` / ``*.nbc`` here.
``check_compiled_sources`` (run by ``run_batch``) refuses a cache older than those three files.
"""
from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import mujoco
import numpy as np
from mujoco.batch import Batch
import numba
from numba import carray, cfunc, njit, types
from numba.core.extending import intrinsic

from ..controllers import kernel as _k
from ..controllers.cpg import CPGController
from ..reduced.oscillator import leg_load
from ..errors import GaitshiftError
from ..models.body import DEFAULT_GAINS, FOOT_GEOMETRY_LEN, USERDATA_SLOTS, Body, sole_height
from . import mjlayout
from .episode import BAD_STATE_WARNINGS
from ..models.names import SPECS

RUNNING, DONE, FELL, DIVERGED = 0, 1, 2, 3

# numba's cache of this file does not notice edits to the sources its compiled code inlines: a
# stamp of those sources is frozen into a cached function and checked once per process, so a stale
# cache is an error naming the fix, not a batch that silently runs the old kernel
_INLINED_SOURCES = ("controllers/kernel.py", "reduced/oscillator.py", "models/body.py")
_SOURCE_STAMP = 0
"""Set by ``check_compiled_sources`` before ``_compiled_stamp`` is first compiled."""


def _source_stamp() -> int:
    import zlib
    from pathlib import Path
    root = Path(__file__).resolve().parent.parent
    return zlib.crc32(b"".join((root / p).read_bytes() for p in _INLINED_SOURCES))


@njit(cache=True)
def _compiled_stamp() -> int:
    return _SOURCE_STAMP


@functools.cache
def check_compiled_sources() -> None:
    """Raise if the cached compiled engine was built from other kernel, oscillator or body sources."""
    global _SOURCE_STAMP
    _SOURCE_STAMP = _source_stamp()
    if _compiled_stamp() != _SOURCE_STAMP:
        raise GaitshiftError("numba's cache of gaitshift/experiments/engine.py predates edits to "
                             f"{', '.join(_INLINED_SOURCES)}: delete its cache files (engine.*.nbi, engine.*.nbc "
                             "in gaitshift/experiments/__pycache__, or under NUMBA_CACHE_DIR) and run again")


@njit(cache=True, nogil=True)
def _period_one(i, k, status, n_ctrl, ramp, lift_scale, k_done, fall_time,
                trunk, root, twist_adr, touch_adr, fall_h, up_min, dt,
                time, xmat, xpos, com, qpos, qvel, sensordata, af, av, bad,
                first_touch, use_first_touch, feet_buf,
                gains, filt, fw, fc, fg, fv, fwd, cxy,
                theta, hip, contact, loads, params, ax, ay, apsi, fore, ctrl, hip_act, lift_act,
                t_rec, theta_rec, load_rec, foot_rec, cont_rec, af_rec, av_rec, ctrl_rec, scal_rec,
                qpos_rec, qvel_rec, record, hip_body, reach, drop_buf, foot_body, foot_geo, sole_rec):
    """Control period ``k`` of simulation ``i`` (see the module docstring): the same arithmetic,
    in the same order, as ``episode.simulate_reference``. The MjData fields (time ... av, ctrl) are
    simulation i's own; ``bad`` is its count of bad-state warnings. Returns whether it still runs."""
    n = theta.shape[1]
    n_trunk = trunk.shape[0]
    # read: attitude -> load-shift state, CoM, height, upright
    roll = 0.0
    pitch = 0.0
    for b in range(n_trunk):
        x = xmat[trunk[b]]
        roll += math.atan2(x[7], x[8])
        pitch += math.asin(max(-1.0, min(1.0, -x[6])))
    g_x = gains[i, 0] * (roll / n_trunk)
    g_y = gains[i, 1] * (pitch / n_trunk)
    psi = gains[i, 2] * (qpos[twist_adr] if twist_adr >= 0 else 0.0)
    cx, cy = com[root, 0], com[root, 1]
    z, up = xpos[root, 2], xmat[root, 8]
    # the filter state before this row's update: a segment's last row is read again as the
    # first row of its continuation, which must not update the filter twice
    f0, f1, f2, v0, v1, v2 = fg[i, 0], fg[i, 1], fg[i, 2], fv[i, 0], fv[i, 1], fv[i, 2]
    if filt[i, 0] != 0.0 or filt[i, 1] != 0.0 or filt[i, 2] != 0.0:
        # semi-implicit Euler in physical time: v += dt (-c v + w2 (meas - g)); g += dt v
        fv[i, 0] += dt * (-fc[i, 0] * fv[i, 0] + fw[i, 0] * (g_x - fg[i, 0])); fg[i, 0] += dt * fv[i, 0]
        fv[i, 1] += dt * (-fc[i, 1] * fv[i, 1] + fw[i, 1] * (g_y - fg[i, 1])); fg[i, 1] += dt * fv[i, 1]
        fv[i, 2] += dt * (-fc[i, 2] * fv[i, 2] + fw[i, 2] * (psi - fg[i, 2])); fg[i, 2] += dt * fv[i, 2]
        # each channel reads its share of the filter; the channels not filtered keep the body's
        # own reading (the filter state still runs)
        g_x = _k.trunk_read(filt[i, 0], g_x, fg[i, 0])
        g_y = _k.trunk_read(filt[i, 1], g_y, fg[i, 1])
        psi = _k.trunk_read(filt[i, 2], psi, fg[i, 2])
    feet = feet_buf[i]
    for j in range(n):
        # a continued segment starts from the previous one's last foot loads (as the single
        # loop, which restores sensordata), then reads the touch sensors
        feet[j] = first_touch[i, j] if (k == 0 and use_first_touch[i]) else sensordata[touch_adr + j]
    # record
    t_rec[i, k] = time
    for j in range(n):
        theta_rec[i, k, j] = theta[i, j]
        foot_rec[i, k, j] = feet[j]
        sole_rec[i, k, j] = sole_height(xpos[foot_body[j]], xmat[foot_body[j]], foot_geo[j])
    hx, hy = xmat[root, 0], xmat[root, 3]
    nrm = math.sqrt(hx * hx + hy * hy)
    if nrm > 1e-9:
        hx, hy = hx / nrm, hy / nrm
    else:
        hx, hy = 1.0, 0.0
    fwd[i] += (cx - cxy[i, 0]) * hx + (cy - cxy[i, 1]) * hy
    cxy[i, 0], cxy[i, 1] = cx, cy
    scal_rec[i, k, 0], scal_rec[i, k, 1], scal_rec[i, k, 2], scal_rec[i, k, 3] = g_x, g_y, psi, fwd[i]
    af_rec[i, k] = af
    av_rec[i, k] = av
    if record:
        qpos_rec[i, k] = qpos
        qvel_rec[i, k] = qvel
    k_done[i] = k + 1
    # terminate: a fall or a divergence is this simulation's outcome
    stop = False
    if k > 0:
        if not math.isfinite(z) or bad > 0:
            status[i] = DIVERGED
            stop = True
        elif z < fall_h or up < up_min:
            status[i] = FELL
            fall_time[i] = time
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
        return False
    # control
    # ramp[i]: (periods of the start ramp run before this segment, periods in it)
    if ramp[i, 1] > 0 and k + ramp[i, 0] <= ramp[i, 1]:
        lift_scale[i] = (k + ramp[i, 0]) / ramp[i, 1]
    drop = drop_buf[i]
    for j in range(n):
        drop[j] = reach[j] - xpos[hip_body[j], 2]
    _k.control_step(theta[i], hip[i], contact[i], loads[i], params[i], ax, ay, apsi, fore, feet,
                    g_x, g_y, psi, dt, lift_scale[i], ctrl, hip_act, lift_act, drop)
    for j in range(n):
        load_rec[i, k, j] = loads[i, j]
        cont_rec[i, k, j] = contact[i, j]
    ctrl_rec[i, k] = ctrl
    return True


@njit(cache=True, nogil=True)
def _period(k, status, n_ctrl, ramp, lift_scale, k_done, fall_time,
            trunk, root, twist_adr, touch_adr, fall_h, up_min, dt,
            time, xmat, xpos, com, qpos, qvel, sensordata, af, av, bad,
            first_touch, use_first_touch, feet_buf,
            gains, filt, fw, fc, fg, fv, fwd, cxy,
            theta, hip, contact, loads, params, ax, ay, apsi, fore, ctrl, hip_act, lift_act,
            t_rec, theta_rec, load_rec, foot_rec, cont_rec, af_rec, av_rec, ctrl_rec, scal_rec,
            qpos_rec, qvel_rec, record, hip_body, reach, drop_buf, foot_body, foot_geo, sole_rec):
    """Control period ``k`` of every running simulation, over the batch's bound (nsim, ...)
    arrays (stepping from Python). Returns how many still run."""
    running = 0
    for i in range(status.shape[0]):
        if status[i] == RUNNING and _period_one(
                i, k, status, n_ctrl, ramp, lift_scale, k_done, fall_time,
                trunk, root, twist_adr, touch_adr, fall_h, up_min, dt,
                time[i], xmat[i], xpos[i], com[i], qpos[i], qvel[i], sensordata[i], af[i], av[i], bad[i],
                first_touch, use_first_touch, feet_buf,
                gains, filt, fw, fc, fg, fv, fwd, cxy,
                theta, hip, contact, loads, params, ax, ay, apsi, fore, ctrl[i], hip_act, lift_act,
                t_rec, theta_rec, load_rec, foot_rec, cont_rec, af_rec, av_rec, ctrl_rec, scal_rec,
                qpos_rec, qvel_rec, record, hip_body, reach, drop_buf, foot_body, foot_geo, sole_rec):
            running += 1
    return running


# --- stepping in C: the control period as MuJoCo's control callback ----------------------------
# mjcb_control runs inside every mj_step, after the position and velocity stages and before the
# actuation: at the first substep of each control period it sees exactly what stepping from Python
# reads after ``Batch.step(stage=mjSTAGE_VEL)`` (positions, velocities and their sensors current,
# the touch sensors and actuator forces of the substep before), and the ctrl it writes drives that
# very substep. So one ``Batch.step(nstep=many)`` runs many control periods with no Python between.
# The callback finds its simulation through the last USERDATA_SLOTS numbers of mjData.userdata: a
# marker, the simulation's index and the address of its batch's context (``_context``); any other
# MjData (another model, a rendering, the reference loop) is left alone.

# Byte offsets in MuJoCo 4.0.1's mjData and mjModel, as literals so that numba caches the compiled
# callback with them; mjlayout.check confirms them before the callback is ever installed.
_DATA_OFFSETS = {"time": 160648, "warning": 160264, "qpos": 160688, "qvel": 160696, "act": 160704,
                 "qacc_warmstart": 160728, "ctrl": 160744, "userdata": 160808, "sensordata": 160816,
                 "xpos": 160848, "xmat": 160864, "subtree_com": 160992, "actuator_velocity": 161288,
                 "actuator_force": 161416}
_MODEL_OFFSETS = {"nuserdata": 736}
_D_TIME, _D_WARNING, _D_QPOS, _D_QVEL = (_DATA_OFFSETS[f] for f in ("time", "warning", "qpos", "qvel"))
_D_ACT, _D_WARM, _D_CTRL, _D_USERDATA = (_DATA_OFFSETS[f] for f in ("act", "qacc_warmstart", "ctrl", "userdata"))
_D_SENSOR, _D_XPOS, _D_XMAT, _D_COM = (_DATA_OFFSETS[f] for f in ("sensordata", "xpos", "xmat", "subtree_com"))
_D_AV, _D_AF = _DATA_OFFSETS["actuator_velocity"], _DATA_OFFSETS["actuator_force"]
_M_NUSERDATA = _MODEL_OFFSETS["nuserdata"]
_MARKER = 7.0713e-301  # an unlikely userdata value: "this MjData is a gaitshift batch member"
_N_WARNING = int(mujoco.mjtWarning.mjNWARNING)
_BAD_STATE = BAD_STATE_WARNINGS

# the context: one int64 array per batch, sizes first, then the address of every array the
# period reads or writes (``_context`` builds it, in this order)
(_X_NSIM, _X_NLEG, _X_NU, _X_NQ, _X_NV, _X_NA, _X_NSENS, _X_NBODY, _X_NTRUNK, _X_NPARAM, _X_T, _X_TREC,
 _X_NSUB, _X_ROOT, _X_TWIST, _X_TOUCH, _X_RECORD,
 _A_STEPS, _A_FLOATS, _A_STATUS, _A_NCTRL, _A_RAMP, _A_LIFT, _A_KDONE, _A_FALLT, _A_TRUNK, _A_FIRST,
 _A_USEFIRST, _A_FEET, _A_GAINS, _A_FILT, _A_FW, _A_FC, _A_FG, _A_FV, _A_FWD, _A_CXY, _A_THETA, _A_HIP,
 _A_CONTACT, _A_LOADS, _A_PARAMS, _A_AX, _A_AY, _A_APSI, _A_FORE, _A_HIPACT, _A_LIFTACT, _A_HIPBODY,
 _A_REACH, _A_DROP, _A_FOOTBODY, _A_FOOTGEO, _R_T, _R_THETA, _R_LOAD, _R_FOOT, _R_CONT, _R_AF, _R_AV, _R_CTRL,
 _R_SCAL, _R_QPOS, _R_QVEL, _R_SOLE, _S_TIME, _S_QPOS, _S_QVEL, _S_ACT, _S_CTRL, _S_WARM, _S_SENS, _S_WARN,
 _X_LEN) = range(74)


@intrinsic
def _voidptr(typingctx, address):
    """An integer address as a C void pointer."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.voidptr))
    return types.voidptr(types.int64), codegen


@intrinsic
def _address_of(typingctx, pointer):
    """A C pointer as an integer address."""
    def codegen(context, builder, signature, args):
        return builder.ptrtoint(args[0], context.get_value_type(types.int64))
    return types.int64(types.voidptr), codegen


@njit(cache=True, nogil=True)
def _i8_at(address):
    return carray(_voidptr(address), 1, np.int64)[0]


@njit(cache=True, nogil=True)
def _i4_at(address):
    return carray(_voidptr(address), 1, np.int32)[0]


@njit(cache=True, nogil=True)
def _f8_at(address):
    return carray(_voidptr(address), 1, np.float64)[0]


def _control(m, d):
    """MuJoCo's control callback (compiled to C by ``_callback``): the control period of a batch
    member at the first substep of each period, nothing at the others or on any other MjData.
    Ends a simulation exactly as stepping from Python does, keeping its state at that instant
    (``_S_*``), since the batch steps it to the end of the current chunk."""
    ma, da = _address_of(m), _address_of(d)
    nud = _i8_at(ma + _M_NUSERDATA)
    if nud < USERDATA_SLOTS:
        return
    ud = carray(_voidptr(_i8_at(da + _D_USERDATA)), nud, np.float64)
    if ud[nud - 3] != _MARKER:
        return
    i = np.int64(ud[nud - 2])
    x = carray(_voidptr(np.int64(ud[nud - 1])), _X_LEN, np.int64)
    nsim, n, nu, T, tr = x[_X_NSIM], x[_X_NLEG], x[_X_NU], x[_X_T], x[_X_TREC]
    steps = carray(_voidptr(x[_A_STEPS]), nsim, np.int64)
    s = steps[i]
    steps[i] = s + 1
    status = carray(_voidptr(x[_A_STATUS]), nsim, np.int64)
    if s % x[_X_NSUB] != 0 or status[i] != RUNNING:
        return
    nq, nv, nbody, nsens = x[_X_NQ], x[_X_NV], x[_X_NBODY], x[_X_NSENS]
    time = _f8_at(da + _D_TIME)
    qpos = carray(_voidptr(_i8_at(da + _D_QPOS)), nq, np.float64)
    qvel = carray(_voidptr(_i8_at(da + _D_QVEL)), nv, np.float64)
    ctrl = carray(_voidptr(_i8_at(da + _D_CTRL)), nu, np.float64)
    sensordata = carray(_voidptr(_i8_at(da + _D_SENSOR)), nsens, np.float64)
    bad = 0
    for w in _BAD_STATE:
        bad += _i4_at(da + _D_WARNING + 8 * w + 4)
    fl = carray(_voidptr(x[_A_FLOATS]), 3, np.float64)
    v3 = (nsim, 3)
    vn = (nsim, n)
    _period_one(
        i, s // x[_X_NSUB], status, carray(_voidptr(x[_A_NCTRL]), nsim, np.int64),
        carray(_voidptr(x[_A_RAMP]), (nsim, 2), np.int64), carray(_voidptr(x[_A_LIFT]), nsim, np.float64),
        carray(_voidptr(x[_A_KDONE]), nsim, np.int64), carray(_voidptr(x[_A_FALLT]), nsim, np.float64),
        carray(_voidptr(x[_A_TRUNK]), x[_X_NTRUNK], np.int64), x[_X_ROOT], x[_X_TWIST], x[_X_TOUCH],
        fl[0], fl[1], fl[2], time,
        carray(_voidptr(_i8_at(da + _D_XMAT)), (nbody, 9), np.float64),
        carray(_voidptr(_i8_at(da + _D_XPOS)), (nbody, 3), np.float64),
        carray(_voidptr(_i8_at(da + _D_COM)), (nbody, 3), np.float64), qpos, qvel, sensordata,
        carray(_voidptr(_i8_at(da + _D_AF)), nu, np.float64),
        carray(_voidptr(_i8_at(da + _D_AV)), nu, np.float64), bad,
        carray(_voidptr(x[_A_FIRST]), vn, np.float64), carray(_voidptr(x[_A_USEFIRST]), nsim, np.bool_),
        carray(_voidptr(x[_A_FEET]), vn, np.float64), carray(_voidptr(x[_A_GAINS]), v3, np.float64),
        carray(_voidptr(x[_A_FILT]), v3, np.float64), carray(_voidptr(x[_A_FW]), v3, np.float64),
        carray(_voidptr(x[_A_FC]), v3, np.float64), carray(_voidptr(x[_A_FG]), v3, np.float64),
        carray(_voidptr(x[_A_FV]), v3, np.float64), carray(_voidptr(x[_A_FWD]), nsim, np.float64),
        carray(_voidptr(x[_A_CXY]), (nsim, 2), np.float64), carray(_voidptr(x[_A_THETA]), vn, np.float64),
        carray(_voidptr(x[_A_HIP]), vn, np.float64), carray(_voidptr(x[_A_CONTACT]), vn, np.bool_),
        carray(_voidptr(x[_A_LOADS]), vn, np.float64),
        carray(_voidptr(x[_A_PARAMS]), (nsim, x[_X_NPARAM]), np.float64),
        carray(_voidptr(x[_A_AX]), n, np.float64), carray(_voidptr(x[_A_AY]), n, np.float64),
        carray(_voidptr(x[_A_APSI]), n, np.float64), carray(_voidptr(x[_A_FORE]), n, np.bool_), ctrl,
        carray(_voidptr(x[_A_HIPACT]), n, np.int64), carray(_voidptr(x[_A_LIFTACT]), n, np.int64),
        carray(_voidptr(x[_R_T]), (nsim, T), np.float64),
        carray(_voidptr(x[_R_THETA]), (nsim, T, n), np.float64),
        carray(_voidptr(x[_R_LOAD]), (nsim, T, n), np.float64),
        carray(_voidptr(x[_R_FOOT]), (nsim, T, n), np.float64),
        carray(_voidptr(x[_R_CONT]), (nsim, T, n), np.bool_),
        carray(_voidptr(x[_R_AF]), (nsim, T, nu), np.float64),
        carray(_voidptr(x[_R_AV]), (nsim, T, nu), np.float64),
        carray(_voidptr(x[_R_CTRL]), (nsim, T, nu), np.float64),
        carray(_voidptr(x[_R_SCAL]), (nsim, T, 4), np.float64),
        carray(_voidptr(x[_R_QPOS]), (nsim, tr, nq), np.float64),
        carray(_voidptr(x[_R_QVEL]), (nsim, tr, nv), np.float64), x[_X_RECORD] != 0,
        carray(_voidptr(x[_A_HIPBODY]), n, np.int64), carray(_voidptr(x[_A_REACH]), n, np.float64),
        carray(_voidptr(x[_A_DROP]), vn, np.float64), carray(_voidptr(x[_A_FOOTBODY]), n, np.int64),
        carray(_voidptr(x[_A_FOOTGEO]), (n, FOOT_GEOMETRY_LEN), np.float64),
        carray(_voidptr(x[_R_SOLE]), (nsim, T, n), np.float64))
    if status[i] != RUNNING:  # ended now: keep the state it ended in
        na = x[_X_NA]
        carray(_voidptr(x[_S_TIME]), nsim, np.float64)[i] = time
        carray(_voidptr(x[_S_QPOS]), (nsim, nq), np.float64)[i] = qpos
        carray(_voidptr(x[_S_QVEL]), (nsim, nv), np.float64)[i] = qvel
        carray(_voidptr(x[_S_ACT]), (nsim, na), np.float64)[i] = carray(_voidptr(_i8_at(da + _D_ACT)), na, np.float64)
        carray(_voidptr(x[_S_CTRL]), (nsim, nu), np.float64)[i] = ctrl
        carray(_voidptr(x[_S_WARM]), (nsim, nv), np.float64)[i] = carray(_voidptr(_i8_at(da + _D_WARM)), nv, np.float64)
        carray(_voidptr(x[_S_SENS]), (nsim, nsens), np.float64)[i] = sensordata
        warn = carray(_voidptr(x[_S_WARN]), (nsim, _N_WARNING), np.int64)
        for w in range(_N_WARNING):
            warn[i, w] = _i4_at(da + _D_WARNING + 8 * w + 4)


@functools.lru_cache(maxsize=1)
def _callback() -> Any:
    """The compiled callback (numba's cache keeps it between processes), or the one-line reason it
    cannot run on this MuJoCo; compiled on first use, so importing the engine costs nothing."""
    why = mjlayout.check(_DATA_OFFSETS, _MODEL_OFFSETS)
    if why:
        return why
    return cfunc(types.void(types.voidptr, types.voidptr), cache=True, nogil=True)(_control)


def c_stepping_unavailable() -> str:
    """'' when the control callback can run here, else why not (the engine then steps from Python)."""
    cb = _callback()
    return cb if isinstance(cb, str) else ""


@dataclass
class _Sim:
    """One simulation's constants and its controller (built exactly as the single loop builds it)."""

    config: Any
    n_ctrl: int
    cpg: CPGController
    ramp: tuple[int, int]
    """(the start ramp's periods already run, periods in it): episode.start_ramp_periods."""


def run_batch(configs: Sequence[Any], states: Sequence[Any] | None = None, *, nthread: int = 0,
              on_progress: Callable[[int, int], None] | None = None, stepping: str = "auto") -> list[Any]:
    """Simulate every (config, start state) pair together; one ``EpisodeResult`` each, in order.

    All configs must use the same body and control period; durations, omega, seeds, gains,
    controller settings and model files may differ (the files must be one body with other
    parameters: a fit's candidates). ``states[i]`` None = a fresh start from the home
    keyframe with seeded random phases. ``nthread`` 0 = every CPU. ``stepping``: "c" runs every
    control period in MuJoCo's control callback (no Python between periods), "python" calls the
    compiled period from Python between ``Batch.step`` calls (the same numbers, bit for bit),
    "auto" the environment's ``GAITSHIFT_STEPPING`` if set (how a benchmark times both through
    the CLI's worker processes), else "c" where the callback can run on this MuJoCo.
    """
    from . import episode as ep
    check_compiled_sources()
    if stepping == "auto":
        stepping = os.environ.get("GAITSHIFT_STEPPING", "auto")
    if stepping not in ("auto", "c", "python"):
        raise GaitshiftError(f"stepping {stepping!r} (GAITSHIFT_STEPPING?): use 'auto', 'c' or 'python'")
    if not configs:
        return []
    states = list(states) if states is not None else [None] * len(configs)
    if len(states) != len(configs):
        raise ValueError("one start state per config")
    c0 = configs[0]
    for c in configs[1:]:
        if (c.model, c.control_period, c.record) != (c0.model, c0.control_period, c0.record):
            raise GaitshiftError("a batch shares one body, control period and record setting")
    spec = SPECS[c0.model]
    models = [ep._load(c) for c in configs]  # one object per file contents
    model = models[0]
    dt_phys = float(model.opt.timestep)
    nsub = ep.control_substeps(c0.control_period, dt_phys)
    dt = nsub * dt_phys
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    n, nsim = spec.n_legs, len(configs)
    probe = _probe(model, spec)
    if stepping != "python":
        why = c_stepping_unavailable()
        if not why and any(m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4 for m in models):
            why = "the RK4 integrator runs the control callback four times a step"
        if why and stepping == "c":
            raise GaitshiftError(f"cannot step in C: {why}; use stepping='python'")
        stepping = "python" if why else "c"
    ids = probe.ids

    batch = Batch(model, nsim, nthread=nthread, persistent=True)
    if any(m is not model for m in models):
        _own_models(batch, models, spec, probe)
    fresh = [i for i, s in enumerate(states) if s is None]
    if fresh:  # every body has a 'home' key (models.body.missing_names)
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
            hip0, leveling0 = None, 0.0
        else:
            theta0, hip0, leveling0 = list(s.theta), list(s.hip), s.roll_leveling
        cpg = CPGController(spec, c.controller_params(models[i], probe.lift_act), theta0, probe.weight, hip0,
                            leveling0)
        cpg.bind(ctrl[i], sensordata[i, ids["touch_adr"]:ids["touch_adr"] + n], probe.hip_act, probe.lift_act)
        sims.append(_Sim(c, int(round(c.duration / dt)), cpg, ep.start_ramp_periods(c, s, dt)))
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
        "sole": np.zeros((nsim, T, n)),
    }
    status = np.zeros(nsim, dtype=np.int64)
    n_ctrl = np.array([s.n_ctrl for s in sims], dtype=np.int64)
    ramp = np.array([s.ramp for s in sims], dtype=np.int64).reshape(nsim, 2)
    lift_scale = np.ones(nsim)
    k_done = np.zeros(nsim, dtype=np.int64)
    fall_time = np.full(nsim, np.nan)
    fwd = np.zeros(nsim)
    cxy = np.array(com[:, ids["root"], :2])
    feet_buf = np.zeros((nsim, n))
    trunk = np.asarray(ids["trunk"], dtype=np.int64)
    hip_act, lift_act = sims[0].cpg._k_hip_act, sims[0].cpg._k_lift_act
    fall_h = ep.FALL_HEIGHT_FRACTION * spec.standing_height
    rest = (status, n_ctrl, ramp, lift_scale, k_done, fall_time,
            trunk, ids["root"], ids["twist_adr"], ids["touch_adr"], fall_h, ep.FALL_UPRIGHT_MIN, dt,
            btime, xmat, xpos, com, qpos, qvel, sensordata, af, av)
    rest2 = (first_touch, use_first_touch, feet_buf,
             gains, filt, fw, fc, fg, fv, fwd, cxy,
             theta, hip, contact, loads, params, ax, ay, apsi, fore, ctrl, hip_act, lift_act,
             records["t"], records["theta"], records["load"], records["foot"], records["cont"],
             records["af"], records["av"], records["ctrl"], records["scal"], records["qpos"],
             records["qvel"], rec, np.asarray(probe.hip_bodies, dtype=np.int64),
             np.asarray(probe.leg_reach, dtype=float), np.zeros((nsim, n)),
             np.asarray(probe.foot_bodies, dtype=np.int64), np.asarray(probe.foot_geometry, dtype=float),
             records["sole"])
    if stepping == "c":
        ends = _step_in_c(batch, model, nsub, T, status, n_ctrl, rest, rest2, on_progress)
    else:
        _step_from_python(batch, nsub, T, status, rest, rest2, on_progress)
        ends = None

    out = []
    for i, sim in enumerate(sims):
        cpg = sim.cpg
        cpg._k_theta, cpg._k_hip, cpg._k_contact, cpg._k_loads = theta[i], hip[i], contact[i], loads[i]
        cpg._k_p = params[i]  # (its roll leveling's state)
        cpg.unbind()
        data = batch.get_data(i) if ends is None else ends(i)
        kd = int(k_done[i])
        g_last = records["scal"][i, kd - 1, :3]
        filter_state = (tuple(fg[i]) + tuple(fv[i])) if filt[i].any() else (tuple(float(v) for v in g_last) + (0.0, 0.0, 0.0))
        diverged = status[i] == DIVERGED or int(data.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)].number) > 0
        out.append(ep._result(
            sim.config, spec, probe.weight, dt, data, cpg, filter_state, sim.ramp,
            t_rec=records["t"][i], theta_rec=records["theta"][i], load_rec=records["load"][i],
            foot_rec=records["foot"][i], sole_rec=records["sole"][i], cont_rec=records["cont"][i], af_rec=records["af"][i],
            av_rec=records["av"][i], ctrl_rec=records["ctrl"][i], scal=records["scal"][i, :kd],
            qpos_rec=records["qpos"][i] if rec else None, qvel_rec=records["qvel"][i] if rec else None,
            k_done=kd, fell=status[i] == FELL, fall_time=None if status[i] != FELL else float(fall_time[i]),
            diverged=bool(diverged)))
    return out


def _step_from_python(batch: Batch, nsub: int, T: int, status: np.ndarray, rest: tuple, rest2: tuple,
                      on_progress: Callable[[int, int], None] | None) -> None:
    """One compiled ``_period`` call over every simulation, then ``Batch.step``, per control
    period: the fallback where the control callback cannot run, and the callback's reference."""
    from . import episode as ep
    nsim = status.shape[0]
    bad_state = list(_BAD_STATE)
    bad = np.zeros(nsim, dtype=np.int64)
    period = _compiled(_period, (0,) + rest + (bad,) + rest2)
    vel = mujoco.mjtStage.mjSTAGE_VEL
    for k in range(T):
        bad[:] = batch.warning[:, bad_state, 1].sum(axis=1)
        running = period(k, *rest, bad, *rest2)
        if on_progress is not None and k % ep.PROGRESS_EVERY == 0:
            on_progress(k, T - 1)
        if running == 0:
            break
        if running == nsim:  # the common case; an id list costs ~10 us a call
            batch.step(nstep=nsub, stage=vel)
        else:
            batch.step(ids=np.flatnonzero(status == RUNNING), nstep=nsub, stage=vel)


def _step_in_c(batch: Batch, model: mujoco.MjModel, nsub: int, T: int, status: np.ndarray,
               n_ctrl: np.ndarray, rest: tuple, rest2: tuple,
               on_progress: Callable[[int, int], None] | None) -> Callable[[int], mujoco.MjData]:
    """Every control period in the control callback, the batch stepped in chunks of
    ``PROGRESS_EVERY`` periods (a chunk ends one substep after the next simulation's episode
    ends, where its last period runs; one that falls is stepped to the chunk's end; either way the
    callback keeps the state it ended in). Returns each simulation's end state as an MjData."""
    from . import episode as ep
    nsim = status.shape[0]
    cb = _callback()
    ctx, keep, ends = _context(model, nsub, T, rest, rest2)
    if mujoco.get_mjcb_control() is not cb.ctypes:
        # installed once and left there (it leaves every other MjData alone), so a batch stepping
        # in another thread never sees the callback change under it
        mujoco.set_mjcb_control(cb.ctypes)
    userdata = batch.bind("userdata")
    nud = model.nuserdata
    userdata[:, nud - 3] = _MARKER
    userdata[:, nud - 2] = np.arange(nsim)
    userdata[:, nud - 1] = float(ctx.ctypes.data)
    steps = keep[0]
    need = n_ctrl * nsub + 1  # the last period runs at the first substep after the episode's end
    done = 0
    while True:
        run = np.flatnonzero(status == RUNNING)
        if run.size == 0:
            break
        chunk = min(int(need[run].min()) - done, ep.PROGRESS_EVERY * nsub)
        batch.step(ids=None if run.size == nsim else run, nstep=chunk)
        done += chunk
        if np.any(steps[run] != done):
            raise GaitshiftError("the control callback did not run: another mjcb_control was installed "
                                 "while gaitshift stepped a batch; leave mujoco.set_mjcb_control alone meanwhile")
        if on_progress is not None:
            on_progress(min(done // nsub, T - 1), T - 1)
    userdata[:, nud - 3] = 0.0  # a later call on this batch leaves its simulations alone
    del keep
    return ends


def _context(model: mujoco.MjModel, nsub: int, T: int, rest: tuple, rest2: tuple
             ) -> tuple[np.ndarray, list[np.ndarray], Callable[[int], mujoco.MjData]]:
    """The callback's context (an int64 array, layout ``_X_*`` / ``_A_*``), the arrays it points
    into (kept alive by the caller while the batch steps), and the reader of the end states."""
    (status, n_ctrl, ramp, lift_scale, k_done, fall_time, trunk, root, twist_adr, touch_adr, fall_h,
     up_min, dt, _time, _xmat, _xpos, _com, _qpos, _qvel, _sens, _af, _av) = rest
    (first_touch, use_first_touch, feet_buf, gains, filt, fw, fc, fg, fv, fwd, cxy, theta, hip, contact,
     loads, params, ax, ay, apsi, fore, _ctrl, hip_act, lift_act, t_rec, theta_rec, load_rec, foot_rec,
     cont_rec, af_rec, av_rec, ctrl_rec, scal_rec, qpos_rec, qvel_rec, record, hip_body, reach,
     drop_buf, foot_body, foot_geo, sole_rec) = rest2
    nsim, n = theta.shape
    snap = {"time": np.zeros(nsim), "qpos": np.zeros((nsim, model.nq)), "qvel": np.zeros((nsim, model.nv)),
            "act": np.zeros((nsim, model.na)), "ctrl": np.zeros((nsim, model.nu)),
            "qacc_warmstart": np.zeros((nsim, model.nv)), "sensordata": np.zeros((nsim, model.nsensordata)),
            "warning": np.zeros((nsim, _N_WARNING), dtype=np.int64)}
    steps = np.zeros(nsim, dtype=np.int64)
    floats = np.array([fall_h, up_min, dt], dtype=np.float64)
    arrays = [
        (steps, np.int64), (floats, np.float64), (status, np.int64), (n_ctrl, np.int64), (ramp, np.int64),
        (lift_scale, np.float64), (k_done, np.int64), (fall_time, np.float64), (trunk, np.int64),
        (first_touch, np.float64), (use_first_touch, np.bool_), (feet_buf, np.float64),
        (gains, np.float64), (filt, np.float64), (fw, np.float64), (fc, np.float64), (fg, np.float64),
        (fv, np.float64), (fwd, np.float64), (cxy, np.float64), (theta, np.float64), (hip, np.float64),
        (contact, np.bool_), (loads, np.float64), (params, np.float64), (ax, np.float64),
        (ay, np.float64), (apsi, np.float64), (fore, np.bool_), (hip_act, np.int64),
        (lift_act, np.int64), (hip_body, np.int64), (reach, np.float64), (drop_buf, np.float64),
        (foot_body, np.int64), (foot_geo, np.float64),
        (t_rec, np.float64), (theta_rec, np.float64), (load_rec, np.float64), (foot_rec, np.float64),
        (cont_rec, np.bool_), (af_rec, np.float64), (av_rec, np.float64), (ctrl_rec, np.float64),
        (scal_rec, np.float64), (qpos_rec, np.float64), (qvel_rec, np.float64), (sole_rec, np.float64),
        (snap["time"], np.float64), (snap["qpos"], np.float64), (snap["qvel"], np.float64),
        (snap["act"], np.float64), (snap["ctrl"], np.float64), (snap["qacc_warmstart"], np.float64),
        (snap["sensordata"], np.float64), (snap["warning"], np.int64)]
    ctx = np.zeros(_X_LEN, dtype=np.int64)
    ctx[:_A_STEPS] = (nsim, n, model.nu, model.nq, model.nv, model.na, model.nsensordata, model.nbody,
                      trunk.shape[0], params.shape[1], T, qpos_rec.shape[1], nsub, root, twist_adr,
                      touch_adr, int(bool(record)))
    for slot, (a, dtype) in enumerate(arrays, start=_A_STEPS):
        # the callback reads raw memory: each array must be exactly what its slot says
        if a.dtype != dtype or not a.flags.c_contiguous:
            raise AssertionError(f"context slot {slot}: {a.dtype}, contiguous {a.flags.c_contiguous}")
        ctx[slot] = a.ctypes.data
    if float(ctx.ctypes.data) != ctx.ctypes.data:  # it travels as a float64 in userdata
        raise GaitshiftError("the context's address does not fit a float64; step from Python (stepping='python')")

    def end_state(i: int) -> mujoco.MjData:
        data = mujoco.MjData(model)
        data.time = snap["time"][i]
        for f in ("qpos", "qvel", "act", "ctrl", "qacc_warmstart", "sensordata"):
            getattr(data, f)[:] = snap[f][i]
        for w in range(_N_WARNING):
            data.warning[w].number = int(snap["warning"][i, w])
        return data

    return ctx, [steps, floats] + [a for a, _ in arrays] + [ctx], end_state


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


def _own_models(batch: Batch, models: list[mujoco.MjModel], spec: Any, probe: "_Probe") -> None:
    """Each simulation on its own model (``Batch.set_models``): the candidates of a fit, one body
    whose stiffnesses, dampings or gains differ. What the period shares between simulations (the
    control step, the body's weight, actuators, hips and leg reach) must then agree."""
    for m in {id(m): m for m in models}.values():
        if m.opt.timestep != models[0].opt.timestep or _probe(m, spec) != probe:
            raise GaitshiftError("a batch's model files must be one body with other parameters: the same "
                                 "timestep, masses, actuators and legs (run the others in a batch of their own)")
    try:
        batch.set_models(models)
    except ValueError as exc:
        raise GaitshiftError(f"a batch's model files must give MuJoCo one data layout ({exc})") from None


@dataclass(frozen=True)
class _Probe:
    """What the batch needs of a body, read once per compiled model (``Body`` checks the names)."""

    weight: float
    hip_act: list[int]
    lift_act: list[int]
    hip_bodies: list[int]
    leg_reach: list[float]
    foot_bodies: list[int]
    foot_geometry: list[tuple[float, ...]]
    ids: dict[str, Any]


_PROBES: dict[int, tuple[mujoco.MjModel, _Probe]] = {}


def batch_key(model: mujoco.MjModel, spec: Any) -> str:
    """Models with equal keys can step in one batch, each simulation on its own (``_own_models``):
    the same timestep and the same constants the compiled period shares (weight, actuators, hips,
    leg reach, feet)."""
    return repr((float(model.opt.timestep), _probe(model, spec)))


def _probe(model: mujoco.MjModel, spec: Any) -> _Probe:
    """The body's constants, remembered per model object (episode._load shares one per file
    contents; reading them cost ~1.5 ms of every sweep point)."""
    hit = _PROBES.get(id(model))
    if hit is not None and hit[0] is model:
        return hit[1]
    body = Body(model, mujoco.MjData(model), spec, DEFAULT_GAINS[spec.kind])
    probe = _Probe(body.weight, list(body.hip_act), list(body.lift_act), list(body.hip_bodies),
                   list(body.leg_reach), list(body.foot_bodies), list(body.foot_geometry),
                   _layout(model, spec))
    if len(_PROBES) >= 160:  # a fit round holds up to 64 candidates
        _PROBES.clear()
    _PROBES[id(model)] = (model, probe)
    return probe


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
    """Per-simulation trunk-filter shares (episode.filter_shares), (rad/s)^2 and 1/s coefficients, and start states (a
    fresh start: the measured state, at rest; a continuation: the state it ended with)."""
    from . import episode as ep
    nsim = len(configs)
    filt = np.array([ep.filter_shares(c) for c in configs], dtype=np.float64).reshape(nsim, 3)
    fw, fc = np.zeros((nsim, 3)), np.zeros((nsim, 3))
    fg, fv = np.zeros((nsim, 3)), np.zeros((nsim, 3))
    for i, (c, s) in enumerate(zip(configs, states)):
        fw[i], fc[i] = ep.filter_coefficients(c)
        g0 = _trunk_state(xmat[i], qpos[i], ids, gains[i]) if s is None else tuple(s.trunk_filter)
        fg[i] = g0[:3]
        fv[i] = g0[3:] if len(g0) > 3 else (0.0, 0.0, 0.0)
    return filt, fw, fc, fg, fv
