"""The path tracer: the renderer's material model and lights inside Mitsuba 3 (import after backend.load()).

* :class:`Brdf`: ``common/brdf.wgsl`` in Dr.Jit: GGX D (the |n x h|^2 form), Schlick F, Smith-Schlick
  visibility and the (1 - F(v.h)) (1 - metallic) Lambert diffuse. Two Smith k, as the raster uses them:
  ``k = (r + 1)^2 / 8`` for the punctual lights (``eval_cook_torrance``) and ``k = r^2 / 2`` for all other
  light (the split sum's LUT); with ``ibl.multiscatter`` the other light also gets the raster's
  Fdez-Aguera 2019 energy compensation as a BRDF lobe (below). :class:`WgpuCarsBSDF` is the same BRDF
  as a Mitsuba ``BSDF`` plugin (``"type": "wgpu_cars"``), usable by Mitsuba's own integrators.
* :class:`Integrator`: a Mitsuba ``SamplingIntegrator``. Per camera sample it returns the ``full``
  path-traced radiance and, as AOVs, the ``direct`` integral, the environment-only term, the ray-traced
  ambient visibility, the sun's visibility, the shading normal and N.V (see :data:`AOVS`).

Multiple scattering as a BRDF: the raster's ambient term with MULTISCATTER is
``fss_ess L_pre + (fms ems + kd) E_irr`` (``common/ibl.wgsl``). The BRDF whose integral against a
uniform environment is exactly that: the single-scattering GGX lobe (k = r^2/2, its directional albedo
is ``fss_ess``), a lobe ``fms ems (1 - E(n.l)) / (pi (1 - E_avg))`` (Kulla and Conty 2017: its cosine
integral is ``fms ems``) and a Lambert lobe ``kd / pi``, with E = A + B of the split-sum LUT
(computed here by the numpy reference, ``reference/ibl.py brdf_lut``).
"""

from __future__ import annotations

import math

import numpy as np

from .backend import load

mi, dr, VARIANT = load()
SCALAR = VARIANT.startswith("scalar")

PI = math.pi
INV_PI = 1.0 / math.pi
MIN_ROUGHNESS = 0.045
MIN_N_DOT_V = 1e-4
MIN_LIGHT_DIST2 = 1e-4
HALF_MAX = 65504.0
LUT_SIZE = 32

# film channels after R, G, B (mi.render's tensor)
AOVS = ("direct.R", "direct.G", "direct.B", "ambient.R", "ambient.G", "ambient.B", "ao", "sun", "sun_lit",
        "nx", "ny", "nz", "nv", "hit")


# -- buffers and gathers that work in both variants -------------------------------------------------


def buffer(a: np.ndarray):
    a = np.ascontiguousarray(a, dtype=np.float32).ravel()
    return a if SCALAR else mi.Float(a)


def gather1(buf, idx):
    if SCALAR:
        return float(buf[int(idx)])
    return dr.gather(mi.Float, buf, mi.UInt32(idx))


def gather3(buf, idx):
    if SCALAR:
        i = int(idx) * 3
        return mi.Vector3f(float(buf[i]), float(buf[i + 1]), float(buf[i + 2]))
    return dr.gather(mi.Vector3f, buf, mi.UInt32(idx))


def gather4(buf, idx):
    if SCALAR:
        i = int(idx) * 4
        return mi.Vector4f(float(buf[i]), float(buf[i + 1]), float(buf[i + 2]), float(buf[i + 3]))
    return dr.gather(mi.Vector4f, buf, mi.UInt32(idx))


def NOT(m):
    """Logical not of a mask: ``~`` on Dr.Jit masks, ``not`` on the scalar variant's Python bools (where ~True is -2)."""
    return (not m) if SCALAR else ~m


def luminance(c):
    return c[0] * 0.2126 + c[1] * 0.7152 + c[2] * 0.0722


def safe_normalize(v, fallback):
    l2 = dr.squared_norm(v)
    ok = (l2 > 1e-24) & dr.isfinite(l2)
    return dr.select(ok, v * dr.rsqrt(dr.select(ok, l2, 1.0)), fallback)


def schlick5(x):
    m = dr.clip(1.0 - x, 0.0, 1.0)
    m2 = m * m
    return m2 * m2 * m


class Texture:
    """One material map, sampled as a WebGPU sampler does at the base level: per-axis wrap, bilinear or nearest."""

    def __init__(self, td):
        self.h, self.w = td.image.shape[:2]
        self.data = buffer(td.image)
        self.wrap = td.wrap
        self.linear = td.linear
        self.m = [float(x) for x in np.asarray(td.matrix).ravel()]
        self.texcoord = td.texcoord

    def uv(self, uv0, uv1):
        uv = uv1 if self.texcoord == 1 else uv0
        m = self.m
        return mi.Point2f(uv[0] * m[0] + m[2] + uv[1] * m[1], uv[1] * m[4] + m[5] + uv[0] * m[3])

    @staticmethod
    def _wrap(i, n: int, mode: str):
        if mode == "clamp-to-edge":
            return dr.clip(i, 0.0, n - 1.0)
        if mode == "mirror-repeat":
            m = i - 2.0 * n * dr.floor(i / (2.0 * n))
            return dr.select(m < n, m, 2.0 * n - 1.0 - m)
        return i - n * dr.floor(i / n)

    def _tap(self, x, y):
        xi = mi.UInt32(self._wrap(x, self.w, self.wrap[0]))
        yi = mi.UInt32(self._wrap(y, self.h, self.wrap[1]))
        return gather4(self.data, yi * self.w + xi)

    def sample(self, uv0, uv1):
        uv = self.uv(uv0, uv1)
        if not self.linear:
            return self._tap(dr.floor(uv[0] * self.w), dr.floor(uv[1] * self.h))
        x = uv[0] * self.w - 0.5
        y = uv[1] * self.h - 0.5
        x0, y0 = dr.floor(x), dr.floor(y)
        fx, fy = x - x0, y - y0
        top = dr.lerp(self._tap(x0, y0), self._tap(x0 + 1.0, y0), fx)
        bot = dr.lerp(self._tap(x0, y0 + 1.0), self._tap(x0 + 1.0, y0 + 1.0), fx)
        return dr.lerp(top, bot, fy)


