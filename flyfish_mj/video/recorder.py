"""Videos of runs: H.264 MP4 (yuv420p, plays in browsers) rendered offscreen, live or from an MCAP.

`VideoRecorder` is a simulate() observer; flyfish_mj.video.replay re-renders a logged run from its
/mujoco/qpos samples (`flyfish-mj render`). Frame i shows simulated time i / (fps * slowmo): --slowmo 4 plays four
times slower. Files are written under a temporary name and renamed only when complete.
Cameras: "track" (in the robot body, mode trackcom: follows the CG at a fixed world offset),
"side" (fixed world camera that frames the whole ~11 m paper glide, x from about -2.7 to 12.7 m
at 4:3, more when wider),
"follow" (a MuJoCo tracking camera panning with the robot, side view; for missions) or any
camera name in the model.
"""

from __future__ import annotations

import io
import math
import time
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from ..errors import ConfigError
from ..mcap.schemas import ALPHA_MIN_AIRSPEED
from .gl import gl_backend
from .mp4 import Mp4Writer, check_video_path
from .renderer import FrameInfo, SceneRenderer, check_size

_EPS = 1e-6  # of a frame period: a frame is due when its time is within this of the state's time
MAX_FPS = 1000.0


def check_video_options(camera: str, width: int, height: int, fps: float, slowmo: float) -> None:
    """Raises ConfigError for bad video options (camera checked against models/scene.xml)."""
    check_size(width, height)
    if not (isinstance(fps, (int, float)) and 0.0 < fps <= MAX_FPS and math.isfinite(fps)):
        raise ConfigError(f"--fps must be in (0, {MAX_FPS:g}] frames per second, got {fps}")
    if not (isinstance(slowmo, (int, float)) and 0.0 < slowmo <= 1e4 and math.isfinite(slowmo)):
        raise ConfigError(f"--slowmo must be a factor in (0, 10000], got {slowmo}")
    if camera not in _scene_cameras():
        raise ConfigError(f"unknown camera {camera!r}; choose one of: {', '.join(_scene_cameras())}")


_CAMERAS: list[str] = []


def _scene_cameras() -> list[str]:
    if not _CAMERAS:
        from ..sim.model import scene_path

        spec = mujoco.MjSpec.from_file(str(scene_path()))
        _CAMERAS.extend([c.name for c in spec.cameras] + ["follow"])
    return _CAMERAS


def frame_count(t_end: float, fps: float, slowmo: float, t_start: float = 0.0) -> int:
    """Returns how many frames cover simulated time [t_start, t_end] (frame 0 at t_start)."""
    return int(math.floor((t_end - t_start) * fps * slowmo + _EPS)) + 1


def encode_jpeg(rgb: np.ndarray, quality: int = 85) -> bytes:
    """Returns the JPEG bytes of an (H, W, 3) uint8 frame."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(rgb).save(buf, format="JPEG", quality=quality)
    return buf.getvalue()


class VideoRecorder:
    """simulate() observer that renders the run to an MP4 (and JPEG frames into an MCAP logger)."""

    def __init__(self, path: Path | str, camera: str = "track", width: int = 640, height: int = 480,
                 fps: float = 30.0, slowmo: float = 1.0, mcap: Any = None, jpeg_quality: int = 85):
        check_video_options(camera, width, height, fps, slowmo)
        self.path = check_video_path(path)
        self.camera, self.width, self.height, self.fps, self.slowmo = camera, width, height, fps, slowmo
        self.mcap = mcap
        self.jpeg_quality = jpeg_quality
        self.period = 1.0 / (fps * slowmo)  # s of simulated time between frames
        self.backend = gl_backend()  # fail before the run if no offscreen GL exists
        self.frames = 0
        self.render_s = 0.0
        self._renderer: SceneRenderer | None = None
        self._writer: Mp4Writer | None = None
        self._t0 = 0.0

    # -- Observer protocol --
    def start(self, run) -> None:
        """Opens the renderer and the MP4, renders frame 0."""
        try:
            self._renderer = SceneRenderer(run.model, self.width, self.height, self.camera)
            self._writer = Mp4Writer(self.path, self.width, self.height, self.fps)
            self._t0 = run.t
            self._frames_due(run)
        except BaseException:
            self.close()
            raise

    def step(self, run) -> None:
        """Renders the frames whose time has come (called every physics step)."""
        if self._t0 + self.frames * self.period <= run.t + _EPS * self.period:
            try:
                self._frames_due(run)
            except BaseException:
                self.close()
                raise

    def event(self, run, t: float, name: str, text: str) -> None:
        """Events are not drawn."""

    def finish(self, run, result) -> None:
        """Closes the MP4 under its final name and frees the renderer."""
        try:
            if self._writer is not None:
                self._writer.commit()
        finally:
            self.close()

    # -- resources --
    def close(self) -> None:
        """Frees the renderer; an unfinished MP4 is deleted (idempotent)."""
        if self._writer is not None:
            self._writer.abort()
            self._writer = None
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> "VideoRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _frames_due(self, run) -> None:
        n = frame_count(run.t, self.fps, self.slowmo, self._t0) - self.frames
        if n <= 0:
            return
        w0 = time.perf_counter()
        rgb = self._renderer.render(run.data, self.info(run))
        put = self._image_sink()
        jpeg = encode_jpeg(rgb, self.jpeg_quality) if put is not None else None
        for _ in range(n):  # a frame period shorter than the physics step repeats the frame
            self._writer.write(rgb)
            if put is not None:
                put(run.t, jpeg)
            self.frames += 1
        self.render_s += time.perf_counter() - w0

    def _image_sink(self):
        """Returns put(t, jpeg) writing foxglove.CompressedImage on /camera/NAME, or None."""
        m, cam = self.mcap, self.camera
        if m is None:
            return None
        if hasattr(m, "write_image"):  # the agreed interface
            return lambda t, data: m.write_image(cam, t, data, "jpeg")
        if hasattr(m, "log_image"):  # McapLogger as written: log_image(t, data, fmt, topic, frame_id)
            return lambda t, data: m.log_image(t, data, "jpeg", topic=f"/camera/{cam}", frame_id=cam)
        return None

    def info(self, run) -> FrameInfo:
        """Returns the overlay values of the run's current state."""
        return frame_info(run, self.slowmo)


def frame_info(run, slowmo: float = 1.0) -> FrameInfo:
    """Returns the overlay values (time, phase, height, speed, alpha, wings) of a run's current
    state: what the videos print, and the interactive viewer too (alpha only where the airspeed
    gives it a meaning, as in the MCAP's /state)."""
    ix = run.ix
    v = run.data.qvel[ix.root_dof:ix.root_dof + 3]
    bd = run.breakdown
    wet = bd.get("wet_fraction", 0.0)
    phase = run.controller.phase + (f" (wet {100 * wet:.0f}%)" if wet > 0.005 else "")
    return FrameInfo(
        t=run.t, phase=phase, speed=float(np.linalg.norm(v)),
        alpha=bd.get("alpha") if bd.get("airspeed", 0.0) >= ALPHA_MIN_AIRSPEED else None,
        wings=(float(run.data.qpos[ix.wing_qpos[0]]), float(run.data.qpos[ix.wing_qpos[1]])),
        slowmo=slowmo, height=float(run.data.qpos[ix.root_qpos + 2]),
    )
