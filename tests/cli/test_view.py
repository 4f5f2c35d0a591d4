"""`flyfish-mj view` (video/viewer.py) headless, under Xvfb: the window opens, its frames are not
blank and change, the robot moves at real-time pace, the keys act; without a display, exit 2.

Needs Xvfb, xdotool and xwd (apt-get install xvfb xdotool x11-apps; .ci/run installs them).
Without them the test is skipped, except under CI (FLYFISH_CI=1), where it fails.
"""

from __future__ import annotations

import json
import os
import select
import shutil
import struct
import subprocess
import sys
import time

import numpy as np
import pytest

from flyfish_mj.cli import main

TOOLS = ("Xvfb", "xdotool", "xwd")
WINDOW = (slice(0, 500), slice(0, 800))  # GLFW opens its window at the screen's top left


@pytest.fixture(scope="module")
def display():
    missing = [t for t in TOOLS if shutil.which(t) is None]
    if missing:
        msg = f"{', '.join(missing)} not installed (apt-get install xvfb xdotool x11-apps)"
        if os.environ.get("FLYFISH_CI") == "1":
            pytest.fail(msg)
        pytest.skip(msg)
    r, w = os.pipe()
    xvfb = subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
                            pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    number = b""
    try:
        while not number.endswith(b"\n"):
            ready, _, _ = select.select([r], [], [], 10.0)
            assert ready, "Xvfb did not start"
            chunk = os.read(r, 16)
            assert chunk, "Xvfb exited"
            number += chunk
        yield f":{int(number)}"
    finally:
        os.close(r)
        xvfb.terminate()
        xvfb.wait(timeout=10)


def screenshot(disp: str) -> np.ndarray:
    """Returns the (H, W, 3) uint8 RGB picture of the X screen (xwd -root, 24/32-bit TrueColor)."""
    d = subprocess.run(["xwd", "-root", "-silent", "-display", disp], check=True, capture_output=True).stdout
    h = struct.unpack(">25I", d[:100])
    header, w, hgt, bpp, bpl, byte_order, ncolors = h[0], h[4], h[5], h[11], h[12], h[7], h[19]
    k = bpp // 8
    px = np.frombuffer(d, np.uint8, count=bpl * hgt, offset=header + 12 * ncolors).reshape(hgt, bpl)
    p = px[:, :w * k].reshape(hgt, w, k)
    return np.ascontiguousarray(p[..., [2, 1, 0]] if byte_order == 0 else p[..., [k - 3, k - 2, k - 1]])


def _changed(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.mean(np.abs(a[WINDOW].astype(int) - b[WINDOW].astype(int)).sum(axis=2) > 30))


def _changes(display: str, ref: np.ndarray, timeout: float = 5.0) -> float:
    """The largest change from `ref` seen within `timeout` s: frames come slowly on a loaded machine."""
    deadline, best = time.monotonic() + timeout, 0.0
    while time.monotonic() < deadline and best <= 0.002:
        time.sleep(0.2)
        best = max(best, _changed(ref, screenshot(display)))
    return best


