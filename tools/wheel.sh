#!/usr/bin/env bash
# The package as an index would serve it (issue 37): `python -m build` makes the sdist and
# the wheel, a fresh virtual environment installs the wheel (not editable, the data inside
# it), and validate runs from another directory, where no models/ folder is at hand.
# Uses .venv's build (the test extra); the fresh environment gets the wheel's own
# dependencies from the package index. Prints the JSON's verdict; exit 0 only when the
# sdist and the wheel were built and the run passed.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
  .venv/bin/pip install -e '.[test]'
fi
# The report's 3-D viewer (three.js from the npm registry) goes into the wheel as package data
# when it is built: build it first, so the installed wheel's report has the view.
viewer=0
if bash tools/build_viewer.sh; then viewer=1; else
  echo "tools/wheel.sh: the viewer was not built: the wheel's reports will say so" >&2; fi
work="$(mktemp -d "${TMPDIR:-/tmp}/bgcrane-wheel.XXXXXX")"
trap 'rm -rf "$work"' EXIT
.venv/bin/python -m build --outdir "$work/dist" . >"$work/build.log" 2>&1 || {
  tail -20 "$work/build.log" >&2; exit 1; }
ls "$work"/dist/*.tar.gz "$work"/dist/*.whl >/dev/null
python3 -m venv "$work/venv"
"$work/venv/bin/pip" install -q "$work"/dist/*.whl
if [ "$viewer" = 1 ]; then  # the wheel holds the bundle, and the installed package finds it
  "$work/venv/bin/python" -c 'from validate.report.view3d import library, three_version
assert library() is not None, "the wheel has no 3-D viewer bundle"
print("tools/wheel.sh: the wheel holds the 3-D viewer (three.js", three_version() + ")")'
fi
mkdir "$work/elsewhere"
cd "$work/elsewhere"
"$work/venv/bin/validate" --model pendulum --no-report --quiet --json "$work/pendulum.json"
"$work/venv/bin/python" - "$work/pendulum.json" <<'PY'
import json, sys
import bgcrane
doc = json.load(open(sys.argv[1]))
where = bgcrane.MODELS_DIR
assert "site-packages" in str(where), where  # the wheel's own data, not a checkout's
print(f"tools/wheel.sh: the wheel's validate --model pendulum passed={doc['passed']}, "
      f"{doc['summary']['checks']} checks, data from {where.name}/ in site-packages")
sys.exit(0 if doc["passed"] else 1)
PY
