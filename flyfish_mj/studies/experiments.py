"""The paper's simulation study E1-E4 (docs/spec.md §5) and the studies beyond it, as run lists.

Every experiment is a list of `RunSpec`s (an id and the parameter overrides of one `simulate`
run); `run_all` executes them on the batch runner (batch.py, the one sweeps use) and returns
each run's summary and trajectory. The analysis functions turn those into the numbers the
report tables show.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..mcap.rate import default_rate
from ..params import Params, to_toml
from .batch import Task, run_batch


# The paper's results (Xiong et al. 2023, §IV.C), for the side-by-side tables.
PAPER = {
    "E1_best_angle_deg": 35.0,
    "E1_best_distance_m": 11.0,
    "E1_max_height_m": 2.3,  # "flying below 2.3 m" at the best angle
    "E1_apex_50_m": 3.5,
    "E2_distance_0_m": 5.3,
    "E2_distance_90_m": 7.8,
    "E2_gain_pct": 47.2,
    "E3_post_apex_fold_m": 1.0,
    "E3_post_apex_open_m": 3.5,
    "E4_10_with_m": 6.0,
    "E4_10_without_m": 4.0,
    "E4_10_gain_pct": 50.0,
    "E4_15_gain_m": 0.5,
    "E4_15_gain_pct": 6.8,
    "E4_30_gain_pct": 0.0,
}
# The same study with the previous water physics (the plates' added mass from DNV-RP-H103 strips,
# radiation damping an assumed heave damping ratio of 0.15, wave excitation from the strips only),
# for the report's "what moved with the boundary-element solution" table: `flyfish-mj reproduce
# --no-mcap --workers 2` on the code at dd585a7, the numbers read from its results.json (float
# periods and damping by Prony, entry peaks from the events)
PREVIOUS_STRIP_WATER = {
    "float_heave_period_s": 0.7592576317480557,
    "float_roll_period_s": 2.475265992093579,
    "float_pitch_period_s": 0.9749834067851305,
    "float_heave_damping": 0.15767794159122445,
    "float_pitch_damping": 0.12560532809982317,
    "float_roll_damping": 0.013101005118216073,
    "float_heave_added_kg": 0.6794251951355108,
    "float_roll_added_kgm2": 0.001350961172771902,
    "float_pitch_added_kgm2": 0.002759910547211528,
    "E1_best_distance_m": 11.00586400799953,
    "E2_distance_90_m": 7.624056,
    "E3_post_apex_fold_m": 3.49123,
    "E3_post_apex_open_m": 3.661647,
    "E4_10_gain_pct": 0.9648434143767465,
    "mission_exit_speed_mps": 9.20853,
    "mission_glide_distance_m": 8.706023,
    "mission_apex_m": 1.229137,
    "mission_entry_load_N": 100.9,
    "mission_entry_accel_mps2": 109.8,
    "E1_35_entry_load_N": 148.0,
    "E1_35_entry_accel_mps2": 172.2,
    # the code at 74daf30 (the same water physics as dd585a7), `flyfish-mj simulate`: the mission's hop-1
    # re-entry speed and the largest wing opening under water before the wings are commanded open (its
    # events and trajectory), and both entries' peaks with every near-water step at 0.5 ms
    # (`--set sim.timestep=0.0005`: that code read the peaks at 2 ms step ends; the entry step now
    # refines the entry)
    "mission_reentry_speed_mps": 8.78,
    "mission_swim_wing_max_deg": 1.05,
    "mission_entry_load_fine_N": 109.7,
    "mission_entry_accel_fine_mps2": 125.1,
    "E1_35_entry_load_fine_N": 157.5,
    "E1_35_entry_accel_fine_mps2": 201.0,
}
# The entry peaks with Wagner's force on the hull (the momentum form alone: the code before MLM's
# share kappa, at c86b477; `flyfish-mj reproduce`, docs/report_numbers.json there, the mission's from
# its convergence run at 2 ms): (entry force N, water load N, CG acceleration m/s^2) per run.
PREVIOUS_WAGNER_ENTRY = {
    "E1_35": (100.06, 150.96, 189.86),
    "E2_0": (71.71, 192.66, 475.54),
    "E3_fold": (23.75, 45.07, 74.50),
    "E4_10_on": (38.36, 63.51, 94.65),
    "E4_10_off": (40.24, 66.08, 87.06),
    "mission": (53.41, 85.60, 95.33),
}
# The same study with the first water model (Euler at 0.5 ms,
# aerodynamic moments about the folded-wing CG, added mass as a scaled net force, hull axial drag
# C_D 0.08 on the frontal area), for the report's "what moved" table.


PREVIOUS = {
    "E1_best_angle_deg": 36.68,
    "E1_best_distance_m": 10.77,
    "E1_apex_50_m": 3.49,
    "E1_max_aoa_35_deg": 7.4,
    "E2_distance_0_m": 5.50,
    "E2_distance_90_m": 7.29,
    "E2_gain_pct": 32.64,
    "E3_post_apex_fold_m": 3.36,
    "E3_post_apex_open_m": 3.46,
    "E4_10_gain_pct": 0.99,
    "E4_15_gain_pct": 0.24,
    "E4_30_gain_pct": 0.02,
    "mission_exit_speed_mps": 8.65,
    "mission_glide_distance_m": 6.82,
    "mission_apex_m": 1.02,
    "mission_max_aoa_deg": 0.1,
}
# the previous mission's first-hop glide vs its time step (as that model reported it, 0.125 ... 2 ms)
PREVIOUS_MISSION_DT = {0.000125: 7.28, 0.00025: 7.13, 0.0005: 6.82, 0.001: 6.26, 0.002: 5.52}
# the previous code run at 0.125 ms: its mission's first hop near its dt -> 0 limit
PREVIOUS_MISSION_FINE = {"exit_speed_mps": 8.77, "exit_path_deg": 30.6, "max_aoa_deg": 2.5, "apex_m": 1.06}
E1_ANGLES = tuple(range(10, 55, 5))
SENS_ANGLES = tuple(range(20, 55, 5))  # the sensitivity sweeps: every optimum found lies in 30-45 deg
E2_OPENINGS = (0, 30, 60, 90)
E4_ANGLES = (10, 15, 30)
GE_MODELS = ("none", "wieselsberger", "phillips_hunsaker")
SENS_SPEEDS = (6.0, 8.0, 10.0, 12.0)
SENS_FACTORS = (0.8, 1.2)


@dataclass(frozen=True)
class RunSpec:
    """One simulate run: a unique id and its parameter overrides (section.key -> value)."""

    run_id: str
    overrides: tuple[tuple[str, Any], ...]

    def params(self, base: Params) -> Params:
        """Returns the run's parameters on top of base."""
        return base.replace(**dict(self.overrides))


