"""What every flyfish_mj environment shares: the observation and action spaces, the episodes on
the batch engine (sim/engine.py: the scenario's task with the policy in command), the envelope,
divergence, randomisation, rendering, copying and observers.

One implementation, two faces: `Episodes` runs N episodes of an environment's task in lockstep
(numpy over the episodes, the physics native), `FlyfishEnv` is a gymnasium.Env on one of them,
`FlyfishVectorEnv` a gymnasium.vector.VectorEnv on N (gymnasium.make_vec(id, num_envs=N,
vectorization_mode="vector_entry_point"), autoreset as Gymnasium 1.x defines it, the envs split
over threads). Each episode of the vector env is the episode a lone env with the same seed makes,
to the last bit (tests/control/test_vector.py).

Observation (a float32 Box). By default what the robot's own sensors measure (SENSORS):

    index  name            unit    bounds         what
    0-2    accelerometer   m/s^2   +-156.9        IMU specific force, body frame (saturates at 16 g)
    3-5    gyro            rad/s   +-34.9         IMU angular rate, body frame (saturates at 2000 deg/s)
    6-9    orientation     -       -1..1          IMU attitude quaternion w, x, y, z (world from body)
    10     depth           m       0..10          pressure-port depth below still water: 0 in the air
                                                  (a pressure sensor cannot tell height); 10 m is
                                                  the range of a 2-bar sensor (MS5837-02BA class)
    11-12  wing_volume     mL      0..full        liquid in the left, right wing actuator (the syringe
                                                  servo's position)

full_state=True appends the simulator's state (FULL_STATE), which the robot cannot measure:

    13-15  cg              m       x, y: +-V T    centre of mass, world (z up, 0 = still water); T the
                                   z: -10.5..21   episode's length, V = SPEED_MAX
    16-18  velocity        m/s     +-20           root body's velocity, world
    19-21  angular_vel     rad/s   +-34.9         root body's angular velocity, body frame
    22-23  wing_angle      rad     -0.1..1.67     left, right wing hinge opening (0..pi/2, soft limits)
    24-25  pelvic_angle    rad     +-0.62         left, right pelvic fin deflection (+-30 deg, soft)
    26     alpha           rad     -pi..pi        angle of attack
    27     airspeed        m/s     0..30
    28     wet_fraction    -       0..1           share of the hull under water
    29     clearance       m       -10.5..21      lowest point of the robot above the water

The bounds are the envelope the robot is flown in (ENVELOPE), not a guess at "large": the sensors'
ranges (16 g, 2000 deg/s, a 10 m pressure sensor); 20 m/s, above the fastest exit the envs start
(15 m/s), the motor's top speed under water (9.2 m/s) and what gravity gives back from the highest
coast (SPEED_MAX^2 / 2g = 20.4 m); the hinges' ranges. A state outside it ends the episode as a
*limit* (terminated, info["limit"] says which and by how much, the observation clipped into the
Box, the task's reward as at any end) — not as a divergence. So the Box is a sound base for
normalising: gymnasium.wrappers.RescaleObservation(env, -1.0, 1.0) maps it to [-1, 1] (the cg's
x, y bound grows with the episode's length, so they stay small), or a running normaliser
(gymnasium.wrappers.NormalizeObservation, Stable-Baselines3's VecNormalize) learns the scale from
the data; the baselines' PPO recipe (studies/baselines.py) rescales.

Action (a float32 Box in [-1, 1]), mapped to the physical commands of Simulation.command:

    0, 1   wing_left, wing_right   opening target (a + 1) / 2 * 90 deg, i.e. the syringe volume that
                                   gives it on the expansion curve (soft_actuator.volume_for_angle)
    2, 3   pelvic_left, right      fin servo target 30 * a deg (+ pitches the nose up)
    4      throttle (Mission only) (a + 1) / 2 of the motor's full power

residual=True makes the action a correction to the task's reference command (the open-loop
flight of Glide and Escape, the scripted schedule of Mission: reference_action): the applied
action is clip(reference + action, -1, 1), so the zero action flies the reference exactly and a
policy starts from it (info["applied_action"]). The reward is the same.

Every command goes through the actuator models, as in the built-in scenarios: the syringes move
at most actuator.max_flow mL/s, the pressure follows the volume with hysteresis (contraction
opens the wing more than expansion at the same volume), the wing is a compliant hinge around the
rest angle that pressure sets (loads deflect it; at zero volume it springs back folded), the
pelvic fins are position servos (MuJoCo position actuators, +-30 deg), the motor is the momentum
-theory propeller of propulsion.power. An action is held for `ticks_per_step` control ticks
(sim.control_period = 4 ms each; default 5: 20 ms, 50 Hz).

An episode also ends (terminated, info["diverged"] True, info["message"] why) when the state
diverges (NaN, a MuJoCo warning, runaway energy: Simulation.status); the observation returned
then is the last valid one. Randomisation (the sea, wind, mass, CG, actuator rate, sensor noise)
is drawn at reset from the episode's seed: envs/domain.py. A running env can be copied
(copy.deepcopy, pickle): the copy continues exactly as the original would (not with observers
attached: they write files). Every argument is checked; a bad one raises ValueError (or
RuntimeError for a call out of order) naming what is allowed.
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Any, Callable

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..params import Params, inert
from ..physics import layout as L
from ..physics import soft_actuator as sa
from ..sim.engine import WorldView, Worlds
from ..sim.observers import Observer
from . import domain

G_STD = 9.80665
ACCEL_RANGE = 16.0 * G_STD  # m/s^2: a MEMS IMU's largest range (+-16 g)
GYRO_RANGE = math.radians(2000.0)  # rad/s: +-2000 deg/s
DEPTH_RANGE = 10.0  # m: a 2-bar absolute pressure sensor (TE MS5837-02BA class): (2 bar - 1 atm) / (rho g) = 9.8 m
WING_MAX_DEG = 90.0
PELVIC_MAX_DEG = 30.0
ACTION_TOLERANCE = 1e-6  # actions this far outside [-1, 1] (float rounding) are clipped, not refused
# The envelope (see the module docstring): beyond it an episode ends as a limit.
SPEED_MAX = 20.0  # m/s, each velocity component
HEIGHT_MAX = 21.0  # m: SPEED_MAX^2 / (2 g) = 20.4 m, the highest a 20 m/s climb coasts, rounded up
DEPTH_MAX = DEPTH_RANGE + 0.5  # m: the CG and the lowest point, below the port's 10 m (the hull's half length)
AIRSPEED_MAX = SPEED_MAX + domain.FACTORS["wind_speed"][2]  # m/s: the fastest robot in the strongest wind
JOINT_MARGIN = 0.1  # rad past the hinges' ranges (MuJoCo's joint limits are soft constraints)
WING_RANGE = (0.0, 0.5 * math.pi)  # rad: the wing hinges' range (models/flyfish.xml)
PELVIC_RANGE = math.radians(30.0)  # rad: the pelvic hinges' range
EXIT_SPEED_MAX = 15.0  # m/s: the fastest exit the glide envs start (within SPEED_MAX)
MAX_TICKS_PER_STEP = 250  # control ticks (1 s) an action may be held

# (name, size, low, high, unit); None: set per env (the wing volume's full, the cg's horizon)
SENSORS = (
    ("accelerometer", 3, -ACCEL_RANGE, ACCEL_RANGE, "m/s^2"),
    ("gyro", 3, -GYRO_RANGE, GYRO_RANGE, "rad/s"),
    ("orientation", 4, -1.0, 1.0, "-"),
    ("depth", 1, 0.0, DEPTH_RANGE, "m"),
    ("wing_volume", 2, 0.0, None, "mL"),  # high: actuator.full_volume
)
FULL_STATE = (
    ("cg", 3, None, None, "m"),  # x, y: +-SPEED_MAX x the episode's length; z: -DEPTH_MAX .. HEIGHT_MAX
    ("velocity", 3, -SPEED_MAX, SPEED_MAX, "m/s"),
    ("angular_velocity", 3, -GYRO_RANGE, GYRO_RANGE, "rad/s"),
    ("wing_angle", 2, WING_RANGE[0] - JOINT_MARGIN, WING_RANGE[1] + JOINT_MARGIN, "rad"),
    ("pelvic_angle", 2, -PELVIC_RANGE - JOINT_MARGIN, PELVIC_RANGE + JOINT_MARGIN, "rad"),
    ("alpha", 1, -math.pi, math.pi, "rad"),
    ("airspeed", 1, 0.0, AIRSPEED_MAX, "m/s"),
    ("wet_fraction", 1, 0.0, 1.0, "-"),
    ("clearance", 1, -DEPTH_MAX, HEIGHT_MAX, "m"),
)
ACTIONS = ("wing_left", "wing_right", "pelvic_left", "pelvic_right")
# fields a sensor saturates (clipped to its range, never a limit)
SATURATING = ("accelerometer", "gyro")


def observation_layout(full_state: bool) -> list[tuple[str, slice, str]]:
    """Returns (name, slice of the observation vector, unit) of each field."""
    out, i = [], 0
    for name, n, _, _, unit in SENSORS + (FULL_STATE if full_state else ()):
        out.append((name, slice(i, i + n), unit))
        i += n
    return out


def observation_bounds(full_state: bool, full_volume_ml: float, horizon_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Returns the observation Box's (low, high) (float32) for the wing actuators' full volume (mL)
    and the episode's length (s)."""
    lows, highs = [], []
    for name, n, lo, hi, _ in SENSORS + (FULL_STATE if full_state else ()):
        if name == "cg":
            reach = SPEED_MAX * horizon_s
            lows += [-reach, -reach, -DEPTH_MAX]
            highs += [reach, reach, HEIGHT_MAX]
            continue
        lows += [lo] * n
        highs += [full_volume_ml if hi is None else hi] * n
    return np.asarray(lows, np.float32), np.asarray(highs, np.float32)


