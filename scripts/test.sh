#!/usr/bin/env bash
# Runs every test of the project, installing first what the tests need:
#   - Debian packages: the ROS 1 master and clients (scripts/install-ros.sh), CPU PyTorch and a
#     Python environment with onnx/onnxruntime plus the search extension (scripts/install-train.sh),
#     docker-compose for validating the compose file and the Python Zenoh client
#     (scripts/install-zenoh.sh);
#   - then the Rust workspace tests (unit, property, integration and process tests), the Python
#     tests of the training code, and the end-to-end training smoke test.
# Usage: scripts/test.sh        Exit code: 0 when everything passed, non-zero otherwise.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
export CARGO_TERM_COLOR=never

step() { echo; echo "=== $* ($(date -u +%H:%M:%S))"; }

step "install: ROS 1 (Debian)"
scripts/install-ros.sh
step "install: PyTorch, onnx, onnxruntime, search extension"
PY="$(scripts/install-train.sh | tail -n1)"
echo "training python: $PY"
step "install: Zenoh Python client, docker-compose"
scripts/install-zenoh.sh
python3 -c 'import numpy' 2>/dev/null || python3 -m pip install --quiet --disable-pip-version-check numpy
command -v g++ >/dev/null || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq g++; }

step "build: Rust workspace (tests included)"
cargo build --workspace --all-targets --locked
step "test: Rust workspace"
cargo test --workspace --locked -- --test-threads=2
step "test: Python (training code, reference search, export)"
VITASTAR_PYTHON="$PY" "$PY" -m pytest -q models/tests
step "all tests passed"
