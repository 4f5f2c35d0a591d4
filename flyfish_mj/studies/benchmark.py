"""The `flyfish-mj bench` figures: step cost without the fluid loads, with the compiled (native)
and with the plain-Python kernel, in air and under water; the cost of waves (a sea state against
still water, the same rounds); the glide's real-time factor; glides a second on 1 and 2 local
workers; the kernel's compile time, cold and from the cache; the cost of MCAP logging, rendering
speed.

Every figure is measured in one run on models/scene.xml, with the timings interleaved and the
best of several rounds kept, so ratios stay meaningful on a shared, noisy machine. Step costs and
the CPU real-time factor are this process's CPU time (time.process_time): on a shared machine
wall time also counts the time the process waits for a core, which says nothing about the code;
the wall-clock real-time factor and the pools' glides a second are wall time (what a user waits).
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

import mujoco
import numpy as np

from ..params import Params
from ..sim.callback import FluidCallback, bare_model, loads_for_model
from ..sim.model import indices
from ..sim.scenarios import initial_state
from ..sim.simulate import prepare, resolve, simulate

ROUNDS = 7  # interleaved bare/native/Python rounds; the best of each is kept
GLIDE = {"scenario.kind": "glide", "scenario.discharge_angle": 35.0, "scenario.speed": 10.0}  # the paper's E1 glide


BURST_S = 0.4  # s simulated per burst from the start state: the glide stays in air, the mission under water


def _time_steps(model, data, reset: Callable[[], None], steps: int) -> float:
    """Returns the mean CPU seconds per mj_step over `steps` steps, taken in bursts of BURST_S
    from the reset state (so each figure is of one regime: a longer run would carry the glide
    into the water, where the loads cost more, and the bare robot through it untouched)."""
    burst = max(1, int(round(BURST_S / model.opt.timestep)))
    step = mujoco.mj_step
    total, done = 0.0, 0
    while done < steps:
        n = min(burst, steps - done)
        reset()
        t0 = time.process_time()
        for _ in range(n):
            step(model, data)
        total += time.process_time() - t0
        done += n
    return total / steps


def _start_state(params: Params):
    """Returns (resolved params, model, data, a copy of data, the fluid constants) at the
    scenario's start state, the controls of its first tick applied."""
    params = resolve(params)
    model, data = prepare(params)
    ctl = initial_state(model, data, params, indices(model))
    ctl.apply(model, data, model.opt.timestep)
    snapshot = mujoco.MjData(model)
    mujoco.mj_copyData(snapshot, model, data)
    return params, model, data, snapshot, loads_for_model(params, model)


