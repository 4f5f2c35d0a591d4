"""A run you drive a control period at a time: `Simulation` (the control API).

    with Simulation(params) as sim:
        obs = sim.reset()
        while not sim.done:
            sim.command(wing_opening_deg=(90, 90), pelvic_deg=(2, 2))
            obs = sim.step()
        result = sim.finish()

A Simulation is one world of the batch engine (sim/engine.py) running its scenario's task
(sim/tasks) with the caller in command: each step is one control tick (sim.control_period) —
the actuators hold the commands (the soft actuators' syringes move at their bounded rate, the
servos and motor follow), MuJoCo steps with the fluid loads to the next tick (RK4 at
sim.air_timestep while no part of the robot can reach the water within the tick, at
sim.entry_timestep through a water entry (from the tick before first contact to ENTRY_REFINE_S
after it), at sim.timestep otherwise) and the state is brought in sync (mj_forward) for the metrics, the
divergence check, the observers and the next command. `simulate()` (simulate.py) runs the
scenario's own schedule on the same engine, and many runs at once in a batch.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from ..params import Params
from ..physics import breakdown as bd
from ..physics import soft_actuator as sa
from . import engine, native
from .callback import FluidCallback
from .engine import (ENTRY_PEAK_METRICS, ENTRY_REFINE_S, ENTRY_WINDOW_S, TRAJECTORY_PERIOD_S, Result,  # noqa: F401
                     Worlds, mj_state, prepare_spec, set_mj_state, steps_per_tick)
from .observation import port_depth
from .observers import Observer

DIVERGENCE_EVERY = engine.DIVERGENCE_EVERY

# commands: name -> (allowed range, unit)
COMMAND_LIMITS = {
    "wing_volume_ml": (0.0, None, "mL"),
    "wing_opening_deg": (0.0, 90.0, "deg"),
    "pelvic_deg": (-30.0, 30.0, "deg"),
    "throttle": (0.0, 1.0, "-"),
}


def resolve(params: Params) -> Params:
    """Returns params with the scenario's implied values filled in (the mission's ballast: its task's resolve)."""
    from . import tasks

    return tasks.get(params.scenario.kind).resolve(params)


def model_for(params: Params) -> tuple[mujoco.MjSpec, mujoco.MjModel]:
    """Returns the compiled (spec, model) of resolved params, from the per-process cache of designs."""
    d = engine.design(params)
    return d.spec, d.model


