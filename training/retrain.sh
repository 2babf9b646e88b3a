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
# target/vitastar-train at the repository root), CARGO_TARGET_DIR (as usual).
# Exit codes: 0 done, non-zero the failing step's code.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
MINUTES="${MINUTES:-40}"
WORK="${WORK:-$ROOT/target/vitastar-train}"
DATA="$WORK/data"
RUNS="$WORK/runs"
PY="$("$ROOT/scripts/install-train.sh" | tail -n1)"
EVAL="$ROOT/training/eval"
mkdir -p "$DATA" "$RUNS" "$EVAL"

echo "== datasets -> $DATA"
(cd "$ROOT" && cargo run --release -q -p vitastar-datagen -- --out "$DATA")

# The shipped ViT's architecture: the light decoder (8 stem channels, depthwise 3x3 fuse, pixel
# term over the map and ellipse channels) and 48-dimensional tokens with 3 heads.
VIT_CONFIG='{"stem": 8, "dim": 48, "heads": 3, "fuse": "depthwise", "pixel_channels": [0, 3]}'
echo "== training ($MINUTES min each, in parallel) -> $RUNS"
cd "$ROOT/training"
"$PY" -m vitastar_train.train --kind vit --data "$DATA" --out "$RUNS/vit" --minutes "$MINUTES" --val-every 180 --lr 5e-4 --schedule cosine \
  --loss excess --config "$VIT_CONFIG" \
  >"$RUNS/vit.log" 2>&1 &
VIT=$!
"$PY" -m vitastar_train.train --kind cnn --data "$DATA" --out "$RUNS/cnn" --minutes "$MINUTES" --val-every 300 \
  >"$RUNS/cnn.log" 2>&1 &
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

echo "== oracles (the training target itself as guidance, exact and blurred; test split)"
"$PY" -m vitastar_train.evaluate --data "$DATA" --split test --model wastar=const:0.5 --model oracle=oracle:0.1 \
  --model band=oracle-band:0.1 --model ranked=oracle-band:0.1,0.55 --model excess=oracle-excess:0.5 \
  --max-maps-per-size 128:10,256:5 --alpha 0.5 \
  --out "$EVAL/oracle_test.json" | tee "$EVAL/oracle_test.txt"

echo "== training speed"
"$PY" "$ROOT/bench/training_speed.py" --data "$DATA" --out "$EVAL/speed.json" | tee "$EVAL/speed.txt"
