"""CPG controller: integrates Eq. (1) (quadruped) or (3)-(4) (biped) with a measured trunk state.

Time mapping. The reduced model runs in model time tau; the body in seconds t = tau / sigma. With
omega = sigma * omega_m (rad/s),

    d theta_i / dt = omega - sigma * N_i * cos(theta_i),
    N_i = m / n + A_ix g_x + A_iy g_y + A_ipsi psi          ("trunk" feedback, Eq. (1) / (3)-(4))
    N_i = m * F_i / (M g)                                   ("tegotae" feedback: measured foot load)

so at sigma = 1 it is the reduced equation itself, term for term. Between control updates the
inputs are held (zero-order hold) and each phase is advanced by one RK4 step in plain floats.

Joint targets (embodied-notes sections 3-4):
- lift: H * sin theta in swing (sin theta > 0): the CPG decides lift-off; plus swing_clear times
  the hip's drop below its reach (the trunk corner sags while its foot is up, which landed the
  foot early; scaled by min(1, omega / swing_clear_omega_ref) where that reference is set); in
  stance stance_push * H * sin theta (the leg extends; 0 = it holds its length); then the lift
  feed-forward (lift_coupling) cancels a share of the suspension tendons' force on the targets,
  raised on a bound's swinging legs where the CPG's phases are a bound's (bound_swing_gain:
  ``kernel.bound_coordination``, scheduled by ``bound_swing_factor``).
- hip: contact-gated. A foot is "in contact" when its load exceeds
  max(contact_min * standing load, contact_mean * mean load). With r = 2 A omega / pi: in contact
  during the stance half (sin theta < 0) the hip target moves backward at r (down to -back_limit A);
  in contact during the lift half it holds; in the air it swings forward at swing_rate r (up to
  +fwd_limit A). Fore legs in contact get an extra backward offset fore_push. A is hip_amplitude
  scaled by min(1, amp_omega_ref / omega) so fast gaits do not buck. Other hip modes: HIP_MODES.
  The pitch reflex (pitch_reflex, off unless set) adds pitch_reflex * g_y to each loaded leg's hip
  target, so the stance legs lean against the trunk's pitch. The trot's stride (trot_stride, a
  quadruped only) lengthens the hip sweep (its rates, its limits and the phase mode's amplitude) by
  1 + trot_stride s c_trot(theta): c_trot (``kernel.trot_coordination``) is 1 where the CPG's phases
  are a trot's and 0 in a bound, a pronk or a pace, and s (``trot_stride_factor``) rises with the
  stride frequency, so the trot's stride lengthens with speed, as an animal's does, while the other
  gaits keep theirs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gaitshift.controllers import kernel as _k
from gaitshift.errors import GaitshiftError
from gaitshift.models.names import BodySpec

FEEDBACK_MODES = ("trunk", "tegotae")
HIP_MODES = ("gated", "phase", "hop_gated")
"""'gated': the contact-gated hip above; 'phase': hip target -A cos(theta) (foot forward at the end
of swing, backward at the end of stance), used where the gated hip's drift to -back_limit A would
tip a two-legged body over (it cannot lean on a second pair of legs); 'hop_gated' (the biped,
embodied-notes section 7): the hip target moves backward at r while its foot is loaded (down to
-hop_back_limit A), forward at hop_swing_rate r while its foot is unloaded and another foot is loaded
(up to +hop_fwd_limit A), and holds while no foot is loaded. A phase sweep or the quadruped's gated
hip moves the feet forward while they are loaded in a hop and back in flight, and a fore-aft foot
reset in flight pitches a body without a hip-pitch joint (docs/embodied.md, biped section)."""
_HIP_CODE = {"phase": _k.HIP_PHASE, "gated": _k.HIP_GATED, "hop_gated": _k.HIP_HOP_GATED}


def lift_factor(lift_omega_ref: float, omega: float) -> float:
    """min(1, lift_omega_ref / omega): the foot lift shrinks at high phase speeds, as the hip sweep
    does (a 4 cm biped lift landed each foot twice a stride at omega_m 3.8; 3 cm lands it once).
    1 where the reference is 0 (off). The read-out gains scale as 1 / lift (sin theta = 1 means a
    lift of H), so ``EpisodeConfig.gains`` divides them by the same factor."""
    if lift_omega_ref <= 0.0 or omega <= lift_omega_ref:
        return 1.0
    return lift_omega_ref / omega


def swing_clear_factor(swing_clear_omega_ref: float, omega: float) -> float:
    """min(1, omega / swing_clear_omega_ref): the swing-clearance term shrinks in slow strides, where
    a foot that lands on its sagging corner catches the trunk instead of landing early in a fast
    swing (``EpisodeConfig.swing_clear_omega_ref``). 1 where the reference is 0 (off)."""
    if swing_clear_omega_ref <= 0.0 or omega >= swing_clear_omega_ref:
        return 1.0
    return omega / swing_clear_omega_ref


def ramp(x: float, zero_at: float, one_at: float) -> float:
    """0 at and beyond ``zero_at``, 1 at and beyond ``one_at``, linear between (either may be the
    larger): the schedules of the scheduled reflexes (trot's stride, bound's swing feed-forward, roll
    leveling, loaded swing hold)."""
    if zero_at <= one_at:
        if x <= zero_at:
            return 0.0
        if x >= one_at:
            return 1.0
    else:
        if x >= zero_at:
            return 0.0
        if x <= one_at:
            return 1.0
    return (x - zero_at) / (one_at - zero_at)


def trot_stride_factor(trot_stride_from: float, trot_stride_to: float, omega: float) -> float:
    """The trot's stride lengthening as a share of its full value at phase speed omega (rad/s): 0 up
    to ``trot_stride_from``, rising linearly to 1 at ``trot_stride_to`` and 1 above, so the stride
    lengthens from the trot's slow end to its fast end (``EpisodeConfig.trot_stride``)."""
    return ramp(omega, trot_stride_from, trot_stride_to)


