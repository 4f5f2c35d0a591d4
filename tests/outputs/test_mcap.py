"""MCAP log (docs/spec.md §7): decoding with the stored schemas, golden content, quaternion order, time
order, reproducibility, crash safety, the reader and `flyfish-mj inspect`.

Regenerate the golden file with FLYFISH_UPDATE_GOLDEN=1 python -m pytest tests/outputs/test_mcap.py.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import signal
import struct
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import jsonschema
import mujoco
import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader

from flyfish_mj.cli import main
from flyfish_mj.errors import ConfigError
from flyfish_mj.mcap.logger import McapLogger
from flyfish_mj.studies.benchmark import mcap_logging
from flyfish_mj.mcap.reader import read_run
from flyfish_mj.mcap import scene as mcap_scene
from flyfish_mj.sim.model import MOVING_BODIES, place_rays, mesh_dir
from flyfish_mj.params import Params, load_params
from flyfish_mj.sim.simulate import simulate

GOLDEN = Path(__file__).parent / "golden" / "mcap_short_run.json"
TOPICS = {"/tf", "/scene", "/scene/forces", "/state", "/forces", "/events", "/events/list", "/sensors", "/mujoco/qpos"}
# short deterministic glide: exit at t = 0, wings folding at 0.15 s
SHORT = {"scenario.duration": 0.3, "scenario.fold_time": 0.15}


def short_params(**extra) -> Params:
    return Params().replace(**{**SHORT, **extra})


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """Returns (path, params, result, samples) of a 0.3 s glide logged at 200 Hz; samples holds
    MjData.qpos at each logged step, copied live."""
    path = tmp_path_factory.mktemp("mcap") / "short.mcap"
    params = short_params()
    samples = {}

    class Spy:
        def start(self, run):
            self.every = round(1.0 / (250.0 * run.params.sim.control_period))  # the logger's ticks per sample
            samples[0] = run.data.qpos.copy()

        def step(self, run):
            if run.step % self.every == 0:
                samples[run.step] = run.data.qpos.copy()

        def event(self, *a):
            pass

        def finish(self, run, result):
            pass

    logger = McapLogger(path, rate_hz=250.0)
    result = simulate(params, observers=(logger, Spy()))
    return path, params, result, samples


# ---- decoding with what the file itself holds ---------------------------------------------------
def _proto_class(schema):
    """Message class built only from the file's FileDescriptorSet (a fresh pool, no foxglove package)."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    pool = descriptor_pool.DescriptorPool()
    for fd in fds.file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


_DECODED: dict = {}


