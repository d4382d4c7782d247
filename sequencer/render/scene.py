"""The pyrender scene: the skinned dancer, the stage and lights, one reused renderer.

The only module (with ``loop`` and ``sheet``, which use it) that imports pyrender/OpenGL.
``open_gl()`` sets PYOPENGL_PLATFORM=egl (and EGL_PLATFORM=surfaceless when there is no
GPU device) unless the user set them, then imports pyrender; a missing EGL stack is a
RenderError naming the packages to install.

Per frame ``set_pose`` skins the dancer on the CPU (one vertex-buffer update a frame)
and moves the camera. What makes 1280x720 with shadows
reach ~10 fps on two llvmpipe cores (pyrender 0.1.45 as shipped: ~1 fps):

1. A lean fragment shader (shaders/lean_mesh.frag) in place of pyrender's PBR one, with
   the light loops bounded by compile-time counts, so llvmpipe unrolls them.
2. Only the key light is directional (one shadow map); fill and rim are point lights.
3. The shadow map (1024²) is fitted to the dancer, not to pyrender's whole-scene box,
   and the floor is left out of the shadow pass (it casts nothing).
4. Lighting uniforms are bound once per frame and program, not once per primitive, and
   the light matrices are computed once per frame.
5. The read-back skips the depth buffer unless asked (EXR) and flips by view.
6. MSAA is a parameter (pyrender hard-codes 4x; it costs ~70 ms a 720p frame here).
7. The colour and shadow passes draw the dancer as ONE vertex-coloured mesh, the
   skinned character (``render.skinned.SkinnedBody``: DQS on the CPU each frame, written
   into that primitive's vertex buffer with glBufferSubData): 3 draws a frame, each one
   costing ~0.7 ms of PyOpenGL Python. The ID pass (``render_ids``) draws the same faces
   split per body part, one node each, updated only when it runs.
8. Uniform locations are cached per program (pyrender asks GL for each on every set).
9. The stage's faces are drawn highest first (grid lines, mat, border, floor), so the
   depth test shades each pixel of it once; the stage is most of llvmpipe's work. The
   floor around the mat (``stage_mesh``) is a ring, not drawn under the mat, and fades
   out in the shader (``FLOOR_FADE``, ``HORIZON_HAZE``): the frame is premultiplied,
   partly covered toward the horizon, where ``composite_over`` blends the backdrop in.
   It costs ~4-5 ms (~11 %) more render time a 1280x720 frame than the mat alone did,
   and ~1 ms more compositing: it covers ~71 % of a follow shot's pixels where the mat
   covered ~56 % (same-process A/B, frames interleaved, on the 2-core machine).
10. Without MSAA the frame is read straight from the render target (no resolve blit),
    into a fresh array (PyOpenGL's default path copies the pixels once more).

These are process-wide patches of pyrender internals (see ``_patch_pyrender``); they
are pinned to pyrender 0.1.45 by pyproject.toml.
"""
from __future__ import annotations

import glob
import os
import sys
from pathlib import Path

import numpy as np

from sequencer.core.errors import AssetError, RenderError
from sequencer.render.scene_spec import STAGE, StageSpec, floor_fade, hex_to_srgb, srgb_to_linear
from sequencer.render.stage_mesh import floor_mesh

__all__ = ["open_gl", "DancerScene", "EGL_PACKAGES", "background_gradient", "composite_over"]

EGL_PACKAGES = "libegl1 libegl-mesa0 libgl1-mesa-dri"

_pyrender = None


def have_gpu() -> bool:
    """A GPU device node is present (NVIDIA or a DRM render node); else EGL must run
    surfaceless (Mesa's llvmpipe)."""
    return bool(glob.glob("/dev/nvidia[0-9]*") or glob.glob("/dev/dri/renderD*"))


