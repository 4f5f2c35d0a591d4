"""The waves section of `reproduce`: the robot in a sea state.

- Exits from a wave phase: the paper-mode glide at 35 and 15 deg launched with its lowest point on
  the crest, in still water, or in the trough of a regular wave (EXIT_SEA: H 0.3 m, T 2.74 s, the
  significant height and Pierson-Moskowitz peak period of Douglas sea state 2; L = 11.7 m).
- Ground effect over waves: E4's on/off pair at 10 and 15 deg in still water and launched from the
  crest and the trough of the same wave (ground effect reads each wing half's height above its
  local surface).
- Float response: heave and pitch RAOs simulated in small regular waves against the boundary-element
  solution of the same float (physics/bem.py, studies/validate_bem.py).
- A short sea-state sweep of the mission: the first hop (exit to re-entry, from the submerged start)
  against the significant height, with the exit timed to a crest (scenario.exit_on_crest) or not,
  a few seeds (SWEEP_SEEDS: the sea's random phases).

Every number is measured by running the simulator. The glides and missions join reproduce's
batches (run_specs: the exits with the MCAP-logged group, the rest with the unlogged one, so no
pool of their own); the float runs in this process (a few hundred ms each). The section adds
about 4 s to `reproduce` on two cores (65 -> 70 s, measured with interleaved runs), and one MCAP
of each exit run (~4 MB together).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..params import Params, sea_state_overrides
from . import experiments as ex

EXIT_SEA = {"waves.kind": "regular", "waves.height": 0.3, "waves.period": 2.74}  # Douglas 2: Hs, PM Tp
EXIT_ANGLES = (35.0, 15.0)  # deg: the paper's farthest glide and its E2-E4 exit
PHASES = ("crest", "still", "trough")
GE_ANGLES = (10.0, 15.0)  # deg: where E4's ground effect acts
# float RAOs: (period s, wave height m) simulated; steepness H/L <= 1 %, response small against the freeboard
RAO_SIM = ((0.25, 0.002), (0.5, 0.004), (0.8, 0.003), (1.2, 0.006), (2.0, 0.01), (5.0, 0.03))
RAO_SETTLE_S = 4.0  # s of the float run before the amplitude is read (the test's; transients decayed)
RAO_CURVE = tuple(float(t) for t in np.geomspace(0.2, 6.0, 14))  # s: the linear-theory curve
SWEEP_STATES = ("calm", "douglas1", "douglas2", "douglas3")  # the --sea-state presets (params.SEA_STATES)
SWEEP_SEEDS = (0, 1, 2)
SWEEP_HOPS = 1  # the first hop from the submerged start: every run flies one, the seeds give the spread


def _phase_kw(phase: str) -> dict[str, Any]:
    return {} if phase == "still" else {**EXIT_SEA, "scenario.wave_phase": phase}


def _sea_kw(state: str, seed: int) -> dict[str, Any]:
    """Returns the overrides of a --sea-state preset with a seed of the phases (none in calm water)."""
    kw = sea_state_overrides(state)
    return {**kw, "waves.seed": seed} if kw["waves.kind"] != "none" else {}


def state_hs(state: str) -> float:
    return float(sea_state_overrides(state)["waves.height"])


def exit_id(angle: float, phase: str) -> str:
    return f"W_exit_{angle:g}_{phase}"


def ge_id(angle: float, phase: str, on: bool) -> str:
    return f"W_ge_{angle:g}_{phase}_{'on' if on else 'off'}"


def sweep_id(state: str, timed: bool, seed: int) -> str:
    return f"W_sea_{state}_{'crest' if timed else 'free'}_{seed}"


def sweep_seeds(state: str) -> tuple[int, ...]:
    return SWEEP_SEEDS if state_hs(state) > 0.0 else (0,)  # still water has no phases to draw


def run_specs() -> list[ex.RunSpec]:
    """Returns every glide and mission run of the section."""
    specs = []
    for a in EXIT_ANGLES:
        for ph in PHASES:
            specs.append(ex.RunSpec(exit_id(a, ph), tuple(sorted({"scenario.discharge_angle": a, **_phase_kw(ph)}
                                                                 .items()))))
    for a in GE_ANGLES:
        for ph in PHASES:
            for on in (True, False):
                kw = {"scenario.discharge_angle": a, "scenario.ground_effect": on, **_phase_kw(ph)}
                specs.append(ex.RunSpec(ge_id(a, ph, on), tuple(sorted(kw.items()))))
    for state in SWEEP_STATES:
        for timed in (False, True) if state_hs(state) > 0.0 else (False,):
            for seed in sweep_seeds(state):
                kw = {"scenario.kind": "mission", "scenario.hops": SWEEP_HOPS, "scenario.exit_on_crest": timed,
                      **_sea_kw(state, seed)}
                specs.append(ex.RunSpec(sweep_id(state, timed, seed), tuple(sorted(kw.items()))))
    return specs


def logged_specs(specs: list[ex.RunSpec]) -> list[ex.RunSpec]:
    """Returns the runs worth an MCAP each: the glides from a crest, still water and a trough (the
    rest repeat them, or are missions whose moving water, /scene/water, would make large files)."""
    return [s for s in specs if s.run_id.startswith("W_exit_")]


def hops(r: ex.RunOutput) -> list[float]:
    """Returns the horizontal CG distance (m) of each complete hop of a run: exit to re-entry."""
    ev = r.summary.get("events") or []
    out, t_exit = [], None
    for e in ev:
        if e["name"] == "exit":
            t_exit = e["t"]
        elif e["name"] == "re-entry" and t_exit is not None:
            out.append(float(np.interp(e["t"], r.t, r.x) - np.interp(t_exit, r.t, r.x)))
            t_exit = None
    return out


def _num(summary: dict[str, Any], key: str) -> float:
    """Returns a run's metric, NaN where the run has none (it failed, or never got there)."""
    v = summary.get(key)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else float("nan")


