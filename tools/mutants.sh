#!/usr/bin/env bash
# The mutation check (tools/mutants.py): curated wrong versions of the core formulas, each of
# which the suite must kill. Sets up .venv as tools/test.sh does if it is missing, then runs
# the check with any arguments passed through (--list, --only ID ...). The last line printed
# is "N killed of M"; the exit status is 0 only when every mutant is killed.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
  .venv/bin/pip install -e '.[test]'
fi
exec .venv/bin/python tools/mutants.py "$@"
