"""Added mass as inertia: the 6x6 M_A of every wetted part about the body origin, the
Coriolis-centripetal load C_A(nu) nu, the wings' shape change in the Lagrangian (the fluid's
kinetic energy 1/2 nu' M_A(k) nu with the hinge angles k among the coordinates: -(dM_A/dk) k_dot nu
on the body, dT/dk on each hinge) and the momentum-form load of parts entering the water (part
of the per-step kernel, physics/loads.py; the adaptor sim/callback.py puts M_A into MuJoCo's mass
matrix).

Body frame, nu = (u, v, w, p, q, r): velocity of the body origin relative to the water and the
angular velocity. M_A is the sum of
- hull strips (slender-body strip theory): per unit length sway rho pi b^2, heave rho pi a^2,
  roll rho pi (a^2 - b^2)^2 / 8 (Lamb's ellipse), times the strip's immersion factor phi and a
  3-D weight that makes the deep totals equal Lamb's spheroid factors k2 and k'; axial
  k1 rho V_wet;
- fins and wings: their deep 6x6 from the boundary-element solution of the robot (physics/bem.py:
  per fixed fin, per wing and degree of opening, the interaction with the hull included), times
  their wet fraction; the hull's 3-D correction from BEM times its wet volume share;
- at the float, BEM's free-surface added mass, weighted by radiation.float_weight.
phi(zeta) follows Wagner's wetted half-width c while a section enters (m = rho pi c^2 / 2: the
free surface halves the deep value) and rises smoothly to the deep value once the section is
one half-height under. Derivation, sources and checks: docs/physics.md (Added mass).
"""


import functools
import math

from . import fins
from . import hydrodynamics as hydro
from . import plate_mass
from .geometry import opening_index
from ._kernel import inline, kernel
from .vec3 import madd6
from .layout import (C_AM_R, C_AM_X, C_BEM_DA, C_HULL_DA, C_HULL_V, C_AM_Y, C_AM_Z, C_FIN_OFF, C_HULL_H, C_HULL_W, C_HULL_ZA,
                     C_N_STRIPS, C_RHO_WATER, C_STRIP_OFF, C_WAGNER_N, C_WAGNER_NC, C_WAGNER_OFF,
                     C_WAGNER_STEP, FN_AMC, FN_AMD, FN_AMS, FN_AVOL, FN_C, FN_COLS, N_FIXED_FINS, WING_GRID,
                     O_AM_F, O_AM_M, O_MA, O_SLAM_F, O_SLAM_M, O_SLAM_P, PT_A, PT_COLS, PT_ET, PT_ETA,
                     PT_EX, PT_EY, ST_COLS, ST_G, ST_G2, ST_V, ST_WY, ST_WZ, ST_X, W_MA, W_MA_CHOL,
                     W_MA_CORR)
from .layout import N_TRI  # noqa: F401  (a 6x6 lower triangle: 21 floats)
from .scratch import at

# Wagner phase ends when the wetted half-width reaches the section's half-width: for an
# elliptic section at zeta_hat = 1 - 2/pi of its half-height (Wagner condition, exact).
ZETA_DEEP = 3.0  # normalised penetration (section half-heights) where phi reaches 1, assumed:
#                  the section's top is one half-height under, its free-surface image >= 3 radii away
RAD_TO_DEG = 180.0 / math.pi  # the wing-fin grid has one row per degree


@kernel
def tri(i, j):
    """Returns the index of (i, j), i >= j, in a row-major lower triangle."""
    return i * (i + 1) // 2 + j


@kernel
def immersion_factor(C, zeta):
    """Returns (phi, dphi/dzeta) of a hull section at normalised penetration zeta (depth of its
    lowest point over its vertical half-extent): 0 dry, Wagner while entering, 1 deep."""
    if zeta <= 0.0:
        return 0.0, 0.0
    off = int(C[C_WAGNER_OFF])
    n = int(C[C_WAGNER_N])
    step = C[C_WAGNER_STEP]
    zw = (n - 1) * step  # end of the Wagner table
    if zeta < zw:
        x = zeta / step
        i = int(x)
        f = x - i
        a = C[off + i]
        b = C[off + i + 1]
        return a + f * (b - a), (b - a) / step
    if zeta >= ZETA_DEEP:
        return 1.0, 0.0
    # from the table's end (value p0, slope m0 of its last cell) to (ZETA_DEEP, 1) with zero slope,
    # C1 at both joins and monotone for any section table: the cubic Hermite while it is monotone,
    # h m0 <= 3 (1 - p0) (the ellipse: 0.88 <= 1.5), else 1 - (1 - p0)(1 - s)^a, a = h m0 / (1 - p0) > 3,
    # the family's continuation past that bound (at a = 3 both are 1 - (1 - p0)(1 - s)^3): a wedge's
    # steep end (a = 7.4) made the Hermite overshoot to 1.22 (docs/physics.md, Added mass)
    h = ZETA_DEEP - zw
    w = 1.0 / h
    s = (zeta - zw) * w
    p0 = C[off + n - 1]
    if p0 >= 1.0:  # (no Wagner table ends above the deep value: c^2/2 <= 1/2; held, never to fall)
        return p0, 0.0
    hm0 = h * (p0 - C[off + n - 2]) / step
    if hm0 > 3.0 * (1.0 - p0):
        a = hm0 / (1.0 - p0)
        r = (1.0 - s) ** (a - 1.0)
        return 1.0 - (1.0 - p0) * r * (1.0 - s), (1.0 - p0) * a * r * w
    s2 = s * s
    s3 = s2 * s
    phi = (2.0 * s3 - 3.0 * s2 + 1.0) * p0 + (s3 - 2.0 * s2 + s) * hm0 + (3.0 * s2 - 2.0 * s3)
    dphi = ((6.0 * s2 - 6.0 * s) * p0 + (3.0 * s2 - 4.0 * s + 1.0) * hm0 + (6.0 * s - 6.0 * s2)) * w
    return phi, dphi