def exit_rows(runs) -> list[dict[str, Any]]:
    out = []
    for a in EXIT_ANGLES:
        for ph in PHASES:
            r = runs[exit_id(a, ph)]
            s = r.summary
            z0 = r.z0
            out.append(dict(angle_deg=a, phase=ph, status=s.get("status"), start_cg_z_m=z0,
                            apex_above_start_m=_num(s, "apex_height_m"),
                            apex_above_still_water_m=z0 + _num(s, "apex_height_m"),
                            glide_distance_m=_num(s, "glide_distance_m"),
                            touchdown_distance_m=_num(s, "touchdown_distance_m"), flight_time_s=_num(s, "flight_time_s")))
    return out


def predicted(rows: list[dict[str, Any]], angle: float) -> dict[str, bool]:
    """Returns which of the physical predictions the runs at one angle meet: from a crest the robot
    starts H/2 higher and the sea under it falls away, so it flies higher above still water and meets
    the water later; from a trough the reverse; the glide to its own start height is the same."""
    by = {r["phase"]: r for r in rows if r["angle_deg"] == angle}
    c, s, t = by["crest"], by["still"], by["trough"]
    return dict(
        higher=c["apex_above_still_water_m"] > s["apex_above_still_water_m"] > t["apex_above_still_water_m"],
        later=c["touchdown_distance_m"] > s["touchdown_distance_m"] > t["touchdown_distance_m"],
        same_glide=abs(c["glide_distance_m"] / s["glide_distance_m"] - 1.0) < 0.03
        and abs(t["glide_distance_m"] / s["glide_distance_m"] - 1.0) < 0.03)


def surface_under_cg(r: ex.RunOutput, phase: str) -> float:
    """Returns the height (m) of the regular EXIT_SEA under the CG when a run's glide ends (0 in
    still water): a cos(k x - w t), its crest at x = 0 at t = 0 (physics/waves.regular)."""
    from ..physics import waves as wv

    if phase == "still" or not len(r.t):
        return 0.0
    t = r.summary.get("flight_time_s") or float(r.t[-1])
    x = r.x0 + float(np.interp(t, r.t, r.x))
    T = EXIT_SEA["waves.period"]
    k = 2.0 * math.pi / wv.wavelength_for_period(T)
    return 0.5 * EXIT_SEA["waves.height"] * math.cos(k * x - 2.0 * math.pi / T * t)


