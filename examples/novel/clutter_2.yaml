# Novel objects (examples/novel/make_objects.py; do not edit, run it again).
description: "novel clutter 2: blob_0, drill, mug_loop"
objects:
  - name: blob_0
    mesh: meshes/blob_0.obj
    density: 1000
    friction: 0.7
    color: [0.8, 0.4, 0.5]
    pose: drop
  - name: drill
    mesh: meshes/drill.obj
    density: 600
    friction: 0.7
    color: [0.1, 0.45, 0.35]
    pose: drop
  - name: mug_loop
    mesh: meshes/mug_loop.obj
    density: 2400
    friction: 0.6
    color: [0.8, 0.12, 0.1]
    pose: drop
placement:
  seed: 0
  region: [0.4, 0.3]
