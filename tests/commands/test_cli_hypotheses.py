"""`mjxgrasp hypotheses` end to end on a synthetic primitive set."""

import numpy as np

from mjxgrasp import io
from mjxgrasp.cli import main
from mjxgrasp.config import default_config
from mjxgrasp.erg import cues as H, egas as ega
from mjxgrasp.vision import synthetic


def test_count_only_and_csv_out(tmp_path, capsys):
    prims = synthetic.scene("box", seed=5)
    npz = tmp_path / "p.npz"
    io.save_primitives(npz, prims)
    assert main(["hypotheses", "--primitives", str(npz), "--count-only", "--set", "cop_min=0.95"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0] == "cues,pairs,hypotheses"
    rows = [(c, int(p), int(h)) for c, p, h in (l.split(",") for l in lines[1:])]
    cfg = default_config().replace(cop_min=0.95)
    assert rows == H.count_table(io.load_primitives(npz), cfg)
    assert [r[0] for r in rows] == list(H.CUES)

    out = tmp_path / "h.csv"
    assert main(["hypotheses", "--primitives", str(npz), "--cues", "pl+gr", "--out", str(out),
                 "--set", "cop_min=0.95"]) == 0
    g = io.load_grasps_csv(out)
    pairs = dict((c, p) for c, p, _ in rows)["gr+pl"]
    assert g.m == 8 * pairs > 0
    np.testing.assert_array_equal(g.ega[:8], ega.EGA_ORDER)
    ref = H.generate(io.load_primitives(npz), "gr+pl", cfg)
    np.testing.assert_array_equal(g.pair_i, ref.pair_i)
    np.testing.assert_allclose(g.position, ref.position, atol=1e-7)


def test_synthetic_source_and_errors(tmp_path, capsys):
    out = tmp_path / "h.csv"
    assert main(["hypotheses", "--synthetic", "cup", "--cues", "gr", "--out", str(out)]) == 0
    assert io.load_grasps_csv(out).m % 8 == 0
    capsys.readouterr()
    assert main(["hypotheses", "--synthetic", "cup", "--cues", "gr+foo", "--out", str(out)]) == 2
    assert "unknown cues 'gr+foo'" in capsys.readouterr().err
    assert main(["hypotheses", "--synthetic", "cup", "--count-only", "--set", "cop_min"]) == 2
    assert "NAME=VALUE" in capsys.readouterr().err
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"nope")
    assert main(["hypotheses", "--primitives", str(bad), "--count-only"]) == 2
    assert "malformed .npz" in capsys.readouterr().err
