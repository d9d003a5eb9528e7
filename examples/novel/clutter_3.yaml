# Novel objects (examples/novel/make_objects.py; do not edit, run it again).
description: "novel clutter 3: bracket_angle, mug_loop, blob_2"
objects:
  - name: bracket_angle
    mesh: meshes/bracket_angle.obj
    density: 7800
    friction: 0.5
    color: [0.7, 0.72, 0.75]
    pose: drop
  - name: mug_loop
    mesh: meshes/mug_loop.obj
    density: 2400
    friction: 0.6
    color: [0.8, 0.12, 0.1]
    pose: drop
  - name: blob_2
    mesh: meshes/blob_2.obj
    density: 1000
    friction: 0.7
    color: [0.9, 0.8, 0.55]
    pose: drop
placement:
  seed: 0
  region: [0.4, 0.3]
