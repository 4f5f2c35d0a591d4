"""The per-step kernel's constant array C: every number the force models need for one run.

Built once per run configuration from the parameters and the few numbers the compiled model
decides (RobotConstants), laid out as physics/layout.py says. Python only, not part of the
compiled kernel: the tables (aerodynamic coefficients, plates, wing geometry per degree, hull
strips with their 3-D weights, fin rows, Wagner's immersion table) are computed here and read by
the kernel through the offsets stored in C. C begins with MAGIC and the layout's SIGNATURE: what
the passive hook recognises its own models by (sim/native.py).
"""

from __future__ import annotations

import math

import numpy as np

from . import aerodynamics as aero
from . import aero_tables
from . import added_mass
from . import bem
from . import geometry as geo
from . import ground_effect as ge_mod
from . import hydrodynamics as hydro
from . import layout as L
from . import waves as wv
from .fins import fin_row, make_robot_fins, make_wing_fin
from .hull import HullStrips, hull_block, lamb_coefficients, make_hull_strips
from .loads import RobotConstants

N_STRIPS = 40  # hull strips (buoyancy's accuracy for n = 40: docs/physics.md)


def wagner_block(C: list[float], profile=added_mass.ellipse_profile, slope=None, knuckle: bool = False,
                 aspect: float | None = None) -> None:
    """Appends a section profile's entry tables (added_mass.entry_tables: Wagner's immersion factor
    phi, then the MLM share kappa) for the section aspect H/W (default the hull's C_HULL_H / C_HULL_W,
    1 where no hull is written yet); slope: the profile's (default: the ellipse's for the ellipse,
    else central differences)."""
    if slope is None and profile is added_mass.ellipse_profile:
        slope = added_mass.ellipse_slope
    if aspect is None:
        aspect = C[L.C_HULL_H] / C[L.C_HULL_W] if C[L.C_HULL_W] > 0.0 else 1.0
    phi, kap, step, nc = added_mass.entry_tables(profile, aspect, slope, knuckle)
    C[L.C_WAGNER_OFF] = len(C)
    C[L.C_WAGNER_N] = len(phi)
    C[L.C_WAGNER_STEP] = step
    C[L.C_WAGNER_NC] = nc
    C.extend(phi)
    C.extend(kap)


def wave_block(C: list[float], params) -> None:
    """Appends the sea's component table (physics/waves.py) and writes its bounds and the
    log-profile wind; still water (waves.kind none) leaves C_WAVE_N = 0 and no table."""
    env, w = params.environment, params.waves
    comp = wv.components(w, env.gravity)
    C[L.C_LOGWIND:L.C_LOGWIND + wv.WI_COLS] = wv.wind_table(w.wind_speed, math.radians(w.wind_direction),
                                                             w.charnock, env.gravity)
    if comp.n == 0:
        return
    C[L.C_WAVE_OFF] = len(C)
    C[L.C_WAVE_N] = comp.n
    C[L.C_WAVE_AMAX], C[L.C_WAVE_RATE], C[L.C_WAVE_SLOPE] = wv.bounds(comp)
    C.extend(wv.table(comp, env.water_density, env.gravity, w.stretching))


def hull_constants(C: list[float], strips: HullStrips, length: float, *, rho: float, crossflow_cd: float,
                   axial_factor: float | None = None) -> None:
    """Appends a hull's strip table (hull.hull_block) to C and writes the constants strip theory
    derives from it: the crossflow drag terms C_CROSS_Y/Z and the strip added masses C_AM_Y/Z/R/X.
    strips: the hull's strip table; length: the hull's length (m); rho: water density (kg/m^3);
    crossflow_cd: the sway crossflow drag coefficient (params hydro.crossflow_cd); axial_factor: k1 of
    the axial added mass (default Lamb's for the equivalent spheroid). The one builder for the robot
    (build_constants, with BEM's k1 for its hull) and for other bodies (studies/bodies.py)."""
    hull_block(C, strips, length)
    big_w, big_h = strips.half_width_max, strips.half_height_max
    C[L.C_CROSS_Y] = (crossflow_cd * big_h) ** 2
    C[L.C_CROSS_Z] = (crossflow_cd * hydro.HEAVE_TO_SWAY_CROSSFLOW * big_w) ** 2
    k1, _, _ = lamb_coefficients(length / (2.0 * math.sqrt(big_w * big_h)))
    if axial_factor is not None:
        k1 = axial_factor
    dx = strips.strip_length
    C[L.C_AM_Y] = rho * math.pi * big_h * big_h * dx
    C[L.C_AM_Z] = rho * math.pi * big_w * big_w * dx
    C[L.C_AM_R] = rho * math.pi * (big_w * big_w - big_h * big_h) ** 2 * dx / 8.0
    C[L.C_AM_X] = k1 * rho


