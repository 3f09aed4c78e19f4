#!/usr/bin/env bash
# The README's test command: installs what is missing, then runs every test: the Rust
# tests (unit and integration), the wasm API tests in node (wasm-pack test --node), the
# node package test and the end-to-end test in headless Chromium.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"

tests/setup.sh --browser

echo "== cargo test (native, with the network: --features model)"
cargo test -p topgen --all-targets --features model

echo "== web: wasm API in node, npm package in node, page in headless Chromium"
tests/run-web-tests.sh
