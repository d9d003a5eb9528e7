"""The world description: what stands on the table, with no physics and no images.

  catalogue  the named scenes (cup, plate, clutter, ...), their layouts, the table, the rig's
             placement, and `build_scene` / `build_layout` (an `MjSpec` without the gripper)
  objects    the built-in object kinds (MJCF parts) and the body-naming convention
  meshes     mesh objects: checks, hull reduction, CoACD parts and their cache
  scenefile  scene files (YAML): your own objects, meshes, table and rig
  tools      the external mesh tools (CoACD, MeshFix) in a child process under a time limit

The physics (`mjxgrasp.sim`) and the images (`mjxgrasp.vision`) import this package; it
imports neither (tests/test_layers.py)."""
