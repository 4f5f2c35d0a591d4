"""The warp backend's groundwork: the fluid kernel generated for Warp from the physics source, the
MuJoCo Warp hook (loads into qfrc_passive, the added mass into d.M before its factorisation), the
batch of worlds, and whole scenarios on Warp's CPU device against the CPU engine.

Needs the warp extra (pip install ".[warp]"; .ci/run installs it); without it these tests skip
but the first, which checks what the backend says then. Warp compiles each kernel module once
(minutes on a loaded 2-core machine) and keeps it in its kernel cache: the tests use few worlds
and short runs, so a warm run of this file takes seconds.
"""

from __future__ import annotations

import subprocess
import sys

import mujoco
import numpy as np
import pytest

from flyfish_mj.params import Params
from flyfish_mj.physics import layout as L
from flyfish_mj.physics.loads import robot_loads, workspace_size
from flyfish_mj.sim import warp_kernel
from flyfish_mj.sim.callback import FluidCallback
from flyfish_mj.sim.simulation import Simulation, model_for

needs_warp = pytest.mark.skipif(not warp_kernel.available(), reason="the warp extra is not installed")


def test_without_the_extra_the_backend_says_how_to_install_it():
    script = ("import sys; sys.modules['warp'] = None; sys.modules['mujoco_warp'] = None\n"
              "from flyfish_mj.errors import ConfigError\n"
              "from flyfish_mj.sim import warp_kernel\n"
              "assert not warp_kernel.available()\n"
              "try:\n    warp_kernel.require()\nexcept ConfigError as e:\n    print(e)\n")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert 'pip install "flyfish_mj[warp]"' in out.stdout


def _random_states(model, data, n, seed=7):
    """Returns n random states around the surface (as tests/model/test_native.py draws them):
    the MjData qpos/qvel/ctrl of each and the kernel state S the Python adaptor builds."""
    rng = np.random.default_rng(seed)
    cb = FluidCallback(model, data, kernel="python")
    out = []
    for _ in range(n):
        mujoco.mj_resetData(model, data)
        q = data.qpos
        q[0:3] = (rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-0.25, 0.35))
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        for j in range(model.njnt):
            if int(model.jnt_type[j]) == mujoco.mjtJoint.mjJNT_HINGE and model.jnt_limited[j]:
                lo, hi = model.jnt_range[j]
                q[model.jnt_qposadr[j]] = rng.uniform(lo, hi)
        data.qvel[:] = rng.normal(scale=2.0, size=model.nv)
        data.qvel[0] += rng.uniform(0.0, 10.0)
        data.ctrl[:] = rng.uniform(0.0, 1.0, size=model.nu)
        mujoco.mj_forward(model, data)
        out.append((data.qpos.copy(), data.qvel.copy(), data.ctrl.copy(), list(cb._state(data))))
    return cb, out


def _warp_loads(precision, C, states):
    wp = warp_kernel.require()
    k = warp_kernel.generated(precision)
    dt = np.float32 if precision == "float32" else np.float64
    n = len(states)
    S = wp.array(np.array(states, dtype=dt), dtype=k.F, device="cpu")
    O = wp.zeros((n, L.N_OUT), dtype=k.F, device="cpu")
    W = wp.zeros((n, workspace_size(int(C[L.C_N_STRIPS]))), dtype=k.F, device="cpu")
    wp.launch(k.loads_kernel, dim=n, inputs=[wp.array(np.asarray(C, dtype=dt)[None, :], dtype=k.F, device="cpu"),
                                             S, O, W], device="cpu")
    return O.numpy().astype(np.float64)


@pytest.fixture(scope="module")
def states():
    _, model = model_for(Params())
    data = mujoco.MjData(model)
    cb, st = _random_states(model, data, 200)
    ref = []
    for _, _, _, S in st:
        O = [0.0] * L.N_OUT
        robot_loads(cb.C, list(S), O, [0.0] * workspace_size(int(cb.C[L.C_N_STRIPS])))
        ref.append(O)
    return model, cb.C, st, np.array(ref)


@needs_warp
def test_the_float64_warp_kernel_is_the_python_reference_bit_for_bit(states):
    # one physics source: the Warp functions generated from physics/ give the reference's floats
    _, C, st, ref = states
    got = _warp_loads("float64", C, [s[3] for s in st])
    np.testing.assert_array_equal(got, ref)
    assert np.count_nonzero(ref[:, L.O_WET]) > 50  # the states crossed the surface, not only air


@needs_warp
def test_the_float32_warp_kernel_is_the_reference_to_float32_rounding(states):
    _, C, st, ref = states
    got = _warp_loads("float32", C, [s[3] for s in st])
    scale = np.abs(ref).max(axis=0) + 1e-30  # each breakdown slot's largest magnitude over the states
    err = np.abs(got - ref) / scale
    assert err.max() < 1e-4, (int(np.argmax(err.max(axis=0))), err.max())
    assert err.max() > 0.0  # (float32 after all: not the float64 kernel by mistake)