# -- the BRDF ---------------------------------------------------------------------------------------


class Layers:
    """The glTF extensions' inputs at a hit (common/layer_input.wgsl's LayerInput): clear coat (factor, roughness,
    normal), sheen (colour, roughness), specular colour (tint, strength)."""

    def __init__(self, cc, cc_roughness, cc_n, sheen_color, sheen_roughness, tint, weight):
        self.cc, self.cc_roughness, self.cc_n = cc, cc_roughness, cc_n
        self.sheen_color, self.sheen_roughness = sheen_color, sheen_roughness
        self.tint, self.weight = tint, weight


def sheen_albedo(mu, r):
    """common/layers.wgsl ``sheen_albedo`` (the fit of reference/brdf.py SHEEN_ALBEDO_FIT)."""
    from ..reference.brdf import SHEEN_ALBEDO_FIT  # noqa: PLC0415

    x = dr.sqrt(r)
    a, b, c, d = (((((p[0] * x + p[1]) * x + p[2]) * x + p[3]) * x + p[4]) for p in SHEEN_ALBEDO_FIT)
    mu = dr.clip(mu, 0.0, 1.0)
    return dr.clip(dr.exp(a + b * mu / r + c * dr.sqrt(mu)) + d, 0.0, 2.5)


def _sheen_l(x, alpha):
    w = (1.0 - alpha) * (1.0 - alpha)
    a, b, c = dr.lerp(21.5473, 25.3245, w), dr.lerp(3.82987, 3.32435, w), dr.lerp(0.19823, 0.16801, w)
    d, e = dr.lerp(-1.97760, -1.27393, w), dr.lerp(-4.32054, -4.85967, w)
    return a / (1.0 + b * dr.power(dr.maximum(x, 1e-12), c)) + d * x + e


def _sheen_lambda(cos_theta, alpha):
    x = dr.abs(cos_theta)
    return dr.select(x < 0.5, dr.exp(_sheen_l(x, alpha)), dr.exp(2.0 * _sheen_l(0.5, alpha) - _sheen_l(1.0 - x, alpha)))


