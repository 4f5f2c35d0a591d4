"""MuJoCo's interactive viewer showing a run with its fluid loads: `flyfish-mj view`.

`python -m mujoco.viewer` alone shows the robot falling: the buoyancy, hydro- and aerodynamic
loads come from flyfish_mj's passive callback. Here `simulate()` runs the scenario exactly as
`flyfish-mj simulate` does (callback, controller, events), and an observer copies each shown
state into the MjData of a passive viewer (`mujoco.viewer.launch_passive`) about 60 times per
simulated second, paced to the wall clock (`rate` x real time). One window lives across runs:
reset restarts the scenario in it. The overlay prints the video's values (time, phase, height,
speed, angle of attack, wings) and the throttle, the keys in a block at the lower left that fits
the 3D view of MuJoCo's default window (853 x 533 on a 1280 x 800 screen) with both UI panels
open; under the surface the view has the videos' water fog.

Keys (MuJoCo's own UI takes the letters and 0-6; these are free):
  Insert or 7   open the wings (to scenario.wing_angle)
  Delete or 8   fold the wings
  Up / Down     throttle +0.1 / -0.1 (the scenario's schedule may set it again)
  Home or 9     reset: the scenario from its start
"""

from __future__ import annotations

import json
import queue
import threading
import time
from pathlib import Path
from typing import Callable

import mujoco
import numpy as np

from ..errors import FlyfishError
from ..params import Params

# GLFW key codes (glfw.KEY_*): INSERT 260, DELETE 261, UP 265, DOWN 264, HOME 268, '7' 55 ... '9' 57
KEYS = {260: "open", 55: "open", 261: "fold", 56: "fold", 265: "throttle+", 264: "throttle-", 268: "reset",
        57: "reset"}
HELP = "Ins/7 open wings   Del/8 fold   Up/Down throttle   Home/9 reset"
# the same as a two-column block for the window's lower left corner: 853 x 533 (MuJoCo's window on
# a 1280 x 800 screen) with both UI panels open leaves a 3D view ~310 px wide, and HELP in one
# line (~560 px) would run under the right panel
HELP_KEYS = "Ins / 7\nDel / 8\nUp / Down\nHome / 9"
HELP_WHAT = "open wings\nfold wings\nthrottle +/- 0.1\nreset"
FPS = 60.0  # states shown per simulated second (times rate)
CLOSE_GRACE_S = 1.0  # after closing the window: GLFW's teardown on its own thread can crash an exiting process


class NoDisplayError(FlyfishError):
    """No window can be opened (no X display): exit code 2."""

    exit_code = 2


def check_display() -> None:
    """Raises NoDisplayError unless GLFW can open windows here (launch_passive would exit the
    process from C++ instead: "could not initialize GLFW")."""
    import glfw

    report = glfw.ERROR_REPORTING
    glfw.ERROR_REPORTING = "ignore"
    try:
        ok = glfw.init()
    finally:
        glfw.ERROR_REPORTING = report
    if not ok:
        raise NoDisplayError(
            "no display to open a window on (DISPLAY unset or its X server unreachable); on a headless "
            "machine run it under a virtual one: xvfb-run -a -s '-screen 0 1280x800x24' flyfish-mj view ...")


class _Reset(Exception):
    pass


class _Closed(Exception):
    pass


class _Overlay:
    """Feeds handle.set_texts from a helper thread: it waits until the viewer has drawn a frame
    (~0.1 s on a software rasteriser) and must not be called under handle.lock(), so the
    simulation hands it the latest values and never waits for the drawing."""

    def __init__(self, handle):
        self.latest: tuple[str, str] | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, args=(handle,), daemon=True)
        self._thread.start()

    def _loop(self, h) -> None:
        shown = None
        while not self._stop.is_set() and h.is_running():
            cur = self.latest
            if cur is not None and cur is not shown:
                h.set_texts([(None, mujoco.mjtGridPos.mjGRID_TOPLEFT, cur[0], cur[1]),
                             (None, mujoco.mjtGridPos.mjGRID_BOTTOMLEFT, HELP_KEYS, HELP_WHAT)])
                shown = cur
            else:
                time.sleep(0.02)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)


