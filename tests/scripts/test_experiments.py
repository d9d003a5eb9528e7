"""The experiment scripts' table writers, on the cup (C backend): what they write is what the
library computed, a rerun resumes instead of duplicating, and a meta file sits beside it."""

import csv
import json
import runpy

import pytest
from tests.helpers import ROOT, read_rows



def _main(script):
    return runpy.run_path(str(ROOT / "experiments" / script))["main"]


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    out = tmp_path_factory.mktemp("erg")
    assert _main("erg_tables.py")(["--scenes", "cup", "--backend", "c", "--out-dir", str(out)]) == 0
    return out


def test_erg_tables_rows_match_their_outcomes(tables):
    from mjxgrasp.erg.cues import TABLE1_CUES

    t1, t2, oc = (read_rows(tables / f) for f in ("table1.csv", "table2.csv", "outcomes.csv"))
    assert {r["cues"] for r in t1} == set(TABLE1_CUES)
    assert len(t2) == 8 and all(r["scene"] == "cup" for r in t1 + t2)
    for r in t1:
        mine = [o for o in oc if o["cues"] == r["cues"]]
        assert int(r["hypotheses"]) == len(mine) == 8 * int(r["pairs"])
        assert int(r["success_rg"]) == sum(o["code"] == "R_g" for o in mine)
        assert int(r["success_held"]) == sum(o["held"] == "True" for o in mine)
        assert int(r["paper_tested"]) > 0 and float(r["rate_pairs_rg_lo"]) <= float(r["rate_pairs_rg"]) <= float(r["rate_pairs_rg_hi"])
    meta = json.loads((tables / "table1.meta.json").read_text())
    assert meta["runs"][-1]["config"]["backend"] == "c"
    assert meta["runs"][-1]["versions"]["mujoco"]


def test_erg_tables_rerun_skips_finished_scenes(tables, capsys):
    before = (tables / "table1.csv").read_text()
    assert _main("erg_tables.py")(["--scenes", "cup", "--backend", "c",
                                   "--out-dir", str(tables)]) == 0
    assert "already in" in capsys.readouterr().out
    assert (tables / "table1.csv").read_text() == before


def test_threshold_sweep_looks_up_the_right_grasps(tmp_path):
    """The sweep's lookup into a full-run archive equals generating each cue combination's
    hypotheses directly and finding them in the archive by (pair_i, pair_j, ega, position)."""
    import numpy as np

    from mjxgrasp.erg import cues
    from mjxgrasp.erg.cues import CUES
    from mjxgrasp.pipelines.erg import ErgRun, load_full, save_full
    from mjxgrasp.types import Outcomes
    from mjxgrasp.vision import synthetic

    prims = synthetic.scene("cup", seed=1)
    none = cues.generate(prims, "none")
    rng = np.random.default_rng(0)
    code = rng.choice([0, 1, 2], none.m, p=[0.3, 0.6, 0.1])
    held = (code == 0) & (rng.random(none.m) < 0.7)
    out = Outcomes(code=code, held=held, lifted=held, rise=np.zeros(none.m),
                   opening=np.zeros(none.m), object_index=np.full(none.m, -1),
                   executed=np.ones(none.m, bool), steps=np.full(none.m, 150))
    run = ErgRun(scene="cup", seed=0, primitives=prims, counts=[], grasps={"none": none},
                 outcomes={"none": out}, backend="c")
    save_full(tmp_path / "cup.s0.npz", run)
    assert load_full(tmp_path / "cup.s0.npz")["primitives"].n == prims.n
    csv_out = tmp_path / "sweep.csv"
    sweep = _main("threshold_sweep.py")
    assert sweep(["--scenes", "cup", "--param", "cop_min", "--values", "0.5", "0.95",
                  "--full-dir", str(tmp_path), "--out", str(csv_out)]) == 0
    rows = read_rows(csv_out)
    assert len(rows) == 2 * len(CUES) and (tmp_path / "sweep.png").exists()
    key = {(int(a), int(b), int(e), tuple(np.round(p, 7))): k for k, (a, b, e, p) in
           enumerate(zip(none.pair_i, none.pair_j, none.ega, none.position))}
    for r in rows:
        cfg = cues.default_config().replace(cop_min=float(r["value"]))
        g = cues.generate(prims, r["cues"], cfg)
        idx = [key[(int(a), int(b), int(e), tuple(np.round(p, 7)))]
               for a, b, e, p in zip(g.pair_i, g.pair_j, g.ega, g.position)]
        assert int(r["hypotheses"]) == g.m
        assert int(r["success_rg"]) == int((code[idx] == 0).sum())
        assert int(r["held"]) == int(held[idx].sum())
    pl = {float(r["value"]): int(r["pairs"]) for r in rows if r["cues"] == "pl"}
    assert pl[0.5] >= pl[0.95]  # a stricter co-planarity threshold keeps fewer pairs
    # the tables of the archive under other thresholds (erg_tables --from-full) count the same
    from mjxgrasp.pipelines.erg import run_from_full, table1_rows

    cfg = cues.default_config().replace(cop_min=0.95)
    t1 = {r["cues"]: r for r in table1_rows(run_from_full(tmp_path / "cup.s0.npz", cfg))}
    for r in rows:
        if float(r["value"]) == 0.95:
            assert t1[r["cues"]]["hypotheses"] == int(r["hypotheses"])
            assert t1[r["cues"]]["success_rg"] == int(r["success_rg"])