class Brdf:
    """The material model at one surface point (brdf.wgsl's BrdfSurface), in any frame; with ``layers``
    (:class:`Layers`) the glTF extensions' layering of common/layers.wgsl: F0 tinted and F90 (specular colour), the
    Charlie sheen over the base scaled by 1 - max(sheen) E_sheen(n.v), the coat's GGX lobe over both weighted by
    c F_coat(n_c.v). Schlick's F90 is taken as such here (the raster reaches the same BRDF by a split)."""

    def __init__(self, n, v, albedo, roughness, metallic, specular, lut=None, layers=None):
        self.n = n
        self.v = v
        r = dr.clip(roughness, MIN_ROUGHNESS, 1.0)
        self.r = r
        alpha = r * r
        self.a2 = alpha * alpha
        self.nv = dr.clip(dr.dot(n, v), MIN_N_DOT_V, 1.0)
        self.albedo = albedo
        self.metallic = metallic
        self.diffuse = albedo * (1.0 - metallic) * INV_PI
        self.f0 = dr.lerp(mi.Color3f(0.08 * dr.clip(specular, 0.0, 1.0)), albedo, metallic)
        self.f90 = 1.0
        self.k_direct = (r + 1.0) * (r + 1.0) * 0.125
        self.k_ibl = r * r * 0.5
        self.layers = layers
        if layers is not None:
            w = dr.clip(layers.weight, 0.0, 1.0)
            f0_d = dr.minimum(mi.Color3f(0.08 * dr.clip(specular, 0.0, 1.0)) * layers.tint, 1.0) * w
            self.f0 = dr.lerp(f0_d, albedo, metallic)
            self.f90 = dr.lerp(w, 1.0, metallic)
            self.sheen_color = dr.clip(layers.sheen_color, 0.0, 1.0)
            self.sheen_r = dr.clip(layers.sheen_roughness, 0.07, 1.0)
            self.sheen_scale = dr.maximum(1.0 - dr.max(self.sheen_color) * sheen_albedo(self.nv, self.sheen_r), 0.0)
            self.cc_n = layers.cc_n
            self.cc_nv = dr.clip(dr.dot(layers.cc_n, v), MIN_N_DOT_V, 1.0)
            rc = dr.clip(layers.cc_roughness, MIN_ROUGHNESS, 1.0)
            self.cc_a2 = rc * rc * rc * rc
            self.cc_k_direct = (rc + 1.0) * (rc + 1.0) * 0.125
            self.cc_k_ibl = rc * rc * 0.5
            self.cc_weight = dr.clip(layers.cc, 0.0, 1.0) * (0.04 + 0.96 * schlick5(self.cc_nv))
            self.emission_scale = self.sheen_scale * (1.0 - self.cc_weight)
        self.lut = lut  # (E table, E_avg table) for multiscatter, or None
        if lut is not None:
            e = lut.e(self.nv, r)
            self.e_o = e
            f_avg = self.f0 + (self.f90 - self.f0) / 21.0
            ab = lut.ab(self.nv, r)
            self.fss_ess = self.f0 * ab[0] + self.f90 * ab[1]
            ems = 1.0 - e
            self.fms_ems = self.fss_ess * f_avg / (1.0 - ems * f_avg) * ems
            self.kd_ms = albedo * (1.0 - metallic) * dr.maximum(1.0 - self.fss_ess - self.fms_ems, 0.0)
            self.e_avg = lut.e_avg(r)
        fs = luminance(self.f0 + (self.f90 - self.f0) * schlick5(self.nv))
        fd = luminance(albedo * (1.0 - metallic)) * (1.0 - fs)
        self.p_spec = dr.clip(fs / dr.maximum(fs + fd, 1e-6), 0.1, 0.9)
        # the coat's own lobe is sampled with this probability (none without a coat)
        self.p_coat = dr.clip(self.cc_weight * 4.0, 0.0, 0.5) if layers is not None else 0.0

    def _d(self, nh, h):
        nxh = dr.cross(self.n, h)
        om = dr.select(nh > 0.0, dr.squared_norm(nxh), 1.0)
        d = nh * nh * self.a2 + om
        return self.a2 / (PI * d * d)

    def eval(self, l, punctual: bool):
        """f_r (n.l) towards l: the raster's eval_cook_torrance (punctual) or the ambient BRDF (everything else)."""
        nl = dr.clip(dr.dot(self.n, l), 0.0, 1.0)
        h = safe_normalize(self.v + l, self.n)
        nh = dr.clip(dr.dot(self.n, h), 0.0, 1.0)
        hv = dr.clip(dr.dot(h, self.v), 0.0, 1.0)
        F = self.f0 + (self.f90 - self.f0) * schlick5(hv)
        D = self._d(nh, h)
        k = self.k_direct if punctual else self.k_ibl
        vis = 0.25 / ((self.nv * (1.0 - k) + k) * (nl * (1.0 - k) + k))
        spec = F * (D * vis)
        if punctual or self.lut is None:
            out = ((1.0 - F) * self.diffuse + spec) * nl
        else:
            e_i = self.lut.e(nl, self.r)
            ms = self.fms_ems * ((1.0 - e_i) * INV_PI / dr.maximum(1.0 - self.e_avg, 1e-4))
            out = (spec + ms + self.kd_ms * INV_PI) * nl
        out = dr.select(nl > 0.0, out, 0.0)
        if self.layers is not None:
            out = out * self.sheen_scale + self.sheen_color * self._sheen(l, h, nl)
            out = out * (1.0 - self.cc_weight) + self.cc_weight * self._coat(l, punctual)
        return out

    def _sheen(self, l, h, nl):
        """D_Charlie V_Charlie (n.l) (KHR_materials_sheen)."""
        a = self.sheen_r * self.sheen_r
        inv_a = 1.0 / a
        nh = dr.clip(dr.dot(self.n, h), 0.0, 1.0)
        d = (2.0 + inv_a) * dr.power(dr.maximum(1.0 - nh * nh, 0.0), 0.5 * inv_a) * (0.5 * INV_PI)
        vis = 1.0 / ((1.0 + _sheen_lambda(self.nv, a) + _sheen_lambda(dr.maximum(nl, 1e-6), a)) * (4.0 * self.nv))
        return dr.select(nl > 0.0, d * vis, 0.0)

    def _coat_d(self, nch, h):
        nxh = dr.cross(self.cc_n, h)
        om = dr.select(nch > 0.0, dr.squared_norm(nxh), 1.0)
        d = nch * nch * self.cc_a2 + om
        return self.cc_a2 / (PI * d * d)

    def _coat(self, l, punctual: bool):
        """The coat's D V (n_c.l), no Fresnel of its own (KHR_materials_clearcoat)."""
        ncl = dr.clip(dr.dot(self.cc_n, l), 0.0, 1.0)
        h = safe_normalize(self.v + l, self.cc_n)
        nch = dr.clip(dr.dot(self.cc_n, h), 0.0, 1.0)
        k = self.cc_k_direct if punctual else self.cc_k_ibl
        vis = 0.25 / ((self.cc_nv * (1.0 - k) + k) * (ncl * (1.0 - k) + k))
        return dr.select(ncl > 0.0, self._coat_d(nch, h) * vis * ncl, 0.0)

    def pdf(self, l):
        """Solid-angle density of :meth:`sample` (GGX half vectors mixed with the cosine lobe, and the coat's GGX)."""
        nl = dr.dot(self.n, l)
        h = safe_normalize(self.v + l, self.n)
        nh = dr.clip(dr.dot(self.n, h), 0.0, 1.0)
        hv = dr.maximum(dr.dot(h, self.v), 1e-8)
        p_ggx = self._d(nh, h) * nh / (4.0 * hv)
        p_cos = dr.maximum(nl, 0.0) * INV_PI
        base = dr.select(nl > 0.0, self.p_spec * p_ggx + (1.0 - self.p_spec) * p_cos, 0.0)
        if self.layers is None:
            return base
        hc = safe_normalize(self.v + l, self.cc_n)
        nch = dr.clip(dr.dot(self.cc_n, hc), 0.0, 1.0)
        p_coat = dr.select(dr.dot(self.cc_n, l) > 0.0, self._coat_d(nch, hc) * nch / (4.0 * dr.maximum(dr.dot(hc, self.v), 1e-8)), 0.0)
        return self.p_coat * p_coat + (1.0 - self.p_coat) * base

    @staticmethod
    def _ggx_half(n, a2, u2):
        frame = mi.Frame3f(n)
        cos_h = dr.sqrt(dr.maximum((1.0 - u2[0]) / (1.0 + (a2 - 1.0) * u2[0]), 0.0))
        sin_h = dr.safe_sqrt(1.0 - cos_h * cos_h)
        phi = 2.0 * PI * u2[1]
        return frame.to_world(mi.Vector3f(sin_h * dr.cos(phi), sin_h * dr.sin(phi), cos_h))

    def sample(self, u1, u2):
        """A direction l (world), by GGX half vectors with probability p_spec, else the cosine lobe (the coat's GGX
        first, with probability p_coat: u1 is reused, rescaled, for the base's choice)."""
        h = self._ggx_half(self.n, self.a2, u2)
        l_ggx = 2.0 * dr.dot(self.v, h) * h - self.v
        l_cos = mi.Frame3f(self.n).to_world(mi.warp.square_to_cosine_hemisphere(u2))
        if self.layers is None:
            return dr.normalize(dr.select(u1 < self.p_spec, l_ggx, l_cos))
        coat = u1 < self.p_coat
        u = dr.select(coat, 0.0, (u1 - self.p_coat) / dr.maximum(1.0 - self.p_coat, 1e-6))
        hc = self._ggx_half(self.cc_n, self.cc_a2, u2)
        l_coat = 2.0 * dr.dot(self.v, hc) * hc - self.v
        return dr.normalize(dr.select(coat, l_coat, dr.select(u < self.p_spec, l_ggx, l_cos)))


