"""Parametric meshes with proper UVs and seams: plane, box, lathe (sphere, cylinder, cone, capsule, torus).

Revolved shapes duplicate the seam column so UVs and tangents stay continuous,
and duplicate profile points where a hard edge is wanted (cylinder caps).
UVs are in OBJ convention (v up), like loaded models.
"""

from __future__ import annotations

import math

import numpy as np

from .mesh import MeshData


def plane(size=(1.0, 1.0), segments=(1, 1), uv_repeat=(1.0, 1.0)) -> MeshData:
    """An XZ plane facing +Y, centred on the origin."""
    sx, sz = size
    nx, nz = max(1, segments[0]), max(1, segments[1])
    xs = np.linspace(-sx / 2, sx / 2, nx + 1)
    zs = np.linspace(-sz / 2, sz / 2, nz + 1)
    X, Z = np.meshgrid(xs, zs, indexing="xy")
    pos = np.stack([X, np.zeros_like(X), Z], axis=-1).reshape(-1, 3)
    u = (X / sx + 0.5) * uv_repeat[0]
    v = (0.5 - Z / sz) * uv_repeat[1]
    uv = np.stack([u, v], axis=-1).reshape(-1, 2)
    idx = []
    for j in range(nz):
        for i in range(nx):
            a = j * (nx + 1) + i
            b, c, d = a + 1, a + nx + 1, a + nx + 2
            idx += [(a, c, b), (b, c, d)]
    nrm = np.tile([0.0, 1.0, 0.0], (len(pos), 1))
    return MeshData.build(pos, np.array(idx), nrm, uv)


def box(size=(1.0, 1.0, 1.0), uv_scale=1.0) -> MeshData:
    """An axis-aligned box centred on the origin, 4 vertices per face."""
    hx, hy, hz = (s / 2 for s in size)
    faces = [  # normal, u axis, v axis, half extents along (n, u, v)
        ((1, 0, 0), (0, 0, -1), (0, 1, 0), (hx, hz, hy)),
        ((-1, 0, 0), (0, 0, 1), (0, 1, 0), (hx, hz, hy)),
        ((0, 1, 0), (1, 0, 0), (0, 0, -1), (hy, hx, hz)),
        ((0, -1, 0), (1, 0, 0), (0, 0, 1), (hy, hx, hz)),
        ((0, 0, 1), (1, 0, 0), (0, 1, 0), (hz, hx, hy)),
        ((0, 0, -1), (-1, 0, 0), (0, 1, 0), (hz, hx, hy)),
    ]
    pos, nrm, uv, idx = [], [], [], []
    for n, ua, va, (dn, du, dv) in faces:
        n, ua, va = np.array(n, float), np.array(ua, float), np.array(va, float)
        base = len(pos)
        for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            pos.append(n * dn + ua * du * su + va * dv * sv)
            nrm.append(n)
            uv.append(((su * 0.5 + 0.5) * 2 * du * uv_scale, (sv * 0.5 + 0.5) * 2 * dv * uv_scale))
        idx += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return MeshData.build(np.array(pos), np.array(idx), np.array(nrm), np.array(uv))


def lathe(profile, segments: int = 32, normals=None) -> MeshData:
    """Revolve a profile of (radius, y) points around +Y, bottom to top.

    ``normals`` (per profile point, as (nr, ny)) gives exact normals; otherwise
    they are averaged from the faces, and a repeated profile point makes a
    hard edge.
    """
    prof = np.asarray(profile, dtype=np.float64)
    n = len(prof)
    seg = max(3, int(segments))
    ang = np.linspace(0.0, 2 * math.pi, seg + 1)
    ca, sa = np.cos(ang), np.sin(ang)
    r = prof[:, 0][:, None]
    y = prof[:, 1][:, None]
    pos = np.stack([r * ca[None, :], np.broadcast_to(y, (n, seg + 1)), -r * sa[None, :]], axis=-1).reshape(-1, 3)
    length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(prof, axis=0), axis=1))])
    vcoord = length / max(length[-1], 1e-12)
    U, V = np.meshgrid(ang / (2 * math.pi), vcoord)
    uv = np.stack([U, V], axis=-1).reshape(-1, 2)
    idx = []
    for i in range(n - 1):
        if np.allclose(prof[i], prof[i + 1]):
            continue  # hard edge marker
        for j in range(seg):
            a = i * (seg + 1) + j
            b, c, d = a + 1, a + seg + 1, a + seg + 2
            idx += [(a, b, c), (b, d, c)]
    nrm = None
    if normals is not None:
        nn = np.asarray(normals, dtype=np.float64)
        nrm = np.stack([nn[:, 0:1] * ca[None, :], np.broadcast_to(nn[:, 1:2], (n, seg + 1)), -nn[:, 0:1] * sa[None, :]], axis=-1).reshape(-1, 3)
    else:
        nrm = _lathe_normals(prof, seg, ca, sa)
    return MeshData.build(pos, np.array(idx), nrm, uv)


