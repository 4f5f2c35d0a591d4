"""The compiled kernel (sim.kernel = native) against the plain-Python reference it is built from,
and the hook as MuJoCo users use MuJoCo.

The native hook is numba's compilation of the same physics source (sim/native.py), reading
MuJoCo's structs at the offsets its headers give: every test here holds it to the Python kernel's
floats, bit for bit, over random states, whole runs of every scenario and runs in threads; and
holds the hook to MuJoCo's own tools beside it — other models, copies and pickles, threads that
compile, mujoco.rollout, the partial pipelines and finite differences. What could crash runs in a
process of its own, so a segmentation fault fails the test instead of ending pytest.
"""

from __future__ import annotations

import ctypes
import json
import os
import pickle
import subprocess
import sys
import threading

import mujoco
import numpy as np
import pytest

from flyfish_mj.params import Params
from flyfish_mj.physics import layout as L
from flyfish_mj.sim import mjabi, native
from flyfish_mj.sim.callback import FluidCallback, bare_model, fluid_block
from flyfish_mj.sim.model import load_model
from flyfish_mj.sim.simulate import simulate
from flyfish_mj.sim.simulation import Simulation, model_for

pytestmark = pytest.mark.skipif(not native.available(), reason="numba is not installed")


def _random_state(model, data, rng, depth_range=(-0.25, 0.35)):
    """Puts data in a random state around the surface: pose, velocities, wings, fins, throttle."""
    mujoco.mj_resetData(model, data)
    q = data.qpos
    q[0:3] = (rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(*depth_range))
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    for j in range(model.njnt):
        # (int(): a numpy integer is not `in` a tuple of MuJoCo's enums, and the hinges stayed folded)
        if int(model.jnt_type[j]) in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE) and model.jnt_limited[j]:
            lo, hi = model.jnt_range[j]
            q[model.jnt_qposadr[j]] = rng.uniform(lo, hi)
    data.qvel[:] = rng.normal(scale=2.0, size=model.nv)
    data.qvel[0] += rng.uniform(0.0, 10.0)
    data.ctrl[:] = rng.uniform(0.0, 1.0, size=model.nu)
    mujoco.mj_forward(model, data)


