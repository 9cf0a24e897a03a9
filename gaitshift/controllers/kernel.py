"""Compiled (numba) twin of CPGController.update: the per-control-period hot path.

Same arithmetic as the plain-Python reference (cpg.CPGController.update_reference), in the same
order, so the two agree to rounding (tests/test_embodied.py checks it). Compiled because the
Python version cost ~12 us per control period, a quarter of the physics time at 5 substeps.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from gaitshift.reduced.oscillator import leg_load, phase_rate

# layout of the constant parameter vector passed to the kernel
P_OMEGA, P_SIGMA, P_BASE, P_TEGOTAE, P_TEGOTAE_K, P_THRESH_MIN, P_CONTACT_MEAN, P_RATE, \
    P_SWING_RATE, P_LO, P_HI, P_AMP, P_GATED, P_PUSH, P_LIFT, P_STANCE_PUSH, P_SWING_CLEAR, P_FEEDFORWARD, \
    P_PITCH_REFLEX, P_TROT_STRIDE, P_BOUND_SWING, P_FF_BASE, P_LEVELING, P_LEVELING_TAU, \
    P_LEVELING_STATE, P_SWING_HOLD = range(26)
# P_TROT_STRIDE holds trot_stride x its share at this omega (cpg.trot_stride_factor); P_BOUND_SWING the
# bound's swing feed-forward gain x its share at this omega (cpg.bound_swing_factor); P_FF_BASE the
# feed-forward rows' multiplier outside a bound's swinging legs (ControllerParams.feedforward_base);
# P_LEVELING the roll leveling's gain x its share at this omega (m per unit of g_x; c_trot applied each
# step), P_LEVELING_TAU its low-pass's time constant (s; forward-Euler steps dt / tau) and
# P_LEVELING_STATE that low-pass's output, the mean g_x: the one state kept in this vector (per
# simulation; a continuation carries it in episode.EpisodeState.roll_leveling); P_SWING_HOLD the share
# of a swinging leg's lift withheld while its foot is still loaded, x its share at this omega
# (cpg.swing_hold_factor)
# the lift feed-forward (controllers.cpg.ControllerParams.lift_coupling): up to FF_TENDONS tendons,
# each a row of FF_LEGS coefficients c then a row of FF_LEGS weights b; 0 where unused
FF_TENDONS, FF_LEGS = 4, 4
P_FF_ROWS = P_SWING_HOLD + 1
N_PARAMS = P_FF_ROWS + 2 * FF_TENDONS * FF_LEGS
# P_GATED holds the hip mode's code: HIP_PHASE, HIP_GATED or HIP_HOP_GATED (cpg.HIP_MODES)
HIP_PHASE, HIP_GATED, HIP_HOP_GATED = 0.0, 1.0, 2.0


@njit(cache=True, nogil=True)
def trunk_read(share: float, measured: float, filtered: float) -> float:
    """A trunk channel as the CPG reads it: the software filter's output (share 1), the body's own
    reading (0), or the share's blend of the two (``EpisodeConfig.pitch_filter_share``). Called by
    the compiled engine and by its Python reference alike."""
    if share == 1.0:
        return filtered
    if share == 0.0:
        return measured
    return (1.0 - share) * measured + share * filtered


@njit(cache=True, nogil=True)
def trot_coordination(t_lf: float, t_rf: float, t_lh: float, t_rh: float) -> float:
    """1 where the phases are a trot's (each diagonal in phase, the fore pair in antiphase), 0 in
    a bound, a pronk or a pace, 1/4 in a quarter-offset walk: (1 + cos(LF - RH)) (1 + cos(RF - LH))
    (1 - cos(LF - RF)) / 8, read from the CPG's own phases each control period."""
    return (1.0 + math.cos(t_lf - t_rh)) * (1.0 + math.cos(t_rf - t_lh)) * (1.0 - math.cos(t_lf - t_rf)) / 8.0