def build_constants(params, robot: RobotConstants, n_strips: int = N_STRIPS) -> list[float]:
    """Returns C (a list of floats, layout C_*) for a run's parameters and compiled model."""
    env, rb, ae, hy = params.environment, params.robot, params.aero, params.hydro
    C = [0.0] * L.N_FIXED
    C[L.C_MAGIC] = L.MAGIC
    C[L.C_LAYOUT] = L.SIGNATURE
    C[L.C_RHO_AIR] = env.air_density
    C[L.C_RHO_WATER] = env.water_density
    C[L.C_NU_WATER] = env.water_viscosity
    C[L.C_GRAVITY] = env.gravity
    C[L.C_WIND:L.C_WIND + 3] = (env.wind_x, env.wind_y, env.wind_z)
    C[L.C_S_REF] = ae.s_ref
    C[L.C_C_REF] = ae.c_ref
    C[L.C_PITCH_DAMPING] = ae.pitch_damping
    C[L.C_ARM] = rb.wing_arm_length
    C[L.C_AREA_SCALE] = (rb.wing_arm_length / geo.WING_ARM_LENGTH) ** 2
    C[L.C_WING_ROOT:L.C_WING_ROOT + 3] = (geo.WING_ROOT_X, 0.5 * rb.wing_root_spacing, geo.WING_ROOT_Z)
    ge_name = params.ground_effect.model if params.scenario.ground_effect else "none"
    ar_open = geo.wing_span(rb.wing_arm_length, rb.wing_root_spacing, 0.5 * math.pi) ** 2 / (
        2.0 * geo.wing_area(rb.wing_arm_length, 0.5 * math.pi))
    ge = ge_mod.make_ground_effect(ge_name, ar_open)
    C[L.C_GE_CODE] = ge.code
    C[L.C_GE_BLEND0] = ge.blend_start
    C[L.C_GE_BLEND1] = ge.blend_end
    C[L.C_GE_INVW] = ge.inv_blend_width
    C[L.C_HYDRO_ON] = 1.0 if hy.enabled else 0.0
    C[L.C_AM_ON] = 1.0 if hy.added_mass else 0.0
    rho = env.water_density
    pr = params.propulsion
    if rho > 0.0 and pr.power > 0.0:
        area = 0.25 * math.pi * pr.diameter ** 2
        pu = pr.power * pr.efficiency  # motor x propeller figure of merit (params.propulsion)
        C[L.C_PROP_ON] = 1.0
        C[L.C_PROP_PU] = pu
        C[L.C_PROP_KFULL] = 4.0 * pu / (rho * area)
    C[L.C_PROP_POS:L.C_PROP_POS + 3] = robot.propeller_pos
    C[L.C_PROP_R] = 0.5 * pr.diameter
    C[L.C_PELVIC_POS:L.C_PELVIC_POS + 3] = robot.pelvic_pos
    C[L.C_PELVIC_AREA] = geo.PELVIC_FIN_AREA
    C[L.C_TAIL_AREA] = 2.0 * geo.TAIL_FIN_AREA
    C[L.C_TAIL_POS:L.C_TAIL_POS + 3] = (geo.X_TAIL + 0.03, 0.0, geo.HULL_AXIS_Z)
    # ---- hull ----
    strips = make_hull_strips(n_strips)
    # the BEM tables (flyfish_mj/data/bem_robot.json) carry the plates' added mass, the hull's axial
    # factor and the float's radiation; without added mass and radiation nothing reads them
    doc = bem.load() if (hy.added_mass or hy.bem_radiation) else None
    hull_constants(C, strips, geo.HULL_LENGTH, rho=rho, crossflow_cd=hy.crossflow_cd,
                   axial_factor=bem.hull_axial_factor(geo.hull_volume(), doc) if hy.added_mass else None)
    # ---- aerodynamic tables ----
    tab = aero_tables.load_aero_table(ae.table or None)
    C[L.C_AERO_OFF] = len(C)
    C[L.C_AERO_N] = len(tab.cl)
    C[L.C_AERO_A0] = tab.alpha0_deg
    C[L.C_AERO_STEP] = tab.step_deg
    C.extend(tab.flat)
    for slot, ar in ((L.C_PLATE_PELVIC, geo.PELVIC_FIN_SPAN ** 2 / geo.PELVIC_FIN_AREA),
                     (L.C_PLATE_TAIL, (2.0 * geo.TAIL_FIN_HEIGHT) ** 2 / (2.0 * geo.TAIL_FIN_AREA))):
        C[slot] = len(C)
        C.extend(aero_tables.make_plate_table(ar).flat)
    C[L.C_WINGTAB_OFF] = len(C)
    for row in aero.wing_table(rb.wing_arm_length, rb.wing_root_spacing, ae.oswald, ge):
        C.extend(row)
    # ---- fins: six fixed ones, then each wing per degree of opening ----
    C[L.C_FIN_OFF] = len(C)
    for fin in make_robot_fins()[:L.N_FIXED_FINS]:
        C.extend(fin_row(fin))
    C[L.C_WINGFIN_OFF] = len(C)
    for side in (1, -1):
        for deg in range(L.WING_GRID + 1):
            C.extend(fin_row(make_wing_fin(side, math.radians(deg), rb.wing_arm_length, rb.wing_root_spacing)))
    # ---- the plates' deep added mass from BEM: per fixed fin, per wing and degree (physics/bem.py) ----
    C[L.C_FINAM_OFF] = C[L.C_WINGAM_OFF] = -1.0
    if hy.added_mass:
        hull_correction(C, doc)
        scale = rho / doc["provenance"]["rho_kg_m3"]
        C[L.C_FINAM_OFF] = len(C)
        for row in bem.fin_rows(doc):
            C.extend(scale * v for v in row)
        C[L.C_WINGAM_OFF] = len(C)
        for row in bem.wing_rows(rb.wing_arm_length, L.WING_GRID, doc):
            C.extend(scale * v for v in row)
        # each plate row's normal added mass / rho from its BEM matrix (n' A n): the Munk couple that
        # fins.fin_loads takes out of its centre-of-pressure law is that of the M_A the kernel uses
        n_rows = L.N_FIXED_FINS + 2 * (L.WING_GRID + 1)
        for i in range(n_rows):
            base = int(C[L.C_FIN_OFF]) + i * L.FN_COLS if i < L.N_FIXED_FINS else \
                int(C[L.C_WINGFIN_OFF]) + (i - L.N_FIXED_FINS) * L.FN_COLS
            am = int(C[L.C_FINAM_OFF]) + i * 42 if i < L.N_FIXED_FINS else \
                int(C[L.C_WINGAM_OFF]) + (i - L.N_FIXED_FINS) * 42
            n0, n1, n2 = C[base + L.FN_N:base + L.FN_N + 3]
            # the translational 3x3 of both halves (lower triangle: (0,0) (1,0) (1,1) (2,0) (2,1) (2,2))
            a = [C[am + i] + C[am + 21 + i] for i in range(6)]
            nan = (a[0] * n0 * n0 + a[2] * n1 * n1 + a[5] * n2 * n2
                   + 2.0 * (a[1] * n0 * n1 + a[3] * n0 * n2 + a[4] * n1 * n2))
            C[base + L.FN_AVOL] = max(float(nan), 0.0) / rho
    wagner_block(C)
    wave_block(C, params)
    C[L.C_PORT_POS:L.C_PORT_POS + 3] = robot.pressure_port_pos
    C[L.C_BEM_DX_OFF] = -1.0
    C = [float(v) for v in C]
    if hy.bem_radiation and rho > 0.0:
        radiation_block(C, strips, robot.mass, doc,
                        params.waves.period if params.waves.kind == "regular" and params.waves.height > 0.0 else None)
        if int(C[L.C_WAVE_N]) > 0:
            diffraction_block(C, params, robot.mass, doc)
    C[L.C_N_TOTAL] = len(C)
    return C