@kernel
def entry_kappa(C, zeta):
    """Returns kappa(zeta): the Modified Logvinovich Model's share of the momentum-form entry load
    (added_mass.entry_tables: the table after phi's, same grid), held at its last value past it."""
    off = int(C[C_WAGNER_OFF])
    n = int(C[C_WAGNER_N])
    step = C[C_WAGNER_STEP]
    k = off + n
    x = zeta / step
    if x <= 0.0:
        return C[k]
    if x >= n - 1:
        return C[k + n - 1]
    i = int(x)
    f = x - i
    return C[k + i] + f * (C[k + i + 1] - C[k + i])


@kernel
def wagner_half_width_rate(C, zeta):
    """Returns d c_hat / d zeta_hat of the Wagner wetted half-width (0 past the Wagner phase: past
    the chine, where a knuckled section's table goes on with its fictitious-body continuation)."""
    off = int(C[C_WAGNER_OFF])
    n = int(C[C_WAGNER_NC])
    step = C[C_WAGNER_STEP]
    if zeta <= 0.0 or zeta >= (n - 1) * step:
        return 0.0
    i = int(zeta / step)
    # phi = c_hat^2 / 2 at the table nodes: difference c_hat itself over the cell (exact for a wedge,
    # no 1/sqrt(phi) blow-up in the first cells; d(c^2/2)/dzeta = c dc/dzeta, not 2 c dc/dzeta)
    return (math.sqrt(2.0 * C[off + i + 1]) - math.sqrt(2.0 * C[off + i])) / step


@kernel
def add_plate_at(M, at, k, C, base):
    """Adds k times the fin row's plate added mass (k = wet fraction x mass) into M[at:at+21]."""
    for i in range(6):
        di = C[base + FN_AMD + i]
        si = C[base + FN_AMS + i]
        ci = C[base + FN_AMC + i]
        for j in range(i + 1):
            M[at + tri(i, j)] += k * (di * C[base + FN_AMD + j] + si * C[base + FN_AMS + j]
                                      + ci * C[base + FN_AMC + j])


@kernel
def add_hull_at(M, at, sa0, sa1, sa2, sb0, sb1, sb2, sr, sx, za):
    """Adds the hull strip sums into M[at:at+21]: sway (sa) and heave (sb) masses with their first
    and second moments in x, roll inertia sr, axial mass sx; strips on the axis z = za."""
    M[at + 0] += sx            # (0, 0)
    M[at + 10] += za * sx      # (4, 0)
    M[at + 2] += sa0           # (1, 1)
    M[at + 7] -= za * sa0      # (3, 1)
    M[at + 16] += sa1          # (5, 1)
    M[at + 9] += za * za * sa0 + sr  # (3, 3)
    M[at + 18] -= za * sa1     # (5, 3)
    M[at + 20] += sa2          # (5, 5)
    M[at + 5] += sb0           # (2, 2)
    M[at + 12] -= sb1          # (4, 2)
    M[at + 14] += sb2 + za * za * sx  # (4, 4)


@kernel
def mul_sym_at(M, at, x0, x1, x2, x3, x4, x5):
    """Returns M x for the symmetric 6x6 M stored as a lower triangle at M[at:at+21]."""
    m = at
    y0 = M[m] * x0 + M[m + 1] * x1 + M[m + 3] * x2 + M[m + 6] * x3 + M[m + 10] * x4 + M[m + 15] * x5
    y1 = M[m + 1] * x0 + M[m + 2] * x1 + M[m + 4] * x2 + M[m + 7] * x3 + M[m + 11] * x4 + M[m + 16] * x5
    y2 = M[m + 3] * x0 + M[m + 4] * x1 + M[m + 5] * x2 + M[m + 8] * x3 + M[m + 12] * x4 + M[m + 17] * x5
    y3 = M[m + 6] * x0 + M[m + 7] * x1 + M[m + 8] * x2 + M[m + 9] * x3 + M[m + 13] * x4 + M[m + 18] * x5
    y4 = M[m + 10] * x0 + M[m + 11] * x1 + M[m + 12] * x2 + M[m + 13] * x3 + M[m + 14] * x4 + M[m + 19] * x5
    y5 = M[m + 15] * x0 + M[m + 16] * x1 + M[m + 17] * x2 + M[m + 18] * x3 + M[m + 19] * x4 + M[m + 20] * x5
    return y0, y1, y2, y3, y4, y5