def step_costs(params: Params, steps: int) -> dict[str, float]:
    """Returns the step cost (us, CPU) over the first BURST_S of the scenario (repeated from its
    start state) bare, with the native and with the Python kernel, and the two overhead ratios
    (with / bare)."""
    params, model, data, snapshot, loads = _start_state(params)

    def reset() -> None:
        mujoco.mj_copyData(data, model, snapshot)

    bare, nat, py = [], [], []
    py_steps = max(100, steps // 4)  # the Python kernel is ~5x a bare step: fewer steps, the same time
    # the bare figure: the same model unmarked, which the installed hook leaves to MuJoCo alone (its
    # check that the model is not its own included, as any other model in the process pays it)
    unmarked = bare_model(model)
    for _ in range(ROUNDS):
        bare.append(_time_steps(unmarked, data, reset, steps))
        with FluidCallback(model, data, loads, kernel="native"):
            nat.append(_time_steps(model, data, reset, steps))
        with FluidCallback(model, data, loads, kernel="python"):
            py.append(_time_steps(model, data, reset, py_steps))
    b, c, p = min(bare), min(nat), min(py)
    return {"bare_step_us": b * 1e6, "callback_step_us": c * 1e6, "python_callback_step_us": p * 1e6,
            "callback_overhead_ratio": c / b, "python_callback_overhead_ratio": p / b}


def glide_speed(params: Params, runs: int = 20, rounds: int = 3) -> dict[str, float]:
    """Returns the glide's real-time factor (simulated s per CPU s and per wall s, best round of
    `runs` glides) and its cost in ms."""
    simulate(params)  # warm: the kernel loaded, the model compiled and cached
    sim_t = cpu = wall = math.inf
    for _ in range(rounds):
        c0, w0 = time.process_time(), time.perf_counter()
        for _ in range(runs):
            res = simulate(params)
        cpu = min(cpu, (time.process_time() - c0) / runs)
        wall = min(wall, (time.perf_counter() - w0) / runs)
        sim_t = float(res.trajectory["t"][-1])
    return {"glide_realtime_factor": round(sim_t / cpu, 1), "glide_realtime_factor_wall": round(sim_t / wall, 1),
            "glide_cpu_ms": round(cpu * 1e3, 2), "glide_wall_ms": round(wall * 1e3, 2), "glide_sim_s": round(sim_t, 4)}


_COMPILE_CHILD = """
import json, sys, time
t0 = time.perf_counter()
from flyfish_mj.params import Params
from flyfish_mj.sim.simulate import prepare, resolve
from flyfish_mj.sim import native
model, _ = prepare(resolve(Params()))
t1 = time.perf_counter()
native.compiled()
print(json.dumps({"import_s": t1 - t0, "compile_s": time.perf_counter() - t1}))
"""


def compile_times() -> dict[str, float]:
    """Returns the kernel's compile time in a fresh process: cold (an empty cache folder) and
    from this machine's cache (filled by the cold run if it was empty)."""
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="flyfish_bench_cache_") as td:
        for name, env in (("cold", {"FLYFISH_MJ_CACHE": td}), ("cached", {"FLYFISH_MJ_CACHE": td})):
            p = subprocess.run([sys.executable, "-c", _COMPILE_CHILD], capture_output=True, text=True,
                               env={**os.environ, **env}, timeout=600)
            if p.returncode != 0:
                raise RuntimeError(f"the compile-time child failed: {p.stderr.strip()[-500:]}")
            out[f"compile_s_{name}"] = round(json.loads(p.stdout.strip().splitlines()[-1])["compile_s"], 3)
    return out


def run_bench(params: Params, steps: int = 4000, progress: bool = True, compile_cold: bool = True) -> dict[str, Any]:
    """Returns every benchmark figure (see module docstring)."""
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = None
    out: dict[str, Any] = {
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "cpus": os.cpu_count(),
        "load_1min_at_start": None if load is None else round(load, 2),
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
        "scenario": params.scenario.kind,
    }
    glide = params.replace(**GLIDE)
    stages: list[tuple[str, Callable[[], dict[str, Any]]]] = [
        ("step costs (air)", lambda: {k: round(v, 3) for k, v in step_costs(params, steps).items()}),
        ("step costs (under water)", lambda: {f"{k}_submerged": round(v, 3) for k, v in step_costs(
            params.replace(**{"scenario.kind": "mission"}), steps).items()}),
        ("waves: a sea state against still water", lambda: waves_cost(params, steps)),
        ("glide real-time factor", lambda: glide_speed(glide)),
        ("glides a second, 1 and 2 workers", lambda: sweep_throughput(glide)),
        ("the batch engine against bare MuJoCo, 2 threads", lambda: batch_speed(glide)),
        ("the vector env against Hopper-v5", lambda: vector_env_speed(params)),
        ("MCAP logging", lambda: mcap_logging(params)),
        ("rendering", lambda: rendering(params)),
    ]
    if compile_cold:
        stages.append(("kernel compile, cold and cached (under a minute)", compile_times))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(stages), desc="bench", unit="stage", file=sys.stderr, leave=False)
    for name, fn in stages:
        if bar is not None:
            bar.set_postfix_str(name)
        out.update(fn())
        if bar is not None:
            bar.update()
    if bar is not None:
        bar.close()
    return out


WAVES_SEA_STATE = "douglas2"  # the sea of the waves figures: Hs 0.3 m, 20 components (params.SEA_STATES)


