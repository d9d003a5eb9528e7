"""One grasp in MJX: `jax.lax.scan` over the protocol's steps, folding signals into a summary.

`make_rollout(sim)` returns `rollout(position, approach, rpy, delta, ega[, qpos, qvel]) ->
summary` for ONE grasp (shapes (3,), (3,), (3,), (), (), and the world it starts from: (nq,),
(nv,) from `sim.state.joints`, default the model's `qpos0` at rest), pure and jittable;
`mjxgrasp.sim.backend_mjx` vmaps it.
Nothing per step is stored: the scan carries the MJX `Data` and the `outcomes` summary
(a few floats per grasp), so memory per grasp is one `Data` whatever the step count.

Contact overflow. MJX's JAX backend evaluates every candidate geom pair each step into a
contact array of fixed size, so with the default `max_geom_pairs = max_contact_points = -1`
no contact can be lost. With either limit set (a speed knob: fewer pairs, fewer constraint
rows), contacts may be dropped silently; the rollout then flags a step where
- a collision group has more geom pairs whose bounding spheres overlap than
  `max_geom_pairs` (the broadphase kept only the closest ones), or
- a condim group has all of its `max_contact_points` slots penetrating (some may be lost),
and the grasp's code becomes R_OVERFLOW.

Divergence. A step whose state is no longer finite (or whose accelerations exceed MuJoCo's
`mjMAXVAL`, where the C engine warns mjWARN_BADQACC and resets) is flagged and the grasp's
code becomes R_UNSTABLE, never a code computed from NaNs.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from mjxgrasp.sim import outcomes, protocol
from mjxgrasp.sim.model import SimModel

MAXVAL = 1e10  # MuJoCo's mjMAXVAL: larger accelerations are "unstable" in the C engine


def put_model(sim: SimModel):
    """The MJX (JAX backend) model of `sim`."""
    from mjxgrasp.sim import import_mjx

    mjx = import_mjx()

    mx = mjx.put_model(sim.mj_model, impl="jax")
    tc = sim.cfg.mjx_contact_timeconst
    if tc > 0:  # MJX only (the C engine keeps 2 dt): SimConfig.mjx_contact_timeconst
        solref = np.array(mx.geom_solref)
        solref[:, 0] = tc
        mx = mx.replace(geom_solref=jnp.asarray(solref) if isinstance(mx.geom_solref, jax.Array)
                        else solref)
    return mx


def _overflow_fn(sim: SimModel):
    """d -> bool: could this step have lost contacts to the MJX contact limits?"""
    from mujoco.mjx._src import collision_driver as cd

    cfg = sim.cfg
    m = sim.mj_model
    if cfg.max_geom_pairs < 0 and cfg.max_contact_points < 0:
        return lambda d: jnp.zeros((), bool)
    checks = []
    if cfg.max_geom_pairs >= 0:
        plane = {0, 1}  # plane, hfield: never culled by MJX
        for key, pairs in cd._geom_groups(m).items():
            if len(pairs) <= cfg.max_geom_pairs or set(int(t) for t in key.types) & plane:
                continue
            g = np.array([(p[0], p[1]) for p in pairs])
            rb = m.geom_rbound[g]
            checks.append(("pairs", g, rb))
    dims = None
    if cfg.max_contact_points >= 0:
        dims = np.asarray(cd.make_condim(m))

    def fn(d):
        flag = jnp.zeros((), bool)
        for _, g, rb in checks:
            dist = jnp.linalg.norm(d.geom_xpos[g[:, 1]] - d.geom_xpos[g[:, 0]], axis=-1)
            overlap = jnp.sum(dist - rb[:, 0] - rb[:, 1] < 0)
            flag = flag | (overlap > cfg.max_geom_pairs)
        if dims is not None and dims.size:
            dist = d._impl.contact.dist
            for c in np.unique(dims):
                sel = np.nonzero(dims == c)[0]
                if sel.size >= cfg.max_contact_points:
                    flag = flag | (jnp.sum(dist[sel] < 0) >= cfg.max_contact_points)
        return flag

    return fn


def diverged(d) -> jax.Array:
    """bool: the state is no longer physics (as MuJoCo C's mjWARN_BADQACC: |qacc| > 1e10 or
    non-finite, or a non-finite position/velocity)."""
    return (~jnp.all(jnp.isfinite(d.qpos)) | ~jnp.all(jnp.isfinite(d.qvel))
            | ~jnp.all(jnp.abs(d.qacc) <= MAXVAL))


def initial_data(sim: SimModel, d0, position, approach, rpy, delta, qpos=None, qvel=None):
    """MJX `Data` of one grasp at its pre-grasp pose: `d0` (from `mjx.make_data`), with the
    world's `qpos` (nq,) and `qvel` (nv,) where given (`sim.state.joints`: the gripper's
    velocities zero), and the gripper base and fingers placed by `protocol.initial_base`."""
    base, fingers = protocol.initial_base(position, approach, rpy, delta, sim.cfg, xp=jnp)
    q = d0.qpos if qpos is None else jnp.asarray(qpos, d0.qpos.dtype)
    v = d0.qvel if qvel is None else jnp.asarray(qvel, d0.qvel.dtype)
    q = q.at[jnp.asarray(sim.base_qadr)].set(base)
    return d0.replace(qpos=q.at[jnp.asarray(sim.finger_qadr)].set(fingers), qvel=v)


def _advance_fn(sim: SimModel, mx, mjx):
    """(d, t, grasp arrays) -> MJX Data after protocol step t (controls of step t applied)."""
    from mjxgrasp.sim.mjx_box_depth import sat_depth

    cfg = sim.cfg

    def advance(d, t, position, approach, rpy, delta, ega):
        ctrl = protocol.controls(t, position, approach, rpy, delta, ega, cfg, xp=jnp)
        with sat_depth(cfg.mjx_box_depth == "sat"):  # applies while the step is traced
            return mjx.step(mx, d.replace(ctrl=ctrl))

    return advance


def _make_scan(sim: SimModel, mx=None):
    """(d0, scan): the data template and scan(d, acc, t0, t1, grasp) -> (d, acc) after protocol
    steps t0 .. t1 - 1 (static ints), the one loop of every rollout function below."""
    from mjxgrasp.sim import import_mjx

    mjx = import_mjx()
    cfg = sim.cfg
    mx = put_model(sim) if mx is None else mx
    advance = _advance_fn(sim, mx, mjx)
    overflow = _overflow_fn(sim)

    def scan(d, acc, t0, t1, grasp):
        def body(carry, t):
            d, acc = carry
            d = advance(d, t, *grasp)
            acc = outcomes.update(acc, d.sensordata, t, sim.sens, cfg, overflow(d), diverged(d),
                                  xp=jnp)
            return (d, acc), None

        (d, acc), _ = jax.lax.scan(body, (d, acc), jnp.arange(t0, t1))
        return d, acc

    return mjx.make_data(mx), scan


def _grasp(position, approach, rpy, delta, ega):
    # JAX's default float (float64 under jax.enable_x64, as the model's arrays then are)
    return tuple(jnp.asarray(a, float) for a in (position, approach, rpy, delta)) + (ega,)


def make_rollout(sim: SimModel, mx=None):
    """Pure single-grasp rollout for `sim` (see module docstring).

    Returns:
      rollout(position (3,), approach (3,), rpy (3,), delta (), ega ()[, qpos (nq,), qvel
      (nv,)]) -> `RolloutSummary` (float32 / int32 leaves), to be finalised with
      `outcomes.finalize`.
    """
    d0, scan = _make_scan(sim, mx)

    def rollout(*args):
        grasp = _grasp(*args[:5])
        d = initial_data(sim, d0, *grasp[:4], *args[5:])
        _, acc = scan(d, outcomes.init((), sim.n_objects, xp=jnp), 0, sim.cfg.n_steps, grasp)
        return acc

    return rollout


def make_phases(sim: SimModel, mx=None):
    """The rollout in two parts, for an early exit between them: `start(grasp)` -> (Data,
    summary) after the approach and settle phases (where R_fe is decided), and
    `finish(Data, summary, grasp)` -> summary after the remaining steps. `finish(*start(g), g)`
    runs the same steps as `make_rollout`'s rollout(g) (the MJX `Data` carries everything,
    the solver warm start included)."""
    d0, scan = _make_scan(sim, mx)
    settle, n = sim.cfg.phases.settle, sim.cfg.n_steps

    def start(*args):
        grasp = _grasp(*args[:5])
        d = initial_data(sim, d0, *grasp[:4], *args[5:])
        return scan(d, outcomes.init((), sim.n_objects, xp=jnp), 0, settle, grasp)

    def finish(d, acc, *args):  # the world state (args[5:]) is in `d` already
        return scan(d, acc, settle, n, _grasp(*args[:5]))[1]

    return start, finish


def make_state_at(sim: SimModel, mx=None):
    """Pure single-grasp function: the MJX `Data` after the first `steps` protocol steps.

    Returns:
      state_at(steps () int, position (3,), approach (3,), rpy (3,), delta (), ega ()[, qpos
      (nq,), qvel (nv,)]) -> Data.
      `steps` may be traced (one compile serves every step count): the same steps as the
      rollout's scan, through `jax.lax.fori_loop`.
    """
    from mjxgrasp.sim import import_mjx

    mjx = import_mjx()
    mx = put_model(sim) if mx is None else mx
    d0 = mjx.make_data(mx)
    advance = _advance_fn(sim, mx, mjx)

    def state_at(steps, position, approach, rpy, delta, ega, qpos=None, qvel=None):
        d = initial_data(sim, d0, position, approach, rpy, delta, qpos, qvel)
        body = lambda t, d: advance(d, t, position, approach, rpy, delta, ega)  # noqa: E731
        return jax.lax.fori_loop(0, steps, body, d)

    return state_at