@kernel
def add_outer_at(M, at, k, v0, v1, v2, v3, v4, v5):
    """Adds k v v' into the lower triangle M[at:at+21]."""
    v = (v0, v1, v2, v3, v4, v5)
    for i in range(6):
        ki = k * v[i]
        for j in range(i + 1):
            M[at + tri(i, j)] += ki * v[j]


@kernel
def plate_centre_zdot(C, base, vz_world, R, p, q, r):
    """Returns the world vertical velocity (m/s) of the fin row's centre: v_z + up . (omega x c)."""
    cx = C[base + FN_C]
    cy = C[base + FN_C + 1]
    cz = C[base + FN_C + 2]
    return vz_world + R[6] * (q * cz - r * cy) + R[7] * (r * cx - p * cz) + R[8] * (p * cy - q * cx)


@kernel
def surface_rate(W, row, C, base, v_world, R, p, q, r):
    """Returns d(eta)/dt (m/s) of the local surface under the fin row's centre as the centre moves:
    d eta/dt + grad eta . (its horizontal velocity); the sea sampled in W[row:] (loads.sample_sea)."""
    cx = C[base + FN_C]
    cy = C[base + FN_C + 1]
    cz = C[base + FN_C + 2]
    wx = q * cz - r * cy
    wy = r * cx - p * cz
    wz = p * cy - q * cx
    vx = v_world[0] + R[0] * wx + R[1] * wy + R[2] * wz
    vy = v_world[1] + R[3] * wx + R[4] * wy + R[5] * wz
    return W[row + PT_ET] + W[row + PT_EX] * vx + W[row + PT_EY] * vy


@kernel
def fluid_push(W, row, k, v0, v1, v2):
    """Returns k (v . a): the part's added mass k along the unit direction v (body frame) times the
    water's acceleration there (W[row + PT_A:], body frame)."""
    return k * (v0 * W[row + PT_A] + v1 * W[row + PT_A + 1] + v2 * W[row + PT_A + 2])


@inline
def hull_added_mass(C, W, R, v_world, nu, sw):
    """Adds the hull strips' M_A (strip theory, each strip's immersion factor, BEM's 3-D correction)
    into W_MA and the rate of its growing part (strips entering) into W_MA_RATE; returns (peak Wagner
    pressure Pa, (fx, fy, fz, mx, my, mz) of M_A times the water's acceleration at the strips:
    waves, sw >= 0, else zeros). W[0:2n]: wet shares and waterline parameters (buoyancy)."""
    n = int(C[C_N_STRIPS])
    off = int(C[C_STRIP_OFF])
    r20 = R[6]
    r21 = R[7]
    r22 = R[8]
    p = nu[3]
    q = nu[4]
    r = nu[5]
    za = C[C_HULL_ZA]
    big_w = C[C_HULL_W]
    big_h = C[C_HULL_H]
    msup = math.sqrt(big_w * big_w * r21 * r21 + big_h * big_h * r22 * r22)
    if msup < 1e-12:
        msup = 1e-12
    # rates of the section support M and of world-up in body axes (u_dot = u x omega)
    dr21 = r22 * p - r20 * r
    dr22 = r20 * q - r21 * p
    dm = (big_w * big_w * r21 * dr21 + big_h * big_h * r22 * dr22) / msup
    vz_w = v_world[2]
    sa0 = sa1 = sa2 = sb0 = sb1 = sb2 = sr = sx = 0.0
    ta0 = ta1 = ta2 = tb0 = tb1 = tb2 = tr = tx = 0.0
    am_y = C[C_AM_Y]
    am_z = C[C_AM_Z]
    am_r = C[C_AM_R]
    am_x = C[C_AM_X]
    rho = C[C_RHO_WATER]
    p_peak = 0.0
    gx = gy = gz = gmx = gmy = gmz = 0.0  # M_A times the water's acceleration (waves)
    vwet = 0.0  # the hull's wet volume
    for i in range(n):
        h = W[n + i]
        zeta = 1.0 + h
        if zeta <= 0.0:
            continue
        base = off + i * ST_COLS
        x = C[base + ST_X]
        g = C[base + ST_G]
        g2 = C[base + ST_G2]
        phi, dphi = immersion_factor(C, zeta)
        # h = depth / (g M): its rate from the section centre's vertical velocity and M's rate
        zdot = vz_w + r20 * q * za + r21 * (r * x - p * za) - r22 * q * x  # world z-rate of (x, 0, za)
        if sw >= 0:  # relative to the local surface under the moving section
            row = sw + i * PT_COLS
            xdot = v_world[0] + R[0] * q * za + R[1] * (r * x - p * za) - R[2] * q * x
            ydot = v_world[1] + R[3] * q * za + R[4] * (r * x - p * za) - R[5] * q * x
            zdot -= W[row + PT_ET] + W[row + PT_EX] * xdot + W[row + PT_EY] * ydot
        hdot = -zdot / (g * msup) - h * dm / msup
        rate = dphi * hdot
        ya = phi * C[base + ST_WY] * am_y * g2
        zb = phi * C[base + ST_WZ] * am_z * g2
        rr = phi * C[base + ST_WZ] * am_r * g2 * g2
        fx_ = am_x * C[base + ST_V] * W[i]
        vwet += C[base + ST_V] * W[i]
        sa0 += ya
        sa1 += ya * x
        sa2 += ya * x * x
        sb0 += zb
        sb1 += zb * x
        sb2 += zb * x * x
        sr += rr
        sx += fx_
        if sw >= 0:
            row = sw + i * PT_COLS
            ga = fx_ * W[row + PT_A]
            gb = ya * W[row + PT_A + 1]
            gc = zb * W[row + PT_A + 2]
            gx += ga
            gy += gb
            gz += gc
            gmx -= za * gb
            gmy += za * ga - x * gc
            gmz += x * gb
        if rate > 0.0:  # entering: the momentum-form load d(M_A nu)/dt acts, times MLM's share kappa
            rate *= entry_kappa(C, zeta)
            ya = rate * C[base + ST_WY] * am_y * g2
            zb = rate * C[base + ST_WZ] * am_z * g2
            ta0 += ya
            ta1 += ya * x
            ta2 += ya * x * x
            tb0 += zb
            tb1 += zb * x
            tb2 += zb * x * x
            tr += rate * C[base + ST_WZ] * am_r * g2 * g2
            if h < 1.0:
                # axial share follows the wet area, f(h): df/dh = 2 sqrt(1 - h^2) / pi
                tx += am_x * C[base + ST_V] * 2.0 * math.sqrt(1.0 - h * h) / math.pi * hdot
            # Wagner peak pressure 1/2 rho c_dot^2, c_dot = e_h dc_hat/dzeta zeta_dot
            e_h = g * big_w * big_h / msup
            cdot = e_h * wagner_half_width_rate(C, zeta) * hdot
            pk = 0.5 * rho * cdot * cdot
            if pk > p_peak:
                p_peak = pk
    base_m = at(W_MA, n)
    add_hull_at(W, base_m, sa0, sa1, sa2, sb0, sb1, sb2, sr, sx, za)
    add_hull_at(W, base_m + N_TRI, ta0, ta1, ta2, tb0, tb1, tb2, tr, tx, za)
    if vwet > 0.0:  # the 3-D correction of the strip sums from BEM's deep hull, by the wet volume share
        plate_mass.add_row(W, at(W_MA_CORR, n), vwet / C[C_HULL_V], C, C_HULL_DA)
    return p_peak, (gx, gy, gz, gmx, gmy, gmz)


