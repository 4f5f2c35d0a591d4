"""Index layout of the per-step kernel's flat float arrays, declared once: the constants C, the
state S, the outputs O (the load breakdown), the rows of C's tables and the scratch W.

Every slot is one row below: its index name, its size in floats, its unit and what it holds
(the breakdown's slots also their field names and the MCAP channel that carries them). The
index names (S_POS, O_LIFT, C_RHO_AIR, ...) are generated from the rows as module-level ints,
so numba-compiled code sees constants; physics/breakdown.py, mcap/schemas.py and the adaptors
take their names, units and offsets from the same rows (STATE, OUT, CONST, ...: Layout objects).

Tables of variable size (aerodynamic coefficients, hull strips, fin rows, Wagner's immersion
table, the sea) follow C's fixed slots; their offsets and counts live in C itself (read with
int(C[...])). O is the breakdown: the body-frame vectors first, then the scalars, world_R_body,
and the added mass the adaptor puts into MuJoCo's mass matrix. The scratch W is a row of named
regions whose sizes depend on the hull's strip count n (SCRATCH; region offsets per n with
scratch.at in the kernel, Scratch.offset here).

USERDATA is what the passive hook keeps in each MjData's userdata (the state, the breakdown, the
record of the added mass it put into MuJoCo's mass matrix), the scratch W after it. C starts with
MAGIC and SIGNATURE (a hash of every declaration here): what the hook recognises its own models
by, so a model built with other slots is never read with these.

Units: SI; "-" dimensionless; "id" an index stored as a float (-1: none); "count"; "code" an
enumeration; "switch" 0 or 1.
"""

from __future__ import annotations

from typing import NamedTuple

from .waves import MAX_COMPONENTS, WI_COLS


class Slot(NamedTuple):
    """One declared slot of a flat array."""

    name: str  # the module-level index name, e.g. "O_LIFT"
    index: int  # its first float
    size: int  # floats
    unit: str
    doc: str
    fields: tuple[str, ...] = ()  # the breakdown (O) only: the name of each vector or scalar it holds
    kind: str = ""  # the breakdown only: "vector" (body frame, 3 floats), "scalar", or "" (the adaptor's)
    log: str = ""  # the breakdown only: the MCAP channel that carries its scalars besides the vectors


class Layout:
    """The slots of one flat array in declaration order, with consecutive indices."""

    def __init__(self, array: str, rows):
        self.array = array
        self.slots: tuple[Slot, ...] = ()
        n = 0
        out = []
        for row in rows:
            name, size, unit, doc, *rest = row
            opts = rest[0] if rest else {}
            fields = tuple(opts.get("fields", ()))
            out.append(Slot(name, n, size, unit, doc, fields, opts.get("kind", ""), opts.get("log", "")))
            n += size
        self.slots = tuple(out)
        self.size = n
        self._by_name = {s.name: s for s in self.slots}
        if len(self._by_name) != len(self.slots):
            raise ValueError(f"layout {array}: a slot name is declared twice")
        for s in self.slots:
            if s.size < 1 or not s.unit or not s.doc:
                raise ValueError(f"layout {array}: slot {s.name} needs a size, a unit and a description")

    def __getitem__(self, name: str) -> Slot:
        return self._by_name[name]

    def __iter__(self):
        return iter(self.slots)

    def indices(self) -> dict[str, int]:
        """Returns {index name: first float} of every slot."""
        return {s.name: s.index for s in self.slots}


def _lr(stem: str) -> tuple[str, str]:
    return (f"{stem}_left", f"{stem}_right")


def _vec(field: str, unit: str, doc: str):
    return (f"O_{field}", 3, unit, doc)


