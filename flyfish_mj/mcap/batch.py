"""The logger's hot path: raw samples buffered per log tick and encoded in batches with numpy.

A log tick only copies MjData arrays, the load breakdown and the controller's state into
preallocated rows (`SampleBatch.add`, a few microseconds); `drain` turns up to `size` rows into
the encoded /tf, /state, /forces, /sensors and /mujoco/qpos messages at once, computing every
derived value column-wise. Per-tick Python work, not formatting, is what logging costs.
"""

from __future__ import annotations

import json
import math
import struct

import mujoco
import numpy as np

from . import schemas as sch
from ..physics import layout as L
from ..physics.breakdown import PORT_PRESSURE as _PORT_P
from ..physics.breakdown import ROT as _ROT
from ..physics.breakdown import SCALAR_OFFSET as _SCA
from ..physics.breakdown import SIZE as N_BREAKDOWN
from ..physics.breakdown import VECTOR_OFFSET as _VEC
from ..physics.breakdown import VECTORS as BREAKDOWN_VECTORS
from ..physics.breakdown import logged
from .scene import ARROWS, LEVEL_FRAME, WORLD, WaterPatch, force_arrows, tf_layout

ATMOSPHERE_PA = 101325.0  # Pa, standard atmosphere at the surface (ISA)
_DEG = 180.0 / math.pi
# foxglove.FrameTransform after its timestamp and frame ids: translation (field 4, Vector3 of 3
# doubles), rotation (field 5, Quaternion x, y, z, w): protobuf wire format, tags inline.
_TR_ROT = struct.Struct("<BBBdBdBdBBBdBdBdBd")
_NVEC = len(BREAKDOWN_VECTORS)
assert [_VEC[k] for k in BREAKDOWN_VECTORS] == list(range(0, 3 * _NVEC, 3))  # vectors lead the breakdown
_STATE_TAIL = [_SCA[k] for k in logged("state")]  # /state ends with these breakdown scalars (schemas.STATE_FIELDS)
_FORCES_TAIL = [_SCA[k] for k in logged("forces")]  # and /forces with these


def has_waves(sea) -> bool:
    """Returns True when a run's fluid constants (sea) hold a sea of non-zero height."""
    return sea is not None and int(sea[L.C_WAVE_N]) > 0 and sea[L.C_WAVE_AMAX] > 0.0


def varint(n: int) -> bytes:
    """Returns the protobuf varint encoding of a non-negative int."""
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def frame_ids_bytes(parent: str, child: str) -> bytes:
    """Returns fields 2 and 3 (parent_frame_id, child_frame_id) of a FrameTransform, encoded."""
    pb, cb = parent.encode(), child.encode()
    return b"\x12" + varint(len(pb)) + pb + b"\x1a" + varint(len(cb)) + cb


def encode_frame_transforms(ns: int, ids: list[bytes], poses: list[list[float]]) -> bytes:
    """Returns a serialized foxglove.FrameTransforms written directly in protobuf wire format.

    ids from frame_ids_bytes; poses rows (x, y, z, qw, qx, qy, qz), MuJoCo quaternion order.
    """
    sec, nanos = divmod(ns, 1_000_000_000)
    body = (b"\x08" + varint(sec) if sec else b"") + (b"\x10" + varint(nanos) if nanos else b"")
    ts = b"\x0a" + bytes((len(body),)) + body  # a Timestamp is at most 2 + 10 + 5 bytes
    pack = _TR_ROT.pack
    out = []
    for fid, (x, y, z, qw, qx, qy, qz) in zip(ids, poses):
        inner = len(ts) + len(fid) + _TR_ROT.size
        out.append((b"\x0a" + bytes((inner,)) if inner < 128 else b"\x0a" + varint(inner)) + ts + fid
                   + pack(0x22, 27, 0x09, x, 0x11, y, 0x19, z, 0x2A, 36, 0x09, qx, 0x11, qy, 0x19, qz, 0x21, qw))
    return b"".join(out)


# _TR_ROT as a numpy record: the translation and rotation of many transforms packed at once
_TR_DT = np.dtype([("a", "u1", 3), ("x", "<f8"), ("b", "u1"), ("y", "<f8"), ("c", "u1"), ("z", "<f8"),
                   ("d", "u1", 3), ("qx", "<f8"), ("e", "u1"), ("qy", "<f8"), ("f", "u1"), ("qz", "<f8"),
                   ("g", "u1"), ("qw", "<f8")])
assert _TR_DT.itemsize == _TR_ROT.size


