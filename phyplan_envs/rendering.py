"""Offscreen rendering: the MuJoCo renderer the environment draws frames with.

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
import os
import sys
from collections.abc import Iterator

import mujoco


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


def make_renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """A ``mujoco.Renderer`` for ``model``: MuJoCo's own backend choice, or EGL on headless Linux."""
    if not needs_headless_egl():
        return mujoco.Renderer(model, height=height, width=width)
    from mujoco.egl import GLContext  # sets PYOPENGL_PLATFORM=egl when unset, as MUJOCO_GL=egl would

    with _gl_context_class(GLContext):
        return mujoco.Renderer(model, height=height, width=width)
