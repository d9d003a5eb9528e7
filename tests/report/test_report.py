"""`mjxgrasp report`: a tiny results folder -> report.html, opened in headless Chromium.

The folder is written here with the columns of `pipelines.erg.table1_rows`, `table2_rows` and
`outcome_rows`: the cup scene, two seeds, two cue combinations. Its pictured run (seed 0, gr)
holds two hand-made cup grasps of known outcome (a rim pinch, R_g; an EGA3 into the wall,
R_fe), whose poses its outcome rows carry, so two small images are rendered from the rows
alone and nothing is regenerated.
Chromium is required (Debian's `chromium`, installed by .ci/run): without it the test fails.
"""

import csv
import shutil
import subprocess
from html.parser import HTMLParser

import matplotlib.image as mpimg
import numpy as np
import pytest
from tests.helpers import cli_fails, hand_cases

from mjxgrasp import cli
from mjxgrasp.erg.cues import CUES
from mjxgrasp.pipelines.erg import paper_reference
from mjxgrasp.stats import wilson
from mjxgrasp.frames import make_grasps
from mjxgrasp.report import pictures, tables
from mjxgrasp.sim.model import build_model
from mjxgrasp.types import CODE_NAMES, EGA_NAMES, EXECUTED_CODES

CASES = ("rim pinch EGA1", "EGA3 into the wall")  # R_g (held), R_fe


def _table1_row(seed, cues, outcomes, pairs):
    codes = [o["code"] for o in outcomes]
    ex = [c for c in codes if c != "not_run"]
    rg = sum(c == "R_g" for c in codes)
    held = sum(o["held"] for o in outcomes)
    ref = paper_reference().get(("cup", cues), {})
    row = dict(scene="cup", seed=seed, cues=cues, backend="c", pairs=pairs,
               hypotheses=len(outcomes), executed=len(ex), success_rg=rg, success_held=held,
               lifted=sum(o["lifted"] for o in outcomes), pairs_success_rg=min(rg, pairs),
               pairs_success_held=min(held, pairs))
    for name, k, n in (("rg", rg, len(ex)), ("held", held, len(ex)),
                       ("pairs_rg", row["pairs_success_rg"], pairs),
                       ("pairs_held", row["pairs_success_held"], pairs)):
        lo, hi = wilson(k, n)
        row.update({f"rate_{name}": k / n, f"rate_{name}_lo": lo, f"rate_{name}_hi": hi})
    row.update(best_ega="EGA1", best_ega_pairs_rg=row["pairs_success_rg"],
               paper_success=ref.get("success", ""), paper_tested=ref.get("tested", ""),
               paper_rate=ref["success"] / ref["tested"] if ref.get("tested") else "")
    for c in EXECUTED_CODES:
        row[f"n_{CODE_NAMES[c]}"] = codes.count(CODE_NAMES[c])
    return row


POSE = ("x", "y", "z", "roll", "pitch", "yaw", "delta", "nx", "ny", "nz", "ax", "ay", "az")


def _outcome(cues, i, j, ega, code, held, g=None, k=0):
    """An outcome row as `pipelines.erg.outcome_rows` writes it; the pose that of grasp k of g (the
    pictured run's), else a placeholder."""
    pose = (dict(zip(POSE, (*g.position[k], *g.rpy[k], g.delta[k], *g.approach[k],
                            *g.normal[k]))) if g is not None else
            dict(zip(POSE, (0.3, 0.3, 0.1, 0, 0, 0, 0.04, 0, 0, 1, 0, 1, 0))))
    return dict(scene="cup", cues=cues, pair_i=i, pair_j=j, ega=ega, code=code, held=held,
                lifted=held, opening=0.01, object=0 if held else -1,
                **{c: repr(float(v)) for c, v in pose.items()})


