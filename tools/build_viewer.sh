#!/usr/bin/env bash
# Build the report's 3-D viewer library: three.js from the npm registry (validate/report/viewer/
# package.json and its lock pin three and esbuild), bundled with esbuild into one minified
# classic script, validate/report/viewer/dist/three.bundle.min.js, beside three.js's LICENSE.
# validate inlines that script into index.html (a report opened from file:// can run no
# module import); without it the report shows the lift's GIF instead of the 3-D view.
set -euo pipefail
cd "$(dirname "$0")/../validate/report/viewer"
if ! command -v npm >/dev/null 2>&1; then
  echo "tools/build_viewer.sh: no npm (Debian: apt-get install npm): the report will have no 3-D view" >&2
  exit 1
fi
npm ci --no-audit --no-fund --loglevel=error
mkdir -p dist
node_modules/.bin/esbuild entry.js --bundle --minify --format=iife \
  --global-name=BGCRANE_THREE --legal-comments=eof --log-level=warning \
  --outfile=dist/three.bundle.min.js
cp node_modules/three/LICENSE dist/LICENSE
version="$(node -p 'require("./node_modules/three/package.json").version')"
printf '%s\n' "$version" > dist/VERSION
echo "tools/build_viewer.sh: three.js $version, $(wc -c < dist/three.bundle.min.js) bytes" >&2