class Simulation:
    """One run of the robot, driven a control period at a time (see the module docstring).

    params: the run's parameters (scenario.kind's task sets the start state: the glide at the
    exit, the float at rest, the mission submerged, ...); observers see every tick (the MCAP
    logger, the video recorder).
    """

    def __init__(self, params: Params, observers: tuple[Observer, ...] = (), progress: Any = None,
                 _reuse_data: bool = False):
        self.params = resolve(params)
        self.n_water, self.n_air, self.n_entry = steps_per_tick(self.params)
        self.period = self.params.sim.control_period
        self._observers = tuple(observers)
        self._progress = progress
        self._w: Worlds | None = None
        self._build()
        self._cb: FluidCallback | None = None
        self._held = False
        self._open = False
        self._started = False
        self._finished = False
        self.result: Result | None = None

    def _build(self) -> None:
        self._w = Worlds([self.params], observers=[self._observers], autopilot=False)
        self._w.progress = self._progress
        d = self._w.designs[0]
        self.spec, self.model, self.ix = d.spec, d.model, d.ix

    # -- what the run is made of -------------------------------------------------------------
    @property
    def worlds(self) -> Worlds:
        """Returns the one-world batch the run is (sim/engine.py)."""
        return self._w

    @property
    def data(self) -> mujoco.MjData:
        """Returns the run's MjData (in sync at every tick)."""
        return self._w.data[0]

    @property
    def controller(self):
        """Returns the run's controller view (phase, events, throttle, syringe targets)."""
        return self._w.views[0]

    @property
    def task(self):
        """Returns the run's task (sim/tasks), whose arrays hold its metrics."""
        return self._w.task

    @property
    def callback(self):
        """Returns what the run's fluid loads are read through: .C (the run's constants block) and
        .loads(data) (the breakdown of data's latest evaluation)."""
        return engine._Loads(self.data, self._w.C[0])

    @property
    def metrics(self) -> "MetricsView":
        """Returns the run's metrics so far (glide_end_t, touchdown_t, apex_t, apex, exit_speed, ...:
        the task's FlightMetrics row of this world; None where not reached yet or not followed)."""
        return MetricsView(getattr(self._w.task, "met", None), 0)

    @property
    def loads(self) -> np.ndarray:
        """Returns the load breakdown (physics.breakdown) of the state at t (a view)."""
        return self.data.userdata[engine.L.U_O:engine.L.U_O + engine.L.N_OUT]

    @property
    def run(self):
        """Returns the Run observers see."""
        return self._w.sync_run(0)

    @property
    def state(self) -> dict[str, Any]:
        """Returns what the run follows each tick: apex_now (the tick the apex was passed), wet
        (hull wet fraction), wings_dry, speed (m/s), accel (forward, m/s^2)."""
        w = self._w
        return {"apex_now": bool(w.apex_now[0]), "wet": float(w.wet[0]), "wings_dry": bool(w.wings_dry[0]),
                "speed": float(w.speed[0]), "accel": float(w.accel[0])}

    @property
    def status(self) -> str:
        """Returns 'ok' or 'diverged'."""
        return "ok" if self._w.ok[0] else "diverged"

    @property
    def message(self) -> str:
        """Returns why the run diverged ('' if it did not)."""
        return self._w.messages[0]

    @property
    def steps(self) -> int:
        """Returns the physics steps taken so far."""
        return int(self._w.steps[0])

    @property
    def ticks(self) -> int:
        """Returns the control ticks so far."""
        return int(self._w.ticks[0])

    @property
    def t(self) -> float:
        """Returns the simulated time (s): for a run MuJoCo reset (a bad state), when that happened."""
        return self._w.time_of(0)

    @property
    def done(self) -> bool:
        """Returns True when the run has diverged or reached scenario.duration."""
        return bool(self._w.done[0])

    @property
    def events(self) -> list[tuple[float, str, str]]:
        """Returns the run's events so far: (time s, name, text)."""
        return list(self._w.events[0])

    # -- copying -----------------------------------------------------------------------------
    def __getstate__(self) -> dict[str, Any]:
        """Returns the run as plain Python and numpy state, for copy.deepcopy and pickle: the
        batch's arrays and the task's, MjData's whole integration state (mjSTATE_INTEGRATION:
        time, qpos, qvel, act, ctrl, warm start, userdata with the kernel's breakdown, mocap) and
        its warning counters; the copy rebuilds the model (from the cache, or compiled from params
        in another process), the MjData and the fluid callback. It continues exactly as the
        original would. Observers (files being written) and the progress callback are not
        copied: a run with observers refuses (TypeError)."""
        if self._observers:
            raise TypeError("a Simulation with observers cannot be copied or pickled: they write one run's files "
                            "(an MCAP, a video); copy it before adding observers, or run the copy without them")
        st = {k: v for k, v in self.__dict__.items() if k not in ("spec", "model", "ix", "_cb", "_progress", "_held")}
        st["_progress"] = None
        return st

    def __setstate__(self, st: dict[str, Any]) -> None:
        """Rebuilds a run from __getstate__'s state (see there)."""
        was_open = st.pop("_open")
        self.__dict__.update(st)
        d = self._w.designs[0]
        self.spec, self.model, self.ix = d.spec, d.model, d.ix
        self._cb = None
        self._held = False
        self._open = False
        if was_open:
            try:
                self._enter()
            except RuntimeError as exc:
                raise RuntimeError(f"cannot copy this run: {exc}") from None
            if self._cb is not None:
                self._w.resync()

    # -- life cycle --------------------------------------------------------------------------
    def __enter__(self) -> "Simulation":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            self._w.close_observers()
        self.close()

    def _enter(self) -> None:
        if self.params.sim.kernel == "native" and native.available():
            FluidCallback.hold_native()  # the compiled hook serves every world; counted live until close
            self._held = True
        else:  # the reference kernel holds MuJoCo's one hook for this run's model
            self._cb = FluidCallback(self.model, self.data, self._w.C[0], kernel="python").__enter__()
        self._open = True

    def close(self) -> None:
        """Takes the run's fluid callback off (the Python reference kernel's; the compiled hook
        stays installed); the run's state stays readable."""
        if self._cb is not None:
            self._cb.__exit__(None, None, None)
            self._cb = None
        if getattr(self, "_held", False):
            FluidCallback.release_native()
            self._held = False
        self._open = False

    def reset(self) -> dict[str, Any]:
        """Puts the robot in the scenario's start state; returns the observation."""
        if not self._open:
            self._enter()
        self._w.start([0])
        self._started, self._finished = True, False
        self.result = None
        return self.observation()

    # -- acting ------------------------------------------------------------------------------
    def command(self, *, wing_volume_ml=None, wing_opening_deg=None, pelvic_deg=None, throttle=None) -> None:
        """Sets the actuator commands the robot holds from the next tick on (left, right pairs or
        one value for both): the wing syringes' target volume (mL) or the wing opening it gives
        (deg, 0..90), the pelvic-fin deflections (deg, -30..30; + pitches the nose up) and the
        motor throttle (0..1). Raises ValueError naming what is allowed."""
        if not self._started:
            raise RuntimeError("call reset() before command()")
        if self._finished:
            raise RuntimeError("the run has finished: reset() starts a new one")
        if wing_volume_ml is not None and wing_opening_deg is not None:
            raise ValueError("give wing_volume_ml or wing_opening_deg, not both")
        act = self._w.act
        # every command checked before any is applied: a refused call changes nothing
        opening = _pair("wing_opening_deg", wing_opening_deg) if wing_opening_deg is not None else None
        volume = (_pair("wing_volume_ml", wing_volume_ml, hi=act.acts[0].full_volume_ml)
                  if wing_volume_ml is not None else None)
        pelvic = _pair("pelvic_deg", pelvic_deg) if pelvic_deg is not None else None
        thr = _pair("throttle", throttle, single=True)[0] if throttle is not None else None
        if opening is not None:
            lo, hi = opening
            act.target[0] = (sa.volume_for_angle(act.acts[0], lo), sa.volume_for_angle(act.acts[0], hi))
            act.folded[0] = max(lo, hi) <= 0.0
        if volume is not None:
            act.target[0] = volume
            act.folded[0] = max(volume) <= 0.0
        if pelvic is not None:
            lo, hi = pelvic
            pl = (math.radians(lo), math.radians(hi))
            act.pelvic_lr[0] = pl
            act.split[0] = True
            act.pelvic[0] = 0.5 * (pl[0] + pl[1])
        if thr is not None:
            act.throttle[0] = thr

    def step(self, ticks: int = 1, observe: bool = True) -> dict[str, Any] | None:
        """Advances `ticks` control periods; returns the observation (None if not observe).
        Raises RuntimeError once the run is done (a diverged run says so in status)."""
        if not self._started:
            raise RuntimeError("call reset() before step()")
        if self._finished:
            raise RuntimeError("the run has finished: reset() starts a new one")
        if not isinstance(ticks, int) or isinstance(ticks, bool) or ticks < 1:
            raise ValueError(f"ticks must be a positive integer, got {ticks!r}")
        w = self._w
        one = np.ones(1, bool)
        for _ in range(ticks):
            if self.done:
                raise RuntimeError(f"the run is done ({self.status}, t = {self.t:.3f} s): reset() starts a new one")
            w.tick(one)
        return self.observation() if observe else None

    # -- reading -----------------------------------------------------------------------------
    def observation(self, full: bool = True) -> dict[str, Any]:
        """Returns what the robot senses (IMU, depth and pressure at the port) and, full, its
        whole state (CG, velocity, attitude, wings, loads), as floats and numpy arrays (SI)."""
        data, ix, m = self.data, self.ix, self.model
        sd = data.sensordata
        loads = self.loads

        def sensor(name):
            s = m.sensor(name)
            return sd[s.adr[0]:s.adr[0] + s.dim[0]].copy()

        depth = port_depth(float(sensor("pressure_port")[2]))  # every key: sim/observation.py
        obs: dict[str, Any] = {
            "t": self.t,
            "accelerometer": sensor("imu_accel"),
            "gyro": sensor("imu_gyro"),
            "orientation": sensor("imu_quat"),
            "depth_m": depth,
            # hydrostatic below the local surface + the waves' dynamic pressure (the kernel's)
            "pressure_pa": 101325.0 + float(loads[bd.PORT_PRESSURE]),
            "wing_volume_ml": self._w.act.volume[0].copy(),
        }
        if full:
            b = ix.root_body
            obs.update({
                "cg": data.subtree_com[b].copy(),
                "velocity": data.qvel[ix.root_dof:ix.root_dof + 3].copy(),
                "angular_velocity": data.qvel[ix.root_dof + 3:ix.root_dof + 6].copy(),
                "quaternion": data.qpos[ix.root_qpos + 3:ix.root_qpos + 7].copy(),
                "wing_angle": np.array([data.qpos[ix.wing_qpos[0]], data.qpos[ix.wing_qpos[1]]]),
                "pelvic_angle": np.array([data.qpos[ix.pelvic_qpos[0]], data.qpos[ix.pelvic_qpos[1]]]),
                "alpha": float(loads[bd.ALPHA]),
                "airspeed": float(loads[bd.AIRSPEED]),
                "wet_fraction": float(loads[bd.WET_FRACTION]),
                "clearance": float(loads[bd.CLEARANCE]),
            })
        return obs

    def finish(self) -> Result:
        """Returns the run's Result (metrics, events, trajectory) and tells the observers."""
        if self._finished:
            return self.result
        self.result = self._w.finish(0)
        self._finished = True
        return self.result


