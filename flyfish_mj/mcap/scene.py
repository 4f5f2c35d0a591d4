"""What the MCAP log draws in Foxglove's 3D panel: frames, robot meshes, water and force arrows.

The meshes go as GLB (glb.py: glTF's own up axis, so they are right in any layout); /tf adds a
level frame `base_link` for the 3D panel to follow (Foxglove follows a frame of that name by
default, so even a 3D panel without a layout keeps the robot in view). The force arrows are drawn
in that moving frame, so they stay on the robot between their samples. Also the MJCF attached to
each log. Quaternions here are MuJoCo's (w, x, y, z) until `fg_quat` turns them into Foxglove's
(x, y, z, w).
"""

from __future__ import annotations

import functools
import math
import threading
from collections import OrderedDict
from pathlib import Path

import mujoco
import numpy as np
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

from ..physics import layout as L
from ..physics import waves as wv
from ..sim.model import MOVING_BODIES, mesh_dir, python_hook_lifted
from . import glb

WORLD = "world"
# world -> LEVEL_FRAME: the root body's position and only its yaw (heading of body +x), so a 3D
# view that follows it moves with the robot but stays level and does not pitch or roll with it
# (ROS calls such a frame base_stabilized; it is named base_link because Foxglove and Lichtblick
# pick a frame of that name as a 3D panel's display frame when no layout says otherwise)
LEVEL_FRAME = "base_link"
# Arrow length (m) = ARROW_LENGTH_M ln(1 + |F| / ARROW_REF_N): the loads span three decades
# (0.13 N of drag in the air, 0.5-1 N of lift, 3.5 N of buoyancy, 100+ N at a water entry), so a
# linear scale draws either the air loads as stubs inside the hull or the water loads far past the
# 0.4 m robot; the logarithm draws 0.13 N as 6 cm (clear of the 5 cm hull), 0.5 N as 15 cm, 1 N as
# 20 cm, 3.5 N as 30 cm, 100 N as 60 cm. Each arrow's magnitude is in its entity's metadata (hover
# it) and in /forces.
ARROW_LENGTH_M = 0.09
ARROW_REF_N = 0.125
WATER_RGBA = (0.10, 0.40, 0.70, 0.35)  # the surface sheet (drawn from both sides)
# under the surface: translucent layers every WATER_LAYER_STEP m down to the seabed and the
# seabed itself, so a camera under water looks through blue water onto a floor, not into the sky
WATER_LAYER_RGBA = (0.05, 0.30, 0.50, 0.16)
WATER_LAYER_STEP = 1.0  # m
SEABED_RGBA = (0.16, 0.26, 0.30, 1.0)
SEABED_Z = -4.0  # m: where models/scene.xml draws its seabed, if the model has none
# the sheets' side (m): their far edges, seen from near the surface, draw as stripes at the
# horizon; 400 m puts them ~200 m away, a thin band at the horizon (the 3D panel's far plane is 500 m)
WATER_EXTENT_M = 400.0
# (breakdown vector, colour); application point: CG, except buoyancy (CoB) and thrust (propeller)
ARROWS = (
    ("aero_lift", (0.20, 0.80, 0.20, 1.0)),
    ("aero_drag", (0.90, 0.20, 0.20, 1.0)),
    ("buoyancy", (0.20, 0.45, 1.00, 1.0)),
    ("thrust", (1.00, 0.60, 0.10, 1.0)),
    ("hydro_force", (0.10, 0.80, 0.80, 1.0)),
)
_MIN_ARROW_N = 1e-4  # N: smaller loads draw no arrow


def fg_quat(q) -> tuple[float, float, float, float]:
    """Returns Foxglove's (x, y, z, w) of a MuJoCo (w, x, y, z) quaternion."""
    return (float(q[1]), float(q[2]), float(q[3]), float(q[0]))


def set_pose(pose, p, q_wxyz) -> None:
    """Writes position p (m) and MuJoCo quaternion q into a foxglove.Pose."""
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in p)
    o = pose.orientation
    o.x, o.y, o.z, o.w = fg_quat(q_wxyz)


def set_time(ts, ns: int) -> None:
    """Writes integer nanoseconds into a google.protobuf.Timestamp."""
    ts.seconds, ts.nanos = divmod(ns, 1_000_000_000)


def _color(c, rgba) -> None:
    c.r, c.g, c.b, c.a = (float(v) for v in rgba)


