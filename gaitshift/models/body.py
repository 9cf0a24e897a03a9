"""Trunk-state reader: one thin layer of named accessors shared by controller and analysis.

The reduced models' g_x, g_y, psi are *load-shift* modes (spec section 1): g_x > 0 loads the right
legs, g_y > 0 the fore legs, psi > 0 the LF-RH diagonal. The body reads them from the trunk's
attitude:

    g_x = K_roll * roll,   g_y = K_pitch * pitch,   psi = K_twist * twist

with roll > 0 = right side down (rotation about +x), pitch > 0 = nose down (about +y), twist > 0 =
LF and RH corners down (the twist hinge, about +x). A trunk tilts *toward* a lifted leg, i.e. away
from the legs that take its load, so all three gains are negative (embodied-notes section 1).
Why attitude and not CoM-vs-support: the attitude is what the reduced springs model (a compliant
trunk that the legs deflect), it is smooth (no contact switching) and it costs a few float ops.

Gains are dimensionless per radian, calibrated from the body's own static response so that a slow
lift pattern gives the reduced springs' static deflection g = forcing / k (the calibration and the
trunk-mode measurement run the body, so they live in ``experiments/calibration.py``; see
docs/embodied.md). Per-foot normal loads come from touch sensors (N).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numba import njit

from gaitshift.errors import GaitshiftError
from gaitshift.models.names import BodySpec


@dataclass(frozen=True)
class TrunkGains:
    """Read-out gains (dimensionless per rad). Defaults: see QUADRUPED_GAINS / BIPED_GAINS."""

    k_roll: float
    k_pitch: float
    k_twist: float


# Calibrated by experiments.calibration.calibrate_gains() on the packaged bodies at their default lift heights H (7.71 cm
# quadruped, 5 cm biped; see experiments/episode.py EpisodeConfig.lift_height), lift 0.2 H, commanded through
# the quadruped's lift feed-forward (0.014). The gains scale as 1/H: sin(theta) = 1 means a lift of H. Re-run
# after changing a body, H or the feed-forward (tests/test_trunk_state.py checks they match).
# Measured static angles: quadruped roll -0.03205 rad (left legs up 1.54 cm: the bar feet resist the
# roll, the gain is larger than with the sphere feet's -0.03807 for 1.44 cm), pitch +0.00866 (fore
# legs), twist +0.01608 (LF + RH: the stiff twist hinge of issue 13 turns little, hence the large
# gain; +0.01368 at the fit's 186 N m/rad, docs/embodied.md 12.17); biped roll -0.01441 (left leg up 1 cm: the hip bar tilts and the pelvis on its soft roll
# spring follows it statically; the issue-11 body, docs/embodied.md).
# The biped has no g_y or psi in Eq. (3)-(4), so its pitch and twist gains are 0.
QUADRUPED_GAINS = TrunkGains(k_roll=-3.120, k_pitch=-2.886, k_twist=-6.219)
BIPED_GAINS = TrunkGains(k_roll=-3.47, k_pitch=0.0, k_twist=0.0)
DEFAULT_GAINS = {"quadruped": QUADRUPED_GAINS, "biped": BIPED_GAINS}


# The engine's control callback finds its simulation through the last USERDATA_SLOTS numbers of
# mjData.userdata (a marker, the simulation's index, its context's address): every loaded body gets
# them after any userdata of its own.
USERDATA_SLOTS = 3


def load_model(path: str) -> mujoco.MjModel:
    """Compile an MJCF file with the engine's userdata slots and MuJoCo's automatic reset off (a
    diverged simulation keeps its non-finite state, which the engine reports as a divergence,
    instead of silently restarting); a missing or malformed file is a GaitshiftError with
    MuJoCo's message."""
    _count_warnings_only()  # before compiling: a compiler's warning would reach the log file too
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        spec.nuserdata += USERDATA_SLOTS
        model = spec.compile()
    except (ValueError, OSError) as exc:
        msg = " ".join(str(exc).split())
        raise GaitshiftError(f"cannot load MJCF model {path!r}: {msg}") from None
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    return model


