# Novel objects (examples/novel/make_objects.py; do not edit, run it again).
description: "novel object: mug_espresso (mug)"
objects:
  - name: mug_espresso
    mesh: meshes/mug_espresso.obj
    density: 2400
    friction: 0.6
    color: [0.86, 0.86, 0.83]
    pose: drop
placement:
  seed: 0
  region: [0.3, 0.24]
