"""The scenarios' controllers: per-step actuation (wing syringes, pelvic fins, throttle) and the
schedules that drive it (the glide's fold, the mission's swim-climb-exit-glide-dive cycle).

A controller acts every sim.control_period (zero-order hold, independent of the physics time
step, so a run converges as the step shrinks) on the synchronised state; it sets the actuator
controls (wing soft-actuator rest angles via the syringe model, pelvic-fin servos, throttle) and
reports phase changes as events. Phases: "water", "accelerate", "climb", "glide", "descent",
"folded", "landing", "re-entry", "under water", "dive", "wait" (the mission holding depth to time its
exit to a wave crest) (codes: mcap/schemas.PHASE_CODES).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from ..params import Params
from ..physics import geometry as geo
from ..physics import layout as L
from ..physics import soft_actuator as sa
from ..physics import waves as wv
from .model import Indices


@dataclass
class Controller:
    """Per-step actuation: wing syringes, pelvic fins, throttle, with the scenario's schedule."""

    params: Params
    ix: Indices
    act: sa.SoftActuatorParams
    wings: list[sa.ActuatorState]
    target_ml: list[float]
    throttle: float = 0.0
    pelvic: float = 0.0
    pelvic_lr: tuple[float, float] | None = None  # rad: left and right apart (Simulation.command)
    phase: str = "water"
    events: list[tuple[float, str, str]] = field(default_factory=list)
    folded: bool = False
    hops_done: int = 0
    phase_t0: float = 0.0
    sea: list | None = None  # the run's constants C when the sea has waves (the crest timing reads them)
    climb_at: float = 0.0  # s: when the waiting mission climbs
    hold_z: float = 0.0  # m: the depth it holds while waiting

    def event(self, t: float, name: str, text: str) -> None:
        """Records an event (time s, name, message)."""
        self.events.append((t, name, text))

    def set_phase(self, t: float, phase: str, text: str, event: str | None = None) -> None:
        """Enters a phase at time t and records it as an event (named `event`, default the phase)."""
        self.phase, self.phase_t0 = phase, t
        self.event(t, event or phase, text)

    def open_wings(self, t: float, angle_deg: float) -> None:
        """Commands both syringes to the volume that gives angle_deg."""
        v = sa.volume_for_angle(self.act, angle_deg)
        self.target_ml = [v, v]
        self.folded = angle_deg <= 0.0
        self.event(t, "wings_open", f"wings commanded open to {angle_deg:.0f} deg ({v:.2f} mL)")

    def fold_wings(self, t: float, why: str) -> None:
        """Commands both syringes empty: the wings spring back folded."""
        if self.folded:
            return
        self.target_ml = [0.0, 0.0]
        self.folded = True
        if self.phase in ("glide", "descent"):
            self.set_phase(t, "folded", f"wings folding ({why})", event="fold")
        else:
            self.event(t, "fold", f"wings folding ({why})")

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData, dt: float) -> None:
        """Steps the syringes and writes every actuator control."""
        ctrl = data.ctrl
        pelvic = self.pelvic_lr if self.pelvic_lr is not None else (self.pelvic, self.pelvic)
        for i in (0, 1):
            st = self.wings[i]
            if st.volume_ml != self.target_ml[i] or st.moving:
                v0, f0 = st.volume_ml, st.friction_kpa
                sa.step_actuator(self.act, st, self.target_ml[i], dt)
                # at its target with the friction settled, the syringe holds: no need to step it again
                st.moving = st.volume_ml != v0 or st.friction_kpa != f0
                ctrl[self.ix.wing_act[i]] = sa.rest_angle_rad(self.act, st)
            ctrl[self.ix.pelvic_act[i]] = pelvic[i]
        ctrl[self.ix.propeller_act] = self.throttle


def make_controller(params: Params, ix: Indices, wing_deg: float) -> Controller:
    """Returns a controller whose syringes sit at rest at the volume for wing_deg."""
    act = sa.actuator_params(params)
    v = sa.volume_for_angle(act, wing_deg)
    wings = [sa.initial_state(act, v), sa.initial_state(act, v)]
    return Controller(params, ix, act, wings, [v, v], folded=wing_deg <= 0.0)


def pitch_of(xmat: np.ndarray) -> float:
    """Returns the nose-up pitch angle (rad) of a world_R_body (9 floats)."""
    return math.asin(max(-1.0, min(1.0, float(xmat[6]))))  # body x's world z component