@inline
def fin_added_mass(C, W, i, pz, R, v_world, nu, surface_z, fw, g):
    """Adds fixed fin i's deep M_A (its BEM row, plate_mass, times its wet fraction) into W_MA and,
    while it wets, its rate into W_MA_RATE; returns g (a running 6-sum) plus the plate's M_A times
    the water's acceleration at it (waves, fw >= 0)."""
    base = int(C[C_FIN_OFF]) + i * FN_COLS
    row = fw + i * PT_COLS
    d, e = fins.fin_depth(C, base, pz, R, surface_z if fw < 0 else surface_z + W[row + PT_ETA])
    wf = fins.wet_fraction(d, e)
    if wf <= 0.0:
        return g
    at_m = at(W_MA, int(C[C_N_STRIPS]))
    am = plate_mass.fin_row_at(C, i)
    plate_mass.add_part(W, at_m, at(W_MA_CORR, int(C[C_N_STRIPS])), wf, 0.0, C, am, am)
    depth_rate = -plate_centre_zdot(C, base, v_world[2], R, nu[3], nu[4], nu[5])
    if fw >= 0:
        depth_rate += surface_rate(W, row, C, base, v_world, R, nu[3], nu[4], nu[5])
        t0, t1, t2, t3, t4, t5 = plate_mass.part_times(C, am, W[row + PT_A], W[row + PT_A + 1], W[row + PT_A + 2],
                                                       0.0, 0.0, 0.0)
        g = (g[0] + wf * t0, g[1] + wf * t1, g[2] + wf * t2, g[3] + wf * t3, g[4] + wf * t4, g[5] + wf * t5)
    fr = fins.wet_fraction_rate(d, e, depth_rate)
    if fr > 0.0:  # (its positive semi-definite half: the entry load may only take energy)
        plate_mass.add_row(W, at_m + N_TRI, fr, C, am)
    return g


