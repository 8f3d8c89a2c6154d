"""Draw a :class:`Scene` from a camera pose into an image that matches ``cv2.projectPoints``.

One :class:`Renderer` per (GL context, camera): it owns the framebuffers, the shader
programs and the textures of the scenes it has drawn. Frames come back as uint8
``(height, width, 3)`` RGB (or RGBA for overlays), row 0 at the top.

Drawing and read-back are separate public calls, so a caller can time (or overlap) the GL
work and the copy to host memory: :meth:`Renderer.draw` then :meth:`Renderer.read`;
:meth:`Renderer.render_rgba` / :meth:`Renderer.render` are the two in one.
"""
from __future__ import annotations

import moderngl
import numpy as np
from numpy.typing import ArrayLike

from arreg.app.render.distortion import DistortionWarp
from arreg.app.render.projection import gl_projection_from_K, to_gl
from arreg.app.render.scene import Lines, Scene, TexturedQuad
from arreg.tracking.camera.model import CameraModel
from arreg.tracking.resources import SHADERS_DIR

# Lines lie on the surfaces they annotate; pull them toward the camera in depth so they win.
_LINE_DEPTH_OFFSET = (-1.0, -4.0)


def load_program(ctx: moderngl.Context, name: str) -> moderngl.Program:
    """Compile ``shaders/<name>.vert`` + ``shaders/<name>.frag``."""
    return ctx.program(vertex_shader=(SHADERS_DIR / f"{name}.vert").read_text(),
                       fragment_shader=(SHADERS_DIR / f"{name}.frag").read_text())


def _quad_vertices(quad: TexturedQuad) -> np.ndarray:
    """Two triangles, (x, y, z, u, t) in the quad's own frame; t = 0 at the texture's top row."""
    w, h = quad.size_m
    tl, tr, br, bl = (-w / 2, h / 2, 0, 0, 0), (w / 2, h / 2, 0, 1, 0), (w / 2, -h / 2, 0, 1, 1), (-w / 2, -h / 2, 0, 0, 1)
    return np.array([tl, tr, br, tl, br, bl], dtype="f4")


