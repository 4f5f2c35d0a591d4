"""The one batch runner: many simulate runs on local worker processes or on Dask.

`run_batch(keys, task_of, on_result, ...)` runs every key's Task and calls `on_result(record)`
in the client as each run finishes. A Task is the run's full parameter TOML and what to bring
back (metrics always; the MCAP bytes; the summary and sampled trajectory). The unit of work a
worker (a local process, a Dask task) gets is a chunk of up to BATCH_RUNS tasks, run as one
batch of worlds in lockstep on the batch engine (`run_tasks`: sim/engine.py; each world's result
is the run `simulate` makes alone, to the bit), so the per-tick Python of the controllers,
metrics and checks is paid once per chunk, not once per run. Workers only run simulations and
return records; the client (sweeps, the paper study) writes every file, so remote Dask workers
need no shared file system. Each process runs one batch at a time. A chunk whose worker process
dies is retried run by run's count, MAX_CRASHES times at most per run.
"""

from __future__ import annotations

import contextlib

import math
import os
import threading
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from ..errors import ConfigError
from ..params import Params, from_toml, to_toml

MAX_CRASHES = 3  # a run whose worker process died this many times is recorded as an error
BATCH_RUNS = 16  # runs per chunk at most: one batch of worlds on the engine per worker task
_SIM_LOCK = threading.Lock()  # one simulation per process, even on multi-threaded Dask workers


def _versions() -> dict[str, str]:
    if _VERSIONS:
        return dict(_VERSIONS)
    from importlib.metadata import PackageNotFoundError, version

    import mujoco

    try:
        own = version("flyfish_mj")
    except PackageNotFoundError:  # pragma: no cover
        own = "unknown"
    _VERSIONS.update({"flyfish_mj": own, "mujoco": mujoco.__version__})  # once a process: the metadata scan costs ~1 ms
    return dict(_VERSIONS)


_VERSIONS: dict[str, str] = {}


def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(0.5)
        if os.getppid() != parent:  # the client was killed (SIGKILL): do not linger as an orphan
            os._exit(1)


