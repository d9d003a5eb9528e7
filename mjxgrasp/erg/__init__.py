"""The first paper's geometry (Kraft et al., ERG): relations over all primitive pairs, collinear
grouping, the five Elementary Grasping Actions, and the cue filters of Tables I and II.

These stages know no physics and no images: they work on any `Primitives3D` set."""
