# Novel objects (examples/novel/make_objects.py; do not edit, run it again).
description: "novel clutter 1: mug_tall, blob_1, blob_0"
objects:
  - name: mug_tall
    mesh: meshes/mug_tall.obj
    density: 2400
    friction: 0.6
    color: [0.12, 0.55, 0.28]
    pose: drop
  - name: blob_1
    mesh: meshes/blob_1.obj
    density: 1000
    friction: 0.7
    color: [0.45, 0.6, 0.2]
    pose: drop
  - name: blob_0
    mesh: meshes/blob_0.obj
    density: 1000
    friction: 0.7
    color: [0.8, 0.4, 0.5]
    pose: drop
placement:
  seed: 0
  region: [0.4, 0.3]
