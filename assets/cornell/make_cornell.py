#!/usr/bin/env python3
"""The Cornell box used to check btf-trace against an independent renderer (Mitsuba 3).

    python3 make_cornell.py                 # writes cornell.gltf (standard library only)
    python3 make_cornell.py --reference     # also renders reference.exr with Mitsuba 3

One geometry list feeds both renderers, so they see the same triangles, camera, light and albedos:
- a 2 x 2 x 2 box centred at the origin, open toward +Z, with a tall and a short block inside;
- Lambertian walls: glTF metallic 0 with KHR_materials_specular specularFactor 0, which makes the
  glTF BRDF exactly Lambertian (btf-trace honours it); in Mitsuba a two-sided `diffuse`;
- one point light (KHR_lights_punctual) of radiant intensity INTENSITY W/sr (btf-trace takes glTF
  intensities as radiometric; Mitsuba's `point` emitter's `intensity` is W/sr too);
- a perspective camera at (0, 0, 3.4) looking down -Z with a 40 degree vertical field of view;
- flat-shaded triangles (no NORMAL attribute; Mitsuba `face_normals`).

Mitsuba setup: `pip install mitsuba` (3.x), variant `scalar_rgb` (CPU), `path` integrator with
max_depth = ours + 1 (Mitsuba counts the camera vertex), box reconstruction filter (btf-trace's film
is a one-pixel box too).
"""
import base64
import json
import math
import os
import struct
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
WIDTH = HEIGHT = 64
REFERENCE_SPP = int(os.environ.get("CORNELL_SPP", "16384"))
MAX_DEPTH = 64  # scattering events (btf-trace --max-depth)
INTENSITY = 4.0  # W/sr, white
LIGHT_POS = (0.0, 0.8, 0.0)
CAMERA_POS = (0.0, 0.0, 3.4)
YFOV_DEG = 40.0

MATERIALS = {
    "white": (0.75, 0.75, 0.75),
    "red": (0.63, 0.065, 0.05),
    "green": (0.14, 0.45, 0.091),
}


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def quad(p0, p1, p2, p3, facing):
    """Two counter-clockwise triangles whose normal points along `facing`."""
    n = cross(sub(p1, p0), sub(p2, p0))
    if dot(n, facing) < 0:
        p0, p1, p2, p3 = p0, p3, p2, p1
    return [(p0, p1, p2), (p0, p2, p3)]


def block(cx, cz, sx, sz, h, angle_deg):
    """A rotated box standing on the floor (y = -1), faces pointing outward."""
    a = math.radians(angle_deg)
    ca, sa = math.cos(a), math.sin(a)

    def corner(dx, dy, dz):
        x, z = dx * sx / 2, dz * sz / 2
        return (cx + ca * x + sa * z, -1.0 + (dy + 1) / 2 * h, cz - sa * x + ca * z)

    c = {(i, j, k): corner(i, j, k) for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)}
    centre = (cx, -1.0 + h / 2, cz)
    faces = [
        [(-1, -1, -1), (-1, -1, 1), (-1, 1, 1), (-1, 1, -1)],
        [(1, -1, -1), (1, -1, 1), (1, 1, 1), (1, 1, -1)],
        [(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1)],
        [(-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)],
        [(-1, 1, -1), (1, 1, -1), (1, 1, 1), (-1, 1, 1)],
    ]
    tris = []
    for f in faces:
        ps = [c[k] for k in f]
        mid = tuple(sum(p[i] for p in ps) / 4 for i in range(3))
        tris += quad(*ps, facing=sub(mid, centre))
    return tris


def geometry():
    """{material: [triangle, ...]} with walls facing into the box."""
    white, red, green = [], [], []
    white += quad((-1, -1, -1), (1, -1, -1), (1, -1, 1), (-1, -1, 1), facing=(0, 1, 0))  # floor
    white += quad((-1, 1, -1), (1, 1, -1), (1, 1, 1), (-1, 1, 1), facing=(0, -1, 0))  # ceiling
    white += quad((-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1), facing=(0, 0, 1))  # back
    red += quad((-1, -1, -1), (-1, -1, 1), (-1, 1, 1), (-1, 1, -1), facing=(1, 0, 0))  # left
    green += quad((1, -1, -1), (1, -1, 1), (1, 1, 1), (1, 1, -1), facing=(-1, 0, 0))  # right
    white += block(-0.35, -0.35, 0.6, 0.6, 1.2, 18.0)  # tall block
    white += block(0.4, 0.35, 0.6, 0.6, 0.6, -17.0)  # short block
    return {"white": white, "red": red, "green": green}


