#!/usr/bin/env bash
# Reproduces one shipped model of models/ from scratch on a CPU machine:
#
#   ./scripts/train-model.sh first_return | first_return_doppler_max | polarnet | temporal
#
# 1. the Python environment (.venv, scripts/setup-python.sh) and the release CLI;
# 2. the compact dataset in data/sim if it is not there (or holds another frame count): 7 scenes
#    × 500 frames, seed 0, LiDAR labels (`radar-ogm simulate --scenes 7 --frames 500 --seed 0`;
#    ≈ 15 min and 9.7 GB on 2 cores); then five more drives of the training presets (scenes 1, 3,
#    4, 5, 7 of seed 1, 500 frames each, ≈ 8 min, 2.5 GB) in data/sim_seed1, and data/sim_train,
#    which links data/sim's scene_1..7 and those drives as scene_11, 13, 14, 15, 17. The
#    first-return configs train on scenes 1, 3, 4, 5, 7, 11, 13, 14, 15, 17 (their `split`),
#    validate on scene 2 and test on scene 6 of seed 0; polarnet keeps the 7-scene protocol;
# 3. the training run of training/configs/<config>.json into runs/<name>/, exporting
#    models/<name>.onnx (+ .card.json and parity fixtures) from the best validation checkpoint;
# 4. the test-scene table with the two controls (no-radar prior, shuffled radar) into
#    models/<name>.eval.json, merged into the model card with the dataset command.
# `first_return` is warm-started from runs/first_return_doppler_max/best.pt and `temporal` from
# runs/first_return/best.pt; each is trained first if absent, so one command reproduces every
# stage, and the card's `training.total_train_time_s` sums the stages. A run that stops can be
# continued with RESUME=1.
set -euo pipefail
cd "$(dirname "$0")/.."
name=${1:?usage: scripts/train-model.sh first_return|first_return_doppler_max|polarnet|temporal}
case "$name" in
  first_return) config=first_return ;;
  first_return_doppler_max) config=first_return_doppler_max ;;
  polarnet) config=polarnet ;;
  temporal) config=temporal ;;
  *) echo "unknown model '$name' (first_return, first_return_doppler_max, polarnet, temporal)" >&2; exit 2 ;;
esac
./scripts/setup-python.sh
cargo build --release -p radar-ogm-cli
FRAMES=500
dataset_command="radar-ogm simulate --geometry compact --scenes 7 --frames $FRAMES --seed 0 --config training/sim_data.json --out data/sim"
# Rewritten (--force) unless every scene_N holds FRAMES frames of labels: absent, interrupted
# or of another length (an experiment's data/sim) is never trained on silently.
if ! .venv/bin/python -m radar_ogm_train.check_dataset data/sim --scenes 7 --frames "$FRAMES"; then
  echo "writing data/sim: $dataset_command" >&2
  target/release/$dataset_command --force
fi
extra_drives_command="radar-ogm simulate --geometry compact --scenes 7 --frames $FRAMES --seed 1 --config training/sim_data.json --only 1,3,4,5,7 --out data/sim_seed1"
if ! .venv/bin/python -m radar_ogm_train.check_dataset data/sim_seed1 --scenes 7 --frames "$FRAMES" --only 1,3,4,5,7; then
  echo "writing data/sim_seed1: $extra_drives_command" >&2
  target/release/$extra_drives_command --force
fi
# data/sim_train: links only (absolute, so that a data/ that is itself a link resolves).
mkdir -p data/sim_train
for n in 1 2 3 4 5 6 7; do ln -sfn "$(cd data/sim && pwd)/scene_$n" "data/sim_train/scene_$n"; done
for n in 1 3 4 5 7; do ln -sfn "$(cd data/sim_seed1 && pwd)/scene_$n" "data/sim_train/scene_1$n"; done
dataset_command="$dataset_command; $extra_drives_command; then data/sim_train = links to data/sim/scene_1..7 and data/sim_seed1/scene_{1,3,4,5,7} as scene_1{1,3,4,5,7} (scripts/train-model.sh)"
extra=()
previous=()
if [ "$name" = first_return ]; then
  [ -f runs/first_return_doppler_max/best.pt ] || "$0" first_return_doppler_max
  previous=(--previous-stage models/first_return_doppler_max.card.json)
fi
if [ "$name" = temporal ]; then
  [ -f runs/first_return/best.pt ] || "$0" first_return
  extra+=(--init-from runs/first_return/best.pt)
  previous=(--previous-stage models/first_return.card.json)
fi
[ "${RESUME:-0}" = 1 ] && extra+=(--resume)
mkdir -p runs models
.venv/bin/python -m radar_ogm_train.train --config "training/configs/$config.json" --data data/sim_train \
  --out "runs/$name" --export-dir models --export-name "$name" "${extra[@]}"
ckpt="runs/$name/best.pt"
.venv/bin/python -m radar_ogm_train.evaluate --checkpoint "$ckpt" --data data/sim_train --split test --out "models/$name.eval.json"
if [ "$name" = temporal ]; then cards=(models/temporal_encoder.card.json models/temporal_fusion_head.card.json); else cards=("models/$name.card.json"); fi
for card in "${cards[@]}"; do
  .venv/bin/python -m radar_ogm_train.card "$card" "models/$name.eval.json" \
    --dataset-command "$dataset_command" \
    --reproduce "scripts/train-model.sh $name" "${previous[@]}"
done
