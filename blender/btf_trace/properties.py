"""The settings the add-on stores: the paper's BTF control panel (§3.4) on each material, and the
render settings on the scene. ``material_extras`` and ``scene_extras`` turn them into the glTF
``extras`` keys the CLI reads (docs/DESIGN.md §9)."""

import bpy
from bpy.props import (
    BoolProperty,
    EnumProperty,
    IntProperty,
    IntVectorProperty,
    PointerProperty,
    StringProperty,
)


class BtfTraceMaterial(bpy.types.PropertyGroup):
    """One material's BTF (Material Properties > BTF)."""

    dataset: StringProperty(
        name="Dataset",
        description="The BTF: a UBO2003 folder (images or btf.json) or a .btf file. "
        "Empty: the material renders as its glTF PBR approximation",
        subtype="FILE_PATH",
        default="",
    )
    tiles: IntProperty(
        name="Tiles",
        description="Distinct toroidal source tiles of the Wang-tile enlargement (0 = no "
        "synthesis: the measured sample repeats)",
        min=0,
        max=6,
        default=2,
    )
    tile_size: IntProperty(
        name="Tile Size",
        description="Tile side in texels (0 = detect from the sample)",
        min=0,
        max=65536,
        default=0,
    )
    cache_mib: IntProperty(
        name="Cache Budget",
        description="Slice-cache budget of this dataset in MiB (0 = a share of the render's "
        "budget)",
        min=0,
        max=1 << 20,
        default=0,
        subtype="NONE",
    )
    size: IntVectorProperty(
        name="Texture Size",
        description="Size in texels of the synthesized texture spanning UV [0,1]² "
        "(0 = the sample's size without synthesis, 4× it with)",
        size=2,
        min=0,
        max=1 << 20,
        default=(0, 0),
    )
    interpolation: EnumProperty(
        name="Interpolation",
        description="Interpolation between measured directions",
        items=[
            ("DELAUNAY", "Delaunay", "Continuous barycentric weights in a spherical Delaunay triangle"),
            ("NEAREST3", "Nearest 3", "The paper's rule: the three nearest measured directions"),
        ],
        default="DELAUNAY",
    )
    filter: EnumProperty(
        name="Filter",
        description="How an evaluation combines its 9 weighted slices",
        items=[
            ("AUTO", "Auto", "Exact when the cache holds the whole dataset, else stochastic"),
            ("EXACT", "Exact", "The weighted sum of all 9 slices (the paper)"),
            ("STOCHASTIC", "Stochastic", "One slice drawn by weight: a ninth of the reads, a little more noise"),
        ],
        default="AUTO",
    )
    indirect: EnumProperty(
        name="At Bounces",
        description="What rays that reached the surface by a bounce evaluate",
        items=[
            ("FULL", "Full BTF", "The measured BTF, as camera rays see it"),
            ("MEAN", "Slice Means", "Each slice's spatial mean: no slice reads for indirect light"),
        ],
        default="FULL",
    )
    preview: BoolProperty(
        name="Preview",
        description="Disable data loading: the BTF's mean colour, no slice is read",
        default=False,
    )
    smooth: BoolProperty(
        name="Smooth",
        description="Render as a smooth texture (for BTF-versus-smooth comparisons)",
        default=False,
    )


class BtfTraceRender(bpy.types.PropertyGroup):
    """The render settings (Render Properties, with btf-trace as the engine)."""

    samples: IntProperty(name="Samples", description="Samples per pixel", min=1, max=1 << 20, default=16)
    max_depth: IntProperty(
        name="Max Depth", description="Scattering events per path (1 = direct light only)", min=1, max=1024, default=8
    )
    seed: IntProperty(
        name="Seed", description="Seed of all random numbers: the same seed gives the same image", min=0, default=0
    )
    threads: IntProperty(name="Threads", description="Worker threads (0 = one per core)", min=0, max=1024, default=0)
    cache_mib: IntProperty(
        name="Cache Budget",
        description="Slice-cache budget in MiB shared by the datasets whose materials set none",
        min=1,
        max=1 << 20,
        default=512,
    )
    aov: EnumProperty(
        name="Output",
        description="What to render",
        items=[
            ("NONE", "Image", "The rendered image"),
            ("ANGLES", "Angles", "θi, φi, θv, φv in texture space as false colour (the paper's Fig. 5)"),
            ("UV", "UV", "TEXCOORD_0 as red/green"),
            ("NORMAL", "Normal", "Shading normal"),
            ("ALBEDO", "Albedo", "Base colour, or the BTF's mean reflectance"),
        ],
        default="NONE",
    )
    export_dir: StringProperty(
        name="Export Folder",
        description="Where the glTF export and the EXR are written and kept (empty: a temporary "
        "folder, removed after the render)",
        subtype="DIR_PATH",
        default="",
    )


def material_extras(mat):
    """The glTF ``extras`` keys of a material's BTF settings, or ``{}`` without a dataset."""
    s = mat.btf_trace
    if not s.dataset.strip():
        return {}
    extras = {
        "btf": bpy.path.abspath(s.dataset.strip()).rstrip("/\\") or "/",
        "btf_tiles": s.tiles,
        "btf_tile_size": s.tile_size,
        "btf_interp": s.interpolation.lower(),
        "btf_filter": s.filter.lower(),
        "btf_indirect": s.indirect.lower(),
        "btf_preview": bool(s.preview),
        "btf_smooth": bool(s.smooth and not s.preview),
    }
    if s.cache_mib > 0:
        extras["btf_cache"] = f"{s.cache_mib}M"
    if s.size[0] > 0 and s.size[1] > 0:
        extras["btf_size"] = [s.size[0], s.size[1]]
    return extras


def scene_extras(scene):
    """The glTF scene's ``extras`` keys of the render settings stored in the file."""
    return {"btf_cache": f"{scene.btf_trace.cache_mib}M"}


CLASSES = (BtfTraceMaterial, BtfTraceRender)


def register():
    for c in CLASSES:
        bpy.utils.register_class(c)
    bpy.types.Material.btf_trace = PointerProperty(type=BtfTraceMaterial)
    bpy.types.Scene.btf_trace = PointerProperty(type=BtfTraceRender)


def unregister():
    del bpy.types.Scene.btf_trace
    del bpy.types.Material.btf_trace
    for c in reversed(CLASSES):
        bpy.utils.unregister_class(c)
