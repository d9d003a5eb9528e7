# Novel objects (examples/novel/make_objects.py; do not edit, run it again).
description: "novel object: mug_tall (mug)"
objects:
  - name: mug_tall
    mesh: meshes/mug_tall.obj
    density: 2400
    friction: 0.6
    color: [0.12, 0.55, 0.28]
    pose: drop
placement:
  seed: 0
  region: [0.3, 0.24]
