#!/usr/bin/env bash
# Retrains both shipped guidance models from scratch and refreshes everything derived from them:
#   1. generates the datasets (vitastar-datagen, default parameters, seed 1993),
#   2. trains the ViT and the CNN at the same time (one torch thread each, MINUTES of wall clock
#      each; both fit in one hour on 2 cores): the ViT on the vitastar-v2 features (with the
#      coarse geodesic channels) towards the excess-length target (--loss excess, learning rate
#      5e-4 on a cosine schedule over the budget), the CNN with Neural A*'s loss through the search (the N-A* baseline),
#   3. exports both to models/{vit,cnn}.onnx with their manifests (onnxruntime checked against
#      PyTorch), rewrites models/SHA256SUMS,
#   4. scores plain A*, N-A* (CNN), ViT-A* and the constant-guidance weighted A* (const:0.5) on
#      the test split with the planners' alpha (training/eval/test_metrics.{json,txt}) and with
#      alpha 0.5 on every size (test_metrics_alpha0.5.*), and the oracles (alpha 0.5), the training
#      targets themselves as guidance: the stored path (exact, blurred) and the excess length
#      of --loss excess (training/eval/oracle_test.{json,txt}),
#      and measures training speed, fast search vs the plain-autograd reference
#      (training/eval/speed.{json,txt}, bench/training_speed.py).
#
# Usage: training/retrain.sh           (from anywhere)
# Environment: MINUTES (training budget per model, default 40), WORK (data and runs, default
# target/vitastar-train at the repository root), DATA (the data set, default $WORK/data; when
# it already holds manifest.json it is used as it is, not generated again), SITES (1: the data
# also holds the sites families -- warehouse, open_hall, corridors, arena, scanned -- at
# SITES_SIZES with SITES_COUNTS, and both models train on every shape with TRAIN_SIZES,
# TRAIN_WEIGHTS and TRAIN_BATCH; default 0, the shipped models' data), CARGO_TARGET_DIR (as usual).
# Step 4 then also writes the per-family validation table against the weighted A*
# (training/eval/families_val.{json,txt}).
# Exit codes: 0 done, non-zero the failing step's code.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
MINUTES="${MINUTES:-40}"
WORK="${WORK:-$ROOT/target/vitastar-train}"
DATA="${DATA:-$WORK/data}"
RUNS="$WORK/runs"
SITES="${SITES:-0}"
SITES_SIZES="${SITES_SIZES:-64,128,256,64x128,64x192,128x256,128x384}"
SITES_COUNTS="${SITES_COUNTS:-64=400/50/50,128=100/25/25,256=25/10/10,64x128=200/25/25,64x192=200/25/25,128x256=50/10/10,128x384=50/10/10}"
if [ "$SITES" = 1 ]; then
  TRAIN_SIZES="${TRAIN_SIZES:-32,64,128,256,64x128,64x192,128x256,128x384}"
  TRAIN_WEIGHTS="${TRAIN_WEIGHTS:-32:0.25,64:0.2,128:0.15,256:0.12,64x128:0.08,64x192:0.08,128x256:0.06,128x384:0.06}"
  TRAIN_BATCH="${TRAIN_BATCH:-32:48,64:24,128:8,256:3,64x128:12,64x192:8,128x256:4,128x384:3}"
else
  TRAIN_SIZES="${TRAIN_SIZES:-32,64,128,256}"
  TRAIN_WEIGHTS="${TRAIN_WEIGHTS:-32:0.4,64:0.25,128:0.2,256:0.15}"
  TRAIN_BATCH="${TRAIN_BATCH:-32:48,64:24,128:8,256:3}"
fi
SHAPES=(--sizes "$TRAIN_SIZES" --size-weights "$TRAIN_WEIGHTS" --batch "$TRAIN_BATCH")
PY="$("$ROOT/scripts/install-train.sh" | tail -n1)"
EVAL="$ROOT/training/eval"
mkdir -p "$DATA" "$RUNS" "$EVAL"

if [ -f "$DATA/manifest.json" ]; then
  echo "== datasets: using $DATA as it is"
