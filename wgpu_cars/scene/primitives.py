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
        nrm = np.stack([nn[:, 0:1] * ca[None, :], np.broadcast_to(nn[:, 1:2], (n, seg + 1)), -nn[:, 0:1] * sa[None, :]],
                       axis=-1).reshape(-1, 3)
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
    return np.stack([out[:, 0:1] * ca[None, :], np.broadcast_to(out[:, 1:2], (n, len(ca))), -out[:, 0:1] * sa[None, :]],
                    axis=-1).reshape(-1, 3)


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


def superellipse_loft(z, half_width, y_bottom, y_top, exponent=4.0, taper=0.0, segments: int = 48) -> MeshData:
    """A closed-around tube through rounded-rectangle cross-sections placed along +Z.

    Station ``i`` at ``z[i]`` is the superellipse ``|x/w|^n + |(y-yc)/h|^n = 1``
    (Lamé curve; n = 2 an ellipse, larger n squarer) spanning ``y_bottom[i]``
    to ``y_top[i]``; ``taper[i]`` narrows its upper half (0: none, 0.3: the
    top is 30% narrower), like a car's tumblehome. Stations whose width and
    height reach 0 close the tube in a point. Every per-station argument may
    be a scalar. UVs: u goes once around (0 at +X, 0.25 at the top, 0.5 at
    -X), v from the first station (0) to the last (1).
    """
    z = np.asarray(z, dtype=np.float64)
    n_st = len(z)
    if n_st < 2 or np.any(np.diff(z) <= 0):
        raise ValueError("superellipse_loft needs at least 2 stations with increasing z")

    def per_station(a):
        return np.broadcast_to(np.asarray(a, dtype=np.float64), (n_st,))[:, None]

    w, yb, yt, ex, tp = (per_station(a) for a in (half_width, y_bottom, y_top, exponent, taper))
    seg = max(8, int(segments))
    theta = np.linspace(0.0, 2 * math.pi, seg + 1)[None, :]
    c, s = np.cos(theta), np.sin(theta)
    e = 2.0 / np.maximum(ex, 1e-3)
    cx = np.sign(c) * np.abs(c) ** e  # superellipse parametrisation (Gielis-free, the classic signed power)
    sy = np.sign(s) * np.abs(s) ** e
    yc, hh = (yb + yt) * 0.5, np.maximum(yt - yb, 0.0) * 0.5
    x = w * cx * (1.0 - tp * np.maximum(sy, 0.0))
    y = yc + hh * sy
    zz = np.broadcast_to(z[:, None], x.shape)
    grid = np.stack([x, y, zz], axis=-1)  # (stations, seg+1, 3)

    # normals from the parametric derivatives (n = dP/dtheta x dP/dz), around the seam and along z
    ring = grid[:, :seg]
    d_theta = np.roll(ring, -1, axis=1) - np.roll(ring, 1, axis=1)
    d_z = np.empty_like(ring)
    d_z[1:-1] = ring[2:] - ring[:-2]
    d_z[0] = ring[1] - ring[0]
    d_z[-1] = ring[-1] - ring[-2]
    nrm = np.cross(d_theta, d_z)
    length = np.linalg.norm(nrm, axis=-1, keepdims=True)
    scale = np.maximum(np.linalg.norm(d_theta, axis=-1, keepdims=True) * np.linalg.norm(d_z, axis=-1, keepdims=True), 1e-30)
    degenerate = (length / scale)[..., 0] < 1e-6
    nrm = nrm / np.maximum(length, 1e-30)
    end_dir = np.where(np.arange(n_st) < n_st / 2, -1.0, 1.0)[:, None]  # a closed end faces out along z
    nrm[degenerate] = 0.0
    nrm[..., 2] = np.where(degenerate, np.broadcast_to(end_dir, degenerate.shape), nrm[..., 2])
    nrm = np.concatenate([nrm, nrm[:, :1]], axis=1)

    u = np.broadcast_to(theta / (2 * math.pi), x.shape)
    v = np.broadcast_to(((z - z[0]) / (z[-1] - z[0]))[:, None], x.shape)
    uv = np.stack([u, v], axis=-1)
    cols = seg + 1
    i, j = np.meshgrid(np.arange(n_st - 1), np.arange(seg), indexing="ij")
    a = (i * cols + j).ravel()
    b, cc, d = a + 1, a + cols, a + cols + 1
    idx = np.concatenate([np.stack([a, cc, b], 1), np.stack([b, cc, d], 1)])
    pos = grid.reshape(-1, 3)
    idx = _drop_degenerate(pos, idx)
    return _outward(MeshData.build(pos, idx, nrm.reshape(-1, 3), uv.reshape(-1, 2)))