def _spec(run_id: str, **kv: Any) -> RunSpec:
    return RunSpec(run_id, tuple(sorted((k.replace("__", "."), v) for k, v in kv.items())))


def e1_runs(prefix: str = "E1", angles: tuple[int, ...] = E1_ANGLES, **extra: Any) -> list[RunSpec]:
    """Returns E1: discharge angle 10...50 deg, wings 90 deg, 10 m/s (plus extra overrides)."""
    return [_spec(f"{prefix}_{a}", scenario__discharge_angle=float(a), scenario__wing_angle=90.0, **extra)
            for a in angles]


def paper_runs() -> list[RunSpec]:
    """Returns every run of E1-E4."""
    runs = e1_runs()
    runs += [_spec(f"E2_{k}", scenario__discharge_angle=15.0, scenario__wing_angle=float(k)) for k in E2_OPENINGS]
    runs += [_spec("E3_fold", scenario__discharge_angle=15.0, scenario__fold_at_apex=True)]
    runs += [_spec(f"E4_{a}_{'on' if ge else 'off'}", scenario__discharge_angle=float(a), scenario__ground_effect=ge)
             for a in E4_ANGLES for ge in (True, False)]
    return runs


def extra_runs(base: Params) -> list[RunSpec]:
    """Returns the studies beyond the paper: sensitivity and the ground-effect model comparison."""
    # the mission is the longest run (mostly under water): start it first so it overlaps the rest
    runs: list[RunSpec] = [_spec("mission", scenario__kind="mission", scenario__duration=20.0)]
    for f in SENS_FACTORS:
        runs += e1_runs(f"S_mass_{f:g}", SENS_ANGLES, robot__mass=round(base.robot.mass * f, 6))
        runs += e1_runs(f"S_arm_{f:g}", SENS_ANGLES, robot__wing_arm_length=round(base.robot.wing_arm_length * f, 6))
    for v in SENS_SPEEDS:
        if v != base.scenario.speed:
            runs += e1_runs(f"S_speed_{v:g}", SENS_ANGLES, scenario__speed=v)
    # E4's runs are the "none" and default-model columns; only the other models need runs of their own
    for model in (m for m in GE_MODELS if m not in ("none", base.ground_effect.model)):
        for a in E4_ANGLES:
            runs.append(_spec(f"GE_{model}_{a}", scenario__discharge_angle=float(a), ground_effect__model=model))
    return runs