def decode_all(path: Path) -> list[tuple[str, int, int, object]]:
    """Returns [(topic, log_time, publish_time, decoded)] in file order, decoding every message
    (protobuf from the stored descriptors, JSON validated against the stored JSON Schema)."""
    key = (str(path), path.stat().st_mtime_ns, path.stat().st_size)
    if key in _DECODED:
        return _DECODED[key]
    out, classes, validators = [], {}, {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, msg in reader.iter_messages(log_time_order=False):
            if channel.message_encoding == "protobuf":
                assert schema.encoding == "protobuf"
                cls = classes.get(schema.id) or classes.setdefault(schema.id, _proto_class(schema))
                decoded = cls.FromString(msg.data)
            else:
                assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
                v = validators.get(schema.id)
                if v is None:
                    js = json.loads(schema.data)
                    jsonschema.Draft202012Validator.check_schema(js)
                    v = validators[schema.id] = jsonschema.Draft202012Validator(js)
                decoded = json.loads(msg.data)
                v.validate(decoded)
            out.append((channel.topic, msg.log_time, msg.publish_time, decoded))
    _DECODED[key] = out
    return out


def test_every_message_decodes_with_its_stored_schema(short_run):
    path, params, result, _ = short_run
    msgs = decode_all(path)
    topics = {m[0] for m in msgs}
    assert topics == TOPICS
    for topic, log_time, publish_time, d in msgs:
        assert log_time == publish_time
        if topic in ("/state", "/forces", "/sensors"):
            assert all(isinstance(v, (int, float)) and math.isfinite(v) for k, v in d.items() if k != "phase")
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes
        assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
        names = {s.name for s in summary.schemas.values()}
        assert {"foxglove.FrameTransforms", "foxglove.SceneUpdate", "foxglove.Log"} <= names
        md = {r.name: r.metadata for r in reader.iter_metadata()}
        atts = {a.name: a for a in reader.iter_attachments()}
    info = md["flyfish_mj"]
    assert info["scenario"] == "glide" and info["mujoco_version"] == mujoco.__version__
    assert "flyfish_mj_version" in info and "python_version" in info
    for key in params.flat():
        assert key in info, key
    assert json.loads(info["params_json"]) == json.loads(json.dumps(params.flat()))
    assert json.loads(md["flyfish_mj.result"]["status"]) == "ok"
    assert set(atts) == {"model.xml", "params.toml"}
    assert all(a.create_time == 0 and a.log_time == 0 for a in atts.values())
    # the parameter file reads back to the run's parameters
    toml = path.with_suffix(".toml")
    toml.write_bytes(atts["params.toml"].data)
    assert load_params(toml) == params


def test_attached_mjcf_recompiles_to_the_run_model(tmp_path):
    # every parameter that changes the model (arm, mass, ballast, hinge gains) is in the text
    params = short_params(**{"robot.wing_arm_length": 0.2, "robot.mass": 0.4, "robot.ballast_volume": 30.0,
                             "scenario.duration": 0.01})
    path = tmp_path / "model.mcap"
    simulate(params, observers=(McapLogger(path, rate_hz=250.0),))
    spec = mujoco.MjSpec.from_string(read_run(path).attachments["model.xml"].decode())
    spec.meshdir = str(mesh_dir())
    m2 = spec.compile()
    from flyfish_mj.sim.simulate import prepare

    model, _ = prepare(params)
    assert model.body("ballast").mass[0] == pytest.approx(0.030 * 1.025)
    for name in ("body_mass", "body_inertia", "geom_size", "mesh_scale", "site_pos", "actuator_gainprm",
                 "actuator_biasprm"):
        np.testing.assert_allclose(getattr(m2, name), getattr(model, name), rtol=1e-6, atol=1e-9, err_msg=name)
    assert m2.opt.timestep == model.opt.timestep and m2.opt.enableflags == model.opt.enableflags


# ---- golden content, compared by decoded meaning --------------------------------------------------
def _digest(path: Path) -> dict:
    msgs = decode_all(path)
    by = {}
    for topic, t, _, d in msgs:
        by.setdefault(topic, []).append((t, d))

    def tf(d):
        return [{"parent": x.parent_frame_id, "child": x.child_frame_id,
                 "t": [x.translation.x, x.translation.y, x.translation.z],
                 "q_xyzw": [x.rotation.x, x.rotation.y, x.rotation.z, x.rotation.w]} for x in d.transforms]

    static = by["/scene"][0][1]
    arrows = by["/scene/forces"][1][1]
    return {
        "counts": {k: len(v) for k, v in sorted(by.items())},
        "state_first": by["/state"][0][1],
        "state_last": by["/state"][-1][1],
        "forces_10": by["/forces"][10][1],
        "sensors_3": by["/sensors"][3][1],
        "qpos_7": by["/mujoco/qpos"][7][1],
        "tf_5": {"log_time": by["/tf"][5][0], "transforms": tf(by["/tf"][5][1])},
        "events": [[t, d.name, d.message, int(d.level)] for t, d in by["/events"]],
        "scene_static": [
            {"id": e.id, "frame_id": e.frame_id, "frame_locked": e.frame_locked,
             "models": [{"media_type": m.media_type, "sha256": hashlib.sha256(m.data).hexdigest(),
                         "pose": [m.pose.position.x, m.pose.position.y, m.pose.position.z, m.pose.orientation.x,
                                  m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w],
                         "scale": [m.scale.x, m.scale.y, m.scale.z]} for m in e.models],
             "cylinders": len(e.cylinders), "cubes": [[c.size.x, c.size.y, c.size.z, c.color.a] for c in e.cubes],
             "sheets": [[t.points[0].z, t.color.a] for t in e.triangles]}
            for e in static.entities],
        "scene_arrows_2": {"log_time": by["/scene/forces"][1][0], "ids": [e.id for e in arrows.entities],
                           "frames": [[e.frame_id, e.frame_locked] for e in arrows.entities],
                           "arrows": [[a.pose.position.x, a.pose.position.y, a.pose.position.z, a.shaft_length,
                                       a.head_length] for e in arrows.entities for a in e.arrows]},
        "events_list_last": by["/events/list"][-1][1],
    }


def _close(a, b, where=""):
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), f"{where}: keys {sorted(set(a) ^ set(b))}"
        for k in a:
            _close(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), f"{where}: length {len(a)} != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            _close(x, y, f"{where}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-9), f"{where}: {a} != {b}"
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


def test_golden_content(short_run):
    got = json.loads(json.dumps(_digest(short_run[0])))
    if os.environ.get("FLYFISH_UPDATE_GOLDEN"):
        GOLDEN.parent.mkdir(exist_ok=True)
        GOLDEN.write_text(json.dumps(got, indent=1, sort_keys=True) + "\n")
    _close(json.loads(GOLDEN.read_text()), got, "golden")


# ---- frames, quaternions, meshes ------------------------------------------------------------------
def test_tf_quaternions_are_xyzw_of_mujoco_wxyz(short_run):
    from flyfish_mj.sim.simulate import prepare

    path, params, _, samples = short_run
    model, data = prepare(params)
    root = model.body("flyfish").id
    tfs = [(t, d) for topic, t, _, d in decode_all(path) if topic == "/tf"]
    checked = 0
    for t, msg in tfs:
        step = int(round(t / 1e9 / params.sim.control_period))  # observers see control ticks
        if step not in samples:
            continue
        data.qpos[:] = samples[step]
        mujoco.mj_kinematics(model, data)  # data.xquat of the logged state
        place_rays(model, data)  # and the fan's drawn rays, from the arms' angles
        frames = {x.child_frame_id: x for x in msg.transforms}
        assert set(frames) == set(MOVING_BODIES) | {mcap_scene.LEVEL_FRAME}
        r = frames["flyfish"]
        assert r.parent_frame_id == "world"
        q = data.xquat[root]
        np.testing.assert_allclose([r.rotation.x, r.rotation.y, r.rotation.z, r.rotation.w],
                                   [q[1], q[2], q[3], q[0]], atol=1e-12)
        np.testing.assert_allclose([r.translation.x, r.translation.y, r.translation.z], data.xpos[root], atol=1e-12)
        # parent -> child: world(root) * rel(child) == world(child), up to the quaternion sign
        for name in MOVING_BODIES[1:]:
            w, b = frames[name], model.body(name).id
            assert w.parent_frame_id == "flyfish"
            comp = np.zeros(4)
            mujoco.mju_mulQuat(comp, q, np.array([w.rotation.w, w.rotation.x, w.rotation.y, w.rotation.z]))
            assert min(np.abs(comp - data.xquat[b]).max(), np.abs(comp + data.xquat[b]).max()) < 1e-9, name
            pos = np.zeros(3)
            mujoco.mju_rotVecQuat(pos, np.array([w.translation.x, w.translation.y, w.translation.z]), q)
            np.testing.assert_allclose(pos + data.xpos[root], data.xpos[b], atol=1e-9, err_msg=name)
        # the level frame: the root's position, a pure yaw that keeps body +x's heading
        lv = frames[mcap_scene.LEVEL_FRAME]
        assert lv.parent_frame_id == "world"
        np.testing.assert_allclose([lv.translation.x, lv.translation.y, lv.translation.z], data.xpos[root], atol=1e-12)
        assert abs(lv.rotation.x) < 1e-12 and abs(lv.rotation.y) < 1e-12
        R = data.xmat[root].reshape(3, 3)
        yaw = 2.0 * math.atan2(lv.rotation.z, lv.rotation.w)
        heading = math.atan2(R[1, 0], R[0, 0])
        assert abs(math.remainder(yaw - heading, 2 * math.pi)) < 1e-9
        checked += 1
    assert checked >= 50


