# Novel objects (examples/novel/make_objects.py; do not edit, run it again).
description: "novel object: bowl_wide (bowl)"
objects:
  - name: bowl_wide
    mesh: meshes/bowl_wide.obj
    density: 2400
    friction: 0.6
    color: [0.85, 0.68, 0.2]
    pose: drop
placement:
  seed: 0
  region: [0.3, 0.24]
