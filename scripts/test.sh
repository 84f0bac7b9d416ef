#!/usr/bin/env bash
# Every test of the project, as `npm test` runs it: the format check (prettier, rustfmt), cargo (unit, integration and doctests, with the
# `wasm` feature so that the Engine's doctest runs natively too), the wasm build under
# Node (vitest, the same module the browser loads), the field's C3D readers on the CLI's exports (a venv in target/), the Python package against the CLI (another venv), the TypeScript unit tests, a type check, and the
# browser end-to-end test in headless Chromium. Ends with one line "tests: N passed, M failed".
set -uo pipefail
cd "$(dirname "$0")/.."
export FACEDYN_SHARED="${FACEDYN_SHARED:-$(cd .. && pwd)/shared}"
mkdir -p target
LOG=target/test-logs
rm -rf "$LOG"; mkdir -p "$LOG"
failed_step=""
step_times=""
cpu_now() { # sets CPU to the CPU time (user + system) of the children waited for so far, in whole seconds
  times > "$LOG/.times" # `times` in this shell: in a subshell it would count only the subshell's children
  CPU=$(tail -1 "$LOG/.times" | awk '{ t = 0; for (i = 1; i <= 2; i++) { split($i, a, "m"); t += a[1] * 60 + a[2] } printf "%d", t }')
}
step() { # name, command... (the step's wall time and, after the slash, its CPU time)
  local name=$1; shift
  local t0=$SECONDS c0
  cpu_now; c0=$CPU
  echo "=== $name"
  if ! "$@" 2>&1 | tee "$LOG/$name.log"; then failed_step="${failed_step} $name"; fi
  cpu_now
  step_times="${step_times} $name $((SECONDS - t0))s/$((CPU - c0))s"
}
# A step beside the foreground ones (two cores: a test process next to a build or tests that leave one idle): its
# output goes to its log alone and is printed when it is waited for; its wall time is its own, its CPU
# time is counted in the step that waits for it.
declare -A bg_pid=()
declare -A bg_t0=()
step_beside() { # name, command...
  local name=$1; shift
  echo "=== $name (beside the next steps)"
  bg_t0[$name]=$SECONDS
  ( "$@" > "$LOG/$name.log" 2>&1 ) &
  bg_pid[$name]=$!
}
wait_step() { # name
  local name=$1 rc
  wait "${bg_pid[$name]}"; rc=$?
  echo "=== $name (done)"
  cat "$LOG/$name.log"
  [ "$rc" -eq 0 ] || failed_step="${failed_step} $name"
  step_times="${step_times} $name $((SECONDS - ${bg_t0[$name]}))s"
}
set -e
bash scripts/setup.sh
set +e
step format bash -c 'npx prettier --check . && (cd core-rs && cargo fmt --check) && (cd python && cargo fmt --check) && echo "formatted"'
step cargo bash -c 'cd core-rs && cargo test --profile ci --features wasm'
# (built beside cargo's tests it gained nothing: both compile on both cores)
step wasm-build bash scripts/build-wasm.sh
step native-reference bash scripts/native-references.sh
# the Python package (a build, then one test process) beside the wasm tests and the type check
step_beside python bash scripts/test-python.sh
step vitest npx vitest run
step typecheck bash -c 'npx tsc --noEmit -p web/tsconfig.json && npx tsc --noEmit -p web/tsconfig.worker.json'
step c3d-readers bash scripts/c3d-readers.sh
wait_step python
step e2e bash -c 'bash scripts/setup-browser.sh && npx vite build --config web/vite.config.ts && node tests/e2e/run.mjs'

passed=0; failed=0
for f in $(grep -ho "test result: [a-zA-Z]*\. [0-9]* passed; [0-9]* failed" "$LOG/cargo.log" | sed 's/.*\. \([0-9]*\) passed; \([0-9]*\) failed/\1:\2/'); do
  passed=$((passed + ${f%%:*})); failed=$((failed + ${f##*:}))
done
v=$(sed 's/\x1b\[[0-9;]*m//g' "$LOG/vitest.log" | grep -E "^ +Tests " | tail -1)
vp=$(echo "$v" | grep -o "[0-9]* passed" | grep -o "[0-9]*" || true); vf=$(echo "$v" | grep -o "[0-9]* failed" | grep -o "[0-9]*" || true)
passed=$((passed + ${vp:-0})); failed=$((failed + ${vf:-0}))
r=$(grep -E "^c3d-readers: [0-9]+ passed, [0-9]+ failed" "$LOG/c3d-readers.log" | tail -1)
rp=$(echo "$r" | sed -n 's/^c3d-readers: \([0-9]*\) passed.*/\1/p'); rf=$(echo "$r" | sed -n 's/.* \([0-9]*\) failed.*/\1/p')
passed=$((passed + ${rp:-0})); failed=$((failed + ${rf:-0}))
y=$(grep -E "^python: [0-9]+ passed, [0-9]+ failed" "$LOG/python.log" | tail -1)
yp=$(echo "$y" | sed -n 's/^python: \([0-9]*\) passed.*/\1/p'); yf=$(echo "$y" | sed -n 's/.* \([0-9]*\) failed.*/\1/p')
passed=$((passed + ${yp:-0})); failed=$((failed + ${yf:-0}))
e=$(grep -E "^e2e: [0-9]+ passed, [0-9]+ failed" "$LOG/e2e.log" | tail -1)
ep=$(echo "$e" | sed -n 's/^e2e: \([0-9]*\) passed, \([0-9]*\) failed.*/\1/p'); ef=$(echo "$e" | sed -n 's/^e2e: \([0-9]*\) passed, \([0-9]*\) failed.*/\2/p')
passed=$((passed + ${ep:-0})); failed=$((failed + ${ef:-0}))
if [ -n "$failed_step" ] && [ "$failed" -eq 0 ]; then failed=1; fi
cpu_now
echo "step times:$step_times (wall/CPU; $((SECONDS / 60)) min $((SECONDS % 60)) s, ${CPU} s CPU in all)"
[ -n "$failed_step" ] && echo "failed steps:$failed_step"
echo "tests: $passed passed, $failed failed"
[ -z "$failed_step" ] && [ "$failed" -eq 0 ]
