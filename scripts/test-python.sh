#!/usr/bin/env bash
# The Python package: a virtual environment in target/ (made once; nothing installed globally) with
# maturin and NumPy (pinned), the wheel built by maturin from python/ (the `ci` profile: optimised,
# without full LTO) and installed into it with pip, then python/tests/test_facedyn.py against the CLI
# (core-rs/target/ci/facedyn, built if missing). The build shares core-rs/target (the core's dependencies
# compiled once). Prints "python: N passed, M failed".
set -euo pipefail
cd "$(dirname "$0")/.."
export FACEDYN_SHARED="${FACEDYN_SHARED:-$(cd .. && pwd)/shared}"
VENV=target/venv-python
source scripts/venv.sh
venv "$VENV" 'import numpy, maturin' maturin==1.16.0 numpy==2.4.6
F=core-rs/target/ci/facedyn
[ -x "$F" ] || (cd core-rs && cargo build --profile ci --bin facedyn)
WHEELS=target/wheels
rm -rf "$WHEELS"
CARGO_TARGET_DIR=core-rs/target "$VENV/bin/maturin" build --quiet --profile ci -m python/Cargo.toml \
  --interpreter "$VENV/bin/python" -o "$WHEELS"
"$VENV/bin/pip" install -q --force-reinstall --no-deps "$WHEELS"/facedyn-*.whl
echo "[python] installed $(ls "$WHEELS")"
FACEDYN_CLI="$PWD/$F" "$VENV/bin/python" python/tests/test_facedyn.py
