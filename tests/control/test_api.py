"""The control API (Simulation): bad input gets a clear exception naming what is allowed, two
runs alive at once share the native kernel, a copy (deepcopy, pickle) continues exactly, and the
controller study runs end to end."""

import copy
import pickle

import numpy as np
import pytest

from flyfish_mj import Params
from flyfish_mj.sim.callback import FluidCallback
from flyfish_mj.sim.simulation import Simulation


def test_bad_commands_name_what_is_allowed():
    with Simulation(Params()) as sim:
        with pytest.raises(RuntimeError, match="reset"):
            sim.step()
        with pytest.raises(RuntimeError, match="reset"):
            sim.command(throttle=0.5)
        sim.reset()
        cases = [
            (dict(wing_opening_deg=120), r"wing_opening_deg = 120.0 is not allowed: 0 \.\.\. 90 deg"),
            (dict(wing_opening_deg=float("nan")), r"wing_opening_deg = nan is not allowed: 0 \.\.\. 90 deg"),
            (dict(pelvic_deg=(1, 2, 3)), r"pelvic_deg must be one number or a \(left, right\) pair \(deg\), got 3 values"),
            (dict(pelvic_deg=[[1, 2]]), r"pelvic_deg must be one number or a \(left, right\) pair \(deg\), got \[\[1, 2\]\]"),
            (dict(wing_opening_deg="45"), r"wing_opening_deg must be one number or a \(left, right\) pair \(deg\), got '45'"),
            (dict(throttle=0.5 + 0.1j), r"throttle must be one number, got \(0.5\+0.1j\)"),
            (dict(pelvic_deg=[True, 3]), r"pelvic_deg must be one number or a \(left, right\) pair"),
            (dict(pelvic_deg=-45), r"pelvic_deg = -45.0 is not allowed: -30 \.\.\. 30 deg"),
            (dict(throttle=(0.2, 0.3)), r"throttle must be one number"),
            (dict(throttle=2), r"throttle = 2.0 is not allowed: 0 \.\.\. 1"),
            (dict(wing_volume_ml=5), r"wing_volume_ml = 5.0 is not allowed: 0 \.\.\. 2 mL"),
            (dict(wing_volume_ml="full"), r"wing_volume_ml must be one number or a \(left, right\) pair"),
            (dict(throttle=True), r"throttle must be one number, got True"),
            (dict(wing_volume_ml=1, wing_opening_deg=45), "not both"),
        ]
        for kw, msg in cases:
            with pytest.raises(ValueError, match=msg):
                sim.command(**kw)
        with pytest.raises(ValueError, match="positive integer"):
            sim.step(ticks=0)
        # numpy numbers and one-element arrays are one number; a refused call changes nothing
        for value in (np.float32(45), np.array([45.0]), [45.0], np.int64(45)):
            sim.command(wing_opening_deg=value)
            assert sim.controller.target_ml[0] == sim.controller.target_ml[1] > 0.0
        before = list(sim.controller.target_ml)
        with pytest.raises(ValueError, match="pelvic_deg = 99.0"):
            sim.command(wing_opening_deg=10, pelvic_deg=99)
        assert sim.controller.target_ml == before
        sim.command(wing_opening_deg=(80, 90), pelvic_deg=5)
        sim.step(ticks=3)
        sim.finish()
        for call in (lambda: sim.step(), lambda: sim.command(throttle=0.0)):
            with pytest.raises(RuntimeError, match="finished"):
                call()


def test_two_runs_alive_at_once_share_the_native_kernel():
    pa = Params().replace(**{"scenario.discharge_angle": 30.0})
    pb = Params().replace(**{"scenario.discharge_angle": 40.0, "scenario.ground_effect": False})

    def alone(p):
        with Simulation(p) as s:
            s.reset()
            for _ in range(60):
                s.step(observe=False)
            return s.data.qpos.copy()

    ref = [alone(pa), alone(pb)]
    a, b = Simulation(pa), Simulation(pb)
    a.reset()
    b.reset()
    for _ in range(60):  # interleaved, as a vector env steps them
        a.step(observe=False)
        b.step(observe=False)
    assert np.array_equal(a.data.qpos, ref[0]) and np.array_equal(b.data.qpos, ref[1])
    a.close()
    b.step()  # still installed for b
    b.close()
    assert FluidCallback.live() == {"native": 0, "python": 0}


@pytest.mark.parametrize("kind", ["glide", "mission"])
def test_a_copied_run_continues_exactly(kind):
    rng = np.random.default_rng(1)
    cmds = [dict(wing_opening_deg=float(rng.uniform(0, 90)), pelvic_deg=float(rng.uniform(-30, 30)),
                 throttle=float(rng.uniform(0, 1))) for _ in range(120)]
    sim = Simulation(Params().replace(**{"scenario.kind": kind}))
    sim.reset()
    for c in cmds[:30]:
        sim.command(**c)
        sim.step(observe=False)
    sims = [sim, copy.deepcopy(sim), pickle.loads(pickle.dumps(sim))]
    # its own MjData; the model is its design's, shared read-only by every world of the design
    # (the batch engine steps the design's water and air copies and never writes the model)
    assert sims[1].data is not sim.data and sims[2].data is not sim.data
    runs = []
    for s in sims:
        out = []
        for c in cmds[30:]:
            s.command(**c)
            obs = s.step()
            out.append(np.concatenate([np.ravel(np.asarray(v, float)) for v in obs.values()]))
        res = s.finish()
        runs.append((np.array(out), res.metrics, res.events))
    for out, metrics, events in runs[1:]:
        assert np.array_equal(out, runs[0][0]) and metrics == runs[0][1] and events == runs[0][2]
    for s in sims:
        s.close()
    assert FluidCallback.live() == {"native": 0, "python": 0}  # every copy closed its callback


