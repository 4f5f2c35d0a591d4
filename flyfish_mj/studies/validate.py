"""`flyfish-mj validate`: the force models held to published data nobody here produced.

Each case runs the package's own force-model functions — the per-step kernel `robot_loads` the
robot runs, and the builder functions that make its constants — with the case's geometry and
fluid as inputs: another body put in the hull's place by studies/bodies.py (no case-specific code
path in physics/), and no constant fitted to the data (nothing in physics/ reads them). Cases:

  suboff_aff1     DARPA SUBOFF bare hull, towing-tank resistance (Liu & Huang 1998): the hull
                  axial drag (ITTC-57 friction line x Hoerner's form factor on the wetted area).
  wedge_slamming  Wagner water entry on a wedge profile (added_mass.wagner_phi_table): the
                  kernel's peak pressure vs deadrise against Wagner's asymptotic and the exact
                  similarity solution; free drops under the momentum-form slamming load vs von
                  Karman (graded) and Zhao, Faltinsen & Aarsnes 1996 (ungraded).
  ground_effect   each ground-effect model's k_D vs Fink & Lastinger 1961, AR 1, 2, 4, 6.
  added_mass      the kernel's strip added mass on prolate spheroids vs Lamb; fin plates vs DNV;
                  the virtual tow tank's measurement (rigs.tow_tank) vs the kernel's M_A.

run_validation(out_dir) computes every case, then writes validation.md, validation.json and one
PNG per case (each atomically, only once everything is computed) and returns the results.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..errors import ConfigError
from ..outputs import write_bytes_atomic, write_text_atomic
from ..params import Params
from ..physics import breakdown
from ..physics import geometry as geo
from ..physics import ground_effect as ge
from ..physics import layout as L
from ..physics.added_mass import N_TRI, add_plate_at, entry_tables
from ..physics.fins import fin_row, make_fin, make_wing_fin, plate_added_mass_coefficient
from ..physics.hull import hull_wetted_area, lamb_coefficients, make_hull_strips
from ..physics.hydrodynamics import ittc57_friction
from ..physics.loads import robot_loads, workspace_size
from . import bodies
from .validate_common import _abs_pct, _check, _finish, _fmt, _pct, _plt, _table, _tol  # noqa: F401

DATA_DIR = Path(__file__).resolve().parents[1] / "data" / "validation"
CASE_NAMES = ("suboff_aff1", "wedge_slamming", "ground_effect", "added_mass", "added_mass_bem", "float_periods_bem",
              "rao_bem", "ideal_flow_hinged", "wedge_drop")

# ITTC Recommended Procedure 7.5-02-01-03 (2011) "Fresh Water and Seawater Properties", 15 deg C
WATER_15C = {"rho": 999.1026, "nu": 1.1386e-6,
             "source": "ITTC 7.5-02-01-03 (2011) fresh water at 15 deg C: rho 999.1026 kg/m^3, nu 1.1386e-6 m^2/s"}
GRAVITY = 9.81
DEEP = 100.0  # m under the surface: every strip fully wet, phi = 1


# ================================================================================================
# data files
# ================================================================================================
def read_data(name: str) -> dict[str, Any]:
    """Returns {file, source (the '#' lines), header, rows} of a data CSV in DATA_DIR."""
    text = (DATA_DIR / name).read_text(encoding="utf-8")
    src, body = [], []
    for line in text.splitlines():
        (src if line.startswith("#") else body).append(line)
    rows = list(csv.reader(body))
    header, data = rows[0], [r for r in rows[1:] if r]

    def num(v: str):
        try:
            return float(v)
        except ValueError:
            return v
    return {"file": name, "source": " ".join(s.lstrip("# ").strip() for s in src), "header": header,
            "rows": [[num(v) for v in r] for r in data]}


def _col(d: dict[str, Any], name: str) -> np.ndarray:
    i = d["header"].index(name)
    return np.array([r[i] for r in d["rows"]], float)


def _rel(model, ref) -> float:
    return float(model) / float(ref) - 1.0


# ================================================================================================
# the kernel on a body
# ================================================================================================
_C_ROBOT: list[float] | None = None


def robot_constants() -> list[float]:
    """Returns (a copy of) the robot's constants C for the default parameters, built once."""
    global _C_ROBOT
    if _C_ROBOT is None:
        _C_ROBOT = bodies.robot_constants(Params())
    return list(_C_ROBOT)


def body(strips, length: float, rho: float, nu: float | None = None) -> list[float]:
    """Returns C of the bare body `strips` (length m) in water rho kg/m^3 (nu m^2/s: default the
    robot's) in place of the robot's hull, fins and wings removed."""
    C = bodies.body_constants(robot_constants(), strips, length, rho=rho, crossflow_cd=Params().hydro.crossflow_cd)
    if nu is not None:
        C[L.C_NU_WATER] = nu
    return C


def evaluate(C: list[float], z: float, v_world=(0.0, 0.0, 0.0)) -> list[float]:
    """Returns the kernel's breakdown O (robot_loads) of the body in C level, its origin at height
    z (m, still surface at 0), moving at v_world (m/s), wings folded, nothing turning."""
    n = int(C[L.C_N_STRIPS])
    S = [0.0] * L.N_STATE
    S[L.S_POS + 2] = z
    S[L.S_R] = S[L.S_R + 4] = S[L.S_R + 8] = 1.0
    S[L.S_V:L.S_V + 3] = v_world
    O = [0.0] * L.N_OUT
    robot_loads(C, S, O, [0.0] * workspace_size(n))
    return O


def added_mass_matrix(O: list[float]) -> np.ndarray:
    """Returns the 6x6 M_A (body frame, about the origin) of a breakdown O."""
    return np.array(breakdown.added_mass_matrix(O))


# ================================================================================================
# case 1: SUBOFF AFF-1 resistance
# ================================================================================================
SUBOFF_N_STRIPS = 40  # as the robot's hull
SUBOFF_PUBLISHED = {"wetted_area": 5.98, "l_over_d": 8.57}
RETIRED_AXIAL_CD = 0.08  # hydro.axial_cd, the constant C_D on frontal area the hull model used before ITTC-57 friction replaced it


def suboff_strips(n: int = SUBOFF_N_STRIPS):
    """Returns SUBOFF's strip table (n strips) from the Groves et al. profile."""
    return bodies.body_strips(bodies.suboff_profile, bodies.SUBOFF_LENGTH, bodies.SUBOFF_RADIUS,
                              bodies.SUBOFF_RADIUS, n, breakpoints=bodies.SUBOFF_BREAKPOINTS)


def axial_drag(C: list[float], u: float) -> float:
    """Returns the kernel's hydrodynamic axial force magnitude (N) on the deep body of C at speed u."""
    return -evaluate(C, -DEEP, (u, 0.0, 0.0))[L.O_HYDRO_F]


def retired_drag(rho: float, u: float, frontal_area: float) -> float:
    """Returns the retired model's axial drag 1/2 rho C_D A_f u^2 (N), C_D = RETIRED_AXIAL_CD."""
    return 0.5 * rho * RETIRED_AXIAL_CD * frontal_area * u * u


def robot_hull_drag_table(speeds=(1.0, 2.0, 5.0, 10.0)) -> list[dict[str, float]]:
    """Returns the robot's bare hull fully wet, default water: the kernel's axial drag vs the retired
    constant at `speeds` (m/s)."""
    p = Params()
    env = p.environment
    st = make_hull_strips(40)
    C = body(st, geo.HULL_LENGTH, env.water_density, env.water_viscosity)
    s_wet = hull_wetted_area(st)
    out = []
    for u in speeds:
        new, old = axial_drag(C, u), retired_drag(env.water_density, u, st.frontal_area)
        q = 0.5 * env.water_density * u * u * s_wet
        out.append({"u": u, "re": u * geo.HULL_LENGTH / env.water_viscosity, "model_N": new, "retired_N": old,
                    "ratio": new / old, "ct_model": new / q, "ct_retired": old / q})
    return out


def case_suboff() -> dict[str, Any]:
    d = read_data("suboff_aff1_resistance.csv")
    rho, nu = WATER_15C["rho"], WATER_15C["nu"]
    st = suboff_strips()
    length = bodies.SUBOFF_LENGTH
    C = body(st, length, rho, nu)
    s_wet, ff = C[L.C_HULL_SWET], C[L.C_HULL_FF]
    vol_x, area_x = bodies.exact_volume_and_area(bodies.suboff_profile, length, bodies.SUBOFF_RADIUS,
                                                 bodies.SUBOFF_BREAKPOINTS)
    speeds, r_data = _col(d, "speed_m_s"), _col(d, "total_resistance_N")
    ct_budak = _col(d, "Ct_x1000_Budak2023") / 1000.0
    pts, err, err_old = [], [], []
    for v, rd, cb in zip(speeds, r_data, ct_budak):
        re = v * length / nu
        r_new, r_old = axial_drag(C, v), retired_drag(rho, v, st.frontal_area)
        q_s = 0.5 * rho * v * v * s_wet
        err.append(_rel(r_new, rd))
        err_old.append(_rel(r_old, rd))
        pts.append({"speed_m_s": v, "re": re, "data_N": rd, "model_N": r_new, "rel_error": err[-1],
                    "retired_cd_N": r_old, "retired_rel_error": err_old[-1], "cf_ittc57": ittc57_friction(re),
                    "ct_model": r_new / q_s, "ct_data": rd / q_s, "ct_budak2023": cb})
    robot = robot_hull_drag_table()
    rst = make_hull_strips(40)
    checks = [
        _check("total resistance, (1+k) C_F(Re) S through robot_loads, 6 speeds", err, 0.10),
        _check("wetted area of the 40-strip table (hull_wetted_area) vs published 5.98 m^2",
               [_rel(s_wet, SUBOFF_PUBLISHED["wetted_area"])], 0.01, "geometry: profile equations + strip table",
               headline=False),
        _check("L/D from the profile vs published 8.57", [_rel(length / (2 * bodies.SUBOFF_RADIUS),
                                                                SUBOFF_PUBLISHED["l_over_d"])], 0.01,
               headline=False),
        _check("retired constant C_D = 0.08 on frontal area (for comparison)", err_old, 0.10,
               "not the model; shown to size what replacing it changed", graded=False),
    ]
    implied = [p["ct_data"] / p["cf_ittc57"] for p in pts]
    case = {
        "case": "suboff_aff1",
        "title": "DARPA SUBOFF AFF-1 bare hull: towing-tank total resistance",
        "source": d["source"],
        "data_file": d["file"],
        "conditions": [
            "Hull from the closed-form profile of Groves, Huang & Chang (1989) DTRC/SHD-1298-01 (bow, parallel "
            f"middle body, afterbody, cap), cut into {st.n} equal-length strips exactly as the robot's hull "
            "(studies/bodies.body_strips, equal-volume sections at the slice centroids), put in the robot's place "
            "by the builder's own hull_block; fins, wings and propeller removed.",
            f"Water: {WATER_15C['source']} (tank temperature not stated by Liu & Huang).",
            "Deeply submerged (no wave resistance), zero incidence, tripped (wires at 5 % in the tests); "
            f"Re = V L / nu = {pts[0]['re']:.2e} - {pts[-1]['re']:.2e}.",
            "Model (physics/hydrodynamics.hull_axial_drag inside robot_loads, read as the breakdown's "
            f"hydrodynamic x force): fx = -1/2 rho (1+k) C_F(Re) S |u| u, C_F ITTC-1957, 1 + k = 1 + 1.5 (d/l)^1.5 "
            f"+ 7 (d/l)^3 (Hoerner 1965) = {ff:.4f} at l/d = {length / (2 * bodies.SUBOFF_RADIUS):.3f}, "
            f"S = {s_wet:.4f} m^2 (hull_wetted_area of the strips).",
            f"Retired model for comparison: 1/2 rho C_D A_f u^2, C_D = {RETIRED_AXIAL_CD}, A_f = {st.frontal_area:.4f} m^2.",
        ],
        "geometry": {"length_m": length, "max_diameter_m": 2 * bodies.SUBOFF_RADIUS,
                     "l_over_d": length / (2 * bodies.SUBOFF_RADIUS), "volume_exact_m3": vol_x,
                     "volume_strips_m3": st.hull_volume, "wetted_area_exact_m2": area_x,
                     "wetted_area_strips_m2": s_wet, "wetted_area_perimeter_sum_m2": float(sum(st.wetted_area)),
                     "form_factor": ff, "frontal_area_m2": st.frontal_area},
        "points": pts,
        "robot": {"length_m": geo.HULL_LENGTH, "wetted_area_m2": hull_wetted_area(rst), "fineness": rst.fineness,
                  "form_factor": float(robot_constants()[L.C_HULL_FF]), "frontal_area_m2": rst.frontal_area,
                  "water_density": Params().environment.water_density,
                  "water_viscosity": Params().environment.water_viscosity, "table": robot},
        "checks": checks,
        "tolerance_reason": (
            "10 % (the case's bound), against data tighter than that: a towing-tank table (repeat scatter ~1-2 %); "
            "the unknown tank temperature (10-20 deg C) moves nu by +-15 %, hence C_F by only +-1.5 % and rho by "
            "0.1 %. The tolerance is what a correlation-line model can claim: ITTC-57 and Hoerner's 1 + k are each "
            "fits with several per cent scatter on bodies of revolution."),
        "why_differ": (
            "The measured C_T falls more slowly with Re than ITTC-57 x a constant 1 + k: the implied form factor "
            f"C_T/C_F rises from {implied[0]:.3f} at {pts[0]['speed_m_s']:.1f} m/s to {implied[-1]:.3f} at "
            f"{pts[-1]['speed_m_s']:.1f} m/s (Hoerner: {ff:.3f}), so the model drifts low with speed: the trip "
            "wires' drag and the afterbody's pressure drag are a larger share than Hoerner's fit, and ITTC-57 is "
            "a ship-model line, not a body-of-revolution one."),
    }
    return _finish(case)