def _ignore_warning(_message: str) -> None:
    pass


def _count_warnings_only() -> None:
    """MuJoCo's default warning handler appends each warning to MUJOCO_LOG.TXT in the working
    folder, outside every --out, and prints it; a gaitshift episode counts the warnings in its
    metrics (``mujoco_warnings``, from MjData's counters, which do not go through the handler) and
    reports a divergence there, so MuJoCo's default is replaced, once a body is loaded (not at
    import); a handler a caller set is left as it is."""
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_ignore_warning)


def missing_names(model: mujoco.MjModel, spec: BodySpec) -> list[str]:
    """What ``model`` lacks of the named elements a ``spec.kind`` body needs (names.py), each as
    "joint 'twist'": the read-out, the controller's servos and the engine's start all find them by name."""
    O = mujoco.mjtObj
    need = [("body", b, O.mjOBJ_BODY) for b in (*spec.trunk_bodies, spec.root_body)]
    for leg in spec.leg_names:
        need += [("body", spec.hip_body(leg), O.mjOBJ_BODY),
                 ("actuator", spec.hip_joint(leg), O.mjOBJ_ACTUATOR),
                 ("actuator", spec.lift_joint(leg), O.mjOBJ_ACTUATOR),
                 ("sensor", spec.touch_sensor(leg), O.mjOBJ_SENSOR)]
    if spec.twist_joint:
        need.append(("joint", spec.twist_joint, O.mjOBJ_JOINT))
    need.append(("keyframe", "home", O.mjOBJ_KEY))
    # dict.fromkeys: once each, in order (the root body is also a trunk body)
    return [f"{what} {name!r}" for what, name, obj in dict.fromkeys(need) if mujoco.mj_name2id(model, obj, name) < 0]


def require_names(model: mujoco.MjModel, spec: BodySpec) -> None:
    """One line naming everything ``model`` lacks of a ``spec.kind`` body (``missing_names``)."""
    missing = missing_names(model, spec)
    if missing:
        raise GaitshiftError(f"the model lacks {', '.join(missing)}: a {spec.kind} model needs "
                             "each (see gaitshift/models/names.py for the names a body needs)")
    for leg in spec.leg_names:  # the loads are one value per foot: a touch sensor's
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, spec.touch_sensor(leg))
        if model.sensor_type[i] != mujoco.mjtSensor.mjSENS_TOUCH:
            raise GaitshiftError(f"sensor {spec.touch_sensor(leg)!r} is a {mujoco.mjtSensor(model.sensor_type[i]).name} "
                                 "sensor; the foot loads are read from a <touch> sensor of that name")
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, spec.root_body)
    j = model.body_jntadr[root]
    if model.body_jntnum[root] < 1 or model.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE:
        # the body walks: its trunk must be free to move (the engine's start, the falls, the speed)
        raise GaitshiftError(f"body {spec.root_body!r} has no free joint, so the {spec.kind} cannot move over the "
                             f"floor; give it a <freejoint/>")
    if model.nhistory:
        # a sweep's point or a ramp's segment continues from EpisodeState, which carries no delay
        # history: a delayed actuator or sensor would restart empty at every continuation
        delayed = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) or f"actuator {i}"
                   for i in range(model.nu) if model.actuator_history[i, 0] > 0]
        delayed += [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SENSOR, i) or f"sensor {i}"
                    for i in range(model.nsensor) if model.sensor_history[i, 0] > 0]
        raise GaitshiftError(f"{', '.join(delayed) or 'the model'} keeps a delay history (delay= / nsample=), "
                             "which gaitshift's continued episodes do not carry; remove those attributes")


def check_weight(model: mujoco.MjModel, spec: BodySpec) -> None:
    """An episode's body has weight: its feet's loads are shares of M g, and its falls are judged
    against the floor below it (the calibration's trunk modes run without gravity on purpose)."""
    if -model.opt.gravity[2] <= 0.0 or float(np.sum(model.body_mass)) <= 0.0:
        raise GaitshiftError(f"the model's weight is {float(np.sum(model.body_mass)) * -float(model.opt.gravity[2]) + 0.0:g} N "
                             f"(gravity {' '.join(f'{g:g}' for g in model.opt.gravity)}, mass "
                             f"{float(np.sum(model.body_mass)):g} kg): a {spec.kind} needs gravity pulling down "
                             "(-z) and mass; leave <option gravity> at its default")