def swing_hold_factor(swing_hold_from: float, swing_hold_to: float, omega: float) -> float:
    """The loaded swing hold as a share of its full value at phase speed omega (rad/s): 1 up to
    ``swing_hold_from``, falling linearly to 0 at ``swing_hold_to`` and 0 above, so it acts in the
    slow strides only (``EpisodeConfig.swing_hold``)."""
    return ramp(omega, swing_hold_to, swing_hold_from)


def bound_swing_factor(bound_swing_from: float, bound_swing_to: float, omega: float) -> float:
    """The bound's swing feed-forward as a share of its full value at phase speed omega (rad/s): 1
    up to ``bound_swing_from``, falling linearly to 0 at ``bound_swing_to`` and 0 above, so it frees
    the slow bound's swinging feet and leaves the fast bound, whose loss of stability makes the
    pronk, as it was (``EpisodeConfig.bound_swing_feedforward``)."""
    return ramp(omega, bound_swing_to, bound_swing_from)


@dataclass(frozen=True, kw_only=True)
class ControllerParams:
    """Controller constants (SI units unless stated). The settings a user can change come from
    the episode's config (experiments/episode.py ``EpisodeConfig.controller_params``), which holds
    their per-body defaults: here they have none, so no second default can compete. The hip
    limits and rates below are the controller's own constants, the same for every body."""

    omega_m: float
    """Intrinsic phase speed in reduced units; the body runs at omega = sigma * omega_m rad/s."""
    sigma: float
    """Time scale (rad/s per reduced unit, i.e. 1/s): sets the CPG's load stiffness sigma*N."""
    m: float
    """The reduced model's mass parameter m (dimensionless; each leg carries m/n standing)."""
    feedback: str
    """FEEDBACK_MODES: N_i from the trunk state or from the foot loads."""
    hip_amplitude: float
    """A (rad): hip sweep scale."""
    amp_omega_ref: float
    """rad/s above which A shrinks as amp_omega_ref / omega."""
    lift_omega_ref: float
    """rad/s above which H shrinks as lift_omega_ref / omega (0: never; see ``lift_factor``)."""
    lift_height: float
    """H (m): foot lift at sin theta = 1."""
    fore_push: float
    """rad, extra backward hip offset on fore legs in contact."""
    hip_mode: str
    """HIP_MODES."""
    stance_push: float
    """Leg extension in stance, as a fraction of H: the lift target is stance_push H sin theta
    (< 0, the leg extends) while sin theta < 0; 0: the stance leg holds its length."""
    swing_clear: float
    """Swing-foot clearance term: in swing the lift target adds swing_clear times how far the hip
    has dropped below its reach (the leg's length to the sole), so a foot does not land early
    because the trunk corner above it sags; 0: off."""
    swing_clear_omega_ref: float
    """rad/s below which swing_clear shrinks as omega / swing_clear_omega_ref (0: never; see
    ``swing_clear_factor``)."""
    trot_stride: float
    """The hip sweep is lengthened by 1 + trot_stride x trot_stride_factor x c_trot(theta) (a
    quadruped only); 0: off."""
    trot_stride_from: float
    trot_stride_to: float
    """rad/s: the lengthening's share rises from 0 at the first to 1 at the second
    (``trot_stride_factor``)."""
    pitch_reflex: float
    """Hip target added per unit of g_y on each loaded leg (rad): -R / K_pitch for a reflex of R rad
    of hip per rad of trunk pitch (``EpisodeConfig.pitch_reflex``), so a nose-down trunk moves the
    loaded feet back. 0: off."""
    bound_swing_gain: float
    """In a bound's phases each swinging leg's feed-forward rows (``lift_coupling``) are multiplied by
    feedforward_base + bound_swing_gain x bound_swing_factor x c_bound(theta), c_bound = (1 + cos(LF -
    RF)) (1 + cos(LH - RH)) (1 - cos(LF - LH)) / 8 (1 in a bound's phases, 0 in a trot's, a pace's or
    a pronk's), so a swinging leg of a bound cancels bound_swing_feedforward of the tendons' force on
    it (``EpisodeConfig.controller_params`` derives the gain). 0: off."""
    bound_swing_from: float
    bound_swing_to: float
    """rad/s: the bound's swing feed-forward is whole up to the first and 0 from the second
    (``bound_swing_factor``)."""
    roll_leveling: float
    """Roll leveling (m of lift per unit of g_x): every lift target moves by roll_leveling x s x
    g_mean x c_trot(theta) x a_x,i, g_mean the CPG's g_x low-passed with roll_leveling_tau, s the
    share ``ramp`` gives between roll_leveling_from and roll_leveling_to and c_trot the trot's
    coordination (``kernel.trot_coordination``), so while the phases are a trot's the legs on the
    side the trunk sags toward extend (a quadruped only); 0: off."""
    roll_leveling_tau: float
    """s: the time constant of the roll leveling's low-pass (forward-Euler steps of dt / tau)."""
    roll_leveling_from: float
    roll_leveling_to: float
    """rad/s: the roll leveling's share rises from 0 at the first to 1 at the second."""
    swing_hold: float
    """The loaded swing hold: the share (0-1) of a swinging leg's lift target withheld while its foot
    is still loaded (the gated hip's contact test), x its share at this omega (``swing_hold_factor``);
    0: off."""
    swing_hold_from: float
    swing_hold_to: float
    """rad/s: the loaded swing hold is whole up to the first and 0 from the second."""
    lift_coupling: tuple[tuple[tuple[float, ...], tuple[float, ...]], ...] = ()
    """The lift feed-forward: per suspension tendon (c, b), already scaled by the episode's
    ``lift_feedforward``; each lift target gets b_i (c . targets) added (``models.body.
    suspension_rows``). () = none. Derived from the body, not a user setting."""
    feedforward_base: float = 1.0
    """lift_coupling's multiplier outside a bound's swinging legs: 1 (rows scaled by lift_feedforward),
    or 0 where lift_feedforward is 0 and the rows carry the bound's swing feed-forward alone.
    Derived, not a user setting."""
    back_limit: float = 1.5
    fwd_limit: float = 0.5
    swing_rate: float = 3.0
    contact_min: float = 0.5
    contact_mean: float = 0.9
    hop_back_limit: float = 1.0
    """'hop_gated' only: the hip target's backward limit, in units of A."""
    hop_fwd_limit: float = 1.0
    """'hop_gated' only: the hip target's forward limit, in units of A."""
    hop_swing_rate: float = 2.0
    """'hop_gated' only: the forward rate of an unloaded foot's hip target, in units of r (used
    instead of swing_rate; 3 let 5 of 180 fresh biped starts fall at H 5 cm, docs/embodied.md)."""

    @property
    def omega(self) -> float:
        return self.sigma * self.omega_m


