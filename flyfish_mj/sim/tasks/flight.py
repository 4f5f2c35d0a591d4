"""The flight metrics (docs/spec.md §5) over a batch of worlds, followed tick by tick.

Glide distance: horizontal distance of the CG (MuJoCo's subtree centre of mass) from the start
until it first comes back down to its start height. Apex height: the CG's highest rise above
its start height. Flight time: from the start (the exit, for a mission) to that glide end.
Touchdown distance: to the first contact of any part with the water after the robot has cleared
it. Post-apex distance: from the apex to the glide end. Max AoA: the largest angle of attack
while flying (airspeed > 0.5 m/s). Exit speed (mission): the CG's speed when the hull leaves the
water. Crossings between two ticks are found by interpolation — the glide end on the cubic
(Hermite) path through the ticks' CG positions and velocities, touchdown and exit linearly in
the robot's and the hull's clearance above the water — and the apex from the tick's mean
vertical deceleration, so no metric is quantised to the control period.

Every world's metrics are rows of arrays; the comparisons run over all worlds at once and the
crossings (a few per run) are interpolated world by world, with the scalar formulas below.
"""

from __future__ import annotations

import math

import numpy as np

from ...physics import layout as L

FLIGHT_PHASES = ("glide", "descent", "folded", "landing")


def lerp(a, b, f):
    return a + f * (b - a)


def hermite(p0, v0, p1, v1, h, f):
    """Returns the cubic Hermite value at fraction f of an interval of length h between positions
    p0, p1 with rates v0, v1 (exact for motion at constant acceleration)."""
    f2, f3 = f * f, f * f * f
    return ((2 * f3 - 3 * f2 + 1) * p0 + (f3 - 2 * f2 + f) * h * v0 + (-2 * f3 + 3 * f2) * p1
            + (f3 - f2) * h * v1)


def hermite_root(p0, v0, p1, v1, h, level):
    """Returns the fraction f in [0, 1] where the Hermite cubic crosses level (from a linear start,
    three Newton steps: the crossing is simple and the cubic nearly linear over one tick)."""
    f = (p0 - level) / (p0 - p1)
    for _ in range(3):
        f2 = f * f
        val = hermite(p0, v0, p1, v1, h, f) - level
        der = (6 * f2 - 6 * f) * p0 + (3 * f2 - 4 * f + 1) * h * v0 + (-6 * f2 + 6 * f) * p1 + (3 * f2 - 2 * f) * h * v1
        if der == 0.0:
            break
        f = min(1.0, max(0.0, f - val / der))
    return f


def apex_tau(prev_t: float, prev_vz: float, t: float, vz: float) -> float:
    """Returns when after the previous tick (s) the climb rate falls through 0, at the tick's mean deceleration."""
    decel = (prev_vz - vz) / (t - prev_t)
    return prev_vz / decel if decel > 0.0 else 0.0


def flight_phase(w, i: int, t: float, phase: str, event: str, text: str) -> None:
    """Records a flight event of world i; enters its phase when the world is in a flight phase."""
    if w.phase_name(i) in FLIGHT_PHASES:
        w.set_phase(i, t, phase, text, event=event)
    else:
        w.event(i, t, event, text)


class Ticks:
    """The previous tick of every world, as the metrics read it: time, CG, CG velocity, clearances."""

    def __init__(self, n: int):
        self.has = np.zeros(n, bool)
        self.t = np.zeros(n)
        self.cg = np.zeros((n, 3))
        self.vel = np.zeros((n, 3))
        self.clear = np.zeros(n)
        self.hull = np.zeros(n)

    def keep(self, w, sel: np.ndarray) -> None:
        """Makes the current tick of worlds sel their previous one."""
        self.has |= sel
        self.t[sel] = w.t[sel]
        self.cg[sel] = w.com[sel]
        self.vel[sel] = w.linvel[sel]
        self.clear[sel] = w.out[sel, L.O_CLEAR]
        self.hull[sel] = w.out[sel, L.O_CLEAR_HULL]


