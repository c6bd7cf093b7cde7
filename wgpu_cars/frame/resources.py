"""The frame's resources, each declared once as a typed id (Filament's ``FrameGraphId``).

A pass names what it reads and writes with these ids, never with a string: a misspelled name is a
Python ``AttributeError`` at import, and an id that no pass can write and the scene does not import is
a :class:`~wgpu_cars.frame.graph.GraphError` when the graph is built (see ``FrameGraph.compile``).

::

    scene inputs (imported by the renderer)      SCENE_GEOMETRY, SCENE_LIGHTS, ENV_CUBE, IBL_*, BRDF_LUT
    persistent (kept across frames)              SHADOW_DIR_MAP, SHADOW_POINT_MAPS, SHADOW_SPOT_MAPS
    transient (allocated per frame, aliased)     DEPTH, GB_*, DATA_*, LIGHT_TILES*, SSAO*, HDR, BACKDROP, BRIGHT, BLOOM*, LDR*

Which pass writes which is the passes' business (their setup); this module only names them, so a pass
never imports another pass to find a name. Pure Python: no wgpu, no numpy.
"""

from __future__ import annotations


class ResourceId(str):
    """A frame resource's identity: a distinct type, so the graph's builder refuses a bare string (``b.read("ssoa")``
    is a TypeError), while a tool or a test can still look a resource up by its name (``last_resources["depth"]``:
    an id equals and hashes as its name)."""

    __slots__ = ()

    def __new__(cls, name: str):
        if not isinstance(name, str) or not name:
            raise TypeError(f"a resource id needs a non-empty name, got {name!r}")
        return super().__new__(cls, name)

    @property
    def name(self) -> str:
        return str.__str__(self)

    def __repr__(self) -> str:
        return f"ResourceId({self.name!r})"


# formats that several passes agree on (the pipelines' target formats)
HDR_FORMAT = "rgba16float"  # the linear image
LDR_FORMAT = "rgba8unorm"  # the display image
DEPTH_FORMAT = "depth32float"

# -- scene inputs: imported by the renderer (renderer._import_inputs), or declared missing with a reason
SCENE_GEOMETRY = ResourceId("scene_geometry")
SCENE_LIGHTS = ResourceId("scene_lights")
ENV_CUBE = ResourceId("env_cube")
IBL_IRRADIANCE = ResourceId("ibl_irradiance")
IBL_PREFILTER = ResourceId("ibl_prefilter")
BRDF_LUT = ResourceId("brdf_lut")

# -- persistent: shadow maps, re-rendered only where their content keys changed
SHADOW_DIR_MAP = ResourceId("shadow_dir_map")
SHADOW_POINT_MAPS = ResourceId("shadow_point_maps")
SHADOW_SPOT_MAPS = ResourceId("shadow_spot_maps")

# -- the G-buffer
DEPTH = ResourceId("depth")
GB_NORMAL = ResourceId("gb_normal")
GB_ALBEDO = ResourceId("gb_albedo")
GB_ARM = ResourceId("gb_arm")
GB_EMISSIVE = ResourceId("gb_emissive")
# the glTF extensions' layers, each written only when a material in view has it (passes/gbuffer.py)
GB_CLEARCOAT = ResourceId("gb_clearcoat")
GB_SHEEN = ResourceId("gb_sheen")
GB_SPECULAR = ResourceId("gb_specular")

# -- render data (passes/data.py): per-instance data for the data outputs, only when asked for (docs/data.md)
DATA_DEPTH = ResourceId("data_depth")  # the data pass's own depth (reversed Z, as DEPTH)
DATA_INSTANCE = ResourceId("data_instance")  # r32uint instance ids (frame/ids.py; 0: no surface)
DATA_COORDS = ResourceId("data_coords")  # object-space position (xyz), w 1 where a surface is
DATA_MOTION = ResourceId("data_motion")  # pixels to the previous frame (x right, y down)
DATA_MOTION_NEXT = ResourceId("data_motion_next")  # pixels to the next frame
DATA_NORMAL = ResourceId("data_normal")  # the shading normal of the first surface (layer "first": blended ones too)

# -- lighting
LIGHT_TILES = ResourceId("light_tiles")
LIGHT_TILES_FRONT = ResourceId("light_tiles_front")  # the transparent pass's masks, in front of the opaque depth
SSAO_RAW = ResourceId("ssao_raw")
SSAO = ResourceId("ssao")
HDR = ResourceId("hdr")
BACKDROP = ResourceId("backdrop")  # the lit image before the transparent pass, with mips: what transmissive surfaces refract
BRIGHT = ResourceId("bright")  # Gaussian bloom's bright pass, written by the lighting pass

# -- bloom
BLOOM = ResourceId("bloom")
BLOOM_PING = ResourceId("bloom_ping")


def bloom_mip(level: int) -> ResourceId:
    """Level ``level`` (2, 3, ...) of the bloom mip chain; level 1 is :data:`BLOOM` itself."""
    if level < 2:
        raise ValueError(f"bloom mip level {level}: level 1 is BLOOM, the chain's levels start at 2")
    return ResourceId(f"bloom_mip_{level}")


# -- the display chain: each pass that runs replaces the blackboard's ``ldr`` with its own target
LDR = ResourceId("ldr")
DEBUG_OUT = ResourceId("debug_out")
LDR_POST = ResourceId("ldr_post")
LDR_OUT = ResourceId("ldr_out")
LDR_AA = ResourceId("ldr_aa")
HDR_OUT = ResourceId("hdr_out")


def by_name() -> dict:
    """``{name: id}`` of every resource declared here (debug views and tools look ids up by name)."""
    out = {v.name: v for v in globals().values() if isinstance(v, ResourceId)}
    return out
