"""Calibration of the trunk read-out and measurement of the trunk modes: experiments that run a
body (static lift patterns, impulse and lift-step responses, second-order fits), kept out of the
models room, which only describes the bodies and reads their state (``models/body.py``).
"""
from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import GaitshiftError
from ..models.body import Body, TrunkGains
from ..models.names import BodySpec


# --- calibration ------------------------------------------------------------------------------
# Lift patterns (fraction of H per leg, leg order) and the reduced springs' static answer to them:
# forcing F = sum(-A_i * s_i) over the lifted legs, deflection g = F / k (Eq. (2) at rest, default
# QuadrupedParams / BipedParams).
CALIBRATION_LIFT = 0.2
"""Fraction of the lift height H used for calibration: small enough that all feet stay down."""
SETTLE_S = 3.0
"""Seconds a lift pattern is held before the trunk's attitude is read."""


def _hold(model: mujoco.MjModel, spec: BodySpec, lifts: list[float], *, lift_height: float,
          lift_feedforward: float, pitch_reflex: float, settle_s: float) -> Body:
    """The body after holding lift targets ``lifts`` * H from the home pose for ``settle_s``."""
    from ..controllers.cpg import coupled_targets
    from .episode import lift_coupling
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home"))
    body = Body(model, data, spec, TrunkGains(1.0, 1.0, 1.0))
    targets = coupled_targets([a * lift_height for a in lifts], lift_coupling(model, body.lift_act, lift_feedforward))
    for i, q in enumerate(targets):
        data.ctrl[body.lift_act[i]] = q
    n = int(round(settle_s / model.opt.timestep))
    if pitch_reflex == 0.0:
        mujoco.mj_step(model, data, nstep=n)
    else:
        for _ in range(n):
            data.ctrl[body.hip_act] = -pitch_reflex * body.pitch()
            mujoco.mj_step(model, data)
    return body


def static_attitude(model: mujoco.MjModel, spec: BodySpec, lifts: list[float], *,
                    lift_height: float, lift_feedforward: float, pitch_reflex: float,
                    settle_s: float = SETTLE_S) -> tuple[float, float, float]:
    """(roll, pitch, twist) after holding lift targets ``lifts`` * H from the home pose, through
    the controller's lift feed-forward of ``lift_feedforward`` (the map a gait's targets go through)
    and with its pitch reflex of ``pitch_reflex`` rad per rad on every hip. The calibration's small
    lifts keep every foot down; the controller's contact threshold would count the twist pattern's
    two lifted legs as unloaded, but that pattern barely pitches the trunk."""
    body = _hold(model, spec, lifts, lift_height=lift_height, lift_feedforward=lift_feedforward,
                 pitch_reflex=pitch_reflex, settle_s=settle_s)
    return body.roll(), body.pitch(), body.twist()


def _patterns(spec: BodySpec) -> dict[str, tuple[tuple[int, ...], int, Callable[[float], float]]]:
    """The calibration's lift patterns: per channel, the legs lifted, the attitude's index in
    ``static_attitude`` and the reduced springs' static deflection for the pattern held at a
    fraction a of H (Eq. (2) at rest, F = sum(-A_i s_i) over the lifted legs, g = F / k)."""
    from gaitshift.reduced.biped import BipedParams
    from gaitshift.reduced.quadruped import QuadrupedParams
    if spec.kind == "quadruped":
        p = QuadrupedParams()
        return {"roll": ((1, 0, 1, 0), 0, lambda a: 2 * a / p.k_x),      # left legs up
                "pitch": ((1, 1, 0, 0), 1, lambda a: -2 * a / p.k_y),    # fore legs up
                "twist": ((1, 0, 0, 1), 2, lambda a: -2 * a / p.k_psi)}  # LF + RH up
    b = BipedParams()
    return {"roll": ((1, 0), 0, lambda a: a / b.k_x)}  # left leg up


