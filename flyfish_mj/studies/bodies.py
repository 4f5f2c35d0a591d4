"""Other bodies in the robot's place: strip tables of any slender body and the kernel constants
that carry one, so a validation case runs the robot's own force models on a published shape.

`body_strips` builds the same kind of strip table as physics.hull.make_hull_strips (n
equal-length strips nose to tail, each an elliptic prism a = W g, b = H g holding its slice's
exact volume, placed at the slice's volume centroid) for any section-scale profile g(xi), by
quadrature instead of the robot's closed form. `body_constants` takes the robot's constants C
(physics.constants.build_constants) and puts such a table in place of its hull through the
robot's own hull builder, physics.constants.hull_constants (the strip rows and the crossflow and
strip added-mass scales beside them); with the robot's table it returns build_constants' C to
the last bit (tests/unit/test_validate.py). `bare=True` removes the
fins and wings (their area and added mass set to zero) and the propeller, leaving the body.

Also the DARPA SUBOFF bare-hull profile (Groves, Huang & Chang 1989), the prolate spheroid, and
exact surface integrals of a profile (references for the strip table's volume and area).
Builder-side Python, not part of the per-step kernel; nothing here reads validation data.
"""

from __future__ import annotations

import math

import numpy as np

from ..physics import geometry as geo
from ..physics import layout as L
from ..physics.constants import build_constants, hull_constants
from ..physics.hull import HullStrips, lamb_coefficients
from ..physics.loads import RobotConstants

# --- DARPA SUBOFF AFF-1 bare hull ---------------------------------------------------------------
# Groves, N.C., Huang, T.T. & Chang, M.S. (1989) "Geometric Characteristics of DARPA SUBOFF Models
# (DTRC Model Nos. 5470 and 5471)", DTRC/SHD-1298-01, the closed-form profile (model scale, feet, x
# from the nose): bow 0 <= x <= 3.333333, parallel middle body to 10.645833, afterbody to
# 13.979167, afterbody cap to 14.291667 (= 4.3561 m); R_max = 5/6 ft (D = 0.508 m).
FT = 0.3048  # m per ft (exact)
SUBOFF_R_MAX_FT = 5.0 / 6.0
SUBOFF_X_BOW_FT = 3.333333
SUBOFF_X_PMB_FT = 10.645833
SUBOFF_X_AP_FT = 13.979167
SUBOFF_X_END_FT = 14.291667
SUBOFF_LENGTH = SUBOFF_X_END_FT * FT  # m, overall
SUBOFF_RADIUS = SUBOFF_R_MAX_FT * FT  # m
SUBOFF_BREAKPOINTS = (SUBOFF_X_BOW_FT / SUBOFF_X_END_FT, SUBOFF_X_PMB_FT / SUBOFF_X_END_FT,
                      SUBOFF_X_AP_FT / SUBOFF_X_END_FT)  # xi where the profile's formula changes
_CB1, _CB2 = 1.126395101, 0.442874707  # bow
_RH, _K0, _K1 = 0.1175, 10.0, 44.6244  # afterbody


def suboff_radius_ft(x: float) -> float:
    """Returns the SUBOFF bare-hull radius (ft) at x ft from the nose (Groves et al. 1989)."""
    if x <= 0.0 or x >= SUBOFF_X_END_FT:
        return 0.0
    if x <= SUBOFF_X_BOW_FT:  # bow
        a = 0.3 * x - 1.0
        v = _CB1 * x * a ** 4 + _CB2 * x * x * a ** 3 + 1.0 - a ** 4 * (1.2 * x + 1.0)
        return SUBOFF_R_MAX_FT * max(v, 0.0) ** (1.0 / 2.1)
    if x <= SUBOFF_X_PMB_FT:  # parallel middle body
        return SUBOFF_R_MAX_FT
    if x <= SUBOFF_X_AP_FT:  # afterbody
        xi = (SUBOFF_X_AP_FT - x) / 3.333333
        rh, k0, k1 = _RH, _K0, _K1
        v = (rh * rh + rh * k0 * xi ** 2 + (20.0 - 20.0 * rh * rh - 4.0 * rh * k0 - k1 / 3.0) * xi ** 3
             + (-45.0 + 45.0 * rh * rh + 6.0 * rh * k0 + k1) * xi ** 4
             + (36.0 - 36.0 * rh * rh - 4.0 * rh * k0 - k1) * xi ** 5
             + (-10.0 + 10.0 * rh * rh + rh * k0 + k1 / 3.0) * xi ** 6)
        return SUBOFF_R_MAX_FT * math.sqrt(max(v, 0.0))
    # afterbody cap
    return _RH * SUBOFF_R_MAX_FT * math.sqrt(max(0.0, 1.0 - (3.2 * x - 44.733333) ** 2))