def encode_frame_transforms_rows(ns: list[int], ids: list[bytes], poses: np.ndarray) -> list[bytes]:
    """Returns [encode_frame_transforms(ns[i], ids, poses[i]) for each row i] (poses (n, len(ids), 7)),
    the same bytes, with every translation and rotation packed by one numpy record array."""
    n, m = poses.shape[:2]
    if n == 0:
        return []
    rec = np.empty((n, m), _TR_DT)
    rec["a"], rec["b"], rec["c"] = (0x22, 27, 0x09), 0x11, 0x19
    rec["d"], rec["e"], rec["f"], rec["g"] = (0x2A, 36, 0x09), 0x11, 0x19, 0x21
    for k, name in enumerate(("x", "y", "z", "qw", "qx", "qy", "qz")):
        rec[name] = poses[:, :, k]
    raw, size = rec.tobytes(), _TR_DT.itemsize
    heads: dict[int, list[bytes]] = {}  # by the Timestamp's length: each frame's field head and ids
    out = []
    for i, t_ns in enumerate(ns):
        sec, nanos = divmod(t_ns, 1_000_000_000)
        body = (b"\x08" + varint(sec) if sec else b"") + (b"\x10" + varint(nanos) if nanos else b"")
        ts = b"\x0a" + bytes((len(body),)) + body
        h = heads.get(len(ts))
        if h is None:
            h = heads[len(ts)] = [b"\x0a" + varint(len(ts) + len(fid) + size) for fid in ids]
        o = i * m * size
        out.append(b"".join(h[j] + ts + ids[j] + raw[o + j * size:o + (j + 1) * size] for j in range(m)))
    return out


_CONJ = np.array([1.0, -1.0, -1.0, -1.0])  # quaternion conjugate (w, x, y, z)
# /tf is rounded to 1e-12 (m, and unit quaternions): composing world poses into parent frames
# leaves last-bit noise on values that are constant (a hinge's offset, a resting wing), which
# otherwise costs ~9 % of the file under zstd; 1e-12 is far below any use of the frames.
TF_DECIMALS = 12


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Returns the Hamilton products of (..., 4) quaternion arrays (w, x, y, z) (MuJoCo's mju_mulQuat)."""
    w1, x1, y1, z1 = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    w2, x2, y2, z2 = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack((w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2), axis=-1)


def level_poses(root: np.ndarray) -> np.ndarray:
    """Returns (n, 7) poses (x, y, z, qw, qx, qy, qz) of the level frame from (n, 7) root poses:
    the root's position and a rotation about world z by its yaw (the heading of body +x)."""
    w, x, y, z = root[:, 3], root[:, 4], root[:, 5], root[:, 6]
    yaw = np.arctan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z))
    out = np.zeros((len(root), 7))
    out[:, :3] = root[:, :3]
    out[:, 3], out[:, 6] = np.cos(0.5 * yaw), np.sin(0.5 * yaw)
    return out


def _template(fields) -> str:
    """Returns a %-format string of a flat JSON object, fields in order: t with 12 significant
    digits, other numbers with 10 (%.10g: plenty for plots, 3x cheaper than the shortest repr),
    integers with %d, strings as given (already JSON-encoded)."""
    parts = []
    for name, _ in fields:
        spec = "%.12g" if name == "t" else "%d" if name in sch.INT_FIELDS else "%s" if name in sch.STRING_FIELDS \
            else "%.10g"
        parts.append(f"{json.dumps(name)}:{spec}")
    return "{" + ",".join(parts) + "}"


_SEP = "\x1f"  # between rows formatted together: no JSON text here holds it


def _format_rows(template: str, rows: np.ndarray) -> list[bytes]:
    """Returns [(template % tuple(row)).encode() for row in rows], made by one % over all the rows
    (template: a flat %-format of numbers only, one per column)."""
    n = len(rows)
    if n == 0:
        return []
    return (_SEP.join([template] * n) % tuple(rows.ravel().tolist())).encode().split(_SEP.encode())