def check_lift_height(lift_height: float) -> None:
    """The gains are per unit of sin(theta), i.e. per lift of H: a body that does not lift has none."""
    if not lift_height > 0.0:
        raise GaitshiftError(f"lift_height {lift_height:g} m: the gains are calibrated per lift of H, "
                             "so the lift height must be > 0")


def calibrate_gains(model: mujoco.MjModel, spec: BodySpec, *, lift_height: float,
                    lift_feedforward: float, pitch_reflex: float) -> TrunkGains:
    """Gains that make the body's static response to small lift patterns equal the springs' g = F/k
    (the patterns commanded through the lift feed-forward the episode will use, its pitch reflex
    on). All three settings are the episode's (``EpisodeConfig``): no default here could match
    every body."""
    check_lift_height(lift_height)
    a = CALIBRATION_LIFT
    gains = {}
    for mode, (pattern, axis, deflection) in _patterns(spec).items():
        angle = static_attitude(model, spec, [a * on for on in pattern], lift_height=lift_height,
                                lift_feedforward=lift_feedforward, pitch_reflex=pitch_reflex)[axis]
        if not math.isfinite(angle):
            raise GaitshiftError(f"the body diverged under the calibration's {mode} lift pattern (its {mode} "
                                 f"angle is {angle:g}): it is unstable at its timestep; make its servos' gains or its "
                                 "stiffnesses smaller, or its timestep shorter")
        if not abs(angle) > 1e-9:  # a trunk that does not turn has no gain to read it by
            raise GaitshiftError(f"the trunk does not {mode} under the calibration's {mode} lift pattern "
                                 f"({angle:g} rad): check that the lift joints carry the trunk")
        gains[mode] = deflection(a) / angle
    return TrunkGains(k_roll=gains["roll"], k_pitch=gains.get("pitch", 0.0), k_twist=gains.get("twist", 0.0))


LINEARITY_LIFTS = (0.1, 0.2, 0.4, 0.6, 0.8, 1.0)
"""Fractions of H at which ``static_response`` holds each calibration pattern: from the
calibration's small lifts to a gait's full lift."""


@dataclass(frozen=True)
class StaticResponse:
    """One calibration pattern held at a fraction of H (``static_response``)."""

    mode: str
    lift: float
    """Fraction of H."""
    angle: float
    """The trunk's roll, pitch or twist (rad)."""
    gain: float
    """The springs' static deflection for the pattern over ``angle``: the read-out gain a
    calibration at this lift would give (``calibrate_gains``' at CALIBRATION_LIFT)."""
    feet_down: int
    """Feet loaded above ``episode.CONTACT_FRACTION`` of their standing share."""


def static_response(model: mujoco.MjModel, spec: BodySpec, lifts: tuple[float, ...] = LINEARITY_LIFTS, *,
                    lift_height: float, lift_feedforward: float, pitch_reflex: float) -> list[StaticResponse]:
    """Each calibration pattern held at each fraction of H in ``lifts``: how linear the trunk's
    static response is over the lifts a gait uses. The reduced springs are linear, so one gain
    reads every lift; where a body's gain changes with the lift, a gait that lifts by H reads its
    trunk through another gain than the calibration's, and where feet leave the floor the angle no
    longer answers the lift (docs/embodied.md 12.23)."""
    from .episode import CONTACT_FRACTION
    check_lift_height(lift_height)
    rows = []
    for mode, (pattern, axis, deflection) in _patterns(spec).items():
        for a in lifts:
            body = _hold(model, spec, [a * on for on in pattern], lift_height=lift_height,
                         lift_feedforward=lift_feedforward, pitch_reflex=pitch_reflex, settle_s=SETTLE_S)
            angle = (body.roll(), body.pitch(), body.twist())[axis]
            down = sum(f > CONTACT_FRACTION * body.weight / spec.n_legs for f in body.foot_loads())
            rows.append(StaticResponse(mode, float(a), float(angle),
                                       deflection(a) / angle if abs(angle) > 1e-9 else float("nan"), int(down)))
    return rows


