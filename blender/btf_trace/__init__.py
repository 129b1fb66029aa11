"""btf-trace inside Blender: a render engine that renders the scene with the ``btf-trace`` path
tracer (measured BTF materials), and the BTF control panel of *BTF Rendering in Blender*.

Works as an extension (Blender 4.2 and later, ``blender_manifest.toml``) and as a legacy add-on
folder (``bl_info``)."""

bl_info = {
    "name": "btf-trace",
    "author": "btf-trace developers",
    "version": (0, 1, 0),
    "blender": (4, 2, 0),
    "location": "Render Properties > Render Engine > btf-trace; Material Properties > BTF",
    "description": "Render measured BTF materials with the btf-trace path tracer",
    "category": "Render",
}

import bpy

from . import engine, panels, properties, runner


class BtfTracePreferences(bpy.types.AddonPreferences):
    """Where the ``btf-trace`` binary is."""

    bl_idname = __package__

    binary_path: bpy.props.StringProperty(
        name="btf-trace Binary",
        description="Path of the btf-trace executable (empty: btf-trace on PATH)",
        subtype="FILE_PATH",
        default="",
    )

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "binary_path")
        try:
            path = runner.find_binary(self.binary_path)
            layout.label(text=f"Using {path}: {runner.check_binary(path)}", icon="CHECKMARK")
        except runner.BinaryError as e:
            layout.label(text=str(e), icon="ERROR")


def register():
    bpy.utils.register_class(BtfTracePreferences)
    properties.register()
    engine.register()
    panels.register()


def unregister():
    panels.unregister()
    engine.unregister()
    properties.unregister()
    bpy.utils.unregister_class(BtfTracePreferences)