def hull_correction(C: list[float], doc) -> None:
    """Writes C_HULL_DA: BEM's deep 6x6 of the bare hull less the kernel's strip sums for it (deep,
    every strip wet; BEM's k1 already in), scaled to the water density: strip theory's couplings
    (heave-pitch, sway-yaw) miss the hull's 3-D end flow (docs/physics.md)."""
    scale = C[L.C_RHO_WATER] / doc["provenance"]["rho_kg_m3"]
    d = np.asarray(doc["deep"]["hull"]["A"], float) * scale - hull_strip_sums(C)
    C[L.C_HULL_DA:L.C_HULL_DA + 21] = bem.lower(d)


def hull_strip_sums(C: list[float]) -> np.ndarray:
    """Returns the 6x6 the deep hull's strips give (added_mass.add_hull_at: every strip wet, phi = 1),
    without the 3-D correction."""
    from . import added_mass as am

    n = int(C[L.C_N_STRIPS])
    off = int(C[L.C_STRIP_OFF])
    sa0 = sa1 = sa2 = sb0 = sb1 = sb2 = sr = sx = 0.0
    for i in range(n):
        b = off + i * L.ST_COLS
        x, g2 = C[b + L.ST_X], C[b + L.ST_G2]
        ya = C[b + L.ST_WY] * C[L.C_AM_Y] * g2
        zb = C[b + L.ST_WZ] * C[L.C_AM_Z] * g2
        sa0 += ya
        sa1 += ya * x
        sa2 += ya * x * x
        sb0 += zb
        sb1 += zb * x
        sb2 += zb * x * x
        sr += C[b + L.ST_WZ] * C[L.C_AM_R] * g2 * g2
        sx += C[L.C_AM_X] * C[b + L.ST_V]
    M = [0.0] * am.N_TRI
    am.add_hull_at(M, 0, sa0, sa1, sa2, sb0, sb1, sb2, sr, sx, C[L.C_HULL_ZA])
    return bem.full(M)


