"""N worlds of one flyfish model on MuJoCo Warp, the fluid kernel as its passive hook.

`WarpWorlds(model, nworld)` puts a compiled flyfish model (sim.model: its fluid constants and
objects tuple) on a Warp device — "cuda" where a GPU is present, else "cpu" — as `nworld` worlds
in lockstep (mujoco_warp.put_model / put_data). MuJoCo Warp calls `m.callback.passive(m, d)` at
the end of its passive stage, in every forward and every RK4 stage; the hook launches the
generated kernel (sim/warp_kernel.py: the same physics source as the native hook, one thread per
world) over all worlds: the state of each world into S, `physics.loads.robot_loads`, the wrench
and hinge torques added into `d.qfrc_passive`, and the added mass J' M_A J into the free joint's
21 entries of `d.M`.

Why that is the exact route for the added mass: MuJoCo Warp's forward builds `d.M` (CRB) in its
position stage without factorising it (`fwd_position(factorize=False)`), runs the passive stage
(the hook) in the velocity stage, and factorises `d.M` in the acceleration stage
(`fwd_acceleration(factorize=True)`: `factor_solve_i` on `d.M`); the Newton solver's Hessian
starts from `d.M` too. So M + M_A is what is factorised and solved, as in the CPU engine, where
the native hook adds M_A into MjData.M and calls mj_factorM. Every forward (each RK4 stage's
included) rebuilds `d.M` before the hook, so no record of the previous addition is needed.

Per-world parameters: the fluid constants are one row per world (`constants`, shape (nworld, n))
or one row all share; the time step is per world (`m.opt.timestep` of shape (nworld,), which
MuJoCo Warp's integrators read per world): a tick of the project's variable step runs every world
the largest step count any needs, a world with fewer steps stepping with dt = 0 in the rest (RK4
with a zero step leaves the state as it is).

MuJoCo Warp computes in float32 (`precision` is the fluid kernel's: float32, or float64 with the
state converted in and the loads out); docs/architecture.md has the tolerance study.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..errors import ConfigError
from ..physics import layout as L
from ..physics.loads import workspace_size
from . import warp_kernel
from .callback import _require

DEVICES = ("cpu", "cuda")
# relative tolerance of a metric of the warp backend against the CPU engine: the tolerance study
# (flyfish_mj/studies/precision.py, docs/architecture.md) finds MuJoCo Warp's float32 integration
# moving every scenario metric by at most 6.2e-5 relative (distances 6e-6); eight times that
METRIC_TOLERANCE = 5e-4


def default_device() -> str:
    """Returns "cuda" where Warp sees a CUDA device, else "cpu"."""
    wp = warp_kernel.require()
    return "cuda" if wp.is_cuda_available() else "cpu"


def check_device(device: str | None) -> str:
    """Returns the Warp device to run on (None: the default); raises ConfigError for a device
    that is not one of DEVICES or not present."""
    wp = warp_kernel.require()
    if device is None:
        return default_device()
    if device not in DEVICES:
        raise ConfigError(f"--device must be one of {', '.join(DEVICES)}, got {device!r}")
    if device == "cuda" and not wp.is_cuda_available():
        raise ConfigError("--device cuda: Warp sees no CUDA device here (no NVIDIA GPU or driver); use --device cpu")
    return device


def device_name(device: str) -> str:
    """Returns the device's name as Warp reports it (the GPU's model, or the CPU's)."""
    wp = warp_kernel.require()
    dev = wp.get_device(device)
    name = getattr(dev, "name", None) or str(dev)
    if device == "cpu":
        try:
            with open("/proc/cpuinfo") as f:
                for line in f:
                    if line.startswith("model name"):
                        return line.split(":", 1)[1].strip()
        except OSError:
            pass
    return name