@dataclass
class RunOutput:
    """What the report needs of one run: its summary and a light trajectory."""

    run_id: str
    summary: dict[str, Any]
    x: np.ndarray
    z: np.ndarray
    t: np.ndarray
    alpha_deg: np.ndarray
    speed: np.ndarray
    wing_deg: np.ndarray
    z0: float = 0.0  # absolute start height of the CG (x, z above are relative to the start)
    phase: list[str] = field(default_factory=list)
    x0: float = 0.0  # absolute start x of the CG (m; waves: where on the sea it starts)


def run_output(run_id: str, summary: dict[str, Any], trajectory: dict[str, np.ndarray] | None) -> RunOutput:
    """Returns what the report keeps of a run: its summary and its trajectory relative to the start."""
    if trajectory is None:  # the run failed
        empty = np.zeros(0)
        return RunOutput(run_id, summary, empty, empty, empty, empty, empty, empty)
    pos, vel = trajectory["pos"], trajectory["vel"]
    return RunOutput(
        run_id, summary, pos[:, 0] - pos[0, 0], pos[:, 2] - pos[0, 2], trajectory["t"],
        np.degrees(trajectory["alpha"]), np.linalg.norm(vel, axis=1), np.degrees(trajectory["wing"][:, 0]),
        float(pos[0, 2]), list(trajectory["phase"]), float(pos[0, 0]),
    )


def run_all(specs: list[RunSpec], base: Params, workers: int | None = None, mcap_dir: Path | None = None,
            progress: Callable[[RunOutput], None] | None = None) -> dict[str, RunOutput]:
    """Returns {run_id: RunOutput} of every spec (in spec order), run on `workers` local processes
    (default: all cores) by the batch runner; with mcap_dir, writes one MCAP per run there, at
    the default log rate (flyfish_mj.mcap.rate: 50 Hz at the 4 ms control period)."""
    from ..outputs import write_bytes_atomic

    workers = workers or os.cpu_count() or 1
    by_id = {s.run_id: s for s in specs}

    def task_of(run_id: str) -> Task:
        params = by_id[run_id].params(base)
        rate = None if mcap_dir is None else default_rate(params.sim.control_period)
        return Task(run_id, to_toml(params), mcap_rate=rate, full=True)

    done: dict[str, RunOutput] = {}

    def on_result(rec: dict[str, Any]) -> None:
        mcap = rec.get("mcap")
        if mcap is not None:
            write_bytes_atomic(Path(mcap_dir) / f"{rec['key']}.mcap", mcap)
        r = done[rec["key"]] = run_output(rec["key"], rec["summary"], rec.get("trajectory"))
        if progress:
            progress(r)

    run_batch(list(by_id), task_of, on_result, workers=workers)
    return {run_id: done[run_id] for run_id in by_id}


