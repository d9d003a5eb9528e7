"""Scene + gripper -> one compiled MuJoCo model with every id the rollouts need, resolved once.

`build_model(scene, cfg)` takes a scene name (or an `MjSpec` from `mjxgrasp.scene.catalogue`),
adds the gripper, per-object sensors and the physics options of `SimConfig`, compiles, and
returns a `SimModel`: the `MjModel` plus numpy index arrays into `qpos` and `sensordata`.
Nothing is looked up by name inside jit.

Physics options chosen here (docs/readings.md sec. 9):
- `implicitfast` integration (stiff position servos), Newton solver with few iterations;
- elliptic friction cones with a high `impratio` (pinched objects creep less);
- every geom's `solref` is set to (2 dt, 1): contacts as stiff as the timestep allows, so a
  15 N pinch does not sink into a thin wall. This overrides the scene's own solref.
- a scene holding a scene-file object (a mesh, an object file or a scene file's primitive:
  `meshes.mesh_kind` marks its spec with the numeric `meshes.MESH_SCENE`) gets max(`ls_iterations`, `mesh_ls_iterations`) line-search steps
  (`protocol` module docstring: why); any other scene gets `ls_iterations`.

Per-object sensors (K objects, bodies named `obj_<name>`): body position and orientation.
(MJX's JAX backend has contact sensors with geom matching only, so which object is held is
decided from the object motion, see `outcomes`.)
"""

from __future__ import annotations

import dataclasses
import os

import mujoco
import numpy as np

from mjxgrasp.sim import gripper as G
from mjxgrasp.scene.meshes import is_mesh_scene
from mjxgrasp.scene.objects import OBJECT_PREFIX, object_bodies, object_label
from mjxgrasp.sim.protocol import SimConfig


@dataclasses.dataclass(frozen=True)
class SensorIndex:
    """Column indices into `sensordata` (all numpy int arrays).

    Fields:
      touch_all: (3,) palm, left finger, right finger touch [N] (any contact).
      touch_pad: (2,) inner pads [N].  touch_side: (2,) outer finger sides [N].
      finger_q: (2,) finger joint positions [m]; opening = their sum.
      center: (3,) gripper centre position [m].
      obj_pos: (K, 3) object body positions [m].
      obj_quat: (K, 4) object body orientations (w, x, y, z).
    """

    touch_all: np.ndarray
    touch_pad: np.ndarray
    touch_side: np.ndarray
    finger_q: np.ndarray
    center: np.ndarray
    obj_pos: np.ndarray
    obj_quat: np.ndarray


@dataclasses.dataclass(frozen=True)
class SimModel:
    """A compiled scene with the gripper.

    Fields:
      mj_model: the `mujoco.MjModel`.
      cfg: the `SimConfig` it was built with.
      scene: scene name ('' when built from a spec; a scene file's stem).
      object_names: (K,) object names (bodies `obj_<name>`, the prefix stripped).
      object_body: (K,) body ids.
      base_qadr: (6,) qpos addresses of the base joints (x, y, z, yaw, pitch, roll).
      finger_qadr: (2,) qpos addresses of the finger joints.
      sens: `SensorIndex`.
    """

    mj_model: mujoco.MjModel
    cfg: SimConfig
    scene: str
    object_names: tuple
    object_body: np.ndarray
    base_qadr: np.ndarray
    finger_qadr: np.ndarray
    sens: SensorIndex

    @property
    def n_objects(self) -> int:
        return len(self.object_names)


def _sensor_cols(m: mujoco.MjModel, name: str) -> np.ndarray:
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)
    if i < 0:
        raise ValueError(f"sensor {name!r} missing")
    return np.arange(m.sensor_adr[i], m.sensor_adr[i] + m.sensor_dim[i])