def tf_layout(model: mujoco.MjModel) -> tuple[list[int], list[int], list[str], list[str]]:
    """Returns (body ids, parent ids, parent frame names, child frame names) of the moving bodies."""
    ids = [model.body(n).id for n in MOVING_BODIES]
    root = ids[0]
    # the fan's drawn rays are mocap bodies (children of the world in the model): their frames
    # hang off the hull, as the rays do on the robot
    parents = [root if model.body_mocapid[i] >= 0 else int(model.body_parentid[i]) for i in ids]
    pnames = [WORLD if p == 0 else model.body(p).name for p in parents]
    return ids, parents, pnames, [model.body(i).name for i in ids]


def _quat_mul(a, b) -> np.ndarray:
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.asarray(a, float), np.asarray(b, float))
    return out


def stl_pose_in_body(model: mujoco.MjModel, g: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Returns (position, quaternion, scale) of a mesh geom's STL file in its body frame.

    MuJoCo re-centres a mesh on its inertial frame (mesh_pos, mesh_quat) and folds that offset
    into the geom pose: v_body = geom_pos + R_geom R_mesh^T (scale * v_stl - mesh_pos).
    """
    mid = int(model.geom_dataid[g])
    qm_inv = np.zeros(4)
    mujoco.mju_negQuat(qm_inv, model.mesh_quat[mid])
    q = _quat_mul(model.geom_quat[g], qm_inv)
    shift = np.zeros(3)
    mujoco.mju_rotVecQuat(shift, model.mesh_pos[mid], q)
    return model.geom_pos[g] - shift, q, model.mesh_scale[mid].copy()


@functools.lru_cache(maxsize=64)
def _glb_of_file(path: str, rgba: tuple[float, ...], name: str) -> bytes:
    return glb.stl_to_glb(Path(path).read_bytes(), rgba, name)


def _mesh_triangles(model: mujoco.MjModel, mid: int) -> np.ndarray:
    """Returns the (n, 3, 3) triangles of a compiled mesh, in the geom frame (fallback when no file)."""
    v = model.mesh_vert[model.mesh_vertadr[mid]:model.mesh_vertadr[mid] + model.mesh_vertnum[mid]]
    f = model.mesh_face[model.mesh_faceadr[mid]:model.mesh_faceadr[mid] + model.mesh_facenum[mid]]
    return v[f]


def static_scene(model: mujoco.MjModel, ns: int, water_z: float = -0.001) -> SceneUpdate:
    """Returns the SceneUpdate of the robot's meshes (one frame-locked entity per body, each mesh a
    GLB ModelPrimitive with the STL file's pose and scale) and the water (_water): a sheet at the
    still surface (in waves, below the lowest trough: water_z, the far field beyond the moving
    surface of /scene/water), translucent layers under it and the seabed."""
    upd = SceneUpdate()
    folder = mesh_dir()
    for name in MOVING_BODIES:
        b = model.body(name).id
        ent = upd.entities.add()
        set_time(ent.timestamp, ns)
        ent.frame_id, ent.id, ent.frame_locked = name, f"robot/{name}", True
        for g in range(model.ngeom):
            if model.geom_bodyid[g] != b or model.geom_group[g] != 2:
                continue
            mat = model.geom_matid[g]
            rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g]
            if int(model.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_MESH):
                mid = int(model.geom_dataid[g])
                path = folder / f"{model.mesh(mid).name}.stl"
                prim = ent.models.add()
                color = tuple(float(c) for c in rgba)
                if path.is_file():
                    p, q, s = stl_pose_in_body(model, g)
                    prim.data = _glb_of_file(str(path), color, model.mesh(mid).name)
                else:
                    p, q, s = model.geom_pos[g], model.geom_quat[g], (1.0, 1.0, 1.0)
                    prim.data = glb.triangles_to_glb(_mesh_triangles(model, mid), color, model.mesh(mid).name)
                set_pose(prim.pose, p, q)
                prim.scale.x, prim.scale.y, prim.scale.z = (float(v) for v in s)
                prim.media_type = glb.MEDIA_TYPE
                prim.override_color = True
                _color(prim.color, rgba)
            elif int(model.geom_type[g]) in (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER)):
                cyl = ent.cylinders.add()
                set_pose(cyl.pose, model.geom_pos[g], model.geom_quat[g])
                r, half = float(model.geom_size[g, 0]), float(model.geom_size[g, 1])
                cyl.size.x = cyl.size.y = 2.0 * r
                cyl.size.z = 2.0 * half
                cyl.bottom_scale = cyl.top_scale = 1.0
                _color(cyl.color, rgba)
    _water(upd.entities.add(), model, ns, water_z)
    return upd


def _sheet(ent, cx: float, cy: float, sx: float, sy: float, z: float, rgba) -> None:
    """Adds a horizontal rectangle (a triangle list: Foxglove draws those from both sides)."""
    tri = ent.triangles.add()
    set_pose(tri.pose, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))
    for px, py in ((cx - sx / 2, cy - sy / 2), (cx + sx / 2, cy - sy / 2), (cx + sx / 2, cy + sy / 2),
                   (cx - sx / 2, cy + sy / 2)):
        pt = tri.points.add()
        pt.x, pt.y, pt.z = px, py, z
    tri.indices.extend((0, 1, 2, 0, 2, 3))
    _color(tri.color, rgba)


def _water(ent, model: mujoco.MjModel, ns: int, water_z: float) -> None:
    """Fills the "water" entity: the surface sheet at water_z, the tint layers below it and the
    seabed (the model's, else SEABED_Z), WATER_EXTENT_M square around the model's water plane."""
    set_time(ent.timestamp, ns)
    ent.frame_id, ent.id = WORLD, "water"
    try:
        g = model.geom("water_surface").id
        cx, cy = float(model.geom_pos[g, 0]), float(model.geom_pos[g, 1])
    except KeyError:
        cx, cy = 20.0, 0.0
    sx = sy = WATER_EXTENT_M
    try:
        bed = float(model.geom_pos[model.geom("seabed").id, 2])
    except KeyError:
        bed = SEABED_Z
    _sheet(ent, cx, cy, sx, sy, water_z, WATER_RGBA)
    z = math.floor(water_z / WATER_LAYER_STEP) * WATER_LAYER_STEP
    while z > bed + 1e-9:
        if z < water_z - 1e-9:
            _sheet(ent, cx, cy, sx, sy, z, WATER_LAYER_RGBA)
        z -= WATER_LAYER_STEP
    _sheet(ent, cx, cy, sx, sy, bed, SEABED_RGBA)


# /scene/water in waves: the surface on a grid that moves with the robot (snapped to the grid, so
# the vertices stay put on the sea while it passes under them), most of it ahead of the robot
WATER_TROUGH_RGBA = (0.04, 0.22, 0.48, 0.75)  # vertex colours by height: troughs dark ...
WATER_CREST_RGBA = (0.62, 0.80, 0.95, 0.75)  # ... crests light (Foxglove does not shade a triangle list)
WATER_SHADES = 16  # colour levels (few distinct colours: they compress)
WATER_GRID = (41, 21)  # vertices along x and y
WATER_SPACING = (0.25, 0.6)  # m: the grid step lies in this range, a fifth of the shortest wavelength
WATER_AHEAD = 0.65  # share of the patch ahead of the robot


class WaterPatch:
    """The moving water surface of a run with waves: a triangle list around the robot."""

    def __init__(self, C):
        off, n = int(C[L.C_WAVE_OFF]), int(C[L.C_WAVE_N])
        self.C, self.off, self.n = C, off, n
        k_max = max(C[off + wv.WH_COLS + i * wv.WV_COLS + wv.WV_K] for i in range(n))
        self.step = min(max(2.0 * math.pi / k_max / 5.0, WATER_SPACING[0]), WATER_SPACING[1])
        nx, ny = WATER_GRID
        self.ix = np.arange(nx) - int(round((1.0 - WATER_AHEAD) * (nx - 1)))
        self.iy = np.arange(ny) - ny // 2
        q = np.arange(nx * ny).reshape(ny, nx)
        a, b, c, d = q[:-1, :-1], q[:-1, 1:], q[1:, 1:], q[1:, :-1]
        self.indices = np.stack((a, b, c, a, c, d), axis=-1).ravel().tolist()
        self.amax = max(C[L.C_WAVE_AMAX], 1e-9)
        lo, hi = np.array(WATER_TROUGH_RGBA), np.array(WATER_CREST_RGBA)
        self.palette = [tuple(lo + (hi - lo) * i / (WATER_SHADES - 1)) for i in range(WATER_SHADES)]

    def update(self, ns: int, x: float, y: float) -> SceneUpdate:
        """Returns the SceneUpdate of the surface at time ns around world (x, y) m."""
        h = self.step
        X, Y = np.meshgrid((round(x / h) + self.ix) * h, (round(y / h) + self.iy) * h)
        Z = wv.elevation_grid(self.C, self.off, self.n, X, Y, ns * 1e-9)
        upd = SceneUpdate()
        ent = upd.entities.add()
        set_time(ent.timestamp, ns)
        ent.frame_id, ent.id = WORLD, "water"
        tri = ent.triangles.add()
        set_pose(tri.pose, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))
        shade = np.clip(np.rint((0.5 + 0.5 * Z / self.amax) * (WATER_SHADES - 1)), 0, WATER_SHADES - 1)
        for px, py, pz, k in zip(X.ravel().tolist(), Y.ravel().tolist(), Z.ravel().tolist(),
                                 shade.ravel().astype(int).tolist()):
            pt = tri.points.add()
            pt.x, pt.y, pt.z = px, py, pz
            _color(tri.colors.add(), self.palette[k])
        tri.indices.extend(self.indices)
        return upd


def arrow_quat(dx: float, dy: float, dz: float) -> tuple[float, float, float, float]:
    """Returns the MuJoCo quaternion turning +x onto the unit vector (dx, dy, dz)."""
    w, x, y, z = 1.0 + dx, 0.0, -dz, dy  # half-way quaternion from +x: (1 + x.d, x cross d)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n < 1e-9:  # d = -x: any half turn about an axis normal to x
        return (0.0, 0.0, 0.0, 1.0)
    return (w / n, x / n, y / n, z / n)


def arrow_length(force_n: float) -> float:
    """Returns the drawn length (m) of a load of force_n N (ARROW_LENGTH_M ln(1 + F / ARROW_REF_N))."""
    return ARROW_LENGTH_M * math.log1p(force_n / ARROW_REF_N)


def force_arrows(ns: int, points: dict[str, tuple[float, float, float]], vectors: dict[str, tuple],
                 frame_id: str = LEVEL_FRAME) -> SceneUpdate:
    """Returns a SceneUpdate whose entity "forces" draws each load (N) from its point (m), both
    given in frame_id (the moving level frame: the entity is locked to it, so the arrows move
    with the robot between two updates)."""
    upd = SceneUpdate()
    ent = upd.entities.add()
    set_time(ent.timestamp, ns)
    ent.frame_id, ent.id, ent.frame_locked = frame_id, "forces", True
    for name, rgba in ARROWS:
        fx, fy, fz = vectors[name]
        mag = math.sqrt(fx * fx + fy * fy + fz * fz)
        if not (mag > _MIN_ARROW_N and math.isfinite(mag)):
            continue
        length = arrow_length(mag)
        arrow = ent.arrows.add()
        set_pose(arrow.pose, points[name], arrow_quat(fx / mag, fy / mag, fz / mag))
        head = min(0.3 * length, 0.03)
        arrow.shaft_length = length - head
        arrow.head_length = head
        arrow.shaft_diameter = 0.006
        arrow.head_diameter = 0.016
        _color(arrow.color, rgba)
        kv = ent.metadata.add()
        kv.key, kv.value = name, f"{mag:.4g} N"
    return upd


_MJCF: "OrderedDict[int, tuple[mujoco.MjSpec, str]]" = OrderedDict()  # id(spec) -> (spec, its text)
_MJCF_MAX = 16
_MJCF_LOCK = threading.Lock()


def compiled_mjcf(spec: mujoco.MjSpec) -> str:
    """Returns the MJCF text of a run's spec (every parameter is applied on the spec, so the text
    recompiles to the run's model). The runs of one design share its compiled spec (sim.engine's
    design cache), so the text (~20 ms of to_xml) is kept for the last few specs."""
    with _MJCF_LOCK:
        hit = _MJCF.get(id(spec))
        if hit is not None and hit[0] is spec:
            _MJCF.move_to_end(id(spec))
            return hit[1]
    # to_xml compiles, and MuJoCo cannot call a Python passive hook during a compile ("engine
    # error: Python exception raised"): a Python-kernel hook is lifted for that moment
    with python_hook_lifted():
        xml = spec.to_xml()
    with _MJCF_LOCK:
        _MJCF[id(spec)] = (spec, xml)  # the spec held: its id is not reused while it is here
        while len(_MJCF) > _MJCF_MAX:
            _MJCF.popitem(last=False)
    return xml
