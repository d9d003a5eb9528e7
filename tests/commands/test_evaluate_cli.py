"""`mjxgrasp evaluate`: rows, resumability (limit then full, torn partial file), bad input."""

import os

import numpy as np
import pytest
from tests.helpers import MJX_CHUNK, grasps_of, hand_cases, read_rows

from mjxgrasp import cli, io
from mjxgrasp.sim.fixtures import mixed_grasps, object_boxes
from mjxgrasp.sim.model import build_model
from mjxgrasp.types import CODE_NAMES, concat


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    sim = build_model("cup")
    g = concat([grasps_of(hand_cases(sim)), mixed_grasps(object_boxes(sim), 10, seed=5)])
    g.valid[12] = False
    d = tmp_path_factory.mktemp("evaluate")
    path = d / "H.csv"
    io.save_grasps_csv(path, g)
    return sim, d, path, g, hand_cases(sim)


def _evaluate(*extra):
    return cli.main(["evaluate", "--scene", "cup", "--no-progress", *map(str, extra)])


def test_limit_then_full_no_duplicates(files):
    sim, d, h, g, _ = files
    out = d / "R_c.csv"
    assert _evaluate("--grasps", h, "--out", out, "--backend", "c", "--limit", 7, "--chunk", 4) == 0
    first = read_rows(out)
    assert [int(r["row"]) for r in first] == list(range(7))
    assert not os.path.exists(str(out) + ".partial")
    assert _evaluate("--grasps", h, "--out", out, "--backend", "c", "--chunk", 4) == 0
    full = read_rows(out)
    assert [int(r["row"]) for r in full] == list(range(g.m))
    assert full[:7] == first
    assert full[12]["code"] == "not_run" and full[12]["held"] == "0"
    assert {r["code"] for r in full} <= set(CODE_NAMES.values())
    # input columns round-trip
    np.testing.assert_allclose([float(r["x"]) for r in full], g.position[:, 0], atol=1e-8)
    # a complete file is not recomputed
    mtime = os.path.getmtime(out)
    assert _evaluate("--grasps", h, "--out", out, "--backend", "c") == 0
    assert os.path.getmtime(out) == mtime


