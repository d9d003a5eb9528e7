"""The first paper's geometry (Kraft et al., ERG): relations over all primitive pairs, collinear
grouping, the five Elementary Grasping Actions, and the cue filters of Tables I and II.

These stages (`relations`, `grouping`, `egas`, `cues`) know no physics and no images: they work
on any `Primitives3D` set and import neither the simulator nor the vision front end.

`mjxgrasp.pipelines.erg` wires the vision stage, these geometry stages and `mjxgrasp.execute`
into the paper's experiment (scene -> Tables I and II, and the full-run archive). The learned hypothesis order and the reactive loop built on these
stages live one level up, in `mjxgrasp/reflex/`."""
