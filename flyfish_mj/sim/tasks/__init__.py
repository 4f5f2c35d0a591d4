"""Scenarios as tasks: one class per scenario, one module each, run by the batch engine.

A task is dm_control's Task in batch form: every method works on all the worlds of a batch at
once (sim/engine.py's Worlds: numpy arrays of the synchronised state, one row per world; `sel`
a bool mask of the worlds concerned), so a batch of N runs costs one call per tick, not N:

    configure(w, i)      what the task reads of world i's parameters (its arrays' row i)
    initialize(w, i)     the start state of world i (its MjData; once per run, plain Python)
    started(w, sel)      what the task follows from the start state (metrics' origin, ...)
    before_tick(w, sel)  the scenario's own schedule: the commands for the next tick (the autopilot;
                         the control API and the environments command instead)
    ends(w, sel)         the worlds whose scenario is over (the autopilot's end)
    after_tick(w, sel)   metrics, phases and events of the new state (always)
    metrics(w, i)        world i's metrics when it finishes

and it declares what the rest of the package reads without running it (flyfish_mj.registry):
its kind (scenario.kind), the scenario keys it reads, its phases (the MCAP phase codes) and
metric keys. `register` puts a task class in the registry; the built-in tasks (glide, float,
mission, escape) are the modules of this package, and installed packages add theirs through the
entry-point group "flyfish_mj.tasks". Adding a scenario is one new module that defines and
registers its task (tests/scenario/drop_task.py is one).

Arrays in, arrays out: a task reads the batch's arrays and writes its own and the actuators'
(w.act), nothing else, so the same task runs on any engine that fills those arrays (the GPU
port, docs/architecture.md).
"""

from __future__ import annotations

import importlib
from typing import ClassVar

import numpy as np

from ... import registry
from ...errors import ConfigError
from ...params import Params

METRIC_KEYS = (
    "glide_distance_m", "apex_height_m", "flight_time_s", "touchdown_distance_m",
    "post_apex_distance_m", "max_aoa_deg", "exit_speed_mps",
)
# the first water entry's peak loads (sim.engine.ENTRY_PEAK_METRICS): metrics of a glide and a mission
ENTRY_PEAK_KEYS = ("entry_peak_force_n", "entry_peak_water_load_n", "entry_peak_accel_mps2")


class Task:
    """Base of the scenarios' tasks (see the module docstring); subclasses set the ClassVars."""

    kind: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    reads: ClassVar[tuple[str, ...]] = ("ground_effect", "duration")
    ignores_why: ClassVar[dict[str, str]] = {}
    phases: ClassVar[tuple[str, ...]] = ()
    metric_keys: ClassVar[tuple[str, ...]] = METRIC_KEYS
    reentry_phase: ClassVar[bool] = False  # the entry watch enters the "re-entry" phase (every hop's contact)
    entry_peak_metrics: ClassVar[bool] = False  # the first entry's peaks join the metrics (ENTRY_PEAK_KEYS)
    # the per-tick work the engine's compiled quiet ticks (sim/quiet.py) know for this class ("none",
    # "glide", "escape": sim.engine.QUIET_CODES); None: every tick of the task in numpy (a new task)
    quiet: ClassVar[str | None] = None

    def __init__(self, w):
        self.n = w.n

    def configure(self, w, i: int) -> None:
        """Reads what the task needs of world i's parameters (w.params[i]): at the batch's start
        and whenever the world gets new ones (an environment's randomised episode)."""

    @classmethod
    def resolve(cls, params: Params) -> Params:
        """Returns params with the values the scenario implies filled in (the mission's ballast)."""
        return params

    def initialize(self, w, i: int) -> None:
        """Sets world i's MjData to the scenario's start state (ending with mj_forward), its
        actuators and its first phase and events."""
        raise NotImplementedError

    def started(self, w, sel: np.ndarray) -> None:
        """Follows the start state of worlds sel (synchronised, gathered)."""

    def before_tick(self, w, sel: np.ndarray) -> None:
        """Commands worlds sel for the next tick: the scenario's schedule."""

    def ends(self, w, sel: np.ndarray) -> np.ndarray:
        """Returns which of worlds sel have ended by the scenario's own rule (before their next tick)."""
        return np.zeros(w.n, bool)

    def after_tick(self, w, sel: np.ndarray) -> None:
        """Follows the new synchronised state of worlds sel: metrics, phases, events."""

    def metrics(self, w, i: int) -> dict[str, float | None]:
        """Returns world i's metrics at its end."""
        return {k: None for k in self.metric_keys}

    def metrics_after_reset(self, w, i: int, metrics: dict) -> dict:
        """Returns the metrics of a run MuJoCo reset (a bad state): by default those up to the
        last good tick."""
        return metrics


def register(cls: type[Task]) -> type[Task]:
    """Registers a task class under its kind (a class decorator); returns it."""
    if not (isinstance(cls, type) and issubclass(cls, Task)) or not cls.kind:
        raise ValueError(f"register takes a Task subclass with a kind, got {cls!r}")
    registry.register(registry.ScenarioInfo(cls.kind, cls.summary, tuple(cls.reads), tuple(cls.phases),
                                            tuple(cls.metric_keys), cls, dict(cls.ignores_why)))
    return cls


def get(kind: str) -> type[Task]:
    """Returns the task class of a scenario kind; raises ConfigError naming the known ones."""
    try:
        return registry.info(kind).task
    except KeyError:
        raise ConfigError(f"unknown scenario kind {kind!r}; choose one of: {', '.join(registry.kinds())}") from None


def phase_code(name: str) -> int:
    """Returns a phase's code (flyfish_mj.registry)."""
    return registry.phase_code(name)


def phase_name(code: int) -> str:
    """Returns the phase of a code."""
    return registry.phase_name(code)


BUILTIN = ("glide", "floating", "mission", "escape")


def _load() -> None:
    for name in BUILTIN:
        importlib.import_module(f"{__name__}.{name}")
    try:
        from importlib.metadata import entry_points

        for ep in entry_points(group="flyfish_mj.tasks"):
            ep.load()
    except Exception as exc:  # noqa: BLE001 - a broken plug-in must not break the simulator
        import sys

        print(f"flyfish_mj: a task plug-in (entry point group flyfish_mj.tasks) failed to load: {exc}", file=sys.stderr)


_load()
