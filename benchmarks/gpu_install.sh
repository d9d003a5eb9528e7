#!/usr/bin/env bash
# On the GPU machine, after the four staged parts reached /tmp/w (benchmarks/gpu_stage.sh):
# join warp-lang's wheel, check it, install everything into /tmp/site.
set -euo pipefail
cd /tmp/w
wheel=$(cat WHEEL)
cat warp.part0 warp.part1 warp.part2 warp.part3 > "$wheel"
sha256sum -c "$wheel.sha256"
python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade \
  --target /tmp/site /tmp/w/*.whl
echo "installed into /tmp/site: $(ls /tmp/site | grep -c dist-info) distributions"