# ================================================================================================
# case 2: wedge slamming
# ================================================================================================
WEDGE_SAMPLES = 200  # penetrations sampled through the Wagner phase per deadrise
WEDGE_STRIPS = 8  # strips of the prism (all alike: a 2-D section over its length)
WEDGE_LENGTH_OVER_BREADTH = 400.0  # prism length / breadth: Lamb's 3-D weight k2 -> 1 (2-D flow)
VK_DEADRISES = (10.0, 20.0, 30.0, 40.0)  # free drops checked against von Karman
VK_DROP = {"breadth": 0.50, "mass_per_m": 241.0, "v0": 6.15, "rho": 1000.0}
ZHAO = {"deadrise_deg": 30.0, "breadth": 0.50, "rig_length": 1.0, "section_length": 0.20,
        "mass": 241.0, "v0": 6.15, "rho": 1000.0}


def wedge_profile(x):
    """Returns a wedge's bottom height above its keel (in chine heights) at half-breadth x (in
    half-breadths): f(x) = x, the section profile added_mass.wagner_phi_table takes."""
    return np.asarray(x, float)


def wedge_slope(x):
    """Returns the wedge profile's slope, 1 (in chine heights per half-breadth)."""
    return np.ones_like(np.asarray(x, float))


def wedge_body(deadrise_deg: float, breadth: float, rho: float, length: float | None = None) -> tuple[list[float], float]:
    """Returns (C, chine height H m) of a long prism of wedge sections in the hull's place: the
    hull block of a constant section W = breadth/2, H = W tan(beta), and the entry tables the builder
    makes from the wedge profile (added_mass.entry_tables: Wagner's phi and MLM's kappa for the aspect
    H/W = tan(beta), continued past the knuckles on the tangent body) in place of the ellipse's.
    Viscous hydrodynamics off (the theories are potential flow)."""
    w = 0.5 * breadth
    h = w * math.tan(math.radians(deadrise_deg))
    length = WEDGE_LENGTH_OVER_BREADTH * breadth if length is None else length
    C = body(bodies.body_strips(bodies.prism_profile, length, w, h, WEDGE_STRIPS), length, rho)
    phi, kap, step, nc = entry_tables(wedge_profile, h / w, wedge_slope, knuckle=True)
    C = bodies.with_wagner_table(C, phi, step, kap, nc)
    C[L.C_HYDRO_ON] = 0.0
    return C, h


def wagner_end(C: list[float]) -> float:
    """Returns the normalised penetration where the Wagner phase ends (the chine wets)."""
    return (int(C[L.C_WAGNER_NC]) - 1) * C[L.C_WAGNER_STEP]


def wedge_cp_samples(deadrise_deg: float, samples: int = WEDGE_SAMPLES) -> np.ndarray:
    """Returns Cp_max = O_SLAM_P / (rho V^2) of the kernel (robot_loads' peak Wagner pressure) for a
    wedge entering at constant V = 1 m/s, at `samples` penetrations through the Wagner phase."""
    rho = 1000.0
    C, h = wedge_body(deadrise_deg, 1.0, rho)
    zs = (np.arange(samples) + 0.5) / samples * wagner_end(C)
    return np.array([evaluate(C, h * (1.0 - z), (0.0, 0.0, -1.0))[L.O_SLAM_P] / rho for z in zs])


def rig_plate_ratio(c: float, rig_length: float) -> float:
    """Returns the 3-D over 2-D added mass of a wetted rectangle rig_length x 2c: DNV's rectangular-plate
    coefficient C_A(long / short) (fins.plate_added_mass_coefficient, DNV-RP-H103 Table A-2; C_A -> 1
    for an infinitely long strip). Water entry of a flat plate (phi = 0 on the free surface) has half
    the plate's infinite-fluid added mass in 3-D as in 2-D, so the ratio carries over."""
    two_c = max(2.0 * c, 1e-12)
    return plate_added_mass_coefficient(max(rig_length, two_c) / min(rig_length, two_c))


def wedge_drop(deadrise_deg: float, breadth: float, mass_per_m: float, v0: float, *, rho: float = 1000.0,
               gravity: float = GRAVITY, t_end: float | None = None, steps: int = 2000,
               rig_length: float | None = None) -> dict[str, np.ndarray]:
    """Returns the time histories of a wedge section (deadrise, breadth m, drop mass per metre kg/m)
    falling keel first into still water, t = 0 at keel contact with downward speed v0: the heave
    equation MuJoCo integrates, (M + M_A33) dw/dt = -M g + F_slam, with M_A33 (O_MA) and the
    momentum-form entry load F_slam (O_SLAM_F) from the kernel's robot_loads; RK4. Per metre of
    section (the prism is long: 2-D). Buoyancy and the Coriolis terms are left out (nil in heave);
    t_end: default the model's chine-wetting time x 1.2. Keys: t, z (penetration), v (downward
    speed), force (the water's vertical force per metre, up, N/m: the entry load plus the added
    mass's -M_A33 dw/dt, d(m_a V)/dt in all; what a force gauge on the section reads), m_a (kg/m),
    r (the 3-D factor), chine_height, z_chine.

    rig_length (m): the drop is a rig of that length, not a 2-D section: its added mass is the
    section's times r = rig_plate_ratio(c, rig_length) of the wetted rectangle (c: Wagner's half width,
    held at the half beam past the chine) and its entry load is the momentum form of that,
    r F_slam + (dr/dt) m_a V; the mass per metre stays mass_per_m."""
    from ..physics import added_mass as am

    C, h = wedge_body(deadrise_deg, breadth, rho)
    length = WEDGE_LENGTH_OVER_BREADTH * breadth
    mass = mass_per_m * length
    z_chine = wagner_end(C) * h
    w = 0.5 * breadth

    def three_d(pen, v):
        if rig_length is None or pen <= 0.0:
            return 1.0, 0.0
        zeta = pen / h
        if zeta < wagner_end(C):  # Wagner's c = W sqrt(2 phi), c_dot = W dc_hat/dzeta zeta_dot
            c = w * math.sqrt(2.0 * am.immersion_factor(C, zeta)[0])
            cdot = w * am.wagner_half_width_rate(C, zeta) * v / h
        else:
            c, cdot = w, 0.0
        e = 1e-6 * w
        r = rig_plate_ratio(c, rig_length)
        lo = max(c - e, 0.0)
        drdc = (rig_plate_ratio(c + e, rig_length) - rig_plate_ratio(lo, rig_length)) / (c + e - lo)
        return r, drdc * cdot

    def rhs(pen, v):
        O = evaluate(C, h - pen, (0.0, 0.0, -v))
        r, rdot = three_d(pen, v)
        m2 = O[L.O_MA + 5]
        m = r * m2
        f = r * (O[L.O_SLAM_F + 2] + O[L.O_AM_F + 2]) + rdot * m2 * v
        dv = (mass * gravity - f) / (mass + m)
        # the water's whole force on the section, up: the entry load and the added-mass inertia -M_A33 dw/dt
        return v, dv, m, f + m * dv

    if t_end is None:
        t_end = 1.2 * z_chine / v0 * (1.0 + 0.5 * rho * math.pi ** 3 * z_chine ** 2 * length
                                      / (8.0 * math.tan(math.radians(deadrise_deg)) ** 2 * mass))
    dt = t_end / steps
    ts = np.arange(steps + 1) * dt
    z_, v_, f_, m_ = (np.zeros(steps + 1) for _ in range(4))
    z, v = 0.0, v0
    for i in range(steps + 1):
        k1z, k1v, m, f = rhs(z, v)
        z_[i], v_[i], m_[i], f_[i] = z, v, m, f
        if i == steps:
            break
        k2z, k2v, _, _ = rhs(z + 0.5 * dt * k1z, v + 0.5 * dt * k1v)
        k3z, k3v, _, _ = rhs(z + 0.5 * dt * k2z, v + 0.5 * dt * k2v)
        k4z, k4v, _, _ = rhs(z + dt * k3z, v + dt * k3v)
        z += dt / 6.0 * (k1z + 2 * k2z + 2 * k3z + k4z)
        v += dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return {"t": ts, "z": z_, "v": v_, "force": f_ / length, "m_a": m_ / length, "chine_height": h,
            "z_chine": z_chine, "r": np.array([three_d(p, 1.0)[0] for p in z_])}


def mlm_kappa_wedge(deadrise_deg: float) -> float:
    """Returns the Modified Logvinovich Model's velocity force on a wedge over Wagner's, closed form
    (Korobkin 2004): with k = tan(beta), q = c_dot / V = pi / (2k), the pressure is positive on
    |x| < c sin(theta0), cos(theta0) = [q (1 + k^2) - sqrt(q^2 (1 + k^2)^2 - k^2)] / k^2, and
    F_v = 2 rho c V^2 [q theta0 - sin(theta0) / 2 - (atanh sin(theta0) - sin(theta0)) / (2 (1 + k^2))]
    against Wagner's rho pi c q V^2: a constant for the wedge (similarity)."""
    k = math.tan(math.radians(deadrise_deg))
    q = 0.5 * math.pi / k
    u0 = (q * (1.0 + k * k) - math.sqrt(q * q * (1.0 + k * k) ** 2 - k * k)) / (k * k)
    th0 = math.acos(u0)
    s0 = math.sin(th0)
    return 2.0 * (q * th0 - 0.5 * s0 - (math.atanh(s0) - s0) / (2.0 * (1.0 + k * k))) / (math.pi * q)


def mlm_drop_closed_form(t: np.ndarray, deadrise_deg: float, mass_per_m: float, v0: float,
                         rho: float = 1000.0) -> np.ndarray:
    """Returns V(t) of a wedge section under the kernel's entry model, no gravity, in closed form:
    (M + m) dV/dt = -kappa m_dot V with Wagner's m = rho pi c^2 / 2, c = (pi / 2) z / tan(beta) and
    MLM's constant kappa (mlm_kappa_wedge) gives V = V0 (1 + m / M)^(-kappa) (kappa = 1: von Karman's
    M V0 / (M + m)); t(z) = int_0^z (1 + a s^2)^kappa ds / V0, a = rho pi^3 / (8 tan^2 beta M), by
    24-point Gauss-Legendre, inverted by Newton; valid until the chine wets."""
    tb = math.tan(math.radians(deadrise_deg))
    a = rho * math.pi ** 3 / (8.0 * tb * tb * mass_per_m)
    kap = mlm_kappa_wedge(deadrise_deg)
    gx, gw = np.polynomial.legendre.leggauss(24)

    def t_of(z):
        s = 0.5 * z * (gx + 1.0)
        return 0.5 * z * float(np.sum(gw * (1.0 + a * s * s) ** kap)) / v0

    out = np.zeros_like(np.asarray(t, float))
    for i, ti in enumerate(np.asarray(t, float)):
        z = v0 * ti
        for _ in range(60):
            z -= (t_of(z) - ti) * v0 / (1.0 + a * z * z) ** kap
        out[i] = v0 * (1.0 + a * z * z) ** (-kap)
    return out