class WarpWorlds:
    """nworld worlds of one flyfish model on MuJoCo Warp (see the module docstring).

    model: a compiled flyfish model (sim.model.load_model / simulation.model_for); data: the
    MjData every world starts from (default: the model's reset state); constants: the fluid
    constants, one row for all worlds or one per world (default: the model's block);
    device: "cpu" or "cuda" (default: cuda when present); precision: the fluid kernel's;
    graphs: replay each step and forward as a captured Warp graph (a CUDA graph on a GPU, Warp's
    API capture on the CPU: the same kernels, no Python per launch; ~200x faster on the CPU
    device, bit for bit the eager launches' results).
    """

    def __init__(self, model: mujoco.MjModel, nworld: int, data: mujoco.MjData | None = None, constants=None,
                 device: str | None = None, precision: str = "float32", graphs: bool = True):
        wp = warp_kernel.require()
        import mujoco_warp as mjw

        if not isinstance(nworld, int) or nworld < 1:
            raise ConfigError(f"the number of worlds must be a positive integer, got {nworld!r}")
        (adr, size), ob = _require(model)
        if ob.root_dof < 0:
            raise ConfigError("the warp backend runs the free robot; a robot welded to the world (the wind-tunnel "
                              "mount) runs on the CPU engine")
        if model.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4:
            raise ConfigError("the warp backend integrates with RK4 (sim.integrator = rk4), as the CPU engine's default")
        self.wp, self.mjw = wp, mjw
        self.model = model
        self.nworld = nworld
        self.device = check_device(device)
        self.precision = precision
        self.kernels = warp_kernel.generated(precision)
        self.objects = ob
        C = np.asarray(model.numeric_data[adr:adr + size] if constants is None else constants, dtype=np.float64)
        if C.ndim == 1:
            C = C[None, :]
        if C.ndim != 2 or C.shape[1] != size or C.shape[0] not in (1, nworld):
            raise ConfigError(f"constants must have shape ({size},), (1, {size}) or ({nworld}, {size}); got {C.shape}")
        n_strips = int(C[0, L.C_N_STRIPS])
        if np.any(C[:, L.C_N_STRIPS] != n_strips):
            raise ConfigError("every world's constants must have the same strip count (one design per batch)")
        if data is None:
            data = mujoco.MjData(model)
            mujoco.mj_forward(model, data)
        F = self.kernels.F
        np_f = np.float32 if precision == "float32" else np.float64
        with wp.ScopedDevice(self.device):
            self.m = mjw.put_model(model)
            self.d = mjw.put_data(model, data, nworld=nworld)
            self.C = wp.array(C.astype(np_f), dtype=F)
            self.S = wp.zeros((nworld, L.N_STATE), dtype=F)
            self.O = wp.zeros((nworld, L.N_OUT), dtype=F)
            self.W = wp.zeros((nworld, workspace_size(n_strips)), dtype=F)
            self.J = wp.zeros((nworld, L.N_TRI), dtype=F)
            self.Q = wp.zeros((nworld, model.nv), dtype=F)
            self.ix = wp.array(ob.as_array().astype(np.int32), dtype=int)
            self.adr = wp.array(np.array(ob.m_adr, dtype=np.int32), dtype=int)
            self.m.opt.timestep = wp.array(np.full(nworld, model.opt.timestep, dtype=np.float32), dtype=float)
        self._dt = np.full(nworld, float(model.opt.timestep))
        self.time = np.full(nworld, float(data.time))  # s, float64 (see tick)
        self.m.callback.passive = self._passive
        self.graphs = graphs
        self._graph: dict[str, object] = {}

    # -- the hook ----------------------------------------------------------------------------------
    def _passive(self, m, d) -> None:
        """MuJoCo Warp's passive callback: the fluid kernel over every world."""
        self.wp.launch(self.kernels.passive_kernel, dim=d.nworld,
                       inputs=[self.C, self.S, self.O, self.W, self.J, self.Q, self.ix, self.adr, d.xpos, d.xquat,
                               d.subtree_com, d.qpos, d.qvel, d.ctrl, d.time, d.qfrc_passive, d.M],
                       device=self.device)

    # -- stepping ----------------------------------------------------------------------------------
    def set_timestep(self, dt) -> None:
        """Sets each world's time step (s): one value for all or one per world (0: the world stays)."""
        dt = np.broadcast_to(np.asarray(dt, dtype=np.float64), (self.nworld,))
        if not np.array_equal(dt, self._dt):
            self._dt = dt.copy()
            self.m.opt.timestep.assign(dt.astype(np.float32))

    def _run(self, name: str, fn) -> None:
        """Runs fn(m, d) over every world: eagerly the first time (Warp compiles or loads its
        kernels), then from the graph captured on the second call."""
        wp = self.wp
        with wp.ScopedDevice(self.device):
            graph = self._graph.get(name)
            if graph is not None:
                wp.capture_launch(graph)
            elif self.graphs and name in self._graph:
                with wp.ScopedCapture() as cap:
                    fn(self.m, self.d)
                self._graph[name] = cap.graph
                wp.capture_launch(cap.graph)
            else:
                fn(self.m, self.d)
                self._graph[name] = None

    def step(self, n: int = 1) -> None:
        """Takes n MuJoCo Warp steps (mujoco_warp.step: forward, then the integrator) in every world."""
        for _ in range(n):
            self._run("step", self.mjw.step)

    def forward(self) -> None:
        """Runs mujoco_warp.forward in every world (kinematics, loads, sensors of this state)."""
        self._run("forward", self.mjw.forward)

    def tick(self, period, steps, forward: bool = True, after_step=None) -> None:
        """Advances every world one control period (s; one for all or one per world) in `steps`
        equal steps each (an int for all, or one per world; 0: the world stays where it is): each
        world takes its own steps of period / steps, the batch the largest count (a world that is
        done waits with dt = 0); then (forward) mujoco_warp.forward, so the state's loads and
        kinematics are current. The simulated time is kept in float64 here and written before each
        step (a float32 sum of steps would drift by ~1e-4 s over a mission). after_step(), if given,
        is called after each step (the engine's entry peaks)."""
        steps = np.broadcast_to(np.asarray(steps, dtype=np.int64), (self.nworld,))
        if np.any(steps < 0):
            raise ValueError("a world takes a whole number of steps a tick (>= 0)")
        period = np.broadcast_to(np.asarray(period, dtype=np.float64), (self.nworld,))
        top = int(steps.max())
        dt = period / np.maximum(steps, 1)
        for k in range(top):
            h = np.where(k < steps, dt, 0.0)
            self.set_timestep(h)
            self.d.time.assign(self.time.astype(np.float32))
            self.step(1)
            self.time = self.time + h
            if after_step is not None:
                after_step()
        self.d.time.assign(self.time.astype(np.float32))
        if forward:
            self.forward()

    # -- state in and out ----------------------------------------------------------------------------
    def set_ctrl(self, ctrl) -> None:
        """Sets the actuator controls: shape (nu,) for all worlds or (nworld, nu)."""
        c = np.broadcast_to(np.asarray(ctrl, dtype=np.float32), (self.nworld, self.model.nu))
        self.d.ctrl.assign(np.ascontiguousarray(c))

    def set_state(self, qpos=None, qvel=None, act=None, time=None) -> None:
        """Sets the worlds' integration state (any of qpos, qvel, act, time; per world or shared)."""
        d = self.d
        for name, value, width in (("qpos", qpos, self.model.nq), ("qvel", qvel, self.model.nv),
                                   ("act", act, self.model.na)):
            if value is not None and width:
                getattr(d, name).assign(np.ascontiguousarray(
                    np.broadcast_to(np.asarray(value, dtype=np.float32), (self.nworld, width))))
        if time is not None:
            self.time = np.broadcast_to(np.asarray(time, dtype=np.float64), (self.nworld,)).copy()
            d.time.assign(self.time.astype(np.float32))

    def state(self) -> dict[str, np.ndarray]:
        """Returns the worlds' qpos, qvel, act and time (float64 copies of the device's float32)."""
        d = self.d
        out = {"qpos": d.qpos.numpy().astype(np.float64), "qvel": d.qvel.numpy().astype(np.float64),
               "time": self.time.copy()}
        out["act"] = d.act.numpy().astype(np.float64) if self.model.na else np.zeros((self.nworld, 0))
        return out

    def loads(self) -> np.ndarray:
        """Returns the breakdown O of each world's latest evaluation, (nworld, N_OUT) float64."""
        return self.O.numpy().astype(np.float64)

    def finite(self) -> np.ndarray:
        """Returns a bool per world: its qpos and qvel are finite."""
        s = self.state()
        return np.isfinite(s["qpos"]).all(axis=1) & np.isfinite(s["qvel"]).all(axis=1)



