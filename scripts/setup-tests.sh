#!/usr/bin/env bash
# Installs what the test suite needs on a fresh Debian machine (idempotent):
# headless Chromium for the dashboard test, the browser driver's npm packages, and a Python
# virtual environment with the third-party `xwr` client and Eclipse Cyclone DDS for the interoperability tests.
set -euo pipefail
cd "$(dirname "$0")/.."

# Chromium, Node.js and the pinned browser driver for the dashboard test.
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends nodejs npm >/dev/null
fi
bash tests/setup-browser.sh

if [ -f tests/interop/requirements.txt ]; then
  if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
  fi
  .venv/bin/pip install --quiet --disable-pip-version-check -r tests/interop/requirements.txt
fi

# Eclipse Cyclone DDS (pinned; its wheel carries the C library) for the ROS 2 interoperability test.
if [ -f tests/interop/requirements-ros2.txt ]; then
  if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
  fi
  .venv/bin/pip install --quiet --disable-pip-version-check -r tests/interop/requirements-ros2.txt
fi
echo "setup: done"