class FlightMetrics:
    """The glide metrics of every world as the runs go (positions in m, times in s; NaN: not yet)."""

    def __init__(self, n: int):
        self.prev = Ticks(n)
        self.start = np.zeros((n, 3))
        self.z0 = np.zeros(n)
        self.exit_t = np.zeros(n)
        self.exit_speed = np.full(n, np.nan)
        self.apex = np.zeros(n)
        self.apex_xy = np.full((n, 2), np.nan)
        self.apex_t = np.full(n, np.nan)
        self.glide_end_t = np.full(n, np.nan)
        self.glide_xy = np.full((n, 2), np.nan)
        self.touchdown_xy = np.full((n, 2), np.nan)
        self.touchdown_t = np.full(n, np.nan)
        self.cleared = np.zeros(n, bool)
        self.max_aoa = np.full(n, -np.inf)  # deg
        self.rising = np.ones(n, bool)

    def reset(self, w, sel: np.ndarray) -> None:
        """Starts the metrics of worlds sel at their current (start) state."""
        for name in ("apex_xy", "glide_xy", "touchdown_xy"):
            getattr(self, name)[sel] = np.nan
        for name in ("apex_t", "glide_end_t", "touchdown_t", "exit_speed"):
            getattr(self, name)[sel] = np.nan
        self.prev.has[sel] = False
        self.start[sel] = w.com[sel]
        self.z0[sel] = w.com[sel, 2]
        self.exit_t[sel] = 0.0
        self.apex[sel] = 0.0
        self.cleared[sel] = False
        self.max_aoa[sel] = -np.inf
        self.rising[sel] = True

    def update(self, w, sel: np.ndarray, mission: bool, reentry_event: bool) -> None:
        """Follows one tick of worlds sel (a glide, or a mission's first hop); reports apex, glide
        end and re-entry (reentry_event: the glide's own; a mission's entries report every hop)
        as phases and events, and sets w.apex_now where the apex was passed."""
        t, cg, vel = w.t, w.com, w.linvel
        clear, alpha, air = w.out[:, L.O_CLEAR], w.out[:, L.O_ALPHA], w.out[:, L.O_AIRSPEED]
        prev = self.prev
        aoa = sel & (air > 0.5) & np.isnan(self.glide_end_t)
        if aoa.any():
            deg = np.degrees(alpha)
            self.max_aoa = np.where(aoa & (deg > self.max_aoa), deg, self.max_aoa)
        first = sel & ~prev.has
        if first.any():
            self.cleared[first] = (clear[first] > 0.0) & mission
        go = sel & prev.has
        if go.any():
            z0 = self.z0
            dz = cg[:, 2] - z0
            self.apex = np.where(go & (dz > self.apex), dz, self.apex)
            for i in np.flatnonzero(go & self.rising & (vel[:, 2] < 0.0) & (0.0 <= prev.vel[:, 2])):
                pt, pz, pvz = float(prev.t[i]), float(prev.cg[i, 2]), float(prev.vel[i, 2])
                ti = float(t[i])
                tau = apex_tau(pt, pvz, ti, float(vel[i, 2]))
                f = tau / (ti - pt)
                self.apex[i] = max(float(self.apex[i]), pz - float(z0[i]) + 0.5 * pvz * tau)
                self.rising[i] = False
                self.apex_t[i] = pt + tau
                self.apex_xy[i] = (lerp(float(prev.cg[i, 0]), float(cg[i, 0]), f),
                                   lerp(float(prev.cg[i, 1]), float(cg[i, 1]), f))
                w.apex_now[i] = True
                flight_phase(w, int(i), pt + tau, "descent", "apex", f"apex {self.apex[i]:.3f} m above the start height")
            end = go & np.isnan(self.glide_end_t) & ~self.rising & (dz <= 0.0) & (0.0 < prev.cg[:, 2] - z0)
            for i in np.flatnonzero(end):
                pt, ti = float(prev.t[i]), float(t[i])
                h = ti - pt
                f = hermite_root(float(prev.cg[i, 2]), float(prev.vel[i, 2]), float(cg[i, 2]), float(vel[i, 2]), h,
                                 float(z0[i]))
                self.glide_end_t[i] = lerp(pt, ti, f)
                self.glide_xy[i] = tuple(hermite(float(prev.cg[i, k]), float(prev.vel[i, k]), float(cg[i, k]),
                                                 float(vel[i, k]), h, f) for k in (0, 1))
                flight_phase(w, int(i), float(self.glide_end_t[i]), "landing", "glide_end", "CG back at its start height")
            self.cleared |= go & (clear > 0.0)
            td = go & self.cleared & np.isnan(self.touchdown_t) & (clear <= 0.0) & (0.0 < prev.clear)
            for i in np.flatnonzero(td):
                pc, c = float(prev.clear[i]), float(clear[i])
                pt, ti = float(prev.t[i]), float(t[i])
                f = pc / (pc - c)
                self.touchdown_t[i] = lerp(pt, ti, f)
                self.touchdown_xy[i] = (lerp(float(prev.cg[i, 0]), float(cg[i, 0]), f),
                                        lerp(float(prev.cg[i, 1]), float(cg[i, 1]), f))
                if reentry_event:
                    v = [lerp(float(prev.vel[i, k]), float(vel[i, k]), f) for k in range(3)]
                    speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
                    flight_phase(w, int(i), float(self.touchdown_t[i]), "re-entry", "re-entry",
                                 f"first contact with the water at {speed:.2f} m/s")
        prev.keep(w, sel)

    def exit_crossings(self, w, sel: np.ndarray) -> list[tuple[int, float, tuple, float]]:
        """Returns (world, time s, CG m, speed m/s) where the hull left the water between the
        previous tick and this one, for the worlds of sel where it did."""
        prev = self.prev
        hull = w.out[:, L.O_CLEAR_HULL]
        hit = sel & prev.has & (prev.hull <= 0.0) & (0.0 < hull)
        out = []
        for i in np.flatnonzero(hit):
            ph, h = float(prev.hull[i]), float(hull[i])
            f = -ph / (h - ph)
            v = [lerp(float(prev.vel[i, k]), float(w.linvel[i, k]), f) for k in range(3)]
            cg = tuple(lerp(float(prev.cg[i, k]), float(w.com[i, k]), f) for k in range(3))
            out.append((int(i), lerp(float(prev.t[i]), float(w.t[i]), f), cg,
                        math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])))
        return out

    def restart(self, i: int, t: float, cg, exit_speed: float) -> None:
        """Starts world i's glide metrics over at the mission's exit (time s, CG m, speed m/s)."""
        self.exit_speed[i] = exit_speed
        self.start[i] = cg
        self.z0[i] = float(cg[2])
        self.exit_t[i] = t
        self.apex[i], self.rising[i], self.cleared[i], self.max_aoa[i] = 0.0, True, True, -np.inf

    def finish(self, i: int) -> dict[str, float | None]:
        """Returns world i's flight metrics (METRIC_KEYS)."""
        from . import METRIC_KEYS

        m: dict[str, float | None] = {k: None for k in METRIC_KEYS}
        start = self.start[i]
        m["apex_height_m"] = float(self.apex[i])
        if not math.isnan(self.glide_end_t[i]):
            gx, gy = (float(v) for v in self.glide_xy[i])
            m["glide_distance_m"] = math.hypot(gx - float(start[0]), gy - float(start[1]))
            m["flight_time_s"] = float(self.glide_end_t[i]) - float(self.exit_t[i])
            if not math.isnan(self.apex_t[i]):
                ax, ay = (float(v) for v in self.apex_xy[i])
                m["post_apex_distance_m"] = math.hypot(gx - ax, gy - ay)
        if not math.isnan(self.touchdown_t[i]):
            tx, ty = (float(v) for v in self.touchdown_xy[i])
            m["touchdown_distance_m"] = math.hypot(tx - float(start[0]), ty - float(start[1]))
        a = float(self.max_aoa[i])
        m["max_aoa_deg"] = a if math.isfinite(a) else None
        e = float(self.exit_speed[i])
        m["exit_speed_mps"] = None if math.isnan(e) else e
        return m


