"""`flyfish_mj/Mission-v0`: from submerged rest, swim, exit, glide and re-enter, N times, on as
little battery energy as possible. Spaces and actuator limits: envs/base.py (the action's fifth
component is the throttle).

What counts as a hop (HopCounter; the thresholds from the physics, hop_thresholds):

- it starts from the water: the hull at least SUBMERGED_WET (half) under water since the last
  hop (the robot starts submerged);
- the whole robot leaves the water: its lowest point (any part: hull, fins, wings, propeller)
  above the local surface (clearance > 0), and it is a flight until that clearance is back at 0
  (the first contact);
- the CG rises at least h_min above the surface under it, h_min = the robot's reach: the largest
  distance from the CG to any point of the robot with the wings open (sim.model.robot_reach:
  0.237 m, a wing tip). Higher than that no attitude leaves any part in the water, so a hop is a
  flight, not the tail dragging through the surface with the nose up;
- it lasts at least t_min = sqrt(2 h_min / g) = 0.22 s from leaving the water to the first
  contact: the time a body dropped from h_min takes to fall to the surface. Lift only lengthens
  the fall, so any flight that really reached h_min lasts that long; a shorter one did not fly
  (the wings and fins can pull the robot down faster, which is not a hop either).

A flight that misses either threshold is not a hop, and the next one must start from the water
again. After the N-th hop's first contact the episode runs on through the re-entry — until the
hull is half under water again or ENTRY_WINDOW_S (0.15 s, the window the simulator watches the
entry's peak loads in) has passed — and then terminates.

These are plain functions of per-tick values (clearance, the CG's height above the surface, the
hull's wet fraction, the throttle), written once over arrays (HopCounters: every episode of a
batch; HopCounter: one).
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from ..params import Params
from ..physics import layout as L
from ..sim.controllers import pitch_command
from ..sim.engine import ENTRY_WINDOW_S
from .base import DEPTH_RANGE, Episodes, FlyfishEnv, FlyfishVectorEnv, command_to_action, observation_layout

SUBMERGED_WET = 0.5  # hull wet fraction a hop must start from (a new dive), and that ends a re-entry
MIN_ENERGY_J = 1.0  # J: the ratio's floor on the energy (no division by zero at rest)
START_DEPTH_MAX = DEPTH_RANGE - 0.5  # m: the start within the pressure sensor's range


@functools.lru_cache(maxsize=16)
def _thresholds(arm: float, spacing: float, cg_shift: float, gravity: float) -> tuple[float, float]:
    import mujoco

    from ..sim.model import indices, robot_reach
    from ..sim.scenarios import initial_state
    from ..sim.simulation import model_for, resolve

    p = resolve(Params().replace(**{"robot.wing_arm_length": arm, "robot.wing_root_spacing": spacing,
                                    "robot.cg_shift": cg_shift, "environment.gravity": gravity,
                                    "scenario.wing_angle": 90.0}))
    _, model = model_for(p)
    data = mujoco.MjData(model)
    initial_state(model, data, p, indices(model))  # the paper-mode start: wings open at 90 deg
    h = robot_reach(model, data)
    return h, math.sqrt(2.0 * h / gravity)


def hop_thresholds(params: Params) -> tuple[float, float]:
    """Returns (h_min m, t_min s) of a hop for the robot of params: its reach with the wings open
    and the fall time from there, sqrt(2 h_min / g) (module docstring)."""
    r = params.robot
    return _thresholds(r.wing_arm_length, r.wing_root_spacing, r.cg_shift, params.environment.gravity)


class HopCounters:
    """Counts the hops of n missions tick by tick (module docstring); h_min m, t_min s (per mission)."""

    def __init__(self, n: int, h_min, t_min):
        self.h_min = np.broadcast_to(np.asarray(h_min, float), (n,)).copy()
        self.t_min = np.broadcast_to(np.asarray(t_min, float), (n,)).copy()
        self.armed = np.ones(n, bool)  # the hull has been half under water since the last flight (starts submerged)
        self.airborne = np.zeros(n, bool)  # the whole robot is out of the water
        self.t_exit = np.zeros(n)
        self.peak = np.zeros(n)  # the flight's highest CG height above the surface, m
        self.hops = np.zeros(n, np.int64)
        self.heights: list[list[float]] = [[] for _ in range(n)]  # each hop's peak CG height above the surface, m
        self.air_times: list[list[float]] = [[] for _ in range(n)]  # each hop's time out of the water, s
        self.t_contact = np.full(n, np.nan)  # the last hop's first contact (NaN: none yet)

    def reset(self, i: int) -> None:
        """Starts mission i's count (submerged)."""
        self.armed[i], self.airborne[i], self.t_exit[i], self.peak[i], self.hops[i] = True, False, 0.0, 0.0, 0
        self.heights[i], self.air_times[i], self.t_contact[i] = [], [], np.nan

    def tick(self, sel: np.ndarray, t, clearance, cg_height, wet) -> np.ndarray:
        """Follows one control tick of missions sel (time s, the lowest point's clearance m, the
        CG's height above the surface m, the hull's wet fraction; arrays); returns where a hop is
        completed at this tick (its first contact with the water)."""
        air = sel & self.airborne
        self.peak = np.where(air & (cg_height > self.peak), cg_height, self.peak)
        land = air & ~(clearance > 0.0)
        self.airborne[land] = False
        flown = t - self.t_exit
        hop = land & (self.peak >= self.h_min) & (flown >= self.t_min)
        for i in np.flatnonzero(hop):
            self.hops[i] += 1
            self.heights[i].append(float(self.peak[i]))
            self.air_times[i].append(float(flown[i]))
            self.t_contact[i] = t[i]
        ground = sel & ~air
        self.armed |= ground & (wet >= SUBMERGED_WET)
        leave = ground & self.armed & (clearance > 0.0)
        self.airborne[leave], self.armed[leave] = True, False
        self.t_exit[leave], self.peak[leave] = t[leave], cg_height[leave]
        return hop

    def reentered(self, t, wet) -> np.ndarray:
        """Returns where the last hop's re-entry is over: the hull half under water, or
        ENTRY_WINDOW_S after its first contact."""
        with np.errstate(invalid="ignore"):
            return ~np.isnan(self.t_contact) & ~self.airborne & (
                (wet >= SUBMERGED_WET) | (t - self.t_contact >= ENTRY_WINDOW_S - 1e-9))


