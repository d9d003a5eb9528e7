# Novel objects (examples/novel/make_objects.py; do not edit, run it again).
description: "novel object: bowl_small (bowl)"
objects:
  - name: bowl_small
    mesh: meshes/bowl_small.obj
    density: 2400
    friction: 0.6
    color: [0.3, 0.7, 0.85]
    pose: drop
placement:
  seed: 0
  region: [0.3, 0.24]
