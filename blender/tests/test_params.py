"""Every control-panel parameter reaches the exported glTF ``extras`` and changes the CLI's
behaviour as docs/DESIGN.md §9 says, with the CLI's flags winning over them."""

import json
import os

import pytest

import conftest as c
from conftest import bpy


def export(scene, folder):
    from btf_trace import export as exporter

    os.makedirs(folder, exist_ok=True)
    path = exporter.export_scene(scene, folder)
    with open(path) as f:
        doc = json.load(f)
    return path, doc


def cli_render(btf_bin, gltf, out, *flags):
    """The CLI on the exported file alone (no BTF flags unless given): (pixels, done event)."""
    cmd = [btf_bin, gltf, "-o", out, "--width", "24", "--height", "24", "--spp", "2", "--seed", "7",
           "--max-depth", "2", "--camera", "Camera", "--env", "0", "--progress", "json", *flags]
    status, _, err = c.run_cli(cmd)
    assert status == 0, err
    return c.read_exr(out)[2], c.done_event(err)


def differ(a, b):
    return max(abs(x - y) for x, y in zip(a, b)) > 1e-4


@pytest.fixture()
def baseline(addon, btf_bin, tmp_path):
    scene = c.plane_scene()
    gltf, doc = export(scene, str(tmp_path / "base"))
    px, done = cli_render(btf_bin, gltf, str(tmp_path / "base.exr"))
    return doc, px, done


def variant(btf_bin, tmp_path, name, **settings):
    scene = c.plane_scene(**settings)
    gltf, doc = export(scene, str(tmp_path / name))
    px, done = cli_render(btf_bin, gltf, str(tmp_path / f"{name}.exr"))
    return gltf, doc["materials"][0]["extras"], px, done


def test_defaults_reach_extras(baseline):
    doc, px, done = baseline
    extras = doc["materials"][0]["extras"]
    assert extras == {
        "btf": extras["btf"],
        "btf_tiles": 2,
        "btf_tile_size": 0,
        "btf_interp": "delaunay",
        "btf_filter": "auto",
        "btf_indirect": "full",
        "btf_preview": False,
        "btf_smooth": False,
    }
    assert os.path.samefile(extras["btf"], c.FABRIC)
    assert done["btf"][0]["lookups"] > 0
    assert done["btf"][0]["budget"] == 512 << 20


@pytest.mark.parametrize(
    "name, settings, key, value",
    [
        ("tiles0", {"tiles": 0}, "btf_tiles", 0),
        ("tiles3", {"tiles": 3}, "btf_tiles", 3),
        ("tile16", {"tile_size": 16}, "btf_tile_size", 16),
        ("size64", {"size": (64, 48)}, "btf_size", [64, 48]),
        ("nearest3", {"interpolation": "NEAREST3"}, "btf_interp", "nearest3"),
        ("stochastic", {"filter": "STOCHASTIC"}, "btf_filter", "stochastic"),
        ("smooth", {"smooth": True}, "btf_smooth", True),
    ],
)
def test_parameter_changes_the_image(btf_bin, tmp_path, baseline, name, settings, key, value):
    _, base_px, _ = baseline
    _, extras, px, done = variant(btf_bin, tmp_path, name, **settings)
    assert extras[key] == value
    assert differ(px, base_px), f"{key}={value} rendered the same image as the defaults"


def test_exact_filter_is_what_auto_picks_with_a_full_cache(btf_bin, tmp_path, baseline):
    _, base_px, _ = baseline
    _, extras, px, _ = variant(btf_bin, tmp_path, "exact", filter="EXACT")
    assert extras["btf_filter"] == "exact"
    assert not differ(px, base_px)


def test_preview_reads_no_slice(btf_bin, tmp_path, baseline):
    _, base_px, _ = baseline
    _, extras, px, done = variant(btf_bin, tmp_path, "preview", preview=True)
    assert extras["btf_preview"] is True and extras["btf_smooth"] is False
    assert done["btf"][0]["lookups"] == 0, done
    assert differ(px, base_px)


def test_cache_budgets(btf_bin, tmp_path):
    _, extras, _, done = variant(btf_bin, tmp_path, "cache", cache_mib=64)
    assert extras["btf_cache"] == "64M"
    assert done["btf"][0]["budget"] == 64 << 20
    # The render panel's budget is the scene's extras: shared by datasets without their own.
    scene = c.plane_scene()
    scene.btf_trace.cache_mib = 100
    gltf, doc = export(scene, str(tmp_path / "scene_cache"))
    assert doc["scenes"][0]["extras"]["btf_cache"] == "100M"
    _, done = cli_render(btf_bin, gltf, str(tmp_path / "scene_cache.exr"))
    assert done["btf"][0]["budget"] == 100 << 20
    # The flag wins over both.
    _, done = cli_render(btf_bin, gltf, str(tmp_path / "flag_cache.exr"), "--btf-cache", "32M")
    assert done["btf"][0]["budget"] == 32 << 20


