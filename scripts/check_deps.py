"""Every shared library that mjxgrasp, its tests and their tools load, and the package it comes
from: the check that the README's first line (scripts/install.sh) installs all of them.

Usage (in the environment of the README's first line, from the repository root):
  python scripts/check_deps.py                  # trace, classify, write the table, exit 1 on a gap
  python scripts/check_deps.py --no-browser     # without the Chromium step

What is traced. A child process (this interpreter, this script with --child) runs under the
dynamic linker's own trace (`LD_DEBUG=libs,files`, one file per process: every object ld.so
maps, at start-up, as a dependency or through dlopen, in that child and in every process it
starts) and, at its end, also lists its `/proc/self/maps`. The child
  1. imports every module of the package (`pkgutil.walk_packages(mjxgrasp)`),
  2. collects the test suite (`pytest --collect-only tests`: every test module is imported, and
     with it every test-only oracle: scikit-learn, scikit-image, dtw-python, dtaidistance,
     Open3D, hypothesis), or with `--pytest ARGS` runs those tests (`--pytest -q`: all),
  3. renders the cup scene offscreen (`vision.render.render_scene`, MUJOCO_GL=egl), draws a
     matplotlib PNG, runs OpenCV on it, jit-compiles and runs a JAX function, steps MuJoCo C
     through `mujoco.rollout` in threads, fits a plane with Open3D (as the tests do), repairs a
     holed mesh with MeshFix and decomposes it with CoACD (a scene file's mesh),
  4. runs the report test's browser step: `_chrome` of tests/report/test_report.py (headless
     Chromium, --dump-dom and --screenshot) on a page with an image,
  5. runs `git` (the report's provenance; tests/report/test_report.py makes a repository).

Where each library comes from (column `source`):
  venv      under the virtual environment: a wheel that `pip install -e ".[test]"` installed;
  python    the interpreter's own files, owned by no Debian package (a python:3.x image's or
            pyenv's build in its own prefix);
  install   a Debian package of scripts/debian-packages.txt (`install.sh` installs them, and
            python3 python3-venv where Python is missing);
  base      the baseline assumed on any Debian machine: the installed packages of `Priority:
            required` and their dependencies (what a fresh debian:12 / debian:13 image holds:
            debootstrap's minbase is that set, plus apt);
  install-dependency  a dependency of the install list (`apt-cache depends --recurse`: Depends
            and Pre-Depends, installed ones), which apt installs with it;
  python-runtime  a Debian package that the interpreter's own binaries link (`ldd` of the
            python executable, libpython and lib-dynload/*.so): the python:3.x images keep
            exactly these (their Dockerfile marks them manually installed); Debian's python3
            depends on them;
  MISSING   none of these: a fresh machine would lack it. The script then exits with 1.

Output: results/deps/shared_libraries.csv (one row per library: path, Debian package or wheel,
source, which processes loaded it) with its .meta.json, and a summary on stderr. Programs run
(chromium, git) are rows too (kind `program`).
"""

from __future__ import annotations

import argparse
import glob
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES_FILE = ROOT / "scripts" / "debian-packages.txt"
PROGRAMS = ("chromium", "git")


# -- the child: the work whose libraries are traced ------------------------------------------


