#!/usr/bin/env bash
# Every GPU-machine benchmark in one device call (results under $OUT; commit what comes back).
# Each part (and each rollout batch size) runs in its own process under its own timeout, so a
# call cut short keeps the finished rows.
#   usage (device tool): <wheel install line>; GIT_COMMIT=<sha> PARTS="..." bash benchmarks/gpu_all.sh
# PARTS (default "relations rollouts"):
#   relations  benchmarks/relations.py                      -> relations.csv
#   rollouts   benchmarks/rollouts.py, one process per scene in SCENES and batch in BATCHES
#              (default "cup" and "4096 16384 65536")                    -> rollouts.csv
#   profile    benchmarks/step_profile.py at PROFILE batches          -> step_profile.csv
#   agree      experiments/erg_agreement.py on the committed ERG hypotheses (their vision stage
#              ran on a CPU: erg_agreement.py --save-grasps), once per MJX setting in
#              AGREE_OPTS (';'-separated; default "default;--mjx-set mjx_box_depth=sat;
#              --mjx-set mjx_box_depth=sat --mjx-x64")                 -> agreement.csv
#   options    benchmarks/rollouts.py on OPT_SCENE at OPT_BATCH with the MJX options of the held
#              gap (box depth 'sat', float64) against the default C, and both engines with
#              the early exit                                          -> rollouts_options.csv
#   cscale     benchmarks/c_scaling.py, MuJoCo C threads CTHREADS (default "1 4 16")
#              with and without early exit, and MJX with and without its early exit on
#              CSCALE_MJX of the same grasps (default 0: none)      -> c_scaling.csv
#   tuned      one batch (TUNED_BATCH) with cheaper MJX settings TUNED="name=value ..." against
#              the default C reference                                -> rollouts_tuned.csv
#   pool       benchmarks/warp_pool.py: MuJoCo Warp's pool of worlds on POOL_SAMPLE (default
#              65536) hypotheses of each scene of POOL_SCENES, each variant of POOL_VARIANTS
#              (default "pool: full:early_exit=0") at each pool size of POOL_NWORLD (default
#              16384), codes against the archived C run; with POOL_CWORKERS (default 0) the
#              same grasps in that many MuJoCo C worker processes beside them. Needs
#              benchmarks/gpu_install.sh first.                         -> rollouts_warp.csv
# The MuJoCo Warp session (after benchmarks/gpu_install.sh; results kept in RES, default
# /tmp/res, which lasts while the machine stays warm, and copied to $OUT at the end):
#   levers     warp_pool.py on LEVER_SCENES (default "cup box_cup_bottle"), LEVER_SAMPLE (default
#              131072) hypotheses each, every variant of LEVER_VARIANTS, beside CWORKERS (16)
#              MuJoCo C worker processes on CGRASPS (16384) of them; pick_levers.py then keeps
#              the fastest variant that holds the default's agreement -> rollouts_warp.csv,
#              best.args (full_run.py's arguments), best.variant
#   fullwarp   full_run.py --engine warp with best.args, twice (the first run loads or compiles
#              the kernels; the second finds every cache warm)         -> full_run.csv
#   fullc      full_run.py --engine c --workers CWORKERS on the same machine -> full_run.csv
#   rows       warp_pool.py on ROW_SCENES (default "plate cup_knife") with best.variant, beside
#              the C workers                                         -> rollouts_warp.csv
#   ccores     c_cores.py: evaluate --backend c at 1 and CWORKERS threads -> c_cores.csv
#   mjxwarp    mjx_warp.py: MJX on Warp's kernels beside the direct engine -> mjx_warp.csv
#   warp       benchmarks/rollouts.py --engines mjx,warp: MuJoCo Warp grasps/s beside MJX and C
#              on the same grasps, with agreement, per batch in WARP_BATCHES (default "4096
#              16384"). Needs mujoco-warp + warp-lang on the machine: warp-lang's ~150 MB wheel
#              cannot be carried (64 MiB a call), so the part prints one line and skips unless
#              the image has warp (docs/readings.md sec. 9); mujoco-warp's 2.6 MB wheel can travel in
#              .whl                                                 -> rollouts_mixed_warp.csv
set -u
: "${OUT:?OUT must be set}"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
# one persistent compilation cache for every process of the call (the same shapes compile once)
export JAX_COMPILATION_CACHE_DIR=${JAX_COMPILATION_CACHE_DIR:-/tmp/jax_cache}
parts=" ${PARTS:-relations rollouts} "
has() { [[ "$parts" == *" $1 "* ]]; }
quiet() { grep -v warp; }

