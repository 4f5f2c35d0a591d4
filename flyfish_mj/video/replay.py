"""`flyfish-mj render RUN.mcap --out VIDEO.mp4`: re-render a logged run, and the render benchmark.

The run's /mujoco/qpos samples (flyfish_mj.mcap.reader.read_run) are interpolated to the frame times
(hinges linearly, the free joint's quaternion along the geodesic via mj_differentiatePos /
mj_integratePos), set into MjData, mj_forward, rendered; the model is rebuilt from the logged
parameters. The overlay's phase, speed and alpha come from the logged /state, the height from qpos.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from ..errors import ConfigError
from ..sim.model import indices
from ..params import Params
from .renderer import FrameInfo, SceneRenderer
from .mp4 import Mp4Writer, check_video_path
from .recorder import check_video_options, frame_count


def read_qpos(path: Path | str):
    """Returns (t (n,) s, qpos (n, nq), RunLog) of an MCAP log; raises ConfigError if unusable."""
    from ..mcap.reader import read_run  # raises ConfigError for a missing, foreign or corrupt file

    run = read_run(path)
    ch = run.channels.get("/mujoco/qpos", {})
    t, q = ch.get("t"), ch.get("qpos")
    if t is None or q is None or len(t) == 0:
        raise ConfigError(f"{path} has no /mujoco/qpos samples to render")
    q = np.asarray(q, float)
    if q.ndim != 2:
        raise ConfigError(f"{path}: /mujoco/qpos samples have differing lengths")
    order = np.argsort(np.asarray(t, float), kind="stable")
    return np.asarray(t, float)[order], q[order], run


def _params_of(run) -> Params:
    """Returns the run's parameters as logged (defaults where the log has none)."""
    try:
        return Params().replace(**run.params) if run.params else Params()
    except Exception as exc:  # noqa: BLE001  (a log from another version: say what failed)
        raise ConfigError(f"{run.path}: its logged parameters do not load here: {exc}") from exc


def _state_info(run, slowmo: float):
    """Returns f(t) -> FrameInfo from the logged /state (None fields where it was not logged)."""
    st = run.channels.get("/state", {})
    ts = np.asarray(st.get("t", []), float)

    def num(key, scale=1.0):
        v = st.get(key)
        return None if v is None or len(v) != len(ts) else np.asarray(v, float) * scale

    speed, alpha = num("speed"), num("alpha_deg", math.pi / 180.0)
    wet, phase = num("wet_fraction"), st.get("phase")

    def info(t: float, wings: tuple[float, float], height: float | None = None) -> FrameInfo:
        if len(ts) == 0:
            return FrameInfo(t=t, wings=wings, slowmo=slowmo, height=height)
        i = max(int(np.searchsorted(ts, t + 1e-9, side="right")) - 1, 0)
        ph = None if phase is None or len(phase) != len(ts) else str(phase[i])
        if ph is not None and wet is not None and wet[i] > 0.005:
            ph += f" (wet {100 * wet[i]:.0f}%)"
        lerp = (lambda a: float(np.interp(t, ts, a))) if len(ts) > 1 else (lambda a: float(a[0]))
        return FrameInfo(t=t, phase=ph, speed=None if speed is None else lerp(speed),
                         alpha=None if alpha is None else lerp(alpha), wings=wings, slowmo=slowmo, height=height)

    return info


class QposTrack:
    """qpos(t) by interpolation between logged samples, held constant outside them."""

    def __init__(self, model: mujoco.MjModel, t: np.ndarray, qpos: np.ndarray):
        if qpos.ndim != 2 or qpos.shape[1] != model.nq:
            raise ConfigError(f"logged qpos has {qpos.shape[-1]} values, the model has nq = {model.nq}")
        self.model, self.t, self.q = model, t, qpos
        self._v = np.zeros(model.nv)

    def at(self, t: float, out: np.ndarray) -> None:
        """Writes qpos at time t into out."""
        i = int(np.searchsorted(self.t, t, side="right")) - 1
        if i < 0 or i >= len(self.t) - 1 or self.t[i + 1] <= self.t[i]:
            out[:] = self.q[min(max(i, 0), len(self.t) - 1)]
            return
        a = (t - self.t[i]) / (self.t[i + 1] - self.t[i])
        mujoco.mj_differentiatePos(self.model, self._v, 1.0, self.q[i], self.q[i + 1])
        out[:] = self.q[i]
        mujoco.mj_integratePos(self.model, out, self._v, a)


def render_mcap(mcap: Path | str, out: Path | str, camera: str = "track", width: int = 640, height: int = 480,
                fps: float = 30.0, slowmo: float = 1.0, on_truncated=None) -> int:
    """Renders a logged run to an MP4 (frame i at t0 + i / (fps * slowmo)); returns the frame count.

    A truncated log (a killed run's .part) renders up to its last complete record; on_truncated,
    if given, is called first with RunLog.truncation."""
    check_video_options(camera, width, height, fps, slowmo)
    check_video_path(out)
    t, q, run = read_qpos(mcap)
    if run.truncation is not None and on_truncated is not None:
        on_truncated(run.truncation)
    from ..sim.simulate import prepare

    model, data = prepare(_params_of(run))
    ix = indices(model)
    track = QposTrack(model, t, q)
    info = _state_info(run, slowmo)
    n = frame_count(float(t[-1]), fps, slowmo, float(t[0]))
    with SceneRenderer(model, width, height, camera) as r, Mp4Writer(out, width, height, fps) as w:
        for i in range(n):
            ti = float(t[0]) + i / (fps * slowmo)
            track.at(ti, data.qpos)
            mujoco.mj_forward(model, data)
            wings = (float(data.qpos[ix.wing_qpos[0]]), float(data.qpos[ix.wing_qpos[1]]))
            w.write(r.render(data, info(ti, wings, float(data.qpos[ix.root_qpos + 2]))))
    return n