def child(browser: bool, maps_out: str) -> None:
    import importlib
    import pkgutil

    sys.path.insert(0, str(ROOT))
    sys.path.insert(0, str(ROOT / "tests"))
    os.environ.setdefault("MUJOCO_GL", "egl")
    import mjxgrasp

    for mod in pkgutil.walk_packages(mjxgrasp.__path__, "mjxgrasp."):
        importlib.import_module(mod.name)
    import pytest

    run = os.environ.get("CHECK_DEPS_PYTEST")  # --pytest: run these tests, not only collect
    args = run.split("\x1f") if run else ["--collect-only", "-q", str(ROOT / "tests")]
    rc = pytest.main(["-p", "no:cacheprovider", *args])
    if rc != 0:
        raise SystemExit(f"check_deps: pytest {' '.join(args)} failed (exit {rc})")

    import cv2
    import jax
    import jax.numpy as jnp
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import mujoco
    import numpy as np
    from mujoco import rollout

    from mjxgrasp.vision.render import render_scene

    frame = render_scene("cup", width=64, height=48)[0]
    assert np.asarray(frame.left).std() > 0, "a blank rendering"
    tmp = Path(tempfile.mkdtemp(prefix="check_deps_"))
    fig = plt.figure(figsize=(2, 1.5))
    plt.imshow(frame.left)
    fig.savefig(tmp / "img.png")
    gray = cv2.cvtColor(cv2.imread(str(tmp / "img.png")), cv2.COLOR_BGR2GRAY)
    cv2.Canny(gray, 50, 150)
    jax.jit(lambda x: jnp.sin(x) @ x.T)(jnp.ones((8, 8))).block_until_ready()
    from mjxgrasp.sim import backend_c
    from mjxgrasp.sim.model import build_model

    sim = build_model("cup")
    datas = [mujoco.MjData(sim.mj_model) for _ in range(2)]
    state = np.stack([backend_c.initial_states(sim, _one_grasp(sim))[0]] * 2)
    rollout.rollout(sim.mj_model, datas, state, np.zeros((2, 5, sim.mj_model.nu)))
    import open3d as o3d

    pts = np.random.default_rng(0).normal(size=(200, 3)) * [1, 1, 0.01]
    o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts)).segment_plane(0.02, 3, 100)
    import trimesh  # a scene file's `repair: true` (MeshFix) and its CoACD decomposition

    from mjxgrasp.scene import meshes

    holed = trimesh.creation.box((0.05, 0.04, 0.03))
    holed = trimesh.Trimesh(holed.vertices, holed.faces[:-2])
    meshes.decompose(meshes.repair_mesh(holed, "check_deps")[0], cache=False)
    trace_dir = os.environ.get("CHECK_DEPS_TRACE")  # each program's processes: their own files
    if browser:
        import test_report

        if trace_dir:
            os.environ["LD_DEBUG_OUTPUT"] = os.path.join(trace_dir, "chromium")

        exe = test_report._chromium()
        (tmp / "page.html").write_text("<html><body><h1>check_deps</h1><img src='img.png'>"
                                       "</body></html>")
        url = (tmp / "page.html").as_uri()
        assert "check_deps" in test_report._chrome(exe, tmp / "profile", "--dump-dom", url)
        test_report._chrome(exe, tmp / "profile", f"--screenshot={tmp / 'shot.png'}",
                            "--window-size=400,300", url)
        assert (tmp / "shot.png").is_file()
    if trace_dir:
        os.environ["LD_DEBUG_OUTPUT"] = os.path.join(trace_dir, "git")
    subprocess.run(["git", "-C", str(ROOT), "log", "-1", "--format=%h"], check=True,
                   capture_output=True)
    shutil.rmtree(tmp, ignore_errors=True)
    Path(maps_out).write_text(Path("/proc/self/maps").read_text())


def _one_grasp(sim):
    from mjxgrasp.frames import make_grasps
    from mjxgrasp.types import EGA1

    return make_grasps([[0.3, 0.3, 0.2]], [[0, 0, -1.0]], [[1.0, 0, 0]], [EGA1], [0.04],
                       orthonormalize=True)


# -- tracing and classifying -----------------------------------------------------------------

_INIT = re.compile(r"^\s*\d+:\s+calling init: (\S+)")
_TRY = re.compile(r"^\s*\d+:\s+trying file=(\S+)")
_MAP = re.compile(r"^\s*\d+:\s+file=(\S+) \[\d+\];\s+generating link map")


def _mapped(lines):
    """The files ld.so mapped, from an LD_DEBUG=libs,files trace: a `generating link map`
    line names the object as asked for (a path, or a soname found by the last `trying file=`
    before it); `calling init` gives paths too. (Tried paths that do not exist are not mapped.)"""
    out, unresolved, tried = set(), set(), None
    for line in lines:
        if m := _TRY.match(line):
            tried = m.group(1)
        elif m := _MAP.match(line):
            name = m.group(1)
            if name.startswith("/"):
                out.add(name)
            elif tried is not None:
                out.add(tried)
            else:
                unresolved.add(name)
            tried = None
        elif m := _INIT.match(line):
            out.add(m.group(1))
    return out, unresolved


def trace(browser: bool, pytest_args=None) -> tuple[dict, dict]:
    """Run the child under LD_DEBUG; returns ({library path: {process names}}, {soname:
    {process names}} of objects named by soname only, never seen with a path)."""
    with tempfile.TemporaryDirectory(prefix="check_deps_ld_") as d:
        maps = os.path.join(d, "maps.txt")
        env = {**os.environ, "LD_DEBUG": "libs,files", "LD_DEBUG_OUTPUT": os.path.join(d, "python"),
               "CHECK_DEPS_TRACE": d, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
               "JAX_PLATFORMS": "cpu"}
        if pytest_args:
            env["CHECK_DEPS_PYTEST"] = "\x1f".join(pytest_args)
        argv = [sys.executable, __file__, "--child", "--maps", maps]
        r = subprocess.run(argv + ([] if browser else ["--no-browser"]), env=env,
                           stdout=subprocess.DEVNULL)
        if r.returncode != 0:
            raise SystemExit(f"check_deps: the traced work failed (exit {r.returncode}): "
                             "an import, the rendering or the browser; see above")
        paths: dict = defaultdict(set)
        names: dict = defaultdict(set)
        for f in glob.glob(os.path.join(d, "*.*")):
            who = os.path.basename(f).split(".")[0]  # python (and its helpers), chromium, git
            if who == "maps":
                continue
            found, unresolved = _mapped(Path(f).read_text(errors="replace").splitlines())
            for path in found:
                paths[os.path.normpath(path)].add(who)
            for name in unresolved:
                names[name].add(who)
        for line in Path(maps).read_text().splitlines():
            p = line.split()[-1] if len(line.split()) >= 6 else ""
            if p.startswith("/") and re.search(r"\.so(\.|$)", os.path.basename(p)):
                paths[os.path.normpath(p)].add("python")
    seen = {os.path.basename(p) for p in paths} | {os.path.basename(os.path.realpath(p))
                                                  for p in paths}
    return dict(paths), {n: w for n, w in names.items() if n not in seen}