# ---- state S (written by the adaptor from MjData) ---------------------------------------------
STATE = Layout("S", [
    ("S_POS", 3, "m", "world position of the body origin"),
    ("S_R", 9, "-", "world_R_body, row-major (MuJoCo xmat)"),
    ("S_V", 3, "m/s", "world velocity of the body origin"),
    ("S_W", 3, "rad/s", "body-frame angular velocity"),
    ("S_WING", 2, "rad", "wing opening, left and right"),
    ("S_WING_RATE", 2, "rad/s", "wing opening rates, left and right"),
    ("S_PELVIC", 2, "rad", "pelvic-fin deflection, left and right"),
    ("S_THROTTLE", 1, "-", "propeller throttle 0..1 (the propeller actuator's ctrl)"),
    ("S_CG", 3, "m", "the robot's instantaneous CG (subtree centre of mass), body frame"),
    ("S_SURFACE", 1, "m", "still-water surface height"),
    ("S_TIME", 1, "s", "simulated time"),
])

# ---- outputs O: the breakdown -------------------------------------------------------------------
# body-frame vectors (N, or N m about the body origin for moments), then the scalars, then the
# adaptor's part (world_R_body of the evaluation, the added mass, its flag)
OUT = Layout("O", [
    ("O_LIFT", 3, "N", "aerodynamic lift of the wings and tail", {"kind": "vector", "fields": ("aero_lift",)}),
    ("O_DRAG", 3, "N", "aerodynamic drag", {"kind": "vector", "fields": ("aero_drag",)}),
    ("O_AERO_M", 3, "N m", "aerodynamic moment", {"kind": "vector", "fields": ("aero_moment",)}),
    ("O_BUOY", 3, "N", "buoyancy (in waves: the incident-wave pressure load, Froude-Krylov included)",
     {"kind": "vector", "fields": ("buoyancy",)}),
    ("O_HYDRO_F", 3, "N", "viscous hydrodynamic force (hull drag, fin lift and drag)",
     {"kind": "vector", "fields": ("hydro_force",)}),
    ("O_HYDRO_M", 3, "N m", "viscous hydrodynamic moment", {"kind": "vector", "fields": ("hydro_moment",)}),
    ("O_AM_F", 3, "N", "added mass: -C_A(nu) nu and the Jdot term (in waves + M_A times the water's acceleration)",
     {"kind": "vector", "fields": ("added_mass_force",)}),
    ("O_AM_M", 3, "N m", "added-mass moment", {"kind": "vector", "fields": ("added_mass_moment",)}),
    ("O_SLAM_F", 3, "N", "momentum-form load of parts gaining added mass (entry)",
     {"kind": "vector", "fields": ("slam_force",)}),
    ("O_SLAM_M", 3, "N m", "momentum-form moment (entry)", {"kind": "vector", "fields": ("slam_moment",)}),
    ("O_THRUST", 3, "N", "propeller thrust", {"kind": "vector", "fields": ("thrust",)}),
    ("O_F", 3, "N", "total force: what the adaptor applies", {"kind": "vector", "fields": ("total_force",)}),
    ("O_M", 3, "N m", "total moment about the body origin", {"kind": "vector", "fields": ("total_moment",)}),
    ("O_ALPHA", 1, "rad", "angle of attack of the air flow on the body", {"kind": "scalar", "fields": ("alpha",)}),
    ("O_BETA", 1, "rad", "sideslip angle of the air flow", {"kind": "scalar", "fields": ("beta",)}),
    ("O_AIRSPEED", 1, "m/s", "speed relative to the air (wind included)", {"kind": "scalar", "fields": ("airspeed",)}),
    ("O_WATERSPEED", 1, "m/s", "speed relative to the water", {"kind": "scalar", "fields": ("water_speed",)}),
    ("O_WET", 1, "-", "wetted fraction of the hull 0..1",
     {"kind": "scalar", "fields": ("wet_fraction",), "log": "state"}),
    ("O_VSUB", 1, "m^3", "submerged hull volume", {"kind": "scalar", "fields": ("submerged_volume",)}),
    ("O_COB", 3, "m", "centre of buoyancy, world", {"kind": "scalar", "fields": ("cob_x", "cob_y", "cob_z")}),
    ("O_HOB", 2, "-", "{side} wing height over span h/b", {"kind": "scalar", "fields": _lr("h_over_b"), "log": "state"}),
    ("O_KL", 2, "-", "{side} wing ground-effect lift factor",
     {"kind": "scalar", "fields": _lr("k_lift"), "log": "state"}),
    ("O_KD", 2, "-", "{side} wing ground-effect induced-drag factor",
     {"kind": "scalar", "fields": _lr("k_drag"), "log": "state"}),
    ("O_WING_WET", 2, "-", "wet fraction of the {side} wing", {"kind": "scalar", "fields": _lr("wing_wet")}),
    ("O_PROP_IMM", 1, "-", "submerged fraction of the propeller disc", {"kind": "scalar", "fields": ("prop_immersion",)}),
    ("O_TAU", 2, "N m", "{side} wing hinge torque (+ opens)",
     {"kind": "scalar", "fields": _lr("hinge_torque"), "log": "forces"}),
    ("O_SLAM_P", 1, "Pa", "largest Wagner peak pressure over the hull strips",
     {"kind": "scalar", "fields": ("slam_pressure",)}),
    ("O_MA_HEAVE", 1, "kg", "M_A[2, 2], the heave added mass", {"kind": "scalar", "fields": ("added_mass_heave",)}),
    ("O_CLEAR", 1, "m", "height of the robot's lowest point (hull, fins, wings) above the surface (< 0: wet)",
     {"kind": "scalar", "fields": ("clearance",)}),
    ("O_CLEAR_HULL", 1, "m", "height of the hull's lowest point above the surface",
     {"kind": "scalar", "fields": ("hull_clearance",)}),
    ("O_ETA", 1, "m", "height of the water surface under the root-body origin (waves; 0 in still water)",
     {"kind": "scalar", "fields": ("surface_z",), "log": "state"}),
    ("O_PORT_P", 1, "Pa", "gauge pressure at the pressure port: hydrostatic below the local surface + the "
     "wave's dynamic pressure", {"kind": "scalar", "fields": ("port_pressure",)}),
    ("O_R", 9, "-", "world_R_body of the evaluation, row-major (turns the vectors into the world frame)"),
    ("O_MA", 21, "kg, kg m, kg m^2", "added mass M_A, body frame about the origin, 6x6 lower triangle row-major"),
    ("O_ACTIVE", 1, "switch", "1 where O_MA is not all zero"),
])