class ViewerObserver:
    """simulate() observer that shows the run in a passive viewer and applies the keys."""

    def __init__(self, handle, shown: mujoco.MjData, keys: queue.Queue, overlay: _Overlay, rate: float = 1.0,
                 say: Callable[[str], None] = print, trace: list | None = None):
        self.h, self.shown, self.keys, self.overlay = handle, shown, keys, overlay
        self.rate, self.say, self.trace = rate, say, trace

    def start(self, run) -> None:
        """Shows the start state."""
        self._every = max(1, int(round(1.0 / (FPS * run.params.sim.control_period))))  # ticks per frame
        self._t0, self._wall0 = run.t, time.perf_counter()
        self._show(run)

    def step(self, run) -> None:
        """Every 1/60 s of simulated time: applies the keys pressed, waits for the wall clock, shows."""
        if run.step % self._every:
            return
        self._keys(run)
        lag = self._wall0 + (run.t - self._t0) / self.rate - time.perf_counter()
        if lag > 0.0:
            time.sleep(lag)
        self._show(run)

    def event(self, run, t: float, name: str, text: str) -> None:
        """Prints the run's events."""
        self.say(f"view: {t:8.3f} s  {name:11s} {text}")

    def finish(self, run, result) -> None:
        """Shows the last state."""
        self._show(run)

    def _keys(self, run) -> None:
        ctl = run.controller
        while True:
            try:
                cmd = self.keys.get_nowait()
            except queue.Empty:
                return
            if cmd == "reset":
                self._note(run, cmd)
                raise _Reset
            if cmd == "open":
                ctl.open_wings(run.t, run.params.scenario.wing_angle)
            elif cmd == "fold":
                ctl.fold_wings(run.t, "key")
            else:
                ctl.throttle = float(np.clip(ctl.throttle + (0.1 if cmd == "throttle+" else -0.1), 0.0, 1.0))
            self._note(run, cmd)

    def _note(self, run, cmd: str) -> None:
        self.say(f"view: key {cmd} at t = {run.t:.3f} s (throttle {run.controller.throttle:.1f})")
        if self.trace is not None:
            self.trace.append({"wall": time.perf_counter(), "t": run.t, "key": cmd,
                               "throttle": run.controller.throttle})

    def _show(self, run) -> None:
        from .recorder import frame_info

        if not self.h.is_running():
            raise _Closed
        d, ix = run.data, run.ix
        run.place_rays()
        with self.h.lock():
            mujoco.mj_copyData(self.shown, run.model, d)
            scn = self.h.user_scn
            if scn is not None:  # water's fog while the eye is under the surface, as in the videos
                scn.flags[mujoco.mjtRndFlag.mjRND_FOG] = eye_under_water(self.h.cam, run)
        self.h.sync()
        labels, values = frame_info(run).text()
        self.overlay.latest = (labels + "\nthrottle", values + f"\n{run.controller.throttle:.1f}")
        if self.trace is not None:
            self.trace.append({"wall": time.perf_counter(), "t": run.t, "x": float(d.qpos[ix.root_qpos]),
                               "z": float(d.qpos[ix.root_qpos + 2]), "phase": run.controller.phase,
                               "throttle": run.controller.throttle,
                               "wing_deg": float(np.degrees(d.qpos[ix.wing_qpos[0]]))})


def eye_under_water(cam, run) -> bool:
    """Returns True when a free or tracking MjvCamera's eye is below the water surface under it
    (a tracking camera looks at the tracked body's centre of mass in the state shown: its own
    lookat is that of the last frame drawn, late on a slow display)."""
    el, az = np.radians(cam.elevation), np.radians(cam.azimuth)
    forward = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    tracking = int(cam.type) == int(mujoco.mjtCamera.mjCAMERA_TRACKING) and cam.trackbodyid >= 0
    target = run.data.subtree_com[cam.trackbodyid] if tracking else cam.lookat
    eye = np.asarray(target) - cam.distance * forward
    sea = getattr(run, "callback", None)
    surface = 0.0
    if sea is not None:
        from ..physics import layout as L
        from ..physics import waves as wv

        C = sea.C
        if int(C[L.C_WAVE_N]) > 0:
            surface = wv.elevation(C, int(C[L.C_WAVE_OFF]), int(C[L.C_WAVE_N]), float(eye[0]), float(eye[1]),
                                   float(run.t))
    return bool(eye[2] < surface)


def view(params: Params, rate: float = 1.0, loop: bool = False, show_ui: bool = True,
         exit_after: float | None = None, trace_path: Path | None = None,
         say: Callable[[str], None] = print) -> int:
    """Runs params' scenario in MuJoCo's viewer until the window closes; returns the runs started.

    exit_after: close the window after that many wall seconds (scripted checks); trace_path:
    write the states shown and the keys applied there as JSON."""
    check_display()
    import mujoco.viewer

    from ..sim.model import ROOT_BODY
    from ..sim.simulate import prepare, resolve, simulate

    model, shown = prepare(resolve(params))  # what the window draws; each run copies its state in
    keys: queue.Queue = queue.Queue()

    def on_key(key: int) -> None:  # on the viewer's thread: only queue it
        if key in KEYS:
            keys.put(KEYS[key])

    from .renderer import UNDERWATER_FOG_RGBA, UNDERWATER_VISIBILITY_M

    # the window's render context keeps the fog the model has when it opens (switched on per frame)
    model.vis.map.fogstart, model.vis.map.fogend = 0.0, UNDERWATER_VISIBILITY_M / max(float(model.stat.extent), 1e-9)
    model.vis.rgba.fog[:] = UNDERWATER_FOG_RGBA
    h = mujoco.viewer.launch_passive(model, shown, key_callback=on_key, show_left_ui=show_ui,
                                     show_right_ui=show_ui)
    with h.lock():
        h.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        h.cam.trackbodyid = model.body(ROOT_BODY).id
        h.cam.distance, h.cam.azimuth, h.cam.elevation = 2.0, 120.0, -15.0
    say("view: window open; " + HELP)
    overlay = _Overlay(h)
    timer = threading.Timer(exit_after, h.close) if exit_after else None
    if timer is not None:
        timer.daemon = True
        timer.start()
    trace: list | None = [] if trace_path is not None else None
    runs = 0
    try:
        while h.is_running():
            runs += 1
            try:
                res = simulate(params, observers=(ViewerObserver(h, shown, keys, overlay, rate, say, trace),))
            except _Reset:
                say("view: reset")
                continue
            except _Closed:
                break
            say(f"view: run {runs} {res.status}" + (f" ({res.message})" if res.message else ""))
            if loop:
                continue
            while h.is_running():  # the run is over: its last state stays until reset or close
                try:
                    if keys.get(timeout=0.1) == "reset":
                        say("view: reset")
                        if trace is not None:
                            trace.append({"wall": time.perf_counter(), "key": "reset"})
                        break
                except queue.Empty:
                    pass
    finally:
        if timer is not None:
            timer.cancel()
        overlay.stop()
        h.close()
        if trace_path is not None:
            Path(trace_path).write_text(json.dumps(trace))
        time.sleep(CLOSE_GRACE_S)
    return runs