@inline
def wing_added_mass(C, W, side, k, k_rate, pz, R, v_world, nu, surface_z, fw, g, kx):
    """Adds wing side's (0 left, 1 right) deep M_A at opening k (rad: the C1 cubic through its BEM
    rows, one a degree, plate_mass.cubic_weights, times its wet fraction) into W_MA, and the rate of
    its wetting part into W_MA_RATE; returns (g, kx, hinge): g plus the wing's M_A times the water's
    acceleration (waves, fw >= 0); kx plus the fan's shape change (dM_A/dk) k_rate nu (k_rate: the
    hinge's rad/s), both ways; and the hinge's generalised force dT/dk = 1/2 nu' (dM_A/dk) nu (N m,
    + opens) of the fluid's kinetic energy T = 1/2 nu' M_A(k) nu: the shape change in the
    Lagrangian (the fan opens in its own plane, so T holds no k_dot; docs/physics.md Added mass)."""
    u = nu[0]
    v = nu[1]
    w = nu[2]
    p = nu[3]
    q = nu[4]
    r = nu[5]
    j, f = opening_index(k)
    b0 = hydro.wing_fin_base(C, side, j)
    b1 = b0 + FN_COLS
    row0 = fw + (N_FIXED_FINS + 2 * side) * PT_COLS
    row1 = row0 + PT_COLS
    d0, e0 = fins.fin_depth(C, b0, pz, R, hydro.wing_row_surface(W, fw, side, 0, surface_z))
    d1, e1 = fins.fin_depth(C, b1, pz, R, hydro.wing_row_surface(W, fw, side, 1, surface_z))
    wf0 = fins.wet_fraction(d0, e0)
    wf1 = fins.wet_fraction(d1, e1)
    wf = (1.0 - f) * wf0 + f * wf1
    if wf <= 0.0:
        return g, kx, 0.0
    at_m = at(W_MA, int(C[C_N_STRIPS]))
    gw = 1.0 - f
    inside = 0.0 < k * RAD_TO_DEG < WING_GRID
    rate0 = -plate_centre_zdot(C, b0, v_world[2], R, p, q, r)
    rate1 = -plate_centre_zdot(C, b1, v_world[2], R, p, q, r)
    if fw >= 0:
        rate0 += surface_rate(W, row0, C, b0, v_world, R, p, q, r)
        rate1 += surface_rate(W, row1, C, b1, v_world, R, p, q, r)
    # the wet fraction's rate: the rows' depths changing, and the blend moving between the rows
    wr = gw * fins.wet_fraction_rate(d0, e0, rate0) + f * fins.wet_fraction_rate(d1, e1, rate1)
    if inside:
        wr += (wf1 - wf0) * k_rate * RAD_TO_DEG
    # M_A(k): the C1 cubic through the wing's rows (one a degree), continued past the table's ends
    # by its end slope (plate_mass.cubic_weights): dT/dk has no jump at a degree nor at the stops
    jm, wa, wb, wc, wd, da, db, dc, dd = plate_mass.cubic_weights(k * RAD_TO_DEG, WING_GRID)
    a0 = plate_mass.wing_row_at(C, side, jm)
    a1 = a0 + plate_mass.N_ROW
    am = a0 - plate_mass.N_ROW if jm > 0 else a0
    a2 = a1 + plate_mass.N_ROW if jm + 1 < WING_GRID else a1
    # M_A: the rows' positive semi-definite halves blended linearly (non-negative weights) into W_MA; the
    # rest of the cubic through the whole rows into the correction W_MA_CORR (plate_mass.psd_share)
    corr = at(W_MA_CORR, int(C[C_N_STRIPS]))
    l0 = plate_mass.wing_row_at(C, side, j)
    plate_mass.add_rows(W, at_m, wf * gw, wf * f, C, l0, l0 + plate_mass.N_ROW)
    plate_mass.add_rows(W, corr, -wf * gw, -wf * f, C, l0, l0 + plate_mass.N_ROW)
    plate_mass.add_whole4(W, corr, wf, C, am, wa, a0, wb, a1, wc, a2, wd)
    if fw >= 0:  # M_A a, the water's acceleration blended between the two rows' points
        ax = gw * W[row0 + PT_A] + f * W[row1 + PT_A]
        ay = gw * W[row0 + PT_A + 1] + f * W[row1 + PT_A + 1]
        az = gw * W[row0 + PT_A + 2] + f * W[row1 + PT_A + 2]
        t0, t1, t2, t3, t4, t5 = plate_mass.rows4_times(C, am, wa, a0, wb, a1, wc, a2, wd, ax, ay, az, 0.0, 0.0, 0.0)
        g = (g[0] + wf * t0, g[1] + wf * t1, g[2] + wf * t2, g[3] + wf * t3, g[4] + wf * t4, g[5] + wf * t5)
    if wr > 0.0:  # wetting: the momentum-form load of the growing part (its positive semi-definite halves)
        plate_mass.add_rows(W, at_m + N_TRI, wr * gw, wr * f, C, l0, l0 + plate_mass.N_ROW)
    # the shape: dM_A/dk nu at a fixed wet fraction (its change is immersion, above), per degree
    t0, t1, t2, t3, t4, t5 = plate_mass.rows4_times(C, am, da, a0, db, a1, dc, a2, dd, u, v, w, p, q, r)
    # on the hinge: dT/dk = 1/2 nu' dM_A/dk nu
    hinge = 0.5 * wf * RAD_TO_DEG * (u * t0 + v * t1 + w * t2 + p * t3 + q * t4 + r * t5)
    # on the body: the fan opening or closing, dM_A/dt nu (both ways)
    c = wf * k_rate * RAD_TO_DEG
    kx = (kx[0] + c * t0, kx[1] + c * t1, kx[2] + c * t2, kx[3] + c * t3, kx[4] + c * t4, kx[5] + c * t5)
    return g, kx, hinge


