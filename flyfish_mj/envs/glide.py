"""`flyfish_mj/Glide-v0` and `flyfish_mj/Escape-v0`: the paper-mode glide as control problems.

Both start at the exit instant of the paper's experiments (scenario.kind "glide": the robot
pitched at the exit angle with its lowest point at the surface, moving along its body axis at
the exit speed, motor off, wings open at the start opening); exit angle and speed are drawn
uniformly from the ranges given to the constructor or to reset(options=...) (a number fixes it).
Spaces, actuator limits, the envelope and the residual mode: envs/base.py; the randomisation
factors (a sea, wind, the robot's mass and CG, ...): envs/domain.py. The tasks are the registry's
glide and escape (sim/tasks), with the policy in command.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..params import Params
from .base import EXIT_SPEED_MAX, Episodes, FlyfishEnv, FlyfishVectorEnv, command_to_action


def _range(name: str, value, lo: float, hi: float) -> tuple[float, float]:
    """Returns a validated (low, high) range from a number or a pair (of real numbers: not a
    bool or a string)."""
    arr = None
    if not isinstance(value, (str, bytes, bool, np.bool_)):
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError):
            arr = None
    if arr is None or arr.dtype.kind not in "fiu" or arr.shape not in ((), (2,)):
        raise ValueError(f"{name} must be a number or a (low, high) pair within {lo:g} .. {hi:g}, got {value!r}")
    a, b = (float(arr), float(arr)) if arr.shape == () else (float(arr[0]), float(arr[1]))
    if not (math.isfinite(a) and math.isfinite(b) and lo <= a <= b <= hi):
        raise ValueError(f"{name} = {value!r} is not allowed: low <= high within {lo:g} .. {hi:g}")
    return a, b


# deg, m/s, deg; the exit speed within the envelope (base.EXIT_SPEED_MAX)
LIMITS = {"exit_angle_deg": (1.0, 89.0), "exit_speed": (1.0, EXIT_SPEED_MAX), "initial_wing_deg": (0.0, 90.0)}


class GlideEpisodes(Episodes):
    """Glide-v0's episodes (GlideEnv's docstring)."""

    task_options = ("exit_angle_deg", "exit_speed", "initial_wing_deg")
    scenario_keys = ("ground_effect", "wave_phase")
    set_by = {"duration": "max_episode_s", "discharge_angle": "exit_angle_deg", "speed": "exit_speed",
              "wing_angle": "initial_wing_deg"}
    task_kind = "glide"
    quiet_after_tick = True  # the glide end: a crossing, set by the engine's numpy part of a tick

    def __init__(self, n: int, *, exit_angle_deg=(25.0, 45.0), exit_speed=(9.0, 11.0), initial_wing_deg=90.0,
                 max_episode_s: float = 5.0, **kwargs):
        given = {"exit_angle_deg": exit_angle_deg, "exit_speed": exit_speed, "initial_wing_deg": initial_wing_deg}
        self.ranges = {k: _range(k, v, *LIMITS[k]) for k, v in given.items()}
        super().__init__(n, max_episode_s=max_episode_s, **kwargs)
        f = self.factors
        sea = (f["sea_hs"] is not None and f["sea_hs"][1] > 0.0) or self.params.waves.kind != "none"
        if self.params.scenario.wave_phase != "none" and not sea:
            raise ValueError(f"scenario.wave_phase = {self.params.scenario.wave_phase!r} has no effect in still "
                             "water: give sea_hs > 0 (or params with waves)")

    def _init_task(self, n: int) -> None:
        self.start = [dict() for _ in range(n)]
        self.origin = np.zeros((n, 2))
        self.d = np.zeros(n)

    def _draw(self, i: int, options: dict[str, Any]) -> dict[str, float]:
        out = {}
        rng = self.rng[i]
        for key, (lo, hi) in self.ranges.items():  # in a fixed order: the same seed, the same start
            if key in options:
                lo, hi = _range(key, options[key], *LIMITS[key])
            out[key] = float(rng.uniform(lo, hi)) if hi > lo else lo
        return out

    def _episode_params(self, i: int, options: dict[str, Any]) -> Params:
        st = self.start[i] = self._draw(i, options)
        return self.params.replace(**{
            "scenario.kind": self.task_kind, "scenario.discharge_angle": st["exit_angle_deg"],
            "scenario.speed": st["exit_speed"], "scenario.wing_angle": st["initial_wing_deg"],
            "scenario.fold_at_apex": False, "scenario.fold_time": -1.0, "scenario.duration": self.max_episode_s})

    def _start_task(self, sel: np.ndarray):
        met = self.w.task.met
        for i in np.flatnonzero(sel):
            self.origin[i] = met.start[i, :2]
            self.d[i] = self.distance(int(i))
        return None

    def distance(self, i: int) -> float:
        """Returns slot i's horizontal distance (m) of the CG from the origin, the glide end's once reached."""
        met = self.w.task.met
        xy = met.glide_xy[i] if not math.isnan(met.glide_end_t[i]) else self.w.com[i, :2]
        return float(math.hypot(xy[0] - self.origin[i, 0], xy[1] - self.origin[i, 1]))

    def _after_tick(self, active: np.ndarray) -> np.ndarray:
        return active & ~np.isnan(self.w.task.met.glide_end_t)

    def _rewards(self, sel: np.ndarray, last: np.ndarray, diverged: np.ndarray) -> np.ndarray:
        r = np.zeros(self.n)
        for i in np.flatnonzero(sel & ~diverged):  # diverged: the state is not the robot's any more: no reward
            d = self.distance(int(i))
            r[i], self.d[i] = d - self.d[i], d
        return r

    def _task_info(self, i: int) -> dict[str, Any]:
        return {"distance_m": float(self.d[i]), "exit_angle_deg": self.start[i]["exit_angle_deg"],
                "exit_speed_mps": self.start[i]["exit_speed"]}

    def reference_action(self, i: int, full=None) -> np.ndarray:
        """Returns the open-loop command: the wings held at the start opening, the fins level
        (the paper's glides; with an exit at 35 deg and 10 m/s, E1's 11.01 m)."""
        return command_to_action(self.start[i]["initial_wing_deg"], 0.0)


class EscapeEpisodes(GlideEpisodes):
    """Escape-v0's episodes (EscapeEnv's docstring)."""

    task_kind = "escape"

    def __init__(self, n: int, *, exit_angle_deg=(10.0, 35.0), exit_speed=(9.0, 11.0), initial_wing_deg=90.0,
                 max_episode_s: float = 6.0, **kwargs):
        super().__init__(n, exit_angle_deg=exit_angle_deg, exit_speed=exit_speed, initial_wing_deg=initial_wing_deg,
                         max_episode_s=max_episode_s, **kwargs)

    def _init_task(self, n: int) -> None:
        super()._init_task(n)
        self.apex_height = np.zeros(n)
        self.ballistic = np.zeros(n)

    def _start_task(self, sel: np.ndarray):
        w = self.w
        # the open-loop glide to the apex (a crossing: the engine's numpy part of a tick sets apex_now)
        at_apex = w.advance(sel, 1 << 40, lambda m: m & w.apex_now)
        late = sel & ~at_apex
        if late.any():
            i = int(np.flatnonzero(late)[0])
            raise RuntimeError(f"the glide from {self.start[i]['exit_angle_deg']:g} deg reached no apex "
                               f"within {self.max_episode_s:g} s")
        met = w.task.met
        for i in np.flatnonzero(sel):
            self.origin[i] = met.apex_xy[i]
            self.d[i] = 0.0  # the sliver flown past the apex within its tick counts in the first step
            v = met.prev.vel[i]  # the CG's velocity at the tick after the apex
            g = w.params[i].environment.gravity
            self.apex_height[i] = float(met.apex[i])
            self.ballistic[i] = float(math.hypot(float(v[0]), float(v[1]))
                                      * math.sqrt(2.0 * max(float(self.apex_height[i]), 0.0) / g))
        return None

    def _rewards(self, sel: np.ndarray, last: np.ndarray, diverged: np.ndarray) -> np.ndarray:
        return -super()._rewards(sel, last, diverged)

    def _task_info(self, i: int) -> dict[str, Any]:
        return {"post_apex_distance_m": float(self.d[i]), "apex_height_m": float(self.apex_height[i]),
                "ballistic_distance_m": float(self.ballistic[i]), "exit_angle_deg": self.start[i]["exit_angle_deg"],
                "exit_speed_mps": self.start[i]["exit_speed"]}

    def reference_action(self, i: int, full=None) -> np.ndarray:
        """Returns the open-loop command: fold the wings at the apex, fins level (the paper's E3)."""
        return command_to_action(0.0, 0.0)


class GlideEnv(FlyfishEnv):
    """Fly as far as possible from the exit: wings and pelvic fins, motor off.

    Start: the paper-mode exit at exit_angle_deg (deg, default drawn from 25..45, within 1..89)
    and exit_speed (m/s, default 9..11, within 1..15), wings open at initial_wing_deg (default 90;
    syringes at rest at that volume). Reward: the horizontal distance the CG gains from its start
    each step, so the return is the glide distance (metric glide_distance_m: until the CG first
    comes back down to its start height, found between ticks on the cubic through the ticks).
    Terminated then (or on divergence, or at a limit of the envelope); truncated at max_episode_s
    (default 5 s). Reference command (residual mode): the open loop, wings held at
    initial_wing_deg, fins level. info: distance_m, exit_angle_deg, exit_speed_mps, and at the end
    metrics (the run's simulate metrics), events, status. reset options: exit_angle_deg,
    exit_speed, initial_wing_deg (a number or a range), the randomisation factors, observers.
    params: scenario.ground_effect and (in waves) scenario.wave_phase are read; the exit comes
    from the arguments above.
    """

    episodes_cls = GlideEpisodes

    @property
    def start(self) -> dict[str, float]:
        """Returns this episode's exit: exit_angle_deg, exit_speed, initial_wing_deg."""
        return self.core.start[0]


class EscapeEnv(GlideEnv):
    """From the apex of a glide, get back to the water in the shortest horizontal distance (the
    paper's E3, fold at the apex, as a control problem: the registry's escape task).

    reset flies the paper-mode glide open loop (wings at initial_wing_deg, default 90; pelvic
    fins level) from an exit at exit_angle_deg (default 10..35) and exit_speed (default 9..11)
    to its apex — where the CG stops rising — and hands over there. Reward: minus the horizontal
    distance the CG moves away from the apex each step, so the return is minus the post-apex
    distance (metric post_apex_distance_m: apex to where the CG first comes back down to its
    start height). Terminated then (or on divergence); truncated at max_episode_s (simulated
    time from the exit, default 6 s). info adds apex_height_m (above the start height),
    ballistic_distance_m (the drag- and lift-free fall from the apex at its horizontal speed:
    v sqrt(2 h / g)) and post_apex_distance_m so far. Folding at the apex is the action
    command_to_action(0, 0): the reference command of the residual mode.
    """

    episodes_cls = EscapeEpisodes


class GlideVectorEnv(FlyfishVectorEnv):
    """Glide-v0 as one batch: gymnasium.make_vec("flyfish_mj/Glide-v0", num_envs=N,
    vectorization_mode="vector_entry_point") (envs/base.py's FlyfishVectorEnv; the env's
    arguments as GlideEnv's)."""

    episodes_cls = GlideEpisodes
    env_cls = GlideEnv


class EscapeVectorEnv(FlyfishVectorEnv):
    """Escape-v0 as one batch (see GlideVectorEnv; the arguments as EscapeEnv's)."""

    episodes_cls = EscapeEpisodes
    env_cls = EscapeEnv
