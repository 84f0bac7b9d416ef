#!/usr/bin/env bash
# The native build's answers the wasm tests compare with bit for bit (core-rs/target/native-*.json): a
# random drive, Experiment 1's inversion, 180 frames of NoseMoCap set up and inverted, and 480 frames of
# JawMoCap with a 30 % test part calibrated and inverted. Builds the CLI (the `ci` profile) if missing.
set -euo pipefail
cd "$(dirname "$0")/../core-rs"
S="${FACEDYN_SHARED:-$(cd ../.. && pwd)/shared}"
F=./target/ci/facedyn
[ -x "$F" ] || cargo build --profile ci --features wasm --bin facedyn
HELD=Mouth_UpR1,Mouth_DownR,Chin_R2
# each written whole, then renamed: the Python test, beside this step, reads native-calibrated.json
# when it is there
write() { # name, CLI arguments…
  local out=target/native-$1.json
  shift
  "$F" "$@" --json > "$out.tmp" && mv "$out.tmp" "$out"
}
write sim simulate --frames 60 --seed 5
write exp1 experiment1
write nose invert "$S/data/animface/NoseMoCap.trc" --range 0:179 --held-out "$HELD"
write calibrated invert "$S/data/animface/JawMoCap.trc" --range 0:479 --held-out "$HELD" --test-split 0.3 --calibrate
echo "native references written"