# ---- constants C: fixed scalars --------------------------------------------------------------------
CONST = Layout("C", [
    # what makes a model's numeric block this kernel's (sim/native.py checks both every call)
    ("C_MAGIC", 1, "code", "MAGIC: the block is flyfish_mj's fluid constants"),
    ("C_LAYOUT", 1, "code", "SIGNATURE of this declaration: the block was built with these slots"),
    ("C_RHO_AIR", 1, "kg/m^3", "air density"),
    ("C_RHO_WATER", 1, "kg/m^3", "water density"),
    ("C_NU_WATER", 1, "m^2/s", "water kinematic viscosity"),
    ("C_GRAVITY", 1, "m/s^2", "gravitational acceleration"),
    ("C_WIND", 3, "m/s", "uniform wind, world"),
    ("C_S_REF", 1, "m^2", "aerodynamic reference area (the table's)"),
    ("C_C_REF", 1, "m", "aerodynamic reference chord"),
    ("C_PITCH_DAMPING", 1, "-", "pitch-damping derivative C_mq on q c/2V"),
    ("C_ARM", 1, "m", "wing arm length"),
    ("C_AREA_SCALE", 1, "-", "(arm / design arm)^2: the wing area's scale"),
    ("C_WING_ROOT", 3, "m", "left wing hinge, body frame"),
    ("C_GE_CODE", 1, "code", "ground-effect model: 0 none, 1 Wieselsberger, 2 Phillips-Hunsaker"),
    ("C_GE_BLEND0", 1, "-", "h/b where the ground-effect factors start fading to 1"),
    ("C_GE_BLEND1", 1, "-", "h/b beyond which the factors are exactly 1"),
    ("C_GE_INVW", 1, "-", "1 / (C_GE_BLEND1 - C_GE_BLEND0)"),
    ("C_HYDRO_ON", 1, "switch", "viscous hydrodynamics (drag, fin lift)"),
    ("C_AM_ON", 1, "switch", "added mass, C_A and the entry load"),
    ("C_PROP_ON", 1, "switch", "the propeller"),
    ("C_PROP_KFULL", 1, "m^3/s^3", "4 P_u / (rho A) at full throttle"),
    ("C_PROP_PU", 1, "W", "useful power at full throttle"),
    ("C_PROP_POS", 3, "m", "propeller disc centre, body frame"),
    ("C_PROP_R", 1, "m", "propeller radius"),
    ("C_PELVIC_POS", 3, "m", "left pelvic-fin hinge, body frame (right: y mirrored)"),
    ("C_PELVIC_AREA", 1, "m^2", "one pelvic fin's area"),
    ("C_TAIL_AREA", 1, "m^2", "the tail fins' area (upper and lower)"),
    ("C_TAIL_POS", 3, "m", "the tail's aerodynamic centre, body frame"),
    # hull
    ("C_N_STRIPS", 1, "count", "hull strips n"),
    ("C_HULL_W", 1, "m", "largest section half-width W"),
    ("C_HULL_H", 1, "m", "largest section half-height H"),
    ("C_HULL_ZA", 1, "m", "hull axis height, body frame"),
    ("C_HULL_DX", 1, "m", "strip length"),
    ("C_HULL_V", 1, "m^3", "hull volume"),
    ("C_HULL_CX", 1, "m", "full-submersion centroid x, body frame"),
    ("C_BOX_CX", 1, "m", "centre x of the sections' bounding box, body frame"),
    ("C_BOX_HX", 1, "m", "half-length of the sections' bounding box"),
    ("C_HULL_LEN", 1, "m", "hull length (Reynolds number)"),
    ("C_HULL_SWET", 1, "m^2", "wetted surface of the whole hull"),
    ("C_HULL_FF", 1, "-", "form factor 1 + k (Hoerner)"),
    ("C_G_SUM", 1, "-", "sum of the strips' section scales g"),
    ("C_CROSS_Y", 1, "m^2", "(eta C_dc sway H)^2"),
    ("C_CROSS_Z", 1, "m^2", "(eta C_dc heave W)^2"),
    ("C_AM_Y", 1, "kg", "rho pi H^2 dx: sway added mass of a strip per g^2"),
    ("C_AM_Z", 1, "kg", "rho pi W^2 dx: heave added mass of a strip per g^2"),
    ("C_AM_R", 1, "kg m^2", "rho pi (W^2 - H^2)^2 dx / 8: roll added inertia of a strip per g^4"),
    ("C_AM_X", 1, "kg/m^3", "k1 rho: axial added mass per wet strip volume"),
    # the boundary-element tables (physics/bem.py, radiation.py): plates' added mass, the float's
    # radiation damping and the diffraction its strip model lacks
    ("C_HULL_DA", 21, "kg, kg m, kg m^2", "BEM's deep hull M_A less the strip sums', times the wet volume share"),
    ("C_FINAM_OFF", 1, "id", "offset of the six fixed fins' deep added-mass rows (42: bem.split's two lower triangles)"),
    ("C_WINGAM_OFF", 1, "id", "offset of the wings' deep added-mass rows: two sides x (WING_GRID + 1) openings x 42"),
    ("C_BEM_AWP", 1, "m^2", "the level float's waterplane area (radiation's scale s = A_wp / it; 0: off)"),
    ("C_BEM_B", 21, "kg/s, kg m/s, kg m^2/s", "BEM radiation damping at the float's natural frequencies, lower triangle"),
    ("C_BEM_DA", 21, "kg, kg m, kg m^2", "the float's free-surface added mass: BEM's A at the natural frequencies less the strip and plate model's"),
    ("C_BEM_UC", 1, "m/s", "g / (4 w_heave): the speed where the float's BEM terms fade (Brard number 1/4)"),
    ("C_BEM_DX_OFF", 1, "id", "offset of the diffraction rows (radiation.DX_COLS per wave component; -1: none)"),
    # tables: offsets and counts
    ("C_AERO_OFF", 1, "id", "offset of the aerodynamic table (AERO_COLS columns per row)"),
    ("C_AERO_N", 1, "count", "its rows"),
    ("C_AERO_A0", 1, "deg", "its first angle of attack"),
    ("C_AERO_STEP", 1, "deg", "its angle step"),
    ("C_PLATE_PELVIC", 1, "id", "offset of the pelvic fins' plate table"),
    ("C_PLATE_TAIL", 1, "id", "offset of the tail's plate table"),
    ("C_WINGTAB_OFF", 1, "id", "offset of the wing geometry per degree (WINGTAB_COLS columns)"),
    ("C_STRIP_OFF", 1, "id", "offset of the hull strip rows (ST_COLS columns)"),
    ("C_FIN_OFF", 1, "id", "offset of the six fixed fins' rows (FN_COLS columns)"),
    ("C_WINGFIN_OFF", 1, "id", "offset of the wing fin rows: two sides x (WING_GRID + 1) openings"),
    ("C_WAGNER_OFF", 1, "id", "offset of Wagner's immersion table"),
    ("C_WAGNER_N", 1, "count", "its rows"),
    ("C_WAGNER_STEP", 1, "-", "its grid step (then kappa, the MLM share of the entry load: C_WAGNER_N more rows)"),
    ("C_WAGNER_NC", 1, "count", "its rows up to the chine (where Wagner's c reaches the half-width); after them a knuckled section's continued body"),
    # waves (physics/waves.py): the component table, bounds over the whole sea, the log-profile
    # wind over the sea (waves.WI_* layout), the pressure port
    ("C_WAVE_OFF", 1, "id", "offset of the wave component table (0: still water)"),
    ("C_WAVE_N", 1, "count", "wave components"),
    ("C_WAVE_AMAX", 1, "m", "sum of the amplitudes a: the crest bound |eta|"),
    ("C_WAVE_RATE", 1, "m/s", "sum a w: the bound on |d eta/dt|"),
    ("C_WAVE_SLOPE", 1, "-", "sum a k: the bound on |grad eta|"),
    ("C_LOGWIND", WI_COLS, "m, m/s", "the log-profile wind over the sea (waves.WI_* layout)"),
    ("C_PORT_POS", 3, "m", "the pressure port, body frame"),
    ("C_N_TOTAL", 1, "count", "len(C)"),
])

