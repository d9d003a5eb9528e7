"""The held-out scene generator of issue 27 (`mjxgrasp.scene.generated`): the split, the
scene files (each loads and compiles), determinism, and the ground-truth faces against a
geometric oracle (a box's six faces from its drawn size and pose alone)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from mjxgrasp.scene import generated as G
from mjxgrasp.scene.catalogue import build_scene


def _compiled(seed, folder):
    path = G.write_scene(seed, folder)
    model = build_scene(str(path)).compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return path, model, data


def test_the_split_is_fixed_disjoint_and_balanced():
    assert set(G.DESIGN_SEEDS).isdisjoint(G.EVAL_SEEDS)
    assert len(G.DESIGN_SEEDS) == 60 and len(G.EVAL_SEEDS) == 90
    for seeds in (G.DESIGN_SEEDS, G.EVAL_SEEDS):
        kinds = [G.scene_spec(s).kind for s in seeds]
        assert {k: kinds.count(k) for k in G.KINDS} == {k: len(seeds) // 3 for k in G.KINDS}
    assert G.split_of(3) == "design" and G.split_of(1003) == "evaluation"


def test_a_scene_is_a_function_of_its_seed(tmp_path):
    assert G.scene_spec(7) == G.scene_spec(7)
    assert G.scene_spec(7) != G.scene_spec(8)
    a = G.write_scene(7, tmp_path / "a").read_text()
    b = G.write_scene(7, tmp_path / "b").read_text()
    assert a == b


@pytest.mark.parametrize("seed", [0, 1, 2, 1000, 1001, 1002])  # box, cylinder, prism each
def test_every_kind_writes_a_scene_file_that_compiles(tmp_path, seed):
    spec = G.scene_spec(seed)
    path, model, data = _compiled(seed, tmp_path)
    assert path.name == f"heldout_{seed}.yaml"
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "obj_" + G.TARGET)
    assert body >= 0
    assert np.allclose(data.xpos[body][:2], spec.xy, atol=1e-6)
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(model.nbody)]
    assert sum(n.startswith("obj_distractor_") for n in names if n) == len(spec.distractors)
    G.apply_lighting(model, spec)
    assert np.allclose(model.vis.headlight.ambient, spec.light["ambient"])
    faces = G.target_faces(model, data, spec.kind)
    assert faces and all(f.normal[2] > -0.9 for f in faces)
    if spec.kind == "cylinder":  # its top only
        assert len(faces) == 1 and faces[0].normal[2] > 0.99
        assert math.isclose(faces[0].area, math.pi * spec.dims["radius"] ** 2, rel_tol=0.05)
    if spec.kind == "prism":  # two ends and two slants (the base is on the table)
        assert len(faces) == 4


@pytest.mark.parametrize("seed", [0, 3, 6])
def test_a_box_has_its_six_faces_from_its_size_and_pose(tmp_path, seed):
    """Oracle: a box of full sizes (sx, sy, sz) at (x, y) with yaw psi resting on the table has
    outward normals +-Rz(psi) e_x, +-Rz(psi) e_y, +-e_z, offsets n . c + s/2 with c = (x, y,
    sz / 2 + 1 mm), areas the products of the other two sizes."""
    spec = G.scene_spec(seed)
    assert spec.kind == "box"
    _, model, data = _compiled(seed, tmp_path)
    sx, sy, sz = spec.dims["size"]
    psi = math.radians(spec.yaw)
    ex = np.array([math.cos(psi), math.sin(psi), 0.0])
    ey = np.array([-math.sin(psi), math.cos(psi), 0.0])
    ez = np.array([0.0, 0.0, 1.0])
    c = np.array([spec.xy[0], spec.xy[1], sz / 2 + 1e-3])
    oracle = [(s * e, half, area) for e, half, area in
              ((ex, sx / 2, sy * sz), (ey, sy / 2, sx * sz), (ez, sz / 2, sx * sy))
              for s in (1, -1)]
    faces = G.target_faces(model, data, "box", bottom=True)
    assert len(faces) == 6
    for n, half, area in oracle:
        match = [f for f in faces if f.normal @ n > math.cos(math.radians(0.5))]
        assert len(match) == 1, n
        f = match[0]
        assert abs(f.offset - (n @ c + half)) < 1e-4
        assert math.isclose(f.area, area, rel_tol=1e-3)
        assert np.allclose(f.polygon @ f.normal, f.offset, atol=1e-6)  # corners on the face
    no_bottom = G.target_faces(model, data, "box")
    assert len(no_bottom) == 5 and all(f.normal[2] > -0.5 for f in no_bottom)
