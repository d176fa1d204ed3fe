#!/usr/bin/env bash
# Set up a fresh machine and run the test suite: the README's test command, which CI runs too.
# 1. a virtual environment with the project and its test extras, for each engine range:
#    "newest": the newest releases pyproject.toml allows (.venv, upgraded eagerly);
#    "oldest": the floors pyproject.toml claims, pinned in constraints/oldest.txt (.venv-oldest);
#    BGCRANE_ENGINES=newest|oldest|both picks (default: both in CI, where CI=true; else newest);
# 2. Chromium from the Debian packages for the report's browser test (when root or sudo), and
#    npm for the report's 3-D viewer (tools/build_viewer.sh: three.js from the npm registry);
# 3. pytest in each environment on every core (pytest-xdist), with any arguments passed
#    through: every test in the newest range, the tests marked 'engines' (those that can
#    reach what the ranges differ in) in the oldest.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${CI:-}" = "true" ]; then default=both; else default=newest; fi
engines="${BGCRANE_ENGINES:-$default}"
case "$engines" in
  newest) ranges=(newest) ;;
  oldest) ranges=(oldest) ;;
  both) ranges=(newest oldest) ;;
  *) echo "tools/test.sh: BGCRANE_ENGINES must be newest, oldest or both, got '$engines'" >&2; exit 2 ;;
esac
if ! command -v chromium >/dev/null 2>&1; then
  if [ "$(id -u)" = "0" ]; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium
  elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    sudo apt-get update -qq && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium
  else
    echo "tools/test.sh: no chromium and no root: the browser test will be reported as skipped" >&2
  fi
fi
# npm (Debian's package) for the report's 3-D viewer: three.js from the npm registry, bundled
# by tools/build_viewer.sh into validate/report/viewer/dist/ (the browser tests need it).
if ! command -v npm >/dev/null 2>&1; then
  if [ "$(id -u)" = "0" ]; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq npm
  elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    sudo apt-get update -qq && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq npm
  fi
fi
if command -v npm >/dev/null 2>&1; then
  bash tools/build_viewer.sh
else
  echo "tools/test.sh: no npm and no root: the report's 3-D view test will be reported as skipped" >&2
fi
# In CI the browser test must run, never skip.
if [ "${CI:-}" = "true" ]; then
  export BGCRANE_REQUIRE_BROWSER=1
fi
for range in "${ranges[@]}"; do
  if [ "$range" = "newest" ]; then
    venv=.venv
    python3 -m venv "$venv"
    "$venv/bin/pip" install --upgrade --upgrade-strategy eager -e '.[test]'
  else
    venv=.venv-oldest
    python3 -m venv "$venv"
    "$venv/bin/pip" install -e '.[test]' -c constraints/oldest.txt
  fi
  echo "tools/test.sh: the $range engines" >&2
  # A private temporary root: pytest keeps only the last three sessions' folders under
  # /tmp/pytest-of-USER and deletes older ones as a session starts, so another pytest run on
  # the machine (a second suite, the mutation check) would delete this one's kernel cache.
  basetemp="$(mktemp -d "${TMPDIR:-/tmp}/bgcrane-pytest-$range.XXXXXX")"
  # The oldest range pins only the engines and the sweep stack (constraints/oldest.txt): it
  # runs the tests that can reach them (the 'engines' marker; tests/test_ranges.py holds every
  # module to the rule), the tests of bgcrane alone run once, in the newest range.
  select=()
  if [ "$range" = "oldest" ]; then select=(-m engines); fi
  # Both cores (pytest-xdist; BGCRANE_TEST_WORKERS=0 runs in this process): the workers
  # share one kernel cache and run cache (tests/conftest.py), written whole or not at all,
  # and a worker that is idle takes tests queued for the other (worksteal), so the long
  # tests do not leave one core waiting at the end.
  workers=(-n "${BGCRANE_TEST_WORKERS:-auto}" --dist worksteal)
  # The slowest 20 tests are listed at the end of each range: where the suite's time goes.
  "$venv/bin/python" -m pytest --basetemp="$basetemp" "${workers[@]}" --durations=20 \
    ${select[@]+"${select[@]}"} "$@"
  rm -rf "$basetemp"
done
