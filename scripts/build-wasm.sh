#!/usr/bin/env bash
# Builds core-rs to WebAssembly (feature `wasm`, profile `wasm`: core-rs/Cargo.toml says why), generates the JS bindings (--target web) into
# web/src/core-pkg/ and optimises the module with binaryen's wasm-opt from npm (Debian's binaryen 108
# produces broken modules: docs/toolchain.md). Prints the module's size.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=web/src/core-pkg
( cd core-rs && cargo build --profile wasm --target wasm32-unknown-unknown --features wasm --lib )
wasm-bindgen --target web --out-dir "$OUT" core-rs/target/wasm32-unknown-unknown/wasm/facedyn_core.wasm
node_modules/.bin/wasm-opt -O3 \
  --enable-simd --enable-bulk-memory --enable-nontrapping-float-to-int --enable-sign-ext --enable-mutable-globals \
  --enable-reference-types --enable-multivalue \
  "$OUT/facedyn_core_bg.wasm" -o "$OUT/facedyn_core_bg.wasm"
echo "[build-wasm] $OUT/facedyn_core_bg.wasm: $(stat -c %s "$OUT/facedyn_core_bg.wasm") bytes after wasm-opt"
