"""Report figures (PNG, matplotlib Agg), standing in for the paper's lost ones."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

from ..outputs import atomic_path  # noqa: E402

PAPER_STYLE = dict(marker="*", s=160, color="crimson", zorder=5, edgecolor="k", linewidth=0.6)


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)


def _flight(r, until_end: bool = True):
    """Returns the airborne part (x, z, alpha) of a run, up to its glide end plus re-entry."""
    t_end = r.summary.get("flight_time_s")
    mask = np.ones_like(r.t, dtype=bool)
    if until_end and t_end is not None:
        mask = r.t <= t_end + 0.02
    return r.x[mask], r.z[mask], r.alpha_deg[mask]


def e1_figures(runs, angles, out_dir: Path, paper: dict) -> list[Path]:
    """Returns the E1 trajectory and AoA figures."""
    cmap = plt.get_cmap("viridis")
    fig, ax = plt.subplots(figsize=(9, 4.2))
    fig2, ax2 = plt.subplots(figsize=(9, 4.2))
    for i, a in enumerate(angles):
        r = runs[f"E1_{a}"]
        x, z, al = _flight(r)
        c = cmap(i / max(1, len(angles) - 1))
        ax.plot(x, z, color=c, label=f"{a}°")
        ax2.plot(x, al, color=c, label=f"{a}°")
    ax.scatter([paper["E1_best_distance_m"]], [0.0], label="paper: farthest ≈ 11 m (35°)", **PAPER_STYLE)
    ax.axhline(paper["E1_apex_50_m"], color="crimson", ls=":", lw=1, label="paper: highest ≈ 3.5 m (50°)")
    ax.axhline(paper["E1_max_height_m"], color="gray", ls=":", lw=1, label="paper: best run below 2.3 m")
    ax.set(xlabel="horizontal distance x (m)", ylabel="CG height above exit (m)",
           title="E1 — trajectories vs discharge angle (10 m/s, wings 90°)")
    ax.set_ylim(bottom=-0.3)
    ax.legend(ncol=3, fontsize=8)
    ax.grid(alpha=0.3)
    ax2.axvline(3.0, color="gray", ls=":", lw=1, label="paper: AoA similar for the first 3 m")
    ax2.set(xlabel="horizontal distance x (m)", ylabel="angle of attack α (deg)",
            title="E1 — angle of attack along the glide")
    ax2.legend(ncol=3, fontsize=8)
    ax2.grid(alpha=0.3)
    p1, p2 = out_dir / "e1_trajectories.png", out_dir / "e1_aoa.png"
    _save(fig, p1)
    _save(fig2, p2)
    return [p1, p2]


def _finish_xz(fig, ax, title: str, path: Path) -> Path:
    """Labels an x-z trajectory plot, saves it and returns its path."""
    ax.set(xlabel="horizontal distance x (m)", ylabel="CG height above exit (m)", title=title)
    ax.set_ylim(bottom=-0.1)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    _save(fig, path)
    return path


def e2_figure(runs, openings, out_dir: Path, paper: dict) -> Path:
    """Returns the E2 figure: trajectories for each wing opening at 15 deg."""
    fig, ax = plt.subplots(figsize=(8, 4))
    for k in openings:
        x, z, _ = _flight(runs[f"E2_{k}"])
        ax.plot(x, z, label=f"wings {k}°")
    ax.scatter([paper["E2_distance_0_m"], paper["E2_distance_90_m"]], [0.0, 0.0],
               label="paper: 5.3 m (0°), 7.8 m (90°)", **PAPER_STYLE)
    return _finish_xz(fig, ax, "E2 — wing opening at 15° discharge, 10 m/s", out_dir / "e2_wing_opening.png")


def e3_figure(open_run, fold_run, out_dir: Path, paper: dict) -> Path:
    """Returns the E3 figure: open vs folded from the apex on."""
    fig, ax = plt.subplots(figsize=(8, 4))
    for r, label in ((open_run, "wings stay open"), (fold_run, "wings fold at the apex")):
        x, z, _ = _flight(r)
        ax.plot(x, z, label=label)
    apex_x = float(open_run.x[np.argmax(open_run.z)])
    ax.axvline(apex_x, color="gray", ls=":", lw=1, label="apex")
    ax.scatter([apex_x + paper["E3_post_apex_fold_m"], apex_x + paper["E3_post_apex_open_m"]], [0.0, 0.0],
               label="paper: 1 m folded, 3.5 m open after the apex", **PAPER_STYLE)
    return _finish_xz(fig, ax, "E3 — folding at the apex (15°, 10 m/s)", out_dir / "e3_fold_at_apex.png")


def e4_figure(runs, angles, out_dir: Path, paper: dict) -> Path:
    """Returns the E4 figure: with vs without ground effect at each angle (top), and the height the
    ground effect adds along the flight (bottom: at 15° and 30° the two paths overlap on the top row)."""
    fig, axes = plt.subplots(2, len(angles), figsize=(13, 6.4), gridspec_kw=dict(height_ratios=(2, 1)),
                             squeeze=False)
    marks = {10: (paper["E4_10_with_m"], paper["E4_10_without_m"])}
    for k, a in enumerate(angles):
        ax, dax = axes[0][k], axes[1][k]
        (x1, z1, _), (x0, z0, _) = (_flight(runs[f"E4_{a}_{s}"]) for s in ("on", "off"))
        d1, d0 = (runs[f"E4_{a}_{s}"].summary["glide_distance_m"] for s in ("on", "off"))
        ax.plot(x1, z1, "-", label=f"ground effect: {d1:.3f} m")
        ax.plot(x0, z0, "--", label=f"no ground effect: {d0:.3f} m")
        if a in marks:
            ax.scatter(list(marks[a]), [0, 0], label="paper: 6 m with, 4 m without", **PAPER_STYLE)
        gain = 100 * (d1 - d0) / d0
        ax.set(xlabel="x (m)", ylabel="CG height above exit (m)",
               title=f"E4 — {a}°\nground effect gains {d1 - d0:.3f} m ({gain:+.2f} %)")
        ax.set_ylim(bottom=-0.1)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        xs = np.linspace(0.0, min(x1[-1], x0[-1]), 200)
        dax.plot(xs, 1e3 * (np.interp(xs, x1, z1) - np.interp(xs, x0, z0)), "C0")
        dax.axhline(0.0, color="k", lw=0.6)
        dax.set(xlabel="x (m)", ylabel="height gained (mm)", title="with minus without ground effect")
        dax.grid(alpha=0.3)
    p = out_dir / "e4_ground_effect.png"
    _save(fig, p)
    return p


def coefficients_figure(table, tunnel, out_dir: Path) -> Path:
    """Returns the CL, CD, CM and L/D curves with the virtual wind-tunnel points."""
    a = np.array(table.alpha_deg)
    m = (a >= -30) & (a <= 60)
    cl, cd, cm = (np.array(c) for c in (table.cl, table.cd, table.cm))
    ta = np.array([p.alpha_deg for p in tunnel])
    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    for ax, y, meas, name in (
        (axes[0, 0], cl, [p.cl for p in tunnel], "lift coefficient C_L"),
        (axes[0, 1], cd, [p.cd for p in tunnel], "drag coefficient C_D"),
        (axes[1, 0], cm, [p.cm for p in tunnel], "pitching-moment coefficient C_M (nose-up +)"),
        (axes[1, 1], cl / cd, [p.cl / p.cd for p in tunnel], "lift-to-drag ratio L/D"),
    ):
        ax.plot(a[m], y[m], label="input table (data/aero_coefficients.csv)")
        ax.plot(ta, meas, "o", ms=4, mfc="none", label="virtual wind tunnel (MuJoCo F/T sensors)")
        ax.set(xlabel="angle of attack α (deg)", ylabel=name)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[1, 1].scatter([5.0], [4.37], label="paper: max 4.37 at 5°", **PAPER_STYLE)
    axes[0, 0].axhline(0.8, color="crimson", ls=":", lw=1, label="paper: levels off at 0.8")
    axes[1, 1].legend(fontsize=7)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Aerodynamic coefficients, whole robot, wings open, 10 m/s (S = 0.0454 m², c = 0.1 m)")
    p = out_dir / "coefficients.png"
    _save(fig, p)
    return p


def actuator_figure(bench, out_dir: Path) -> Path:
    """Returns the soft-actuator figure: bend angle vs pressure and vs injected volume.

    The actuator's own bend angle is the paper's measured quantity (quasi-static); the wing hinge
    follows it through the compliant joint and lags while the syringe moves (dashed).
    """
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for expanding, label, color in ((True, "expansion (injecting)", "tab:blue"),
                                    (False, "contraction (withdrawing)", "tab:orange")):
        m = bench.expanding == expanding
        axes[0].plot(bench.pressure_kpa[m], bench.rest_angle_deg[m], color=color, label=f"actuator, {label}")
        axes[0].plot(bench.pressure_kpa[m], bench.wing_angle_deg[m], "--", color=color, lw=0.9,
                     label=f"wing hinge (lags), {label}")
        axes[1].plot(bench.volume_ml[m], bench.rest_angle_deg[m], color=color, label=f"actuator, {label}")
        axes[1].plot(bench.volume_ml[m], bench.wing_angle_deg[m], "--", color=color, lw=0.9,
                     label=f"wing hinge (lags), {label}")
    p = np.linspace(0, 75, 10)
    axes[0].plot(p, 1.2 * p, ":", color="crimson", lw=2, label="paper: θ = 1.2 P")
    axes[0].set(xlabel="internal pressure P (kPa)", ylabel="bend angle θ (deg)", title="bend angle vs pressure")
    axes[1].axvline(2.0, color="crimson", ls=":", lw=1, label="paper: 2 mL of liquid opens fully")
    axes[1].set(xlabel="injected liquid volume (mL)", ylabel="bend angle θ (deg)",
                title="bend angle vs injected volume (hysteresis)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Soft hydraulic actuator bench, simulated through MuJoCo at the syringe rate")
    path = out_dir / "soft_actuator.png"
    _save(fig, path)
    return path


def mission_figure(r, out_dir: Path) -> Path:
    """Returns the mission figure: height vs distance and speed vs time, by phase."""
    fig, axes = plt.subplots(2, 1, figsize=(10, 6))
    axes[0].plot(r.x, r.z + r.z0, color="tab:blue")
    axes[0].axhline(0.0, color="tab:cyan", lw=2, alpha=0.6, label="water surface")
    axes[0].set(xlabel="horizontal distance x (m)", ylabel="CG height z (m)",
                title="Full mission: swim, exit, glide, fold, re-enter, repeat")
    axes[0].legend(fontsize=8)
    axes[1].plot(r.t, r.speed, label="speed")
    ax2 = axes[1].twinx()
    ax2.plot(r.t, r.wing_deg, color="tab:orange", alpha=0.7, label="wing opening (right axis)")
    ax2.set_ylabel("wing opening (deg)")
    axes[1].set(xlabel="time (s)", ylabel="speed (m/s)")
    h1, l1 = axes[1].get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    axes[1].legend(h1 + h2, l1 + l2, fontsize=8, loc="lower right")
    for ax in axes:
        ax.grid(alpha=0.3)
    p = out_dir / "mission.png"
    _save(fig, p)
    return p


def sensitivity_figure(rows, out_dir: Path) -> Path:
    """Returns a bar chart of E1's best distance under each variation."""
    fig, ax = plt.subplots(figsize=(9, 4))
    labels = [r["label"] for r in rows]
    vals = [r["best_distance_m"] for r in rows]
    ax.bar(range(len(vals)), vals, color="tab:blue")
    for i, r in enumerate(rows):
        ax.text(i, vals[i] + 0.1, f"{r['best_angle_deg']:.0f}°", ha="center", fontsize=8)
    ax.set_xticks(range(len(vals)), labels, rotation=30, ha="right", fontsize=8)
    ax.set(ylabel="E1 best glide distance (m)", title="Sensitivity of E1 (best angle above each bar)")
    ax.grid(alpha=0.3, axis="y")
    p = out_dir / "sensitivity.png"
    _save(fig, p)
    return p