def test_arrow_quaternion_turns_x_onto_the_force():
    rng = np.random.default_rng(0)
    for d in list(rng.normal(size=(20, 3))) + [np.array([-1.0, 0, 0]), np.array([1.0, 0, 0])]:
        d = d / np.linalg.norm(d)
        q = np.array(mcap_scene.arrow_quat(*d))
        out = np.zeros(3)
        mujoco.mju_rotVecQuat(out, np.array([1.0, 0, 0]), q)
        np.testing.assert_allclose(out, d, atol=1e-9)


@pytest.mark.parametrize("arm", [0.17, 0.2])
def test_glb_meshes_sit_where_mujoco_puts_them(arm):
    # the app turns every glTF scene by Rx(+90 deg) (Y-up -> Z-up), then applies the primitive's
    # scale and pose: the vertices must land on MuJoCo's body-frame vertices
    from flyfish_mj.mcap import glb
    from flyfish_mj.sim.simulate import prepare

    model, data = prepare(Params().replace(**{"robot.wing_arm_length": arm}))
    mujoco.mj_forward(model, data)
    upd = mcap_scene.static_scene(model, 0)
    by_id = {e.id: e for e in upd.entities}
    assert {f"robot/{b}" for b in MOVING_BODIES} | {"water"} == set(by_id)
    for body in MOVING_BODIES:
        b = model.body(body).id
        ent = by_id[f"robot/{body}"]
        assert ent.frame_id == body and ent.frame_locked
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == b and model.geom_group[g] == 2
                 and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
        assert len(ent.models) == len(geoms)
        for prim, g in zip(ent.models, geoms):
            assert prim.media_type == "model/gltf-binary" and prim.data[:4] == b"glTF"
            mid = model.geom_dataid[g]
            v = glb.gltf_to_zup(glb.glb_triangles(prim.data).reshape(-1, 3)) * [prim.scale.x, prim.scale.y, prim.scale.z]
            o = prim.pose.orientation
            R = np.zeros(9)
            mujoco.mju_quat2Mat(R, np.array([o.w, o.x, o.y, o.z]))
            p = prim.pose.position
            got = v @ R.reshape(3, 3).T + [p.x, p.y, p.z]
            Rg = np.zeros(9)
            mujoco.mju_quat2Mat(Rg, model.geom_quat[g])
            verts = model.mesh_vert[model.mesh_vertadr[mid]:model.mesh_vertadr[mid] + model.mesh_vertnum[mid]]
            want = verts @ Rg.reshape(3, 3).T + model.geom_pos[g]
            d = np.sqrt(((got[:, None, :] - want[None, ::7, :]) ** 2).sum(-1)).min(0) if len(want) > 500 else \
                np.sqrt(((got[:, None, :] - want[None, :, :]) ** 2).sum(-1)).min(0)
            assert d.max() < 1e-6, (body, d.max())


def test_glb_is_the_stl_turned_into_gltf_y_up():
    from flyfish_mj.mcap import glb

    stl = (mesh_dir() / "wing_sector_left.stl").read_bytes()
    a = glb.stl_to_glb(stl, (0.5, 0.6, 0.7, 0.5), "w")
    assert a == glb.stl_to_glb(stl, (0.5, 0.6, 0.7, 0.5), "w")  # deterministic bytes
    tri = glb.stl_triangles(stl)
    g = glb.glb_triangles(a)
    np.testing.assert_array_equal(g[..., 0], tri[..., 0])
    np.testing.assert_array_equal(g[..., 1], tri[..., 2])  # glTF +Y is the mesh's +Z (up)
    np.testing.assert_array_equal(g[..., 2], -tri[..., 1])
    header = json.loads(a[20:20 + struct.unpack_from("<I", a, 12)[0]])
    assert header["asset"]["version"] == "2.0" and header["materials"][0]["alphaMode"] == "BLEND"
    assert struct.unpack_from("<I", a, 8)[0] == len(a)


# ---- time order, reproducibility ------------------------------------------------------------------
def test_timestamps_are_simulated_ns_and_monotonic(short_run):
    path, params, _, _ = short_run
    last: dict[str, int] = {}
    counts: dict[str, int] = {}
    for topic, t, _, d in decode_all(path):
        assert t >= last.get(topic, 0), topic
        if topic in ("/tf", "/state", "/mujoco/qpos"):
            assert t > last.get(topic, -1), topic  # one sample per tick
        if topic in ("/state", "/forces", "/sensors", "/mujoco/qpos"):
            assert t == round(d["t"] * 1e9)
        last[topic] = t
        counts[topic] = counts.get(topic, 0) + 1
    assert last["/state"] == round(0.3 * 1e9)
    assert counts["/state"] == 76  # t = 0, then every 4 ms (250 Hz, every second 2 ms step)
    assert counts["/scene"] == 1  # meshes and water once, at t = 0
    assert counts["/scene/forces"] == 16  # arrows at 50 Hz: every 5th of the 76 samples


