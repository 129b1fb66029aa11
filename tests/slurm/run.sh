#!/usr/bin/env bash
# A real Slurm cluster for `btf-trace farm slurm` (called from .ci/run):
#  1. installs Slurm and munge from Debian packages when missing (needs root and apt-get),
#  2. starts a single-node cluster on localhost (tests/slurm/cluster.sh),
#  3. renders 2 frames of the demo (with a camera and cushion animation written here) x 4 tiles through `farm slurm --submit`, waits, and checks
#     that the merged frames equal local full renders byte for byte,
#  4. submits a second run, cancels one task mid-render (scancel), resubmits, and checks that
#     only the missing part is rendered again and the frames are again the same bytes.
# The cluster is stopped at the end whatever happened (trap). Set SLURM_TEST_KEEP=1 to keep
# the work folder.
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)
t_start=$(date +%s.%N)
elapsed() { awk -v a="$1" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }'; }

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    echo "slurm: installing slurmctld slurmd slurm-client munge (Debian packages)"
    t=$(date +%s.%N)
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        slurmctld slurmd slurm-client munge >/dev/null
    echo "slurm: installed in $(elapsed "$t") s"
fi

# The binary the workspace tests use (a no-op right after `cargo test --workspace`; a plain
# `cargo build` would compile again with other features).
# BTF_TRACE_BIN=path skips this.
if [[ -n "${BTF_TRACE_BIN:-}" ]]; then
    bin=$BTF_TRACE_BIN