def coupled_targets(targets: list[float], coupling, scale: list[float] | None = None) -> list[float]:
    """Lift targets with the feed-forward of ``ControllerParams.lift_coupling`` added:
    target_i + scale_i x sum over tendons of b_i (c . targets) (the compiled kernel's arithmetic;
    ``scale`` None: 1 for every leg)."""
    u = [sum(ci * q for ci, q in zip(c, targets)) for c, _ in coupling]
    add = [sum(b[i] * ut for (_, b), ut in zip(coupling, u)) for i in range(len(targets))]
    if scale is not None:
        add = [a * f for a, f in zip(add, scale)]
    return [q + a for q, a in zip(targets, add)]


class CPGController:
    """Phase oscillators plus the phase-to-joint map. Holds only plain floats and lists."""

    def __init__(self, spec: BodySpec, params: ControllerParams, theta0: list[float],
                 weight: float, hip0: list[float] | None = None, leveling0: float = 0.0) -> None:
        if params.feedback not in FEEDBACK_MODES:
            raise GaitshiftError(f"unknown feedback mode {params.feedback!r}; "
                                 f"valid: {', '.join(FEEDBACK_MODES)}")
        if params.hip_mode not in HIP_MODES:
            raise GaitshiftError(f"unknown hip mode {params.hip_mode!r}; valid: {', '.join(HIP_MODES)}")
        n = spec.n_legs
        if len(theta0) != n:
            raise GaitshiftError(f"{spec.kind} needs {n} initial phases, got {len(theta0)}")
        self.spec, self.p = spec, params
        self.n = n
        self.theta = [float(v) for v in theta0]
        self.hip = [0.0] * n if hip0 is None else [float(v) for v in hip0]
        self.loads = [params.m / n] * n
        """Model loads N_i used in the last update (dimensionless)."""
        self.contact = [True] * n
        self.leveling = float(leveling0)
        """The roll leveling's low-passed g_x (its state; 0 on a fresh start)."""
        self.lift_scale = 1.0
        """Multiplies the lift target; the episode ramps it 0 -> 1 over a fresh start."""
        self._ax, self._ay, self._apsi = spec.a_x, spec.a_y, spec.a_psi
        self._fore = spec.fore_legs
        self._weight = weight
        self._stand_load = weight / n
        om = params.omega
        self._amp = params.hip_amplitude * (min(1.0, params.amp_omega_ref / om) if om > 0 else 1.0)
        self._rate = 2.0 * self._amp * om / math.pi
        # constants of the hot path, looked up once
        self._om, self._sg = om, params.sigma
        self._tegotae = params.feedback == "tegotae"
        self._tegotae_k = params.m / weight
        self._base = params.m / n
        self._thresh_min = params.contact_min * self._stand_load
        self._contact_mean = params.contact_mean
        self._hop = params.hip_mode == "hop_gated"
        if self._hop:
            self._lo, self._hi = -params.hop_back_limit * self._amp, params.hop_fwd_limit * self._amp
        else:
            self._lo, self._hi = -params.back_limit * self._amp, params.fwd_limit * self._amp
        self._swing_rate = params.hop_swing_rate if self._hop else params.swing_rate
        self._gated = params.hip_mode == "gated"
        self._mode_code = _HIP_CODE[params.hip_mode]
        self._push = params.fore_push
        self._pitch_reflex = params.pitch_reflex
        if params.trot_stride > 0.0 and n != 4:
            raise GaitshiftError(f"trot_stride {params.trot_stride:g} reads a trot from four legs' phases and a "
                                 f"{spec.kind} has {n}: set trot_stride=0")
        self._trot_stride = params.trot_stride * trot_stride_factor(params.trot_stride_from,
                                                                    params.trot_stride_to, om)
        if params.bound_swing_gain != 0.0 and n != 4:
            raise GaitshiftError(f"the bound's swing feed-forward reads a bound from four legs' phases and a "
                                 f"{spec.kind} has {n}: set bound_swing_feedforward=0")
        self._bound_swing = params.bound_swing_gain * bound_swing_factor(params.bound_swing_from,
                                                                         params.bound_swing_to, om)
        self._lift = params.lift_height * lift_factor(params.lift_omega_ref, om)
        self._stance_push = params.stance_push
        self._swing_clear = params.swing_clear * swing_clear_factor(params.swing_clear_omega_ref, om)
        if len(params.lift_coupling) > _k.FF_TENDONS or any(len(c) != n or len(b) != n for c, b in params.lift_coupling):
            raise GaitshiftError(f"lift_coupling needs at most {_k.FF_TENDONS} (c, b) rows of {n} legs")
        self._coupling = params.lift_coupling
        self._ff_base = params.feedforward_base
        if params.roll_leveling > 0.0 and n != 4:
            raise GaitshiftError(f"roll_leveling {params.roll_leveling:g} levels a trot read from four legs' phases "
                                 f"and a {spec.kind} has {n}: set roll_leveling=0")
        self._leveling = params.roll_leveling * ramp(om, params.roll_leveling_from, params.roll_leveling_to)
        if self._leveling != 0.0 and not params.roll_leveling_tau > 0.0:
            raise GaitshiftError(f"roll_leveling_tau {params.roll_leveling_tau:g} s: the roll leveling's low-pass "
                                 "needs a time constant > 0")
        self._leveling_tau = params.roll_leveling_tau
        self._swing_hold = params.swing_hold * swing_hold_factor(params.swing_hold_from, params.swing_hold_to, om)

    def model_loads(self, g_x: float, g_y: float, psi: float, foot_loads: list[float]) -> list[float]:
        """N_i from the trunk state (Eq. (1)/(3)-(4)) or from the foot loads (tegotae)."""
        if self._tegotae:
            k = self._tegotae_k
            return [k * f for f in foot_loads]
        base = self._base
        return [base + ax * g_x + ay * g_y + ap * psi
                for ax, ay, ap in zip(self._ax, self._ay, self._apsi)]

    def advance_phases(self, loads: list[float], dt: float) -> None:
        """One RK4 step of d theta/dt = omega - sigma N cos theta per leg, loads held over dt."""
        om, sg, cos = self._om, self._sg, math.cos
        h = 0.5 * dt
        th = self.theta
        for i, n_i in enumerate(loads):
            b = sg * n_i
            x = th[i]
            k1 = om - b * cos(x)
            k2 = om - b * cos(x + h * k1)
            k3 = om - b * cos(x + h * k2)
            k4 = om - b * cos(x + dt * k3)
            th[i] = x + dt * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0
        self.loads = loads

    # --- compiled hot path ----------------------------------------------------------------
    def bind(self, ctrl: np.ndarray, feet: np.ndarray, hip_act: list[int], lift_act: list[int]) -> None:
        """Prepare the compiled update: ``ctrl`` (data.ctrl) and ``feet`` (the touch-sensor view)
        are MuJoCo arrays read and written in place; the state moves into numpy arrays."""
        self._k_theta = np.array(self.theta, dtype=float)
        self._k_hip = np.array(self.hip, dtype=float)
        self._k_contact = np.zeros(self.n, dtype=np.bool_)
        self._k_loads = np.zeros(self.n)
        self._k_ctrl, self._k_feet = ctrl, feet
        self._k_hip_act = np.asarray(hip_act, dtype=np.int64)
        self._k_lift_act = np.asarray(lift_act, dtype=np.int64)
        p = np.zeros(_k.N_PARAMS)
        p[_k.P_OMEGA], p[_k.P_SIGMA], p[_k.P_BASE] = self._om, self._sg, self._base
        p[_k.P_TEGOTAE], p[_k.P_TEGOTAE_K] = float(self._tegotae), self._tegotae_k
        p[_k.P_THRESH_MIN], p[_k.P_CONTACT_MEAN] = self._thresh_min, self._contact_mean
        p[_k.P_RATE], p[_k.P_SWING_RATE] = self._rate, self._swing_rate
        p[_k.P_LO], p[_k.P_HI], p[_k.P_AMP] = self._lo, self._hi, self._amp
        p[_k.P_GATED], p[_k.P_PUSH], p[_k.P_LIFT] = self._mode_code, self._push, self._lift
        p[_k.P_STANCE_PUSH], p[_k.P_SWING_CLEAR] = self._stance_push, self._swing_clear
        p[_k.P_FEEDFORWARD] = float(bool(self._coupling))
        p[_k.P_PITCH_REFLEX] = self._pitch_reflex
        p[_k.P_TROT_STRIDE] = self._trot_stride
        p[_k.P_BOUND_SWING] = self._bound_swing
        p[_k.P_FF_BASE] = self._ff_base
        p[_k.P_LEVELING], p[_k.P_LEVELING_TAU] = self._leveling, self._leveling_tau
        p[_k.P_LEVELING_STATE] = self.leveling
        p[_k.P_SWING_HOLD] = self._swing_hold
        for t, (c, b) in enumerate(self._coupling):
            row = _k.P_FF_ROWS + 2 * _k.FF_LEGS * t
            p[row:row + self.n] = c
            p[row + _k.FF_LEGS:row + _k.FF_LEGS + self.n] = b
        self._k_p = p
        self._k_arrays = (np.asarray(self._ax, float), np.asarray(self._ay, float),
                          np.asarray(self._apsi, float), np.asarray(self._fore, dtype=np.bool_))

    def step_bound(self, g_x: float, g_y: float, psi: float, dt: float, drop: np.ndarray) -> None:
        """The compiled update (after bind): same result as update_reference to rounding.
        State lives in the bound arrays (theta_array, hip_array, contact_array, loads_array);
        ``drop`` (m, leg order) is how far each hip sits below its reach (``Body.hip_drops``)."""
        ax, ay, apsi, fore = self._k_arrays
        _k.control_step(self._k_theta, self._k_hip, self._k_contact, self._k_loads, self._k_p,
                        ax, ay, apsi, fore, self._k_feet, g_x, g_y, psi, dt, self.lift_scale,
                        self._k_ctrl, self._k_hip_act, self._k_lift_act, drop)

    def unbind(self) -> None:
        """Copy the compiled state back into the plain lists (theta, hip, contact, loads) and
        the roll leveling's state."""
        self.theta = self._k_theta.tolist()
        self.hip = self._k_hip.tolist()
        self.contact = self._k_contact.tolist()
        self.loads = self._k_loads.tolist()
        self.leveling = float(self._k_p[_k.P_LEVELING_STATE])

    # --- plain-Python reference -----------------------------------------------------------
    def update(self, g_x: float, g_y: float, psi: float, foot_loads: list[float], dt: float,
               ctrl, hip_act: list[int], lift_act: list[int], drop: list[float] | None = None) -> None:
        """Alias of update_reference (plain Python, for tests and one-off use)."""
        self.update_reference(g_x, g_y, psi, foot_loads, dt, ctrl, hip_act, lift_act, drop)

    def update_reference(self, g_x: float, g_y: float, psi: float, foot_loads: list[float],
                         dt: float, ctrl, hip_act: list[int], lift_act: list[int],
                         drop: list[float] | None = None) -> None:
        """Advance the phases by dt with the measured state and write joint targets into ctrl
        (``drop``: how far each hip sits below its reach, m; None = 0, needed only with swing_clear).

        Plain floats and lists only: the obvious version the compiled kernel is checked against."""
        if self._swing_clear > 0.0 and drop is None:
            raise GaitshiftError("swing_clear > 0 needs the hips' drops (Body.hip_drops)")
        self.advance_phases(self.model_loads(g_x, g_y, psi, foot_loads), dt)
        thresh = max(self._thresh_min, self._contact_mean * sum(foot_loads) / self.n)
        # c_trot once, for the trot's stride and the roll leveling
        c_trot = _k.trot_coordination(*self.theta) if self._trot_stride > 0.0 or self._leveling != 0.0 else 0.0
        f_amp = 1.0
        if self._trot_stride > 0.0:
            f_amp = 1.0 + self._trot_stride * c_trot
        back, fwd = self._rate * dt * f_amp, self._swing_rate * self._rate * dt * f_amp
        lo, hi, amp = self._lo * f_amp, self._hi * f_amp, self._amp * f_amp
        gated, hop, push, fore = self._gated, self._hop, self._push, self._fore
        reflex = self._pitch_reflex
        lift = self.lift_scale * self._lift
        lev = 0.0
        if self._leveling != 0.0:
            self.leveling += dt / self._leveling_tau * (g_x - self.leveling)
            lev = self._leveling * self.leveling * c_trot
        sin, cos = math.sin, math.cos
        hip, contact = self.hip, self.contact
        n_loaded = sum(1 for f in foot_loads if f > thresh)
        for i, th in enumerate(self.theta):
            s = sin(th)
            c = foot_loads[i] > thresh
            contact[i] = c
            if hop:
                h = hip[i]
                if c:
                    h = h - back
                    if h < lo:
                        h = lo
                elif n_loaded > 0:
                    h = h + fwd
                    if h > hi:
                        h = hi
            elif not gated:
                h = -amp * cos(th)
            elif c:
                h = hip[i]
                if s < 0.0:
                    h = h - back
                    if h < lo:
                        h = lo
            else:
                h = hip[i] + fwd
                if h > hi:
                    h = hi
            hip[i] = h
            ctrl[hip_act[i]] = h - push if (c and fore[i]) else h
            if c and reflex != 0.0:
                ctrl[hip_act[i]] += reflex * g_y
            if s > 0.0:
                q = lift * s
                if self._swing_clear > 0.0:
                    q += self._swing_clear * max(0.0, drop[i])
                if c and self._swing_hold != 0.0:
                    q *= 1.0 - self._swing_hold
                ctrl[lift_act[i]] = q
            elif self._stance_push > 0.0:  # (0.0 with no push, not -0.0: the records stay bit-identical)
                ctrl[lift_act[i]] = lift * self._stance_push * s
            else:
                ctrl[lift_act[i]] = 0.0
            if lev != 0.0:
                ctrl[lift_act[i]] += lev * self._ax[i]
        if self._coupling:
            scale = None
            if self._bound_swing != 0.0:  # (a base other than 1 comes only with it)
                cb, base = self._bound_swing * _k.bound_coordination(*self.theta), self._ff_base
                scale = [base + cb if cb != 0.0 and sin(th) > 0.0 else base for th in self.theta]
            for a, q in zip(lift_act, coupled_targets([float(ctrl[a]) for a in lift_act], self._coupling, scale)):
                ctrl[a] = q
