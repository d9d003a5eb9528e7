"""A free-floating parallel-jaw gripper, added to a scene's `mujoco.MjSpec`.

Layout (gripper frame = grasp frame of `mjxgrasp.types`: x = closing axis c, y = a,
z = approach n, so x = a x n for a right-handed frame, as `mjxgrasp.io.frame_matrix` builds
it; the origin is the gripper centre p):

- One body `gripper` whose origin is p. It carries six actuated joints, in this order:
  slides along world x, y, z, then hinges about z (yaw), y (pitch), x (roll). MuJoCo applies
  the joints of one body in sequence, each hinge axis rotated by the hinges before it, so the
  hinges compose intrinsically as z-y'-x'', which is the extrinsic x-y-z convention of
  types.py: `R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`. The joint vector of the base is therefore
  `(x, y, z, yaw, pitch, roll)` with `(x, y, z) = p`. No mocap, no weld: the pose is driven by
  stiff, critically damped position actuators with force limits (so a collision pushes back
  and is felt by the touch sensors instead of teleporting through the object).
- Two finger bodies, each on a slide joint along -x (left) / +x (right). The joint value is
  the distance of that finger's pad from the centre plane, so the opening between the pads is
  `q_left + q_right`, 0 .. `MAX_OPENING`. Each finger is a position actuator whose force is
  clipped at `GRIP_FORCE`: the protocol commands a target past the joint limit, so a blocked
  finger squeezes with the clipped force whatever the object's thickness.
- Geometry is boxes only (MJX has no cylinder-box collision, docs/readings.md sec. 9): a palm and two
  fingers. The fingertips reach `TIP_EXT` past p along +n, so a pinch at an edge point grips
  the edge with the last centimetre of the pads.
- Where p is. ERG: "the gripper 'center' is placed in the 'middle' of the gripper" (Fig. 6).
  Read here as the middle between the two fingers: p is on the centre plane between the
  pads (equally far from both at every opening) and at the middle of their width, and along
  n it lies on the pads 1 cm from the fingertips, not at the middle of the 5 cm pads. The
  paper's own evidence decides along n: its Fig. 9 shows a successful EGA5 on its plate, and
  an EGA from above puts p on the plate's edges, ~2 cm over the table; pads reaching 2.5 cm
  past p meet the table first. Measured (C backend, seed 0, `gr` hypotheses, tips past p):
      tips past p    cup (728): R_g  held  R_fe  R_fl    plate, 8 cm (728): R_g  held  R_fe
      0 (at p)                   49    24   553    84                        56    17   573
      1 cm (chosen)             112    96   598     4                        63    41   665
      2.5 cm (mid-pad)           86    79   633     2                         0     0   728
  At 0 the pads barely reach an edge at p (84 closed fully on the cup, R_fl); at mid-pad
  every plate grasp is an early failure on the table and the cup loses a quarter of its
  R_g (its side pinches EGA3 46 -> 28). `tests/sim/test_gripper.py` checks this geometry on the
  compiled model (p between the pads, in their fingertip half; the open gripper straddles
  the plate with the tips between table and rim).
- All gripper bodies have gravity compensation, so the controllers only fight contacts.
- Sensors (all read by `mjxgrasp.sim.outcomes`): touch sites covering the palm and each whole
  finger (any contact, for R_fe), touch sites on the inner pads and on the outer finger sides
  (EGA4's tactile sensor), the two finger joint positions and the position of the centre.

Numbers chosen here (the paper's robot is not specified): 2 cm wide, 5 cm long, 1 cm thick
fingers, 10 cm maximum opening (the paper's EGA5 "fully open" must span a cup), 15 N grip.
"""

from __future__ import annotations

import mujoco
import numpy as np

from mjxgrasp.scene.objects import CT_GRIPPER, CT_OBJECT, CT_TABLE
from mjxgrasp.types import GRIPPER

# Geometry (metres), from `types.GRIPPER` (the stages without the simulator read it there).
FINGER_HALF = GRIPPER.finger_half  # half thickness (along c), half width (a), half length (n)
TIP_EXT = GRIPPER.tip_ext  # fingertips reach this far past the centre p along +n
MAX_OPENING = GRIPPER.max_opening  # pad-to-pad distance when fully open
PALM_HALF = GRIPPER.palm_half  # palm spans both fingers at full opening
SENSOR_PAD = 0.002  # touch sites extend this far beyond the faces they cover

FRICTION = 1.0  # sliding friction of the pads (rubber-like); MuJoCo takes the max of a pair

# Masses (kg) and drives.
PALM_MASS = 0.30
FINGER_MASS = 0.05
BASE_KP = 5000.0  # N/m on the slides: ~18 Hz with the 0.4 kg gripper
BASE_FORCE = 100.0  # N, slide force limit
ROT_KP = 50.0  # N m / rad on the hinges
ROT_TORQUE = 10.0  # N m
ROT_ARMATURE = 0.005  # kg m^2, steadies the light wrist
FINGER_KP = 2000.0  # N/m
FINGER_ARMATURE = 0.01  # kg, steadies the light fingers at the 4 ms timestep
GRIP_FORCE = 15.0  # N, finger force limit = squeezing force
FINGER_OVERDRIVE = 0.010  # m, targets beyond the joint limits so blocked fingers squeeze