# --- analysis ---------------------------------------------------------------------------------
def metric(runs: dict[str, RunOutput], run_id: str, key: str) -> float:
    """Returns a run's metric as a float (NaN when the run has none, e.g. it never landed)."""
    v = runs[run_id].summary.get(key)
    return float("nan") if v is None else float(v)


def ge_run_id(model: str, angle: int, default_model: str) -> str:
    """Returns the run id holding `model`'s ground-effect run at `angle` (E4's for none/default)."""
    if model == "none":
        return f"E4_{angle}_off"
    if model == default_model:
        return f"E4_{angle}_on"
    return f"GE_{model}_{angle}"


def best_of_e1(runs: dict[str, RunOutput], prefix: str = "E1",
               angles: tuple[int, ...] = E1_ANGLES) -> tuple[float, float]:
    """Returns (best angle deg, best distance m) of an E1 sweep, refined by a parabola fit."""
    d = np.array([metric(runs, f"{prefix}_{a}", "glide_distance_m") for a in angles])
    i = int(np.nanargmax(d))
    if 0 < i < len(d) - 1:
        a0, a1, a2 = angles[i - 1:i + 2]
        y0, y1, y2 = d[i - 1:i + 2]
        denom = y0 - 2 * y1 + y2
        if denom < 0:
            off = 0.5 * (y0 - y2) / denom * (a1 - a0)
            peak = y1 - 0.25 * (y0 - y2) * off / (a1 - a0)
            return a1 + off, float(peak)
    return float(angles[i]), float(d[i])


def rises_then_falls(values: list[float]) -> bool:
    """Returns True if the sequence increases to one interior maximum and then decreases."""
    i = int(np.nanargmax(values))
    up = all(b > a for a, b in zip(values[:i], values[1:i + 1]))
    down = all(b < a for a, b in zip(values[i:], values[i + 1:]))
    return 0 < i < len(values) - 1 and up and down


def gain_pct(with_: float, without: float) -> float:
    """Returns the relative gain in percent."""
    return 100.0 * (with_ - without) / without


POINT_MASS_CL = 0.5  # docs/spec.md §5: the point-mass check's constant lift coefficient
POINT_MASS_LD = 4.37  # and lift-to-drag ratio (the table's maximum)


def point_mass_glide(angle_deg: float, speed: float = 10.0, cl: float = POINT_MASS_CL, ld: float = POINT_MASS_LD,
                     s: float = 0.045, mass: float = 0.353, rho: float = 1.225, g: float = 9.81,
                     dt: float = 1e-4) -> tuple[float, float]:
    """Returns (distance m, apex m) of docs/spec.md §5's point-mass check: constant CL and L/D."""
    th = math.radians(angle_deg)
    x = z = apex = 0.0
    vx, vz = speed * math.cos(th), speed * math.sin(th)
    while True:
        v = math.hypot(vx, vz)
        q = 0.5 * rho * v * v * s
        lift, drag = q * cl, q * cl / ld
        ax = (-drag * vx - lift * vz) / (v * mass)
        az = (-drag * vz + lift * vx) / (v * mass) - g
        vx += ax * dt
        vz += az * dt
        x += vx * dt
        z += vz * dt
        apex = max(apex, z)
        if z < 0.0:
            return x, apex