def _twins(path: str) -> list[str]:
    """`path` and its merged-/usr twin (/lib = /usr/lib, /bin = /usr/bin)."""
    cands = [path]
    for a, b in (("/usr/lib/", "/lib/"), ("/lib/", "/usr/lib/"), ("/usr/bin/", "/bin/"),
                 ("/bin/", "/usr/bin/"), ("/lib64/", "/usr/lib64/"), ("/usr/lib64/", "/lib64/")):
        if path.startswith(a):
            cands.append(b + path[len(a):])
    return cands


def dpkg_owners(paths) -> dict[str, str]:
    """{path: the Debian package that owns it (or one of its `_twins`)}, one dpkg-query call."""
    paths = list(paths)
    cands = sorted({c for p in paths for c in _twins(p)})
    owner = {}
    if cands:
        r = subprocess.run(["dpkg-query", "-S", *cands], capture_output=True, text=True)
        for line in r.stdout.splitlines():
            pkgs, _, owned = line.partition(": ")
            if owned.strip() in cands and "diversion" not in pkgs:
                owner.setdefault(owned.strip(), pkgs.split(",")[0].split(":")[0].strip())
    return {p: o for p in paths if (o := next((owner[c] for c in _twins(p) if c in owner),
                                              None))}


def dpkg_owner(path: str) -> str | None:
    return dpkg_owners([path]).get(path)


def installed_closure(roots) -> set[str]:
    """`roots` and their installed Depends / Pre-Depends, recursively."""
    roots = [r for r in roots if _installed(r)]
    if not roots:
        return set()
    r = subprocess.run(["apt-cache", "depends", "--recurse", "--installed", "--no-recommends",
                        "--no-suggests", "--no-conflicts", "--no-breaks", "--no-replaces",
                        "--no-enhances", *roots], capture_output=True, text=True, check=True)
    out = set()
    for line in r.stdout.splitlines():
        name = line.split(":", 1)[-1].strip() if ":" in line and line.startswith(" ") else line
        name = name.strip().strip("<>").split(":")[0]
        if name and " " not in name:
            out.add(name)
    return out


def _installed(pkg: str) -> bool:
    r = subprocess.run(["dpkg-query", "-W", "-f=${Status}", pkg], capture_output=True, text=True)
    return "install ok installed" in r.stdout


def install_list() -> list[str]:
    out = []
    for line in PACKAGES_FILE.read_text().splitlines():
        name = line.split("#", 1)[0].strip()
        if name:
            out.append(name)
    return out


def required_packages() -> list[str]:
    r = subprocess.run(["dpkg-query", "-W", "-f=${Package} ${Priority} ${Status}\n"],
                       capture_output=True, text=True, check=True)
    rows = [line.split(" ", 2) for line in r.stdout.splitlines()]
    return [w[0] for w in rows if len(w) == 3 and w[1] == "required" and "ok installed" in w[2]]


def python_runtime() -> tuple[set[str], str]:
    """(Debian packages the interpreter's own binaries link, the interpreter's prefix)."""
    prefix = os.path.realpath(sys.base_prefix)
    files = [os.path.realpath(sys.executable)]
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    files += glob.glob(os.path.join(libdir, "libpython3*.so*"))
    dynload = sysconfig.get_config_var("DESTSHARED") or ""
    # as the python:3.x images' Dockerfile: every binary of the build but tkinter's
    files += [f for f in glob.glob(os.path.join(dynload, "*.so")) if "tkinter" not in f]
    libs = set()
    for f in files:
        r = subprocess.run(["ldd", f], capture_output=True, text=True)
        for line in r.stdout.splitlines():
            if "=>" in line and "/" in line.split("=>", 1)[1]:
                libs.add(line.split("=>", 1)[1].split()[0])
    pkgs = set(dpkg_owners(libs).values())
    if (p := dpkg_owner(os.path.realpath(sys.executable))) is not None:
        pkgs |= installed_closure([p])
    return pkgs, prefix


