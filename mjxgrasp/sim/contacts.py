"""Naming the contacts of a MuJoCo C state: which gripper part touched what, and how hard.

Used by the single-grasp replay (`mjxgrasp.execute.replay`: the first touch of an early
failure) and by the MJX-vs-C contact comparison. Works on `mujoco.MjData` of a model built by
`mjxgrasp.sim.model.build_model` (gripper bodies `gripper`, `finger_l`, `finger_r`; the palm
geom `palm`; finger boxes whose pad faces point inward).

Gripper parts:
  palm     the palm geom
  tip      the finger end along the approach (and its corners); `base` the other end
  pad      the inner finger face (toward the other finger)
  outer    the outer finger face
  edge     the finger's narrow faces (along the finger-plane normal a)
Touched: `table` (the world body) or the object's name without its `obj_` prefix.
"""

from __future__ import annotations

import collections
import dataclasses

import mujoco
import numpy as np

from mjxgrasp.scene.objects import object_label
from mjxgrasp.sim import import_mjx

GRIPPER_BODIES = ("gripper", "finger_l", "finger_r")
_FACE = 0.95  # |local coordinate| / half size above which a point lies on a box face


@dataclasses.dataclass(frozen=True)
class Touch:
    """One gripper contact.

    Fields:
      step: protocol step at which it was seen.
      part: palm | tip | base | pad | outer | edge (see module docstring).
      touched: 'table' or an object name.
      force: normal force [N].
    """

    step: int
    part: str
    touched: str
    force: float


def body_label(m: mujoco.MjModel, body: int) -> str:
    """'table' for the world body, the object name for an `obj_*` body, else the body name."""
    if body == 0:
        return "table"
    name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(body)) or f"body{body}"
    return object_label(name) or name


def geom_label(m: mujoco.MjModel, geom: int) -> str:
    """An object geom by its object's name, any other geom by its own name."""
    name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[geom])) or ""
    obj = object_label(name)
    return obj if obj else (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, int(geom))
                            or f"geom{geom}")


def finger_face(m: mujoco.MjModel, d: mujoco.MjData, geom: int, pos) -> str:
    """Which face of a finger box the contact point `pos` (3,) lies on."""
    half = m.geom_size[geom]
    local = d.geom_xmat[geom].reshape(3, 3).T @ (np.asarray(pos) - d.geom_xpos[geom])
    u = np.abs(local) / half  # 1 on a face; corners are tip first, then pad/outer
    if u[2] >= _FACE:
        return "tip" if local[2] > 0 else "base"
    if u[0] < _FACE:
        return "edge"
    # finger_l's box sits at -x of its body (pad at local +x), finger_r's at +x (pad at -x)
    inward = -np.sign(m.geom_pos[geom][0])
    return "pad" if np.sign(local[0]) == inward else "outer"


def gripper_bodies(m: mujoco.MjModel) -> frozenset:
    return frozenset(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in GRIPPER_BODIES)


def gripper_touches(m: mujoco.MjModel, d: mujoco.MjData, step: int, f_min: float,
                    gripper: frozenset | None = None) -> list[Touch]:
    """Contacts between the gripper and anything else with normal force > `f_min`, in
    MuJoCo's contact order."""
    gripper = gripper_bodies(m) if gripper is None else gripper
    f6 = np.zeros(6)
    out = []
    for i in range(d.ncon):
        c = d.contact[i]
        b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
        if (b1 in gripper) == (b2 in gripper):
            continue
        mujoco.mj_contactForce(m, d, i, f6)
        if abs(f6[0]) <= f_min:
            continue
        g, other = (c.geom1, c.geom2) if b1 in gripper else (c.geom2, c.geom1)
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g)
        part = "palm" if name == "palm" else finger_face(m, d, g, c.pos)
        out.append(Touch(step=step, part=part, touched=body_label(m, m.geom_bodyid[other]),
                         force=float(abs(f6[0]))))
    return out


def pair_counts(m: mujoco.MjModel, geom_pairs) -> dict[str, int]:
    """{'a-b': count} of geom pairs (iterable of (g1, g2)), labelled by `geom_label`."""
    out: dict[str, int] = {}
    for g1, g2 in geom_pairs:
        key = "-".join(sorted((geom_label(m, g1), geom_label(m, g2))))
        out[key] = out.get(key, 0) + 1
    return dict(sorted(out.items()))


_TYPE_LETTER = {
    int(mujoco.mjtGeom.mjGEOM_PLANE): "P",
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "S",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "C",
    int(mujoco.mjtGeom.mjGEOM_BOX): "B",
    int(mujoco.mjtGeom.mjGEOM_MESH): "M",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "Y",
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "E",
}


def collision_pairs(model: mujoco.MjModel) -> collections.Counter:
    """Counter {'P-B': n, ...} of the geom pairs MJX's collision driver evaluates each step."""
    import_mjx()  # quietly, before its submodule
    from mujoco.mjx._src import collision_driver

    out: collections.Counter = collections.Counter()
    for g1, g2, _ in collision_driver.geom_pairs(model):
        a, b = sorted((_TYPE_LETTER[int(model.geom_type[g1])], _TYPE_LETTER[int(model.geom_type[g2])]),
                      key="PSCEYBM".index)
        out[f"{a}-{b}"] += 1
    return out
