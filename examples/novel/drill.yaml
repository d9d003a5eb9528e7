# Novel objects (examples/novel/make_objects.py; do not edit, run it again).
description: "novel object: drill (drill)"
objects:
  - name: drill
    mesh: meshes/drill.obj
    density: 600
    friction: 0.7
    color: [0.1, 0.45, 0.35]
    pose: drop
placement:
  seed: 0
  region: [0.3, 0.24]
