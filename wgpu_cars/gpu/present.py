"""Putting a rendered frame on a window: swapchain format choice, the present blit and the HUD overlay.

The renderer's LDR output is rgba8unorm and already display-encoded, so the
swapchain should be a non-sRGB format (the blit is then an exact copy); where a
surface offers only sRGB or float formats, the blit decodes first so the
hardware's encoding restores the renderer's values (see passes/present.wgsl).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import wgpu

from . import bindings as B
from . import textures as T
from .pipelines import RenderProgram
from .uniforms import Struct

PRESENT = Struct("PresentParams", [("target_size", "vec2f"), ("hud_pos", "vec2f"), ("hud_size", "vec2f")])  # pixels
GROUP = B.BindGroupSpec("present", [B.texture("t_frame"), B.texture("t_hud"), B.uniform("u_present", PRESENT, B.FS)])

# Formats the blit writes as they are (display-encoded values stored as they are shown).
_STRAIGHT = ("bgra8unorm", "rgba8unorm", "rgb10a2unorm")
# Formats whose bytes read back as the displayed 8-bit values (an -srgb texel stores the encoded value).
_READABLE = ("bgra8unorm", "rgba8unorm", "bgra8unorm-srgb", "rgba8unorm-srgb")


@dataclass(frozen=True)
class SurfaceChoice:
    format: str
    decode: bool  # the blit decodes sRGB before writing (an -srgb or float swapchain)
    readable: bool  # COPY_SRC allowed: screenshots read what the window shows

    @property
    def usage(self) -> int:
        return wgpu.TextureUsage.RENDER_ATTACHMENT | (wgpu.TextureUsage.COPY_SRC if self.readable else 0)


def surface_capabilities(context, adapter) -> dict:
    """The surface's formats and usages.

    rendercanvas 2.x exposes only ``get_preferred_format``; wgpu-py's own
    context (inside rendercanvas's) has the full query as ``_get_capabilities``.
    Without it, assume the preferred format and render-attachment use only.
    """
    inner = getattr(context, "_wgpu_context", context)
    query = getattr(inner, "_get_capabilities", None)
    if query is not None:
        try:
            caps = dict(query(adapter))
            if caps.get("formats"):
                return caps
        except Exception:  # a backend without the query: fall through to the portable answer
            pass
    return {"formats": [context.get_preferred_format(adapter)], "usages": int(wgpu.TextureUsage.RENDER_ATTACHMENT)}


def choose_surface(caps: dict) -> SurfaceChoice:
    """Prefer a straight (non-sRGB) 8-bit format; else the first offered, decoded in the blit."""
    formats = list(caps.get("formats") or ())
    if not formats:
        raise RuntimeError("the window surface offers no texture formats")
    copy_src = bool(int(caps.get("usages", 0)) & wgpu.TextureUsage.COPY_SRC)
    for f in _STRAIGHT:
        if f in formats:
            return SurfaceChoice(f, False, copy_src and f in _READABLE)
    return SurfaceChoice(formats[0], True, copy_src and formats[0] in _READABLE)


class Presenter:
    """Blit a frame texture to a swapchain texture with the HUD image composited at its rectangle."""

    def __init__(self, device, choice: SurfaceChoice):
        self.device = device
        self.choice = choice
        self.program = self.program_for(choice)
        self.pipeline = self.program.pipeline(device)
        self.uniform = device.create_buffer(label="present params", size=PRESENT.size,
                                            usage=wgpu.BufferUsage.UNIFORM | wgpu.BufferUsage.COPY_DST)
        self.hud_tex = None
        self.hud_size = (0, 0)  # the part of hud_tex the current image covers
        self.hud_pos = (8, 8)
        self._bind = None  # (frame texture, hud texture, bind group): one entry, rebuilt when either changes
        self._ensure_hud_capacity(1, 1)

    @staticmethod
    def program_for(choice: SurfaceChoice) -> RenderProgram:
        return RenderProgram.create("passes/present.wgsl", [GROUP], flags={"DECODE_SRGB": choice.decode},
                                    targets=[choice.format], vs_entry="vs_fullscreen")

    @classmethod
    def variants(cls) -> list:
        """Every program the blit can build (a straight and a decoding swapchain), for shader validation."""
        return [cls.program_for(SurfaceChoice("bgra8unorm", False, True)), cls.program_for(SurfaceChoice("bgra8unorm-srgb", True, True))]

    def _ensure_hud_capacity(self, w: int, h: int) -> None:
        # grow-only, in 64-pixel steps, so a HUD whose text changes every update does not churn textures
        if self.hud_tex is not None and self.hud_tex.width >= w and self.hud_tex.height >= h:
            return
        cw = max(64, -(-w // 64) * 64, self.hud_tex.width if self.hud_tex else 0)
        ch = max(64, -(-h // 64) * 64, self.hud_tex.height if self.hud_tex else 0)
        if self.hud_tex is not None:
            self.hud_tex.destroy()
        self.hud_tex = T.create(self.device, (cw, ch), "rgba8unorm", wgpu.TextureUsage.TEXTURE_BINDING | wgpu.TextureUsage.COPY_DST,
                                label="hud")

    def set_hud(self, image: np.ndarray | None) -> None:
        """A premultiplied RGBA uint8 (H, W, 4) image, or None to hide the HUD."""
        if image is None or image.size == 0:
            self.hud_size = (0, 0)
            return
        h, w = image.shape[:2]
        self._ensure_hud_capacity(w, h)
        data = np.ascontiguousarray(image, dtype=np.uint8)
        self.device.queue.write_texture({"texture": self.hud_tex, "mip_level": 0, "origin": (0, 0, 0)}, data,
                                        {"offset": 0, "bytes_per_row": w * 4, "rows_per_image": h}, (w, h, 1))
        self.hud_size = (w, h)

    def draw(self, frame_tex, target_tex) -> None:
        tw, th = target_tex.width, target_tex.height
        self.device.queue.write_buffer(self.uniform, 0, PRESENT.pack(target_size=(tw, th), hud_pos=self.hud_pos, hud_size=self.hud_size))
        if self._bind is None or self._bind[0] is not frame_tex or self._bind[1] is not self.hud_tex:
            bg = GROUP.create(self.device,
                              {"t_frame": frame_tex.create_view(), "t_hud": self.hud_tex.create_view(), "u_present": self.uniform})
            self._bind = (frame_tex, self.hud_tex, bg)
        enc = self.device.create_command_encoder(label="present")
        rp = enc.begin_render_pass(color_attachments=[{"view": target_tex.create_view(), "load_op": "clear", "store_op": "store",
                                                       "clear_value": (0, 0, 0, 1)}])
        rp.set_pipeline(self.pipeline)
        rp.set_bind_group(0, self._bind[2])
        rp.draw(3)
        rp.end()
        self.device.queue.submit([enc.finish()])

    def read(self, target_tex) -> np.ndarray:
        """What the swapchain texture holds, as RGBA uint8 (the surface must be readable)."""
        img = T.read(self.device, target_tex)
        if target_tex.format.startswith("bgra"):
            img = img[:, :, [2, 1, 0, 3]]
        return np.ascontiguousarray(img)