def waves_cost(params: Params, steps: int) -> dict[str, Any]:
    """Returns the cost of the waves, measured in this run: the step cost with the fluid callback
    (the run's kernel, sim.kernel) of the float, whose every strip and fin samples the sea, in still
    water and in the WAVES_SEA_STATE sea (interleaved rounds, best of each), and the wall time of
    the mission (best of 3, interleaved) in both; each as a ratio sea / still."""
    from ..params import sea_state_overrides

    sea_kw = sea_state_overrides(WAVES_SEA_STATE)
    costs = {}
    setups = {}
    for name, kw in (("still", {}), ("sea", sea_kw)):
        p, model, data, snap, loads = _start_state(params.replace(**{"scenario.kind": "float", **kw}))
        setups[name] = (model, data, snap, loads, p.sim.kernel)
        costs[name] = []
    for _ in range(ROUNDS):
        for name, (model, data, snap, loads, kernel) in setups.items():
            with FluidCallback(model, data, loads, kernel=kernel):
                costs[name].append(_time_steps(model, data, lambda: mujoco.mj_copyData(data, model, snap), steps))
    still, sea = min(costs["still"]), min(costs["sea"])
    walls = {"still": [], "sea": []}
    for _ in range(3):
        for name, kw in (("still", {}), ("sea", sea_kw)):
            res = simulate(params.replace(**{"scenario.kind": "mission", **kw}))
            walls[name].append(res.wall_time_s)
    ws, wsea = min(walls["still"]), min(walls["sea"])
    return {"waves_sea_state": WAVES_SEA_STATE, "waves_float_step_us_still": round(still * 1e6, 3),
            "waves_float_step_us_sea": round(sea * 1e6, 3), "waves_step_cost_ratio": round(sea / still, 3),
            "waves_mission_wall_s_still": round(ws, 4), "waves_mission_wall_s_sea": round(wsea, 4),
            "waves_mission_wall_ratio": round(wsea / ws, 3)}


def mcap_logging(params: Params) -> dict[str, Any]:
    """Returns the cost of MCAP logging at the default log rate (flyfish_mj.mcap.rate: 50 Hz):
    best-of-5 interleaved wall times and their ratio (the runs log one design: its MJCF text,
    attached to every log, is made once, as for the runs of one design in reproduce)."""
    from ..mcap.logger import McapLogger
    from ..mcap.rate import default_rate

    plain, logged = [], []
    size = 0
    with tempfile.TemporaryDirectory() as td:
        path = Path(td) / "bench.mcap"
        for _ in range(5):
            t0 = time.perf_counter()
            simulate(params)
            plain.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            simulate(params, observers=(McapLogger(path),))
            logged.append(time.perf_counter() - t0)
            size = path.stat().st_size
    b, m = min(plain), min(logged)
    return {"mcap_log_overhead": round(m / b, 3), "mcap_log_rate_hz": default_rate(params.sim.control_period),
            "mcap_run_s": round(m, 4), "plain_run_s": round(b, 4), "mcap_file_mb": round(size / 1e6, 3)}


def rendering(params: Params, frames: int = 30) -> dict[str, Any]:
    """Returns {"render_fps_640x480": frames/s (overlay and H.264 encoding included), CPU ms a frame, GL};
    None and the reason on a machine without offscreen GL."""
    from ..video.gl import RenderError
    from ..video.mp4 import Mp4Writer
    from ..video.renderer import FrameInfo, SceneRenderer

    model, data = prepare(params)
    ix = indices(model)
    initial_state(model, data, params, ix)
    x0 = float(data.qpos[ix.root_qpos])
    try:
        with tempfile.TemporaryDirectory() as tmp, SceneRenderer(model, 640, 480, "track") as r:
            mujoco.mj_forward(model, data)
            r.render(data)  # warm-up: shader compilation, texture upload
            w0, c0 = time.perf_counter(), time.process_time()
            with Mp4Writer(Path(tmp) / "bench.mp4", 640, 480, 30.0) as w:
                for i in range(frames):
                    data.qpos[ix.root_qpos] = x0 + 0.3 * i
                    data.qpos[ix.wing_qpos[0]] = data.qpos[ix.wing_qpos[1]] = 1.5 * (i / frames)
                    mujoco.mj_forward(model, data)
                    w.write(r.render(data, FrameInfo(t=i / 30.0, phase="glide", speed=10.0, alpha=0.05,
                                                     wings=(0.0, 0.0))))
            fps = frames / (time.perf_counter() - w0)
            cpu_ms = (time.process_time() - c0) / frames * 1e3  # this process (GL threads too), not ffmpeg
            return {"render_fps_640x480": round(fps, 2), "render_cpu_ms_per_frame_640x480": round(cpu_ms, 1),
                    "render_backend": r.backend, "render_gl": r.gl_renderer, "render_antialias": r.antialias}
    except RenderError as exc:  # a headless machine without EGL/OSMesa still gets the other figures
        return {"render_fps_640x480": None, "render_error": str(exc)}