def test_reruns_write_identical_bytes(short_run, tmp_path):
    path, params, _, _ = short_run
    again = tmp_path / "again.mcap"
    simulate(params, observers=(McapLogger(again, rate_hz=250.0),))
    assert again.read_bytes() == path.read_bytes()


def test_bulk_message_writing_gives_the_bytes_of_add_message(short_run, tmp_path, monkeypatch):
    # the logger packs Message records into the open chunk itself (mcap/chunk_writer.py); the
    # same run through mcap's own Writer.add_message must give the same file, byte for byte
    from flyfish_mj.mcap import logger as mcap_logger

    path, params, _, _ = short_run
    monkeypatch.setattr(mcap_logger.ChunkWriter, "of", classmethod(lambda cls, writer, size: None))
    plain = tmp_path / "add_message.mcap"
    simulate(params, observers=(McapLogger(plain, rate_hz=250.0),))
    assert plain.read_bytes() == path.read_bytes()


@pytest.mark.parametrize("kind", ["glide", "mission"])
def test_buffered_events_give_the_file_of_events_written_at_once(tmp_path, kind):
    # events are buffered with the log ticks and written with them, each after the ticks logged
    # before it: the same file as writing the ticks so far and then the event when it happens
    class AtOnce(McapLogger):
        def event(self, run, t, name, text):
            self._flush()
            super().event(run, t, name, text)

    p = short_params() if kind == "glide" else load_params(None, {"scenario.kind": "mission"})
    paths = [tmp_path / f"{kind}_{n}.mcap" for n in ("buffered", "at_once")]
    simulate(p, observers=(McapLogger(paths[0]),))
    simulate(p, observers=(AtOnce(paths[1]),))
    assert sum(topic == "/events" for topic, *_ in decode_all(paths[0])) >= 3
    assert paths[0].read_bytes() == paths[1].read_bytes()


def test_frame_transforms_of_many_rows_are_those_of_each_row():
    from flyfish_mj.mcap.batch import encode_frame_transforms, encode_frame_transforms_rows, frame_ids_bytes

    rng = np.random.default_rng(3)
    ids = [frame_ids_bytes("world", "flyfish"), frame_ids_bytes("flyfish", "wing_left_ray2"), frame_ids_bytes("a" * 90, "b")]
    ns = [0, 4_000_000, 999_999_999, 1_000_000_000, 12_345_678_901, 10**15]
    poses = rng.normal(size=(len(ns), len(ids), 7))
    poses[1, 0] = 0.0
    poses[2, 1, 3] = -0.0
    got = encode_frame_transforms_rows(ns, ids, poses)
    assert got == [encode_frame_transforms(t, ids, poses[i].tolist()) for i, t in enumerate(ns)]


def test_log_rate_is_checked(tmp_path):
    with pytest.raises(ConfigError, match="above the control rate"):
        simulate(short_params(), observers=(McapLogger(tmp_path / "x.mcap", rate_hz=5000.0),))
    # a rate the 4 ms ticks cannot give is refused with the nearest ones, never rounded
    with pytest.raises(ConfigError, match=r"250/N Hz: 250, 125, 83\.33, 62\.5, 50.*nearest: 62\.5 or 50 Hz"):
        simulate(short_params(), observers=(McapLogger(tmp_path / "x.mcap", rate_hz=60.0),))
    with pytest.raises(ConfigError, match="nearest: 250 or 125 Hz"):
        simulate(short_params(), observers=(McapLogger(tmp_path / "x.mcap", rate_hz=200.0),))
    assert not list(tmp_path.iterdir())
    with pytest.raises(ConfigError, match="> 0"):
        McapLogger(tmp_path / "x.mcap", rate_hz=0.0)


@pytest.mark.parametrize("given, every", [(None, 5), (250.0, 1), (125.0, 2), (83.33, 3), (62.5, 4), (50.0, 5)])
def test_log_rate_is_logged_exactly(tmp_path, given, every):
    # every accepted rate is the control rate over a whole number, and that is what the file holds
    path = tmp_path / "r.mcap"
    simulate(short_params(**{"scenario.duration": 0.1}), observers=(McapLogger(path, rate_hz=given),))
    run = read_run(path)
    assert float(run.metadata["log_rate_hz"]) == 250.0 / every
    dt = np.diff(run.times["/state"])  # the last sample is the run's last tick, wherever it falls
    np.testing.assert_allclose(dt[:-1], 0.004 * every, atol=1e-9)
    assert 0.004 - 1e-9 <= dt[-1] <= 0.004 * every + 1e-9


def test_default_log_rate_is_within_foxglove_display_limit():
    from flyfish_mj.mcap import rate

    for dt in (0.004, 0.003, 0.002, 0.001, 0.01, 0.05):
        r = rate.default_rate(dt)
        assert r <= rate.DISPLAY_LIMIT_HZ and (1.0 / dt) / r == round((1.0 / dt) / r)
        n = rate.default_every(dt)  # the fewest ticks per sample that stay within the limit
        assert n == 1 or rate.control_rate(dt) / (n - 1) > rate.DISPLAY_LIMIT_HZ
    assert rate.default_rate(0.004) == 50.0