class HopCounter:
    """One mission's hop counter (HopCounters with one row): tick(t, clearance, cg_height, wet)
    returns True at the tick a hop is completed; hops, heights, air_times as it goes."""

    def __init__(self, h_min: float, t_min: float):
        self.h_min, self.t_min = float(h_min), float(t_min)
        self._c = HopCounters(1, h_min, t_min)
        self._one = np.ones(1, bool)

    def tick(self, t: float, clearance: float, cg_height: float, wet: float) -> bool:
        """Follows one control tick (see HopCounters.tick); returns True when a hop is completed."""
        a = lambda v: np.array([float(v)])  # noqa: E731
        return bool(self._c.tick(self._one, a(t), a(clearance), a(cg_height), a(wet))[0])

    def reentered(self, t: float, wet: float) -> bool:
        """Returns True once the last hop's re-entry is over."""
        return bool(self._c.reentered(np.array([float(t)]), np.array([float(wet)]))[0])

    @property
    def hops(self) -> int:
        return int(self._c.hops[0])

    @property
    def heights(self) -> list[float]:
        return list(self._c.heights[0])

    @property
    def air_times(self) -> list[float]:
        return list(self._c.air_times[0])

    @property
    def airborne(self) -> bool:
        return bool(self._c.airborne[0])

    @property
    def t_contact(self) -> float | None:
        v = float(self._c.t_contact[0])
        return None if math.isnan(v) else v


def mission_reward(distance_m: float, energy_j: float, hops: int, hops_target: int) -> float:
    """Returns the episode's reward: distance per battery energy (m/kJ) times the share of the
    hops flown, 1000 D / max(E, MIN_ENERGY_J) x min(hops, N) / N."""
    return 1000.0 * distance_m / max(energy_j, MIN_ENERGY_J) * min(hops, hops_target) / hops_target