def glide_step(ctl: Controller, t: float, apex_now: bool) -> None:
    """Runs the glide's wing schedule: fold at the apex (scenario.fold_at_apex) or at a time."""
    sc = ctl.params.scenario
    if apex_now and sc.fold_at_apex:
        ctl.fold_wings(t, "apex")
    if sc.fold_time >= 0.0 and t >= sc.fold_time:
        ctl.fold_wings(t, f"t = {sc.fold_time:g} s")


# Pelvic-fin pitch control of the swimming robot (mission). The folded robot is statically
# unstable in pitch under water: the Munk moment (M_A33 - M_A11) u w (about 25 N m/rad at 6 m/s)
# beats the pelvic fins' restoring moment (about 6 N m/rad); the fins' authority grows as u^2. A
# PD on pitch whose gains are scheduled by (V_REF / V)^2 keeps the loop's stiffness and damping
# the same at every speed. Controller design choices (not physics constants):
PITCH_KP = 1.5  # rad of fin per rad of pitch error at V_REF
PITCH_KD = 0.08  # rad of fin per rad/s of nose-up rate at V_REF
PITCH_V_REF = 5.0  # m/s
PITCH_SCHEDULE_MAX = 4.0  # gain schedule cap (slow swimming)
PELVIC_LIMIT = 0.5  # rad: the servos' command limit (hinge range +-30 deg)
SETTLED_ACCEL = 0.3  # m/s^2: forward acceleration below which the robot is at its top speed


def pitch_command(target: float, theta: float, nose_up_rate: float, speed: float) -> float:
    """Returns the pelvic-fin deflection (rad, + pitches the nose up) of the scheduled pitch PD."""
    sched = min(PITCH_SCHEDULE_MAX, (PITCH_V_REF / max(speed, 1.0)) ** 2)
    u = sched * (PITCH_KP * (target - theta) - PITCH_KD * nose_up_rate)
    return max(-PELVIC_LIMIT, min(PELVIC_LIMIT, u))


# Exit timing in waves (scenario.exit_on_crest): the controller predicts where and when a climb
# started after a delay tau would break the surface, by straight-line kinematics at the present
# speed, and picks the tau within EXIT_WAIT_PERIODS peak periods whose predicted exit point has the
# highest surface. Controller design choices (not physics constants): the pitch-up takes about
# CLIMB_PITCH_TIME (0.1-0.15 s in the still-water mission: climb event to a steady climb angle), and
# the hull leaves the water when the CG is half a hull length x sin(angle) above the surface.
CLIMB_PITCH_TIME = 0.12  # s
EXIT_WAIT_PERIODS = 1.25  # the longest wait, in the sea's (peak) periods
EXIT_SEARCH_STEP = 0.01  # s


def plan_exit(C, params, t: float, x: float, y: float, z: float, speed: float) -> tuple[float, float, float]:
    """Returns (delay s, predicted exit x m, predicted surface there m): the climb start after which
    the exit is predicted on the highest surface ahead (the incident wave field C of the run's
    params; the per-run controller and the mission task both call it)."""
    sc = params.scenario
    off, n = int(C[L.C_WAVE_OFF]), int(C[L.C_WAVE_N])
    th = math.radians(max(sc.discharge_angle, 5.0))
    v = max(speed, 1.0)
    rise = max(0.0, -z + 0.5 * geo.HULL_LENGTH * math.sin(th))
    t_rise = CLIMB_PITCH_TIME + rise / (v * math.sin(th))
    dx = v * CLIMB_PITCH_TIME + v * math.cos(th) * (t_rise - CLIMB_PITCH_TIME)
    best = (-math.inf, 0.0, 0.0)
    steps = int(EXIT_WAIT_PERIODS * params.waves.period / EXIT_SEARCH_STEP)
    for i in range(steps + 1):
        tau = i * EXIT_SEARCH_STEP
        xe = x + v * tau + dx
        eta = wv.elevation(C, off, n, xe, y, t + tau + t_rise)
        if eta > best[0]:
            best = (eta, tau, xe)
    return best[1], best[2], best[0]