def open_gl():
    """Import pyrender headless (EGL). Returns the module or raises RenderError."""
    global _pyrender
    if _pyrender is not None:
        return _pyrender
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    if not have_gpu():
        os.environ.setdefault("EGL_PLATFORM", "surfaceless")
    try:
        import pyrender  # noqa: WPS433 (lazy on purpose: the rest of sequencer is GL-free)
    except Exception as e:  # PyOpenGL raises ImportError/AttributeError without libEGL
        raise RenderError(_egl_message(e)) from None
    _pyrender = pyrender
    return pyrender


def _egl_message(e: Exception) -> str:
    return (f"cannot open a headless OpenGL context through EGL ({type(e).__name__}: {e}).\n"
            f"  Install the EGL stack: sudo apt-get install {EGL_PACKAGES}\n"
            f"  (or run ./scripts/ensure-egl.sh); PYOPENGL_PLATFORM="
            f"{os.environ.get('PYOPENGL_PLATFORM', '')!r}")


def background_gradient(width: int, height: int, spec: StageSpec = STAGE) -> np.ndarray:
    """(H, W, 3) uint16 sRGB 0..255 vertical gradient, top -> bottom (smoothstep)."""
    top, bot = hex_to_srgb(spec.bg_top), hex_to_srgb(spec.bg_bottom)
    s = np.linspace(0.0, 1.0, height)
    s = s * s * (3 - 2 * s)
    col = (top[None, :] * (1 - s[:, None]) + bot[None, :] * s[:, None]) * 255.0
    return np.ascontiguousarray(np.broadcast_to(np.round(col)[:, None, :], (height, width, 3))
                                ).astype(np.uint16)


def composite_over(rgba: np.ndarray, bg: np.ndarray) -> np.ndarray:
    """Premultiplied (H, W, 4) uint8 over a (H, W, 3) uint16 background -> (H, W, 3) uint8:
    rgb + round(bg * (255 - a) / 255), clipped.

    Two exact ways, the same bytes (a test compares both with the plain formula):
    * by whole 4-byte words (``_select_over``): where a pixel is empty (all four bytes 0)
      or opaque (alpha 255) the formula is a choice, the background or the pixel; only
      the rows that hold other pixels (the floor's fade toward the horizon, MSAA edges)
      are blended;
    * otherwise (a background that does not fit in bytes, odd strides), the rows with
      some transparency are blended.
    Blending is one channel at a time on (rows, W) planes: numpy's loops over a trailing
    axis of 3 (or a broadcast alpha of 1) are several times slower.
    CPU time a 1280x720 frame here: 24 ms as one broadcast expression, 8.5 ms by planes,
    4.8 ms by words (every pixel empty or opaque), ~6.5 ms by words with the fade's rows."""
    fast = _select_over(rgba, bg)
    if fast is not None:
        return fast
    h, w = rgba.shape[:2]
    out = np.empty((h, w, 3), np.uint8)
    alpha = rgba[..., 3]
    rows = np.flatnonzero(alpha.min(axis=1) < 255)
    if not rows.size:
        out[...] = rgba[..., :3]
        return out
    r0, r1 = int(rows[0]), int(rows[-1]) + 1
    out[:r0] = rgba[:r0, :, :3]
    out[r1:] = rgba[r1:, :, :3]
    _blend_rows(rgba, bg, slice(r0, r1), out)
    return out


def _blend_rows(rgba: np.ndarray, bg: np.ndarray, rows, out: np.ndarray) -> None:
    """out[rows] = the formula on rgba[rows] over bg[rows] (rows: a slice or indices)."""
    inv = 255 - rgba[rows, :, 3].astype(np.uint16)
    src, back = rgba[rows], bg[rows]
    t = np.empty_like(inv)
    res = np.empty(inv.shape + (3,), np.uint8)
    for c in range(3):
        np.multiply(inv, back[..., c], out=t)
        t += 127
        t //= 255
        t += src[..., c]
        np.minimum(t, 255, out=t)
        res[..., c] = t
    out[rows] = res


