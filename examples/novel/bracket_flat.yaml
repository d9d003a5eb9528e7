# Novel objects (examples/novel/make_objects.py; do not edit, run it again).
description: "novel object: bracket_flat (bracket)"
objects:
  - name: bracket_flat
    mesh: meshes/bracket_flat.obj
    density: 600
    friction: 0.7
    color: [0.85, 0.55, 0.25]
    pose: drop
placement:
  seed: 0
  region: [0.3, 0.24]
