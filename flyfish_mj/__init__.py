"""flyfish_mj: MuJoCo multiphysics simulator of a flying-fish robot with collapsible wings.

Public API (see README): parameters (`Params`, `load_params`), one run (`simulate`, `Result`),
the fluid loads (`robot_loads`, the per-step kernel) and their MuJoCo callback (`FluidCallback`, `loads_for_model`),
the model (`load_model`, `scene_path`) and errors (`FlyfishError`, `ConfigError`,
`DivergenceError`); the control API (`Simulation`) and the Gymnasium environments, registered
here under `flyfish_mj/` (flyfish_mj.envs). The layers: docs/architecture.md.
"""

__version__ = "0.1.0"

from .errors import ConfigError, DivergenceError, FlyfishError  # noqa: E402
from .video import gl as _gl  # noqa: E402

_gl.prepare_environment()  # before mujoco is imported: it reads MUJOCO_GL then
from .params import Params, load_params  # noqa: E402
from .sim import tasks as _tasks  # noqa: E402,F401  (the scenarios register: params, the CLI and the envs read them)
from .sim.model import load_model, scene_path  # noqa: E402
from .physics.loads import robot_loads  # noqa: E402
from .sim.callback import FluidCallback, loads_for_model  # noqa: E402
from .sim.simulate import Result, simulate  # noqa: E402
from .sim.simulation import Simulation  # noqa: E402
from .envs import register as _register_envs  # noqa: E402

_register_envs()  # flyfish_mj/Glide-v0, Escape-v0, Mission-v0 and their variants (envs/__init__.py; the classes load on first make)

__all__ = [
    "__version__", "ConfigError", "DivergenceError", "FlyfishError", "Params", "load_params", "load_model",
    "scene_path", "FluidCallback", "robot_loads", "loads_for_model", "Result", "simulate",
    "Simulation",
]
