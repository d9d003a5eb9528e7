#!/usr/bin/env bash
# Install everything mjxgrasp and its tests need on a fresh Debian (12 or 13) machine:
# the Debian packages of scripts/debian-packages.txt (through sudo unless root; Python 3 and
# its venv module too where missing), then a virtual environment (.venv, or $VENV) holding the
# package, editable, with its test extra and the MuJoCo Warp engine (extra warp, ~400 MB:
# its tests run on Warp's CPU device). Packages already installed are not touched.
#
# The README's first line:  scripts/install.sh && . .venv/bin/activate && mjxgrasp run --scene cup
set -euo pipefail
cd "$(dirname "$0")/.."
venv=${VENV:-.venv}

as_root() {
  if [ "$(id -u)" -eq 0 ]; then
    "$@"
  elif command -v sudo >/dev/null; then
    sudo "$@"
  else
    echo "install.sh: need root or sudo for: $*" >&2
    exit 1
  fi
}

pkgs=$(sed 's/#.*//' scripts/debian-packages.txt | xargs)
if ! command -v python3 >/dev/null; then
  pkgs="$pkgs python3 python3-venv"
elif ! python3 -c 'import ensurepip, venv' 2>/dev/null; then
  pkgs="$pkgs python3-venv"  # Debian's python3 keeps venv's pip bootstrap there
fi
missing=""
for p in $pkgs; do
  dpkg-query -W -f='${Status}\n' "$p" 2>/dev/null | grep -q 'install ok installed' \
    || missing="$missing $p"
done
if [ -n "$missing" ]; then
  echo "install.sh: installing Debian packages:$missing" >&2
  as_root apt-get update -qq
  as_root env DEBIAN_FRONTEND=noninteractive \
    apt-get install -y -qq --no-install-recommends $missing >/dev/null
fi

python3 -m venv "$venv"
"$venv/bin/python" -m pip install -q --upgrade pip
"$venv/bin/python" -m pip install -q -e ".[test,warp]"
echo "install.sh: done; activate the environment with: . $venv/bin/activate" >&2
