"""What `Simulation.observation()` returns: every key with its unit, shape and meaning (the README's
table is this one, `tests/control/test_api.py` holds both to the code), and the depth it reports."""

from __future__ import annotations

# (key, unit, shape, what): what the robot's sensors give (observation(full=False)) ...
SENSOR_KEYS = (
    ("t", "s", "float", "simulated time since the start"),
    ("accelerometer", "m/s²", "(3,)", "IMU specific force, body frame (MuJoCo accelerometer at the IMU site)"),
    ("gyro", "rad/s", "(3,)", "IMU angular rate, body frame"),
    ("orientation", "-", "(4,)", "IMU attitude quaternion w, x, y, z (world from body)"),
    ("depth_m", "m", "float", "depth of the pressure port below still water (z = 0); 0 above it, in the air"),
    ("pressure_pa", "Pa", "float", "absolute pressure at the port: 101325 + hydrostatic below the local surface "
                                   "+ the waves' dynamic pressure"),
    ("wing_volume_ml", "mL", "(2,)", "liquid in the left, right wing actuator (the syringes' position)"),
)
# ... and, with full=True (the default), the simulator's state, which the robot cannot measure
STATE_KEYS = (
    ("cg", "m", "(3,)", "centre of mass of the whole robot, world (z up, 0 = still water)"),
    ("velocity", "m/s", "(3,)", "root body's linear velocity, world frame"),
    ("angular_velocity", "rad/s", "(3,)", "root body's angular velocity, body frame"),
    ("quaternion", "-", "(4,)", "root body's attitude w, x, y, z (MuJoCo's qpos order)"),
    ("wing_angle", "rad", "(2,)", "left, right wing hinge opening (0 folded … π/2 open)"),
    ("pelvic_angle", "rad", "(2,)", "left, right pelvic fin deflection (+ pitches the nose up)"),
    ("alpha", "rad", "float", "angle of attack of the air flow on the body"),
    ("airspeed", "m/s", "float", "speed relative to the air (wind included)"),
    ("wet_fraction", "-", "float", "wetted share of the hull, 0 … 1"),
    ("clearance", "m", "float", "height of the robot's lowest point above the local surface (< 0: in the water)"),
)


def port_depth(z_port: float) -> float:
    """Returns depth_m: the pressure port's depth below still water (m), 0 above it."""
    return -z_port if z_port < 0.0 else 0.0


def markdown_table() -> str:
    """Returns the keys as the README's Markdown table."""
    rows = ["| key | unit | shape | what |", "|---|---|---|---|"]
    for part, keys in (("", SENSOR_KEYS), (" (full)", STATE_KEYS)):
        rows += [f"| `{k}`{part} | {u} | {s} | {w} |" for k, u, s, w in keys]
    return "\n".join(rows)
