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


def test_threshold_sweep_counts_follow_the_threshold(tmp_path):
    out = tmp_path / "sweep.csv"
    assert _main("threshold_sweep.py")(["--scenes", "cup", "--param", "cop_min",
                                        "--values", "0.5", "0.9", "--out", str(out)]) == 0
    rows = _rows(out)
    pl = {float(r["value"]): int(r["pairs"]) for r in rows if r["cues"] == "pl"}
    none = {float(r["value"]): int(r["pairs"]) for r in rows if r["cues"] == "none"}
    assert pl[0.5] >= pl[0.9] > 0  # a stricter co-planarity threshold keeps fewer pairs
    assert none[0.5] == none[0.9]  # "none" does not depend on it
    assert (tmp_path / "sweep.meta.json").exists()