class Lut:
    """The split-sum LUT (A, B) and E = A + B, E_avg(r) = 2 int E mu dmu, by the numpy reference (k = r^2/2)."""

    _cache: dict = {}

    def __init__(self, size: int = LUT_SIZE, samples: int = 1024):
        key = (size, samples)
        if key not in Lut._cache:
            from ..reference.ibl import brdf_lut  # noqa: PLC0415  numpy reference, only for multiscatter

            ab = brdf_lut(size, samples)  # [roughness row, n.v column, (A, B)]
            nv = (np.arange(size) + 0.5) / size
            e = ab.sum(axis=2)
            e_avg = 2.0 * (e * nv[None, :]).sum(axis=1) / size
            Lut._cache[key] = (ab, e_avg)
        ab, e_avg = Lut._cache[key]
        self.size = size
        self.ab_buf = buffer(np.concatenate([ab, ab.sum(axis=2, keepdims=True), np.zeros_like(ab[..., :1])], axis=2))
        self.e_avg_buf = buffer(np.append(e_avg, e_avg[-1]))

    def _bilinear(self, nv, r):
        n = self.size
        x = dr.clip(nv * n - 0.5, 0.0, n - 1.0)
        y = dr.clip(r * n - 0.5, 0.0, n - 1.0)
        x0, y0 = dr.floor(x), dr.floor(y)
        fx, fy = x - x0, y - y0
        x1, y1 = dr.minimum(x0 + 1.0, n - 1.0), dr.minimum(y0 + 1.0, n - 1.0)

        def tap(xx, yy):
            return gather4(self.ab_buf, mi.UInt32(yy) * n + mi.UInt32(xx))

        return dr.lerp(dr.lerp(tap(x0, y0), tap(x1, y0), fx), dr.lerp(tap(x0, y1), tap(x1, y1), fx), fy)

    def ab(self, nv, r):
        t = self._bilinear(nv, r)
        return t[0], t[1]

    def e(self, nv, r):
        return self._bilinear(nv, r)[2]

    def e_avg(self, r):
        y = dr.clip(r * self.size - 0.5, 0.0, self.size - 1.0)
        y0 = dr.floor(y)
        return dr.lerp(gather1(self.e_avg_buf, mi.UInt32(y0)), gather1(self.e_avg_buf, mi.UInt32(y0 + 1.0)), y - y0)


class WgpuCarsBSDF(mi.BSDF):
    """The renderer's BRDF as a Mitsuba BSDF (constant parameters): ``{"type": "wgpu_cars", "base_color": [..],
    "roughness": r, "metallic": m, "specular": s, "punctual": false, "multiscatter": false}``.

    ``eval`` returns f_r cos, as Mitsuba's BSDFs do; ``sample`` and ``pdf`` use :meth:`Brdf.sample`.
    """

    def __init__(self, props):
        super().__init__(props)
        c = props.get("base_color", [0.8, 0.8, 0.8])
        self.base = mi.Color3f(*[float(x) for x in c])
        self.roughness = float(props.get("roughness", 0.5))
        self.metallic = float(props.get("metallic", 0.0))
        self.specular = float(props.get("specular", 0.5))
        self.punctual = bool(props.get("punctual", False))
        self.lut = Lut() if bool(props.get("multiscatter", False)) else None
        flags = mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide
        self.m_components = [flags]
        self.m_flags = flags

    def _brdf(self, si):
        return Brdf(mi.Vector3f(0, 0, 1), si.wi, self.base, mi.Float(self.roughness), mi.Float(self.metallic), mi.Float(self.specular),
                    self.lut)

    def sample(self, ctx, si, sample1, sample2, active=True):
        b = self._brdf(si)
        wo = b.sample(sample1, sample2)
        pdf = b.pdf(wo)
        bs = mi.BSDFSample3f()
        bs.wo = wo
        bs.pdf = pdf
        bs.eta = 1.0
        bs.sampled_type = mi.UInt32(+mi.BSDFFlags.GlossyReflection)
        bs.sampled_component = mi.UInt32(0)
        ok = active & (pdf > 0.0) & (mi.Frame3f.cos_theta(si.wi) > 0.0)
        value = b.eval(wo, self.punctual) / dr.select(ok, pdf, 1.0)
        return bs, dr.select(ok, value, 0.0)

    def eval(self, ctx, si, wo, active=True):
        b = self._brdf(si)
        return dr.select(active & (mi.Frame3f.cos_theta(si.wi) > 0.0), b.eval(wo, self.punctual), 0.0)

    def pdf(self, ctx, si, wo, active=True):
        return dr.select(active & (mi.Frame3f.cos_theta(si.wi) > 0.0), self._brdf(si).pdf(wo), 0.0)

    def eval_pdf(self, ctx, si, wo, active=True):
        return self.eval(ctx, si, wo, active), self.pdf(ctx, si, wo, active)

    def traverse(self, callback):
        pass

    def to_string(self):
        return f"WgpuCarsBSDF[roughness={self.roughness}, metallic={self.metallic}]"


mi.register_bsdf("wgpu_cars", lambda props: WgpuCarsBSDF(props))


# -- the environment ---------------------------------------------------------------------------------


