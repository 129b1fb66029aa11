"""Builds the bundled demo scene in Blender from scratch — two cushions (fabric BTF) before a
draped curtain (corduroy BTF) on a floor, a camera and two lights — and renders it through the
btf-trace engine.

With Blender as a Python module (``pip install bpy==5.0.1`` into a CPython 3.11 venv)::

    python blender/demo.py -o demo.png

or with Blender itself::

    blender --background --python blender/demo.py -- -o demo.png

Options: ``--binary PATH`` (default: ``$BTF_TRACE_BIN``, else the repository's release or debug
build, else ``btf-trace`` on PATH), ``--samples N``, ``--width W``, ``--save-blend FILE``."""

import argparse
import math
import os
import sys

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
FABRIC = os.path.join(REPO, "assets", "btf", "fabric")
CORDUROY = os.path.join(REPO, "assets", "btf", "corduroy")
# UV repeats per cushion side and per curtain height (texels stay roughly square).
UV_CUSHION = 3.0
UV_CURTAIN = 5.0


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    ap = argparse.ArgumentParser(description="Build the btf-trace demo scene in Blender and render it.")
    ap.add_argument("-o", "--output", default="demo.png", help="image to write (.png or .exr)")
    ap.add_argument("--binary", default="", help="btf-trace executable")
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--save-blend", default="", help="also save the built scene as a .blend")
    return ap.parse_args(argv)


def default_binary():
    if os.environ.get("BTF_TRACE_BIN"):
        return os.environ["BTF_TRACE_BIN"]
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(REPO, "target"))
    for profile in ("release", "debug"):
        path = os.path.join(target, profile, "btf-trace")
        if os.path.isfile(path):
            return path
    return ""  # btf-trace on PATH


def enable_engine(binary):
    """Enables the add-on unless it is already installed (as an extension or add-on)."""
    import addon_utils

    name = next((a.module for a in bpy.context.preferences.addons if a.module.endswith("btf_trace")), None)
    if name is None:
        if HERE not in sys.path:
            sys.path.insert(0, HERE)
        addon_utils.enable("btf_trace", default_set=True)
        name = "btf_trace"
    if binary:
        bpy.context.preferences.addons[name].preferences.binary_path = binary


def mesh_object(name, verts, faces, uvs, material):
    """A smooth-shaded mesh object with one UV per vertex."""
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    layer = mesh.uv_layers.new(name="UVMap")
    for loop in mesh.loops:
        layer.data[loop.index].uv = uvs[loop.vertex_index]
    mesh.shade_smooth()
    mesh.materials.append(material)
    mesh.validate()
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def grid_faces(base, nx, ny, flip=False):
    faces = []
    for j in range(ny):
        for i in range(nx):
            a = base + j * (nx + 1) + i
            quad = (a, a + 1, a + nx + 2, a + nx + 1)
            faces.append(quad[::-1] if flip else quad)
    return faces


def cushion(material, n=32, half=0.3, height=0.11):
    """A pillow: top and bottom sheets bulging from a shared square rim."""
    verts, uvs, faces = [], [], []
    for sign in (1.0, -1.0):
        base = len(verts)
        for j in range(n + 1):
            for i in range(n + 1):
                s, t = -1 + 2 * i / n, -1 + 2 * j / n
                verts.append((s * half, t * half, sign * height * (1 - s**4) * (1 - t**4)))
                # The bottom is mirrored in u so that its texture frame is not mirrored.
                u = i / n if sign > 0 else 1 - i / n
                uvs.append((UV_CUSHION * u, UV_CUSHION * j / n))
        faces += grid_faces(base, n, n, flip=sign < 0)
    return mesh_object("cushion", verts, faces, uvs, material)


def curtain(material, nx=120, ny=16, width=3.2, height=2.0, depth=0.07, period=0.32):
    """A hanging curtain with sinusoidal folds; u follows arc length so texels stay square."""
    xs = [-width / 2 + width * i / nx for i in range(nx + 1)]
    ys = [depth * math.sin(2 * math.pi * x / period) for x in xs]
    arc = [0.0]
    for i in range(nx):
        arc.append(arc[-1] + math.hypot(xs[i + 1] - xs[i], ys[i + 1] - ys[i]))
    verts, uvs = [], []
    for j in range(ny + 1):
        z = height * j / ny
        for i in range(nx + 1):
            verts.append((xs[i], ys[i], z))
            uvs.append((UV_CURTAIN * arc[i] / height, UV_CURTAIN * z / height))
    # Faces wind so that their normals point at the camera (−y).
    return mesh_object("curtain", verts, grid_faces(0, nx, ny), uvs, material)


