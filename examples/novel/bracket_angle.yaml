# Novel objects (examples/novel/make_objects.py; do not edit, run it again).
description: "novel object: bracket_angle (bracket)"
objects:
  - name: bracket_angle
    mesh: meshes/bracket_angle.obj
    density: 7800
    friction: 0.5
    color: [0.7, 0.72, 0.75]
    pose: drop
placement:
  seed: 0
  region: [0.3, 0.24]
