"""Tests of physics.added_mass: the matrix M_A (symmetric, positive, Lamb's totals), the
Coriolis-centripetal load (no work, the Munk moment), Wagner's immersion, the entry load
(dissipative), all on the kernel without MuJoCo."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from flyfish_mj.physics import added_mass as am
from flyfish_mj.physics import geometry as geo
from flyfish_mj.physics import hull
from flyfish_mj.physics import layout as L
from flyfish_mj.physics.constants import wagner_block

from kernel_state import ROBOT, added_mass_matrix, constants, evaluate, rot, state

C = constants()
RHO = C[L.C_RHO_WATER]
STRIPS = hull.make_hull_strips(40)


def nu_of(S):
    R = np.array(S[L.S_R:L.S_R + 9]).reshape(3, 3)
    return np.concatenate([R.T @ np.array(S[L.S_V:L.S_V + 3]), S[L.S_W:L.S_W + 3]])


def random_state(rng, z):
    R = rot(pitch=rng.uniform(-1.2, 1.2), roll=rng.uniform(-0.8, 0.8), yaw=rng.uniform(-3, 3))
    return state(pos=(0.0, 0.0, z), R=R, v=tuple(rng.uniform(-4, 4) for _ in range(3)),
                 w=tuple(rng.uniform(-3, 3) for _ in range(3)), wings=(rng.uniform(0, 1.57), rng.uniform(0, 1.57)),
                 wing_rates=(rng.uniform(-3, 3), rng.uniform(-3, 3)))


def test_deep_matrix_is_symmetric_positive_and_independent_of_attitude():
    rng = random.Random(0)
    ref = None
    for _ in range(20):
        S = state(pos=(0.0, 0.0, -3.0), R=rot(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-3, 3)))
        M = np.array(added_mass_matrix(evaluate(C, S)[0]))
        assert np.all(np.linalg.eigvalsh(M) > 0.0)
        if ref is None:
            ref = M
        assert np.allclose(M, ref, rtol=1e-12, atol=1e-15)  # body frame: deep water looks the same


def test_matrix_is_positive_semidefinite_at_any_wetting_and_zero_in_air():
    rng = random.Random(1)
    for _ in range(200):
        O, _ = evaluate(C, random_state(rng, rng.uniform(-0.3, 0.3)))
        assert np.linalg.eigvalsh(np.array(added_mass_matrix(O))).min() > -1e-12
    O, _ = evaluate(C, state(pos=(0.0, 0.0, 2.0), v=(3.0, 0.0, 0.0)))
    assert O[L.O_ACTIVE] == 0.0 and all(x == 0.0 for x in O[L.O_MA:L.O_MA + 21])


def test_deep_totals_are_the_boundary_element_solutions():
    """Deep, wings folded and open: the kernel's M_A is BEM's robot (the hull's strips with BEM's
    axial factor and 3-D correction, the plates' tabulated rows); the strips alone carry Lamb's k2."""
    from flyfish_mj.physics import bem

    doc = bem.load()
    for deg in (0.0, 90.0):
        S = state(pos=(0.0, 0.0, -3.0), wings=(math.radians(deg), math.radians(deg)))
        M = np.array(added_mass_matrix(evaluate(C, S)[0]))
        ref = np.array(doc["deep"]["robot"][f"{deg:g}"]["A"]) * RHO / doc["provenance"]["rho_kg_m3"]
        assert np.allclose(M, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max()), deg
    k1, k2, kp = hull.lamb_coefficients(geo.HULL_LENGTH / (2.0 * math.sqrt(geo.HULL_HALF_WIDTH_MAX * geo.HULL_HALF_HEIGHT_MAX)))
    from flyfish_mj.physics.constants import hull_strip_sums
    sway_hull = k2 * RHO * math.pi * sum(b * b for b in STRIPS.b) * STRIPS.strip_length
    assert hull_strip_sums(C)[1, 1] == pytest.approx(sway_hull, rel=1e-9)


def test_coriolis_load_does_no_work():
    rng = random.Random(2)
    for _ in range(100):
        S = random_state(rng, -3.0)
        S[L.S_WING_RATE:L.S_WING_RATE + 2] = (0.0, 0.0)
        O, _ = evaluate(C, S)
        M = np.array(added_mass_matrix(O))
        nu = nu_of(S)
        f = np.array(O[L.O_AM_F:L.O_AM_F + 3] + O[L.O_AM_M:L.O_AM_M + 3])
        ab = np.concatenate([-np.cross(nu[3:], nu[:3]), np.zeros(3)])
        # the load is -C_A(nu) nu - M_A ab; C_A is skew in nu: nu . C_A(nu) nu = 0
        assert nu @ (f + M @ ab) == pytest.approx(0.0, abs=1e-12 * (1.0 + abs(nu @ M @ nu)))


def test_munk_moment_destabilises_a_translating_hull():
    u, w = 5.0, -0.4  # flow from below: nose-up angle of attack
    S = state(pos=(0.0, 0.0, -3.0), v=(u, 0.0, w))
    O, _ = evaluate(C, S)
    M = np.array(added_mass_matrix(O))
    v = np.array([u, 0.0, w])
    p = M[:3, :3] @ v  # no rotation: the fluid's impulse
    assert O[L.O_AM_M:L.O_AM_M + 3] == pytest.approx(list(np.cross(p, v)), rel=1e-12)
    assert O[L.O_AM_F:L.O_AM_F + 3] == pytest.approx([0.0, 0.0, 0.0], abs=1e-14)  # a pure couple
    assert O[L.O_AM_M + 1] < 0.0  # body y-moment < 0 is nose-up: it raises the angle of attack


def test_immersion_factor_is_wagner_then_deep():
    zw = (C[L.C_WAGNER_N] - 1) * C[L.C_WAGNER_STEP]
    assert zw == pytest.approx(1.0 - 2.0 / math.pi, rel=1e-5)  # ellipse: c reaches the half-width there
    assert am.immersion_factor(C, 0.0) == (0.0, 0.0)
    assert am.immersion_factor(C, zw)[0] == pytest.approx(0.5, abs=1e-12)
    assert am.immersion_factor(C, am.ZETA_DEEP) == (1.0, 0.0)
    zs = np.linspace(0.0, 3.2, 4001)
    phi = [am.immersion_factor(C, z)[0] for z in zs]
    assert all(b >= a for a, b in zip(phi, phi[1:]))
    # first touch of a round section: Wagner's c^2 = 4 R zeta, phi = c^2/2 = 2 zeta
    assert am.immersion_factor(C, 1e-3)[0] == pytest.approx(2e-3, rel=2e-3)
    # the derivative is the slope of phi
    for z in (0.05, 0.2, 0.35, 0.8, 2.0):
        num = (am.immersion_factor(C, z + 1e-6)[0] - am.immersion_factor(C, z - 1e-6)[0]) / 2e-6
        assert am.immersion_factor(C, z)[1] == pytest.approx(num, rel=1e-3, abs=1e-6)
    # C1 where Wagner's table ends: value and slope the same on both sides of the join
    below, above = am.immersion_factor(C, zw * (1.0 - 1e-9)), am.immersion_factor(C, zw * (1.0 + 1e-9))
    assert above[0] == pytest.approx(below[0], abs=1e-8)
    assert below[1] > 0.1 and above[1] == pytest.approx(below[1], rel=1e-6)


def _wedge_kappa_closed_form(beta_deg):
    k = math.tan(math.radians(beta_deg))
    q = 0.5 * math.pi / k
    u0 = (q * (1 + k * k) - math.sqrt(q * q * (1 + k * k) ** 2 - k * k)) / (k * k)
    s0 = math.sin(math.acos(u0))
    return 2.0 * (q * math.acos(u0) - 0.5 * s0 - (math.atanh(s0) - s0) / (2.0 * (1.0 + k * k))) / (math.pi * q)


@pytest.mark.parametrize("beta", [10.0, 20.0, 30.0, 40.0])
def test_mlm_share_on_a_wedge_is_korobkins_closed_form(beta):
    """Before the chine kappa is MLM's constant on a wedge (Korobkin 2004, derived independently here);
    past it the tangent continuation's real-body integrals: phi = (sqrt(c^2 - 1) + c^2 asin(1/c)) / pi."""
    k = math.tan(math.radians(beta))
    phi, kap, step, nc = am.entry_tables(lambda x: np.asarray(x, float), k,
                                         lambda x: np.ones_like(np.asarray(x, float)), knuckle=True)
    want = _wedge_kappa_closed_form(beta)
    assert max(abs(x - want) for x in kap[:nc]) < 1e-5
    assert (nc - 1) * step == pytest.approx(2.0 / math.pi, rel=1e-6)  # Wagner's c reaches the chine
    for i in (nc + 5, (nc + len(phi)) // 2, len(phi) - 2):
        c = 0.5 * math.pi * i * step  # the continued wedge: c = pi zeta / 2 (in half-breadths)
        assert phi[i] == pytest.approx((math.sqrt(c * c - 1.0) + c * c * math.asin(1.0 / c)) / math.pi, rel=1e-4)
    assert phi[-1] == 1.0 and all(b >= a for a, b in zip(phi, phi[1:]))
    assert all(x >= want - 1e-9 for x in kap[nc:])  # the knuckle cuts Wagner's share more than MLM's


def test_mlm_share_on_the_hull_ellipse_and_its_floor():
    """The robot's ellipse (H/W 1.512): MLM's own share falls from 0.92 at first contact; the table
    holds max(it, 1/2), the energy floor with Wagner's added mass as the inertia."""
    aspect = STRIPS.half_height_max / STRIPS.half_width_max
    phi, kap, step, nc = am.entry_tables(am.ellipse_profile, aspect, am.ellipse_slope)
    assert nc == len(phi) == len(kap)
    z = np.arange(len(phi)) * step
    raw = am.mlm_kappa(np.sqrt(2.0 * np.array(phi[1:])), np.gradient(np.sqrt(2.0 * np.array(phi)), step)[1:],
                       aspect, am.ellipse_slope)
    assert np.interp(0.01, z[1:], raw) == pytest.approx(0.801, abs=0.01)
    assert np.interp(0.30, z[1:], raw) == pytest.approx(0.334, abs=0.02)
    assert np.allclose(kap[1:], np.maximum(raw, am.KAPPA_MIN), atol=0.02)
    assert min(kap) == am.KAPPA_MIN and kap[-1] == am.KAPPA_MIN
    assert all(b <= a + 1e-12 for a, b in zip(kap, kap[1:]))  # falls with penetration
    # the C the kernel reads: the robot's table, kappa after phi, read by entry_kappa (held past the end)
    off, n = int(C[L.C_WAGNER_OFF]), int(C[L.C_WAGNER_N])
    assert list(C[off + n:off + 2 * n]) == pytest.approx(kap)
    assert am.entry_kappa(C, 0.5 * step) == pytest.approx(0.5 * (kap[0] + kap[1]))
    assert am.entry_kappa(C, z[-1] + 1.0) == kap[-1]


def test_entry_load_is_continuous_where_the_ellipse_table_ends():
    """A long prism of the hull's ellipse entering level at 1 m/s: its entry load just past the Wagner
    table's end is the one just before it (kappa held, no jump), and is kappa's end value times
    Wagner's load there (the same C with kappa = 1)."""
    from flyfish_mj.studies import bodies
    from flyfish_mj.studies import validate as v

    w, h = STRIPS.half_width_max, STRIPS.half_height_max
    length = 400.0 * 2.0 * w
    Cp = v.body(bodies.body_strips(bodies.prism_profile, length, w, h, 8), length, 1000.0)
    off, n, step = int(Cp[L.C_WAGNER_OFF]), int(Cp[L.C_WAGNER_N]), Cp[L.C_WAGNER_STEP]
    Cw = bodies.with_wagner_table(Cp, Cp[off:off + n], step)  # kappa = 1 everywhere: Wagner's load
    ze = (n - 1) * step

    def load(CC, zeta):
        return v.evaluate(CC, h * (1.0 - zeta), (0.0, 0.0, -1.0))[L.O_SLAM_F + 2]

    below, above = load(Cp, ze - 1e-7), load(Cp, ze + 1e-7)
    assert above > 0.0 and above == pytest.approx(below, rel=1e-3)
    assert above / load(Cw, ze + 1e-7) == pytest.approx(Cp[off + 2 * n - 1], rel=1e-9)
    deeper = load(Cp, 0.5 * (ze + am.ZETA_DEEP)) / load(Cw, 0.5 * (ze + am.ZETA_DEEP))
    assert deeper == pytest.approx(Cp[off + 2 * n - 1], rel=1e-9)


def test_wagner_table_of_a_wedge_is_the_closed_form():
    """A wedge whose bottom rises K per unit half-breadth: c = pi zeta / (2 K) (Wagner 1932)."""
    K = 0.6
    T = [0.0] * L.N_FIXED
    wagner_block(T, profile=lambda x: K * x)
    n, step, off = int(T[L.C_WAGNER_N]), T[L.C_WAGNER_STEP], int(T[L.C_WAGNER_OFF])
    assert (n - 1) * step == pytest.approx(2.0 * K / math.pi, rel=1e-6)
    for i in (10, 300, 700, 999):
        c = math.sqrt(2.0 * T[off + i])
        assert c == pytest.approx(math.pi * i * step / (2.0 * K), rel=1e-4)
        assert am.wagner_half_width_rate(T, (i + 0.5) * step) == pytest.approx(math.pi / (2.0 * K), rel=1e-4)


def test_entry_load_only_removes_energy():
    rng = random.Random(3)
    seen = 0
    for _ in range(400):
        S = random_state(rng, rng.uniform(-0.25, 0.25))
        O, _ = evaluate(C, S)
        nu = nu_of(S)
        f = np.array(O[L.O_SLAM_F:L.O_SLAM_F + 3] + O[L.O_SLAM_M:L.O_SLAM_M + 3])
        assert nu @ f <= 1e-12
        seen += nu @ f < -1e-9
    assert seen > 50  # the entry load did act in many of the states


def test_wet_open_wings_add_much_heave_added_mass():
    folded, _ = evaluate(C, state(pos=(0.0, 0.0, -3.0)))
    opened, _ = evaluate(C, state(pos=(0.0, 0.0, -3.0), wings=(math.pi / 2, math.pi / 2)))
    assert opened[L.O_MA + 5] > 3.0 * folded[L.O_MA + 5]
    assert 8.0 < opened[L.O_MA + 5] / ROBOT.mass < 20.0  # docs/spec.md §4.4: ~13x with open wet wings


# --- the wings' shape change in the Lagrangian (issue 18) ---------------------------------------
C_IDEAL = constants(hydro__enabled=False)  # deep and wet: the hinge torque is the fluid inertia's alone


def _fluid_energy(S):
    O, _ = evaluate(C_IDEAL, S)
    nu = nu_of(S)
    return 0.5 * nu @ np.array(added_mass_matrix(O)) @ nu, O


def _deep(wings, v, w, rates=(0.0, 0.0)):
    return state(pos=(0.0, 0.0, -3.0), R=rot(0.3, -0.2, 0.5), v=v, w=w, wings=wings, wing_rates=rates)


def test_hinge_torque_is_dT_dk_of_the_fluids_kinetic_energy():
    # Lagrange with T = 1/2 nu' M_A(k) nu: each hinge feels dT/dk at fixed nu (central differences)
    rng = random.Random(4)
    h = 1e-6
    for _ in range(40):
        k = (rng.uniform(-0.02, 1.6), rng.uniform(-0.02, 1.6))  # a little past the stops too
        v = tuple(rng.uniform(-2, 2) for _ in range(3))
        w = tuple(rng.uniform(-2, 2) for _ in range(3))
        _, O = _fluid_energy(_deep(k, v, w))
        for side in (0, 1):
            kp, km = list(k), list(k)
            kp[side] += h
            km[side] -= h
            dT = (_fluid_energy(_deep(tuple(kp), v, w))[0] - _fluid_energy(_deep(tuple(km), v, w))[0]) / (2 * h)
            assert O[L.O_TAU + side] == pytest.approx(dT, rel=1e-5, abs=1e-9)


def test_shape_change_load_is_minus_dMA_dt_nu_both_ways():
    # opening and closing alike: the body's load from the hinge rate is -(dM_A/dk) k_dot nu
    rng = random.Random(5)
    h = 1e-6
    for _ in range(20):
        k = (rng.uniform(0.05, 1.5), rng.uniform(0.05, 1.5))
        rates = (rng.uniform(-5, 5), rng.uniform(-5, 5))
        v = tuple(rng.uniform(-2, 2) for _ in range(3))
        w = tuple(rng.uniform(-2, 2) for _ in range(3))
        S0, S1 = _deep(k, v, w), _deep(k, v, w, rates)
        O0, _ = evaluate(C_IDEAL, S0)
        O1, _ = evaluate(C_IDEAL, S1)
        load = np.array(O1[L.O_AM_F:L.O_AM_F + 3] + O1[L.O_AM_M:L.O_AM_M + 3]) \
            - np.array(O0[L.O_AM_F:L.O_AM_F + 3] + O0[L.O_AM_M:L.O_AM_M + 3])
        dM = np.zeros((6, 6))
        for side in (0, 1):
            kp, km = list(k), list(k)
            kp[side] += h
            km[side] -= h
            Mp = np.array(added_mass_matrix(evaluate(C_IDEAL, _deep(tuple(kp), v, w))[0]))
            Mm = np.array(added_mass_matrix(evaluate(C_IDEAL, _deep(tuple(km), v, w))[0]))
            dM += (Mp - Mm) / (2 * h) * rates[side]
        np.testing.assert_allclose(load, -dM @ nu_of(S0), rtol=1e-5, atol=1e-8)
        # deep, nothing wets: no one-sided (slamming) part
        assert all(x == 0.0 for x in O1[L.O_SLAM_F:L.O_SLAM_F + 3] + O1[L.O_SLAM_M:L.O_SLAM_M + 3])


def test_fluid_energy_and_hinge_torque_are_smooth_across_the_table_rows():
    # M_A(k) is the C1 cubic through the one-a-degree rows: dT/dk does not jump at a degree
    v, w = (1.0, -0.4, 0.8), (0.3, 1.1, -0.5)
    for deg in (1.0, 17.0, 45.0, 89.0, 0.0, 90.0):
        k = math.radians(deg)
        e = 1e-9
        lo = _fluid_energy(_deep((k - e, k - e), v, w))[1][L.O_TAU]
        hi = _fluid_energy(_deep((k + e, k + e), v, w))[1][L.O_TAU]
        assert hi == pytest.approx(lo, rel=1e-6, abs=1e-9), deg


def test_cubic_weights_interpolate_and_differentiate_the_rows():
    from flyfish_mj.physics import plate_mass as pm

    rows = np.array([math.sin(0.1 * i) + 0.02 * i * i for i in range(11)])  # a smooth table, 0 ... 10

    def value(x):
        j, *w = pm.cubic_weights(x, 10)
        idx = [max(j - 1, 0), j, j + 1, min(j + 2, 10)]
        return sum(wi * rows[i] for wi, i in zip(w[:4], idx)), sum(di * rows[i] for di, i in zip(w[4:], idx))

    for x in np.linspace(-0.5, 10.5, 221):
        val, der = value(x)
        if 0.0 <= x <= 10.0 and abs(x - round(x)) < 1e-12:
            assert val == pytest.approx(rows[int(round(x))], abs=1e-12)  # through the rows
        fd = (value(x + 1e-6)[0] - value(x - 1e-6)[0]) / 2e-6
        assert der == pytest.approx(fd, abs=1e-6)
        j, *w = pm.cubic_weights(x, 10)
        assert sum(w[:4]) == pytest.approx(1.0) and sum(w[4:]) == pytest.approx(0.0, abs=1e-12)
    for x in (1.0, 5.0, 9.0, 0.0, 10.0):  # C1 at the rows and at the ends
        assert value(x - 1e-9)[1] == pytest.approx(value(x + 1e-9)[1], abs=1e-6)
    # close to the smooth function between the rows (a dense table)
    xs = np.linspace(1.0, 9.0, 33)
    assert max(abs(value(x)[0] - (math.sin(0.1 * x) + 0.02 * x * x)) for x in xs) < 2e-3


# --- the immersion factor past the Wagner phase, for any section table (issue 18) --------------
def _with_profile(profile):
    """C with the Wagner table of another section profile (the table is C's last)."""
    phi, step = am.wagner_phi_table(profile)
    off = int(C[L.C_WAGNER_OFF])
    out = list(C[:off]) + list(phi)
    out[L.C_WAGNER_N] = float(len(phi))
    out[L.C_WAGNER_STEP] = float(step)
    out[L.C_N_TOTAL] = float(len(out))
    return out


PROFILES = {
    "ellipse": am.ellipse_profile,
    "wedge": lambda x: np.asarray(x, float),  # f = x: a steep end (the Hermite overshot to 1.22)
    "flat wedge": lambda x: 0.2 * np.asarray(x, float) + 0.8 * np.asarray(x, float) ** 4,
    "v-bottom with a knuckle": lambda x: np.minimum(2.0 * np.asarray(x, float), 0.5 + 0.5 * np.asarray(x, float)),
    "round bilge": lambda x: np.asarray(x, float) ** 2,
}


@pytest.mark.parametrize("name", list(PROFILES))
def test_immersion_factor_is_monotone_and_c1_past_the_wagner_phase_for_any_section(name):
    Cp = _with_profile(PROFILES[name])
    zw = (Cp[L.C_WAGNER_N] - 1) * Cp[L.C_WAGNER_STEP]
    zs = np.linspace(0.0, am.ZETA_DEEP + 0.2, 6001)
    phi = np.array([am.immersion_factor(Cp, z)[0] for z in zs])
    assert np.all(np.diff(phi) >= 0.0) and phi.max() <= 1.0 and phi[-1] == 1.0
    for z in np.linspace(zw + 0.01, am.ZETA_DEEP - 0.01, 25):  # the slope it reports is the slope of phi
        num = (am.immersion_factor(Cp, z + 1e-7)[0] - am.immersion_factor(Cp, z - 1e-7)[0]) / 2e-7
        assert am.immersion_factor(Cp, z)[1] == pytest.approx(num, rel=1e-5, abs=1e-8)
    for z0 in (zw, am.ZETA_DEEP):  # C1 at the table's end and at the deep value
        lo, hi = am.immersion_factor(Cp, z0 * (1.0 - 1e-10)), am.immersion_factor(Cp, z0 * (1.0 + 1e-10))
        assert hi[0] == pytest.approx(lo[0], abs=1e-8) and hi[1] == pytest.approx(lo[1], rel=1e-5, abs=1e-6)


def test_the_ellipse_keeps_its_cubic_hermite_and_the_wedge_no_longer_overshoots():
    # the robot's ellipse: h m0 = 0.88 <= 3 (1 - p0) = 1.5, the cubic Hermite as before
    zw = (C[L.C_WAGNER_N] - 1) * C[L.C_WAGNER_STEP]
    off, n, step = int(C[L.C_WAGNER_OFF]), int(C[L.C_WAGNER_N]), C[L.C_WAGNER_STEP]
    h = am.ZETA_DEEP - zw
    p0, hm0 = C[off + n - 1], h * (C[off + n - 1] - C[off + n - 2]) / step
    assert hm0 < 3.0 * (1.0 - p0)
    for s in (0.1, 0.5, 0.9):
        herm = (2 * s ** 3 - 3 * s ** 2 + 1) * p0 + (s ** 3 - 2 * s ** 2 + s) * hm0 + (3 * s ** 2 - 2 * s ** 3)
        assert am.immersion_factor(C, zw + s * h)[0] == herm
    # the wedge: past the chine phi rises from 1/2 to 1 and no higher (it peaked at 1.22)
    Cw = _with_profile(PROFILES["wedge"])
    zs = np.linspace(0.6, am.ZETA_DEEP, 500)
    assert max(am.immersion_factor(Cw, z)[0] for z in zs) == 1.0


def test_entry_load_never_gives_the_water_energy_back():
    """A section entering at V under the kernel's load F = kappa m_dot V, its inertia m (O_MA):
    body + fluid kinetic energy 1/2 (M + m) V^2 changes at 1/2 m_dot V^2 - F V, never positive with
    kappa floored at 1/2, through the Wagner phase and the continuation; MLM's raw share (no floor)
    would make it positive (the check bites)."""
    from flyfish_mj.studies import bodies
    from flyfish_mj.studies import validate as v

    w, h = STRIPS.half_width_max, STRIPS.half_height_max
    length = 400.0 * 2.0 * w
    Cp = v.body(bodies.body_strips(bodies.prism_profile, length, w, h, 8), length, 1000.0)
    off, n, step = int(Cp[L.C_WAGNER_OFF]), int(Cp[L.C_WAGNER_N]), Cp[L.C_WAGNER_STEP]
    phi = Cp[off:off + n]
    raw = am.mlm_kappa(np.sqrt(2.0 * np.array(phi)), np.gradient(np.sqrt(2.0 * np.array(phi)), step), h / w,
                       am.ellipse_slope)
    raw[0] = raw[1]
    C_raw = bodies.with_wagner_table(Cp, phi, step, list(raw))

    def power(CC, zeta, dz=1e-5):  # (1/2 m_dot V - F) V at V = 1 m/s down, W (whole prism)
        o = v.evaluate(CC, h * (1.0 - zeta), (0.0, 0.0, -1.0))
        m_dot = (v.evaluate(CC, h * (1.0 - zeta - dz), (0.0, 0.0, -1.0))[L.O_MA + 5]
                 - v.evaluate(CC, h * (1.0 - zeta + dz), (0.0, 0.0, -1.0))[L.O_MA + 5]) / (2.0 * dz * h)
        return 0.5 * m_dot - o[L.O_SLAM_F + 2], m_dot

    zs = np.concatenate([np.linspace(0.02, (n - 1) * step - 0.01, 12), np.linspace((n - 1) * step + 0.05, 2.5, 8)])
    for z in zs:
        p, m_dot = power(Cp, z)
        assert m_dot > 0.0 and p <= 1e-6 * m_dot, z
    assert max(power(C_raw, z)[0] for z in zs) > 0.0
