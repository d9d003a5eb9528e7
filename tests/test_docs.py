"""The documentation: `docs/` builds with MkDocs in strict mode (a warning, a broken link or
anchor fails it), the README stays a short user's page whose links resolve, the pages name
files that exist (each results page its script and its results file), the code's citations of
docs/readings.md name sections that exist, and no tracked file names a path outside the
repository (a clone is complete)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import ROOT

DOCS = ROOT / "docs"
PAGES = sorted(DOCS.rglob("*.md"))
RESULT_PAGES = [p for p in PAGES if p.parent.name == "results" and p.name != "index.md"]

# paths that exist only on the machines the project was developed on (built up here so that
# this file does not match itself)
OUTSIDE = [re.escape(".." + "/shared"), re.escape("shared/" + "SPEC"), re.escape("shared/" + "STYLE"),
           re.escape("shared/" + "seeds"), re.escape("/" + "work/")]


def _tracked_text_files():
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True)
    for name in out.stdout.decode().split("\0"):
        path = ROOT / name
        if not name or not path.is_file():
            continue
        data = path.read_bytes()
        if b"\0" in data[:8192]:
            continue  # binary (.npz, .png)
        yield name, data.decode("utf-8", errors="replace")


def test_mkdocs_strict_build(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet",
                           "-f", str(ROOT / "mkdocs.yml"), "-d", str(tmp_path / "site")],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "WARNING" not in proc.stderr, proc.stderr
    for page in PAGES:  # every page is built (and listed in the nav: omitted_files warns)
        rel = page.relative_to(DOCS).with_suffix("")
        html = tmp_path / "site" / ("index.html" if rel.name == "index" and rel.parent == Path(".")
                                    else rel.parent / ("index.html" if rel.name == "index"
                                                       else rel.name + "/index.html"))
        assert html.is_file(), html


def test_readme_is_a_short_users_page():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 220
    for heading in ("## What it is", "## Quick start", "## Concepts", "## Documentation"):
        assert heading in text
    # the quick start: one bash block of three commands after the two lines
    quick = re.search(r"## Quick start\n\n```bash\n(.*?)```", text, re.S).group(1)
    assert len(quick.strip().splitlines()) == 3
    assert all(line.startswith("mjxgrasp ") for line in quick.strip().splitlines())


def test_readme_links_resolve():
    text = (ROOT / "README.md").read_text()
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    local = [link for link in links if "://" not in link]
    assert any(link.startswith("docs/") for link in local)
    for link in local:
        assert (ROOT / link).exists(), link


def test_pages_name_files_that_exist():
    pattern = re.compile(r"(?<![\w/.])((?:experiments|benchmarks|scripts|examples|tests|results|mjxgrasp)"
                         r"/[\w./-]*\w)")
    for page in PAGES + [ROOT / "README.md"]:
        text = re.sub(r"\]\([^)]*\)", "]", page.read_text())  # links: the build checks them
        for path in pattern.findall(text):
            if any(c in path for c in "<>*{}") or "." not in path.rsplit("/", 1)[-1]:
                continue  # a placeholder, a set of files, or a folder
            assert (ROOT / path).exists(), f"{page.relative_to(ROOT)} names {path}"


@pytest.mark.parametrize("page", RESULT_PAGES, ids=lambda p: p.name)
def test_each_results_page_says_its_script_and_file(page):
    text = page.read_text()
    source = re.search(r"^Source: (.*?)\n\n", text, re.S | re.M)
    assert source, f"{page.name}: no 'Source:' paragraph"
    source = source.group(1)
    assert re.search(r"(experiments|benchmarks)/\w+\.py", source), page.name
    assert re.search(r"results/[\w/.-]+", source), page.name


def test_no_dates_or_issue_numbers_in_prose():
    for page in PAGES + [ROOT / "README.md"]:
        text = page.read_text()
        assert not re.search(r"\b20\d\d-\d\d-\d\d", text), page
        assert not re.search(r"\bissues? #?\d+", text, re.I), page


def test_code_cites_readings_sections_that_exist():
    sections = set(re.findall(r"^## (\d+)\. ", (DOCS / "readings.md").read_text(), re.M))
    assert sections == {str(i) for i in range(1, 10)}
    cited = 0
    for name, text in _tracked_text_files():
        if not name.endswith((".py", ".sh", ".md")):
            continue
        for numbers in re.findall(r"docs/readings\.md\s+secs?\.\s+(\d(?:(?:, | and )\d)*)", text):
            for n in re.findall(r"\d+", numbers):
                assert n in sections, f"{name} cites docs/readings.md sec. {n}"
                cited += 1
    assert cited >= 30  # the code's docstrings cite it throughout


def test_no_tracked_file_names_a_path_outside_the_repository():
    bad = []
    for name, text in _tracked_text_files():
        for pattern in OUTSIDE:
            # results/: machine-written provenance (a run's absolute output paths, the
            # linker's trace) records where a run happened, not a file a reader must find
            if name.startswith("results/") and pattern == OUTSIDE[-1]:
                continue
            for m in re.finditer(pattern, text):
                line = text.count("\n", 0, m.start()) + 1
                bad.append(f"{name}:{line}")
    assert not bad, bad