@needs_warp
def test_the_hook_adds_the_loads_and_the_added_mass_before_the_factorisation(states):
    # MuJoCo Warp's forward with the hook: qfrc_passive, the mass matrix M + J' M_A J and the
    # acceleration it solves for, against the CPU engine's native hook at the same states
    from flyfish_mj.sim.warp_engine import WarpWorlds

    model, C, st, _ = states
    st = st[:8]
    data = mujoco.MjData(model)
    ww = WarpWorlds(model, len(st), data=data, device="cpu", graphs=False)
    ww.set_state(qpos=np.array([s[0] for s in st]), qvel=np.array([s[1] for s in st]), time=0.0)
    ww.set_ctrl(np.array([s[2] for s in st]))
    ww.forward()
    qfrc, M, qacc = (ww.d.qfrc_passive.numpy(), ww.d.M.numpy(), ww.d.qacc.numpy())
    adr = list(ww.objects.m_adr)
    active = 0
    with FluidCallback(model, data, kernel="native"):
        for w, (q, v, u, _) in enumerate(st):
            data.qpos[:] = q.astype(np.float32)  # the state MuJoCo Warp holds
            data.qvel[:] = v.astype(np.float32)
            data.ctrl[:] = u.astype(np.float32)
            mujoco.mj_forward(model, data)
            rigid = mujoco.MjData(model)
            mujoco.mj_copyData(rigid, model, data)
            mujoco.mj_crb(model, rigid)  # M without the hook's addition
            if data.userdata[L.U_O + L.O_ACTIVE] > 0.0:
                active += 1
                assert np.abs(data.M[adr] - rigid.M[adr]).max() > 1e-4  # the added mass is in M
            # float32 against float64: within 5e-5 of each array's largest entry (seen: 3e-6, 3e-6, 7e-6)
            for got, want in ((qfrc[w], data.qfrc_passive), (M[w], data.M), (qacc[w], data.qacc)):
                np.testing.assert_allclose(got, want, rtol=0, atol=5e-5 * np.abs(want).max())
    assert active >= 3


@needs_warp
def test_worlds_are_independent_and_a_zero_step_leaves_one_as_it_is():
    from flyfish_mj.sim.warp_engine import WarpWorlds

    p = Params()
    with Simulation(p) as sim:
        sim.reset()
        model, data = sim.model, sim.data
        C = np.array(sim.callback.C)
        C2 = C.copy()
        C2[L.C_WIND] = -3.0  # a head wind in the second world
        alone = WarpWorlds(model, 1, data=data, constants=C2, device="cpu")
        batch = WarpWorlds(model, 3, data=data, constants=np.stack([C, C2, C]), device="cpu")
        for _ in range(5):
            alone.tick(0.004, 2)
            batch.tick(0.004, [2, 2, 1])
        a, b = alone.state(), batch.state()
        np.testing.assert_array_equal(b["qpos"][1], a["qpos"][0])  # world 1 is the lone run, bit for bit
        np.testing.assert_array_equal(b["qvel"][1], a["qvel"][0])
        assert not np.array_equal(b["qpos"][0], b["qpos"][1])  # the wind changed world 1
        assert not np.array_equal(b["qpos"][0], b["qpos"][2])  # 2 ms and 4 ms steps differ
        np.testing.assert_allclose(b["time"], 0.02)
        before = batch.state()
        batch.set_timestep([0.0, 0.002, 0.0])
        batch.step(1)
        after = batch.state()
        for w in (0, 2):
            np.testing.assert_array_equal(after["qvel"][w], before["qvel"][w])
            np.testing.assert_allclose(after["qpos"][w], before["qpos"][w], rtol=0, atol=1e-7)  # (quaternion renormalised)
        assert not np.array_equal(after["qpos"][1], before["qpos"][1])


@needs_warp
@pytest.mark.parametrize("name,over", [
    ("glide 35 deg", {}),
    ("mission, first hop", {"scenario.kind": "mission", "scenario.hops": 1}),
])
def test_whole_scenarios_on_mujoco_warp_are_the_cpu_engines_within_the_studied_tolerance(name, over):
    # the tolerance study (docs/architecture.md): MuJoCo Warp's float32 integration moves the
    # metrics by at most 6.2e-5 relative; the backend's tolerance is 5e-4
    from flyfish_mj.sim.warp_engine import METRIC_TOLERANCE
    from flyfish_mj.studies.precision import WarpStepped, run_scenario

    p = Params().replace(**over)
    ref = run_scenario(p)  # the CPU batch engine
    got = run_scenario(p, WarpStepped())  # its ticks integrated by MuJoCo Warp (Worlds.integrate)
    assert ref.status == got.status == "ok"
    assert [e[1] for e in got.events] == [e[1] for e in ref.events]
    for k, v in ref.metrics.items():
        if "peak" in k:  # (sampled every physics step by the CPU engine, every tick by this harness)
            continue
        assert got.metrics[k] == pytest.approx(v, rel=METRIC_TOLERANCE), k
    assert got.metrics["glide_distance_m"] != ref.metrics["glide_distance_m"]  # (float32 integration after all)


@needs_warp
def test_the_generated_kernels_compile_for_a_gpu():
    # NVRTC (in warp-lang's wheel) compiles the CUDA code without a GPU: the generated fluid kernel
    # and the hook are valid CUDA for an H100 (sm_90) as well as for the CPU (cached by Warp)
    wp = warp_kernel.require()
    if 90 not in wp.get_cuda_supported_archs():
        pytest.skip("this warp-lang build has no NVRTC for sm_90")
    out = wp.compile_aot_module(warp_kernel.generated("float32"), arch=90, use_ptx=True)
    assert out and out[0].is_file() and ".entry" in out[0].read_text()
