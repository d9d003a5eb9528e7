"""The README's two lines are what CI runs, and the dependency check reads the linker's trace
right (scripts/install.sh, scripts/check_deps.py; the check itself runs on demand, its table is
results/deps/shared_libraries.csv)."""

import importlib.util
import re

from tests.helpers import ROOT


def _check_deps():
    spec = importlib.util.spec_from_file_location("check_deps", ROOT / "scripts" / "check_deps.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_ci_runs_the_readme_lines():
    block = re.search(r"```bash\n(.*?)```", (ROOT / "README.md").read_text(), re.S).group(1)
    readme = block.strip().splitlines()
    assert len(readme) == 2 and readme[0].startswith("scripts/install.sh && ")
    assert "mjxgrasp run --scene cup" in readme[0] and readme[1] == "python -m pytest -q"
    ci = [line for line in (ROOT / ".ci" / "run").read_text().splitlines()
          if line and not line.startswith(("#", "set ", "cd "))]
    assert ci == readme


def test_install_list_and_trace_parsing():
    cd = _check_deps()
    listed = cd.install_list()
    assert {"libusb-1.0-0", "chromium", "libegl1"} <= set(listed)
    assert all(re.fullmatch(r"[a-z0-9][a-z0-9.+-]+", p) for p in listed), listed
    install = (ROOT / "scripts" / "install.sh").read_text()
    assert "debian-packages.txt" in install and "sudo" in install
    # a soname found through the cache, a path dlopen-ed, a path tried that does not exist
    trace = """\
     7:	file=libusb-1.0.so.0 [0];  needed by /x/pybind.so [0]
     7:	find library=libusb-1.0.so.0 [0]; searching
     7:	 search cache=/etc/ld.so.cache
     7:	  trying file=/lib/x86_64-linux-gnu/libusb-1.0.so.0
     7:	file=libusb-1.0.so.0 [0];  generating link map
     7:	file=/usr/lib/x86_64-linux-gnu/dri/tls/swrast_dri.so [0];  dynamically loaded by /y [0]
     7:	file=/usr/lib/x86_64-linux-gnu/dri/swrast_dri.so [0];  dynamically loaded by /y [0]
     7:	file=/usr/lib/x86_64-linux-gnu/dri/swrast_dri.so [0];  generating link map
     7:	calling init: /lib/x86_64-linux-gnu/libc.so.6
"""
    found, unresolved = cd._mapped(trace.splitlines())
    assert found == {"/lib/x86_64-linux-gnu/libusb-1.0.so.0",
                     "/usr/lib/x86_64-linux-gnu/dri/swrast_dri.so",
                     "/lib/x86_64-linux-gnu/libc.so.6"}
    assert not unresolved
    assert cd._twins("/lib/x86_64-linux-gnu/libc.so.6") == [
        "/lib/x86_64-linux-gnu/libc.so.6", "/usr/lib/x86_64-linux-gnu/libc.so.6"]