def ge_rows(runs) -> list[dict[str, Any]]:
    out = []
    for a in GE_ANGLES:
        for ph in PHASES:
            on, off = runs[ge_id(a, ph, True)].summary, runs[ge_id(a, ph, False)].summary
            w, wo = _num(on, "glide_distance_m"), _num(off, "glide_distance_m")
            tw, two = _num(on, "touchdown_distance_m"), _num(off, "touchdown_distance_m")
            out.append(dict(angle_deg=a, phase=ph, with_m=w, without_m=wo, gain_pct=ex.gain_pct(w, wo),
                            surface_at_end_m=surface_under_cg(runs[ge_id(a, ph, True)], ph),
                            touchdown_with_m=tw, touchdown_without_m=two, touchdown_gain_pct=ex.gain_pct(tw, two)))
    return out


def rao_study(params: Params) -> dict[str, Any]:
    """Returns the float's RAOs: BEM's (the boundary-element solution of the same float, physics/bem.py)
    on RAO_CURVE, the simulated ones at validate_bem's periods in the linear regime (the validate case
    rao_bem's runs), and at the finite heights of RAO_SIM (drag and the moving waterline in)."""
    from ..physics import bem
    from ..physics import waves as wv
    from . import validate_bem as vb

    p = params.replace(**{"scenario.kind": "float"})
    g = p.environment.gravity
    sims = []
    for r in vb.simulated_raos(p):
        b = vb.reference_rao(r["period_s"], p)
        sims.append(dict(period_s=r["period_s"], height_m=r["height_m"],
                         wavelength_m=2.0 * math.pi / wv.wavenumber(2.0 * math.pi / r["period_s"], p.waves.depth, g),
                         heave=r["heave"], heave_bem=b["heave"], pitch=r["pitch"], pitch_bem=b["pitch"],
                         heave_error=r["heave"] / b["heave"] - 1.0, pitch_error=r["pitch"] / b["pitch"] - 1.0))
    steep = []
    for T, H in RAO_SIM:
        r = vb.float_in_waves(p, T, H)
        b = vb.reference_rao(T, p)
        steep.append(dict(period_s=T, height_m=H, heave=r["heave"], pitch=r["pitch"], heave_bem=b["heave"],
                          pitch_bem=b["pitch"]))
    curve = [dict(period_s=T, heave=vb.reference_rao(T, p)["heave"], pitch=vb.reference_rao(T, p)["pitch"])
             for T in np.geomspace(0.25, 5.0, 200)]
    modes = bem.modes()
    return dict(simulated=sims, steep=steep, bem=curve, natural_heave_period_s=modes["heave"]["period_s"],
                natural_pitch_period_s=modes["pitch"]["period_s"], zeta_heave=modes["heave"]["damping_ratio"],
                zeta_pitch=modes["pitch"]["damping_ratio"])


def exit_surface(r: ex.RunOutput) -> float:
    """Returns the sea's height (m) under the robot at its first exit (the exit event says it; 0 in
    still water)."""
    for e in r.summary.get("events") or []:
        if e["name"] == "exit":
            text = e.get("text", "")
            return float(text.split("surface ")[1].split(" m")[0]) if "surface " in text else 0.0
    return float("nan")


def sweep_rows(runs) -> list[dict[str, Any]]:
    out = []
    for state in SWEEP_STATES:
        hs = state_hs(state)
        for timed in (False, True):
            # still water: exit_on_crest has nothing to time to (the zero-height tests), one run stands for both
            ids = [sweep_id(state, timed and hs > 0.0, s) for s in sweep_seeds(state)]
            hop_d, ok, t_exit, v_exit, eta = [], [], [], [], []
            for rid in ids:
                r = runs[rid]
                hop_d += hops(r)[:1]
                ok.append(r.summary.get("status") == "ok")
                t_exit += [e["t"] for e in r.summary.get("events") or [] if e["name"] == "exit"][:1]
                v_exit.append(_num(r.summary, "exit_speed_mps"))
                eta.append(exit_surface(r))

            def stat(v, f):
                v = [x for x in v if math.isfinite(x)]
                return float(f(v)) if v else float("nan")

            out.append(dict(sea_state=state, hs_m=hs, tp_s=float(sea_state_overrides(state).get("waves.period", 0.0)),
                            timed=timed, runs=len(ids), failed=len(ids) - sum(ok), hops=len(hop_d),
                            hop_mean_m=stat(hop_d, np.mean), hop_min_m=stat(hop_d, np.min),
                            hop_max_m=stat(hop_d, np.max), exit_t_mean_s=stat(t_exit, np.mean),
                            exit_speed_mean_mps=stat(v_exit, np.mean), exit_surface_mean_m=stat(eta, np.mean),
                            hop_distances_m=hop_d))
    return out


