"""The one place arreg creates an OpenGL context: standalone, headless, through EGL.

Works on Mesa's llvmpipe (software) and on a GPU driver that ships EGL.
"""
from __future__ import annotations

import moderngl


class RenderUnavailable(RuntimeError):
    """No EGL OpenGL 3.3 context could be created on this machine."""


def create_context(require: int = 330) -> moderngl.Context:
    """A standalone EGL context (OpenGL >= 3.3 core).

    Raises
    ------
    RenderUnavailable
        With the install hint, when EGL or a GL driver is missing.
    """
    try:
        return moderngl.create_standalone_context(backend="egl", require=require)
    except Exception as exc:  # glcontext raises bare Exceptions with the loader's message
        raise RenderUnavailable(
            f"cannot create an EGL OpenGL {require // 100}.{require % 100 // 10} context ({exc}); "
            "install Mesa EGL: sudo apt-get install -y libegl1 libgl1-mesa-dri") from exc
