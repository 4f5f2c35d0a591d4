"""The batch engine (sim/engine.py) and the task registry: every world of a batch is the run
`simulate` makes of its parameters alone, to the last bit, for every task; a scenario added as
one module runs everywhere the built-in ones do."""

import importlib
import math

import numpy as np
import pytest

from flyfish_mj import registry
from flyfish_mj.errors import ConfigError
from flyfish_mj.params import Params, load_params
from flyfish_mj.sim import engine
from flyfish_mj.sim.simulate import simulate, simulate_many

P = Params()
WAVES = {"waves.kind": "regular", "waves.height": 0.1, "waves.period": 1.5}
CASES = {
    "glide": [{"scenario.discharge_angle": 20.0, "scenario.wing_angle": 60.0},
              {"scenario.discharge_angle": 35.0, "scenario.fold_at_apex": True},
              {"scenario.discharge_angle": 50.0, "scenario.speed": 8.0, "scenario.fold_time": 0.4},
              {"scenario.discharge_angle": 30.0, "robot.mass": 0.33},  # another design in the same batch
              {**WAVES, "scenario.wave_phase": "crest"}],
    "float": [{"scenario.duration": 1.0}, {"scenario.duration": 0.7, "robot.mass": 0.33}],
    "escape": [{"scenario.discharge_angle": 25.0}, {"scenario.discharge_angle": 40.0, "scenario.wing_angle": 70.0}],
    "mission": [{"scenario.duration": 9.0}, {"scenario.discharge_angle": 30.0, "scenario.duration": 9.0},
                {**WAVES, "scenario.exit_on_crest": True, "scenario.duration": 9.0}],
}


def _params(kind, ov):
    return P.replace(**{"scenario.kind": kind, **ov})


def _same(a, b):
    """Asserts two Results are the same run: metrics, events, steps, trajectory, to the bit."""
    assert a.status == b.status and a.message == b.message and a.steps == b.steps
    assert a.metrics == b.metrics  # floats compared exactly (None where not reached)
    assert a.events == b.events
    assert a.trajectory.keys() == b.trajectory.keys()
    for k in a.trajectory:
        assert np.array_equal(a.trajectory[k], b.trajectory[k]), k


def test_every_builtin_scenario_is_a_registered_task():
    assert set(CASES) <= set(registry.kinds())
    for kind in CASES:
        info = registry.info(kind)
        assert info.task.kind == kind and info.phases and set(info.reads) <= set(registry.SCENARIO_KEYS)
    with pytest.raises(KeyError, match="known: glide"):
        registry.info("no_such_kind")


@pytest.mark.parametrize("kind", sorted(CASES))
def test_batch_worlds_equal_single_runs(kind):
    params = [_params(kind, ov) for ov in CASES[kind]]
    alone = [simulate(p) for p in params]
    assert all(r.status == "ok" for r in alone)
    one_batch = simulate_many(params, threads=1, chunk=len(params))  # all worlds in lockstep
    threaded = simulate_many(params, threads=2, chunk=1 if kind == "mission" else 2)  # sub-batches, 2 threads
    for a, b, c in zip(alone, one_batch, threaded):
        _same(a, b)
        _same(a, c)
    # the worlds differ (the comparison is not between copies of one run)
    assert len({r.steps for r in alone} | {repr(r.metrics) for r in alone}) > 1


def test_a_batch_of_many_tasks_is_grouped_and_kept_in_order():
    params = [_params("glide", CASES["glide"][0]), _params("float", CASES["float"][0]),
              _params("escape", CASES["escape"][0]), _params("glide", CASES["glide"][1])]
    seen = []
    out = simulate_many(params, threads=2, progress=lambda i, r: seen.append(i))
    assert sorted(seen) == [0, 1, 2, 3]
    for p, r in zip(params, out):
        _same(simulate(p), r)


def test_the_python_reference_kernel_batch_equals_its_single_runs():
    params = [_params("glide", ov) for ov in CASES["glide"][:2]]
    params = [p.replace(**{"sim.kernel": "python", "scenario.duration": 0.3}) for p in params]
    for a, b in zip((simulate(p) for p in params), simulate_many(params)):
        _same(a, b)


def test_the_native_tick_equals_the_python_tick():
    # the compiled stepper (MuJoCo's functions called from numba) takes the same steps as
    # MuJoCo's Python bindings: the same run, bit for bit
    p = _params("glide", CASES["glide"][1]).replace(**{"scenario.duration": 0.6})
    a = engine.Worlds([p])
    b = engine.Worlds([p])
    ra = engine.run_to_end(a)[0]
    orig = engine.Worlds.tick

    def python_tick(self, sel):
        kernel, self.kernel = self.kernel, "python-steps"
        try:
            return orig(self, sel)
        finally:
            self.kernel = kernel

    engine.Worlds.tick = python_tick
    try:
        rb = engine.run_to_end(b)[0]
    finally:
        engine.Worlds.tick = orig
    _same(ra, rb)


def test_design_cache_shares_one_model_per_design():
    a, b = engine.design(P), engine.design(P.replace(**{"scenario.discharge_angle": 10.0}))
    assert a is b  # the scenario is not part of the design
    c = engine.design(P.replace(**{"robot.mass": 0.33}))
    assert c is not a and c.C != a.C  # another design: its own model and constants block