def figures(runs, rao: dict[str, Any], ge: list, sweep: list, out_dir: Path) -> list[Path]:
    """Writes the section's figures; returns their paths."""
    import matplotlib.ticker

    from .plots import _save, plt

    from ..physics import waves as wv

    paths = []
    # exits: CG height above still water along x up to the touchdown (the first contact, marked), and
    # the sea under the robot as it flies
    fig, axes = plt.subplots(1, len(EXIT_ANGLES), figsize=(13, 4.0))
    colours = {"crest": "tab:blue", "still": "k", "trough": "tab:red"}
    k = 2.0 * math.pi / wv.wavelength_for_period(EXIT_SEA["waves.period"])
    for ax, a in zip(axes, EXIT_ANGLES):
        for ph in PHASES:
            r = runs[exit_id(a, ph)]
            td = r.summary.get("touchdown_distance_m")
            t_end = next((e["t"] for e in r.summary.get("events", ()) if e["name"] == "re-entry"), None)
            if t_end is None:
                t_end = r.summary.get("flight_time_s") or (r.t[-1] if len(r.t) else 0.0)
            m = r.t <= t_end
            name = f"from the {ph}" if ph != "still" else "still water"
            ax.plot(r.x[m], r.z[m] + r.z0, color=colours[ph],
                    label=name + (f": touchdown at {td:.2f} m" if td is not None else ""))
            if td is not None and len(r.t):
                ax.plot([td], [float(np.interp(t_end, r.t, r.z)) + r.z0], "v", color=colours[ph], ms=7, mec="k",
                        mew=0.5)
            if ph != "still" and len(r.t):
                # the moving sea under the CG as it flies (the regular wave: a cos(k x - w t), crest at x = 0 at t = 0)
                a_w, w = 0.5 * EXIT_SEA["waves.height"], 2.0 * math.pi / EXIT_SEA["waves.period"]
                ax.plot(r.x[m], a_w * np.cos(k * (r.x0 + r.x[m]) - w * r.t[m]), color=colours[ph], lw=0.9, ls=":",
                        label=f"surface under the CG ({ph})")
        ax.axhline(0.0, color="gray", lw=0.6)
        ax.plot([], [], "v", color="gray", mec="k", mew=0.5, label="touchdown: first contact with the water")
        ax.set(xlabel="x from the launch (m)", ylabel="CG height above still water (m)",
               title=f"{a:g}° exit, 10 m/s, regular wave H {EXIT_SEA['waves.height']:g} m, "
                     f"T {EXIT_SEA['waves.period']:g} s")
        ax.grid(alpha=0.3)
        if a < 20:  # a low flight: the legend below it, under the sea
            ax.set_ylim(bottom=-0.8)
            ax.legend(fontsize=7, loc="lower center", ncol=2)
        else:  # under the arc
            ax.legend(fontsize=7, loc="center")
    p = out_dir / "waves_exits.png"
    _save(fig, p)
    paths.append(p)
    # RAOs
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.0))
    lin, sim, steep = rao["bem"], rao["simulated"], rao["steep"]
    for ax, key, name in ((axes[0], "heave", "heave RAO |z| / a"), (axes[1], "pitch", "pitch RAO |θ| / (k a)")):
        ax.plot([r["period_s"] for r in lin], [r[key] for r in lin], "-", color="tab:blue", lw=1,
                label="BEM (capytaine: radiation, diffraction; the same float)")
        ax.plot([r["period_s"] for r in sim], [r[key] for r in sim], "o", color="tab:orange",
                label="simulated, linear regime (response < 0.05 mm)")
        ax.plot([r["period_s"] for r in steep], [r[key] for r in steep], "s", mfc="none", color="tab:red",
                label="simulated, H/L up to 1 % (drag, moving waterline)")
        ax.axvline(rao["natural_heave_period_s"], color="gray", ls=":", lw=1, label="natural heave, pitch periods")
        ax.axvline(rao["natural_pitch_period_s"], color="gray", ls=":", lw=1)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ticks = [0.25, 0.5, 0.8, 1.2, 2.0, 3.0, 5.0]
        ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set(xlabel="wave period (s)", ylabel=name, title=f"Float — {name}")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    p = out_dir / "waves_rao.png"
    _save(fig, p)
    paths.append(p)
    # ground effect over waves (its own section of the report)
    fig, ax = plt.subplots(figsize=(6.5, 4.0))
    w = 0.25
    for i, ph in enumerate(PHASES):
        vals = [next(r["gain_pct"] for r in ge if r["angle_deg"] == a and r["phase"] == ph) for a in GE_ANGLES]
        ax.bar(np.arange(len(GE_ANGLES)) + (i - 1) * w, vals, w, color=colours[ph],
               label="still water" if ph == "still" else f"from the {ph}")
    ax.set_xticks(np.arange(len(GE_ANGLES)), [f"{a:g}°" for a in GE_ANGLES])
    ax.set(xlabel="discharge angle", ylabel="glide distance gain from ground effect (%)",
           title="Ground effect over waves vs flat water")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7)
    p = out_dir / "waves_ground_effect.png"
    _save(fig, p)
    paths.append(p)
    # the mission's first hop in each sea state (its own section)
    fig, ax = plt.subplots(figsize=(6.5, 4.0))
    states = list(dict.fromkeys(r["sea_state"] for r in sweep))  # calm ... douglas3, in Hs order
    shift = 0.08  # of a category: the two series drawn apart so their bars do not hide each other
    for timed, c in ((False, "tab:gray"), (True, "tab:green")):
        rows = [r for r in sweep if r["timed"] == timed]
        hs = np.array([states.index(r["sea_state"]) for r in rows]) + (shift if timed else -shift)
        mean = np.array([r["hop_mean_m"] for r in rows])
        lo = mean - np.array([r["hop_min_m"] for r in rows])
        hi = np.array([r["hop_max_m"] for r in rows]) - mean
        ax.errorbar(hs, mean, yerr=[lo, hi], fmt="o-", color=c, capsize=3,
                    label=("exits timed to crests (drawn right of the sea state)" if timed else
                           "exits whenever ready (drawn left of it)"))
    hs_of = {r["sea_state"]: r["hs_m"] for r in sweep}
    ax.set_xticks(range(len(states)), [f"{s}\nHs {hs_of[s]:g} m" for s in states])
    ax.set(xlabel="sea state (significant wave height)", ylabel="first hop, exit to re-entry (m)",
           title=f"Mission's first hop in the sea-state presets\n(mean, min–max of {len(SWEEP_SEEDS)} seeds)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    p = out_dir / "waves_sea_state.png"
    _save(fig, p)
    paths.append(p)
    return paths


def report(rep, runs, rao, out_dir: Path) -> dict[str, Any]:
    """Adds the section's tables to a reproduce Report; returns its numbers (results.json)."""
    exits = exit_rows(runs)
    ge = ge_rows(runs)
    sweep = sweep_rows(runs)
    figs = figures(runs, rao, ge, sweep, out_dir)
    checks = {a: predicted(exits, a) for a in EXIT_ANGLES}
    rows = [[f"{r['angle_deg']:g}°", r["phase"], r["start_cg_z_m"], r["apex_above_start_m"],
             r["apex_above_still_water_m"], r["glide_distance_m"], r["touchdown_distance_m"], r["flight_time_s"]]
            for r in exits]
    by = {(r["angle_deg"], r["phase"]): r for r in exits}
    diffs = "; ".join(
        f"{a:g}°: crest − trough apex above still water {by[a, 'crest']['apex_above_still_water_m'] - by[a, 'trough']['apex_above_still_water_m']:+.3f} m, "
        f"touchdown {by[a, 'crest']['touchdown_distance_m'] - by[a, 'trough']['touchdown_distance_m']:+.3f} m, "
        f"glide to the start height {by[a, 'crest']['glide_distance_m'] - by[a, 'trough']['glide_distance_m']:+.3f} m"
        for a in EXIT_ANGLES)
    verdict = "; ".join(f"{a:g}°: higher from the crest {'yes' if c['higher'] else 'NO'}, meets the water later "
                        f"{'yes' if c['later'] else 'NO'}, same glide to its start height (3 %) "
                        f"{'yes' if c['same_glide'] else 'NO'}" for a, c in checks.items())
    rep.plain("waves_exits", "Waves — exits from a crest, still water and a trough (10 m/s, wings 90°)",
              ["exit", "launch", "CG start above still water (m)", "apex above start (m)",
               "apex above still water (m)", "glide to start height (m)", "touchdown (m)", "flight time (s)"], rows,
              f"Regular wave H {EXIT_SEA['waves.height']:g} m, T {EXIT_SEA['waves.period']:g} s (Douglas 2's Hs "
              "and PM peak period), launched with the robot's lowest point on the crest, in still water, or in the "
              "trough. Predicted: from a crest the robot starts H/2 higher and the sea under it falls away, so it "
              "flies higher above still water and meets the water later; from a trough the reverse; the glide "
              "back to its own start height is the same (the air does not see the sea, and the ground effect is "
              f"small this high). Measured: {diffs}. Checks: {verdict}. Figure: {figs[0].name}",
              data=dict(rows=exits, checks={f"{a:g}": c for a, c in checks.items()}))
    grow = [[f"{r['angle_deg']:g}°", r["phase"], f"{r['surface_at_end_m']:+.3f}", r["with_m"], r["without_m"],
             f"{r['gain_pct']:+.2f}",
             r["touchdown_with_m"], r["touchdown_without_m"], f"{r['touchdown_gain_pct']:+.2f}"] for r in ge]
    g = {(r["angle_deg"], r["phase"]): r["gain_pct"] for r in ge}
    gtxt = "; ".join(f"{a:g}°: " + ", ".join(f"{ph} {g[a, ph]:+.2f} %" for ph in PHASES) for a in GE_ANGLES)
    rep.plain("waves_ground_effect", "Waves — ground-effect gain over waves vs flat water (wings 90°, 10 m/s)",
              ["exit", "launch", "surface under the CG at the glide end (m)", "glide with (m)", "without (m)",
               "gain (%)", "touchdown with (m)", "without (m)", "gain (%)"], grow,
              "E4's pair (scenario.ground_effect on/off) in still water and launched from the crest and the trough of "
              "the same wave; ground effect reads each wing half's height above its local surface. The glide "
              "distance ends where the CG is back at its start height, the touchdown where the robot first meets "
              f"the moving water. Gain in glide distance: {gtxt}. Quasi-steady ground effect is small at these heights "
              "(E4); what the sea changes is the height of the low end of the flight above the local surface: the "
              "crest moves on at the phase speed while the robot flies, so from a crest the surface has fallen "
              f"away under it when the glide ends (less gain), from a trough it has risen (more). Figure: {figs[2].name}", data=ge)
    sims = rao["simulated"]
    worst_h, worst_p = (max(rao_error(r, k) for r in sims) for k in ("heave", "pitch"))
    steep = {r["period_s"]: r for r in rao["steep"]}
    rrows = [[f"{r['period_s']:g}", f"{r['wavelength_m']:.3g}", f"{r['height_m']:.2e}", r["heave_bem"], r["heave"],
              f"{100 * r['heave_error']:+.1f}", r["pitch_bem"], r["pitch"], f"{100 * r['pitch_error']:+.1f}"]
             for r in sims]
    srows = ", ".join(f"{T:g} s (H {r['height_m']:g} m): heave {r['heave']:.3f} (BEM {r['heave_bem']:.3f}), pitch "
                      f"{r['pitch']:.3f} (BEM {r['pitch_bem']:.3f})" for T, r in steep.items())
    rep.plain("waves_rao", "Waves — float response (RAOs) against the boundary-element solution",
              ["period (s)", "wavelength (m)", "H (m)", "heave RAO, BEM", "heave RAO, simulated", "error (%)",
               "pitch RAO, BEM", "pitch RAO, simulated", "error (%)"],
              [[c if isinstance(c, str) else f"{c:.4f}" for c in row] for row in rrows],
              "BEM: capytaine's radiation-diffraction solution of the same floating robot (its geometry, wings folded, "
              "at the float's draft; MuJoCo's inertia and the project's hydrostatics), [K − ω²(M + A(ω)) − iωB(ω)] q̂ = "
              "X(ω) (physics/bem.py). Simulated: the float in MuJoCo with the nonlinear strip model and the BEM "
              "terms it takes at the float (docs/physics.md, Boundary-element hydrodynamics), started on its own "
              "linear steady state, the first harmonic after 2 s; waves small enough that the response stays below "
              "0.05 mm (the linear regime the RAO means: at resonance BEM's radiation damping alone is ζ = "
              f"{rao['zeta_heave']:.4f} in heave, {rao['zeta_pitch']:.5f} in pitch, and the model's quadratic drag "
              "adds to it in proportion to the amplitude). Largest error: "
              f"heave {100 * worst_h:.1f} %, pitch {100 * worst_p:.1f} % (relative, or ×10 the absolute difference "
              f"where BEM's RAO is below 0.1; validate's rao_bem holds both to 10 %). Natural periods (BEM): heave "
              f"{rao['natural_heave_period_s']:.3f} s, pitch {rao['natural_pitch_period_s']:.3f} s. At finite "
              f"heights (H/L up to 1 %), the nonlinear model's response: {srows}. Figure: "
              f"{figs[1].name}",
              data=rao)
    srows = [[r["sea_state"], f"{r['hs_m']:g}", f"{r['tp_s']:.2f}" if r["tp_s"] else "—",
              "crest" if r["timed"] else "no", str(r["runs"]), str(r["failed"]),
              f"{r['hop_mean_m']:.2f}", f"{r['hop_min_m']:.2f}", f"{r['hop_max_m']:.2f}", f"{r['exit_t_mean_s']:.2f}",
              f"{r['exit_speed_mean_mps']:.2f}", f"{r['exit_surface_mean_m']:+.3f}"] for r in sweep]
    cell = {(r["hs_m"], r["timed"]): r for r in sweep}
    hi = state_hs(SWEEP_STATES[-1])
    rep.plain("waves_sea_state", "Waves — the mission in a sea state: distance per hop vs significant height",
              ["sea state", "Hs (m)", "Tp (s)", "exit timed", "runs", "failed", "hop mean (m)", "min (m)", "max (m)", "exit at (s)",
               "exit speed (m/s)", "surface at the exit (m)"], srows,
              f"The mission's first hop (submerged at rest, motor on, exit, glide, re-entry) in the --sea-state "
              "presets: long-crested fully developed Pierson-Moskowitz seas along the launch direction "
              f"({Params().waves.n_freq} components), seeds {', '.join(map(str, SWEEP_SEEDS))} (the random phases); a hop is the CG's "
              "horizontal travel from the exit to the re-entry; means over the seeds. Timed: the controller waits "
              "under the surface and starts its climb so that it breaks the surface on a crest "
              f"(scenario.exit_on_crest). Still water {cell[0.0, False]['hop_mean_m']:.2f} m; at Hs {hi:g} m "
              f"{cell[hi, False]['hop_mean_m']:.2f} m ({cell[hi, False]['hop_min_m']:.2f}–"
              f"{cell[hi, False]['hop_max_m']:.2f}) untimed, {cell[hi, True]['hop_mean_m']:.2f} m "
              f"({cell[hi, True]['hop_min_m']:.2f}–{cell[hi, True]['hop_max_m']:.2f}) timed to a crest, which it "
              f"leaves {cell[hi, True]['exit_surface_mean_m']:+.3f} m above still water on average (untimed "
              f"{cell[hi, False]['exit_surface_mean_m']:+.3f} m), {cell[hi, True]['exit_t_mean_s'] - cell[hi, False]['exit_t_mean_s']:.2f} s "
              f"later. {len(SWEEP_SEEDS)} seeds a cell: the spread is the sea's, not a confidence interval. "
              f"Figure: {figs[3].name}",
              data=sweep)
    return dict(exits=exits, exit_checks={f"{a:g}": c for a, c in checks.items()}, ground_effect=ge, rao=rao,
                sea_state=sweep, exit_wave=dict(height_m=EXIT_SEA["waves.height"], period_s=EXIT_SEA["waves.period"]))


def rao_error(row, key: str) -> float:
    """Returns a simulated RAO row's error against BEM in `key` ("heave" or "pitch"): relative, or
    where BEM's RAO is below 0.1, ten times the absolute difference (validate's rao_bem: 0.01
    absolute there)."""
    if row[f"{key}_bem"] < 0.1:
        return abs(row[key] - row[f"{key}_bem"]) * 10
    return abs(row[f"{key}_error"])


def reproduce_section(rep, runs, params: Params, out_dir: Path) -> dict[str, Any]:
    """Runs the float's RAOs (this process), writes the figures and adds the tables of the section
    from `runs` (every run_specs() run, done by reproduce's batches); returns its numbers."""
    return report(rep, runs, rao_study(params), out_dir)
