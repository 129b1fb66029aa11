"""Light units: a point light of P watts in Blender renders, through the add-on, the irradiance
Cycles gives for the same scene — both equal to the closed form of a Lambertian plane under a
point light of intensity P/(4π) W/sr."""

import json
import math

import conftest as c
from conftest import bpy

POWER = 100.0
HEIGHT = 1.5
ALBEDO = 0.8
RES = 8
VIEW = 0.5  # metres across the orthographic view


def lambert_scene():
    scene = c.clear_scene()
    plane = c.add_plane(scene, size=4.0)
    plane.data.materials.append(c.lambert_material("lambert", ALBEDO))
    c.add_point_light(scene, (0.0, 0.0, HEIGHT), POWER)
    c.add_camera(scene, (0.0, 0.0, 3.0), ortho_scale=VIEW)
    scene.render.resolution_x = scene.render.resolution_y = RES
    scene.render.resolution_percentage = 100
    scene.view_settings.view_transform = "Standard"
    return scene


def closed_form():
    """Radiance ρ/π·E at each pixel centre (Blender's bottom-up row order)."""
    out = []
    for j in range(RES):
        for i in range(RES):
            x = -VIEW / 2 + (i + 0.5) * VIEW / RES
            y = -VIEW / 2 + (j + 0.5) * VIEW / RES
            out.append(ALBEDO / math.pi * c.closed_form_irradiance(POWER, HEIGHT, math.hypot(x, y)))
    return out


def red(px):
    return px[0::4]


def test_exported_intensity_is_watts_per_steradian(addon, tmp_path):
    from btf_trace import export

    scene = lambert_scene()
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    sun.data.energy = 3.0
    scene.collection.objects.link(sun)
    path = export.export_scene(scene, str(tmp_path))
    lights = {l["name"]: l for l in json.load(open(path))["extensions"]["KHR_lights_punctual"]["lights"]}
    assert math.isclose(lights["Light"]["intensity"], POWER / (4 * math.pi), rel_tol=1e-6)
    assert lights["Light"]["type"] == "point"
    assert math.isclose(lights["Sun"]["intensity"], 3.0, rel_tol=1e-6)


def test_point_light_matches_cycles_and_the_closed_form(addon, tmp_path):
    expect = closed_form()
    scene = lambert_scene()
    scene.render.engine = "CYCLES"
    scene.cycles.samples = 16
    scene.cycles.use_denoising = False
    scene.cycles.device = "CPU"
    bpy.ops.render.render()
    _, _, cycles = c.render_result_pixels(scene, str(tmp_path / "cycles.exr"))
    scene.render.engine = "BTF_TRACE"
    scene.btf_trace.samples = 16
    scene.btf_trace.max_depth = 1
    bpy.ops.render.render()
    _, _, ours = c.render_result_pixels(scene, str(tmp_path / "ours.exr"))
    worst_cycles = max(abs(a / e - 1) for a, e in zip(red(cycles), expect))
    worst_ours = max(abs(a / e - 1) for a, e in zip(red(ours), expect))
    worst_pair = max(abs(a / b - 1) for a, b in zip(red(ours), red(cycles)))
    print(f"relative error: Cycles {worst_cycles:.2e}, btf-trace {worst_ours:.2e}, btf-trace/Cycles {worst_pair:.2e}")
    assert worst_cycles < 0.01, worst_cycles
    assert worst_ours < 0.01, worst_ours
    assert worst_pair < 0.01, worst_pair