def float_level_draft(C: list[float], strips: HullStrips, mass: float) -> float | None:
    """Returns the body origin's height (m) where the level hull floats (buoyancy = weight), None if
    it sinks."""
    from . import buoyancy
    from .loads import workspace_size

    rho = C[L.C_RHO_WATER]
    if rho * strips.hull_volume <= mass or mass <= 0.0:
        return None
    level = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    W = [0.0] * workspace_size(strips.n)
    lo, hi = -0.1, 0.1  # body-origin height: deep (buoyancy > weight) ... dry
    for _ in range(60):
        z = 0.5 * (lo + hi)
        vol = buoyancy.hull_hydrostatics(C, (0.0, 0.0, z), level, 0.0, W)[0]
        lo, hi = (z, hi) if rho * vol > mass else (lo, z)
    return 0.5 * (lo + hi)


def radiation_block(C: list[float], strips: HullStrips, mass: float, doc, wave_period: float | None = None) -> None:
    """Writes the float's BEM terms: the level float's waterplane area (the reference of
    radiation.waterplane_share), the speed U_c = g / (4 w_heave) where they fade, and, at the pose
    BEM solved (its file's float), the radiation damping B and the free-surface added mass
    dA = A_BEM - the strip and plate model's, BEM's terms (i, j) at sqrt(w_i w_j) of the natural
    frequencies (bem.at_reference) or, in a regular sea of wave_period s, at the wave's frequency (as
    WEC-Sim runs regular waves without the radiation convolution), each divided by the waterplane
    share there so that the kernel gives BEM's values at that pose."""
    from . import buoyancy, radiation
    from .loads import robot_loads, workspace_size

    z = float_level_draft(C, strips, mass)
    if z is None or C[L.C_GRAVITY] <= 0.0:  # no float, or no gravity: no surface waves to make
        return
    level = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    C[L.C_BEM_AWP] = buoyancy.waterplane_area(strips, (0.0, 0.0, z), level)
    w, A, B, _, _, _ = bem.float_system(doc)
    modes = bem.modes(doc)
    C[L.C_BEM_UC] = C[L.C_GRAVITY] / (4.0 * modes["heave"]["omega_n"])
    scale = C[L.C_RHO_WATER] / doc["provenance"]["rho_kg_m3"]
    f = doc["float"]
    c, s = math.cos(f["pitch_rad"]), math.sin(f["pitch_rad"])
    R = (c, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, c)
    S = [0.0] * L.N_STATE
    S[L.S_POS + 2] = f["z_origin_m"]
    S[L.S_R:L.S_R + 9] = R
    O = [0.0] * L.N_OUT
    W = [0.0] * workspace_size(strips.n)
    robot_loads(C, S, O, W)  # C_BEM_DA still zero: the strip and plate model alone
    s0 = radiation.waterplane_share(C, W, R)
    if s0 <= 0.0:
        return
    if wave_period:  # a regular sea: every term at the wave's frequency (WEC-Sim's regular waves)
        wr = 2.0 * math.pi / wave_period
        A_ref, B_ref = bem.at_frequency(w, A, wr), bem.at_frequency(w, B, wr)
    else:  # still water, a spectrum: at the natural frequencies
        A_ref, B_ref = bem.reference_coefficients(doc)
    # B at one frequency radiates energy (positive semi-definite); terms taken at different frequencies
    # need not be: the negative eigenvalues (< 0.1 % of the largest here) are set to zero
    lam, vec = np.linalg.eigh(0.5 * (B_ref + B_ref.T))
    B_ref = (vec * np.maximum(lam, 0.0)) @ vec.T
    C[L.C_BEM_B:L.C_BEM_B + 21] = bem.lower(B_ref * (scale / s0))
    if C[L.C_AM_ON] > 0.0:
        dA = A_ref * scale - bem.full(O[L.O_MA:L.O_MA + 21])
        C[L.C_BEM_DA:L.C_BEM_DA + 21] = bem.lower(dA / s0)