def action_to_command(action: np.ndarray) -> dict[str, Any]:
    """Returns the Simulation.command keywords of a validated action in [-1, 1] (see module doc)."""
    cmd: dict[str, Any] = {
        "wing_opening_deg": (0.5 * WING_MAX_DEG * (action[0] + 1.0), 0.5 * WING_MAX_DEG * (action[1] + 1.0)),
        "pelvic_deg": (PELVIC_MAX_DEG * action[2], PELVIC_MAX_DEG * action[3]),
    }
    if len(action) > 4:
        cmd["throttle"] = 0.5 * (action[4] + 1.0)
    return cmd


def command_to_action(wing_deg: float | Sequence[float], pelvic_deg: float | Sequence[float] = 0.0,
                      throttle: float | None = None) -> np.ndarray:
    """Returns the action (float32) that commands wing openings (deg, 0..90), pelvic deflections
    (deg, -30..30) and, given, the throttle (0..1): the inverse of action_to_command."""
    w = np.broadcast_to(np.asarray(wing_deg, float), (2,))
    p = np.broadcast_to(np.asarray(pelvic_deg, float), (2,))
    a = [2.0 * w[0] / WING_MAX_DEG - 1.0, 2.0 * w[1] / WING_MAX_DEG - 1.0, p[0] / PELVIC_MAX_DEG, p[1] / PELVIC_MAX_DEG]
    if throttle is not None:
        a.append(2.0 * float(throttle) - 1.0)
    return np.clip(np.asarray(a, np.float32), -1.0, 1.0)


@functools.lru_cache(maxsize=1)
def camera_names() -> tuple[str, ...]:
    """Returns the cameras render_camera accepts: the scene's and the renderer's virtual ones."""
    import mujoco

    from ..sim.model import scene_path
    from ..video.renderer import VIRTUAL_CAMERAS

    spec = mujoco.MjSpec.from_file(str(scene_path()))
    return tuple(c.name for c in spec.cameras) + tuple(VIRTUAL_CAMERAS)


def _flag(name: str, value) -> bool:
    """Returns a validated bool argument (True or False only: 'no' or 1 is refused)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def _integer(name: str, value, lo: int, hi: int, what: str) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
        raise ValueError(f"{name} must be an integer {lo} .. {hi} ({what}), got {value!r}")
    return int(value)


def _seconds(name: str, value, hi: float) -> float:
    if (isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating))
            or not (math.isfinite(value) and 0.0 < value <= hi)):
        raise ValueError(f"{name} must be a number of seconds > 0 and <= {hi:g}, got {value!r}")
    return float(value)


def is_observer(ob) -> bool:
    """Returns True when ob has the Observer methods (start, step, event, finish)."""
    return all(callable(getattr(ob, m, None)) for m in ("start", "step", "event", "finish"))


def _observers(value, where: str) -> tuple[Observer, ...]:
    """Returns a validated sequence of observers."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ValueError(f"{where} must be a list of observers (objects with start, step, event and finish: "
                         f"McapLogger, VideoRecorder, ...), got {value!r}")
    bad = [ob for ob in value if not is_observer(ob)]
    if bad:
        raise ValueError(f"{where}: {bad[0]!r} is not an observer (it needs start, step, event and finish methods: "
                         "McapLogger, VideoRecorder, ...)")
    return tuple(value)


