"""Beyond the paper's fixed cue filters: the learned order of the hypotheses that ERG's reactive
loop (its Fig. 2) ranks by.

  ranking  features of a hypothesis known before acting (relations, group sizes, EGA, pose
           against the table, local density), a small MLP predicting P(held), its training
           and online update, and non-maximum suppression over grasp poses. Computes from the
           geometry stages (`mjxgrasp.erg`) and the gripper's dimensions; executes nothing.

The episodes themselves (perceive the current state, trigger, rank, execute one grasp from
where the objects are now, reinforce, remove a lifted object, look again) are the pipeline
`mjxgrasp.pipelines.reflex`, which orders this stage with the others."""