def sweep_throughput(glide: Params, rounds: int = 2, n_runs: int = 40) -> dict[str, Any]:
    """Returns local-pool sweep throughput (glides/s, wall time) with 1 and 2 workers on n_runs
    glides of `glide` (discharge angles 34.0 to 36.0 deg around it, so no two are the same run).

    Both pools are started and warmed first (start-up and the kernel's load excluded), then
    timed in interleaved rounds, best round kept, so a noisy shared machine does not skew the ratio.
    """
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from .batch import Task, _warm, _worker_init, run_task
    from .grid import build_grid
    from .sweep import plan_sweep

    a0 = glide.scenario.discharge_angle
    angles = [round(a0 - 1.0 + 2.0 * i / (n_runs - 1), 6) for i in range(n_runs)]
    plan = plan_sweep(glide, build_grid({"scenario.discharge_angle": angles}), ".")
    pools = {n: ProcessPoolExecutor(n, mp_context=mp.get_context("spawn"), initializer=_worker_init) for n in (1, 2)}
    best = {n: math.inf for n in pools}
    try:
        for n, ex in pools.items():
            for f in [ex.submit(_warm, 0.5) for _ in range(n)]:
                f.result()
        for _ in range(rounds):
            for n, ex in pools.items():
                t0 = time.perf_counter()
                for f in [ex.submit(run_task, Task(h, plan.config(h))) for h in plan.first]:
                    assert f.result()["status"] == "ok"
                best[n] = min(best[n], time.perf_counter() - t0)
    finally:
        for ex in pools.values():
            ex.shutdown()
    rate = {n: len(plan.first) / best[n] for n in pools}
    return {"glides_per_s_1_worker": round(rate[1], 1), "glides_per_s_2_workers": round(rate[2], 1),
            "sweep_speedup_2_vs_1": round(rate[2] / rate[1], 3), "sweep_glides_timed": len(plan.first)}


BATCH_GLIDES = 64  # glides of the batch figure (discharge angles 34 .. 36 deg, one batch of worlds each thread)
BATCH_THREADS = 2


def _glide_params(glide: Params, n: int) -> list[Params]:
    a0 = glide.scenario.discharge_angle
    return [glide.replace(**{"scenario.discharge_angle": round(a0 - 1.0 + 2.0 * i / (n - 1), 6)}) for i in range(n)]


