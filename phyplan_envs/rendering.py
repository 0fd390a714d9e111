"""Offscreen rendering: the MuJoCo renderers the environment draws frames with (``make_renderer``
for videos and ``render_mode="rgb_array"``, :class:`RGBDRenderer` for the workspace camera).

MuJoCo chooses its OpenGL backend from ``MUJOCO_GL`` once, when ``mujoco`` is imported
(``mujoco/rendering/classic/gl_context.py``), and dm_control likewise when ``dm_control._render`` is
imported (``dm_control.mjcf`` does). With ``MUJOCO_GL`` unset both pick GLFW, which needs a display.
``import phyplan_envs`` leaves that choice to the user: ``MUJOCO_GL`` is the user's, and on macOS
and Windows only ``glfw``/``cgl``/``wgl`` are valid. The one case decided here, when the first
renderer is made, is a Linux machine with no display and no ``MUJOCO_GL``: GLFW cannot open a
context there, so the renderer gets an EGL context (headless GPU or Mesa) instead.
"""
from __future__ import annotations

import contextlib
import importlib
import numbers
import os
import sys
import threading
from collections.abc import Iterator

import mujoco
import numpy as np


def needs_headless_egl() -> bool:
    """Whether a renderer made now must use EGL: Linux, no display, and no ``MUJOCO_GL`` chosen."""
    return (sys.platform.startswith("linux") and "MUJOCO_GL" not in os.environ
            and not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"))


@contextlib.contextmanager
def _gl_context_class(context_class: type) -> Iterator[None]:
    # mujoco.Renderer builds its context from its gl_context module's GLContext, chosen at import:
    # swap it for this one construction only (the renderer keeps the context it built).
    gl_context = importlib.import_module(mujoco.Renderer.__module__).gl_context
    chosen_at_import = gl_context.GLContext
    gl_context.GLContext = context_class
    try:
        yield
    finally:
        gl_context.GLContext = chosen_at_import


@contextlib.contextmanager
def _model_settings(settings: list[tuple[object, str, int]]) -> Iterator[None]:
    # MuJoCo reads a renderer's buffer size, shadow map and multisampling from the model once, when
    # the renderer's context is made: set them for that one construction and restore the model's.
    saved = [(owner, name, getattr(owner, name)) for owner, name, _ in settings]
    try:
        for owner, name, value in settings:
            setattr(owner, name, value)
        yield
    finally:
        for owner, name, value in saved:
            setattr(owner, name, value)


def _renderer_settings(model: mujoco.MjModel, height: int, width: int, shadow_size: int | None,
                       multisamples: int | None) -> list[tuple[object, str, int]]:
    """The model settings a renderer of these arguments is made with (checked)."""
    for name, value in (("height", height), ("width", width), ("shadow_size", shadow_size),
                        ("multisamples", multisamples)):
        low = 0 if name == "multisamples" else 1
        if value is not None and (not isinstance(value, numbers.Integral) or isinstance(value, bool) or value < low):
            raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    settings = [(model.vis.global_, "offwidth", int(width)), (model.vis.global_, "offheight", int(height))]
    if shadow_size is not None:
        settings.append((model.vis.quality, "shadowsize", int(shadow_size)))
    if multisamples is not None:
        settings.append((model.vis.quality, "offsamples", int(multisamples)))
    return settings


def make_renderer(model: mujoco.MjModel, height: int, width: int, *, shadow_size: int | None = None,
                  multisamples: int | None = None) -> mujoco.Renderer:
    """A ``mujoco.Renderer`` for ``model``: MuJoCo's own backend choice, or EGL on headless Linux.

    Its offscreen framebuffer is the image's size. MuJoCo would make it the model's
    ``offwidth`` x ``offheight`` (1280 x 960 in every task) and clear all of it for every frame, which
    costs time and changes no pixel of a smaller image (``benchmarks/render_cost.py``).

    :param model: the compiled model to render.
    :param height: image height in pixels.
    :param width: image width in pixels.
    :param shadow_size: the side of the shadow map in texels; ``None`` keeps the model's
        (``model.vis.quality.shadowsize``, MuJoCo's default 4096).
    :param multisamples: multisampling (anti-aliasing) samples per pixel, 0 for none; ``None`` keeps
        the model's (``model.vis.quality.offsamples``, MuJoCo's default 4).
    """
    with _model_settings(_renderer_settings(model, height, width, shadow_size, multisamples)):
        if not needs_headless_egl():
            return mujoco.Renderer(model, height=height, width=width)
        from mujoco.egl import GLContext  # sets PYOPENGL_PLATFORM=egl when unset, as MUJOCO_GL=egl would

        with _gl_context_class(GLContext):
            return mujoco.Renderer(model, height=height, width=width)


def _gl_context_type() -> type:
    """The OpenGL context class a renderer made now uses (as :func:`make_renderer` chooses it)."""
    if needs_headless_egl():
        from mujoco.egl import GLContext

        return GLContext
    chosen = importlib.import_module(mujoco.Renderer.__module__).gl_context.GLContext
    if chosen is None:
        raise RuntimeError(f"MuJoCo has no OpenGL backend to render with (MUJOCO_GL={os.environ.get('MUJOCO_GL')!r})")
    return chosen


#: (process id, thread id) -> the OpenGL context that thread's :class:`RGBDRenderer` objects share.
_SHARED_GL_CONTEXTS: dict[tuple[int, int], object] = {}


def _shared_gl_context(width: int, height: int) -> object:
    """This thread's OpenGL context for :class:`RGBDRenderer`, made by the first one of the process.

    MuJoCo builds its programs and buffers for each OpenGL context: a rendering context took about
    1.1 s to make in a fresh OpenGL context here (Mesa's software renderer), 0.02-0.2 s in one that
    had made one before, and every realistic env makes one (a sweep's worker, one per unit). A forked
    child, or another thread, gets its own (a context belongs to one process and is current in one
    thread); the size is only the context's drawable, since MuJoCo renders into its own framebuffer.
    """
    key = (os.getpid(), threading.get_ident())
    if key not in _SHARED_GL_CONTEXTS:
        _SHARED_GL_CONTEXTS[key] = _gl_context_type()(width, height)
    return _SHARED_GL_CONTEXTS[key]


class RGBDRenderer:
    """A fixed perspective camera's RGB image and depth image, both read from one render pass.

    ``mujoco.Renderer`` renders the scene once per kind of image (its depth image in a second pass, in
    flat segmentation colours); this reads the colour and the depth buffer of the same pass. Without
    multisampling its depth buffer is the second pass's wherever the scene is closer than the sky
    (``tests/envs/test_perception.py``); with multisampling it is the multisampled pass's.

    :param model: the compiled model to render.
    :param camera_id: the id of the fixed camera.
    :param height: image height in pixels.
    :param width: image width in pixels.
    :param shadow_size: the shadow map's side in texels (``None``: the model's), as in :func:`make_renderer`.
    :param multisamples: multisampling samples per pixel, 0 for none (``None``: the model's).
    :param reflections: whether reflective surfaces reflect (MuJoCo's reflection pass).
    """

    def __init__(self, model: mujoco.MjModel, camera_id: int, height: int, width: int, *,
                 shadow_size: int | None = None, multisamples: int | None = None, reflections: bool = True):
        settings = _renderer_settings(model, height, width, shadow_size, multisamples)
        if not 0 <= camera_id < model.ncam:
            raise ValueError(f"camera_id must be a camera of the model (0 to {model.ncam - 1}), got {camera_id!r}")
        self.model, self.height, self.width = model, int(height), int(width)
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = camera_id
        self._option = mujoco.MjvOption()
        self._scene = mujoco.MjvScene(model, maxgeom=10000)
        self._scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = reflections
        self._viewport = mujoco.MjrRect(0, 0, self.width, self.height)
        with _model_settings(settings):
            self._gl = _shared_gl_context(self.width, self.height)
            self._gl.make_current()
            self._context: mujoco.MjrContext | None = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        # The depth buffer is reversed: 1 at the near clipping plane, 0 at the far one.
        self._context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        extent = model.stat.extent
        self._near, self._far = model.vis.map.znear * extent, model.vis.map.zfar * extent

    @property
    def context(self) -> mujoco.MjrContext:
        """MuJoCo's rendering context (its buffer sizes, shadow map and samples as it made them)."""
        if self._context is None:
            raise RuntimeError("the renderer is closed")
        return self._context

    def render(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """RGB (height, width, 3) uint8 and depth (height, width) float64 metres along the optical axis."""
        context = self.context
        self._gl.make_current()  # another renderer of this thread may have made its own current
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, context)  # this renderer's framebuffer
        mujoco.mjv_updateScene(self.model, data, self._option, None, self._camera, mujoco.mjtCatBit.mjCAT_ALL,
                               self._scene)
        mujoco.mjr_render(self._viewport, self._scene, context)
        rgb = np.empty((self.height, self.width, 3), dtype=np.uint8)
        buffer = np.empty((self.height, self.width), dtype=np.float32)
        mujoco.mjr_readPixels(rgb, buffer, self._viewport, context)
        # OpenGL's rows run bottom to top; then undo the perspective projection of the depth.
        near, far = self._near, self._far
        depth = near * far / (near + np.flipud(buffer).astype(np.float64) * (far - near))
        return np.ascontiguousarray(np.flipud(rgb)), depth

    def close(self) -> None:
        """Free MuJoCo's rendering context (the shared OpenGL context stays for the next renderer)."""
        if self._context is not None:
            self._gl.make_current()
            self._context.free()
            self._context = None
