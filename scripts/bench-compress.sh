#!/usr/bin/env bash
# Benchmark of `btf-trace compress` on a full Bonn-sized dataset (81 × 81 directions, 256² texels,
# 1.3 GB decoded): wall time, CPU use and peak resident memory (`/usr/bin/time -v`), the relative
# RMSE per channel vs raw that `compress` prints, and file sizes, at each K and colour model.
# Takes several minutes per run; not part of CI. The dataset (~0.3 GB of JPEGs) stays in WORK_DIR
# for re-runs: delete WORK_DIR afterwards.
#   [BIN=...] [MODELS="rgb ylog"] scripts/bench-compress.sh [WORK_DIR] [K ...]
set -euo pipefail
cd "$(dirname "$0")/.."
work="${1:-${TMPDIR:-/tmp}/btf-trace-bench-compress}"
shift || true
ks=("$@")
[ ${#ks[@]} -gt 0 ] || ks=(8 16 32)
read -r -a models <<<"${MODELS:-rgb ylog}"
# BIN=path/to/btf-trace skips the build (e.g. to time an older binary).
bin="${BIN:-}"
if [ -z "$bin" ]; then
    cargo build --release -p btf-trace
    bin="${CARGO_TARGET_DIR:-target}/release/btf-trace"
fi
mkdir -p "$work"
if [ ! -f "$work/fabric256/btf.json" ]; then
    rm -rf "$work/fabric256"
    start=$(date +%s)
    "$bin" synth "$work/fabric256" --size 256 --directions bonn --material fabric
    echo "synth: $(($(date +%s) - start)) s"
fi
"$bin" info "$work/fabric256" | grep -E '^(slices|on disk|decoded)'
for k in "${ks[@]}"; do
    for model in "${models[@]}"; do
        out="$work/fabric256-k$k-$model.btf"
        tag="[K=$k $model]"
        /usr/bin/time -v "$bin" compress "$work/fabric256" -o "$out" --components "$k" \
            --color-model "$model" 2>"$work/time-k$k-$model.txt" | sed "s/^/$tag /"
        # compress reports on stderr too: keep its lines, then time's figures.
        grep -vE '^\s+[A-Z][a-zA-Z ()/:%-]+: ' "$work/time-k$k-$model.txt" | grep -v '^\s*$' \
            | sed "s/^/$tag /" || true
        grep -E 'User time|System time|Elapsed \(wall|Maximum resident|Percent of CPU' "$work/time-k$k-$model.txt" \
            | sed -E "s/^\s*/$tag /"
        echo "$tag file bytes: $(stat -c %s "$out")"
    done
done
