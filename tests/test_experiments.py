"""The experiment scripts' table writers, on the cup (C backend): what they write is what the
library computed, a rerun resumes instead of duplicating, and a meta file sits beside it."""

import csv
import json
import runpy
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _main(script):
    return runpy.run_path(str(ROOT / "experiments" / script))["main"]


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    out = tmp_path_factory.mktemp("erg")
    assert _main("erg_tables.py")(["--scenes", "cup", "--backend", "c", "--out-dir", str(out)]) == 0
    return out


def test_erg_tables_rows_match_their_outcomes(tables):
    t1, t2, oc = (_rows(tables / f) for f in ("table1.csv", "table2.csv", "outcomes.csv"))
    assert {r["cues"] for r in t1} == {"gr", "gr+pl", "gr+col", "gr+pl+col"}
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

    from mjxgrasp import synthetic
    from mjxgrasp.erg import cues
    from mjxgrasp.pipeline import ALL_CUES, ErgRun, load_full, save_full
    from mjxgrasp.types import Outcomes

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
    rows = _rows(csv_out)
    assert len(rows) == 2 * len(ALL_CUES) and (tmp_path / "sweep.png").exists()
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
    from mjxgrasp.pipeline import run_from_full, table1_rows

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
    summary = {r["cues"]: r for r in _rows(tmp_path / "summary.csv")}
    assert set(summary) == {"gr", "gr+pl+col"}
    gr = np.array([rates[s][0] for s in range(3)])
    assert float(summary["gr"]["rate_rg_mean"]) == pytest.approx(gr.mean(), abs=1e-4)
    assert float(summary["gr"]["rate_rg_sd"]) == pytest.approx(gr.std(ddof=1), abs=1e-4)
    assert float(summary["gr"]["rate_pairs_rg_max"]) == pytest.approx(2 * gr.max(), abs=1e-4)
    (step,) = [r for r in _rows(tmp_path / "steps.csv") if r["step"] == "gr -> gr+pl+col"]
    d = np.array([b - a for a, b in rates.values()])
    assert float(step["diff_rg_mean"]) == pytest.approx(d.mean(), abs=1e-4)
    assert int(step["positive_seeds"]) == int((d > 0).sum()) == 2
    assert _main("erg_variation.py")(["--seed0", str(tmp_path / "missing.csv")]) == 2