@inline
def kirchhoff_load(W, at, nu):
    """Returns -(C_A(nu) nu + M_A Jdot qdot) (body frame, N and N m about the origin) of the
    added mass M_A stored as a lower triangle at W[at:at+21]: the fluid momentum p = M11 v + M12 w
    and angular momentum h = M21 v + M22 w (Kirchhoff) give C_A(nu) nu = (omega x p,
    omega x h + v x p) (Fossen 2011 eq. 6.43); the free joint's Jdot qdot is -omega x v."""
    u = nu[0]
    v = nu[1]
    w = nu[2]
    p = nu[3]
    q = nu[4]
    r = nu[5]
    k0, k1, k2, k3, k4, k5 = mul_sym_at(W, at, u, v, w, p, q, r)
    a0 = -(q * w - r * v)
    a1 = -(r * u - p * w)
    a2 = -(p * v - q * u)
    j0, j1, j2, j3, j4, j5 = mul_sym_at(W, at, a0, a1, a2, 0.0, 0.0, 0.0)
    return (-(q * k2 - r * k1) - j0, -(r * k0 - p * k2) - j1, -(p * k1 - q * k0) - j2,
            -(q * k5 - r * k4) - (v * k2 - w * k1) - j3, -(r * k3 - p * k5) - (w * k0 - u * k2) - j4,
            -(p * k4 - q * k3) - (u * k1 - v * k0) - j5)


@kernel
def added_mass_loads(C, W, pos, R, v_world, nu, wings, wing_rates, surface_z, O, sw=-1, fw=-1, s_bem=0.0):
    """Returns (fx, fy, fz, mx, my, mz, hinge_left, hinge_right): -(C_A(nu) nu + M_A Jdot qdot), the
    wings' shape change -(dM_A/dk) k_dot nu and the momentum-form (slamming) load of parts whose
    immersion grows, body frame, N and N m about the origin; and each wing hinge's generalised force
    dT/dk = 1/2 nu' (dM_A/dk) nu of the fluid's kinetic energy (N m, + opens). Writes M_A (21, body
    frame about the origin) into O[O_MA:], the breakdown (added-mass and slam loads, peak Wagner
    pressure) into O.

    W: workspace: strip wet shares W[0:n], waterline parameters h W[n:2n] (from
    buoyancy.hull_hydrostatics), M_A and its rate in W_MA, W_MA_RATE (layout.SCRATCH). nu: (u, v, w, p, q, r) of the origin
    relative to the water; v_world: the origin's world velocity. Waves (sw, fw >= 0: the sea at
    the strips and fins, loads.sample_sea): each part's immersion rate follows its local surface,
    and each part adds its added mass times the water's acceleration there (M_A a, Morison's
    inertia term beyond Froude-Krylov). Parts: the hull (hull_added_mass), the fixed fins
    (fin_added_mass), the wings (wing_added_mass), summed in that order, then the float's
    free-surface term times s_bem (radiation.float_weight).
    """
    n = int(C[C_N_STRIPS])
    base_m = at(W_MA, n)  # M_A, then the rate of its growing part (W_MA_RATE = W_MA + N_TRI)
    corr = at(W_MA_CORR, n)
    for i in range(2 * N_TRI):
        W[base_m + i] = 0.0
    for i in range(N_TRI):
        W[corr + i] = 0.0
    # scratch: M_A at W_MA, the rate of its growing part right after it (layout W_MA_RATE)
    p_peak, g = hull_added_mass(C, W, R, v_world, nu, sw)
    # fixed fins: thin plates, wet fraction from the centre's depth over the real extent
    for i in range(N_FIXED_FINS):
        g = fin_added_mass(C, W, i, pos[2], R, v_world, nu, surface_z, fw, g)
    # wings: their BEM rows interpolated in the opening; the shape change is Lagrangian (both ways,
    # with dT/dk on the hinges), the wetting momentum-form (like entry)
    kx = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    g, kx, hinge_l = wing_added_mass(C, W, 0, wings[0], wing_rates[0], pos[2], R, v_world, nu, surface_z, fw, g, kx)
    g, kx, hinge_r = wing_added_mass(C, W, 1, wings[1], wing_rates[1], pos[2], R, v_world, nu, surface_z, fw, g, kx)
    if s_bem > 0.0:  # the float's free-surface added mass (BEM's A at its frequencies: radiation.py)
        plate_mass.add_row(W, corr, s_bem, C, C_BEM_DA)
    # BEM's corrections of the strip and plate sums, as far as M_A stays positive semi-definite (the
    # fluid's kinetic energy >= 0): all of them at the float and deep, less where a part barely wets
    lam = plate_mass.psd_share(W, base_m, corr, at(W_MA_CHOL, n))
    if lam > 0.0:
        for i in range(N_TRI):
            W[base_m + i] += lam * W[corr + i]
    for i in range(N_TRI):
        O[O_MA + i] = W[base_m + i]
    c0, c1, c2, c3, c4, c5 = kirchhoff_load(W, base_m, nu)
    fx = c0 - kx[0]
    fy = c1 - kx[1]
    fz = c2 - kx[2]
    mx = c3 - kx[3]
    my = c4 - kx[4]
    mz = c5 - kx[5]
    s0, s1, s2, s3, s4, s5 = mul_sym_at(W, base_m + N_TRI, nu[0], nu[1], nu[2], nu[3], nu[4], nu[5])
    if sw >= 0:  # (exact zeros leave the still-water values, -0.0 included: loads.add_wave)
        fx = fx if g[0] == 0.0 else fx + g[0]
        fy = fy if g[1] == 0.0 else fy + g[1]
        fz = fz if g[2] == 0.0 else fz + g[2]
        mx = mx if g[3] == 0.0 else mx + g[3]
        my = my if g[4] == 0.0 else my + g[4]
        mz = mz if g[5] == 0.0 else mz + g[5]
    O[O_AM_F] = fx
    O[O_AM_F + 1] = fy
    O[O_AM_F + 2] = fz
    O[O_AM_M] = mx
    O[O_AM_M + 1] = my
    O[O_AM_M + 2] = mz
    O[O_SLAM_F] = -s0
    O[O_SLAM_F + 1] = -s1
    O[O_SLAM_F + 2] = -s2
    O[O_SLAM_M] = -s3
    O[O_SLAM_M + 1] = -s4
    O[O_SLAM_M + 2] = -s5
    O[O_SLAM_P] = p_peak
    return fx - s0, fy - s1, fz - s2, mx - s3, my - s4, mz - s5, hinge_l, hinge_r



