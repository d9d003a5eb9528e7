# Novel objects (examples/novel/make_objects.py; do not edit, run it again).
description: "novel object: torus_thick (torus)"
objects:
  - name: torus_thick
    mesh: meshes/torus_thick.obj
    density: 400
    friction: 0.8
    color: [0.16, 0.36, 0.72]
    pose: drop
placement:
  seed: 0
  region: [0.3, 0.24]
