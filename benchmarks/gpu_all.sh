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
# Optional: where a step's time goes (PROFILE="4096,16384": batch sizes).
if [ -n "${PROFILE:-}" ]; then
  timeout "${PROFILE_TIMEOUT:-150}" python3 benchmarks/step_profile.py --batches "$PROFILE" \
    --out "$OUT/step_profile.csv" 2>&1 | grep -v warp
fi
# Optional: one batch with cheaper MJX settings (TUNED="name=value ...", TUNED_BATCH) against the
# default C reference, to its own CSV: the speed/agreement trade-off on the same machine.
if [ -n "${TUNED:-}" ]; then
  sets=(); for kv in $TUNED; do sets+=(--mjx-set "$kv"); done
  timeout "${TUNED_TIMEOUT:-120}" python3 benchmarks/rollouts.py --batches "${TUNED_BATCH:-16384}" \
    --c-grasps "${C_GRASPS:-2048}" "${sets[@]}" --out "$OUT/rollouts_tuned.csv" 2>&1 | grep -v warp
fi
ls -l "$OUT"