def write_gltf(path):
    geo = geometry()
    blob = b""
    accessors, views, meshes_prims = [], [], []
    for mi, (name, tris) in enumerate(geo.items()):
        pts = [p for t in tris for p in t]
        data = b"".join(struct.pack("<3f", *p) for p in pts)
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)})
        lo = [min(p[i] for p in pts) for i in range(3)]
        hi = [max(p[i] for p in pts) for i in range(3)]
        accessors.append(
            {"bufferView": len(views) - 1, "componentType": 5126, "count": len(pts), "type": "VEC3", "min": lo, "max": hi}
        )
        blob += data
        meshes_prims.append({"attributes": {"POSITION": len(accessors) - 1}, "material": mi})
    doc = {
        "asset": {"version": "2.0", "generator": "btf-trace assets/cornell/make_cornell.py"},
        "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_specular"],
        "extensions": {
            "KHR_lights_punctual": {
                "lights": [{"type": "point", "name": "light", "color": [1, 1, 1], "intensity": INTENSITY}]
            }
        },
        "buffers": [
            {"byteLength": len(blob), "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}
        ],
        "bufferViews": views,
        "accessors": accessors,
        "materials": [
            {
                "name": name,
                "doubleSided": True,
                "pbrMetallicRoughness": {"baseColorFactor": list(rgb) + [1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0},
                "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}},
            }
            for name, rgb in MATERIALS.items()
        ],
        "meshes": [{"name": "cornell", "primitives": meshes_prims}],
        "cameras": [
            {"name": "front", "type": "perspective", "perspective": {"yfov": math.radians(YFOV_DEG), "aspectRatio": 1.0, "znear": 0.01}}
        ],
        "nodes": [
            {"name": "box", "mesh": 0},
            {"name": "camera", "camera": 0, "translation": list(CAMERA_POS)},
            {"name": "light", "translation": list(LIGHT_POS), "extensions": {"KHR_lights_punctual": {"light": 0}}},
        ],
        "scenes": [{"nodes": [0, 1, 2]}],
        "scene": 0,
    }
    with open(path, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")


def render_reference(path):
    import mitsuba as mi

    mi.set_variant("scalar_rgb")
    geo = geometry()
    tmp = tempfile.mkdtemp()
    scene = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": MAX_DEPTH + 1},
        "sensor": {
            "type": "perspective",
            "fov": YFOV_DEG,
            "fov_axis": "y",
            "to_world": mi.ScalarTransform4f().look_at(
                origin=list(CAMERA_POS), target=[CAMERA_POS[0], CAMERA_POS[1], CAMERA_POS[2] - 1], up=[0, 1, 0]
            ),
            "film": {"type": "hdrfilm", "width": WIDTH, "height": HEIGHT, "rfilter": {"type": "box"}, "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": REFERENCE_SPP},
        },
        "light": {"type": "point", "position": list(LIGHT_POS), "intensity": {"type": "rgb", "value": [INTENSITY] * 3}},
    }
    for name, tris in geo.items():
        obj = os.path.join(tmp, name + ".obj")
        with open(obj, "w") as f:
            for t in tris:
                for p in t:
                    f.write("v %.9g %.9g %.9g\n" % p)
            for i in range(len(tris)):
                f.write("f %d %d %d\n" % (3 * i + 1, 3 * i + 2, 3 * i + 3))
        scene[name] = {
            "type": "obj",
            "filename": obj,
            "face_normals": True,
            "bsdf": {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(MATERIALS[name])}}},
        }
    img = mi.render(mi.load_dict(scene))
    mi.util.write_bitmap(path, img)


if __name__ == "__main__":
    write_gltf(os.path.join(HERE, "cornell.gltf"))
    if "--reference" in sys.argv:
        render_reference(os.path.join(HERE, "reference.exr"))
