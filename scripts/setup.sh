#!/usr/bin/env bash
# Set up everything the suite needs, idempotently: a virtual environment in .venv with the
# pinned dependencies (constraints.txt), both packages installed in editable mode, and the
# Debian packages used by the report test (headless Chromium). A second run takes seconds.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
PY=${PYTHON:-python3.11}
command -v "$PY" >/dev/null 2>&1 || PY=python3
VENV="$ROOT/.venv"

stamp_of() {
  # the C kernels too: a changed _native.c is rebuilt by the editable install below
  cat requirements.txt constraints.txt src/*/setup.py src/*/setup.cfg scripts/setup.sh \
    src/comfort_nodes/comfort_nodes/_native.c | sha256sum | cut -d' ' -f1
}

if [ ! -x "$VENV/bin/python" ]; then
  echo "[setup] creating $VENV"
  "$PY" -m venv "$VENV"
fi
want=$(stamp_of)
have=$(cat "$VENV/.setup-stamp" 2>/dev/null || true)
if [ "$want" != "$have" ]; then
  echo "[setup] installing pinned dependencies (constraints.txt)"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check --upgrade pip setuptools wheel -c constraints.txt 2>&1 | grep -v "^WARNING: Location" || true
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check -r requirements.txt -c constraints.txt 2>&1 | grep -v "^WARNING: Location" || true
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e src/track_sim -e src/comfort_nodes 2>&1 | grep -v "^WARNING: Location" || true
  "$VENV/bin/python" -c "import rclpy, sensor_msgs.msg, numpy, scipy, mcap, rosbags, comfort_nodes, track_sim" \
    || { echo "[setup] import check failed" >&2; exit 1; }
  echo "$want" > "$VENV/.setup-stamp"
else
  echo "[setup] .venv up to date"
fi

# Headless Chromium renders report.html in the report test (Debian package, needs root).
if ! command -v chromium >/dev/null 2>&1; then
  if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "[setup] installing Debian chromium for the report rendering test"
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) \
      || echo "[setup] warning: chromium could not be installed; the report rendering test will fail" >&2
  else
    echo "[setup] warning: chromium missing and not root; the report rendering test will fail" >&2
  fi
fi
