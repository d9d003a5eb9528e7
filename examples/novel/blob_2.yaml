# Novel objects (examples/novel/make_objects.py; do not edit, run it again).
description: "novel object: blob_2 (blob)"
objects:
  - name: blob_2
    mesh: meshes/blob_2.obj
    density: 1000
    friction: 0.7
    color: [0.9, 0.8, 0.55]
    pose: drop
placement:
  seed: 0
  region: [0.3, 0.24]