def _wait_or_climb(ctl: Controller, t: float, data: mujoco.MjData, speed: float, text: str) -> None:
    """Enters the climb now, or (exit_on_crest in waves) the wait that times it to a crest."""
    ix = ctl.ix
    if ctl.params.scenario.exit_on_crest and ctl.sea is not None:
        x, y, z = (float(v) for v in data.xpos[ix.root_body])
        tau, xe, eta = plan_exit(ctl.sea, ctl.params, t, x, y, z, speed)
        ctl.climb_at, ctl.hold_z = t + tau, max(z, -ctl.params.scenario.start_depth)
        ctl.set_phase(t, "wait", f"timing the exit to a crest: climbing in {tau:.2f} s, exit predicted at "
                      f"x = {xe:.2f} m on a surface of {eta:+.3f} m")
        return
    ctl.set_phase(t, "climb", text)


def mission_step(ctl: Controller, t: float, data: mujoco.MjData, state: dict) -> None:
    """Runs the mission schedule on the synchronised state: accelerate, climb, exit, glide, fold,
    re-enter, dive, repeat. state: wet (hull wet fraction), wings_dry, speed (m/s), accel (the
    forward acceleration MuJoCo computed, m/s^2), apex_now, exit_speed."""
    sc = ctl.params.scenario
    ix = ctl.ix
    xmat = data.xmat[ix.root_body]
    theta = pitch_of(xmat)
    nose_up = -float(data.qvel[ix.root_dof + 4])  # body y rate; nose-up rate is -wy
    z = float(data.xpos[ix.root_body][2])
    wet = state["wet"]
    speed = state["speed"]
    ph = ctl.phase
    target = 0.0
    if ph == "accelerate":
        # hold depth gently while accelerating: pitch toward the start depth
        target = max(-0.2, min(0.2, 0.5 * (-sc.start_depth - z)))
        if t - ctl.phase_t0 > 0.5 and (state["accel"] < SETTLED_ACCEL or t - ctl.phase_t0 > 6.0):
            _wait_or_climb(ctl, t, data, speed, f"pitching up to {sc.discharge_angle:g} deg at {speed:.2f} m/s")
    elif ph == "wait":
        target = max(-0.2, min(0.2, 0.5 * (ctl.hold_z - z)))
        if t >= ctl.climb_at - 1e-9:
            ctl.set_phase(t, "climb", f"pitching up to {sc.discharge_angle:g} deg at {speed:.2f} m/s (timed)")
    elif ph == "climb":
        target = math.radians(sc.discharge_angle)
        if state["wings_dry"] and ctl.folded:
            # open as soon as the wings are out: membranes opened under water would be torn shut
            ctl.open_wings(t, sc.wing_angle)
        if wet <= 0.0:
            ctl.throttle = 0.0  # the water propeller is out of the water
            state["exit_speed"] = state["exit_speed"] if state["exit_speed"] is not None else speed
            ctl.hops_done += 1
            where = ""
            if ctl.sea is not None:
                C = ctl.sea
                x, y = (float(v) for v in data.xpos[ix.root_body][:2])
                where = f"; surface {wv.elevation(C, int(C[L.C_WAVE_OFF]), int(C[L.C_WAVE_N]), x, y, t):+.3f} m"
            ctl.set_phase(t, "glide", f"clear of the water at {speed:.2f} m/s (hop {ctl.hops_done}{where})",
                          event="exit")
            if ctl.folded:
                ctl.open_wings(t, sc.wing_angle)
    elif ph in ("glide", "descent", "folded", "landing", "re-entry", "under water"):
        ctl.pelvic = 0.0
        if state["apex_now"] and sc.fold_at_apex:
            ctl.fold_wings(t, "apex")
        if sc.fold_time >= 0.0 and t >= sc.fold_time:
            ctl.fold_wings(t, f"t = {sc.fold_time:g} s")
        if wet > 0.05:
            ctl.fold_wings(t, "re-entry")
            ctl.set_phase(t, "dive", f"back in the water at {speed:.2f} m/s, diving", event="dive")
        return
    elif ph == "dive":
        target = math.radians(-10.0)
        if t - ctl.phase_t0 > 0.4:
            ctl.throttle = sc.throttle
        if t - ctl.phase_t0 > 1.2 and ctl.hops_done < sc.hops:
            _wait_or_climb(ctl, t, data, speed, f"pitching up for hop {ctl.hops_done + 1} at {speed:.2f} m/s")
    ctl.pelvic = pitch_command(target, theta, nose_up, speed)