def test_a_run_with_observers_is_not_copied(tmp_path):
    from flyfish_mj.mcap.logger import McapLogger

    log = McapLogger(tmp_path / "r.mcap")
    try:
        with Simulation(Params(), observers=(log,)) as sim:
            sim.reset()
            with pytest.raises(TypeError, match="observers cannot be copied or pickled"):
                copy.deepcopy(sim)
    finally:
        log.close()  # the run never finishes: its file (and its signal handlers) go


def test_python_kernel_runs_one_at_a_time():
    p = Params().replace(**{"sim.kernel": "python"})
    a = Simulation(Params())
    a.reset()
    b = Simulation(p)  # a new model compiled while a run is installed (this crashed once)
    with pytest.raises(RuntimeError, match="several runs at once need the native kernel"):
        b.reset()
    a.close()


def test_controller_study_runs(tmp_path):
    from flyfish_mj.studies import controllers as c
    from flyfish_mj.studies.reproduce import Report

    steps = []
    study = c.run_study(glide_iterations=1, escape_iterations=1, sweep_angles=(30.0, 35.0),
                        sweep_openings=(60.0, 90.0), escape_angles=(15.0,), popsize=3, progress=steps.append)
    # reproduce's progress bar: one step per exit angle swept and per CMA-ES generation
    assert sum(steps) == c.study_steps(1, 1, (30.0, 35.0), (15.0,)) == 4
    ol = study["open_loop"]
    assert (ol["best_angle_deg"], ol["best_opening_deg"]) == (35.0, 90.0)
    assert ol["best_distance_m"] == pytest.approx(ol["simulate_distance_m"], abs=1e-9)
    e = study["escape"][0]
    assert e["post_apex_m"] <= e["fold_at_apex_m"] + 1e-12  # CMA-ES starts from the fold and keeps the best
    figs = c.figures(study, tmp_path)
    res = c.report_section(Report(stream=open("/dev/null", "w")), study, figs)
    assert all(p.is_file() for p in figs) and "trajectory" not in res["glide"]


def test_controller_study_on_two_workers_is_the_study_on_one():
    # each CMA-ES generation as batches on two threads: the same returns, so the same search
    from flyfish_mj.studies import controllers as c

    kw = dict(glide_iterations=2, escape_iterations=2, sweep_angles=(35.0,), sweep_openings=(90.0,),
              escape_angles=(15.0,), popsize=4)
    one, two = c.run_study(**kw), c.run_study(**kw, workers=2)
    assert two["glide"]["params"] == one["glide"]["params"] and two["glide"]["history"] == one["glide"]["history"]
    assert two["escape"][0]["params"] == one["escape"][0]["params"]
    assert two["escape"][0]["post_apex_m"] == one["escape"][0]["post_apex_m"]


def test_the_controller_studys_batched_episodes_are_its_lone_episodes():
    # CMA-ES generations and the open-loop grid run as batches (studies/controllers.batch_rollouts):
    # every episode's return and info is the lone env's rollout, to the bit
    from flyfish_mj.studies import controllers as c

    rng = np.random.default_rng(4)
    X = [rng.normal(0.0, 0.5, c.N_PARAMS) for _ in range(3)]
    for task, starts in (("Glide", [(35.0, 90.0), (35.0, 90.0), (25.0, 60.0)]), ("Escape", [(15.0, 90.0)] * 3)):
        got = c.batch_rollouts(task, Params(), [{"exit_angle_deg": a, "initial_wing_deg": w} for a, w in starts],
                               c._policies(c._layout(), X))
        for (a, w), x, g in zip(starts, X, got):
            env = c.make_env(task, Params(), a, initial_wing=w)
            want = c.policy_rollout(env, x)
            env.close()
            assert g["return"] == want["return"] and g["info"]["t"] == want["info"]["t"]
            assert g["info"]["metrics"] == want["info"]["metrics"]
    key = c.env_key("Glide", Params(), 35.0, 90.0)
    assert c.batch_returns(key, X[:2]) == [g["return"] for g in c.batch_rollouts(
        "Glide", Params(), [{"exit_angle_deg": 35.0, "initial_wing_deg": 90.0}] * 2, c._policies(c._layout(), X[:2]))]


def test_observation_keys_are_the_documented_ones_and_depth_is_zero_in_the_air():
    from pathlib import Path

    import numpy as np

    from flyfish_mj.sim import observation as ob

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert ob.markdown_table() in readme  # the README's table is the module's
    sensors = [k for k, *_ in ob.SENSOR_KEYS]
    with Simulation(Params()) as sim:
        obs = sim.reset()
        assert list(obs) == sensors + [k for k, *_ in ob.STATE_KEYS]
        assert list(sim.observation(full=False)) == sensors
        for key, _, shape, _ in ob.SENSOR_KEYS + ob.STATE_KEYS:
            assert (np.shape(obs[key]) == () if shape == "float" else str(np.shape(obs[key])) == shape), key
        high = obs
        while not sim.done and sim.metrics.glide_end_t is None:
            obs = sim.step()
            if obs["cg"][2] > high["cg"][2]:
                high = obs
    assert high["cg"][2] > 2.0 and high["depth_m"] == 0.0  # the apex of the 35° glide: in the air
    assert high["pressure_pa"] == 101325.0