# --- constants (built once per run, not per step) --------------------------------------------
WAGNER_POINTS = 1001  # grid of the Wagner immersion table over 0 <= zeta <= its end
KAPPA_THETA = 2001  # angle grid of the MLM pressure integral per table node (trapezoid)
# kappa's floor, from energy: the kernel keeps Wagner's added mass m as the inertia, so a section
# entering at speed V under the load kappa m_dot V changes body + fluid kinetic energy
# 1/2 (M + m) V^2 at the rate (1/2 - kappa) m_dot V^2: below 1/2 the water would give energy back
# that no work put in (1/2 is the Lagrangian's reversible load; 1, Wagner's, loses 1/2 m_dot V^2 to
# the jets). MLM's own force falls below it on the ellipse (zeta > 0.19 at H/W 1.51) only because
# MLM's own added mass is smaller than Wagner's there (docs/physics.md, Added mass).
KAPPA_MIN = 0.5


def wagner_phi_table(profile, points: int = WAGNER_POINTS, quad: int = 400):
    """Returns (phi values, zeta step): phi = c_hat^2 / 2 of Wagner's wetted half-width on a
    uniform grid of normalised penetration zeta from 0 to where c reaches the half-width.

    profile(x_hat) (numpy-vectorised): height of the section's bottom above its keel, in units of
    its vertical half-extent, at half-breadth x_hat in units of its horizontal half-width,
    0 <= x_hat <= 1. Wagner's condition: int_0^{pi/2} f(c sin t) dt = (pi/2) zeta.
    The table depends on the profile only: kept per process (every run builds it: ~65 ms).
    """
    phi, step = _wagner_phi_table(profile, points, quad)
    return list(phi), step


@functools.lru_cache(maxsize=8)
def _wagner_phi_table(profile, points: int, quad: int) -> tuple[tuple[float, ...], float]:
    import numpy as np

    t = (np.arange(quad) + 0.5) * (0.5 * math.pi / quad)
    s = np.sin(t)
    c = np.linspace(0.0, 1.0, 4001)
    zeta = np.array([np.sum(profile(ci * s)) * (0.5 * math.pi / quad) for ci in c]) / (0.5 * math.pi)
    z_end = float(zeta[-1])
    grid = np.linspace(0.0, z_end, points)
    c_of = np.interp(grid, zeta, c)
    return tuple(float(v) for v in 0.5 * c_of * c_of), z_end / (points - 1)


def entry_tables(profile, aspect: float, slope=None, knuckle: bool = False, points: int = WAGNER_POINTS,
                 quad: int = 400) -> tuple[list[float], list[float], float, int]:
    """Returns (phi, kappa, zeta step, n_chine): the section's entry tables on one uniform grid of
    normalised penetration zeta, as the kernel reads them (C_WAGNER_OFF: phi, then kappa).

    phi: Wagner's immersion factor c_hat^2 / 2 (wagner_phi_table) up to row n_chine - 1, where the
    wetted half-width c reaches the half-width (the chine). kappa: the Modified Logvinovich Model's
    velocity force over Wagner's at the same c and c_dot (Korobkin 2004; mlm_kappa): the share of the
    momentum-form entry load the kernel applies. aspect: the section's vertical over horizontal
    half-extent H/W (kappa depends on it through f'^2; phi does not). slope(x_hat): profile'
    (default: central differences of profile).

    knuckle: the section ends in a knuckle at x_hat = 1 (a chine): past it the table goes on with
    the fictitious-body continuation of Tassin, Korobkin & Cooker 2014: the body continued along its
    tangent at the knuckle, c growing by Wagner's condition on that continued body, the flat-plate
    added mass and the MLM pressure integrated over the real body |x_hat| <= 1 only; the table ends
    where phi reaches the deep value 1 (the kernel holds it there). Without: the table ends at the
    chine (n_chine = its length) and immersion_factor's continuation takes over. kappa is floored at
    KAPPA_MIN (energy, see there) and held at its last value past the table's end (entry_kappa).
    Kept per process (lru_cache): built once per profile and aspect (~0.5 s)."""
    phi, kap, step, nc = _entry_tables(profile, float(aspect), slope, bool(knuckle), points, quad)
    return list(phi), list(kap), step, nc