class Renderer:
    """Offscreen renderer for one camera model.

    Parameters
    ----------
    ctx : from :func:`arreg.app.render.context.create_context`.
    camera : intrinsics and image size of the output frames.
    samples : MSAA samples (llvmpipe allows at most 4).
    supersample : scale of the intermediate pinhole render when the camera has distortion.
    near, far : depth range, metres.
    """

    def __init__(self, ctx: moderngl.Context, camera: CameraModel, samples: int = 4,
                 supersample: float = 1.0, near: float = 0.02, far: float = 50.0):
        self.ctx, self.camera = ctx, camera
        self.samples = min(samples, ctx.max_samples)
        self.warp = DistortionWarp.for_camera(camera, supersample) if camera.has_distortion else None
        k, size = (self.warp.K_render, self.warp.render_size) if self.warp else (camera.K, camera.size)
        self.render_size = size
        self.projection = gl_projection_from_K(k, size[0], size[1], near, far)
        self._textured = load_program(ctx, "textured")
        self._flat = load_program(ctx, "flat")
        self._msaa = ctx.framebuffer(color_attachments=[ctx.renderbuffer(size, 4, samples=self.samples)],
                                     depth_attachment=ctx.depth_renderbuffer(size, samples=self.samples))
        # Without MSAA the draw target is read directly: resolving it would be a plain copy.
        self._resolved = (self._msaa if self.samples == 0 else
                          ctx.framebuffer(color_attachments=[ctx.renderbuffer(size, 4)]))
        self._quads: dict[str, tuple[moderngl.VertexArray, moderngl.Texture]] = {}
        self._keep: dict[str, np.ndarray] = {}
        self._lines: dict[str, tuple[Lines, moderngl.VertexArray, moderngl.Buffer]] = {}

    # --- resources --------------------------------------------------------------------

    def _quad_resources(self, quad: TexturedQuad) -> tuple[moderngl.VertexArray, moderngl.Texture]:
        cached = self._quads.get(quad.name)
        if cached is not None and self._keep[quad.name] is quad.texture:
            return cached
        if cached is not None:
            cached[0].release(), cached[1].release()
        img = np.ascontiguousarray(quad.texture, dtype=np.uint8)
        tex = self.ctx.texture((img.shape[1], img.shape[0]), img.shape[2], img.tobytes())
        tex.build_mipmaps()
        tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        tex.anisotropy = quad.anisotropy
        tex.repeat_x = tex.repeat_y = False
        vbo = self.ctx.buffer(_quad_vertices(quad).tobytes())
        vao = self.ctx.vertex_array(self._textured, [(vbo, "3f 2f", "in_pos", "in_uv")])
        self._quads[quad.name] = (vao, tex)
        self._keep[quad.name] = quad.texture
        return vao, tex

    def _line_resources(self, lines: Lines) -> moderngl.VertexArray:
        """The ribbons' vertex array, uploaded once per :class:`Lines` object (an overlay scene
        is static in the world frame: only the camera moves between frames)."""
        cached = self._lines.get(lines.name)
        if cached is not None and cached[0] is lines:
            return cached[1]
        if cached is not None:
            cached[1].release(), cached[2].release()
        vbo = self.ctx.buffer(lines.triangles().astype("f4").tobytes())
        vao = self.ctx.vertex_array(self._flat, [(vbo, "3f", "in_pos")])
        self._lines[lines.name] = (lines, vao, vbo)
        return vao

    def release(self) -> None:
        """Free GL objects (the context itself belongs to the caller)."""
        for vao, tex in self._quads.values():
            vao.release(), tex.release()
        self._quads.clear()
        for _, vao, vbo in self._lines.values():
            vao.release(), vbo.release()
        self._lines.clear()
        for obj in {self._msaa, self._resolved, self._textured, self._flat}:
            obj.release()

    # --- drawing ----------------------------------------------------------------------

    def draw(self, scene: Scene, world2cam: ArrayLike) -> None:
        """Draw ``scene`` seen by a camera at ``world2cam`` (4, 4) into the renderer's
        framebuffer (resolved, ready for :meth:`read`); returns without reading anything back."""
        world2cam = np.asarray(world2cam, dtype=float)
        view_proj = self.projection @ world2cam
        previous = self.ctx.fbo
        self._msaa.use()
        self._msaa.clear(*scene.background_rgba, depth=1.0)
        self.ctx.enable(moderngl.DEPTH_TEST | moderngl.BLEND)
        self.ctx.disable(moderngl.CULL_FACE)  # y is not flipped, so winding is mirrored: draw both faces
        self.ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA, moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA
        for quad in scene.quads:
            vao, tex = self._quad_resources(quad)
            tex.use(0)
            self._textured["tex"].value = 0
            self._textured["tint"].value = tuple(quad.tint)
            self._textured["mvp"].write(to_gl(view_proj @ quad.quad2world))
            vao.render(moderngl.TRIANGLES)
        if scene.lines:
            self.ctx.polygon_offset = _LINE_DEPTH_OFFSET
            self._flat["mvp"].write(to_gl(view_proj))
            for lines in scene.lines:
                self._flat["color"].value = tuple(lines.rgba)
                self._line_resources(lines).render(moderngl.TRIANGLES)
            self.ctx.polygon_offset = (0.0, 0.0)
        if self._resolved is not self._msaa:
            self.ctx.copy_framebuffer(self._resolved, self._msaa)
        # Leave the caller's binding in place: a released framebuffer left bound breaks the next one.
        (previous or self.ctx.screen or self.ctx.detect_framebuffer(0)).use()

    def render_rgba(self, scene: Scene, world2cam: ArrayLike) -> np.ndarray:
        """RGBA uint8 (height, width, 4) of ``scene`` seen by a camera at ``world2cam`` (4, 4).

        Alpha is coverage: 0 where nothing was drawn over a transparent background.
        """
        self.draw(scene, world2cam)
        return self.read()

    def read(self, into: np.ndarray | None = None) -> np.ndarray:
        """RGBA uint8 (height, width, 4) of the last :meth:`draw`, at the camera's size.

        ``into``: a C-contiguous uint8 array of that shape to fill (no allocation when the
        camera has no distortion; with distortion the warp writes into it); returned.
        """
        w, h = self.render_size
        if self.warp is None:
            out = np.empty((h, w, 4), np.uint8) if into is None else _checked(into, (h, w, 4))
            self._resolved.read_into(out, components=4)
            return out
        img = np.empty((h, w, 4), np.uint8)
        self._resolved.read_into(img, components=4)
        cw, ch = self.camera.size
        return self.warp.apply(img, None if into is None else _checked(into, (ch, cw, 4)))

    def render(self, scene: Scene, world2cam: ArrayLike) -> np.ndarray:
        """RGB uint8 (height, width, 3) frame."""
        return self.render_rgba(scene, world2cam)[..., :3].copy()


def _checked(buffer: np.ndarray, shape: tuple[int, int, int]) -> np.ndarray:
    if buffer.shape != shape or buffer.dtype != np.uint8 or not buffer.flags.c_contiguous:
        raise ValueError(f"read(into=...) needs a C-contiguous uint8 array of shape {shape}, "
                         f"got {buffer.dtype} {buffer.shape}")
    return buffer


def composite(frame_rgb: np.ndarray, overlay_rgba: np.ndarray) -> np.ndarray:
    """Alpha-blend an overlay (from :meth:`Renderer.render_rgba` over a transparent background)
    onto a video frame; both uint8, same size."""
    a = overlay_rgba[..., 3:4].astype(np.float32) / 255.0
    out = frame_rgb.astype(np.float32) * (1 - a) + overlay_rgba[..., :3].astype(np.float32) * a
    return np.clip(out + 0.5, 0, 255).astype(np.uint8)
