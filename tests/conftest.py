"""Shared test setup: offscreen rendering through EGL with a private shader cache."""

import os
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("MESA_SHADER_CACHE_DIR", os.path.join(tempfile.gettempdir(), "flyfish_mj_mesa_cache"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import signal  # noqa: E402

import pytest  # noqa: E402


@pytest.fixture(autouse=True)
def _signal_handlers_restored():
    """Puts SIGINT's and SIGTERM's handlers back after each test: a logger a test leaves open
    keeps its handlers (they close its file), which would change how a later test's run stops."""
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    for s, h in saved.items():
        if signal.getsignal(s) is not h:
            signal.signal(s, h)
