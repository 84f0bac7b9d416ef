#!/usr/bin/env bash
# The field's C3D readers (ezc3d and the `c3d` package, pinned) open facedyn's exports: a virtual
# environment in target/ (made once, nothing installed globally), the CLI's exports of JawMoCap (the
# markers' nodes at 60 Hz; every skin node resampled to 100 Hz, past 255 labels), then
# tests/readers/c3d_readers.py. Prints "c3d-readers: N passed, M failed".
set -euo pipefail
cd "$(dirname "$0")/.."
S="${FACEDYN_SHARED:-$(cd .. && pwd)/shared}"
VENV=target/venv-readers
source scripts/venv.sh
venv "$VENV" 'import c3d, ezc3d' c3d==0.6.0 ezc3d==1.7.2
F=core-rs/target/ci/facedyn
[ -x "$F" ] || (cd core-rs && cargo build --profile ci --bin facedyn)
OUT=target/c3d-readers
mkdir -p "$OUT"
"$F" invert "$S/data/animface/JawMoCap.trc" --range 0:299 --export-c3d "$OUT/markers.c3d" --export-trc "$OUT/markers.trc" --json > /dev/null
"$F" invert "$S/data/animface/JawMoCap.trc" --range 0:119 --export-nodes all --export-rate 100 --export-c3d "$OUT/all.c3d" --export-trc "$OUT/all.trc" --json > /dev/null
"$VENV/bin/python" tests/readers/c3d_readers.py "$OUT/markers.c3d" "$OUT/markers.trc" "$OUT/all.c3d" "$OUT/all.trc"