def check_lift_reach(model: mujoco.MjModel, spec: BodySpec, lift_height: float, stance_push: float = 0.0) -> None:
    """The nominal lift H (and stance extension stance_push H) inside every lift actuator's
    ctrlrange: past it MuJoCo clamps the target, and the run would not be the H its config records
    (nor the gains a calibration at H gives); one line naming the range. (The feed-forward, the
    swing clearance and the roll leveling add a few mm on top, which the servos' range leaves room
    for in the packaged bodies.)"""
    for leg in spec.leg_names:
        name = spec.lift_joint(leg)
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        if i < 0 or not model.actuator_ctrllimited[i]:
            continue
        lo, hi = (float(x) for x in model.actuator_ctrlrange[i])
        if lift_height > hi:
            raise GaitshiftError(f"lift_height {lift_height:g} m passes actuator {name}'s ctrlrange top {hi:g} m, "
                                 f"where MuJoCo clamps the lift; give lift_height <= {hi:g} (in metres)")
        if stance_push > 0.0 and -stance_push * lift_height < lo:
            if lo >= 0.0:
                raise GaitshiftError(f"stance_push {stance_push:g}: actuator {name}'s ctrlrange bottom is {lo:g} m, so "
                                     "the stance leg cannot extend; leave stance_push at 0")
            raise GaitshiftError(f"stance_push {stance_push:g} x lift_height {lift_height:g} m extends the stance leg "
                                 f"past actuator {name}'s ctrlrange bottom {lo:g} m; give stance_push <= "
                                 f"{-lo / lift_height:.3g} at this lift_height")


