"""float32 against float64: the tolerance study behind the warp backend's tolerances.

MuJoCo Warp computes in float32, the CPU engine (MuJoCo and the native kernel) in float64. For
each case this runs the same scenario four ways and compares every metric with the CPU engine's:

- `float64`: the CPU engine (`simulate`), the reference;
- `float64 from float32 start`: the CPU engine from the start state rounded to float32 (what
  MuJoCo Warp starts from): how much a change of ~6e-8 relative in the start moves each metric,
  i.e. how well the scenario itself is conditioned;
- `warp, float64 kernel`: MuJoCo Warp (float32 dynamics) with the fluid kernel in float64
  (sim/warp_kernel.py generates it in either precision);
- `warp`: MuJoCo Warp with the fluid kernel in float32: the backend.

The MuJoCo Warp runs here drive the CPU batch engine (sim/engine.py) — the scenario's task: its
controllers, metrics, events and checks — with every tick integrated by MuJoCo Warp (one world, the CPU device by default): the
state it reaches is copied back and brought in sync by the CPU's mj_forward, so a difference is
the integration's alone (float32 state and dynamics, and the kernel's precision), not a second
implementation of the scenarios. (The entry peaks, which the CPU engine samples at every physics
step, are sampled once a tick here: they are left out.)

`run_study()` returns the table; `python -m flyfish_mj.studies.precision` prints it (markdown) and
writes it as JSON.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from ..params import Params
from ..sim import engine, warp_engine

# (name, parameter overrides): every scenario kind, the glide folded at its apex and in waves
CASES = (
    ("glide 35 deg", {}),
    ("glide 15 deg, fold at apex", {"scenario.discharge_angle": 15.0, "scenario.fold_at_apex": True}),
    ("glide 45 deg, douglas2 sea", {"scenario.discharge_angle": 45.0, "waves.kind": "spectrum",
                                    "waves.height": 0.3, "waves.period": 2.74}),
    ("mission, first hop", {"scenario.kind": "mission", "scenario.hops": 1}),
    ("float, 2 s", {"scenario.kind": "float", "scenario.duration": 2.0}),
)
VARIANTS = ("float64 from float32 start", "warp, float64 kernel", "warp")


class WarpStepped:
    """An external integrator for the CPU engine (sim/engine.Worlds.integrate): each tick's steps
    (2 ms near the water, 4 ms in air, the project's rule, chosen by the engine) run by MuJoCo Warp
    on the device from the world's state; the state comes back into its MjData, and the rest of
    the tick (mj_forward, the task's metrics, events and checks) is the CPU engine's."""

    def __init__(self, device: str | None = "cpu", precision: str = "float32"):
        self._device, self._precision = device, precision
        self.worlds: warp_engine.WarpWorlds | None = None

    def __call__(self, w: engine.Worlds, i: int, n: int) -> None:
        data = w.data[i]
        if self.worlds is None:  # the start state, as MuJoCo Warp holds it (float32)
            self.worlds = warp_engine.WarpWorlds(w.designs[i].model, 1, data=data, constants=w.C[i],
                                                 device=self._device, precision=self._precision)
        ww = self.worlds
        ww.set_ctrl(data.ctrl)
        ww.tick(float(w.period[i]), n, forward=False)
        s = ww.state()
        data.qpos[:] = s["qpos"][0]
        data.qvel[:] = s["qvel"][0]
        if data.act.size:
            data.act[:] = s["act"][0]
        data.time = float(s["time"][0])


class Float32Start:
    """An external integrator that is MuJoCo's own mj_step (float64), from the start state rounded
    to float32 at the first tick (the metrics' origin stays the exact start)."""

    def __init__(self):
        self.rounded = False

    def __call__(self, w: engine.Worlds, i: int, n: int) -> None:
        import mujoco

        dz, d = w.designs[i], w.data[i]
        m = dz.stepping(n)
        if not self.rounded:
            d.qpos[:] = d.qpos.astype(np.float32)
            d.qvel[:] = d.qvel.astype(np.float32)
            mujoco.mj_forward(m, d)
            self.rounded = True
        for _ in range(n):
            mujoco.mj_step(m, d)


def run_scenario(params: Params, integrate=None):
    """Runs the scenario of params to its end as simulate() does (its task's schedule on the batch
    engine), each tick's steps by `integrate` if given (see sim/engine.Worlds.integrate); returns
    the Result."""
    w = engine.Worlds([params])
    w.integrate = integrate
    return engine.run_to_end(w)[0]


def _metrics(result) -> dict[str, float]:
    """Returns the result's numeric metrics but the entry peaks (see the module docstring)."""
    return {k: float(v) for k, v in result.metrics.items()
            if isinstance(v, (int, float)) and v is not None and "peak" not in k}


def run_study(cases=CASES, device: str | None = "cpu", progress=None) -> dict:
    """Returns {case: {"metrics": {metric: {"float64": x, variant: x, ...}}, "wall_s": {...},
    "events": {variant: [(t, name)]}}} for every case (see the module docstring)."""
    out = {}
    for name, over in cases:
        p = Params().replace(**over)
        runs = {}
        wall = {}
        for variant in ("float64",) + VARIANTS:
            t0 = time.perf_counter()
            if variant == "float64":
                integrate = None
            elif variant == "float64 from float32 start":
                integrate = Float32Start()
            else:
                integrate = WarpStepped(device=device, precision="float64" if "float64" in variant else "float32")
            res = run_scenario(p, integrate)
            wall[variant] = time.perf_counter() - t0
            if res.status != "ok":
                raise RuntimeError(f"{name}, {variant}: {res.status} {res.message}")
            runs[variant] = res
            if progress is not None:
                progress(name, variant, wall[variant])
        ref = _metrics(runs["float64"])
        table = {}
        for k, v in ref.items():
            table[k] = {variant: _metrics(runs[variant]).get(k, math.nan) for variant in runs}
        out[name] = {"params": over, "metrics": table, "wall_s": wall,
                     "events": {v: [(round(e[0], 6), e[1]) for e in r.events] for v, r in runs.items()}}
    return out


def relative(a: float, b: float) -> float:
    """Returns |a - b| / |b| (|a - b| where b is 0)."""
    return abs(a - b) / abs(b) if b != 0.0 else abs(a - b)


def markdown(study: dict) -> str:
    """Returns the study as a markdown table: each metric's reference value and each variant's
    relative difference from it."""
    lines = ["| case | metric | float64 | " + " | ".join(VARIANTS) + " |",
             "|---|---|---:|" + "---:|" * len(VARIANTS)]
    for case, row in study.items():
        for metric, vals in row["metrics"].items():
            ref = vals["float64"]
            cells = [f"{relative(vals[v], ref):.1e}" for v in VARIANTS]
            lines.append(f"| {case} | {metric} | {ref:.6g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    """Runs the study, prints its table and writes it to the JSON file given (or precision.json)."""
    argv = sys.argv[1:] if argv is None else argv
    path = Path(argv[0] if argv else "precision.json")
    study = run_study(progress=lambda c, v, s: print(f"{c}: {v} {s:.1f} s", file=sys.stderr, flush=True))
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(study, indent=1))
    tmp.replace(path)
    print(markdown(study))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
