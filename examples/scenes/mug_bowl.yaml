# A mug with a handle and a bowl (meshes that collide as themselves: decomposed into convex
# parts) and a wooden block dropped beside them. Meshes: examples/scenes/make_meshes.py.
#   mjxgrasp scenes --check examples/scenes/mug_bowl.yaml
#   mjxgrasp run --scene examples/scenes/mug_bowl.yaml
description: a mug with a handle, a bowl and a block
table:
  color: [0.62, 0.47, 0.32]
objects:
  - name: mug
    mesh: meshes/mug.obj
    density: 2400            # stoneware
    friction: 0.6
    color: [0.16, 0.36, 0.72]
    pose: [-0.07, 0.03, -30]
  - name: bowl
    mesh: meshes/bowl.stl
    density: 2400
    friction: 0.6
    texture: meshes/speckle.png
    pose: [0.08, 0.02, 0]
  - name: block
    box: [0.05, 0.03, 0.04]
    mass: 0.04               # pine, 500 kg/m^3
    friction: 0.7
    color: [0.85, 0.68, 0.20]
    pose: drop
placement:
  seed: 0
  region: [0.40, 0.30]