if has relations; then
  timeout "${REL_TIMEOUT:-150}" python3 benchmarks/relations.py --out "$OUT/relations.csv" --chunk 4096 2>&1 | quiet
fi
if has rollouts; then
  first=1
  for s in ${SCENES:-cup}; do
    for b in ${BATCHES:-4096 16384 65536}; do
      extra=(); [ $first = 1 ] || extra=(--append); first=0
      timeout "${ROLL_TIMEOUT:-200}" python3 benchmarks/rollouts.py --scene "$s" --batches "$b" \
        --c-grasps "${C_GRASPS:-2048}" --out "$OUT/rollouts.csv" "${extra[@]}" 2>&1 | quiet
    done
  done
fi
if has profile; then
  timeout "${PROFILE_TIMEOUT:-150}" python3 benchmarks/step_profile.py --batches "${PROFILE:-16384}" \
    --out "$OUT/step_profile.csv" 2>&1 | quiet
fi
if has agree; then
  IFS=';' read -ra agree_opts <<< "${AGREE_OPTS:-;--mjx-set mjx_box_depth=sat;--mjx-set mjx_box_depth=sat --mjx-x64}"
  n=0
  for o in "${agree_opts[@]}"; do
    # one CSV per setting (each file's meta names its setting; the rows carry mjx_settings)
    # shellcheck disable=SC2086
    timeout "${AGREE_TIMEOUT:-300}" python3 experiments/erg_agreement.py --cues gr \
      --scenes ${AGREE_SCENES:-plate cup cup_knife box_cup_bottle} --grasps-dir results/erg/hypotheses \
      $o --out "$OUT/agreement.$n.csv" 2>&1 | quiet
    n=$((n + 1))
  done
fi
if has options; then
  first=1
  for o in "" "--mjx-set mjx_box_depth=sat" "--mjx-set mjx_box_depth=sat --mjx-x64" "--mjx-x64" \
           "--early-exit"; do
    extra=(); [ $first = 1 ] || extra=(--append); first=0
    # shellcheck disable=SC2086
    timeout "${OPT_TIMEOUT:-120}" python3 benchmarks/rollouts.py --scene "${OPT_SCENE:-cup}" \
      --batches "${OPT_BATCH:-16384}" --c-grasps "${C_GRASPS:-2048}" $o \
      --out "$OUT/rollouts_options.csv" "${extra[@]}" 2>&1 | quiet
  done
fi
if has cscale; then
  timeout "${CSCALE_TIMEOUT:-150}" python3 benchmarks/c_scaling.py --grasps "${CSCALE_GRASPS:-4096}" \
    --threads ${CTHREADS:-1 4 16} --mjx-grasps "${CSCALE_MJX:-0}" --out "$OUT/c_scaling.csv" 2>&1 | quiet
fi
if has tuned; then
  sets=(); for kv in ${TUNED:-max_contact_points=32 iterations=4 ls_iterations=4}; do sets+=(--mjx-set "$kv"); done
  timeout "${TUNED_TIMEOUT:-120}" python3 benchmarks/rollouts.py --batches "${TUNED_BATCH:-16384}" \
    --c-grasps "${C_GRASPS:-2048}" "${sets[@]}" --out "$OUT/rollouts_tuned.csv" 2>&1 | quiet
fi
if has pool; then
  for s in ${POOL_SCENES:-cup box_cup_bottle plate cup_knife}; do
    # shellcheck disable=SC2086
    timeout "${POOL_TIMEOUT:-300}" python3 benchmarks/warp_pool.py --scenes "$s" \
      --sample "${POOL_SAMPLE:-65536}" --nworld ${POOL_NWORLD:-16384} \
      --variants ${POOL_VARIANTS:-pool: full:early_exit=0} --c-workers "${POOL_CWORKERS:-0}" \
      --out "$OUT/${POOL_CSV:-rollouts_warp}.csv" --append 2>&1 | grep -v "^Module "
  done
