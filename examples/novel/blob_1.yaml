# Novel objects (examples/novel/make_objects.py; do not edit, run it again).
description: "novel object: blob_1 (blob)"
objects:
  - name: blob_1
    mesh: meshes/blob_1.obj
    density: 1000
    friction: 0.7
    color: [0.45, 0.6, 0.2]
    pose: drop
placement:
  seed: 0
  region: [0.3, 0.24]
