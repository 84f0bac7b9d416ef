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
"$F" simulate --frames 60 --seed 5 --json > target/native-sim.json
"$F" experiment1 --json > target/native-exp1.json
"$F" invert "$S/data/animface/NoseMoCap.trc" --range 0:179 --held-out "$HELD" --json > target/native-nose.json
"$F" invert "$S/data/animface/JawMoCap.trc" --range 0:479 --held-out "$HELD" --test-split 0.3 --calibrate --json \
  > target/native-calibrated.json
echo "native references written"
