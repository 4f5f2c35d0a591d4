"""glide: the paper's experiments (E1-E4) — the robot at the exit instant, then gliding.

Start: pitched at scenario.discharge_angle with its lowest point on the (local) surface
(docs/spec.md §5; in waves on the wave phase scenario.wave_phase), moving along its body axis
(alpha = 0) at scenario.speed, motor off, wings at scenario.wing_angle (the syringes at rest at
the volume that gives it). Schedule: fold the wings at the apex (scenario.fold_at_apex) or at
scenario.fold_time. It ends shortly after the robot is back on the water: ENTRY_WINDOW_S after
its first contact once the CG is back at its start height (the entry's peak loads are
reported), or at scenario.duration. Metrics: sim/tasks/flight.py.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ..engine import ENTRY_WINDOW_S
from ..model import lowest_point
from ..start import quat_pitch, set_wings, surface_at, wave_phase_point
from ...physics import layout as L
from . import ENTRY_PEAK_KEYS, METRIC_KEYS, Task, register
from .flight import FlightMetrics


def glide_start(model: mujoco.MjModel, data: mujoco.MjData, ix, C, angle_deg: float, speed: float, wing_deg: float,
                wave_phase: str) -> str:
    """Puts data at the paper-mode exit (see the module docstring; C: the run's constants, which
    hold the sea); returns where on the sea it starts ('' in still water). Does not run mj_forward."""
    mujoco.mj_resetData(model, data)
    q0, d0 = ix.root_qpos, ix.root_dof
    theta = math.radians(angle_deg)
    data.qpos[q0 + 3:q0 + 7] = quat_pitch(theta)
    set_wings(model, data, ix, math.radians(wing_deg))
    mujoco.mj_kinematics(model, data)
    where = ""
    if wave_phase != "none" and surface_at(C, 0.0, 0.0) is not None and C[L.C_WAVE_AMAX] > 0.0:
        x_exit, where = wave_phase_point(C, wave_phase)
        data.qpos[q0] += x_exit - lowest_point(model, data)[0]  # the exit point on that phase
        mujoco.mj_kinematics(model, data)
    # lowest point of the robot exactly at the (local) surface (docs/spec.md §5)
    x, y, z = lowest_point(model, data)
    data.qpos[q0 + 2] -= z - (surface_at(C, x, y) or 0.0)
    data.qvel[d0:d0 + 3] = (speed * math.cos(theta), 0.0, speed * math.sin(theta))
    return where


@register
class Glide(Task):
    """The paper-mode glide (module docstring)."""

    kind = "glide"
    summary = "the paper's glide: from the exit at the discharge angle and speed, wings open, to the re-entry"
    reads = ("discharge_angle", "speed", "wing_angle", "ground_effect", "fold_at_apex", "fold_time", "duration",
             "wave_phase")
    ignores_why = {k: "scenario.kind is 'glide': only the mission reads it"
                   for k in ("start_depth", "hops", "throttle", "exit_on_crest")}
    phases = ("glide", "descent", "folded", "landing", "re-entry", "under water", "apex", "glide_end", "fold", "exit")
    metric_keys = METRIC_KEYS + ENTRY_PEAK_KEYS
    entry_peak_metrics = True
    quiet = "glide"

    def __init__(self, w):
        super().__init__(w)
        self.met = FlightMetrics(w.n)
        self.end_after = np.full(w.n, np.nan)
        self.fold_at_apex = np.zeros(w.n, bool)
        self.fold_time = np.zeros(w.n)
        self.speed = np.zeros(w.n)

    def configure(self, w, i: int) -> None:
        sc = w.params[i].scenario
        self.fold_at_apex[i], self.fold_time[i], self.speed[i] = sc.fold_at_apex, sc.fold_time, sc.speed

    def initialize(self, w, i: int) -> None:
        sc = w.params[i].scenario
        model, data = w.designs[i].model, w.data[i]
        where = glide_start(model, data, w.ix, w.C[i], sc.discharge_angle, sc.speed, sc.wing_angle, sc.wave_phase)
        w.act.rest(i, sc.wing_angle)
        w.phase[i] = w.code_of("glide")
        w.event(i, 0.0, "exit", f"paper-mode exit at {sc.discharge_angle:g} deg, {sc.speed:g} m/s{where}")
        self.end_after[i] = np.nan
        mujoco.mj_forward(model, data)

    def started(self, w, sel: np.ndarray) -> None:
        self.met.reset(w, sel)
        self.met.exit_speed[sel] = self.speed[sel]

    def before_tick(self, w, sel: np.ndarray) -> None:
        t = w.t
        for i in np.flatnonzero(sel & w.apex_now & self.fold_at_apex):
            w.fold_wings(int(i), float(t[i]), "apex")
        for i in np.flatnonzero(sel & (self.fold_time >= 0.0) & (t >= self.fold_time)):
            w.fold_wings(int(i), float(t[i]), f"t = {self.fold_time[i]:g} s")
        met = self.met
        landed = sel & np.isnan(self.end_after) & ~np.isnan(met.glide_end_t) & ~np.isnan(met.touchdown_t)
        self.end_after[landed] = met.touchdown_t[landed] + ENTRY_WINDOW_S  # watch the re-entry for a moment

    def ends(self, w, sel: np.ndarray) -> np.ndarray:
        return sel & ~np.isnan(self.end_after) & (w.t >= self.end_after - 1e-9)

    def after_tick(self, w, sel: np.ndarray) -> None:
        self.met.update(w, sel, mission=False, reentry_event=True)

    def metrics(self, w, i: int) -> dict:
        return self.met.finish(i)
