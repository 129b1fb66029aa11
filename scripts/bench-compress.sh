#!/usr/bin/env bash
# Benchmark of `btf-trace compress` on a full Bonn-sized dataset (81 × 81 directions, 256² texels,
# 1.3 GB decoded): time, peak resident memory, relative RMSE vs raw and file size at K = 8, 16, 32.
# Takes several minutes; not part of CI. Usage: scripts/bench-compress.sh [WORK_DIR] [K ...]
set -euo pipefail
cd "$(dirname "$0")/.."
work="${1:-${TMPDIR:-/tmp}/btf-trace-bench-compress}"
shift || true
ks=("${@:-8 16 32}")
ks=(${ks[@]})
cargo build --release -p btf-trace
bin=target/release/btf-trace
[ -n "${CARGO_TARGET_DIR:-}" ] && bin="$CARGO_TARGET_DIR/release/btf-trace"
mkdir -p "$work"
if [ ! -f "$work/fabric256/btf.json" ]; then
    rm -rf "$work/fabric256"
    "$bin" synth "$work/fabric256" --size 256 --directions bonn --material fabric
fi
du -sh "$work/fabric256"
for k in "${ks[@]}"; do
    for model in rgb ylog; do
        out="$work/fabric256-k$k-$model.btf"
        /usr/bin/time -v "$bin" compress "$work/fabric256" -o "$out" --components "$k" \
            --color-model "$model" 2>"$work/time-k$k-$model.txt" | sed "s/^/[K=$k $model] /"
        grep -E 'Elapsed \(wall|Maximum resident|Percent of CPU' "$work/time-k$k-$model.txt" \
            | sed "s/^\s*/[K=$k $model] /"
        ls -l "$out" | awk -v k="$k" -v m="$model" '{print "[K=" k " " m "] file bytes: " $5}'
    done
done