else
  echo "== datasets -> $DATA"
  (cd "$ROOT" && cargo run --release -q -p vitastar-datagen -- --out "$DATA")
  if [ "$SITES" = 1 ]; then
    (cd "$ROOT" && cargo run --release -q -p vitastar-datagen -- --out "$DATA" --families sites \
      --sizes "$SITES_SIZES" --counts "$SITES_COUNTS" --manifest manifest-sites.json)
  fi
fi

# The shipped ViT's architecture: the light decoder (8 stem channels, depthwise 3x3 fuse, pixel
# term over the map and ellipse channels) and 48-dimensional tokens with 3 heads.
VIT_CONFIG='{"stem": 8, "dim": 48, "heads": 3, "fuse": "depthwise", "pixel_channels": [0, 3]}'
echo "== training ($MINUTES min each, in parallel) -> $RUNS"
cd "$ROOT/training"
"$PY" -m vitastar_train.train --kind vit --data "$DATA" --out "$RUNS/vit" --minutes "$MINUTES" --val-every 180 --lr 5e-4 --schedule cosine \
  --loss excess --config "$VIT_CONFIG" "${SHAPES[@]}" \
  >"$RUNS/vit.log" 2>&1 &
VIT=$!
"$PY" -m vitastar_train.train --kind cnn --data "$DATA" --out "$RUNS/cnn" --minutes "$MINUTES" --val-every 300 \
  "${SHAPES[@]}" >"$RUNS/cnn.log" 2>&1 &
CNN=$!
wait "$VIT"
wait "$CNN"

echo "== export"
for kind in vit cnn; do
  "$PY" -m vitastar_train.export --checkpoint "$RUNS/$kind/best.pt" --out "$ROOT/models/$kind.onnx"
done
(cd "$ROOT/models" && sha256sum vit.onnx cnn.onnx vit.json cnn.json vit.golden.json cnn.golden.json >SHA256SUMS)

echo "== evaluation (test split)"
"$PY" -m vitastar_train.evaluate --data "$DATA" --split test --model "cnn=$ROOT/models/cnn.onnx" \
  --model "vit=$ROOT/models/vit.onnx" --model wastar=const:0.5 --max-maps-per-size 128:10,256:5 --out "$EVAL/test_metrics.json" | tee "$EVAL/test_metrics.txt"
# ... and with the training searches' alpha 0.5 on every size (the planners' auto takes 0.2 on
# maps up to 112 cells a side).
"$PY" -m vitastar_train.evaluate --data "$DATA" --split test --model "cnn=$ROOT/models/cnn.onnx" \
  --model "vit=$ROOT/models/vit.onnx" --model wastar=const:0.5 --max-maps-per-size 128:10,256:5 --alpha 0.5 \
  --out "$EVAL/test_metrics_alpha0.5.json" | tee "$EVAL/test_metrics_alpha0.5.txt"

echo "== per-family validation against the weighted A* (val split, first maps of each file)"
"$PY" -m vitastar_train.evaluate --data "$DATA" --split val --model "vit=$ROOT/models/vit.onnx" --model wastar=const:0.5 \
  --baseline wastar --max-maps-per-size 32:6,64:10,128:6,256:6,64x128:10,64x192:10,128x256:6,128x384:6 --threads 1 \
  --out "$EVAL/families_val.json" >/dev/null
"$PY" -m vitastar_train.family_report "$EVAL/families_val.json" --model vit --baseline wastar \
  --data-command "vitastar-datagen --out DATA (defaults)" \
  --data-command "$([ "$SITES" = 1 ] && echo "vitastar-datagen --out DATA --families sites --sizes $SITES_SIZES --counts $SITES_COUNTS --manifest manifest-sites.json" || echo "no sites")" \
  --out "$EVAL/families_val.txt"

echo "== oracles (the training target itself as guidance, exact and blurred; test split)"
"$PY" -m vitastar_train.evaluate --data "$DATA" --split test --model wastar=const:0.5 --model oracle=oracle:0.1 \
  --model band=oracle-band:0.1 --model ranked=oracle-band:0.1,0.55 --model excess=oracle-excess:0.5 \
  --max-maps-per-size 128:10,256:5 --alpha 0.5 \
  --out "$EVAL/oracle_test.json" | tee "$EVAL/oracle_test.txt"

echo "== training speed"
"$PY" "$ROOT/bench/training_speed.py" --data "$DATA" --out "$EVAL/speed.json" | tee "$EVAL/speed.txt"
