"""`flyfish-mj validate`'s cases of the water's dynamics on the whole robot in MuJoCo: the hinged
robot flapping in ideal flow (the wings' shape change in the Lagrangian conserves body + fluid +
spring energy), against a conservation law rather than published data. (The wedge drop through
its chine wetting, `wedge_drop`, is with the other wedge cases in validate.py.)

Each case returns {case, title, source, conditions, checks, max_rel_error, tolerance, pass, ...}
(validate_common._finish) and has a figure (studies/validate.py writes both).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..params import Params

IDEAL_TOLERANCE = 1e-3  # the case's bound: energy within 0.1 % over 2 s


def _drifts(rec) -> dict[str, Any]:
    """Returns a record's energy, impulse and exchange figures (relative, over its first value)."""
    e = rec.kinetic + rec.elastic
    d = rec.drift()
    k = np.degrees(rec.wings)
    return {"energy_rel": (e / e[0] - 1.0).tolist(), "energy_max_abs": float(np.max(np.abs(e / e[0] - 1.0))),
            "linear": d["linear"], "angular": d["angular"],
            "fluid_share_min": float(np.min(rec.fluid / e)), "fluid_share_max": float(np.max(rec.fluid / e)),
            "spring_share_max": float(np.max(rec.elastic / e)),
            "wing_deg_min": float(k.min()), "wing_deg_max": float(k.max()),
            "t": rec.t.tolist(), "kinetic": rec.kinetic.tolist(), "fluid": rec.fluid.tolist(),
            "elastic": rec.elastic.tolist(), "wing_left_deg": k[:, 0].tolist(), "wing_right_deg": k[:, 1].tolist()}


def case_ideal_flow_hinged() -> dict[str, Any]:
    """Returns the case: the hinged robot flapping deep in ideal flow conserves body + fluid + spring
    energy (and the total impulse), at the default step and at half of it; with the dampers and
    with the default throw (the wings driven onto their stops) for comparison, ungraded."""
    from . import rigs
    from .validate_common import _abs_pct, _check, _finish, _table

    p = Params()
    flap = rigs.IDEAL_FLAP
    dt = p.sim.timestep
    runs = {
        "flapping, RK4 %g ms" % (1e3 * dt): rigs.ideal_flow(p, rigid=False, samples=1000, **flap),
        "flapping, RK4 %g ms" % (0.5e3 * dt): rigs.ideal_flow(p.replace(**{"sim.timestep": 0.5 * dt}), rigid=False,
                                                            samples=1000, **flap),
        "flapping, hinge dampers on": rigs.ideal_flow(p, rigid=False, samples=1000, **{**flap, "dampers": True}),
        "folded, thrown at 3 m/s (onto the stops)": rigs.ideal_flow(p, rigid=False, samples=1000, dampers=False),
    }
    res = {k: _drifts(r) for k, r in runs.items()}
    main, half, damped, stops = (res[k] for k in runs)
    checks = [
        _check("body + fluid + spring energy over 2 s, wings flapping, default step", [main["energy_max_abs"]],
               IDEAL_TOLERANCE),
        _check("world-frame linear and angular impulse over 2 s (Kirchhoff: conserved with the shape change)",
               [main["linear"], main["angular"]], IDEAL_TOLERANCE),
        _check("energy at half the step (the error falls with it)", [half["energy_max_abs"]], IDEAL_TOLERANCE,
               graded=False),
        _check("hinge dampers on: energy lost to them (not conserved; for comparison)",
               [damped["energy_max_abs"]], IDEAL_TOLERANCE, graded=False),
        _check("folded wings thrown at 3 m/s: driven onto the 0/90 deg stops, whose soft limits take energy "
               "(for comparison)", [stops["energy_max_abs"]], IDEAL_TOLERANCE, graded=False),
    ]
    rows = [[k, _abs_pct(r["energy_max_abs"]), _abs_pct(r["linear"]), _abs_pct(r["angular"]),
             f"{r['wing_deg_min']:.1f}-{r['wing_deg_max']:.1f}",
             f"{100 * r['fluid_share_min']:.0f}-{100 * r['fluid_share_max']:.0f} %",
             f"{100 * r['spring_share_max']:.1f} %"] for k, r in res.items()]
    case = {
        "case": "ideal_flow_hinged",
        "title": "the hinged robot flapping in ideal flow: the wings' shape change conserves energy",
        "source": "conservation law (Lagrange's equations with the fluid's kinetic energy 1/2 nu' M_A(k) nu, "
                  "Newman, Marine Hydrodynamics, ch. 4; Kirchhoff's equations for the impulse)",
        "conditions": [f"{rigs.IDEAL_DEPTH:g} m deep, gravity and the viscous hydrodynamics off: only the added mass acts "
                       "(M_A(k) in MuJoCo's mass matrix, C_A(nu) nu, the free joint's Jdot term, the opening's "
                       "dM_A/dk k_dot nu on the body and dT/dk = 1/2 nu' dM_A/dk nu on each hinge)",
                       f"wings' springs (the soft actuators' compliant hinges) at rest at {flap['wings_deg']:g} deg, the "
                       f"wings started {flap['flap_deg']:g} deg beyond: they flap; hinge dampers off; thrown at "
                       f"{flap['velocity']} m/s pitching {flap['rate'][1]:g} rad/s; 2 s",
                       "energy: 1/2 qvel' M qvel (M holding J' M_A J: body + fluid) + the springs' 1/2 kp (q - ctrl)^2; "
                       "impulse: rows of M qvel (world frame)"],
        "checks": checks, "runs": res, "data_file": None,
        "points": [{"run": k, **{q: v for q, v in r.items() if not isinstance(v, list)}} for k, r in res.items()],
        "tables_md": _table(["run", "largest energy change", "linear impulse", "angular impulse", "wing deg",
                             "fluid's share of the energy", "springs' largest share"], rows),
        "tolerance_reason": "The case's bound: energy within 0.1 % over 2 s.",
        "why_differ": ("RK4's error at the step: M_A(k) is the C1 cubic through the BEM rows (one a degree), so dT/dk "
                       "is continuous but its derivative jumps at each degree; with the dampers on they take the "
                       "flapping's energy; thrown fast, dT/dk (0.1-1 N m against the springs' 0.05 N m/rad) drives "
                       "the wings onto their stops, whose soft constraint (solreflimit 4 ms) is dissipative."),
    }
    return _finish(case)