def test_non_finite_values_are_skipped_not_written(tmp_path):
    path = tmp_path / "nan.mcap"

    class Poison:  # runs before the logger: one tick sees a NaN lift (the physics never reads it)
        def start(self, run):
            pass

        def step(self, run):
            if run.step == 13:  # t = 0.052 s, the 13th control tick (4 ms)
                run.loads[0] = math.nan

        def event(self, *a):
            pass

        def finish(self, run, result):
            pass

    simulate(short_params(), observers=(Poison(), McapLogger(path, rate_hz=250.0)))
    msgs = decode_all(path)  # every JSON message parses and validates: no NaN in the file
    forces = [round(d["t"], 6) for topic, _, _, d in msgs if topic == "/forces"]
    states = [round(d["t"], 6) for topic, _, _, d in msgs if topic == "/state"]
    assert 0.052 not in forces and 0.052 in states and len(forces) == len(states) - 1
    warnings = [d for topic, _, _, d in msgs if topic == "/events" and d.name == "mcap"]
    assert len(warnings) == 1 and "non-finite" in warnings[0].message


# ---- crash safety ----------------------------------------------------------------------------------
class Bomb:
    def __init__(self, after: int):
        self.after = after

    def start(self, run):
        pass

    def step(self, run):
        if run.step == self.after:
            raise RuntimeError("boom")

    def event(self, *a):
        pass

    def finish(self, run, result):
        pass


def _summary_reads(path: Path):
    with open(path, "rb") as f:
        return make_reader(f).get_summary()


@pytest.mark.parametrize("use_with", [True, False])
def test_exception_mid_run_leaves_a_file_that_reads(tmp_path, use_with):
    path = tmp_path / "crash.mcap"
    logger = McapLogger(path, rate_hz=250.0)
    with pytest.raises(RuntimeError, match="boom"):
        if use_with:
            with logger:
                simulate(short_params(), observers=(logger, Bomb(after=26)))
        else:  # what simulate()'s finally does: close(interrupted=True) when finish() was not reached
            try:
                simulate(short_params(), observers=(logger, Bomb(after=26)))
            finally:
                logger.close(interrupted=True)
    assert [p.name for p in tmp_path.iterdir()] == ["crash.mcap"]
    assert _summary_reads(path) is not None
    run = read_run(path)
    assert run.complete and run.result["status"] == "interrupted"
    assert run.channels["/state"]["t"][-1] == pytest.approx(0.104)  # tick 26: logged just before the bomb
    decode_all(path)


def test_close_before_start_leaves_nothing(tmp_path):
    logger = McapLogger(tmp_path / "never.mcap")
    logger.close()
    assert not list(tmp_path.iterdir())