# ---- rows of C's tables ------------------------------------------------------------------------
# aerodynamic table rows: 6 columns (CL, CD, CM, CL_body, CD_body, CM_body) on a uniform alpha grid
AERO_COLS = 6
# plate tables: PLATE_N + 1 rows of (CL, CD) every PLATE_STEP_DEG over -180..180 deg
PLATE_N = 720
PLATE_STEP_DEG = 0.5
# wing geometry per degree of opening 0..90: aft, outboard, span, area, 1/(pi e AR), GE lift term, GE delta_D
WINGTAB_COLS = 7
WING_GRID = 90  # the wing tables have one row per degree, 0..WING_GRID

STRIP = Layout("ST", [  # one hull strip (hull.hull_block)
    ("ST_IG", 1, "-", "1/g"),
    ("ST_XG", 1, "m", "x/g"),
    ("ST_V", 1, "m^3", "strip volume"),
    ("ST_VX", 1, "m^4", "v x"),
    ("ST_K3", 1, "m", "g^3 dx"),
    ("ST_X", 1, "m", "station x, body frame"),
    ("ST_G", 1, "-", "section scale g"),
    ("ST_G2", 1, "-", "g^2"),
    ("ST_WY", 1, "-", "Lamb 3-D weight on the sway/yaw added mass"),
    ("ST_WZ", 1, "-", "Lamb 3-D weight on the heave/pitch added mass"),
])