def case_wedge(drops: bool = True) -> dict[str, Any]:
    d = read_data("wedge_cpmax_vs_deadrise.csv")
    beta = _col(d, "deadrise_deg")
    eim, asm, com = _col(d, "EIM"), _col(d, "ASM"), _col(d, "COM")
    pts, e_asm, e_eim = [], [], []
    for b, ei, asv, co in zip(beta, eim, asm, com):
        cp = wedge_cp_samples(b)
        worst = float(cp[np.argmax(np.abs(cp / asv - 1.0))])  # what a simulation would record as its peak
        p = {"deadrise_deg": b, "EIM": ei, "ASM": asv, "COM": co,
             "wagner_closed_form": math.pi ** 2 / (8.0 * math.tan(math.radians(b)) ** 2),
             "model_worst": worst, "model_median": float(np.median(cp)),
             "rel_error_asm": _rel(worst, asv), "rel_error_eim": _rel(worst, ei), "rel_error_com": _rel(worst, co)}
        pts.append(p)
        e_asm.append(p["rel_error_asm"])
        if 10.0 <= b <= 40.0:
            e_eim.append(p["rel_error_eim"])
    checks = [
        _check("Cp_max (robot_loads' O_SLAM_P) vs Wagner asymptotic ASM, deadrise 1-40 deg", e_asm, 0.01,
               f"worst of {WEDGE_SAMPLES} penetrations through the Wagner phase"),
        _check("Cp_max vs exact similarity solution EIM, deadrise 10-40 deg", e_eim, 0.25),
    ]
    case = {
        "case": "wedge_slamming",
        "title": "Wagner water entry of a 2-D wedge: peak pressure and free drops",
        "points": pts,
        "checks": checks,
    }
    src, files = [d["source"]], [d["file"]]
    if drops:
        case["drop"] = _wedge_drops(checks)
        zd = read_data("zhao1996_wedge_drop_digitised.csv")
        src.append("Drop test: " + zd["source"])
        files.append(zd["file"])
    eim_band = [abs(p["rel_error_eim"]) for p in pts if 10.0 <= p["deadrise_deg"] <= 40.0]
    case.update({
        "source": " || ".join(src),
        "data_file": ", ".join(files),
        "conditions": [
            "Constant-speed 2-D entry, gravity neglected (as the similarity solution). A prism of wedge sections "
            f"(breadth B, chine height H = B/2 tan beta, length {WEDGE_LENGTH_OVER_BREADTH:g} B so Lamb's 3-D weight "
            "is 1: 2-D flow) in the hull's place; its Wagner table made by the builder's wagner_phi_table from the "
            "wedge profile f(x) = x instead of the ellipse's. The kernel's robot_loads at each penetration reports "
            "the peak Wagner pressure O_SLAM_P = 1/2 rho c_dot^2 (added_mass_loads); Cp_max = O_SLAM_P / (rho V^2), "
            f"{WEDGE_SAMPLES} penetrations through the Wagner phase, the worst one graded.",
            "Free drops: (M + M_A33) dw/dt = -M g + F_slam, M_A33 and the entry load F_slam (-kappa dM_A/dt nu, "
            "O_SLAM_F: MLM's share kappa of the momentum form) from robot_loads, RK4 (2000 steps); per metre of section.",
            f"MLM drop checks: no gravity, B = {VK_DROP['breadth']} m, {VK_DROP['mass_per_m']:g} kg/m, "
            f"V0 = {VK_DROP['v0']} m/s, deadrise {', '.join(f'{x:g}' for x in VK_DEADRISES)} deg, until the chine wets.",
            "Zhao et al. 1996 rig: 30 deg, B = 0.50 m, 1.0 m rig (0.2 m measuring section), M = 241 kg, "
            "V0 = 6.15 m/s, rho = 1000 kg/m^3 (not stated), g = 9.81 m/s^2.",
        ],
        "tolerance_reason": (
            "1 % against ASM: the model implements Wagner's theory and ASM is Wagner's asymptotic solution "
            "(pi^2 / (8 tan^2 beta) exactly), so only the table's discretisation may differ. 25 % against EIM for "
            "10-40 deg (the case's bound): EIM is exact (numerical, Wang & Faltinsen 2017), and Wagner's "
            "flat-plate linearisation over-predicts it by a few per cent there, diverging below ~5 deg where both "
            "blow up. Drops: the load kappa m_a_dot V with a wedge's constant kappa must give V = V0 (1 + m_a/M)^-kappa "
            "exactly (1e-4: RK4 on a piecewise-linear table), the closed-form MLM drop (kappa from Korobkin's closed "
            "form, Wagner's c) to 1 % (table discretisation). The peak pressure stays Wagner's 1/2 rho c_dot^2: MLM's "
            "own is further from EIM at 30 deg (+39 %). The drop test is not graded here (the wedge_drop case "
            "grades it): read by eye (+-250 N, +-0.05 m/s)."),
        "why_differ": (
            "The model is Wagner's theory: it differs from the exact similarity solution by Wagner's own "
            f"{100 * min(eim_band):.0f}-{100 * max(eim_band):.0f} % at 10-40 deg (the linearised free surface "
            "over-predicts the jet root's speed at larger deadrise)."
            + (f" Drop: MLM's share of Wagner's momentum-form load gives {case['drop']['force_ratio_early']:.2f}x "
               "the measured section force before the chine wets (Wagner's alone: 1.73x; their paper found Wagner "
               "high at this deadrise); past the chine the continued body's force stays above the measured one, "
               "which falls as the flow separates from the knuckles (the wedge_drop case)." if drops else "")),
    })
    return _finish(case)


def _zhao_series(name: str) -> tuple[np.ndarray, np.ndarray]:
    """Returns (t s, value) of one digitised series of the Zhao et al. 1996 drop test."""
    rows = [r for r in read_data("zhao1996_wedge_drop_digitised.csv")["rows"] if r[0] == name]
    return np.array([r[1] for r in rows]), np.array([r[2] for r in rows])


def _zhao_drop(gravity: float = GRAVITY, three_d: bool = True) -> dict[str, Any]:
    """Returns wedge_drop of the Zhao et al. rig (30°, its mass per metre of rig length) to 25 ms: the
    1.0 m rig in 3-D (rig_plate_ratio) or, three_d=False, its section in 2-D."""
    z = ZHAO
    return wedge_drop(z["deadrise_deg"], z["breadth"], z["mass"] / z["rig_length"], z["v0"], rho=z["rho"],
                      gravity=gravity, t_end=0.025, steps=2500, rig_length=z["rig_length"] if three_d else None)


def _wedge_drops(checks: list[dict[str, Any]]) -> dict[str, Any]:
    """Runs the drops; appends their checks; returns the drop results."""
    vk = []
    for b in VK_DEADRISES:
        r = wedge_drop(b, VK_DROP["breadth"], VK_DROP["mass_per_m"], VK_DROP["v0"], rho=VK_DROP["rho"],
                       gravity=0.0)
        wag = r["z"] < r["z_chine"]
        kap = mlm_kappa_wedge(b)
        same = VK_DROP["v0"] * (1.0 + r["m_a"] / VK_DROP["mass_per_m"]) ** (-kap)
        closed = mlm_drop_closed_form(r["t"][wag], b, VK_DROP["mass_per_m"], VK_DROP["v0"], VK_DROP["rho"])
        vk.append({"deadrise_deg": b, "kappa": kap, "t_chine_s": float(r["t"][wag][-1]),
                   "v_at_chine_m_s": float(r["v"][wag][-1]),
                   "err_same_m_a": float(np.max(np.abs(r["v"][wag] / same[wag] - 1.0))),
                   "err_closed_form": float(np.max(np.abs(r["v"][wag] / closed - 1.0)))})
    checks.append(_check("free drop, no gravity: V vs V0 (1 + m_a/M)^-kappa with the kernel's m_a (Wagner phase)",
                         [p["err_same_m_a"] for p in vk], 1e-4,
                         "the entry load is kappa m_a_dot V, kappa MLM's constant on a wedge", headline=False))
    checks.append(_check("free drop, no gravity: V vs the closed-form MLM drop (Wagner's c, MLM's kappa)",
                         [p["err_closed_form"] for p in vk], 0.01, "the wedge tables inside the kernel",
                         headline=False))
    z = ZHAO
    rig, nog = _zhao_drop(three_d=False), _zhao_drop(gravity=0.0, three_d=False)
    wag = nog["z"] < nog["z_chine"]
    tf, fm = _zhao_series("force_meas_N")
    tn, fn = _zhao_series("force_nonlinear_N")
    tv, vm = _zhao_series("velocity_meas_m_s")
    f_sec = rig["force"] * z["section_length"]
    pts = []
    for tt in sorted(set(np.round(np.concatenate([tf, tv]), 5))):
        if tt <= 0.0:
            continue
        pts.append({"t_s": float(tt),
                    "force_meas_N": float(np.interp(tt, tf, fm)) if tt <= tf[-1] else None,
                    "force_nonlinear_N": float(np.interp(tt, tn, fn)),
                    "force_model_N": float(np.interp(tt, rig["t"], f_sec)),
                    "v_meas_m_s": float(np.interp(tt, tv, vm)),
                    "v_model_m_s": float(np.interp(tt, rig["t"], rig["v"]))})
    early = [p for p in pts if 0.002 < p["t_s"] <= 0.0075]
    ratio_early = float(np.mean([p["force_model_N"] / p["force_meas_N"] for p in early]))
    checks.append(_check("Zhao et al. 1996 drop: velocity 2.5-25 ms", [p["v_model_m_s"] / p["v_meas_m_s"] - 1.0
                                                                      for p in pts], 0.05,
                         "informative: read by eye, +-0.05 m/s", graded=False))
    i_pk = int(np.argmax(f_sec))
    step = 10
    return {"points": pts, "von_karman": vk, "t_chine_wet_s": float(nog["t"][wag][-1]),
            "peak_force_model_N": float(f_sec[i_pk]), "t_peak_model_s": float(rig["t"][i_pk]),
            "peak_force_meas_N": float(np.max(fm)), "t_peak_meas_s": float(tf[int(np.argmax(fm))]),
            "force_ratio_early": ratio_early,
            "history": {"t": rig["t"][::step].tolist(), "v": rig["v"][::step].tolist(),
                        "force_section_N": f_sec[::step].tolist(), "v_nogravity": nog["v"][::step].tolist()}}


# ---- wedge_drop: the Zhao et al. drop through the chine wetting, graded ----------------------------
WEDGE_DROP_TOLERANCE = 0.10  # the case's bound on the drop velocity, 2.5-25 ms


def _integrated_force_velocity(t_out, tf, ff, per_m: float, mass_per_m: float, v0: float) -> np.ndarray:
    """Returns V(t_out) of a drop under a given section force (tf s, ff N on a section of per_m m):
    V = V0 + g t - int F / (per_m M) dt (trapezoid on a 10 us grid): what that force would do to the
    rig if every metre of it carried it (2-D)."""
    ft = np.linspace(0.0, float(t_out[-1]), 2501)
    f = np.interp(ft, tf, ff) / per_m
    v = v0 + GRAVITY * ft - np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(ft))]) / mass_per_m
    return np.interp(t_out, ft, v)