DIFFRACTION_AMPLITUDE = 1e-4  # m, the wave that linearises the strip model's wave load (linear at 1e-4)


def float_pose(C: list[float], mass: float) -> tuple[float, float] | None:
    """Returns (z of the origin m, nose-up pitch rad) of the level-rolled float (buoyancy.float_equilibrium
    with the CG at the origin), None if the robot does not float."""
    from . import buoyancy

    try:
        return buoyancy.float_equilibrium(C, mass, (0.0, 0.0, 0.0), C[L.C_GRAVITY])
    except ValueError:
        return None


def strip_excitation(C: list[float], pose, omega: float, depth: float = 0.0, stretching: str = "wheeler",
                     added_mass: bool = True) -> np.ndarray:
    """Returns the strip model's linearised wave load (6 complex, body frame about the origin, per m of
    amplitude, Re(X a e^{-i w t}) against the elevation at the origin) on the float held at pose (z,
    pitch) in a wave along +x of angular frequency omega: the first harmonic from two phases of a
    DIFFRACTION_AMPLITUDE wave through robot_loads (Froude-Krylov under the local surface and, with
    added_mass, each part's M_A times the water's acceleration; the BEM terms off)."""
    return strip_excitations(C, pose, [omega], depth, stretching, added_mass)[0]