class SampleBatch:
    """Up to `size` raw log samples of one run, and their encoding into messages."""

    def __init__(self, model: mujoco.MjModel, ix, rho_g: float, size: int = 32, sea=None):
        self.size = size
        # a sea of zero height is still water in the file too: no moving surface to draw
        self.water_patch = WaterPatch(sea) if has_waves(sea) else None
        self.water = [False] * size
        self.n = 0
        self.t = np.zeros(size)
        self.q = np.zeros((size, model.nq))
        self.v = np.zeros((size, 3))
        self.s = np.zeros((size, model.nsensordata))
        self.b = np.zeros((size, N_BREAKDOWN))
        self.c = np.zeros((size, 6))  # volume L, R (mL), pressure L, R (kPa), pelvic (rad), throttle
        self.phase: list[str] = [""] * size
        self.arrow = [False] * size
        self.ix = ix
        self.rho_g = rho_g
        self._d0 = ix.root_dof
        # /sensors: model sensors except the pressure port, whose z gives depth and pressure
        self.sensors = [(model.sensor(i).name, int(model.sensor_adr[i]), int(model.sensor_dim[i]))
                        for i in range(model.nsensor) if model.sensor(i).name != "pressure_port"]
        self.pressure_adr = int(model.sensor("pressure_port").adr[0]) + 2  # framepos z
        kinds = [mujoco.mjtSensor(int(model.sensor(n).type[0])).name.removeprefix("mjSENS_").lower()
                 for n, _, _ in self.sensors]
        self.sensor_fields = sch.sensor_fields([(n, d, sch.SENSOR_UNITS.get(k, "model sensor"))
                                                for (n, _, d), k in zip(self.sensors, kinds)])
        self._sensor_cols = np.array([a + k for _, a, d in self.sensors for k in range(d)], dtype=int)
        # JSON templates; /state splits around its one string field
        names = [n for n, _ in sch.STATE_FIELDS]
        k = names.index("phase")
        self._state_pre = _template(sch.STATE_FIELDS[:k])[:-1] + ',"phase":'
        # the flow angles where the airspeed is too low for them to mean anything: left out, with
        # the row's tuple cut around them (sch.ALPHA_MIN_AIRSPEED)
        self._ia = names.index("alpha_deg")
        assert names[self._ia + 1] == "beta_deg" and self._ia < k
        fields_na = [(n, d) for n, d in sch.STATE_FIELDS[:k] if n not in ("alpha_deg", "beta_deg")]
        self._state_pre_na = _template(fields_na)[:-1] + ',"phase":'
        self._state_post = "," + _template(sch.STATE_FIELDS[k + 1:])[1:]
        self._forces_t = _template(sch.FORCES_FIELDS)
        self._sensors_t = _template(self.sensor_fields)
        self._qpos_t = '{"t":%.12g,"qpos":[' + ",".join(["%.17g"] * model.nq) + "]}"  # exact round trip
        self._nstate_pre = k
        self._phase_json: dict[str, str] = {}
        # /tf: each moving body in its parent's frame, from MjData's kinematics (observers see it
        # in sync with data.time): world pose of the root, the others relative to their parent;
        # then world -> the level frame (scene.LEVEL_FRAME) for the 3D panel to follow
        ids, parents, pnames, cnames = tf_layout(model)
        self.frame_ids = [frame_ids_bytes(p, c) for p, c in zip(pnames, cnames)]
        self.frame_ids.append(frame_ids_bytes(WORLD, LEVEL_FRAME))
        self.body_ids = np.array(ids, dtype=int)
        if any(p != 0 and p not in ids for p in parents):
            raise ValueError("MCAP /tf: every moving body's parent must be the world or a moving body")
        self.parent_index = [ids.index(p) if p != 0 else -1 for p in parents]
        self.root_index = 0  # MOVING_BODIES starts with the root
        self.x = np.zeros((size, len(ids), 3))
        self.xq = np.zeros((size, len(ids), 4))
        self.xm = np.zeros((size, len(ids), 9))
        self.prop_site = ix.propeller_site
        # the fan's drawn rays (sim.model.place_rays): ray k of n - 1 on a side is its arm's frame
        # turned back about the hinge by (1 - k/n) of the arm's angle; computed here for all the
        # rows at once from the arm's pose and angle, so a log tick needs no place_rays
        self.rays = []  # (row of the ray, row of its arm, qpos address of the arm's hinge, hinge axis, 1 - k/n)
        for side in (0, 1):
            arm = ix.wing_body[side]
            jnt = int(model.body_jntadr[arm])
            n_r = len(ix.ray_bodies[side]) + 1
            for k, b in enumerate(ix.ray_bodies[side], start=1):
                if b in ids and arm in ids:
                    self.rays.append((ids.index(b), ids.index(arm), int(model.jnt_qposadr[jnt]),
                                      model.jnt_axis[jnt].copy(), 1.0 - k / n_r))
        if any(parents[r] not in (0, ids[0]) or r in [ids.index(p) for p in parents if p in ids]
               for r, *_ in self.rays):
            raise ValueError("MCAP /tf: a drawn ray must hang off the world or the root and have no children")
        self.prop = np.zeros((size, 3))  # the propeller's world position (thrust arrows)

    def add(self, data: mujoco.MjData, last, ctl, arrow: bool, water: bool = False) -> bool:
        """Copies one log tick's raw values; returns True when the batch is full (arrow, water:
        draw the force arrows and, in waves, the water surface at this tick)."""
        i = self.n
        self.water[i] = water and self.water_patch is not None
        self.t[i] = data.time
        self.q[i] = data.qpos
        self.v[i] = data.qvel[self._d0:self._d0 + 3]
        self.s[i] = data.sensordata
        self.b[i] = last
        wl, wr = ctl.wings
        self.c[i] = (wl.volume_ml, wr.volume_ml, wl.pressure_kpa, wr.pressure_kpa, ctl.pelvic, ctl.throttle)
        self.phase[i] = ctl.phase
        self.arrow[i] = arrow
        ids = self.body_ids
        self.x[i] = data.xpos[ids]
        self.xq[i] = data.xquat[ids]
        self.xm[i] = data.xmat[ids]
        self.prop[i] = data.site_xpos[self.prop_site]
        self.n = i + 1
        return self.n == self.size

    def poses(self) -> np.ndarray:
        """Returns (n, bodies + 1, 7) poses (x, y, z, qw, qx, qy, qz) of the rows in their parent
        frames: the moving bodies, then the level frame in the world."""
        n = self.n
        X, Q, M = self.x[:n], self.xq[:n], self.xm[:n].reshape(n, -1, 3, 3)
        for r, a, qadr, axis, frac in self.rays:  # place_rays, for every row at once
            half = 0.5 * (-self.q[:n, qadr] * frac)
            rel = np.concatenate((np.cos(half)[:, None], np.sin(half)[:, None] * axis), axis=1)
            X[:, r] = X[:, a]
            Q[:, r] = qmul(Q[:, a], rel)
        out = np.empty((n, len(self.parent_index) + 1, 7))
        for k, p in enumerate(self.parent_index):
            if p < 0:
                out[:, k, :3], out[:, k, 3:] = X[:, k], Q[:, k]
            else:  # parent_R_child = world_R_parent^T world_R_child, as a position and quaternion
                out[:, k, :3] = np.einsum("nji,nj->ni", M[:, p], X[:, k] - X[:, p])
                out[:, k, 3:] = qmul(Q[:, p] * _CONJ, Q[:, k])
        out[:, -1] = level_poses(out[:, self.root_index])
        return out

    def drain(self) -> tuple[list[tuple[str, int, bytes]], bool]:
        """Returns (messages [(topic, log_time ns, data)] in tick order, whether rows with
        non-finite values were left out) and empties the batch; row_start then holds the index
        in messages of each row's first message."""
        n = self.n
        if n == 0:
            self.row_start = []
            return [], False
        ix = self.ix
        T, B, C, V = self.t[:n], self.b[:n], self.c[:n], self.v[:n]
        P = self.poses()
        root = P[:, self.root_index]
        w, x, y, z = root[:, 3], root[:, 4], root[:, 5], root[:, 6]
        r20, r21, r22 = 2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)
        r00, r10 = 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z)
        codes = np.array([sch.PHASE_CODES.get(p, -1) for p in self.phase[:n]], dtype=float)
        no_alpha = (B[:, _SCA["airspeed"]] < sch.ALPHA_MIN_AIRSPEED).tolist()
        state = np.column_stack((
            T, root[:, :3], V, np.linalg.norm(V, axis=1), B[:, _SCA["airspeed"]], B[:, _SCA["water_speed"]],
            B[:, _SCA["alpha"]] * _DEG, B[:, _SCA["beta"]] * _DEG,
            np.arctan2(r21, r22) * _DEG, np.arcsin(np.clip(r20, -1.0, 1.0)) * _DEG, np.arctan2(r10, r00) * _DEG,
            root[:, 3:], self.q[:n, list(ix.wing_qpos)] * _DEG, C[:, :4], C[:, 4] * _DEG, C[:, 5],
            codes, B[:, _STATE_TAIL],
        ))
        # the breakdown keeps vectors in the body frame with world_R_body after them: rotate to world
        rot = B[:, _ROT:_ROT + 9].reshape(n, 3, 3)
        vec = np.einsum("nij,nkj->nki", rot, B[:, :3 * _NVEC].reshape(n, _NVEC, 3))
        self._world_vec = vec
        forces = np.column_stack((
            T, np.concatenate((vec, np.linalg.norm(vec, axis=2)[:, :, None]), axis=2).reshape(n, -1),
            B[:, _FORCES_TAIL],
        ))
        S = self.s[:n]
        depth = -S[:, self.pressure_adr]
        # the pressure port's gauge pressure from the kernel: hydrostatic below the local surface and
        # the waves' dynamic pressure (in still water rho_w g depth under water, 0 above)
        sensors = np.column_stack((T, S[:, self._sensor_cols], depth, ATMOSPHERE_PA + B[:, _PORT_P]))
        qpos = np.column_stack((T, self.q[:n]))
        ok = {name: np.isfinite(m).all(axis=1) for name, m in
              (("state", state), ("forces", forces), ("sensors", sensors), ("qpos", qpos))}
        ok["tf"] = np.isfinite(P).all(axis=(1, 2))
        skipped = not all(v.all() for v in ok.values())
        ns = np.rint(T * 1e9).astype(np.int64).tolist()
        k, ia = self._nstate_pre, self._ia
        rows = {"state": state.tolist()}
        rows["tf"] = encode_frame_transforms_rows(ns, self.frame_ids, np.round(P, TF_DECIMALS))
        # the flat channels of numbers only, every row formatted by one % (the same text per row)
        rows["forces"] = _format_rows(self._forces_t, forces)
        rows["sensors"] = _format_rows(self._sensors_t, sensors)
        rows["qpos"] = _format_rows(self._qpos_t, qpos)
        okl = {key: v.tolist() for key, v in ok.items()}
        out = []
        starts = self.row_start = []  # index in out of each row's first message
        for i in range(n):
            starts.append(len(out))
            t_ns = ns[i]
            if okl["tf"][i]:
                out.append(("/tf", t_ns, rows["tf"][i]))
            if okl["state"][i]:
                r = rows["state"][i]
                ph = self._phase_json.get(self.phase[i])
                if ph is None:
                    ph = self._phase_json[self.phase[i]] = json.dumps(self.phase[i])
                pre = (self._state_pre_na % tuple(r[:ia] + r[ia + 2:k]) if no_alpha[i]
                       else self._state_pre % tuple(r[:k]))
                out.append(("/state", t_ns, (pre + ph + self._state_post % tuple(r[k:])).encode()))
            if okl["forces"][i]:
                out.append(("/forces", t_ns, rows["forces"][i]))
            if okl["sensors"][i]:
                out.append(("/sensors", t_ns, rows["sensors"][i]))
            if okl["qpos"][i]:
                out.append(("/mujoco/qpos", t_ns, rows["qpos"][i]))
            if self.arrow[i] and okl["tf"][i]:
                points, vectors = self._arrow_inputs(i, P[i])
                out.append(("/scene/forces", t_ns, force_arrows(t_ns, points, vectors).SerializeToString()))
            if self.water[i] and okl["tf"][i]:
                x, y = P[i][self.root_index][:2]
                out.append(("/scene/water", t_ns, self.water_patch.update(t_ns, float(x), float(y)).SerializeToString()))
        self.n = 0
        return out, skipped

    def _arrow_inputs(self, i: int, poses: np.ndarray) -> tuple[dict, dict]:
        """Returns (application points m, vectors N) of row i's force arrows in the level frame
        (scene.LEVEL_FRAME: origin at the root, axes the world's turned by the yaw): the CG (the
        root's origin), the centre of buoyancy and the propeller site."""
        b = self.b[i]
        lv = poses[-1]  # world -> level: position, then (qw, 0, 0, qz) of the yaw
        c, s = lv[3] * lv[3] - lv[6] * lv[6], 2.0 * lv[3] * lv[6]  # cos, sin of the yaw
        R = np.array(((c, s, 0.0), (-s, c, 0.0), (0.0, 0.0, 1.0)))  # level_R_world
        wv = self._world_vec[i]
        vectors = {name: tuple((R @ wv[_VEC[name] // 3]).tolist()) for name, _ in ARROWS}
        points = {name: (0.0, 0.0, 0.0) for name, _ in ARROWS}
        cob = np.array((b[_SCA["cob_x"]], b[_SCA["cob_y"]], b[_SCA["cob_z"]]))
        points["buoyancy"] = tuple((R @ (cob - lv[:3])).tolist())
        points["thrust"] = tuple((R @ (self.prop[i] - lv[:3])).tolist())
        return points, vectors