def pbr(name, color, roughness):
    mat = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):
        mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*color, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    return mat


def point_light(name, location, watts, color):
    data = bpy.data.lights.new(name, "POINT")
    data.energy = watts
    data.color = color
    data.shadow_soft_size = 0.0
    obj = bpy.data.objects.new(name, data)
    bpy.context.scene.collection.objects.link(obj)
    obj.location = location


def build_scene(samples, width):
    scene = bpy.context.scene
    fabric = pbr("fabric", (0.55, 0.2, 0.15), 0.9)
    fabric.btf_trace.dataset = FABRIC
    velvet = pbr("curtain", (0.3, 0.35, 0.5), 0.9)
    velvet.btf_trace.dataset = CORDUROY
    floor_mat = pbr("floor", (0.42, 0.36, 0.3), 0.8)
    left = cushion(fabric)
    left.location = (-0.36, -0.05, 0.11)
    left.rotation_euler = (0.0, 0.0, math.radians(20))
    right = bpy.data.objects.new("cushion_right", left.data)
    scene.collection.objects.link(right)
    right.location = (0.38, -0.25, 0.11)
    right.rotation_euler = (0.0, 0.0, math.radians(-35))
    drape = curtain(velvet)
    drape.location = (0.0, 0.9, 0.0)
    bpy.ops.mesh.primitive_plane_add(size=6.0)
    bpy.context.active_object.name = "floor"
    bpy.context.active_object.data.materials.append(floor_mat)
    # Lights in watts, as an artist sets them (btf-trace renders them as Cycles would).
    point_light("key", (-1.2, -1.6, 2.2), 9.0 * 4 * math.pi, (1.0, 0.96, 0.9))
    point_light("rim", (1.6, 0.2, 1.4), 2.5 * 4 * math.pi, (0.8, 0.88, 1.0))
    cam_data = bpy.data.cameras.new("camera")
    cam_data.sensor_fit = "VERTICAL"
    cam_data.angle_y = 0.62
    cam = bpy.data.objects.new("camera", cam_data)
    scene.collection.objects.link(cam)
    cam.location = (0.0, -2.3, 0.95)
    cam.rotation_euler = (math.radians(90 - 13.5), 0.0, 0.0)
    scene.camera = cam
    scene.world = bpy.data.worlds.new("black")
    scene.world.color = (0.0, 0.0, 0.0)
    scene.render.engine = "BTF_TRACE"
    scene.render.resolution_x = width
    scene.render.resolution_y = round(width / 1.5)
    scene.render.resolution_percentage = 100
    scene.view_settings.view_transform = "Standard"
    scene.btf_trace.samples = samples
    return scene


def main():
    args = parse_args()
    # An empty file (the user's preferences, so an installed extension stays enabled).
    bpy.ops.wm.read_homefile(use_empty=True)
    enable_engine(args.binary or default_binary())
    scene = build_scene(args.samples, args.width)
    if args.save_blend:
        bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(args.save_blend))
    bpy.ops.render.render()
    out = os.path.abspath(args.output)
    settings = scene.render.image_settings
    if out.lower().endswith(".exr"):
        settings.file_format, settings.color_depth = "OPEN_EXR", "32"
    else:
        settings.file_format, settings.color_depth = "PNG", "8"
    bpy.data.images["Render Result"].save_render(filepath=out, scene=scene)
    from importlib import import_module

    engine = import_module(next(a.module for a in bpy.context.preferences.addons if a.module.endswith("btf_trace")) + ".engine")
    seconds = engine.LAST_RUN.get("seconds", 0.0)
    print(f"demo: wrote {out} ({scene.render.resolution_x}x{scene.render.resolution_y}, {args.samples} spp, {seconds:.1f} s in btf-trace)")


if __name__ == "__main__":
    main()
