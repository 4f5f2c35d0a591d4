"""escape: from the apex of a glide, back to the water in the shortest horizontal distance (E3 as
a task: flyfish_mj/Escape-v0 runs it with a policy in command).

Start: the glide's paper-mode exit (sim/tasks/glide.py) at scenario.discharge_angle and speed,
wings held at scenario.wing_angle and the fins level up to the apex, where the CG stops rising:
the escape starts there. Schedule (the reference the environment's residual mode corrects): fold
the wings at the apex, fins level. It ends when the CG is back at its start height (the glide
end), or at scenario.duration. Metrics: the flight metrics (post_apex_distance_m is the escape's
distance) and ballistic_distance_m, the drag- and lift-free fall from the apex at its horizontal
speed, v sqrt(2 h / g), with v the CG's velocity at the tick after the apex.
"""

from __future__ import annotations

import math

import numpy as np

from . import METRIC_KEYS, register
from .glide import Glide


@register
class Escape(Glide):
    """The escape from the apex (module docstring)."""

    kind = "escape"
    summary = "from the apex of a glide (wings open up to it), back to the water in the shortest distance"
    reads = ("discharge_angle", "speed", "wing_angle", "ground_effect", "duration", "wave_phase")
    ignores_why = {**{k: "scenario.kind is 'escape': only the mission reads it"
                      for k in ("start_depth", "hops", "throttle", "exit_on_crest")},
                   **{k: "scenario.kind is 'escape': it folds at the apex by its own schedule (a policy in "
                         "flyfish_mj/Escape-v0)" for k in ("fold_at_apex", "fold_time")}}
    metric_keys = METRIC_KEYS + ("ballistic_distance_m",)
    entry_peak_metrics = False
    quiet = "escape"

    def __init__(self, w):
        super().__init__(w)
        self.at_apex = np.zeros(w.n, bool)  # the apex has been passed: the escape runs
        self.apex_v = np.zeros((w.n, 2))  # the CG's horizontal velocity at the tick after the apex, m/s
        self.apex_h = np.zeros(w.n)  # the apex's height above the start then, m
        self.g = np.zeros(w.n)

    def configure(self, w, i: int) -> None:
        super().configure(w, i)
        self.fold_at_apex[i], self.fold_time[i] = True, -1.0
        self.g[i] = w.params[i].environment.gravity

    def initialize(self, w, i: int) -> None:
        super().initialize(w, i)
        self.at_apex[i] = False

    def after_tick(self, w, sel: np.ndarray) -> None:
        super().after_tick(w, sel)
        now = sel & w.apex_now & ~self.at_apex
        self.at_apex |= now
        self.apex_v[now] = w.linvel[now, :2]
        self.apex_h[now] = self.met.apex[now]

    def ends(self, w, sel: np.ndarray) -> np.ndarray:
        return sel & ~np.isnan(self.met.glide_end_t)

    def ballistic(self, i: int) -> float:
        """Returns world i's ballistic bound (m): v sqrt(2 h / g) from its apex."""
        h = max(float(self.apex_h[i]), 0.0)
        vx, vy = (float(v) for v in self.apex_v[i])
        return float(math.hypot(vx, vy) * math.sqrt(2.0 * h / float(self.g[i])))

    def metrics(self, w, i: int) -> dict:
        m = super().metrics(w, i)
        m["ballistic_distance_m"] = self.ballistic(i) if self.at_apex[i] else None
        return m
