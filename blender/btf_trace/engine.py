"""The render engine: F12 exports the scene to glTF, runs ``btf-trace`` on it with the render
settings, shows its progress and loads the linear EXR into the Render Result. Esc interrupts
the CLI, which writes the image so far; that partial image is loaded too."""

import array
import os
import shutil
import tempfile
import time

import bpy

from . import export, runner

#: What the last render ran (for scripts and tests): command, folder, files, the CLI's summary.
LAST_RUN = {}

AOV_FLAGS = {"ANGLES": "angles", "UV": "uv", "NORMAL": "normal", "ALBEDO": "albedo"}


def preferences():
    """The add-on's preferences, or ``None`` when they are not registered (a script loading
    the module directly)."""
    addon = bpy.context.preferences.addons.get(__package__)
    return addon.preferences if addon is not None else None


def resolution(scene):
    """The output size in pixels (resolution times percentage)."""
    r = scene.render
    scale = r.resolution_percentage / 100.0
    return max(1, int(r.resolution_x * scale)), max(1, int(r.resolution_y * scale))


def command(binary, gltf, output, scene):
    """The ``btf-trace`` command line of a render of ``scene`` exported to ``gltf``."""
    s = scene.btf_trace
    width, height = resolution(scene)
    cmd = [
        binary,
        gltf,
        "-o",
        output,
        "--width",
        str(width),
        "--height",
        str(height),
        "--spp",
        str(s.samples),
        "--max-depth",
        str(s.max_depth),
        "--seed",
        str(s.seed),
        "--threads",
        str(s.threads),
        "--progress",
        "json",
    ]
    if scene.camera is not None and scene.camera.type == "CAMERA":
        cmd += ["--camera", scene.camera.data.name]
    env, _ = export.world_environment(scene)
    cmd += ["--env", env or "0"]
    if s.aov in AOV_FLAGS:
        cmd += ["--aov", AOV_FLAGS[s.aov]]
    return cmd


def read_exr_rgba(path, width, height):
    """The linear RGBA floats of the CLI's EXR, bottom row first (Blender's order), read
    through Blender's image loader without colour conversion."""
    img = bpy.data.images.load(path, check_existing=False)
    try:
        img.colorspace_settings.is_data = True
        if tuple(img.size) != (width, height):
            raise ValueError(
                f"btf-trace wrote a {img.size[0]}x{img.size[1]} image, expected {width}x{height}"
            )
        pixels = array.array("f", bytes(4 * 4 * width * height))
        img.pixels.foreach_get(pixels)
        return pixels
    finally:
        bpy.data.images.remove(img)


