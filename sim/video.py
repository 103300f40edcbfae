"""Offscreen rollout videos (mp4 through imageio-ffmpeg) and contact sheets (PNG).

Rendering uses :class:`mujoco.Renderer` on the scene model with the collision
geoms (group 0) hidden. The GL backend is whatever ``MUJOCO_GL`` names;
:mod:`sim.backend` defaults it to ``osmesa`` (CPU, Debian's ``libosmesa6``) and EGL works where
there is a GPU. Software rendering is bound by Baxter's ~460k mesh triangles,
not by pixels: about 0.5 s a frame on a busy 2-core machine, so render sparsely.
When no backend works, :class:`RenderUnavailable` (exit 2) says in one line how
to install OSMesa.

Frames are taken every ``render_every`` control steps (50 ms each), so with the
defaults (every 2 steps, 10 fps) the video plays in real time. The default
camera ``overview`` is a free camera in front of the table looking back at the
robot: both arms, every cube and both bins are in view. Any camera of the model
(``frontview``, ``birdview``, ``agentview``, ``sideview``) can be named instead.

The mp4 is written to a temporary sibling (:func:`lang2ltl.io.temp_path_for`) and
renamed into place when closed, so an interrupted run still leaves a complete,
playable (partial) video and never a half-written file.
"""
from __future__ import annotations

import io
import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from lang2ltl.errors import BadInput
from lang2ltl.io import atomic_write_bytes, publish_mode, temp_path_for

from .backend import INSTALL_HINT

logger = logging.getLogger(__name__)

#: The default free camera: look-at point (MuJoCo frame [m]), distance [m], azimuth and elevation [deg].
OVERVIEW = {"lookat": (-0.22, 0.0, 0.92), "distance": 1.85, "azimuth": 180.0, "elevation": -34.0}


class RenderUnavailable(BadInput):
    """No offscreen OpenGL backend works; the message says how to install OSMesa."""


@dataclass(frozen=True)
class VideoConfig:
    """What to record.

    Attributes:
        path: the mp4 to write (its directory must exist).
        camera: ``overview`` (default free camera) or the name of a model camera.
        width, height: frame size [px]; even numbers.
        fps: playback frame rate [1/s].
        render_every: control steps (50 ms each) between frames.
        contact_sheet: optional PNG path for a grid of key frames.
        sheet_frames: frames on the contact sheet.
    """

    path: str
    camera: str = "overview"
    width: int = 480
    height: int = 360
    fps: int = 10
    render_every: int = 2
    contact_sheet: str | None = None
    sheet_frames: int = 8

    def check(self) -> None:
        """Fail fast (exit 2) on a bad size, rate or a path in a missing directory."""
        if self.width < 16 or self.height < 16 or self.width % 2 or self.height % 2:
            raise BadInput(f"video size {self.width}x{self.height}: width and height must be even and >= 16")
        if self.fps < 1 or self.render_every < 1:
            raise BadInput("video fps and render_every must be positive")
        for p in (self.path, self.contact_sheet):
            if p is None:
                continue
            parent = Path(p).parent if str(Path(p).parent) else Path(".")
            if not parent.is_dir():
                raise BadInput(f"{p}: directory {parent} does not exist")
            if not os.access(parent, os.W_OK):
                raise BadInput(f"{p}: directory {parent} is not writable")


def make_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    """An offscreen renderer, or :class:`RenderUnavailable` with the install hint."""
    model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
    model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # noqa: BLE001 - every GL failure means the same thing to the user
        backend = os.environ.get("MUJOCO_GL", "?")
        logger.debug("renderer failed with MUJOCO_GL=%s: %s", backend, exc)
        raise RenderUnavailable(f"{INSTALL_HINT} (MUJOCO_GL={backend}: {str(exc).splitlines()[0][:120]})") from None