class LaterHops:
    """The apex and glide end of a mission's hops after the first (the first hop's are the glide
    metrics'): phases and events only, found between ticks as FlightMetrics finds them, from the
    exit (the hull's lowest point clearing the water) to the CG back at its exit height."""

    def __init__(self, n: int):
        self.z0 = np.full(n, np.nan)  # the CG's height at this hop's exit, m (NaN: none)
        self.rising = np.zeros(n, bool)
        self.n = np.ones(n, np.int64)

    def tick(self, w, sel: np.ndarray, prev: Ticks) -> None:
        """Follows one tick of worlds sel (prev: their previous tick); sets w.apex_now at each apex."""
        go = sel & prev.has
        if not go.any():
            return
        hull, cg, vel, t = w.out[:, L.O_CLEAR_HULL], w.com, w.linvel, w.t
        exits = go & (prev.hull <= 0.0) & (0.0 < hull)
        for i in np.flatnonzero(exits):
            ph, h = float(prev.hull[i]), float(hull[i])
            f = -ph / (h - ph)
            self.z0[i] = lerp(float(prev.cg[i, 2]), float(cg[i, 2]), f)
            self.rising[i] = True
            self.n[i] += 1
        go &= ~exits & ~np.isnan(self.z0)
        apex = go & self.rising & (vel[:, 2] < 0.0) & (0.0 <= prev.vel[:, 2])
        for i in np.flatnonzero(apex):
            pt, pvz = float(prev.t[i]), float(prev.vel[i, 2])
            tau = apex_tau(pt, pvz, float(t[i]), float(vel[i, 2]))
            self.rising[i] = False
            h = float(prev.cg[i, 2]) - float(self.z0[i]) + 0.5 * pvz * tau
            flight_phase(w, int(i), pt + tau, "descent", "apex", f"apex {h:.3f} m above the exit height (hop {self.n[i]})")
            w.apex_now[i] = True
        go &= ~apex
        end = go & ~self.rising & (cg[:, 2] <= self.z0) & (self.z0 < prev.cg[:, 2])
        for i in np.flatnonzero(end):
            pt, ti = float(prev.t[i]), float(t[i])
            f = hermite_root(float(prev.cg[i, 2]), float(prev.vel[i, 2]), float(cg[i, 2]), float(vel[i, 2]), ti - pt,
                             float(self.z0[i]))
            self.z0[i] = np.nan
            flight_phase(w, int(i), lerp(pt, ti, f), "landing", "glide_end", f"CG back at its exit height (hop {self.n[i]})")