def test_a_scenario_added_as_one_module(capsys):
    mod = importlib.import_module("drop_task")  # tests/scenario/drop_task.py: the whole scenario
    assert "drop" in registry.kinds()
    info = registry.info("drop")
    assert info.task is mod.Drop and registry.phase_code("falling") >= registry.FIRST_NEW_CODE
    # params take it (and refuse the scenario keys it does not read), the CLI offers it
    p = load_params(None, {"scenario.kind": "drop", "scenario.duration": 2.0})
    with pytest.raises(ConfigError, match="does not read scenario.speed"):
        load_params(None, {"scenario.kind": "drop", "scenario.speed": 3.0})
    res = simulate(p)
    g = p.environment.gravity
    fall = math.sqrt(2.0 * mod.DROP_HEIGHT_M / g)
    # a 1 m fall in air: drag only slows it (never faster than in vacuum), by a few per cent at < 4.5 m/s
    assert fall <= res.metrics["fall_time_s"] <= 1.03 * fall
    assert 0.95 * g * fall <= res.metrics["impact_speed_mps"] <= g * fall
    assert res.events[-1][1] == "contact" and res.trajectory["phase"][0] == "falling"
    for a, b in zip([simulate(p), simulate(p.replace(**{"robot.mass": 0.33}))],
                    simulate_many([p, p.replace(**{"robot.mass": 0.33})], threads=2)):
        _same(a, b)
    from flyfish_mj.cli import main

    assert main(["simulate", "--scenario", "drop", "--duration", "2", "--json"]) == 0
    assert '"fall_time_s"' in capsys.readouterr().out


def _run(params, compiled):
    w = engine.Worlds(params)
    w.compiled_ticks = compiled
    return engine.run_to_end(w)


@pytest.mark.parametrize("kind", sorted(CASES))
def test_the_compiled_quiet_ticks_equal_the_numpy_ticks(kind):
    # sim/quiet.py runs the ticks where no world has an event in native code; the engine's numpy
    # code runs every tick when compiled_ticks is off: the same runs, bit for bit, alone and batched
    params = [_params(kind, ov) for ov in CASES[kind]]
    assert engine.Worlds(params[:1]).quiet_ready()
    for p in params:
        a, b = _run([p], True)[0], _run([p], False)[0]
        _same(a, b)
        assert (a.water_steps, a.entry_steps) == (b.water_steps, b.entry_steps)
    for a, b in zip(_run(params, True), _run(params, False)):
        _same(a, b)


def test_a_task_that_changes_a_quiet_method_runs_its_ticks_in_numpy():
    from flyfish_mj.sim.tasks.glide import Glide

    class Late(Glide):
        def before_tick(self, w, sel):
            super().before_tick(w, sel)

    assert engine.quiet_code(Glide) == engine.QUIET_CODES["glide"] and engine.quiet_code(Late) == -1
    assert engine.quiet_code(registry.info("escape").task) == engine.QUIET_CODES["escape"]


class _Recorder:
    """An observer that keeps what it sees at every tick."""

    def __init__(self):
        self.seen = []

    def start(self, run):
        self.seen.append(("start", run.t, run.step))

    def step(self, run):
        c = run.controller
        self.seen.append((run.t, run.step, c.phase, run.data.qpos.tobytes(), tuple(c.volumes_ml), c.pelvic))

    def event(self, run, t, name, text):
        self.seen.append(("event", t, name))

    def finish(self, run, result):
        self.seen.append(("finish", run.t, run.step, result.steps))


@pytest.mark.parametrize("kind", ["glide", "mission"])
def test_observers_see_every_tick_of_the_compiled_quiet_ticks(kind):
    p = _params(kind, CASES[kind][1])
    seen = []
    for compiled in (True, False):
        rec = _Recorder()
        w = engine.Worlds([p], observers=[(rec,)])
        w.compiled_ticks = compiled
        res = engine.run_to_end(w)[0]
        seen.append((rec.seen, res))
    (a, ra), (b, rb) = seen
    _same(ra, rb)
    assert a == b
    steps = [r[1] for r in a if not isinstance(r[0], str)]
    assert steps == list(range(1, len(steps) + 1)) and len(steps) > 100  # every tick, in order


@pytest.mark.parametrize("kind", ["glide", "mission"])
def test_an_mcap_log_is_the_same_on_the_compiled_quiet_ticks(tmp_path, kind):
    # the logger says which ticks it samples (ticks_to_next), so the quiet ticks between run
    # unobserved: every message of the file is what the numpy ticks, seen at every tick, log
    from mcap.reader import make_reader

    from flyfish_mj.mcap.logger import McapLogger

    p = _params(kind, CASES[kind][0])
    msgs = []
    for compiled in (True, False):
        path = tmp_path / f"{compiled}.mcap"
        w = engine.Worlds([p], observers=[(McapLogger(path),)])
        w.compiled_ticks = compiled
        engine.run_to_end(w)
        with open(path, "rb") as f:
            msgs.append([(ch.topic, m.log_time, m.data) for _, ch, m in make_reader(f).iter_messages()])
    assert len(msgs[0]) > 100 and msgs[0] == msgs[1]