else
    cargo test -q --workspace --no-run --locked
    bin="$root/${CARGO_TARGET_DIR:-target}/debug/btf-trace"
    [[ "${CARGO_TARGET_DIR:-}" == /* ]] && bin="$CARGO_TARGET_DIR/debug/btf-trace"
fi

work=$(mktemp -d "${TMPDIR:-/tmp}/btf-slurm.XXXXXX")
cluster="$work/cluster"
cleanup() {
    bash "$root/tests/slurm/cluster.sh" stop "$cluster" || true
    [[ "${SLURM_TEST_KEEP:-}" == 1 ]] || rm -rf "$work"
}
trap cleanup EXIT
export SLURM_CONF="$cluster/slurm.conf"

t=$(date +%s.%N)
bash tests/slurm/cluster.sh start "$cluster"
echo "slurm: single-node cluster up in $(elapsed "$t") s"

# The demo with an animation the test writes (the committed demo has none): the camera dollies
# in and the left cushion turns, keys at 0 and 1/12 s, so frames 1 and 2 (at 24 fps) differ.
# The copy lives in the work folder; its BTF datasets are named by absolute paths.
scene="$work/demo_anim.gltf"
python3 - "$root/assets/demo/demo.gltf" "$scene" "$root/assets/demo" <<'PY'
import base64, json, math, os, struct, sys
src, dst, base = sys.argv[1:4]
doc = json.load(open(src))
for m in doc["materials"]:
    btf = m.get("extras", {}).get("btf")
    if btf:
        m["extras"]["btf"] = os.path.normpath(os.path.join(base, btf))
cam = next(i for i, n in enumerate(doc["nodes"]) if "camera" in n)
cushion = next(i for i, n in enumerate(doc["nodes"]) if n.get("name") == "cushion_left")
t0 = doc["nodes"][cam]["translation"]
r0 = doc["nodes"][cushion]["rotation"]
turn = [0.0, math.sin(0.3), 0.0, math.cos(0.3)]  # 0.6 rad about +Y, after the rest rotation
x, y, z, w = r0
a, b, c, d = turn
r1 = [d * x + a * w + b * z - c * y, d * y - a * z + b * w + c * x,
      d * z + a * y - b * x + c * w, d * w - a * x - b * y - c * z]
times = [0.0, 1.0 / 12.0]
data = struct.pack("<2f", *times)
data += struct.pack("<6f", *t0, t0[0] + 0.15, t0[1] - 0.05, t0[2] - 0.4)
data += struct.pack("<8f", *r0, *r1)
buffer = len(doc["buffers"])
doc["buffers"].append({"byteLength": len(data),
    "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()})
views, accs = doc["bufferViews"], doc["accessors"]
for off, n, typ, comps in [(0, 2, "SCALAR", 1), (8, 2, "VEC3", 3), (32, 2, "VEC4", 4)]:
    views.append({"buffer": buffer, "byteOffset": off, "byteLength": 4 * n * comps})
    acc = {"bufferView": len(views) - 1, "componentType": 5126, "count": n, "type": typ}
    if typ == "SCALAR":
        acc.update(min=[times[0]], max=[times[1]])
    accs.append(acc)
a0 = len(accs) - 3
doc["animations"] = [{"name": "dolly_and_turn",
    "samplers": [{"input": a0, "output": a0 + 1, "interpolation": "LINEAR"},
                 {"input": a0, "output": a0 + 2, "interpolation": "LINEAR"}],
    "channels": [{"sampler": 0, "target": {"node": cam, "path": "translation"}},
                 {"sampler": 1, "target": {"node": cushion, "path": "rotation"}}]}]
json.dump(doc, open(dst, "w"))
PY
# Each task takes a few seconds on one thread, so that a task can be cancelled mid-render.
opts=(--width 64 --height 48 --spp 64 --max-depth 4 --seed 3)
frames=(1 2); farm_frames=(--frames 1..2)
n_tasks=$(( ${#frames[@]} * 4 ))
merged_name() { printf '%s/frame_%04d.exr' "$1" "$2"; }

# Waits until none of the given jobs is pending or running.
wait_jobs() {
    for _ in $(seq 1200); do
        [[ -z "$(squeue -h -j "$(IFS=,; echo "$*")" 2>/dev/null)" ]] && return 0
        sleep 0.25
    done
    echo "error: jobs $* still queued after 300 s" >&2
    squeue >&2
    return 1
}

# farm slurm --submit; prints "RENDER MERGE" job ids.
submit() {
    local out
    out=$("$bin" farm slurm "$scene" "${opts[@]}" "${farm_frames[@]}" --threads 1 --tiles 4 --out "$1" --submit)
    echo "$out" >&2
    echo "$out" | sed -n 's/^submitted: render job \([0-9]*\), merge job \([0-9]*\)$/\1 \2/p'
}

# Local full renders to compare against.
t=$(date +%s.%N)
for f in "${frames[@]}"; do
    "$bin" "$scene" "${opts[@]}" --threads 2 --frame "$f" -o "$work/full_$f.exr" >/dev/null
done
echo "slurm: local full renders in $(elapsed "$t") s"
if cmp -s "$work/full_1.exr" "$work/full_2.exr"; then
    echo "error: frames 1 and 2 of the animated demo are the same image" >&2; exit 1
fi

check_frames() {
    for f in "${frames[@]}"; do
        local m
        m=$(merged_name "$1" "$f")
        [[ -f "$m" ]] || { echo "error: $m was not written; logs:" >&2; tail -n 3 "$1"/logs/* >&2; exit 1; }
        cmp "$m" "$work/full_$f.exr" || { echo "error: $m differs from the local full render" >&2; exit 1; }
    done
}

# Run 1: submit, wait, compare.
t=$(date +%s.%N)
read -r r1 m1 < <(submit "$work/run1")
[[ -n "$r1" && -n "$m1" ]] || { echo "error: farm slurm --submit printed no job ids" >&2; exit 1; }
wait_jobs "$r1" "$m1"
check_frames "$work/run1"
echo "slurm: run 1 (${#frames[@]} frame(s) x 4 tiles) rendered, merged and equal to the full renders in $(elapsed "$t") s"

# Run 2: cancel the last frame's tile 2 once it is rendering, let the rest finish.
t=$(date +%s.%N)
read -r r2 m2 < <(submit "$work/run2")
k=$(( n_tasks - 3 ))
victim="${r2}_$k"
log="$work/run2/logs/render_${r2}_$k.log"
last=${frames[-1]}
# The task is rendering once it has printed its BTF assignments (loading is done).
for _ in $(seq 1200); do
    grep -q '^btf: ' "$log" 2>/dev/null && break
    sleep 0.1
done
state=$(squeue -h -j "$victim" -o '%t' 2>/dev/null || true)
[[ "$state" == R ]] || { echo "error: task $victim was not running when it was to be cancelled (state '${state:-gone}'); make the render longer" >&2; exit 1; }
scancel "$victim"
wait_jobs "$r2" "$m2"
part="$work/run2/parts/frame_${last}_tile_2of4.exr"
if "$bin" merge "$work"/run2/parts/frame_"${last}"_tile_{1,2,3,4}of4.exr -o "$work/check.exr" 2>/dev/null; then
    echo "error: the cancelled part $part merged as if complete" >&2; exit 1
fi
[[ ! -f "$(merged_name "$work/run2" "$last")" ]] || { echo "error: the merge job ran although a task was cancelled" >&2; exit 1; }
echo "slurm: task $victim cancelled mid-render; the merge job did not run"

# Resubmit: only the cancelled part is rendered again.
read -r r3 m3 < <(submit "$work/run2")
wait_jobs "$r3" "$m3"
check_frames "$work/run2"
skipped=$(grep -l "already complete" "$work"/run2/logs/render_"${r3}"_*.log | wc -l)
[[ "$skipped" == $(( n_tasks - 1 )) ]] || { echo "error: the resubmitted array skipped $skipped parts, expected $(( n_tasks - 1 ))" >&2; exit 1; }
echo "slurm: run 2 cancelled, resubmitted ($skipped of $n_tasks parts skipped) and equal to the full renders in $(elapsed "$t") s"
echo "slurm: all checks passed in $(elapsed "$t_start") s"