class MissionEpisodes(Episodes):
    """Mission-v0's episodes (MissionEnv's docstring)."""

    n_actions = 5
    task_kind = "mission"
    task_options = ()
    scenario_keys = ("ground_effect", "start_depth")
    set_by = {"duration": "max_episode_s", "hops": "hops"}

    def __init__(self, n: int, *, hops: int = 2, max_episode_s: float = 20.0, **kwargs):
        if isinstance(hops, (bool, np.bool_)) or not isinstance(hops, (int, np.integer)) or not 1 <= hops <= 20:
            raise ValueError(f"hops must be an integer 1 .. 20, got {hops!r}")
        super().__init__(n, max_episode_s=max_episode_s, **kwargs)
        if self.params.scenario.start_depth > START_DEPTH_MAX:
            raise ValueError(f"scenario.start_depth = {self.params.scenario.start_depth:g} m is outside the envelope: "
                             f"at most {START_DEPTH_MAX:g} m (the pressure sensor reads to {DEPTH_RANGE:g} m)")
        self.hops = int(hops)
        self.hop_min_height, self.hop_min_air_time = hop_thresholds(self.params)
        self.counter = HopCounters(n, self.hop_min_height, self.hop_min_air_time)

    def _init_task(self, n: int) -> None:
        self.origin = np.zeros((n, 2))
        self.energy = np.zeros(n)
        self.script: list[ScriptedMission | None] = [None] * n
        self._ref: list[tuple[int, np.ndarray] | None] = [None] * n

    def _episode_params(self, i: int, options: dict[str, Any]) -> Params:
        return self.params.replace(**{"scenario.kind": "mission", "scenario.hops": self.hops,
                                      "scenario.fold_at_apex": False, "scenario.fold_time": -1.0,
                                      "scenario.duration": self.max_episode_s})

    def _start_task(self, sel: np.ndarray):
        w = self.w
        for i in np.flatnonzero(sel):
            w.act.throttle[i] = 0.0  # the scenario's own schedule would start the motor
            self.origin[i] = w.com[i, :2]
            self.energy[i] = 0.0
            self.counter.reset(int(i))
            self.script[i] = ScriptedMission(depth_m=w.params[i].scenario.start_depth, step_s=self.step_s)
            self._ref[i] = None
        return None

    def _after_tick(self, active: np.ndarray) -> np.ndarray:
        w = self.w
        self.energy = np.where(active, self.energy + w.act.throttle * w.power * w.period, self.energy)
        wet, t = w.out[:, L.O_WET], w.t
        c = self.counter
        c.tick(active, t, w.out[:, L.O_CLEAR], w.com[:, 2] - w.out[:, L.O_ETA], wet)
        return active & (c.hops >= self.hops) & c.reentered(t, wet)

    def distance(self, i: int) -> float:
        """Returns slot i's CG horizontal distance (m) from its start."""
        c = self.w.com[i]
        return float(math.hypot(c[0] - self.origin[i, 0], c[1] - self.origin[i, 1]))

    def ratio(self, i: int) -> float:
        """Returns slot i's distance per battery energy so far (m/kJ)."""
        return 1000.0 * self.distance(i) / max(float(self.energy[i]), MIN_ENERGY_J)

    def _rewards(self, sel: np.ndarray, last: np.ndarray, diverged: np.ndarray) -> np.ndarray:
        r = np.zeros(self.n)
        for i in np.flatnonzero(sel & last & ~diverged):
            r[i] = mission_reward(self.distance(int(i)), float(self.energy[i]), int(self.counter.hops[i]), self.hops)
        return r

    def _task_info(self, i: int) -> dict[str, Any]:
        c = self.counter
        return {"distance_m": self.distance(i), "energy_j": float(self.energy[i]), "hops": int(c.hops[i]),
                "in_air": bool(c.airborne[i]), "hop_heights_m": list(c.heights[i]),
                "hop_air_times_s": list(c.air_times[i]), "hop_min_height_m": self.hop_min_height,
                "hop_min_air_time_s": self.hop_min_air_time}

    def reference_action(self, i: int, full=None) -> np.ndarray:
        """Returns the scripted mission's command (ScriptedMission, on the full state) for this
        step: what the residual mode corrects. Computed once per step."""
        ref = self._ref[i]
        if ref is None or ref[0] != self.steps[i]:
            obs = self.full_observations()[i] if full is None else full
            ref = self._ref[i] = (int(self.steps[i]), self.script[i](obs))
        return ref[1].copy()


