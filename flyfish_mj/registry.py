"""The scenarios' registry: every kind of run the simulator knows, in one place.

A scenario is a task (sim/tasks: one module each, dm_control's Task as the model): it builds its
start state, commands the robot every control tick, follows its metrics and events and says when
it ends. Each task registers here what the rest of the package reads without importing the
simulator — the CLI's --scenario choices, params' scenario.kind values and the scenario keys
each kind reads (params.inert refuses the others), the MCAP log's phase codes, the envs' tasks:

    ScenarioInfo(kind, summary, reads, phases, metrics, task)

Phase codes are stable: the built-in phases keep the codes below (the MCAP logs of earlier runs
read the same), a task's new phase gets the next free code when it registers (100 on), and
every MCAP log stores the table it used (metadata "phase_codes").

This module is the package's bottom layer (like params and errors): it imports nothing from
flyfish_mj; the tasks register themselves when flyfish_mj.sim.tasks is imported (flyfish_mj's
__init__ does), and any installed package can add tasks through the entry-point group
"flyfish_mj.tasks" (each entry a module that registers its tasks when imported).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

SCENARIO_KEYS = ("discharge_angle", "speed", "wing_angle", "ground_effect", "fold_at_apex", "fold_time", "duration",
                 "start_depth", "hops", "throttle", "wave_phase", "exit_on_crest")
# The phases and event names of the built-in tasks, with the codes the MCAP logs have carried since
# before the registry ("exit", "apex", "fold" and "glide_end" are event names that earlier logs
# coded too); descent, folded and landing were logged as -1 before they got codes here.
BUILTIN_PHASE_CODES = {
    "water": 0, "accelerate": 1, "climb": 2, "exit": 3, "glide": 4, "apex": 5, "re-entry": 6, "dive": 7,
    "fold": 8, "glide_end": 9, "under water": 10, "wait": 11, "descent": 12, "folded": 13, "landing": 14,
}
FIRST_NEW_CODE = 100


@dataclass(frozen=True)
class ScenarioInfo:
    """What a registered task declares: its kind (scenario.kind), a one-line summary, the
    scenario.* keys it reads (with why the others do nothing), its phases and metric keys, and
    the task class itself (sim.tasks.Task)."""

    kind: str
    summary: str
    reads: tuple[str, ...]
    phases: tuple[str, ...]
    metrics: tuple[str, ...]
    task: Any = field(default=None, compare=False)
    ignores_why: dict[str, str] = field(default_factory=dict, compare=False)  # key -> why it has no effect

    def why_inert(self, key: str) -> str:
        """Returns why scenario.key has no effect in this kind."""
        return self.ignores_why.get(key, f"scenario.kind is '{self.kind}': it does not read scenario.{key}")


_LOCK = threading.Lock()
_KINDS: dict[str, ScenarioInfo] = {}
PHASE_CODES: dict[str, int] = dict(BUILTIN_PHASE_CODES)  # name -> code (grows as tasks register)
_NAMES: dict[int, str] = {v: k for k, v in BUILTIN_PHASE_CODES.items()}


def register(info: ScenarioInfo) -> ScenarioInfo:
    """Registers a scenario (a second registration of the same task class replaces the first;
    another class under a taken kind is an error). Returns info."""
    if not info.kind or not info.kind.replace("_", "").isalnum() or info.kind != info.kind.lower():
        raise ValueError(f"a scenario kind is a lower-case name (letters, digits, _), got {info.kind!r}")
    bad = [k for k in info.reads if k not in SCENARIO_KEYS]
    if bad:
        raise ValueError(f"scenario {info.kind!r} reads unknown scenario keys {bad}; known: {', '.join(SCENARIO_KEYS)}")
    with _LOCK:
        old = _KINDS.get(info.kind)
        if old is not None and old.task is not None and info.task is not None and \
                f"{old.task.__module__}.{old.task.__qualname__}" != f"{info.task.__module__}.{info.task.__qualname__}":
            raise ValueError(f"scenario kind {info.kind!r} is taken by {old.task.__module__}.{old.task.__qualname__}")
        _KINDS[info.kind] = info
        for name in info.phases:
            if name not in PHASE_CODES:
                code = max(FIRST_NEW_CODE - 1, max(PHASE_CODES.values())) + 1
                PHASE_CODES[name] = code
                _NAMES[code] = name
    return info


def kinds() -> tuple[str, ...]:
    """Returns every registered scenario kind, in registration order."""
    with _LOCK:
        return tuple(_KINDS)


def info(kind: str) -> ScenarioInfo:
    """Returns the ScenarioInfo of a kind; raises KeyError naming the known kinds."""
    with _LOCK:
        hit = _KINDS.get(kind)
        if hit is None:
            raise KeyError(f"unknown scenario kind {kind!r}; known: {', '.join(_KINDS) or '(none registered)'}")
        return hit


def phase_code(name: str) -> int:
    """Returns the code of a phase name; a name no task declared gets a new code (>= 1000, for
    this process only)."""
    code = PHASE_CODES.get(name)
    if code is not None:
        return code
    with _LOCK:
        code = PHASE_CODES.get(name)
        if code is None:
            code = max(999, max(PHASE_CODES.values())) + 1
            PHASE_CODES[name] = code
            _NAMES[code] = name
        return code


def phase_name(code: int) -> str:
    """Returns the phase name of a code ('' for none)."""
    return _NAMES.get(code, "")