BASE_JOINTS = ("grip_x", "grip_y", "grip_z", "grip_yaw", "grip_pitch", "grip_roll")
FINGER_JOINTS = ("finger_l", "finger_r")
ACTUATORS = BASE_JOINTS + FINGER_JOINTS  # control vector order
GRIPPER_BODIES = ("gripper", "finger_l", "finger_r")

# Touch sensors, in sensordata order after `add_gripper` (each one scalar, newtons).
TOUCH_ALL = ("touch_palm", "touch_fl_all", "touch_fr_all")
TOUCH_PAD = ("touch_fl_pad", "touch_fr_pad")
TOUCH_SIDE = ("touch_fl_side", "touch_fr_side")


def _box_site(body, name, center, half):
    body.add_site(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=list(center),
        size=list(half),
        rgba=[0, 0, 0, 0],
        group=4,
    )


def _touch(spec, name):
    spec.add_sensor(
        name=name,
        type=mujoco.mjtSensor.mjSENS_TOUCH,
        objtype=mujoco.mjtObj.mjOBJ_SITE,
        objname=name,
    )


def _position_actuator(spec, joint, kp, force, ctrlrange):
    act = spec.add_actuator(name=joint, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_position(kp=kp, dampratio=1.0)
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.forcerange = [-force, force]
    if ctrlrange is not None:
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = list(ctrlrange)
    return act


def add_gripper(spec: mujoco.MjSpec) -> mujoco.MjSpec:
    """Add the gripper, its actuators and its own sensors to `spec` (in place) and return it.

    The scene must not already contain bodies named in `GRIPPER_BODIES`. Object-specific
    sensors (object positions, finger-object contacts) are added by `mjxgrasp.sim.model`.
    """
    names = {b.name for b in spec.bodies}
    clash = sorted(names & set(GRIPPER_BODIES))
    if clash:
        raise ValueError(f"scene already has bodies named {clash}")

    base = spec.worldbody.add_body(name="gripper", pos=[0, 0, 0], gravcomp=1.0)
    for name, axis in zip(BASE_JOINTS[:3], np.eye(3)):
        base.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=list(axis))
    for name, axis in zip(BASE_JOINTS[3:], ([0, 0, 1], [0, 1, 0], [1, 0, 0])):
        base.add_joint(
            name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=axis, armature=ROT_ARMATURE
        )

    fx, fy, fz = FINGER_HALF
    collide = dict(contype=CT_GRIPPER, conaffinity=CT_OBJECT | CT_TABLE, condim=3,
                   friction=[FRICTION, 0.005, 0.0001], margin=0.0)
    finger_z = TIP_EXT - fz  # finger box centre along n
    palm_z = TIP_EXT - 2 * fz - PALM_HALF[2]
    base.add_geom(
        name="palm",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[0, 0, palm_z],
        size=list(PALM_HALF),
        mass=PALM_MASS,
        rgba=[0.35, 0.35, 0.4, 1],
        **collide,
    )
    s = SENSOR_PAD
    _box_site(base, "touch_palm", (0, 0, palm_z), np.add(PALM_HALF, s))
    base.add_site(name="grip_center", pos=[0, 0, 0], size=[0.003], rgba=[1, 0, 0, 1], group=4)

    # Each finger body sits on the centre plane; its slide moves the pad outward by q.
    for name, sign in (("finger_l", -1.0), ("finger_r", 1.0)):
        f = base.add_body(name=name, pos=[0, 0, 0], gravcomp=1.0)
        f.add_joint(
            name=name,
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[sign, 0, 0],
            range=[0.0, MAX_OPENING / 2],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            armature=FINGER_ARMATURE,
        )
        f.add_geom(
            name=f"{name}_geom",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=[sign * fx, 0, finger_z],
            size=[fx, fy, fz],
            mass=FINGER_MASS,
            rgba=[0.8, 0.5, 0.2, 1],
            **collide,
        )
        tag = "fl" if sign < 0 else "fr"
        _box_site(f, f"touch_{tag}_all", (sign * fx, 0, finger_z), (fx + s, fy + s, fz + s))
        _box_site(f, f"touch_{tag}_pad", (0, 0, finger_z), (s, fy + s, fz + s))
        _box_site(f, f"touch_{tag}_side", (sign * 2 * fx, 0, finger_z), (s, fy + s, fz + s))

    # Fingers never touch each other (closed = pads coincide); palm-finger is parent-child.
    spec.add_exclude(bodyname1="finger_l", bodyname2="finger_r")

    for name in BASE_JOINTS[:3]:
        _position_actuator(spec, name, BASE_KP, BASE_FORCE, None)
    for name in BASE_JOINTS[3:]:
        _position_actuator(spec, name, ROT_KP, ROT_TORQUE, None)
    lo, hi = -FINGER_OVERDRIVE, MAX_OPENING / 2 + FINGER_OVERDRIVE
    for name in FINGER_JOINTS:
        _position_actuator(spec, name, FINGER_KP, GRIP_FORCE, (lo, hi))

    for name in TOUCH_ALL + TOUCH_PAD + TOUCH_SIDE:
        _touch(spec, name)
    for name in FINGER_JOINTS:
        spec.add_sensor(
            name=f"q_{name}",
            type=mujoco.mjtSensor.mjSENS_JOINTPOS,
            objtype=mujoco.mjtObj.mjOBJ_JOINT,
            objname=name,
        )
    spec.add_sensor(
        name="grip_center",
        type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
        objtype=mujoco.mjtObj.mjOBJ_SITE,
        objname="grip_center",
    )
    return spec