@njit(cache=True, nogil=True)
def bound_coordination(t_lf: float, t_rf: float, t_lh: float, t_rh: float) -> float:
    """1 where the phases are a bound's (each pair in phase, the fore pair in antiphase with the
    hind pair), 0 in a trot, a pace or a pronk: (1 + cos(LF - RF)) (1 + cos(LH - RH)) (1 - cos(LF -
    LH)) / 8, read from the CPG's own phases each control period."""
    return (1.0 + math.cos(t_lf - t_rf)) * (1.0 + math.cos(t_lh - t_rh)) * (1.0 - math.cos(t_lf - t_lh)) / 8.0


@njit(cache=True, nogil=True)
def control_step(theta: np.ndarray, hip: np.ndarray, contact: np.ndarray, loads: np.ndarray,
                 p: np.ndarray, ax: np.ndarray, ay: np.ndarray, apsi: np.ndarray,
                 fore: np.ndarray, feet: np.ndarray, g_x: float, g_y: float, psi: float,
                 dt: float, lift_scale: float, ctrl: np.ndarray, hip_act: np.ndarray,
                 lift_act: np.ndarray, drop: np.ndarray) -> None:
    n = theta.shape[0]
    # model loads N_i
    if p[P_TEGOTAE] > 0.5:
        for i in range(n):
            loads[i] = p[P_TEGOTAE_K] * feet[i]
    else:
        for i in range(n):
            loads[i] = leg_load(p[P_BASE], ax[i], g_x, ay[i], g_y, apsi[i], psi)
    # one RK4 step per phase, loads held
    om, sg = p[P_OMEGA], p[P_SIGMA]
    h = 0.5 * dt
    for i in range(n):
        b = sg * loads[i]
        x = theta[i]
        k1 = phase_rate(om, b, math.cos(x))
        k2 = phase_rate(om, b, math.cos(x + h * k1))
        k3 = phase_rate(om, b, math.cos(x + h * k2))
        k4 = phase_rate(om, b, math.cos(x + dt * k3))
        theta[i] = x + dt * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0
    # joint targets
    total = 0.0
    for i in range(n):
        total += feet[i]
    thresh = max(p[P_THRESH_MIN], p[P_CONTACT_MEAN] * total / n)
    # c_trot(theta), read once for the two reflexes that act in a trot's phases (n == 4 is a guard:
    # the controller refuses both for other bodies)
    c_trot = 0.0
    if n == 4 and (p[P_TROT_STRIDE] > 0.0 or p[P_LEVELING] != 0.0):
        c_trot = trot_coordination(theta[0], theta[1], theta[2], theta[3])
    # the trot's stride: the hip sweep (rates, limits, the phase mode's amplitude) lengthened by
    # 1 + P_TROT_STRIDE c_trot; x 1.0 leaves every number bit-identical where it is off
    f_amp = 1.0
    if p[P_TROT_STRIDE] > 0.0 and n == 4:
        f_amp = 1.0 + p[P_TROT_STRIDE] * c_trot
    back = p[P_RATE] * dt * f_amp
    fwd = p[P_SWING_RATE] * p[P_RATE] * dt * f_amp
    lo_lim, hi_lim, amp = p[P_LO] * f_amp, p[P_HI] * f_amp, p[P_AMP] * f_amp
    lift = lift_scale * p[P_LIFT]
    mode = p[P_GATED]
    # roll leveling: while the phases are a trot's, every lift target moves by P_LEVELING x the mean
    # g_x x c_trot x a_x, so the legs on the side the trunk sags toward extend and the others shorten
    # (0 leaves every number as it was)
    lev = 0.0
    if p[P_LEVELING] != 0.0 and n == 4:
        p[P_LEVELING_STATE] += dt / p[P_LEVELING_TAU] * (g_x - p[P_LEVELING_STATE])
        lev = p[P_LEVELING] * p[P_LEVELING_STATE] * c_trot
    n_loaded = 0
    for i in range(n):
        if feet[i] > thresh:
            n_loaded += 1
    for i in range(n):
        th = theta[i]
        s = math.sin(th)
        c = feet[i] > thresh
        contact[i] = c
        if mode < 0.5:
            hh = -amp * math.cos(th)
        elif mode > 1.5:
            # hop_gated: back while loaded, forward while only this foot is unloaded, hold in flight
            hh = hip[i]
            if c:
                hh = hh - back
                if hh < lo_lim:
                    hh = lo_lim
            elif n_loaded > 0:
                hh = hh + fwd
                if hh > hi_lim:
                    hh = hi_lim
        elif c:
            hh = hip[i]
            if s < 0.0:
                hh = hh - back
                if hh < lo_lim:
                    hh = lo_lim
        else:
            hh = hip[i] + fwd
            if hh > hi_lim:
                hh = hi_lim
        hip[i] = hh
        ctrl[hip_act[i]] = hh - p[P_PUSH] if (c and fore[i]) else hh
        if c and p[P_PITCH_REFLEX] != 0.0:
            # the pitch reflex: a loaded leg's hip leans against the trunk's pitch (g_y = K pitch)
            ctrl[hip_act[i]] += p[P_PITCH_REFLEX] * g_y
        # lift: H sin theta in swing, plus swing_clear times how far the hip has dropped below its
        # reach (drop, m); in stance the leg extends by stance_push H |sin theta|
        if s > 0.0:
            q = lift * s
            if p[P_SWING_CLEAR] > 0.0:
                q += p[P_SWING_CLEAR] * max(0.0, drop[i])
            if c and p[P_SWING_HOLD] != 0.0:
                # the loaded swing hold: a foot still loaded cannot lift, and shortening its leg
                # would only sink the trunk onto it (docs/embodied.md 12.27)
                q *= 1.0 - p[P_SWING_HOLD]
            ctrl[lift_act[i]] = q
        elif p[P_STANCE_PUSH] > 0.0:  # (0.0 with no push, not -0.0: the records stay bit-identical)
            ctrl[lift_act[i]] = lift * p[P_STANCE_PUSH] * s
        else:
            ctrl[lift_act[i]] = 0.0
        if lev != 0.0:
            ctrl[lift_act[i]] += lev * ax[i]
    if p[P_FEEDFORWARD] > 0.5:
        # cancel each suspension tendon's spring on the commanded lifts: target_i += b_i (c . target)
        u0 = u1 = u2 = u3 = 0.0
        for j in range(n):
            q = ctrl[lift_act[j]]
            u0 += p[P_FF_ROWS + j] * q
            u1 += p[P_FF_ROWS + 2 * FF_LEGS + j] * q
            u2 += p[P_FF_ROWS + 4 * FF_LEGS + j] * q
            u3 += p[P_FF_ROWS + 6 * FF_LEGS + j] * q
        # in a bound's phases a swinging leg's rows are multiplied by P_FF_BASE + P_BOUND_SWING c_bound,
        # the others by P_FF_BASE: the pitch tendon presses a slow bound's swinging pair down
        # (docs/embodied.md 12.13, 12.20); P_FF_BASE 1 and no bound leave the old arithmetic
        cb = 0.0
        if p[P_BOUND_SWING] != 0.0 and n == 4:
            cb = p[P_BOUND_SWING] * bound_coordination(theta[0], theta[1], theta[2], theta[3])
        for i in range(n):
            m = p[P_FF_BASE] + cb if (cb != 0.0 and math.sin(theta[i]) > 0.0) else p[P_FF_BASE]
            if m == 0.0:
                continue
            add = (p[P_FF_ROWS + FF_LEGS + i] * u0 + p[P_FF_ROWS + 3 * FF_LEGS + i] * u1
                   + p[P_FF_ROWS + 5 * FF_LEGS + i] * u2 + p[P_FF_ROWS + 7 * FF_LEGS + i] * u3)
            if m != 1.0:
                add *= m
            ctrl[lift_act[i]] += add
