# Novel objects (examples/novel/make_objects.py; do not edit, run it again).
description: "novel object: torus_thin (torus)"
objects:
  - name: torus_thin
    mesh: meshes/torus_thin.obj
    density: 1100
    friction: 0.8
    color: [0.55, 0.3, 0.65]
    pose: drop
placement:
  seed: 0
  region: [0.3, 0.24]
