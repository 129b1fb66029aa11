"""The add-on registers and unregisters cleanly, packages as an extension, and the engine's
render equals a CLI render of the glTF it exported."""

import os
import subprocess
import sys
import textwrap
import zipfile

import conftest as c
from conftest import bpy, addon_utils


def engine_selectable():
    render = bpy.context.scene.render
    before = render.engine
    try:
        render.engine = "BTF_TRACE"
    except TypeError:
        return False
    render.engine = before
    return True


def registered():
    return {
        "engine": engine_selectable(),
        "material": hasattr(bpy.types.Material, "btf_trace"),
        "scene": hasattr(bpy.types.Scene, "btf_trace"),
        "panel": hasattr(bpy.types, "BTF_TRACE_PT_material"),
    }


def test_registers_and_unregisters_cleanly(btf_bin):
    for _ in range(2):
        c.enable_addon(btf_bin)
        assert all(registered().values()), registered()
        assert "BTF_TRACE" in bpy.types.RENDER_PT_format.COMPAT_ENGINES
        addon_utils.disable("btf_trace", default_set=True)
        assert not any(registered().values()), registered()
        assert "BTF_TRACE" not in bpy.types.RENDER_PT_format.COMPAT_ENGINES
    c.enable_addon(btf_bin)


def test_extension_zip_validates_and_installs(tmp_path):
    out = subprocess.run(
        [sys.executable, os.path.join(c.BLENDER_DIR, "build_extension.py"), "-o", str(tmp_path)],
        capture_output=True, text=True, check=True,
    ).stdout.strip()
    with zipfile.ZipFile(out) as z:
        names = set(z.namelist())
    assert {"blender_manifest.toml", "__init__.py", "engine.py", "runner.py"} <= names, names
    assert not any("__pycache__" in n for n in names)
    # Blender's own extension tool (what `blender --command extension ...` runs).
    tool = os.path.join(
        os.path.dirname(bpy.utils.system_resource("SCRIPTS")), "scripts", "addons_core", "bl_pkg", "cli", "blender_ext.py"
    )
    if not os.path.isfile(tool):
        tool = os.path.join(bpy.utils.system_resource("SCRIPTS"), "addons_core", "bl_pkg", "cli", "blender_ext.py")
    v = subprocess.run([sys.executable, tool, "validate", out], capture_output=True, text=True)
    assert v.returncode == 0, v.stdout + v.stderr
    # `blender --command extension install-file -r user_default -e ZIP`, run in a Blender whose
    # user folder is a scratch one; then the installed extension renders.
    script = textwrap.dedent(
        f"""
        import sys
        sys.path.insert(0, {c.HERE!r})
        import bpy
        from bl_pkg import bl_extension_cli
        rc = bl_extension_cli.cli_extension_handler(["install-file", "-r", "user_default", "-e", {out!r}])
        assert rc == 0, rc
        name = "bl_ext.user_default.btf_trace"
        assert name in bpy.context.preferences.addons, list(bpy.context.preferences.addons.keys())
        bpy.context.preferences.addons[name].preferences.binary_path = {c.binary_path()!r}
        import conftest
        scene = conftest.plane_scene()
        assert bpy.ops.render.render() == {{"FINISHED"}}
        print("EXTENSION RENDERED")
        """
    )
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "user"))
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=300)
    assert "EXTENSION RENDERED" in p.stdout, p.stdout + p.stderr
    installed = tmp_path / "user" / "extensions" / "user_default" / "btf_trace"
    assert (installed / "blender_manifest.toml").is_file() and (installed / "engine.py").is_file()


def test_render_equals_cli_render_of_the_export(addon, tmp_path):
    scene = c.plane_scene()
    scene.btf_trace.export_dir = str(tmp_path / "export")
    assert bpy.ops.render.render() == {"FINISHED"}
    from btf_trace import engine

    run = dict(engine.LAST_RUN)
    assert run["returncode"] == 0, run
    # The status bar followed the CLI's --progress json lines up to 100 %.
    assert run["progress"] and run["progress"][-1] == 1.0, run["progress"]
    assert run["done"]["samples"] == 24 * 24 * 2
    w, h, blender_px = c.render_result_pixels(scene, str(tmp_path / "result.exr"))
    assert (w, h) == (24, 24)
    # The same command on the exported file, written elsewhere.
    cmd = list(run["command"])
    cmd[cmd.index("-o") + 1] = str(tmp_path / "cli.exr")
    status, _, err = c.run_cli(cmd)
    assert status == 0, err
    cw, ch, cli_px = c.read_exr(str(tmp_path / "cli.exr"))
    assert (cw, ch) == (w, h)
    diff = max(abs(a - b) for a, b in zip(blender_px, cli_px))
    assert diff <= 1e-5, diff
    # Not a black image: the fabric under the light.
    assert max(cli_px[0::4]) > 0.05
    # The exported file names the dataset in extras.
    import json

    doc = json.load(open(run["gltf"]))
    extras = doc["materials"][0]["extras"]
    assert os.path.samefile(extras["btf"], c.FABRIC)
    assert doc["scenes"][0]["extras"]["btf_cache"] == "512M"