_BG_WORDS: dict = {}


def _bg_words(bg: np.ndarray) -> np.ndarray | None:
    """The background as (H, W) uint32 RGBA words (alpha 0), cached per array (Overlay
    passes the same one every frame); None when it does not fit in bytes."""
    hit = _BG_WORDS.get(id(bg))
    if hit is not None and hit[0] is bg:
        return hit[1]
    if bg.ndim != 3 or bg.shape[2] != 3 or int(bg.max(initial=0)) > 255 or int(bg.min(initial=0)) < 0:
        return None
    b = np.zeros(bg.shape[:2] + (4,), np.uint8)
    b[..., :3] = bg
    words = b.view(np.uint32)[..., 0]
    if len(_BG_WORDS) >= 4:
        _BG_WORDS.clear()
    _BG_WORDS[id(bg)] = (bg, words)
    return words


def _select_over(rgba: np.ndarray, bg: np.ndarray) -> np.ndarray | None:
    """composite_over by words: the background where a pixel is empty (0, 0, 0, 0), the
    pixel where it is opaque (alpha 255), the formula's values there; the rows that hold
    any other pixel (partly covered: the floor's fade, MSAA edges) are then blended
    (``_blend_rows``). None when the shapes or the background do not suit."""
    from PIL import Image
    if sys.byteorder != "little" or rgba.dtype != np.uint8 or rgba.ndim != 3 or rgba.shape[2] != 4 \
            or rgba.strides[-1] != 1 or rgba.strides[-2] != 4 or bg.shape[:2] != rgba.shape[:2]:
        return None
    words_bg = _bg_words(bg)
    if words_bg is None:
        return None
    h, w = rgba.shape[:2]
    words = rgba.view(np.uint32)[..., 0]
    # neither empty (word 0) nor opaque (word >= 0xff000000): word - 1 (wrapping) is
    # below 0xfeffffff just for those
    part = np.subtract(words, np.uint32(1)) < np.uint32(0xFEFFFFFF)
    rows = np.flatnonzero(part.any(axis=1))
    sel = np.where(words == 0, words_bg, words)
    # dropping the fourth byte of each word: Pillow's unpacker does it in one pass
    out = np.array(Image.frombuffer("RGBA", (w, h), sel, "raw", "RGBA", 0, 1).convert("RGB"))
    if rows.size:
        r0, r1 = int(rows[0]), int(rows[-1]) + 1
        _blend_rows(rgba, bg, slice(r0, r1) if r1 - r0 == rows.size else rows, out)
    return out


_PATCHED: dict = {}


def _patch_pyrender(pr, msaa_samples: int, shadow_size: int) -> None:
    """Process-wide tweaks to pyrender 0.1.45 for llvmpipe speed (see the module header):
    the lean fragment shader, the multisample count and the shadow-map size. pyrender
    reads these module globals when a renderer or light is created."""
    import pyrender.light as prl
    import pyrender.renderer as prr
    from OpenGL import GL
    from pyrender.shader_program import ShaderProgramCache

    if "orig_ms" not in _PATCHED:
        _PATCHED["orig_ms"] = GL.glRenderbufferStorageMultisample
        _PATCHED["orig_rb"] = GL.glRenderbufferStorage
    orig, orig_rb = _PATCHED["orig_ms"], _PATCHED["orig_rb"]
    prr.glRenderbufferStorageMultisample = (
        lambda target, _samples, fmt, w, h: orig(target, msaa_samples, _colour_format(fmt), w, h))
    prr.glRenderbufferStorage = lambda target, fmt, w, h: orig_rb(target, _colour_format(fmt), w, h)
    prr.SHADOW_TEX_SZ = shadow_size
    prl.SHADOW_TEX_SZ = shadow_size

    if "cache" not in _PATCHED:
        class LeanPrograms(ShaderProgramCache):
            light_counts = {"SCENE_DIRECTIONAL_LIGHTS": 1, "SCENE_POINT_LIGHTS": 0}

            def get_program(self, vertex_shader, fragment_shader, geometry_shader=None,
                            defines=None):
                if fragment_shader == "mesh.frag":
                    fragment_shader = str(LEAN_FRAG)
                    defines = dict(defines or {}, **self.light_counts)
                return super().get_program(vertex_shader, fragment_shader, geometry_shader,
                                           defines)
        _PATCHED["cache"] = LeanPrograms

    if "set_uniform" not in _PATCHED:
        from pyrender.shader_program import ShaderProgram
        _PATCHED["set_uniform"] = ShaderProgram.set_uniform
        ShaderProgram.set_uniform = _set_uniform_cached


