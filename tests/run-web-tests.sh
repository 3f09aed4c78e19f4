#!/usr/bin/env bash
# The web tests: the wasm API in node (wasm-pack test --node), the package's TypeScript
# types (tsc), the built package from JS (node:test), and the page in Debian's headless Chromium
# (playwright-core: end to end, then its page weight). Builds the
# page first (web/build.sh; TOPGEN_WEB_PROFILE=--dev for a quick unoptimised build) and
# installs the npm packages of tests/ from package-lock.json when missing.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

# Release, with the features of the page's build (web/build.sh): the network's tests run
# in reasonable time and burn compiles for wasm once.
echo "== wasm-pack test --node --release crate --features ${TOPGEN_WASM_FEATURES:-model,wgpu}"
wasm-pack --log-level warn test --node --release crate --features "${TOPGEN_WASM_FEATURES:-model,wgpu}"

echo "== web/build.sh ${TOPGEN_WEB_PROFILE:-}"
web/build.sh ${TOPGEN_WEB_PROFILE:-}

if [ ! -d tests/node_modules/playwright-core ] || [ ! -d tests/node_modules/typescript ] || [ tests/package-lock.json -nt tests/node_modules/.package-lock.json ]; then
  (cd tests && npm ci --no-audit --no-fund --loglevel=error)
fi

echo "== tsc: the package's TypeScript types"
tests/node_modules/.bin/tsc --noEmit --strict --target es2022 --module esnext \
  --moduleResolution bundler --lib es2022,dom tests/types-check.ts

echo "== node: the wasm package from JS"
node --test tests/node-api.test.mjs

echo "== seeded tiny() network weights, for the browser test of the network on WebGPU and the CPU"
weights="$(mktemp -d)/tiny.topgenw"
cargo run -q -p topgen --features "${TOPGEN_NATIVE_FEATURES:-wgpu,train}" --example write_weights -- tiny 7 "$weights"

echo "== headless Chromium: the page end to end"
TOPGEN_TEST_WEIGHTS="$weights" node --test tests/e2e.test.mjs

echo "== headless Chromium: page weight (no request leaves the server, gzipped total within budget)"
node tests/page-weight.mjs
