#!/usr/bin/env bash
# Installs what training, exporting and checking the guidance models needs:
#   - Debian's CPU-only PyTorch (python3-torch, torch 1.13) and numpy for the system python
#     /usr/bin/python3 (apt),
#   - a virtual environment that sees those system packages (--system-site-packages) and adds
#     onnx, onnxruntime and maturin from PyPI (numpy pinned to the system's 1.x so Debian's
#     torch keeps working),
#   - ruff, the Python linter scripts/test.sh runs (pinned: a new release may add findings),
#   - the PyO3 extension `vitastar_search` (training/pyext), built from the project's own search
#     code and installed into that environment.
#
# Idempotent: when everything is present and the extension is up to date it returns in about a
# second. Needs root for apt the first time.
#
# Environment:
#   VITASTAR_TRAIN_VENV  where the environment lives (default: $HOME/.cache/vitastar/train-venv)
#   CARGO_TARGET_DIR     cargo target dir for the extension (default: training/pyext/target)
#
# Prints the environment's python on the last line of its output. Use it as
#   PY=$(scripts/install-train.sh | tail -n1)
# Exit codes: 0 ok, 1 an install step failed or a module is still missing afterwards.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${VITASTAR_TRAIN_VENV:-$HOME/.cache/vitastar/train-venv}"
SYSPY=/usr/bin/python3

log() { echo "install-train: $*" >&2; }

# 1. Debian packages (torch 1.13 CPU, numpy, venv, headers for the extension).
if ! $SYSPY -c 'import torch, numpy, venv, ensurepip' >/dev/null 2>&1; then
  log "installing Debian python3-torch, python3-numpy, python3-venv"
  export DEBIAN_FRONTEND=noninteractive
  SUDO=""
  if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi
  for attempt in 1 2 3 4 5 6; do
    if $SUDO apt-get update -qq && $SUDO apt-get install -y -qq --no-install-recommends \
      python3-torch python3-numpy python3-venv python3-pip python3-dev >&2; then
      break
    fi
    log "apt failed (attempt $attempt; dpkg may be locked), retrying in 10 s"
    sleep 10
  done
  $SYSPY -c 'import torch, numpy' >/dev/null 2>&1 || { log "python3-torch did not install"; exit 1; }
fi

# 2. The environment with onnx, onnxruntime, maturin.
if [ ! -x "$VENV/bin/python" ]; then
  log "creating $VENV"
  mkdir -p "$(dirname "$VENV")"
  $SYSPY -m venv --system-site-packages "$VENV"
fi
PY="$VENV/bin/python"
if ! "$PY" -c 'import onnx, onnxruntime, maturin, pytest, torch, numpy' >/dev/null 2>&1; then
  NUMPY_VERSION="$($SYSPY -c 'import numpy; print(numpy.__version__)')"
  log "pip installing onnx, onnxruntime, maturin, pytest (numpy pinned to $NUMPY_VERSION)"
  CONSTRAINTS="$(mktemp)"
  echo "numpy==$NUMPY_VERSION" >"$CONSTRAINTS"
  "$PY" -m pip install -q --disable-pip-version-check -c "$CONSTRAINTS" \
    "onnx>=1.14,<2" "onnxruntime>=1.16,<2" "maturin>=1.5,<2" "pytest>=7" >&2
  rm -f "$CONSTRAINTS"
fi
"$PY" -c 'import onnx, onnxruntime, maturin, pytest, torch, numpy' || { log "a python module is missing"; exit 1; }
RUFF_VERSION=0.17.7
if [ "$("$PY" -m ruff --version 2>/dev/null || true)" != "ruff $RUFF_VERSION" ]; then
  log "pip installing ruff $RUFF_VERSION"
  "$PY" -m pip install -q --disable-pip-version-check "ruff==$RUFF_VERSION" >&2
fi
"$PY" -m ruff --version >/dev/null || { log "ruff does not run"; exit 1; }

# 3. The PyO3 extension, rebuilt when its sources or the core search changed.
STAMP_SRC="$( { cat "$ROOT"/training/pyext/Cargo.toml "$ROOT"/training/pyext/Cargo.lock "$ROOT"/training/pyext/src/*.rs \
  "$ROOT"/core/Cargo.toml; find "$ROOT"/core/src -name '*.rs' -print0 | sort -z | xargs -0 cat; } | sha256sum | cut -d' ' -f1)"
STAMP_FILE="$VENV/.vitastar_search.stamp"
if [ "$(cat "$STAMP_FILE" 2>/dev/null || true)" != "$STAMP_SRC" ] || ! "$PY" -c 'import vitastar_search' >/dev/null 2>&1; then
  log "building the vitastar_search extension (release)"
  export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$ROOT/training/pyext/target}"
  WHEELS="$(mktemp -d)"
  (cd "$ROOT/training/pyext" && "$VENV/bin/maturin" build --release --locked -i "$PY" -o "$WHEELS" >&2)
  "$PY" -m pip install -q --disable-pip-version-check --force-reinstall --no-deps "$WHEELS"/*.whl >&2
  rm -rf "$WHEELS"
  echo "$STAMP_SRC" >"$STAMP_FILE"
fi
"$PY" -c 'import vitastar_search' || { log "vitastar_search does not import"; exit 1; }
echo "$PY"
