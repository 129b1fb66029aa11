#!/usr/bin/env python3
"""Writes assets/demo/demo.gltf: the bundled BTF demo scene (stdlib only, deterministic).

Two cushions (material "fabric") on a floor (material "floor", glTF PBR) before a draped
curtain (material "curtain"). Every BTF surface has a clean, low-distortion UV map, because a
BTF lookup is only as good as its texture frame. The BTF materials name their datasets in glTF
`extras` ({"btf": "../btf/fabric"}), so `btf-trace assets/demo/demo.gltf` renders with BTFs and
no flags; `--btf NAME=DIR` overrides them.
"""
import base64
import json
import math
import struct
from pathlib import Path

HERE = Path(__file__).resolve().parent
# UV repeats per cushion side and per curtain height: with the default enlarged texture (4× the
# 64-texel sample per UV unit) a sample spans about 2.5 cm of cushion and 10 cm of curtain.
UV_CUSHION = 3.0
UV_CURTAIN = 5.0


def cushion(n=48, half=0.3, height=0.11):
    """A pillow: top and bottom sheets bulging from a shared square rim (a closed surface)."""
    pos, nrm, uv, idx = [], [], [], []

    def surf(s, t, sign):
        b = (1 - s**4) * (1 - t**4)
        return (s * half, sign * height * b, t * half)

    for sign in (1.0, -1.0):
        base = len(pos)
        for j in range(n + 1):
            for i in range(n + 1):
                s, t = -1 + 2 * i / n, -1 + 2 * j / n
                p = surf(s, t, sign)
                e = 1e-4
                px, py = surf(s + e, t, sign), surf(s, t + e, sign)
                du = [px[k] - p[k] for k in range(3)]
                dv = [py[k] - p[k] for k in range(3)]
                c = [du[1] * dv[2] - du[2] * dv[1], du[2] * dv[0] - du[0] * dv[2], du[0] * dv[1] - du[1] * dv[0]]
                if sign < 0:
                    c = [-x for x in c]
                # The top's normal must point up (+y): du × dv = x × z = -y, so flip.
                c = [-x for x in c]
                ln = math.sqrt(sum(x * x for x in c)) or 1.0
                pos.append(p[:])
                nrm.append([x / ln for x in c])
                # Top: u along +x, v along +z (toward the viewer = down the image).
                # Bottom: mirrored in x so its texture frame stays right-handed seen from below.
                uu = i / n if sign > 0 else 1 - i / n
                uv.append([UV_CUSHION * uu, UV_CUSHION * j / n])
        for j in range(n):
            for i in range(n):
                a, b, c, d = base + j * (n + 1) + i, base + j * (n + 1) + i + 1, base + (j + 1) * (n + 1) + i, base + (j + 1) * (n + 1) + i + 1
                if sign > 0:
                    idx += [a, c, b, b, c, d]
                else:
                    idx += [a, b, c, b, d, c]
    return pos, nrm, uv, idx


def curtain(nx=160, ny=24, width=3.2, height=2.0, depth=0.07, period=0.32):
    """A hanging curtain with sinusoidal folds; u follows arc length so texels stay square."""
    pos, nrm, uv, idx = [], [], [], []
    xs = [-width / 2 + width * i / nx for i in range(nx + 1)]
    zs = [depth * math.sin(2 * math.pi * x / period) for x in xs]
    arc = [0.0]
    for i in range(1, nx + 1):
        arc.append(arc[-1] + math.hypot(xs[i] - xs[i - 1], zs[i] - zs[i - 1]))
    total = arc[-1]
    for j in range(ny + 1):
        y = height * (1 - j / ny)
        for i in range(nx + 1):
            x, z = xs[i], zs[i]
            dzdx = depth * 2 * math.pi / period * math.cos(2 * math.pi * x / period)
            ln = math.hypot(dzdx, 1.0)
            pos.append([x, y, z])
            nrm.append([-dzdx / ln, 0.0, 1.0 / ln])
            uv.append([UV_CURTAIN * arc[i] / height, UV_CURTAIN * j / ny])
    for j in range(ny):
        for i in range(nx):
            a, b, c, d = j * (nx + 1) + i, j * (nx + 1) + i + 1, (j + 1) * (nx + 1) + i, (j + 1) * (nx + 1) + i + 1
            idx += [a, c, b, b, c, d]
    return pos, nrm, uv, idx


def floor(size=6.0):
    h = size / 2
    pos = [[-h, 0, -h], [h, 0, -h], [-h, 0, h], [h, 0, h]]
    nrm = [[0, 1, 0]] * 4
    uv = [[0, 0], [4, 0], [0, 4], [4, 4]]
    return pos, nrm, uv, [0, 2, 1, 1, 2, 3]


