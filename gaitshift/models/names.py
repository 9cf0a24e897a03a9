"""The names Python needs from the MJCF bodies, in one place (controllers never index by number).

A body of your own needs (``models.body.missing_names`` lists what one lacks): the trunk bodies and
the root body (quadruped ``fore`` and ``hind``; biped ``pelvis``), per leg a hip body
``<leg>_thigh``, position actuators ``<leg>_hip`` and ``<leg>_lift`` and a touch sensor
``<leg>_touch`` (declared consecutively in leg order), the quadruped's hinge ``twist``, and a
keyframe ``home`` that every fresh start begins from.

Leg order follows the reduced models: quadruped LF, RF, LH, RH (= legs 1..4 of spec section 1),
biped L, R (= legs 1, 2 of spec section 2). The load-shift coefficients A are the reduced models'
own arrays, so the embodied N_i uses exactly Eq. (1) / (3)-(4).
"""
from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from gaitshift.reduced import biped as _rb
from gaitshift.reduced import quadruped as _rq


@dataclass(frozen=True)
class BodySpec:
    """Names and a few geometric facts of one MJCF body (sizes are documented in the XML)."""

    kind: str
    leg_names: tuple[str, ...]
    trunk_bodies: tuple[str, ...]
    """Bodies whose roll and pitch are averaged into the trunk's roll and pitch."""
    root_body: str
    twist_joint: str | None
    a_x: tuple[float, ...]
    a_y: tuple[float, ...]
    a_psi: tuple[float, ...]
    fore_legs: tuple[bool, ...]
    """Legs that get the contact-gated hip's extra backward push (embodied-notes section 4)."""
    leg_length: float
    """Hip to ground (m): the Froude number's length."""
    body_length: float
    """Length (m) for speeds in body lengths per second: trunk length, or leg length for the biped."""
    standing_height: float
    """Root body height (m) in the home keyframe; a fall is judged against it."""
    xml: str

    def hip_joint(self, leg: str) -> str:
        return f"{leg}_hip"

    def lift_joint(self, leg: str) -> str:
        return f"{leg}_lift"

    def hip_body(self, leg: str) -> str:
        """The body whose origin is the leg's hip (the swing-clearance term reads its height)."""
        return f"{leg}_thigh"

    def touch_sensor(self, leg: str) -> str:
        return f"{leg}_touch"

    @property
    def n_legs(self) -> int:
        return len(self.leg_names)


QUADRUPED = BodySpec(
    kind="quadruped",
    leg_names=_rq.LEG_NAMES,
    trunk_bodies=("fore", "hind"),
    root_body="fore",
    twist_joint="twist",
    a_x=tuple(float(v) for v in _rq.A_X),
    a_y=tuple(float(v) for v in _rq.A_Y),
    a_psi=tuple(float(v) for v in _rq.A_PSI),
    fore_legs=(True, True, False, False),
    leg_length=0.275,
    body_length=0.70,
    standing_height=0.2622,
    xml="quadruped.xml",
)

BIPED = BodySpec(
    kind="biped",
    leg_names=_rb.LEG_NAMES,
    trunk_bodies=("pelvis",),
    root_body="pelvis",
    twist_joint=None,
    a_x=tuple(float(v) for v in _rb.A_X),
    a_y=(0.0, 0.0),
    a_psi=(0.0, 0.0),
    fore_legs=(False, False),
    leg_length=0.45,
    body_length=0.45,
    standing_height=0.4464,
    xml="biped.xml",
)

SPECS: dict[str, BodySpec] = {"quadruped": QUADRUPED, "biped": BIPED}


def model_path(kind: str) -> Path:
    """Path of the packaged MJCF file for a body kind."""
    return Path(str(resources.files("gaitshift.models").joinpath(SPECS[kind].xml)))