def _drop_degenerate(pos: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Drop zero-area triangles (the collapsed rows of a closed end)."""
    p = pos[idx]
    area2 = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    return idx[area2 > 1e-12]


def _outward(mesh: MeshData) -> MeshData:
    """Wind the triangles so they agree with the vertex normals (counter-clockwise from outside)."""
    p = mesh.positions.astype(np.float64)
    t = mesh.indices.astype(np.int64)
    fn = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    agree = np.sum(fn * mesh.normals[t].sum(axis=1), axis=1)
    if np.sum(agree < 0) > np.sum(agree > 0):
        mesh.indices = np.ascontiguousarray(mesh.indices[:, ::-1])
    return mesh


def face_subset(mesh: MeshData, face_mask) -> MeshData:
    """A new mesh of the faces where ``face_mask`` is true (vertices re-indexed, frames kept)."""
    faces = mesh.indices[np.asarray(face_mask, dtype=bool)]
    used, inverse = np.unique(faces.reshape(-1), return_inverse=True)
    uv = mesh.uvs[used].astype(np.float64)
    uv[:, 1] = 1.0 - uv[:, 1]  # back to OBJ convention for build()
    return MeshData.build(mesh.positions[used], inverse.reshape(-1, 3), mesh.normals[used], uv)


def ellipsoid(radii=(1.0, 1.0, 1.0), segments: int = 24, rings: int = 12) -> MeshData:
    """A sphere scaled per axis; normals follow the inverse-transpose, so they stay right."""
    m = np.diag([*radii, 1.0])
    return sphere(1.0, segments, rings).transformed(m)


def tyre(radius=0.35, width=0.25, inner_radius=0.22, corner=0.06, segments: int = 32, corner_steps: int = 3) -> MeshData:
    """A tyre around +Y: flat sidewalls, a tread, rounded shoulders (rotate 90 degrees for a wheel)."""
    h = width / 2
    c = min(corner, h * 0.9, (radius - inner_radius) * 0.9)
    prof = [(inner_radius, -h * 0.92), (radius - c, -h)]
    for k in range(1, corner_steps + 1):  # lower shoulder: quarter circle around (R - c, -h + c)
        a = -math.pi / 2 + k * (math.pi / 2) / (corner_steps + 1)
        prof.append((radius - c + c * math.cos(a), -h + c + c * math.sin(a)))
    prof += [(radius, -h + c), (radius, h - c)]
    for k in range(1, corner_steps + 1):
        a = k * (math.pi / 2) / (corner_steps + 1)
        prof.append((radius - c + c * math.cos(a), h - c + c * math.sin(a)))
    prof += [(radius - c, h), (inner_radius, h * 0.92)]
    return lathe(prof, segments)


def wheel_rim(radius=0.22, depth=0.12, hub=0.07, segments: int = 32) -> MeshData:
    """A dished wheel rim around +Y, its face towards +Y: lip, dish, raised hub cap."""
    h = depth / 2
    prof = [(radius * 1.02, -h), (radius * 1.02, h * 0.7), (radius * 0.96, h), (radius * 0.86, h * 0.7),
            (radius * 0.62, h * 0.25), (hub * 1.25, h * 0.3), (hub, h * 1.05), (hub * 0.6, h * 1.25), (0.0, h * 1.3)]
    return lathe(prof, segments)