def main():
    blob = bytearray()
    views, accessors, meshes = [], [], []

    def add(data, fmt, comps, target, kind, minmax=False, ctype=5126):
        while len(blob) % 4:
            blob.append(0)
        off = len(blob)
        for row in data:
            blob.extend(struct.pack("<" + fmt * comps, *(row if comps > 1 else [row])))
        views.append({"buffer": 0, "byteOffset": off, "byteLength": len(blob) - off, "target": target})
        acc = {"bufferView": len(views) - 1, "componentType": ctype, "count": len(data), "type": kind}
        if minmax:
            acc["min"] = [min(r[k] for r in data) for k in range(comps)]
            acc["max"] = [max(r[k] for r in data) for k in range(comps)]
        accessors.append(acc)
        return len(accessors) - 1

    def mesh(name, geo, material):
        pos, nrm, uv, idx = geo
        p = add(pos, "f", 3, 34962, "VEC3", minmax=True)
        n = add(nrm, "f", 3, 34962, "VEC3")
        t = add(uv, "f", 2, 34962, "VEC2")
        i = add(idx, "I", 1, 34963, "SCALAR", ctype=5125)
        meshes.append({"name": name, "primitives": [{"attributes": {"POSITION": p, "NORMAL": n, "TEXCOORD_0": t}, "indices": i, "material": material}]})
        return len(meshes) - 1

    m_cushion = mesh("cushion", cushion(), 0)
    m_curtain = mesh("curtain", curtain(), 1)
    m_floor = mesh("floor", floor(), 2)

    def quat_y(deg):
        a = math.radians(deg) / 2
        return [0, math.sin(a), 0, math.cos(a)]

    def look_at(eye, target):
        f = [target[k] - eye[k] for k in range(3)]
        ln = math.sqrt(sum(x * x for x in f))
        f = [x / ln for x in f]
        yaw = math.atan2(-f[0], -f[2])
        pitch = math.asin(f[1])
        qy = [0, math.sin(yaw / 2), 0, math.cos(yaw / 2)]
        qx = [math.sin(pitch / 2), 0, 0, math.cos(pitch / 2)]
        x1, y1, z1, w1 = qy
        x2, y2, z2, w2 = qx
        return [w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2]

    eye = [0.0, 0.95, 2.3]
    nodes = [
        {"name": "cushion_left", "mesh": m_cushion, "translation": [-0.36, 0.11, 0.05], "rotation": quat_y(20)},
        {"name": "cushion_right", "mesh": m_cushion, "translation": [0.38, 0.11, 0.25], "rotation": quat_y(-35)},
        {"name": "curtain", "mesh": m_curtain, "translation": [0, 0, -0.9]},
        {"name": "floor", "mesh": m_floor},
        {"name": "camera", "camera": 0, "translation": eye, "rotation": look_at(eye, [0, 0.35, -0.2])},
        {"name": "key_light", "translation": [-1.2, 2.2, 1.6], "extensions": {"KHR_lights_punctual": {"light": 0}}},
        {"name": "rim_light", "translation": [1.6, 1.4, -0.2], "extensions": {"KHR_lights_punctual": {"light": 1}}},
    ]
    doc = {
        "asset": {"version": "2.0", "generator": "btf-trace assets/demo/make_demo.py"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"name": "key", "type": "point", "color": [1.0, 0.96, 0.9], "intensity": 9.0},
            {"name": "rim", "type": "point", "color": [0.8, 0.88, 1.0], "intensity": 2.5},
        ]}},
        "scene": 0,
        "scenes": [{"nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.62, "aspectRatio": 1.5, "znear": 0.05}}],
        "meshes": meshes,
        "materials": [
            {"name": "fabric", "doubleSided": True, "pbrMetallicRoughness": {"baseColorFactor": [0.55, 0.2, 0.15, 1], "metallicFactor": 0, "roughnessFactor": 0.9}, "extras": {"btf": "../btf/fabric"}},
            {"name": "curtain", "doubleSided": True, "pbrMetallicRoughness": {"baseColorFactor": [0.3, 0.35, 0.5, 1], "metallicFactor": 0, "roughnessFactor": 0.9}, "extras": {"btf": "../btf/corduroy"}},
            {"name": "floor", "pbrMetallicRoughness": {"baseColorFactor": [0.42, 0.36, 0.3, 1], "metallicFactor": 0, "roughnessFactor": 0.55}},
        ],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(blob)).decode()}],
    }
    (HERE / "demo.gltf").write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main()