FIN = Layout("FN", [  # one fin plate (fins.fin_row)
    ("FN_C", 3, "m", "centre, body frame"),
    ("FN_N", 3, "-", "unit normal"),
    ("FN_CH", 3, "-", "chord axis (toward the leading edge)"),
    ("FN_SP", 3, "-", "span axis (root to tip)"),
    ("FN_AREA", 1, "m^2", "area"),
    ("FN_SPAN", 1, "m", "span"),
    ("FN_CHORD", 1, "m", "chord"),
    ("FN_SLOPE", 1, "1/rad", "dC_N/dalpha at 0"),
    ("FN_CN90", 1, "-", "normal-force coefficient at 90 deg"),
    ("FN_CD0", 1, "-", "zero-lift drag coefficient"),
    ("FN_AVOL", 1, "m^3", "added mass / rho for motion normal to the plate"),
    ("FN_HP", 3, "m", "hinge point, body frame"),
    ("FN_HA", 3, "-", "hinge axis"),
    ("FN_AMD", 6, "-, m", "added-mass basis (n, c x n): M_fin = m (d d' + s s' + c c')"),
    ("FN_AMS", 6, "-, m", "(0, e_span x n) sqrt(span^2 / 12): the plate rolling about its chord line"),
    ("FN_AMC", 6, "-, m", "(0, e_chord x n) sqrt(chord^2 / 32): the 2-D plate pitching about mid-chord"),
])
N_FIXED_FINS = 6  # pelvic L, R, root plates L, R, tail upper, lower

