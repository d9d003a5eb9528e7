# Novel objects (examples/novel/make_objects.py; do not edit, run it again).
description: "novel object: blob_0 (blob)"
objects:
  - name: blob_0
    mesh: meshes/blob_0.obj
    density: 1000
    friction: 0.7
    color: [0.8, 0.4, 0.5]
    pose: drop
placement:
  seed: 0
  region: [0.3, 0.24]