def test_resume_from_torn_partial(files):
    sim, d, h, g, _ = files
    ref = d / "R_ref.csv"
    assert _evaluate("--grasps", h, "--out", ref, "--backend", "c", "--chunk", 5) == 0
    lines = open(ref).read().split("\n")
    out = d / "R_torn.csv"
    # as if killed while writing row 6: header, rows 0-5, half of row 6
    with open(str(out) + ".partial", "w") as f:
        f.write("\n".join(lines[:7]) + "\n" + lines[7][: len(lines[7]) // 2])
    assert _evaluate("--grasps", h, "--out", out, "--backend", "c", "--chunk", 5) == 0
    assert open(out).read() == open(ref).read()
    assert not os.path.exists(str(out) + ".partial")


def test_other_grasps_refused(files, capsys):
    sim, d, h, g, _ = files
    out = d / "R_other.csv"
    assert _evaluate("--grasps", h, "--out", out, "--backend", "c", "--limit", 3) == 0
    g2 = type(g)(**{**g.__dict__, "position": g.position + [0.01, 0, 0]})
    h2 = d / "H2.csv"
    io.save_grasps_csv(h2, g2)
    assert _evaluate("--grasps", h2, "--out", out, "--backend", "c") == 2
    assert "other grasps" in capsys.readouterr().err


def test_mjx_backend_matches_expected_codes(files):
    sim, d, h, g, cases = files
    out = d / "R_mjx.csv"
    assert _evaluate("--grasps", h, "--out", out, "--backend", "mjx", "--chunk", MJX_CHUNK,
                     "--limit", len(cases)) == 0
    rows = read_rows(out)
    for r, (name, *_, code, held) in zip(rows, cases):
        if code is not None:
            assert r["code"] == CODE_NAMES[code], name
        if held is not None:
            assert r["lifted"] == str(int(held)), name
            assert r["held"] == str(int(held and r["code"] == "R_g")), name
    assert rows[0]["object"] == "cup"


def _write_bad(d, name, edit):
    src = open(d / "H.csv").read().split("\n")
    head = src[0].split(",")
    src[2] = edit(head, src[2].split(","))
    path = d / name
    path.write_text("\n".join(src))
    return path


@pytest.mark.parametrize("kind,message", [
    ("nan", "NaN"),
    ("skew", "orthogonal"),
    ("columns", "missing columns"),
    ("scene", "unknown scene"),
])
def test_bad_input(files, capsys, kind, message):
    sim, d, h, g, _ = files
    scene = "cup"
    if kind == "nan":
        path = _write_bad(d, "nan.csv", lambda hd, c: ",".join(c[:3] + ["nan"] + c[4:]))
    elif kind == "skew":
        path = _write_bad(d, "skew.csv", lambda hd, c: ",".join(
            c[: hd.index("ax")] + ["0.6", "0.0", "0.8"] + c[hd.index("az") + 1:]))
    elif kind == "columns":
        path = d / "cols.csv"
        path.write_text("a,b\n1,2\n")
    else:
        path, scene = h, "no_such_scene"
    rc = cli.main(["evaluate", "--scene", scene, "--grasps", str(path), "--out",
                   str(d / f"R_{kind}.csv"), "--backend", "c", "--no-progress"])
    assert rc == 2
    err = capsys.readouterr().err
    assert message.lower() in err.lower(), err
    assert not os.path.exists(d / f"R_{kind}.csv")


def test_show_writes_png(files, capsys):
    import matplotlib.image as mpimg

    sim, d, h, g, _ = files
    out = d / "grasp.png"
    rc = cli.main(["show", "--scene", "cup", "--grasps", str(h), "--row", "0", "--out", str(out),
                   "--size", "160x120"])
    assert rc == 0, capsys.readouterr().err
    img = mpimg.imread(out)
    assert img.ndim == 3 and img.shape[1] >= 2 * 160 and img.shape[0] >= 120
    left, right = img[:, : img.shape[1] // 2], img[:, img.shape[1] // 2:]
    assert left.std() > 0.05 and right.std() > 0.05  # rendered, not blank
    assert "R_g" in capsys.readouterr().err  # the rim pinch, executed in C
    assert cli.main(["show", "--scene", "cup", "--grasps", str(h), "--row", "999",
                     "--out", str(out)]) == 2
    assert cli.main(["show", "--scene", "cup", "--grasps", str(h), "--row", "12",
                     "--out", str(out)]) == 2  # valid == 0


def test_grasps_of_another_scene_refused(files, capsys):
    """A grasp CSV that records its scene runs only there (and at its seed), unless
    --any-scene; the refusal is one line naming both scenes, and nothing is written."""
    from tests.helpers import cli_fails

    sim, d, h, g, _ = files
    stamped = d / "H_cup.csv"
    io.save_grasps_csv(stamped, g, scene="cup", seed=0)
    for scene, seed, flag in (("plate", 0, "--scene"), ("cup", 2, "--seed")):
        out = d / f"R_{scene}{seed}.csv"
        cli_fails(capsys, ["evaluate", "--scene", scene, "--seed", seed, "--grasps", stamped,
                           "--out", out, "--backend", "c", "--no-progress"],
                  flag, "'cup' seed 0", f"'{scene}' seed {seed}", "--any-scene")
        assert not os.path.exists(out) and not os.path.exists(str(out) + ".partial")
    cli_fails(capsys, ["show", "--scene", "plate", "--grasps", stamped, "--row", 0,
                       "--out", d / "plate.png"], "--scene", "cup", "plate")
    assert not os.path.exists(d / "plate.png")
    out = d / "R_any.csv"
    assert cli.main(["evaluate", "--scene", "plate", "--grasps", str(stamped), "--out", str(out),
                     "--backend", "c", "--no-progress", "--limit", "2", "--any-scene"]) == 0
    assert len(read_rows(out)) == 2
    # the scene line changes nothing else: the same rows as from the file without it
    for path, name in ((stamped, "R_stamped.csv"), (h, "R_plain.csv")):
        assert _evaluate("--grasps", path, "--out", d / name, "--backend", "c", "--limit", 3) == 0
    assert read_rows(d / "R_stamped.csv") == read_rows(d / "R_plain.csv")
