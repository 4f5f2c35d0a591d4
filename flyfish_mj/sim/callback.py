"""The mjcb_passive adaptor: MjData -> the kernel's state -> physics.loads.robot_loads ->
qfrc_passive, and the added mass into MuJoCo's joint-space mass matrix.

A model is the adaptor's when it carries the run's constants (physics.constants.build_constants)
in a numeric block that starts with layout.MAGIC and the layout's SIGNATURE (sim.model.load_spec
adds FLUID_NUMERIC) and the objects the adaptor reads in a tuple (FLUID_OBJECTS: root body, free
joint, hinges, propeller actuator, ids resolved by MuJoCo's compiler). Nothing is written into the
model after it is compiled, so a copy or a pickled model is complete. Every MjData's kernel
state, breakdown, added-mass record and scratch live in its userdata (layout.USERDATA, then the
scratch W): one hook serves every MjData of a model — the simulation's, the observers'
synchronised copy, a rollout thread's — and `loads(data)` is that data's breakdown
(physics.breakdown) of its latest evaluation.

What it writes (docs/physics.md, Added mass): the body-frame force R F into the free joint's
translation dofs, the body-frame moment into its rotation dofs, the hinge torques into the wing
dofs; J' M_A J (J = diag(R^T, I)) into the free joint's block of MjData.M, then mj_factorM, so
that the acceleration, the constraint solver and the integrator see the added mass. The entries
of M before and after the addition are kept in userdata: where MuJoCo did not rebuild M before
calling the hook again (mj_forwardSkip / mj_inverseSkip from mjSTAGE_POS, as mjd_transitionFD and
mjd_inverseFD do for velocity differences) M still holds them bit for bit, and the old M_A is
taken out before the new one goes in (physics.joint_space.add_added_mass). A robot welded to the
world (the wind-tunnel mount) has no root dofs: it takes only its hinge torques; the rig that
holds it applies the rest (studies/rigs.py).

Two kernels, the same floats: "native" (sim/native.py, the numba-compiled hook installed once per
process, thread-safe, serving every model that carries the constants) and "python" (this module's
FluidCallback as the hook: the reference, one run at a time, serving the model it was made for).
"""

from __future__ import annotations

import sys
import threading
from dataclasses import dataclass

import mujoco
import numpy as np

from ..physics import layout as L
from ..physics.constants import build_constants
from ..physics.joint_space import add_added_mass, add_loads, free_joint_entry
from ..physics.loads import RobotConstants, robot_loads, workspace_size
from . import native
from .model import FLUID_NUMERIC, OBJECTS, PRESSURE_SITE, USERDATA_SIZE, indices

USERDATA_S = L.U_S
USERDATA_O = L.U_O
USERDATA_W = L.U_W

__all__ = ["FluidCallback", "loads_for_model", "robot_constants_of_spec", "fluid_block", "objects", "bare_model",
           "USERDATA_SIZE"]


def robot_constants_of_spec(spec: mujoco.MjSpec, mass: float) -> RobotConstants:
    """Returns what the force models take from the model (its mass in kg, where the propeller and
    the left pelvic fin sit), read from the spec before it is compiled."""
    site = spec.site("propeller").pos
    pelvic = spec.body("pelvic_left").pos
    port = spec.site(PRESSURE_SITE).pos
    return RobotConstants(
        mass=float(mass),
        propeller_pos=(float(site[0]), float(site[1]), float(site[2])),
        pelvic_pos=(float(pelvic[0]), float(pelvic[1]), float(pelvic[2])),
        pressure_port_pos=(float(port[0]), float(port[1]), float(port[2])),
    )


def fluid_block(model: mujoco.MjModel) -> tuple[int, int] | None:
    """Returns (address, size) in model.numeric_data of the fluid constants the hook reads (the
    first numeric block that starts with MAGIC and this layout's SIGNATURE and has the size it
    declares), or None. Raises ValueError for a block with MAGIC and another layout (a model
    built by another version of flyfish_mj)."""
    for k in range(model.nnumeric):
        adr, size = int(model.numeric_adr[k]), int(model.numeric_size[k])
        if size < L.N_FIXED or model.numeric_data[adr + L.C_MAGIC] != L.MAGIC:
            continue
        if model.numeric_data[adr + L.C_LAYOUT] != L.SIGNATURE or model.numeric_data[adr + L.C_N_TOTAL] != size:
            raise ValueError("the model's fluid constants were built by another version of flyfish_mj (another "
                             "slot layout): compile it again (sim.model.load_spec)")
        return adr, size
    return None


