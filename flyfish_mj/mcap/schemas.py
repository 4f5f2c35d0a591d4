"""Schemas of the MCAP log (docs/spec.md §7): Foxglove protobuf descriptors and the JSON channels' fields.

The `foxglove.*` messages are stored with their schema as a serialized FileDescriptorSet
(encoding "protobuf"), so any reader can decode them without the Python package. The JSON
channels (/state, /forces, /sensors, /mujoco/qpos) carry flat numeric fields described by a
JSON Schema (encoding "jsonschema") that Foxglove's Plot panel can plot directly.
"""

from __future__ import annotations

import functools
import json
from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from .. import registry
from ..physics.breakdown import DESCRIPTIONS, MOMENTS, UNITS, VECTORS, logged


def _unit(name: str) -> str:
    """Returns ", <unit>" of a breakdown scalar ("" for a dimensionless one)."""
    return f", {UNITS[name]}" if name in UNITS else ""


# bumped when a channel's meaning changes (2: /scene meshes are GLB, /tf has flyfish_level; 3: the
# level frame is base_link, /scene/forces is drawn in it, /events/list, alpha/beta absent at low
# airspeed, /scene/water only in waves)
FORMAT = "flyfish_mj.mcap/3"
# below this airspeed (m/s) the angle of attack means nothing for the robot: the air's dynamic
# pressure is 1.4 Pa, 2 % of the 61 Pa of the 10 m/s exit, and the flow's direction follows
# whatever moves the robot slowly (a float at rest turns it through +-180 deg; in a Douglas 2 sea
# the orbital motion moves it at up to 0.65 m/s and swings it through +-180 deg too). /state
# leaves out alpha_deg and beta_deg there, the video and the viewer print "-".
ALPHA_MIN_AIRSPEED = 1.5

# Phase codes: the scenarios' registry (flyfish_mj.registry: the built-in tasks' phases keep the
# codes earlier logs carried, a registered task's new phase gets the next free code from 100);
# stable, so plots of phase_code compare across runs. /state.phase carries the task's string
# whatever it is (Foxglove's State Transitions panel plots it); a phase no task declared is logged
# with phase_code -1. Every log stores the table it used (metadata "phase_codes").
PHASE_CODES = registry.PHASE_CODES

# /state: (field, unit or meaning). World frame z up; body x forward, y left, z up.
STATE_FIELDS: tuple[tuple[str, str], ...] = (
    ("t", "simulated time, s"),
    ("x", "root-body origin (design CG) world x, m"), ("y", "world y, m"), ("z", "world z (height above still water), m"),
    ("vx", "world velocity x, m/s"), ("vy", "world velocity y, m/s"), ("vz", "world velocity z, m/s"),
    ("speed", "|v|, m/s"),
    ("airspeed", "speed relative to the air (wind included), m/s"),
    ("water_speed", "speed relative to the water, m/s"),
    ("alpha_deg", "angle of attack of the air flow on the body, deg; absent below 1.5 m/s airspeed"),
    ("beta_deg", "sideslip angle of the air flow, deg; absent below 1.5 m/s airspeed"),
    ("roll_deg", "roll, deg (+ right wing down); R = Rz(yaw) Ry(-pitch) Rx(roll)"),
    ("pitch_deg", "pitch, deg (+ nose up)"),
    ("yaw_deg", "yaw, deg (+ nose left)"),
    ("qw", "attitude quaternion w (MuJoCo order w,x,y,z)"), ("qx", "quaternion x"), ("qy", "quaternion y"), ("qz", "quaternion z"),
    ("wing_left_deg", "left wing opening angle k, deg"), ("wing_right_deg", "right wing opening angle k, deg"),
    ("volume_left_ml", "left soft actuator injected volume, mL"), ("volume_right_ml", "right actuator volume, mL"),
    ("pressure_left_kpa", "left soft actuator pressure, kPa"), ("pressure_right_kpa", "right actuator pressure, kPa"),
    ("pelvic_deg", "pelvic-fin servo command, deg"),
    ("throttle", "propeller throttle 0..1"),
    ("phase", "controller phase (string)"),
    ("phase_code", "controller phase code: " + ", ".join(f"{k}={v}" for k, v in PHASE_CODES.items()) + ", other=-1"),
    # then the breakdown's scalars logged on /state (physics/layout.py declares them: log="state")
) + tuple((name, f"{DESCRIPTIONS[name]}{_unit(name)}") for name in logged("state"))
STRING_FIELDS = frozenset({"phase"})
INT_FIELDS = frozenset({"phase_code"})
# left out of a message where they mean nothing (Lichtblick reads no "null" type in a JSON Schema)
OPTIONAL_FIELDS = frozenset({"alpha_deg", "beta_deg"})


def forces_fields() -> tuple[tuple[str, str], ...]:
    """Returns the /forces fields: each breakdown vector as _x, _y, _z and _mag (world frame)."""
    out: list[tuple[str, str]] = [("t", "simulated time, s")]
    for name in VECTORS:
        unit = "N m (about the root-body origin)" if name in MOMENTS else "N"
        for axis in ("x", "y", "z"):
            out.append((f"{name}_{axis}", f"{name} world {axis}, {unit}"))
        out.append((f"{name}_mag", f"|{name}|, {unit}"))
    out += [(name, f"{DESCRIPTIONS[name]}{_unit(name)}") for name in logged("forces")]
    return tuple(out)