class MissionEnv(FlyfishEnv):
    """Hop N times from submerged rest for the largest distance per unit of battery energy.

    Start: the mission scenario — at rest, level, CG at scenario.start_depth (default 0.5 m,
    at most 9.5), ballast filled for neutral buoyancy, wings folded, motor off until the first
    action. Hops: see the module docstring (whole robot out of the water, the CG at least the
    robot's reach above it, 0.22 s in the air). Terminated after the N-th hop's re-entry;
    truncated at max_episode_s (default 20 s); a limit of the envelope (envs/base.py: below the
    pressure sensor's 10 m, ...) terminates too.

    Reward, term by term: 0 at every step but the last; at the end (terminated, truncated or a
    limit)

        R = 1000 D / max(E, 1 J) x min(hops, N) / N      (m/kJ)

    D: the CG's horizontal distance (m) from its start at the end of the episode, under water and
    in the air alike; E: the battery energy (J), the integral of throttle x propulsion.power (300 W)
    over time — what the motor is commanded to draw, in the water or not, nothing else counted;
    hops / N: the share of the N hops flown, so an episode with no hop scores 0. A diverged
    episode ends with reward 0. info: distance_m, energy_j, hops, in_air, hop_heights_m,
    hop_air_times_s, hop_min_height_m, hop_min_air_time_s, and at the end metrics (of the first
    hop), events, status.
    """

    episodes_cls = MissionEpisodes

    def distance(self) -> float:
        """Returns the CG's horizontal distance (m) from its start."""
        return self.core.distance(0)

    def ratio(self) -> float:
        """Returns the distance per battery energy so far (m/kJ)."""
        return self.core.ratio(0)

    @property
    def energy(self) -> float:
        return float(self.core.energy[0])


class MissionVectorEnv(FlyfishVectorEnv):
    """Mission-v0 as one batch (see envs/glide.GlideVectorEnv; the arguments as MissionEnv's)."""

    episodes_cls = MissionEpisodes
    env_cls = MissionEnv


class ScriptedMission:
    """A baseline for Mission-v0 (full_state=True): the mission scenario's schedule as a policy.

    Swims level at full throttle for accelerate_s, pitches up to climb_deg (the scenario's
    scheduled pitch PD on the pelvic fins, sim.controllers.pitch_command), cuts the motor and
    opens the wings to wing_deg once the hull is clear, folds them when it touches the water
    again, dives at -10 deg for dive_s (motor back on after 0.4 s) and climbs again.
    policy(obs) -> action, called once per env step; step_s: the env's step (ticks_per_step x
    control period).
    """

    def __init__(self, climb_deg: float = 30.0, wing_deg: float = 90.0, accelerate_s: float = 2.5,
                 depth_m: float = 0.5, step_s: float = 0.02, dive_s: float = 1.2):
        self.climb, self.wing, self.accelerate_s, self.depth, self.dt, self.dive_s = (
            math.radians(climb_deg), wing_deg, accelerate_s, depth_m, step_s, dive_s)
        self.s = {name: sl for name, sl, _ in observation_layout(True)}
        self.phase, self.t, self.t0 = "accelerate", 0.0, 0.0

    def _go(self, phase: str) -> None:
        self.phase, self.t0 = phase, self.t

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        s = self.s
        if len(obs) < s["clearance"].stop:
            raise ValueError("ScriptedMission reads the full state: make the env with full_state=True")
        w, x, y, z = (float(v) for v in obs[s["orientation"]])
        theta = math.asin(max(-1.0, min(1.0, 2.0 * (x * z - w * y))))  # nose-up pitch
        rate = -float(obs[s["angular_velocity"]][1])
        speed = float(np.linalg.norm(obs[s["velocity"]]))
        wet, depth = float(obs[s["wet_fraction"]][0]), float(obs[s["depth"]][0])
        self.t += self.dt
        if self.phase == "accelerate" and self.t - self.t0 > self.accelerate_s:
            self._go("climb")
        elif self.phase == "climb" and wet <= 0.0:
            self._go("air")
        elif self.phase == "air" and wet > 0.05:
            self._go("dive")
        elif self.phase == "dive" and self.t - self.t0 > self.dive_s:
            self._go("climb")
        if self.phase == "air":
            return command_to_action(self.wing, 0.0, 0.0)
        throttle = 1.0
        if self.phase == "accelerate":
            target = max(-0.2, min(0.2, 0.5 * (depth - self.depth)))
        elif self.phase == "climb":
            target = self.climb
        else:  # dive
            target = math.radians(-10.0)
            throttle = 0.0 if self.t - self.t0 < 0.4 else 1.0
        return command_to_action(0.0, math.degrees(pitch_command(target, theta, rate, speed)), throttle)