def case_wedge_drop() -> dict[str, Any]:
    """Returns the case: the 30 deg wedge of Zhao et al. 1996 dropped at 6.15 m/s, its velocity
    2.5-25 ms against the measured one, through the chine wetting: the kernel's entry load (MLM share
    kappa of the momentum form; past the knuckles the tangent fictitious-body continuation) on the
    1.0 m x 0.5 m rig with its 3-D factor (rig_plate_ratio), graded; the 2-D section beside it."""
    from ..physics import added_mass as am
    from .validate_common import _table

    z = ZHAO
    m_per_m = z["mass"] / z["rig_length"]
    rig, sec2 = _zhao_drop(), _zhao_drop(three_d=False)
    zd = read_data("zhao1996_wedge_drop_digitised.csv")
    tv, vm = _zhao_series("velocity_meas_m_s")
    tf, fm = _zhao_series("force_meas_N")
    tn, fn = _zhao_series("force_nonlinear_N")
    graded = tv >= 0.0025 - 1e-12
    t, v = rig["t"], rig["v"]
    wag = rig["z"] < rig["z_chine"]
    t_c = float(t[int(np.nonzero(wag)[0][-1])])  # the last step before the chine wets
    f_sec, f_sec2 = rig["force"] * z["section_length"], sec2["force"] * z["section_length"]
    v_meas_f = _integrated_force_velocity(tv[graded], tf, fm, z["section_length"], m_per_m, z["v0"])
    v_nl_f = _integrated_force_velocity(tv[graded], tn, fn, z["section_length"], m_per_m, z["v0"])
    pts = []
    for k, (tt, vv) in enumerate(zip(tv[graded], vm[graded])):
        q = {"t_s": float(tt), "v_meas_m_s": float(vv), "v_model_m_s": float(np.interp(tt, t, v)),
             "v_2d_m_s": float(np.interp(tt, sec2["t"], sec2["v"])),
             "v_meas_force_2d_m_s": float(v_meas_f[k]), "v_nonlinear_force_2d_m_s": float(v_nl_f[k]),
             "force_meas_N": float(np.interp(tt, tf, fm)), "force_model_N": float(np.interp(tt, t, f_sec)),
             "force_2d_N": float(np.interp(tt, sec2["t"], f_sec2)), "force_nonlinear_N": float(np.interp(tt, tn, fn)),
             "r_3d": float(np.interp(tt, t, rig["r"])), "wagner_phase": bool(tt <= t_c)}
        for key, name in (("rel_error", "v_model_m_s"), ("rel_error_2d", "v_2d_m_s"),
                          ("rel_error_meas_force_2d", "v_meas_force_2d_m_s"),
                          ("rel_error_nonlinear_force_2d", "v_nonlinear_force_2d_m_s")):
            q[key] = q[name] / q["v_meas_m_s"] - 1.0
        pts.append(q)
    early = [q for q in pts if q["t_s"] <= 0.0075]
    force_ratio_early = float(np.mean([q["force_2d_N"] / q["force_meas_N"] for q in early]))
    # the wedge's entry tables: phi (Wagner, then the continued body) and kappa (MLM's share)
    C, h = wedge_body(z["deadrise_deg"], z["breadth"], z["rho"])
    zw = wagner_end(C)
    z_end = (int(C[L.C_WAGNER_N]) - 1) * C[L.C_WAGNER_STEP]
    zeta = np.linspace(0.0, z_end + 0.3, 400)
    phi = [am.immersion_factor(C, x)[0] for x in zeta]
    kap = [am.entry_kappa(C, x) for x in zeta]
    checks = [
        _check("Zhao et al. 1996 drop velocity, 2.5-25 ms: the 1.0 m rig (MLM + tangent continuation, DNV plate "
               "3-D factor)", [q["rel_error"] for q in pts], WEDGE_DROP_TOLERANCE),
        _check("the same, the section in 2-D (no 3-D factor)", [q["rel_error_2d"] for q in pts],
               WEDGE_DROP_TOLERANCE, graded=False),
        _check("the rig, before its chine wets", [q["rel_error"] for q in pts if q["wagner_phase"]],
               WEDGE_DROP_TOLERANCE, graded=False),
        _check("reference: the measured section force on every metre of the rig (2-D), integrated",
               [q["rel_error_meas_force_2d"] for q in pts], WEDGE_DROP_TOLERANCE, graded=False),
        _check("reference: Zhao et al.'s nonlinear 2-D force on every metre, integrated",
               [q["rel_error_nonlinear_force_2d"] for q in pts], WEDGE_DROP_TOLERANCE, graded=False),
    ]
    rows = [[f"{1e3 * q['t_s']:.1f}", f"{q['v_meas_m_s']:.2f}", f"{q['v_model_m_s']:.3f}", _pct(q["rel_error"]),
             f"{q['v_2d_m_s']:.3f}", _pct(q["rel_error_2d"]), f"{q['r_3d']:.3f}", f"{q['force_meas_N']:.0f}",
             f"{q['force_2d_N']:.0f}", f"{q['force_model_N']:.0f}", "Wagner's c" if q["wagner_phase"] else "past the chine"]
            for q in pts]
    i25 = pts[-1]
    ipk = max((q for q in pts if q["wagner_phase"]), key=lambda q: q["force_meas_N"])
    case = {
        "case": "wedge_drop",
        "title": "the 30 deg wedge drop of Zhao, Faltinsen & Aarsnes 1996 through the chine wetting",
        "source": "Drop test: " + zd["source"], "data_file": zd["file"],
        "conditions": [
            "Zhao et al. 1996 rig: 30 deg deadrise with knuckles, B = 0.50 m, 1.0 m rig (0.2 m measuring section), "
            "M = 241 kg, V0 = 6.15 m/s, rho = 1000 kg/m^3 (not stated), g = 9.81 m/s^2",
            "section: a long prism of wedge sections in the hull's place, its entry tables from the wedge profile "
            "f(x) = x (added_mass.entry_tables: Wagner's immersion factor phi and MLM's share kappa of the entry "
            f"load; past the knuckles at zeta = {zw:.4f} chine heights the tangent fictitious-body continuation, "
            f"phi reaching the deep value at zeta = {z_end:.3f}); (M + M_A33) dw/dt = -M g + F_slam with M_A33 and "
            "the entry load from the kernel's robot_loads, RK4 (2500 steps of 10 us); per metre",
            "rig: the section's added mass times r = C_A(L / 2c) (DNV's rectangular plate, the wetted rectangle "
            "L x 2c, c Wagner's half width, held at c = B/2 past the chine), its entry load r F_slam + (dr/dt) m_a V "
            f"(r = {min(q['r_3d'] for q in pts):.3f} at the chine)"],
        "checks": checks, "points": pts,
        "t_chine_wet_s": t_c, "m_a_end_kg_m": float(rig["m_a"][-1]),
        "force_ratio_early": force_ratio_early, "peak_force_model_N": float(np.max(f_sec)),
        "peak_force_2d_N": float(np.max(f_sec2)), "t_peak_2d_s": float(sec2["t"][int(np.argmax(f_sec2))]),
        "t_peak_model_s": float(t[int(np.argmax(f_sec))]), "peak_force_meas_N": float(np.max(fm)),
        "t_peak_meas_s": float(tf[int(np.argmax(fm))]),
        "tables": {"zeta": zeta.tolist(), "phi": phi, "kappa": kap, "zeta_chine": zw, "zeta_end": z_end},
        "history": {"t": t[::10].tolist(), "v": v[::10].tolist(), "v_2d": sec2["v"][::10].tolist(),
                    "force_section_N": f_sec[::10].tolist(), "force_section_2d_N": f_sec2[::10].tolist(),
                    "m_a": rig["m_a"][::10].tolist()},
        "tables_md": _table(["t ms", "V measured", "V rig 3-D", "error", "V 2-D", "error", "r 3-D",
                             "F measured N", "F 2-D N", "F rig mean N", "phase"], rows),
        "tolerance_reason": "The case's bound: 10 % on the velocity, 2.5-25 ms (the data: +-0.05 m/s read by eye).",
        "why_differ": (
            f"Before the chine (model: {1e3 * t_c:.1f} ms) the section's MLM force is {force_ratio_early:.2f}x the "
            "measured one at 2.5-7.5 ms (Wagner's was 1.73x); past it the continued body keeps a force "
            f"({i25['force_2d_N']:.0f} N at 25 ms, measured {i25['force_meas_N']:.0f} N, Zhao et al.'s nonlinear "
            f"{i25['force_nonlinear_N']:.0f} N). In 2-D that leaves {_pct(i25['rel_error_2d'])} at 25 ms; the measured "
            f"force itself on every metre of the rig gives {_pct(i25['rel_error_meas_force_2d'])}, the nonlinear one "
            f"{_pct(i25['rel_error_nonlinear_force_2d'])}: the rig loses less momentum than a 2-D section, which "
            f"the plate's 3-D factor (r down to {min(q['r_3d'] for q in pts):.3f} at the chine) gives it: "
            f"{_pct(i25['rel_error'])} at 25 ms. Part of that agreement is cancellation: r is the rig's mean, "
            "so the model's mean force per metre is below the centre section's measurement before the chine "
            f"({ipk['force_model_N']:.0f} N against {ipk['force_meas_N']:.0f} N at {1e3 * ipk['t_s']:.1f} ms; the "
            "measured momentum deficit says about 13 % less than 2-D, r takes off up to 24 %), and the continued "
            "body's force past the chine is above the measured one."),
    }
    return _finish(case)


def figure_wedge_drop(case):
    plt = _plt()
    fig, axs = plt.subplots(1, 3, figsize=(15, 4.3))
    c = case["tables"]
    ax = axs[0]
    ax.plot(c["zeta"], c["phi"], "C0-", lw=1.8, label="φ = m_a / deep (Wagner, then the continued body)")
    ax.plot(c["zeta"], c["kappa"], "C1-", lw=1.8, label="κ = F_MLM / F_Wagner")
    ax.axvline(c["zeta_chine"], color="0.5", ls=":", lw=1)
    ax.text(c["zeta_chine"] + 0.02, 0.1, "chine wets", fontsize=8, color="0.3")
    ax.set(xlabel="penetration ζ (chine heights)", ylabel="table value",
           title="30° wedge: entry tables", ylim=(0.0, 1.05))
    ax.legend(fontsize=8, loc="lower right")
    h = case["history"]
    t = np.array(h["t"]) * 1e3
    pts = case["points"]
    tp = [q["t_s"] * 1e3 for q in pts]
    vm = np.array([q["v_meas_m_s"] for q in pts])
    ax = axs[1]
    ax.fill_between(tp, 0.9 * vm, 1.1 * vm, color="0.85", label="measured ±10 % (tolerance)")
    ax.plot(tp, vm, "ko", label="Zhao et al. 1996 measured (read by eye)")
    ax.plot(t, h["v"], "C0-", label="model: the rig (3-D factor)")
    ax.plot(t, h["v_2d"], "C3--", lw=1.2, label="model: the section in 2-D")
    ax.plot(tp, [q["v_meas_force_2d_m_s"] for q in pts], "C2:", lw=1.2, label="measured force × rig length")
    ax.axvline(case["t_chine_wet_s"] * 1e3, color="0.5", ls=":", lw=1)
    ax.set(xlabel="time after keel contact (ms)", ylabel="drop velocity (m/s)", title="velocity", ylim=(3.5, 6.4))
    ax.legend(fontsize=7, loc="lower left")
    ax = axs[2]
    ax.plot(t, h["force_section_2d_N"], "C3--", lw=1.2, label="model 2-D (0.2 m section)")
    ax.plot(t, h["force_section_N"], "C0-", label="model rig mean × 0.2 m")
    ax.plot(tp, [q["force_nonlinear_N"] for q in pts], "C2:", label="Zhao et al. nonlinear 2-D")
    ax.plot(tp, [q["force_meas_N"] for q in pts], "ko", label="measured (centre section)")
    ax.axvline(case["t_chine_wet_s"] * 1e3, color="0.5", ls=":", lw=1)
    ax.set(xlabel="time after keel contact (ms)", ylabel="vertical force (N)", title="force on the measuring section")
    ax.legend(fontsize=7)
    for a in axs:
        a.grid(alpha=0.3)
    fig.tight_layout()
    return fig


# ================================================================================================
# case 3: ground effect
# ================================================================================================
GE_ARS = (1.0, 2.0, 4.0, 6.0)
GE_GRADED_MIN_HB = 0.088  # the graded range: h/b >= 0.088
ROBOT_HB = (0.05, 0.5)  # the robot's range of h/b in a glide near the water


def robot_open_aspect_ratio() -> float:
    """Returns the open wing pair's aspect ratio b^2 / S as build_constants computes it."""
    rb = Params().robot
    return geo.wing_span(rb.wing_arm_length, rb.wing_root_spacing, 0.5 * math.pi) ** 2 / (
        2.0 * geo.wing_area(rb.wing_arm_length, 0.5 * math.pi))