class Body:
    """Named accessors on one (model, data) pair, with every index and view cached once.

    All accessors return plain Python floats (no numpy allocation per call) so the control loop
    stays cheap.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, spec: BodySpec,
                 gains: TrunkGains) -> None:
        self.model, self.data, self.spec, self.gains = model, data, spec, gains
        require_names(model, spec)

        def _id(obj: mujoco.mjtObj, name: str) -> int:  # every name is there (missing_names)
            return mujoco.mj_name2id(model, obj, name)

        J, B, A, S = (mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_BODY,
                      mujoco.mjtObj.mjOBJ_ACTUATOR, mujoco.mjtObj.mjOBJ_SENSOR)
        # xmat rows are views into MjData: reading them later costs no copy.
        self._trunk_xmat = [data.xmat[_id(B, b)] for b in spec.trunk_bodies]
        self._n_trunk = float(len(self._trunk_xmat))
        self._root = _id(B, spec.root_body)
        self._root_xpos = data.xpos[self._root]
        self._root_xmat = data.xmat[self._root]
        self._com = data.subtree_com[self._root]
        self._twist_adr = (int(model.jnt_qposadr[_id(J, spec.twist_joint)])
                           if spec.twist_joint else -1)
        self.hip_act = [_id(A, spec.hip_joint(leg)) for leg in spec.leg_names]
        self.lift_act = [_id(A, spec.lift_joint(leg)) for leg in spec.leg_names]
        touch = [_id(S, spec.touch_sensor(leg)) for leg in spec.leg_names]
        adr = [int(model.sensor_adr[i]) for i in touch]
        if adr != list(range(adr[0], adr[0] + len(adr))):
            raise GaitshiftError("touch sensors must be declared consecutively in leg order")
        self._touch = data.sensordata[adr[0]:adr[0] + len(adr)]
        self.weight = float(np.sum(model.body_mass)) * float(-model.opt.gravity[2])
        """Total weight M g (N)."""
        self.hip_bodies = [_id(B, spec.hip_body(leg)) for leg in spec.leg_names]
        self._hip_xpos = [data.xpos[b] for b in self.hip_bodies]
        self.leg_reach = leg_reach(model, self.hip_bodies)
        """Per leg (m): hip height above the sole with every joint at zero (the unloaded leg)."""
        self.foot_bodies, self.foot_geometry = foot_geometry(model, [int(model.sensor_objid[i]) for i in touch])
        """Per leg: the foot geom's body, and its shape as ``sole_height`` reads it (``foot_geometry``)."""
        self._foot_xpos = [data.xpos[b] for b in self.foot_bodies]
        self._foot_xmat = [data.xmat[b] for b in self.foot_bodies]
        self._foot_geo = list(np.asarray(self.foot_geometry, dtype=float))

    # --- attitude -----------------------------------------------------------------------------
    def roll(self) -> float:
        """Mean trunk roll (rad), > 0 = right side down."""
        s = 0.0
        for x in self._trunk_xmat:
            s += math.atan2(x[7], x[8])
        return s / self._n_trunk

    def pitch(self) -> float:
        """Mean trunk pitch (rad), > 0 = nose down."""
        s = 0.0
        for x in self._trunk_xmat:
            s += math.asin(max(-1.0, min(1.0, -x[6])))
        return s / self._n_trunk

    def twist(self) -> float:
        """Hip-twist hinge angle (rad), > 0 = LF and RH corners down; 0 for a body without one."""
        return float(self.data.qpos[self._twist_adr]) if self._twist_adr >= 0 else 0.0

    def trunk_state(self) -> tuple[float, float, float]:
        """(g_x, g_y, psi) in the reduced model's dimensionless load-shift units."""
        g = self.gains
        return g.k_roll * self.roll(), g.k_pitch * self.pitch(), g.k_twist * self.twist()

    def snapshot(self) -> tuple[float, float, float, float, float, float, float]:
        """Everything the control loop reads except the foot loads (see ``touch``), in one call:
        (g_x, g_y, psi, com x, com y, height, upright)."""
        g = self.gains
        return (g.k_roll * self.roll(), g.k_pitch * self.pitch(), g.k_twist * self.twist(),
                float(self._com[0]), float(self._com[1]),
                float(self._root_xpos[2]), float(self._root_xmat[8]))

    @property
    def touch(self) -> np.ndarray:
        """The touch-sensor slice of data.sensordata (a view, leg order, N): for compiled code."""
        return self._touch

    def hip_drops(self) -> list[float]:
        """Per leg (m): how far the hip sits below its reach, > 0 where the trunk corner sags.
        Measured against world z = 0, the packaged floor (a body of your own on a raised floor
        gets a constant offset)."""
        return [r - float(x[2]) for r, x in zip(self.leg_reach, self._hip_xpos)]

    # --- feet ---------------------------------------------------------------------------------
    def sole_heights(self) -> list[float]:
        """Per leg (m): height of the foot's lowest point above world z = 0 (the packaged floor);
        the foot's clearance while it is in the air."""
        return [float(sole_height(x, r, g)) for x, r, g in zip(self._foot_xpos, self._foot_xmat, self._foot_geo)]

    def foot_loads(self) -> list[float]:
        """Normal force on each foot (N), leg order, from the touch sensors."""
        return self._touch.tolist()

    # --- whole body ---------------------------------------------------------------------------
    def com_x(self) -> float:
        """Forward (world x) position of the whole body's centre of mass (m)."""
        return float(self._com[0])

    def com_y(self) -> float:
        """Lateral (world y) position of the whole body's centre of mass (m)."""
        return float(self._com[1])

    def heading(self) -> tuple[float, float]:
        """Unit vector (world x, y) of the root body's forward axis projected on the floor."""
        x = self._root_xmat
        hx, hy = float(x[0]), float(x[3])
        n = math.sqrt(hx * hx + hy * hy)  # not hypot: the compiled engine computes it the same way
        return (hx / n, hy / n) if n > 1e-9 else (1.0, 0.0)

    def height(self) -> float:
        """Root body height (m)."""
        return float(self._root_xpos[2])

    def upright(self) -> float:
        """z component of the root body's up axis: 1 upright, 0 on its side, < 0 upside down."""
        return float(self._root_xmat[8])