# wave samples in the scratch W (loads.wave_offsets): one row per point where the loads read the
# sea, body-frame flow at the point (or at the surface above it when it is out of the water)
POINT = Layout("PT", [
    ("PT_ETA", 1, "m", "local surface elevation above the still level"),
    ("PT_EX", 1, "-", "d eta/dx, world"),
    ("PT_EY", 1, "-", "d eta/dy, world"),
    ("PT_ET", 1, "m/s", "d eta/dt"),
    ("PT_V", 3, "m/s", "orbital velocity, body frame"),
    ("PT_A", 3, "m/s^2", "orbital acceleration, body frame"),
    ("PT_P", 1, "Pa", "the incident wave's dynamic pressure"),
])
N_FIN_POINTS = N_FIXED_FINS + 4  # the six fixed fins, then left wing rows j, j + 1, right wing rows j, j + 1


class Region(NamedTuple):
    """One region of the scratch W: per_strip * n + fixed floats for a hull of n strips."""

    name: str
    per_strip: int
    fixed: int
    doc: str


class Scratch:
    """The scratch W's regions in order; each region's W_* name is (strips, floats): its offset is
    strips * n + floats for a hull of n strips (scratch.at in the kernel, offset here)."""

    def __init__(self, rows):
        self.regions = tuple(Region(*r) for r in rows)
        a = b = 0
        self._at = {}
        for r in self.regions:
            self._at[r.name] = (a, b)
            a += r.per_strip
            b += r.fixed
        self._end = (a, b)
        self.end = (a, b)

    def indices(self) -> dict[str, tuple[int, int]]:
        """Returns {region name: (strips, floats)} (the offset's coefficients)."""
        return dict(self._at)

    def offset(self, name: str, n_strips: int) -> int:
        """Returns the first float of region `name` for a hull of n_strips strips."""
        a, b = self._at[name]
        return a * n_strips + b

    def size(self, n_strips: int) -> int:
        """Returns W's length for a hull of n_strips strips."""
        return self._end[0] * n_strips + self._end[1]


N_TRI = 21  # a symmetric 6x6 matrix's lower triangle, row-major
SCRATCH = Scratch([
    ("W_WET", 1, 0, "the hull strips' wet shares f (buoyancy.hull_hydrostatics)"),
    ("W_WATERLINE", 1, 0, "the strips' waterline parameters h (h >= 1 fully wet)"),
    ("W_MA", 0, N_TRI, "M_A being summed (added_mass.added_mass_loads), body frame, lower triangle"),
    ("W_MA_RATE", 0, N_TRI, "the rate of M_A's growing part (the momentum-form entry load)"),
    ("W_JOINT_MASS", 0, N_TRI, "J' M_A J: the free joint's block the adaptor adds to MjData.M"),
    ("W_M_ADR", 0, N_TRI, "the addresses of that block's entries in MjData.M (the adaptor's)"),
    ("W_MA_CORR", 0, N_TRI, "BEM's corrections of M_A (the hull's 3-D term, the float's free surface), blended into W_MA"),
    ("W_MA_CHOL", 0, N_TRI, "scratch of plate_mass.psd_share's Cholesky factorisation"),
    ("W_WAVE_CS", 0, 2 * MAX_COMPONENTS, "cos and sin of each wave component's phase at a point (waves.sample)"),
    ("W_WAVE_STRIPS", POINT.size, 0, "the sea at each hull strip (POINT rows)"),
    ("W_WAVE_FINS", 0, N_FIN_POINTS * POINT.size, "the sea at each fin point (POINT rows)"),
])