def _run(script: str, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """Runs a Python script in a process of its own (a crash is its exit code, not pytest's)."""
    return subprocess.run([sys.executable, "-c", script, *args], capture_output=True, text=True, timeout=timeout)


def test_native_evaluates_the_python_kernels_floats_on_random_states():
    params = Params()
    _, model = model_for(params)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(7)
    cb = FluidCallback(model, data, kernel="python")
    with FluidCallback(model, data, kernel="native") as nat:
        wet = 0
        for _ in range(300):
            _random_state(model, data, rng)
            ref = np.array(cb._evaluate(data))
            got = np.array(nat.evaluate())
            np.testing.assert_array_equal(got, ref)
            wet += data.qpos[2] < 0.05
    assert wet > 100  # the states crossed the surface, not only air


def test_the_hook_in_a_step_is_the_python_reference_in_a_step():
    # the whole hook (state, loads, qfrc_passive, the added mass into M, mj_factorM): native and
    # Python give the same MjData after mj_forward, to the last bit
    _, model = model_for(Params())
    rng = np.random.default_rng(3)
    a, b = mujoco.MjData(model), mujoco.MjData(model)
    for _ in range(40):
        _random_state(model, a, rng)
        mujoco.mj_copyData(b, model, a)
        with FluidCallback(model, a, kernel="native"):
            mujoco.mj_forward(model, a)
        with FluidCallback(model, b, kernel="python"):
            mujoco.mj_forward(model, b)
        for name in ("qfrc_passive", "M", "qLD", "qacc", "userdata"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def _trajectory_equal(a, b):
    assert a.status == b.status
    assert a.metrics == b.metrics
    assert [e[:2] for e in a.events] == [e[:2] for e in b.events]
    for k in a.trajectory:
        np.testing.assert_array_equal(a.trajectory[k], b.trajectory[k], err_msg=k)


@pytest.mark.parametrize("kind,overrides", [
    ("glide", dict(scenario__discharge_angle=35.0)),
    ("glide", dict(scenario__discharge_angle=15.0, scenario__fold_at_apex=True)),
    ("float", dict(scenario__duration=1.5)),
    ("mission", dict(scenario__duration=3.0, scenario__hops=1)),
])
def test_whole_runs_are_the_same_with_either_kernel(kind, overrides):
    p = Params().replace(scenario__kind=kind, **overrides)
    py = simulate(p.replace(sim__kernel="python"))
    nat = simulate(p.replace(sim__kernel="native"))
    assert py.status == "ok" and len(py.trajectory["t"]) > 100
    _trajectory_equal(nat, py)


def test_runs_in_threads_are_the_runs_alone():
    """Native runs share MuJoCo's hook: two runs at once in two threads give what each gives alone."""
    ps = [Params().replace(scenario__discharge_angle=a) for a in (20.0, 45.0)]
    alone = [simulate(p) for p in ps]
    out: list = [None, None]
    errors: list = []

    def run(i):
        try:
            out[i] = simulate(ps[i])
        except Exception as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    for a, b in zip(alone, out):
        _trajectory_equal(b, a)
    assert alone[0].metrics["glide_distance_m"] != alone[1].metrics["glide_distance_m"]


def test_a_run_beside_a_thread_that_compiles_is_the_run_alone():
    # MuJoCo's compiler steps every new model once; the hook stays installed through it, so a
    # run never loses its loads while another thread builds models (it lost its buoyancy and
    # ended 7.8 m away in z when compiling switched the hook off)
    # (10 s of floating: ~0.3 s of CPU on the compiled quiet ticks, several models' compile time)
    p = Params().replace(scenario__kind="float", scenario__duration=10.0)
    alone = simulate(p)
    done = threading.Event()
    built: list = []
    errors: list = []

    def build():
        try:
            k = 0
            while not done.is_set():
                arm = (0.8, 0.9, 1.1, 1.2)[k % 4] * Params().robot.wing_arm_length
                q = Params().replace(robot__wing_arm_length=arm, robot__mass=0.35 + 0.001 * k)
                built.append(load_model(q))
                Simulation(q.replace(scenario__discharge_angle=30.0)).close()
                k += 1
        except Exception as e:  # noqa: BLE001 - reported below
            errors.append(e)

    t = threading.Thread(target=build)
    t.start()
    try:
        while not built and not errors:  # the builder under way before the run starts
            threading.Event().wait(0.01)
        n0 = len(built)
        beside = simulate(p)
        during = len(built) - n0
    finally:
        done.set()
        t.join()
    assert not errors, errors
    assert during >= 2  # models compiled while the run stepped
    _trajectory_equal(beside, alone)


_FOREIGN = """
import json, sys
import mujoco, numpy as np
from flyfish_mj.physics import layout as L
xml = '''<mujoco><size nuserdata="3000"/>
  <custom><numeric name="n" data="{data}"/><numeric name="s" data="{stale}"/>
    <tuple name="t"><element objtype="body" objname="b" prm="{magic}"/></tuple></custom>
  <worldbody><body name="b" pos="0 0 1"><freejoint/><geom size=".1" mass="1"/>
    <body pos=".2 0 0"><joint name="h" axis="0 1 0" damping="0.5" stiffness="1"/><geom size=".05" mass=".1"/></body>
  </body></worldbody></mujoco>'''
stale = [L.MAGIC, L.SIGNATURE + 1.0] + [3.0] * (L.N_FIXED + 50)
stale[L.C_N_TOTAL] = len(stale)
m = mujoco.MjModel.from_xml_string(xml.format(data=" ".join(["3"] * 4000), stale=" ".join(repr(v) for v in stale),
                                              magic=repr(L.MAGIC)))

def roll(n):
    d = mujoco.MjData(m)
    d.qvel[:] = (1.0, 0.5, 2.0, 0.3, -0.2, 0.1, 0.4)
    for _ in range(n):
        mujoco.mj_step(m, d)
    return d.qpos.tolist() + d.qvel.tolist() + d.qfrc_passive.tolist()

ref = roll(300)  # MuJoCo's own passive forces: no hook installed yet
from flyfish_mj.params import Params
from flyfish_mj.sim.simulate import simulate
from flyfish_mj.sim.simulation import Simulation
with Simulation(Params()) as sim:  # a live flyfish run: the hook installed
    sim.reset()
    sim.step(ticks=20, observe=False)
    beside = roll(300)
    sim.step(ticks=20, observe=False)
    live = sim.data.qpos.tolist()
print(json.dumps({"same": beside == ref, "live": live}))
"""


def test_a_foreign_model_with_numeric_data_beside_a_live_run_gets_mujocos_own_forces():
    # a model whose numeric blocks are 3s (the old hook took it for its own and crashed: -11), with
    # a block that starts like a stale flyfish model's and a tuple with the magic prm but other
    # objects: the hook leaves it exactly to MuJoCo, and the live run goes on as alone
    p = _run(_FOREIGN)
    assert p.returncode == 0, (p.returncode, p.stderr[-3000:])
    out = json.loads(p.stdout.strip().splitlines()[-1])
    assert out["same"] is True
    with Simulation(Params()) as sim:
        sim.reset()
        sim.step(ticks=40, observe=False)
        assert sim.data.qpos.tolist() == out["live"]


_PICKLED = """
import json, pickle, sys
import mujoco
from flyfish_mj.sim import native
native.install()  # a worker of the project: the hook installed (nothing else set up)
model, data = pickle.loads(open(sys.argv[1], "rb").read())
for _ in range(200):
    mujoco.mj_step(model, data)
print(json.dumps({"qpos": data.qpos.tolist(), "qvel": data.qvel.tolist(), "t": data.time}))
"""


def test_a_pickled_model_steps_the_same_in_a_spawned_process(tmp_path):
    # nothing process-specific in the model: its constants and resolved objects travel with it
    with Simulation(Params().replace(scenario__discharge_angle=25.0)) as sim:
        sim.reset()
        sim.step(ticks=5, observe=False)
        blob = pickle.dumps((sim.model, sim.data))
        model, data = pickle.loads(blob)
    path = tmp_path / "run.pkl"
    path.write_bytes(blob)
    p = _run(_PICKLED, str(path))
    assert p.returncode == 0, (p.returncode, p.stderr[-3000:])
    got = json.loads(p.stdout.strip().splitlines()[-1])
    native.install()
    for _ in range(200):
        mujoco.mj_step(model, data)
    assert got == {"qpos": data.qpos.tolist(), "qvel": data.qvel.tolist(), "t": data.time}
    bare = bare_model(model)  # and the loads were there: the bare model goes elsewhere
    d2 = pickle.loads(blob)[1]
    for _ in range(200):
        mujoco.mj_step(bare, d2)
    assert d2.qpos.tolist() != got["qpos"]


def test_copies_of_a_model_in_threads_are_the_model():
    import copy

    _, model = model_for(Params())
    rng = np.random.default_rng(11)
    d0 = mujoco.MjData(model)
    _random_state(model, d0, rng, depth_range=(-0.05, 0.05))
    native.install()
    ref = mujoco.MjData(model)
    mujoco.mj_copyData(ref, model, d0)
    for _ in range(150):
        mujoco.mj_step(model, ref)
    out: list = [None, None]

    def run(i):
        m = copy.copy(model)
        d = mujoco.MjData(m)
        mujoco.mj_copyData(d, m, d0)
        for _ in range(150):
            mujoco.mj_step(m, d)
        out[i] = d.qpos.copy()

    threads = [threading.Thread(target=run, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for q in out:
        np.testing.assert_array_equal(q, ref.qpos)


def _air_params(angle: float) -> Params:
    """A glide whose every step is 2 ms (so a rollout of one model can follow it)."""
    return Params().replace(scenario__discharge_angle=angle, sim__air_timestep=0.002, sim__timestep=0.002)


def test_mujoco_rollout_in_two_threads_is_the_simulation_and_a_plain_loop():
    from mujoco import rollout

    full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    starts, controls, ticks = [], [], []
    n_ticks = 60
    for angle in (25.0, 40.0):
        with Simulation(_air_params(angle)) as sim:
            sim.reset()
            s0 = np.zeros(mujoco.mj_stateSize(sim.model, full))
            mujoco.mj_getState(sim.model, sim.data, s0, full)
            u, st = [], []
            for _ in range(n_ticks):
                sim.step(observe=False)
                u.append(sim.data.ctrl.copy())
                s = np.zeros_like(s0)
                mujoco.mj_getState(sim.model, sim.data, s, full)
                st.append(s)
            model = sim.model
        starts.append(s0)
        steps = round(sim.period / 0.002)
        controls.append(np.repeat(np.array(u), steps, axis=0))
        ticks.append(np.array(st))
    native.install()
    datas = [mujoco.MjData(model) for _ in range(2)]
    state, _ = rollout.rollout(model, datas, np.array(starts), np.array(controls))
    for k in range(2):
        np.testing.assert_array_equal(state[k, steps - 1::steps], ticks[k])  # each tick's end: the Simulation's
        d = mujoco.MjData(model)  # and a plain loop of mj_step
        mujoco.mj_setState(model, d, starts[k], full)
        for i in range(len(controls[k])):
            d.ctrl[:] = controls[k][i]
            mujoco.mj_step(model, d)
        s = np.zeros_like(starts[k])
        mujoco.mj_getState(model, d, s, full)
        np.testing.assert_array_equal(state[k, -1], s)
    assert not np.array_equal(state[0, -1], state[1, -1])


# ---- MuJoCo's partial pipelines: the added mass never doubled ------------------------------------------

def _wet_model(integrator: str = "rk4"):
    p = Params().replace(sim__integrator=integrator)
    model = load_model(p)
    return model


def _wet_state(model, data, seed=5):
    """A random state at the surface, the hinges clear of their limits (no constraint: smooth)."""
    rng = np.random.default_rng(seed)
    _random_state(model, data, rng, depth_range=(-0.04, 0.02))
    for j in range(1, model.njnt):
        lo, hi = model.jnt_range[j]
        data.qpos[model.jnt_qposadr[j]] = lo + (hi - lo) * rng.uniform(0.2, 0.8)
    data.qvel[:] *= 0.3


def test_forward_skip_at_every_stage_is_the_full_forward():
    # the old hook added M_A into M with no record: mj_forwardSkip(mjSTAGE_POS) right after
    # mj_forward added it a second time (qacc off by 0.088 at a float's start)
    model = _wet_model()
    data = mujoco.MjData(model)
    native.install()
    for seed in range(6):
        _wet_state(model, data, seed)
        mujoco.mj_forward(model, data)
        assert data.userdata[L.U_M_LIVE] == 1.0  # wet: M_A is in M
        full = data.qacc.copy()
        for stage in (mujoco.mjtStage.mjSTAGE_POS, mujoco.mjtStage.mjSTAGE_VEL, mujoco.mjtStage.mjSTAGE_NONE,
                      mujoco.mjtStage.mjSTAGE_POS, mujoco.mjtStage.mjSTAGE_POS):
            mujoco.mj_forwardSkip(model, data, int(stage), 0)
            np.testing.assert_array_equal(data.qacc, full, err_msg=str(stage))
        # a new velocity, the position stage skipped (what finite differences in velocity do)
        data.qvel[0] += 0.3
        mujoco.mj_forwardSkip(model, data, int(mujoco.mjtStage.mjSTAGE_POS), 0)
        skipped = data.qacc.copy()
        mujoco.mj_forward(model, data)
        np.testing.assert_array_equal(skipped, data.qacc)


def test_forward_skip_on_the_float_start_and_a_dry_state():
    with Simulation(Params().replace(scenario__kind="float")) as sim:
        sim.reset()
        m, d = sim.model, sim.data
        full = d.qacc.copy()
        mujoco.mj_forwardSkip(m, d, int(mujoco.mjtStage.mjSTAGE_POS), 0)
        np.testing.assert_array_equal(d.qacc, full)
        # leaving the water: M_A goes to zero, and the M it was added to comes back
        d.qpos[2] += 1.0
        mujoco.mj_forward(m, d)
        assert d.userdata[L.U_M_LIVE] == 0.0
        dry = d.qacc.copy()
        mujoco.mj_forwardSkip(m, d, int(mujoco.mjtStage.mjSTAGE_POS), 0)
        np.testing.assert_array_equal(d.qacc, dry)


def test_inverse_dynamics_give_back_the_forward_forces():
    model = _wet_model()
    data = mujoco.MjData(model)
    native.install()
    for seed in range(5):
        _wet_state(model, data, seed)
        data.qfrc_applied[:] = np.random.default_rng(seed).normal(size=model.nv)
        mujoco.mj_forward(model, data)
        if data.ncon:
            continue
        want = data.qfrc_applied + data.qfrc_actuator
        for stage in (mujoco.mjtStage.mjSTAGE_NONE, mujoco.mjtStage.mjSTAGE_POS, mujoco.mjtStage.mjSTAGE_VEL):
            mujoco.mj_inverseSkip(model, data, int(stage), 0)
            np.testing.assert_allclose(data.qfrc_inverse, want, rtol=1e-9, atol=1e-9, err_msg=str(stage))


def _step_states(model, data, spec):
    """Returns the next state (qpos, qvel, act) of one whole mj_step from data, data restored."""
    s = np.zeros(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, s, spec)
    mujoco.mj_step(model, data)
    nxt = np.concatenate((data.qpos, data.qvel, data.act))
    mujoco.mj_setState(model, data, s, spec)
    return nxt


def _whole_step_jacobians(model, data, eps):
    """Returns (A, B) by central differences of whole mj_step's (every stage recomputed)."""
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS | mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_WARMSTART
    nv, nq = model.nv, model.nq
    s0 = np.zeros(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, s0, spec)

    def diff(plus, minus):
        dq = np.zeros(nv)
        mujoco.mj_differentiatePos(model, dq, 2 * eps, minus[:nq], plus[:nq])
        return np.concatenate((dq, (plus[nq:nq + nv] - minus[nq:nq + nv]) / (2 * eps)))

    A = np.zeros((2 * nv, 2 * nv))
    B = np.zeros((2 * nv, model.nu))
    for i in range(2 * nv):
        out = []
        for sign in (1, -1):
            mujoco.mj_setState(model, data, s0, spec)
            if i < nv:
                dpos = np.zeros(nv)
                dpos[i] = 1.0
                mujoco.mj_integratePos(model, data.qpos, dpos, sign * eps)
            else:
                data.qvel[i - nv] += sign * eps
            out.append(_step_states(model, data, spec))
        A[:, i] = diff(*out)
    for i in range(model.nu):
        out = []
        for sign in (1, -1):
            mujoco.mj_setState(model, data, s0, spec)
            data.ctrl[i] += sign * eps
            out.append(_step_states(model, data, spec))
        B[:, i] = diff(*out)
    mujoco.mj_setState(model, data, s0, spec)
    return A, B


@pytest.mark.parametrize("integrator", ["euler", "implicitfast"])
def test_transition_fd_is_differenced_whole_steps(integrator):
    # mjd_transitionFD differences velocities with the position stage skipped: with the record of
    # the added mass, its A is that of whole mj_step's. Its controls skip the velocity stage, where
    # the passive hook runs: the thrust's dependence on the throttle is not in MuJoCo's B (that
    # column alone), and sim.derivatives.transition_fd puts it back
    from flyfish_mj.sim.derivatives import transition_fd

    model = _wet_model(integrator)
    data = mujoco.MjData(model)
    native.install()
    _wet_state(model, data, 2)
    prop = model.actuator("propeller").id
    data.ctrl[prop] = 0.6
    data.qpos[2] = -0.05  # the propeller under water
    mujoco.mj_forward(model, data)
    eps = 1e-6
    nv, nu = model.nv, model.nu
    A = np.zeros((2 * nv, 2 * nv))
    B = np.zeros((2 * nv, nu))
    mujoco.mjd_transitionFD(model, data, eps, True, A, B, None, None)
    A_ref, B_ref = _whole_step_jacobians(model, data, eps)
    scale = np.abs(A_ref).max()
    np.testing.assert_allclose(A, A_ref, rtol=0, atol=1e-6 * scale)
    others = [i for i in range(nu) if i != prop]
    np.testing.assert_allclose(B[:, others], B_ref[:, others], rtol=0, atol=1e-6 * np.abs(B_ref).max())
    assert np.abs(B_ref[:, prop]).max() > 1e-3 and np.abs(B[:, prop]).max() < 1e-9  # MuJoCo's: the thrust not seen
    A2, B2, _, _ = transition_fd(model, data, eps)
    np.testing.assert_array_equal(A2, A)
    np.testing.assert_allclose(B2, B_ref, rtol=0, atol=1e-6 * np.abs(B_ref).max())


def test_transition_fd_refuses_rk4_as_mujoco_does():
    from flyfish_mj.sim.derivatives import transition_fd

    model = _wet_model("rk4")
    data = mujoco.MjData(model)
    with pytest.raises(ValueError, match="RK4"):
        transition_fd(model, data)


def test_inverse_fd_is_differenced_whole_inverses():
    model = _wet_model("euler")
    data = mujoco.MjData(model)
    native.install()
    _wet_state(model, data, 4)
    mujoco.mj_forward(model, data)
    nv, eps = model.nv, 1e-6
    DfDq, DfDv, DfDa = (np.zeros((nv, nv)) for _ in range(3))
    mujoco.mjd_inverseFD(model, data, eps, False, DfDq, DfDv, DfDa, None, None, None, None)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS | mujoco.mjtState.mjSTATE_CTRL
    s0 = np.zeros(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, s0, spec)
    qacc0 = data.qacc.copy()

    def inverse(kind, i, h):
        mujoco.mj_setState(model, data, s0, spec)
        data.qacc[:] = qacc0
        if kind == "q":
            dpos = np.zeros(nv)
            dpos[i] = 1.0
            mujoco.mj_integratePos(model, data.qpos, dpos, h)
        elif kind == "v":
            data.qvel[i] += h
        else:
            data.qacc[i] += h
        mujoco.mj_inverse(model, data)  # every stage recomputed
        return data.qfrc_inverse.copy()

    f0 = inverse("a", 0, 0.0)
    for kind, got in (("q", DfDq), ("v", DfDv), ("a", DfDa)):
        # MuJoCo's forward differences (row i: the derivative in input i), from whole inverses
        ref = np.array([(inverse(kind, i, eps) - f0) / eps for i in range(nv)])
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-7 * max(1.0, np.abs(ref).max()), err_msg=kind)
    assert np.abs(DfDv).max() > 1.0  # the added mass and the drag are in


# ---- identification, the layout, the hook's place ----------------------------------------------------

def test_a_model_of_another_layout_is_refused_with_a_message():
    model = load_model(Params())
    adr, _ = fluid_block(model)
    model.numeric_data[adr + L.C_LAYOUT] += 1.0
    with pytest.raises(ValueError, match="another version of flyfish_mj"):
        FluidCallback(model, kernel="native")


def test_a_foreign_hook_is_not_replaced():
    script = """
import ctypes, mujoco
from flyfish_mj.sim import native
hook = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)(lambda m, d: None)
mujoco.set_mjcb_passive(hook)
try:
    native.install()
except native.HookTaken as e:
    print("refused:", e)
print(mujoco.get_mjcb_passive() is hook)
"""
    p = _run(script)
    assert p.returncode == 0, p.stderr[-2000:]
    lines = p.stdout.strip().splitlines()
    assert lines[0].startswith("refused: MuJoCo's mjcb_passive already holds another function") and lines[-1] == "True"


def test_the_struct_offsets_are_the_headers_and_the_library_reads_them_so():
    # every array of mjModel and the arrays the pipeline fills in mjData (not the arena's): read
    # through the offsets of the ctypes Structures built from mujoco.introspect on a model MuJoCo's
    # C API loaded, they are the bindings' arrays of the same model
    mjabi.check()
    lib = mjabi.library()
    _, ref = model_for(Params())
    size = mujoco.mj_sizeModel(ref)
    buf = np.zeros(size, dtype=np.uint8)
    mujoco.mj_saveModel(ref, None, buf)
    m = lib.mj_loadModelBuffer(buf.ctypes.data, size)
    d = lib.mj_makeData(m)
    try:
        S = {"mjModel": mjabi.struct("mjModel"), "mjData": mjabi.struct("mjData")}
        native.install()
        data = mujoco.MjData(ref)
        mujoco.mj_forward(ref, data)
        lib.mj_forward(m, d)
        checked = {"mjModel": 0, "mjData": 0}
        for sname, base, obj in (("mjModel", m, ref), ("mjData", d, data)):
            for fname, ftype in S[sname]._fields_:
                arr = getattr(obj, fname, None)
                if ftype is not ctypes.c_void_p or not isinstance(arr, np.ndarray) or arr.size == 0:
                    continue
                ptr = ctypes.c_void_p.from_address(base + getattr(S[sname], fname).offset).value
                if ptr is None:  # an arena array the pipeline did not fill for this model
                    continue
                raw = np.ctypeslib.as_array((ctypes.c_ubyte * arr.nbytes).from_address(ptr))
                assert raw.tobytes() == np.ascontiguousarray(arr).tobytes(), f"{sname}.{fname}"
                checked[sname] += 1
        assert checked["mjModel"] > 150 and checked["mjData"] > 60
        assert np.frombuffer(ctypes.string_at(d + mjabi.offsets()["d.time"], 8)) == data.time
    finally:
        lib.mj_deleteData(d)
        lib.mj_deleteModel(m)


def test_a_wrong_offset_is_caught_by_the_check(monkeypatch):
    bad = dict(mjabi.offsets())
    bad["d.xpos"] = bad["d.xmat"]
    monkeypatch.setattr(mjabi, "offsets", lambda: bad)
    with pytest.raises(RuntimeError, match="MjData.xpos"):
        mjabi.check(again=True)


def test_cold_compile_into_an_unwritable_cache_still_runs(tmp_path):
    """A cache folder that cannot be written (a file in its place) costs a compile, not the run."""
    blocker = tmp_path / "cache"
    blocker.write_text("not a folder")
    env = {**os.environ, "FLYFISH_MJ_CACHE": str(blocker)}
    cmd = [sys.executable, "-m", "flyfish_mj.cli", "simulate", "--json", "--discharge-angle", "30"]
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    ref = simulate(Params().replace(scenario__discharge_angle=30.0)).summary()
    assert got["glide_distance_m"] == ref["glide_distance_m"]
    assert "compil" in r.stderr.lower()  # the user is told why the first run is slow


_FRESH_RUN = """
import json, sys
from flyfish_mj.params import Params
from flyfish_mj.sim.simulate import simulate
r = simulate(Params().replace(**json.loads(sys.argv[1])))
print(json.dumps({"m": r.metrics, "pos": r.trajectory["pos"].tolist(), "steps": r.steps}))
"""


def test_a_run_reusing_the_cache_is_the_run_in_a_fresh_process():
    # simulate() lends a finished run's MjData and constants to the next run of the same
    # configuration: after other runs of it (one diverged, one through the Simulation API) a run
    # is the same, bit for bit, as in a process that never ran anything
    over = {"scenario.discharge_angle": 25.0, "scenario.fold_at_apex": True}
    simulate(Params().replace(**{"scenario.discharge_angle": 45.0}))
    with Simulation(Params()) as sim:
        sim.reset()
        sim.step(ticks=20)
        sim.data.qvel[0] = np.nan
        sim.step()
        assert sim.status == "diverged"
    simulate(Params().replace(**{"scenario.speed": 6.0}))
    here = simulate(Params().replace(**over))
    p = _run(_FRESH_RUN, json.dumps(over))
    assert p.returncode == 0, p.stderr
    fresh = json.loads(p.stdout.strip().splitlines()[-1])
    assert json.loads(json.dumps(here.metrics)) == fresh["m"] and here.steps == fresh["steps"]
    assert here.trajectory["pos"].tolist() == fresh["pos"]