# --- trunk modes ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Mode:
    """A fitted damped oscillation x(t) = a exp(-zeta wn t) cos(wd t + phi) + c."""

    name: str
    omega_n: float
    """Natural frequency (rad/s, physical time)."""
    zeta: float
    rms_residual: float
    """RMS fit residual relative to the response's peak amplitude."""


# torque pulses (N m) on (fore, hind) about x or y for each mode; twist = opposite roll torques
_PULSES = {"roll": ((1, 0, 0), (1, 0, 0)), "pitch": ((0, 1, 0), (0, 1, 0)),
           "twist": ((-1, 0, 0), (1, 0, 0))}


def impulse_response(model: mujoco.MjModel, spec: BodySpec, mode: str, torque: float = 10.0,
                     pulse_s: float = 0.02, record_s: float = 1.5) -> tuple[np.ndarray, np.ndarray]:
    """Stand at home with the legs at their stance targets, apply a short torque pulse, and
    record the mode's angle (roll, pitch or twist) from the end of the pulse on."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home"))
    body = Body(model, data, spec, TrunkGains(1.0, 1.0, 1.0))
    mujoco.mj_step(model, data, nstep=500)           # settle
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in spec.trunk_bodies]
    pulses = _PULSES[mode][:len(ids)]
    for i, p in zip(ids, pulses):
        data.xfrc_applied[i, 3:6] = torque * np.asarray(p, dtype=float)
    mujoco.mj_step(model, data, nstep=int(round(pulse_s / model.opt.timestep)))
    data.xfrc_applied[:] = 0.0
    read = {"roll": body.roll, "pitch": body.pitch, "twist": body.twist}[mode]
    n = int(round(record_s / model.opt.timestep))
    t = np.arange(n) * model.opt.timestep
    x = np.empty(n)
    for k in range(n):
        x[k] = read()
        mujoco.mj_step(model, data)
    return t, x


def fit_mode(name: str, t: np.ndarray, x: np.ndarray) -> Mode:
    """Second-order fit of a free response (scipy curve_fit, started from the FFT peak)."""
    from scipy.optimize import curve_fit

    def f(tt, a, zw, wd, phi, c):
        return a * np.exp(-zw * tt) * np.cos(wd * tt + phi) + c

    x0 = x - x[-1]
    x0 = x0 * np.hanning(2 * x0.size)[x0.size:]     # taper the tail before the FFT guess
    spec_ = np.abs(np.fft.rfft(x0, 8 * x0.size))
    freqs = np.fft.rfftfreq(8 * x0.size, t[1] - t[0]) * 2 * np.pi
    wd0 = float(freqs[1 + np.argmax(spec_[1:])])
    amp = float(np.max(np.abs(x0)))
    best = None
    for zw0 in (0.3 * wd0, wd0, 3 * wd0):
        try:
            with np.errstate(over="ignore", invalid="ignore"):  # the optimizer tries wild decays
                p, _ = curve_fit(f, t, x, p0=[amp, zw0, wd0, 0.0, float(x[-1])], maxfev=20000)
        except RuntimeError:
            continue
        if not np.all(np.isfinite(p)) or abs(p[2]) > 0.5 * np.pi / (t[1] - t[0]):
            continue  # above half the record's Nyquist frequency: not a mode the record can show
        r = float(np.sqrt(np.mean((f(t, *p) - x) ** 2)) / max(amp, 1e-12))
        if best is None or r < best[1]:
            best = (p, r)
    if best is None:
        return Mode(name, float("nan"), float("nan"), float("nan"))
    (a, zw, wd, phi, c), r = best
    wn = float(np.hypot(zw, wd))
    return Mode(name, wn, float(zw / wn), r)


# The lift patterns of calibrate_gains: the channel through which the CPG forces each mode.
_LIFT_PATTERNS = {"quadruped": {"roll": (1, 0, 1, 0), "pitch": (1, 1, 0, 0), "twist": (1, 0, 0, 1)},
                  "biped": {"roll": (1, 0)}}


def lift_step_response(model: mujoco.MjModel, spec: BodySpec, mode: str,
                       lift: float = CALIBRATION_LIFT * 0.05,
                       record_s: float = 1.5) -> tuple[np.ndarray, np.ndarray]:
    """Stand at home, step the lift targets of the mode's pattern by ``lift`` (m), record the
    mode's angle: the response of the trunk to the leg forcing that Eq. (2)'s springs model."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home"))
    body = Body(model, data, spec, TrunkGains(1.0, 1.0, 1.0))
    mujoco.mj_step(model, data, nstep=500)           # settle
    for i, on in enumerate(_LIFT_PATTERNS[spec.kind][mode]):
        data.ctrl[body.lift_act[i]] = lift * on
    read = {"roll": body.roll, "pitch": body.pitch, "twist": body.twist}[mode]
    n = int(round(record_s / model.opt.timestep))
    t = np.arange(n) * model.opt.timestep
    x = np.empty(n)
    for k in range(n):
        mujoco.mj_step(model, data)
        x[k] = read()
    return t, x


