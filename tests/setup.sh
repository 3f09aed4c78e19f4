#!/usr/bin/env bash
# Installs what the build and the tests need and is missing: the wasm32 target,
# wasm-bindgen-cli at the version pinned in Cargo.lock, wasm-pack, Debian's
# mesa-vulkan-drivers (lavapipe: a software Vulkan adapter, so the native wgpu-vs-CPU
# parity test runs without a GPU), Debian's chromium and chromium-driver (browser tests
# only; never a downloaded browser), and the npm packages of tests/. Idempotent: each
# step is skipped when its tool is already there.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"

log() { echo "setup: $*"; }

if ! rustup target list --installed | grep -qx wasm32-unknown-unknown; then
  log "adding the wasm32-unknown-unknown target"
  rustup target add wasm32-unknown-unknown
fi

bindgen_version="$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/version = |"/, ""); print; exit }' Cargo.lock)"
if [ -z "$bindgen_version" ]; then
  echo "setup: cannot find the wasm-bindgen version in Cargo.lock" >&2
  exit 1
fi
if [ "$(wasm-bindgen --version 2>/dev/null | awk '{print $2}')" != "$bindgen_version" ]; then
  log "installing wasm-bindgen-cli $bindgen_version (about 5 minutes)"
  cargo install wasm-bindgen-cli --version "$bindgen_version" --force
fi
if ! command -v wasm-pack >/dev/null; then
  log "installing wasm-pack (about 5 minutes)"
  cargo install wasm-pack
fi

if ! dpkg-query -W -f '${Status}' mesa-vulkan-drivers 2>/dev/null | grep -q "ok installed"; then
  log "installing Debian mesa-vulkan-drivers (lavapipe, for the wgpu tests)"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq mesa-vulkan-drivers
fi

if [ "${1:-}" = "--browser" ]; then
  if ! command -v chromium >/dev/null || ! command -v chromedriver >/dev/null; then
    log "installing Debian chromium and chromium-driver"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver
  fi
  if [ -f tests/package.json ] && [ ! -d tests/node_modules ]; then
    log "installing the npm packages of tests/"
    (cd tests && npm ci --no-audit --no-fund)
  fi
fi
log "ready"