def convergence_figure(conv: dict, dts, default_dt: float, tol: float, out_dir: Path) -> Path:
    """Returns the time-step convergence figure: each metric's relative error against its
    Richardson extrapolate (in %, as the report's table) vs the time step, one panel per scenario. conv: {scenario: {metric:
    {"values": [...], "extrapolate": x}}} over dts (s)."""
    floor = 1e-6  # %
    fig, axes = plt.subplots(1, len(conv), figsize=(4.2 * len(conv), 5.6), sharey=True)
    ms = np.asarray(dts) * 1e3
    for ax, (scenario, metrics) in zip(np.atleast_1d(axes), conv.items()):
        peak_tol = None
        for name, m in metrics.items():
            v = np.asarray(m["values"], float)
            err = 100 * np.abs(v - m["extrapolate"]) / abs(m["extrapolate"])
            peak = name.startswith("entry_peak_")
            ax.loglog(ms, np.maximum(err, floor), "s--" if peak else "o-", ms=4, label=name)
            if peak:
                peak_tol = m.get("tolerance", peak_tol)
        ax.axhline(100 * tol, color="crimson", ls=":", lw=1.2, label=f"{100 * tol:g} % bound")
        if peak_tol is not None:
            ax.axhline(100 * peak_tol, color="darkorange", ls=":", lw=1.2,
                       label=f"{100 * peak_tol:g} % bound: entry peaks")
        ax.axvline(default_dt * 1e3, color="gray", ls="--", lw=1, label="default step")
        ax.set(xlabel="time step near the water (ms)", title=scenario)
        ax.set_xticks(ms, [f"{m:g}" for m in ms])
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)  # below: off the curves
    np.atleast_1d(axes)[0].set_ylabel(f"error vs dt → 0 (%)\n(values ≤ {floor:g} % drawn at {floor:g} %)")
    fig.suptitle("Time-step convergence (RK4, controllers every 4 ms; in air twice the step near the water, at "
                 "most 4 ms; through an entry a quarter of it)", fontsize=10)
    p = out_dir / "convergence.png"
    _save(fig, p)
    return p


