"""H.264 MP4 files (yuv420p: they play in browsers) written through imageio-ffmpeg's ffmpeg.

The file is written under a temporary name beside the requested one and renamed only when it is
complete (commit); an error or an abort leaves no file.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
import weakref
from fractions import Fraction
from pathlib import Path

import numpy as np

from ..outputs import check_writable, file_mode
from .gl import RenderError


def _kill_and_unlink(proc: subprocess.Popen | None, tmp: str) -> None:
    """Stops ffmpeg and removes the temporary file (the finaliser of an unfinished video)."""
    if proc is not None and proc.poll() is None:
        proc.kill()
        proc.wait()
    if os.path.exists(tmp):
        os.unlink(tmp)


def check_video_path(path: Path | str) -> Path:
    """Returns path if it names an .mp4 file in a writable folder; raises ConfigError otherwise
    (the video is always H.264 in an MP4 container: a .avi, .gif or bare name would hold an MP4 under
    a name that says otherwise)."""
    from ..errors import ConfigError

    path = Path(path)
    if path.suffix.lower() != ".mp4":
        got = f"'{path.suffix}'" if path.suffix else "no extension"
        raise ConfigError(f"video {path}: videos are H.264 MP4 files; give a name ending in .mp4 (got {got})")
    return check_writable(path)


class Mp4Writer:
    """H.264 MP4 written through ffmpeg (imageio-ffmpeg's binary) to a temporary file; commit() renames."""

    def __init__(self, path: Path | str, width: int, height: int, fps: float, crf: int = 20):
        import imageio_ffmpeg

        self.path = check_video_path(path)
        self.frames = 0
        self._shape = (height, width, 3)
        fd, self._tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".part", dir=self.path.parent)
        os.close(fd)
        self._err = tempfile.TemporaryFile()
        rate = Fraction(fps).limit_denominator(1001)
        cmd = [
            imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-loglevel", "error", "-nostdin", "-y",
            "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{width}x{height}", "-framerate", str(rate), "-i", "-",
            "-an", "-c:v", "libx264", "-preset", "veryfast", "-crf", str(crf), "-pix_fmt", "yuv420p",
            "-movflags", "+faststart", "-f", "mp4", self._tmp,
        ]
        self._proc: subprocess.Popen | None = None
        self._final = weakref.finalize(self, _kill_and_unlink, None, self._tmp)
        try:
            # own session: a Ctrl-C meant for us must not make ffmpeg finish a half file itself
            self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                          stderr=self._err, start_new_session=True)
        except OSError as exc:
            self.abort()
            raise RenderError(f"cannot start ffmpeg: {exc}") from exc
        self._final.detach()
        self._final = weakref.finalize(self, _kill_and_unlink, self._proc, self._tmp)

    def _ffmpeg_error(self) -> str:
        self._err.seek(0)
        text = " ".join(self._err.read().decode(errors="replace").split())
        return text[-300:] or f"exit status {self._proc.returncode if self._proc else '?'}"

    def write(self, rgb: np.ndarray) -> None:
        """Appends one (height, width, 3) uint8 frame."""
        if rgb.shape != self._shape or rgb.dtype != np.uint8:
            self.abort()
            raise RenderError(f"video frame of shape {rgb.shape} {rgb.dtype}, expected {self._shape} uint8")
        try:
            self._proc.stdin.write(rgb.tobytes())
        except (BrokenPipeError, OSError, AttributeError) as exc:
            if self._proc is not None:
                self._proc.wait()
            msg = self._ffmpeg_error() if self._proc is not None else str(exc)
            self.abort()
            raise RenderError(f"ffmpeg failed writing {self.path}: {msg}") from exc
        self.frames += 1

    def commit(self) -> Path:
        """Finishes the file and renames it onto the requested path; returns that path."""
        if self._proc is None:
            raise RenderError(f"video {self.path} was already closed")
        try:
            self._proc.stdin.close()
        except OSError:
            pass
        rc = self._proc.wait()
        if rc != 0 or self.frames == 0:
            msg = self._ffmpeg_error() if rc else "no frames"
            self.abort()
            raise RenderError(f"ffmpeg failed writing {self.path}: {msg}")
        os.chmod(self._tmp, file_mode())  # mkstemp made it private; give it a normal file's mode
        os.replace(self._tmp, self.path)
        self._proc = None
        self._final.detach()
        self._err.close()
        return self.path

    def abort(self) -> None:
        """Stops ffmpeg and leaves no file behind (idempotent)."""
        if self._final.alive:
            self._final()
        self._proc = None
        if not self._err.closed:
            self._err.close()

    def __enter__(self) -> "Mp4Writer":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None and self._proc is not None:
            self.commit()
        else:
            self.abort()
