#!/usr/bin/env bash
# Builds everything the page needs, idempotently (fast when nothing changed):
#   web/pkg/     the wasm package (wasm-pack --target web), merged with pkg-config/
#   web/vendor/  three.js copied from npm (the page loads it through an import map; no CDN)
# Afterwards any static file server on the repository root serves /index.html.
#
# Usage: web/build.sh [--dev]     (--dev: unoptimised wasm, for quick iteration)
# TOPGEN_WASM_FEATURES picks the crate features of the wasm (default `model,wgpu`: the
# network on WebGPU where the browser has an adapter, else on the CPU; `model` alone is
# CPU only and about a sixth of the size).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

profile=--release
for arg in "$@"; do
  case "$arg" in
    --dev) profile=--dev ;;
    *) echo "usage: web/build.sh [--dev]" >&2; exit 2 ;;
  esac
done

need() {
  command -v "$1" >/dev/null || { echo "web/build.sh: '$1' is missing ($2)" >&2; exit 1; }
}
need wasm-pack "cargo install wasm-pack"
need wasm-bindgen "cargo install wasm-bindgen-cli --version <the wasm-bindgen version in Cargo.lock>"
need node "Node.js 18 or newer"
need npm "Node.js 18 or newer"

# The wasm package. wasm-pack cannot download its tools here: it uses wasm-bindgen from
# PATH, which must match Cargo.lock (wasm-opt is off in crate/Cargo.toml, see TOOLCHAIN.md).
want="$(grep -A1 '^name = "wasm-bindgen"$' Cargo.lock | sed -n 's/^version = "\(.*\)"/\1/p')"
have="$(wasm-bindgen --version | awk '{print $2}')"
if [ "$want" != "$have" ]; then
  echo "web/build.sh: wasm-bindgen $have on PATH, Cargo.lock wants $want" >&2
  exit 1
fi
wasm-pack --log-level warn build crate "$profile" --target web \
  --out-dir ../web/pkg --out-name topgen -- --features "${TOPGEN_WASM_FEATURES:-model,wgpu}"
node web/merge-package.mjs pkg-config web/pkg
# Function names only serve stack traces; the release page does without (1 MB gzipped).
if [ "$profile" = --release ]; then node web/strip-wasm-names.mjs web/pkg/topgen_bg.wasm; fi

# three.js, pinned in web/package-lock.json.
if [ ! -d web/node_modules/three ] || [ web/package-lock.json -nt web/node_modules/.package-lock.json ]; then
  (cd web && npm ci --no-audit --no-fund --loglevel=error)
fi
three=web/node_modules/three
copy() { mkdir -p "$(dirname "$2")"; cmp -s "$1" "$2" || cp "$1" "$2"; }
copy "$three/build/three.module.js" web/vendor/three/three.module.js
copy "$three/build/three.core.js" web/vendor/three/three.core.js
copy "$three/LICENSE" web/vendor/three/LICENSE
for addon in controls/OrbitControls.js lines/LineSegments2.js lines/LineSegmentsGeometry.js lines/LineMaterial.js; do
  copy "$three/examples/jsm/$addon" "web/vendor/three/addons/$addon"
done

wasm_kib() { echo "$(( ($1 + 1023) / 1024 )) KiB"; }
raw="$(wc -c < web/pkg/topgen_bg.wasm)"
gz="$(gzip -9 -c web/pkg/topgen_bg.wasm | wc -c)"
echo "web/build.sh: built web/pkg (wasm $(wasm_kib "$raw") raw, $(wasm_kib "$gz") gzipped) and web/vendor;" \
  "node tests/page-weight.mjs measures everything the page downloads"
