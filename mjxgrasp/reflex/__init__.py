"""Beyond the paper's fixed cue filters: ERG's reactive loop (its Fig. 2) and the learned order
of the hypotheses it ranks by.

  ranking  features of a hypothesis known before acting (relations, group sizes, EGA, pose
           against the table, local density), a small MLP predicting P(held), its training
           and online update, and non-maximum suppression over grasp poses. Computes from the
           geometry stages (`mjxgrasp.erg`) and the gripper's dimensions; executes nothing.
  loop     the episodes: perceive the current state, trigger, rank, execute one grasp from
           where the objects are now (`mjxgrasp.sim.replay`), reinforce, remove a lifted
           object, look again.

They sit above `erg/`, `vision/` and `sim/`, which do not import them."""