ObserverFactory = Callable[[int], Sequence[Observer]]




ObserverFactory = Callable[[int], Sequence[Observer]]


class Episodes:
    """N episodes of one environment's task on one batch of worlds (the batch engine, the task's
    own schedule off: the actions command), stepped together; the logic of FlyfishEnv and
    FlyfishVectorEnv, written once over arrays (module docstring). Subclasses (GlideEpisodes,
    EscapeEpisodes, MissionEpisodes) define the task: its start, what each tick adds, the reward,
    the info, the reference command.

    The arguments are the environments' (see FlyfishEnv); each is checked and a bad one raises
    ValueError naming what is allowed. rng: one numpy Generator per episode slot, set by the
    wrapper before reset (gymnasium's seeding).
    """

    n_actions = 4
    task_kind = "glide"
    task_options: tuple[str, ...] = ()
    # scenario keys the task reads from params (the others it sets itself, or no task reads)
    scenario_keys: tuple[str, ...] = ("ground_effect",)
    set_by: dict[str, str] = {"duration": "max_episode_s"}
    # _after_tick reads only what the engine's numpy part of a tick sets and changes nothing, so
    # a step's ticks may run on the engine's compiled quiet ticks (Worlds.advance)
    quiet_after_tick: bool = False

    def __init__(self, n: int, *, env_name: str = "FlyfishEnv", params: Params | None = None, ticks_per_step: int = 5,
                 full_state: bool = False, residual: bool = False, render_mode: str | None = None,
                 render_width: int = 480, render_height: int = 360, render_camera: str = "track",
                 render_overlay: bool = False, observers: ObserverFactory | None = None, max_episode_s: float = 10.0,
                 sea_hs=None, sea_tp=None, sea_seed=None, wind_speed=None, wind_direction=None, mass=None,
                 cg_shift=None, actuator_rate=None, sensor_noise=None):
        from ..video.renderer import MAX_SIZE

        self.env_name = env_name
        if params is None:
            params = Params()
        elif not isinstance(params, Params):
            raise ValueError(f"params must be a flyfish_mj.Params (e.g. Params().replace(**{{'robot.mass': 0.4}})), "
                             f"got {params!r}")
        self.ticks_per_step = _integer("ticks_per_step", ticks_per_step, 1, MAX_TICKS_PER_STEP,
                                       "control ticks an action is held")
        self.full_state = _flag("full_state", full_state)
        self.residual = _flag("residual", residual)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        w = _integer("render_width", render_width, 16, MAX_SIZE, "pixels")
        h = _integer("render_height", render_height, 16, MAX_SIZE, "pixels")
        cams = camera_names()
        if not isinstance(render_camera, str) or render_camera not in cams:
            raise ValueError(f"render_camera must be one of {', '.join(cams)}, got {render_camera!r}")
        self.render_overlay = _flag("render_overlay", render_overlay)
        if observers is not None and not callable(observers):
            raise ValueError("observers must be a callable episode -> list of observers (one set per episode: "
                             f"an McapLogger writes one run), e.g. lambda i: [McapLogger(f'ep{{i}}.mcap')]; got {observers!r}")
        self.max_episode_s = _seconds("max_episode_s", max_episode_s, 1e4)
        self.factors = domain.check_factors({
            "sea_hs": sea_hs, "sea_tp": sea_tp, "sea_seed": sea_seed, "wind_speed": wind_speed,
            "wind_direction": wind_direction, "mass": mass, "cg_shift": cg_shift, "actuator_rate": actuator_rate,
            "sensor_noise": sensor_noise})
        self._check_params(params)
        self._check_factors(params, self.factors)
        self.params = params
        self.render_mode = render_mode
        self.render_size = (w, h)
        self.render_camera = render_camera
        self.observer_factory = observers
        self.step_s = self.ticks_per_step * self.params.sim.control_period
        self.horizon_steps = int(math.ceil(self.max_episode_s / self.step_s - 1e-9))
        low, high = observation_bounds(self.full_state, self.params.actuator.full_volume, self.max_episode_s)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        # the limits as checked: the Box, less rounding (the quaternion, the volumes), the saturating sensors never
        lo64, hi64 = low.astype(np.float64), high.astype(np.float64)
        tol = 1e-5 * np.maximum(1.0, np.maximum(np.abs(lo64), np.abs(hi64)))
        lo_tol, hi_tol = lo64 - tol, hi64 + tol
        for name, sl, _ in observation_layout(self.full_state):
            if name in SATURATING:
                lo_tol[sl], hi_tol[sl] = -np.inf, np.inf
        self._bounds = (lo64, hi64, lo_tol, hi_tol)
        self.action_space = spaces.Box(-1.0, 1.0, (self.n_actions,), dtype=np.float32)
        self.layout = observation_layout(self.full_state)
        self._full_low, self._full_high = observation_bounds(True, self.params.actuator.full_volume, self.max_episode_s)
        self.n = n
        self.w: Worlds | None = None
        self.rng: list[np.random.Generator | None] = [None] * n
        self.episode = np.full(n, -1, np.int64)
        self.drawn: list[dict[str, float]] = [{} for _ in range(n)]
        self.noise = np.zeros(n)
        self.noise_rng: list[np.random.Generator | None] = [None] * n
        self.ended = np.zeros(n, bool)
        self.running = np.zeros(n, bool)  # a run is started and not finished
        self.started = np.zeros(n, bool)
        self.obs = np.zeros((n, low.size), np.float32)
        self.steps = np.zeros(n, np.int64)
        self.warned_horizon = False
        self._renderers: dict[int, Any] = {}
        self._init_task(n)

    # -- argument checks -----------------------------------------------------------------------
    def _check_params(self, params: Params) -> None:
        """Raises ValueError for a parameter with no effect in this env: a scenario key the task
        sets itself (naming the argument to use) or does not read, or one inert in any run."""
        ref, sc = Params().scenario, params.scenario
        bad = []
        for key in type(sc).__dataclass_fields__:
            if key in self.scenario_keys or getattr(sc, key) == getattr(ref, key):
                continue
            use = self.set_by.get(key)
            bad.append(f"scenario.{key} = {getattr(sc, key)!r}: " + (f"this env sets it from {use}=" if use else
                                                                       "this env does not read it"))
        bad += [f"{k} = {params.flat()[k]!r} has no effect: {why}" for k, why in inert(params, scenario=False)]
        if bad:
            raise ValueError(f"params of {self.env_name}: " + "; ".join(bad))

    def _check_factors(self, params: Params, f: Mapping[str, Any]) -> None:
        """Raises ValueError for a randomisation factor that would have no effect."""
        sea = (f["sea_hs"] is not None and f["sea_hs"][1] > 0.0) or (f["sea_hs"] is None and params.waves.kind == "spectrum")
        if f["sea_tp"] is not None and not sea:
            raise ValueError("sea_tp has no effect without a sea: give sea_hs > 0 (or params with waves.kind = spectrum)")
        if f["sea_seed"] is not None and not sea:
            raise ValueError("sea_seed has no effect without a sea: give sea_hs > 0")
        wind = (f["wind_speed"] is not None and f["wind_speed"][1] > 0.0) or (
            f["wind_speed"] is None and params.waves.wind_speed > 0.0)
        if f["wind_direction"] is not None and not wind:
            raise ValueError("wind_direction has no effect without wind: give wind_speed > 0")

    def option_names(self) -> tuple[str, ...]:
        return self.task_options + domain.ORDER + ("observers",)

    def check_options(self, options) -> dict[str, Any]:
        """Returns a validated copy of reset's options."""
        if options is not None and not isinstance(options, Mapping):
            raise ValueError(f"options must be a dict of reset options ({', '.join(self.option_names())}), "
                             f"got {options!r}")
        options = dict(options or {})
        _observers(options.get("observers", ()) or (), 'reset option "observers"')
        unknown = sorted(set(options) - set(self.task_options) - set(domain.ORDER) - {"observers"})
        if unknown:
            raise ValueError(f"unknown reset option(s) {', '.join(map(str, unknown))}; allowed: "
                             f"{', '.join(self.option_names())}")
        return options

    def warn_horizon(self, spec) -> None:
        """Warns once when gym.make's TimeLimit (the registered max_episode_steps) would end the
        episodes before this env's own max_episode_s (another ticks_per_step or a longer episode)."""
        if self.warned_horizon or spec is None or spec.id not in gym.registry:
            return
        registered = gym.registry[spec.id].max_episode_steps
        if registered is not None and registered < self.horizon_steps:
            self.warned_horizon = True
            warnings.warn(f"{spec.id} is registered with max_episode_steps={registered}, fewer than this env's "
                          f"{self.horizon_steps} steps of {self.step_s * 1000:g} ms in max_episode_s = "
                          f"{self.max_episode_s:g} s: unless gym.make was given max_episode_steps, its TimeLimit "
                          f"truncates first (gym.make(..., max_episode_steps={self.horizon_steps}))", stacklevel=4)

    # -- episodes ------------------------------------------------------------------------------
    def reset(self, sel: np.ndarray, options: Mapping[str, Any] | None) -> tuple[np.ndarray, list[dict[str, Any]]]:
        """Starts new episodes in the slots sel (bool mask; each slot's rng set); returns the
        observations (n, dim; rows sel) and each reset slot's info."""
        options = self.check_options(options)
        extra = _observers(options.pop("observers", ()) or (), 'reset option "observers"')
        factors = dict(self.factors)
        given = {k: v for k, v in options.items() if k in domain.FACTORS}
        factors.update({k: domain.check_factor(k, v) for k, v in given.items()})
        if given:
            self._check_factors(self.params, factors)
        ids = [int(i) for i in np.flatnonzero(sel)]
        for i in ids:
            self.end_episode(i)
        run_params, observers = [], []
        for i in ids:
            self.episode[i] += 1
            rng = self.rng[i]
            task_params = self._episode_params(i, {k: v for k, v in options.items() if k in self.task_options})
            self.drawn[i] = domain.draw(rng, factors)
            run_params.append(domain.apply(task_params, self.drawn[i]))
            noise = self.drawn[i].get("sensor_noise", 0.0)
            self.noise[i] = noise
            self.noise_rng[i] = np.random.default_rng(int(rng.integers(0, 2 ** 63))) if noise > 0.0 else None
            obs = ()
            if self.observer_factory is not None:
                obs = _observers(list(self.observer_factory(int(self.episode[i]))), "observers(episode)")
            observers.append(obs + extra)
        if self.w is None:
            if len(ids) != self.n:
                raise RuntimeError("the first reset starts every episode")
            self.w = Worlds(run_params, observers=observers, autopilot=False)
        else:
            for i, p, obs in zip(ids, run_params, observers):
                self.w.set_params(i, p)
                self.w.set_observers(i, obs)
        self.w.start(ids)
        self.running[sel] = True
        self.started[sel] = True
        self.ended[sel] = False
        self.steps[sel] = 0
        infos = self._start_task(sel) or [{} for _ in ids]
        obs, why, finite = self._observe(sel)
        for k, i in enumerate(ids):
            if not finite[i] or why[i]:
                raise RuntimeError(f"the start state is outside the observation space: {why[i] or 'non-finite'} "
                                   "(parameters out of the envs' envelope?)")
        self.obs[sel] = obs[sel]
        return self.obs, [self.info(i, info) for i, info in zip(ids, infos)]

    def check_action(self, action) -> np.ndarray:
        """Returns one validated action as float64 in [-1, 1]; raises ValueError naming what is allowed."""
        names = ", ".join(self.action_names())
        what = f"an array of {self.n_actions} real numbers in [-1, 1] ({names})"
        if isinstance(action, (str, bytes)):
            raise ValueError(f"action must be {what}, got {action!r}")
        if isinstance(action, (list, tuple)) and any(isinstance(v, (bool, np.bool_, str, bytes)) for v in action):
            raise ValueError(f"action must be {what}, got {action!r}")
        try:
            raw = np.asarray(action)
        except (TypeError, ValueError):
            raise ValueError(f"action must be {what}, got {action!r}") from None
        if raw.dtype.kind not in "fiu":
            raise ValueError(f"action must be {what}, got {action!r} (dtype {raw.dtype})")
        a = raw.astype(np.float64)
        if a.shape != (self.n_actions,):
            raise ValueError(f"action must have shape ({self.n_actions},) ({names}), got shape {a.shape}")
        return self._check_values(a)

    def check_actions(self, actions) -> np.ndarray:
        """Returns a validated (n, n_actions) batch of actions as float64 in [-1, 1]."""
        try:
            raw = np.asarray(actions)
        except (TypeError, ValueError):
            raw = None
        if raw is None or raw.dtype.kind not in "fiu":
            raise ValueError(f"actions must be an array of shape ({self.n}, {self.n_actions}) of real numbers in "
                             f"[-1, 1] ({', '.join(self.action_names())}), got {actions!r}")
        a = raw.astype(np.float64)
        if a.shape != (self.n, self.n_actions):
            raise ValueError(f"actions must have shape ({self.n}, {self.n_actions}) ({', '.join(self.action_names())}), "
                             f"got shape {a.shape}")
        bad = ~np.isfinite(a).all(axis=1) | np.any(np.abs(a) - 1.0 > ACTION_TOLERANCE, axis=1)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            try:
                self._check_values(a[k])
            except ValueError as exc:
                raise ValueError(f"env {k}: {exc}") from None
        return np.clip(a, -1.0, 1.0)

    def _check_values(self, a: np.ndarray) -> np.ndarray:
        if not np.isfinite(a).all():
            raise ValueError(f"action must be finite numbers in [-1, 1], got {a.tolist()}")
        over = np.abs(a) - 1.0
        if np.any(over > ACTION_TOLERANCE):
            bad = [f"{n} = {v:.9g}, {o:.3g} past {'+' if v > 0 else '-'}1" for n, v, o in
                   zip(self.action_names(), a, over) if o > ACTION_TOLERANCE]
            raise ValueError(f"action out of range ({'; '.join(bad)}): every component is in [-1, 1] (up to "
                             f"{ACTION_TOLERANCE:g} past it is rounding, clipped; gymnasium.wrappers.ClipAction "
                             "clips a policy's output)")
        return np.clip(a, -1.0, 1.0)

    def action_names(self) -> tuple[str, ...]:
        return ACTIONS + (("throttle",) if self.n_actions > 4 else ())

    def step(self, sel: np.ndarray, actions: np.ndarray):
        """Holds each slot's action (validated, (n, n_actions); rows sel) for ticks_per_step control
        ticks; returns (observations, rewards, terminated, truncated) as (n, ...) arrays (rows sel)
        and each stepped slot's info."""
        w = self.w
        ids = [int(i) for i in np.flatnonzero(sel)]
        if w is None or not self.started[sel].all():
            raise RuntimeError("call reset() before step()")
        if self.ended[sel].any():
            raise RuntimeError("the episode has ended (terminated or truncated): call reset() to start a new one")
        extra: list[dict[str, Any]] = [{} for _ in ids]
        a = actions
        if self.residual:
            ref = np.zeros_like(a)
            for i in ids:
                ref[i] = self.reference_action(i)
            a = np.where(sel[:, None], np.clip(ref + a, -1.0, 1.0), a)
            for k, i in enumerate(ids):
                extra[k]["applied_action"] = a[i].astype(np.float32)
        self._command(sel, a)
        if self.quiet_after_tick:  # the engine's compiled quiet ticks, _after_tick after its numpy ones
            terminated = w.advance(sel, self.ticks_per_step, self._after_tick)
        else:
            terminated = np.zeros(self.n, bool)
            active = sel.copy()
            for _ in range(self.ticks_per_step):
                active &= ~w.done
                if not active.any():
                    break
                w.tick(active)
                active &= w.ok
                term = self._after_tick(active)
                terminated |= term
                active &= ~term
        self.steps[sel] += 1
        obs, why, finite = self._observe(sel)
        diverged = sel & (~w.ok | ~finite)
        terminated |= diverged
        limit = sel & ~diverged & np.array([bool(m) for m in why])
        terminated |= limit
        good = sel & ~diverged
        self.obs[good] = obs[good]
        for k, i in enumerate(ids):
            if diverged[i]:
                extra[k]["message"] = w.messages[i] if not w.ok[i] else "non-finite observation"
            elif limit[i]:
                extra[k]["limit"] = why[i]
        truncated = sel & ~terminated & w.done
        last = terminated | truncated
        rewards = self._rewards(sel, last, diverged)
        for k, i in enumerate(ids):
            extra[k]["diverged"] = bool(diverged[i])
            if last[i]:
                self.ended[i] = True
                extra[k].update(self.end_episode(i))
        return self.obs, rewards, terminated, truncated, [self.info(i, e) for i, e in zip(ids, extra)]

    def _command(self, sel: np.ndarray, a: np.ndarray) -> None:
        """Commands the actions of slots sel: Simulation.command's floats (the wing openings turned
        into the syringe volumes that give them, the fins in rad, the throttle)."""
        act = self.w.act
        wing = 0.5 * WING_MAX_DEG * (a[:, 0:2] + 1.0)
        pelvic = np.radians(PELVIC_MAX_DEG * a[:, 2:4])
        for i in np.flatnonzero(sel):
            acts = act.acts[i]
            lo, hi = float(wing[i, 0]), float(wing[i, 1])
            act.target[i] = (sa.volume_for_angle(acts, lo), sa.volume_for_angle(acts, hi))
            act.folded[i] = max(lo, hi) <= 0.0
        act.pelvic_lr[sel] = pelvic[sel]
        act.split[sel] = True
        act.pelvic[sel] = 0.5 * (pelvic[sel, 0] + pelvic[sel, 1])
        if self.n_actions > 4:
            act.throttle[sel] = 0.5 * (a[sel, 4] + 1.0)

    def end_episode(self, i: int) -> dict[str, Any]:
        """Finishes slot i's run (observers write their files); returns its metrics and events."""
        if not self.running[i]:
            return {}
        self.running[i] = False
        res = self.w.finish(i)
        return {"metrics": dict(res.metrics), "events": list(res.events), "status": res.status}

    def info(self, i: int, extra: dict[str, Any]) -> dict[str, Any]:
        out: dict[str, Any] = {"t": self.w.time_of(i), "diverged": False}
        if self.drawn[i]:
            out["randomised"] = dict(self.drawn[i])
        out.update(self._task_info(i))
        out.update(extra)
        return out

    # -- observations --------------------------------------------------------------------------
    def state_vectors(self, full: bool) -> np.ndarray:
        """Returns the true observation vectors (no noise, no clipping; float64, (n, dim)), full or sensors."""
        w = self.w
        m, ix = w.designs[0].model, w.ix
        sens = w.sens
        cols = []
        for name in ("imu_accel", "imu_gyro", "imu_quat"):
            s = m.sensor(name)
            cols.append(sens[:, s.adr[0]:s.adr[0] + s.dim[0]])
        port = m.sensor("pressure_port").adr[0]
        depth = -sens[:, port + 2]
        cols.append(np.where(depth > 0.0, depth, 0.0)[:, None])  # max(0, depth) (a -0.0 too)
        cols.append(w.act.volume)
        if full:
            r = ix.root_dof
            cols += [w.com, w.qvel[:, r:r + 3], w.qvel[:, r + 3:r + 6], w.qpos[:, list(ix.wing_qpos)],
                     w.qpos[:, list(ix.pelvic_qpos)], w.out[:, [L.O_ALPHA, L.O_AIRSPEED, L.O_WET, L.O_CLEAR]]]
        return np.concatenate(cols, axis=1)

    def full_observations(self) -> np.ndarray:
        """Returns the full-state observations (float32, no sensor noise) whatever full_state is:
        what the reference controllers read."""
        return np.clip(self.state_vectors(True), self._full_low, self._full_high).astype(np.float32)

    def _observe(self, sel: np.ndarray) -> tuple[np.ndarray, list[str], np.ndarray]:
        """Returns (observations clipped into the Box (float32, (n, dim)), why each slot left the
        envelope or '', which are finite). The sensors saturate; the rest leaving its bounds is a limit."""
        v = self.state_vectors(self.full_state)
        finite = np.isfinite(v).all(axis=1)
        low, high, lo_tol, hi_tol = self._bounds
        why = [""] * self.n
        out = (v < lo_tol) | (v > hi_tol)
        for i in np.flatnonzero(sel & finite & out.any(axis=1)):
            parts = []
            for name, sl, unit in self.layout:
                if name in SATURATING:
                    continue
                for j in range(sl.start, sl.stop):
                    if v[i, j] < lo_tol[j] or v[i, j] > hi_tol[j]:
                        part = f"[{j - sl.start}]" if sl.stop - sl.start > 1 else ""
                        parts.append(f"{name}{part} = {v[i, j]:.4g} {unit} (the envelope: {low[j]:g} .. {high[j]:g})")
            if parts:
                why[i] = f"left the envelope at t = {self.w.time_of(int(i)):.3f} s: {'; '.join(parts)}"
        noisy = sel & finite & (self.noise > 0.0)
        if noisy.any():
            v = v.copy()
            for i in np.flatnonzero(noisy):
                s = {"accelerometer": v[i, 0:3], "gyro": v[i, 3:6], "orientation": v[i, 6:10], "depth": float(v[i, 10])}
                domain.add_noise(self.noise_rng[i], float(self.noise[i]), s)
                v[i, 0:3], v[i, 3:6], v[i, 6:10], v[i, 10] = s["accelerometer"], s["gyro"], s["orientation"], s["depth"]
        with np.errstate(invalid="ignore"):
            obs = np.clip(v, low, high).astype(np.float32)
        return obs, why, finite

    # -- rendering -----------------------------------------------------------------------------
    def render(self, i: int, phase: str):
        """Returns slot i's current frame as a (height, width, 3) uint8 array, with the overlay
        when render_overlay."""
        from ..video.renderer import FrameInfo, SceneRenderer

        if self.w is None:
            raise RuntimeError("call reset() before render()")
        r = self._renderers.get(i)
        if r is None:  # one per slot: every episode's model has the same structure
            r = self._renderers[i] = SceneRenderer(self.w.designs[i].model, *self.render_size, camera=self.render_camera,
                                                   even=False)
        frame = None
        if self.render_overlay:
            ix, d = self.w.ix, self.w.data[i]
            v = d.qvel[ix.root_dof:ix.root_dof + 3]
            frame = FrameInfo(t=self.w.time_of(i), phase=phase, speed=float(np.linalg.norm(v)),
                              alpha=float(self.w.out[i, L.O_ALPHA]),
                              wings=(float(d.qpos[ix.wing_qpos[0]]), float(d.qpos[ix.wing_qpos[1]])))
        return r.render(self.w.data[i], frame)

    def close(self) -> None:
        """Finishes the episodes in progress (their observers get the runs so far) and frees the renderers."""
        if self.w is not None:
            for i in range(self.n):
                self.end_episode(i)
        for r in self._renderers.values():
            r.close()
        self._renderers = {}

    def __getstate__(self) -> dict[str, Any]:
        """Returns the episodes' state for copy.deepcopy and pickle: everything but the renderers
        (the copy makes its own); the batch copies itself (sim/engine.py)."""
        st = dict(self.__dict__)
        st["_renderers"] = {}
        return st

    # -- what a task defines ---------------------------------------------------------------------
    def _init_task(self, n: int) -> None:
        """Allocates the task's per-slot state."""

    def _episode_params(self, i: int, options: dict[str, Any]) -> Params:
        raise NotImplementedError

    def _start_task(self, sel: np.ndarray) -> list[dict[str, Any]] | None:
        """Runs after the runs of slots sel started (Escape flies to the apex here); returns infos to add."""
        return None

    def _after_tick(self, active: np.ndarray) -> np.ndarray:
        """Follows one tick of the slots active; returns where the task is over (terminated)."""
        return np.zeros(self.n, bool)

    def _rewards(self, sel: np.ndarray, last: np.ndarray, diverged: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _task_info(self, i: int) -> dict[str, Any]:
        return {}

    def reference_action(self, i: int) -> np.ndarray:
        """Returns slot i's reference action now (the open-loop or scripted command that the
        residual mode corrects), float32 in [-1, 1]."""
        raise NotImplementedError

    def phase(self, i: int) -> str:
        """Returns slot i's phase as the overlay shows it."""
        return self.w.phase_name(i) if self.w is not None else ""


class FlyfishEnv(gym.Env):
    """Base of the flyfish_mj environments (see the module docstring for spaces and limits): one
    slot of the task's Episodes (episodes_cls).

    params: the run's parameters (a flyfish_mj.Params, default Params()); each task sets the
    scenario's kind, start and duration on them (a scenario key it sets or does not read is
    refused). ticks_per_step: control ticks (sim.control_period) an action is held (1 .. 250).
    full_state: append the simulator's state to the sensors. residual: the action corrects the
    task's reference command (module docstring). render_mode: None or "rgb_array" (offscreen
    EGL/OSMesa through video/renderer.py; render_width/height px 16 .. 4096, render_camera one
    of camera_names(): the scene's cameras or "follow"; render_overlay draws the time, phase,
    speed, alpha and wings over the frame, off by default: it would give the phase away to a
    pixel policy). observers: a callable episode -> observers of that episode (e.g. lambda i:
    [McapLogger(f"ep{i}.mcap")]); reset(options={"observers": [...]}) adds some for one episode.
    Observers see every control tick, as in simulate(). max_episode_s: the episode's length (s).
    Randomisation factors (sea_hs, sea_tp, sea_seed, wind_speed, wind_direction, mass, cg_shift,
    actuator_rate, sensor_noise): a number or a (low, high) range drawn at every reset; see
    envs/domain.py. reset(options=...) takes the task's options and these, for one episode.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}
    episodes_cls: type[Episodes] = Episodes

    def __init__(self, **kwargs):
        self.core = self.episodes_cls(1, env_name=type(self).__name__, **kwargs)
        c = self.core
        self.observation_space, self.action_space = c.observation_space, c.action_space
        self.render_mode = c.render_mode
        self.metadata = dict(self.metadata, render_fps=1.0 / c.step_s)
        self._one = np.ones(1, bool)

    # attributes of the episodes, read through
    def __getattr__(self, name: str):
        if name in ("core", "__setstate__", "__getstate__") or name.startswith("__"):
            raise AttributeError(name)
        core = self.__dict__.get("core")
        if core is None or not hasattr(core, name):
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        return getattr(core, name)

    @property
    def sim(self) -> WorldView | None:
        """Returns the running episode's run (its MjData, time, params, result; sim/engine.WorldView)."""
        return WorldView(self.core.w, 0) if self.core.w is not None else None

    # -- gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Starts an episode; returns (observation, info). options: the task's (see its class),
        the randomisation factors (envs/domain.py: a number or a range, for this episode) and
        "observers" (a list of observers for this episode)."""
        self.core.check_options(options)
        super().reset(seed=seed)
        self.core.rng[0] = self.np_random
        self.core.warn_horizon(self.spec)
        obs, infos = self.core.reset(self._one, options)
        return obs[0].copy(), infos[0]

    def step(self, action):
        """Holds the action for ticks_per_step control ticks; returns (obs, reward, terminated,
        truncated, info)."""
        c = self.core
        if c.w is None:
            raise RuntimeError("call reset() before step()")
        if c.ended[0]:
            raise RuntimeError("the episode has ended (terminated or truncated): call reset() to start a new one")
        a = c.check_action(action)
        obs, r, term, trunc, infos = c.step(self._one, a[None, :])
        return obs[0].copy(), float(r[0]), bool(term[0]), bool(trunc[0]), infos[0]

    def render(self):
        """Returns the current frame as a (height, width, 3) uint8 array (render_mode "rgb_array"),
        with the overlay when render_overlay."""
        if self.render_mode != "rgb_array":
            return None
        return self.core.render(0, self.phase())

    def close(self):
        """Finishes an episode in progress (its observers get the run so far) and frees the
        renderer; safe to call twice."""
        self.core.close()

    def full_observation(self) -> np.ndarray:
        """Returns the full-state observation (float32, no sensor noise) whatever full_state is:
        what the reference controllers read."""
        return self.core.full_observations()[0]

    def reference_action(self) -> np.ndarray:
        """Returns the task's reference action now (the open-loop or scripted command that the
        residual mode corrects), float32 in [-1, 1]."""
        return self.core.reference_action(0)

    def phase(self) -> str:
        """Returns the episode's phase as the overlay shows it."""
        return self.core.phase(0)