def test_erg_variation_summary_and_paired_steps(tmp_path):
    """Mean/sd per cell and the paired gr -> gr+pl+col step, against NumPy on made-up tables."""
    import numpy as np

    cols = ["scene", "seed", "cues", "rate_rg", "rate_held", "rate_pairs_rg"]
    rates = {0: (0.10, 0.15), 1: (0.20, 0.22), 2: (0.12, 0.10)}  # seed: (gr, gr+pl+col)

    def write(path, seeds):
        with open(path, "w", newline="") as f:
            w = csv.DictWriter(f, cols)
            w.writeheader()
            for s in seeds:
                for cues, r in zip(("gr", "gr+pl+col"), rates[s]):
                    w.writerow(dict(scene="cup", seed=s, cues=cues, rate_rg=r, rate_held=r / 2,
                                    rate_pairs_rg=2 * r))
                w.writerow(dict(scene="cup", seed=s, cues="none", rate_rg="", rate_held="",
                                rate_pairs_rg=""))  # not executed: no cell

    write(tmp_path / "t0.csv", [0])
    write(tmp_path / "t1.csv", [1, 2])
    assert _main("erg_variation.py")(["--seed0", str(tmp_path / "t0.csv"), "--seeds-table",
                                      str(tmp_path / "t1.csv"), "--out-dir", str(tmp_path)]) == 0
    summary = {r["cues"]: r for r in read_rows(tmp_path / "summary.csv")}
    assert set(summary) == {"gr", "gr+pl+col"}
    gr = np.array([rates[s][0] for s in range(3)])
    assert float(summary["gr"]["rate_rg_mean"]) == pytest.approx(gr.mean(), abs=1e-4)
    assert float(summary["gr"]["rate_rg_sd"]) == pytest.approx(gr.std(ddof=1), abs=1e-4)
    assert float(summary["gr"]["rate_pairs_rg_max"]) == pytest.approx(2 * gr.max(), abs=1e-4)
    (step,) = [r for r in read_rows(tmp_path / "steps.csv") if r["step"] == "gr -> gr+pl+col"]
    d = np.array([b - a for a, b in rates.values()])
    assert float(step["diff_rg_mean"]) == pytest.approx(d.mean(), abs=1e-4)
    assert int(step["positive_seeds"]) == int((d > 0).sum()) == 2
    assert "diff_rg_mean_old" not in step  # no old tables beside the tables
    # the grouped rows of the rule before (table1_old.csv beside both tables): *_old columns
    for name, seeds in (("a", [0]), ("b", [1, 2])):
        (tmp_path / name).mkdir()
        write(tmp_path / name / "table1.csv", seeds)
    rates.update({0: (0.30, 0.10), 1: (0.30, 0.20), 2: (0.30, 0.40)})
    write(tmp_path / "a" / "table1_old.csv", [0])
    write(tmp_path / "b" / "table1_old.csv", [1, 2])
    assert _main("erg_variation.py")(["--seed0", str(tmp_path / "a" / "table1.csv"),
                                      "--seeds-table", str(tmp_path / "b" / "table1.csv"),
                                      "--out-dir", str(tmp_path / "b")]) == 0
    (step,) = [r for r in read_rows(tmp_path / "b" / "steps.csv") if r["step"] == "gr -> gr+pl+col"]
    assert float(step["diff_rg_mean"]) == pytest.approx(d.mean(), abs=1e-4)
    assert float(step["diff_rg_mean_old"]) == pytest.approx((-0.2 - 0.1 + 0.1) / 3, abs=1e-4)
    assert int(step["positive_seeds_old"]) == 1
    gr = {r["cues"]: r for r in read_rows(tmp_path / "b" / "summary.csv")}["gr"]
    assert float(gr["rate_rg_mean_old"]) == pytest.approx(0.30, abs=1e-4)
    assert _main("erg_variation.py")(["--seed0", str(tmp_path / "missing.csv")]) == 2


