"""A scenario added as one module (what tests/scenario/test_engine.py checks): the robot released
at rest, level, wings folded, its lowest point DROP_HEIGHT_M above still water; it ends at its
first contact with the water. Metrics: the fall time (s), found between ticks as the flight metrics
find theirs (linearly in the clearance), and the CG's speed at the contact (m/s), carried on from the
last two ticks in the air (the tick after the contact already has the water's loads in it)."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from flyfish_mj.physics import layout as L
from flyfish_mj.sim.model import lowest_point
from flyfish_mj.sim.tasks import Task, register

DROP_HEIGHT_M = 1.0


@register
class Drop(Task):
    """The robot dropped onto the water (module docstring)."""

    kind = "drop"
    summary = "released at rest 1 m above still water, wings folded; ends at the first contact"
    reads = ("ground_effect", "duration")
    phases = ("falling",)
    metric_keys = ("fall_time_s", "impact_speed_mps")

    def __init__(self, w):
        super().__init__(w)
        self.prev = np.full((w.n, 3), np.nan)  # the previous tick's (t, clearance, speed)
        self.before = np.full((w.n, 2), np.nan)  # the tick before that: (t, speed)
        self.fall_t = np.full(w.n, np.nan)
        self.impact_v = np.full(w.n, np.nan)

    def initialize(self, w, i):
        model, data = w.designs[i].model, w.data[i]
        mujoco.mj_resetData(model, data)
        mujoco.mj_kinematics(model, data)
        data.qpos[w.ix.root_qpos + 2] += DROP_HEIGHT_M - lowest_point(model, data)[2]
        w.act.rest(i, 0.0)
        w.phase[i] = w.code_of("falling")
        self.prev[i] = np.nan
        self.before[i] = np.nan
        self.fall_t[i] = self.impact_v[i] = np.nan
        mujoco.mj_forward(model, data)

    def after_tick(self, w, sel):
        clear = w.out[:, L.O_CLEAR]
        speed = np.linalg.norm(w.linvel, axis=1)
        hit = sel & np.isnan(self.fall_t) & (clear <= 0.0) & (self.prev[:, 1] > 0.0)
        for i in np.flatnonzero(hit):
            t0, c0, v0 = self.prev[i]
            f = c0 / (c0 - clear[i])
            self.fall_t[i] = t0 + f * (w.t[i] - t0)
            tb, vb = self.before[i]
            self.impact_v[i] = v0 + (self.fall_t[i] - t0) * (v0 - vb) / (t0 - tb)
            w.event(int(i), float(self.fall_t[i]), "contact", f"first contact at {self.impact_v[i]:.3f} m/s")
        self.before[sel] = self.prev[sel][:, [0, 2]]
        self.prev[sel, 0], self.prev[sel, 1], self.prev[sel, 2] = w.t[sel], clear[sel], speed[sel]

    def ends(self, w, sel):
        return sel & ~np.isnan(self.fall_t)

    def metrics(self, w, i):
        t, v = float(self.fall_t[i]), float(self.impact_v[i])
        return {"fall_time_s": None if math.isnan(t) else t, "impact_speed_mps": None if math.isnan(v) else v}