def _colour_format(fmt):
    """The colour render target's storage: 8-bit RGBA, or 32-bit float for a scene made
    with ``float_colour`` (the EXR path: scene-linear, unclamped), which DancerScene.render
    sets before pyrender makes its framebuffer (on a renderer's first frame)."""
    from OpenGL import GL
    if fmt == GL.GL_RGBA and _PATCHED.get("float_colour"):
        return GL.GL_RGBA32F
    return fmt


def _set_uniform_cached(self, name, value, unsigned=False):
    """pyrender's ShaderProgram.set_uniform (0.1.45) with the uniform location looked up
    once per program and name: pyrender asks GL (through PyOpenGL) on every call, and a
    linked program's locations never change. Bad names and values are ignored, as
    pyrender does."""
    from OpenGL import GL
    locs = self.__dict__.get("_seq_locs")
    if locs is None or locs[0] != self._program_id:
        locs = self.__dict__["_seq_locs"] = (self._program_id, {})
    loc = locs[1].get(name)
    if loc is None:
        loc = locs[1][name] = GL.glGetUniformLocation(self._program_id, name)
    if loc == -1:
        return
    try:
        if isinstance(value, np.ndarray):
            if value.ndim == 1:
                if np.issubdtype(value.dtype, np.unsignedinteger) or unsigned:
                    dtype, value = "u", value.astype(np.uint32)
                elif np.issubdtype(value.dtype, np.integer):
                    dtype, value = "i", value.astype(np.int32)
                else:
                    dtype, value = "f", value.astype(np.float32)
                self._FUNC_MAP[(value.shape[0], dtype)](loc, 1, value)
            else:
                self._FUNC_MAP[(value.shape[0], value.shape[1])](loc, 1, GL.GL_TRUE, value)
        elif isinstance(value, float):
            GL.glUniform1f(loc, value)
        elif isinstance(value, int):          # bool is an int
            if unsigned:
                GL.glUniform1ui(loc, int(value))
            else:
                GL.glUniform1i(loc, int(value))
    except Exception:  # noqa: BLE001 (pyrender ignores failed sets the same way)
        pass


LEAN_FRAG = Path(__file__).resolve().parent / "shaders" / "lean_mesh.frag"


def _primitive(pr, mesh, material):
    """A flat-shaded pyrender Primitive straight from a vertex-coloured trimesh (opaque:
    pyrender's from_trimesh would mark vertex colours as alpha-blended)."""
    colors = np.asarray(mesh.visual.vertex_colors, dtype=np.float32)[:, :4] / 255.0
    f = np.asarray(mesh.faces)
    return pr.Primitive(positions=np.asarray(mesh.vertices, np.float32)[f].reshape(-1, 3),
                        normals=np.repeat(np.asarray(mesh.face_normals, np.float32), 3, axis=0),
                        color_0=colors[f].reshape(-1, 4), material=material)