def configure(spec: mujoco.MjSpec, cfg: SimConfig) -> None:
    """Set the physics options of `cfg` on `spec` (in place)."""
    o = spec.option
    o.timestep = cfg.dt
    o.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    o.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    o.impratio = cfg.impratio
    o.solver = mujoco.mjtSolver.mjSOL_NEWTON
    o.iterations = cfg.iterations
    o.ls_iterations = (max(cfg.ls_iterations, cfg.mesh_ls_iterations) if is_mesh_scene(spec)
                       else cfg.ls_iterations)
    for g in spec.geoms:
        g.solref = [2 * cfg.dt, 1.0]
    for j in spec.joints:
        j.solref_limit = [2 * cfg.dt, 1.0]
    for name, value in (("max_geom_pairs", cfg.max_geom_pairs),
                        ("max_contact_points", cfg.max_contact_points)):
        if value >= 0:
            spec.add_numeric(name=name, data=[float(value)])


def build_model(scene, cfg: SimConfig | None = None, seed: int = 0, *, name: str = "") -> SimModel:
    """Assemble scene + gripper + sensors + options and compile.

    Args:
      scene: a scene name or scene file for `mjxgrasp.scene.catalogue.build_scene`, or an
        `MjSpec` (consumed).
      cfg: `SimConfig` (defaults if None).
      seed: scene seed (only with a scene name).
      name: the scene's label where `scene` is an MjSpec (`SimModel.scene`, what results are
        named by; a name's own label otherwise).
    Raises:
      ValueError: unknown scene, or a scene without `obj_*` bodies.
    """
    cfg = cfg or SimConfig()
    if isinstance(scene, (str, os.PathLike)):
        from mjxgrasp.scene import catalogue as scenes

        name = scenes.scene_label(scene)
        spec = scenes.build_scene(scene, seed=seed, table_contacts=cfg.table_contacts)
    else:
        spec = scene
    objects = [b.name for b in spec.bodies if object_label(b.name)]
    if not objects:
        raise ValueError(f"scene {name or '<spec>'} has no bodies named {OBJECT_PREFIX}*")
    G.add_gripper(spec)
    for obj in objects:
        spec.add_sensor(name=f"pos_{obj}", type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
                        objtype=mujoco.mjtObj.mjOBJ_XBODY, objname=obj)
        spec.add_sensor(name=f"quat_{obj}", type=mujoco.mjtSensor.mjSENS_FRAMEQUAT,
                        objtype=mujoco.mjtObj.mjOBJ_XBODY, objname=obj)
    configure(spec, cfg)
    m = spec.compile()
    ids, names = object_bodies(m)
    free = mujoco.mjtJoint.mjJNT_FREE
    fixed = [n for i, n in zip(ids, names)
             if m.body_jntnum[i] != 1 or m.jnt_type[m.body_jntadr[i]] != free]
    if fixed:
        raise ValueError(f"scene {name or '<spec>'}: every {OBJECT_PREFIX}* body needs one "
                         f"freejoint, {fixed} have none")

    def jid(j):
        return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)

    act = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in G.ACTUATORS]
    if m.nu != len(G.ACTUATORS) or act != list(range(m.nu)):
        raise ValueError("the scene must have no actuators of its own")
    cols = lambda names: np.concatenate([_sensor_cols(m, n) for n in names])  # noqa: E731
    sens = SensorIndex(
        touch_all=cols(G.TOUCH_ALL),
        touch_pad=cols(G.TOUCH_PAD),
        touch_side=cols(G.TOUCH_SIDE),
        finger_q=cols([f"q_{f}" for f in G.FINGER_JOINTS]),
        center=_sensor_cols(m, "grip_center"),
        obj_pos=np.stack([_sensor_cols(m, f"pos_{o}") for o in objects]),
        obj_quat=np.stack([_sensor_cols(m, f"quat_{o}") for o in objects]),
    )
    return SimModel(
        mj_model=m,
        cfg=cfg,
        scene=name,
        object_names=tuple(names),
        object_body=np.array(ids),
        base_qadr=np.array([m.jnt_qposadr[jid(j)] for j in G.BASE_JOINTS]),
        finger_qadr=np.array([m.jnt_qposadr[jid(j)] for j in G.FINGER_JOINTS]),
        sens=sens,
    )
