"""Running scenarios to their end: `simulate(params)` for one run, `simulate_many(params_list)`
for many at once, both on the batch engine (sim/engine.py) with each scenario's task driving it
(sim/tasks: glide, float, mission, escape, ...).

A glide runs until shortly after it is back on the water, a float to scenario.duration, a mission
until its last hop has dived for a second, an escape until the CG is back at its start height;
every run ends at scenario.duration at the latest. The result of a run is the same to the last
bit alone or in a batch of any size (tests/scenario/test_engine.py).
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

from ..errors import DivergenceError
from ..params import Params
from .engine import Result, Worlds, prepare_spec, run_batch, run_to_end  # noqa: F401
from .observers import Observer
from .simulation import ENTRY_WINDOW_S, model_for, resolve  # noqa: F401

THREADS = 2  # simulate_many's default: the bench's and the project machine's two cores


def prepare(params: Params):
    """Returns a freshly compiled model of resolved params (see resolve) and an MjData for it."""
    import mujoco

    from .model import compile_spec

    model = compile_spec(prepare_spec(params))
    return model, mujoco.MjData(model)


def simulate(
    params: Params,
    observers: tuple[Observer, ...] = (),
    progress: Any = None,
    raise_on_divergence: bool = False,
    worlds: int = 1,
) -> Result:
    """Returns the Result of running params' scenario (MuJoCo + the fluid loads).

    observers see every control tick; progress, if given, is called with the simulated time. A
    diverging run returns status 'diverged' (or raises DivergenceError). worlds: run it in that
    many worlds of one batch (the same run each: world 0's Result is returned, the observers see
    world 0) — on sim.backend = warp, one MuJoCo Warp batch of that size.
    """
    w = Worlds([params] * worlds, observers=[tuple(observers)] + [()] * (worlds - 1))
    w.progress = progress
    result = run_to_end(w)[0]
    if not observers:  # no one else holds this run's MjData: the next run of its design reuses it
        w.designs[0].give_back(w.data[0])
    if result.status != "ok" and raise_on_divergence:
        raise DivergenceError(result.message)
    return result


def simulate_many(params: Sequence[Params], observers: Sequence[tuple[Observer, ...]] | None = None,
                  threads: int = THREADS, progress: Callable[[int, Result], None] | None = None,
                  chunk: int | None = None) -> list[Result]:
    """Returns the Result of every run of `params`, in order: the runs grouped by scenario into
    batches stepped in lockstep (at most `chunk` worlds each), on `threads` threads. observers:
    one tuple per run (or None); progress(index, result) as each run ends."""
    return run_batch(list(params), observers=observers, threads=threads, chunk=chunk, progress=progress)
