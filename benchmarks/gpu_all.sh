#!/usr/bin/env bash
# Every GPU-machine benchmark in one device call (results under $OUT; commit what comes back).
# Each rollout batch size runs in its own process, so a run cut short keeps the finished rows.
#   usage (device tool): <wheel install line>; GIT_COMMIT=<sha> bash benchmarks/gpu_all.sh
set -u
: "${OUT:?OUT must be set}"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
python3 benchmarks/relations.py --out "$OUT/relations.csv" --chunk 4096 2>&1 | grep -v warp
first=1
for b in ${BATCHES:-4096 16384 65536}; do
  extra=(); [ $first = 1 ] || extra=(--append); first=0
  timeout "${ROLL_TIMEOUT:-200}" python3 benchmarks/rollouts.py --batches "$b" --c-grasps "${C_GRASPS:-2048}" \
    --out "$OUT/rollouts.csv" "${extra[@]}" 2>&1 | grep -v warp
done
ls -l "$OUT"
