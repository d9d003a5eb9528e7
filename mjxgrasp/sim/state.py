"""World states: where a scene's objects are when an execution starts (`types.WorldState`).

Every engine starts a grasp from `joints(sim, state)`: the model's `qpos0` and zero velocities,
with each object's free joint set from the state, then the gripper placed at the grasp's
pre-grasp pose at rest (`protocol.initial_base`). `state=None` is `initial(sim)`, the scene as
built (the objects where the scene put them, at rest), which is what every engine ran before
states existed: the same numbers, bit for bit (tested).

What a state does not hold, and why: time (nothing in the protocol depends on it), actuator
activations (the gripper's position servos have none) and the solver's warm start (MuJoCo's
`rollout` starts every trajectory cold; MJX starts from `make_data`). So a world that stops
somewhere (the reflex loop between two attempts) and goes on from its `WorldState` takes
exactly the steps of a fresh run from that state, in every engine.

Removed objects. `removed[k]` puts object k in the store behind the cameras (`STORE`, 0.5 m
apart along x, upright, at rest, on the table plane, which is infinite): out of reach and out
of view, whatever its pose in the state says. `mjxgrasp.pipelines.reflex` takes lifted objects off the
table the same way (`store_pose`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjxgrasp.sim.model import SimModel
from mjxgrasp.types import WorldState

STORE = (-2.0, -4.0)  # m, (x, y) of the first removed object's store place
STORE_STEP = 0.5  # m, store places along x
_UNIT = 1e-6  # |quaternion| may differ from 1 by this much


def free_joints(sim: SimModel) -> tuple[np.ndarray, np.ndarray]:
    """(qpos addresses (K,), dof addresses (K,)) of the objects' free joints."""
    m = sim.mj_model
    jnt = m.body_jntadr[sim.object_body]
    return np.asarray(m.jnt_qposadr[jnt]), np.asarray(m.jnt_dofadr[jnt])


def initial(sim: SimModel) -> WorldState:
    """The scene as built: every object at its `qpos0` pose, at rest, none removed."""
    qadr, _ = free_joints(sim)
    q0 = np.asarray(sim.mj_model.qpos0, float)
    k = sim.n_objects
    return WorldState(obj_pos=np.stack([q0[a:a + 3] for a in qadr]).reshape(k, 3),
                      obj_quat=np.stack([q0[a + 3:a + 7] for a in qadr]).reshape(k, 4),
                      obj_vel=np.zeros((k, 6)), removed=np.zeros(k, bool))


def object_poses(sim: SimModel) -> np.ndarray:
    """(K, 4, 4) world poses of the objects' bodies in the scene as built (`qpos0`)."""
    import mujoco

    m = sim.mj_model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    t = np.tile(np.eye(4), (sim.n_objects, 1, 1))
    for k, b in enumerate(sim.object_body):
        t[k, :3, :3] = d.xmat[b].reshape(3, 3)
        t[k, :3, 3] = d.xpos[b]
    return t


def of_qpos(sim: SimModel, qpos, qvel, removed=None) -> WorldState:
    """The objects' state in a full `qpos` (nq,) and `qvel` (nv,) (e.g. an `MjData`'s)."""
    qadr, dadr = free_joints(sim)
    qpos, qvel = np.asarray(qpos, float), np.asarray(qvel, float)
    k = sim.n_objects
    rem = np.zeros(k, bool) if removed is None else np.asarray(removed, bool).copy()
    return WorldState(obj_pos=np.stack([qpos[a:a + 3] for a in qadr]).reshape(k, 3),
                      obj_quat=np.stack([qpos[a + 3:a + 7] for a in qadr]).reshape(k, 4),
                      obj_vel=np.stack([qvel[a:a + 6] for a in dadr]).reshape(k, 6),
                      removed=rem)


def with_pose(state: WorldState, k: int, pos, quat, vel=None) -> WorldState:
    """`state` with object k at (pos (3,), quat (4,)) and velocity `vel` (6,) (default: at
    rest)."""
    p, q, v = (np.array(a, float) for a in (state.obj_pos, state.obj_quat, state.obj_vel))
    p[k], q[k] = pos, quat
    v[k] = 0.0 if vel is None else vel
    return dataclasses.replace(state, obj_pos=p, obj_quat=q, obj_vel=v)