class Environment:
    """An equirectangular environment (the raster's convention, rotation and intensity): nearest-texel radiance,
    sampled texel by texel in proportion to luminance x solid angle (as reference/groundtruth.py)."""

    def __init__(self, image: np.ndarray, cos_sin=(1.0, 0.0)):
        img = np.asarray(image, np.float64)
        self.h, self.w = img.shape[:2]
        theta = (np.arange(self.h) + 0.5) / self.h * math.pi
        weight = (img @ np.array([0.2126, 0.7152, 0.0722])) * np.sin(theta)[:, None]
        weight = weight + 1e-3 * max(float(weight.mean()), 1e-12)
        self.data = buffer(img)
        w = np.ascontiguousarray(weight.ravel(), np.float32)
        self.dist = mi.DiscreteDistribution(dr.scalar.ArrayXf(w) if SCALAR else mi.Float(w))
        self.d_uv = (math.pi / self.h) * (2.0 * math.pi / self.w)
        self.c, self.s = float(cos_sin[0]), float(cos_sin[1])

    def _rotate(self, d):
        return mi.Vector3f(self.c * d[0] + self.s * d[2], d[1], -self.s * d[0] + self.c * d[2])

    def _unrotate(self, d):
        return mi.Vector3f(self.c * d[0] - self.s * d[2], d[1], self.s * d[0] + self.c * d[2])

    def _texel(self, d):
        de = self._rotate(d)
        u = dr.atan2(de[2], de[0]) * (0.5 * INV_PI) + 0.5
        v = dr.safe_acos(de[1]) * INV_PI
        col = mi.UInt32(dr.clip(dr.floor(u * self.w), 0.0, self.w - 1.0))
        row = mi.UInt32(dr.clip(dr.floor(v * self.h), 0.0, self.h - 1.0))
        return de, row * self.w + col

    def radiance(self, d):
        _, idx = self._texel(d)
        return mi.Color3f(gather3(self.data, idx))

    def pdf(self, d):
        de, idx = self._texel(d)
        sin_t = dr.safe_sqrt(dr.maximum(1.0 - de[1] * de[1], 1e-12))
        return self.dist.eval_pmf_normalized(idx) / (self.d_uv * sin_t)

    def sample(self, u1, u2):
        idx = self.dist.sample(u1)
        row = idx // self.w
        col = idx - row * self.w
        phi = ((mi.Float(col) + u2[0]) / self.w - 0.5) * 2.0 * PI
        theta = (mi.Float(row) + u2[1]) / self.h * PI
        st = dr.sin(theta)
        de = mi.Vector3f(st * dr.cos(phi), dr.cos(theta), st * dr.sin(phi))
        pdf = self.dist.eval_pmf_normalized(idx) / (self.d_uv * dr.maximum(st, 1e-6))
        return self._unrotate(de), pdf


# -- the scene's materials, lights and the integrator -----------------------------------------------


class Materials:
    """The material table: per material a function of the hit, dispatched with dr.switch (a vectorised call)."""

    def __init__(self, materials):
        self.mats = materials
        self.textures = [{slot: Texture(td) for slot, td in m.textures.items()} for m in materials]
        self.opaque = all(m.alpha_mode == 0 for m in materials)
        self.layered = any(getattr(m, "layers", None) is not None for m in materials)  # then shade() also returns Layers
        self.ds = buffer(np.array([1.0 if m.double_sided else 0.0 for m in materials]))

    def _coverage_fn(self, k):
        m, tex = self.mats[k], self.textures[k]

        def f(uv0, uv1, vcol_a, rnd):
            a = mi.Float(m.base_color[3] * m.opacity)
            if "base_color" in tex:
                a = a * tex["base_color"].sample(uv0, uv1)[3]
            a = a * vcol_a
            if m.alpha_mode == 1:
                return a >= m.alpha_cutoff
            if m.alpha_mode == 2:
                return rnd < a
            return mi.Bool(True)

        return f

    def covered(self, mat, uv0, uv1, vcol_a, rnd):
        """Whether the surface is there at this hit (alpha mask, or stochastic coverage for blend and dither)."""
        if self.opaque:
            return mi.Bool(True)
        fns = [self._coverage_fn(k) for k in range(len(self.mats))]
        if SCALAR:
            return fns[int(mat)](uv0, uv1, vcol_a, rnd)
        return dr.switch(mat, fns, uv0, uv1, vcol_a, rnd)

    def _shade_fn(self, k):
        m, tex = self.mats[k], self.textures[k]

        def f(uv0, uv1, vcol, ng, t_in, hand_face):
            base = mi.Vector4f(*m.base_color)
            if "base_color" in tex:
                base = base * tex["base_color"].sample(uv0, uv1)
            base = base * vcol
            t = safe_normalize(t_in - dr.dot(t_in, ng) * ng, mi.Vector3f(1.0, 0.0, 0.0))
            n = ng
            if "normal" in tex:
                raw = tex["normal"].sample(uv0, uv1)
                b = dr.cross(ng, t) * hand_face
                tx = (raw[0] * 2.0 - 1.0) * m.normal_scale
                ty = (raw[1] * 2.0 - 1.0) * m.normal_scale
                tz = raw[2] * 2.0 - 1.0
                n = safe_normalize(t * tx + b * ty + ng * tz, ng)
            arm = [mi.Float(1.0), mi.Float(1.0), mi.Float(1.0)]
            if m.packed_arm:
                s = tex["ao"].sample(uv0, uv1)
                arm = [s[0], s[1], s[2]]
            else:
                for i, slot in enumerate(("ao", "roughness", "metallic")):
                    if slot in tex:
                        arm[i] = tex[slot].sample(uv0, uv1)[0]
            spec = mi.Float(m.specular)
            if "specular" in tex:
                spec = spec * tex["specular"].sample(uv0, uv1)[0]
            em = mi.Color3f(*m.emissive)
            if "emissive" in tex:
                e = tex["emissive"].sample(uv0, uv1)
                em = em * mi.Color3f(e[0], e[1], e[2])
            em = dr.clip(dr.select(dr.isfinite(em), em, 0.0), 0.0, HALF_MAX)
            s_occ = m.occlusion_strength
            ao = dr.clip((arm[0] * s_occ + (1.0 - s_occ)) * m.ao, 0.0, 1.0)
            rough = dr.clip(arm[1] * m.roughness, 0.0, 1.0)
            metal = dr.clip(arm[2] * m.metallic, 0.0, 1.0)
            albedo = dr.clip(mi.Color3f(base[0], base[1], base[2]), 0.0, 1.0)
            unlit = mi.Float(1.0 if m.unlit else 0.0)
            out = (albedo, n, ao, rough, metal, dr.clip(spec, 0.0, 1.0), em, unlit)
            if self.layered:
                out += self._layers(m, tex, uv0, uv1, ng, t, dr.cross(ng, t) * hand_face)
            return out

        return f

    @staticmethod
    def _layers(m, tex, uv0, uv1, ng, t, b):
        """The layers' inputs at a hit, as common/material.wgsl sample_layers (neutral for a material without)."""
        L = m.layers or {"clearcoat": 0.0, "clearcoat_roughness": 0.0, "clearcoat_normal_scale": 1.0, "sheen_color": (0.0, 0.0, 0.0),
                         "sheen_roughness": 0.0, "specular_color": (1.0, 1.0, 1.0), "specular_weight": 1.0}
        cc, ccr = mi.Float(L["clearcoat"]), mi.Float(L["clearcoat_roughness"])
        if "clearcoat" in tex:
            cc = cc * tex["clearcoat"].sample(uv0, uv1)[0]
        if "clearcoat_roughness" in tex:
            ccr = ccr * tex["clearcoat_roughness"].sample(uv0, uv1)[0]
        ccn = ng
        if "clearcoat_normal" in tex:
            raw = tex["clearcoat_normal"].sample(uv0, uv1)
            s = L["clearcoat_normal_scale"]
            ccn = safe_normalize(t * ((raw[0] * 2.0 - 1.0) * s) + b * ((raw[1] * 2.0 - 1.0) * s) + ng * (raw[2] * 2.0 - 1.0), ng)
        shc, shr = mi.Color3f(*L["sheen_color"]), mi.Float(L["sheen_roughness"])
        if "sheen_color" in tex:
            c = tex["sheen_color"].sample(uv0, uv1)
            shc = shc * mi.Color3f(c[0], c[1], c[2])
        if "sheen_roughness" in tex:
            shr = shr * tex["sheen_roughness"].sample(uv0, uv1)[0]
        tint, w = mi.Color3f(*L["specular_color"]), mi.Float(L["specular_weight"])
        if "specular_color" in tex:
            c = tex["specular_color"].sample(uv0, uv1)
            tint = tint * mi.Color3f(c[0], c[1], c[2])
        if "specular_weight" in tex:
            w = w * tex["specular_weight"].sample(uv0, uv1)[0]
        return (dr.clip(cc, 0.0, 1.0), dr.clip(ccr, 0.0, 1.0), ccn, dr.clip(shc, 0.0, 1.0), dr.clip(shr, 0.0, 1.0), tint,
                dr.clip(w, 0.0, 1.0))

    def shade(self, mat, uv0, uv1, vcol, ng, t_in, hand_face):
        fns = [self._shade_fn(k) for k in range(len(self.mats))]
        if SCALAR:
            return fns[int(mat)](uv0, uv1, vcol, ng, t_in, hand_face)
        return dr.switch(mat, fns, uv0, uv1, vcol, ng, t_in, hand_face)