class FlyfishVectorEnv(gym.vector.VectorEnv):
    """num_envs episodes of a flyfish_mj environment stepped together on the batch engine:
    gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point").

    The arguments are the env's (FlyfishEnv, the task's class) and: max_episode_steps (the
    TimeLimit a lone env gets from its spec; make_vec passes the registered one), autoreset_mode
    (gymnasium.vector.AutoresetMode: NEXT_STEP by default, SAME_STEP, DISABLED — what
    SyncVectorEnv does with each), threads (2: the envs split over that many threads, each
    running its share of every step). Seeding as SyncVectorEnv: reset(seed=s) seeds env i with
    s + i (a list: one each), so env i's episodes are those of a lone env reset with that seed.
    Infos are gymnasium's dict of arrays with "_key" masks.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50, "autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP}
    episodes_cls: type[Episodes] = Episodes
    env_cls: type[FlyfishEnv] = FlyfishEnv

    def __init__(self, num_envs: int, *, max_episode_steps: int | None = None,
                 autoreset_mode: str | gym.vector.AutoresetMode = gym.vector.AutoresetMode.NEXT_STEP,
                 threads: int = 2, **kwargs):
        self.num_envs = _integer("num_envs", num_envs, 1, 1 << 20, "episodes stepped together")
        threads = _integer("threads", threads, 1, 256, "threads the envs are split over")
        if max_episode_steps is not None:
            max_episode_steps = _integer("max_episode_steps", max_episode_steps, 1, 1 << 40, "steps of an episode")
        try:
            self.autoreset_mode = gym.vector.AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(f"autoreset_mode must be one of {', '.join(m.value for m in gym.vector.AutoresetMode)}, "
                             f"got {autoreset_mode!r}") from None
        self.max_episode_steps = max_episode_steps
        n = self.num_envs
        k = max(1, min(threads, n))
        bounds = [round(j * n / k) for j in range(k + 1)]
        self._slices = [slice(bounds[j], bounds[j + 1]) for j in range(k)]
        name = self.env_cls.__name__
        self.cores = [self.episodes_cls(s.stop - s.start, env_name=name, **kwargs) for s in self._slices]
        c = self.cores[0]
        self.single_observation_space, self.single_action_space = c.observation_space, c.action_space
        self.observation_space = gym.vector.utils.batch_space(c.observation_space, n)
        self.action_space = gym.vector.utils.batch_space(c.action_space, n)
        self.render_mode = c.render_mode
        self.metadata = dict(self.metadata, render_fps=1.0 / c.step_s, autoreset_mode=self.autoreset_mode)
        self.rngs: list[np.random.Generator | None] = [None] * n
        self._elapsed = np.zeros(n, np.int64)
        self._autoreset = np.zeros(n, bool)
        self._started = False
        self._pool = None
        self._threads = k

    def _map(self, fn, parts):
        """Runs fn(core index, arg) for each part, on the threads (in this thread when there is one)."""
        if self._threads == 1 or len(parts) == 1:
            return [fn(j, a) for j, a in parts]
        if self._pool is None:
            from concurrent.futures import ThreadPoolExecutor

            self._pool = ThreadPoolExecutor(self._threads, thread_name_prefix="flyfish-vec")
        futures = [self._pool.submit(fn, j, a) for j, a in parts]
        return [f.result() for f in futures]

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        """Resets every env (or, with options["reset_mask"], those it marks); returns the batched
        observations and infos. seed: None (continue each env's generator, or a random one), an
        int s (env i gets s + i) or a list of one per env."""
        from gymnasium.utils import seeding

        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed must be None, an int or a list of {n} (one per env), got {len(seeds)}")
        if options is not None and not isinstance(options, Mapping):
            self.cores[0].check_options(options)  # (raises, naming the options)
        options = dict(options or {})
        mask = np.ones(n, bool)
        if "reset_mask" in options:
            mask = options.pop("reset_mask")
            if not isinstance(mask, np.ndarray) or mask.shape != (n,) or mask.dtype != np.bool_ or not mask.any():
                raise ValueError(f"options['reset_mask'] must be a bool numpy array of shape ({n},) with a True in it")
        if "observers" in options:
            raise ValueError("a vector env's observers come from its observers= argument: a callable (env, episode) "
                             "-> list of observers, one set per episode of each env")
        if not self._started and not mask.all():
            raise RuntimeError("the first reset resets every env (no reset_mask)")
        self.cores[0].check_options(options)
        for i in np.flatnonzero(mask):
            if seeds[i] is not None:
                self.rngs[i], _ = seeding.np_random(int(seeds[i]))
            elif self.rngs[i] is None:
                self.rngs[i], _ = seeding.np_random()
        self.cores[0].warn_horizon(self.spec)
        per_env = self._reset(mask, options)
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(mask):
            infos = self._add_info(infos, per_env[i], int(i))
        self._elapsed[mask] = 0
        self._autoreset[mask] = False
        self._started = True
        return self._gather(), infos

    def _reset(self, mask: np.ndarray, options) -> dict[int, dict[str, Any]]:
        """Resets the envs of mask (their generators set); returns each one's info."""
        parts = [(j, mask[s]) for j, s in enumerate(self._slices) if mask[s].any()]

        def one(j, m):
            core, s = self.cores[j], self._slices[j]
            for k in np.flatnonzero(m):
                core.rng[k] = self.rngs[s.start + k]
            return core.reset(m, options)[1]

        out: dict[int, dict[str, Any]] = {}
        for (j, m), inf in zip(parts, self._map(one, parts)):
            for k, info in zip(np.flatnonzero(m), inf):
                out[self._slices[j].start + int(k)] = info
        return out

    def _gather(self) -> np.ndarray:
        return np.concatenate([c.obs for c in self.cores], axis=0).copy()

    def step(self, actions):
        """Steps every env (NEXT_STEP: those that ended at the last step are reset instead, with
        reward 0; SAME_STEP: those that end are reset at once, their last observation and info in
        infos["final_obs"] and infos["final_info"]); returns (observations, rewards, terminations,
        truncations, infos), batched, as SyncVectorEnv does."""
        if not self._started:
            raise RuntimeError("call reset() before step()")
        n = self.num_envs
        try:
            arr = np.asarray(actions)
        except (TypeError, ValueError):
            arr = None
        if arr is None or arr.shape[:1] != (n,):
            raise ValueError(f"actions must be an array of shape ({n}, {self.single_action_space.shape[0]}), "
                             f"got {actions!r}")
        parts_a = [self.cores[j].check_actions(arr[s]) for j, s in enumerate(self._slices)]
        AR = gym.vector.AutoresetMode
        mode = self.autoreset_mode
        if mode == AR.DISABLED and self._autoreset.any():
            raise RuntimeError(f"envs {np.flatnonzero(self._autoreset).tolist()} have ended: reset them "
                               "(reset(options={'reset_mask': mask})) before the next step (autoreset_mode DISABLED)")
        reset = self._autoreset.copy() if mode == AR.NEXT_STEP else np.zeros(n, bool)
        stepping = ~reset
        rewards = np.zeros(n)
        terms, truncs = np.zeros(n, bool), np.zeros(n, bool)
        per_env: dict[int, dict[str, Any]] = {}

        def one(j, arg):
            core, s = self.cores[j], self._slices[j]
            sel = stepping[s]
            return sel, (core.step(sel, arg) if sel.any() else None)

        for j, (sel, out) in enumerate(self._map(one, list(enumerate(parts_a)))):
            if out is None:
                continue
            s = self._slices[j]
            _, r, te, tr, inf = out
            rewards[s] = np.where(sel, r, 0.0)
            terms[s] = sel & te
            truncs[s] = sel & tr
            for k, info in zip(np.flatnonzero(sel), inf):
                per_env[s.start + int(k)] = info
        self._elapsed[stepping] += 1
        if self.max_episode_steps is not None:  # the TimeLimit a lone env's spec gives it
            truncs |= stepping & (self._elapsed >= self.max_episode_steps)
        if reset.any():  # NEXT_STEP: these ended at the last step
            per_env.update(self._reset(reset, None))
            self._elapsed[reset] = 0
        done = terms | truncs
        infos: dict[str, Any] = {}
        if mode == AR.SAME_STEP and done.any():
            final_obs = self._gather()
            finals = {int(i): per_env[int(i)] for i in np.flatnonzero(done)}
            per_env.update(self._reset(done, None))
            self._elapsed[done] = 0
            for i in range(n):
                if i in finals:
                    infos = self._add_info(infos, {"final_obs": final_obs[i], "final_info": finals[i]}, i)
                infos = self._add_info(infos, per_env[i], i)
            self._autoreset[:] = False
        else:
            for i in range(n):
                infos = self._add_info(infos, per_env[i], i)
            self._autoreset = done.copy()
        return self._gather(), rewards, terms, truncs, infos

    def render(self):
        """Returns each env's current frame (render_mode "rgb_array"), a tuple."""
        if self.render_mode != "rgb_array":
            return None
        frames = []
        for j, s in enumerate(self._slices):
            core = self.cores[j]
            frames += [core.render(k, core.phase(k)) for k in range(s.stop - s.start)]
        return tuple(frames)

    def close_extras(self, **kwargs):
        """Finishes the episodes in progress and frees the renderers and the threads."""
        for c in self.cores:
            c.close()
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def worlds(self, i: int) -> WorldView:
        """Returns env i's run (sim/engine.WorldView)."""
        j = next(j for j, s in enumerate(self._slices) if s.start <= i < s.stop)
        return WorldView(self.cores[j].w, i - self._slices[j].start)
