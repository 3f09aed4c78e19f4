#!/usr/bin/env bash
# The README's main command: installs what is missing (tests/setup.sh), builds the page
# (web/build.sh, release wasm; pass --dev for a quick unoptimised build) and serves the
# repository root on 127.0.0.1 (PORT, default 8080). The page opens with the sample mesh.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

tests/setup.sh
web/build.sh "$@"

port="${PORT:-8080}"
echo "TopGen-rs: http://127.0.0.1:${port}/index.html  (Ctrl-C stops)"
exec python3 -m http.server "$port" --bind 127.0.0.1 --directory "$root"