def ge_kd(name: str, h_over_b: float, ar: float) -> float:
    """Returns the model's k_D at h/b and AR: the factor air_loads applies to the induced drag at the
    C_L the wing produces (it replaces K CL^2 by k_D K (k_L CL)^2 and scales CL by k_L)."""
    return ge.factors(ge.make_ground_effect(name, ar), h_over_b, ar)[1]


def case_ground_effect() -> dict[str, Any]:
    d = read_data("ground_effect_induced_drag_fink_lastinger.csv")
    hb, kd = _col(d, "h_over_b"), _col(d, "CDi_ground_over_CDi_inf")
    models = [m for m in ge.MODEL_NAMES if m != "none"]
    default = Params().ground_effect.model
    ar_robot = robot_open_aspect_ratio()
    ars = list(GE_ARS) + [ar_robot]
    pts, stats = [], {}
    for m in models:
        errs, errs_robot = [], []
        for ar in ars:
            for x, y in zip(hb, kd):
                e = _rel(ge_kd(m, x, ar), y)
                graded = bool(x >= GE_GRADED_MIN_HB and ar in GE_ARS)
                pts.append({"model": m, "aspect_ratio": ar, "h_over_b": x, "data": y, "k_D": ge_kd(m, x, ar),
                            "rel_error": e, "graded": graded})
                if graded:
                    errs.append(e)
                if x >= GE_GRADED_MIN_HB and ROBOT_HB[0] <= x <= ROBOT_HB[1]:
                    errs_robot.append(e)
        stats[m] = {"max_abs": float(np.max(np.abs(errs))), "rms": float(np.sqrt(np.mean(np.square(errs)))),
                    "max_abs_robot_range": float(np.max(np.abs(errs_robot))),
                    "rms_robot_range": float(np.sqrt(np.mean(np.square(errs_robot))))}
    best = min(models, key=lambda m: (stats[m]["max_abs_robot_range"], stats[m]["rms_robot_range"]))
    checks = []
    for m in models:
        checks.append(_check(f"{m} k_D vs Fink & Lastinger, h/b >= {GE_GRADED_MIN_HB}, AR 1, 2, 4, 6",
                             [p["rel_error"] for p in pts if p["model"] == m and p["graded"]], 0.12,
                             "the default model" if m == default else "alternative (not graded)",
                             graded=m == default))
    worst = max((p for p in pts if p["model"] == default and p["graded"]), key=lambda p: abs(p["rel_error"]))
    at_088 = [p["data"] for p in pts if p["h_over_b"] == GE_GRADED_MIN_HB][0]
    case = {
        "case": "ground_effect",
        "title": "Ground effect: induced-drag ratio of rectangular wings vs h/b",
        "source": d["source"],
        "data_file": d["file"],
        "conditions": [
            "Quantity: the model's k_D = C_Di(h) / C_Di(inf) at equal C_L, which is what the kernel's air_loads "
            "applies (the induced drag K CL^2 becomes k_D K (k_L CL)^2 with the lift scaled by k_L, i.e. k_D K C_L^2 "
            "at the C_L produced). F&L's h: the quarter chord's height; the kernel's: each wing half's "
            "aerodynamic centre.",
            f"Models: {', '.join(models)} via ground_effect.make_ground_effect(name, AR) and factors(model, h/b, AR) "
            f"(the kernel function factors_at); AR 1, 2, 4, 6 and the robot's open wing pair AR {ar_robot:.2f}. "
            f"The code clamps AR below {ge.AR_MIN:g} to {ge.AR_MIN:g} (so AR 1 = AR 2 for P&H; Wieselsberger's k_D "
            f"does not depend on AR) and h/b below {ge.X_MIN} (the point at h/b 0.047 is shown, not graded).",
            f"Graded: the default model ({default}) at h/b >= {GE_GRADED_MIN_HB}, every AR; the data "
            "are AR 1-6 pooled.",
        ],
        "points": pts,
        "model_stats": stats,
        "best_model_robot_range": best,
        "default_model": default,
        "robot_aspect_ratio": ar_robot,
        "checks": checks,
        "tolerance_reason": (
            "12 % (the case's bound) = the data's own spread: values read off F&L's Fig. 10 (+-2-3 %) pooled over "
            f"AR 1-6, whose scatter at h/b = {GE_GRADED_MIN_HB} is 0.40-0.49 (+-10 % about {at_088}); a model that "
            "follows any one AR inside that band is within ~12 % of the pooled curve."),
        "why_differ": (
            f"{default} is {100 * worst['rel_error']:+.0f} % at h/b = {worst['h_over_b']:.3f}, AR "
            f"{worst['aspect_ratio']:.0f}: the P&H correlation (lifting line with image vortices, small-angle) keeps "
            "more induced drag very close to the ground than F&L measured, and its AR correction delta_D raises k_D "
            "with AR, so at AR >= 4 it lies above the whole measured band (0.40-0.49) at h/b = 0.088; at AR <= 2 it "
            "nearly coincides with Wieselsberger. Above h/b ~ 0.15 both models run a few per cent under the data "
            "(the measured effect fades faster than either)."),
    }
    return _finish(case)


# ================================================================================================
# case 4: added mass
# ================================================================================================
SPHEROID_N_STRIPS = 40


def spheroid_added_mass(l_over_d: float, length: float = 1.0, rho: float = 1000.0,
                        n: int = SPHEROID_N_STRIPS) -> dict[str, float]:
    """Returns the kernel's deep added mass of a prolate spheroid (its strip table in the hull's
    place, fins removed) as Lamb's factors: k1 = M_xx / (rho V), k2 = M_yy / (rho V) (and zz),
    k' = M_rr / I_f (yaw and pitch about the centroid, at the origin), I_f = rho V (a^2 + b^2) / 5."""
    b, a = 0.5 * length / l_over_d, 0.5 * length
    st = bodies.body_strips(bodies.spheroid_profile, length, b, b, n)
    M = added_mass_matrix(evaluate(body(st, length, rho), -DEEP))
    vol = 4.0 / 3.0 * math.pi * a * b * b
    i_f = rho * vol * (a * a + b * b) / 5.0
    return {"k1": M[0, 0] / (rho * vol), "k2_sway": M[1, 1] / (rho * vol), "k2_heave": M[2, 2] / (rho * vol),
            "kp_yaw": M[5, 5] / i_f, "kp_pitch": M[4, 4] / i_f, "volume_strips": st.hull_volume, "volume_exact": vol}


def robot_hull_added_mass() -> dict[str, Any]:
    """Returns the robot's bare hull's deep M_A from the kernel as the model defines it against Lamb:
    k1 = M_xx / (rho V); k2 = M_yy / (strip sum rho pi b^2 dx) (heave: rho pi a^2 dx); k' = the
    rotational term / (the same strip masses times (x - xc)^2 + the section's r^2/4), about the
    centroid; with Lamb's factors at the equivalent fineness L / (2 sqrt(W H)). Elliptic sections:
    Lamb's circular-spheroid factors are the model's assumption, not a reference, so this checks only
    that the kernel sums what the builder fitted."""
    st = make_hull_strips(40)
    rho = Params().environment.water_density
    M = added_mass_matrix(evaluate(body(st, geo.HULL_LENGTH, rho), -DEEP))
    xc, za = st.centroid[0], st.z_axis
    x, a, b, dx = (np.asarray(v) for v in (st.x, st.a, st.b, st.dx))
    my, mz = rho * math.pi * b * b * dx, rho * math.pi * a * a * dx
    ref = {"k1": rho * st.hull_volume, "k2_sway": float(np.sum(my)), "k2_heave": float(np.sum(mz)),
           "kp_yaw": float(np.sum(my * ((x - xc) ** 2 + a * a / 4.0))),
           "kp_pitch": float(np.sum(mz * ((x - xc) ** 2 + b * b / 4.0)))}
    m55 = M[5, 5] - 2 * xc * M[5, 1] + xc * xc * M[1, 1]  # yaw about the centroid
    m44 = M[4, 4] + 2 * xc * M[4, 2] + xc * xc * M[2, 2] - za * za * M[0, 0]  # pitch, axial part off
    k1, k2, kp = lamb_coefficients(st.fineness)
    return {"fineness": st.fineness, "lamb": {"k1": k1, "k2": k2, "kp": kp},
            "kernel": {"k1": M[0, 0] / ref["k1"], "k2_sway": M[1, 1] / ref["k2_sway"],
                       "k2_heave": M[2, 2] / ref["k2_heave"], "kp_yaw": m55 / ref["kp_yaw"],
                       "kp_pitch": m44 / ref["kp_pitch"]},
            "M_A_diag": [float(M[i, i]) for i in range(6)]}


def plate_ca(b_over_a: float, a: float = 0.05, rho: float = 1000.0) -> float:
    """Returns C_A of a rectangular plate a x b moving normal to itself through the fin builder and
    kernel (make_fin -> fin_row -> added_mass.add_plate_at): M_nn / (rho pi/4 a^2 b)."""
    b = a * b_over_a
    row = fin_row(make_fin("plate", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), a * b, b))
    M = [0.0] * N_TRI
    add_plate_at(M, 0, rho * row[L.FN_AVOL], row, 0)
    return M[5] / (rho * math.pi / 4.0 * a * a * b)


# --- the virtual tow tank ------------------------------------------------------------------
# `rigs.tow_tank` pins the robot (rigid) 1 m under water and oscillates it in surge, heave and
# pitch; the in-phase part of the carriage force (mj_inverse, with added mass minus without) is the
# added mass MuJoCo's dynamics carry. Graded here against the kernel's M_A (its input) at 2 %, with
# the wings folded (the hull, whose terms are Lamb's above) and open at 90 deg (the plates, DNV's).
TOW_TANK_HOOK = "flyfish_mj.studies.rigs.tow_tank"
TOW_TANK_WINGS_DEG = (0.0, 90.0)
_TOW_DOFS = ("surge", "heave", "pitch")
_TOW_UNITS = {(0, 0): "kg", (1, 1): "kg", (2, 2): "kg m^2"}


def tow_tank_check() -> dict[str, Any]:
    """Returns {status, note, rows, check}: the tow tank's measured added mass (every term of the
    3x3 surge/heave/pitch block, wings folded and open) against the kernel's M_A it was given."""
    from . import rigs

    rows = []
    for wings in TOW_TANK_WINGS_DEG:
        res = rigs.tow_tank(Params(), wings_deg=wings)
        err = res.relative_errors()
        for i in range(3):
            for j in range(i, 3):
                name = f"A_{_TOW_DOFS[i]}" if i == j else f"A_{_TOW_DOFS[i]}-{_TOW_DOFS[j]}"
                rows.append({"term": f"{name}, wings {wings:g} deg", "unit": _TOW_UNITS.get((i, j), "kg m"),
                             "measured": float(res.measured[i, j]), "input": float(res.expected[i, j]),
                             "rel_error": float(err[i, j])})
    chk = _check("virtual tow tank (MuJoCo inverse dynamics): measured added mass vs the kernel's M_A, "
                 "wings folded and open", [r["rel_error"] for r in rows], 0.02,
                 "bound 2 %; off-diagonal terms relative to sqrt(A_ii A_jj)")
    return {"status": "measured", "note": "", "rows": rows, "check": chk}