def suboff_profile(xi: float) -> float:
    """Returns SUBOFF's relative section size r / R_max at xi = distance from nose / length."""
    return suboff_radius_ft(xi * SUBOFF_X_END_FT) / SUBOFF_R_MAX_FT


def spheroid_profile(xi: float) -> float:
    """Returns a prolate spheroid's relative section size at xi = distance from nose / length."""
    t = 2.0 * xi - 1.0
    return math.sqrt(max(0.0, 1.0 - t * t))


def prism_profile(xi: float) -> float:
    """Returns 1: a prism of constant section (a 2-D section over its length)."""
    return 1.0


# --- quadrature (numpy only) ---------------------------------------------------------------------
_GL_T, _GL_W = np.polynomial.legendre.leggauss(24)


def _integrate(fun, a: float, b: float, points=(), panels: int = 4) -> float:
    """Returns int_a^b fun(s) ds: composite 24-point Gauss-Legendre on `panels` panels between the
    breakpoints; a piece starting at 0 (a body's nose, where r ~ s^(1/2)) is mapped s = a + (b-a) t^2
    so the root singularity becomes smooth."""
    cuts = [a] + sorted(p for p in points if a < p < b) + [b]
    total = 0.0
    for lo, hi in zip(cuts[:-1], cuts[1:]):
        edges = np.linspace(0.0, 1.0, panels + 1)
        for e0, e1 in zip(edges[:-1], edges[1:]):
            t = 0.5 * (e0 + e1) + 0.5 * (e1 - e0) * _GL_T
            w = 0.5 * (e1 - e0) * _GL_W
            if lo == 0.0:
                s, ds = lo + (hi - lo) * t * t, 2.0 * (hi - lo) * t
            else:
                s, ds = lo + (hi - lo) * t, np.full_like(t, hi - lo)
            total += float(sum(wi * dsi * fun(float(si)) for wi, dsi, si in zip(w, ds, s)))
    return total


# --- strip tables ---------------------------------------------------------------------------------
def _ramanujan_perimeter(a: float, b: float) -> float:
    lam = ((a - b) / (a + b)) ** 2 if a + b > 0.0 else 0.0
    return math.pi * (a + b) * (1.0 + 3.0 * lam / (10.0 + math.sqrt(4.0 - 3.0 * lam)))


def body_strips(profile, length: float, half_width: float, half_height: float, n: int = 40,
                x_nose: float | None = None, z_axis: float = 0.0, breakpoints=()) -> HullStrips:
    """Returns the HullStrips table (the robot's kind) of a body with elliptic sections
    a = half_width g(xi), b = half_height g(xi), xi = (x_nose - x) / length in [0, 1].

    profile: g(xi) in [0, 1]. x_nose: body x of the nose (default length / 2: centred on 0).
    breakpoints: xi where the profile's formula changes (the quadrature splits there).
    Same construction as hull.make_hull_strips: per strip, g from the exact slice volume
    (pi W H int g^2 dx = pi a b dx), station at the slice's volume centroid.
    """
    if not isinstance(n, int) or n < 2:
        raise ValueError(f"n must be an integer >= 2, got {n!r}")
    x0 = 0.5 * length if x_nose is None else float(x_nose)
    big_w, big_h = float(half_width), float(half_height)
    k = math.pi * big_w * big_h
    edges = [x0 - length * i / n for i in range(n + 1)]
    bps = sorted(float(b) for b in breakpoints)

    def f2(s):
        return profile(s) ** 2

    xs, dxs, gs, vols = [], [], [], []
    for x_hi, x_lo in zip(edges[:-1], edges[1:]):
        xi0, xi1 = (x0 - x_hi) / length, (x0 - x_lo) / length
        i0 = _integrate(f2, xi0, xi1, bps)
        i1 = _integrate(lambda s: s * f2(s), xi0, xi1, bps)
        dx = x_hi - x_lo
        vol = k * length * i0
        xs.append(x0 - length * i1 / i0)
        dxs.append(dx)
        gs.append(math.sqrt(vol / (k * dx)))
        vols.append(math.pi * (big_w * gs[-1]) * (big_h * gs[-1]) * dx)
    a = [big_w * g for g in gs]
    b = [big_h * g for g in gs]
    total, moment = 0.0, 0.0
    for v, x in zip(vols, xs):
        total += v
        moment += v * x
    fineness = length / (2.0 * math.sqrt(big_w * big_h))
    k1, k2, kp = lamb_coefficients(fineness)
    return HullStrips(
        n=n, x=tuple(xs), dx=tuple(dxs), strip_length=length / n, g=tuple(gs),
        g2=tuple(g * g for g in gs), a=tuple(a), b=tuple(b), z_axis=float(z_axis),
        half_width_max=big_w, half_height_max=big_h, strip_volume=tuple(vols),
        lateral_area=tuple(2.0 * bi * dx for bi, dx in zip(b, dxs)),
        planform_area=tuple(2.0 * ai * dx for ai, dx in zip(a, dxs)),
        wetted_area=tuple(_ramanujan_perimeter(ai, bi) * dx for ai, bi, dx in zip(a, b, dxs)),
        hull_volume=total, centroid=(moment / total, 0.0, float(z_axis)),
        rows=tuple((1.0 / g, x / g, v, v * x, g * g * g * dx) for x, g, v, dx in zip(xs, gs, vols, dxs)),
        box_cx=0.5 * (max(xs) + min(xs)), box_hx=0.5 * (max(xs) - min(xs)),
        zeros=(0.0,) * n, ones=(1.0,) * n, frontal_area=k, g_sum=sum(gs), fineness=fineness,
        k1=k1, k2=k2, kp=kp,
        munk_z=math.pi * (k2 * big_w * big_w - k1 * big_w * big_h),
        munk_y=math.pi * (k2 * big_h * big_h - k1 * big_w * big_h),
    )


