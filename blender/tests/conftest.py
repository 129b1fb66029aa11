"""Shared fixtures of the add-on tests: Blender as a Python module (``bpy`` from PyPI), the
add-on enabled from ``blender/``, the ``btf-trace`` binary, and small scene builders.

Run: ``BTF_TRACE_BIN=target/debug/btf-trace python -m pytest blender/tests`` (``.ci/run`` does)."""

import math
import os
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
BLENDER_DIR = os.path.dirname(HERE)
REPO = os.path.dirname(BLENDER_DIR)
FABRIC = os.path.join(REPO, "assets", "btf", "fabric")
CORDUROY = os.path.join(REPO, "assets", "btf", "corduroy")

if BLENDER_DIR not in sys.path:
    sys.path.insert(0, BLENDER_DIR)

import bpy  # noqa: E402  (after the path set-up on purpose)
import addon_utils  # noqa: E402


def binary_path():
    """The CLI under test: ``$BTF_TRACE_BIN``, else the workspace's debug build."""
    path = os.environ.get("BTF_TRACE_BIN") or os.path.join(
        os.environ.get("CARGO_TARGET_DIR", os.path.join(REPO, "target")), "debug", "btf-trace"
    )
    return os.path.abspath(path)


@pytest.fixture(scope="session")
def btf_bin():
    path = binary_path()
    if not os.path.isfile(path):
        pytest.fail(f"no btf-trace binary at {path}: build it (cargo build -p btf-trace) or set BTF_TRACE_BIN")
    return path


def enable_addon(binary):
    """Enables the add-on (as a legacy add-on folder on sys.path) and points it at ``binary``."""
    mod = addon_utils.enable("btf_trace", default_set=True, handle_error=None)
    assert mod is not None, "the add-on did not enable"
    bpy.context.preferences.addons["btf_trace"].preferences.binary_path = binary
    return mod


@pytest.fixture()
def addon(btf_bin):
    mod = enable_addon(btf_bin)
    yield mod
    # Left enabled for the next test; a session-end hook disables it.


def pytest_sessionfinish(session, exitstatus):
    if "btf_trace" in bpy.context.preferences.addons:
        addon_utils.disable("btf_trace", default_set=True)


def clear_scene():
    """An empty scene, without touching preferences or add-ons (``read_factory_settings`` would
    reset both)."""
    for collection in (
        bpy.data.objects,
        bpy.data.meshes,
        bpy.data.materials,
        bpy.data.lights,
        bpy.data.cameras,
        bpy.data.images,
    ):
        for item in list(collection):
            if getattr(item, "type", None) == "RENDER_RESULT":
                continue
            collection.remove(item)
    scene = bpy.context.scene
    if scene.world is None:
        scene.world = bpy.data.worlds.new("World")
    if bpy.app.version < (5, 0, 0):
        scene.world.use_nodes = True
    scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    return scene


def add_camera(scene, location, look_at=(0.0, 0.0, 0.0), ortho_scale=None, name="Camera"):
    data = bpy.data.cameras.new(name)
    if ortho_scale is not None:
        data.type = "ORTHO"
        data.ortho_scale = ortho_scale
    cam = bpy.data.objects.new(name, data)
    scene.collection.objects.link(cam)
    cam.location = location
    direction = [a - b for a, b in zip(look_at, location)]
    import mathutils

    cam.rotation_euler = mathutils.Vector(direction).to_track_quat("-Z", "Y").to_euler()
    scene.camera = cam
    return cam


def add_point_light(scene, location, power, name="Light"):
    data = bpy.data.lights.new(name, "POINT")
    data.energy = power
    data.shadow_soft_size = 0.0
    light = bpy.data.objects.new(name, data)
    scene.collection.objects.link(light)
    light.location = location
    return light


def add_plane(scene, size=1.0, location=(0, 0, 0), rotation=(0, 0, 0), name="Plane"):
    bpy.ops.mesh.primitive_plane_add(size=size, location=location, rotation=rotation)
    obj = bpy.context.active_object
    obj.name = name
    return obj


def btf_material(name, dataset, **settings):
    mat = bpy.data.materials.new(name)
    mat.btf_trace.dataset = dataset
    for k, v in settings.items():
        setattr(mat.btf_trace, k, v)
    return mat


def lambert_material(name, albedo):
    """A Principled BSDF that is exactly Lambertian in Cycles (no specular) and exports as glTF
    PBR with KHR_materials_specular factor 0 (Lambertian in btf-trace)."""
    mat = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):
        mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (albedo, albedo, albedo, 1.0)
    bsdf.inputs["Roughness"].default_value = 1.0
    bsdf.inputs["Metallic"].default_value = 0.0
    bsdf.inputs["Specular IOR Level"].default_value = 0.0
    return mat


def plane_scene(dataset=FABRIC, resolution=(24, 24), spp=2, **settings):
    """A UV-mapped 1 m plane with a BTF material under a point light, seen from above."""
    scene = clear_scene()
    plane = add_plane(scene)
    plane.data.materials.append(btf_material("fabric", dataset, **settings))
    add_point_light(scene, (0.4, -0.3, 1.2), 20.0)
    add_camera(scene, (0.0, -0.35, 1.4))
    scene.render.engine = "BTF_TRACE"
    scene.render.resolution_x, scene.render.resolution_y = resolution
    scene.render.resolution_percentage = 100
    scene.btf_trace.samples = spp
    scene.btf_trace.max_depth = 2
    scene.btf_trace.seed = 7
    scene.btf_trace.export_dir = ""
    return scene


def render_result_pixels(scene, path):
    """The Render Result's linear RGBA floats (saved as 32-bit EXR, read back)."""
    img = bpy.data.images["Render Result"]
    settings = scene.render.image_settings
    settings.file_format = "OPEN_EXR"
    settings.color_depth = "32"
    settings.color_mode = "RGBA"
    img.save_render(filepath=path, scene=scene)
    return read_exr(path)


def read_exr(path):
    """(width, height, flat RGBA list) of an EXR, through Blender's image loader."""
    img = bpy.data.images.load(path, check_existing=False)
    try:
        img.colorspace_settings.is_data = True
        w, h = img.size
        return w, h, list(img.pixels)
    finally:
        bpy.data.images.remove(img)


def run_cli(cmd):
    """Runs the CLI; returns (status, stdout, stderr)."""
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    return p.returncode, p.stdout, p.stderr


def done_event(stderr):
    """The ``done`` line of a ``--progress json`` run."""
    import json

    for line in stderr.splitlines():
        if line.startswith("{"):
            ev = json.loads(line)
            if ev.get("event") == "done":
                return ev
    raise AssertionError(f"no done event in:\n{stderr}")


def closed_form_irradiance(power, height, r):
    """Irradiance on a plane at horizontal distance r from the foot of a point light of
    intensity power/(4π) W/sr at the given height."""
    intensity = power / (4.0 * math.pi)
    d2 = height * height + r * r
    return intensity * height / d2**1.5
