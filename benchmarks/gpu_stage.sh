#!/usr/bin/env bash
# Stage the GPU machine's wheels in four carry folders, .dw1 .. .dw4 (git-ignored), each small
# enough to travel with the working tree (64 MiB a call in all): the machine's image has JAX
# but no MuJoCo and no MuJoCo Warp, and warp-lang's wheel alone is ~149 MB.
#   .dw1: mujoco, mujoco-mjx, optax, trimesh, ... (no viewer, no OpenGL: the benchmarks render
#         nothing) and the first part of warp-lang; .dw2, .dw3: parts; .dw4: the last part and
#         mujoco-warp.
# On the machine, four calls right after one another (the machine keeps /tmp while warm):
#   1  carry .dw1: mkdir -p /tmp/w && cp .dw1/* /tmp/w/
#   2  carry .dw2: cp .dw2/* /tmp/w/          3  carry .dw3: cp .dw3/* /tmp/w/
#   4  carry .dw4: cp .dw4/* /tmp/w/ && bash benchmarks/gpu_install.sh
# after which every command starts with: . benchmarks/gpu_env.sh
# Usage (from the project root):  bash benchmarks/gpu_stage.sh
set -euo pipefail
cd "$(git rev-parse --show-toplevel)"
for p in /.dw1/ /.dw2/ /.dw3/ /.dw4/; do
  grep -qx "$p" .git/info/exclude 2>/dev/null || echo "$p" >> .git/info/exclude
done
tmp=$(mktemp -d)
dl() { python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 \
  --implementation cp --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 \
  --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 -d "$tmp" "$@" 2>/dev/null; }
dl mujoco==4.0.1 mujoco-core==4.0.1 mujoco-mjx==3.17.0 trimesh absl-py etils \
   importlib_resources zipp optax chex toolz warp-lang==1.18.0 mujoco-warp==4.1.0
rm -rf .dw1 .dw2 .dw3 .dw4 && mkdir .dw1 .dw2 .dw3 .dw4
wheel=$(basename "$tmp"/warp_lang-*.whl)
(cd "$tmp" && sha256sum "$wheel" > "$wheel.sha256")
size=$(stat -c %s "$tmp/$wheel")
mv "$tmp"/mujoco_warp-*.whl .dw4/
mv "$tmp/$wheel.sha256" .dw4/
small=$(du -cb "$tmp"/*.whl | tail -1 | cut -f1)
small=$((small - size))
# every call carries the same amount: (small wheels + warp + mujoco-warp) / 4
mjw=$(du -cb .dw4/*.whl | tail -1 | cut -f1)
per=$(( (small + size + mjw) / 4 + 1 ))
first=$((per - small))
head -c "$first" "$tmp/$wheel" > .dw1/warp.part0
rest=$((size - first))
tail -c "$rest" "$tmp/$wheel" | split -b "$per" -d -a 1 - "$tmp/warp.part"
mv "$tmp/warp.part0" .dw2/warp.part1
mv "$tmp/warp.part1" .dw3/warp.part2
mv "$tmp/warp.part2" .dw4/warp.part3
for f in "$tmp"/*.whl; do [ "$(basename "$f")" = "$wheel" ] || mv "$f" .dw1/; done
echo "$wheel" > .dw4/WHEEL
rm -rf "$tmp"
du -sh .dw1 .dw2 .dw3 .dw4
