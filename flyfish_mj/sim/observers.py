"""What observers of a run (MCAP logger, video recorder, ...) see, and how they are called.

Observers see the run at every control tick (sim.control_period), after MuJoCo has brought
MjData in sync with the new state (mj_forward: kinematics, sensors and the fluid loads, whose
breakdown is `Run.loads`); the run does that anyway for its controller and metrics, so watching
costs nothing extra and never changes the trajectory. Observers that decimate (the logger, a
30 fps video) sample ticks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import mujoco

from ..params import Params
from ..physics import breakdown as bd
from .callback import FluidCallback
from .controllers import Controller
from .model import Indices, place_rays

if TYPE_CHECKING:  # pragma: no cover
    from .simulation import Result


class Observer(Protocol):
    """Receives a run as it happens (MCAP logger, video recorder, ...). An observer that acts
    only at some ticks may also define ticks_to_next(step) -> int: how many ticks after tick
    `step` it next acts (its step() at the ticks between does nothing, so they may be skipped)."""

    def start(self, run: "Run") -> None: ...
    def step(self, run: "Run") -> None: ...
    def event(self, run: "Run", t: float, name: str, text: str) -> None: ...
    def finish(self, run: "Run", result: "Result") -> None: ...


@dataclass
class Run:
    """Live state of a run, as observers see it: `data` and `loads` describe the state at `t`
    (a control tick, brought in sync by mj_forward)."""

    params: Params
    spec: mujoco.MjSpec  # compiled: every parameter applied (MCAP attaches its MJCF)
    model: mujoco.MjModel
    ix: Indices
    controller: Controller
    data: mujoco.MjData
    callback: FluidCallback
    t: float = 0.0
    step: int = 0  # control ticks so far

    def place_rays(self) -> None:
        """Puts the fan's drawn rays (mocap bodies, drawing only) where the arms' angles of the
        state at t say (sim.model.place_rays): an observer that draws or logs their poses calls it
        at the ticks it uses (the MCAP logger, the live stream, the viewer; the renderer itself)."""
        place_rays(self.model, self.data, self.ix)

    @property
    def sim_data(self) -> mujoco.MjData:
        """Returns the run's MjData (the same as data: it is in sync at every tick)."""
        return self.data

    @property
    def loads(self):
        """Returns the load breakdown (physics.breakdown) of the state at t."""
        return self.callback.loads(self.data)

    @property
    def breakdown(self) -> dict[str, Any]:
        """Returns the load breakdown of the state at t by name (world-frame vectors)."""
        return bd.as_dict(self.loads)


class Observers:
    """Calls a run's observers; on an exception it closes those that have a close()."""

    def __init__(self, observers: tuple[Observer, ...]):
        self.observers = observers
        self._sent = 0  # controller events passed on so far

    def start(self, run: Run) -> None:
        """Calls start on every observer."""
        for ob in self.observers:
            ob.start(run)

    def ticks_to_next(self, step: int, events: list) -> int:
        """Returns how many ticks after tick `step` (the run's ticks so far) the observers next
        need to see one: 1 while events wait to be passed on (they go out after the next tick's
        step, as at every tick), else the least of their ticks_to_next(step) (an observer
        without it sees every tick: 1). The batch engine's quiet ticks skip the rest (at those
        ticks the observers' step would do nothing)."""
        if self._sent < len(events):
            return 1
        n = 1 << 30
        for ob in self.observers:
            f = getattr(ob, "ticks_to_next", None)
            n = min(n, 1 if f is None else max(1, int(f(step))))
        return n

    def step(self, run: Run) -> None:
        """Calls step on every observer, then passes on the controller's new events."""
        for ob in self.observers:
            ob.step(run)
        self.events(run)

    def events(self, run: Run) -> None:
        """Passes on the controller's events not yet sent, in order."""
        events = run.controller.events
        while self._sent < len(events):
            te, name, text = events[self._sent]
            for ob in self.observers:
                ob.event(run, te, name, text)
            self._sent += 1

    def finish(self, run: Run, result: "Result") -> None:
        """Passes on the last events, then calls finish on every observer."""
        self.events(run)
        for ob in self.observers:
            ob.finish(run, result)

    def close(self) -> None:
        """Lets every observer release its resources now (it leaves a complete file or none)."""
        for ob in self.observers:
            close = getattr(ob, "close", None)
            if close is not None:
                try:
                    close()
                except Exception:  # noqa: BLE001 - the original exception matters more
                    pass