def store_pose(sim: SimModel, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(pos (3,), quat (4,)) of object k's store place: upright at its `qpos0` height."""
    qadr, _ = free_joints(sim)
    q0 = np.asarray(sim.mj_model.qpos0, float)[qadr[k]:qadr[k] + 7]
    return np.array([STORE[0] + STORE_STEP * k, STORE[1], q0[2]]), q0[3:].copy()


def check(sim: SimModel, state: WorldState) -> WorldState:
    """`state` as float64/bool numpy arrays, checked against `sim`.

    Raises:
      ValueError: shapes that are not (K, 3), (K, 4), (K, 6), (K,) for the K objects of `sim`,
        values that are not finite, or quaternions that are not unit.
    """
    k = sim.n_objects
    out = WorldState(obj_pos=np.asarray(state.obj_pos, float),
                     obj_quat=np.asarray(state.obj_quat, float),
                     obj_vel=np.asarray(state.obj_vel, float),
                     removed=np.asarray(state.removed, bool))
    for name, shape in (("obj_pos", (k, 3)), ("obj_quat", (k, 4)), ("obj_vel", (k, 6)),
                        ("removed", (k,))):
        got = getattr(out, name).shape
        if got != shape:
            raise ValueError(f"world state: {name} has shape {got}, scene "
                             f"{sim.scene or '<spec>'} has {k} objects: expected {shape}")
        if not np.isfinite(getattr(out, name)).all():
            raise ValueError(f"world state: {name} is not finite")
    norm = np.linalg.norm(out.obj_quat, axis=1)
    if (bad := np.flatnonzero(np.abs(norm - 1.0) > _UNIT)).size:
        raise ValueError(f"world state: obj_quat of objects {bad.tolist()} is not a unit "
                         f"quaternion (norms {np.round(norm[bad], 6).tolist()})")
    return out


def joints(sim: SimModel, state: WorldState | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(qpos (nq,), qvel (nv,)) float64 that every engine starts from before it places the
    gripper: `qpos0` and zero velocities, the objects set from `state` (removed ones in the
    store, at rest). `None`: `qpos0` and zeros exactly."""
    m = sim.mj_model
    qpos, qvel = np.array(m.qpos0, float), np.zeros(m.nv)
    if state is None:
        return qpos, qvel
    s = check(sim, state)
    qadr, dadr = free_joints(sim)
    for k, (a, v) in enumerate(zip(qadr, dadr)):
        if s.removed[k]:
            qpos[a:a + 3], qpos[a + 3:a + 7] = store_pose(sim, k)
            continue
        qpos[a:a + 3], qpos[a + 3:a + 7], qvel[v:v + 6] = s.obj_pos[k], s.obj_quat[k], s.obj_vel[k]
    return qpos, qvel


def object_frame(sim, name: str, scene: str | None = None) -> np.ndarray:
    """(4, 4) world pose of object `name`'s own frame in the built model `sim` (at qpos0: the
    scene as placed, or settled from its drop): for a mesh the file's frame after `scale`
    (so metres), for a URDF/MJCF its root body's frame, for a primitive its shape's frame (a
    box's centre, a cylinder's or capsule's bottom centre...), after `rotate`; `scene`: the
    scene file `sim` was built from (None or a built-in scene's name: the objects' own frame
    is their body frame). Raises ValueError on an unknown name."""
    names = list(sim.object_names)
    if name not in names:
        raise ValueError(f"--object {name!r}: scene {sim.scene!r} has the objects "
                         f"{', '.join(names)}")
    from mjxgrasp.scene import catalogue, scenefile  # scene files only here: engines start light

    world_body = object_poses(sim)[names.index(name)]
    body_from_file = np.eye(4)
    if scene is not None and catalogue.is_scene_file(scene):
        by_name = {r.name: r for r in scenefile.load(scene).reports}
        body_from_file = np.asarray(by_name[name].body_from_file, float)
    return world_body @ body_from_file