def _synthetic_archive(path, seed=0):
    """A full-run archive of the synthetic cup with random outcomes (no physics)."""
    import numpy as np

    from mjxgrasp.erg import cues
    from mjxgrasp.pipelines.erg import ErgRun, save_full
    from mjxgrasp.types import Outcomes
    from mjxgrasp.vision import synthetic

    prims = synthetic.scene("cup", seed=1)
    none = cues.generate(prims, "none")
    rng = np.random.default_rng(seed)
    code = rng.choice([0, 1, 2], none.m, p=[0.3, 0.6, 0.1])
    held = (code == 0) & (rng.random(none.m) < 0.7)
    out = Outcomes(code=code, held=held, lifted=held, rise=np.zeros(none.m),
                   opening=np.zeros(none.m), object_index=np.full(none.m, -1),
                   executed=np.ones(none.m, bool), steps=np.full(none.m, 150))
    save_full(path, ErgRun(scene="cup", seed=0, primitives=prims, counts=[],
                           grasps={"none": none}, outcomes={"none": out}, backend="c"))
    return prims, none, code, held


def test_from_full_tables_of_both_rules_and_loud_gaps(tmp_path, capsys):
    """--from-full: table1.csv (current rule) and table1_old.csv (the old cue score) count the
    outcomes of each rule's representatives, found by (pair, EGA) in the archive; an archive
    where a selected hypothesis was never executed is an error, not a smaller table."""
    import numpy as np

    from mjxgrasp.erg import cues
    from mjxgrasp.erg.cues import TABLE1_CUES
    from mjxgrasp.pipelines.erg import load_full

    (tmp_path / "full").mkdir()
    path = tmp_path / "full" / "cup.s0.npz"
    prims, none, code, held = _synthetic_archive(path)
    key = {(int(a), int(b), int(e)): k for k, (a, b, e) in
           enumerate(zip(none.pair_i, none.pair_j, none.ega))}
    args = ["--from-full", "--scenes", "cup", "--out-dir", str(tmp_path)]
    assert _main("erg_tables.py")(args) == 0
    for name, rule in (("table1.csv", "centre"), ("table1_old.csv", "cue_score")):
        rows = {r["cues"]: r for r in read_rows(tmp_path / name)}
        assert set(TABLE1_CUES) <= set(rows)
        for c in TABLE1_CUES:
            g = cues.generate(prims, c, representative=rule)
            idx = [key[(int(a), int(b), int(e))] for a, b, e in zip(g.pair_i, g.pair_j, g.ega)]
            assert rows[c]["representative"] == rule
            assert int(rows[c]["hypotheses"]) == g.m > 0
            assert int(rows[c]["success_rg"]) == int((code[idx] == 0).sum())
            assert int(rows[c]["success_held"]) == int(held[idx].sum())
    new = {r["cues"]: r for r in read_rows(tmp_path / "table1.csv")}
    old = {r["cues"]: r for r in read_rows(tmp_path / "table1_old.csv")}
    assert any(new[c]["success_rg"] != old[c]["success_rg"] for c in TABLE1_CUES)
    # a hole in the archive where the gr representative sits
    d = load_full(path)
    g = cues.generate(prims, "gr")
    hole = key[(int(g.pair_i[0]), int(g.pair_j[0]), int(g.ega[0]))]
    z = dict(np.load(path))
    z["code"] = z["code"].copy()
    z["code"][hole] = -1
    np.savez_compressed(path, **z)
    assert d["primitives"].n == prims.n
    before = (tmp_path / "table1.csv").read_text()
    capsys.readouterr()
    assert _main("erg_tables.py")(args) == 2
    assert "never executed in the archive" in capsys.readouterr().err
    assert (tmp_path / "table1.csv").read_text() == before