def tow_tank_figure(tanks, ideal: dict, out_dir: Path) -> Path:
    """Returns the tow-tank and ideal-flow figure: recovered vs input added mass for each wing
    opening, the heave carriage force against -A a, and the ideal-flow energy over time."""
    fig, axes = plt.subplots(1, 3, figsize=(14, 5.6))
    floor = 1e-9
    labels = ["A11 surge", "A33 heave", "A55 pitch", "A15", "A35"]
    cells = [(0, 0), (1, 1), (2, 2), (0, 2), (1, 2)]
    x = np.arange(len(labels))
    for k, tank in enumerate(tanks):
        err = tank.relative_errors()
        e = [100 * err[i, j] for i, j in cells]
        axes[0].bar(x + 0.4 * k - 0.2, np.maximum(e, floor), width=0.4, label=f"wings {tank.wings_deg:g}°")
    axes[0].axhline(2.0, color="crimson", ls=":", lw=1.2, label="2 % bound")
    axes[0].set_yscale("log")
    axes[0].set_xticks(x, labels, fontsize=8)
    axes[0].set(ylabel=f"|measured − input| / input (%, floor {floor:g})", title="tow tank: added mass recovered")
    axes[0].legend(fontsize=7)
    t = tanks[0]
    axes[1].plot(t.t, t.force, "o", ms=3, label="carriage force, with − without added mass")
    axes[1].plot(t.t, t.expected[1, 1] * t.accel, "-", label="A33 × acceleration (kernel's M_A)")
    axes[1].set(xlabel="time (s)", ylabel="heave force (N)",
                title=f"heave, wings {t.wings_deg:g}°, {1 / (t.t[1] - t.t[0]) / len(t.t):.0f} Hz")
    axes[1].legend(fontsize=7)
    for label, rec in ideal.items():
        e = rec.kinetic + rec.elastic
        axes[2].plot(rec.t, 100 * (e / e[0] - 1.0), label=label)
    axes[2].set_yscale("symlog", linthresh=1e-6)
    axes[2].set_yticks([s * 10.0 ** k for s in (-1, 1) for k in (-6, -4, -2, 0, 2)] + [0.0])  # every other decade
    axes[2].set(xlabel="time (s)", ylabel="body + fluid (+ spring) energy change (%)",
                title="ideal flow, 5 m deep (the throws: the report's table)")
    axes[2].legend(fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.16))  # below: off the curves
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    p = out_dir / "tow_tank.png"
    _save(fig, p)
    return p


