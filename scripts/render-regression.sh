#!/usr/bin/env bash
# Renders the demo, the Cornell box and every glTF sample found under a samples folder, small and
# fast, and prints one `sha256  name` line per EXR: run it with the binary before and after a change
# that must not change images, and diff the two lists.
#   scripts/render-regression.sh BIN OUTDIR [SAMPLES_DIR]
# BIN: a btf-trace binary; OUTDIR: where the EXRs go; SAMPLES_DIR defaults to ../shared/gltf-samples.
set -euo pipefail
bin=$1
out=$2
repo=$(cd "$(dirname "$0")/.." && pwd)
samples=${3:-$repo/../shared/gltf-samples}
mkdir -p "$out"
render() { # name scene [options...]
  local name=$1 scene=$2
  shift 2
  if ! "$bin" "$scene" -o "$out/$name.exr" --progress none "$@" >"$out/$name.log" 2>&1; then
    echo "render failed: $name (see $out/$name.log)" >&2
    echo "FAILED  $name"
    return
  fi
  (cd "$out" && sha256sum "$name.exr")
}
render demo "$repo/assets/demo/demo.gltf" --width 160 --spp 4
render cornell "$repo/assets/cornell/cornell.gltf" --width 96 --spp 4
if [ -d "$samples" ]; then
  while IFS= read -r scene; do
    rel=${scene#"$samples"/}
    name=$(printf '%s' "$rel" | tr '/' '_')
    render "sample_${name%.*}" "$scene" --width 96 --spp 4
  done < <(find "$samples" \( -name '*.gltf' -o -name '*.glb' \) | sort)
fi