fi
RES=${RES:-/tmp/res}
mkdir -p "$RES"
save_out() {  # after each part: a call cut short still brings back what is done
  for f in "$RES"/*.csv "$RES"/*.json; do
    case "$f" in */levers.csv) ;; *) [ -f "$f" ] && cp "$f" "$OUT/" ;; esac
  done
}
gpu=$(nvidia-smi --query-gpu=name --format=csv,noheader | head -1)
lever_variants=${LEVER_VARIANTS:-"pool: cvx:box_box=1 w8:nworld=8192 w32:nworld=32768 nj:njmax=256,nconmax=64 nj32:njmax=256,nconmax=64,nworld=32768 sap:opt.broadphase=1"}
if has levers; then
  # shellcheck disable=SC2086
  timeout "${LEVER_TIMEOUT:-300}" python3 benchmarks/warp_pool.py --scenes ${LEVER_SCENES:-cup box_cup_bottle} \
    --sample "${LEVER_SAMPLE:-131072}" --nworld "${LEVER_NWORLD:-16384}" --variants $lever_variants \
    --c-workers "${CWORKERS:-16}" --c-grasps "${CGRASPS:-16384}" --out "$RES/rollouts_warp.csv" \
    --append --tmp-copy "$RES/levers.csv" 2>&1 | grep -v "^Module "
  python3 benchmarks/pick_levers.py "$RES/levers.csv" > "$RES/best.args"
  python3 benchmarks/pick_levers.py "$RES/levers.csv" --as variant > "$RES/best.variant"
  echo "best: $(cat "$RES/best.args") / $(cat "$RES/best.variant")"
  save_out
fi
full_table() { [ -f "$RES/full_run.csv" ] || cp results/bench/full_run.csv results/bench/full_run.meta.json "$RES/"; }
if has fullwarp; then
  full_table
  for _ in $(seq "${FULLWARP_RUNS:-2}"); do
    rm -rf /tmp/fr_partial
    # shellcheck disable=SC2046
    timeout "${FULL_TIMEOUT:-120}" python3 benchmarks/full_run.py --engine warp \
      $(cat "$RES/best.args" 2>/dev/null) ${FULL_EXTRA:-} --out "$RES/full_run.csv" --partial-dir /tmp/fr_partial \
      2>&1 | grep -v "^Module "
    save_out
  done
fi
if has fullc; then
  full_table
  rm -rf /tmp/fr_partial
  timeout "${FULLC_TIMEOUT:-200}" python3 benchmarks/full_run.py --engine c --workers "${CWORKERS:-16}" ${FULL_EXTRA:-} \
    --out "$RES/full_run.csv" --partial-dir /tmp/fr_partial 2>&1 | grep -v "tasks, "
  save_out
fi
if has rows; then
  # shellcheck disable=SC2046,SC2086
  timeout "${ROWS_TIMEOUT:-200}" python3 benchmarks/warp_pool.py --scenes ${ROW_SCENES:-plate cup_knife} \
    --sample "${LEVER_SAMPLE:-131072}" --nworld "${LEVER_NWORLD:-16384}" --variants $(cat "$RES/best.variant" 2>/dev/null || echo pool:) \
    --c-workers "${CWORKERS:-16}" --c-grasps "${CGRASPS:-16384}" --out "$RES/rollouts_warp.csv" \
    --append 2>&1 | grep -v "^Module "
  save_out
fi
if has ccores; then
  timeout "${CC_TIMEOUT:-150}" python3 benchmarks/c_cores.py --threads 1 "${CWORKERS:-16}" \
    --grasps "${CC_GRASPS:-8192}" --repeat 1 --device "cpu ($(nproc) cores) beside $gpu" \
    --out "$RES/c_cores.csv"
  save_out
fi
if has mjxwarp; then
  # shellcheck disable=SC2086
  timeout "${MJXW_TIMEOUT:-240}" python3 benchmarks/mjx_warp.py --scene cup --batch ${MJXW_BATCH:-16384} \
    --out "$RES/mjx_warp.csv" 2>&1 | grep -v "^Module \|iterations limit\|warn_overflow"
fi
save_out
if has warp; then
  if ! python3 -c "import warp" 2>/dev/null; then
    echo "warp: skipped, warp-lang is not installed on this machine (its wheel cannot be carried)"
  elif ! python3 -c "import mujoco_warp" 2>/dev/null; then
    echo "warp: skipped, mujoco-warp is not installed (carry its wheel in .whl)"
  else
    first=1
    for b in ${WARP_BATCHES:-4096 16384}; do
      extra=(); [ $first = 1 ] || extra=(--append); first=0
      # not through quiet(): its lines name warp
      timeout "${WARP_TIMEOUT:-300}" python3 benchmarks/rollouts.py --engines mjx,warp \
        --scene "${WARP_SCENE:-cup}" --batches "$b" --c-grasps "${C_GRASPS:-2048}" \
        --out "$OUT/rollouts_mixed_warp.csv" "${extra[@]}" 2>&1 | grep -v "^Module "
    done
  fi
fi
ls -l "$OUT"
