"""mission: from submerged rest, swim, climb, exit, glide, fold, re-enter, dive — scenario.hops times.

Start: at rest, level, the CG at scenario.start_depth, the ballast filled for neutral buoyancy
(resolve), wings folded, the motor at scenario.throttle. Schedule (sim/controllers.py's design
values): accelerate holding depth until the forward acceleration settles (or 6 s), pitch up to
the discharge angle (the pelvic fins' speed-scheduled pitch PD; in waves with
scenario.exit_on_crest, first wait under water for the climb that breaks the surface on a
crest), open the wings as soon as they are out of the water and cut the motor when the hull is
clear, fold at the apex or at a time if asked, fold at re-entry and dive at -10 deg (the motor
back on after 0.4 s), climb again after 1.2 s; it ends a second into the last hop's dive, or at
scenario.duration. Metrics: the first hop's flight metrics from its exit (sim/tasks/flight.py),
the exit speed; the later hops report their apex and glide end as events.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ...physics import layout as L
from ...physics import waves as wv
from ..engine import libm
from ..controllers import PELVIC_LIMIT, PITCH_KD, PITCH_KP, PITCH_SCHEDULE_MAX, PITCH_V_REF, SETTLED_ACCEL, plan_exit
from ..start import neutral_ballast_ml
from . import ENTRY_PEAK_KEYS, METRIC_KEYS, Task, register
from .flight import FLIGHT_PHASES, FlightMetrics, LaterHops

AIR = FLIGHT_PHASES + ("re-entry", "under water")  # the phases of a hop, from the exit to the dive
DIVE_PITCH = math.radians(-10.0)


def _square(x: float) -> float:
    return x ** 2  # libm's pow(x, 2.0), as controllers.pitch_command


def pitch_commands(target: np.ndarray, theta: np.ndarray, nose_up: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """Returns the pelvic-fin deflections (rad, + pitches the nose up) of the scheduled pitch PD
    (controllers.pitch_command's floats, over arrays)."""
    q = PITCH_V_REF / np.maximum(speed, 1.0)
    sched = np.minimum(PITCH_SCHEDULE_MAX, libm(_square, q))  # (libm's pow, as x ** 2: engine.libm)
    u = sched * (PITCH_KP * (target - theta) - PITCH_KD * nose_up)
    return np.maximum(-PELVIC_LIMIT, np.minimum(PELVIC_LIMIT, u))


def mission_start(model: mujoco.MjModel, data: mujoco.MjData, ix, start_depth: float) -> None:
    """Puts data submerged at rest, level, its CG (ballast included) at start_depth (m). Does not
    run mj_forward."""
    mujoco.mj_resetData(model, data)
    q0 = ix.root_qpos
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    data.qpos[q0 + 2] = -start_depth - (float(data.subtree_com[ix.root_body][2]) - float(data.qpos[q0 + 2]))


@register
class Mission(Task):
    """The full mission (module docstring)."""

    kind = "mission"
    summary = "from submerged rest: swim, climb, exit, glide, fold, re-enter and dive, scenario.hops times"
    reads = ("discharge_angle", "wing_angle", "ground_effect", "fold_at_apex", "fold_time", "duration", "start_depth",
             "hops", "throttle", "exit_on_crest")
    ignores_why = {"speed": "scenario.kind is 'mission': its exit speed is what the motor reaches",
                   "wave_phase": "scenario.kind is 'mission': a wave phase places a glide's start"}
    phases = ("accelerate", "wait", "climb", "glide", "descent", "folded", "landing", "re-entry", "under water", "dive",
              "start", "exit", "apex", "glide_end", "fold", "wings_open")
    reentry_phase = True
    metric_keys = METRIC_KEYS + ENTRY_PEAK_KEYS
    entry_peak_metrics = True
    quiet = "mission"

    @classmethod
    def resolve(cls, params):
        if params.robot.ballast_volume == 0.0:
            # a robot that starts submerged at rest must be neutrally buoyant: fill the ballast
            ml = neutral_ballast_ml(params)
            params = params.replace(**{"robot.ballast_volume": round(min(ml, params.robot.ballast_capacity), 6)})
        return params

    def __init__(self, w):
        super().__init__(w)
        n = w.n
        self.met = FlightMetrics(n)
        self.later = LaterHops(n)
        self.hops = np.zeros(n, np.int64)
        self.hops_done = np.zeros(n, np.int64)
        self.depth, self.climb_target, self.throttle, self.fold_time = (np.zeros(n) for _ in range(4))
        self.fold_at_apex, self.crest = np.zeros(n, bool), np.zeros(n, bool)
        self.sea = [None] * n  # a world's constants C where its sea has waves (the crest timing reads them)
        self.climb_at = np.zeros(n)
        self.hold_z = np.zeros(n)
        codes = {p: w.code_of(p) for p in ("accelerate", "wait", "climb", "dive") + AIR}
        self.code = codes
        self.air_codes = np.array([codes[p] for p in AIR])
        # what the engine's compiled quiet ticks read of the schedule (sim/quiet.py's _mission_before)
        self.quiet_constants = np.array([PITCH_V_REF, PITCH_SCHEDULE_MAX, PITCH_KP, PITCH_KD, PELVIC_LIMIT, SETTLED_ACCEL,
                                         DIVE_PITCH])
        self.quiet_codes = np.array([codes[p] for p in ("accelerate", "wait", "climb", "dive") + AIR], np.int64)

    def configure(self, w, i: int) -> None:
        s = w.params[i].scenario
        self.hops[i], self.depth[i], self.climb_target[i] = s.hops, s.start_depth, math.radians(s.discharge_angle)
        self.throttle[i], self.fold_at_apex[i], self.fold_time[i], self.crest[i] = (s.throttle, s.fold_at_apex,
                                                                                    s.fold_time, s.exit_on_crest)

    def initialize(self, w, i: int) -> None:
        model, data, C, sc = w.designs[i].model, w.data[i], w.C[i], w.params[i].scenario
        mission_start(model, data, w.ix, sc.start_depth)
        w.act.rest(i, 0.0)
        w.phase[i] = w.code_of("accelerate")
        w.act.throttle[i] = sc.throttle
        w.event(i, 0.0, "start", f"submerged at {sc.start_depth:g} m, motor on")
        self.sea[i] = C if int(C[L.C_WAVE_N]) > 0 and C[L.C_WAVE_AMAX] > 0.0 else None
        self.hops_done[i] = 0
        self.climb_at[i] = self.hold_z[i] = 0.0
        self.later.z0[i], self.later.rising[i], self.later.n[i] = np.nan, False, 1
        mujoco.mj_forward(model, data)

    def started(self, w, sel: np.ndarray) -> None:
        self.met.reset(w, sel)

    # -- the schedule ------------------------------------------------------------------------
    def _wait_or_climb(self, w, i: int, t: float, text: str) -> None:
        """Enters the climb now, or (exit_on_crest in waves) the wait that times it to a crest."""
        if self.crest[i] and self.sea[i] is not None:
            x, y, z = (float(v) for v in w.xpos[i])
            tau, xe, eta = plan_exit(self.sea[i], w.params[i], t, x, y, z, float(w.speed[i]))
            self.climb_at[i], self.hold_z[i] = t + tau, max(z, -float(self.depth[i]))
            w.set_phase(i, t, "wait", f"timing the exit to a crest: climbing in {tau:.2f} s, exit predicted at "
                        f"x = {xe:.2f} m on a surface of {eta:+.3f} m")
            return
        w.set_phase(i, t, "climb", text)

    def before_tick(self, w, sel: np.ndarray) -> None:
        c = self.code
        ph = w.phase
        t = w.t
        theta = libm(math.asin, np.clip(w.xmat[:, 6], -1.0, 1.0), sel)  # nose-up pitch: body x's world z component
        nose_up = -w.qvel[:, w.ix.root_dof + 4]  # body y rate; nose-up rate is -wy
        z = w.xpos[:, 2]
        speed, wet = w.speed, w.wet
        dt_phase = t - w.phase_t0
        acc = sel & (ph == c["accelerate"])
        wait = sel & (ph == c["wait"])
        climb = sel & (ph == c["climb"])
        air = sel & np.isin(ph, self.air_codes)
        dive = sel & (ph == c["dive"])
        target = np.zeros(w.n)
        act = w.act
        sc = [p.scenario for p in w.params]
        if acc.any():
            # hold depth gently while accelerating: pitch toward the start depth
            target = np.where(acc, np.maximum(-0.2, np.minimum(0.2, 0.5 * (-self.depth - z))), target)
            go = acc & (dt_phase > 0.5) & ((w.accel < SETTLED_ACCEL) | (dt_phase > 6.0))
            for i in np.flatnonzero(go):
                self._wait_or_climb(w, int(i), float(t[i]),
                                    f"pitching up to {sc[i].discharge_angle:g} deg at {speed[i]:.2f} m/s")
        if wait.any():
            target = np.where(wait, np.maximum(-0.2, np.minimum(0.2, 0.5 * (self.hold_z - z))), target)
            for i in np.flatnonzero(wait & (t >= self.climb_at - 1e-9)):
                w.set_phase(int(i), float(t[i]), "climb",
                            f"pitching up to {sc[i].discharge_angle:g} deg at {speed[i]:.2f} m/s (timed)")
        if climb.any():
            target = np.where(climb, self.climb_target, target)
            for i in np.flatnonzero(climb & w.wings_dry & act.folded):
                # open as soon as the wings are out: membranes opened under water would be torn shut
                w.open_wings(int(i), float(t[i]), sc[i].wing_angle)
            for i in np.flatnonzero(climb & (wet <= 0.0)):
                i = int(i)
                ti = float(t[i])
                act.throttle[i] = 0.0  # the water propeller is out of the water
                self.hops_done[i] += 1
                where = ""
                C = self.sea[i]
                if C is not None:
                    x, y = (float(v) for v in w.xpos[i, :2])
                    where = f"; surface {wv.elevation(C, int(C[L.C_WAVE_OFF]), int(C[L.C_WAVE_N]), x, y, ti):+.3f} m"
                w.set_phase(i, ti, "glide", f"clear of the water at {speed[i]:.2f} m/s (hop {self.hops_done[i]}{where})",
                            event="exit")
                if act.folded[i]:
                    w.open_wings(i, ti, sc[i].wing_angle)
        if air.any():
            act.pelvic[air] = 0.0
            for i in np.flatnonzero(air & w.apex_now & self.fold_at_apex):
                w.fold_wings(int(i), float(t[i]), "apex")
            for i in np.flatnonzero(air & (self.fold_time >= 0.0) & (t >= self.fold_time)):
                w.fold_wings(int(i), float(t[i]), f"t = {self.fold_time[i]:g} s")
            for i in np.flatnonzero(air & (wet > 0.05)):
                w.fold_wings(int(i), float(t[i]), "re-entry")
                w.set_phase(int(i), float(t[i]), "dive", f"back in the water at {speed[i]:.2f} m/s, diving", event="dive")
        if dive.any():
            target = np.where(dive, DIVE_PITCH, target)
            on = dive & (dt_phase > 0.4)
            act.throttle[on] = self.throttle[on]
            for i in np.flatnonzero(dive & (dt_phase > 1.2) & (self.hops_done < self.hops)):
                self._wait_or_climb(w, int(i), float(t[i]),
                                    f"pitching up for hop {self.hops_done[i] + 1} at {speed[i]:.2f} m/s")
        pitch = sel & ~air
        if pitch.any():
            act.pelvic[pitch] = pitch_commands(target, theta, nose_up, speed)[pitch]

    def ends(self, w, sel: np.ndarray) -> np.ndarray:
        return sel & (self.hops_done >= self.hops) & (w.phase == self.code["dive"]) & (w.t - w.phase_t0 > 1.0)

    # -- what it follows ---------------------------------------------------------------------
    def after_tick(self, w, sel: np.ndarray) -> None:
        met = self.met
        before = sel & np.isnan(met.exit_speed)
        if before.any():
            for i, te, cg, v in met.exit_crossings(w, before):
                met.restart(i, te, cg, v)
        first = sel & ~np.isnan(met.exit_speed) & np.isnan(met.touchdown_t)  # the first hop, from its exit
        if first.any():
            met.update(w, first, mission=True, reentry_event=False)
        later = sel & ~first & ~np.isnan(met.touchdown_t)
        if later.any():
            self.later.tick(w, later, met.prev)
        rest = sel & ~first
        if rest.any():
            met.prev.keep(w, rest)

    def metrics(self, w, i: int) -> dict:
        return self.met.finish(i)