class Lights:
    """The punctual lights; up to :data:`LOOP_LIGHTS` are each evaluated at every vertex, more are sampled one at a
    time (uniformly, weighted by their count), from arrays."""

    LOOP_LIGHTS = 4

    def __init__(self, lights):
        self.lights = lights
        self.n = len(lights)
        # directional lights and up to LOOP_LIGHTS local ones are looped over; more local lights are sampled one
        # per vertex in proportion to their peak radiance
        self.directional = [i for i, l in enumerate(lights) if l.kind == "directional"]
        local = [i for i, l in enumerate(lights) if l.kind != "directional"]
        self.looped = self.directional + (local if len(local) <= self.LOOP_LIGHTS else [])
        self.sampled = local if len(local) > self.LOOP_LIGHTS else []
        if self.sampled:
            w = np.array([max(max(lights[i].radiance), 1e-12) for i in self.sampled], np.float32)
            self.dist = mi.DiscreteDistribution(dr.scalar.ArrayXf(w) if SCALAR else mi.Float(w))
            self.sampled_index = buffer(np.array(self.sampled, np.float32))
        kinds = {"directional": 0.0, "point": 1.0, "spot": 2.0}
        rows = [[kinds[l.kind], *l.radiance, *l.position, *l.direction, l.inv_range, l.cos_outer, l.inv_cone, 0.0] for l in lights]
        self.table = buffer(np.asarray(rows if rows else [[0.0] * 14], np.float32))  # 14 floats a light

    def _field(self, idx, off: int, width: int = 1):
        if SCALAR:
            i = int(idx) * 14 + off
            vals = [float(self.table[i + j]) for j in range(width)]
            return vals[0] if width == 1 else mi.Vector3f(*vals)
        base = mi.UInt32(idx) * 14 + off
        if width == 1:
            return dr.gather(mi.Float, self.table, base)
        return mi.Vector3f(dr.gather(mi.Float, self.table, base), dr.gather(mi.Float, self.table, base + 1),
                           dr.gather(mi.Float, self.table, base + 2))

    def incident(self, idx, p):
        """(direction to the light, radiance arriving at p, distance) of light ``idx`` (an int or an index array),
        as common/shading.wgsl's directional_light / local_light compute them."""
        kind = self._field(idx, 0)
        rad = mi.Color3f(self._field(idx, 1, 3))
        pos = mi.Point3f(self._field(idx, 4, 3))
        direction = self._field(idx, 7, 3)
        inv_range, cos_outer, inv_cone = self._field(idx, 10), self._field(idx, 11), self._field(idx, 12)
        to = pos - p
        d2 = dr.squared_norm(to)
        x = d2 * inv_range * inv_range
        w = dr.clip(1.0 - x * x, 0.0, 1.0)
        atten = (w * w) / dr.maximum(d2, MIN_LIGHT_DIST2)
        l = to * dr.rsqrt(dr.maximum(d2, 1e-30))
        t = dr.clip((dr.dot(-l, direction) - cos_outer) * inv_cone, 0.0, 1.0)
        atten = dr.select(kind > 1.5, atten * t * t, atten)
        directional = kind < 0.5
        return (dr.select(directional, -direction, l), rad * dr.select(directional, 1.0, atten),
                dr.select(directional, dr.inf, dr.sqrt(d2)))


