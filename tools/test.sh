#!/usr/bin/env bash
# Set up a fresh machine and run the test suite: the README's test command, which CI runs too.
# 1. a virtual environment with the project and its test extras;
# 2. Chromium from the Debian packages for the report's browser test (when root or sudo);
# 3. pytest, with any arguments passed through.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m venv .venv
.venv/bin/pip install -e '.[test]'
if ! command -v chromium >/dev/null 2>&1; then
  if [ "$(id -u)" = "0" ]; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium
  elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    sudo apt-get update -qq && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium
  else
    echo "tools/test.sh: no chromium and no root: the browser test will be reported as skipped" >&2
  fi
fi
# In CI the browser test must run, never skip.
if [ "${CI:-}" = "true" ]; then
  export BGCRANE_REQUIRE_BROWSER=1
fi
exec .venv/bin/python -m pytest "$@"
