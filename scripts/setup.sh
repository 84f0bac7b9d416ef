#!/usr/bin/env bash
# Installs, idempotently, what a fresh machine of this kind lacks to build and test facedyn:
# the wasm32 target, wasm-bindgen-cli (pinned to the crate's version), and the npm packages.
# System packages for the browser e2e (Debian's chromium) are installed by scripts/setup-browser.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
WB_VERSION=0.2.130

if ! rustup target list --installed | grep -q '^wasm32-unknown-unknown$'; then
  echo "[setup] adding rust target wasm32-unknown-unknown"
  rustup target add wasm32-unknown-unknown
fi

if ! rustup component list --installed | grep -q '^rustfmt'; then
  echo "[setup] adding rustfmt (npm test checks the format)"
  rustup component add rustfmt
fi

if ! command -v wasm-bindgen >/dev/null 2>&1 || ! wasm-bindgen --version | grep -q " ${WB_VERSION}\$"; then
  echo "[setup] installing wasm-bindgen-cli ${WB_VERSION} (about 3 minutes on 2 cores)"
  # Without --locked: the CLI's lockfile pins a dependency version the registry mirror lacks (docs/toolchain.md).
  cargo install wasm-bindgen-cli --version "${WB_VERSION}"
fi

if [ ! -d node_modules ] || [ package.json -nt node_modules/.package-lock.json ] || \
   { [ -f package-lock.json ] && [ package-lock.json -nt node_modules/.package-lock.json ]; }; then
  echo "[setup] installing npm packages"
  export PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1
  if [ -f package-lock.json ]; then npm ci --no-audit --no-fund; else npm install --no-audit --no-fund; fi
fi
echo "[setup] ok"