def _slope_of(profile, slope):
    import numpy as np

    if slope is not None:
        return slope

    def num(x):
        x = np.asarray(x, float)
        e = 1e-6
        lo, hi = np.clip(x - e, 0.0, None), x + e
        return (profile(hi) - profile(lo)) / (hi - lo)
    return num


def mlm_kappa(c_hat, dc_dzeta, aspect: float, slope, real_end: float = 1.0, nth: int = KAPPA_THETA):
    """Returns kappa = F_MLM / F_Wagner (numpy array over the nodes): the velocity part of the Modified
    Logvinovich Model's force (Korobkin 2004, EJAM 15: the flat-plate potential Taylor-expanded onto
    the body, Bernoulli in full with the body condition) over Wagner's flat-plate one, both integrated
    over the wetted body |x| <= min(c, real_end) and at the same c, c_dot:
    p_v / (rho V^2) = (c dc/dh) / s - 1/2 - x^2 / (2 s^2 (1 + f'^2)), s = sqrt(c^2 - x^2), kept where
    positive; Wagner's p / (rho V^2) = (c dc/dh) / s. In units of the section (x = W x_hat,
    h = H zeta): c dc/dh = W c_hat dc_hat/dzeta / aspect, f' = aspect profile'(x_hat); with
    x_hat = c_hat sin(theta) both integrands are finite."""
    import numpy as np

    c = np.asarray(c_hat, float)[:, None]
    cq = np.asarray(dc_dzeta, float)[:, None] / aspect * c  # W c dc/dh in units of W^2
    tm = np.arcsin(np.minimum(1.0, real_end / np.maximum(c, 1e-300)))
    th = tm * np.linspace(0.0, 1.0, nth)[None, :] * (1.0 - 1e-12)
    x = c * np.sin(th)
    cs = np.cos(th)
    fp = aspect * slope(np.clip(x, 0.0, real_end))
    g = np.maximum(cq - 0.5 * c * cs - 0.5 * c * np.sin(th) ** 2 / (cs * (1.0 + fp * fp)), 0.0)
    mlm = np.trapezoid(g, th, axis=1)
    wag = cq[:, 0] * tm[:, 0]
    return np.where(wag > 0.0, mlm / np.where(wag > 0.0, wag, 1.0), 1.0)


@functools.lru_cache(maxsize=16)
def _entry_tables(profile, aspect, slope, knuckle, points, quad):
    import numpy as np

    fs = _slope_of(profile, slope)
    phi_w, step = _wagner_phi_table(profile, points, quad)
    t = (np.arange(quad) + 0.5) * (0.5 * math.pi / quad)
    st = np.sin(t)
    w = 0.5 * math.pi / quad
    c_w = np.sqrt(2.0 * np.asarray(phi_w))
    # d zeta / d c_hat from Wagner's condition: (2/pi) int f'(c sin t) sin t dt
    dz = np.array([np.sum(fs(np.clip(ci * st, 0.0, 1.0)) * st) * w for ci in c_w]) / (0.5 * math.pi)
    dc = np.where(dz > 0.0, 1.0 / np.maximum(dz, 1e-300), 0.0)
    c_n, dc_n, phi = list(c_w), list(dc), list(phi_w)
    nc = len(phi)
    if knuckle:
        f1 = float(profile(np.array([1.0]))[0])
        s1 = float(fs(np.array([1.0]))[0])

        def cont(x):  # the body continued along its tangent past the knuckle
            return np.where(x <= 1.0, profile(np.minimum(x, 1.0)), f1 + s1 * (x - 1.0))

        def cont_s(x):
            return np.where(x <= 1.0, fs(np.minimum(x, 1.0)), s1)

        cc = np.linspace(1.0, 4.0, 6001)
        zc = np.array([np.sum(cont(ci * st)) * w for ci in cc]) / (0.5 * math.pi)
        k = nc
        while True:
            z = k * step
            if z > zc[-1]:
                raise ValueError("the continued body's table did not reach the deep value")
            ci = float(np.interp(z, zc, cc))
            # the flat-plate added mass over the real body: (2/pi) int_0^1 sqrt(c^2 - x^2) dx
            p = (math.sqrt(ci * ci - 1.0) + ci * ci * math.asin(1.0 / ci)) / math.pi
            dzc = float(np.sum(cont_s(ci * st) * st) * w) / (0.5 * math.pi)
            c_n.append(ci)
            dc_n.append(1.0 / dzc)
            if p >= 1.0:
                phi.append(1.0)
                break
            phi.append(p)
            k += 1
    kap = mlm_kappa(np.array(c_n), np.array(dc_n), aspect, fs)
    kap[0] = kap[1]  # (c = 0: the limit, the first cell's value)
    kap = np.maximum(kap, KAPPA_MIN)
    return tuple(float(v) for v in phi), tuple(float(v) for v in kap), step, nc


def ellipse_profile(x):
    """Returns the bottom of the unit ellipse above its keel, 1 - sqrt(1 - x^2) (numpy)."""
    import numpy as np

    return 1.0 - np.sqrt(np.clip(1.0 - x * x, 0.0, None))


def ellipse_slope(x):
    """Returns the slope of ellipse_profile, x / sqrt(1 - x^2) (numpy; large at x = 1)."""
    import numpy as np

    x = np.asarray(x, float)
    return x / np.sqrt(np.clip(1.0 - x * x, 1e-18, None))