def figure_ideal_flow_hinged(case):
    from .validate_common import _plt

    plt = _plt()
    fig, axs = plt.subplots(3, 1, figsize=(9.5, 8), sharex=True)  # the legends beside the panels: inside they hid curves
    runs = case["runs"]
    main_key = next(iter(runs))
    r = runs[main_key]
    t = np.asarray(r["t"])
    kin, fl, el = (np.asarray(r[k]) for k in ("kinetic", "fluid", "elastic"))
    e0 = kin[0] + el[0]
    axs[0].plot(t, (kin - fl) / e0, label="bodies (MuJoCo)")
    axs[0].plot(t, fl / e0, label="fluid, ½ νᵀ M_A(k) ν")
    axs[0].plot(t, el / e0, label="hinge springs")
    axs[0].plot(t, (kin + el) / e0, "k", lw=1.2, label="total")
    axs[0].set(ylabel="energy / initial", title=f"hinged robot flapping in ideal flow ({main_key})")
    axs[0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    for k, q in runs.items():
        axs[1].plot(q["t"], np.abs(np.asarray(q["energy_rel"])) + 1e-12, label=k)
    axs[1].axhline(case["tolerance"], color="r", ls="--", lw=1, label="tolerance 0.1 %")
    axs[1].set(yscale="log", ylabel="|E / E₀ − 1|", ylim=(1e-9, 1.0))
    axs[1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    axs[2].plot(t, r["wing_left_deg"], label="left wing")
    axs[2].plot(t, r["wing_right_deg"], "--", label="right wing")
    axs[2].set(xlabel="t (s)", ylabel="opening (deg)")
    axs[2].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    return fig


CASES = {
    "ideal_flow_hinged": (case_ideal_flow_hinged, figure_ideal_flow_hinged),
}