class Integrator(mi.SamplingIntegrator):
    """Configured by :meth:`setup` (the exported scene's tables), not by Mitsuba properties."""

    def __init__(self, props):
        super().__init__(props)
        self.max_depth = int(props.get("max_depth", 4))
        self.layers = 4  # surfaces a ray may pass through (culled back faces, cut-outs, stochastic coverage)

    def setup(self, ts, materials: Materials, env: Environment, lights: Lights):
        self.ts = ts
        self.materials = materials
        self.env = env
        self.lights = lights
        self.lut = Lut() if ts.multiscatter else None
        self.sun = ts.sun
        self.cull = ts.cull
        self.background = mi.Color3f(*ts.background)
        self.has_env = ts.env_image is not None
        self.env_visible = bool(getattr(ts, "env_visible", True))

    def aov_names(self):
        return list(AOVS)

    # -- geometry at a hit -------------------------------------------------------------------------------
    def _attrs(self, si, active):
        sh = si.shape
        if SCALAR and not active:
            z = mi.Vector3f(0.0)
            return 0, mi.Point2f(0.0), mi.Vector4f(1.0), z, 1.0
        ex = sh.eval_attribute_3("vertex_extra", si, active)  # uv1.x, uv1.y, handedness
        col = sh.eval_attribute_3("vertex_color", si, active)
        ca = sh.eval_attribute_1("vertex_alpha", si, active)
        tan = sh.eval_attribute_3("vertex_tangent", si, active)
        mat = mi.UInt32(sh.eval_attribute_1("face_material", si, active) + 0.5)
        return mat, mi.Point2f(ex[0], ex[1]), mi.Vector4f(col[0], col[1], col[2], ca), mi.Vector3f(tan[0], tan[1], tan[2]), ex[2]

    def _visible(self, si, ray_d, rnd, active, camera: bool):
        """Whether a hit is a surface the ray stops at: face culling (camera rays only) and coverage."""
        mat, uv1, vcol, _, _ = self._attrs(si, active)
        ok = mi.Bool(True)
        if camera and self.cull != 2:
            front = dr.dot(si.n, ray_d) < 0.0
            ds = gather1(self.materials.ds, mat) > 0.5
            ok = ds | (front if self.cull == 0 else NOT(front))
        if not self.materials.opaque:
            ok = ok & self.materials.covered(mat, si.uv, uv1, vcol[3], rnd)
        return ok

    def trace(self, scene, sampler, ray, active, camera: bool):
        """The first surface along ray that is there (passing through culled faces and uncovered texels)."""
        si = scene.ray_intersect(ray, active)
        if self.materials.opaque and (not camera or self.cull == 2):
            return si
        for _ in range(self.layers):
            hit = active & si.is_valid()
            if SCALAR and not hit:
                return si
            skip = hit & NOT(self._visible(si, ray.d, sampler.next_1d(hit), hit, camera))
            if SCALAR and not skip:
                return si
            nxt = scene.ray_intersect(si.spawn_ray(ray.d), skip)
            si = dr.select(skip, nxt, si) if not SCALAR else nxt
        return si

    def occluded(self, scene, sampler, si, d, dist, active):
        """True where something that is there blocks the segment from si along d over dist (inf: a direction)."""
        ray = si.spawn_ray(d)
        if SCALAR:
            if math.isfinite(dist):
                ray.maxt = dist * (1.0 - 1e-4)
        else:
            ray.maxt = dr.select(dr.isfinite(dist), dist * (1.0 - 1e-4), ray.maxt)
        if self.materials.opaque:
            return scene.ray_test(ray, active)
        blocked = mi.Bool(False)
        remaining = mi.Bool(active)
        for _ in range(self.layers):
            s2 = scene.ray_intersect(ray, remaining)
            hit = remaining & s2.is_valid()
            if SCALAR and not hit:
                return blocked
            there = hit & self._visible(s2, ray.d, sampler.next_1d(hit), hit, False)
            blocked = blocked | there
            remaining = hit & NOT(there)
            if SCALAR and not remaining:
                return blocked
            nray = s2.spawn_ray(ray.d)
            nray.maxt = dr.select(dr.isfinite(ray.maxt), ray.maxt - s2.t, nray.maxt)
            ray = nray
        return blocked

    # -- one camera sample -----------------------------------------------------------------------------------
    def sample(self, scene, sampler, ray, medium=None, active=True):
        ray = mi.Ray3f(ray)
        si = self.trace(scene, sampler, ray, active, camera=True)
        hit0 = active & si.is_valid()
        sky = self.env.radiance(ray.d) if self.has_env and self.env_visible else self.background
        miss = active & NOT(hit0)
        zero = mi.Color3f(0.0)
        full = dr.select(miss, sky, zero)
        direct = mi.Color3f(full)
        ambient = mi.Color3f(full)
        state = (sampler, ray, si, mi.Color3f(1.0), mi.Bool(hit0), mi.UInt32(0), full, direct, ambient,
                 mi.Float(0.0), mi.Float(0.0), mi.Float(0.0), mi.Vector3f(0.0), mi.Float(0.0))
        out = dr.while_loop(state, lambda *st: st[4] & (st[5] < self.max_depth), lambda *st: self._bounce(scene, *st),
                            labels=("sampler", "ray", "si", "beta", "alive", "depth", "full", "direct", "ambient", "ao", "sun",
                                    "sun_lit", "n0", "nv0"))
        _, _, _, _, _, _, full, direct, ambient, ao_vis, sun_vis, sun_lit, n0, nv0 = out
        aovs = [direct[0], direct[1], direct[2], ambient[0], ambient[1], ambient[2], ao_vis, sun_vis, sun_lit,
                n0[0], n0[1], n0[2], nv0, dr.select(hit0, 1.0, 0.0)]
        ok = dr.isfinite(full[0]) & dr.isfinite(full[1]) & dr.isfinite(full[2])
        return dr.select(ok, full, 0.0), mi.Bool(True), aovs

    def _bounce(self, scene, sampler, ray, si, beta, alive, depth, full, direct, ambient, ao_vis, sun_vis, sun_lit, n0, nv0):
        """One path vertex: emission, every punctual light, the environment (MIS), then the BRDF's next direction."""
        first = alive & (depth == 0)
        mat, uv1, vcol, tan, hand = self._attrs(si, alive)
        v = -ray.d
        front = dr.dot(si.n, ray.d) < 0.0
        face = dr.select(front, 1.0, -1.0)
        ng = safe_normalize(si.sh_frame.n, mi.Vector3f(0.0, 1.0, 0.0)) * face
        shaded = self.materials.shade(mat, si.uv, uv1, vcol, ng, tan, hand * face)
        albedo, n, ao, rough, metal, spec, em, unlit = shaded[:8]
        layers = Layers(*shaded[8:]) if self.materials.layered else None
        is_unlit = alive & (unlit > 0.5)
        lit = alive & NOT(is_unlit)
        b = Brdf(n, v, albedo, rough, metal, spec, self.lut, layers)
        if layers is not None:
            em = em * b.emission_scale  # under the sheen and the coat (common/layers.wgsl layer_emission_scale)
        # emission (and unlit surfaces' radiance): the raster adds it after lighting, no light, no shadow
        e = dr.select(is_unlit, albedo, em)
        full = dr.select(alive, full + beta * e, full)
        direct = dr.select(first, direct + e, direct)
        ambient = dr.select(first, ambient + e, ambient)
        n0 = dr.select(first, n, n0)
        nv0 = dr.select(first, dr.dot(n, v), nv0)
        p = si.p
        # punctual lights, shadowed by exact visibility (no AO: the raster applies it to the ambient term only)
        if self.lights.n:
            picks = self.lights.looped + ([None] if self.lights.sampled else [])
            for pick in picks:
                if pick is None:
                    k = self.lights.dist.sample(sampler.next_1d(lit))
                    scale = 1.0 / dr.maximum(self.lights.dist.eval_pmf_normalized(k), 1e-12)
                    idx = mi.UInt32(gather1(self.lights.sampled_index, k) + 0.5)
                else:
                    idx, scale = pick, 1.0
                l, li, dist = self.lights.incident(idx, p)
                go = lit & (dr.max(li) > 0.0) & (dr.dot(n, l) > 0.0)
                vis = NOT(self.occluded(scene, sampler, si, l, dist, go))
                c = dr.select(go & vis, beta * b.eval(l, punctual=True) * li * scale, 0.0)
                full = full + c
                direct = dr.select(first, direct + c, direct)
        if self.sun >= 0:
            # the sun's visibility alone at the first vertex (the raster's shadow_factor view)
            l, _, _ = self.lights.incident(self.sun, p)
            up = first & (dr.dot(n, l) > 0.0)
            vis = NOT(self.occluded(scene, sampler, si, l, mi.Float(dr.inf), up))
            sun_lit = dr.select(first, dr.select(up, 1.0, 0.0), sun_lit)
            sun_vis = dr.select(first, dr.select(up & vis, 1.0, 0.0), sun_vis)
        # the environment (or the constant ambient), by its own sampling, with MIS against the BRDF's
        l_e, pdf_e = self.env.sample(sampler.next_1d(lit), sampler.next_2d(lit))
        f_e = b.eval(l_e, punctual=False)
        go = lit & (pdf_e > 0.0) & (dr.max(f_e) > 0.0)
        vis = NOT(self.occluded(scene, sampler, si, l_e, mi.Float(dr.inf), go))
        pdf_b = b.pdf(l_e)
        w = pdf_e * pdf_e / dr.maximum(pdf_e * pdf_e + pdf_b * pdf_b, 1e-30)
        c = dr.select(go & vis, beta * ao * f_e * self.env.radiance(l_e) * (w / dr.maximum(pdf_e, 1e-30)), 0.0)
        full = full + c
        direct = dr.select(first, direct + c, direct)
        ambient = dr.select(first, ambient + c, ambient)
        # ray-traced ambient visibility within ssao.radius, cosine-weighted about the shading normal
        l_ao = mi.Frame3f(n).to_world(mi.warp.square_to_cosine_hemisphere(sampler.next_2d(first)))
        occ = self.occluded(scene, sampler, si, l_ao, mi.Float(self.ts.ao_radius), first)
        ao_vis = dr.select(first, dr.select(occ, 0.0, 1.0), ao_vis)
        # the BRDF's own direction: the environment where it escapes (MIS), the next surface otherwise
        l_b = b.sample(sampler.next_1d(lit), sampler.next_2d(lit))
        pdf_b = b.pdf(l_b)
        f_b = b.eval(l_b, punctual=False)
        go = lit & (pdf_b > 0.0)
        beta_next = dr.select(go, beta * ao * f_b / dr.maximum(pdf_b, 1e-30), 0.0)
        nray = si.spawn_ray(l_b)
        s2 = self.trace(scene, sampler, nray, go, camera=False)
        esc = go & NOT(s2.is_valid())
        pdf_e2 = self.env.pdf(l_b)
        w = pdf_b * pdf_b / dr.maximum(pdf_b * pdf_b + pdf_e2 * pdf_e2, 1e-30)
        c = dr.select(esc, beta_next * self.env.radiance(l_b) * w, 0.0)
        full = full + c
        direct = dr.select(first, direct + c, direct)
        ambient = dr.select(first, ambient + c, ambient)
        alive = go & s2.is_valid() & (dr.max(beta_next) > 0.0)
        return (sampler, nray, s2, beta_next, alive, depth + 1, full, direct, ambient, ao_vis, sun_vis, sun_lit, n0, nv0)


mi.register_integrator("wgpu_cars_truth", lambda props: Integrator(props))
