"""The run's metrics (docs/spec.md §5), followed tick by tick on the synchronised state and
finished at the end.

Glide distance: horizontal distance of the CG (MuJoCo's subtree centre of mass) from the start
until it first comes back down to its start height. Apex height: the CG's highest rise above
its start height. Flight time: from the start (the exit, for a mission) to that glide end.
Touchdown distance: to the first contact of any part with the water after the robot has cleared
it. Post-apex distance: from the apex to the glide end. Max AoA: the largest angle of attack
while flying (airspeed > 0.5 m/s). Exit speed (mission): the CG's speed when the hull leaves the
water. A mission measures its first hop, from the exit on. Crossings between two ticks are
found by interpolation — the glide end on the cubic (Hermite) path through the ticks' CG
positions and velocities, touchdown and exit linearly in the robot's and the hull's clearance
above the water — and the apex from the tick's mean vertical deceleration, so no metric is
quantised to the control period. The float scenario reports its
hydrostatic equilibrium instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import mujoco
import numpy as np

from ..params import Params
from ..physics import breakdown as bd
from .controllers import Controller, pitch_of
from .model import lowest_point_z, robot_mass
from .tasks.flight import FLIGHT_PHASES  # (the flight phases and interpolation: one copy, the tasks')
from .tasks.flight import hermite as _hermite
from .tasks.flight import hermite_root as _hermite_root
from .tasks.flight import lerp as _lerp

METRIC_KEYS = (
    "glide_distance_m", "apex_height_m", "flight_time_s", "touchdown_distance_m",
    "post_apex_distance_m", "max_aoa_deg", "exit_speed_mps",
)


class Tick(NamedTuple):
    """What the metrics read of one synchronised state (Python floats)."""

    t: float
    cg: tuple[float, float, float]  # world, m
    vel: tuple[float, float, float]  # the CG's world velocity, m/s
    clearance: float  # m above the water of the robot's lowest point (< 0: touching)
    hull_clearance: float  # m, the hull's lowest point
    alpha: float  # rad
    airspeed: float  # m/s

    @property
    def speed(self) -> float:
        """Returns the CG's speed (m/s)."""
        v = self.vel
        return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


def read_tick(data: mujoco.MjData, model: mujoco.MjModel, root: int, loads, com=None, linvel=None) -> Tick:
    """Returns the Tick of a synchronised MjData (after mj_forward) and its breakdown; com and
    linvel, if given, are the views data.subtree_com[root] and data.subtree_linvel[root]."""
    mujoco.mj_subtreeVel(model, data)
    if com is None:
        com, linvel = data.subtree_com[root], data.subtree_linvel[root]
    return Tick(float(data.time), tuple(com.tolist()), tuple(linvel.tolist()),
                float(loads[bd.CLEARANCE]), float(loads[bd.HULL_CLEARANCE]), float(loads[bd.ALPHA]),
                float(loads[bd.AIRSPEED]))


def _apex_tau(prev: Tick, tick: Tick) -> float:
    """Returns when after prev (s) the climb rate falls through 0, at the tick's mean deceleration."""
    decel = (prev.vel[2] - tick.vel[2]) / (tick.t - prev.t)
    return prev.vel[2] / decel if decel > 0.0 else 0.0


def _hull_exit(prev: Tick | None, tick: Tick) -> float | None:
    """Returns the fraction of the tick after prev at which the hull's lowest point left the
    water, or None if it did not."""
    if prev is None or not (prev.hull_clearance <= 0.0 < tick.hull_clearance):
        return None
    return -prev.hull_clearance / (tick.hull_clearance - prev.hull_clearance)


def _lerp3(a, b, f):
    return (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2]))


