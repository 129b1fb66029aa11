#!/usr/bin/env python3
"""btf-trace beside Mitsuba 3 (`llvm_ad_rgb`, `path`, `independent`) on the render bench's scenes.

    python3 bench/mitsuba_side_by_side.py [--bin target/release/btf-trace] [--spp 16] [--reps 2]

Both renderers get the same glTF scene (converted here for Mitsuba: triangles merged per material,
node transforms applied, perspective camera, point lights, Lambertian base colours as two-sided
`diffuse`), resolution, samples per pixel and path depth (Mitsuba's `max_depth` = ours + 1, as it
counts the camera vertex), a one-pixel box filter, and 2 threads. The error of each is the relMSE
(mean of (x - r)^2 / (r^2 + 1e-2), as in `benches/render.rs`) against the render bench's own cached
1024-spp reference, so run `cargo bench -p tracer --bench render` once first (it writes the
sphere scene and the references into `<target>/bench-render/`). Times are render times only
(Mitsuba: the second `mi.render` of a scene, after its kernels are compiled; btf-trace: the
tracing time it prints, BVH build excluded), wall clock, the fastest of --reps. By default the
times come from renders at the issue's sizes (Cornell 512² and spheres 640×360, 64 spp), where
start-up costs do not dominate, and the relMSE from renders at the bench's sizes and spp (where the
cached reference is), averaged over --reps seeds: at equal samples the relMSE ratio does not
depend on the image size. `--timing bench` times the bench-size renders instead; `--clock cpu`
compares CPU times (for a machine shared with other jobs).

Prints per scene: time, relMSE and efficiency 1/(time x relMSE) of each, and the ratios
btf-trace / Mitsuba. Skips cleanly (exit 0) when the `mitsuba` module is not importable
(`pip install mitsuba numpy` into a virtual environment). The LLVM backend needs a shared
libLLVM new enough for Dr.Jit's code (Debian 12's libllvm15 aborts with "Cannot select: fminimum";
`apt-get install libllvm19` works): unless DRJIT_LIBLLVM_PATH is set, the newest libLLVM >= 16
found in the usual library folders is used. Not part of CI.
"""
import argparse
import json
import math
import os
import re
import resource
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def target_dir():
    return os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))


# The render bench's cases (benches/render.rs default sizes).
CASES = [
    {"name": "cornell", "gltf": os.path.join(ROOT, "assets/cornell/cornell.gltf"), "w": 128, "h": 128, "depth": 64,
     "full": (512, 512, 64)},
    {"name": "spheres", "gltf": os.path.join(target_dir(), "bench-render/spheres.gltf"), "w": 160, "h": 90, "depth": 8,
     "full": (640, 360, 64)},
]


def quat_to_mat(q):
    x, y, z, w = q
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]


def node_matrix(node, np):
    if "matrix" in node:
        return np.array(node["matrix"], dtype=np.float64).reshape(4, 4).T
    m = np.eye(4)
    r = np.array(quat_to_mat(node.get("rotation", [0, 0, 0, 1])))
    s = np.array(node.get("scale", [1, 1, 1]), dtype=np.float64)
    m[:3, :3] = r * s[None, :]
    m[:3, 3] = node.get("translation", [0, 0, 0])
    return m


def accessor(doc, bins, i, np):
    a = doc["accessors"][i]
    v = doc["bufferViews"][a["bufferView"]]
    dtype = {5126: np.float32, 5125: np.uint32, 5123: np.uint16, 5121: np.uint8}[a["componentType"]]
    comps = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[a["type"]]
    off = v.get("byteOffset", 0) + a.get("byteOffset", 0)
    data = np.frombuffer(bins[v["buffer"]], dtype=dtype, count=a["count"] * comps, offset=off)
    return data.reshape(a["count"], comps) if comps > 1 else data


