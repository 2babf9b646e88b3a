#!/usr/bin/env bash
# Installs what the Zenoh end-to-end tests need beyond cargo:
# - the Python Zenoh client (eclipse-zenoh, pinned to the Rust crate's 1.10.2) and msgpack, for
#   the Python client test (tests/e2e_python.rs) and the README's Python example;
# - docker-compose (Debian's 1.29, no engine needed) to validate deploy/docker-compose.yml
#   offline (tests/e2e_deploy.rs).
# Idempotent: quick checks, and nothing is installed twice.
#
# Usage: scripts/install-zenoh.sh [PYTHON]   (default: python3 on PATH, or $PYTHON)
set -euo pipefail
PY="${1:-${PYTHON:-python3}}"
if ! command -v docker-compose >/dev/null 2>&1; then
    echo "install-zenoh: installing docker-compose (apt)"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends docker-compose >/dev/null
fi
if "$PY" -c 'import importlib.metadata as m, sys, zenoh, msgpack; sys.exit(0 if m.version("eclipse-zenoh").startswith("1.10.") else 1)' 2>/dev/null; then
    echo "install-zenoh: eclipse-zenoh and msgpack already installed for $("$PY" --version)"
    exit 0
fi
PIP_ROOT_USER_ACTION=ignore "$PY" -m pip install --quiet --disable-pip-version-check "eclipse-zenoh==1.10.2" "msgpack>=1,<2"
"$PY" -c 'import importlib.metadata as m, zenoh, msgpack; print("install-zenoh: eclipse-zenoh", m.version("eclipse-zenoh"), "msgpack", m.version("msgpack"))'
