#!/usr/bin/env bash
# The README's test command: installs what is missing, then runs every test: the Rust
# tests (unit and integration, with the network on the CPU and on wgpu: Mesa lavapipe
# without a GPU, where the wgpu-vs-CPU parity test must find an adapter or fail), the
# wasm API tests in node (wasm-pack test --node), the node package test and the
# end-to-end test in headless Chromium.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"

tests/setup.sh --browser

# wgpu and lavapipe look for a runtime directory; without one they print warnings.
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"

# `wgpu` and `train` include `model`: burn compiles once, with both backends and autodiff.
echo "== cargo test (native, with the network on CPU and wgpu and its training: --features wgpu,train)"
cargo test -p topgen --all-targets --features wgpu,train

echo "== web: wasm API in node, npm package in node, page in headless Chromium"
tests/run-web-tests.sh
