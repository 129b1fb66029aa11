"""The add-on's panels: the paper's BTF control panel (§3.4, Fig. 9) in Material Properties and
the render settings in Render Properties, both shown when btf-trace is the render engine."""

import bpy

ENGINE = "BTF_TRACE"


class _EnginePanel:
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    COMPAT_ENGINES = {ENGINE}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES


class BTF_TRACE_PT_render(_EnginePanel, bpy.types.Panel):
    """Render Properties > btf-trace."""

    bl_label = "btf-trace"
    bl_context = "render"

    def draw(self, context):
        s = context.scene.btf_trace
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        col = layout.column()
        col.prop(s, "samples")
        col.prop(s, "max_depth")
        col.prop(s, "seed")
        col.prop(s, "threads")
        col.prop(s, "cache_mib", text="Cache Budget (MiB)")
        col.prop(s, "aov")
        col.prop(s, "export_dir")


class BTF_TRACE_PT_material(_EnginePanel, bpy.types.Panel):
    """Material Properties > BTF: the paper's control panel."""

    bl_label = "BTF"
    bl_context = "material"

    @classmethod
    def poll(cls, context):
        return super().poll(context) and context.material is not None

    def draw(self, context):
        s = context.material.btf_trace
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(s, "dataset")
        col = layout.column()
        col.active = bool(s.dataset.strip())
        col.prop(s, "tiles")
        col.prop(s, "tile_size")
        col.prop(s, "size")
        col.prop(s, "cache_mib", text="Cache Budget (MiB)")
        col.prop(s, "interpolation")
        col.prop(s, "filter")
        col.prop(s, "indirect")
        col.prop(s, "preview")
        sub = col.column()
        sub.active = not s.preview
        sub.prop(s, "smooth")


CLASSES = (BTF_TRACE_PT_render, BTF_TRACE_PT_material)


def register():
    for c in CLASSES:
        bpy.utils.register_class(c)


def unregister():
    for c in reversed(CLASSES):
        bpy.utils.unregister_class(c)