def load_gltf(path, np):
    """Triangles per material (world space, with normals where the mesh has them), camera, lights."""
    doc = json.load(open(path))
    here = os.path.dirname(path)
    bins = []
    for b in doc["buffers"]:
        uri = b["uri"]
        if uri.startswith("data:"):
            import base64

            bins.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            bins.append(open(os.path.join(here, uri), "rb").read())
    per_material = {}
    camera = None
    lights = []
    light_defs = doc.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])

    def visit(ni, parent):
        node = doc["nodes"][ni]
        m = parent @ node_matrix(node, np)
        if "mesh" in node:
            nm = np.linalg.inv(m[:3, :3]).T
            for prim in doc["meshes"][node["mesh"]]["primitives"]:
                p = accessor(doc, bins, prim["attributes"]["POSITION"], np).astype(np.float64)
                p = p @ m[:3, :3].T + m[:3, 3]
                n = None
                if "NORMAL" in prim["attributes"]:
                    n = accessor(doc, bins, prim["attributes"]["NORMAL"], np).astype(np.float64) @ nm.T
                    n /= np.linalg.norm(n, axis=1, keepdims=True)
                idx = (
                    accessor(doc, bins, prim["indices"], np).astype(np.int64)
                    if "indices" in prim
                    else np.arange(len(p), dtype=np.int64)
                )
                per_material.setdefault((prim.get("material", -1), n is not None), []).append((p, n, idx.reshape(-1, 3)))
        if "camera" in node:
            nonlocal camera
            if camera is None:
                camera = (doc["cameras"][node["camera"]], m)
        ext = node.get("extensions", {}).get("KHR_lights_punctual")
        if ext is not None:
            lights.append((light_defs[ext["light"]], m))
        for c in node.get("children", []):
            visit(c, m)

    for ni in doc["scenes"][doc.get("scene", 0)]["nodes"]:
        visit(ni, np.eye(4))
    return doc, per_material, camera, lights


def write_ply(path, p, n, tris, np):
    with open(path, "wb") as f:
        head = ["ply", "format binary_little_endian 1.0", "element vertex %d" % len(p)]
        head += ["property float x", "property float y", "property float z"]
        if n is not None:
            head += ["property float nx", "property float ny", "property float nz"]
        head += ["element face %d" % len(tris), "property list uchar int vertex_indices", "end_header"]
        f.write(("\n".join(head) + "\n").encode())
        verts = np.hstack([p, n]) if n is not None else p
        f.write(verts.astype("<f4").tobytes())
        faces = np.zeros(len(tris), dtype=[("c", "u1"), ("i", "<i4", (3,))])
        faces["c"] = 3
        faces["i"] = tris
        f.write(faces.tobytes())