class MetricsView:
    """One world's row of a task's flight metrics (sim/tasks/flight.FlightMetrics) as plain values:
    floats (None for NaN: not reached yet), bools, tuples for vectors. A task without flight
    metrics (the float) reads None everywhere."""

    def __init__(self, met, i: int):
        self._met, self._i = met, i

    def __getattr__(self, name: str):
        if name.startswith("_"):
            raise AttributeError(name)
        met = self._met
        if met is None:
            return None
        arr = getattr(met, name)
        v = arr[self._i]
        if isinstance(v, np.ndarray):
            return None if np.isnan(v).all() else tuple(float(x) for x in v)
        if isinstance(v, (bool, np.bool_)):
            return bool(v)
        v = float(v)
        return None if math.isnan(v) else v


def _pair(name: str, value, hi: float | None = None, single: bool = False) -> tuple[float, ...]:
    """Returns a validated (left, right) pair (or one value) of command `name`."""
    lo_lim, hi_lim, unit = COMMAND_LIMITS[name]
    hi_lim = hi if hi is not None else hi_lim
    what = ("one number" if single else "one number or a (left, right) pair") + (f" ({unit})" if unit != "-" else "")
    # real numbers only: not a bool, a string ('45'), a complex number or a nested list
    if isinstance(value, (bool, np.bool_, str, bytes)) or (
            isinstance(value, (list, tuple)) and any(isinstance(v, (bool, np.bool_, str, bytes)) for v in value)):
        raise ValueError(f"{name} must be {what}, got {value!r}")
    if isinstance(value, (int, float, np.integer, np.floating)):
        vals = (float(value),)
    else:
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError):
            arr = None
        if arr is None or arr.dtype.kind not in "fiu" or arr.ndim > 1:
            raise ValueError(f"{name} must be {what}, got {value!r}") from None
        vals = tuple(float(v) for v in arr.ravel())
        if len(vals) not in ((1,) if single else (1, 2)):
            raise ValueError(f"{name} must be {what}, got {len(vals)} values")
    if not single and len(vals) == 1:
        vals = (vals[0], vals[0])
    for v in vals:
        if not math.isfinite(v) or v < lo_lim or (hi_lim is not None and v > hi_lim):
            allowed = f"{lo_lim:g} ... {hi_lim:g}" if hi_lim is not None else f">= {lo_lim:g}"
            raise ValueError(f"{name} = {v} is not allowed: {allowed} {unit}")
    return vals

