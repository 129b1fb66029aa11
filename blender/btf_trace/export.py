"""Exports the scene for ``btf-trace`` with Blender's own glTF exporter, then writes the BTF
settings into the file's ``extras`` (docs/DESIGN.md §9), so that the CLI renders the exported
file the same way without flags.

Light units: Blender's point and spot lights of power P watts emit P/(4π) W/sr (measured with
Cycles, see the add-on tests), sun lights S W/m². The exporter's ``COMPAT`` lighting mode writes
exactly those numbers (``SPEC`` would multiply by 683 lm/W, ``RAW`` would write P itself), and
``btf-trace`` reads KHR_lights_punctual intensities as W/sr and W/m²: ``COMPAT`` is the mode whose
units are ours."""

import json
import os

import bpy

from . import properties

#: The exporter's lighting mode that writes radiometric W/sr (point, spot) and W/m² (sun).
LIGHTING_MODE = "COMPAT"

#: The options the exporter runs with (names as in Blender 4.2 to 5.0).
GLTF_OPTIONS = dict(
    export_format="GLTF_SEPARATE",
    use_renderable=True,
    use_active_scene=True,
    export_apply=True,
    export_yup=True,
    export_texcoords=True,
    export_normals=True,
    export_tangents=True,
    export_cameras=True,
    export_lights=True,
    export_extras=True,
    export_materials="EXPORT",
    export_animations=False,
    export_import_convert_lighting_mode=LIGHTING_MODE,
)


class ExportError(Exception):
    """The scene could not be exported (the message says why and what to change)."""


def export_scene(scene, folder):
    """Exports ``scene`` to ``folder/scene.gltf`` with the BTF settings in ``extras``; returns
    the path."""
    path = os.path.join(folder, "scene.gltf")
    options = dict(GLTF_OPTIONS)
    known = {p.identifier for p in bpy.ops.export_scene.gltf.get_rna_type().properties}
    # An exporter of another Blender version may lack an option: leave that one at its default.
    options = {k: v for k, v in options.items() if k in known}
    window = bpy.context.window
    override = {"scene": scene}
    if window is not None:
        override["window"] = window
    try:
        with bpy.context.temp_override(**override):
            result = bpy.ops.export_scene.gltf(filepath=path, **options)
    except RuntimeError as e:
        raise ExportError(f"the glTF export failed: {e}") from None
    if "FINISHED" not in result or not os.path.isfile(path):
        raise ExportError("the glTF export did not finish (see the console for the exporter's messages)")
    annotate(path, scene)
    return path


#: glTF material extensions the exporter may write that btf-trace does not render, and what the
#: surface looks like instead.
UNRENDERED = {
    "KHR_materials_sheen": "sheen",
    "KHR_materials_transmission": "transmission",
    "KHR_materials_volume": "volume",
    "KHR_materials_clearcoat": "clearcoat",
    "KHR_materials_iridescence": "iridescence",
    "KHR_materials_anisotropy": "anisotropy",
}


def unrendered_features(path):
    """Warnings for exported material features btf-trace ignores (it renders the base layer)."""
    with open(path, encoding="utf-8") as f:
        doc = json.load(f)
    out = []
    for m in doc.get("materials", []):
        if (m.get("extras") or {}).get("btf"):
            continue  # a BTF material renders its BTF whatever its nodes say
        used = [UNRENDERED[k] for k in (m.get("extensions") or {}) if k in UNRENDERED]
        if used:
            out.append(
                f"material {m.get('name', '?')}: {', '.join(used)} exported but not rendered by "
                "btf-trace (it renders the opaque base layer)"
            )
    return out


def annotate(path, scene):
    """Writes the materials' BTF settings and the scene's render settings into the exported
    file's ``extras`` (the exporter carries only ID custom properties; the add-on's settings are
    registered properties). The write is atomic."""
    with open(path, encoding="utf-8") as f:
        doc = json.load(f)
    for m in doc.get("materials", []):
        mat = bpy.data.materials.get(m.get("name", ""))
        if mat is None:
            continue
        extras = properties.material_extras(mat)
        if extras:
            merged = dict(m.get("extras") or {})
            # Stale btf keys (for instance hand-made custom properties) give way to the panel.
            merged = {k: v for k, v in merged.items() if k != "btf" and not k.startswith("btf_")}
            merged.update(extras)
            m["extras"] = merged
    scenes = doc.get("scenes", [])
    index = doc.get("scene", 0)
    if 0 <= index < len(scenes):
        extras = dict(scenes[index].get("extras") or {})
        extras.update(properties.scene_extras(scene))
        scenes[index]["extras"] = extras
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(doc, f, indent=1)
    os.replace(tmp, path)


def world_environment(scene):
    """The world's constant background radiance as ``R,G,B``, ``None`` for black or no world,
    and a warning when the world is a texture (not exported: glTF has no environment)."""
    world = scene.world
    if world is None:
        return None, None
    color, strength = None, 1.0
    # Blender 5 worlds always use nodes (use_nodes is deprecated there).
    if world.node_tree is not None and (bpy.app.version >= (5, 0, 0) or world.use_nodes):
        output = next(
            (n for n in world.node_tree.nodes if n.type == "OUTPUT_WORLD" and n.is_active_output),
            None,
        ) or next((n for n in world.node_tree.nodes if n.type == "OUTPUT_WORLD"), None)
        surface = output.inputs["Surface"] if output is not None else None
        if surface is None or not surface.is_linked:
            return None, None
        node = surface.links[0].from_node
        if node.type != "BACKGROUND":
            return None, f"the world's {node.name} node is not exported; the environment is black"
        if node.inputs["Color"].is_linked:
            return None, (
                "the world's texture is not exported (glTF has no environment); the environment is "
                "black: light the scene with lights, or bake the sky to a lat-long EXR and render "
                "with the CLI's --env FILE.exr"
            )
        color = node.inputs["Color"].default_value[:3]
        strength = node.inputs["Strength"].default_value
        if node.inputs["Strength"].is_linked:
            strength = 1.0
    else:
        color = world.color[:3]
    rgb = [max(0.0, c * strength) for c in color]
    if max(rgb) <= 0.0:
        return None, None
    return ",".join(f"{c:.6g}" for c in rgb), None