_CHILD = textwrap.dedent("""
    import sys, time
    from flyfish_mj.params import Params
    from flyfish_mj.sim.simulate import simulate
    from flyfish_mj.mcap.logger import McapLogger

    class Slow:  # announce, then make the run slow enough to be stopped half-way
        def start(self, run): pass
        def step(self, run):
            if run.step == 100:
                print("READY", flush=True)
            if run.step > 100:
                time.sleep(0.005)  # ~1.6 s of wall time left to be stopped in
        def event(self, *a): pass
        def finish(self, run, result): pass

    simulate(Params().replace(**{"scenario.duration": 3.0}), observers=(McapLogger(sys.argv[1]), Slow()))
    print("FINISHED", flush=True)
""")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_mid_run_leaves_a_file_that_reads_or_none(tmp_path, sig):
    path = tmp_path / "killed.mcap"
    proc = subprocess.Popen([sys.executable, "-c", _CHILD, str(path)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert line.strip() == "READY", proc.stderr.read()
        time.sleep(0.05)
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "FINISHED" not in out and proc.returncode != 0
    leftovers = sorted(p.name for p in tmp_path.iterdir())
    assert leftovers in ([], ["killed.mcap"]), leftovers
    if path.exists():
        assert _summary_reads(path) is not None
        run = read_run(path)
        assert run.result["status"] == "interrupted" and sig.name in run.result["message"]
        assert 0.05 <= run.channels["/state"]["t"][-1] < 3.0
        decode_all(path)


# ---- reader and CLI ---------------------------------------------------------------------------------
def test_read_run_gives_numpy_arrays(short_run):
    path, params, result, _ = short_run
    run = read_run(path)
    st = run.channels["/state"]
    assert st["z"].dtype == float and st["phase"].dtype.kind == "U" and st["phase_code"].dtype.kind == "i"
    np.testing.assert_allclose(st["t"], run.times["/state"])
    assert run.channels["/mujoco/qpos"]["qpos"].shape == (76, 11)
    assert run.duration_s == pytest.approx(0.3)
    assert [e[1] for e in result.events] == ["exit", "fold"]
    assert [e[1] for e in run.events] == ["run", "exit", "fold", "finished"]  # the logger's opening and closing lines
    assert run.events[-1][2].startswith("finished: ok, apex ")  # 0.3 s: no glide distance yet
    assert run.params["scenario.fold_time"] == 0.15 and Params().replace(**run.params) == params
    assert run.result["status"] == "ok" and "wall_time_s" not in run.result
    assert set(run.attachments) == {"model.xml", "params.toml"}
    # the logged final qpos is MuJoCo's, exactly (repr round-trip)
    assert list(run.channels["/mujoco/qpos"]["qpos"][-1][3:7]) == list(result.trajectory["quat"][-1])
    # pressure follows depth: 101325 Pa at or above the surface, + rho g depth below
    s = run.channels["/sensors"]
    rho_g = params.environment.water_density * params.environment.gravity
    np.testing.assert_allclose(s["pressure_pa"], 101325.0 + rho_g * np.maximum(s["depth_m"], 0.0))


def test_cli_simulate_and_inspect(tmp_path, capsys):
    path = tmp_path / "cli.mcap"
    assert main(["simulate", "--duration", "0.2", "--mcap", str(path), "--log-rate", "125", "--json"]) == 0
    capsys.readouterr()
    csv_dir = tmp_path / "csv"
    assert main(["inspect", str(path), "--csv", str(csv_dir)]) == 0
    out = capsys.readouterr().out
    for topic in TOPICS:
        assert topic in out
    assert "26 messages" in out and "duration: 0.2000 s" in out and "glide_distance_m" in out  # every 8 ms
    files = sorted(p.name for p in csv_dir.iterdir())
    assert files == ["forces.csv", "mujoco_qpos.csv", "sensors.csv", "state.csv"]
    with open(csv_dir / "state.csv") as f:
        rows = list(csv.DictReader(f))
    run = read_run(path)
    assert len(rows) == 26 and float(rows[-1]["z"]) == run.channels["/state"]["z"][-1]
    assert float(run.metadata["log_rate_hz"]) == 125.0
    with open(csv_dir / "mujoco_qpos.csv") as f:
        assert next(csv.reader(f))[:3] == ["t", "qpos_0", "qpos_1"]
    assert main(["inspect", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["topics"]["/state"]["messages"] == 26


@pytest.mark.parametrize("make", ["missing", "text", "folder", "truncated_header"])
def test_inspect_bad_path_exits_2_with_one_line(tmp_path, capsys, make):
    path = tmp_path / "bad.mcap"
    if make == "text":
        path.write_text("not an mcap\n")
    elif make == "folder":
        path.mkdir()
    elif make == "truncated_header":
        path.write_bytes(b"\x89MCAP0\r\n\x01\x02")
    assert main(["inspect", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error" in err and "Traceback" not in err


def test_cli_rejects_log_rate_above_physics_rate(tmp_path, capsys):
    path = tmp_path / "fast.mcap"
    assert main(["simulate", "--duration", "0.05", "--mcap", str(path), "--log-rate", "3000"]) == 2
    assert not path.exists() and capsys.readouterr().err.count("\n") == 1


def test_bench_logs_the_run_it_times(tmp_path):
    # the bench's file-size figure is that of the same run logged at the default rate (bytes are reproducible)
    params = short_params(**{"scenario.duration": 0.1})
    res = mcap_logging(params)
    simulate(params, observers=(McapLogger(tmp_path / "same.mcap"),))
    assert res["mcap_log_rate_hz"] == 50.0
    assert res["mcap_file_mb"] == round((tmp_path / "same.mcap").stat().st_size / 1e6, 3)
    assert res["plain_run_s"] > 0 and res["mcap_run_s"] > 0 and res["mcap_log_overhead"] > 0


def test_foxglove_layout_matches_the_log():
    from flyfish_mj.mcap.schemas import FORCES_FIELDS, STATE_FIELDS

    layout = json.loads((Path(__file__).resolve().parents[2] / "assets" / "foxglove_layout.json").read_text())
    panels = layout["configById"]

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)
    three_d = [v for k, v in panels.items() if k.startswith("3D!")]
    assert len(three_d) == 1 and three_d[0]["topics"]["/scene"]["visible"]
    # follow the level frame /tf carries; z-up for STL meshes of older logs; transforms preloaded
    assert three_d[0]["followTf"] == mcap_scene.LEVEL_FRAME and three_d[0]["followMode"] == "follow-position"
    assert three_d[0]["scene"]["meshUpAxis"] == "z_up"
    assert three_d[0]["scene"]["transforms"]["enablePreloading"] is True
    for key, cfg in panels.items():  # the keys Foxglove and Lichtblick read (not "title")
        assert "title" not in cfg, key
        assert cfg["foxglovePanelTitle"] == cfg["lichtblickPanelTitle"] and cfg["foxglovePanelTitle"].strip(), key
    fields = {"/state": {n for n, _ in STATE_FIELDS}, "/forces": {n for n, _ in FORCES_FIELDS}}
    plotted = set()
    for key, cfg in panels.items():
        for p in cfg.get("paths", []):
            topic, field = p["value"].split(".", 1)
            assert field in fields[topic], p["value"]
            plotted.add(p["value"])
    assert {"/state.z", "/state.speed", "/state.alpha_deg", "/state.wing_left_deg", "/forces.aero_lift_mag",
            "/state.phase"} <= plotted
    # a close, clean view: 1.2 m away, every frame's axes hidden (no line from the world origin)
    cam = three_d[0]["cameraState"]
    assert cam["distance"] == pytest.approx(1.2) and three_d[0]["scene"]["transforms"]["lineWidth"] == 0
    frames = {"world", mcap_scene.LEVEL_FRAME, *MOVING_BODIES}
    assert {k: v["visible"] for k, v in three_d[0]["transforms"].items()} == {f"frame:{f}": False for f in frames}
    # legends beside the plots; lift and drag on a plot of their own (the entry's 50 N would flatten them)
    plots = {k: v for k, v in panels.items() if k.startswith("Plot!")}
    assert all(v["legendDisplay"] == "left" and v["showLegend"] for v in plots.values())
    air = [v for v in plots.values() if {p["value"] for p in v["paths"]} == {"/forces.aero_lift_mag", "/forces.aero_drag_mag"}]
    assert len(air) == 1
    # the events from the topic that holds every one so far; the phases over a window short enough to label them
    (table,) = [v for k, v in panels.items() if k.startswith("Table!")]
    assert table["topicPath"] == "/events/list.events"
    (phase,) = [v for k, v in panels.items() if k.startswith("StateTransitions!")]
    assert 0 < phase["xAxisRange"] <= 3


@pytest.mark.parametrize("kind", ["glide", "mission"])
def test_observers_do_not_change_the_trajectory(tmp_path, kind):
    # logging every step syncs the observers' copy at every step (and its loads are reused by
    # the next step when the inputs are the same): the run itself must not move by a bit
    params = Params().replace(**{"scenario.kind": kind, "scenario.duration": 0.9})
    plain = simulate(params)
    logged = simulate(params, observers=(McapLogger(tmp_path / "every.mcap", rate_hz=250.0),))
    for key in ("pos", "quat", "vel", "alpha", "wet"):
        assert np.array_equal(plain.trajectory[key], logged.trajectory[key]), key
    assert plain.metrics == logged.metrics and plain.events == logged.events


def test_any_controller_phase_is_logged_with_its_code(tmp_path):
    # the controller owns its phases; /state carries whatever string it sets, with the stable
    # code of a known phase and -1 for any other
    from flyfish_mj.mcap.schemas import PHASE_CODES

    names = ["exit", "apex", "fold", "glide_end", "re-entry", "under water", "a new \"phase\" é"]

    class SetPhase:
        def start(self, run):
            run.controller.phase = names[0]

        def step(self, run):
            run.controller.phase = names[min(int(run.t / 0.04), len(names) - 1)]

        def event(self, *a):
            pass

        def finish(self, run, result):
            pass

    path = tmp_path / "phases.mcap"
    simulate(short_params(), observers=(SetPhase(), McapLogger(path, rate_hz=125.0)))
    states = [d for topic, _, _, d in decode_all(path) if topic == "/state"]  # validated against the schema
    seen = list(dict.fromkeys(s["phase"] for s in states))
    assert seen == names
    for s in states:
        assert s["phase_code"] == PHASE_CODES.get(s["phase"], -1)
    assert len(set(PHASE_CODES.values())) == len(PHASE_CODES)
    assert {"water", "exit", "apex", "fold", "glide_end", "re-entry", "under water", "dive"} <= set(PHASE_CODES)
    assert read_run(path).channels["/state"]["phase"][-1] == names[-1]


# ---- what a Foxglove user sees: arrows on the robot, events after a seek, the result ----------------
@pytest.fixture(scope="module")
def default_glide(tmp_path_factory):
    """Returns (path, result, spy) of the 35 deg glide logged at the default rate; spy holds, per
    logged tick, the root's world pose, the centre of buoyancy and the propeller site (copied live)."""
    path = tmp_path_factory.mktemp("mcap") / "glide.mcap"
    spy = {}

    class Spy:
        def start(self, run):
            self.step(run)

        def step(self, run):
            if run.step % 5 == 0:  # the default 50 Hz: every 5th 4 ms tick
                ix = run.ix
                from flyfish_mj.physics.breakdown import SCALAR_OFFSET as S
                spy[int(round(run.t * 1e9))] = (
                    run.data.qpos[ix.root_qpos:ix.root_qpos + 7].copy(),
                    np.array([run.loads[S["cob_x"]], run.loads[S["cob_y"]], run.loads[S["cob_z"]]]),
                    run.data.site_xpos[ix.propeller_site].copy())

        def event(self, *a):
            pass

        def finish(self, run, result):
            pass

    result = simulate(Params(), observers=(McapLogger(path), Spy()))
    return path, result, spy


def test_force_arrows_are_drawn_on_the_moving_robot(default_glide):
    # the arrows live in the level frame that /tf moves with the robot, locked to it, and are
    # sampled at /tf's own times: between two samples they move with the robot (they used to be
    # world-fixed at ~21 Hz, trailing the robot by up to 0.38 m); their points are the CG (the
    # frame's origin), the centre of buoyancy and the propeller, in that frame
    path, result, spy = default_glide
    msgs = decode_all(path)
    tf_times = [t for topic, t, _, _ in msgs if topic == "/tf"]
    arrows = [(t, d) for topic, t, _, d in msgs if topic == "/scene/forces"]
    assert [t for t, _ in arrows] == tf_times
    checked = 0
    for t, upd in arrows:
        (ent,) = upd.entities
        assert ent.frame_id == mcap_scene.LEVEL_FRAME == "base_link" and ent.frame_locked
        if t not in spy:
            continue
        q, cob, prop = spy[t]
        yaw = math.atan2(2.0 * (q[3] * q[6] + q[4] * q[5]), 1.0 - 2.0 * (q[5] ** 2 + q[6] ** 2))
        c, s = math.cos(yaw), math.sin(yaw)
        in_level = lambda p: np.array([c * (p[0] - q[0]) + s * (p[1] - q[1]), -s * (p[0] - q[0]) + c * (p[1] - q[1]),
                                       p[2] - q[2]])
        by_name = {kv.key: a for a, kv in zip(ent.arrows, ent.metadata)}
        for name, a in by_name.items():
            p = np.array([a.pose.position.x, a.pose.position.y, a.pose.position.z])
            want = in_level(cob) if name == "buoyancy" else in_level(prop) if name == "thrust" else np.zeros(3)
            np.testing.assert_allclose(p, want, atol=1e-9, err_msg=name)
            assert np.linalg.norm(p) < 0.3, name  # on the 0.4 m robot, not behind it
            checked += 1
    assert checked > 80


def test_arrow_lengths_read_in_air_and_in_water():
    # logarithmic: the air loads (0.1 - 1 N) and the water loads (3.5 - 150 N) both draw at the
    # robot's scale, and a bigger load always draws longer
    L = mcap_scene.arrow_length
    assert 0.06 < L(0.13) < 0.07 and 0.19 < L(1.0) < 0.21 and 0.29 < L(3.5) < 0.31 and 0.59 < L(100.0) < 0.61
    f = np.geomspace(1e-3, 1e3, 200)
    assert np.all(np.diff([L(x) for x in f]) > 0)
    upd = mcap_scene.force_arrows(0, {n: (0.0, 0.0, 0.0) for n, _ in mcap_scene.ARROWS},
                                  {"aero_lift": (0.0, 0.0, 1.0), "aero_drag": (-0.2, 0.0, 0.0), "buoyancy": (0, 0, 0),
                                   "thrust": (0, 0, 0), "hydro_force": (0.0, 0.0, 0.0)})
    lift, drag = upd.entities[0].arrows
    assert lift.shaft_length + lift.head_length == pytest.approx(L(1.0))
    assert drag.shaft_length + drag.head_length == pytest.approx(L(0.2))


@pytest.mark.parametrize("kind", ["glide", "mission"])
def test_events_list_carries_every_earlier_event_at_any_time(tmp_path, kind):
    # after a seek Foxglove gives a panel the latest message of a topic: the latest /events/list
    # message at or before any time must hold every /events entry up to that time, newest first
    path = tmp_path / f"{kind}.mcap"
    res = simulate(Params().replace(**{"scenario.kind": kind}), observers=(McapLogger(path),))
    msgs = decode_all(path)  # validated against the stored JSON Schema
    events = [(t, d) for topic, t, _, d in msgs if topic == "/events"]
    lists = [(t, d) for topic, t, _, d in msgs if topic == "/events/list"]
    assert len(lists) == len(events) == len(res.events) + 2  # + the "run" and "finished" lines
    end = max(t for _, t, _, _ in msgs)
    for probe in np.linspace(0, end, 97).round().astype(int).tolist() + [t for t, _ in events]:
        latest = [d for t, d in lists if t <= probe][-1]
        earlier = [e for t, e in events if t <= probe]
        assert latest["count"] == len(latest["events"]) == len(earlier)
        assert [(e["event"], e["text"]) for e in reversed(latest["events"])] == [(e.name, e.message) for e in earlier]
        assert all(abs(e["t"] - (x.timestamp.seconds + x.timestamp.nanos * 1e-9)) <= 5e-4
                   for e, x in zip(reversed(latest["events"]), earlier))
    assert events[0][1].name == "run" and events[-1][1].name == "finished"
    first = lists[0][1]["events"][0]
    assert first["event"] == "run" and kind in first["text"] and "still water" in first["text"]
    s = res.summary()
    closing = lists[-1][1]["events"][0]
    assert closing["event"] == "finished"
    assert closing["text"].startswith(f"finished: ok, glide {s['glide_distance_m']:.2f} m")
    assert f"apex {s['apex_height_m']:.2f} m" in closing["text"]
    assert lists[-1][0] == events[-1][0] == end  # at the run's last time, on screen at the end


@pytest.mark.parametrize("sea", ["still", "douglas2"])
def test_float_logs_its_result_and_no_meaningless_alpha(tmp_path, sea):
    # a float has no simulation events: the list still opens with the run and closes with the
    # result; at rest, or moved by the waves, the air flow's direction swings through +-180 deg and
    # means nothing for the robot: alpha and beta are left out (the glide keeps them throughout)
    from flyfish_mj.mcap.schemas import ALPHA_MIN_AIRSPEED
    from flyfish_mj.params import sea_state_overrides

    path = tmp_path / "float.mcap"
    waves = sea_state_overrides(sea) if sea != "still" else {}
    res = simulate(Params().replace(**{"scenario.kind": "float", "scenario.duration": 3.0, **waves}),
                   observers=(McapLogger(path),))
    run = read_run(path)
    assert [e[1] for e in run.events] == ["run", "finished"]
    s = res.summary()
    assert f"draft {s['draft_m']:.3f} m" in run.events[-1][2] and f"buoyancy {s['buoyancy_n']:.2f} N" in run.events[-1][2]
    st = run.channels["/state"]
    assert np.all(st["airspeed"] < ALPHA_MIN_AIRSPEED)
    assert np.isnan(st["alpha_deg"]).all() and np.isnan(st["beta_deg"]).all()
    if sea != "still":
        assert st["speed"].max() > 0.3  # the waves move it
    for topic, _, _, d in decode_all(path):  # and every message still validates
        if topic == "/state":
            assert "alpha_deg" not in d and "beta_deg" not in d


def test_alpha_is_logged_wherever_the_robot_flies_or_swims_fast(default_glide):
    from flyfish_mj.mcap.schemas import ALPHA_MIN_AIRSPEED

    st = read_run(default_glide[0]).channels["/state"]
    assert np.all(st["airspeed"] >= ALPHA_MIN_AIRSPEED) and np.isfinite(st["alpha_deg"]).all()


def test_still_water_has_no_moving_sea_topic(short_run, tmp_path):
    with open(short_run[0], "rb") as f:
        topics = {c.topic for c in make_reader(f).get_summary().channels.values()}
    assert "/scene/water" not in topics
    sea = tmp_path / "sea.mcap"
    simulate(short_params(**{"waves.kind": "regular", "waves.height": 0.1, "waves.period": 1.5}),
             observers=(McapLogger(sea),))
    assert read_run(sea).counts["/scene/water"] >= 2