def _geom_half_height(model: mujoco.MjModel, g: int, rot: np.ndarray) -> float:
    """Half the vertical extent of geom ``g`` with world rotation ``rot`` (3 x 3)."""
    t, size = int(model.geom_type[g]), model.geom_size[g]
    zz = abs(float(rot[2, 2]))
    if t == mujoco.mjtGeom.mjGEOM_SPHERE:
        return float(size[0])
    if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return float(size[0]) + zz * float(size[1])
    if t == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return zz * float(size[1]) + math.sqrt(max(0.0, 1.0 - zz * zz)) * float(size[0])
    if t == mujoco.mjtGeom.mjGEOM_BOX:
        return float(np.abs(rot[2]) @ size)
    if t == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return float(np.sqrt(np.sum((rot[2] * size) ** 2)))
    return float(model.geom_rbound[g])  # meshes: the bounding sphere (an upper bound)


MAX_SUSPENSION_TENDONS = 4
"""Suspension tendons the lift feed-forward handles (``suspension_rows``): the quadruped's roll,
pitch, twist and heave modes."""


def suspension_rows(model: mujoco.MjModel, lift_act: list[int]) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
    """Per fixed tendon over the legs' lift joints with a stiffness k: (c, k c / kp), c its
    coefficient per leg (leg order) and kp each leg's lift servo gain. A commanded lift pattern
    q stretches the tendon by c.q and its spring pushes leg i back by k c_i (c.q); adding
    (k c_i / kp) (c.q) to that leg's target cancels it where the servo holds the target, and leaves
    the tendon's stiffness against any other motion of the legs (the trunk's pitch on its stance
    legs) as it was."""
    joints = []
    for a in lift_act:
        if int(model.actuator_trntype[a]) != mujoco.mjtTrn.mjTRN_JOINT or float(model.actuator_gear[a, 0]) != 1.0 \
                or not math.isclose(float(model.actuator_biasprm[a, 1]), -float(model.actuator_gainprm[a, 0])):
            raise GaitshiftError(f"actuator {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a)!r} is not a "
                                 "position servo on its joint (gear 1): the lift feed-forward needs one")
        joints.append(int(model.actuator_trnid[a, 0]))
    rows = []
    for t in range(model.ntendon):
        k = float(model.tendon_stiffness[t])
        adr, num = int(model.tendon_adr[t]), int(model.tendon_num[t])
        wraps = [(int(model.wrap_type[w]), int(model.wrap_objid[w]), float(model.wrap_prm[w])) for w in range(adr, adr + num)]
        if k <= 0.0 or not wraps or any(w[0] != mujoco.mjtWrap.mjWRAP_JOINT or w[1] not in joints for w in wraps):
            continue
        c = [0.0] * len(joints)
        for _, j, coef in wraps:
            c[joints.index(j)] += coef
        rows.append((tuple(c), tuple(k * ci / float(model.actuator_gainprm[a, 0]) for ci, a in zip(c, lift_act))))
    if len(rows) > MAX_SUSPENSION_TENDONS:
        raise GaitshiftError(f"{len(rows)} stiff tendons couple the lift joints; the lift feed-forward handles "
                             f"{MAX_SUSPENSION_TENDONS}")
    return rows


FOOT_SPHERE, FOOT_CAPSULE, FOOT_CYLINDER, FOOT_BOX, FOOT_ELLIPSOID = 0.0, 1.0, 2.0, 3.0, 4.0
"""Foot shapes ``sole_height`` knows; any other geom is read as its bounding sphere."""
FOOT_GEOMETRY_LEN = 16
"""(type, position in its body's frame (3), rotation in its body's frame (3 x 3, row-major), size (3))."""