def float_figure(decays: dict, analysis, out_dir: Path) -> Path:
    """Returns the float's free decays (heave, roll, pitch) with the analytic period marked."""
    units = {"heave": ("mm", 1e3), "roll": ("deg", 180 / np.pi), "pitch": ("deg", 180 / np.pi)}
    fig, axes = plt.subplots(len(decays), 1, figsize=(9, 2.4 * len(decays)))
    for ax, (mode, (t, y, fit)) in zip(np.atleast_1d(axes), decays.items()):
        u, k = units[mode]
        ax.plot(t, y * k, lw=1.2, label=f"simulated: natural period {fit[1]:.3f} s, ζ = {fit[2]:.3f}")
        T = analysis.period[mode]
        for n in range(int(t[-1] / T) + 1):
            ax.axvline(n * T, color="crimson", ls=":", lw=0.8, label=f"analytic 2π√((I+A)/K) = {T:.3f} s" if n == 0 else None)
        ax.set(ylabel=f"{mode} ({u}) off equilibrium")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    np.atleast_1d(axes)[-1].set_xlabel("time (s)")
    fig.suptitle("Float: free decay from a small displacement off the hydrostatic equilibrium")
    p = out_dir / "float_decay.png"
    _save(fig, p)
    return p


def e3_fold_time_figure(rows, ballistic: float, open_m: float, paper_fold_m: float, out_dir: Path) -> Path:
    """Returns E3's fold-time figure: the post-apex distance vs how long the fold takes."""
    fig, ax = plt.subplots(figsize=(8, 4))
    syr = [r["syringe_s"] for r in rows]
    wing = [r["wing_fold_s"] for r in rows]
    d = [r["post_apex_m"] for r in rows]
    ax.plot(syr, d, "o-", label="vs syringe emptying time (actuator.max_flow)")
    ax.plot(wing, d, "s--", mfc="none", label="vs the wings' own fold time (90° → 9°)")
    ax.axhline(open_m, color="tab:green", ls="-.", label=f"wings stay open: {open_m:.2f} m")
    ax.axhline(ballistic, color="k", ls=":", label=f"ballistic from the apex (vacuum): {ballistic:.2f} m")
    ax.axhline(paper_fold_m, color="crimson", ls=":", label=f"paper: {paper_fold_m:g} m folded")
    ax.set(xlabel="fold time (s)", ylabel="distance after the apex (m)",
           title="E3 — folding at the apex, the fold time as a variable (15°, 10 m/s)")
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    p = out_dir / "e3_fold_time.png"
    _save(fig, p)
    return p
