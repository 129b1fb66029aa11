#!/usr/bin/env bash
# The demo scene with its datasets factored (issue 11): compresses both demo datasets at K
# components, then renders the demo at equal samples with --smooth, with the raw folders (cache
# holding everything), with the `.btf` files, and with the raw folders under a cache of 10 % of
# their decoded size. Prints render time, rays per sample, BTF time per evaluation and the
# relative RMSE of each image against the full-cache raw render. Not part of CI.
#   [EXACT10=1] scripts/bench-factored-render.sh [WORK_DIR] [K] [SPP]
set -euo pipefail
cd "$(dirname "$0")/.."
work="${1:-${TMPDIR:-/tmp}/btf-trace-bench-factored-render}"
k="${2:-16}"
spp="${3:-16}"
target="${CARGO_TARGET_DIR:-target}"
cargo build --release -p btf-trace
# Separately: an example pulls in dev-dependencies, which would change the features of btf-trace's build.
cargo build --release -p tracer --example exr_diff
bin="$target/release/btf-trace"
diff="$target/release/examples/exr_diff"
mkdir -p "$work"
for d in fabric corduroy; do
    [ -f "$work/$d-k$k.btf" ] || "$bin" compress "assets/btf/$d" -o "$work/$d-k$k.btf" \
        --components "$k" | sed "s/^/[compress $d K=$k] /"
done
# Decoded bytes of both raw datasets, for the 10 % budget.
decoded=0
for d in fabric corduroy; do
    # `info` prints e.g. "decoded   16.0 MiB (12.0 KiB per slice; ...)".
    b=$("$bin" info "assets/btf/$d" | awk '/^decoded/ { printf "%d", $2 * ($3 == "GiB" ? 2^30 : 2^20) }')
    decoded=$((decoded + b))
done
tenth=$((decoded / 10))
echo "raw datasets: $decoded bytes decoded; 10 % cache = $tenth bytes"
render() { # name [options...]
    local name=$1
    shift
    "$bin" assets/demo/demo.gltf -o "$work/$name.exr" --spp "$spp" --progress none "$@" \
        >"$work/$name.log" 2>&1
    local line
    line=$(grep -E ' spp in ' "$work/$name.log")
    local secs rays samples
    secs=$(sed -E 's/.* spp in ([0-9.]+) s.*/\1/' <<<"$line")
    # Samples exactly (W·H·spp; the printed rate has two decimals), rays from the rate.
    samples=$(sed -E 's/.*: ([0-9]+)x([0-9]+) at ([0-9]+) spp.*/\1*\2*\3/' <<<"$line")
    rays=$(sed -E 's/.* ([0-9.]+) M rays\/s.*/\1/' <<<"$line")
    local rps
    rps=$(python3 -c "print(f'{$rays * 1e6 * $secs / ($samples):.2f}')")
    local evals=0 btf_s=0
    while read -r n s; do
        evals=$((evals + n))
        btf_s=$(python3 -c "print($btf_s + $s)")
    done < <(grep -E '^btf .* evaluations' "$work/$name.log" \
        | sed -E 's/.*: ([0-9]+) evaluations, ([0-9.]+) s in BTF.*/\1 \2/')
    local per_eval="-"
    [ "$evals" -gt 0 ] && per_eval=$(python3 -c "print(f'{$btf_s / $evals * 1e9:.0f} ns')")
    printf '%-22s %7.2f s  %5s rays/sample  %10d BTF evaluations, %s per evaluation (summed over threads)\n' \
        "$name" "$secs" "$rps" "$evals" "$per_eval"
    echo "$secs" >"$work/$name.secs"
}
render smooth --smooth
render raw
render factored --btf "fabric=$work/fabric-k$k.btf" --btf "curtain=$work/corduroy-k$k.btf"
render raw-cache10 --btf-cache "$tenth"
# The exact filter under that budget decodes on almost every lookup (tens of times slower):
# only with EXACT10=1.
[ -n "${EXACT10:-}" ] && render raw-cache10-exact --btf-cache "$tenth" --btf-filter exact
ratio() { python3 -c "print(f'{$(cat "$work/$1.secs") / $(cat "$work/$2.secs"):.2f}')"; }
echo "factored / smooth: $(ratio factored smooth)x   raw / smooth: $(ratio raw smooth)x"
echo "raw-cache10 / factored: $(ratio raw-cache10 factored)x"
[ -n "${EXACT10:-}" ] && echo "raw-cache10-exact / factored: $(ratio raw-cache10-exact factored)x"
for name in factored raw-cache10 raw-cache10-exact smooth; do
    [ -f "$work/$name.exr" ] && echo "$name vs raw: $("$diff" "$work/raw.exr" "$work/$name.exr")"
done
