"""`initial_state` for rigs and checks that step one model themselves (each scenario's task, sim/tasks,
builds its start state), and the helpers the start states share (sim/start.py: the pitch quaternion,
the wings, the sea under a point and the wave phase a glide starts on, the mission's neutral ballast)."""

from __future__ import annotations

import mujoco

from ..errors import ConfigError
from ..params import Params
from ..physics import layout as L
from .controllers import Controller, make_controller
from .model import Indices
from .start import (PHASE_SEARCH_POINTS, neutral_ballast_ml, quat_pitch, set_wings, surface_at,  # noqa: F401
                    wave_phase_point)


def initial_state(model: mujoco.MjModel, data: mujoco.MjData, params: Params, ix: Indices, constants=None) -> Controller:
    """Sets data to the scenario's start state (its task's: sim/tasks) and returns a one-run
    controller of it (constants: the run's fluid constants, physics.constants; the float needs
    them for its equilibrium). For rigs and checks that step one model themselves; runs go
    through the batch engine (sim/engine.py)."""
    from .tasks.floating import float_start
    from .tasks.glide import glide_start
    from .tasks.mission import mission_start

    sc = params.scenario
    if constants is None:
        from .callback import loads_for_model

        constants = loads_for_model(params, model)
    if sc.kind in ("glide", "escape"):
        where = glide_start(model, data, ix, constants, sc.discharge_angle, sc.speed, sc.wing_angle, sc.wave_phase)
        ctl = make_controller(params, ix, sc.wing_angle)
        ctl.phase = "glide"
        ctl.event(0.0, "exit", f"paper-mode exit at {sc.discharge_angle:g} deg, {sc.speed:g} m/s{where}")
    elif sc.kind == "float":
        float_start(model, data, ix, constants, params)
        ctl = make_controller(params, ix, 0.0)
        ctl.phase = "water"
    elif sc.kind == "mission":
        mission_start(model, data, ix, sc.start_depth)
        ctl = make_controller(params, ix, 0.0)
        ctl.phase = "accelerate"
        ctl.throttle = sc.throttle
        ctl.event(0.0, "start", f"submerged at {sc.start_depth:g} m, motor on")
    else:
        raise ConfigError(f"initial_state knows the built-in scenarios (glide, escape, float, mission), not "
                          f"{sc.kind!r}: run it through the batch engine (sim/engine.py)")
    if int(constants[L.C_WAVE_N]) > 0 and constants[L.C_WAVE_AMAX] > 0.0:
        ctl.sea = constants  # (a sea of zero height: nothing to time the exits to)
    mujoco.mj_forward(model, data)
    return ctl