# ---- MjData.userdata: what the passive hook keeps per MjData ------------------------------------------
USERDATA = Layout("U", [
    ("U_S", STATE.size, "-", "the kernel's state S of the latest evaluation (STATE)"),
    ("U_O", OUT.size, "-", "its breakdown O (OUT)"),
    ("U_M_RIGID", N_TRI, "kg, kg m, kg m^2", "the free joint's 21 entries of MjData.M as MuJoCo made them, "
     "before the hook added M_A"),
    ("U_M_ADDED", N_TRI, "kg, kg m, kg m^2", "the same entries right after the addition"),
    ("U_M_LIVE", 1, "switch", "1 while MjData.M holds that addition (M not rebuilt since)"),
])  # then the scratch W (SCRATCH), from USERDATA.size

# ---- the module-level names the kernel reads -----------------------------------------------------
for _layout in (STATE, OUT, CONST, STRIP, FIN, POINT, USERDATA):
    globals().update(_layout.indices())
globals().update(SCRATCH.indices())
del _layout
W_END = SCRATCH.end  # (strips, floats) of W's length: scratch.at(W_END, n) floats

N_STATE = STATE.size
N_OUT = OUT.size
N_VECTORS = sum(1 for s in OUT if s.kind == "vector")
N_SCALARS = sum(s.size for s in OUT if s.kind == "scalar")
N_FIXED = CONST.size
ST_COLS = STRIP.size
FN_COLS = FIN.size
PT_COLS = POINT.size
U_W = USERDATA.size  # the scratch W's first float in MjData.userdata


def userdata_size(n_strips: int) -> int:
    """Returns the MjData.userdata floats the hook needs for a hull of n_strips strips."""
    return U_W + SCRATCH.size(n_strips)


def _signature() -> int:
    """Returns a 48-bit hash of every declaration above (slot names and sizes, the scratch regions):
    models built with other slots do not carry it."""
    import hashlib

    parts = [f"{lay.array}:{s.name}:{s.size}" for lay in (STATE, OUT, CONST, STRIP, FIN, POINT, USERDATA) for s in lay]
    parts += [f"W:{r.name}:{r.per_strip}:{r.fixed}" for r in SCRATCH.regions]
    return int(hashlib.sha256(";".join(parts).encode()).hexdigest()[:12], 16)


MAGIC = float(int.from_bytes(b"flyfsh", "big"))  # 48 bits, exact in a double: no other model's number by accident
SIGNATURE = float(_signature())


def _check() -> None:
    """The breakdown's order as the kernel and the logger assume it: vectors, then scalars, then
    the adaptor's slots; every field name once."""
    kinds = [s.kind for s in OUT]
    order = {"vector": 0, "scalar": 1, "": 2}
    if [order[k] for k in kinds] != sorted(order[k] for k in kinds):
        raise ValueError("layout O: vectors first, then scalars, then the adaptor's slots")
    for s in OUT:
        want = 1 if s.kind == "vector" else s.size if s.kind == "scalar" else 0
        if len(s.fields) != want:
            raise ValueError(f"layout O: slot {s.name} needs {want} field names")
    names = [f for s in OUT for f in s.fields]
    if len(set(names)) != len(names):
        raise ValueError("layout O: a field name is declared twice")
    # added_mass_loads sums M_A and its rate side by side; buoyancy leaves the wet shares at 0
    # and the waterline parameters at n (the hydrodynamics read W[i], W[n + i])
    at = SCRATCH.indices()
    if at["W_MA_RATE"] != (at["W_MA"][0], at["W_MA"][1] + N_TRI) or at["W_WET"] != (0, 0) or at["W_WATERLINE"] != (1, 0):
        raise ValueError("layout W: W_WET, W_WATERLINE lead and W_MA_RATE follows W_MA")


_check()
