"""The vertex and instance layouts for wgpu and WGSL, from the one declaration in scene/mesh.py.

A mesh vertex is :data:`wgpu_cars.scene.mesh.VERTEX_ATTRIBUTES` interleaved
(float32); shader location i is attribute i. Every draw is instanced: the
instance buffer holds the camera-relative model matrix, four vec4 columns at
the locations after the vertex attributes. A model with vertex colours or a
second UV set has a third buffer, :data:`~wgpu_cars.scene.mesh.EXTRA_ATTRIBUTES`
(colour, uv1), at the locations after the instance columns; ``extras=True``
adds it to the layouts and to ``VertexIn``, and the shaders read it under
``#if VERTEX_EXTRAS``. :func:`layouts` gives the wgpu vertex buffer layouts
for a subset of the attributes (the shadow pass fetches only position and
uv) and :func:`wgsl` the matching ``VertexIn`` struct, which the shader
loader puts in the generated header of a program that draws meshes.

A skinned model has one more stream (:func:`skin_layout`), per four influences ``joints: uint16x4`` and
``weights: unorm16x4`` (16 bytes), at :data:`SKIN_LOCATION` and after; ``skin=4`` or ``8`` adds it to the
layouts and ``joints0, weights0[, joints1, weights1]`` to ``VertexIn``; the shaders read it under
``#if SKINNED`` (common/deform.wgsl). Static pipelines keep their layouts: nothing changes for them.

Buffer slots: 0 the mesh, 1 the instances, 2 the extras, then the skin stream (2 without extras, 3 with).
"""

from __future__ import annotations

from ..scene.mesh import EXTRA_ATTRIBUTES, EXTRA_STRIDE, VERTEX_ATTRIBUTES, VERTEX_STRIDE
from .pipelines import freeze

ALL = tuple(name for name, _ in VERTEX_ATTRIBUTES)
INSTANCE_LOCATION = len(VERTEX_ATTRIBUTES)  # the model matrix's first column
INSTANCE_STRIDE = 64  # mat4x4f
EXTRA_LOCATION = INSTANCE_LOCATION + 4  # the second vertex stream's first attribute
EXTRA_SLOT = 2  # its vertex buffer slot
# the first shader location after the G-buffer's vertex path, for a pass's own per-draw stream (passes/data.py's ids);
# its buffer goes in the slot after ``layouts(...)``'s last: ``len(layouts(attributes, extras))``
PASS_LOCATION = EXTRA_LOCATION + len(EXTRA_ATTRIBUTES)

# the skin stream's first attribute (joints0): one location after the extras is left free for a pass's own per-instance
# stream (the data pass's ids), so a deformed variant of such a pass has room for both
SKIN_LOCATION = EXTRA_LOCATION + len(EXTRA_ATTRIBUTES) + 1
SKIN_SET_BYTES = 16  # per 4 influences: 4 x uint16 joint indices, 4 x unorm16 weights
SKIN_INFLUENCES = (4, 8)  # JOINTS_0/WEIGHTS_0, and with JOINTS_1/WEIGHTS_1

_WGSL_TYPES = {1: "f32", 2: "vec2f", 3: "vec3f", 4: "vec4f"}


def _offsets(attributes=VERTEX_ATTRIBUTES, first_location: int = 0) -> dict:
    out, off = {}, 0
    for loc, (name, n) in enumerate(attributes):
        out[name] = (first_location + loc, off, n)
        off += 4 * n
    return out


def _layout(offs: dict, stride: int, attributes) -> tuple:
    attrs = [{"format": "float32" if n == 1 else f"float32x{n}", "offset": off, "shader_location": loc}
             for name, (loc, off, n) in offs.items() if name in attributes]
    return freeze({"array_stride": stride, "step_mode": "vertex", "attributes": attrs})


def vertex_layout(attributes=ALL) -> tuple:
    """The (frozen) wgpu layout of the mesh buffer, fetching only ``attributes``."""
    offs = _offsets()
    unknown = set(attributes) - set(offs)
    if unknown:
        raise ValueError(f"unknown vertex attributes {sorted(unknown)}; the layout has {list(offs)}")
    return _layout(offs, VERTEX_STRIDE, attributes)


EXTRA_LAYOUT = _layout(_offsets(EXTRA_ATTRIBUTES, EXTRA_LOCATION), EXTRA_STRIDE, [n for n, _ in EXTRA_ATTRIBUTES])

INSTANCE_LAYOUT = freeze({
    "array_stride": INSTANCE_STRIDE, "step_mode": "instance",
    "attributes": [{"format": "float32x4", "offset": 16 * i, "shader_location": INSTANCE_LOCATION + i} for i in range(4)],
})


def _check_skin(skin: int) -> int:
    if skin not in (0,) + SKIN_INFLUENCES:
        raise ValueError(f"skin influences must be 0 (not skinned) or one of {SKIN_INFLUENCES}, got {skin!r}")
    return skin


def skin_layout(influences: int) -> tuple:
    """The (frozen) layout of the skin stream: per set k of four influences, joints k (uint16x4) and weights k (unorm16x4)."""
    sets = _check_skin(influences) // 4
    attrs = []
    for k in range(sets):
        attrs.append({"format": "uint16x4", "offset": SKIN_SET_BYTES * k, "shader_location": SKIN_LOCATION + 2 * k})
        attrs.append({"format": "unorm16x4", "offset": SKIN_SET_BYTES * k + 8, "shader_location": SKIN_LOCATION + 2 * k + 1})
    return freeze({"array_stride": SKIN_SET_BYTES * sets, "step_mode": "vertex", "attributes": attrs})


def skin_slot(extras: bool) -> int:
    """The skin stream's vertex buffer slot: after the extras when the model has them."""
    return EXTRA_SLOT + (1 if extras else 0)


def layouts(attributes=ALL, extras: bool = False, skin: int = 0) -> tuple:
    """The vertex buffers of an instanced mesh draw: (mesh vertices, instance matrices[, extras][, skin])."""
    out = (vertex_layout(attributes), INSTANCE_LAYOUT) + ((EXTRA_LAYOUT,) if extras else ())
    return out + ((skin_layout(skin),) if _check_skin(skin) else ())


def wgsl(attributes=ALL, extras: bool = False, skin: int = 0) -> str:
    """``struct VertexIn`` with the given attributes at their locations, the instance matrix columns m0..m3,
    with ``extras`` the second stream (``color``, ``uv1``) and with ``skin`` (4 or 8) the skin stream's
    ``joints0, weights0[, joints1, weights1]``."""
    offs = _offsets()
    lines = [f"    @location({loc}) {name}: {_WGSL_TYPES[n]}," for name, (loc, _, n) in offs.items() if name in attributes]
    lines += [f"    @location({INSTANCE_LOCATION + i}) m{i}: vec4f," for i in range(4)]
    if extras:
        lines += [f"    @location({loc}) {name}: {_WGSL_TYPES[n]},"
                  for name, (loc, _, n) in _offsets(EXTRA_ATTRIBUTES, EXTRA_LOCATION).items()]
    for k in range(_check_skin(skin) // 4):
        loc = SKIN_LOCATION + 2 * k
        lines += [f"    @location({loc}) joints{k}: vec4u,", f"    @location({loc + 1}) weights{k}: vec4f,"]
    return "struct VertexIn {  // generated by wgpu_cars.gpu.vertex from scene/mesh.py VERTEX_ATTRIBUTES\n" + "\n".join(lines) + "\n};\n"
