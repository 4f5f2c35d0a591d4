"""`flyfish-mj reproduce`: the paper's study E1-E4, its two bench tests, and what lies beyond.

Writes report.md (each experiment: the paper's value beside ours, the difference, a verdict
and, where they differ, the physical reason), PNG figures, results.json (every number in the
report) and one MCAP per run. Tables print as each experiment finishes.
"""

from __future__ import annotations

import json
import math
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from .. import __version__
from . import batch
from . import experiments as ex
from ..errors import ConfigError
from ..outputs import write_text_atomic

REPRODUCED, TREND, NOT = "reproduced", "trend reproduced, magnitude not", "not reproduced"
FLOAT_CONV_S = 4.0  # s of the float's heave decay in the convergence study (five periods)


def _fmt(v: Any, nd: int = 2) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        return f"{v:.{nd}f}"
    return str(v)


class Report:
    """Collects tables (printed as they finish) and every number for results.json."""

    def __init__(self, stream=sys.stdout):
        self.sections: list[str] = []
        self.results: dict[str, Any] = {}
        self.stream = stream

    def table(self, key: str, title: str, rows: list[dict[str, Any]], note: str = "") -> None:
        """Adds a paper-vs-ours table: rows of quantity, paper, ours, difference, verdict, reason."""
        lines = [f"### {title}", "", "| quantity | paper | ours | difference | verdict | why they differ |",
                 "|---|---|---|---|---|---|"]
        for r in rows:
            diff = r.get("diff")
            if diff is None and isinstance(r.get("paper"), (int, float)) and isinstance(r.get("ours"), (int, float)) \
                    and not isinstance(r.get("paper"), bool):
                diff = r["ours"] - r["paper"]
            dtxt = _fmt(diff) if not isinstance(diff, str) else diff
            if isinstance(diff, (int, float)) and isinstance(r.get("paper"), (int, float)) and r["paper"]:
                dtxt += f" ({100 * diff / abs(r['paper']):+.0f} %)"
            lines.append(f"| {r['quantity']} | {_fmt(r.get('paper'))} | {_fmt(r.get('ours'))} | {dtxt} | "
                         f"{r['verdict']} | {r.get('reason', '')} |")
        if note:
            lines += ["", note]
        text = "\n".join(lines) + "\n"
        self.sections.append(text)
        self.results[key] = rows
        print("\n" + text, file=self.stream, flush=True)

    def plain(self, key: str, title: str, header: list[str], rows: list[list[Any]], note: str = "",
              data: Any = None) -> None:
        """Adds a plain table (no paper column)."""
        lines = [f"### {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        lines += ["| " + " | ".join(_fmt(c) for c in row) + " |" for row in rows]
        if note:
            lines += ["", note]
        text = "\n".join(lines) + "\n"
        self.sections.append(text)
        self.results[key] = data if data is not None else [dict(zip(header, r)) for r in rows]
        print("\n" + text, file=self.stream, flush=True)


def _verdict_rel(ours: float, paper: float, tol: float) -> str:
    return REPRODUCED if math.isfinite(ours) and abs(ours - paper) <= tol * abs(paper) else NOT


def aero_summary(table) -> dict[str, float]:
    """Returns what the report says of the aerodynamic table, read from it: the CL plateau, the
    L/D maximum and where, the minimum drag and where, the slopes at alpha = 0 (1/rad) and the
    static margin -CM_a / CL_a."""
    a = np.array(table.alpha_deg)
    cl, cd, cm = (np.array(c) for c in (table.cl, table.cd, table.cm))
    pre = (a >= -20.0) & (a <= 25.0)  # the attached-flow range (the table turns to a flat plate past it)
    ld = np.where(cd > 0, cl / np.where(cd > 0, cd, 1.0), -np.inf)
    i_ld = int(np.argmax(np.where(pre, ld, -np.inf)))
    i_cd = int(np.argmin(np.where(pre, cd, np.inf)))
    i0 = int(np.argmin(np.abs(a)))
    h = math.radians(a[i0 + 1] - a[i0 - 1])
    cl_a, cm_a = (cl[i0 + 1] - cl[i0 - 1]) / h, (cm[i0 + 1] - cm[i0 - 1]) / h
    return dict(cl_max=float(np.max(cl[pre])), ld_max=float(ld[i_ld]), ld_alpha_deg=float(a[i_ld]),
                cd_min=float(cd[i_cd]), cd_min_alpha_deg=float(a[i_cd]), cl_alpha=float(cl_a), cm_alpha=float(cm_a),
                static_margin=float(-cm_a / cl_a))


def body_coefficients(table, alpha_deg: float) -> tuple[float, float]:
    """Returns the folded body's (CL_body, CD_body) at alpha (deg) from the table."""
    from ..physics import aero_tables as aero

    c = aero.lookup(table, math.radians(alpha_deg))
    return c[3], c[4]


def _flight_mask(r) -> np.ndarray:
    t_end = r.summary.get("flight_time_s") or (r.t[-1] if len(r.t) else 0.0)
    return r.t <= t_end


def e1_section(rep: Report, runs, figs) -> dict[str, Any]:
    """Adds E1's table; returns its numbers."""
    P = ex.PAPER
    dist = [ex.metric(runs, f"E1_{a}", "glide_distance_m") for a in ex.E1_ANGLES]
    apex = [ex.metric(runs, f"E1_{a}", "apex_height_m") for a in ex.E1_ANGLES]
    best_a, best_d = ex.best_of_e1(runs)
    grid_best = ex.E1_ANGLES[int(np.nanargmax(dist))]
    apex_best = apex[ex.E1_ANGLES.index(grid_best)]
    apex50 = apex[ex.E1_ANGLES.index(50)]
    shape = ex.rises_then_falls(dist)
    # AoA: spread across angles over the first 3 m vs over the rest of the glide
    early, late = [], []
    for a in ex.E1_ANGLES:
        r = runs[f"E1_{a}"]
        if r.summary.get("status") != "ok" or not len(r.t):
            early.append(float("nan"))
            late.append(float("nan"))
            continue
        t_end = r.summary.get("flight_time_s") or r.t[-1]
        m = r.t <= t_end
        early.append(np.interp(3.0, r.x[m], r.alpha_deg[m]))
        late.append(float(np.max(r.alpha_deg[m])))
    aoa_max = [ex.metric(runs, f"E1_{a}", "max_aoa_deg") for a in ex.E1_ANGLES]
    aoa_ok = bool((np.nanmax(early) - np.nanmin(early)) < (np.nanmax(late) - np.nanmin(late))
                  and aoa_max[-1] > aoa_max[0])
    pm35 = ex.point_mass_glide(35.0)
    rows = [
        dict(quantity="farthest glide at discharge angle (deg)", paper=P["E1_best_angle_deg"], ours=best_a,
             verdict=REPRODUCED if abs(best_a - 35.0) <= 5.0 else NOT,
             reason="" if abs(best_a - 35.0) <= 5.0 else "optimum set by L/D and the weathervane trim"),
        dict(quantity="farthest glide distance (m)", paper=P["E1_best_distance_m"], ours=best_d,
             verdict=_verdict_rel(best_d, P["E1_best_distance_m"], 0.10),
             reason=f"point-mass check (CL {ex.POINT_MASS_CL:g}, L/D {ex.POINT_MASS_LD:g}) gives {pm35[0]:.2f} m"),
        dict(quantity=f"height of the farthest glide ({grid_best}°) (m)", paper=P["E1_max_height_m"], ours=apex_best,
             verdict=REPRODUCED if apex_best < P["E1_max_height_m"] * 1.1 else NOT,
             reason="paper: 'flying below 2.3 m'"),
        dict(quantity="highest apex, at 50° (m)", paper=P["E1_apex_50_m"], ours=apex50,
             verdict=_verdict_rel(apex50, P["E1_apex_50_m"], 0.10), reason=""),
        dict(quantity="distance rises then falls with angle", paper=True, ours=shape, diff="—",
             verdict=REPRODUCED if shape else NOT, reason=""),
        dict(quantity="AoA alike over the first 3 m, swings more when steeper", paper=True, ours=aoa_ok, diff="—",
             verdict=REPRODUCED if aoa_ok else TREND,
             reason=f"α at x = 3 m spans {np.nanmin(early):.1f}…{np.nanmax(early):.1f}°; "
                    f"peak α {np.nanmin(late):.1f}…{np.nanmax(late):.1f}°"),
    ]
    note = "Per angle: " + ", ".join(f"{a}°: {d:.2f} m / apex {h:.2f} m / max α {m:.1f}°"
                                     for a, d, h, m in zip(ex.E1_ANGLES, dist, apex, aoa_max))
    note += f"\n\nFigures: {figs}"
    rep.table("E1", "E1 — discharge angle (10 m/s, wings 90°)", rows, note)
    return dict(angles=list(ex.E1_ANGLES), distance_m=dist, apex_m=apex, max_aoa_deg=aoa_max, best_angle_deg=best_a,
                best_distance_m=best_d, alpha_at_3m_deg=early)


def e2_section(rep: Report, runs, figs, params, table) -> dict[str, Any]:
    """Adds E2's table; returns its numbers."""
    P = ex.PAPER
    d = [ex.metric(runs, f"E2_{k}", "glide_distance_m") for k in ex.E2_OPENINGS]
    rising = all(b > a for a, b in zip(d, d[1:]))
    gain = ex.gain_pct(d[-1], d[0])
    r90 = runs["E2_90"]
    mean_alpha = float(np.mean(r90.alpha_deg[_flight_mask(r90)])) if len(r90.t) else float("nan")
    v, g = params.scenario.speed, params.environment.gravity
    ballistic = v * v * math.sin(math.radians(30.0)) / g
    r0 = runs["E2_0"]
    a0 = float(np.mean(r0.alpha_deg[_flight_mask(r0)])) if len(r0.t) else float("nan")
    cl0, cd0 = body_coefficients(table, a0) if math.isfinite(a0) else (float("nan"), float("nan"))
    rows = [
        dict(quantity="glide with wings folded, 0° (m)", paper=P["E2_distance_0_m"], ours=d[0],
             verdict=_verdict_rel(d[0], P["E2_distance_0_m"], 0.15),
             reason=f"ballistic range v² sin 2θ / g = {ballistic:.2f} m; the folded body at its mean α {a0:.1f}° "
                    f"(C_L,body {cl0:.3f}, C_D,body {cd0:.3f}) "
                    + (f"carries it {d[0] - ballistic:.2f} m beyond" if d[0] > ballistic
                       else f"falls {ballistic - d[0]:.2f} m short of it")),
        dict(quantity="glide with wings open, 90° (m)", paper=P["E2_distance_90_m"], ours=d[-1],
             verdict=_verdict_rel(d[-1], P["E2_distance_90_m"], 0.10),
             reason=f"point-mass check gives {ex.point_mass_glide(15.0)[0]:.2f} m"),
        dict(quantity="gain from opening (%)", paper=P["E2_gain_pct"], ours=gain,
             verdict=REPRODUCED if abs(gain - P["E2_gain_pct"]) <= 10 else TREND,
             reason=f"the 6-DOF robot weathervanes: mean α {mean_alpha:.1f}° over the glide, so the wings work "
                    f"below the point-mass check's CL {ex.POINT_MASS_CL:g}" if abs(gain - P["E2_gain_pct"]) > 10 else ""),
        dict(quantity="distance rises with opening", paper=True, ours=rising, diff="—",
             verdict=REPRODUCED if rising else NOT, reason=""),
    ]
    note = "Per opening: " + ", ".join(f"{k}°: {v:.2f} m" for k, v in zip(ex.E2_OPENINGS, d)) + f"\n\nFigure: {figs}"
    rep.table("E2", "E2 — wing opening (15°, 10 m/s)", rows, note)
    return dict(openings_deg=list(ex.E2_OPENINGS), distance_m=d, gain_pct=gain, mean_alpha_90_deg=mean_alpha,
                ballistic_0_m=ballistic, mean_alpha_0_deg=a0)


def e3_section(rep: Report, runs, figs, params, table) -> dict[str, Any]:
    """Adds E3's table; returns its numbers."""
    P = ex.PAPER
    fold = ex.metric(runs, "E3_fold", "post_apex_distance_m")
    opn = ex.metric(runs, "E2_90", "post_apex_distance_m")
    r = runs["E3_fold"]
    if not len(r.z):
        rows = [dict(quantity="distance after the apex, wings folded there (m)", paper=P["E3_post_apex_fold_m"],
                     ours=fold, verdict=NOT, reason=r.summary.get("message", "run failed"))]
        rep.table("E3", "E3 — fold at the apex vs stay open (15°, 10 m/s)", rows)
        return dict(post_apex_fold_m=fold, post_apex_open_m=opn)
    g = params.environment.gravity
    t_apex = ex.event_time(r, "apex")
    h_apex, vx_apex = ex.apex_state(r, t_apex)
    t_fall = math.sqrt(2 * max(h_apex, 1e-9) / g)
    a_apex = float(np.interp(t_apex, r.t, r.alpha_deg))
    _, cd_body = body_coefficients(table, a_apex)
    from ..sim.model import load_model, robot_mass

    decel_drag = 0.5 * params.environment.air_density * vx_apex ** 2 * params.aero.s_ref * cd_body / robot_mass(
        load_model(params))
    need = vx_apex ** 2 / 2.0
    reason = (f"at the apex the robot still moves at {vx_apex:.1f} m/s; even falling freely from "
              f"{h_apex:.2f} m ({t_fall:.2f} s) it covers {vx_apex * t_fall:.1f} m; stopping in 1 m "
              f"would take ≈ {need:.0f} m/s² of deceleration, {need / decel_drag:.0f}× the folded body's drag "
              f"there ({decel_drag:.2f} m/s², C_D,body {cd_body:.3f} at α {a_apex:.1f}°)")
    rows = [
        dict(quantity="distance after the apex, wings folded there (m)", paper=P["E3_post_apex_fold_m"], ours=fold,
             verdict=_verdict_rel(fold, P["E3_post_apex_fold_m"], 0.25), reason=reason),
        dict(quantity="distance after the apex, wings open (m)", paper=P["E3_post_apex_open_m"], ours=opn,
             verdict=_verdict_rel(opn, P["E3_post_apex_open_m"], 0.15), reason=""),
        dict(quantity="folding shortens the flight after the apex", paper=True, ours=fold < opn, diff="—",
             verdict=TREND if fold < opn else NOT,
             reason=f"shorter by {opn - fold:.2f} m ({100 * (opn - fold) / opn:.0f} %), not by the paper's "
                    f"{100 * (1 - P['E3_post_apex_fold_m'] / P['E3_post_apex_open_m']):.0f} %"),
    ]
    rep.table("E3", "E3 — fold at the apex vs stay open (15°, 10 m/s)", rows, f"Figure: {figs}")
    return dict(post_apex_fold_m=fold, post_apex_open_m=opn, vx_at_apex_mps=vx_apex, apex_m=h_apex,
                ballistic_from_apex_m=ex.ballistic_from_apex(h_apex, vx_apex, g),
                folded_drag_decel_mps2=decel_drag)


def ground_effect_factors(params, h_over_b: float) -> tuple[float, float]:
    """Returns the default model's (k_L, k_D) of the open wings at h/b."""
    from ..physics import geometry as geo
    from ..physics import ground_effect as ge

    rb = params.robot
    span = geo.wing_span(rb.wing_arm_length, rb.wing_root_spacing, 0.5 * math.pi)
    ar = span * span / (2.0 * geo.wing_area(rb.wing_arm_length, 0.5 * math.pi))
    return ge.factors(ge.make_ground_effect(params.ground_effect.model, ar), h_over_b, ar)


def low_share(r, params, h_over_b: float) -> float:
    """Returns the share of a run's flight (to its glide end) with the CG below h_over_b spans."""
    from ..physics import geometry as geo

    rb = params.robot
    span = geo.wing_span(rb.wing_arm_length, rb.wing_root_spacing, 0.5 * math.pi)
    m = _flight_mask(r)
    return float(np.mean((r.z[m] + r.z0) < h_over_b * span)) if m.any() else float("nan")


def e4_section(rep: Report, runs, figs, params, table) -> dict[str, Any]:
    """Adds E4's table; returns its numbers."""
    P = ex.PAPER
    out = {}
    for a in ex.E4_ANGLES:
        w = ex.metric(runs, f"E4_{a}_on", "glide_distance_m")
        wo = ex.metric(runs, f"E4_{a}_off", "glide_distance_m")
        r = runs[f"E4_{a}_on"]
        t_end = r.summary.get("flight_time_s") or (r.t[-1] if len(r.t) else float("nan"))
        out[a] = dict(with_m=w, without_m=wo, gain_m=w - wo, gain_pct=ex.gain_pct(w, wo), flight_s=t_end,
                      below_half_span=low_share(r, params, 0.5))
    kl1, kd1 = ground_effect_factors(params, 0.1)
    kl5, kd5 = ground_effect_factors(params, 0.5)
    r10 = runs["E4_10_on"]
    a10 = float(np.mean(r10.alpha_deg[_flight_mask(r10)])) if len(r10.t) else float("nan")
    from ..physics import aero_tables as aero

    cd10 = aero.lookup(table, math.radians(a10))[1] if math.isfinite(a10) else float("nan")
    cd_min = aero_summary(table)["cd_min"]
    induced = (cd10 - cd_min) / cd10
    reason10 = (f"quasi-steady ground effect ({params.ground_effect.model}): k_L {kl1:.2f}, k_D {kd1:.2f} at h/b = 0.1 "
                f"but {kl5:.3f}, {kd5:.2f} at 0.5; the 10° hop lasts {out[10]['flight_s']:.2f} s, and at its mean "
                f"α {a10:.1f}° induced drag is {100 * induced:.0f} % of C_D {cd10:.3f} (C_D,min {cd_min:.3f})")
    rows = [
        dict(quantity="10°: glide with ground effect (m)", paper=P["E4_10_with_m"], ours=out[10]["with_m"],
             verdict=_verdict_rel(out[10]["with_m"], P["E4_10_with_m"], 0.10), reason=""),
        dict(quantity="10°: glide without ground effect (m)", paper=P["E4_10_without_m"], ours=out[10]["without_m"],
             verdict=_verdict_rel(out[10]["without_m"], P["E4_10_without_m"], 0.10),
             reason=f"the paper's 4 m is near the ballistic "
                    f"{params.scenario.speed ** 2 * math.sin(math.radians(20)) / params.environment.gravity:.2f} m: "
                    "our wings lift without ground effect too"),
        dict(quantity="10°: gain (%)", paper=P["E4_10_gain_pct"], ours=out[10]["gain_pct"],
             verdict=TREND if out[10]["gain_pct"] > 0 else NOT, reason=reason10),
        dict(quantity="15°: gain (%)", paper=P["E4_15_gain_pct"], ours=out[15]["gain_pct"],
             verdict=TREND if 0 < out[15]["gain_pct"] < out[10]["gain_pct"] else NOT,
             reason=f"higher flight: {100 * out[15]['below_half_span']:.0f} % of it with the CG below h/b = 0.5 "
                    f"(10°: {100 * out[10]['below_half_span']:.0f} %)"),
        dict(quantity="30°: gain (%)", paper=P["E4_30_gain_pct"], ours=out[30]["gain_pct"],
             verdict=REPRODUCED if abs(out[30]["gain_pct"]) <= 2.0 else NOT,
             reason=f"{100 * out[30]['below_half_span']:.0f} % of the flight below h/b = 0.5: only its start and end"),
        dict(quantity="gain largest at 10°, smaller at 15°, none at 30°", paper=True,
             ours=out[10]["gain_pct"] > out[15]["gain_pct"] > out[30]["gain_pct"] - 1e-9 and abs(out[30]["gain_pct"]) <= 2,
             diff="—", verdict=REPRODUCED if out[10]["gain_pct"] > out[15]["gain_pct"] else NOT, reason=""),
    ]
    rep.table("E4", "E4 — ground effect on/off (wings 90°, 10 m/s)", rows, f"Figure: {figs}")
    return {str(k): v for k, v in out.items()}


def tunnel_section(rep: Report, tunnel, figs) -> dict[str, Any]:
    """Adds the virtual wind tunnel table; returns its numbers."""
    def err(meas, tab):
        return abs(meas - tab) / max(abs(tab), 0.01)

    worst = {c: max(err(getattr(p, c), getattr(p, c + "_table")) for p in tunnel) for c in ("cl", "cd", "cm")}
    ok = all(v <= 0.01 for v in worst.values())
    rows = [[f"{p.alpha_deg:g}", p.cl, p.cl_table, p.cd, p.cd_table, p.cm, p.cm_table] for p in tunnel[::3]]
    rep.plain("wind_tunnel", "Virtual wind tunnel (10 m/s, wings pinned at 90°, MuJoCo force/torque sensors at the CG)",
              ["α (deg)", "C_L measured", "C_L table", "C_D measured", "C_D table", "C_M measured", "C_M table"], rows,
              f"Largest relative error over α = −20…40°: C_L {100 * worst['cl']:.3f} %, C_D {100 * worst['cd']:.3f} %, "
              f"C_M {100 * worst['cm']:.3f} % (relative to max(|table|, 0.01)) — "
              f"{'within' if ok else 'OUTSIDE'} the 1 % bound. Figure: {figs}",
              data=dict(points=[p.__dict__ for p in tunnel], worst_relative_error=worst, within_1pct=ok))
    return dict(worst=worst, ok=ok)


def actuator_section(rep: Report, bench, figs, params) -> dict[str, Any]:
    """Adds the soft-actuator bench table; returns its numbers."""
    e = bench.expanding
    m = e & (bench.pressure_kpa > 5) & (bench.rest_angle_deg < 89)
    slope = float(np.polyfit(bench.pressure_kpa[m], bench.rest_angle_deg[m], 1)[0])
    full = float(bench.wing_angle_deg[e].max())
    v1 = params.actuator.full_volume / 2
    up = float(np.interp(v1, bench.volume_ml[e], bench.rest_angle_deg[e]))
    dn_v, dn_a = bench.volume_ml[~e][::-1], bench.rest_angle_deg[~e][::-1]
    down = float(np.interp(v1, dn_v, dn_a))
    rows = [
        dict(quantity="bend angle per pressure (deg/kPa)", paper=1.2, ours=slope,
             verdict=_verdict_rel(slope, 1.2, 0.01), reason=""),
        dict(quantity="wing angle at 2 mL of liquid (deg)", paper=90.0, ours=full,
             verdict=_verdict_rel(full, 90.0, 0.03),
             reason="after the hold: the compliant hinge lags the actuator while the syringe moves"),
        dict(quantity=f"hysteresis: bend angle at {v1:g} mL, expanding / contracting (deg)", paper="loops differ",
             ours=f"{up:.1f} / {down:.1f}", diff="—",
             verdict=REPRODUCED if abs(down - up) > 1.0 else NOT,
             reason="paper's loop shape is lost with its figure; ours is an assumed play operator"),
    ]
    rep.table("actuator", "Soft actuator bench (paper §IV.A), simulated through MuJoCo", rows, f"Figure: {figs}")
    return dict(deg_per_kpa=slope, angle_at_full_deg=full, angle_at_half_expanding=up, angle_at_half_contracting=down)


def mission_section(rep: Report, r, figs, params) -> dict[str, Any]:
    """Adds the mission table; returns its numbers."""
    s = r.summary
    hops = sum(1 for e in s["events"] if e["name"] == "exit")
    rows = [["exit speed the 300 W motor reaches (m/s)", s["exit_speed_mps"]],
            ["first hop: glide distance (m)", s["glide_distance_m"]],
            ["first hop: apex above the exit height (m)", s["apex_height_m"]],
            ["first hop: flight time (s)", s["flight_time_s"]],
            ["water exits", hops], ["status", s["status"]]]
    rep.plain("mission", "Full mission (start submerged at rest, motor on, exit, glide, fold, re-enter, repeat)",
              ["quantity", "value"], rows,
              f"The paper assumes a 10 m/s exit; momentum theory at {params.propulsion.power:g} W (efficiency "
              f"{params.propulsion.efficiency:g}) against the robot's drag reaches the speed above. The wings open as "
              f"soon as they are out of the water and take {params.actuator.full_volume / params.actuator.max_flow:g} s "
              "(syringe rate) to open fully, so the first part of the hop flies with them partly open.\n\n"
              "Events: " + "; ".join(f"{e['t']:.2f} s {e['name']}" for e in s["events"]) + f"\n\nFigure: {figs}",
              data=dict(summary=s, exits=hops))
    return dict(exit_speed_mps=s["exit_speed_mps"], glide_distance_m=s["glide_distance_m"], exits=hops)


def sensitivity_section(rep: Report, runs, base, figs) -> list[dict[str, Any]]:
    """Adds the sensitivity table; returns its rows."""
    rows = []

    def add(label: str, prefix: str, angles) -> None:
        a, d = ex.best_of_e1(runs, prefix, angles)
        rows.append(dict(label=label, best_angle_deg=a, best_distance_m=d,
                         max_aoa_35_deg=ex.metric(runs, f"{prefix}_35", "max_aoa_deg"),
                         apex_35_m=ex.metric(runs, f"{prefix}_35", "apex_height_m")))

    add("baseline", "E1", ex.E1_ANGLES)
    for f in ex.SENS_FACTORS:
        add(f"robot.mass ×{f:g}", f"S_mass_{f:g}", ex.SENS_ANGLES)
        add(f"robot.wing_arm_length ×{f:g}", f"S_arm_{f:g}", ex.SENS_ANGLES)
    for v in ex.SENS_SPEEDS:
        if v == base.scenario.speed:
            add(f"exit speed {v:g} m/s", "E1", ex.E1_ANGLES)
        else:
            add(f"exit speed {v:g} m/s", f"S_speed_{v:g}", ex.SENS_ANGLES)
    d0 = rows[0]["best_distance_m"]
    by_label = {r["label"]: r for r in rows}
    heavier = [by_label[f"robot.mass ×{f:g}"] for f in ex.SENS_FACTORS if f > 1.0]
    smaller = [by_label[f"robot.wing_arm_length ×{f:g}"] for f in ex.SENS_FACTORS if f < 1.0]
    weathervanes = all(r["max_aoa_35_deg"] > rows[0]["max_aoa_35_deg"] for r in heavier + smaller)
    spread = max(abs(r["best_distance_m"] - d0) / d0 * 100 for r in rows if r["label"].startswith("robot."))
    by_speed = [r["best_distance_m"] for r in rows if r["label"].startswith("exit speed")]
    rep.plain("sensitivity", "Sensitivity of E1 (best angle and distance, parabola-refined over the 5° grid)",
              ["variation", "best angle (deg)", "best distance (m)", "max α at 35° (deg)", "apex at 35° (m)"],
              [[r["label"], r["best_angle_deg"], r["best_distance_m"], r["max_aoa_35_deg"], r["apex_35_m"]]
               for r in rows],
              f"Mass and arm length (×{' / ×'.join(f'{f:g}' for f in ex.SENS_FACTORS)}) move the best distance by at "
              f"most {spread:.1f} % while the exit speed "
              f"moves it from {by_speed[0]:.1f} m to {by_speed[-1]:.1f} m" + (
                  ": the robot weathervanes, so a heavier or smaller-winged robot flies at a larger angle of attack "
                  "(column 4) and recovers much of the lift it needs" if weathervanes else "") + f". Figure: {figs}",
              data=rows)
    return rows


def ge_models_section(rep: Report, runs, default_model: str) -> dict[str, Any]:
    """Adds the ground-effect model comparison; returns its numbers."""
    table, data = [], {}
    for a in ex.E4_ANGLES:
        base = ex.metric(runs, ex.ge_run_id("none", a, default_model), "glide_distance_m")
        row = [f"{a}°", base]
        for model in ex.GE_MODELS[1:]:
            d = ex.metric(runs, ex.ge_run_id(model, a, default_model), "glide_distance_m")
            row += [d, ex.gain_pct(d, base)]
            data[f"{model}_{a}"] = dict(distance_m=d, gain_pct=ex.gain_pct(d, base))
        table.append(row)
    rep.plain("ground_effect_models", "Ground effect under each model (wings 90°, 10 m/s)",
              ["discharge", "none (m)", "Wieselsberger (m)", "gain (%)", "Phillips–Hunsaker (m)", "gain (%)"], table,
              "Wieselsberger 1922 is the default: within 8 % of Fink & Lastinger 1961's measured induced-drag ratios "
              "(validation/validation.md), where Phillips & Hunsaker 2013 is up to +17 %; Boschetti et al. 2020, "
              "the paper's source, is not retrievable.", data=data)
    return data



def _g(v: float, nd: int = 5) -> str:
    return "—" if v is None or not math.isfinite(v) else f"{v:.{nd}g}"


def convergence_section(rep: Report, runs, float_fits, params, figs) -> dict[str, Any]:
    """Adds the time-step convergence tables (values, Richardson extrapolate, relative errors);
    returns, per scenario and metric, the values, the extrapolate and the errors.

    float_fits: {dt: (damped period, natural period, damping ratio)} of the float's heave decay.
    """
    dts = list(ex.CONV_DTS)
    default = params.sim.timestep
    i_def = min(range(len(dts)), key=lambda i: abs(dts[i] - default))
    conv: dict[str, dict[str, Any]] = {}
    for kind in ("glide", "mission"):
        conv[kind] = {k: dict(values=[ex.metric(runs, ex.conv_run_id(kind, dt), k) for dt in dts])
                      for k in ex.CONV_METRICS[kind]}
    conv["float"] = {"heave_period_s": dict(values=[float_fits[dt][1] for dt in dts]),
                     "heave_damping_ratio": dict(values=[float_fits[dt][2] for dt in dts])}
    rows, err_rows, bad = [], [], []
    for kind, metrics in conv.items():
        for name, m in metrics.items():
            v = m["values"]
            m["extrapolate"] = x = ex.richardson(v[-1], v[-2])
            m["observed_order"] = ex.observed_order(v)
            m["relative_error"] = err = [abs(a - x) / abs(x) for a in v]
            m["tolerance"] = tol = ex.conv_tolerance(name)
            m["within"] = ok = err[i_def] <= tol
            if not ok:
                bad.append(f"{kind} {name} ({100 * err[i_def]:.2f} % > {100 * tol:g} %)")
            p = m["observed_order"]
            rows.append([kind, name] + [_g(a) for a in v] + [_g(x), "—" if p is None else f"{p:.1f}",
                                                            f"{ok} ({100 * tol:g} %)"])
            err_rows.append([kind, name] + [f"{100 * e:.3f}" for e in err])
    head = [f"{dt * 1e3:g} ms (air {ex.conv_air_step(dt) * 1e3:g}, entry {ex.conv_entry_step(dt) * 1e3:g})" for dt in dts]
    verdict = (f"every metric is within {100 * ex.CONV_TOLERANCE:g} % of its extrapolate at the default "
               f"{default * 1e3:g} ms, the entry's peaks within {100 * ex.CONV_PEAK_TOLERANCE:g} %" if not bad else
               f"NOT within its bound at the default {default * 1e3:g} ms: " + ", ".join(bad))
    rep.plain("convergence", f"Time-step convergence ({params.sim.integrator.upper()}, controllers every "
              f"{params.sim.control_period * 1e3:g} ms)",
              ["scenario", "metric"] + head + ["dt → 0", "observed order", "default within (bound)"],
              rows,
              f"Glide: {ex.CONV_GLIDE_ANGLE:g}° paper-mode; mission: its first hop (exit speed when the hull leaves "
              "the water, glide distance and apex from the exit, touchdown); float: free decay of a "
              f"{1e3 * rigs_perturbation('heave'):g} mm heave displacement (natural period and damping ratio by Prony's "
              "method). Entry peaks (entry_peak_*: the momentum-form entry force, the water's whole load and the CG "
              "acceleration, their largest over the 0.15 s after first contact, read after every physics step): the "
              "step is sim.entry_timestep (a quarter of the near-water step) from the tick before contact to 60 ms "
              "after it; read at step ends of the 2 ms step instead (as the previous water physics did) the 35° glide's peak "
              "acceleration was 15 % low. dt → 0: Richardson extrapolation from the two finest steps with order 1 (it doubles the last "
              "difference: the most conservative order; the surface crossing makes a run first order at worst); "
              "'observed order' from the three finest where their differences are monotone and above round-off. "
              f"Result: {verdict}. Figure: {figs}", data=dict(dts_s=dts, default_s=default, metrics=conv, not_within=bad))
    rep.plain("convergence_errors", "Time-step convergence: relative error against the dt → 0 extrapolate (%)",
              ["scenario", "metric"] + head, err_rows, data=None)
    return dict(metrics=conv, not_within=bad)


def rigs_perturbation(mode: str) -> float:
    """Returns the float rig's displacement of a mode (m or rad)."""
    from . import rigs

    return rigs.FLOAT_PERTURBATION[mode]


TOW_TERMS = (("A11 (surge, kg)", 0, 0), ("A33 (heave, kg)", 1, 1), ("A55 (pitch, kg m²)", 2, 2),
             ("A15 (surge–pitch, kg m)", 0, 2), ("A35 (heave–pitch, kg m)", 1, 2))


def tow_tank_section(rep: Report, tanks, ideal: dict, mass: float, figs) -> dict[str, Any]:
    """Adds the virtual tow tank and the ideal-flow tables; returns their numbers."""
    from . import rigs

    rows, worst = [], 0.0
    for tank in tanks:
        err = tank.relative_errors()
        for label, i, j in TOW_TERMS:
            worst = max(worst, float(err[i, j]))
            rows.append([f"{tank.wings_deg:g}°", label, f"{tank.expected[i, j]:.6g}", f"{tank.measured[i, j]:.6g}",
                         f"{100 * err[i, j]:.4f}"])
    ok = worst <= 0.02
    t0 = tanks[0]
    amp = rigs.TOW_AMPLITUDE
    rep.plain("tow_tank", "Virtual tow tank (under water, drag off, MuJoCo's inverse dynamics)",
              ["wings", "added-mass term", "input: kernel's M_A", "measured", "error (%)"], rows,
              f"The robot (rigid, wings pinned) on a carriage {rigs.TOW_DEPTH:g} m under water, driven through one "
              f"period ({rigs.TOW_PERIOD:g} s) of surge and heave ±{amp['surge'] * 1e3:g} mm and pitch "
              f"±{math.degrees(amp['pitch']):g}° about its origin; the carriage force is `mj_inverse` of the prescribed "
              "motion, which forms M·qacc with MjData.M as the passive hook left it (J'M_A J added and refactored; "
              "`tests/model/test_added_mass_dynamics.py` checks it against J'M_A J·qacc). The component of the force "
              "with added mass minus the same motion's without it, in phase with the acceleration, is the added "
              f"mass (off-diagonal errors relative to √(A_ii A_jj)). Largest error {100 * worst:.4f} % — "
              f"{'within' if ok else 'OUTSIDE'} the 2 % bound; the rest is the motion's second-order "
              f"terms. In heave {t0.measured[1, 1]:.3f} kg of water moves with the {mass:.3f} kg robot "
              f"({t0.measured[1, 1] / mass:.1f}× its mass; wings open: {tanks[-1].measured[1, 1] / mass:.1f}×). "
              f"Figure: {figs}",
              data=dict(tanks=[dict(wings_deg=t.wings_deg, measured=t.measured, expected=t.expected,
                                    relative_error=t.relative_errors()) for t in tanks], worst=worst, within=ok))
    irows, idata = [], {}
    for label, rec in ideal.items():
        d = rec.drift()
        idata[label] = d
        irows.append([label, f"{100 * d['energy_end']:+.2e}", f"{100 * d['energy_max']:+.2e}",
                      f"{100 * d['linear']:.2e}", f"{100 * d['angular']:.2e}"])
    rep.plain("ideal_flow", "Ideal flow: body + fluid energy and impulse over 2 s (5 m deep, gravity and drag off, "
              "thrown at (3, 0, 0.6) m/s pitching 1.5 rad/s)",
              ["robot, integrator", "energy change (%)", "largest rise (%)", "linear impulse drift (%)",
               "angular impulse drift (%)"], irows,
              "Energy: ½ qvel'M qvel with M holding J'M_A J (plus the hinge springs' energy for the hinged robot); "
              "impulse: rows of M·qvel (world-frame linear; body-frame angular about the origin turned to the world "
              "and carried to its origin). Kirchhoff's equations conserve both for a rigid body in a constant M_A; "
              "for the hinged robot the fluid's kinetic energy ½ νᵀM_A(k)ν is in the Lagrangian with the wing "
              "angles k (dT/dk on the hinges, −(dM_A/dk)k̇ν on the body, both ways), so its flapping "
              "conserves them too (validate's ideal_flow_hinged). Folded and thrown at 3 m/s, dT/dk drives the "
              "wings onto their 0°/90° stops, whose soft limits (solreflimit) take energy. Euler treats the "
              "Coriolis–centripetal load explicitly: its error is first order in the step.", data=idata)
    return dict(worst_relative_error=worst, within_2pct=ok, ideal_flow=idata)


def float_section(rep: Report, analysis, fits: dict, rigid_fits: dict, figs) -> dict[str, Any]:
    """Adds the float's natural periods against the analytic ones; returns the numbers."""
    units = {"heave": ("N/m", "kg"), "roll": ("N m/rad", "kg m²"), "pitch": ("N m/rad", "kg m²")}
    rows, out = [], {}
    for mode in ("heave", "roll", "pitch"):
        T, Tc = analysis.period[mode], analysis.coupled_period[mode]
        _, Tn, zeta = fits[mode]
        _, Tr, _ = rigid_fits[mode]
        err, err_r = Tn / T - 1.0, Tr / Tc - 1.0
        out[mode] = dict(stiffness=analysis.stiffness[mode], inertia=analysis.inertia[mode], added=analysis.added[mode],
                         analytic_s=T, coupled_s=Tc, simulated_s=Tn, damping_ratio=zeta, error=err,
                         rigid_ideal_s=Tr, rigid_error=err_r)
        ku, iu = units[mode]
        rows.append([mode, f"{analysis.stiffness[mode]:.4g} {ku}", f"{analysis.inertia[mode]:.4g} {iu}",
                     f"{analysis.added[mode]:.4g} {iu}", f"{T:.4f}", f"{Tn:.4f}", f"{100 * err:+.2f}", f"{zeta:.3f}",
                     f"{Tc:.4f}", f"{Tr:.4f}", f"{100 * err_r:+.3f}"])
    worst = max(abs(v["error"]) for v in out.values())
    roll = out["roll"]
    rep.plain("float_periods", "Float: natural periods against T = 2π √((I + A)/K)",
              ["motion", "K (hydrostatics)", "I (rigid body, about the CG)", "A (kernel's M_A)", "analytic T (s)",
               "simulated T (s)", "error (%)", "damping ratio", "coupled 6-dof T (s)", "rigid, ideal flow T (s)",
               "error (%)"], rows,
              f"K from finite differences of the strip hydrostatics' restoring force and moment about the CG "
              f"(GM = K_roll/(m g) = {1e3 * analysis.gm_roll_m:.3f} mm, GM_L = {1e3 * analysis.gm_pitch_m:.1f} mm); I "
              "from MuJoCo's mass matrix, A from the kernel's M_A at the equilibrium, both moved to the CG. Simulated: "
              "free decay from a small displacement (heave "
              f"{1e3 * rigs_perturbation('heave'):g} mm, roll {math.degrees(rigs_perturbation('roll')):g}°, pitch "
              f"{math.degrees(rigs_perturbation('pitch')):g}°), natural period and damping by Prony's method: largest "
              f"error {100 * worst:.1f} % ({'within' if worst <= 0.05 else 'OUTSIDE'} the 5 % bound). "
              "The water is most of the inertia (A/I: "
              + ", ".join(f"{m} {out[m]['added'] / out[m]['inertia']:.1f}" for m in out)
              + f"). The robot rolls {100 * roll['error']:+.1f} % slower than the rigid-body formula says: its folded "
              "wings swing on their compliant hinges as gravity tilts in the body frame and move the CG toward the low "
              f"side, a smaller effective GM — the same float made rigid and without damping rings at "
              f"{roll['rigid_ideal_s']:.4f} s, {100 * roll['rigid_error']:+.3f} % off the coupled linear model "
              f"({roll['coupled_s']:.4f} s; sway, surge and yaw free). Figure: {figs}",
              data=dict(modes=out, gm_roll_m=analysis.gm_roll_m, gm_pitch_m=analysis.gm_pitch_m, worst_error=worst))
    return dict(modes=out, worst_error=worst)


def e3_fold_section(rep: Report, runs, params, e3: dict, figs) -> list[dict[str, Any]]:
    """Adds E3 with the fold time as a variable; returns its rows."""
    rows = []
    v = params.actuator.full_volume
    for tf, rid in [(t, ex.e3_fold_run_id(t)) for t in ex.E3_FOLD_TIMES] + [(v / params.actuator.max_flow, "E3_fold")]:
        r = runs[rid]
        fold_t = ex.event_time(r, "fold")
        rows.append(dict(run_id=rid, syringe_s=tf, max_flow_ml_s=v / tf,
                         wing_fold_s=ex.wing_fold_time(r, fold_t) if fold_t is not None else float("nan"),
                         post_apex_m=ex.metric(runs, rid, "post_apex_distance_m")))
    bal, opn = e3["ballistic_from_apex_m"], e3["post_apex_open_m"]
    inst = rows[0]["post_apex_m"]
    post = [r["post_apex_m"] for r in rows]
    between = all(bal <= d <= opn for d in post)
    rising = all(b > a for a, b in zip(post, post[1:]))
    rep.plain("E3_fold_time", "E3 with the fold time as a variable (fold at the apex, 15°, 10 m/s)",
              ["syringe emptying (s)", "actuator.max_flow (mL/s)", "wings 90° → 9° (s)", "distance after the apex (m)",
               "vs ballistic", "vs wings open"],
              [[f"{r['syringe_s']:g}", f"{r['max_flow_ml_s']:.4g}", f"{r['wing_fold_s']:.3f}", f"{r['post_apex_m']:.3f}",
                f"{100 * (r['post_apex_m'] / bal - 1):+.1f} %", f"{100 * (r['post_apex_m'] / opn - 1):+.1f} %"] for r in rows],
              f"Ballistic bound from the apex: vacuum range from {e3['apex_m']:.3f} m at {e3['vx_at_apex_mps']:.2f} m/s back "
              f"to the start height, {bal:.2f} m; wings staying open: {opn:.2f} m; the paper: "
              f"{ex.PAPER['E3_post_apex_fold_m']:g} m. Even an instant syringe ({rows[0]['syringe_s'] * 1e3:g} ms) leaves "
              f"{inst:.2f} m: the wings' own spring-back takes {rows[0]['wing_fold_s']:.2f} s (compliant hinge and the "
              "arm's inertia) and the folded body still lifts a little. "
              + ("Every fold time lies between the ballistic bound and the open wings, and the distance grows with "
                 "the fold time" + (f": {ex.PAPER['E3_post_apex_fold_m']:g} m after the apex is out of reach at this "
                                    "apex speed" if bal > ex.PAPER["E3_post_apex_fold_m"] else "")
                 if between and rising else
                 "The distances do NOT all lie between the ballistic bound and the open wings in fold-time order: "
                 "see the table") + f". Figure: {figs}",
              data=dict(rows=rows, ballistic_from_apex_m=bal, open_m=opn))
    return rows


def moved_section(rep: Report, results: dict, runs, params, table) -> dict[str, Any]:
    """Adds the table of what moved against the previous physics (experiments.PREVIOUS) and why."""
    from ..physics import constants as K
    from ..physics import hydrodynamics as hyd
    from ..physics import layout as L
    from ..physics.loads import RobotConstants
    from . import rigs

    P, FINE = ex.PREVIOUS, ex.PREVIOUS_MISSION_FINE
    dx = rigs.open_wing_cg_shift(params)
    sm = aero_summary(table)["static_margin"]
    sm_old = sm + dx / params.aero.c_ref
    e1, e2, e3, e4, mis = (results[k] for k in ("E1", "E2", "E3", "E4", "mission"))
    aoa35 = ex.metric(runs, "E1_35", "max_aoa_deg")
    cg_why = (f"aero moments now about the true CG, {1e3 * dx:.2f} mm ahead of the folded-wing CG with the wings open: "
              f"the previous static margin was {100 * sm_old:.1f} % instead of the table's {100 * sm:.0f} %, so the "
              f"robot trims higher now (max α at 35°: {P['E1_max_aoa_35_deg']:g}° → {aoa35:.1f}°)")
    # the hull's axial drag at the exit speed, now and before
    C = K.build_constants(params, RobotConstants(params.robot.mass, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    v = mis["exit_speed_mps"]
    rho = params.environment.water_density
    d_new = -hyd.hull_axial_drag(rho, C[L.C_NU_WATER], v, C[L.C_HULL_LEN], C[L.C_HULL_SWET], C[L.C_HULL_FF])
    d_old = 0.5 * rho * 0.08 * math.pi * C[L.C_HULL_W] * C[L.C_HULL_H] * v * v
    r_m = runs["mission"]
    t_exit = ex.event_time(r_m, "exit")
    gamma = ex.path_angle_at(r_m, t_exit) if t_exit is not None else float("nan")
    conv = results.get("convergence", {}).get("metrics", {}).get("mission", {})
    hop_err = conv.get("glide_distance_m", {}).get("relative_error")
    i_def = min(range(len(ex.CONV_DTS)), key=lambda i: abs(ex.CONV_DTS[i] - params.sim.timestep))
    fine, coarse = ex.PREVIOUS_MISSION_DT[0.000125], ex.PREVIOUS_MISSION_DT[0.00025]
    old_x = ex.richardson(fine, coarse)
    rows = [
        ["E1 best angle (deg)", P["E1_best_angle_deg"], e1["best_angle_deg"], cg_why],
        ["E1 best distance (m)", P["E1_best_distance_m"], e1["best_distance_m"], "the same: closer to max L/D"],
        ["E1 apex at 50° (m)", P["E1_apex_50_m"], e1["apex_m"][ex.E1_ANGLES.index(50)], "the same"],
        ["E2 wings folded, 0° (m)", P["E2_distance_0_m"], e2["distance_m"][0],
         "wings folded: the CG is where the moments were taken before — nothing to move"],
        ["E2 wings open, 90° (m)", P["E2_distance_90_m"], e2["distance_m"][-1], "moments about the true CG (above)"],
        ["E2 gain (%)", P["E2_gain_pct"], e2["gain_pct"], "only the open-wing glide moved"],
        ["E3 after the apex, folded (m)", P["E3_post_apex_fold_m"], e3["post_apex_fold_m"],
         "open until the apex and while folding: moments about the true CG"],
        ["E3 after the apex, open (m)", P["E3_post_apex_open_m"], e3["post_apex_open_m"], "moments about the true CG"],
        ["E4 gain at 10° (%)", P["E4_10_gain_pct"], e4["10"]["gain_pct"],
         "higher trim α: more lift and induced drag for the ground effect to act on"],
        ["E4 gain at 15° (%)", P["E4_15_gain_pct"], e4["15"]["gain_pct"], "the same"],
        ["E4 gain at 30° (%)", P["E4_30_gain_pct"], e4["30"]["gain_pct"], "the same"],
        ["mission exit speed (m/s)", P["mission_exit_speed_mps"], v,
         f"{FINE['exit_speed_mps'] - P['mission_exit_speed_mps']:+.2f} m/s of it was the previous code's own "
         f"time-step error ({FINE['exit_speed_mps']:g} m/s at 0.125 ms); the hull's axial drag at {v:.2f} m/s is "
         f"nearly unchanged (ITTC-57 friction × Hoerner form factor on the wetted area {d_new:.2f} N, was C_D 0.08 "
         f"on the frontal area {d_old:.2f} N); the remaining {v - FINE['exit_speed_mps']:+.2f} m/s comes with the "
         "new exit (added mass as inertia, the speed-scheduled pitch control), not separated here"],
        ["mission first hop (m)", P["mission_glide_distance_m"], mis["glide_distance_m"],
         f"the previous value was first order in dt ({fine:g} m at 0.125 ms, dt → 0 ≈ {old_x:.2f} m) — now "
         + (f"{100 * hop_err[i_def]:.3f} % from its limit at {params.sim.timestep * 1e3:g} ms" if hop_err else "converged")
         + f"; steeper exit ({FINE['exit_path_deg']:g}° → {gamma:.1f}° flight path) and the hop flown at higher α "
           f"(max {FINE['max_aoa_deg']:g}° → {ex.metric(runs, 'mission', 'max_aoa_deg'):.1f}°, moments about the true CG)"],
        ["mission apex (m)", P["mission_apex_m"], ex.metric(runs, "mission", "apex_height_m"), "the steeper exit"],
    ]
    table_rows = [[q, f"{a:.2f}", f"{b:.2f}", f"{b - a:+.2f} ({100 * (b - a) / abs(a):+.0f} %)" if a else f"{b - a:+.2f}", w]
                  for q, a, b, w in rows]
    rep.plain("moved", "What moved with the water physics, and why",
              ["quantity", "before", "now", "change", "why"], table_rows,
              "Before: the first water model (Euler at 0.5 ms, aerodynamic moments about the "
              "folded-wing CG, added mass as a scaled net force, hull axial drag C_D 0.08 on the frontal area); its "
              "numbers as it reported them, its mission also re-run at 0.125 ms. Now: RK4 at "
              f"{params.sim.timestep * 1e3:g} ms, moments about the instantaneous CG, added mass in MuJoCo's mass matrix "
              "with its Coriolis–centripetal and entry loads, ITTC-57 hull friction. No result was tuned toward the "
              "paper.", data=dict(rows=[dict(quantity=q, before=a, now=b, why=w) for q, a, b, w in rows],
                                  cg_shift_m=dx, static_margin=sm, previous_static_margin=sm_old,
                                  hull_drag_now_n=d_new, hull_drag_before_n=d_old, exit_path_deg=gamma))
    return dict(cg_shift_m=dx, static_margin=sm, previous_static_margin=sm_old)


def _entry_peak(runs, rid: str):
    """Returns (water load N, acceleration m/s^2) of a run's first entry_peak event, or (nan, nan)."""
    import re

    r = runs.get(rid)
    ev = [e for e in (r.summary.get("events", []) if r is not None else []) if e["name"] == "entry_peak"]
    # (the event also says when each peak came: "... N water load at T s, ... m/s^2"; the previous
    # water physics' events did not)
    m = re.search(r"([\d.]+) N water load(?: at [\d.]+ s)?, ([\d.]+) m/s\^2", ev[0]["text"]) if ev else None
    return (float(m.group(1)), float(m.group(2))) if m else (float("nan"), float("nan"))


def moved_bem_section(rep: Report, results: dict, runs) -> dict[str, Any]:
    """Adds what moved with the plates, radiation and diffraction from BEM against the previous
    water physics (strip plates, assumed radiation damping: experiments.PREVIOUS_STRIP_WATER) and why."""
    from ..physics import bem

    P = ex.PREVIOUS_STRIP_WATER
    fp = results["float_periods"]["modes"]
    modes = bem.modes()
    e1, e2, e3, e4, mis = (results[k] for k in ("E1", "E2", "E3", "E4", "mission"))
    ml, ma = _entry_peak(runs, "mission")
    el, ea = _entry_peak(runs, "E1_35")
    fa = lambda m, k: fp[m][k]  # noqa: E731
    from ..physics import fins as fn
    from ..physics import geometry as geo
    from ..physics.hull import lamb_coefficients, make_hull_strips

    rho = bem.load()["provenance"]["rho_kg_m3"]
    stacks = bem.wings_increment(geo.WING_ARM_LENGTH, [0.0])[0][2, 2]
    stacks_dnv = 2.0 * rho * fn.make_wing_fin(1, 0.0).added_volume
    st = make_hull_strips()
    k1_bem, k1_lamb = bem.hull_axial_factor(geo.hull_volume()), lamb_coefficients(st.fineness)[0]
    # the mission's swim: the wings' opening under water, its re-entry speed, and dT/dk at the climb from
    # BEM's pair rows (pure surge: 1/2 u^2 of each wing's half of dA11/dk)
    import re

    r_m = runs["mission"]
    t_open = ex.event_time(r_m, "wings_open")
    t_climb = ex.event_time(r_m, "climb")
    swim = r_m.t < (t_open if t_open is not None else -1.0)
    w_swim = float(np.max(r_m.wing_deg[swim])) if np.any(swim) else float("nan")
    re_ev = [e["text"] for e in r_m.summary.get("events", []) if e["name"] == "re-entry"]
    m_re = re.search(r"at ([\d.]+) m/s", re_ev[0]) if re_ev else None
    v_re = float(m_re.group(1)) if m_re else float("nan")
    if t_climb is not None and len(r_m.t):
        k_swim = float(np.interp(t_climb, r_m.t, r_m.wing_deg))
        u_swim = float(np.interp(t_climb, r_m.t, r_m.speed))
    else:
        k_swim = u_swim = float("nan")
    from ..physics import soft_actuator as sa

    import dataclasses

    K_hinge = next(f.default for f in dataclasses.fields(sa.SoftActuatorParams)  # (no parameter sets it)
                   if f.name == "hinge_stiffness_nm_per_rad")
    if math.isfinite(k_swim):
        da = bem.wings_increment(geo.WING_ARM_LENGTH, [k_swim - 0.5, k_swim + 0.5])
        q_swim = 0.5 * u_swim * u_swim * 0.5 * float(da[1][0, 0] - da[0][0, 0]) / math.radians(1.0)
    else:
        q_swim = float("nan")
    I_roll, A_roll = fa("roll", "inertia"), fa("roll", "added")
    roll_scaled = P["float_roll_damping"] * math.sqrt((I_roll + P["float_roll_added_kgm2"]) / (I_roll + A_roll))
    plates = (f"the plates' added mass is BEM's (the two folded wing stacks carry {1e3 * stacks:.0f} g in heave, the "
              f"DNV strips gave them {1e3 * stacks_dnv:.0f} g)")
    rows = [
        ["float heave period (s)", P["float_heave_period_s"], fa("heave", "simulated_s"),
         f"{plates}; at the float the kernel takes BEM's A(ω_n) (the hull's Wagner factor is high there: "
         f"docs/physics.md): heave added "
         f"mass {P['float_heave_added_kg']:.3f} → {fa('heave', 'added'):.3f} kg; BEM's own period "
         f"{modes['heave']['period_s']:.3f} s"],
        ["float roll period (s)", P["float_roll_period_s"], fa("roll", "simulated_s"),
         f"roll added inertia {1e3 * P['float_roll_added_kgm2']:.2f} → {1e3 * fa('roll', 'added'):.2f} g m² (the DNV "
         f"strips' roll of the folded stacks); BEM's period {modes['roll']['period_s']:.3f} s (the hinged robot "
         "rolls slower: its folded wings swing on their hinges)"],
        ["float pitch period (s)", P["float_pitch_period_s"], fa("pitch", "simulated_s"),
         f"pitch added inertia {1e3 * P['float_pitch_added_kgm2']:.2f} → {1e3 * fa('pitch', 'added'):.2f} g m²; "
         f"BEM's period {modes['pitch']['period_s']:.3f} s"],
        ["float heave damping ratio", P["float_heave_damping"], fa("heave", "damping_ratio"),
         f"BEM's radiation (ζ = {modes['heave']['damping_ratio']:.4f}) replaces the assumed 0.15; the rest is "
         "viscous drag"],
        ["float pitch damping ratio", P["float_pitch_damping"], fa("pitch", "damping_ratio"),
         f"the same (BEM ζ = {modes['pitch']['damping_ratio']:.5f})"],
        ["float roll damping ratio", P["float_roll_damping"], fa("roll", "damping_ratio"),
         f"BEM's roll radiation is nil (ζ = {modes['roll']['damping_ratio']:.1e}): the roll is damped by drag and the "
         "hinges' dampers, as before, now on less inertia; the previous ratio scaled by √((I + A_before)/(I + A_now)) "
         f"for the same dissipation gives {roll_scaled:.4f}"],
        ["E1 best distance (m)", P["E1_best_distance_m"], e1["best_distance_m"],
         "unchanged: the paper-mode glide is launched in the air and its distance ends at its start height, "
         "before it meets the water"],
        ["E2 wings open, 90° (m)", P["E2_distance_90_m"], e2["distance_m"][-1], "the same"],
        ["E3 after the apex, folded (m)", P["E3_post_apex_fold_m"], e3["post_apex_fold_m"], "in the air: the same"],
        ["E3 after the apex, open (m)", P["E3_post_apex_open_m"], e3["post_apex_open_m"], "in the air: the same"],
        ["E4 gain at 10° (%)", P["E4_10_gain_pct"], e4["10"]["gain_pct"], "in the air: the same"],
        ["mission wing opening under water (deg, largest before the exit's opening)", P["mission_swim_wing_max_deg"],
         w_swim,
         "the shape change in the Lagrangian: the folded wings (spring at rest 0°, K = "
         f"{K_hinge:.3g} N m/rad) are drawn open by dT/dk = ½ νᵀ (∂M_A/∂k) ν, at the swim mostly ¼ u² ∂A11/∂k per "
         f"wing (BEM's pair rows): {q_swim:.3f} N m at {u_swim:.2f} m/s and {k_swim:.1f}° (at the climb), against "
         f"the spring's {K_hinge * math.radians(k_swim):.4f} N m there; an ideal-flow load (the plates' edge suction), "
         "not tuned (docs/physics.md, Added mass)"],
        ["mission exit speed (m/s)", P["mission_exit_speed_mps"], mis["exit_speed_mps"],
         "mostly the wings drawn open under water (above: more surge added mass and drag on the swim and the "
         f"climb); the hull's axial added mass is BEM's (k1 {k1_bem:.4f}, Lamb's {k1_lamb:.4f}), the folded stacks' "
         f"heave {stacks / stacks_dnv:.2f}x the strips'"],
        ["mission first hop (m)", P["mission_glide_distance_m"], mis["glide_distance_m"],
         "the slower exit above, the hop flown at higher α"],
        ["mission apex (m)", P["mission_apex_m"], ex.metric(runs, "mission", "apex_height_m"), "the slower exit above"],
        ["mission hop-1 re-entry speed (m/s)", P["mission_reentry_speed_mps"], v_re, "the shorter, slower hop"],
        ["mission entry peak water load (N)", P["mission_entry_load_N"], ml,
         f"before: read at 2 ms step ends ({P['mission_entry_load_fine_N']:g} N with every near-water step at 0.5 ms); "
         "now read after every 0.5 ms step through the entry (converged: the convergence section). It falls with "
         "the slower re-entry (the peak goes as the speed squared); from one same state 60 ms before contact the "
         "previous water physics and this one give peaks within a few per cent (the plates' BEM rows; the hull's "
         "axial k1 and 3-D term and the shape-change terms each move it by under 0.5 %: the wings have only just "
         "begun to fold at the peak). The +53 % "
         "seen on the way (BEM without the shape-change terms) was that hop's entry state (a faster nose-down "
         "pitch at contact), not the entry model"],
        ["mission entry peak acceleration (m/s²)", P["mission_entry_accel_mps2"], ma,
         f"the same ({P['mission_entry_accel_fine_mps2']:g} m/s² at 0.5 ms before)"],
        ["35° glide entry peak water load (N)", P["E1_35_entry_load_N"], el,
         f"the same entry state (the glide is in the air until it): {P['E1_35_entry_load_fine_N']:g} N before with "
         "0.5 ms steps, so the entry model itself moved it by "
         f"{100 * (el / P['E1_35_entry_load_fine_N'] - 1):+.1f} % (the wings' and plates' BEM rows against the DNV "
         "strips); the rest is the converged reading"],
        ["35° glide entry peak acceleration (m/s²)", P["E1_35_entry_accel_mps2"], ea,
         f"the same: {P['E1_35_entry_accel_fine_mps2']:g} m/s² before with 0.5 ms steps "
         f"({100 * (ea / P['E1_35_entry_accel_fine_mps2'] - 1):+.1f} %)"],
    ]

    def fmt(a, b):
        if not (math.isfinite(a) and math.isfinite(b)):
            return "-"
        return f"{b - a:+.4g} ({100 * (b - a) / abs(a):+.1f} %)" if a else f"{b - a:+.4g}"
    table_rows = [[q, f"{a:.4g}", f"{b:.4g}", fmt(a, b), w] for q, a, b, w in rows]
    rep.plain("moved_bem", "What moved with the plates, radiation and diffraction from BEM, and why",
              ["quantity", "before", "now", "change", "why"], table_rows,
              "Before: the previous water physics (`flyfish-mj reproduce --no-mcap --workers 2` on the same machine; "
              "the swim's wing opening, the re-entry speed and the peaks at 0.5 ms from `flyfish-mj simulate`): the plates' "
              "added mass from DNV-RP-H103 strips, radiation damping an assumed heave damping ratio of 0.15, wave "
              "excitation from the strips only. Now: docs/physics.md, *Boundary-element hydrodynamics*; "
              "`flyfish-mj validate` holds the added mass, the float's periods and its RAOs to the BEM solution "
              "(added_mass_bem, float_periods_bem, rao_bem). No result was tuned toward the paper.",
              data=dict(rows=[dict(quantity=q, before=a, now=b, why=w) for q, a, b, w in rows]))
    return dict(rows=[dict(quantity=q, before=a, now=b) for q, a, b, _ in rows])


def moved_entry_section(rep: Report, runs) -> dict[str, Any]:
    """Adds what moved with MLM's share of the hull's entry force (added_mass.entry_tables: the
    Modified Logvinovich Model instead of Wagner's momentum form alone) and why."""
    keys = ("entry_peak_force_n", "entry_peak_water_load_n", "entry_peak_accel_mps2")
    names = ("entry force (N)", "water load (N)", "CG acceleration (m/s²)")
    why = ("the hull's part of the entry load is now MLM's share κ of Wagner's momentum form (κ 0.92 at first "
           "contact falling to its floor ½ by ζ ≈ 0.19 on the hull's ellipse), so the hull slows the robot less "
           "while it wets; the peak itself is mostly the wings' and fins' plates (their momentum form is "
           "unchanged), which the robot then meets a little faster — so the peaks move little or up, not down "
           "(docs/physics.md, Added mass: the hull's own part of the peak)")
    rows = []
    for rid, before in ex.PREVIOUS_WAGNER_ENTRY.items():
        if rid not in runs:
            continue
        for k, name, b in zip(keys, names, before):
            rows.append([f"{rid} {name}", b, ex.metric(runs, rid, k), why if not rows else "the same"])
    table_rows = [[q, f"{a:.2f}", f"{b:.2f}", f"{b - a:+.2f} ({100 * (b - a) / abs(a):+.1f} %)", w]
                  for q, a, b, w in rows]
    rep.plain("moved_entry", "What moved with MLM's entry force, and why",
              ["quantity", "before", "now", "change", "why"], table_rows,
              "Before: Wagner's momentum-form entry load on the hull strips (the previous water physics). Now: the "
              "same load times κ(ζ) = F_MLM / F_Wagner (Korobkin 2004's Modified Logvinovich Model, κ ≥ ½; "
              "docs/physics.md, *The entry force: MLM's share κ*), `flyfish-mj validate`'s wedge_drop holding "
              "it to Zhao et al.'s drop. Nothing else changed. No result was tuned toward the paper.",
              data=dict(rows=[dict(quantity=q, before=a, now=b) for q, a, b, _ in rows]))
    return dict(rows=[dict(quantity=q, before=a, now=b) for q, a, b, _ in rows])


def header(params, elapsed: float, workers: int, table) -> str:
    """Returns the report's opening section."""
    from ..sim.model import load_model, robot_mass

    model = load_model(params)
    a = aero_summary(table)
    sim = params.sim
    return f"""# flyfish_mj — reproduction of Xiong et al. 2023, "Bionic Collapsible Wings in Aquatic-aerial Robot"

Generated by `flyfish-mj reproduce` (flyfish_mj {__version__}, MuJoCo {mujoco.__version__}, Python
{platform.python_version()}, {platform.machine()}), {workers} worker(s), {elapsed:.1f} s. Every number below comes
from running the simulator; `results.json` holds them all, `runs/` one MCAP per run.

**Parameters that matter** (all in `flyfish-mj params`, with units and sources): mass
{robot_mass(model) * 1000:.0f} g; wing arm {params.robot.wing_arm_length * 1000:.0f} mm (S1(90°) =
{0.5 * params.robot.wing_arm_length ** 2 * math.pi / 2 * 1e4:.0f} cm² per wing, reference area
{params.aero.s_ref:.4f} m², chord {params.aero.c_ref} m); from the aerodynamic table: CL levels off at {a['cl_max']:.2f},
L/D max {a['ld_max']:.2f} at {a['ld_alpha_deg']:g}°, CD_min {a['cd_min']:.3f} at {a['cd_min_alpha_deg']:g}°; CM_α =
{a['cm_alpha']:.2f} /rad ({100 * a['static_margin']:.0f} % static margin, assumed), pitch damping C_mq =
{params.aero.pitch_damping}; air {params.environment.air_density} kg/m³, water {params.environment.water_density} kg/m³,
g = {params.environment.gravity} m/s²; {sim.integrator.upper()} at {sim.timestep * 1000:g} ms, controllers every
{sim.control_period * 1000:g} ms, fluid kernel `{sim.kernel}`. **Ground-effect model:** `{params.ground_effect.model}`.

Paper-mode start (E1–E4): the robot at the exit instant, pitched at the discharge angle with its lowest point at the
surface, moving along its body axis, motor off, wings at the given opening. Glide distance: horizontal CG travel until
the CG comes back down to its start height. Verdicts: *{REPRODUCED}* (within the row's tolerance: 10 % on most rows, 1–25 % on others, each in `studies/reproduce.py`),
*{TREND}*, *{NOT}*; where we differ, the last column says why in one line.
"""


def run_reproduce(out_dir: Path, workers: int | None, mcap: bool, params=None, stream=sys.stdout) -> dict[str, Any]:
    """Runs everything, writes the outputs into out_dir; returns results.json's content."""
    from tqdm import tqdm

    from ..physics import aero_tables as aero
    from . import rigs
    from . import plots
    from ..params import Params

    t0 = time.perf_counter()
    params = params or Params()
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create output folder {out_dir}: {exc.strerror}") from None
    if not os.access(out_dir, os.W_OK):
        raise ConfigError(f"output folder {out_dir} is not writable")
    mcap_dir = None
    if mcap:
        mcap_dir = out_dir / "runs"
        mcap_dir.mkdir(exist_ok=True)
    workers = workers or os.cpu_count() or 1
    rep = Report(stream)
    from . import sea
    wave_specs = sea.run_specs()
    logged_waves = sea.logged_specs(wave_specs)
    specs = ex.paper_runs() + ex.e3_fold_runs(params) + ex.extra_runs(params) + ex.convergence_runs(params)
    specs += wave_specs
    # wind tunnel, actuator bench; two tow tanks, ideal flow, three float modes, float convergence, report; waves
    n_rigs = 2 + 2 + 1 + 3 + 1 + 1 + 1
    bar = tqdm(total=len(specs) + n_rigs, desc="reproduce", unit="run", file=sys.stderr, leave=False)
    runs: dict[str, ex.RunOutput] = {}

    def tick(r):
        bar.update(1)

    table = aero.load_aero_table(params.aero.table or None)
    # the waves section's runs join two of these batches (no pool of their own): its glides from a crest,
    # still water and a trough with the logged E1, the rest with the unlogged convergence repeats
    groups = [("E1", [s for s in specs if s.run_id.startswith("E1_")] + logged_waves),
              ("E2", [s for s in specs if s.run_id.startswith(("E2_", "E3_", "E3F_"))]),
              ("E4", [s for s in specs if s.run_id.startswith("E4_")]),
              ("rest", [s for s in specs if s.run_id.startswith(("S_", "GE_", "mission"))]),
              ("convergence", [s for s in specs if s.run_id.startswith("C_")]
               + [s for s in wave_specs if s not in logged_waves])]
    results: dict[str, Any] = {}
    moved_at = 0
    with batch.shared_pool(workers):  # the batches' workers start once
        for name, group in groups:
            # the convergence runs repeat the 35° glide and the mission at other steps: no MCAP of their own
            runs.update(ex.run_all(group, params, workers, None if name == "convergence" else mcap_dir, tick))
            if name == "E1":
                results["E1"] = e1_section(rep, runs, ", ".join(p.name for p in plots.e1_figures(
                    runs, ex.E1_ANGLES, out_dir, ex.PAPER)))
            elif name == "E2":
                results["E2"] = e2_section(rep, runs, plots.e2_figure(runs, ex.E2_OPENINGS, out_dir, ex.PAPER).name,
                                           params, table)
                results["E3"] = e3_section(rep, runs, plots.e3_figure(runs["E2_90"], runs["E3_fold"], out_dir,
                                                                       ex.PAPER).name, params, table)
                rows = e3_fold_section(rep, runs, params, results["E3"], "e3_fold_time.png")
                plots.e3_fold_time_figure(rows, results["E3"]["ballistic_from_apex_m"], results["E3"]["post_apex_open_m"],
                                          ex.PAPER["E3_post_apex_fold_m"], out_dir)
                results["E3_fold_time"] = rows
            elif name == "E4":
                results["E4"] = e4_section(rep, runs, plots.e4_figure(runs, ex.E4_ANGLES, out_dir, ex.PAPER).name,
                                           params, table)
                moved_at = len(rep.sections)
            elif name == "rest":
                tunnel = rigs.wind_tunnel(params)
                bar.update(1)
                results["wind_tunnel"] = tunnel_section(rep, tunnel, plots.coefficients_figure(table, tunnel, out_dir).name)
                bench = rigs.actuator_bench(params)
                bar.update(1)
                results["actuator"] = actuator_section(rep, bench, plots.actuator_figure(bench, out_dir).name, params)
                results["mission"] = mission_section(rep, runs["mission"], plots.mission_figure(runs["mission"], out_dir).name,
                                                     params)
                sens = sensitivity_section(rep, runs, params, "sensitivity.png")
                plots.sensitivity_figure(sens, out_dir)
                results["sensitivity"] = sens
                results["ground_effect_models"] = ge_models_section(rep, runs, params.ground_effect.model)
    # the water rigs, in this process (each a few hundred ms)
    bar.set_postfix_str("water rigs")
    tanks = []
    for w in (0.0, 90.0):
        tanks.append(rigs.tow_tank(params, w))
        bar.update(1)
    ideal = {}
    flap = rigs.IDEAL_FLAP
    for label, integ, dt, rigid, kw in (("rigid, RK4 2 ms", "rk4", params.sim.timestep, True, {}),
                                        ("rigid, wings open 90°, RK4 2 ms", "rk4", params.sim.timestep, True,
                                         {"wings_deg": 90.0}),
                                        (f"hinged, wings flapping about {flap['wings_deg']:g}° (thrown at "
                                         f"{flap['velocity']} m/s, pitching {flap['rate'][1]:g} rad/s), hinge dampers "
                                         "off, RK4 2 ms", "rk4", params.sim.timestep, False, flap),
                                        ("hinged wings and fins folded, RK4 2 ms (driven onto their stops)", "rk4",
                                         params.sim.timestep, False, {}),
                                        ("rigid, Euler 0.5 ms", "euler", 0.0005, True, {}),
                                        ("rigid, Euler 0.25 ms", "euler", 0.00025, True, {})):
        pi = params.replace(**{"sim.integrator": integ, "sim.timestep": dt})
        label = label.replace("2 ms", f"{params.sim.timestep * 1e3:g} ms")
        ideal[label] = rigs.ideal_flow(pi, rigid=rigid, **kw)
    bar.update(1)
    fa = rigs.float_analysis(params)
    results["tow_tank"] = tow_tank_section(rep, tanks, ideal, fa.mass, plots.tow_tank_figure(tanks, ideal, out_dir).name)
    decays, fits, rigid_fits = {}, {}, {}
    ideal_params = params.replace(**{"hydro.enabled": False})
    for mode in rigs.FLOAT_MODES:
        t, y = rigs.float_decay(params, mode)
        fits[mode] = ex.fit_decay(t, y, fa.period[mode])
        decays[mode] = (t, y, fits[mode])
        t, y = rigs.float_decay(ideal_params, mode, rigid=True)
        rigid_fits[mode] = ex.fit_decay(t, y, fa.coupled_period[mode])
        bar.update(1)
    results["float_periods"] = float_section(rep, fa, fits, rigid_fits, plots.float_figure(decays, fa, out_dir).name)
    float_conv = {}
    for dt in ex.CONV_DTS:
        t, y = rigs.float_decay(params.replace(**{"sim.timestep": dt}), "heave", duration=FLOAT_CONV_S)
        float_conv[dt] = ex.fit_decay(t, y, fa.period["heave"])
    bar.update(1)
    conv = convergence_section(rep, runs, float_conv, params, "convergence.png")
    plots.convergence_figure(conv["metrics"], ex.CONV_DTS, params.sim.timestep, ex.CONV_TOLERANCE, out_dir)
    results["convergence"] = conv
    results["moved"] = moved_section(rep, results, runs, params, table)
    rep.sections.insert(moved_at, rep.sections.pop())  # beside E1-E4 in the report
    results["moved_bem"] = moved_bem_section(rep, results, runs)
    rep.sections.insert(moved_at, rep.sections.pop())  # before the first water model's table
    results["moved_entry"] = moved_entry_section(rep, runs)
    rep.sections.insert(moved_at, rep.sections.pop())  # the latest change first
    bar.update(1)
    # --- validation against published data (studies/validate.py): run into out_dir/validation, linked ---
    from .validate import CASES, reproduce_section, run_validation
    bar.set_postfix_str("validation")
    with tqdm(total=len(CASES), desc="validation", unit="case", file=sys.stderr, leave=False) as vbar:
        val = run_validation(out_dir / "validation", progress=lambda name: vbar.update(1))
    results["validation"] = [{k: c[k] for k in ("case", "max_rel_error", "tolerance", "pass")} for c in val["cases"]]
    rep.sections.append(reproduce_section(val, "validation"))
    # -- waves: exits from a crest / trough, ground effect over waves, RAOs, sea-state sweep --
    bar.set_postfix_str("waves")
    results["waves"] = sea.reproduce_section(rep, {k: runs[k] for k in (s.run_id for s in wave_specs)}, params, out_dir)
    bar.update(1)
    bar.set_postfix_str("controller study")
    # -- control: optimised controllers vs the open-loop flights, studies/controllers.py --
    from . import controllers
    with tqdm(total=controllers.study_steps(), desc="controller study", unit="step", file=sys.stderr,
              leave=False) as cbar:
        results["controllers"] = controllers.reproduce_section(rep, params, out_dir, workers=workers,
                                                               progress=cbar.update)
    # -- end control --
    bar.close()
    elapsed = time.perf_counter() - t0
    failed = [k for k, r in runs.items() if r.summary.get("status") != "ok"]
    results["runs"] = {k: r.summary for k, r in runs.items()}
    results["meta"] = dict(flyfish_mj=__version__, mujoco=mujoco.__version__, python=platform.python_version(),
                           workers=workers, elapsed_s=elapsed, failed_runs=failed, params=params.flat(),
                           paper=ex.PAPER)
    rep.results.update(results)
    from .brief import section as brief_section  # the README's Results in brief, from these results

    text = header(params, elapsed, workers, table) + "\n" + brief_section(rep.results) + "\n" + "\n".join(rep.sections)
    if failed:
        text += f"\n**Runs that did not finish normally:** {', '.join(failed)}\n"
    write_text_atomic(out_dir / "report.md", text)
    # a failed run's missing numbers (NaN) are null in JSON, never an invalid file or a crash here
    write_text_atomic(out_dir / "results.json", json.dumps(_finite_json(rep.results), indent=1,
                                                            default=_json_default, allow_nan=False))
    print(f"\nwrote {out_dir / 'report.md'}, results.json and {len(list(out_dir.glob('*.png')))} figures "
          f"in {elapsed:.1f} s", file=stream)
    return rep.results


def _finite_json(o):
    """Returns o with every non-finite float (numpy's too, in arrays) as None, for strict JSON."""
    if isinstance(o, dict):
        return {k: _finite_json(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite_json(v) for v in o]
    if isinstance(o, np.ndarray):
        return _finite_json(o.tolist())
    if isinstance(o, (float, np.floating)):
        return float(o) if math.isfinite(o) else None
    return o


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.bool_):
        return bool(o)
    raise TypeError(type(o).__name__)
