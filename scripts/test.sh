#!/usr/bin/env bash
# Runs every test of the project, installing first what the tests need:
#   - Debian packages: the ROS 1 master and clients (scripts/install-ros.sh), CPU PyTorch and a
#     Python environment with onnx/onnxruntime plus the search extension (scripts/install-train.sh),
#     docker-compose for validating the compose file and the Python Zenoh client
#     (scripts/install-zenoh.sh), openssl for the TLS certificates of the secure deploy;
#   - then the gates: `cargo fmt --check`, clippy over every target with warnings as errors
#     (the allowed lints are stated once, in Cargo.toml's [workspace.lints]) and ruff over the
#     Python code (ruff.toml);
#   - then the Rust workspace tests (unit, property, integration and process tests), the Python
#     tests of the training code, and the end-to-end training smoke test.
# Usage: scripts/test.sh        Exit code: 0 when everything passed, non-zero otherwise.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
export CARGO_TERM_COLOR=never
# Incremental state is of no use to a one-off run and costs about 0.9 GB of disk.
export CARGO_INCREMENTAL="${CARGO_INCREMENTAL:-0}"

step() { echo; echo "=== $* ($(date -u +%H:%M:%S))"; }

step "lint: Rust formatting (cargo fmt --check)"
cargo fmt --all -- --check

step "install: ROS 1 (Debian)"
scripts/install-ros.sh
step "install: PyTorch, onnx, onnxruntime, search extension"
PY="$(scripts/install-train.sh | tail -n1)"
echo "training python: $PY"
step "install: Zenoh Python client, docker-compose"
scripts/install-zenoh.sh
python3 -c 'import numpy' 2>/dev/null || python3 -m pip install --quiet --disable-pip-version-check numpy
command -v g++ >/dev/null || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq g++; }
# deploy/make-certs.sh (the TLS test of tests/e2e_acl.rs).
command -v openssl >/dev/null || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq openssl; }

# Downloaded package files are not needed once installed.
if [ "$(id -u)" = 0 ]; then apt-get clean || true; fi
step "build: Rust workspace (tests included)"
# The build writes about 3.3 GB under target/ (see [profile.dev] in Cargo.toml).
df -h "$ROOT" | sed 's/^/disk: /'
AVAIL_KB="$(df -Pk "$ROOT" | awk 'NR == 2 {print $4}')"
if [ -n "$AVAIL_KB" ] && [ "$AVAIL_KB" -lt 4000000 ]; then
  echo "warning: only $((AVAIL_KB / 1024)) MB free under $ROOT; the Rust build needs about 3.3 GB" >&2
fi
cargo build --workspace --all-targets --locked
step "lint: clippy, warnings as errors (Cargo.toml [workspace.lints])"
cargo clippy --workspace --all-targets --locked -- -D warnings
step "build check: guidance's cuda feature (tract's CUDA runtime; compiles without CUDA or a GPU)"
cargo check -p vitastar-guidance --features cuda --locked
step "test: Rust workspace"
cargo test --workspace --locked -- --test-threads=2
step "lint: Python (ruff, ruff.toml)"
"$PY" -m ruff check .
step "test: Python (training code, reference search, export)"
VITASTAR_PYTHON="$PY" "$PY" -m pytest -q training/tests
step "all tests passed"
