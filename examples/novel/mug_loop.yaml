# Novel objects (examples/novel/make_objects.py; do not edit, run it again).
description: "novel object: mug_loop (mug)"
objects:
  - name: mug_loop
    mesh: meshes/mug_loop.obj
    density: 2400
    friction: 0.6
    color: [0.8, 0.12, 0.1]
    pose: drop
placement:
  seed: 0
  region: [0.3, 0.24]