def case_added_mass() -> dict[str, Any]:
    lamb = read_data("prolate_spheroid_added_mass_lamb.csv")
    dnv = read_data("rect_plate_added_mass_dnv.csv")
    ld = _col(lamb, "L_over_D")
    k1d, k2d, kpd = _col(lamb, "k1_axial"), _col(lamb, "k2_transverse"), _col(lamb, "kprime_rotational")
    sph_pts, e_sph, e_formula = [], [], []
    for x, a1, a2, ap in zip(ld, k1d, k2d, kpd):
        r = spheroid_added_mass(x)
        f1, f2, fp = lamb_coefficients(x)
        p = {"L_over_D": x, "lamb_k1": a1, "lamb_k2": a2, "lamb_kp": ap,
             "kernel_k1": r["k1"], "kernel_k2": r["k2_sway"], "kernel_k2_heave": r["k2_heave"],
             "kernel_kp": r["kp_yaw"], "kernel_kp_pitch": r["kp_pitch"],
             "err_k1": _rel(r["k1"], a1), "err_k2": _rel(r["k2_sway"], a2), "err_k2_heave": _rel(r["k2_heave"], a2),
             "err_kp": _rel(r["kp_yaw"], ap), "err_kp_pitch": _rel(r["kp_pitch"], ap),
             "formula_err": max(abs(_rel(f1, a1)), abs(_rel(f2, a2)), abs(_rel(fp, ap)))}
        sph_pts.append(p)
        e_sph += [p["err_k1"], p["err_k2"], p["err_k2_heave"], p["err_kp"], p["err_kp_pitch"]]
        e_formula.append(p["formula_err"])
    ba, ca = _col(dnv, "b_over_a"), _col(dnv, "Ca_rect_plate")
    plate_pts, e_plate = [], []
    for x, y in zip(ba, ca):
        xx = 1.0e4 if not math.isfinite(x) else x
        m = plate_ca(xx)
        plate_pts.append({"b_over_a": x if math.isfinite(x) else "inf", "dnv_Ca": y, "model_Ca": m,
                          "rel_error": _rel(m, y), "evaluated_at": xx})
        e_plate.append(plate_pts[-1]["rel_error"])
    robot = robot_hull_added_mass()
    rk, rl = robot["kernel"], robot["lamb"]
    e_robot = [_rel(rk["k1"], rl["k1"]), _rel(rk["k2_sway"], rl["k2"]), _rel(rk["k2_heave"], rl["k2"]),
               _rel(rk["kp_yaw"], rl["kp"]), _rel(rk["kp_pitch"], rl["kp"])]
    wing = make_wing_fin(1, 0.5 * math.pi)
    tot = geo.WING_ROOT_SPACING + 2.0 * wing.span
    wing_ratio = max(tot, wing.chord) / min(tot, wing.chord)
    wing_ca = plate_added_mass_coefficient(wing_ratio)
    fin_ba = ba[np.isfinite(ba)]
    wing_dnv = float(np.interp(wing_ratio, fin_ba, ca[np.isfinite(ba)])) if wing_ratio <= fin_ba[-1] else None
    tow = tow_tank_check()
    checks = [
        _check("spheroid k1, k2, k' from the kernel's strip added mass (robot_loads, deep) vs Lamb, L/D 2-10",
               e_sph, 0.02, "implementation check: k1, k2, k' are Lamb's by construction"),
        _check("hull.lamb_coefficients vs the tabulated Lamb values", e_formula, 0.02,
               "the formula against its 4-decimal table", headline=False),
        _check("plate C_A through make_fin -> fin_row -> add_plate_at vs DNV Table A-2", e_plate, 0.02,
               "implementation check: the model interpolates DNV's table"),
        _check(f"robot hull (bare) kernel M_A vs Lamb at its fineness {robot['fineness']:.2f}", e_robot, 0.02,
               "implementation check"),
    ]
    if tow["check"] is not None:
        checks.append(tow["check"])
    case = {
        "case": "added_mass",
        "title": "Added mass: hull strips vs Lamb's prolate spheroid, fin plates vs DNV, the tow tank",
        "source": lamb["source"] + " || " + dnv["source"],
        "data_file": lamb["file"] + ", " + dnv["file"],
        "conditions": [
            f"Spheroids: profile g = sqrt(1 - (2 xi - 1)^2) through the same strip construction as the hull "
            f"({SPHEROID_N_STRIPS} equal-volume strips) and the builder's hull_block (Lamb's k1 on the wet volume, "
            "k2 and k' through lamb_weights' 3-D weights), fins and wings removed; M_A read from robot_loads (O_MA) "
            f"at rest {DEEP:g} m deep. k' against the exact displaced inertia rho V (a^2 + b^2) / 5.",
            "Plates: make_fin(a x b plate) -> the kernel's fin row (fins.fin_row) -> add_plate_at; "
            "C_A = M_nn / (rho pi/4 a^2 b); b/a = inf evaluated at 1e4.",
            f"Robot: the open wing pair as one plate b/a = {wing_ratio:.2f} -> C_A {wing_ca:.3f}"
            + (f" (DNV interpolated {wing_dnv:.3f})." if wing_dnv is not None else
               " (beyond DNV's table: the model's 1/ratio extrapolation)."),
            "Tow tank: the rigid robot 1 m under water, oscillated in surge, heave and pitch; the "
            "in-phase carriage force (mj_inverse with minus without added mass) against the kernel's M_A; rows below.",
        ],
        "points": sph_pts,
        "plate_points": plate_pts,
        "robot_hull": robot,
        "robot_wing": {"b_over_a": wing_ratio, "model_Ca": wing_ca, "dnv_interpolated": wing_dnv},
        "tow_tank": tow,
        "checks": checks,
        "tolerance_reason": (
            "2 % (the case's bound). The references are exact or nearly: Lamb's factors are closed-form "
            "(tabulated to 4 decimals: <= 0.25 % rounding, k1 at L/D 10), DNV's table is quoted to 3 digits "
            "(<= 0.1 %); what may differ is the implementation (strip integration, the 3-D weights' solve, "
            "interpolation), which 2 % bounds."),
        "why_differ": (
            "This checks the implementation, not the physics: the model embeds Lamb's k1, k2, k' (through the "
            "equivalent spheroid's fineness and lamb_weights) and DNV's table, so agreement is by construction; "
            "what remains is the strip discretisation of k' and the DNV points the model's table lacks (b/a 1.2, "
            "1.33: linear interpolation). The tow tank then checks that this M_A is the added mass MuJoCo's "
            "dynamics carry (through the mass matrix), not that it is the water's: no measured added mass of "
            "this hull or wing exists to compare with."),
    }
    return _finish(case)


# ================================================================================================
# figures
# ================================================================================================
def figure_suboff(case: dict[str, Any]):
    plt = _plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.3))
    p = case["points"]
    g = case["geometry"]
    rho, nu = WATER_15C["rho"], WATER_15C["nu"]
    v = np.array([q["speed_m_s"] for q in p])
    vv = np.linspace(2.5, 10.0, 60)
    C = body(suboff_strips(), g["length_m"], rho, nu)
    a1.fill_between(v, [0.9 * q["data_N"] for q in p], [1.1 * q["data_N"] for q in p], color="0.85",
                    label="data ±10 %")
    a1.plot(v, [q["data_N"] for q in p], "ko", label="Liu & Huang 1998 (tow tank)")
    a1.plot(vv, [axial_drag(C, x) for x in vv], "C0-", label="model: (1+k) C_F,ITTC57(Re) S (robot_loads)")
    a1.plot(vv, [retired_drag(rho, x, g["frontal_area_m2"]) for x in vv], "C3--",
            label="retired: C_D = 0.08 on frontal area")
    a1.set(xlabel="speed (m/s)", ylabel="total resistance (N)", title="SUBOFF AFF-1 bare hull (L = 4.356 m)")
    a1.legend(fontsize=8, loc="upper left")
    a1.grid(alpha=0.3)
    re = np.logspace(5, 8, 200)
    rb = case["robot"]
    a2.axvspan(2e5, 3e6, color="C2", alpha=0.12, label="robot Re 2×10⁵–3×10⁶")
    a2.axvspan(1.1e7, 3.6e7, color="0.6", alpha=0.15, label="SUBOFF tests")
    a2.semilogx(re, [g["form_factor"] * ittc57_friction(x) * 1e3 for x in re], "C0-",
                label=f"model, SUBOFF (1+k = {g['form_factor']:.3f})")
    a2.semilogx(re, [rb["form_factor"] * ittc57_friction(x) * 1e3 for x in re], "C2-",
                label=f"model, robot (1+k = {rb['form_factor']:.3f})")
    a2.semilogx(re, [ittc57_friction(x) * 1e3 for x in re], "k:", lw=1, label="ITTC-57 C_F")
    a2.axhline(RETIRED_AXIAL_CD * g["frontal_area_m2"] / g["wetted_area_strips_m2"] * 1e3, color="C3", ls="--", lw=1,
               label="retired C_D = 0.08, SUBOFF")
    a2.axhline(RETIRED_AXIAL_CD * rb["frontal_area_m2"] / rb["wetted_area_m2"] * 1e3, color="C1", ls="--", lw=1,
               label="retired C_D = 0.08, robot")
    a2.plot([q["re"] for q in p], [q["ct_data"] * 1e3 for q in p], "ko", label="SUBOFF data")
    a2.set(xlabel="Re = V L / ν", ylabel="C_T × 1000 (on wetted area)", title="drag coefficient across Re",
           ylim=(0, 10))
    a2.legend(fontsize=7, ncol=2, loc="upper right")
    a2.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return fig