def strip_excitations(C: list[float], pose, omegas, depth: float = 0.0, stretching: str = "wheeler",
                      added_mass: bool = True) -> list[np.ndarray]:
    """Returns strip_excitation at each of omegas (the held float's still-water load, which every
    frequency's first harmonic is taken against, computed once)."""
    from .loads import robot_loads, workspace_size

    z, pitch = pose
    c, s = math.cos(pitch), math.sin(pitch)
    R = (c, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, c)
    Ci = list(C)
    Ci[L.C_BEM_DX_OFF] = -1.0
    Ci[L.C_BEM_AWP] = 0.0  # no float terms
    if not added_mass:
        Ci[L.C_AM_ON] = 0.0
    off = int(Ci[L.C_WAVE_OFF])
    if off <= 0:  # still water: the wave table goes at the end
        off = len(Ci)
        Ci[L.C_WAVE_OFF] = off
        Ci.extend([0.0] * wv.table_size(1))
    Ci[L.C_WAVE_AMAX] = DIFFRACTION_AMPLITUDE
    W = [0.0] * workspace_size(int(Ci[L.C_N_STRIPS]))

    def load(t: float, waves_on: bool) -> np.ndarray:
        S = [0.0] * L.N_STATE
        S[L.S_POS + 2] = z
        S[L.S_R:L.S_R + 9] = R
        S[L.S_TIME] = t
        Ci[L.C_WAVE_N] = 1.0 if waves_on else 0.0
        O = [0.0] * L.N_OUT
        robot_loads(Ci, S, O, W)
        return np.array(O[L.O_F:L.O_F + 3] + O[L.O_M:L.O_M + 3])

    still = load(0.0, False)
    out = []
    for omega in omegas:
        k = wv.wavenumber(omega, depth, Ci[L.C_GRAVITY])
        one = wv.Components(np.array([DIFFRACTION_AMPLITUDE]), np.array([omega]), np.array([k]), np.array([0.0]),
                            np.array([0.0]), float(depth))
        Ci[off:off + wv.table_size(1)] = wv.table(one, Ci[L.C_RHO_WATER], Ci[L.C_GRAVITY], stretching)
        T = 2.0 * math.pi / omega
        out.append(((load(0.0, True) - still) + 1j * (load(0.25 * T, True) - still)) / DIFFRACTION_AMPLITUDE)
    return out


def diffraction_block(C: list[float], params, mass: float, doc) -> None:
    """Appends, per sea component, a_c dX(w_c) (radiation.DX_COLS floats): BEM's diffraction (the whole
    robot's excitation less its Froude-Krylov part: bem.float_system) less the strip model's stand-in for
    it, each part's M_A times the water's acceleration (strip_excitation with and without added mass);
    the strip Froude-Krylov stays the model's own. Zero outside BEM's frequency range and for a robot
    that does not float."""
    from . import radiation

    pose = float_pose(C, mass)
    if pose is None:
        return
    off, n = int(C[L.C_WAVE_OFF]), int(C[L.C_WAVE_N])
    rows_w = [off + wv.WH_COLS + i * wv.WV_COLS for i in range(n)]
    comp = [(C[r + wv.WV_A], C[r + wv.WV_W]) for r in rows_w]
    w_b, _, _, X_d, _, _ = bem.float_system(doc)
    scale = C[L.C_RHO_WATER] / doc["provenance"]["rho_kg_m3"]
    depth, st = float(params.waves.depth), params.waves.stretching
    inside = [om for a, om in comp if a > 0.0 and w_b[0] <= om <= w_b[-1]]
    wet = dict(zip(inside, strip_excitations(C, pose, inside, depth, st)))
    dry = dict(zip(inside, strip_excitations(C, pose, inside, depth, st, False)))
    out = []
    for a, om in comp:
        row = [0.0] * radiation.DX_COLS
        if a > 0.0 and w_b[0] <= om <= w_b[-1]:
            morison = wet[om] - dry[om]
            xd = scale * (bem.at_frequency(w_b, X_d.real, om) + 1j * bem.at_frequency(w_b, X_d.imag, om))
            d = a * (xd - morison)
            row = [float(v) for v in d.real] + [float(v) for v in d.imag]
        out.extend(row)
    C[L.C_BEM_DX_OFF] = len(C)
    C.extend(out)