def batch_speed(glide: Params, n: int = BATCH_GLIDES, rounds: int = 3) -> dict[str, Any]:
    """Returns the batch engine's glides a second against bare MuJoCo's on the same threads.

    batch_glides_per_s: n glides of `glide` (34 .. 36 deg) run to their end by simulate_many on
    BATCH_THREADS threads (a sub-batch each: controllers, metrics, events, checks, the fluid
    hook), wall time. bare_glides_per_s: the same steps — each world's steps near the water at
    sim.timestep, through the entry at sim.entry_timestep and in air at sim.air_timestep, as many
    as its glide took — by plain MuJoCo
    (mj_step on the model without its fluid constants, mjcb_passive empty: no hook) from the
    glides' start states, called from compiled code (no Python per step) on the same threads.
    batch_efficiency: their ratio (1 = the batch engine costs what the bare steps cost). Rounds
    interleaved, best of each kept."""
    import threading

    from ..sim import engine, native
    from ..sim.simulate import simulate_many

    params = _glide_params(glide, n)
    simulate_many(params[:4], threads=BATCH_THREADS)  # warm: the kernel, the stepper, the design
    native.install()
    stepper = native.stepper()
    w = engine.Worlds(params)
    w.start()  # the start states, for the bare steps
    design = w.designs[0]
    bare = {"water": bare_model(design.water), "air": bare_model(design.air), "entry": bare_model(design.entry)}
    starts = [mujoco.MjData(design.model) for _ in range(n)]
    for d, src in zip(starts, w.data):
        mujoco.mj_copyData(d, design.model, src)
    batch_wall, bare_wall = math.inf, math.inf
    results = None
    parts = [list(range(j * n // BATCH_THREADS, (j + 1) * n // BATCH_THREADS)) for j in range(BATCH_THREADS)]
    for _ in range(rounds):
        t0 = time.perf_counter()
        results = simulate_many(params, threads=BATCH_THREADS, chunk=math.ceil(n / BATCH_THREADS))
        batch_wall = min(batch_wall, time.perf_counter() - t0)
        assert all(r.status == "ok" for r in results)
        water = np.array([r.water_steps for r in results], np.int64)
        entry = np.array([r.entry_steps for r in results], np.int64)
        air = np.array([r.steps - r.water_steps - r.entry_steps for r in results], np.int64)
        datas = [mujoco.MjData(design.model) for _ in range(n)]
        for d, src in zip(datas, starts):
            mujoco.mj_copyData(d, design.model, src)
        dp = np.array([d._address for d in datas], np.int64)
        mp_w = np.full(n, bare["water"]._address, np.int64)
        mp_a = np.full(n, bare["air"]._address, np.int64)
        mp_e = np.full(n, bare["entry"]._address, np.int64)

        def run(ids):
            ids = np.asarray(ids, np.int64)
            stepper.bare_steps(ids, mp_w, dp, water)
            stepper.bare_steps(ids, mp_e, dp, entry)
            stepper.bare_steps(ids, mp_a, dp, air)

        saved = mujoco.get_mjcb_passive()
        mujoco.set_mjcb_passive(None)  # plain MuJoCo: no passive hook at all
        try:
            ths = [threading.Thread(target=run, args=(ids,)) for ids in parts]
            t0 = time.perf_counter()
            for th in ths:
                th.start()
            for th in ths:
                th.join()
            bare_wall = min(bare_wall, time.perf_counter() - t0)
        finally:
            if saved is not None:
                native.restore()
        del datas
    steps = sum(r.steps for r in results)
    batch_rate, bare_rate = n / batch_wall, n / bare_wall
    return {"batch_glides_per_s": round(batch_rate, 1), "bare_glides_per_s": round(bare_rate, 1),
            "batch_efficiency": round(batch_rate / bare_rate, 3), "batch_threads": BATCH_THREADS,
            "batch_glides_timed": n, "batch_steps_per_glide": round(steps / n, 1),
            "batch_wall_s": round(batch_wall, 4), "bare_wall_s": round(bare_wall, 4)}


VECTOR_ENVS = 64


def vector_env_speed(params: Params, n_envs: int = VECTOR_ENVS, vec_steps: int = 60, hopper_steps: int = 3000,
                     rounds: int = 3) -> dict[str, Any]:
    """Returns the batched vector env's steps a second (gymnasium.make_vec("flyfish_mj/Glide-v0",
    num_envs=64, vectorization_mode="vector_entry_point"), random actions, autoreset; one env step
    = one of the 64 envs stepped) against Gymnasium's Hopper-v5 (gymnasium.make, random actions,
    reset at each episode's end) measured in this process, interleaved rounds, best of each, wall
    time; their ratio vector_env_vs_hopper. Hopper-v5 needs gymnasium's MuJoCo envs (None without)."""
    import gymnasium as gym

    from .. import envs

    envs.register()
    vec = gym.make_vec("flyfish_mj/Glide-v0", num_envs=n_envs, vectorization_mode="vector_entry_point")
    vec.action_space.seed(0)
    vec.reset(seed=0)
    try:
        hopper = gym.make("Hopper-v5")
        hopper.action_space.seed(0)
        hopper.reset(seed=0)
    except Exception as exc:  # noqa: BLE001 - gymnasium without its MuJoCo envs
        hopper = None
        why = f"{type(exc).__name__}: {exc}"
    best_v = best_h = math.inf
    # the physics of the timed steps: every tick's steps per world, by model (water, air, entry)
    counters = [_step_counter(c.w) for c in vec.cores]
    try:
        for r in range(rounds):
            acts = [vec.action_space.sample() for _ in range(vec_steps)]
            if r == 0:
                starts = [[_copy_data(c.w.designs[i].model, c.w.data[i]) for i in range(c.w.n)] for c in vec.cores]
                models = [[c.w.designs[i] for i in range(c.w.n)] for c in vec.cores]
            before = [f() for f in counters]
            t0 = time.perf_counter()
            for a in acts:
                vec.step(a)
            best_v = min(best_v, time.perf_counter() - t0)
            if r == 0:
                steps = [f() - b for f, b in zip(counters, before)]
            if hopper is not None:
                ha = [hopper.action_space.sample() for _ in range(hopper_steps)]
                t0 = time.perf_counter()
                for a in ha:
                    _, _, term, trunc, _ = hopper.step(a)
                    if term or trunc:
                        hopper.reset()
                best_h = min(best_h, time.perf_counter() - t0)
    finally:
        vec.close()
        if hopper is not None:
            hopper.close()
    v_rate = n_envs * vec_steps / best_v
    bare_s, hooked_s = _replay_steps(starts, models, steps, len(vec.cores), rounds)
    total = int(sum(int(x.sum()) for x in steps))
    out: dict[str, Any] = {"vector_env_steps_per_s": round(v_rate, 1), "vector_envs": n_envs,
                           "vector_env_ticks_per_step": 5,
                           "vector_env_physics_steps_per_env_step": round(total / (n_envs * vec_steps), 2),
                           "vector_env_bare_bound_steps_per_s": round(n_envs * vec_steps / bare_s, 1),
                           "vector_env_hooked_bound_steps_per_s": round(n_envs * vec_steps / hooked_s, 1)}
    if hopper is None:
        out.update(hopper_v5_steps_per_s=None, vector_env_vs_hopper=None, hopper_error=why)
    else:
        h_rate = hopper_steps / best_h
        out.update(hopper_v5_steps_per_s=round(h_rate, 1), vector_env_vs_hopper=round(v_rate / h_rate, 3),
                   vector_env_bare_bound_vs_hopper=round(out["vector_env_bare_bound_steps_per_s"] / h_rate, 3),
                   vector_env_hooked_bound_vs_hopper=round(out["vector_env_hooked_bound_steps_per_s"] / h_rate, 3))
    return out


def _step_counter(w):
    """Returns a function giving every world's physics steps so far by model (water, air,
    entry columns), episodes restarted by the env included (w's per-run counts are kept as a
    world starts over): what the vector env's timed steps cost in physics, for _replay_steps."""
    acc = np.zeros((w.n, 3), np.int64)
    reset = w._reset_world

    def now(i=slice(None)):
        water, entry = w.water_steps[i], w.entry_steps[i]
        return np.stack([water, w.steps[i] - water - entry, entry], axis=-1)

    def counted(i: int) -> None:
        acc[i] += now(i)
        reset(i)

    w._reset_world = counted
    return lambda: acc + now()


def _copy_data(model: mujoco.MjModel, data: mujoco.MjData) -> mujoco.MjData:
    d = mujoco.MjData(model)
    mujoco.mj_copyData(d, model, data)
    return d


def _replay_steps(starts, designs, steps, threads: int, rounds: int) -> tuple[float, float]:
    """Returns the wall time (s, best of rounds) of the vector env's timed physics steps taken
    with no Python per step on `threads` threads (a share of the worlds each, as the env's):
    by plain MuJoCo (mj_step of the models without their fluid constants, no passive hook), then
    with the compiled fluid hook on the worlds' own models; from the worlds' states at the start
    of the timed steps, as many steps of each model as each world took there."""
    import threading

    from ..sim import native

    stepper = native.stepper()
    bare = {}

    def job(hooked: bool):
        parts = []
        for st, ds, cnt in zip(starts, designs, steps):
            datas = [_copy_data(d.model, x) for d, x in zip(ds, st)]
            mps = []
            for col, key in enumerate(("water", "air", "entry")):
                ms = []
                for d in ds:
                    m = getattr(d, key)
                    if not hooked:
                        m = bare.setdefault((id(d), key), bare_model(m))
                    ms.append(m._address)
                mps.append(np.array(ms, np.int64))
            parts.append((datas, np.array([x._address for x in datas], np.int64), mps, cnt))
        return parts

    def run(part):
        datas, dp, mps, cnt = part
        ids = np.arange(len(datas), dtype=np.int64)
        for col in range(3):
            stepper.bare_steps(ids, mps[col], dp, np.ascontiguousarray(cnt[:, col]))

    best = {False: math.inf, True: math.inf}
    for _ in range(rounds):
        for hooked in (False, True):
            parts = job(hooked)
            saved = mujoco.get_mjcb_passive()
            if not hooked:
                mujoco.set_mjcb_passive(None)
            try:
                ths = [threading.Thread(target=run, args=(p,)) for p in parts[:max(1, threads)]]
                t0 = time.perf_counter()
                for th in ths:
                    th.start()
                for th in ths:
                    th.join()
                best[hooked] = min(best[hooked], time.perf_counter() - t0)
            finally:
                if not hooked and saved is not None:
                    native.restore()
    return best[False], best[True]


def warp_bench(params: Params, worlds: int = 16, progress: bool = True) -> dict[str, Any]:
    """The warp backend's throughput: params' scenario (the default: the 35 deg glide) in `worlds`
    worlds of one batch, run to its end on MuJoCo Warp (sim.backend = warp, params' sim.device) and,
    in the same process for the ratio, on the CPU engine (sim.backend = mujoco). A short warm-up
    run first loads Warp's cached kernels (or compiles them, once per machine), so the timed run
    holds the batch's setup (model to the device, the step graphs' capture) but no compile.
    Returns worlds, glides/s, physics steps/s (all worlds' steps), the device and its name."""
    from ..sim import engine, warp_engine

    if not isinstance(worlds, int) or worlds < 1:
        from ..errors import ConfigError

        raise ConfigError(f"--worlds must be a positive integer, got {worlds!r}")
    p = params if params.sim.backend == "warp" else params.replace(**{"sim.backend": "warp"})
    device = warp_engine.check_device(None if p.sim.device == "auto" else p.sim.device)
    p = p.replace(**{"sim.device": device})
    cpu = p.replace(**{"sim.backend": "mujoco", "sim.device": "auto"})

    def run(q: Params, n: int) -> tuple[float, int, list]:
        w = engine.Worlds([q] * n)
        t0 = time.perf_counter()
        res = engine.run_to_end(w)
        return time.perf_counter() - t0, int(w.steps.sum()), res

    if progress:
        print(f"warp backend on {device}: warm-up (Warp loads or compiles its kernels)", file=sys.stderr, flush=True)
    run(p.replace(**{"scenario.duration": 0.05}), 1)
    wall, steps, res = run(p, worlds)
    if progress:
        print(f"warp: {worlds} worlds in {wall:.2f} s; the CPU engine next", file=sys.stderr, flush=True)
    wall_cpu, steps_cpu, res_cpu = run(cpu, worlds)
    ok = sum(r.status == "ok" for r in res)
    return {
        "backend": "warp", "scenario": p.scenario.kind, "worlds": worlds, "device": device,
        "device_name": warp_engine.device_name(device),
        "runs_ok": ok,
        "wall_s": round(wall, 3),
        "glides_per_s": round(worlds / wall, 3),
        "steps_per_s": round(steps / wall, 1),
        "physics_steps": steps,
        "cpu_engine_wall_s": round(wall_cpu, 3),
        "cpu_engine_glides_per_s": round(worlds / wall_cpu, 3),
        "cpu_engine_steps_per_s": round(steps_cpu / wall_cpu, 1),
        "warp_over_cpu_engine": round(wall_cpu / wall, 4),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores",
    }