def exact_volume_and_area(profile, length: float, radius: float, breakpoints=()) -> tuple[float, float]:
    """Returns (volume m^3, wetted surface m^2) of the body of revolution r = radius g(xi), by
    quadrature on the profile itself: V = pi R^2 L int g^2, S = 2 pi int r sqrt(1 + r'^2) dx."""
    pts = tuple(breakpoints)
    vol = math.pi * radius * radius * length * _integrate(lambda s: profile(s) ** 2, 0.0, 1.0, pts, panels=50)

    def element(s: float) -> float:
        e = 1e-7
        lo, hi = max(s - e, 0.0), min(s + e, 1.0)
        dr = radius * (profile(hi) - profile(lo)) / ((hi - lo) * length)
        return 2.0 * math.pi * radius * profile(s) * math.sqrt(1.0 + dr * dr)

    area = length * _integrate(element, 0.0, 1.0, pts, panels=50)
    return vol, area


# --- the robot's constants with another body ----------------------------------------------------
# table offsets that follow the strip rows in C (build_constants appends the hull's rows first)
_TABLE_OFFSETS = ("C_AERO_OFF", "C_PLATE_PELVIC", "C_PLATE_TAIL", "C_WINGTAB_OFF", "C_FIN_OFF",
                  "C_WINGFIN_OFF", "C_FINAM_OFF", "C_WINGAM_OFF", "C_WAGNER_OFF", "C_WAVE_OFF", "C_BEM_DX_OFF")


def robot_constants(params=None) -> list[float]:
    """Returns the robot's kernel constants C for the parameters (default Params()); the model's
    propeller and pelvic positions are left at the origin (no case here uses them)."""
    from ..params import Params

    params = Params() if params is None else params
    return build_constants(params, RobotConstants(params.robot.mass, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))


