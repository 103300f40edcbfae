"""Process-level set-up for MuJoCo and robosuite: the offscreen GL backend and robosuite's logging.

MuJoCo picks its offscreen GL backend from ``MUJOCO_GL`` when it first renders, and
robosuite forces EGL at import time when the variable is unset. So the choice must
be made before either is imported: :func:`configure` keeps a user's ``MUJOCO_GL``
(``egl`` where there is a GPU, ``glfw`` with a display) and defaults to ``osmesa``
(Debian's ``libosmesa6``, software rendering on the CPU) when it is unset.

robosuite 1.5.2 itself replaces any ``MUJOCO_GL`` other than ``osmesa`` or ``glx``
with ``egl`` when it is imported (its ``MUJOCO_GPU_RENDERING`` macro); EGL works
on this machine through Mesa's software driver too.

robosuite logs warnings to stderr from its import ("No private macro file found",
"Could not import robosuite_models"); a library must not print, so its console
logger is limited to errors. ``sim`` calls :func:`configure` when it is imported.
"""
from __future__ import annotations

import logging
import os

from lang2ltl.errors import BadInput

logger = logging.getLogger(__name__)

#: Backend used when the user has not chosen one.
DEFAULT_GL = "osmesa"

#: One-line help shown when no offscreen GL backend works.
INSTALL_HINT = ("no offscreen OpenGL backend works for video: install OSMesa "
                "(Debian/Ubuntu: apt-get install libosmesa6) and keep MUJOCO_GL=osmesa, "
                "or set MUJOCO_GL=egl on a machine with a GPU")


#: MUJOCO_GL values MuJoCo accepts on Linux.
VALID_GL = ("osmesa", "egl", "glfw", "glx", "disable", "disabled", "off", "false", "0",
            "enable", "enabled", "on", "true", "1")


class BadGlBackend(BadInput):
    """``MUJOCO_GL`` names no GL backend MuJoCo knows (exit code 2)."""


class _RobosuiteQuiet(logging.Filter):
    """Drop robosuite's console chatter below ERROR; our own loggers report what matters."""

    def filter(self, record: logging.LogRecord) -> bool:
        return record.levelno >= logging.ERROR


def configure() -> str:
    """Choose the GL backend (respecting ``MUJOCO_GL``) and quiet robosuite; return the backend name.

    Idempotent. Must run before ``mujoco``'s rendering or ``robosuite`` is imported
    to take effect; ``import sim`` does it.
    """
    backend = os.environ.get("MUJOCO_GL") or DEFAULT_GL
    if backend.lower().strip() not in VALID_GL:
        raise BadGlBackend(f"MUJOCO_GL={backend!r} is not a GL backend; use osmesa (CPU: apt-get install "
                           "libosmesa6), egl (GPU) or glfw (with a display), or unset it")
    os.environ["MUJOCO_GL"] = backend
    if backend == "osmesa":
        os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
    elif backend == "egl":
        os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    rs_logger = logging.getLogger("robosuite_logs")
    if not any(isinstance(f, _RobosuiteQuiet) for f in rs_logger.filters):
        rs_logger.addFilter(_RobosuiteQuiet())
    return backend