# --- time-step convergence ----------------------------------------------------------
CONV_DTS = (0.004, 0.002, 0.001, 0.0005, 0.00025)  # s: each divides the 4 ms control period
CONV_TOLERANCE = 0.005  # every metric within 0.5 % of the dt -> 0 extrapolate at the default step
CONV_PEAK_TOLERANCE = 0.02  # the entry's peak loads within 2 % (their sub-stepped entry, sim.entry_timestep)
ENTRY_PEAKS = ("entry_peak_force_n", "entry_peak_water_load_n", "entry_peak_accel_mps2")
CONV_METRICS = {
    "glide": ("glide_distance_m", "apex_height_m", "flight_time_s", "max_aoa_deg") + ENTRY_PEAKS,
    "mission": ("exit_speed_mps", "glide_distance_m", "apex_height_m", "touchdown_distance_m") + ENTRY_PEAKS,
    "float": ("heave_period_s", "heave_damping_ratio"),
}


def conv_tolerance(metric: str) -> float:
    """Returns the convergence study's bound on a metric at the default step."""
    return CONV_PEAK_TOLERANCE if metric in ENTRY_PEAKS else CONV_TOLERANCE
CONV_GLIDE_ANGLE = 35.0


def conv_run_id(kind: str, dt: float) -> str:
    """Returns the run id of a convergence run (dt in s)."""
    return f"C_{kind}_{dt * 1e6:.0f}us"


def conv_air_step(dt: float) -> float:
    """Returns the air step (s) of the convergence run whose near-water step is dt: twice dt, as
    the defaults (2 ms, 4 ms), at most the 4 ms control period."""
    return min(2.0 * dt, CONV_DTS[0])


def conv_entry_step(dt: float) -> float:
    """Returns the entry step (s) of the convergence run whose near-water step is dt: a quarter of
    it, as the defaults (2 ms, 0.5 ms)."""
    return 0.25 * dt


def convergence_runs(base: Params) -> list[RunSpec]:
    """Returns the convergence study's simulate runs: the 35 deg glide and the mission's first hop
    (one hop) at every CONV_DTS step near the water, conv_air_step(dt) in air and conv_entry_step(dt)
    through the entry (all halved from one column to the next, so the 2 ms column is the default
    configuration), the control period fixed."""
    runs = []
    for dt in CONV_DTS:
        air, entry = conv_air_step(dt), conv_entry_step(dt)
        runs.append(_spec(conv_run_id("glide", dt), scenario__discharge_angle=CONV_GLIDE_ANGLE, sim__timestep=dt,
                          sim__air_timestep=air, sim__entry_timestep=entry))
        runs.append(_spec(conv_run_id("mission", dt), scenario__kind="mission", scenario__hops=1,
                          scenario__duration=20.0, sim__timestep=dt, sim__air_timestep=air,
                          sim__entry_timestep=entry))
    return runs


def richardson(fine: float, coarse: float, order: float = 1.0, ratio: float = 2.0) -> float:
    """Returns the Richardson extrapolate to dt -> 0 from a metric at dt (fine) and ratio dt
    (coarse) for a scheme of the given order: fine + (fine - coarse) / (ratio^order - 1).

    order 1 is the conservative choice (it doubles the last difference): the surface crossing
    makes a run at worst first order in dt whatever the integrator's own order.
    """
    return fine + (fine - coarse) / (ratio ** order - 1.0)


def observed_order(values: list[float], ratio: float = 2.0) -> float | None:
    """Returns log_ratio of the ratio of successive differences of the three finest values
    (values ordered coarse to fine), or None where they are not monotone or below round-off."""
    a, b, c = values[-3:]
    d1, d2 = b - a, c - b
    scale = max(abs(c), 1e-300)
    if d1 == 0.0 or d2 == 0.0 or d1 * d2 < 0.0 or abs(d2) < 1e-12 * scale:
        return None
    return math.log(abs(d1 / d2), ratio)