@dataclass(frozen=True)
class Objects:
    """What the hook reads of a model, from its FLUID_OBJECTS tuple (ids the compiler resolved)."""

    root_body: int
    root_dof: int  # -1: the robot is welded to the world
    wing_qpos: tuple[int, int]
    wing_dof: tuple[int, int]
    pelvic_qpos: tuple[int, int]
    propeller_act: int
    m_adr: tuple[int, ...]  # the free joint's 21 entries of MjData.M (lower triangle row-major); () welded

    def as_array(self) -> np.ndarray:
        """Returns (root body, root dof, wing qpos x2, wing dofs x2, pelvic qpos x2, propeller) as int64."""
        return np.array((self.root_body, self.root_dof) + self.wing_qpos + self.wing_dof + self.pelvic_qpos
                        + (self.propeller_act,), dtype=np.int64)


_KINDS = {"body": int(mujoco.mjtObj.mjOBJ_BODY), "joint": int(mujoco.mjtObj.mjOBJ_JOINT),
          "actuator": int(mujoco.mjtObj.mjOBJ_ACTUATOR)}


def objects(model: mujoco.MjModel) -> Objects | None:
    """Returns the model's Objects as the compiled hook finds them (sim/native.py), or None."""
    n = len(OBJECTS)
    want = [_KINDS[k] for k, _ in OBJECTS]
    for k in range(model.ntuple):
        a, size = int(model.tuple_adr[k]), int(model.tuple_size[k])
        if size != n or model.tuple_objprm[a] != L.MAGIC:
            continue
        typ = [int(t) for t in model.tuple_objtype[a:a + n]]
        oid = [int(i) for i in model.tuple_objid[a:a + n]]
        if any(t != w and not (i == 1 and t == _KINDS["body"]) for i, (t, w) in enumerate(zip(typ, want))):
            continue
        qadr, dadr = model.jnt_qposadr, model.jnt_dofadr
        d0 = int(dadr[oid[1]]) if typ[1] == _KINDS["joint"] else -1
        m_adr: tuple[int, ...] = ()
        if d0 >= 0:
            m_adr = tuple(free_joint_entry(model.M_rowadr, model.M_rownnz, model.M_colind, d0, i, j)
                          for i in range(6) for j in range(i + 1))
            m_adr = tuple(int(a) for a in m_adr)
        return Objects(oid[0], d0, (int(qadr[oid[2]]), int(qadr[oid[3]])), (int(dadr[oid[2]]), int(dadr[oid[3]])),
                       (int(qadr[oid[4]]), int(qadr[oid[5]])), oid[6], m_adr)
    return None


def bare_model(model: mujoco.MjModel) -> mujoco.MjModel:
    """Returns a copy of a flyfish model that the passive hook leaves alone (its objects tuple
    unmarked): stepped, it gets exactly MuJoCo's own passive forces, whatever hook is installed.
    The per-model way to run without the fluid loads (the hook itself is never switched off)."""
    import copy

    bare = copy.copy(model)
    for k in range(bare.ntuple):
        a = int(bare.tuple_adr[k])
        if bare.tuple_size[k] == len(OBJECTS) and bare.tuple_objprm[a] == L.MAGIC:
            bare.tuple_objprm[a] = 0.0
    return bare


def _require(model: mujoco.MjModel) -> tuple[tuple[int, int], Objects]:
    """Returns the model's fluid block and Objects; raises ValueError where it is not a flyfish model."""
    block = fluid_block(model)
    ob = objects(model)
    if block is None or ob is None:
        raise ValueError(f"the model carries no flyfish_mj fluid constants ('{FLUID_NUMERIC}' numeric block and its "
                         "objects tuple): build it with flyfish_mj.sim.model.load_spec / load_model")
    return block, ob


def loads_for_model(params, model: mujoco.MjModel) -> list[float]:
    """Returns the run's constants C for a compiled model.

    params given: built from them and the model (its mass, where the propeller and pelvic fins
    sit) and written into the model's fluid block too, so every path reads the same numbers (the
    block must have their size: compile the model from the same params); params None: the
    model's fluid block as sim.model.load_spec wrote it.
    """
    block = fluid_block(model)
    if params is None:
        if block is None:
            raise ValueError(f"model has no '{FLUID_NUMERIC}' numeric block: pass the run's params")
        adr, size = block
        return model.numeric_data[adr:adr + size].tolist()
    ix = indices(model)
    site = model.site_pos[ix.propeller_site]
    pelvic = model.body("pelvic_left").pos
    robot = RobotConstants(float(model.body_subtreemass[ix.root_body]),
                           tuple(float(v) for v in site), tuple(float(v) for v in pelvic),
                           tuple(float(v) for v in model.site_pos[ix.pressure_site]))
    C = build_constants(params, robot)
    if block is not None:
        adr, size = block
        if size != len(C):
            raise ValueError(f"the model's fluid constants have {size} numbers, these params {len(C)}: "
                             "compile the model from the same params (sim.model.load_spec)")
        model.numeric_data[adr:adr + size] = C
    return C


