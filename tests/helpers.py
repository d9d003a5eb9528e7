"""Helpers the tests share that are not fixtures: functions of their arguments (a generator, a
compiled scene, a spec) and assertion helpers. Fixtures are in the `conftest.py` files.

- `random_primitives`: random primitive sets from a seeded numpy Generator.
- `hand_cases` / `grasps_of`: hand-built cup grasps whose outcome is known from the physics of
  the case (a rim pinch holds the cup, closing on air ends fully closed, ...).
- `cli_fails`: a command fails as a user's mistake should (exit 2, one line, no traceback).
- `textured_table`: a scene spec whose table has a wood-grain texture.
- `read_rows`: a CSV file's rows as dicts; `free_port`: a free TCP port on localhost.
- `ROOT`: the repository's root; `DATA`: tests/data/ (the tests' own input files).
"""

import csv
import os
import socket
import tempfile
from pathlib import Path

import numpy as np

from mjxgrasp.frames import make_grasps
from mjxgrasp.io import make_primitives
from mjxgrasp.sim.fixtures import object_boxes
from mjxgrasp.types import EGA1, EGA2, EGA3, EGA4, EGA5, R_FC, R_FE, R_FH, R_FL, R_FT, R_G

ROOT = Path(__file__).resolve().parents[1]  # the repository
DATA = ROOT / "tests" / "data"
MJX_CHUNK = 16  # one compiled MJX shape shared by the rollout, backend and CLI tests
DOWN = (0.0, 0.0, -1.0)


def random_primitives(rng: np.random.Generator, n: int, extent: float = 0.2, k: int = 0,
                      viewpoint=(0.0, 0.0, 1.0)):
    """n random primitives in a cube of half-size `extent` m, random unit directions, random
    2D parents in a 640 x 480 image, random colours; neighbors (n, k) random or -1."""
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    nb = rng.integers(-1, n, size=(n, k)) if k else None
    return make_primitives(
        position=rng.uniform(-extent, extent, (n, 3)), direction=d,
        phase=rng.uniform(-np.pi, np.pi, n), color=rng.random((n, 3, 3)),
        xy=rng.uniform(0, 640, (n, 2)) * [1.0, 0.75], theta=rng.uniform(0, np.pi, n),
        neighbors=nb, viewpoint=viewpoint)


def hand_cases(sim):
    """Cup grasps: (name, position, approach, normal, ega, delta, expected code, expected
    `lifted`: the cup ends lifted in the gripper, whatever the code).

    The cup (8 cm, 4 mm wall, 9.5 cm high) stands at the origin, yaw -30 deg, handle along +x;
    `u` points away from the handle.
    """
    (lo, hi), = object_boxes(sim)
    top = hi[2]
    ang = np.radians(150.0)  # away from the handle (cup yaw -30 deg, handle along +x)
    u = np.array([np.cos(ang), np.sin(ang), 0.0])
    tangent = np.array([-u[1], u[0], 0.0])
    rim = 0.038 * u + [0, 0, top]
    air = np.array([0.25, 0.25, 0.15])
    side_air = np.array([-0.25, 0.2, 0.08])
    return [
        ("rim pinch EGA1", rim, DOWN, tangent, EGA1, 0.04, R_G, True),
        ("inverted EGA2 in the cup", [0, 0, top - 0.005], DOWN, tangent, EGA2, 0.0, R_G, True),
        # fingers along the tangent: clear of the handle
        ("wide EGA5 around the cup", [0, 0, top - 0.02], DOWN, u, EGA5, 0.10, R_G, True),
        # a pinch that starts 10 cm open across the 8 cm cup halts on the walls, wider than
        # Delta_min: the paper's R_ft, although the squeezed cup is physically lifted
        ("EGA1 across the whole cup", [0, 0, top - 0.02], DOWN, u, EGA1, 0.10, R_FT, True),
        ("EGA3 into the wall", 0.038 * u + [0, 0, top / 2], -u, [0, 0, 1.0], EGA3, 0.04, R_FE,
         False),
        ("EGA2 in empty air", air, DOWN, [1.0, 0, 0], EGA2, 0.0, R_FH, False),
        ("EGA4 beside nothing", side_air, [1.0, 0, 0], [0, 1.0, 0], EGA4, 0.0, R_FC, False),
        ("EGA5 closing on nothing", air, DOWN, [0, 1.0, 0], EGA5, 0.10, R_FL, False),
        ("EGA1 on air", air, DOWN, [0, 1.0, 0], EGA1, 0.04, R_FL, False),
        # approaching horizontally 8 mm under the rim, with the centre p on the wall: the
        # fingertips (which reach past p) run into the wall before the target pose
        ("EGA3 pinch on the rim from the side", 0.038 * u + [0, 0, top - 0.008], -u,
         [0, 0, 1.0], EGA3, 0.04, R_FE, False),
    ]


def grasps_of(cases):
    return make_grasps([c[1] for c in cases], [c[2] for c in cases], [c[3] for c in cases],
                       [c[4] for c in cases], [c[5] for c in cases], orthonormalize=True)


def cli_fails(capsys, argv, *fragments) -> str:
    """Run `mjxgrasp argv`: exit status 2 and one line on stderr, no traceback, naming every
    fragment (case-insensitive). Returns the message."""
    from mjxgrasp import cli

    rc = cli.main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    for f in fragments:
        assert f.lower() in err.lower(), err
    return err


def textured_table(spec):
    """`spec` with a wood-grain texture on its table plane (a table whose texture makes edges,
    which segmentation and the table fit must not take for an object). Returns `spec`."""
    import mujoco

    spec.add_texture(name="grain", type=mujoco.mjtTexture.mjTEXTURE_2D,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_FLAT, mark=mujoco.mjtMark.mjMARK_RANDOM,
                     random=0.3, rgb1=[0.6, 0.45, 0.3], rgb2=[0.6, 0.45, 0.3],
                     markrgb=[0.35, 0.25, 0.15], width=512, height=512)
    mat = spec.add_material(name="table_mat", texrepeat=[4, 4])
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grain"
    for g in spec.geoms:
        if g.name == "table":
            g.material, g.rgba = "table_mat", [1, 1, 1, 1]
    return spec


def read_rows(path) -> list[dict]:
    """The rows of the CSV file `path`, as dicts of strings."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# the mesh tests' decomposition cache, shared by the test files and their worker processes
# (tests/scene/conftest.py points MJXGRASP_CACHE at it)
SHARED_CACHE = os.path.join(tempfile.gettempdir(), "mjxgrasp_test_cache")