class DancerScene:
    """One pyrender scene and OffscreenRenderer for a skeleton, stage and image size.

    joint_names  : skeleton joint names (timeline order)
    stage        : (centre_x, centre_z, half_size) of the mat, metres (scene_spec.stage_bounds)
    size         : (width, height) pixels
    yfov, znear, zfar : the camera (radians, metres)
    character    : the skinned character (``sequencer.character.rig.Character``; None:
                   the bundled default, assets/character/default.npz)
    shadow_radius_m : radius around the dancer's centroid that the shadow map covers
    msaa         : multisamples per pixel (0 = none)
    skinning     : "dqs" (dual quaternions, the default) or "lbs" (linear blend)
    """

    def __init__(self, joint_names, stage, size, yfov, znear, zfar, character=None,
                 shadows: bool = True, spec: StageSpec = STAGE, shadow_radius_m: float = 1.6,
                 msaa: int = 4, shadow_size: int = 1024, skinning: str = "dqs",
                 float_colour: bool = False):
        pr = open_gl()
        self.float_colour = bool(float_colour)   # EXR: a float colour target, linear light
        _patch_pyrender(pr, msaa, shadow_size)
        self.width, self.height = int(size[0]), int(size[1])
        self.shadows = shadows
        self._msaa = int(msaa)
        self.scene = pr.Scene(bg_color=[0.0, 0.0, 0.0, 0.0],
                              ambient_light=srgb_to_linear(hex_to_srgb(spec.ambient)))
        self._add_character(pr, character, list(joint_names), skinning)
        self._add_stage(pr, stage, spec)
        self._add_lights(pr, spec)
        self.camera = pr.PerspectiveCamera(yfov=float(yfov), aspectRatio=self.width / self.height,
                                           znear=float(znear), zfar=float(zfar))
        self.camera_node = self.scene.add(self.camera, pose=np.eye(4), name="camera")
        self._hook_renderer(pr, spec, shadow_radius_m)
        flags = pr.RenderFlags.RGBA
        if shadows:
            flags |= pr.RenderFlags.SHADOWS_DIRECTIONAL
        self.flags = flags
        self.seg_map = {node: _id_colour(part + 2) for part, node, _, _ in self.body.id_parts}
        self.seg_map[self.floor_node] = _id_colour(1)
        self._pr = pr
        self._id_pass = False
        self._colour_nodes = [self.floor_node, self.dancer_node]
        self._id_nodes = [self.floor_node] + [n for _, n, _, _ in self.body.id_parts]
        # which nodes a pass draws: the skinned dancer for colour and shadow, its parts for
        # IDs (every node sits at the origin: the order only decides exact depth ties, and
        # a fixed one keeps frames deterministic)
        self.renderer._renderer._sorted_mesh_nodes = (
            lambda scene: self._id_nodes if self._id_pass else self._colour_nodes)

    def _add_character(self, pr, character, names: list, skinning: str) -> None:
        """The skinned dancer (render.skinned.SkinnedBody) and its ID-pass parts."""
        from sequencer.character.rig import default_character
        from sequencer.render.skinned import SkinnedBody
        skin = pr.MetallicRoughnessMaterial(baseColorFactor=[1.0, 1.0, 1.0, 1.0],
                                            metallicFactor=0.0, roughnessFactor=0.55)
        self.character = character if character is not None else default_character()
        self.body = SkinnedBody(pr, self.scene, self.character, names, skin, skinning)
        self.dancer_prim = self.body.prim
        self.dancer_node = self.body.node

    def _add_stage(self, pr, stage, spec: StageSpec) -> None:
        """The stage (stage_mesh.floor_mesh: the mat on its floor) as one node, its faces
        sorted highest first; the shader fades the floor out (``floor_fade``)."""
        import trimesh
        cx, cz, half = stage
        self.stage_centre = np.array([cx, 1.0, cz])
        self.floor_fade = (float(cx), float(cz)) + floor_fade(half, spec)
        floor = floor_mesh(cx, cz, half, spec)
        # highest faces first (grid lines, mat, border, floor): the depth test then shades
        # each pixel once, not once per layer (overlapping faces never tie in depth)
        order = np.argsort(-floor.triangles_center[:, 1], kind="stable")
        floor = trimesh.Trimesh(vertices=floor.vertices, faces=floor.faces[order],
                                vertex_colors=floor.visual.vertex_colors, process=False)
        mat = pr.MetallicRoughnessMaterial(baseColorFactor=[1.0, 1.0, 1.0, 1.0],
                                           metallicFactor=0.0, roughnessFactor=0.8)
        self.floor_node = self.scene.add(pr.Mesh(primitives=[_primitive(pr, floor, mat)],
                                                 name="stage"), name="stage")

    def _add_lights(self, pr, spec: StageSpec) -> None:
        """The stage's lights; the first shadow-casting directional light is the key."""
        self.key_light = None
        for light in spec.lights:
            col = srgb_to_linear(hex_to_srgb(light.colour))
            d = np.asarray(light.direction, dtype=np.float64)
            if light.kind == "directional":
                pose = light_pose(d)
                node = self.scene.add(pr.DirectionalLight(color=col, intensity=light.intensity),
                                      pose=pose, name=light.name)
                if light.shadows and self.key_light is None:
                    self.key_light = node
            elif light.kind == "point":
                pose = np.eye(4)
                pose[:3, 3] = self.stage_centre - d * light.distance_m
                self.scene.add(pr.PointLight(color=col,
                                             intensity=light.intensity * light.distance_m ** 2),
                               pose=pose, name=light.name)
            else:
                raise AssetError(f"light {light.name!r}: unknown kind {light.kind!r}")

    def _hook_renderer(self, pr, spec: StageSpec, shadow_radius_m: float) -> None:
        """The OffscreenRenderer, with the project's program cache, framebuffer read-back,
        fitted shadow camera, floor-less shadow pass and once-a-frame light binding."""
        try:
            self.renderer = pr.OffscreenRenderer(self.width, self.height)
        except Exception as e:  # noqa: BLE001 (EGL failures come as many types)
            raise RenderError(_egl_message(e)) from None
        inner = self.renderer._renderer
        programs = _PATCHED["cache"]()
        programs.light_counts = {
            "SCENE_DIRECTIONAL_LIGHTS": sum(1 for l in spec.lights if l.kind == "directional"),
            "SCENE_POINT_LIGHTS": sum(1 for l in spec.lights if l.kind == "point")}
        if self.float_colour:
            programs.light_counts["LINEAR_OUTPUT"] = 1
        # the floor's fade (centre x, z; start and end radii): a compile-time constant, so
        # the program is this stage's own (pyrender substitutes the name in the source)
        programs.light_counts["FLOOR_FADE"] = "vec4({:.6f}, {:.6f}, {:.6f}, {:.6f})".format(
            *self.floor_fade)
        programs.light_counts["HORIZON_HAZE"] = f"{np.sin(np.radians(spec.horizon_haze_deg)):.6f}"
        inner._program_cache = programs
        self._want_depth = False
        inner._read_main_framebuffer = self._read_framebuffer
        self.shadow_radius_m = float(shadow_radius_m)
        self._shadow_centre = self.stage_centre.copy()
        self._light_cache: dict = {}
        inner._get_light_cam_matrices = self._light_cam_matrices
        base_shadow_pass = inner._shadow_mapping_pass

        def shadow_pass_without_floor(scene, light_node, flags):
            # the floor is the lowest surface: it casts nothing worth a shadow, and it
            # would cover every texel of the map (most of the shadow pass's cost)
            mesh = self.floor_node.mesh
            mesh.is_visible = False
            try:
                base_shadow_pass(scene, light_node, flags)
            finally:
                mesh.is_visible = True

        inner._shadow_mapping_pass = shadow_pass_without_floor
        base_bind_lighting = inner._bind_lighting
        self._frame = 0
        self._lit: dict = {}

        def bind_lighting_once_per_frame(scene, program, node, flags):
            # pyrender sets every light uniform (and the shadow-map unit) again for each
            # primitive; they are per-program state and do not change within a frame, and
            # no material here binds a texture that could take the shadow map's unit
            key = (id(program), int(flags))
            if self._lit.get(key) == self._frame:
                return
            base_bind_lighting(scene, program, node, flags)
            self._lit[key] = self._frame

        inner._bind_lighting = bind_lighting_once_per_frame

    # -- pyrender hooks ---------------------------------------------------------------

    def _light_cam_matrices(self, scene, light_node, flags):
        """An orthographic shadow camera fitted to the dancer (a sphere of shadow_radius_m
        about this frame's centroid), snapped to whole texels so the edges do not crawl.
        pyrender asks once per primitive; the answer is cached until the next set_pose."""
        key = id(light_node)
        hit = self._light_cache.get(key)
        if hit is not None:
            return hit
        pr = self._pr
        pose = scene.get_pose(light_node).copy()
        rot = pose[:3, :3]
        r = self.shadow_radius_m
        texel = 2.0 * r / float(pr.renderer.SHADOW_TEX_SZ)
        c_light = rot.T @ self._shadow_centre
        c_light[:2] = np.round(c_light[:2] / texel) * texel
        c = rot @ c_light
        depth = r + 4.0
        pose[:3, 3] = c + pose[:3, 2] * depth          # back along the light (+Z of its pose)
        cam = pr.OrthographicCamera(xmag=r, ymag=r, znear=0.05, zfar=depth + r + 0.5)
        out = (np.linalg.inv(pose), cam.get_projection_matrix())
        self._light_cache[key] = out
        return out

    def _read_framebuffer(self, scene, flags):
        """pyrender's read-back, minus the work we do not need: the colour only, flipped
        as a view, and the depth only when asked for (EXR)."""
        from OpenGL import GL
        inner = self.renderer._renderer
        w, h = inner._main_fb_dims
        if self._msaa > 0:
            GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, inner._main_fb_ms)
            GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, inner._main_fb)
            GL.glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, GL.GL_COLOR_BUFFER_BIT, GL.GL_NEAREST)
            if self._want_depth:
                GL.glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, GL.GL_DEPTH_BUFFER_BIT,
                                     GL.GL_NEAREST)
            GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, inner._main_fb)
        else:
            # single-sampled: the render target can be read as it is, no resolve blit
            GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, inner._main_fb_ms)
        # straight into a fresh array (PyOpenGL's own path copies the pixels to bytes);
        # fresh because the caller may still hold the previous frame
        if self.float_colour and not self._id_pass:
            color = _read_float_colour(w, h)
        else:
            color = np.empty((h, w, 4), dtype=np.uint8)
            GL.glReadPixels(0, 0, w, h, GL.GL_RGBA, GL.GL_UNSIGNED_BYTE, color)
        color = color[::-1]
        depth = None
        if self._want_depth:
            d = np.empty((h, w), dtype=np.float32)
            GL.glReadPixels(0, 0, w, h, GL.GL_DEPTH_COMPONENT, GL.GL_FLOAT, d)
            d = d[::-1]
            n, f = self.camera.znear, self.camera.zfar
            ndc = 2.0 * d - 1.0
            z = (2.0 * n * f) / (f + n - ndc * (f - n))
            depth = np.where(d >= 1.0, 0.0, z).astype(np.float32)
        return color, depth

    # -- per frame --------------------------------------------------------------------

    def fit_shadow(self, positions: np.ndarray, margin_m: float = 0.3) -> float:
        """Size the shadow map to a timeline: the largest distance, across the key light,
        of any joint from its frame's centroid, plus margin_m (body thickness). Every
        shadow the dancer casts then falls inside the map. positions : (F, J, 3) metres."""
        if self.key_light is None:
            return self.shadow_radius_m
        rot = self.scene.get_pose(self.key_light)[:3, :3]
        p = np.asarray(positions, dtype=np.float64)
        o = (p - p.mean(axis=1, keepdims=True)) @ rot          # light-space offsets
        r = float(np.sqrt((o[..., :2] ** 2).sum(-1)).max()) + margin_m
        self.shadow_radius_m = float(np.clip(r, 0.8, 4.0))
        return self.shadow_radius_m

    def set_pose(self, joint_mats: np.ndarray, camera_pose: np.ndarray,
                 character_mats: np.ndarray | None = None) -> None:
        """joint_mats : (J, 4, 4) world matrices of every skeleton joint; camera_pose (4, 4);
        character_mats : a user rig's own (Jc, 4, 4) joint matrices (Character.pose), which
        the caller computes for a whole chunk (retarget and contact IK); None: joint_mats."""
        joint_mats = np.asarray(joint_mats, dtype=np.float64)
        self.body.pose(joint_mats if character_mats is None else character_mats)
        self.scene.set_pose(self.camera_node, camera_pose)
        self._shadow_centre = joint_mats[:, :3, 3].mean(axis=0)
        self._light_cache = {}
        self._frame += 1

    def render(self, depth: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
        """-> premultiplied sRGB (H, W, 4) uint8 with a transparent background (with
        ``float_colour``: premultiplied scene-linear float32, unclamped), and when depth is
        asked for, (H, W) float32 metres along the view axis (0 where empty)."""
        _PATCHED["float_colour"] = self.float_colour
        self._want_depth = depth
        self.body.upload(self.renderer._platform.make_current)
        return self.renderer.render(self.scene, flags=self.flags)

    def render_ids(self) -> np.ndarray:
        """(H, W) uint32: 0 background, 1 stage, 2 + joint index for the dancer's parts
        (each vertex's dominant joint). Multisampled edges mix two codes; those pixels are
        given 0."""
        pr = self._pr
        self._want_depth = False
        self.body.pose_id_parts(self.renderer._platform.make_current)
        self._id_pass = True
        try:
            seg, _ = self.renderer.render(self.scene, flags=pr.RenderFlags.SEG,
                                          seg_node_map=self.seg_map)
        finally:
            self._id_pass = False
        seg = seg.astype(np.uint32)
        ids = seg[..., 0]
        ok = (seg[..., 1] == (ids * 73 + 41) % 256) & (seg[..., 2] == (ids * 151 + 7) % 256)
        return np.where(ok, ids, 0).astype(np.uint32)

    def id_names(self, joint_names=None) -> dict[int, str]:
        """{ID: name}: 0 background, 1 stage, then the parts by the character's joint names."""
        return {0: "background", 1: "stage", **self.body.id_names()}

    def close(self) -> None:
        try:
            self.renderer.delete()
        except Exception:  # noqa: BLE001 (teardown of a dying context must not mask errors)
            pass


def _read_float_colour(w: int, h: int) -> np.ndarray:
    """The bound read framebuffer's colour as float32 (H, W, 4), bottom row first: the
    float target's values as rendered, not an 8-bit image decoded (issue 19)."""
    from OpenGL import GL
    color = np.empty((h, w, 4), dtype=np.float32)
    GL.glReadPixels(0, 0, w, h, GL.GL_RGBA, GL.GL_FLOAT, color)
    return color


def _id_colour(i: int) -> tuple[int, int, int]:
    """A code whose channels agree only for unmixed pixels (see render_ids)."""
    return (i % 256, (i * 73 + 41) % 256, (i * 151 + 7) % 256)


def light_pose(direction: np.ndarray) -> np.ndarray:
    """A pose whose -Z axis points along direction (pyrender lights shine down -Z; so do
    Blender's, whose worker turns this frame into its Z-up axes)."""
    z = -direction / np.linalg.norm(direction)
    up = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.99 else np.array([1.0, 0.0, 0.0])
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, y, z
    return m
