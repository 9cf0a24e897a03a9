"""CPG controller: integrates Eq. (1) (quadruped) or (3)-(4) (biped) with a measured trunk state.

Time mapping. The reduced model runs in model time tau; the body in seconds t = tau / sigma. With
omega = sigma * omega_m (rad/s),

    d theta_i / dt = omega - sigma * N_i * cos(theta_i),
    N_i = m / n + A_ix g_x + A_iy g_y + A_ipsi psi          ("trunk" feedback, Eq. (1) / (3)-(4))
    N_i = m * F_i / (M g)                                   ("tegotae" feedback: measured foot load)

so at sigma = 1 it is the reduced equation itself, term for term. Between control updates the
inputs are held (zero-order hold) and each phase is advanced by one RK4 step in plain floats.

Joint targets (embodied-notes sections 3-4):
- lift: H * max(0, sin theta): the CPG decides lift-off (swing while sin theta > 0).
- hip: contact-gated. A foot is "in contact" when its load exceeds
  max(contact_min * standing load, contact_mean * mean load). With r = 2 A omega / pi: in contact
  during the stance half (sin theta < 0) the hip target moves backward at r (down to -back_limit A);
  in contact during the lift half it holds; in the air it swings forward at swing_rate r (up to
  +fwd_limit A). Fore legs in contact get an extra backward offset fore_push. A is hip_amplitude
  scaled by min(1, amp_omega_ref / omega) so fast gaits do not buck.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from gaitshift.errors import GaitshiftError
from gaitshift.models.names import BodySpec

FEEDBACK_MODES = ("trunk", "tegotae")
HIP_MODES = ("gated", "phase")
"""'gated': the contact-gated hip above; 'phase': hip target -A cos(theta) (foot forward at the end
of swing, backward at the end of stance), used where the gated hip's drift to -back_limit A would
tip a two-legged body over (it cannot lean on a second pair of legs)."""


@dataclass(frozen=True)
class ControllerParams:
    """Controller constants (SI units unless stated)."""

    omega_m: float
    """Intrinsic phase speed in reduced units; the body runs at omega = sigma * omega_m rad/s."""
    sigma: float = 10.5
    """Time scale (rad/s per reduced unit, i.e. 1/s): sets the CPG's load stiffness sigma*N."""
    m: float = 2.0
    """The reduced model's mass parameter m (dimensionless; each leg carries m/n standing)."""
    feedback: str = "trunk"
    hip_amplitude: float = 0.2
    """A (rad): hip sweep scale."""
    amp_omega_ref: float = 20.0
    """rad/s above which A shrinks as amp_omega_ref / omega."""
    lift_height: float = 0.05
    """H (m): foot lift at sin theta = 1."""
    back_limit: float = 1.5
    fwd_limit: float = 0.5
    swing_rate: float = 3.0
    fore_push: float = 0.15
    """rad, extra backward hip offset on fore legs in contact (tuned on the notes' sweeps)."""
    hip_mode: str = "gated"
    contact_min: float = 0.5
    contact_mean: float = 0.9

    @property
    def omega(self) -> float:
        return self.sigma * self.omega_m


class CPGController:
    """Phase oscillators plus the phase-to-joint map. Holds only plain floats and lists."""

    def __init__(self, spec: BodySpec, params: ControllerParams, theta0: list[float],
                 weight: float, hip0: list[float] | None = None) -> None:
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
        self._ax, self._ay, self._apsi = spec.a_x, spec.a_y, spec.a_psi
        self._fore = spec.fore_legs
        self._weight = weight
        self._stand_load = weight / n
        om = params.omega
        self._amp = params.hip_amplitude * (min(1.0, params.amp_omega_ref / om) if om > 0 else 1.0)
        self._rate = 2.0 * self._amp * om / math.pi

    def model_loads(self, g_x: float, g_y: float, psi: float, foot_loads: list[float]) -> list[float]:
        """N_i from the trunk state (Eq. (1)/(3)-(4)) or from the foot loads (tegotae)."""
        p = self.p
        if p.feedback == "tegotae":
            k = p.m / self._weight
            return [k * f for f in foot_loads]
        base = p.m / self.n
        ax, ay, apsi = self._ax, self._ay, self._apsi
        return [base + ax[i] * g_x + ay[i] * g_y + apsi[i] * psi for i in range(self.n)]

    def advance_phases(self, loads: list[float], dt: float) -> None:
        """One RK4 step of d theta/dt = omega - sigma N cos theta per leg, loads held over dt."""
        om, sg = self.p.omega, self.p.sigma
        th = self.theta
        for i in range(self.n):
            b = sg * loads[i]
            x = th[i]
            k1 = om - b * math.cos(x)
            k2 = om - b * math.cos(x + 0.5 * dt * k1)
            k3 = om - b * math.cos(x + 0.5 * dt * k2)
            k4 = om - b * math.cos(x + dt * k3)
            th[i] = x + dt * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0
        self.loads = loads

    def update(self, g_x: float, g_y: float, psi: float, foot_loads: list[float], dt: float,
               ctrl, hip_act: list[int], lift_act: list[int]) -> None:
        """Advance the phases by dt with the measured state and write joint targets into ctrl."""
        self.advance_phases(self.model_loads(g_x, g_y, psi, foot_loads), dt)
        p = self.p
        mean = sum(foot_loads) / self.n
        thresh = max(p.contact_min * self._stand_load, p.contact_mean * mean)
        amp, rate = self._amp, self._rate
        lo, hi = -p.back_limit * amp, p.fwd_limit * amp
        gated = p.hip_mode == "gated"
        for i in range(self.n):
            s = math.sin(self.theta[i])
            c = foot_loads[i] > thresh
            self.contact[i] = c
            h = self.hip[i]
            if not gated:
                h = -amp * math.cos(self.theta[i])
            elif c:
                if s < 0.0:
                    h = max(lo, h - rate * dt)
            else:
                h = min(hi, h + p.swing_rate * rate * dt)
            self.hip[i] = h
            ctrl[hip_act[i]] = h - (p.fore_push if (c and self._fore[i]) else 0.0)
            ctrl[lift_act[i]] = p.lift_height * s if s > 0.0 else 0.0
