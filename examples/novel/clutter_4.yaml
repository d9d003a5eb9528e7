# Novel objects (examples/novel/make_objects.py; do not edit, run it again).
description: "novel clutter 4: blob_2, mug_espresso, mug_tall, bracket_angle"
objects:
  - name: blob_2
    mesh: meshes/blob_2.obj
    density: 1000
    friction: 0.7
    color: [0.9, 0.8, 0.55]
    pose: drop
  - name: mug_espresso
    mesh: meshes/mug_espresso.obj
    density: 2400
    friction: 0.6
    color: [0.86, 0.86, 0.83]
    pose: drop
  - name: mug_tall
    mesh: meshes/mug_tall.obj
    density: 2400
    friction: 0.6
    color: [0.12, 0.55, 0.28]
    pose: drop
  - name: bracket_angle
    mesh: meshes/bracket_angle.obj
    density: 7800
    friction: 0.5
    color: [0.7, 0.72, 0.75]
    pose: drop
placement:
  seed: 0
  region: [0.4, 0.3]
