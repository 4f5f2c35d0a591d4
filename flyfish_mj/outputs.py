"""Writing outputs atomically: a half-written file never appears under the name a user asked for."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Iterator

from .errors import ConfigError


def cache_root() -> Path:
    """Returns the folder the compiled and generated kernels are cached under: $FLYFISH_MJ_CACHE, else
    $XDG_CACHE_HOME/flyfish_mj, else ~/.cache/flyfish_mj."""
    return Path(os.environ.get("FLYFISH_MJ_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "flyfish_mj"))


def write_if_changed(path: Path, text: str) -> None:
    """Writes text to path atomically (a temporary file renamed onto it), leaving the file alone
    where it already holds text (generated sources: their mtime decides what compilers rebuild)."""
    if path.is_file() and path.read_text() == text:
        return
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def folder_writable(folder: Path) -> bool:
    """Returns True if folder exists or can be made, and a file can be created in it."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".probe-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
        return True
    except OSError:
        return False


def file_mode() -> int:
    """Returns the mode a plain new file gets under this process's umask (mkstemp's are 0600)."""
    try:  # Linux: read it without changing it (os.umask's set-and-restore races other threads)
        with open("/proc/self/status") as f:
            umask = next(int(line.split()[1], 8) for line in f if line.startswith("Umask:"))
    except (OSError, StopIteration, ValueError, IndexError):
        umask = os.umask(0)
        os.umask(umask)
    return 0o666 & ~umask


def check_writable(path: Path | str) -> Path:
    """Returns path if its folder exists and is writable; raises ConfigError otherwise."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise ConfigError(f"output path {path} is a folder; give a file name")
    if not parent.is_dir():
        raise ConfigError(f"output folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise ConfigError(f"output folder {parent} is not writable")
    try:  # what access() cannot tell (root, read-only or virtual file systems such as /proc): make a file
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".probe", dir=parent)
    except OSError as exc:
        raise ConfigError(f"cannot write files in output folder {parent}: {exc.strerror}") from None
    os.close(fd)
    os.unlink(probe)
    return path


@contextlib.contextmanager
def atomic_path(path: Path | str, suffix: str = "") -> Iterator[Path]:
    """Yields a temporary path beside `path`; renames it onto `path` only if the block succeeds."""
    path = check_writable(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix or ".part", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        if tmp_path.exists():
            os.chmod(tmp_path, file_mode())  # as `open` would have made it, not private
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def write_text_atomic(path: Path | str, text: str) -> None:
    """Writes text to path atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_bytes_atomic(path: Path | str, data: bytes) -> None:
    """Writes bytes to path atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