def figure_wedge(case: dict[str, Any]):
    plt = _plt()
    dr = case.get("drop")
    fig, axs = plt.subplots(1, 3 if dr else 1, figsize=(14, 4.3) if dr else (5.5, 4.3), squeeze=False)
    axs = axs[0]
    p = case["points"]
    b = np.array([q["deadrise_deg"] for q in p])
    t2 = np.tan(np.radians(b)) ** 2
    ax = axs[0]
    ax.plot(b, [q["EIM"] for q in p] * t2, "ko-", label="EIM exact similarity solution")
    ax.plot(b, [q["ASM"] for q in p] * t2, "s", mfc="none", color="C0", ms=9, label="ASM Wagner asymptotic")
    ax.plot(b, [q["COM"] for q in p] * t2, "^", mfc="none", color="0.4", label="COM Zhao & Faltinsen 1993")
    ax.plot(b, [q["model_worst"] for q in p] * t2, "C3-", lw=1.5, label="model: robot_loads' O_SLAM_P")
    ax.set(xlabel="deadrise β (deg)", ylabel="Cp_max tan²β,  Cp_max = p_max / (ρ V²)",
           title="constant-speed wedge entry (Wagner: π²/8)", ylim=(0.0, 1.45))
    ax.legend(fontsize=7, loc="lower left")
    ax.grid(alpha=0.3)
    if not dr:
        fig.tight_layout()
        return fig
    h = dr["history"]
    t = np.array(h["t"]) * 1e3
    dp = dr["points"]
    ax = axs[1]
    ax.plot(t, h["force_section_N"], "C0-", label="model 2-D (MLM share of Wagner's momentum form)")
    meas = [q for q in dp if q["force_meas_N"] is not None]
    ax.plot([q["t_s"] * 1e3 for q in meas], [q["force_meas_N"] for q in meas], "ko",
            label="Zhao et al. 1996 measured (read by eye)")
    ax.plot([q["t_s"] * 1e3 for q in dp], [q["force_nonlinear_N"] for q in dp], "k--", lw=1,
            label="Zhao et al. nonlinear 2-D (read by eye)")
    ax.axvline(dr["t_chine_wet_s"] * 1e3, color="0.5", ls=":", lw=1)
    ax.text(dr["t_chine_wet_s"] * 1e3 + 0.3, 1200, "chine wets\n(model)", fontsize=7, color="0.3")
    ax.set(xlabel="time after keel contact (ms)", ylabel="vertical force on the 0.2 m section (N)",
           title="30° wedge drop, 241 kg, 6.15 m/s", ylim=(0, 9500))
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(alpha=0.3)
    ax = axs[2]
    ax.plot(t, h["v"], "C0-", label="model, with gravity")
    ax.plot(t, h["v_nogravity"], "C0:", label="model, no gravity")
    tt = np.array(h["t"])
    wag = tt <= dr["t_chine_wet_s"]
    z = ZHAO
    ax.plot(tt[wag] * 1e3, mlm_drop_closed_form(tt[wag], z["deadrise_deg"], z["mass"] / z["rig_length"], z["v0"],
                                                z["rho"]), "C1--", lw=1, label="MLM drop, closed form (no g)")
    ax.plot([q["t_s"] * 1e3 for q in dp], [q["v_meas_m_s"] for q in dp], "ko", label="Zhao et al. measured")
    ax.set(xlabel="time after keel contact (ms)", ylabel="drop velocity (m/s)", title="velocity history",
           ylim=(3.6, 6.3))
    ax.legend(fontsize=7, loc="lower left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def figure_ground_effect(case: dict[str, Any]):
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4.6), gridspec_kw={"width_ratios": [1.25, 1]})
    d = [q for q in case["points"] if q["model"] == case["default_model"] and q["aspect_ratio"] == GE_ARS[0]]
    hb, kd = np.array([q["h_over_b"] for q in d]), np.array([q["data"] for q in d])
    ax.axvspan(*ROBOT_HB, color="C2", alpha=0.08, label="robot h/b range")
    ax.fill_between(hb, 0.88 * kd, 1.12 * kd, color="0.85", label="data ±12 %")
    ax.plot(hb, kd, "ko", label="Fink & Lastinger 1961 (AR 1-6 pooled)")
    x = np.linspace(0.04, 0.6, 200)
    for i, ar in enumerate((2.0, 4.0, 6.0)):
        ax.plot(x, [ge_kd("phillips_hunsaker", xx, ar) for xx in x], "-", color=f"C{i}",
                label=f"phillips_hunsaker AR {ar:.0f}" + (" (= AR 1: clamped)" if ar == 2.0 else ""))
    ax.plot(x, [ge_kd("wieselsberger", xx, 4.0) for xx in x], "--", color="C3", label="wieselsberger (any AR)")
    ax.axvline(GE_GRADED_MIN_HB, color="0.5", ls=":", lw=1)
    ax.text(GE_GRADED_MIN_HB + 0.005, 0.23, "graded from\nh/b = 0.088", fontsize=7, color="0.3")
    ax.set(xlabel="h / b", ylabel="C_Di(ground) / C_Di(free air) at equal C_L  (= k_D)",
           title=f"ground effect on induced drag (default: {case['default_model']})", xlim=(0.0, 0.6),
           ylim=(0.2, 1.05))
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(alpha=0.3)
    ax2.axhspan(-12, 12, color="0.9", label="tolerance ±12 %")
    mk = {1.0: "v", 2.0: "o", 4.0: "s", 6.0: "D"}
    for m, col, dx in (("phillips_hunsaker", "C0", -0.004), ("wieselsberger", "C3", 0.004)):
        for ar in GE_ARS:
            q = [p for p in case["points"] if p["model"] == m and p["aspect_ratio"] == ar]
            ax2.plot([p["h_over_b"] + dx for p in q], [100 * p["rel_error"] for p in q], mk[ar], color=col,
                     mfc="none" if m == "wieselsberger" else col, ms=5,
                     label=f"{'P&H' if m == 'phillips_hunsaker' else 'Wieselsberger'} AR {ar:.0f}")
    ax2.axvline(GE_GRADED_MIN_HB - 0.02, color="0.5", ls=":", lw=1)
    ax2.axhline(0, color="k", lw=0.8)
    ax2.set(xlabel="h / b", ylabel="model / data - 1 (%)", title="error at the data points (left of dotted: not graded)",
            ylim=(-15, 30))
    ax2.legend(fontsize=6.5, ncol=2, loc="upper right")
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def figure_added_mass(case: dict[str, Any]):
    plt = _plt()
    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(15, 4.3))
    p = case["points"]
    ld = [q["L_over_D"] for q in p]
    for key, lab, c in (("k1", "k1 axial", "C0"), ("k2", "k2 transverse", "C1"), ("kp", "k' rotational", "C2")):
        a1.plot(ld, [q["lamb_" + key] for q in p], "o", color=c, mfc="none", ms=8, label=f"Lamb {lab}")
        a1.plot(ld, [q["kernel_" + key] for q in p], "x-", color=c, lw=1, label=f"kernel strips {lab}")
    r = case["robot_hull"]
    a1.plot([r["fineness"]] * 3, [r["kernel"]["k1"], r["kernel"]["k2_sway"], r["kernel"]["kp_yaw"]], "k*", ms=10,
            label=f"robot hull (l/d {r['fineness']:.2f}; on its strip sums)")
    a1.set(xlabel="L / D", ylabel="added-mass factor", title="prolate spheroid, deep (implementation check)")
    a1.legend(fontsize=6.5, loc="lower right", bbox_to_anchor=(1.0, 0.1))
    a1.grid(alpha=0.3)
    pp = [q for q in case["plate_points"] if q["b_over_a"] != "inf"]
    a2.plot([q["b_over_a"] for q in pp], [q["dnv_Ca"] for q in pp], "ko", mfc="none", ms=8, label="DNV-RP-H103 Table A-2")
    xs = np.linspace(1.0, 12.0, 120)
    a2.plot(xs, [plate_ca(x) for x in xs], "C0-", label="model: make_fin -> fin_row -> add_plate_at")
    w = case["robot_wing"]
    a2.plot([w["b_over_a"]], [w["model_Ca"]], "C3*", ms=12, label=f"robot open wing pair (b/a {w['b_over_a']:.1f})")
    a2.axhline(1.0, color="0.5", ls=":", lw=1)
    a2.set(xlabel="b / a (long / short side)", ylabel="C_A (on ρ π/4 a² b)", title="thin rectangular plate, normal motion")
    a2.legend(fontsize=7, loc="lower right")
    a2.grid(alpha=0.3)
    for key, lab, c in (("err_k1", "k1", "C0"), ("err_k2", "k2 sway", "C1"), ("err_k2_heave", "k2 heave", "C5"),
                        ("err_kp", "k' yaw", "C2"), ("err_kp_pitch", "k' pitch", "C4")):
        a3.plot(ld, [100 * q[key] for q in p], "o-", color=c, ms=4, lw=1, label=f"spheroid {lab} vs Lamb")
    a3.plot([q["evaluated_at"] if q["b_over_a"] != "inf" else 12.0 for q in case["plate_points"]],
            [100 * q["rel_error"] for q in case["plate_points"]], "ks", mfc="none", ms=5,
            label="plate C_A vs DNV (x = b/a; inf at 12)")
    tow = case["tow_tank"]
    a3.text(0.02, 0.03, f"tow tank: {len(tow['rows'])} terms, largest error "
            f"{100 * tow['check']['max_rel_error']:.4f} % (not drawn: off this scale's resolution)",
            transform=a3.transAxes, fontsize=7, color="0.3")
    a3.axhline(0, color="k", lw=0.8)
    a3.set(xlabel="L / D  or  b / a", ylabel="model / reference - 1 (%)", title="errors (tolerance ±2 %, off this scale)",
           ylim=(-0.6, 0.6))
    a3.legend(fontsize=7, loc="upper right", ncol=2)
    a3.grid(alpha=0.3)
    fig.tight_layout()
    return fig


# ================================================================================================
# registry, report
# ================================================================================================
def _bem_cases():
    """Returns the cases against the robot's own boundary-element solution (studies/validate_bem.py)."""
    from . import validate_bem

    return validate_bem.CASES


CASES: dict[str, tuple[Callable[[], dict], Callable]] = {
    "suboff_aff1": (case_suboff, figure_suboff),
    "wedge_slamming": (case_wedge, figure_wedge),
    "ground_effect": (case_ground_effect, figure_ground_effect),
    "added_mass": (case_added_mass, figure_added_mass),
}
CASES.update(_bem_cases())


def _dynamics_cases():
    """Returns the cases of the water's dynamics on the robot in MuJoCo (studies/validate_dynamics.py)."""
    from . import validate_dynamics

    return validate_dynamics.CASES


CASES.update(_dynamics_cases())
CASES["wedge_drop"] = (case_wedge_drop, figure_wedge_drop)


def _case_tables(c: dict[str, Any]) -> str:
    name, s = c["case"], []
    if "tables_md" in c:
        return c["tables_md"]
    if name == "suboff_aff1":
        s.append(_table(["V m/s", "Re", "data N", "model N", "error", "retired C_D N", "retired error",
                         "C_T data x1e3", "C_T model x1e3", "C_T Budak x1e3"],
                        [[_fmt(p["speed_m_s"]), f"{p['re']:.3e}", _fmt(p["data_N"]), _fmt(p["model_N"]),
                          _pct(p["rel_error"]), _fmt(p["retired_cd_N"]), _pct(p["retired_rel_error"]),
                          f"{p['ct_data'] * 1e3:.3f}", f"{p['ct_model'] * 1e3:.3f}", f"{p['ct_budak2023'] * 1e3:.3f}"]
                         for p in c["points"]]))
        g = c["geometry"]
        s.append(f"\nGeometry from the profile equations: L = {g['length_m']:.4f} m, D = {g['max_diameter_m']:.3f} m, "
                 f"L/D = {g['l_over_d']:.3f} (published 8.57); wetted area exact {g['wetted_area_exact_m2']:.4f} m^2, "
                 f"40-strip table {g['wetted_area_strips_m2']:.4f} m^2 (published 5.98-5.989), bare perimeter sum "
                 f"{g['wetted_area_perimeter_sum_m2']:.4f} m^2; volume {g['volume_exact_m3']:.4f} m^3 "
                 f"(strips {g['volume_strips_m3']:.4f}).")
        r = c["robot"]
        s.append(f"\n**The robot's hull** (L = {r['length_m']:.4f} m, wetted area {r['wetted_area_m2']:.5f} m^2, l/d "
                 f"{r['fineness']:.2f}, 1+k {r['form_factor']:.4f}, A_f {r['frontal_area_m2']:.6f} m^2), bare, fully "
                 f"wet, the default water (rho {r['water_density']:g} kg/m^3, nu {r['water_viscosity']:.4e} m^2/s): "
                 "the model against the retired constant C_D = 0.08:\n")
        s.append(_table(["u m/s", "Re", "retired C_D=0.08 N", "model N", "model/retired", "C_T retired x1e3",
                         "C_T model x1e3"],
                        [[_fmt(q["u"]), f"{q['re']:.2e}", f"{q['retired_N']:.4f}", f"{q['model_N']:.4f}",
                          f"{q['ratio']:.3f}", f"{q['ct_retired'] * 1e3:.3f}", f"{q['ct_model'] * 1e3:.3f}"]
                         for q in r["table"]]))
    elif name == "wedge_slamming":
        s.append(_table(["deadrise deg", "EIM (exact)", "ASM (Wagner)", "COM", "model worst / median",
                         "vs ASM", "vs EIM", "vs COM"],
                        [[_fmt(p["deadrise_deg"]), _fmt(p["EIM"]), _fmt(p["ASM"]), _fmt(p["COM"]),
                          f"{_fmt(p['model_worst'])} / {_fmt(p['model_median'])}", _pct(p["rel_error_asm"]),
                          _pct(p["rel_error_eim"]), _pct(p["rel_error_com"])] for p in c["points"]]))
        dr = c.get("drop")
        if dr:
            s.append("\n**Free drops against the closed-form MLM drop** (no gravity, until the chine wets):\n")
            s.append(_table(["deadrise deg", "kappa (closed form)", "chine wets ms", "V there m/s",
                             "vs V0 (1 + m_a/M)^-kappa", "vs closed form"],
                            [[_fmt(q["deadrise_deg"]), f"{q['kappa']:.4f}", f"{q['t_chine_s'] * 1e3:.2f}",
                              f"{q['v_at_chine_m_s']:.3f}",
                              f"{q['err_same_m_a']:.1e}", f"{q['err_closed_form']:.1e}"] for q in dr["von_karman"]]))
            s.append(f"\n**Free drop of Zhao et al. 1996** (ungraded; the section in 2-D). Model chine wetting at "
                     f"{dr['t_chine_wet_s'] * 1e3:.1f} ms; model peak section force {dr['peak_force_model_N']:.0f} N at "
                     f"{dr['t_peak_model_s'] * 1e3:.1f} ms vs measured {dr['peak_force_meas_N']:.0f} N at "
                     f"{dr['t_peak_meas_s'] * 1e3:.1f} ms; model / measured force before the chine wets (2.5-7.5 ms) "
                     f"{dr['force_ratio_early']:.2f}x.\n")
            s.append(_table(["t ms", "F measured N", "F nonlinear 2-D N", "F model N", "V measured m/s", "V model m/s"],
                            [[f"{p['t_s'] * 1e3:.1f}", _fmt(p["force_meas_N"]), _fmt(p["force_nonlinear_N"]),
                              f"{p['force_model_N']:.0f}", f"{p['v_meas_m_s']:.2f}", f"{p['v_model_m_s']:.2f}"]
                             for p in dr["points"]]))
    elif name == "ground_effect":
        models = list(c["model_stats"])
        hbs = sorted({p["h_over_b"] for p in c["points"]})
        ars = sorted({p["aspect_ratio"] for p in c["points"]})
        rows = []
        for x in hbs:
            row = [_fmt(x), _fmt(next(p["data"] for p in c["points"] if p["h_over_b"] == x))]
            for m in models:
                for ar in ars:
                    p = next(q for q in c["points"] if q["model"] == m and q["aspect_ratio"] == ar and q["h_over_b"] == x)
                    row.append(f"{p['k_D']:.3f} ({100 * p['rel_error']:+.0f}%)")
            rows.append(row)
        s.append(_table(["h/b", "F&L"] + [f"{'P&H' if m == 'phillips_hunsaker' else 'Wies.'} AR {ar:.3g}"
                                          for m in models for ar in ars], rows))
        s.append("\n" + _table(["model", "max err h/b>=0.088, AR 1-6", "rms", "max err h/b 0.088-0.5 (robot range, "
                                "AR 1-6 + robot)", "rms there"],
                               [[m + (" (default)" if m == c["default_model"] else ""), _abs_pct(v["max_abs"]),
                                 _abs_pct(v["rms"]), _abs_pct(v["max_abs_robot_range"]), _abs_pct(v["rms_robot_range"])]
                                for m, v in c["model_stats"].items()]))
        s.append(f"\nBest over the robot's range (h/b 0.088-0.5, the data's points in 0.05-0.5, every AR incl. the "
                 f"robot's {c['robot_aspect_ratio']:.2f}): **{c['best_model_robot_range']}**; default: "
                 f"{c['default_model']}.")
    elif name == "added_mass":
        s.append(_table(["L/D", "Lamb k1", "kernel k1", "Lamb k2", "kernel k2 sway / heave", "Lamb k'",
                         "kernel k' yaw / pitch", "max err"],
                        [[_fmt(p["L_over_D"]), f"{p['lamb_k1']:.4f}", f"{p['kernel_k1']:.4f}", f"{p['lamb_k2']:.4f}",
                          f"{p['kernel_k2']:.4f} / {p['kernel_k2_heave']:.4f}", f"{p['lamb_kp']:.4f}",
                          f"{p['kernel_kp']:.4f} / {p['kernel_kp_pitch']:.4f}",
                          _pct(max((p["err_k1"], p["err_k2"], p["err_kp"], p["err_kp_pitch"], p["err_k2_heave"]),
                                   key=abs))] for p in c["points"]]))
        r = c["robot_hull"]
        s.append(f"\nRobot hull (bare, deep, about its centroid), l/d {r['fineness']:.3f}: kernel k1 "
                 f"{r['kernel']['k1']:.4f}, k2 {r['kernel']['k2_sway']:.4f} / {r['kernel']['k2_heave']:.4f}, k' "
                 f"{r['kernel']['kp_yaw']:.4f} / {r['kernel']['kp_pitch']:.4f} vs Lamb {r['lamb']['k1']:.4f}, "
                 f"{r['lamb']['k2']:.4f}, {r['lamb']['kp']:.4f}.\n")
        s.append(_table(["b/a", "DNV C_A", "model C_A", "error"],
                        [[_fmt(p["b_over_a"]), f"{p['dnv_Ca']:.3f}", f"{p['model_Ca']:.4f}", _pct(p["rel_error"])]
                         for p in c["plate_points"]]))
        tow = c["tow_tank"]
        s.append("\n**Virtual tow tank.**\n")
        s.append(_table(["term", "unit", "measured", "model input", "error"],
                        [[r["term"], r["unit"], _fmt(r["measured"]), _fmt(r["input"]), _pct(r["rel_error"])]
                         for r in tow["rows"]]))
    return "\n".join(s)