def _worker_init() -> None:
    """Pool initializer: Ctrl-C is the client's to handle; exit with the client; import the simulator once."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(os.getppid(),), daemon=True).start()
    from ..sim import simulate


def _warm(seconds: float) -> int:
    """Runs a 10 ms glide (first-run set-up cost) and holds the worker so each worker gets one."""
    from ..sim.simulate import simulate

    t0 = time.perf_counter()
    simulate(Params().replace(**{"scenario.duration": 0.01}))
    time.sleep(max(0.0, seconds - (time.perf_counter() - t0)))
    return os.getpid()


def _finite(v: Any) -> Any:
    return None if isinstance(v, float) and not math.isfinite(v) else v


@dataclass(frozen=True)
class Task:
    """One run: its key (a sweep's hash, a study's run id), its full parameter TOML, and what the
    record brings back besides the metrics: the MCAP log at mcap_rate Hz, and with `full` the
    simulate summary and the sampled trajectory (numpy arrays)."""

    key: str
    config: str
    mcap_rate: float | None = None
    full: bool = False


def run_task(task: Task) -> dict[str, Any]:
    """Returns one run's record: key, status (ok/diverged/error), message, metrics, events, wall
    time, host, pid, versions, and "mcap" (bytes), "summary" and "trajectory" as the task asks."""
    import tempfile

    t0 = time.perf_counter()
    record: dict[str, Any] = {"key": task.key, "status": "error", "message": "", "metrics": {}, "events": []}
    extra: dict[str, Any] = {}
    with _SIM_LOCK:
        import mujoco

        # a diverging run's record carries MuJoCo's reason; its printed warning would only garble the bar
        saved = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(lambda msg: None)
        try:
            from ..sim.simulate import simulate

            params = from_toml(task.config)
            if to_toml(params) != task.config:
                raise RuntimeError("this worker's flyfish_mj reads the configuration differently (version mismatch?)")
            if task.mcap_rate is None:
                result = simulate(params)
            else:  # the run's MCAP, written in a private folder and returned as bytes
                from ..mcap.logger import McapLogger

                with tempfile.TemporaryDirectory(prefix="flyfish_batch_") as tmp:
                    logger = McapLogger(Path(tmp) / "run.mcap", rate_hz=task.mcap_rate, handle_signals=False)
                    result = simulate(params, observers=(logger,))
                    extra["mcap"] = (Path(tmp) / "run.mcap").read_bytes()
            summary = result.summary()
            if task.full:
                extra["summary"] = dict(summary)
                extra["trajectory"] = result.trajectory
            record["status"] = summary.pop("status")
            record["message"] = summary.pop("message", "")
            record["events"] = summary.pop("events", [])
            summary.pop("wall_time_s", None)  # measured below, around the whole task
            record["metrics"] = {k: _finite(v) for k, v in summary.items()}
        except Exception as exc:  # noqa: BLE001 - a failing run is recorded and the batch goes on
            record.update(status="error", message=f"{type(exc).__name__}: {exc}", metrics={}, events=[])
            extra = {"summary": {"status": "error", "message": record["message"], "events": []}} if task.full else {}
        finally:
            mujoco.set_mju_user_warning(saved)
    record.update(wall_time_s=round(time.perf_counter() - t0, 4), host=_HOST[0] if _HOST else _host(), pid=os.getpid(),
                  versions=_versions())
    record.update(extra)
    return record


def run_tasks(tasks: list[Task]) -> list[dict[str, Any]]:
    """Returns the records of tasks (run_task's, in order), the runs stepped as one batch of worlds
    on the batch engine (sim/simulate.simulate_many, this thread). A batch that cannot start (a
    bad configuration among its runs) is run task by task, so each run gets its own record."""
    import tempfile

    if len(tasks) <= 1:
        return [run_task(t) for t in tasks]
    t0 = time.perf_counter()
    with _SIM_LOCK:
        import mujoco

        saved = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(lambda msg: None)
        try:
            from ..sim.simulate import simulate_many

            params = []
            for task in tasks:
                p = from_toml(task.config)
                if to_toml(p) != task.config:
                    raise RuntimeError("this worker's flyfish_mj reads the configuration differently (version mismatch?)")
                params.append(p)
            with tempfile.TemporaryDirectory(prefix="flyfish_batch_") as tmp:
                observers, paths = [], []
                for k, task in enumerate(tasks):
                    if task.mcap_rate is None:
                        observers.append(())
                        paths.append(None)
                    else:
                        from ..mcap.logger import McapLogger

                        path = Path(tmp) / f"run{k}.mcap"
                        observers.append((McapLogger(path, rate_hz=task.mcap_rate, handle_signals=False),))
                        paths.append(path)
                results = simulate_many(params, observers=observers, threads=1)
                mcaps = [None if pth is None else pth.read_bytes() for pth in paths]
        except Exception:  # noqa: BLE001 - a run that cannot start: each run on its own records why
            results = None
        finally:
            mujoco.set_mju_user_warning(saved)
    if results is None:
        return [run_task(t) for t in tasks]
    wall = (time.perf_counter() - t0) / len(tasks)  # the batch's time, shared
    out = []
    for task, result, mcap in zip(tasks, results, mcaps):
        summary = result.summary()
        extra: dict[str, Any] = {}
        if mcap is not None:
            extra["mcap"] = mcap
        if task.full:
            extra["summary"] = dict(summary)
            extra["trajectory"] = result.trajectory
        record: dict[str, Any] = {"key": task.key, "status": summary.pop("status"),
                                  "message": summary.pop("message", ""), "events": summary.pop("events", [])}
        summary.pop("wall_time_s", None)
        record["metrics"] = {k: _finite(v) for k, v in summary.items()}
        record.update(wall_time_s=round(wall, 4), host=_HOST[0] if _HOST else _host(), pid=os.getpid(),
                      versions=_versions())
        record.update(extra)
        out.append(record)
    return out


def chunk_size(n: int, workers: int) -> int:
    """Returns the runs per worker task for n runs on `workers` workers: at least two chunks a
    worker (the last ones balance), BATCH_RUNS at most."""
    return max(1, min(BATCH_RUNS, math.ceil(n / (2 * max(1, workers)))))


_HOST: list[str] = []


def _host() -> str:
    import socket

    _HOST.append(socket.gethostname())
    return _HOST[0]


def _crash_record(task: Task, message: str) -> dict[str, Any]:
    record = {"key": task.key, "status": "error", "message": message, "metrics": {}, "events": [], "wall_time_s": None}
    if task.full:
        record["summary"] = {"status": "error", "message": message, "events": []}
    return record


def run_batch(keys: list[str], task_of: Callable[[str], Task], on_result: Callable[[dict[str, Any]], None], *,
              workers: int, backend: str = "local", address: str | None = None, client=None) -> float:
    """Runs task_of(key) for every key on `backend` ("local": a pool of `workers` processes;
    "dask": the given client, the scheduler at `address` or a new LocalCluster of `workers`),
    calling on_result(record) in this process as each finishes; returns the seconds spent after
    start-up. Tasks are built on demand, so a big batch holds only its keys."""
    if backend == "dask":
        return _run_dask(keys, task_of, workers, on_result, address, client)
    if backend != "local":
        raise ConfigError(f"unknown batch backend {backend!r}; choose local or dask")
    return _run_local(keys, task_of, workers, on_result)


# --------------------------------------------------------------------------- backends

_SHARED: dict[str, Any] = {}  # while a shared_pool block is open: its worker count and pool


@contextlib.contextmanager
def shared_pool(workers: int):
    """Keeps one local pool of `workers` processes for every run_batch(workers=workers) in the
    block (a study of several batches starts its workers once); a pool that breaks is replaced."""
    if _SHARED:
        raise RuntimeError("shared_pool blocks do not nest")
    _SHARED.update(workers=workers, pool=None)
    try:
        yield
    finally:
        pool = _SHARED.get("pool")
        _SHARED.clear()
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)


def _run_local(keys: list[str], task_of: Callable, workers: int, on_result: Callable) -> float:
    """Runs the keys' tasks on a spawn-context process pool (the shared_pool's, if one is open for
    this many workers); returns seconds spent after start-up."""
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    queue, crashes, elapsed = deque(keys), {}, 0.0
    shared = _SHARED.get("workers") == workers
    size = chunk_size(len(keys), workers)
    while queue:
        n = workers if shared else min(workers, len(queue))
        ex = _SHARED.get("pool") if shared else None
        if ex is None:
            ex = ProcessPoolExecutor(max_workers=n, mp_context=mp.get_context("spawn"), initializer=_worker_init)
            if shared:
                _SHARED["pool"] = ex
        clean = broken = False
        try:
            t0 = time.perf_counter()
            inflight: dict[Any, list[str]] = {}
            lost: list[str] = []
            while (queue or inflight) and not broken:
                while queue and len(inflight) < 2 * n:
                    chunk = [queue[k] for k in range(min(size, len(queue)))]
                    try:
                        inflight[ex.submit(run_tasks, [task_of(h) for h in chunk])] = chunk
                    except BrokenProcessPool:
                        broken = True
                        break
                    for _ in chunk:
                        queue.popleft()
                done, _ = wait(inflight, return_when=FIRST_COMPLETED)
                for f in done:
                    chunk = inflight.pop(f)
                    try:
                        recs = f.result()
                    except BrokenProcessPool:
                        lost += chunk
                        broken = True
                        continue
                    for rec in recs:
                        on_result(rec)
            for chunk in inflight.values():  # a broken pool loses every run in flight
                lost += chunk
            for h in lost:
                crashes[h] = crashes.get(h, 0) + 1
                if crashes[h] >= MAX_CRASHES:
                    on_result(_crash_record(task_of(h), f"the worker process died {MAX_CRASHES} times running it "
                                                         "(crash or out of memory)"))
                else:
                    queue.appendleft(h)
            elapsed += time.perf_counter() - t0
            clean = True
        finally:
            if shared and clean and not broken:
                pass  # the shared pool stays for the block's next batch
            else:
                if shared:
                    _SHARED["pool"] = None
                ex.shutdown(wait=clean, cancel_futures=True)
                if not clean:  # Ctrl-C or an error here: stop the workers we started now
                    for proc in list((getattr(ex, "_processes", None) or {}).values()):
                        proc.terminate()
    return elapsed


def _dask_client(address: str | None, workers: int):
    """Returns (client, cluster or None): connected to address, or to a new LocalCluster of `workers` processes."""
    import logging

    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError("--backend dask needs Dask distributed: pip install 'dask[distributed]'") from None
    cluster = None
    try:
        if address:
            return Client(address, timeout="20s"), None
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR)
        return Client(cluster), cluster
    except (OSError, TimeoutError) as exc:
        if cluster is not None:
            cluster.close()
        raise ConfigError(f"cannot reach the Dask scheduler at {address or 'a new LocalCluster'}: {exc}") from None


def _run_dask(keys: list[str], task_of: Callable, workers: int, on_result: Callable, address: str | None,
              client=None) -> float:
    """Runs the keys' tasks on Dask distributed (the given client, else one from _dask_client); returns
    seconds. The client is closed at the end."""
    import uuid

    from distributed import as_completed

    cluster = None
    if client is None:
        client, cluster = _dask_client(address, workers)
    try:
        t0 = time.perf_counter()
        queue, owner, tag = deque(keys), {}, uuid.uuid4().hex[:8]
        slots = max(workers, sum(client.nthreads().values()))
        window = 2 * slots
        size = chunk_size(len(keys), slots)
        ac = as_completed()

        def submit() -> None:  # a Dask task is a batch: a chunk of runs on the batch engine
            chunk = [queue.popleft() for _ in range(min(size, len(queue)))]
            fut = client.submit(run_tasks, [task_of(h) for h in chunk], key=f"flyfish-batch-{chunk[0]}-{tag}",
                                pure=False)
            owner[fut.key] = chunk
            ac.add(fut)

        for _ in range(window):
            if queue:
                submit()
        for fut in ac:
            chunk = owner.pop(fut.key)
            try:
                recs = fut.result()
            except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: record it, go on
                recs = [_crash_record(task_of(h), f"dask: {type(exc).__name__}: {exc}") for h in chunk]
            fut.release()
            for rec in recs:
                on_result(rec)
            if queue:
                submit()
        return time.perf_counter() - t0
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# --------------------------------------------------------------------------- the output folder