def test_dataset_reaches_extras_and_selects_the_data(btf_bin, tmp_path, baseline):
    _, base_px, _ = baseline
    _, extras, px, done = variant(btf_bin, tmp_path, "corduroy", dataset=c.CORDUROY)
    assert os.path.samefile(extras["btf"], c.CORDUROY)
    assert os.path.samefile(done["btf"][0]["dataset"], c.CORDUROY)
    assert differ(px, base_px)
    # A .btf file is passed through as it is (the CLI decides what it can read).
    scene = c.plane_scene(dataset=str(tmp_path / "sample.btf"))
    _, doc = export(scene, str(tmp_path / "btf_file"))
    assert doc["materials"][0]["extras"]["btf"] == str(tmp_path / "sample.btf")


def test_flags_win_over_extras(btf_bin, tmp_path):
    gltf0, _, px0, _ = variant(btf_bin, tmp_path, "t0", tiles=0)
    gltf2, _, px2, _ = variant(btf_bin, tmp_path, "t2", tiles=2)
    assert differ(px0, px2)
    flagged, _ = cli_render(btf_bin, gltf2, str(tmp_path / "t2_flag0.exr"), "--btf-tiles", "0")
    assert not differ(flagged, px0)
    # --preview on the command line wins over a material's smooth.
    gltfs, _, _, _ = variant(btf_bin, tmp_path, "s", smooth=True)
    _, done = cli_render(btf_bin, gltfs, str(tmp_path / "s_preview.exr"), "--preview")
    assert done["btf"][0]["lookups"] == 0


def test_indirect_mean_reads_no_slice_at_bounces(addon, btf_bin, tmp_path):
    """Two BTF planes facing each other across a corner: with ``mean`` the bounces between
    them read no slices, so the render makes fewer slice lookups than with ``full``."""
    lookups = {}
    for mode in ("FULL", "MEAN"):
        scene = c.plane_scene(indirect=mode)
        wall = c.add_plane(scene, location=(0.0, 0.5, 0.5), rotation=(1.5708, 0.0, 0.0), name="Wall")
        wall.data.materials.append(bpy.data.materials["fabric"])
        gltf, doc = export(scene, str(tmp_path / mode))
        assert doc["materials"][0]["extras"]["btf_indirect"] == mode.lower()
        _, done = cli_render(btf_bin, gltf, str(tmp_path / f"{mode}.exr"))
        lookups[mode] = done["btf"][0]["lookups"]
    assert lookups["MEAN"] < lookups["FULL"], lookups


def test_bad_extras_value_is_a_cli_error(addon, btf_bin, tmp_path):
    scene = c.plane_scene()
    gltf, doc = export(scene, str(tmp_path / "bad"))
    doc["materials"][0]["extras"]["btf_tiles"] = 9
    with open(gltf, "w") as f:
        json.dump(doc, f)
    status, _, err = c.run_cli([btf_bin, gltf, "-o", str(tmp_path / "bad.exr"), "--width", "8"])
    assert status == 2
    lines = [l for l in err.splitlines() if l.startswith("error:")]
    assert len(lines) == 1 and "extras.btf_tiles" in lines[0] and "fabric" in lines[0], err


def test_sheen_and_transmission_render_as_the_base_layer(addon, btf_bin, tmp_path):
    """The exporter writes KHR_materials_sheen/transmission; the CLI renders such a file (its
    base layer) and the add-on warns about what it ignores."""
    from btf_trace import export as exporter

    scene = c.plane_scene()
    glass = c.lambert_material("glassy", 0.5)
    bsdf = glass.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Transmission Weight"].default_value = 1.0
    bsdf.inputs["Sheen Weight"].default_value = 1.0
    c.add_plane(scene, size=0.3, location=(0.0, 0.0, 0.05), name="Glass").data.materials.append(glass)
    gltf, doc = export(scene, str(tmp_path / "glassy"))
    ext = next(m for m in doc["materials"] if m["name"] == "glassy")["extensions"]
    assert "KHR_materials_transmission" in ext and "KHR_materials_sheen" in ext, ext
    warnings = exporter.unrendered_features(gltf)
    assert len(warnings) == 1 and "glassy" in warnings[0] and "transmission" in warnings[0], warnings
    px, _ = cli_render(btf_bin, gltf, str(tmp_path / "glassy.exr"))
    assert max(px[0::4]) > 0.01
