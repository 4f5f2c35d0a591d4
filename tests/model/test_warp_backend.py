"""The warp backend (sim.backend = warp): the batch engine's tasks with every tick's physics steps
taken by MuJoCo Warp over all worlds of the batch at once, on Warp's CPU device here.

Needs the warp extra (pip install ".[warp]"); without it the tests of what the backend says and
how its parameters are checked still run, the others skip. Warp keeps its compiled kernels in its
cache: with a warm cache this file takes about a minute on two loaded cores.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from flyfish_mj.params import Params
from flyfish_mj.sim import engine, warp_kernel

needs_warp = pytest.mark.skipif(not warp_kernel.available(), reason="the warp extra is not installed")


def _cli(*argv: str, block_warp: bool = False, timeout: float = 600) -> subprocess.CompletedProcess:
    pre = "sys.modules['warp'] = None; sys.modules['mujoco_warp'] = None\n" if block_warp else ""
    script = "import sys\n" + pre + "from flyfish_mj.cli import main\nraise SystemExit(main(sys.argv[1:]))\n"
    return subprocess.run([sys.executable, "-c", script, *argv], capture_output=True, text=True, timeout=timeout)


def test_without_the_extra_simulate_backend_warp_says_how_to_install_it_and_exits_2():
    out = _cli("simulate", "--backend", "warp", "--json", block_warp=True)
    assert out.returncode == 2, out.stderr
    assert 'pip install "flyfish_mj[warp]"' in out.stderr
    assert out.stdout == ""
    bench = _cli("bench", "--backend", "warp", "--json", block_warp=True)
    assert bench.returncode == 2 and 'pip install "flyfish_mj[warp]"' in bench.stderr and bench.stdout == ""


def test_the_backend_parameters_are_checked():
    bad = _cli("simulate", "--set", "sim.backend=gpu", "--json")
    assert bad.returncode == 2 and "sim.backend" in bad.stderr and "warp" in bad.stderr and bad.stdout == ""
    inert = _cli("simulate", "--device", "cpu", "--json")  # a device without the warp backend does nothing
    assert inert.returncode == 2 and "sim.device" in inert.stderr and inert.stdout == ""
    worlds = _cli("simulate", "--worlds", "0")
    assert worlds.returncode == 2 and "--worlds" in worlds.stderr
    with pytest.raises(ValueError, match="one backend"):
        engine.Worlds([Params(), Params().replace(**{"sim.backend": "warp"})])


WARP = {"sim.backend": "warp", "sim.device": "cpu"}
# every task (sim/tasks), a batch of a world or two each (parameter overrides; a batch is one model:
# still water and a sea, whose constants and surface geom differ, are batches of their own)
TASKS = {
    "glide": [{}, {"scenario.discharge_angle": 20.0, "scenario.fold_at_apex": True}],
    "escape": [{"scenario.kind": "escape"}],
    "float": [{"scenario.kind": "float", "scenario.duration": 1.0},
              {"scenario.kind": "float", "scenario.duration": 1.0, "hydro.crossflow_cd": 1.6}],
    "float in waves": [{"scenario.kind": "float", "scenario.duration": 1.0, "waves.kind": "regular",
                        "waves.height": 0.2, "waves.period": 2.0}],
    "glide in a douglas2 sea": [{"scenario.discharge_angle": 45.0, "waves.kind": "spectrum", "waves.height": 0.3,
                                 "waves.period": 2.74}],
    "mission": [{"scenario.kind": "mission", "scenario.hops": 1}],
}


def _numbers(result) -> dict[str, float]:
    return {k: float(v) for k, v in result.metrics.items() if isinstance(v, (int, float)) and v is not None}


@needs_warp
@pytest.mark.parametrize("kind", list(TASKS))
def test_every_tasks_metrics_on_the_warp_backend_are_the_cpu_engines_within_the_studied_tolerance(kind):
    from flyfish_mj.sim.warp_engine import METRIC_TOLERANCE

    cases = [Params().replace(**c) for c in TASKS[kind]]
    ref = engine.run_to_end(engine.Worlds(cases))  # the CPU engine (sim.backend = mujoco)
    w = engine.Worlds([p.replace(**WARP) for p in cases])
    got = engine.run_to_end(w)
    # one MuJoCo Warp batch call per engine tick, for every world of the batch (not one per world)
    assert w.integrate.launches == int(w.ticks.max()) and w.integrate.worlds.nworld == len(cases)
    for r, g in zip(ref, got):
        assert r.status == g.status == "ok", g.message
        assert [e[1] for e in g.events] == [e[1] for e in r.events]
        want, have = _numbers(r), _numbers(g)
        assert want.keys() == have.keys()
        for k, v in want.items():  # (the entry peaks included: both read them after every physics step)
            assert have[k] == pytest.approx(v, rel=METRIC_TOLERANCE, abs=1e-9), k
        assert have != want  # float32 integration after all


@needs_warp
def test_a_world_in_a_warp_batch_is_that_world_alone():
    p = [Params().replace(**WARP, **{"scenario.discharge_angle": a, "scenario.duration": 0.6}) for a in (35.0, 50.0)]
    alone = engine.run_to_end(engine.Worlds([p[1]]))[0]
    both = engine.run_to_end(engine.Worlds(p))
    assert both[1].metrics == alone.metrics
    assert both[0].metrics != both[1].metrics


@needs_warp
def test_a_batch_of_different_bodies_is_refused():
    from flyfish_mj.errors import ConfigError

    p = [Params().replace(**WARP), Params().replace(**WARP, **{"robot.mass": 0.4})]
    w = engine.Worlds(p)
    with pytest.raises(ConfigError, match="one model"):
        engine.run_to_end(w)


@needs_warp
def test_simulate_backend_warp_gives_the_glide_and_the_first_hop_within_half_a_percent():
    for extra, key in ((("--discharge-angle", "35"), "glide_distance_m"),
                       (("--scenario", "mission", "--set", "scenario.hops=1"), "glide_distance_m")):
        ref = _cli("simulate", "--json", *extra)
        got = _cli("simulate", "--backend", "warp", "--device", "cpu", "--json", *extra)
        assert ref.returncode == 0 and got.returncode == 0, got.stderr
        a, b = json.loads(ref.stdout), json.loads(got.stdout)
        assert b[key] == pytest.approx(a[key], rel=0.005)
        assert b["status"] == "ok"


@needs_warp
def test_bench_backend_warp_reports_worlds_rates_and_the_device():
    out = _cli("bench", "--backend", "warp", "--device", "cpu", "--worlds", "2", "--json",
               "--set", "scenario.duration=0.3")
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["worlds"] == 2 and res["device"] == "cpu" and res["device_name"]
    assert res["runs_ok"] == 2
    assert res["glides_per_s"] > 0 and res["steps_per_s"] > 0
    assert np.isclose(res["steps_per_s"], res["physics_steps"] / res["wall_s"], rtol=0.01)


@needs_warp
def test_simulate_worlds_runs_one_batch_of_the_same_run():
    one = _cli("simulate", "--backend", "warp", "--device", "cpu", "--duration", "0.4", "--json")
    three = _cli("simulate", "--backend", "warp", "--device", "cpu", "--worlds", "3", "--duration", "0.4", "--json")
    assert one.returncode == three.returncode == 0, three.stderr
    a, b = json.loads(one.stdout), json.loads(three.stdout)
    a.pop("wall_time_s"), b.pop("wall_time_s")
    assert a == b