def _lathe_normals(prof, seg, ca, sa):
    """Profile normals from neighbouring segments; a repeated point splits them (hard edge)."""
    n = len(prof)
    out = np.zeros((n, 2))
    for i in range(n):
        tangents = []
        if i > 0 and not np.allclose(prof[i - 1], prof[i]):
            tangents.append(prof[i] - prof[i - 1])
        if i < n - 1 and not np.allclose(prof[i], prof[i + 1]):
            tangents.append(prof[i + 1] - prof[i])
        t = np.sum([tt / (np.linalg.norm(tt) + 1e-12) for tt in tangents], axis=0) if tangents else np.array([0.0, 1.0])
        nr, ny = t[1], -t[0]  # rotate the profile tangent by -90 degrees: outward for bottom-to-top profiles
        ln = math.hypot(nr, ny) or 1.0
        out[i] = (nr / ln, ny / ln)
    return np.stack([out[:, 0:1] * ca[None, :], np.broadcast_to(out[:, 1:2], (n, len(ca))), -out[:, 0:1] * sa[None, :]], axis=-1).reshape(-1, 3)


def sphere(radius=1.0, segments=48, rings=24) -> MeshData:
    t = np.linspace(-math.pi / 2, math.pi / 2, rings + 1)
    prof = np.stack([radius * np.cos(t), radius * np.sin(t)], axis=1)
    prof[0, 0] = prof[-1, 0] = 0.0
    nrm = np.stack([np.cos(t), np.sin(t)], axis=1)
    return lathe(prof, segments, normals=nrm)


def cylinder(radius=0.5, height=1.0, segments=32, caps=True) -> MeshData:
    h = height / 2
    if caps:
        prof = [(0.0, -h), (radius, -h), (radius, -h), (radius, h), (radius, h), (0.0, h)]
        nrm = [(0, -1), (0, -1), (1, 0), (1, 0), (0, 1), (0, 1)]
    else:
        prof, nrm = [(radius, -h), (radius, h)], [(1, 0), (1, 0)]
    return lathe(prof, segments, normals=nrm)


def cone(radius=0.5, height=1.0, segments=32, base=True, top_radius=0.0) -> MeshData:
    slope = math.atan2(radius - top_radius, height)
    side = (math.cos(slope), math.sin(slope))
    prof, nrm = [], []
    if base:
        prof += [(0.0, 0.0), (radius, 0.0)]
        nrm += [(0, -1), (0, -1)]
    prof += [(radius, 0.0), (top_radius, height)]
    nrm += [side, side]
    if top_radius > 0:
        prof += [(top_radius, height), (0.0, height)]
        nrm += [(0, 1), (0, 1)]
    return lathe(prof, segments, normals=nrm)


def capsule(radius=0.5, length=1.0, segments=32, rings=8) -> MeshData:
    t = np.linspace(-math.pi / 2, 0, rings + 1)
    lower = np.stack([radius * np.cos(t), -length / 2 + radius * np.sin(t)], 1)
    upper = np.stack([radius * np.cos(-t[::-1]), length / 2 + radius * np.sin(-t[::-1])], 1)
    prof = np.concatenate([lower, upper])
    prof[0, 0] = prof[-1, 0] = 0.0
    nl = np.stack([np.cos(t), np.sin(t)], 1)
    nu = np.stack([np.cos(-t[::-1]), np.sin(-t[::-1])], 1)
    return lathe(prof, segments, normals=np.concatenate([nl, nu]))


def torus(major=1.0, minor=0.3, segments=48, sides=16) -> MeshData:
    """A torus around +Y (a tyre lying flat; rotate it 90 degrees for a wheel)."""
    t = np.linspace(-math.pi, math.pi, sides + 1)
    # counter-clockwise in the (r, y) plane: bottom -> outside -> top -> inside, so faces point out
    prof = np.stack([major + minor * np.cos(t), minor * np.sin(t)], 1)
    nrm = np.stack([np.cos(t), np.sin(t)], 1)
    return lathe(prof, segments, normals=nrm)
