"""The controller study (`reproduce`): a small feedback policy optimised with CMA-ES for
flyfish_mj/Glide-v0 and flyfish_mj/Escape-v0, beside the open-loop flights of the paper.

Open loop (the paper's experiments): the wing opening and the discharge angle fixed for the
whole flight, pelvic fins level. The sweep below runs every (exit angle, opening) pair at the
study's exit speed in the same environment, so "best open loop" is measured, not quoted.

The policy (POLICY_INPUTS, 11 numbers p): symmetric wing opening and pelvic deflection,

    x = [1, h / 2 m, theta / 0.5 rad, alpha / 0.2 rad, v_z / 5 m/s]
    wing   = 45 deg * (1 + tanh(p[0:5] . x))                          (0 .. 90 deg)
    pelvic = 30 deg * tanh(p[5:10] . x + p[10] * q / 2 rad/s)          (-30 .. 30 deg)

with h the CG's height above its start, theta the pitch (nose up), alpha the angle of attack,
v_z the climb rate and q the nose-up pitch rate. It reads the environments' full_state
observation: pitch and rate are what the IMU measures, but h, alpha and v_z need an altimeter
and an air-data probe the robot does not carry (said in the report). Every command goes
through the actuator models (syringe rate and hysteresis, compliant hinge, servo range): the
environments apply them to every controller. One action per env step, 5 control ticks (20 ms).

Optimiser: CMA-ES (package `cma`), seeded, from the open-loop best (Glide) or fold-at-apex
(Escape) as the start point, a fixed budget of episodes. The whole study takes under a minute on
two cores. Escape is scored against folding at the apex (the paper's E3), staying open, and the
ballistic bound: the distance a point mass with neither drag nor lift covers falling from the
apex to the start height at the apex's horizontal speed, v sqrt(2 h / g).
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..params import Params

EXIT_SPEED = 10.0  # m/s: the paper's exit speed
SWEEP_ANGLES = tuple(float(a) for a in np.arange(20.0, 50.01, 2.5))  # deg
SWEEP_OPENINGS = (0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0)  # deg
ESCAPE_ANGLES = (15.0, 35.0)  # deg: the paper's E3 exit, and the farthest glide's
N_PARAMS = 11
POLICY_INPUTS = ("1", "h / 2 m", "theta / 0.5 rad", "alpha / 0.2 rad", "v_z / 5 m/s")
SEED = 1
POPSIZE = 10
GLIDE_ITERATIONS = 40
ESCAPE_ITERATIONS = 30
SIGMA0 = 0.5
TANH_OPEN = 3.8  # tanh(3.8) = 0.999: the policy's "fully open" start point
TICKS_PER_STEP = 5


# -- the policy ---------------------------------------------------------------------------------
class Policy:
    """The parametrised feedback policy of the module docstring, on full-state observations."""

    def __init__(self, p, layout):
        self.p = np.asarray(p, float)
        if self.p.shape != (N_PARAMS,):
            raise ValueError(f"the policy has {N_PARAMS} parameters, got shape {self.p.shape}")
        self.s = {name: sl for name, sl, _ in layout}
        self.z0: float | None = None

    def features(self, obs: np.ndarray) -> tuple[np.ndarray, float]:
        """Returns the scaled inputs x and the scaled pitch rate of an observation."""
        s = self.s
        if self.z0 is None:
            self.z0 = float(obs[s["cg"]][2])
        w, qx, qy, qz = (float(v) for v in obs[s["orientation"]])
        theta = math.asin(max(-1.0, min(1.0, 2.0 * (qx * qz - w * qy))))  # body x's world z
        x = np.array([1.0, (float(obs[s["cg"]][2]) - self.z0) / 2.0, theta / 0.5, float(obs[s["alpha"]][0]) / 0.2,
                      float(obs[s["velocity"]][2]) / 5.0])
        q = -float(obs[s["angular_velocity"]][1]) / 2.0  # nose-up rate is -omega_y (body y left)
        return x, q

    def commands(self, obs: np.ndarray) -> tuple[float, float]:
        """Returns (wing opening deg, pelvic deflection deg)."""
        x, q = self.features(obs)
        p = self.p
        return 45.0 * (1.0 + math.tanh(float(p[0:5] @ x))), 30.0 * math.tanh(float(p[5:10] @ x) + p[10] * q)


def open_policy(opening_deg: float) -> np.ndarray:
    """Returns the parameters of a policy that holds a wing opening (deg), pelvic fins level."""
    p = np.zeros(N_PARAMS)
    u = opening_deg / 45.0 - 1.0
    p[0] = TANH_OPEN if u >= 1.0 else -TANH_OPEN if u <= -1.0 else math.atanh(u)
    return p


# -- episodes --------------------------------------------------------------------------------------
def study_params(params: Params) -> Params:
    """The study sets the exit itself (angle, speed, opening, duration): the run's own scenario keys
    go back to their defaults, keeping those the envs read (a reproduce with --set scenario.speed=9
    has its E1 at 9 m/s and this study at the paper's exit speed, as its report says)."""
    from ..envs.glide import GlideEpisodes

    ref = Params().scenario
    return params.replace(**{f"scenario.{k}": getattr(ref, k) for k in type(ref).__dataclass_fields__
                             if k not in GlideEpisodes.scenario_keys})


def make_env(task: str, params: Params, angle: float, speed: float = EXIT_SPEED, initial_wing: float = 90.0):
    """Returns the unwrapped env of task ("Glide" or "Escape") from a fixed exit, full state."""
    import gymnasium

    from .. import envs

    envs.register()
    return gymnasium.make(f"flyfish_mj/{task}-v0", params=study_params(params), full_state=True, exit_angle_deg=angle,
                          exit_speed=speed, initial_wing_deg=initial_wing, ticks_per_step=TICKS_PER_STEP).unwrapped


def rollout(env, act, record: bool = False) -> dict[str, Any]:
    """Runs one episode with act(obs) -> (wing deg, pelvic deg); returns return, info and, with
    record, the trajectory (t, x, z of the CG, commanded and actual wing/pelvic angles)."""
    from ..envs.base import command_to_action

    obs, info = env.reset(seed=0)
    lay = {name: sl for name, sl, _ in env.layout}
    rows: list[list[float]] = []
    ret = 0.0
    while True:
        wing, pelvic = act(obs)
        if record:
            c = obs[lay["cg"]]
            rows.append([info["t"], float(c[0]), float(c[2]), wing, pelvic,
                         math.degrees(float(obs[lay["wing_angle"]][0])), math.degrees(float(obs[lay["pelvic_angle"]][0]))])
        obs, r, term, trunc, info = env.step(command_to_action(wing, pelvic))
        ret += r
        if term or trunc:
            break
    out = {"return": ret, "info": info}
    if record:
        c = obs[lay["cg"]]
        rows.append([info["t"], float(c[0]), float(c[2]), math.nan, math.nan,
                     math.degrees(float(obs[lay["wing_angle"]][0])), math.degrees(float(obs[lay["pelvic_angle"]][0]))])
        out["trajectory"] = dict(zip(("t", "x", "z", "wing_cmd", "pelvic_cmd", "wing", "pelvic"),
                                     np.asarray(rows).T))
    return out


def policy_rollout(env, p, record: bool = False) -> dict[str, Any]:
    """Runs the policy with parameters p for one episode (see rollout)."""
    pol = Policy(p, env.layout)
    return rollout(env, pol.commands, record)


def constant_rollout(env, wing: float, pelvic: float = 0.0, record: bool = False) -> dict[str, Any]:
    """Runs one episode holding a wing opening and pelvic deflection (deg)."""
    return rollout(env, lambda obs: (wing, pelvic), record)


def batch_rollouts(task: str, params: Params, starts: list[dict[str, float]], acts: list,
                   threads: int = 1) -> list[dict[str, Any]]:
    """Runs one episode per (start, act) — start: the env's exit (exit_angle_deg, initial_wing_deg),
    act(obs) -> (wing deg, pelvic deg) — as one batch of worlds on the batch engine (the envs'
    Episodes core, envs/base.py), each seeded as rollout seeds its env (reset(seed=0)); returns
    each episode's return and last info. Each episode is rollout's of make_env(task, params,
    start) to the bit (tests/control/test_api.py): only the stepping is shared."""
    from gymnasium.utils import seeding

    from ..envs.base import command_to_action
    from ..envs.glide import EscapeEpisodes, GlideEpisodes

    n = len(acts)
    if n == 0:
        return []
    if threads > 1 and n > 1:  # the slots split over threads, a batch each (the native steps run at once)
        from concurrent.futures import ThreadPoolExecutor

        k = min(threads, n)
        bounds = [round(j * n / k) for j in range(k + 1)]
        with ThreadPoolExecutor(k, thread_name_prefix="flyfish-rollouts") as ex:
            parts = [ex.submit(batch_rollouts, task, params, starts[a:b], acts[a:b])
                     for a, b in zip(bounds, bounds[1:])]
            return [o for f in parts for o in f.result()]
    cls = {"Glide": GlideEpisodes, "Escape": EscapeEpisodes}[task]
    s0 = starts[0]
    core = cls(n, env_name=f"{task}Env", params=study_params(params), full_state=True, exit_angle_deg=s0["exit_angle_deg"],
               exit_speed=EXIT_SPEED, initial_wing_deg=s0["initial_wing_deg"], ticks_per_step=TICKS_PER_STEP)
    groups: dict[tuple, list[int]] = {}
    for k, st in enumerate(starts):
        groups.setdefault((float(st["exit_angle_deg"]), float(st["initial_wing_deg"])), []).append(k)
    first = True
    for (angle, wing), ids in groups.items():
        mask = np.zeros(n, bool)
        mask[ids] = True
        if first:  # (the first reset starts every slot; the other groups' slots start again below)
            mask[:] = True
        for k in np.flatnonzero(mask):
            core.rng[k] = seeding.np_random(0)[0]
        core.reset(mask, {"exit_angle_deg": angle, "exit_speed": EXIT_SPEED, "initial_wing_deg": wing})
        first = False
    try:
        active = np.ones(n, bool)
        ret = [0.0] * n
        infos: list[dict[str, Any]] = [{} for _ in range(n)]
        while active.any():
            ids = np.flatnonzero(active)
            a = np.zeros((n, core.n_actions), np.float32)
            for k in ids:
                a[k] = command_to_action(*acts[k](core.obs[k].copy()))
            _, r, te, tr, inf = core.step(active, core.check_actions(a))
            for j, k in enumerate(ids):
                ret[k] += float(r[k])
                if te[k] or tr[k]:
                    infos[k] = inf[j]
            active &= ~(te | tr)
    finally:
        core.close()
    return [{"return": ret[k], "info": infos[k]} for k in range(n)]


def _policies(layout, X) -> list:
    return [Policy(x, layout).commands for x in X]


def _layout():
    from ..envs.base import observation_layout

    return observation_layout(True)


def batch_returns(key: tuple, X, threads: int = 1) -> list[float]:
    """Returns each policy's episode return in the env of key (env_key), the episodes stepped as
    batches (`threads` of them at once)."""
    from ..params import from_toml

    task, toml, angle, wing = key
    start = {"exit_angle_deg": angle, "initial_wing_deg": wing}
    return [o["return"] for o in batch_rollouts(task, from_toml(toml), [start] * len(X), _policies(_layout(), X),
                                                threads)]


# -- episodes in worker processes: each builds its env once (keyed by its configuration) ----------
_WORKER_ENVS: dict[tuple, Any] = {}


def _worker_return(key: tuple, x: list[float]) -> float:
    """Returns one policy episode's return in a pool worker (the env of `key` built on first use)."""
    env = _WORKER_ENVS.get(key)
    if env is None:
        from ..params import from_toml

        task, toml, angle, wing = key
        env = _WORKER_ENVS[key] = make_env(task, from_toml(toml), angle, initial_wing=wing)
    return policy_rollout(env, x)["return"]


def env_key(task: str, params: Params, angle: float, initial_wing: float = 90.0) -> tuple:
    """Returns what make_env builds its env from, as a picklable key for pool workers."""
    from ..params import to_toml

    return (task, to_toml(params), float(angle), float(initial_wing))


def optimise(env, x0, iterations: int, popsize: int = POPSIZE, seed: int = SEED, pool=None,
             key: tuple | None = None, threads: int = 1, on_generation=None) -> dict[str, Any]:
    """Maximises the episode return over the policy's parameters with CMA-ES; returns the best
    parameters, their return, the episodes run and the best return per iteration (on_generation(1),
    if given, after each generation). pool (a
    concurrent.futures executor) runs each generation's episodes in parallel on workers that
    build env from key (env_key of the same make_env call): the same returns as here (an episode
    depends only on its env's configuration and the parameters)."""
    if pool is not None and key is None:
        raise ValueError("optimise with a pool needs the env's key (env_key)")
    import cma

    es = cma.CMAEvolutionStrategy(np.asarray(x0, float), SIGMA0,
                                  {"seed": seed, "popsize": popsize, "maxiter": iterations, "verbose": -9,
                                   "tolfun": 0.0, "tolflatfitness": 1e9, "tolfunhist": 0.0})
    best_x, best_f, history, n = np.asarray(x0, float), -policy_rollout(env, x0)["return"], [], 1
    while not es.stop():
        X = es.ask()
        if pool is None and key is not None:  # the generation as batches of episodes on the batch engine
            f = [-r for r in batch_returns(key, X, threads)]
        elif pool is None:
            f = [-policy_rollout(env, x)["return"] for x in X]
        else:
            f = [-r for r in pool.map(_worker_return, [key] * len(X), [np.asarray(x, float).tolist() for x in X])]
        n += len(X)
        es.tell(X, f)
        i = int(np.argmin(f))
        if f[i] < best_f:
            best_x, best_f = np.asarray(X[i], float), f[i]
        history.append(-best_f)
        if on_generation is not None:
            on_generation(1)
    return {"x": best_x, "return": -best_f, "episodes": n, "history": history}


# -- the study -------------------------------------------------------------------------------------
def run_study(params: Params | None = None, glide_iterations: int = GLIDE_ITERATIONS,
              escape_iterations: int = ESCAPE_ITERATIONS, sweep_angles=SWEEP_ANGLES,
              sweep_openings=SWEEP_OPENINGS, escape_angles=ESCAPE_ANGLES, popsize: int = POPSIZE,
              workers: int = 1, progress=None) -> dict[str, Any]:
    """Runs the open-loop sweep, the Glide and Escape optimisations; returns every number and the
    trajectories for the figures. Each CMA-ES generation, the open-loop grid and the per-angle
    check run as batches of episodes on the batch engine, split over min(workers, 2) threads (the
    same numbers as one: each episode is the lone env's). progress(n), if given, is told of each step
    done: an exit angle of the sweep, a CMA-ES generation (study_steps() in all, fewer where CMA-ES
    stops early)."""
    return _study(params, glide_iterations, escape_iterations, sweep_angles, sweep_openings, escape_angles,
                  popsize, max(1, min(2, int(workers))), progress or (lambda n: None))


def study_steps(glide_iterations: int = GLIDE_ITERATIONS, escape_iterations: int = ESCAPE_ITERATIONS,
                sweep_angles=SWEEP_ANGLES, escape_angles=ESCAPE_ANGLES) -> int:
    """Returns the number of steps run_study reports to its progress callback at most."""
    return len(sweep_angles) + glide_iterations + len(escape_angles) * escape_iterations


def _study(params, glide_iterations, escape_iterations, sweep_angles, sweep_openings, escape_angles, popsize,
           threads, progress) -> dict[str, Any]:
    from ..sim.simulate import simulate

    params = params or Params()
    t0 = time.perf_counter()
    out: dict[str, Any] = {"exit_speed_mps": EXIT_SPEED, "seed": SEED, "popsize": popsize,
                           "ticks_per_step": TICKS_PER_STEP}
    # open loop: every (angle, opening) at the exit speed, in the Glide env
    grid = np.full((len(sweep_angles), len(sweep_openings)), np.nan)
    pairs = [(i, j) for i in range(len(sweep_angles)) for j in range(len(sweep_openings))]
    starts = [{"exit_angle_deg": float(sweep_angles[i]), "initial_wing_deg": float(sweep_openings[j])} for i, j in pairs]
    acts = [(lambda obs, k=float(sweep_openings[j]): (k, 0.0)) for _, j in pairs]
    for (i, j), o in zip(pairs, batch_rollouts("Glide", params, starts, acts, threads)):  # every flight: batches
        grid[i, j] = o["return"]
    for _ in sweep_angles:  # (the grid is one batch: its exit angles are done together)
        progress(1)
    i, j = np.unravel_index(int(np.nanargmax(grid)), grid.shape)
    best_angle, best_opening = float(sweep_angles[i]), float(sweep_openings[j])
    sim_check = simulate(params.replace(**{"scenario.discharge_angle": best_angle, "scenario.speed": EXIT_SPEED,
                                           "scenario.wing_angle": best_opening})).metrics["glide_distance_m"]
    out["open_loop"] = {"angles_deg": list(sweep_angles), "openings_deg": list(sweep_openings),
                        "distance_m": grid.tolist(), "best_angle_deg": best_angle, "best_opening_deg": best_opening,
                        "best_distance_m": float(grid[i, j]), "simulate_distance_m": sim_check}
    t1 = time.perf_counter()
    out["sweep_s"] = t1 - t0
    # Glide: optimised at the best open-loop exit
    env = make_env("Glide", params, best_angle, initial_wing=best_opening)
    opt = optimise(env, open_policy(best_opening), glide_iterations, popsize,
                   key=env_key("Glide", params, best_angle, best_opening), threads=threads, on_generation=progress)
    best = policy_rollout(env, opt["x"], record=True)
    base = constant_rollout(env, best_opening, record=True)
    env.close()
    per_angle = [o["return"] for o in batch_rollouts(  # the same policy from every exit angle, one batch
        "Glide", params, [{"exit_angle_deg": float(a), "initial_wing_deg": best_opening} for a in sweep_angles],
        _policies(_layout(), [opt["x"]] * len(sweep_angles)), threads)]
    out["glide"] = {"exit_angle_deg": best_angle, "initial_wing_deg": best_opening, "params": opt["x"].tolist(),
                    "distance_m": best["return"], "open_loop_best_m": float(grid[i, j]),
                    "gain_m": best["return"] - float(grid[i, j]),
                    "gain_pct": 100.0 * (best["return"] - float(grid[i, j])) / float(grid[i, j]),
                    "episodes": opt["episodes"], "history": opt["history"],
                    "per_angle_m": per_angle, "open_loop_per_angle_m": np.nanmax(grid, axis=1).tolist(),
                    "metrics": best["info"]["metrics"], "trajectory": best["trajectory"],
                    "open_loop_trajectory": base["trajectory"]}
    t2 = time.perf_counter()
    out["glide_s"] = t2 - t1
    # Escape: from the apex of the glide at each exit angle (wings open 90 deg up to it)
    out["escape"] = []
    for a in escape_angles:
        env = make_env("Escape", params, a)
        fold = constant_rollout(env, 0.0, record=True)
        opn = constant_rollout(env, 90.0, record=True)
        opt = optimise(env, open_policy(0.0), escape_iterations, popsize, key=env_key("Escape", params, a),
                       threads=threads, on_generation=progress)
        best = policy_rollout(env, opt["x"], record=True)
        env.close()
        inf = best["info"]
        out["escape"].append({
            "exit_angle_deg": a, "params": opt["x"].tolist(), "post_apex_m": -best["return"],
            "fold_at_apex_m": -fold["return"], "stay_open_m": -opn["return"],
            "ballistic_m": inf["ballistic_distance_m"], "apex_height_m": inf["apex_height_m"],
            "gain_over_fold_m": -fold["return"] + best["return"], "episodes": opt["episodes"],
            "history": [-h for h in opt["history"]], "trajectory": best["trajectory"],
            "fold_trajectory": fold["trajectory"], "open_trajectory": opn["trajectory"]})
    out["escape_s"] = time.perf_counter() - t2
    out["elapsed_s"] = time.perf_counter() - t0
    return out


# -- figures and the report ----------------------------------------------------------------------
def figures(study: dict[str, Any], out_dir: Path) -> list[Path]:
    """Writes the study's figures; returns their paths."""
    from . import plots

    plt = plots.plt
    out_dir = Path(out_dir)
    g = study["glide"]
    paths = []
    fig, axes = plt.subplots(3, 1, figsize=(9, 8.5), sharex=False)
    ax = axes[0]
    for tr, label, c in ((g["open_loop_trajectory"], f"best open loop ({g['initial_wing_deg']:.0f}° wings, "
                          f"fins level): {g['open_loop_best_m']:.2f} m", "gray"),
                         (g["trajectory"], f"CMA-ES policy: {g['distance_m']:.2f} m", "C0")):
        ax.plot(tr["x"], tr["z"] - tr["z"][0], color=c, label=label)  # above the exit, as the tables
    ax.axhline(0.0, color="k", lw=0.6, ls=":", label="exit height: the glide ends back at it")
    ax.set(xlabel="x (m)", ylabel="CG height above the exit (m)",
           title=f"Glide — exit {g['exit_angle_deg']:g}° at {study['exit_speed_mps']:g} m/s")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    tr = g["trajectory"]
    axes[1].plot(tr["t"], tr["wing_cmd"], "C0--", label="wing opening commanded")
    axes[1].plot(tr["t"], tr["wing"], "C0", label="wing opening (hinge)")
    axes[1].plot(tr["t"], tr["pelvic_cmd"], "C3--", label="pelvic fin commanded")
    axes[1].plot(tr["t"], tr["pelvic"], "C3", label="pelvic fin")
    axes[1].set(xlabel="t (s)", ylabel="deg", title="Glide — the policy's commands and the actuators")
    axes[1].legend(fontsize=8, ncol=2)
    axes[1].grid(alpha=0.3)
    ol = study["open_loop"]
    axes[2].plot(ol["angles_deg"], g["open_loop_per_angle_m"], "o-", color="gray", label="best open loop (over openings)")
    axes[2].plot(ol["angles_deg"], g["per_angle_m"], "o-", color="C0",
                 label=f"policy optimised at {g['exit_angle_deg']:g}°")
    axes[2].set(xlabel="exit angle (deg)", ylabel="glide distance (m)",
                title=f"Glide distance vs exit angle at {study['exit_speed_mps']:g} m/s")
    axes[2].legend(fontsize=8)
    axes[2].grid(alpha=0.3)
    p = out_dir / "controller_glide.png"
    plots._save(fig, p)
    paths.append(p)
    esc = study["escape"]
    fig, axes = plt.subplots(2, len(esc), figsize=(5.2 * len(esc), 7), squeeze=False)
    for k, e in enumerate(esc):
        ax = axes[0][k]
        tr = e["trajectory"]
        h, z0 = e["apex_height_m"], tr["z"][0] - e["apex_height_m"]  # the exit's height: the flight ends there
        for run, label, c in ((e["open_trajectory"], f"stay open: {e['stay_open_m']:.2f} m", "gray"),
                              (e["fold_trajectory"], f"fold at apex: {e['fold_at_apex_m']:.2f} m", "C1"),
                              (tr, f"CMA-ES policy: {e['post_apex_m']:.2f} m", "C0")):
            ax.plot(run["x"] - run["x"][0], run["z"] - z0, color=c, label=label)
        s = np.linspace(0.0, 1.0, 30)
        ax.plot(e["ballistic_m"] * s, h * (1 - s ** 2), "k--", lw=0.9,
                label=f"ballistic bound (no air): {e['ballistic_m']:.2f} m")
        ax.axhline(0.0, color="k", lw=0.6, ls=":", label="exit height: the flight ends back at it")
        ax.set(xlabel="x from the apex (m)", ylabel="CG height above the exit (m)",
               title=f"Escape — apex of the {e['exit_angle_deg']:g}° glide")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        ax = axes[1][k]
        t = tr["t"] - tr["t"][0]
        ft = e["fold_trajectory"]  # beneath, wide and pale: where the policy folds as fast, its line stays seen
        ax.plot(ft["t"] - ft["t"][0], ft["wing"], "C1", lw=4, alpha=0.35, label="wing, fold at apex (reference)")
        ax.plot(t, tr["wing_cmd"], "C0--", label="wing commanded")
        ax.plot(t, tr["wing"], "C0", label="wing (hinge)")
        ax.plot(t, tr["pelvic_cmd"], "C3--", label="pelvic commanded")
        ax.plot(t, tr["pelvic"], "C3", label="pelvic fin")
        ax.set(xlabel="t from the apex (s)", ylabel="deg", title="Escape — commands and actuators")
        ax.legend(fontsize=7, ncol=2)
        ax.grid(alpha=0.3)
    p = out_dir / "controller_escape.png"
    plots._save(fig, p)
    paths.append(p)
    return paths


def report_section(rep, study: dict[str, Any], figs: list[Path]) -> dict[str, Any]:
    """Adds the study's tables to a reproduce Report; returns the numbers for results.json."""
    g, ol = study["glide"], study["open_loop"]
    rows = [["best open loop (sweep of exit angle x wing opening, fins level)", ol["best_distance_m"],
             f"{ol['best_angle_deg']:g}°, {ol['best_opening_deg']:g}° wings"],
            ["  the same flight run by simulate()", ol["simulate_distance_m"], "same simulator"],
            ["CMA-ES feedback policy, same exit", g["distance_m"],
             f"{g['episodes']} episodes"],
            ["gain over the best open loop", g["gain_m"], f"{g['gain_pct']:+.1f} %"]]
    note = (f"Exit speed {study['exit_speed_mps']:g} m/s; glide distance as in E1 (CG back at its start height). "
            "Policy: wing opening and pelvic deflection as tanh of a linear function of CG height, pitch, angle "
            "of attack, climb rate (and pitch rate for the fins), 11 parameters, symmetric, one command per 20 ms; "
            "every command through the actuator models (syringe rate 4 mL/s and hysteresis, compliant hinge, "
            "±30° servos). Height, α and climb rate come from the simulator's full state: the robot would need "
            "an altimeter and an air-data probe for them (its own sensors: IMU, pressure port). "
            f"Figures: {', '.join(p.name for p in figs)}.")
    rep.plain("controller_glide", "Control — Glide: optimised feedback vs the best open-loop glide",
              ["flight", "glide distance (m)", "note"], rows, note)
    erows = []
    for e in study["escape"]:
        erows.append([f"{e['exit_angle_deg']:g}°", e["apex_height_m"], e["ballistic_m"], e["stay_open_m"],
                      e["fold_at_apex_m"], e["post_apex_m"], e["gain_over_fold_m"]])
    folds = []
    for e in study["escape"]:
        ft = e["fold_trajectory"]
        t = ft["t"] - ft["t"][0]
        shut = np.nonzero(ft["wing"] < 1.0)[0]
        folds.append(f"after the {e['exit_angle_deg']:g}° apex the fall lasts {t[-1]:.2f} s and the wings are "
                     + (f"shut {t[-1] - t[shut[0]]:.2f} s before its end" if len(shut)
                        else f"still {ft['wing'][-1]:.0f}° open at its end"))
        e["fold_s"] = float(t[shut[0]]) if len(shut) else None
    enote = ("Distance from the apex to where the CG is back at its start height (E3's post-apex distance); "
             "the glide up to the apex flies with the wings open at 90°. Ballistic bound: a point mass with "
             "neither drag nor lift falling from the apex at its horizontal speed, v √(2h/g). Folding is slow "
             "against the fall: emptying the 2 mL syringe takes 0.5 s at 4 mL/s and the wing follows its "
             f"pressure down the hysteresis loop; {'; '.join(folds)}. Until then the wings lift. The pelvic fins, "
             "the only other effector, have little authority in air. The policy's gain over folding at the apex "
             "is what these limits leave.")
    rep.plain("controller_escape", "Control — Escape: from the apex, back to the water in the shortest distance",
              ["exit", "apex height (m)", "ballistic (m)", "stay open (m)", "fold at apex (m)", "CMA-ES policy (m)",
               "fold − policy (m)"], erows, enote)
    keep = ("trajectory", "open_loop_trajectory", "fold_trajectory", "open_trajectory")
    summary = {k: v for k, v in study.items() if k not in ("glide", "escape")}
    summary["glide"] = {k: v for k, v in g.items() if k not in keep}
    summary["escape"] = [{k: v for k, v in e.items() if k not in keep} for e in study["escape"]]
    return summary


def reproduce_section(rep, params: Params, out_dir: Path, workers: int = 1, progress=None) -> dict[str, Any]:
    """Runs the study, writes its figures, adds its tables; returns its numbers (results.json)."""
    study = run_study(params, workers=workers, progress=progress)
    return report_section(rep, study, figures(study, out_dir))