def body_constants(C_robot, strips: HullStrips, length: float, *, rho: float, crossflow_cd: float,
                   bare: bool = True, robot_hull: bool = False) -> list[float]:
    """Returns a copy of the robot's C whose hull is the strip table `strips` of a body of `length`
    (m) in water of density rho (kg/m^3), written by the robot's own builder (constants.hull_constants:
    the strip rows, C_CROSS_Y/Z, C_AM_Y/Z/R/X); the tables after the strip rows are moved by the change in rows.
    bare: fins, wings and propeller removed (their area and added mass zeroed). The robot's own BEM
    terms (physics/bem.py: its hull's axial factor and 3-D correction, the float's radiation,
    diffraction and free-surface added mass) belong to its hull: another body gets strip theory with
    Lamb's k1 and none of them; robot_hull=True keeps them (the robot's strip table in its place)."""
    C0 = [float(v) for v in C_robot]
    off, n_old = int(C0[L.C_STRIP_OFF]), int(C0[L.C_N_STRIPS])
    if off != L.N_FIXED:
        raise ValueError("expected the strip rows right after C's fixed slots (build_constants' order)")
    rest = C0[off + n_old * L.ST_COLS:]
    C = C0[:L.N_FIXED]
    k1 = C0[L.C_AM_X] / C0[L.C_RHO_WATER] if robot_hull and C0[L.C_RHO_WATER] > 0.0 else None
    hull_constants(C, strips, length, rho=rho, crossflow_cd=crossflow_cd, axial_factor=k1)
    if not robot_hull:
        for name, size in (("C_HULL_DA", 21), ("C_BEM_DA", 21), ("C_BEM_B", 21), ("C_BEM_AWP", 1)):
            i = getattr(L, name)
            C[i:i + size] = [0.0] * size
    C[L.C_RHO_WATER] = rho
    delta = len(C) - off - n_old * L.ST_COLS
    for name in _TABLE_OFFSETS:
        i = getattr(L, name)
        if C0[i] > 0.0:  # (0 or -1: no such table)
            C[i] = C0[i] + delta
    C.extend(rest)
    C[L.C_N_TOTAL] = len(C)
    C = [float(v) for v in C]
    # the MLM share kappa depends on the section's aspect: the new body's, on the robot's ellipse table
    if C[L.C_WAGNER_OFF] > 0.0 and int(C[L.C_WAGNER_NC]) == int(C[L.C_WAGNER_N]):
        from ..physics import added_mass as am
        phi, kap, _, _ = am.entry_tables(am.ellipse_profile, C[L.C_HULL_H] / C[L.C_HULL_W], am.ellipse_slope)
        w0, n = int(C[L.C_WAGNER_OFF]), int(C[L.C_WAGNER_N])
        if len(kap) == n:
            C[w0 + n:w0 + 2 * n] = kap
    if bare:
        nfin = L.N_FIXED_FINS + 2 * (L.WING_GRID + 1)
        f0 = int(C[L.C_FIN_OFF])
        for j in range(nfin):
            am = (int(C[L.C_FINAM_OFF]) + j * 42 if j < L.N_FIXED_FINS else
                  int(C[L.C_WINGAM_OFF]) + (j - L.N_FIXED_FINS) * 42)
            if C[L.C_FINAM_OFF] > 0.0:
                C[am:am + 42] = [0.0] * 42
            base = f0 + j * L.FN_COLS
            C[base + L.FN_AVOL] = 0.0
            C[base + L.FN_AREA] = 0.0
            for blk in (L.FN_AMD, L.FN_AMS, L.FN_AMC):
                for q in range(6):
                    C[base + blk + q] = 0.0
        C[L.C_PROP_ON] = 0.0
    return C


def with_wagner_table(C, phi, step: float, kappa=None, n_chine: int | None = None) -> list[float]:
    """Returns a copy of C whose entry tables (the last table: added_mass.entry_tables' phi, then
    kappa) are phi and kappa (default: 1, Wagner's load) with grid step `step`, the first n_chine
    rows (default: all) up to the chine."""
    C = [float(v) for v in C]
    off = int(C[L.C_WAGNER_OFF])
    if off + 2 * int(C[L.C_WAGNER_N]) != len(C):
        raise ValueError("expected the entry tables to be the last table of C (build_constants' order)")
    kappa = [1.0] * len(phi) if kappa is None else kappa
    if len(kappa) != len(phi):
        raise ValueError("phi and kappa must have one row per grid node each")
    C = C[:off] + [float(v) for v in phi] + [float(v) for v in kappa]
    C[L.C_WAGNER_N] = float(len(phi))
    C[L.C_WAGNER_STEP] = float(step)
    C[L.C_WAGNER_NC] = float(len(phi) if n_chine is None else n_chine)
    C[L.C_N_TOTAL] = float(len(C))
    return C


def robot_strips_by_quadrature(n: int = 40) -> HullStrips:
    """Returns the robot's hull strip table built by body_strips from geometry.hull_profile (the
    check that body_strips is make_hull_strips' construction)."""
    return body_strips(geo.hull_profile, geo.HULL_LENGTH, geo.HULL_HALF_WIDTH_MAX, geo.HULL_HALF_HEIGHT_MAX,
                       n, x_nose=geo.X_NOSE, z_axis=geo.HULL_AXIS_Z)


__all__ = ["body_strips", "body_constants", "with_wagner_table", "robot_constants", "suboff_profile",
           "spheroid_profile", "prism_profile", "exact_volume_and_area", "robot_strips_by_quadrature",
           "SUBOFF_LENGTH", "SUBOFF_RADIUS", "SUBOFF_BREAKPOINTS"]