@dataclass
class Metrics:
    """The glide metrics as the run goes (positions in m, times in s)."""

    start: np.ndarray  # CG at the start (the exit, for a mission), world
    z0: float
    exit_t: float = 0.0
    exit_speed: float | None = None
    apex: float = 0.0
    apex_xy: tuple[float, float] | None = None
    apex_t: float | None = None
    glide_end_t: float | None = None
    glide_xy: tuple[float, float] | None = None
    touchdown_xy: tuple[float, float] | None = None
    touchdown_t: float | None = None
    cleared: bool = False
    max_aoa: float = -math.inf
    rising: bool = True
    prev: Tick | None = field(default=None, repr=False)

    def update(self, kind: str, tick: Tick, ctl: Controller) -> bool:
        """Follows one tick of the glide (or the mission's first hop); reports apex, glide end and
        re-entry as phases and events of the controller; returns True at the tick the apex is
        passed."""
        prev, self.prev = self.prev, tick
        apex_now = False
        if tick.airspeed > 0.5 and self.glide_end_t is None:
            self.max_aoa = max(self.max_aoa, math.degrees(tick.alpha))
        if prev is None:
            self.cleared = tick.clearance > 0.0 and kind == "mission"
            return False
        dz = tick.cg[2] - self.z0
        if dz > self.apex:
            self.apex = dz
        if self.rising and tick.vel[2] < 0.0 <= prev.vel[2]:
            tau = _apex_tau(prev, tick)
            f = tau / (tick.t - prev.t)
            self.apex = max(self.apex, prev.cg[2] - self.z0 + 0.5 * prev.vel[2] * tau)
            self.rising = False
            self.apex_t = prev.t + tau
            self.apex_xy = (_lerp(prev.cg[0], tick.cg[0], f), _lerp(prev.cg[1], tick.cg[1], f))
            apex_now = True
            _flight_phase(ctl, self.apex_t, "descent", "apex", f"apex {self.apex:.3f} m above the start height")
        if self.glide_end_t is None and not self.rising and dz <= 0.0 < prev.cg[2] - self.z0:
            h = tick.t - prev.t
            f = _hermite_root(prev.cg[2], prev.vel[2], tick.cg[2], tick.vel[2], h, self.z0)
            self.glide_end_t = _lerp(prev.t, tick.t, f)
            self.glide_xy = tuple(_hermite(prev.cg[i], prev.vel[i], tick.cg[i], tick.vel[i], h, f) for i in (0, 1))
            _flight_phase(ctl, self.glide_end_t, "landing", "glide_end", "CG back at its start height")
        if not self.cleared and tick.clearance > 0.0:
            self.cleared = True
        if self.cleared and self.touchdown_xy is None and tick.clearance <= 0.0 < prev.clearance:
            f = prev.clearance / (prev.clearance - tick.clearance)
            self.touchdown_t = _lerp(prev.t, tick.t, f)
            self.touchdown_xy = (_lerp(prev.cg[0], tick.cg[0], f), _lerp(prev.cg[1], tick.cg[1], f))
            if kind == "glide":  # a mission reports every hop's re-entry itself (simulate.HopWatch)
                v = _lerp3(prev.vel, tick.vel, f)
                speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
                _flight_phase(ctl, self.touchdown_t, "re-entry", "re-entry", f"first contact with the water at {speed:.2f} m/s")
        return apex_now

    def exit_crossing(self, tick: Tick) -> tuple[float, np.ndarray, float] | None:
        """Returns (time s, CG m, speed m/s) where the hull left the water between the previous
        tick and this one, or None."""
        prev = self.prev
        f = _hull_exit(prev, tick)
        if f is None:
            return None
        v = _lerp3(prev.vel, tick.vel, f)
        return (_lerp(prev.t, tick.t, f), _lerp3(prev.cg, tick.cg, f), math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))

    def restart(self, t: float, cg, exit_speed: float) -> None:
        """Starts the glide metrics over at the mission's exit (time s, CG m, speed m/s)."""
        self.exit_speed = exit_speed
        self.start = np.asarray(cg, float).copy()
        self.z0 = float(cg[2])
        self.exit_t = t
        self.apex, self.rising, self.cleared, self.max_aoa = 0.0, True, True, -math.inf

    def finish(self, params: Params, model: mujoco.MjModel, data: mujoco.MjData, loads) -> dict[str, float | None]:
        """Returns the metrics of the finished run (METRIC_KEYS, and the float's equilibrium)."""
        sc = params.scenario
        m: dict[str, float | None] = {k: None for k in METRIC_KEYS}
        if sc.kind in ("glide", "mission"):
            m["apex_height_m"] = self.apex
            if self.glide_xy is not None:
                m["glide_distance_m"] = _horizontal(self.glide_xy, self.start)
                m["flight_time_s"] = self.glide_end_t - self.exit_t
                if self.apex_xy is not None:
                    m["post_apex_distance_m"] = math.hypot(
                        self.glide_xy[0] - self.apex_xy[0], self.glide_xy[1] - self.apex_xy[1]
                    )
            if self.touchdown_xy is not None:
                m["touchdown_distance_m"] = _horizontal(self.touchdown_xy, self.start)
            m["max_aoa_deg"] = self.max_aoa if math.isfinite(self.max_aoa) else None
            m["exit_speed_mps"] = self.exit_speed
        if sc.kind == "float":
            env = params.environment
            m["buoyancy_n"] = env.water_density * env.gravity * float(loads[bd.SUBMERGED_VOLUME])
            m["weight_n"] = robot_mass(model) * env.gravity
            m["draft_m"] = -lowest_point_z(model, data)
            m["pitch_deg"] = math.degrees(pitch_of(data.xmat[model.body("flyfish").id]))
        return m


def _horizontal(a: tuple[float, float], b: np.ndarray) -> float:
    return math.hypot(a[0] - float(b[0]), a[1] - float(b[1]))


class LaterHops:
    """The apex and glide end of the mission's hops after the first (the first hop's are the
    glide metrics'): phases and events only, found between ticks as Metrics finds them, from the
    exit (the hull's lowest point clearing the water) to the CG back at its exit height."""

    def __init__(self):
        self.z0: float | None = None  # the CG's height at this hop's exit, m
        self.rising = False
        self.n = 1

    def tick(self, prev: Tick | None, tick: Tick, ctl: Controller) -> bool:
        """Follows one tick; returns True at the tick the hop's apex is passed."""
        if prev is None:
            return False
        f = _hull_exit(prev, tick)
        if f is not None:  # the exit
            self.z0, self.rising = _lerp(prev.cg[2], tick.cg[2], f), True
            self.n += 1
            return False
        if self.z0 is None:
            return False
        if self.rising and tick.vel[2] < 0.0 <= prev.vel[2]:
            tau = _apex_tau(prev, tick)
            self.rising = False
            h = prev.cg[2] - self.z0 + 0.5 * prev.vel[2] * tau
            _flight_phase(ctl, prev.t + tau, "descent", "apex", f"apex {h:.3f} m above the exit height (hop {self.n})")
            return True
        if not self.rising and tick.cg[2] <= self.z0 < prev.cg[2]:
            f = _hermite_root(prev.cg[2], prev.vel[2], tick.cg[2], tick.vel[2], tick.t - prev.t, self.z0)
            self.z0 = None
            _flight_phase(ctl, _lerp(prev.t, tick.t, f), "landing", "glide_end", f"CG back at its exit height (hop {self.n})")
        return False


def _flight_phase(ctl: Controller, t: float, phase: str, event: str, text: str) -> None:
    """Records a flight event; enters its phase when the controller is in a flight phase."""
    if ctl.phase in FLIGHT_PHASES or ctl.phase == "folded":
        ctl.set_phase(t, phase, text, event=event)
    else:
        ctl.event(t, event, text)