def fit_decay(t: np.ndarray, y: np.ndarray, period_guess: float) -> tuple[float, float, float]:
    """Returns (damped period s, natural period s, damping ratio) of a free decay y(t).

    Prony's method on samples about period_guess / 40 apart: y[n+1] = a1 y[n] + a2 y[n-1] + a0
    by least squares (exact for c + e^(-s t)(A cos w t + B sin w t)); the roots of
    z^2 - a1 z - a2 give s and w.
    """
    h = period_guess / 40.0
    ts = np.arange(t[0], t[-1], h)
    ys = np.interp(ts, t, y)
    X = np.column_stack([ys[1:-1], ys[:-2], np.ones(len(ys) - 2)])
    a1, a2, _ = np.linalg.lstsq(X, ys[2:], rcond=None)[0]
    z = np.roots([1.0, -a1, -a2])
    z = z[np.argmax(np.imag(z))]
    lam = np.log(z) / h
    sigma, w = -float(np.real(lam)), float(abs(np.imag(lam)))
    wn = math.hypot(w, sigma)
    return 2.0 * math.pi / w, 2.0 * math.pi / wn, sigma / wn


# --- E3 with the fold time as a variable ----------------------------------------------------------
E3_FOLD_TIMES = (0.002, 0.05, 0.1, 0.2, 0.3)  # s to empty the syringes (plus the default rate's)


def e3_fold_run_id(fold_s: float) -> str:
    """Returns the run id of E3's fold-time series (syringe emptying time in s)."""
    return f"E3F_{fold_s * 1e3:.0f}ms"


def e3_fold_runs(base: Params) -> list[RunSpec]:
    """Returns E3's fold-time series: fold at the apex (15 deg, 10 m/s, wings 90 deg) with the
    syringe rate set so that emptying takes each E3_FOLD_TIMES (2 ms: the fastest rate params
    allow, 'instant'); the default rate's run is E3_fold."""
    v = base.actuator.full_volume
    return [_spec(e3_fold_run_id(tf), scenario__discharge_angle=15.0, scenario__fold_at_apex=True,
                  actuator__max_flow=round(v / tf, 9)) for tf in E3_FOLD_TIMES]


def apex_state(r: RunOutput, apex_t: float) -> tuple[float, float]:
    """Returns (apex height above the start m, horizontal speed m/s) of a run at its apex time,
    from its trajectory (the CG's path, differenced between samples)."""
    t, x = np.asarray(r.t, float), np.asarray(r.x, float)
    keep = np.concatenate(([True], np.diff(t) > 0.0))  # a repeated sample (the run's last) would divide by 0
    t, x = t[keep], x[keep]
    tm = 0.5 * (t[1:] + t[:-1])
    vx = np.diff(x) / np.diff(t)
    return float(np.interp(apex_t, r.t, r.z)), float(np.interp(apex_t, tm, vx))


def ballistic_from_apex(height: float, vx: float, g: float) -> float:
    """Returns the vacuum range (m) from an apex at `height` above the start height and horizontal
    speed vx back down to the start height: vx sqrt(2 h / g)."""
    return vx * math.sqrt(2.0 * max(height, 0.0) / g)


def event_time(r: RunOutput, name: str) -> float | None:
    """Returns the time (s) of a run's first event called name, or None."""
    for e in r.summary.get("events", []):
        if e["name"] == name:
            return float(e["t"])
    return None


def wing_fold_time(r: RunOutput, fold_t: float, below_deg: float = 9.0) -> float:
    """Returns how long (s) the wings took from the fold command to close below below_deg."""
    m = (r.t > fold_t) & (r.wing_deg < below_deg)
    return float(r.t[np.argmax(m)] - fold_t) if m.any() else float("nan")


def path_angle_at(r: RunOutput, t: float) -> float:
    """Returns the CG's flight-path angle (deg above the horizontal) at time t, from the trajectory."""
    tm = 0.5 * (r.t[1:] + r.t[:-1])
    return math.degrees(math.atan2(float(np.interp(t, tm, np.diff(r.z))), float(np.interp(t, tm, np.diff(r.x)))))