class Camera:
    """Renders RGB frames (H, W, 3) uint8 of the live data from one camera."""

    def __init__(self, model: mujoco.MjModel, name: str, width: int, height: int):
        self.renderer = make_renderer(model, width, height)
        self.option = mujoco.MjvOption()
        self.option.geomgroup[0] = 0  # hide collision geoms
        if name == "overview":
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            cam.lookat[:] = OVERVIEW["lookat"]
            cam.distance = OVERVIEW["distance"]
            cam.azimuth = OVERVIEW["azimuth"]
            cam.elevation = OVERVIEW["elevation"]
            self.camera: Any = cam
        else:
            if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name) < 0:
                known = ["overview"] + [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i)
                                        for i in range(model.ncam)]
                raise BadInput(f"unknown camera '{name}' (known: {', '.join(known)})")
            self.camera = name

    def render(self, data: mujoco.MjData) -> np.ndarray:
        self.renderer.update_scene(data, camera=self.camera, scene_option=self.option)
        return self.renderer.render()

    def close(self) -> None:
        self.renderer.close()


class VideoRecorder:
    """Writes frames of a session to an mp4 (and optionally a contact sheet)."""

    def __init__(self, config: VideoConfig, model: mujoco.MjModel):
        import imageio_ffmpeg
        config.check()
        self.config = config
        self.camera = Camera(model, config.camera, config.width, config.height)
        self._tmp = temp_path_for(config.path)
        self._writer = imageio_ffmpeg.write_frames(
            str(self._tmp), (config.width, config.height), fps=config.fps, codec="libx264",
            macro_block_size=2, quality=6, ffmpeg_log_level="error")
        self._writer.send(None)
        self.frames = 0
        self._steps = 0
        self._sheet: list[tuple[np.ndarray, str]] = []
        self._closed = False

    def capture(self, data: mujoco.MjData, label: str | None = None) -> None:
        """Render and append one frame; ``label`` marks it as a key frame for the contact sheet."""
        frame = self.camera.render(data)
        self._writer.send(np.ascontiguousarray(frame))
        self.frames += 1
        if label is not None and self.config.contact_sheet:
            self._sheet.append((frame.copy(), label))

    def step(self, data: mujoco.MjData) -> None:
        """Called once per control step: captures every ``render_every``-th."""
        if self._steps % self.config.render_every == 0:
            self.capture(data)
        self._steps += 1

    def close(self) -> None:
        """Finish the mp4 and move it into place; write the contact sheet if asked."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.close()
            publish_mode(self._tmp)
            os.replace(self._tmp, self.config.path)
        finally:
            self.camera.close()
            if self._tmp.exists():
                self._tmp.unlink()
        if self.config.contact_sheet and self._sheet:
            write_contact_sheet(self.config.contact_sheet, self._sheet, self.config.sheet_frames)

    def abort(self) -> None:
        """Drop the video (nothing is left behind)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.close()
        finally:
            self.camera.close()
            if self._tmp.exists():
                self._tmp.unlink()


def write_contact_sheet(path: str, frames: list[tuple[np.ndarray, str]], max_frames: int = 8,
                        columns: int = 4) -> None:
    """A PNG grid of labelled key frames (evenly chosen when there are more than ``max_frames``)."""
    from PIL import Image, ImageDraw
    if len(frames) > max_frames:
        picks = np.linspace(0, len(frames) - 1, max_frames).round().astype(int)
        frames = [frames[i] for i in picks]
    h, w = frames[0][0].shape[:2]
    cols = min(columns, len(frames))
    rows = (len(frames) + cols - 1) // cols
    sheet = Image.new("RGB", (cols * w, rows * h), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    for i, (frame, label) in enumerate(frames):
        x, y = (i % cols) * w, (i // cols) * h
        sheet.paste(Image.fromarray(frame), (x, y))
        draw.rectangle([x, y, x + w, y + 16], fill=(0, 0, 0))
        draw.text((x + 4, y + 2), label[:70], fill=(255, 255, 255))
    buf = io.BytesIO()
    sheet.save(buf, format="PNG")
    atomic_write_bytes(path, buf.getvalue())


def count_frames(path: str) -> int:
    """Decode an mp4 with imageio-ffmpeg and count its frames."""
    import imageio_ffmpeg
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    assert isinstance(meta, dict)
    n = 0
    for _ in gen:
        n += 1
    return n