def _write(path, rows):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    d = tmp_path_factory.mktemp("erg")
    sim = build_model("cup")
    cases = [c for c in hand_cases(sim) if c[0] in CASES]
    g = make_grasps([c[1] for c in cases], [c[2] for c in cases], [c[3] for c in cases],
                    [c[4] for c in cases], [c[5] for c in cases], pair_i=[3, 3], pair_j=[9, 9],
                    orthonormalize=True)
    names = [EGA_NAMES[int(e)] for e in g.ega]
    # runs in the order erg_tables.py appends them: seed 0 (gr, gr+pl), then seed 1 (gr)
    runs = [(0, "gr", [_outcome("gr", 3, 9, names[0], "R_g", True, g, 0),
                       _outcome("gr", 3, 9, names[1], "R_fe", False, g, 1)], 1),
            (0, "gr+pl", [_outcome("gr+pl", 3, 9, "EGA1", "R_g", True)], 1),
            (1, "gr", [_outcome("gr", 2, 5, "EGA2", "R_fh", False),
                       _outcome("gr", 2, 5, "EGA5", "R_g", False),
                       _outcome("gr", 4, 6, "EGA4", "R_fc", False)], 2)]
    _write(d / "outcomes.csv", [o for _, _, outs, _ in runs for o in outs])
    _write(d / "table1.csv", [_table1_row(s, c, outs, p) for s, c, outs, p in runs])
    _write(d / "table2.csv", [dict(scene="cup", seed=s, n_primitives=174 + s, cues=c,
                                   pairs=100 // (k + 1), hypotheses=800 // (k + 1),
                                   paper_hypotheses=paper_reference()[("cup", c)]["hypotheses"])
                              for s in (0, 1) for k, c in enumerate(CUES)])
    return d


def _chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.fail("chromium not found: the report test needs it; install it with "
                    "`apt-get install -y chromium` (.ci/run does)")
    return exe