def test_view_opens_draws_moves_and_obeys_the_keys(display, tmp_path):
    trace = tmp_path / "trace.json"
    env = {**os.environ, "DISPLAY": display}
    # quarter real time: a glide lasts about 7 s, so the keys land within the first run even when a loaded
    # machine brings the window up late (at half real time the fold key once came 6 ticks before the loop restart)
    cmd = [sys.executable, "-m", "flyfish_mj.cli", "view", "--no-ui", "--loop", "--rate", "0.25", "--exit-after", "15",
           "--trace", str(trace)]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline, first = time.monotonic() + 15.0, None
        while time.monotonic() < deadline:  # the first frames take a moment on a software rasteriser
            assert proc.poll() is None, proc.communicate()
            shot = screenshot(display)
            if np.mean(shot[WINDOW].sum(axis=2) > 60) > 0.5:  # the scene, not black nor "LOADING..."
                first = shot
                break
            time.sleep(0.2)
        assert first is not None, "the window stayed blank"
        # the first change may be the camera turning to track the robot, before the run starts
        # (a second or more on a loaded machine): wait for a second one, the run moving it
        assert _changes(display, first) > 0.002
        assert _changes(display, screenshot(display), timeout=10.0) > 0.002  # the robot moved, the overlay's time changed
        time.sleep(1.0)  # let it glide a while (0.25 s simulated) before the keys
        wid = subprocess.run(["xdotool", "search", "--name", "MuJoCo"], env=env, capture_output=True,
                             text=True).stdout.split()
        assert wid, "no MuJoCo window"
        subprocess.run(["xdotool", "windowfocus", "--sync", wid[0]], env=env, check=True, timeout=10)
        subprocess.run(["xdotool", "key", "Up", "Up"], env=env, check=True)
        time.sleep(0.3)
        subprocess.run(["xdotool", "key", "Delete"], env=env, check=True)
        time.sleep(1.2)  # 0.3 s simulated for the syringes to fold the wings
        folded = screenshot(display)
        subprocess.run(["xdotool", "key", "Home"], env=env, check=True)
        time.sleep(0.4)
        subprocess.run(["xdotool", "key", "Insert"], env=env, check=True)
        assert _changes(display, folded) > 0.002
        out, err = proc.communicate(timeout=45)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert "view: window open" in out and "wings folding (key)" in out and "view: reset" in out, out
    rows = json.loads(trace.read_text())
    keys = [r["key"] for r in rows if "key" in r]
    assert keys.count("throttle+") == 2 and {"fold", "reset", "open"} <= set(keys), keys
    assert [r["throttle"] for r in rows if r.get("key") == "throttle+"] == pytest.approx([0.1, 0.2])
    states = [r for r in rows if "x" in r]
    t = np.array([r["t"] for r in states])
    k = int(np.argmax(np.diff(t) < 0)) + 1  # the first restart (the reset key or the loop)
    x, wall = np.array([r["x"] for r in states[:k]]), np.array([r["wall"] for r in states[:k]])
    span = t[k - 1] - t[0]
    assert span > 0.2, span  # long enough to see it move, however slowly the window came up
    assert (x[-1] - x[0]) / span > 4.0  # the robot glides off (from 10 m/s) on the fluid loads
    slope = np.polyfit(t[:k], wall, 1)[0]
    assert 3.2 < slope < 4.8, slope  # wall seconds per simulated second at --rate 0.25 (a loaded machine lags, then catches up)
    i_fold = next(i for i, r in enumerate(rows) if r.get("key") == "fold")
    after = []
    for r in rows[i_fold + 1:]:
        if "key" in r or (after and r["t"] < after[-1][0]):
            break  # up to the next key or restart
        after.append((r["t"], r["wing_deg"]))
    assert len(after) > 10 and min(w for _, w in after) < after[0][1] - 20.0, after  # the fold key folds


def test_view_without_a_display_exits_2(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", "--exit-after", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no display" in err and "xvfb-run" in err, err


def test_the_overlay_and_the_keys_fit_the_default_window_with_both_panels():
    # MuJoCo's window on a 1280 x 800 screen is 853 x 533; with both UI panels open its 3D view is
    # ~313 px wide, ~36 characters of the 100 % font (8-9 px each, measured on a screenshot under
    # Xvfb): the overlay's columns and the keys' block must fit in it (the one-line help of 64
    # characters ran under the right panel)
    from flyfish_mj.video.renderer import FrameInfo
    from flyfish_mj.video.viewer import HELP_KEYS, HELP_WHAT

    def width(labels: str, values: str) -> int:  # two columns, each as wide as its longest line, + a gap
        return max(map(len, labels.splitlines())) + max(map(len, values.splitlines())) + 2

    assert len(HELP_KEYS.splitlines()) == len(HELP_WHAT.splitlines()) == 4
    assert width(HELP_KEYS, HELP_WHAT) <= 30
    labels, values = FrameInfo(t=19.996, phase="under water (wet 100%)", speed=10.0, alpha=-0.3,
                               wings=(1.57, 1.57), slowmo=1.0, height=-12.34).text()
    assert width(labels + "\nthrottle", values + "\n1.0") <= 36


def test_the_view_fogs_only_while_its_eye_is_under_the_surface():
    # the tracking camera 2 m behind the CG and 15 deg above it: its eye is 0.52 m above the CG
    from types import SimpleNamespace

    import mujoco

    from flyfish_mj.video.viewer import eye_under_water

    cam = mujoco.MjvCamera()
    cam.type, cam.trackbodyid = mujoco.mjtCamera.mjCAMERA_TRACKING, 1
    cam.distance, cam.azimuth, cam.elevation = 2.0, 120.0, -15.0
    cam.lookat[:] = (0.0, 0.0, 5.0)  # the last frame's, stale: not what decides

    def run(z):
        return SimpleNamespace(data=SimpleNamespace(subtree_com=np.array([[0.0, 0.0, 0.0], [3.0, 0.0, z]])),
                               callback=None, t=0.0)

    rise = 2.0 * np.sin(np.radians(15.0))
    assert eye_under_water(cam, run(-rise - 0.01)) and not eye_under_water(cam, run(-rise + 0.01))
    assert not eye_under_water(cam, run(1.0))
