"""float: the robot floating at rest at its hydrostatic equilibrium, wings folded, motor off.

Start: the draft and trim where buoyancy equals the weight and acts through the CG
(physics.buoyancy.float_equilibrium on the strip hydrostatics; in waves under the surface at
t = 0 above the CG), not dropped onto the water (a drop would start it bobbing). No schedule; it
runs to scenario.duration. Metrics: the equilibrium it keeps — buoyancy and weight (N), draft
(m: the lowest point below the surface) and pitch (deg) at the end.
"""

from __future__ import annotations

import math

import mujoco

from ...errors import ConfigError
from ...physics import layout as L
from ...physics.buoyancy import float_equilibrium
from ..controllers import pitch_of
from ..model import lowest_point_z, robot_mass
from ..start import quat_pitch, surface_at
from . import METRIC_KEYS, Task, register

FLOAT_INERT = ("discharge_angle", "speed", "wing_angle", "fold_at_apex", "fold_time", "wave_phase",
               "start_depth", "hops", "throttle", "exit_on_crest")


def float_start(model: mujoco.MjModel, data: mujoco.MjData, ix, C, params) -> None:
    """Puts data at the float's hydrostatic equilibrium (module docstring); raises ConfigError
    where the robot cannot float. Does not run mj_forward."""
    mujoco.mj_resetData(model, data)
    q0 = ix.root_qpos
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    b = ix.root_body
    R = data.xmat[b].reshape(3, 3)
    cg = R.T @ (data.subtree_com[b] - data.xpos[b])
    try:
        z, pitch = float_equilibrium(C, float(model.body_subtreemass[b]), tuple(cg), params.environment.gravity)
    except ValueError as exc:
        raise ConfigError(f"float scenario: {exc} (robot.mass, robot.ballast_volume)") from None
    # at that draft below the local surface (in waves: the surface at t = 0 above the CG)
    data.qpos[q0 + 2] = z + (surface_at(C, float(data.qpos[q0]), float(data.qpos[q0 + 1])) or 0.0)
    data.qpos[q0 + 3:q0 + 7] = quat_pitch(pitch)


@register
class Float(Task):
    """The float at rest (module docstring)."""

    kind = "float"
    summary = "floating at rest at its hydrostatic equilibrium, wings folded, motor off"
    reads = ("ground_effect", "duration")
    ignores_why = {k: "scenario.kind is 'float' (at rest, wings folded, motor off)" for k in FLOAT_INERT}
    phases = ("water",)
    metric_keys = METRIC_KEYS + ("buoyancy_n", "weight_n", "draft_m", "pitch_deg")
    quiet = "none"

    def initialize(self, w, i: int) -> None:
        model, data = w.designs[i].model, w.data[i]
        float_start(model, data, w.ix, w.C[i], w.params[i])
        w.act.rest(i, 0.0)
        w.phase[i] = w.code_of("water")
        mujoco.mj_forward(model, data)

    def metrics(self, w, i: int) -> dict:
        m = {k: None for k in METRIC_KEYS}
        env = w.params[i].environment
        model, data = w.designs[i].model, w.data[i]
        m["buoyancy_n"] = env.water_density * env.gravity * float(w.out[i, L.O_VSUB])
        m["weight_n"] = robot_mass(model) * env.gravity
        m["draft_m"] = -lowest_point_z(model, data)
        m["pitch_deg"] = math.degrees(pitch_of(data.xmat[model.body("flyfish").id]))
        return m

    def metrics_after_reset(self, w, i: int, metrics: dict) -> dict:
        return {k: None for k in metrics}  # MuJoCo reset the state: the equilibrium's metrics do not exist