def _chrome(exe, profile, *args):
    r = subprocess.run([exe, "--headless", "--no-sandbox", "--disable-gpu",
                        f"--user-data-dir={profile}", *args], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout


class _Dom(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tables, self.images, self.text = [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self.tables.append(a.get("id"))
        elif tag == "img":
            self.images.append(a.get("src"))

    def handle_data(self, data):
        self.text.append(data)


def test_report_in_chromium(results, capsys, tmp_path):
    exe = _chromium()
    d = results
    rc = cli.main(["report", str(d), "--size", "160x120"])
    err = capsys.readouterr().err
    assert rc == 0, err
    assert f"wrote {d / 'report.html'}" in err
    url = (d / "report.html").as_uri()

    dom = _Dom()
    dom.feed(_chrome(exe, tmp_path / "profile", "--dump-dom", url))
    text = " ".join(dom.text)
    assert {"table1", "codes", "table2", "ega", "seeds"} <= set(dom.tables)
    assert "17/66" in text and "14/37" in text  # the paper's Table I cells for the cup
    assert "172,224" in text  # the paper's Table II, cup, no grouping
    assert "2/3 = 67%" in text  # cup gr per pair R_g pooled over the two seeds (1 + 1 of 3)
    grasp_imgs = [s for s in dom.images if "/grasp_" in s]
    assert len(grasp_imgs) == 2  # seed 0, gr: one R_g, one R_fe
    assert "EGA1 R_g" in text and "EGA3 R_fe" in text and "recorded" not in text
    assert {"report/rates.png", "report/counts.png", "report/ega.png",
            "report/seeds.png"} <= set(dom.images)
    for src in dom.images:
        assert not src.startswith(("/", "http", "file:")), src  # relative links only
        img = mpimg.imread(d / src)
        assert img.ndim == 3 and img.shape[0] > 16 and img.std() > 0.02, src
    assert mpimg.imread(d / grasp_imgs[0]).shape[:2] == (120, 2 * 160 + 4)

    shot = tmp_path / "shot.png"
    _chrome(exe, tmp_path / "profile", f"--screenshot={shot}", "--window-size=1000,1600", url)
    img = mpimg.imread(shot)[..., :3]
    assert img.shape[:2] == (1600, 1000)
    assert img.std() > 0.05 and (img.min(axis=-1) < 0.9).mean() > 0.05  # not a blank page


def test_missing_and_old_tables(results, tmp_path, capsys):
    d = results
    assert cli.main(["report", str(tmp_path), "--no-images"]) == 2
    err = capsys.readouterr().err
    assert "table1.csv" in err and "table2.csv" in err and "outcomes.csv" in err
    for name in ("table2.csv", "outcomes.csv"):
        shutil.copy(d / name, tmp_path / name)
    _write(tmp_path / "table1.csv", [dict(scene="cup", seed=0, cues="gr", pairs=1)])
    assert cli.main(["report", str(tmp_path), "--no-images"]) == 2
    err = capsys.readouterr().err
    assert "lacks columns" in err and "rate_pairs_rg" in err
    assert not (tmp_path / "report.html").exists()
    assert cli.main(["report", str(d), "--size", "12x12"]) == 2


def test_blocks_and_choice(results):
    d = results
    res = tables.load_results(d)
    blocks, unresolved = tables.outcome_blocks(res.outcomes, res.table1)
    assert not unresolved
    assert blocks[("cup", 0, "gr")] == [0, 1] and blocks[("cup", 1, "gr")] == [3, 4, 5]
    assert blocks[("cup", 0, "gr+pl")] == [2]
    assert pictures.choose_run("cup", blocks, res.outcomes) == (0, "gr")
    # a torn or doubled run: the rows no longer add up to table1's counts
    _, unresolved = tables.outcome_blocks(res.outcomes + res.outcomes[:1], res.table1)
    assert "cup" in unresolved
    codes = ["R_fe", "R_g", "R_fl", "R_g", "R_fe"]
    assert pictures.choose_examples(codes, [False, False, False, True, False]) == [3, 0, 2]
    assert pictures.choose_examples(codes, [False] * 5) == [1, 0, 2]
    s = {(r["scene"], r["cues"]): r for r in tables.table1_summary(res.table1)}
    gr = s[("cup", "gr")]
    assert gr["pairs"] == 3 and gr["pairs_success_rg"] == 2 and gr["seeds"] == [0, 1]
    np.testing.assert_allclose(gr["rate_pairs_rg_mean"], 0.75)  # seeds 1/1 and 1/2


def test_two_backends_need_a_choice(results, tmp_path, capsys):
    d = results
    rows = tables.read_table(d / "table1.csv", ())
    for name in ("table2.csv", "outcomes.csv"):
        shutil.copy(d / name, tmp_path / name)
    _write(tmp_path / "table1.csv", rows + [dict(r, backend="mjx") for r in rows])
    assert cli.main(["report", str(tmp_path), "--no-images"]) == 2
    assert "--backend" in capsys.readouterr().err
    assert cli.main(["report", str(tmp_path), "--no-images", "--backend", "mjx"]) == 0
    assert (tmp_path / "report.html").is_file()


def test_pictures_need_rows_that_carry_their_grasps(results, tmp_path):
    """outcomes.csv rows without the pose columns (an older file): no pictures, and the page
    says why; nothing is regenerated."""
    for name in ("table1.csv", "table2.csv"):
        shutil.copy(results / name, tmp_path / name)
    rows = tables.read_table(results / "outcomes.csv", ())
    _write(tmp_path / "outcomes.csv", [{k: v for k, v in r.items() if k not in POSE}
                                       for r in rows])
    figs, notes = pictures.grasp_figures(tables.load_results(tmp_path), (64, 48))
    assert figs == [] and "no pictures" in notes[0] and "pose columns" in notes[0]


def _git(cwd, *args):
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True,
                          text=True).stdout.strip()


def test_out_elsewhere_leaves_the_results_folder_alone(results, tmp_path, capsys):
    d = results
    src = tmp_path / "erg"
    shutil.copytree(d, src, ignore=shutil.ignore_patterns("report*"))
    before = sorted(p.name for p in src.iterdir())
    page = tmp_path / "pages" / "mine.html"
    page.parent.mkdir()
    assert cli.main(["report", str(src), "--no-images", "--out", str(page)]) == 0
    assert f"wrote {page}" in capsys.readouterr().err
    assert sorted(p.name for p in src.iterdir()) == before
    dom = _Dom()
    dom.feed(page.read_text())
    assert "mine/rates.png" in dom.images and (tmp_path / "pages" / "mine" / "rates.png").is_file()
    cli_fails(capsys, ["report", str(src), "--no-images", "--out", tmp_path / "p.txt"],
              "--out", ".html")


def test_an_earlier_report_is_replaced_with_a_note(results, tmp_path, capsys):
    """The first report says nothing of replacing; a second one at the same --out names the
    page and the figures' folder it replaces, before any work; a file of the user's own in
    that folder is left as it was."""
    d = results
    src = tmp_path / "erg"
    shutil.copytree(d, src, ignore=shutil.ignore_patterns("report*"))
    page = tmp_path / "mine.html"
    assert cli.main(["report", str(src), "--no-images", "--out", str(page)]) == 0
    assert "replac" not in capsys.readouterr().err
    figs = sorted(p.name for p in (tmp_path / "mine").iterdir())
    (tmp_path / "mine" / "notes.txt").write_text("mine")
    assert cli.main(["report", str(src), "--no-images", "--out", str(page)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("note: replacing an earlier report: ") and str(page) in err[0]
    assert f"{tmp_path / 'mine'}" in err[0] and f"({len(figs) + 1} file(s) there now" in err[0]
    assert (tmp_path / "mine" / "notes.txt").read_text() == "mine"


def test_tracked_report_is_kept_unless_forced_and_says_where_it_comes_from(results, tmp_path,
                                                                           capsys):
    """In a git repository: the default page over a committed report.html is refused (exit 2,
    naming --force and --out, the page untouched); --force rewrites it, and its provenance names
    the commit that holds the tables, the commit recorded in table1.meta.json and the code's."""
    d = results
    repo = tmp_path / "repo"
    src = repo / "erg"
    shutil.copytree(d, src, ignore=shutil.ignore_patterns("report*"))
    (src / "table1.meta.json").write_text(
        '{"runs": [{"argv": ["experiments/erg_tables.py", "--fresh"], "time_utc": "T0", '
        '"git": {"commit": "0123456789abcdef", "dirty": false}}]}')
    (src / "report.html").write_text("committed page\n")
    _git(repo, "init", "-q")
    _git(repo, "add", ".")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "results")
    head = _git(repo, "rev-parse", "--short", "HEAD")
    cli_fails(capsys, ["report", src, "--no-images"], "--out", "--force", "tracked by git")
    assert (src / "report.html").read_text() == "committed page\n"
    assert not (src / "report").exists()
    assert cli.main(["report", str(src), "--no-images", "--force"]) == 0
    capsys.readouterr()
    text = " ".join(_text_of(src / "report.html").split())
    assert "at commit 0123456789" in text and "experiments/erg_tables.py --fresh" in text
    assert f"as committed in {head}" in text and "uncommitted" not in text.split("Drawn")[0]
    assert "Drawn by mjxgrasp report, code at commit" in text
    (src / "table1.csv").write_text((src / "table1.csv").read_text() + "\n")
    assert cli.main(["report", str(src), "--no-images", "--out", str(tmp_path / "r.html")]) == 0
    assert "The tables have uncommitted changes" in _text_of(tmp_path / "r.html")


def _text_of(page):
    dom = _Dom()
    dom.feed(page.read_text())
    return " ".join(dom.text)