def write_markdown(results: dict[str, Any]) -> str:
    """Returns validation.md's text."""
    lines = ["# Validation against published data (`flyfish-mj validate`)", "",
             "Each case runs the package's own force models (the per-step kernel `robot_loads` and the constants "
             "builder) with the case's geometry and fluid; no constant is fitted to these data and nothing in "
             "`physics/` reads them. Data: `flyfish_mj/data/validation/` (each file with its source line). "
             "Errors are (model - data) / data; a case passes when every graded check is within its tolerance.", "",
             _table(["case", "max rel. error", "tolerance", "verdict", "binding check"],
                    [[c["case"], _abs_pct(c["max_rel_error"]), _tol(c["tolerance"]), "PASS" if c["pass"] else "FAIL",
                      c["binding_check"]] for c in results["cases"]]), ""]
    for c in results["cases"]:
        lines += [f"## `{c['case']}`: {c['title']}", "",
                  f"**Source and provenance.** {c['source']}", "",
                  "**Conditions.**", ""] + [f"- {x}" for x in c["conditions"]] + [
                  "", _case_tables(c), "", "**Checks.**", "",
                  _table(["check", "max rel. error", "tolerance", "result"],
                         [[k["check"] + (f" ({k['note']})" if k.get("note") else ""), _abs_pct(k["max_rel_error"]),
                           _tol(k["tolerance"]),
                           ("PASS" if k["pass"] else "FAIL") + ("" if k["graded"] else " (not graded)")]
                          for k in c["checks"]]), "",
                  f"**Tolerance.** {c['tolerance_reason']}", "",
                  f"**Verdict: {'PASS' if c['pass'] else 'FAIL'}** ({c['binding_check']}: "
                  f"{_abs_pct(c['max_rel_error'])} against {_tol(c['tolerance'])}). {c.get('verdict', '')}", "",
                  f"**Why they differ.** {c['why_differ']}", ""]
        if c.get("figure"):
            lines += [f"![{c['case']}]({c['figure']})", ""]
    return "\n".join(lines)


def _verdict(c: dict[str, Any]) -> str:
    name = c["case"]
    if name == "suboff_aff1":
        worst = max(c["points"], key=lambda p: abs(p["rel_error"]))
        t = {q["u"]: q for q in c["robot"]["table"]}
        lo, hi = min(t), max(t)
        return (f"The Reynolds-dependent model is within {100 * abs(worst['rel_error']):.1f} % at every speed (worst at "
                f"{worst['speed_m_s']:.2f} m/s). The retired constant C_D = 0.08 is "
                f"{100 * min(p['retired_rel_error'] for p in c['points']):+.1f} % to "
                f"{100 * max(p['retired_rel_error'] for p in c['points']):+.1f} % here (roughly right at SUBOFF's Re), "
                f"but at the robot's Re it is {100 * (1 - 1 / t[lo]['ratio']):.0f} % below the model at {lo:g} m/s and "
                f"{100 * (1 / t[hi]['ratio'] - 1):+.0f} % at {hi:g} m/s, where it was sized.")
    if name == "wedge_slamming":
        worst = max(c["points"], key=lambda p: abs(p["rel_error_asm"]))
        return (f"The kernel's peak pressure is Wagner's to {100 * abs(worst['rel_error_asm']):.2f} % (worst at "
                f"{worst['deadrise_deg']:g} deg) and within the exact solution's bound for 10-40 deg; the entry load "
                "(MLM's share of the momentum form) follows the closed-form MLM drop.")
    if name == "ground_effect":
        st, d = c["model_stats"], c["default_model"]
        o = [m for m in st if m != d][0]
        txt = (f"Default {d}: max {100 * st[d]['max_abs']:.1f} % (rms {100 * st[d]['rms']:.1f} %); {o}: max "
               f"{100 * st[o]['max_abs']:.1f} % (rms {100 * st[o]['rms']:.1f} %). Best over the robot's range: "
               f"{c['best_model_robot_range']}.")
        if not c["pass"]:
            txt += (f" The default misses the 12 % bound near the surface at AR >= 4 (the robot's open wings are AR "
                    f"{c['robot_aspect_ratio']:.1f}). On this induced-drag evidence the default should be "
                    f"{c['best_model_robot_range']}; k_L (the lift factor) is not tested by these data — F&L's "
                    "lift-curve data (same report) would be the check before switching; "
                    "docs/validation.md gives what the switch does to the E4 glide.")
        return txt
    if name == "added_mass":
        tow = c["tow_tank"]
        return ("Implementation check: the model embeds Lamb's and DNV's factors, so this verifies the strip "
                "integration, the 3-D weights and the plate rows, not the physics. The tow tank measures "
                f"that MuJoCo's dynamics carry that M_A: largest error {100 * tow['check']['max_rel_error']:.4f} %.")
    return ""


def _clean(v):
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else str(v)
    return v


def to_json(res: dict[str, Any]) -> list[dict[str, Any]]:
    """Returns validation.json's content: one object per case (case, max_rel_error, tolerance, pass,
    points, and its checks and extras)."""
    out = []
    for c in res["cases"]:
        o = {"case": c["case"], "max_rel_error": c["max_rel_error"], "tolerance": c["tolerance"], "pass": c["pass"],
             "binding_check": c["binding_check"], "failed_checks": c["failed_checks"], "checks": c["checks"],
             "points": c["points"], "source": c["source"], "data_file": c["data_file"], "figure": c.get("figure")}
        for extra in ("geometry", "robot", "drop", "model_stats", "best_model_robot_range", "default_model",
                      "robot_aspect_ratio", "plate_points", "robot_hull", "robot_wing", "tow_tank", "calibration",
                      "modes"):
            if extra in c:
                o[extra] = c[extra]
        out.append(_clean(o))
    return out


def prepare_out_dir(out_dir) -> Path:
    """Returns out_dir as a Path once it exists (created if need be) and is writable; raises
    ConfigError otherwise (nothing else is written then)."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create output folder {out}: {exc.strerror or exc}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise ConfigError(f"output folder {out} is not writable")
    return out


def run_validation(out_dir, cases=None, figures: bool = True, progress=None) -> dict[str, Any]:
    """Runs the cases (all by default), then writes validation.md, validation.json and one PNG per case
    into out_dir, each atomically and only after every case has run; returns
    {'cases': [...], 'all_pass': bool, 'out_dir': str}; progress(name), if given, after each case. Raises
    ConfigError on an unusable out_dir or an unknown case (before anything runs)."""
    names = list(CASES) if cases is None else list(cases)
    unknown = [n for n in names if n not in CASES]
    if unknown:
        raise ConfigError(f"unknown validation case(s) {', '.join(unknown)}; valid: {', '.join(CASES)}")
    out = prepare_out_dir(out_dir)
    results, pngs = [], {}
    for n in names:
        fn, fig_fn = CASES[n]
        c = fn()
        c["verdict"] = _verdict(c)
        if figures:
            fig = fig_fn(c)
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=110)
            _plt().close(fig)
            pngs[f"{n}.png"] = buf.getvalue()
            c["figure"] = f"{n}.png"
        results.append(c)
        if progress is not None:
            progress(n)
    res = {"cases": results, "all_pass": all(c["pass"] for c in results), "out_dir": str(out)}
    md = write_markdown(res)
    js = json.dumps(to_json(res), indent=1, allow_nan=False)
    for name, data in pngs.items():
        write_bytes_atomic(out / name, data)
    write_text_atomic(out / "validation.json", js + "\n")
    write_text_atomic(out / "validation.md", md)
    return res


def summary_line(res: dict[str, Any]) -> str:
    """Returns one line per case: verdict, error and tolerance."""
    return "\n".join(f"{c['case']:<15} {'PASS' if c['pass'] else 'FAIL'}  max error {100 * c['max_rel_error']:6.2f} % "
                     f"(tolerance {_tol(c['tolerance'])}: {c['binding_check']})" for c in res["cases"])


def reproduce_section(res: dict[str, Any] | None = None, validation_dir: str = "validation") -> str:
    """Returns the section `reproduce`'s report links the validation with (its summary table when
    the results `res` of run_validation are given)."""
    text = ("### Validation against published data\n\n"
            "The force models are also held to data nobody here produced (SUBOFF hull resistance, wedge slamming, "
            "Fink & Lastinger's ground effect, Lamb's and DNV's added mass) by `flyfish-mj validate`: "
            f"[{validation_dir}/validation.md]({validation_dir}/validation.md) has, per case, the source, conditions, "
            "model vs data, error, tolerance, verdict and why they differ; `docs/validation.md` what it means for "
            "each model.\n")
    if res:
        text += "\n" + _table(["case", "max rel. error", "tolerance", "verdict"],
                              [[c["case"], _abs_pct(c["max_rel_error"]), _tol(c["tolerance"]),
                                "PASS" if c["pass"] else "FAIL: " + "; ".join(c["failed_checks"])]
                               for c in res["cases"]]) + "\n"
    return text