def mitsuba_scene(mi, np, path, w, h, depth, spp, tmp):
    doc, per_material, camera, lights = load_gltf(path, np)
    cam, m = camera
    origin = m[:3, 3]
    target = origin + m[:3, :3] @ np.array([0, 0, -1.0])
    up = m[:3, :3] @ np.array([0, 1.0, 0])
    scene = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": depth + 1},
        "sensor": {
            "type": "perspective",
            "fov": math.degrees(cam["perspective"]["yfov"]),
            "fov_axis": "y",
            "near_clip": 1e-3,
            "to_world": mi.ScalarTransform4f().look_at(origin=origin.tolist(), target=target.tolist(), up=up.tolist()),
            "film": {"type": "hdrfilm", "width": w, "height": h, "rfilter": {"type": "box"}, "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": spp},
        },
    }
    for k, (light, lm) in enumerate(lights):
        assert light["type"] == "point", "only point lights are converted"
        c = [x * light.get("intensity", 1.0) for x in light.get("color", [1, 1, 1])]
        scene["light%d" % k] = {"type": "point", "position": lm[:3, 3].tolist(), "intensity": {"type": "rgb", "value": c}}
    for k, ((mat, has_n), parts) in enumerate(per_material.items()):
        ps, ns, ts, base = [], [], [], 0
        for p, n, t in parts:
            ps.append(p)
            ns.append(n)
            ts.append(t + base)
            base += len(p)
        ply = os.path.join(tmp, "m%d.ply" % k)
        write_ply(ply, np.vstack(ps), np.vstack(ns) if has_n else None, np.vstack(ts), np)
        colour = [0.8, 0.8, 0.8]
        if mat >= 0:
            colour = doc["materials"][mat].get("pbrMetallicRoughness", {}).get("baseColorFactor", [1, 1, 1, 1])[:3]
        scene["mesh%d" % k] = {
            "type": "ply",
            "filename": ply,
            "face_normals": not has_n,
            "bsdf": {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": colour}}},
        }
    return mi.load_dict(scene)


def rel_mse(img, ref, np):
    img = np.asarray(img, dtype=np.float64)[..., :3]
    ref = np.asarray(ref, dtype=np.float64)[..., :3]
    return float(np.mean((img - ref) ** 2 / (ref * ref + 1e-2)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin", default=os.path.join(target_dir(), "release/btf-trace"))
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--reps", type=int, default=2, help="renders per renderer, scene and kind (fastest time, mean relMSE)")
    ap.add_argument("--only", choices=[c["name"] for c in CASES])
    ap.add_argument("--timing", choices=["full", "bench"], default="full")
    ap.add_argument("--clock", choices=["wall", "cpu"], default="wall",
                    help="cpu: CPU time of the render (Mitsuba: the process's, around mi.render; btf-trace: "
                         "the child's, scene loading and BVH build included), which other jobs on a shared "
                         "machine disturb much less than wall time")
    args = ap.parse_args()
    if "DRJIT_LIBLLVM_PATH" not in os.environ:
        found = []
        for d in ["/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/lib64", "/usr/lib"]:
            for f in os.listdir(d) if os.path.isdir(d) else []:
                m = re.fullmatch(r"libLLVM(?:-|\.so\.)(\d+)(?:\.so)?(?:\.\d+)*", f)
                if m and int(m.group(1)) >= 16:
                    found.append((int(m.group(1)), os.path.join(d, f)))
        if found:
            os.environ["DRJIT_LIBLLVM_PATH"] = max(found)[1]
    try:
        import mitsuba as mi
        import numpy as np
    except ImportError as e:
        print("skipped: %s (pip install mitsuba numpy)" % e)
        return 0
    try:
        mi.set_variant("llvm_ad_rgb")
    except Exception as e:  # no libLLVM
        print("skipped: mitsuba's llvm_ad_rgb variant is unavailable: %s" % e)
        return 0
    if not os.path.exists(args.bin):
        print("error: no btf-trace binary at %s (cargo build --release -p btf-trace, or --bin)" % args.bin)
        return 2
    print("mitsuba %s llvm_ad_rgb, relMSE at the bench's sizes and %d spp (mean of %d seeds), times at %s sizes; btf-trace %s"
          % (mi.__version__, args.spp, args.reps, "the issue's" if args.timing == "full" else "the bench's", args.bin))
    print("%-8s %-22s %8s %9s %9s" % ("scene", "renderer", "cpu s" if args.clock == "cpu" else "time s", "relMSE",
                                       "1/(t·e)"))
    tmp = tempfile.mkdtemp(prefix="btf-mitsuba-")
    for case in CASES:
        if args.only and case["name"] != args.only:
            continue
        w, h, depth = case["w"], case["h"], case["depth"]
        ref_path = os.path.join(target_dir(), "bench-render", "%s-%dx%d-d%d-1024spp.exr" % (case["name"], w, h, depth))
        if not (os.path.exists(case["gltf"]) and os.path.exists(ref_path)):
            print("%s: skipped, run `cargo bench -p tracer --bench render` first (missing %s)" % (case["name"], ref_path))
            continue
        ref = np.array(mi.Bitmap(ref_path))
        tw, th, tspp = case["full"] if args.timing == "full" else (w, h, args.spp)
        rows = []

        def mitsuba(rw, rh, spp, seeds):
            # The first render of a scene compiles its kernels: not timed.
            scene = mitsuba_scene(mi, np, case["gltf"], rw, rh, depth, spp, tmp)
            np.array(mi.render(scene, spp=spp, seed=1000))
            out = []
            for seed in range(seeds):
                t0, c0 = time.perf_counter(), time.process_time()
                img = np.array(mi.render(scene, spp=spp, seed=seed))
                t = time.perf_counter() - t0 if args.clock == "wall" else time.process_time() - c0
                out.append((t, img))
            return out

        def ours(sampler, rw, rh, spp, seeds):
            out = []
            for seed in range(seeds):
                exr = os.path.join(tmp, "%s-%s.exr" % (case["name"], sampler))
                cmd = [args.bin, case["gltf"], "--width", str(rw), "--height", str(rh), "--spp", str(spp),
                       "--max-depth", str(depth), "--threads", "2", "--seed", str(seed + 1),
                       "--sampler", sampler, "--progress", "none", "-o", exr]
                r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                res = subprocess.run(cmd, capture_output=True, text=True)
                r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                if res.returncode != 0:
                    raise RuntimeError("%s failed: %s" % (" ".join(cmd), res.stderr.strip()))
                m = re.search(r" in ([0-9.]+) s \(", res.stderr + res.stdout)
                cpu = (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime)
                out.append((float(m.group(1)) if args.clock == "wall" else cpu, np.array(mi.Bitmap(exr))))
            return out

        renderers = [("mitsuba path indep", mitsuba)]
        renderers += [("btf-trace " + smp, lambda *a, smp=smp: ours(smp, *a)) for smp in ["independent", "sobol"]]
        for name, run in renderers:
            errs = [rel_mse(img, ref, np) for _, img in run(w, h, args.spp, args.reps)]
            t = min(t for t, _ in run(tw, th, tspp, args.reps))
            rows.append((name, t, sum(errs) / len(errs)))
        for name, t, e in rows:
            print("%-8s %-22s %8.3f %9.5f %9.1f" % (case["name"], name, t, e, 1.0 / (t * e)))
        _, tm, em = rows[0]
        for name, t, e in rows[1:]:
            print("%-8s %-22s time ×%.2f, relMSE ×%.2f, efficiency ×%.2f (Mitsuba = 1)"
                  % (case["name"], name + " / mitsuba", t / tm, e / em, (tm * em) / (t * e)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