FORCES_FIELDS = forces_fields()


SENSOR_UNITS = {  # by MuJoCo sensor type name
    "accelerometer": "m/s^2 (specific force, sensor frame)", "gyro": "rad/s (sensor frame)",
    "framequat": "world orientation of the site", "jointpos": "rad", "framepos": "m, world",
}


def sensor_fields(sensors: list[tuple[str, int, str]]) -> tuple[tuple[str, str], ...]:
    """Returns the /sensors fields for model sensors (name, dim, unit), then depth and pressure."""
    out: list[tuple[str, str]] = [("t", "simulated time, s")]
    for name, dim, unit in sensors:
        axes = ("w", "x", "y", "z") if dim == 4 else ("x", "y", "z") if dim == 3 else tuple(str(i) for i in range(dim))
        if dim == 1:
            out.append((name, unit))
        else:
            out += [(f"{name}_{a}", f"{name} {a}, {unit}") for a in axes]
    out += [("depth_m", "depth of the pressure port below still water (-z), m"),
            ("pressure_pa", "pressure at the port: 101325 Pa + rho_w g depth below the local surface + the waves' "
                            "dynamic pressure (in still water: + rho_w g depth when under water), Pa")]
    return tuple(out)


@functools.lru_cache(maxsize=64)  # bytes of hashable arguments: every log of a model registers the same
def json_schema(title: str, fields: tuple[tuple[str, str], ...]) -> bytes:
    """Returns the JSON Schema (bytes) of a flat channel whose every field but OPTIONAL_FIELDS is required."""
    props: dict[str, Any] = {}
    for name, desc in fields:
        kind = "string" if name in STRING_FIELDS else "integer" if name in INT_FIELDS else "number"
        props[name] = {"type": kind, "description": desc}
    schema = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "type": "object",
        "properties": props,
        "required": [n for n, _ in fields if n not in OPTIONAL_FIELDS],
        "additionalProperties": False,
    }
    return json.dumps(schema, sort_keys=True, separators=(",", ":")).encode()


@functools.lru_cache(maxsize=16)
def qpos_schema(nq: int) -> bytes:
    """Returns the JSON Schema of /mujoco/qpos: t (s) and the nq generalized positions."""
    schema = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "flyfish_mj.Qpos",
        "type": "object",
        "properties": {
            "t": {"type": "number", "description": "simulated time, s"},
            "qpos": {"type": "array", "items": {"type": "number"}, "minItems": nq, "maxItems": nq,
                     "description": "MuJoCo qpos (free joint: x y z qw qx qy qz, then hinges), m and rad"},
        },
        "required": ["t", "qpos"],
        "additionalProperties": False,
    }
    return json.dumps(schema, sort_keys=True, separators=(",", ":")).encode()


def proto_channels(waves: bool = False) -> tuple[tuple[str, Any], ...]:
    """Returns the protobuf channels of a run, in the order they are registered: (topic, message
    class); /scene/water (the moving sea) only for a run in waves."""
    from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
    from foxglove_schemas_protobuf.Log_pb2 import Log
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

    # force arrows on their own topic: after a seek Foxglove keeps the last message per topic,
    # so the meshes (once, on /scene) stay drawn; the moving water surface on its own topic too
    water = (("/scene/water", SceneUpdate),) if waves else ()
    return (("/tf", FrameTransforms), ("/scene", SceneUpdate), ("/scene/forces", SceneUpdate)) + water + (
        ("/events", Log),)


def json_channels(sensor_fields: tuple[tuple[str, str], ...], nq: int) -> tuple[tuple[str, str, bytes], ...]:
    """Returns the JSON channels of a run, in the order they are registered: (topic, schema name,
    JSON Schema bytes); sensor_fields from sensor_fields(), nq the model's."""
    from .events import LIST_SCHEMA, LIST_TOPIC

    return (
        ("/state", "flyfish_mj.State", json_schema("flyfish_mj.State", STATE_FIELDS)),
        ("/forces", "flyfish_mj.Forces", json_schema("flyfish_mj.Forces", FORCES_FIELDS)),
        ("/sensors", "flyfish_mj.Sensors", json_schema("flyfish_mj.Sensors", sensor_fields)),
        ("/mujoco/qpos", "flyfish_mj.Qpos", qpos_schema(nq)),
        (LIST_TOPIC, "flyfish_mj.EventList", LIST_SCHEMA),
    )


@functools.lru_cache(maxsize=32)
def file_descriptor_set(message_class: Any) -> bytes:
    """Returns the serialized FileDescriptorSet of a protobuf message class and its imports (kept:
    a class's descriptors do not change, and every log registers the same few)."""
    fds = descriptor_pb2.FileDescriptorSet()
    seen: set[str] = set()

    def add(fd: Any) -> None:
        if fd.name in seen:
            return
        seen.add(fd.name)
        for dep in fd.dependencies:
            add(dep)
        fd.CopyToProto(fds.file.add())

    add(message_class.DESCRIPTOR.file)
    return fds.SerializeToString()


def message_class_from_schema(name: str, data: bytes) -> Any:
    """Returns a protobuf message class for `name` built only from a stored FileDescriptorSet."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(data)
    pool = descriptor_pool.DescriptorPool()
    for fd in fds.file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))
