"""The batch engine: many worlds advanced in lockstep control ticks, the physics native.

A `Worlds` holds N runs of one task (sim/tasks: glide, float, mission, escape, ...), each with
its own parameters, its own MjData and the models of its design (every parameter but the
scenario's: worlds of one design share them; worlds of other designs get theirs, each with its
own constants block). One tick of all of them:

    the task's schedule (its controller)       task.before_tick      numpy over the worlds
    the actuators (syringes, servos, motor)    Actuators.apply       numpy over the worlds
    the physics: the tick's steps, mj_forward  native tick           compiled, no Python per step,
                                                                     GIL released (threads)
    what every run follows (speed, the         Worlds._read          numpy over the worlds
    trajectory, entries, the next step size)
    the task's metrics, phases and events      task.after_tick       numpy over the worlds
    the divergence check                       Worlds._diverged      numpy over the worlds

The native tick (sim/native.py's compiled `stepper`) writes each world's controls, takes its
steps — RK4 at sim.timestep where any part of the robot can reach the water within the tick,
at sim.air_timestep otherwise, chosen per world per tick — closes with the mj_forward mj_step
would start the next step with (reused by that step: the same floats), and gathers what the
tasks read into contiguous arrays (`Worlds.t`, `.qpos`, `.com`, `.out` (the load breakdown),
...). Per-world values are numpy arrays: a world's result is the result of `simulate` with the
same parameters to the last bit (tests/scenario/test_engine.py), because every world runs the
same floating-point operations in the same order as a batch of one.

Events (time, name, text) are per world; they are formatted only for the worlds where something
happened. Observers (MCAP logger, video, viewer) see their world's MjData at every tick.
`run_worlds` runs batches to their end on several threads: each thread runs whole sub-batches
(no barrier between ticks of different threads), so one thread's Python overlaps the other's
native steps.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import mujoco
import numpy as np

from .. import registry
from ..errors import ConfigError
from ..params import Params, to_toml
from ..physics import breakdown as bd
from ..physics import layout as L
from ..physics import soft_actuator as sa
from . import native
from .callback import FluidCallback, loads_for_model
from .model import Indices, compile_spec, indices, load_spec
from .observers import Observer, Observers, Run

_BADQPOS, _BADQVEL, _BADQACC = (int(mujoco.mjtWarning.mjWARN_BADQPOS), int(mujoco.mjtWarning.mjWARN_BADQVEL),
                                 int(mujoco.mjtWarning.mjWARN_BADQACC))
_DIVERGENCE_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
                        mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_INERTIA,
                        mujoco.mjtWarning.mjWARN_CNSTRFULL)
_DIVERGENCE_COLUMNS = np.array([int(w) for w in _DIVERGENCE_WARNINGS], np.int64)
N_WARNING = int(mujoco.mjtWarning.mjNWARNING)
TRAJECTORY_PERIOD_S = 0.01  # the Result's sampled trajectory (plots): 100 Hz, at control ticks
ENTRY_WINDOW_S = 0.15  # s after first contact in which the entry's peak loads are sought
# s after first contact taken at sim.entry_timestep (from the tick before it): the peaks came 7-17 ms
# after contact in every scenario (glides 15-35 deg, the mission's hops, a Douglas 2 sea), while the
# hull's sections enter; the rest of the window is read at sim.timestep
ENTRY_REFINE_S = 0.06
# the first water entry's peaks as metrics of a glide or a mission (the names of Worlds.entry_peaks' rows)
ENTRY_PEAK_METRICS = {"entry_peak_force_n": "entry_force_n", "entry_peak_water_load_n": "water_load_n",
                      "entry_peak_accel_mps2": "accel_mps2"}
AIR_MARGIN_M = 0.02  # m: the air step is taken only while the robot is this much clearer than one tick of sinking
_TRAJ_COLS = 15  # a sampled trajectory's row: t, CG (3), root quaternion (4), root velocity (3), alpha, wings (2), wet
_TRAJ_ROWS = 256  # rows a batch's trajectories start with (a glide samples ~220; grown fourfold when full)
DIVERGENCE_EVERY = 5  # ticks between full divergence checks in the air (every tick near the water)
MODEL_CACHE = 32  # compiled designs kept per process
_SLAM = bd.VECTOR_OFFSET["slam_force"]
_WATER_VECTORS = tuple(bd.VECTOR_OFFSET[n] for n in ("buoyancy", "hydro_force", "added_mass_force", "slam_force"))
_INTEGRATORS = {int(mujoco.mjtIntegrator.mjINT_RK4): 1, int(mujoco.mjtIntegrator.mjINT_EULER): 2}
# ticks one call of the compiled quiet ticks runs at most, over all its worlds (a signal such as
# Ctrl-C is seen between calls: ~0.1 s of glides); each world gets its share, at least 8
QUIET_MAX_TICKS = 4000
# the tasks' per-tick work the compiled quiet ticks know (Task.quiet): sim/quiet.py's codes
QUIET_CODES = {"none": 0, "glide": 1, "escape": 2, "mission": 3}
_QUIET_METHODS = ("before_tick", "ends", "after_tick")


def quiet_share(n: int) -> int:
    """Returns the quiet ticks a world of a batch of n may run in one call (QUIET_MAX_TICKS shared)."""
    return max(8, QUIET_MAX_TICKS // max(1, n))


def quiet_code(task_cls) -> int:
    """Returns the quiet ticks' code of a task class (QUIET_CODES), or -1 where they do not know
    its per-tick work: no Task.quiet, or a subclass that changes a method of the class that
    declared it (a new task's ticks all run in numpy)."""
    name = getattr(task_cls, "quiet", None)
    if name not in QUIET_CODES:
        return -1
    owner = next(c for c in task_cls.__mro__ if "quiet" in c.__dict__)
    if any(getattr(task_cls, k) is not getattr(owner, k) for k in _QUIET_METHODS):
        return -1
    return QUIET_CODES[name]


_STATE_SIG = int(mujoco.mjtState.mjSTATE_INTEGRATION)


def mj_state(model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
    """Returns data's whole integration state (mjSTATE_INTEGRATION: time, qpos, qvel, act, ctrl,
    applied forces, mocap, userdata, warm start, plugin and history) and its warning counters."""
    vec = np.empty(mujoco.mj_stateSize(model, _STATE_SIG))
    mujoco.mj_getState(model, data, vec, _STATE_SIG)
    return {"state": vec, "warning_number": data.warning.number.copy(),
            "warning_lastinfo": data.warning.lastinfo.copy()}


def set_mj_state(model: mujoco.MjModel, data: mujoco.MjData, state: dict[str, np.ndarray]) -> None:
    """Writes a state from mj_state into data (derived quantities need mj_forward)."""
    mujoco.mj_setState(model, data, state["state"], _STATE_SIG)
    data.warning.number[:] = state["warning_number"]
    data.warning.lastinfo[:] = state["warning_lastinfo"]


def task_class(kind: str):
    """Returns the task class (sim.tasks.Task) of a scenario kind from the registry (the tasks
    register when flyfish_mj is imported); raises ConfigError naming the known kinds."""
    try:
        return registry.info(kind).task
    except KeyError:
        raise ConfigError(f"unknown scenario kind {kind!r}; choose one of: {', '.join(registry.kinds())}") from None


def libm(fn: Callable[[float], float], x: np.ndarray, where: np.ndarray | None = None) -> np.ndarray:
    """Returns fn (a math-module function) of each element of x (where `where` is True; 0 elsewhere).

    The engine's transcendental functions go through the C library's (math.expm1, math.asin, x ** 2,
    as the scalar reference code calls them), not numpy's: numpy's vectorised exp, expm1, arcsin and
    power (SIMD, chosen by the CPU's features) differ from libm in the last bit for a few per cent of
    arguments (on the project's AVX-512 machine: 10 %, 8 % and 5 %), which would make a batch's
    results differ from a run's by rounding, and from machine to machine. The worlds needing them
    are few (moving syringes, swimming robots), so the loop costs little."""
    out = np.zeros(x.shape)
    idx = np.flatnonzero(where) if where is not None else np.arange(x.size)
    flat, dst = x.reshape(-1), out.reshape(-1)
    for k, v in zip(idx.tolist(), flat[idx].tolist()):
        dst[k] = fn(v)
    return out


# ------------------------------------------------------------------------------------------ models
def steps_per_tick(params: Params) -> tuple[int, int, int]:
    """Returns (physics steps per control period in the water, in the air, through an entry);
    raises ConfigError unless sim.control_period is a whole number of each time step."""
    out = []
    for key in ("timestep", "air_timestep", "entry_timestep"):
        dt = getattr(params.sim, key)
        n = params.sim.control_period / dt
        if abs(n - round(n)) > 1e-9 * n or round(n) < 1:
            raise ConfigError(f"sim.control_period ({params.sim.control_period:g} s) must be a whole number of "
                              f"sim.{key} ({dt:g} s)")
        out.append(int(round(n)))
    return out[0], out[1], out[2]


def prepare_spec(params: Params) -> mujoco.MjSpec:
    """Returns the MjSpec of a run of resolved params, energy computed (the divergence check)."""
    spec = load_spec(params)
    spec.option.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    return spec


# every scenario key: what a design is, is every parameter but these (the task reads them; the
# ground-effect switch goes into the constants, so it stays in the design)
_SCENARIO_NEUTRAL = {"scenario.kind": "glide", "scenario.discharge_angle": 0.0, "scenario.speed": 0.0,
                     "scenario.wing_angle": 0.0, "scenario.fold_at_apex": False, "scenario.fold_time": -1.0,
                     "scenario.duration": 1.0, "scenario.start_depth": 1.0, "scenario.hops": 1,
                     "scenario.throttle": 0.0, "scenario.wave_phase": "none", "scenario.exit_on_crest": False}


class Design:
    """A compiled design: its spec, model, Indices, constants, and the models a tick steps with
    (the same model at the near-water, the air and the entry time step)."""

    __slots__ = ("key", "spec", "model", "ix", "C", "n_water", "n_air", "n_entry", "water", "air", "entry", "lock",
                 "held", "spare")

    def __init__(self, key: str, params: Params):
        self.key = key
        self.spec = prepare_spec(params)
        self.model = compile_spec(self.spec)
        self.ix = indices(self.model)
        self.C = tuple(loads_for_model(None, self.model))
        self.n_water, self.n_air, self.n_entry = steps_per_tick(params)
        period = params.sim.control_period
        self.water, self.air, self.entry = copy.copy(self.model), copy.copy(self.model), copy.copy(self.model)
        self.water.opt.timestep = period / self.n_water
        self.air.opt.timestep = period / self.n_air
        self.entry.opt.timestep = period / self.n_entry
        self.lock = threading.Lock()
        self.held = False
        self.spare: list[mujoco.MjData] = []  # MjData a finished lone run gave back (simulate), reset before reuse

    def new_data(self) -> mujoco.MjData:
        """Returns an MjData of the model in its reset state: a spare one reset (what a new MjData
        is: mj_makeData resets it), else a new one."""
        with self.lock:
            d = self.spare.pop() if self.spare else None
        if d is None:
            return mujoco.MjData(self.model)
        mujoco.mj_resetData(self.model, d)
        return d

    def give_back(self, data: mujoco.MjData) -> None:
        """Keeps an MjData no one reads any more for the next run of this design (at most two)."""
        with self.lock:
            if len(self.spare) < 2:
                self.spare.append(data)

    def stepping(self, n: int) -> mujoco.MjModel:
        """Returns the model a tick of n steps steps with (its time step: control period / n)."""
        return self.water if n == self.n_water else self.entry if n == self.n_entry else self.air


_DESIGNS: OrderedDict = OrderedDict()
_DESIGNS_LOCK = threading.Lock()


def design_key(params: Params) -> str:
    """Returns what decides a run's model and constants: every parameter but the scenario's."""
    return _design_key(params)


_NEUTRAL_FIELDS = {k.split(".", 1)[1]: v for k, v in _SCENARIO_NEUTRAL.items()}
_KEYS: dict = {}  # params with the scenario's fields neutral (unvalidated) -> design key: a memo
_KEYS_MAX = 4096


def _design_key(params: Params) -> str:
    try:  # the memo's key: equal for params that differ only in the neutral fields (so equal keys)
        memo = dataclasses.replace(params, scenario=dataclasses.replace(params.scenario, **_NEUTRAL_FIELDS))
        key = _KEYS.get(memo)
    except TypeError:  # an unhashable value: no memo
        return to_toml(params.replace(**_SCENARIO_NEUTRAL))
    if key is None:
        key = to_toml(params.replace(**_SCENARIO_NEUTRAL))
        if len(_KEYS) >= _KEYS_MAX:
            _KEYS.clear()
        _KEYS[memo] = key
    return key


def design(params: Params) -> Design:
    """Returns the compiled Design of resolved params, from the per-process cache when a run of
    the same design built it before (compiling twice in two threads is harmless, once is kept)."""
    key = _design_key(params)
    with _DESIGNS_LOCK:
        hit = _DESIGNS.get(key)
        if hit is not None:
            _DESIGNS.move_to_end(key)
            return hit
    made = Design(key, params)
    with _DESIGNS_LOCK:
        hit = _DESIGNS.setdefault(key, made)
        _DESIGNS.move_to_end(key)
        while len(_DESIGNS) > MODEL_CACHE:
            _DESIGNS.popitem(last=False)
        return hit


# --------------------------------------------------------------------------------------- actuators
class Actuators:
    """The robot's actuators in every world: the wing syringes (soft_actuator's model: volume at
    a bounded rate, pressure with hysteresis, the hinge's rest angle), the pelvic servos' and the
    motor's commands; `apply` writes every world's controls for the tick."""

    def __init__(self, n: int, acts: Sequence[sa.SoftActuatorParams]):
        self.n = n
        f = np.zeros
        self.full, self.rate, self.inv_full, self.band, self.slope = f(n), f(n), f(n), f(n), f(n)
        self.stiff, self.scale, self.rad_per_kpa, self.max_rad = f(n), f(n), f(n), f(n)
        self.acts = list(acts)
        for i, a in enumerate(acts):
            self.configure(i, a)
        self.volume = np.zeros((n, 2))
        self.friction = np.zeros((n, 2))
        self.pressure = np.zeros((n, 2))
        self.moving = np.ones((n, 2), bool)
        self.target = np.zeros((n, 2))
        self.folded = np.zeros(n, bool)
        self.pelvic = np.zeros(n)
        self.pelvic_lr = np.zeros((n, 2))
        self.split = np.zeros(n, bool)  # the fins commanded apart (pelvic_lr) rather than together
        self.throttle = np.zeros(n)

    def configure(self, i: int, a: sa.SoftActuatorParams) -> None:
        """Sets world i's actuator constants."""
        self.acts[i] = a
        self.full[i], self.rate[i], self.inv_full[i] = a.full_volume_ml, a.max_flow_ml_s, a.inv_full_volume
        self.band[i], self.slope[i], self.stiff[i] = a.band_coef_kpa, a.friction_slope_kpa_per_ml, a.stiffening
        self.scale[i], self.rad_per_kpa[i], self.max_rad[i] = a.backbone_scale_kpa, a.rad_per_kpa, a.max_angle_rad

    def rest(self, i: int, wing_deg: float) -> None:
        """Puts world i's syringes at rest at the volume for wing_deg (as make_controller did)."""
        a = self.acts[i]
        v = sa.volume_for_angle(a, wing_deg)
        st = sa.initial_state(a, v)
        self.volume[i] = st.volume_ml
        self.friction[i] = st.friction_kpa
        self.pressure[i] = st.pressure_kpa
        self.moving[i] = True
        self.target[i] = v
        self.folded[i] = wing_deg <= 0.0
        self.pelvic[i] = 0.0
        self.pelvic_lr[i] = 0.0
        self.split[i] = False
        self.throttle[i] = 0.0

    def apply(self, active: np.ndarray, ctrl: np.ndarray, dt: np.ndarray, ix: Indices) -> None:
        """Steps the syringes of the active worlds by dt (s) and writes their controls into ctrl
        (the floats of soft_actuator.step_actuator and rest_angle_rad)."""
        go = (self.volume != self.target) | self.moving
        go &= active[:, None]
        if go.any():
            self._step(go, dt)
        wa = ix.wing_act
        for side in (0, 1):
            g = go[:, side]
            if g.any():
                p = self.pressure[g, side]
                a = self.rad_per_kpa[g] * p
                a = np.where(a < 0.0, 0.0, np.where(a > self.max_rad[g], self.max_rad[g], a))
                ctrl[g, wa[side]] = a
        pa = ix.pelvic_act
        ctrl[active, pa[0]] = np.where(self.split, self.pelvic_lr[:, 0], self.pelvic)[active]
        ctrl[active, pa[1]] = np.where(self.split, self.pelvic_lr[:, 1], self.pelvic)[active]
        ctrl[active, ix.propeller_act] = self.throttle[active]

    def _step(self, go: np.ndarray, dt: np.ndarray) -> None:
        full = self.full[:, None]
        t = np.clip(self.target, 0.0, full)  # (t < 0: 0; t > full: full, as step_actuator)
        v0 = self.volume
        dv = t - v0
        lim = (self.rate * dt)[:, None]
        dv = np.where(dv > lim, lim, np.where(dv < -lim, -lim, dv))
        v = v0 + dv
        v = np.where(v > full, full, np.where(v < 0.0, 0.0, v))
        u = v * self.inv_full[:, None]
        h = self.band[:, None] * u * (1.0 - u)
        f = self.friction + self.slope[:, None] * dv
        f = np.where(f > h, h, np.where(f < -h, -h, f))
        c = self.stiff[:, None]
        p = np.where(c > 1e-9, self.scale[:, None] * libm(math.expm1, c * u, go) + f, self.scale[:, None] * u + f)
        p = np.where(p > 0.0, p, 0.0)
        moved = (v != v0) | (f != self.friction)
        self.volume = np.where(go, v, self.volume)
        self.friction = np.where(go, f, self.friction)
        self.pressure = np.where(go, p, self.pressure)
        self.moving = np.where(go, moved, self.moving)


# ------------------------------------------------------------------------------------------ worlds
@dataclass
class Result:
    """Outcome of a run: status ('ok' or 'diverged'), metrics, events and sampled trajectory."""

    status: str
    metrics: dict[str, float | None]
    events: list[tuple[float, str, str]]
    trajectory: dict[str, np.ndarray]
    message: str = ""
    wall_time_s: float = 0.0
    steps: int = 0
    water_steps: int = 0  # of steps, those at sim.timestep (near the water)
    entry_steps: int = 0  # those at sim.entry_timestep (through a water entry); the rest at sim.air_timestep

    def summary(self) -> dict[str, Any]:
        """Returns the JSON-able summary `simulate --json` prints."""
        out: dict[str, Any] = {"status": self.status}
        out.update({k: (None if v is None else round(float(v), 6)) for k, v in self.metrics.items()})
        if self.message:
            out["message"] = self.message
        out["events"] = [{"t": round(t, 6), "name": n, "text": s} for t, n, s in self.events]
        out["simulated_time_s"] = round(float(self.trajectory["t"][-1]), 6) if len(self.trajectory["t"]) else 0.0
        out["steps"] = self.steps
        out["wall_time_s"] = round(self.wall_time_s, 4)
        return out


class WorldController:
    """One world's controller as observers (and the control API) see it: its phase, events and
    actuator commands, read from and written to the batch's arrays."""

    __slots__ = ("_w", "_i")

    def __init__(self, worlds: "Worlds", i: int):
        object.__setattr__(self, "_w", worlds)
        object.__setattr__(self, "_i", i)

    @property
    def phase(self) -> str:
        return self._w.phase_name(self._i)

    @phase.setter
    def phase(self, name: str) -> None:  # (a test's observer may relabel the phase it logs)
        self._w.phase[self._i] = self._w.code_of(name)

    @property
    def events(self) -> list[tuple[float, str, str]]:
        return self._w.events[self._i]

    @property
    def phase_t0(self) -> float:
        return float(self._w.phase_t0[self._i])

    @property
    def throttle(self) -> float:
        return float(self._w.act.throttle[self._i])

    @throttle.setter
    def throttle(self, value: float) -> None:
        self._w.act.throttle[self._i] = value

    @property
    def target_ml(self) -> list[float]:
        return self._w.act.target[self._i].tolist()

    @property
    def folded(self) -> bool:
        return bool(self._w.act.folded[self._i])

    @property
    def volumes_ml(self) -> list[float]:
        return self._w.act.volume[self._i].tolist()

    @property
    def pressures_kpa(self) -> list[float]:
        return self._w.act.pressure[self._i].tolist()

    @property
    def pelvic(self) -> float:
        return float(self._w.act.pelvic[self._i])

    @property
    def act(self) -> sa.SoftActuatorParams:
        return self._w.act.acts[self._i]

    @property
    def wings(self) -> list[sa.ActuatorState]:
        a = self._w.act
        i = self._i
        return [sa.ActuatorState(float(a.volume[i, s]), float(a.friction[i, s]), float(a.pressure[i, s]),
                                 bool(a.moving[i, s])) for s in (0, 1)]

    def event(self, t: float, name: str, text: str) -> None:
        self._w.event(self._i, t, name, text)

    def set_phase(self, t: float, phase: str, text: str, event: str | None = None) -> None:
        self._w.set_phase(self._i, t, phase, text, event)

    def open_wings(self, t: float, angle_deg: float) -> None:
        self._w.open_wings(self._i, t, angle_deg)

    def fold_wings(self, t: float, why: str) -> None:
        self._w.fold_wings(self._i, t, why)


class Worlds:
    """N runs of one task in lockstep control ticks (see the module docstring).

    params: one resolved Params per world (scenario.kind the task's); observers: per world, a
    tuple of observers (or None); autopilot: the task's own schedule commands the robot (simulate),
    else the caller does (the control API, the environments) between ticks.
    """

    def __init__(self, params: Sequence[Params], task_cls=None, observers: Sequence[tuple] | None = None,
                 autopilot: bool = True, kernel: str | None = None):
        if not params:
            raise ValueError("a batch needs at least one world")
        self.n = n = len(params)
        kinds = {p.scenario.kind for p in params}
        if task_cls is None:
            if len(kinds) != 1:
                raise ValueError(f"one task per batch: these worlds run {sorted(kinds)}")
            task_cls = task_class(next(iter(kinds)))
        self.task_cls = task_cls
        self.params = [task_cls.resolve(p) for p in params]
        self.designs = [design(p) for p in self.params]
        d0 = self.designs[0]
        self.ix: Indices = d0.ix
        m0 = d0.model
        self.nq, self.nv, self.nu, self.ns = m0.nq, m0.nv, m0.nu, m0.nsensordata
        kernels = {p.sim.kernel for p in self.params} if kernel is None else {kernel}
        if len(kernels) != 1:
            raise ValueError("one fluid kernel per batch (sim.kernel)")
        self.kernel = next(iter(kernels))
        if self.kernel == "native" and not native.available():
            self.kernel = "python"
        if self.kernel == "python" and n > 1 and len({d.key for d in self.designs}) > 1:
            raise ValueError("the Python reference kernel serves one design per batch")
        integ = {int(d.model.opt.integrator) for d in self.designs}
        if len(integ) != 1:
            raise ValueError("one integrator per batch (sim.integrator)")
        self.integ = _INTEGRATORS.get(next(iter(integ)), 0)
        self.autopilot = autopilot
        # per world: what its parameters and design give (_configure)
        f = np.zeros
        self.period = f(n)
        self.n_water, self.n_air, self.n_entry = np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(n, np.int64)
        self.mp_water, self.mp_air, self.mp_entry = np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(n, np.int64)
        self.every = np.zeros(n, np.int64)
        self.data: list[mujoco.MjData] = [None] * n
        self.dp = np.zeros(n, np.int64)
        self.C: list = [None] * n
        self.waves = np.zeros(n, bool)
        self.wave_rate, self.wave_slope = f(n), f(n)
        self.power, self.energy_limit, self.t_end = f(n), f(n), f(n)
        f = np.zeros
        # what the native tick gathers (the synchronised state of each world)
        self.t = f(n)
        self.qpos, self.qvel = f((n, self.nq)), f((n, self.nv))
        self.acc, self.com, self.linvel, self.xpos = f((n, 3)), f((n, 3)), f((n, 3)), f((n, 3))
        self.xmat = f((n, 9))
        self.out = f((n, L.N_OUT))
        self.sens = f((n, self.ns))
        self.warn = np.zeros((n, N_WARNING), np.int32)
        self.energy = f((n, 2))
        self.ctrl = f((n, self.nu))
        # the reuse of a tick's closing forward by the next tick's first step (native tick)
        self.fresh = np.zeros(n, bool)
        self.seen_t, self.seen_dt = f(n), f(n)
        self.seen_q, self.seen_v, self.seen_u = f((n, self.nq)), f((n, self.nv)), f((n, self.nu))
        self.watch = np.zeros(n, bool)
        self.peaks = f((n, 6))  # an entry's largest entry force, water load (N), CG acceleration (m/s^2); their times (s)
        # run state
        self.active = np.zeros(n, bool)  # started, not finished, status ok
        self.started = np.zeros(n, bool)
        self.finished = np.zeros(n, bool)
        self.ok = np.ones(n, bool)
        self.messages = [""] * n
        self.t_stop = np.full(n, np.nan)  # where a run MuJoCo reset ended (its data then shows t = 0)
        self.ticks = np.zeros(n, np.int64)
        self.steps = np.zeros(n, np.int64)
        self.water_steps = np.zeros(n, np.int64)
        self.entry_steps = np.zeros(n, np.int64)
        self.resets = np.zeros(n, np.int64)
        self.e_lim = f(n)
        self.wet_soon = np.zeros(n, bool)
        self.t_prev = f(n)
        self.wall0 = np.zeros(n)
        self.results: list[Result | None] = [None] * n
        # what every run follows (Simulation._read's state)
        self.speed, self.accel, self.wet = f(n), f(n), f(n)
        self.wings_dry = np.ones(n, bool)
        self.apex_now = np.zeros(n, bool)
        # controller
        self.act = Actuators(n, [sa.actuator_params(p) for p in self.params])
        for i in range(n):
            self._configure(i)
        self.phase = np.zeros(n, np.int64)
        self.phase_t0 = f(n)
        self.events: list[list[tuple[float, str, str]]] = [[] for _ in range(n)]
        # the entry watch (every water entry after an exit: HopWatch)
        self.hw_armed = np.zeros(n, bool)
        self.hw_has_prev = np.zeros(n, bool)
        self.hw_prev = f((n, 3))  # (t, clearance, speed)
        self.hw_t0 = np.full(n, np.nan)
        self.hw_closing = np.zeros(n, bool)  # armed, and the clearance fell over the last tick
        self.hw_speed0 = np.full(n, np.nan)  # the CG's speed at the contact (m/s)
        self.entry_peaks: list[list[dict[str, float]]] = [[] for _ in range(n)]  # per world, one row an entry
        # the sampled trajectories: rows of _TRAJ_COLS values and the phase code, per world (grown as needed)
        self._traj = np.empty((n, _TRAJ_ROWS, _TRAJ_COLS))
        self._traj_phase = np.zeros((n, _TRAJ_ROWS), np.int64)
        self._traj_n = np.zeros(n, np.int64)
        self.views = [WorldController(self, i) for i in range(n)]
        self._observers = [Observers(tuple(o or ())) for o in (observers or [()] * n)]
        self.has_observers = np.array([bool(o.observers) for o in self._observers], bool)
        self.runs: list[Run | None] = [None] * n
        self.progress: Callable[[float], None] | None = None  # told a world's time every 50 ticks (one run)
        # an external integrator: integrate(worlds, i, n) takes world i's n steps of the tick in its
        # MjData instead of the native stepper (MuJoCo Warp in studies/precision.py); the engine then
        # brings the state in sync (mj_forward with mj_step's checks) as after its own steps
        self.integrate: Callable[["Worlds", int, int], None] | None = None
        backends = {(p.sim.backend, p.sim.device) for p in self.params}
        if len(backends) != 1:
            raise ValueError("one backend and device per batch (sim.backend, sim.device)")
        self.backend, self.device = next(iter(backends))
        self._use_backend()
        self.task = task_cls(self)
        for i in range(n):
            self.task.configure(self, i)
        # the quiet ticks (sim/quiet.py): what they hand back, and the task's per-tick work they know
        self.compiled_ticks = True  # False: every tick in this module's numpy (the reference the tests compare)
        self.quiet_code = quiet_code(task_cls)
        self._reentry_code = self.code_of("re-entry")
        self.q_stage, self.q_why = np.zeros(n, np.int64), np.zeros(n, np.int64)
        self.q_budget, self.q_ran = np.zeros(n, np.int64), np.zeros(n, np.int64)
        self.q_nstep, self.q_refine, self.q_wet0 = np.zeros(n, np.int64), np.zeros(n, bool), np.zeros(n, bool)
        b, z = np.zeros(n, bool), np.zeros(n)
        self._q_dummy_g = (b, z, z)
        self._q_dummy_m = (b, z, np.zeros((n, 3)), np.zeros((n, 3)), z, z, z, z, z, z, b, z, b)
        zi = np.zeros(n, np.int64)
        self._q_dummy_x = (z, z, z, z, z, zi, zi, z, z, b, np.zeros(7), np.zeros(10, np.int64))

    def _use_backend(self) -> None:
        """Sets the external integrator of sim.backend: MuJoCo Warp over all worlds of the batch
        (sim/warp_engine.BatchStepper) for "warp"; none (the native or Python tick) for "mujoco"."""
        if self.backend == "warp":
            from .warp_engine import BatchStepper

            self.integrate = BatchStepper(self.device)

    def _configure(self, i: int) -> None:
        """Sets world i's per-world values from its params and design (and a new MjData)."""
        p, d = self.params[i], self.designs[i]
        m0 = self.designs[0].model if i else d.model
        if d.ix != self.ix or (d.model.nq, d.model.nv, d.model.nu, d.model.nsensordata) != (self.nq, self.nv, self.nu,
                                                                                             self.ns):
            raise ValueError("the worlds of one batch need models of one structure (the same MJCF)")
        if int(d.model.opt.integrator) != int(m0.opt.integrator):
            raise ValueError("one integrator per batch (sim.integrator)")
        self.period[i] = p.sim.control_period
        self.n_water[i], self.n_air[i], self.n_entry[i] = d.n_water, d.n_air, d.n_entry
        self.mp_water[i], self.mp_air[i], self.mp_entry[i] = d.water._address, d.air._address, d.entry._address
        self.every[i] = max(1, int(round(TRAJECTORY_PERIOD_S / p.sim.control_period)))
        self.data[i] = d.new_data()
        self.dp[i] = self.data[i]._address
        C = self.C[i] = d.C
        wave = C[L.C_WAVE_N] > 0
        self.waves[i] = wave
        self.wave_rate[i] = C[L.C_WAVE_RATE] if wave else 0.0
        self.wave_slope[i] = C[L.C_WAVE_SLOPE] if wave else 0.0
        self.power[i] = p.propulsion.power
        self.energy_limit[i] = p.sim.energy_limit
        self.t_end[i] = p.scenario.duration - 1e-9
        self.act.configure(i, sa.actuator_params(p))

    def set_params(self, i: int, params: Params) -> None:
        """Gives world i new parameters (its next run's: an environment's randomised episode),
        of the batch's task; its design is compiled or taken from the cache. Call start(i) next."""
        if self.kernel == "python":
            raise ValueError("the Python reference kernel's batch keeps its design")
        p = self.task_cls.resolve(params)
        if p.scenario.kind != self.task.kind or p.sim.kernel != self.params[i].sim.kernel:
            raise ValueError(f"world {i} runs {self.task.kind!r} on the {self.kernel} kernel")
        self.params[i] = p
        self.designs[i] = design(p)
        self._configure(i)
        self.task.configure(self, i)
        self.started[i] = self.finished[i] = False

    def set_observers(self, i: int, observers: tuple) -> None:
        """Sets the observers of world i's next run (before start)."""
        self._observers[i] = Observers(tuple(observers or ()))
        self.has_observers[i] = bool(self._observers[i].observers)

    # -- copying -------------------------------------------------------------------------------
    _LIVE = ("designs", "data", "dp", "mp_water", "mp_air", "mp_entry", "views", "_observers", "has_observers", "runs",
             "progress", "C", "integrate")

    def __getstate__(self) -> dict[str, Any]:
        """Returns the batch as plain Python and numpy state (copy.deepcopy, pickle): every array,
        the task's, and each world's MjData integration state (mjSTATE_INTEGRATION) and warning
        counters; the copy rebuilds the models (from the design cache, or compiled from params in
        another process) and the MjData. Observers are not copied (they write one run's files)."""
        if any(o.observers for o in self._observers):
            raise TypeError("a batch with observers cannot be copied or pickled: they write one run's files")
        st = {k: v for k, v in self.__dict__.items() if k not in self._LIVE}
        st["_mj"] = [mj_state(d.model, data) for d, data in zip(self.designs, self.data)]
        return st

    def __setstate__(self, st: dict[str, Any]) -> None:
        mj = st.pop("_mj")
        self.__dict__.update(st)
        self.designs = [design(p) for p in self.params]
        self.C = [d.C for d in self.designs]
        self.data = [mujoco.MjData(d.model) for d in self.designs]
        self.dp = np.array([d._address for d in self.data], np.int64)
        self.mp_water = np.array([d.water._address for d in self.designs], np.int64)
        self.mp_air = np.array([d.air._address for d in self.designs], np.int64)
        self.mp_entry = np.array([d.entry._address for d in self.designs], np.int64)
        self.views = [WorldController(self, i) for i in range(self.n)]
        self._observers = [Observers(()) for _ in range(self.n)]
        self.has_observers = np.zeros(self.n, bool)
        self.progress = None
        self.integrate = None
        self._use_backend()
        self.fresh[:] = False  # the copy's first tick takes a full mj_step (the same floats)
        self.runs = [None] * self.n
        for dz, data, state in zip(self.designs, self.data, mj):
            set_mj_state(dz.model, data, state)
        if self.kernel == "native":
            native.install()
            self.resync()

    def resync(self) -> None:
        """Computes the derived quantities (kinematics, sensors, loads) of each started world's
        state (after a copy: the Python kernel's hook must be in place first)."""
        for i, (dz, data) in enumerate(zip(self.designs, self.data)):
            if self.started[i]:
                mujoco.mj_forward(dz.model, data)
                mujoco.mj_subtreeVel(dz.model, data)
                self.runs[i] = Run(self.params[i], dz.spec, dz.model, self.ix, self.views[i], data,
                                   _Loads(data, self.C[i]))
                self.runs[i].t, self.runs[i].step = float(data.time), int(self.ticks[i])

    # -- phases and events ---------------------------------------------------------------------
    def code_of(self, name: str) -> int:
        return registry.phase_code(name)

    def phase_name(self, i: int) -> str:
        return registry.phase_name(int(self.phase[i]))

    def event(self, i: int, t: float, name: str, text: str) -> None:
        """Records an event of world i (time s, name, message)."""
        self.events[i].append((t, name, text))

    def set_phase(self, i: int, t: float, phase: str, text: str, event: str | None = None) -> None:
        """Enters world i into a phase at time t and records it as an event (named `event`,
        default the phase)."""
        self.phase[i] = self.code_of(phase)
        self.phase_t0[i] = t
        self.event(i, t, event or phase, text)

    def open_wings(self, i: int, t: float, angle_deg: float) -> None:
        """Commands world i's syringes to the volume that gives angle_deg."""
        v = sa.volume_for_angle(self.act.acts[i], angle_deg)
        self.act.target[i] = v
        self.act.folded[i] = angle_deg <= 0.0
        self.event(i, t, "wings_open", f"wings commanded open to {angle_deg:.0f} deg ({v:.2f} mL)")

    def fold_wings(self, i: int, t: float, why: str) -> None:
        """Commands world i's syringes empty: the wings spring back folded."""
        if self.act.folded[i]:
            return
        self.act.target[i] = 0.0
        self.act.folded[i] = True
        if self.phase_name(i) in ("glide", "descent"):
            self.set_phase(i, t, "folded", f"wings folding ({why})", event="fold")
        else:
            self.event(i, t, "fold", f"wings folding ({why})")

    # -- life cycle ----------------------------------------------------------------------------
    def start(self, ids: Sequence[int] | None = None) -> None:
        """Puts worlds ids (default all) in their task's start state and follows that state."""
        ids = list(range(self.n)) if ids is None else [int(i) for i in ids]
        if self.kernel == "native":
            native.install()
        for i in ids:
            self._reset_world(i)
            self.task.initialize(self, i)  # ends with mj_forward
            self._gather(i)
            d = self.data[i]
            self.resets[i] = self._reset_count(i)
            self.e_lim[i] = self.energy_limit[i] * abs(float(d.energy[0] + d.energy[1])) + 10.0
            self.wall0[i] = time.perf_counter()
            self.started[i], self.finished[i], self.active[i] = True, False, True
        sel = np.zeros(self.n, bool)
        sel[ids] = True
        self.task.started(self, sel)
        self._read(sel)
        for i in ids:
            obs = self._observers[i]
            run = self.runs[i] = Run(self.params[i], self.designs[i].spec, self.designs[i].model, self.ix,
                                     self.views[i], self.data[i], _Loads(self.data[i], self.C[i]))
            if obs.observers:
                run.place_rays()
                obs.start(run)

    def _reset_world(self, i: int) -> None:
        self.ok[i] = True
        self.messages[i] = ""
        self.t_stop[i] = np.nan
        self.ticks[i] = self.steps[i] = self.water_steps[i] = self.entry_steps[i] = 0
        self.fresh[i] = False
        self.watch[i] = False
        self.peaks[i] = 0.0
        self.events[i] = []
        self.phase[i] = 0
        self.phase_t0[i] = 0.0
        self.hw_armed[i] = self.hw_has_prev[i] = False
        self.hw_t0[i] = np.nan
        self.hw_closing[i] = False
        self.hw_speed0[i] = np.nan
        self.entry_peaks[i] = []
        self._traj_n[i] = 0
        self.results[i] = None
        self.apex_now[i] = False

    def _gather(self, i: int) -> None:
        """Reads world i's synchronised MjData into the batch's arrays (what the native tick gathers)."""
        m, d, ix = self.designs[i].model, self.data[i], self.ix
        mujoco.mj_subtreeVel(m, d)
        self.t[i] = d.time
        self.qpos[i], self.qvel[i] = d.qpos, d.qvel
        self.acc[i] = d.qacc[ix.root_dof:ix.root_dof + 3] if ix.root_dof >= 0 else 0.0
        b = ix.root_body
        self.com[i], self.linvel[i], self.xpos[i] = d.subtree_com[b], d.subtree_linvel[b], d.xpos[b]
        self.xmat[i] = d.xmat[b]
        self.out[i] = d.userdata[L.U_O:L.U_O + L.N_OUT]
        self.sens[i] = d.sensordata
        self.warn[i] = d.warning.number
        self.energy[i] = d.energy
        self.ctrl[i] = d.ctrl
        self.seen_u[i] = d.ctrl

    def _reset_count(self, i: int) -> int:
        w = self.warn[i]
        return int(w[_BADQPOS]) + int(w[_BADQVEL]) + int(w[_BADQACC])

    @property
    def done(self) -> np.ndarray:
        """Returns per world: finished, diverged or at scenario.duration."""
        return self.finished | ~self.ok | (self.t >= self.t_end)

    # -- one tick ------------------------------------------------------------------------------
    def before(self, sel: np.ndarray) -> np.ndarray:
        """Runs the task's schedule (autopilot) for the worlds sel at their current time;
        returns the worlds that end here instead of ticking (the task's own end)."""
        if not self.autopilot:
            return np.zeros(self.n, bool)
        self.task.before_tick(self, sel)
        return self.task.ends(self, sel) & sel

    def tick(self, sel: np.ndarray) -> None:
        """Advances worlds sel (bool mask of active worlds) by one control tick."""
        if not sel.any():
            return
        nstep, refine, wet = self._physics(sel)
        self._post(sel, nstep, refine, wet)

    def _physics(self, sel: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The first part of a tick of worlds sel: the actuators, the step choice, the physics
        steps; returns (steps taken per world, the entry's refined steps, near the water) for _post."""
        self.act.apply(sel, self.ctrl, self.period, self.ix)
        wet = self.wet_soon
        # an entry (from the tick before first contact to the end of its window): its peaks are read
        # after every physics step, and up to ENTRY_REFINE_S after the contact at sim.entry_timestep
        entering = ~np.isnan(self.hw_t0)
        watch = sel & (entering | (self.hw_closing & wet))
        with np.errstate(invalid="ignore"):
            refine = watch & (~entering | (self.t < self.hw_t0 + ENTRY_REFINE_S))
        nstep = np.where(refine, self.n_entry, np.where(wet, self.n_water, self.n_air))
        mp = np.where(refine, self.mp_entry, np.where(wet, self.mp_water, self.mp_air))
        self.watch[:] = watch
        ids = np.flatnonzero(sel)
        if self.integrate is not None:
            self._external_tick(ids, nstep)
        elif self.kernel == "native":
            native.stepper().tick(ids, mp, self.dp, nstep, self.integ, self.ix.propeller_act, self.nq, self.nv,
                                  self.nu, self.ns, self.ix.root_body, self.ix.root_dof, self.ctrl, self.fresh,
                                  self.seen_t, self.seen_dt, self.seen_q, self.seen_v, self.seen_u, self.watch,
                                  self.peaks, self.t, self.qpos, self.qvel, self.acc, self.com, self.linvel,
                                  self.xpos, self.xmat, self.out, self.sens, self.warn, self.energy)
        else:
            self._python_tick(ids, wet, nstep)
        return nstep, refine, wet

    def _post(self, sel: np.ndarray, nstep: np.ndarray, refine: np.ndarray, wet: np.ndarray) -> None:
        """The rest of a tick of worlds sel after its physics: the step counts, MuJoCo's resets,
        what every run follows and the task's metrics (_read), the divergence check, observers."""
        self.steps[sel] += nstep[sel]
        near = sel & wet & ~refine
        self.water_steps[near] += nstep[near]
        self.entry_steps[sel & refine] += nstep[sel & refine]
        counts = (self.warn[:, _BADQPOS].astype(np.int64) + self.warn[:, _BADQVEL] + self.warn[:, _BADQACC])
        reset = sel & (counts != self.resets)
        if reset.any():
            for i in np.flatnonzero(reset):
                self._reset_by_mujoco(int(i))
        good = sel & ~reset
        self.ticks[good] += 1
        self._read(good)
        check = good & ((self.ticks % DIVERGENCE_EVERY == 0) | self.wet_soon)
        if check.any():
            for i in np.flatnonzero(self._suspect(check)):
                bad = self._diverged(int(i))
                if bad:
                    self.ok[i] = False
                    self.active[i] = False
                    self.messages[i] = bad
                    self.event(int(i), float(self.t_prev[i] + self.period[i]), "divergence", bad)
        if self.has_observers.any():
            self._observe(good)
        if self.progress is not None:
            for i in np.flatnonzero(good & (self.ticks % 50 == 0)):
                self.progress(float(self.data[i].time))

    def _observe(self, sel: np.ndarray) -> None:
        """Lets the observers of worlds sel see the tick just taken."""
        for i in np.flatnonzero(sel & self.has_observers):
            run = self.runs[i]
            run.t, run.step = float(self.data[i].time), int(self.ticks[i])
            self._observers[i].step(run)

    # -- quiet ticks, compiled (sim/quiet.py) ----------------------------------------------------
    def quiet_ready(self, schedule: bool = True) -> bool:
        """Returns True when this batch's quiet ticks may go to sim/quiet.py: the compiled
        stepper, a task whose per-tick work it knows, no external integrator, and the task's
        own schedule (schedule False: the caller commands the worlds, advance)."""
        return (self.compiled_ticks and self.quiet_code >= 0 and self.kernel == "native"
                and (self.autopilot or not schedule) and self.integrate is None)

    def advance(self, sel: np.ndarray, ticks: int, stop: Callable[[np.ndarray], np.ndarray] | None = None) -> np.ndarray:
        """Advances worlds sel (their commands set by the caller: the environments) by up to
        `ticks` control ticks, each world stopping early where it is done (Worlds.done: its
        duration, a divergence) or where stop(mask) says after a tick; returns where stop did.
        stop must read only what the engine's numpy part of a tick sets (an event, a crossing:
        the glide end) and change nothing: on the compiled quiet ticks it is asked only after
        those. Observed worlds and the Python kernel take every tick in numpy."""
        terminated = np.zeros(self.n, bool)
        if not self.quiet_ready(schedule=False) or self.has_observers[sel].any():
            active = sel.copy()
            for _ in range(ticks):
                active &= ~self.done
                if not active.any():
                    break
                self.tick(active)
                active &= self.ok
                if stop is not None:
                    term = stop(active)
                    terminated |= term
                    active &= ~term
            return terminated
        remaining = np.where(sel, ticks, 0).astype(np.int64)
        share = quiet_share(self.n)
        while remaining.any():
            self.quiet(np.minimum(remaining, share), schedule=False)
            why = self.q_why
            remaining = np.where(why >= 0, remaining - self.q_ran, 0)
            post = why == 2
            if post.any():
                self._post(post, self.q_nstep, self.q_refine, self.q_wet0.copy())
                remaining[post & ~self.ok] = 0
                if stop is not None:
                    term = stop(post & self.ok)
                    terminated |= term
                    remaining[term] = 0
            remaining[why == 1] = 0
        return terminated

    def quiet(self, budget: np.ndarray | None = None, schedule: bool = True) -> int:
        """Runs quiet ticks in sim/quiet.py, world after world, each until it needs this engine's
        Python or has run budget[k] ticks (default: quiet_share); self.q_why says where each
        stopped (0: the budget, after a tick; 1: before a tick, to run its schedule or finish it;
        2: after a tick, whose rest is _post's; -1: not started or finished). Worlds with self.q_stage 1 start at their tick.
        Returns the ticks run."""
        ix, a, task = self.ix, self.act, self.task
        met = getattr(task, "met", None)
        if self.quiet_code >= 1:
            g = (task.fold_at_apex, task.fold_time, getattr(task, "end_after", self._q_dummy_g[1]))
            pv = met.prev
            m = (pv.has, pv.t, pv.cg, pv.vel, pv.clear, pv.hull, met.z0, met.apex, met.glide_end_t, met.touchdown_t,
                 met.cleared, met.max_aoa, met.rising)
        else:
            g, m = self._q_dummy_g, self._q_dummy_m
        if self.quiet_code == 3:
            x = (task.depth, task.hold_z, task.climb_at, task.climb_target, task.throttle, task.hops_done, task.hops,
                 met.exit_speed, task.later.z0, task.later.rising, task.quiet_constants, task.quiet_codes)
        else:
            x = self._q_dummy_x
        if budget is None:
            budget = self.q_budget
            budget[:] = quiet_share(self.n)
        return int(native.stepper().quiet(
            self.quiet_code, budget, schedule, self.progress is not None, self.integ, ix.propeller_act, self.nq,
            self.nv, self.nu, self.ns, ix.root_body, ix.root_dof, ix.root_qpos, ix.wing_qpos[0], ix.wing_qpos[1],
            ix.wing_act[0], ix.wing_act[1], ix.pelvic_act[0], ix.pelvic_act[1], self._reentry_code, _BADQPOS,
            _BADQVEL, _BADQACC, ENTRY_REFINE_S, ENTRY_WINDOW_S, AIR_MARGIN_M, DIVERGENCE_EVERY,
            self.q_stage, self.q_why, self.q_ran, self.q_nstep, self.q_refine, self.q_wet0,
            self.mp_water, self.mp_air, self.mp_entry, self.dp, self.n_water, self.n_air, self.n_entry,
            self.ctrl, self.fresh, self.seen_t, self.seen_dt, self.seen_q, self.seen_v, self.seen_u, self.watch,
            self.peaks, self.t, self.qpos, self.qvel, self.acc, self.com, self.linvel, self.xpos, self.xmat, self.out,
            self.sens, self.warn, self.energy,
            self.active, self.started, self.finished, self.ok, self.t_end, self.period, self.ticks, self.steps,
            self.water_steps, self.entry_steps, self.resets, self.every, self.e_lim, self.power, _DIVERGENCE_COLUMNS,
            self.t_prev, self.speed, self.accel, self.wet, self.wings_dry, self.apex_now, self.wet_soon, self.phase,
            self.waves, self.wave_rate, self.wave_slope, self.hw_armed, self.hw_has_prev, self.hw_prev, self.hw_t0,
            self.hw_closing, self._traj, self._traj_phase, self._traj_n,
            a.full, a.rate, a.inv_full, a.band, a.slope, a.stiff, a.scale, a.rad_per_kpa, a.max_rad, a.volume,
            a.friction, a.pressure, a.moving, a.target, a.folded, a.pelvic, a.pelvic_lr, a.split, a.throttle, *g, *m,
            self.phase_t0, *x))

    def _python_tick(self, ids: np.ndarray, wet: np.ndarray, nstep: np.ndarray) -> None:
        """The native tick's steps in Python (the Python reference kernel, or no numba): the same
        MuJoCo calls on the design's model with its time step switched."""
        for i in ids:
            i = int(i)
            dz = self.designs[i]
            d = self.data[i]
            dt = float(self.period[i] / nstep[i])
            if self.kernel == "python":  # the Python hook serves the design's model itself (its time step switched)
                m = dz.model
                if m.opt.timestep != dt:
                    m.opt.timestep = dt
            else:  # the compiled hook, MuJoCo called from Python: the design's water, air and entry models, as natively
                m = dz.stepping(int(nstep[i]))
            d.ctrl[:] = self.ctrl[i]
            reuse = (self.fresh[i] and self.integ > 0 and d.time == self.seen_t[i] and dt == self.seen_dt[i]
                     and self.ctrl[i, self.ix.propeller_act] == self.seen_u[i, self.ix.propeller_act]
                     and d.qpos.tobytes() == self.seen_q[i].tobytes() and d.qvel.tobytes() == self.seen_v[i].tobytes())
            if reuse:
                if self.ctrl[i].tobytes() != self.seen_u[i].tobytes():
                    mujoco.mj_forwardSkip(m, d, mujoco.mjtStage.mjSTAGE_VEL, 0)
                    mujoco.mj_checkAcc(m, d)
                if self.integ == 1:
                    mujoco.mj_RungeKutta(m, d, 4)
                else:
                    mujoco.mj_Euler(m, d)
            else:
                mujoco.mj_step(m, d)
            if self.watch[i]:
                self._watch_step(i)
            for _ in range(int(nstep[i]) - 1):
                mujoco.mj_step(m, d)
                if self.watch[i]:
                    self._watch_step(i)
            mujoco.mj_checkPos(m, d)
            mujoco.mj_checkVel(m, d)
            mujoco.mj_forward(m, d)
            mujoco.mj_checkAcc(m, d)
            self._gather(i)
            self.seen_t[i], self.seen_dt[i] = d.time, dt
            self.seen_q[i], self.seen_v[i] = d.qpos, d.qvel
            self.fresh[i] = True

    def _external_tick(self, ids: np.ndarray, nstep: np.ndarray) -> None:
        """The tick's steps by self.integrate (an external integrator), then the native tick's
        closing: mj_checkPos, mj_checkVel, mj_forward, mj_checkAcc and the gather. The entry's
        peaks are sampled once a tick here, after the closing mj_forward (the integrator's steps are
        its own), unless the integrator reads them after each of its steps (`watches_steps` True:
        the warp backend, through watch_values). A batched integrator (`batched` True: the warp
        backend) takes the steps of all worlds ids in one call, integrate.step_batch(worlds, ids,
        nstep)."""
        batched = getattr(self.integrate, "batched", False)
        if batched:
            for i in ids:
                self.data[int(i)].ctrl[:] = self.ctrl[int(i)]
            self.integrate.step_batch(self, ids, nstep)
        for i in ids:
            i = int(i)
            dz, d = self.designs[i], self.data[i]
            m = dz.stepping(int(nstep[i]))
            if not batched:
                d.ctrl[:] = self.ctrl[i]
                self.integrate(self, i, int(nstep[i]))
            mujoco.mj_checkPos(m, d)
            mujoco.mj_checkVel(m, d)
            mujoco.mj_forward(m, d)
            mujoco.mj_checkAcc(m, d)
            if self.watch[i] and not getattr(self.integrate, "watches_steps", False):
                self._watch_step(i)
            self._gather(i)
            self.fresh[i] = False

    def _watch_step(self, i: int) -> None:
        """Follows one physics step of an entry (the native tick's _watch, the same floats): the
        largest entry force, water load (N) and CG acceleration (m/s^2) so far, and when each was reached."""
        d = self.data[i]
        r = self.ix.root_dof
        self.watch_values(i, d.userdata[L.U_O:L.U_O + L.N_OUT].tolist(), d.qacc[r:r + 3].tolist(), d.time)

    def watch_values(self, i: int, v: list, acc: list, t: float) -> None:
        """_watch_step's update of world i's entry peaks from one step's breakdown v (N_OUT
        values), the root's linear acceleration acc (m/s^2) and its time t (s)."""
        pk = self.peaks
        j = _SLAM
        sx, sy, sz = v[j], v[j + 1], v[j + 2]
        s = math.sqrt(sx * sx + sy * sy + sz * sz)
        if s > pk[i, 0]:
            pk[i, 0], pk[i, 3] = s, t
        wx = wy = wz = 0.0
        for j in _WATER_VECTORS:
            wx += v[j]
            wy += v[j + 1]
            wz += v[j + 2]
        w = math.sqrt(wx * wx + wy * wy + wz * wz)
        if w > pk[i, 1]:
            pk[i, 1], pk[i, 4] = w, t
        ax, ay, az = acc
        a = math.sqrt(ax * ax + ay * ay + az * az)
        if a > pk[i, 2]:
            pk[i, 2], pk[i, 5] = a, t

    def _reset_by_mujoco(self, i: int) -> None:
        """Ends world i, which MuJoCo reset within this tick (a NaN or runaway position, velocity
        or acceleration): diverged, at the tick's end time; the reset state (t = 0) is never
        read as the robot's."""
        w = self.warn[i]
        names = [nm for nm, k in (("mjWARN_BADQPOS", _BADQPOS), ("mjWARN_BADQVEL", _BADQVEL), ("mjWARN_BADQACC", _BADQACC))
                 if w[k]]
        t = float(self.t_prev[i] + self.period[i])
        self.t_stop[i] = t
        self.ticks[i] += 1
        bad = f"MuJoCo warning {'/'.join(names)} (bad state, MuJoCo reset it) in the tick ending at t = {t:.4f} s"
        self.ok[i] = False
        self.active[i] = False
        self.messages[i] = bad
        self.event(i, t, "divergence", bad)
        self.fresh[i] = False

    def _suspect(self, sel: np.ndarray) -> np.ndarray:
        """Returns the worlds of sel that _diverged may find diverged (its tests over the arrays:
        a superset of the diverged, so only those get the per-world check and its message)."""
        qv = self.qvel
        bad = ~(np.isfinite(self.qpos).all(axis=1) & np.isfinite(qv).all(axis=1))
        bad |= (self.warn[:, _DIVERGENCE_COLUMNS] != 0).any(axis=1)
        e = self.energy[:, 0] + self.energy[:, 1]
        bad |= ~(np.abs(e) <= self.e_lim + self.power * self.t)
        bad |= ~(np.abs(qv).max(axis=1, initial=0.0) <= 1e3)
        return sel & bad

    def _diverged(self, i: int) -> str:
        """Returns why world i's state diverged ('' if it did not): NaN, a MuJoCo warning,
        runaway energy (J) or velocity."""
        qp, qv = self.qpos[i], self.qvel[i]
        t = float(self.t[i])
        if not (np.isfinite(qp).all() and np.isfinite(qv).all()):
            return f"NaN or infinite state at t = {t:.4f} s"
        counts = self.warn[i]
        for w in _DIVERGENCE_WARNINGS:
            if counts[w]:
                return f"MuJoCo warning {mujoco.mjtWarning(w).name} at t = {t:.4f} s"
        en = self.energy[i].tolist()
        e = en[0] + en[1]
        lim = float(self.e_lim[i] + self.power[i] * t)
        if abs(e) > lim:
            return f"runaway energy {e:.3g} J (limit {lim:.3g} J) at t = {t:.4f} s"
        if float(np.max(np.abs(qv))) > 1e3:
            return f"runaway velocity at t = {t:.4f} s"
        return ""

    def _read(self, sel: np.ndarray) -> None:
        """Follows the synchronised state of worlds sel: what every run follows, the task's
        metrics, phases and events, the next tick's time step (Simulation._read's order)."""
        if not sel.any():
            return
        out = self.out
        self.t_prev = np.where(sel, self.t, self.t_prev)
        r = self.ix.root_dof
        v = self.qvel[:, r:r + 3]
        vx, vy, vz = v[:, 0], v[:, 1], v[:, 2]
        speed = np.sqrt(vx * vx + vy * vy + vz * vz)
        a = self.acc
        with np.errstate(divide="ignore", invalid="ignore"):
            accel = np.where(speed > 1e-9, (a[:, 0] * vx + a[:, 1] * vy + a[:, 2] * vz) / speed, 0.0)
        wet = out[:, L.O_WET]
        wings_dry = (out[:, L.O_WING_WET] <= 0.0) & (out[:, L.O_WING_WET + 1] <= 0.0)
        self.speed = np.where(sel, speed, self.speed)
        self.accel = np.where(sel, accel, self.accel)
        self.wet = np.where(sel, wet, self.wet)
        self.wings_dry = np.where(sel, wings_dry, self.wings_dry)
        self.apex_now[sel] = False
        sample = sel & (self.ticks % self.every == 0)
        if sample.any():
            self._sample(sample)
        self.task.after_tick(self, sel)
        self._entries(sel)
        reentry = sel & (self.phase == self.code_of("re-entry")) & (wet >= 1.0)
        for i in np.flatnonzero(reentry):
            self.set_phase(int(i), float(self.t[i]), "under water", "the hull is under water")
        # the air step only where no part of the robot can reach the water within the next tick
        lv = self.linvel
        sink = np.where(lv[:, 2] < 0.0, -lv[:, 2] * self.period, 0.0)
        if self.waves.any():  # ... nor the surface rise to it: |d eta/dt| + |grad eta| |v_h| bound it
            for i in np.flatnonzero(sel & self.waves):
                sink[i] += (self.wave_rate[i] + self.wave_slope[i] * math.hypot(lv[i, 0], lv[i, 1])) * self.period[i]
        soon = ((out[:, L.O_CLEAR] <= sink + AIR_MARGIN_M) | (wet > 0.0) | ~wings_dry | (out[:, L.O_ACTIVE] > 0.0))
        self.wet_soon = np.where(sel, soon, self.wet_soon)

    def _entries(self, sel: np.ndarray) -> None:
        """Every water entry after an exit (HopWatch): the re-entry found between ticks where the
        clearance crosses 0 (a mission's task enters the re-entry phase there), and the entry's
        peak loads over ENTRY_WINDOW_S, reported once the window has passed; they are read from the
        tick before the contact (closing: armed, the clearance falling) and start over after a report."""
        clear = self.out[:, L.O_CLEAR]
        lv = self.linvel
        cg_speed = np.sqrt(lv[:, 0] * lv[:, 0] + lv[:, 1] * lv[:, 1] + lv[:, 2] * lv[:, 2])
        t = self.t
        idle = np.isnan(self.hw_t0)
        self.hw_armed |= sel & (clear > 0.0) & idle
        prev_clear = self.hw_prev[:, 1]
        self.hw_closing = np.where(sel, self.hw_armed & self.hw_has_prev & (clear < prev_clear), self.hw_closing)
        hit = sel & self.hw_armed & self.hw_has_prev & (clear <= 0.0) & (0.0 < prev_clear)
        mission = self.task.reentry_phase
        for i in np.flatnonzero(hit):
            p0, p1, p2 = self.hw_prev[i].tolist()
            c, s, ti = float(clear[i]), float(cg_speed[i]), float(t[i])
            f = p1 / (p1 - c)
            te, vv = p0 + f * (ti - p0), p2 + f * (s - p2)
            self.hw_armed[i] = self.hw_closing[i] = False
            self.hw_t0[i] = te
            self.hw_speed0[i] = vv
            if mission:
                self.set_phase(int(i), te, "re-entry",
                               f"first contact with the water at {vv:.2f} m/s (hop {self.task.hops_done[i]})")
        self.hw_prev[sel, 0] = t[sel]
        self.hw_prev[sel, 1] = clear[sel]
        self.hw_prev[sel, 2] = cg_speed[sel]
        self.hw_has_prev |= sel
        over = sel & ~np.isnan(self.hw_t0)
        over &= ~(t < self.hw_t0 + ENTRY_WINDOW_S)
        for i in np.flatnonzero(over):
            slam, water, accel, t_slam, t_water, t_accel = self.peaks[i].tolist()
            ti, t0 = float(t[i]), float(self.hw_t0[i])
            self.event(int(i), ti, "entry_peak", f"entry peak since the contact at {t0:.3f} s: {slam:.1f} N entry "
                       f"force at {t_slam:.4f} s, {water:.1f} N water load at {t_water:.4f} s, "
                       f"{accel:.1f} m/s^2 ({accel / 9.81:.1f} g) at {t_accel:.4f} s")
            self.entry_peaks[i].append({"t_contact_s": t0, "speed_mps": float(self.hw_speed0[i]), "entry_force_n": slam,
                                        "water_load_n": water, "accel_mps2": accel})
            self.hw_t0[i] = np.nan
            self.peaks[i, :3] = 0.0  # (the next entry's watch starts from its tick before contact)

    def _sample(self, sel: np.ndarray) -> None:
        """Appends the current state of worlds sel to their sampled trajectories (one row each:
        t, CG, root quaternion, root velocity, alpha, wing angles, wet fraction; and the phase)."""
        ix = self.ix
        q0, d0 = ix.root_qpos, ix.root_dof
        w0, w1 = ix.wing_qpos
        ids = np.flatnonzero(sel)
        at = self._traj_n[ids]
        if at.max() >= self._traj.shape[1]:  # room for four times as many rows
            cap = 4 * self._traj.shape[1]
            grown = np.empty((self.n, cap, _TRAJ_COLS))
            grown[:, :self._traj.shape[1]] = self._traj
            phases = np.zeros((self.n, cap), np.int64)
            phases[:, :self._traj.shape[1]] = self._traj_phase
            self._traj, self._traj_phase = grown, phases
        rows = self._traj
        rows[ids, at, 0] = self.t[ids]
        rows[ids, at, 1:4] = self.com[ids]
        rows[ids, at, 4:8] = self.qpos[ids, q0 + 3:q0 + 7]
        rows[ids, at, 8:11] = self.qvel[ids, d0:d0 + 3]
        rows[ids, at, 11] = self.out[ids, L.O_ALPHA]
        rows[ids, at, 12] = self.qpos[ids, w0]
        rows[ids, at, 13] = self.qpos[ids, w1]
        rows[ids, at, 14] = self.out[ids, L.O_WET]
        self._traj_phase[ids, at] = self.phase[ids]
        self._traj_n[ids] = at + 1

    def trajectory(self, i: int) -> dict[str, np.ndarray]:
        """Returns world i's sampled trajectory as numpy arrays (t, pos, quat, vel, alpha, wing, wet, phase)."""
        phase_name = registry.phase_name
        a = self._traj[i, :self._traj_n[i]]
        return {"t": a[:, 0].copy(), "pos": a[:, 1:4].copy(), "quat": a[:, 4:8].copy(), "vel": a[:, 8:11].copy(),
                "alpha": a[:, 11].copy(), "wing": a[:, 12:14].copy(), "wet": a[:, 14].copy(),
                "phase": np.asarray([phase_name(c) for c in self._traj_phase[i, :self._traj_n[i]].tolist()])}

    # -- the end of a run ----------------------------------------------------------------------
    def finish(self, i: int) -> Result:
        """Returns world i's Result (metrics, events, trajectory) and tells its observers."""
        if self.finished[i]:
            return self.results[i]
        if math.isnan(self.t_stop[i]):
            self._sample(np.arange(self.n) == i)
        metrics = self.task.metrics(self, i)
        if self.task.entry_peak_metrics:  # the first entry's peaks (every one: its event)
            first = self.entry_peaks[i][0] if self.entry_peaks[i] else {}
            for key, name in ENTRY_PEAK_METRICS.items():
                metrics[key] = first.get(name)
        if not math.isnan(self.t_stop[i]):
            metrics = self.task.metrics_after_reset(self, i, metrics)
        res = Result("ok" if self.ok[i] else "diverged", metrics, list(self.events[i]), self.trajectory(i),
                     self.messages[i], time.perf_counter() - self.wall0[i], int(self.steps[i]),
                     int(self.water_steps[i]), int(self.entry_steps[i]))
        self.results[i] = res
        self.sync_run(i)
        self._observers[i].finish(self.runs[i], res)
        self.finished[i] = True
        self.active[i] = False
        return res

    def sync_run(self, i: int) -> Run:
        """Returns world i's Run with its time and tick count brought up to date (each tick does
        it only for the worlds observed)."""
        run = self.runs[i]
        if run is not None and math.isnan(self.t_stop[i]):
            run.t, run.step = float(self.data[i].time), int(self.ticks[i])
        return run

    def close_observers(self) -> None:
        """Lets every world's observers release their resources now (after an error)."""
        for obs in self._observers:
            obs.close()

    def time_of(self, i: int) -> float:
        """Returns world i's simulated time (s): for a run MuJoCo reset, when that happened."""
        return float(self.data[i].time) if math.isnan(self.t_stop[i]) else float(self.t_stop[i])


class WorldView:
    """One world of a batch as a run: its params, model, MjData, time, status, result (what the
    environments' `sim` and tests read)."""

    def __init__(self, worlds: Worlds, i: int):
        self.worlds, self.i = worlds, i

    @property
    def params(self) -> Params:
        return self.worlds.params[self.i]

    @property
    def model(self) -> mujoco.MjModel:
        return self.worlds.designs[self.i].model

    @property
    def spec(self) -> mujoco.MjSpec:
        return self.worlds.designs[self.i].spec

    @property
    def ix(self) -> Indices:
        return self.worlds.ix

    @property
    def data(self) -> mujoco.MjData:
        return self.worlds.data[self.i]

    @property
    def t(self) -> float:
        return self.worlds.time_of(self.i)

    @property
    def period(self) -> float:
        return float(self.worlds.period[self.i])

    @property
    def status(self) -> str:
        return "ok" if self.worlds.ok[self.i] else "diverged"

    @property
    def message(self) -> str:
        return self.worlds.messages[self.i]

    @property
    def done(self) -> bool:
        return bool(self.worlds.done[self.i])

    @property
    def result(self) -> Result | None:
        return self.worlds.results[self.i]

    @property
    def controller(self) -> WorldController:
        return self.worlds.views[self.i]

    @property
    def loads(self) -> np.ndarray:
        return self.data.userdata[L.U_O:L.U_O + L.N_OUT]

    @property
    def events(self) -> list[tuple[float, str, str]]:
        return list(self.worlds.events[self.i])


class _Loads:
    """What Run.callback offers observers: the run's constants C and the breakdown of a world's
    latest evaluation."""

    def __init__(self, data: mujoco.MjData, C):
        self.data = data
        self.C = C

    def loads(self, data: mujoco.MjData | None = None) -> np.ndarray:
        d = self.data if data is None else data
        return d.userdata[L.U_O:L.U_O + L.N_OUT]


# -------------------------------------------------------------------------------------------- runs
def run_to_end(w: Worlds, progress: Callable[[int], None] | None = None) -> list[Result]:
    """Runs every world of w from its start to its end (the task's own end, divergence or
    scenario.duration) and returns their Results; progress(k) is told of each finished world."""
    python = w.kernel == "python"
    cb = None
    if python:  # the reference kernel: this batch's design holds MuJoCo's one passive hook
        cb = FluidCallback(w.designs[0].model, w.data[0], w.C[0], kernel="python").__enter__()
    else:  # the compiled hook serves every world (refused while a Python-kernel run holds MuJoCo's hook)
        FluidCallback.hold_native()
    try:
        w.start()
        quiet = w.quiet_ready()
        observed = bool(w.has_observers.any())  # a world's observers: quiet ticks up to the next one they need
        while quiet:  # the quiet ticks compiled; this loop's Python only where a world needs it
            budget = None
            if observed:
                budget = w.q_budget
                budget[:] = quiet_share(w.n)
                for i in np.flatnonzero(w.has_observers & ~w.finished):
                    budget[i] = w._observers[i].ticks_to_next(int(w.ticks[i]), w.events[i])
            w.quiet(budget)
            why = w.q_why
            if observed:
                w._observe(why == 0)
            post = why == 2
            if post.any():
                w._post(post, w.q_nstep, w.q_refine, w.q_wet0.copy())
            pre = why == 1
            if pre.any():
                live = pre & w.active & (w.t < w.t_end) & w.ok
                ended = w.before(live)
                for i in np.flatnonzero(pre & (~live | ended)):
                    w.finish(int(i))
                    if progress is not None:
                        progress(int(i))
                w.q_stage[live & ~ended] = 1
            if w.finished[w.started].all():
                break
        while not quiet:
            live = w.active & (w.t < w.t_end)
            live &= w.ok
            ended = w.before(live)
            for i in np.flatnonzero((w.started & ~w.finished) & (~live | ended)):
                w.finish(int(i))
                if progress is not None:
                    progress(int(i))
            live &= ~ended
            if not live.any():
                break
            w.tick(live)
        return list(w.results)
    except BaseException:
        w.close_observers()
        raise
    finally:
        if cb is not None:
            cb.__exit__(None, None, None)
        else:
            FluidCallback.release_native()


def run_batch(params: Sequence[Params], observers: Sequence[tuple] | None = None, threads: int = 1,
              chunk: int | None = None, progress: Callable[[int, Result], None] | None = None) -> list[Result]:
    """Returns the Result of every run of `params` (in order), run to its end on the batch
    engine: grouped by task, in sub-batches of at most `chunk` worlds, `threads` threads each
    running whole sub-batches. progress(index, result) is called (under a lock) as each run ends."""
    n = len(params)
    if n == 0:
        return []
    resolved = [task_class(p.scenario.kind).resolve(p) for p in params]
    obs = list(observers) if observers is not None else [()] * n
    python = any(p.sim.kernel == "python" for p in resolved) or not native.available()
    if python:
        threads = 1
    groups: dict[tuple, list[int]] = {}
    for i, p in enumerate(resolved):
        key = (p.scenario.kind, p.sim.kernel, p.sim.integrator, design_key(p) if python else "")
        groups.setdefault(key, []).append(i)
    if chunk is None:
        chunk = max(1, min(64, math.ceil(n / max(1, threads))))
    work: list[list[int]] = []
    for ids in groups.values():
        for k in range(0, len(ids), chunk):
            work.append(ids[k:k + chunk])
    work.sort(key=len, reverse=True)
    results: list[Result | None] = [None] * n
    lock = threading.Lock()
    queue = list(work)
    errors: list[BaseException] = []

    def worker() -> None:
        while True:
            with lock:
                if not queue or errors:
                    return
                ids = queue.pop(0)
            try:
                w = Worlds([resolved[i] for i in ids], observers=[obs[i] for i in ids])

                def done(k: int, ids=ids, w=w) -> None:
                    results[ids[k]] = w.results[k]
                    if progress is not None:
                        with lock:
                            progress(ids[k], w.results[k])

                run_to_end(w, done)
            except BaseException as exc:  # noqa: BLE001 - re-raised in the caller
                with lock:
                    errors.append(exc)
                return

    if threads <= 1 or len(work) == 1:
        worker()
    else:
        ths = [threading.Thread(target=worker, daemon=True) for _ in range(min(threads, len(work)))]
        for th in ths:
            th.start()
        for th in ths:
            th.join()
    if errors:
        raise errors[0]
    return results