# the model fields that may differ between the worlds of one warp batch: the fluid constants (one
# row per world in WarpWorlds) and the time step (per world)
_PER_WORLD_FIELDS = {"numeric_data", "opt"}


def same_model(a: mujoco.MjModel, b: mujoco.MjModel) -> bool:
    """Returns True where a and b are the same model for MuJoCo Warp but their fluid constants and
    time step (every array field of MjModel equal)."""
    if a is b:
        return True
    for name in dir(a):
        if name.startswith("_") or name in _PER_WORLD_FIELDS:
            continue
        x = getattr(a, name, None)
        if isinstance(x, np.ndarray):
            y = getattr(b, name)
            if x.shape != y.shape or not np.array_equal(x, y):
                return False
    return True


class BatchStepper:
    """The warp backend: the physics steps of a batch engine's tick (sim/engine.Worlds, its
    `integrate`) for all its selected worlds in one MuJoCo Warp batch (WarpWorlds of the batch's
    size). Each tick, the worlds' states (qpos, qvel, act, time: float64 values that hold float32
    numbers, so the round trip is exact) and controls go to the device, every selected world takes
    its own step count at its own time step (2 ms near the water, 4 ms in air, 0.5 ms through an
    entry: per-world timesteps, the largest count for the batch, dt = 0 for a world done early or
    not selected), and the selected worlds' states come back into their MjData; the rest of the
    tick (mj_forward on the CPU, the task's metrics, events and checks) is the CPU engine's.

    The worlds of a batch share one MuJoCo model (same_model: the design may differ in its fluid
    constants only — wind, waves, hydrodynamic coefficients — and the time step); a batch of
    different bodies is refused with a ConfigError."""

    batched = True
    watches_steps = True  # the entry's peaks read after every step (Worlds.watch_values), as the CPU engine does

    def __init__(self, device: str | None = None, precision: str = "float32"):
        self.device = check_device(None if device in (None, "auto") else device)
        self.precision = precision
        self.worlds: WarpWorlds | None = None
        self._C: list = []
        self.launches = 0  # WarpWorlds.tick calls (one per engine tick)

    def _build(self, w) -> None:
        m0 = w.designs[0].model
        for i, dz in enumerate(w.designs):
            if not same_model(m0, dz.model):
                raise ConfigError(f"the warp backend runs the worlds of a batch on one model: world {i}'s design "
                                  "differs from world 0's in more than its fluid constants (run it in a batch of "
                                  "its own, or on sim.backend = mujoco)")
        self._C = list(w.C)
        if self.worlds is None or self.worlds.nworld != w.n:
            self.worlds = WarpWorlds(m0, w.n, data=w.data[0], constants=np.stack(self._C), device=self.device,
                                     precision=self.precision)
        else:
            self.worlds.C.assign(np.stack(self._C).astype(np.float32 if self.precision == "float32" else np.float64))

    def __call__(self, w, i: int, n: int) -> None:
        """The per-world form (Worlds.integrate's signature): world i's n steps in the batch."""
        steps = np.zeros(w.n, np.int64)
        steps[i] = n
        self.step_batch(w, np.array([i]), steps)

    def step_batch(self, w, ids: np.ndarray, nstep: np.ndarray) -> None:
        """Takes the tick's steps of worlds ids (nstep[i] each) in one MuJoCo Warp batch."""
        if self.worlds is None or len(self._C) != w.n or any(a is not b for a, b in zip(self._C, w.C)):
            self._build(w)
        ww = self.worlds
        data = w.data
        steps = np.zeros(w.n, np.int64)
        steps[ids] = nstep[ids]
        qpos = np.stack([d.qpos for d in data])
        qvel = np.stack([d.qvel for d in data])
        act = np.stack([d.act for d in data]) if w.designs[0].model.na else None
        ww.set_state(qpos=qpos, qvel=qvel, act=act, time=np.array([d.time for d in data]))
        ww.set_ctrl(w.ctrl)
        watched = np.flatnonzero(w.watch & (steps > 0))
        after = None
        if watched.size:  # an entry: the peaks after each step, from the last evaluation's breakdown and qacc
            r = w.ix.root_dof

            def after() -> None:
                O = ww.O.numpy()[watched].astype(np.float64)
                acc = ww.d.qacc.numpy()[watched, r:r + 3].astype(np.float64)
                for j, i in enumerate(watched):
                    if ww._dt[i] > 0.0:
                        w.watch_values(int(i), O[j].tolist(), acc[j].tolist(), float(ww.time[i]))

        ww.tick(w.period, steps, forward=False, after_step=after)
        self.launches += 1
        s = ww.state()
        for i in ids:
            d = data[int(i)]
            d.qpos[:] = s["qpos"][i]
            d.qvel[:] = s["qvel"][i]
            if d.act.size:
                d.act[:] = s["act"][i]
            d.time = float(s["time"][i])
