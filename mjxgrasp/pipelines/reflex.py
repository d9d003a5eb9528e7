"""The reflex loop of the first paper's Fig. 2: perceive, trigger, rank, act, reinforce, learn.

ERG sec. III: the vision system continuously computes the spatial primitives; "if the grasping
reflex has not been inhibited by the cognitive system and the sensor stimuli is strong enough,
i.e. there are sufficiently many spatial primitives visible, the grasping reflex is performed.
This reflex behavior computes a set of possible grasps and tries to perform them. Each grasp
evaluated results in a reinforcement signal which can be used by the cognitive system to
update its representation of the world." `run` is that loop on one simulated scene:

  1. perceive  render the stereo pair of the CURRENT state (`World.perceive`: objects where the
               previous grasps left them, lifted ones gone) and extract 3D primitives;
  2. trigger   stop ('not_triggered') when fewer than `min_primitives` are seen;
  3. rank      every hypothesis of the ungrouped pool (8 per primitive pair) in the order of
               the method: 'learned' (P(held), `ranking.top_learned`), 'learned_nms' (the
               same order through `ranking.nms`, below), 'heuristic' (the paper's cue
               filters as a priority, seeded ties) or 'random' (seeded; both
               `ranking.baseline_candidates`); the first valid one that is not a repeat of
               a grasp already tried (below) is chosen ('not_triggered' if none is left);
  4. act       execute it from the current state (`World.attempt`: the world's
               `types.WorldState`, executed by `mjxgrasp.execute.replay`, MuJoCo C with the
               protocol, outcome code and early exit of the C runner, bit for bit);
  5. reinforce its code (R_g, R_fe, ...) and `held`; with `online`, the learned model takes a
               few SGD steps on this episode's reinforcements so far (`ranking.update`);
  6. a held object is removed from the table; the gripper is parked, the scene settles, and
               the loop goes on until the table is clear ('clear': every object lifted, the
               simulator's ground truth; an empty table shows too few primitives to trigger
               the reflex anyway) or `budget` attempts are spent ('budget').

Choices where the paper is silent (its robot and its cognitive system are not modelled):
- Execution from the current state. The objects as they lie (possibly pushed or toppled by
  earlier attempts, still moving a little after the settle: poses and velocities, the
  `types.WorldState` of `World.world_state`), the gripper put at the grasp's pre-grasp pose
  (fingers at the initial opening, at rest), then the open-loop controls of `sim.protocol`:
  exactly what every engine runs from that state (`sim.state`; the solver's warm start
  starts cold, as in `mujoco.rollout`), so the codes mean what they mean everywhere and the
  attempt equals the batch engines' run of the same grasp from the same state (tested, bit
  for bit against the C runner). The stepping is `mjxgrasp.sim.replay`, the one replay
  path: it also gives the state where the attempt ended, from which the world goes on.
- A pre-grasp pose where the gripper already overlaps an object or the table (by more than
  1 mm) is an early failure before any motion (R_fe, the scene untouched): an arm could not
  have got there, and starting a simulation inside an object throws it across the room. (The
  batch engines give such a grasp R_fe at its first step.)
- The reflex stops at an early contact: when the touch exceeds `f_contact` before the target
  pose, the attempt ends at that step with R_fe (the paper: "if the hand, during the approach,
  detects a collision ..., the grasping process is stopped"): the C runner's early exit. The
  object it touched stays where the contact left it.
- After an attempt the gripper is taken away (parked out of view, behind the cameras), so an
  object it was still holding after a failed grasp falls back; the scene then settles for
  `settle_s`. A `held` grasp's object (R_g, lifted, still held) is put in a store behind the
  cameras: gone from the table and from every later image.
- A simulation that diverged (R_UNSTABLE: MuJoCo resets a diverged state) is undone: the
  scene goes back to its state before that attempt.
- Repeats are inhibited: a hypothesis with the same EGA, its centre within `repeat_dist` and
  its approach within `repeat_angle` of an attempt already made in this episode is skipped,
  for every method (without it a fixed order retries a failed grasp on an unchanged scene for
  ever; the learned order with online updates learns to avoid it, and more: similar grasps).
- 'learned_nms': the learned order's `_REPEAT_SCAN` best through non-maximum suppression over
  poses (`ranking.nms`: within `nms_dist` and `nms_angle` of a better one), with every
  grasp already tried in the episode as a suppressor ranked above all: after a failure the
  loop moves at least 3 cm (or 45 deg) away from it instead of to the next copy 1 cm beside
  it. The suppressed ones follow the kept ones (each in the learned order), so the loop
  falls back to them only where every kept one is a repeat. It never updates the model online.
- Perception noise: each view gets Gaussian image noise (`noise` grey levels, the scenes'
  `SEED_NOISE`) from a generator seeded by (seed, attempt), so seeds differ in what is seen.
- A clutter scene's seed picks its layout (`scene.catalogue`); the episode's `run_seed` picks the
  image noise and the heuristic's and random order's permutations.

The episode (`Episode`) keeps every step (chosen grasp, code, objects left) and, for replay,
the full integration state before each attempt: `replay_images` re-runs an attempt from it
(bit for bit) and renders it (`save_episode` / `load_episode` to keep it in a file).
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Callable

import numpy as np

from mjxgrasp.types import CODE_NAMES, EGA_NAMES, R_G, R_UNSTABLE, Grasps, take

METHODS = ("learned", "learned_nms", "heuristic", "random")
END_REASONS = ("clear", "budget", "not_triggered")
PARK = (0.0, -3.0, 1.5)  # m, gripper parked here (behind the cameras, looking along +y)
_REPEAT_SCAN = 4096  # candidates examined per choice
_PENETRATION = 0.001  # m, overlap of the gripper at its pre-grasp pose that stops an attempt


@dataclasses.dataclass(frozen=True)
class ReflexConfig:
    """Settings of the loop (units in brackets).

    Fields:
      budget: [attempts] most grasps tried in one episode.
      min_primitives: [primitives] the trigger: fewer seen and the reflex is not performed.
      settle_s: [s] the scene settles this long after each attempt (gripper parked).
      noise: [grey levels of 255] std of the image noise of each view.
      repeat_dist: [m], repeat_angle: [deg] a hypothesis this close to a tried one (same EGA)
        is a repeat and skipped.
      online_lr, online_steps: the online update (`ranking.update`).
      nms_dist: [m], nms_angle: [deg] the suppression of 'learned_nms' (`ranking.nms`).
      multisamples: MSAA samples of the rendered views (as `vision.extract.scene_primitives`).
    """

    budget: int = 10
    min_primitives: int = 30
    settle_s: float = 0.6
    noise: float = 2.0
    repeat_dist: float = 0.01
    repeat_angle: float = 20.0
    online_lr: float = 0.1
    online_steps: int = 5
    multisamples: int = 4
    nms_dist: float = 0.03
    nms_angle: float = 45.0

    def __post_init__(self):
        if self.budget < 1:
            raise ValueError(f"budget must be >= 1, got {self.budget}")
        if self.min_primitives < 2:
            raise ValueError(f"min_primitives must be >= 2, got {self.min_primitives}")
        for name in ("settle_s", "noise", "repeat_dist", "repeat_angle", "online_lr",
                     "nms_dist", "nms_angle"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")


@dataclasses.dataclass(frozen=True)
class Attempt:
    """One executed grasp.

    Fields:
      outcome: `Outcomes` of one row (code, held, lifted, object_index, ...).
      stopped: protocol step after which the attempt ended (the first early contact, or the
        last step; -1 when the gripper overlapped something at its pre-grasp pose).
      states: {step: MjData copy} of the requested steps (`World.attempt(keep=...)`).
      end: MjData where the attempt ended (None when it never started).
    """

    outcome: object
    stopped: int
    states: dict
    end: object = None


class World:
    """A scene's physics between attempts: the compiled scene + gripper and its current state.

    Args:
      scene: scene name (`mjxgrasp scenes`); seed: its seed (clutter layout).
      sim_cfg: `sim.protocol.SimConfig` (default: table contacts 'all', so a toppled object
        lies on the table instead of sinking into it).
      multisamples: MSAA samples of the perception views.
    """

    def __init__(self, scene: str, seed: int = 0, sim_cfg=None, multisamples: int = 4):
        import mujoco

        from mjxgrasp.sim import protocol
        from mjxgrasp.sim.backend_c import install_warning_log
        from mjxgrasp.sim.model import build_model

        install_warning_log()
        self.scene, self.seed = scene, int(seed)
        cfg = sim_cfg or protocol.SimConfig(table_contacts="all")
        self.sim = build_model(scene, cfg, seed=seed)
        m = self.sim.mj_model
        self.data = mujoco.MjData(m)
        self.removed = np.zeros(self.sim.n_objects, bool)
        jid = lambda name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)  # noqa: E731
        from mjxgrasp.sim import gripper as G

        self._grip_dof = np.array([m.jnt_dofadr[jid(j)] for j in G.ACTUATORS])
        self._obj_qadr = np.array([m.jnt_qposadr[m.body_jntadr[b]] for b in self.sim.object_body])
        self._obj_dadr = np.array([m.jnt_dofadr[m.body_jntadr[b]] for b in self.sim.object_body])
        self._park_ctrl = np.zeros(m.nu)
        self._park_ctrl[:3] = PARK
        self._renderer = None
        self._grip_bodies = None
        self._multisamples = int(multisamples)
        self.park()
        self.settle(1.0)  # objects start 1 mm above the table: let them come to rest

    # -- state ---------------------------------------------------------------------------

    @property
    def objects_left(self) -> int:
        return int((~self.removed).sum())

    def state(self) -> np.ndarray:
        """The full integration state (restores bit for bit, warm start included)."""
        import mujoco

        m = self.sim.mj_model
        out = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION))
        mujoco.mj_getState(m, self.data, out, mujoco.mjtState.mjSTATE_INTEGRATION)
        return out

    def world_state(self):
        """The objects now (poses, velocities, which are off the table): `types.WorldState`."""
        from mjxgrasp.sim.state import of_qpos

        return of_qpos(self.sim, self.data.qpos, self.data.qvel, self.removed)

    def set_state(self, state: np.ndarray, removed=None) -> None:
        import mujoco

        m = self.sim.mj_model
        mujoco.mj_setState(m, self.data, np.asarray(state, float), mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(m, self.data)
        if removed is not None:
            self.removed = np.asarray(removed, bool).copy()

    def park(self) -> None:
        """Gripper out of view, at rest, fingers closed; its controls hold it there."""
        import mujoco

        d, sim = self.data, self.sim
        d.qpos[sim.base_qadr] = [*PARK, 0.0, 0.0, 0.0]
        d.qpos[sim.finger_qadr] = 0.0
        d.qvel[self._grip_dof] = 0.0
        d.ctrl[:] = self._park_ctrl
        mujoco.mj_forward(sim.mj_model, d)

    def settle(self, seconds: float) -> None:
        import mujoco

        m, d = self.sim.mj_model, self.data
        d.ctrl[:] = self._park_ctrl
        for _ in range(int(round(seconds / m.opt.timestep))):
            mujoco.mj_step(m, d)

    def remove(self, k: int) -> None:
        """Take object k off the table: into the store behind the cameras, at rest, upright."""
        import mujoco

        from mjxgrasp.sim.state import store_pose

        m, d = self.sim.mj_model, self.data
        q, v = self._obj_qadr[k], self._obj_dadr[k]
        d.qpos[q:q + 3], d.qpos[q + 3:q + 7] = store_pose(self.sim, k)  # as the engines do
        d.qvel[v:v + 6] = 0.0
        mujoco.mj_forward(m, d)
        self.removed[k] = True

    # -- perception ------------------------------------------------------------------------

    def perceive(self, key=(0,), noise: float = 2.0):
        """3D primitives of the current state (gripper parked), world frame, with object_id.

        `vision.extract.perceive_frame` (the perception `scene_primitives` uses) on the live
        state: stereo render (MSAA), Gaussian image noise of std `noise` from
        `default_rng([*key, 7])` (`key`: a tuple of ints), 2D primitives, stereo matching (the
        scenes' depth range), object ids from segmentation.
        Returns (Primitives3D, StereoFrame).
        """
        from mjxgrasp.vision.extract import perceive_frame
        from mjxgrasp.vision.render import StereoRenderer

        if self._renderer is None:
            self._renderer = StereoRenderer(self.sim.mj_model, multisamples=self._multisamples)
        r = self._renderer
        p3, det = perceive_frame(r.render(self.data), r.rig(self.data), noise=noise,
                                 rng=np.random.default_rng([*(int(k) for k in key), 7]))
        return p3, det["frame"]

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- action ---------------------------------------------------------------------------

    def attempt(self, g: Grasps, keep=()) -> Attempt:
        """Execute the one grasp `g` from the current state (module docstring). The state
        afterwards is the end of the attempt (the gripper still there): call `finish`."""
        import mujoco

        from mjxgrasp import execute
        from mjxgrasp.sim import backend_c, outcomes

        sim, m, cfg = self.sim, self.sim.mj_model, self.sim.cfg
        if g.m != 1:
            raise ValueError(f"attempt takes one grasp, got {g.m}")
        ws = self.world_state()
        probe = mujoco.MjData(m)  # the engines' start, looked at, not stepped
        mujoco.mj_setState(m, probe, backend_c.initial_states(sim, g, ws)[0], backend_c.STATE)
        mujoco.mj_forward(m, probe)
        if self._penetrates(probe):  # the arm could not even get there: R_fe, nothing moved
            acc = outcomes.init((1,), sim.n_objects)
            acc = dataclasses.replace(acc, fe_first=np.zeros(1, int))
            return Attempt(outcome=outcomes.finalize(acc, np.asarray(g.ega), cfg), stopped=-1,
                           states={})
        rep = execute.replay(sim, g, 0, keep=keep, state=ws, early_exit=True)
        mujoco.mj_copyData(self.data, m, rep.end)
        return Attempt(outcome=rep.outcome, stopped=rep.stopped, states=rep.states, end=rep.end)

    def _penetrates(self, d) -> bool:
        """Whether a gripper geom overlaps anything (contact distance < -1 mm) in `d`."""
        m = self.sim.mj_model
        if self._grip_bodies is None:
            from mjxgrasp.sim.contacts import gripper_bodies

            self._grip_bodies = gripper_bodies(m)
        n = d.ncon
        if n == 0:
            return False
        grip = np.array(sorted(self._grip_bodies))
        deep = np.asarray(d.contact.dist)[:n] < -_PENETRATION
        b1 = m.geom_bodyid[np.asarray(d.contact.geom1)[:n]]
        b2 = m.geom_bodyid[np.asarray(d.contact.geom2)[:n]]
        return bool((deep & (np.isin(b1, grip) | np.isin(b2, grip))).any())

    def finish(self, attempt: Attempt, before: np.ndarray, settle_s: float) -> None:
        """After an attempt: undo a divergence, remove a held object, park, settle."""
        code = int(attempt.outcome.code[0])
        if code == R_UNSTABLE:
            self.set_state(before)
        elif bool(attempt.outcome.held[0]) and int(attempt.outcome.object_index[0]) >= 0:
            self.remove(int(attempt.outcome.object_index[0]))
        self.park()
        self.settle(settle_s)


# -- the loop ----------------------------------------------------------------------------------


@dataclasses.dataclass
class Step:
    """One attempt of an episode (what `mjxgrasp reflex` prints, one line each).

    Fields: step (0-based), primitives seen, hypotheses (the pool: 8 per primitive pair), rank
    (position of the chosen one among the method's valid candidates: > 0 where repeats were
    skipped), pair_i, pair_j, ega,
    position (3,) [m], approach (3,), normal (3,), rpy (3,) [rad], delta [m], score (P(held) of the model
    before the update; nan for heuristic/random), code (reinforcement), held, lifted,
    object (name of the object between the fingers, '' if none), objects_left (after it),
    seconds (perception + ranking + execution).
    """

    step: int
    primitives: int
    hypotheses: int
    rank: int
    pair_i: int
    pair_j: int
    ega: int
    position: np.ndarray
    approach: np.ndarray
    normal: np.ndarray
    rpy: np.ndarray
    delta: float
    score: float
    code: int
    held: bool
    lifted: bool
    object: str
    objects_left: int
    seconds: float

    def row(self) -> dict:
        """A flat CSV row."""
        p, n = self.position, self.approach
        return dict(step=self.step, primitives=self.primitives, hypotheses=self.hypotheses,
                    rank=self.rank, ega=EGA_NAMES[self.ega], x=round(float(p[0]), 4),
                    y=round(float(p[1]), 4), z=round(float(p[2]), 4), nx=round(float(n[0]), 3),
                    ny=round(float(n[1]), 3), nz=round(float(n[2]), 3),
                    score="" if math.isnan(self.score) else round(self.score, 4),
                    code=CODE_NAMES.get(self.code, str(self.code)), held=int(self.held),
                    lifted=int(self.lifted), object=self.object, objects_left=self.objects_left,
                    seconds=round(self.seconds, 2))


STEP_COLUMNS = ("step", "primitives", "hypotheses", "rank", "ega", "x", "y", "z", "nx", "ny",
                "nz", "score", "code", "held", "lifted", "object", "objects_left", "seconds")


@dataclasses.dataclass
class Episode:
    """A whole run of the loop on one scene.

    Fields: scene, seed (scene seed), run_seed (noise and permutations), method, online,
    objects (names), steps (list of Step), end ('clear', 'budget' or 'not_triggered'),
    states ((S, nstate) integration state before each attempt, and the final state as row S),
    removed ((S + 1, K) bool, which objects were off the table at those states), config
    (ReflexConfig as a dict).
    """

    scene: str
    seed: int
    run_seed: int
    method: str
    online: bool
    objects: tuple
    steps: list
    end: str
    states: np.ndarray
    removed: np.ndarray
    config: dict

    @property
    def attempts(self) -> int:
        return len(self.steps)

    @property
    def objects_cleared(self) -> int:
        return int(self.removed[-1].sum())


def _repeats(g: Grasps, rows: np.ndarray, tried: list, dist: float, angle_deg: float) -> np.ndarray:
    """(len(rows),) bool: which candidate rows of `g` repeat a tried (ega, position, approach)."""
    out = np.zeros(rows.size, bool)
    if not tried:
        return out
    ega = np.asarray(g.ega)[rows]
    p = np.asarray(g.position, float)[rows]
    n = np.asarray(g.approach, float)[rows]
    cos_max = math.cos(math.radians(angle_deg))
    for e, tp, tn, *_ in tried:
        out |= ((ega == e) & (np.linalg.norm(p - tp, axis=1) < dist)
                & (n @ tn > cos_max))
    return out


def _tried_grasps(tried: list) -> Grasps | None:
    """The tried (ega, position, approach, normal) as `Grasps` poses (for `ranking.nms`)."""
    if not tried:
        return None
    n = len(tried)
    return Grasps(pair_i=np.zeros(n, np.int64), pair_j=np.zeros(n, np.int64),
                  ega=np.array([t[0] for t in tried]), position=np.stack([t[1] for t in tried]),
                  rpy=np.zeros((n, 3)), delta=np.zeros(n),
                  approach=np.stack([t[2] for t in tried]),
                  normal=np.stack([t[3] for t in tried]), valid=np.ones(n, bool))


def candidate_order(method: str, cand: Grasps, tried: list, cfg: ReflexConfig) -> np.ndarray:
    """The order (indices into `cand`, the method's candidates best first) in which the loop
    scans for the first non-repeat: `cand` as it is, or for 'learned_nms' the rows that
    `ranking.nms` keeps (the `tried` (ega, position, approach, normal) suppressing too),
    then the suppressed ones, each in the learned order (module docstring)."""
    order = np.arange(cand.m)
    if method != "learned_nms":
        return order
    from mjxgrasp.reflex import ranking

    kept = ranking.nms(cand, order, dist=cfg.nms_dist, angle=cfg.nms_angle,
                       prior=_tried_grasps(tried))
    return np.concatenate([kept, order[~np.isin(order, kept)]])


def run(scene: str, seed: int = 0, *, method: str = "learned", model=None, online: bool = True,
        run_seed: int = 0, cfg: ReflexConfig | None = None, geometry=None, sim_cfg=None,
        on_step: Callable | None = None, world: World | None = None,
        on_update: Callable | None = None, on_stage: Callable | None = None) -> Episode:
    """One episode of the reflex loop (module docstring).

    Args:
      scene, seed: the scene (`mjxgrasp scenes`) and its seed (clutter layout).
      method: 'learned', 'learned_nms', 'heuristic' or 'random'.
      model: `ranking.RankModel` for 'learned' / 'learned_nms' (default: the shipped one).
      online: update the learned model from each reinforcement ('learned' only).
      run_seed: image noise and the permutations of 'heuristic' and 'random'.
      cfg: `ReflexConfig`; geometry: `GeometryConfig`; sim_cfg: `SimConfig` of the World.
      on_step: called with each `Step` as soon as it is done.
      world: a `World` to run in (default: a fresh one of scene/seed).
      on_update: with `online`, called after each update as on_update(model after it, the
        features (R, F) and the outcomes R_g (R,), held (R,) it was fitted to).
      on_stage: progress: called as on_stage(k, what) when attempt k (0-based) starts to
        perceive ('perceiving'), rank ('ranking N hypotheses') and execute ('executing').
    Raises:
      ValueError: unknown method.
    """
    from mjxgrasp.config import default_config
    from mjxgrasp.reflex import ranking
    from mjxgrasp.erg.egas import HYPOTHESES_PER_PAIR

    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; valid: {', '.join(METHODS)}")
    cfg = cfg or ReflexConfig()
    geometry = geometry or default_config()
    learned = method in ("learned", "learned_nms")
    online = bool(online and method == "learned")
    if learned and model is None:
        model = ranking.load_default()
    own = world is None
    world = world or World(scene, seed, sim_cfg, cfg.multisamples)
    names = world.sim.object_names
    steps, states, removed, tried = [], [], [], []
    buf_x, buf_rg, buf_held = [], [], []
    end = "budget"
    approach_dist = float(world.sim.cfg.approach_dist)
    try:
        for k in range(cfg.budget):
            if world.objects_left == 0:
                end = "clear"
                break
            t0 = time.perf_counter()
            if on_stage is not None:
                on_stage(k, "perceiving")
            prims, _ = world.perceive(key=(run_seed, k), noise=cfg.noise)
            if prims.n < cfg.min_primitives:
                end = "not_triggered"
                break
            n_pool = HYPOTHESES_PER_PAIR * (prims.n * (prims.n - 1) // 2)
            if on_stage is not None:
                on_stage(k, f"ranking {n_pool} hypotheses")
            # only the first candidates of each order leave the ranking (`_REPEAT_SCAN`)
            if learned:
                rows, cand, feats, scores = ranking.top_learned(
                    model, prims, geometry, k=_REPEAT_SCAN, approach_dist=approach_dist)
            else:
                rows, cand = ranking.baseline_candidates(prims, method, [run_seed, k, 1],
                                                         _REPEAT_SCAN, geometry)
            order = candidate_order(method, cand, tried, cfg)
            rank = 0
            while rank < order.size:
                chunk = order[rank:rank + _REPEAT_SCAN]
                rep = _repeats(cand, chunk, tried, cfg.repeat_dist, cfg.repeat_angle)
                if not rep.all():
                    rank += int(np.argmin(rep))
                    break
                rank += chunk.size
            if rank >= order.size:
                end = "not_triggered"  # nothing valid and new to try
                break
            pick = int(order[rank])
            g = take(cand, [pick])
            score = float(scores[pick]) if learned else float("nan")
            before = world.state()
            states.append(before)
            removed.append(world.removed.copy())
            if on_stage is not None:
                on_stage(k, "executing")
            att = world.attempt(g)
            out = att.outcome
            code, held = int(out.code[0]), bool(out.held[0])
            obj = int(out.object_index[0])
            world.finish(att, before, cfg.settle_s)
            tried.append((int(g.ega[0]), np.asarray(g.position[0], float),
                          np.asarray(g.approach[0], float), np.asarray(g.normal[0], float)))
            if online:
                buf_x.append(feats[pick])
                buf_rg.append(code == R_G)
                buf_held.append(held)
                model = ranking.update(model, np.stack(buf_x), buf_rg, buf_held,
                                       lr=cfg.online_lr, steps=cfg.online_steps)
                if on_update is not None:
                    on_update(model, np.stack(buf_x), np.array(buf_rg), np.array(buf_held))
            step = Step(step=k, primitives=prims.n, hypotheses=n_pool, rank=rank,
                        pair_i=int(g.pair_i[0]), pair_j=int(g.pair_j[0]), ega=int(g.ega[0]),
                        position=np.asarray(g.position[0], float),
                        approach=np.asarray(g.approach[0], float),
                        normal=np.asarray(g.normal[0], float), rpy=np.asarray(g.rpy[0], float),
                        delta=float(g.delta[0]), score=score, code=code, held=held,
                        lifted=bool(out.lifted[0]), object=names[obj] if obj >= 0 else "",
                        objects_left=world.objects_left, seconds=time.perf_counter() - t0)
            steps.append(step)
            if on_step is not None:
                on_step(step)
        else:
            if world.objects_left == 0:
                end = "clear"
        states.append(world.state())
        removed.append(world.removed.copy())
    finally:
        if own:
            world.close()
    return Episode(scene=scene, seed=int(seed), run_seed=int(run_seed), method=method,
                   online=online, objects=tuple(names),
                   steps=steps, end=end, states=np.stack(states), removed=np.stack(removed),
                   config=dataclasses.asdict(cfg))


# -- files and pictures --------------------------------------------------------------------------


_STEP_ARRAYS = ("step", "primitives", "hypotheses", "rank", "pair_i", "pair_j", "ega",
                "position", "approach", "normal", "rpy", "delta", "score", "code", "held",
                "lifted", "objects_left", "seconds")


def save_episode(path, ep: Episode) -> Path:
    """Write an episode (steps, states, header) to an `.npz` file for `replay_images`
    (`mjxgrasp.npzfile`)."""
    from mjxgrasp import npzfile

    header = {"format": "mjxgrasp.reflex", "version": 1, "scene": ep.scene, "seed": ep.seed,
              "run_seed": ep.run_seed, "method": ep.method, "online": ep.online,
              "objects": list(ep.objects), "end": ep.end, "config": ep.config,
              "object": [s.object for s in ep.steps]}
    arrays = {f"step_{k}": np.array([getattr(s, k) for s in ep.steps]) for k in _STEP_ARRAYS}
    return npzfile.write(path, {"states": ep.states, "removed": ep.removed, **arrays}, header)


def load_episode(path) -> Episode:
    """Read a file of `save_episode`. Raises ValueError naming the file if it is not one."""
    from mjxgrasp import npzfile

    files, header = npzfile.read(path, "a reflex episode file")
    npzfile.check(path, header, "mjxgrasp.reflex", 1, "a reflex episode file")
    n = len(header["object"])
    steps = []
    for i in range(n):
        kw = {k: files[f"step_{k}"][i] for k in _STEP_ARRAYS}
        kw = {k: (v if np.ndim(v) else v.item()) for k, v in kw.items()}
        steps.append(Step(**kw, object=header["object"][i]))
    return Episode(scene=header["scene"], seed=header["seed"], run_seed=header["run_seed"],
                   method=header["method"], online=header["online"],
                   objects=tuple(header["objects"]), steps=steps, end=header["end"],
                   states=files["states"], removed=files["removed"], config=header["config"])


def replay_images(ep: Episode, out_dir, size: tuple[int, int] = (480, 360), sim_cfg=None,
                  world: World | None = None) -> list[Path]:
    """Re-run every attempt of `ep` from its recorded state and write one PNG per step to
    `out_dir` (`step_NN.png`): the left camera's view before the attempt with the gripper at
    the grasp's target pose, a close-up at the deciding moment (the early contact, else the
    end of the hold; `report.pictures.grasp_images`' camera), and the left camera's view after
    the scene settled. Returns the paths written.

    Raises:
      ValueError: the replayed code differs from the recorded one (another MuJoCo or model).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import mujoco

    from mjxgrasp.report.pictures import _DISTANCE, _ELEVATION, camera_azimuth, open_renderer
    from mjxgrasp.results import atomic_output
    from mjxgrasp.sim import protocol

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    w = world or World(ep.scene, ep.seed, sim_cfg, 0)
    sim, m = w.sim, w.sim.mj_model
    written = []
    try:
        with open_renderer(sim, size) as r:
            for i, s in enumerate(ep.steps):
                g = Grasps(pair_i=np.array([s.pair_i]), pair_j=np.array([s.pair_j]),
                           ega=np.array([s.ega]), position=np.asarray([s.position], float),
                           rpy=np.asarray([s.rpy], float), delta=np.array([s.delta], float),
                           approach=np.asarray([s.approach], float),
                           normal=np.asarray([s.normal], float), valid=np.array([True]))
                w.set_state(ep.states[i], ep.removed[i])
                # view 1: the scene with the gripper shown at the target pose (not simulated)
                ghost = mujoco.MjData(m)
                mujoco.mj_copyData(ghost, m, w.data)
                _, fingers = protocol.initial_base(g.position, g.approach, g.rpy, g.delta,
                                                   sim.cfg)
                ghost.qpos[sim.base_qadr] = [*s.position, *np.asarray(s.rpy)[::-1]]
                ghost.qpos[sim.finger_qadr] = fingers[0]
                mujoco.mj_forward(m, ghost)
                r.update_scene(ghost, camera="left")
                before = r.render().copy()
                att = w.attempt(g)
                if int(att.outcome.code[0]) != s.code:
                    raise ValueError(f"step {i}: replay gave {CODE_NAMES.get(int(att.outcome.code[0]))}"
                                     f", the episode recorded {CODE_NAMES.get(s.code)}")
                cam = mujoco.MjvCamera()
                cam.type = mujoco.mjtCamera.mjCAMERA_FREE
                cam.azimuth = camera_azimuth(np.asarray(s.approach), np.asarray(s.normal))
                cam.elevation, cam.distance = _ELEVATION, _DISTANCE
                shot = att.end if att.end is not None else w.data
                cam.lookat[:] = shot.site("grip_center").xpos
                opt = mujoco.MjvOption()
                opt.sitegroup[4] = True
                r.update_scene(shot, camera=cam, scene_option=opt)
                close = r.render().copy()
                w.finish(att, ep.states[i], ep.config["settle_s"])
                r.update_scene(w.data, camera="left")
                after = r.render().copy()
                fig, axes = plt.subplots(1, 3, figsize=(3 * size[0] / 100, size[1] / 100 + 0.5),
                                         dpi=100)
                obj = f" {s.object}" if s.object else ""
                titles = (f"step {s.step}: {EGA_NAMES[s.ega]} (rank {s.rank})",
                          f"{CODE_NAMES.get(s.code)} held={int(s.held)}{obj} "
                          f"(step {att.stopped})",
                          f"after: {s.objects_left} object(s) left")
                for ax, img, title in zip(axes, (before, close, after), titles):
                    ax.imshow(img)
                    ax.set_title(title, fontsize=8)
                    ax.axis("off")
                fig.tight_layout()
                path = out_dir / f"step_{i:02d}.png"
                with atomic_output(path) as tmp:
                    fig.savefig(tmp, format="png")
                plt.close(fig)
                written.append(path)
    finally:
        if world is None:
            w.close()
    return written


def summary_line(ep: Episode) -> str:
    return (f"{ep.scene} (seed {ep.seed}) {ep.method}{' online' if ep.online else ''}: "
            f"{ep.objects_cleared}/{len(ep.objects)} objects cleared in {ep.attempts} attempts "
            f"({ep.end})")