def foot_geometry(model: mujoco.MjModel, sites: list[int]) -> tuple[list[int], list[tuple[float, ...]]]:
    """Per touch-sensor site: the body it sits on and its foot, the colliding geom of that body
    lowest at qpos0, as (type, pos, local rotation, size) for ``sole_height``."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    kinds = {mujoco.mjtGeom.mjGEOM_SPHERE: FOOT_SPHERE, mujoco.mjtGeom.mjGEOM_CAPSULE: FOOT_CAPSULE,
             mujoco.mjtGeom.mjGEOM_CYLINDER: FOOT_CYLINDER, mujoco.mjtGeom.mjGEOM_BOX: FOOT_BOX,
             mujoco.mjtGeom.mjGEOM_ELLIPSOID: FOOT_ELLIPSOID}
    bodies, shapes = [], []
    for site in sites:
        b = int(model.site_bodyid[site])
        geoms = [g for g in range(model.ngeom) if int(model.geom_bodyid[g]) == b
                 and (model.geom_contype[g] or model.geom_conaffinity[g])]
        if not geoms:
            raise GaitshiftError(f"body {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b)!r} carries a touch "
                                 "sensor's site but no colliding geom: the foot must be a geom of the site's body")
        g = min(geoms, key=lambda g: float(data.geom_xpos[g, 2])
                - _geom_half_height(model, g, data.geom_xmat[g].reshape(3, 3)))
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, model.geom_quat[g])
        kind = kinds.get(int(model.geom_type[g]))
        size = model.geom_size[g] if kind is not None else (model.geom_rbound[g], 0.0, 0.0)
        bodies.append(b)
        shapes.append((FOOT_SPHERE if kind is None else kind, *map(float, model.geom_pos[g]),
                       *map(float, rot), *map(float, size)))
    return bodies, shapes


@njit(cache=True, nogil=True)
def sole_height(xpos, xmat, geo):
    """Lowest point (world z, m) of a foot geom on a body at (xpos, xmat rows of MjData), ``geo``
    a row of ``foot_geometry``. Compiled: the engine's control callback calls it too (numba's
    cache of the callback does not notice an edit here: delete gaitshift's *.nbi/*.nbc after one)."""
    z = xpos[2] + xmat[6] * geo[1] + xmat[7] * geo[2] + xmat[8] * geo[3]
    # the geom's world z axis row: (body rotation row 2) x (local rotation)
    z0 = xmat[6] * geo[4] + xmat[7] * geo[7] + xmat[8] * geo[10]
    z1 = xmat[6] * geo[5] + xmat[7] * geo[8] + xmat[8] * geo[11]
    z2 = xmat[6] * geo[6] + xmat[7] * geo[9] + xmat[8] * geo[12]
    kind, sx, sy, sz = geo[0], geo[13], geo[14], geo[15]
    if kind == FOOT_CAPSULE:
        half = sx + abs(z2) * sy
    elif kind == FOOT_CYLINDER:
        half = abs(z2) * sy + math.sqrt(max(0.0, 1.0 - z2 * z2)) * sx
    elif kind == FOOT_BOX:
        half = abs(z0) * sx + abs(z1) * sy + abs(z2) * sz
    elif kind == FOOT_ELLIPSOID:
        half = math.sqrt((z0 * sx) ** 2 + (z1 * sy) ** 2 + (z2 * sz) ** 2)
    else:
        half = sx
    return z - half


def leg_reach(model: mujoco.MjModel, hip_bodies: list[int]) -> list[float]:
    """Per leg: the hip's height above the lowest point of the leg's colliding geoms (its sole)
    at qpos0, every joint at zero: how long the unloaded leg is."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    out = []
    for hb in hip_bodies:
        sub = {hb}
        for b in range(hb + 1, model.nbody):  # bodies are numbered depth-first: a subtree is contiguous
            if int(model.body_parentid[b]) in sub:
                sub.add(b)
        lows = [float(data.geom_xpos[g, 2]) - _geom_half_height(model, g, data.geom_xmat[g].reshape(3, 3))
                for g in range(model.ngeom)
                if int(model.geom_bodyid[g]) in sub and (model.geom_contype[g] or model.geom_conaffinity[g])]
        if not lows:
            raise GaitshiftError(f"body {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, hb)!r} has no "
                                 "colliding geom below it: a leg needs a foot that touches the floor")
        out.append(float(data.xpos[hb, 2]) - min(lows))
    return out
