#!/usr/bin/env bash
# Many lights (#17): a scene with 10^5 point lights must render within 2x the time of one light
# at equal samples. Runs the release build of crates/tracer/tests/many_lights.rs RUNS times (each
# run alternates the two scenes 7 times: fastest-of-7 ratio and the spread of the 7 pair ratios)
# with the 2x bound asserted (BTF_TRACE_TIMING=1). Timing on a shared machine is noisy: look at
# the spread, and rerun when other work is running.
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${RUNS:-3}"
cargo test --release --locked -p tracer --test many_lights --no-run
for i in $(seq 1 "$runs"); do
  echo "== run $i/$runs"
  BTF_TRACE_TIMING=1 cargo test --release --locked -q -p tracer --test many_lights -- --nocapture 2>&1 \
    | grep -E "ratio|block difference|test result"
done