class FluidCallback:
    """Context manager installing the fluid loads for one model (MuJoCo's mjcb_passive).

    kernel "native": entering installs the compiled hook once per process (sim/native.py) and it
    stays: it serves every model that carries the fluid constants, in any thread, so any number
    of runs can be alive at once. kernel "python": this object is the hook while it is entered,
    serving only `model`; MuJoCo's hook is one global, so it must be the only flyfish_mj run
    alive (entering it beside another raises RuntimeError) and it is put back on exit.
    `data`, if given, is the run's own MjData (`last` is its breakdown).
    """

    _lock = threading.Lock()
    _live = {"native": 0, "python": 0}  # entered callbacks per kernel
    flyfish_mj_python_hook = True  # what sim.model.python_hook_lifted knows it by, as MuJoCo's hook

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData | None = None, constants=None,
                 kernel: str = "python"):
        if kernel not in ("python", "native"):
            raise ValueError(f"kernel must be 'python' or 'native', got {kernel!r}")
        if kernel == "native" and not native.available():
            print("flyfish_mj: numba is not installed: the fluid loads run in plain Python (slow)", file=sys.stderr)
            kernel = "python"
        self.kernel = kernel
        self._native = None
        (adr, size), ob = _require(model)
        need = L.userdata_size(int(model.numeric_data[adr + L.C_N_STRIPS]))
        if model.nuserdata < need:
            raise ValueError(f"model needs nuserdata >= {need} (sim.model.load_spec sets it)")
        self.model = model
        self.data = data
        self._block = model.numeric_data[adr:adr + size]  # a view: what the compiled hook reads
        if constants is not None and len(constants) != size:
            raise ValueError(f"constants have {len(constants)} numbers, the model's fluid block {size}")
        self.C = constants if constants is not None else self._block.tolist()  # read, never written
        self.objects = ob
        self.calls = 0
        self._entered = False
        self._previous = None
        self._S = [0.0] * L.N_STATE
        self._O = [0.0] * L.N_OUT
        self._W = [0.0] * workspace_size(int(self.C[L.C_N_STRIPS]))
        self._mq = [0.0] * L.N_TRI
        self._madr = list(ob.m_adr)
        self._ix = ob.as_array()
        self._b = ob.root_body
        self._d0 = ob.root_dof
        self._wq = ob.wing_qpos
        self._wd = ob.wing_dof
        self._pq = ob.pelvic_qpos
        self._act = ob.propeller_act

    # -- the state the kernel reads ------------------------------------------------------------
    def _state(self, data: mujoco.MjData) -> list[float]:
        S, b, d0 = self._S, self._b, self._d0
        pos = data.xpos[b].tolist()
        R = data.xmat[b].tolist()
        S[L.S_POS:L.S_POS + 3] = pos
        S[L.S_R:L.S_R + 9] = R
        if d0 >= 0:
            v = data.qvel[d0:d0 + 6].tolist()
            S[L.S_V:L.S_V + 3] = v[:3]
            S[L.S_W:L.S_W + 3] = v[3:]
        else:
            S[L.S_V:L.S_V + 6] = (0.0,) * 6
        qpos, qvel = data.qpos, data.qvel
        S[L.S_WING] = float(qpos[self._wq[0]])
        S[L.S_WING + 1] = float(qpos[self._wq[1]])
        S[L.S_WING_RATE] = float(qvel[self._wd[0]])
        S[L.S_WING_RATE + 1] = float(qvel[self._wd[1]])
        S[L.S_PELVIC] = float(qpos[self._pq[0]])
        S[L.S_PELVIC + 1] = float(qpos[self._pq[1]])
        S[L.S_THROTTLE] = float(data.ctrl[self._act])
        c = data.subtree_com[b].tolist()
        dx, dy, dz = c[0] - pos[0], c[1] - pos[1], c[2] - pos[2]
        S[L.S_CG] = R[0] * dx + R[3] * dy + R[6] * dz
        S[L.S_CG + 1] = R[1] * dx + R[4] * dy + R[7] * dz
        S[L.S_CG + 2] = R[2] * dx + R[5] * dy + R[8] * dz
        S[L.S_SURFACE] = 0.0
        S[L.S_TIME] = float(data.time)
        return S

    def _evaluate(self, data: mujoco.MjData) -> list[float]:
        """Runs the kernel on data's state; returns O (the breakdown) and stores it in userdata."""
        S = self._state(data)
        O = self._O
        robot_loads(self.C, S, O, self._W)
        ud = data.userdata
        ud[USERDATA_S:USERDATA_S + L.N_STATE] = S
        ud[USERDATA_O:USERDATA_O + L.N_OUT] = O
        return O

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if model is not self.model:
            return
        self.calls += 1
        O = self._evaluate(data)
        d0 = self._d0
        add_loads(O, data.qfrc_passive, d0, self._wd[0], self._wd[1])
        if d0 >= 0 and add_added_mass(O, data.M, self._madr, data.userdata[L.U_M_RIGID:L.U_M_LIVE + 1], self._mq):
            mujoco.mj_factorM(model, data)

    # -- reading the loads -------------------------------------------------------------------------
    @staticmethod
    def loads(data: mujoco.MjData) -> np.ndarray:
        """Returns data's breakdown (physics.breakdown) of its latest evaluation (a view)."""
        return data.userdata[USERDATA_O:USERDATA_O + L.N_OUT]

    @property
    def last(self) -> np.ndarray:
        """Returns the breakdown of the run's own MjData (see loads)."""
        return self.loads(self.data)

    def evaluate(self, out=None, data: mujoco.MjData | None = None) -> list[float]:
        """Returns the breakdown of data's current state (default: the run's own; into `out` if
        given) without writing qfrc_passive: the loads as they will be at the next step. The
        kinematics must be current (mj_kinematics/mj_comPos or mj_forward)."""
        data = self.data if data is None else data
        if self._native is not None:
            self._native.evaluate(self._block, data.userdata, data.xpos, data.xmat, data.subtree_com, data.qpos,
                                  data.qvel, data.ctrl, data.time, self._ix)
            O = self.loads(data).tolist()
        else:
            O = self._evaluate(data)
        if out is None:
            return list(O)
        out[:] = O
        return out

    # -- installing -----------------------------------------------------------------------------------
    @classmethod
    def live(cls) -> dict[str, int]:
        """Returns how many FluidCallbacks of each kernel are entered now."""
        with cls._lock:
            return dict(cls._live)

    @classmethod
    def hold_native(cls) -> None:
        """Counts a native-kernel run that has no FluidCallback of its own (the batch engine's
        worlds: the compiled hook serves them all) as live, installing the hook; raises
        RuntimeError while a Python-kernel callback holds MuJoCo's global mjcb_passive. Pair
        with release_native."""
        with cls._lock:
            if cls._live["python"]:
                raise RuntimeError("a Python-kernel FluidCallback is installed: MuJoCo's mjcb_passive is global "
                                   "(several runs at once need the native kernel)")
            native.install()
            cls._live["native"] += 1

    @classmethod
    def release_native(cls) -> None:
        """Ends a hold_native."""
        with cls._lock:
            cls._live["native"] = max(0, cls._live["native"] - 1)

    def __enter__(self) -> "FluidCallback":
        with FluidCallback._lock:
            live = FluidCallback._live
            if self._entered:
                raise RuntimeError("this FluidCallback is already installed")
            if self.kernel == "native":
                if live["python"]:
                    raise RuntimeError("a Python-kernel FluidCallback is installed: MuJoCo's mjcb_passive is global")
                native.install()
                self._native = native.compiled()
            else:
                if live["python"] or live["native"]:
                    raise RuntimeError("a FluidCallback is already installed (MuJoCo's mjcb_passive is global; "
                                       "several runs at once need the native kernel)")
                current = mujoco.get_mjcb_passive()
                if current is not None and not native.installed():
                    raise native.HookTaken("MuJoCo's mjcb_passive already holds another function; the Python "
                                           "kernel needs it: remove it with mujoco.set_mjcb_passive(None)")
                mujoco.set_mjcb_passive(self)
            live[self.kernel] += 1
            self._entered = True
        return self

    def __exit__(self, *exc) -> None:
        with FluidCallback._lock:
            if not self._entered:
                return
            self._entered = False
            FluidCallback._live[self.kernel] -= 1
            self._native = None
            if self.kernel == "python":
                mujoco.set_mjcb_passive(None)
                native.restore()  # the compiled hook, where this process had it installed