def classify(paths: dict, programs: dict):
    """Rows for the table, and the rows that a fresh machine would lack."""
    venv = os.path.realpath(sys.prefix)
    listed = install_list()
    install = installed_closure(listed + ["python3", "python3-venv"])
    base = installed_closure(required_packages())
    py_pkgs, py_prefix = python_runtime()
    rows, missing = [], []
    owners = dpkg_owners([*paths, *programs, *(os.path.realpath(p) for p in paths)])
    allowed = set(listed) | base | install | py_pkgs
    for kind, items in (("library", paths), ("program", programs)):
        for path in sorted(items):
            real = os.path.realpath(path)
            pkg, note = owners.get(path) or owners.get(real), ""
            if owners.get(real) not in (None, pkg) and pkg not in allowed \
                    and owners[real] in allowed:
                # an unversioned -dev symlink (libOpenGL.so -> libOpenGL.so.0.0.0): where it is
                # missing, the loaders try libX.so.N (PyOpenGL does); count the target's package
                pkg, note = owners[real], f"through {os.path.basename(path)} of {pkg}"
            if pkg is None and real.startswith(venv + os.sep) and venv != py_prefix:
                parts = Path(real).relative_to(venv).parts
                top = parts[parts.index("site-packages") + 1] if "site-packages" in parts else parts[0]
                pkg, source = f"wheel:{top}", "venv"
            elif pkg is None and real.startswith(py_prefix + os.sep):
                pkg, source = "python", "python"
            elif pkg is None:
                pkg, source = "", "MISSING"
            elif pkg in listed:
                source = "install"
            elif pkg in base:
                source = "base"
            elif pkg in install:
                source = "install-dependency"
            elif pkg in py_pkgs:
                source = "python-runtime"
            else:
                source = "MISSING"
            row = dict(kind=kind, path=path, package=pkg, source=source,
                       loaded_by=" ".join(sorted(items[path])), note=note)
            rows.append(row)
            if source == "MISSING":
                missing.append(row)
    return rows, missing, listed


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--no-browser", action="store_true", help="skip the Chromium step")
    ap.add_argument("--out", default=str(ROOT / "results" / "deps" / "shared_libraries.csv"))
    ap.add_argument("--pytest", nargs=argparse.REMAINDER, metavar="ARGS",
                    help="run these pytest arguments in the traced process instead of only "
                         "collecting the tests (e.g. --pytest -q: the whole suite)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--maps", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(not args.no_browser, args.maps)
        return 0
    for tool in ("dpkg-query", "apt-cache", "ldd"):
        if shutil.which(tool) is None:
            raise SystemExit(f"check_deps: needs {tool} (a Debian machine)")
    paths, unresolved = trace(not args.no_browser, args.pytest)
    programs = {shutil.which(p): {p} for p in PROGRAMS
                if shutil.which(p) and (p != "chromium" or not args.no_browser)}
    for p in PROGRAMS:
        if shutil.which(p) is None and (p != "chromium" or not args.no_browser):
            raise SystemExit(f"check_deps: program {p} not found")
    rows, missing, listed = classify(paths, programs)
    sys.path.insert(0, str(ROOT))
    from mjxgrasp.results import write_csv, write_meta

    write_csv(args.out, rows, ["kind", "path", "package", "source", "loaded_by", "note"])
    write_meta(args.out, {"browser": not args.no_browser, "pytest": args.pytest,
                          "install_list": listed,
                          "unresolved_sonames": sorted(unresolved)})
    used = {r["package"] for r in rows}
    by = defaultdict(set)
    for r in rows:
        by[r["source"]].add(r["package"])
    say = lambda s: print(s, file=sys.stderr)  # noqa: E731
    say(f"check_deps: {sum(r['kind'] == 'library' for r in rows)} shared libraries and "
        f"{len(programs)} programs -> {args.out}")
    for source in ("install", "install-dependency", "base", "python-runtime", "python", "venv"):
        say(f"  {source:15s} {len(by[source]):3d} packages")
    unused = [p for p in listed if p not in used]
    if unused:
        say(f"  listed packages no traced file comes from directly (their dependencies may): "
            f"{', '.join(unused)}")
    if unresolved:
        say(f"  named but never mapped with a path: {', '.join(sorted(unresolved))}")
    if missing:
        for r in missing:
            say(f"  MISSING {r['path']} ({r['package'] or 'no Debian package'}; loaded by "
                f"{r['loaded_by']})")
        say(f"check_deps: {len(missing)} file(s) come from packages that scripts/install.sh "
            "does not install: add them to scripts/debian-packages.txt")
        return 1
    say("check_deps: every traced file comes from the install list, its dependencies, the "
        "Python wheels or the baseline")
    return 0


if __name__ == "__main__":
    sys.exit(main())