def lift_transmission(model: mujoco.MjModel, spec: BodySpec, mode: str, lift: float = 0.02) -> float:
    """Share of a mode's commanded lift pattern that its legs reach, the body held in the air
    (gravity off, no contact): d.(q - q0) / d.(commanded), d = +1 on the pattern's lifted legs and
    -1 on the others (q0: the lifts with nothing commanded).

    1 where only the legs' servos act on that pattern. A suspension tendon stiff in the mode pushes
    the legs back: with servo gain kp and a tendon of stiffness k whose coefficients are d, the
    pattern reaches kp / (kp + |d|^2 k). The reduced springs act on the trunk only and leave the
    legs' forcing whole, so this is how much of Eq. (2)'s forcing of that mode a lift command
    delivers (the raw command, without the controller's lift feed-forward, which adds back
    lift_feedforward times the tendon's share); the static calibration's gains absorb it at rest,
    but not the gait's lift."""
    m = copy.copy(model)              # the caller's model keeps its gravity
    m.opt.gravity[:] = 0.0
    data = mujoco.MjData(m)
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
    body = Body(m, data, spec, TrunkGains(1.0, 1.0, 1.0))
    adr = [int(m.jnt_qposadr[m.actuator_trnid[a, 0]]) for a in body.lift_act]
    root_z = int(m.jnt_qposadr[m.body_jntadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, spec.root_body)]]) + 2
    pattern = np.asarray(_LIFT_PATTERNS[spec.kind][mode], dtype=float)
    d = 2.0 * pattern - 1.0

    def settled(command: np.ndarray) -> np.ndarray:
        mujoco.mj_resetDataKeyframe(m, data, key)
        data.qpos[root_z] += 1.0      # clear of the floor
        data.ctrl[:] = 0.0
        data.ctrl[body.lift_act] = command
        mujoco.mj_step(m, data, nstep=int(round(4.0 / m.opt.timestep)))
        return data.qpos[adr].copy()

    q0, q1 = settled(0.0 * pattern), settled(lift * pattern)
    return float(d @ (q1 - q0) / (d @ (lift * pattern)))


def measure_modes(model: mujoco.MjModel, spec: BodySpec,
                  method: str = "lift_step") -> dict[str, Mode]:
    """Roll, pitch and (quadruped) twist modes of the standing body with a second-order fit.

    ``method``: 'lift_step' (a step in the mode's lift pattern: the CPG's forcing channel) or
    'torque_impulse' (a 20 ms torque pulse on the trunk).
    """
    names = tuple(_LIFT_PATTERNS[spec.kind])
    fn = lift_step_response if method == "lift_step" else impulse_response
    return {n: fit_mode(n, *fn(model, spec, n)) for n in names}
