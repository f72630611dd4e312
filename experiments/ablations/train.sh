#!/usr/bin/env bash
# Table 2 (docs/paper_tables.md, experiments/ablations/README.md): HDMNet's ablations and the HRegNet row of Table 1,
# each trained with one budget from one shared stage-1 pyramid, as the paper trains its variants (stage 1: detector
# and descriptors; stage 2: the registration layers, here with each variant's switch; `hdmnet train --init` carries
# the pyramid over and starts the switched-off or changed parts fresh: model::with_architecture).
# Configuration: the small preset at 4096 points (the fastest that learns on 2 CPU cores), simulated KITTI-like data
# (seed 101, sequences 00-05; validation 06-07 in both directions), the long run's losses and augmentation. Budget:
# stage 1 as the staged recipe's first stages (150 detector steps, 500 contrastive descriptor steps), then STEPS
# stage-2 steps of 4 pairs for every variant; the full model with two seeds, to show the noise. PARALLEL variants at
# a time, each one process with one LibTorch thread. Resumable: a finished run is skipped, an interrupted one
# continues. Then experiments/ablations/eval.sh evaluates them.
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
DATA=${DATA:-$DATA_ROOT/sim_train}
RUNS=${RUNS:-runs/ablations}
STEPS=${STEPS:-600}
PARALLEL=${PARALLEL:-2}
VARIANTS=${VARIANTS:-"full_seed0 full_seed1 no_std no_fs no_dm_std_fs no_mask single_matching hregnet"}

[ -f "$DATA/poses/07.txt" ] || "$HDMNET" simulate --out "$DATA" --sequences 00-07 --frames 250 --seed 101 --threads 2
common=(--root "$DATA" --train-sequences 00-05 --val-sequences 06-07 --gap 10 --preset small --augment-yaw-deg 20
        --val-both-directions --max-val-pairs 40 --threads 1 --loader-threads 1 --log-every 10)

run() {  # run NAME ARGS...: one training run, skipped when finished, resumed when interrupted
  local name=$1; shift
  local out="$RUNS/$name"
  [ -f "${out}/FINISHED" ] && return 0
  local resume=()
  [ -f "${out}/last.pt" ] && resume=(--resume)
  mkdir -p "${out}"
  "$HDMNET" train --out "${out}" "${common[@]}" "${resume[@]}" "$@" >> "${out}/train.out" 2>&1
  touch "${out}/FINISHED"
}

switches() {
  case $1 in
    full_seed0) echo "--seed 0" ;;
    full_seed1) echo "--seed 1" ;;
    no_std) echo "--no-sparse-to-denser" ;;
    no_fs) echo "--no-feature-similarity" ;;
    no_dm_std_fs) echo "--no-double-matching --no-sparse-to-denser --no-feature-similarity" ;;
    no_mask) echo "--no-mask" ;;
    single_matching) echo "--no-double-matching" ;;
    hregnet) echo "--hregnet" ;;
    *) echo "$HDMNET_SCRIPT: unknown variant $1" >&2; return 1 ;;
  esac
}

run stage1_detector --stage detector --seed 1 --epochs 1 --max-steps-per-epoch 150 --checkpoint-every 50
run stage1_descriptor --stage descriptor --init "$RUNS/stage1_detector/last.pt" --descriptor-loss nce --lr 0.003 \
  --epochs 5 --max-steps-per-epoch 100 --checkpoint-every 100

epochs=$(( (STEPS + 99) / 100 ))
running=0
for v in $VARIANTS; do
  read -r -a sw <<< "$(switches "$v")"
  run "$v" --stage full --init "$RUNS/stage1_descriptor/last.pt" --descriptor-loss nce --full-matching-weight 1 \
    --train-detector --augment-reverse --lr 0.001 --epochs "$epochs" --max-steps-per-epoch 100 \
    --checkpoint-every 100 "${sw[@]}" &
  running=$((running + 1))
  if [ "$running" -ge "$PARALLEL" ]; then wait -n; running=$((running - 1)); fi
done
wait
echo "$HDMNET_SCRIPT: done ($RUNS)"