class BtfTraceRenderEngine(bpy.types.RenderEngine):
    """btf-trace as a Blender render engine."""

    bl_idname = "BTF_TRACE"
    bl_label = "btf-trace"
    bl_use_preview = False
    bl_use_postprocess = True
    # Materials keep Blender's shader nodes (their glTF export and their look in the viewport).
    bl_use_shading_nodes_custom = False
    bl_use_eevee_viewport = True

    def _should_stop(self):
        """Whether the user asked to stop (Esc). A Python method, so that tests can press Esc."""
        return self.test_break()

    def render(self, depsgraph):
        scene = depsgraph.scene
        LAST_RUN.clear()
        prefs = preferences()
        try:
            binary = runner.find_binary(prefs.binary_path if prefs is not None else "")
            version = runner.check_binary(binary)
        except runner.BinaryError as e:
            self.report({"ERROR"}, str(e))
            return
        keep = scene.btf_trace.export_dir.strip()
        if keep:
            folder = bpy.path.abspath(keep)
            os.makedirs(folder, exist_ok=True)
        else:
            folder = tempfile.mkdtemp(prefix="btf-trace-")
        try:
            self._render_in(scene, binary, version, folder)
        finally:
            if not keep:
                shutil.rmtree(folder, ignore_errors=True)

    def _render_in(self, scene, binary, version, folder):
        self.update_stats("btf-trace", "Exporting glTF")
        try:
            gltf = export.export_scene(scene, folder)
        except export.ExportError as e:
            self.report({"ERROR"}, str(e))
            return
        _, env_warning = export.world_environment(scene)
        for warning in [env_warning, *export.unrendered_features(gltf)]:
            if warning:
                self.report({"WARNING"}, warning)
        output = os.path.join(folder, "render.exr")
        for stale in (output, os.path.join(folder, "render_theta_i.exr")):
            if os.path.exists(stale):
                os.remove(stale)
        cmd = command(binary, gltf, output, scene)
        LAST_RUN.update(command=cmd, folder=folder, gltf=gltf, output=output, version=version)
        started = time.monotonic()

        LAST_RUN["progress"] = []

        def on_progress(fraction):
            LAST_RUN["progress"].append(fraction)
            self.update_progress(fraction)
            self.update_stats(
                "btf-trace",
                f"Rendering {100.0 * fraction:.0f}% ({time.monotonic() - started:.1f} s)",
            )

        try:
            run = runner.run_to_end(cmd, self._should_stop, on_progress, cwd=folder)
        except OSError as e:
            self.report({"ERROR"}, f"cannot run {binary}: {e}")
            return
        code = run.proc.returncode
        LAST_RUN.update(
            returncode=code,
            interrupted=run.interrupted,
            done=run.done_event,
            stdout=run.stdout,
            stderr=run.stderr_lines,
            seconds=time.monotonic() - started,
        )
        for w in run.warnings:
            self.report({"WARNING"}, w)
        image = output
        if not os.path.exists(image) and scene.btf_trace.aov == "ANGLES":
            # The angles AOV is four images: show θ_i; the others stay in the export folder.
            image = os.path.join(folder, "render_theta_i.exr")
        if code != 0 and not (run.interrupted and os.path.exists(image)):
            self.report({"ERROR"}, f"btf-trace: {run.error_message()}")
            return
        if not os.path.exists(image):
            self.report({"ERROR"}, f"btf-trace finished but wrote no image at {image}")
            return
        width, height = resolution(scene)
        try:
            pixels = read_exr_rgba(image, width, height)
        except ValueError as e:
            self.report({"ERROR"}, str(e))
            return
        result = self.begin_result(0, 0, width, height)
        try:
            result.layers[0].passes["Combined"].rect.foreach_set(pixels)
        finally:
            self.end_result(result)
        LAST_RUN["image"] = image
        if run.interrupted:
            self.report({"INFO"}, f"btf-trace interrupted: {run.error_message()}")
        self.update_stats("btf-trace", f"Done in {LAST_RUN['seconds']:.1f} s")


def compatible_panels():
    """The built-in panels that also make sense under this engine (dimensions, output, ...)."""
    wanted = {
        "RENDER_PT_format",
        "RENDER_PT_frame_range",
        "RENDER_PT_output",
        "RENDER_PT_color_management",
        "DATA_PT_lens",
        "DATA_PT_camera",
        "DATA_PT_light",
        "DATA_PT_EEVEE_light",
        "MATERIAL_PT_preview",
        "EEVEE_MATERIAL_PT_surface",
        "EEVEE_MATERIAL_PT_context_material",
        "WORLD_PT_context_world",
        "EEVEE_WORLD_PT_surface",
    }
    out = []
    for name in wanted:
        panel = getattr(bpy.types, name, None)
        if panel is not None and hasattr(panel, "COMPAT_ENGINES"):
            out.append(panel)
    return out


def register():
    bpy.utils.register_class(BtfTraceRenderEngine)
    for p in compatible_panels():
        p.COMPAT_ENGINES.add(BtfTraceRenderEngine.bl_idname)


def unregister():
    for p in compatible_panels():
        p.COMPAT_ENGINES.discard(BtfTraceRenderEngine.bl_idname)
    bpy.utils.unregister_class(BtfTraceRenderEngine)