@pytest.fixture(scope="module")
def old_tables(tmp_path_factory):
    """The cup's grouped tables under the rule before issue 18, executed (C backend)."""
    out = tmp_path_factory.mktemp("erg_old")
    assert _main("erg_tables.py")(["--scenes", "cup", "--backend", "c", "--representative",
                                   "cue_score", "--out-dir", str(out)]) == 0
    return out


@pytest.mark.slow
def test_regroup_equals_a_direct_run(tables, old_tables, tmp_path):
    """--regroup on the old rule's folder (reusing its outcomes, executing only the new
    hypotheses, re-executing some stored ones) gives the tables a direct run of the current
    rule gives, and keeps the old ones as table1_old / outcomes_old."""
    import shutil

    for f in ("table1.csv", "table2.csv", "outcomes.csv"):
        shutil.copy(old_tables / f, tmp_path / f)
    args = ["--regroup", "--scenes", "cup", "--seeds", "0", "--backend", "c", "--verify", "16",
            "--out-dir", str(tmp_path)]
    assert _main("erg_tables.py")(args) == 0
    keys = ("cues", "representative", "pairs", "hypotheses", "executed", "success_rg",
            "success_held", "pairs_success_rg", "best_ega", "n_R_fe")
    got, want = read_rows(tmp_path / "table1.csv"), read_rows(tables / "table1.csv")
    assert [{k: r[k] for k in keys} for r in got] == [{k: r[k] for k in keys} for r in want]
    # the object under the fingers too, except for the failures: --regroup stops those where
    # their code is decided (the C engine's early exit: R_fe at the first contact, the closing
    # failures at the dwell, before the lift), the direct run goes on
    cols = ("cues", "row", "pair_i", "pair_j", "ega", "code", "held", "object")
    pick = lambda r: {k: r[k] for k in cols if k != "object" or r["code"] == "R_g"}  # noqa: E731
    assert ([pick(r) for r in read_rows(tmp_path / "outcomes.csv")]
            == [pick(r) for r in read_rows(tables / "outcomes.csv")])
    old = read_rows(tmp_path / "table1_old.csv")
    assert ([r["success_rg"] for r in old]
            == [r["success_rg"] for r in read_rows(old_tables / "table1.csv")])
    assert {r["representative"] for r in old} == {"cue_score"}
    meta = json.loads((tmp_path / "table1.meta.json").read_text())["runs"][-1]["config"]
    assert meta["regroup"][0]["verified"] == 16 and meta["regroup"][0]["executed"] > 0
    # a second call reuses the folder's rollouts and writes the same table
    before = (tmp_path / "table1.csv").read_text()
    assert _main("erg_tables.py")(args) == 0
    assert (tmp_path / "table1.csv").read_text() == before
    assert _main("erg_tables.py")(args[:-1] + [str(tmp_path / "nowhere")]) == 2


def test_tip_extension_model_choice_and_bad_input(tmp_path, capsys):
    """The tip value moves the fingertips (and only for that build); the rule picks the most
    held over the selection scenes' gr rows, never an evaluation row; bad flags exit 2."""
    import mujoco
    import numpy as np

    mod = runpy.run_path(str(ROOT / "experiments" / "tip_extension.py"))
    from mjxgrasp.sim import gripper as G

    for tip in (0.0, 0.025):
        m = mod["model_with_tip"]("cup", 0, tip).mj_model
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "finger_l_geom")
        np.testing.assert_allclose(m.geom_pos[g][2] + m.geom_size[g][2], tip, atol=1e-12)
    assert G.TIP_EXT == 0.010
    rows = [dict(split=s, tip_ext=t, cues=c, hypotheses=100, executed=100, success_rg=rg,
                 held=h) for s, t, c, rg, h in (
        ("select", 0.0, "gr", 30, 10), ("select", 0.01, "gr", 20, 15),
        ("select", 0.02, "gr", 40, 12), ("select", 0.02, "gr+pl", 90, 90),
        ("evaluation", 0.0, "gr", 99, 99))]
    chosen = [r for r in mod["choose"](rows, 0.01) if r["chosen"]]
    assert [(r["split"], r["tip_ext"], r["cues"]) for r in chosen] == [("select", 0.01, "gr")]
    main = mod["main"]
    for bad, msg in ((["--tips", "0.2"], "--tips"), (["--seeds", "3"], "--seeds"),
                     (["--full-dir", str(tmp_path)], "no such archive")):
        assert main(bad + ["--out", str(tmp_path / "t.csv")]) == 2
        assert msg in capsys.readouterr().err
    assert not (tmp_path / "t.csv").exists()
