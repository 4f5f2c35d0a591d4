"""MuJoCo's struct layout as its headers document it, for the compiled passive hook.

`mujoco.introspect` (generated from the installed wheel's own headers) declares every field of
mjModel and mjData with its C type; they are turned here into ctypes Structures, so the offsets
are the ones the C ABI gives those declarations (ctypes applies the platform's alignment rules).
`offsets()` returns the byte offset of every field the hook reads; sim/native.py compiles them
into the kernel as constants (its cache key includes them). `check()` holds them against the
library itself once per process: a model loaded and stepped by MuJoCo's C API through ctypes
(`mj_loadModelBuffer`, `mj_makeData`, `mj_forward` of the library the `mujoco` package loaded)
is read through these offsets and must give what the bindings give for the same model — the
counts, the model arrays, the state written through them and read back by `mj_getState`, the
kinematics, mass matrix and passive forces. Nothing searches memory and nothing here uses the
bindings' private struct addresses.

`library()` is the MuJoCo library the bindings loaded, reached through the extension module that
binds its functions (dlsym on that handle searches its dependencies): no path or version is
written anywhere.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import threading

import mujoco
import numpy as np
from mujoco.introspect import ast_nodes, structs

# the C types the two structs use (mjtype.h: mjtNum double, mjtSize int64_t, mjtByte unsigned
# char, mjtBool _Bool), and the ones their nested structs use
_PRIMITIVES = {
    "int": ctypes.c_int, "unsigned int": ctypes.c_uint, "float": ctypes.c_float, "double": ctypes.c_double,
    "char": ctypes.c_char, "unsigned char": ctypes.c_ubyte, "size_t": ctypes.c_size_t,
    "uintptr_t": ctypes.c_size_t, "uint64_t": ctypes.c_uint64, "int64_t": ctypes.c_int64,
    "mjtNum": ctypes.c_double, "mjtSize": ctypes.c_int64, "mjtByte": ctypes.c_ubyte, "mjtBool": ctypes.c_bool,
}

# what the hook reads: mjModel's counts and arrays, MjData's arrays and its time
MODEL_FIELDS = ("nv", "nnumeric", "numeric_adr", "numeric_size", "numeric_data", "ntuple", "tuple_adr",
                "tuple_size", "tuple_objtype", "tuple_objid", "tuple_objprm", "nuserdata", "jnt_qposadr",
                "jnt_dofadr", "M_rownnz", "M_rowadr", "M_colind", "opt")
DATA_FIELDS = ("time", "qpos", "qvel", "ctrl", "xpos", "xmat", "subtree_com", "qfrc_passive", "M", "userdata",
               "qacc", "subtree_linvel", "sensordata", "energy", "warning")

_LOCK = threading.Lock()
_CHECKED: list[bool] = []


def _ctype(t):
    """Returns the ctypes type of an introspect type declaration."""
    if isinstance(t, ast_nodes.PointerType):
        return ctypes.c_void_p
    if isinstance(t, ast_nodes.ArrayType):
        out = _ctype(t.inner_type)
        for n in reversed(t.extents):
            out = out * n
        return out
    if isinstance(t, (ast_nodes.AnonymousStructDecl, ast_nodes.AnonymousUnionDecl)):
        return _compose("anonymous", t.fields, union=isinstance(t, ast_nodes.AnonymousUnionDecl))
    if isinstance(t, ast_nodes.ValueType):
        if t.name in _PRIMITIVES:
            return _PRIMITIVES[t.name]
        if t.name in structs.STRUCTS:
            return struct(t.name)
        from mujoco.introspect import enums
        if t.name in enums.ENUMS:
            return ctypes.c_int
    raise TypeError(f"mujoco.introspect type {t!r} has no ctypes equivalent here")


def _compose(name: str, fields, union: bool = False):
    members = []
    for f in fields:
        if isinstance(f, (ast_nodes.AnonymousStructDecl, ast_nodes.AnonymousUnionDecl)):
            raise TypeError(f"{name}: an anonymous member without a name is not supported")
        members.append((f.name, _ctype(f.type)))
    base = ctypes.Union if union else ctypes.Structure
    return type(name, (base,), {"_fields_": members})


@functools.cache
def struct(name: str) -> type:
    """Returns the ctypes Structure of MuJoCo struct `name` (e.g. "mjData") as introspect declares it."""
    return _compose(name, structs.STRUCTS[name].fields)


@functools.cache
def offsets() -> dict[str, int]:
    """Returns {"m.<field>" / "d.<field>": byte offset} of every field the hook reads."""
    m, d = struct("mjModel"), struct("mjData")
    out = {f"m.{f}": getattr(m, f).offset for f in MODEL_FIELDS}
    out.update({f"d.{f}": getattr(d, f).offset for f in DATA_FIELDS})
    return out


def signature() -> str:
    """Returns a short hash of the offsets (the compiled kernel's cache key includes it)."""
    text = ";".join(f"{k}={v}" for k, v in sorted(offsets().items()))
    text += f";mjModel={ctypes.sizeof(struct('mjModel'))};mjData={ctypes.sizeof(struct('mjData'))}"
    return hashlib.sha256(text.encode()).hexdigest()[:12]


@functools.cache
def library() -> ctypes.CDLL:
    """Returns the MuJoCo library the bindings use, through the extension that binds its functions."""
    import mujoco._functions as bound

    lib = ctypes.CDLL(bound.__file__)  # the loaded extension; its symbol lookup reaches libmujoco
    lib.mj_loadModelBuffer.restype = ctypes.c_void_p
    lib.mj_loadModelBuffer.argtypes = [ctypes.c_void_p, ctypes.c_int64]
    lib.mj_makeData.restype = ctypes.c_void_p
    lib.mj_makeData.argtypes = [ctypes.c_void_p]
    for fn in ("mj_forward", "mj_deleteData", "mj_factorM"):
        getattr(lib, fn).restype = None
    lib.mj_forward.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    lib.mj_factorM.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    lib.mj_deleteData.argtypes = [ctypes.c_void_p]
    lib.mj_deleteModel.restype = None
    lib.mj_deleteModel.argtypes = [ctypes.c_void_p]
    lib.mj_getState.restype = None
    lib.mj_getState.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_uint]
    return lib


def function_address(name: str) -> int:
    """Returns the address of MuJoCo function `name` in the library the bindings loaded."""
    return ctypes.cast(getattr(library(), name), ctypes.c_void_p).value


def hook_address() -> int:
    """Returns the address of the function now installed as mjcb_passive (0: none)."""
    return ctypes.c_void_p.in_dll(library(), "mjcb_passive").value or 0


# the check's model: a free body with children, hinges, an actuator, custom numeric and tuple
# fields and user data, so every array read has its own distinct contents
_CHECK_XML = """<mujoco>
  <size nuserdata="5"/>
  <custom>
    <numeric name="a" data="1 2 3"/>
    <numeric name="b" data="4.5 5.5"/>
    <tuple name="t"><element objtype="body" objname="root" prm="7"/><element objtype="joint" objname="h2" prm="8"/></tuple>
  </custom>
  <worldbody>
    <body name="root" pos="0 0 1">
      <freejoint/>
      <geom size=".1 .2 .05" type="box" mass="1.3"/>
      <body pos=".2 0 0"><joint name="h1" axis="0 1 0" damping=".1" stiffness="2"/><geom size=".05" mass=".2"/>
        <body pos=".1 0 0"><joint name="h2" axis="1 0 0" stiffness="3"/><geom size=".03" mass=".1"/></body>
      </body>
    </body>
  </worldbody>
  <actuator><motor joint="h1"/><motor joint="h2" gear="2"/></actuator>
</mujoco>"""


def _read(base: int, field: str, dtype, n: int) -> np.ndarray:
    """Returns n values of dtype at the array whose pointer is field (an offsets() key) of base."""
    ptr = ctypes.c_void_p.from_address(base + offsets()[field]).value
    if n == 0:
        return np.zeros(0, dtype=dtype)
    return np.ctypeslib.as_array((np.ctypeslib.as_ctypes_type(dtype) * n).from_address(ptr)).copy()


def _pointer(base: int, field: str) -> int:
    return ctypes.c_void_p.from_address(base + offsets()[field]).value


def _scalar(base: int, field: str, ctype) -> float:
    return ctype.from_address(base + offsets()[field]).value


def check(again: bool = False) -> None:
    """Holds the offsets against the library (see the module docstring); raises RuntimeError
    naming the first field that disagrees. Runs once per process (again: once more)."""
    with _LOCK:
        if _CHECKED and not again:
            return
        _check()
        _CHECKED.append(True)


def _check() -> None:
    lib = library()
    ref = mujoco.MjModel.from_xml_string(_CHECK_XML)
    size = mujoco.mj_sizeModel(ref)
    buf = np.zeros(size, dtype=np.uint8)
    mujoco.mj_saveModel(ref, None, buf)
    m = lib.mj_loadModelBuffer(buf.ctypes.data, size)
    if not m:
        raise RuntimeError("MuJoCo's C API could not load the layout check's model")
    d = lib.mj_makeData(m)
    try:
        _compare(lib, ref, m, d)
    finally:
        lib.mj_deleteData(d)
        lib.mj_deleteModel(m)


def _fail(what: str) -> None:
    raise RuntimeError(f"MuJoCo {mujoco.__version__}'s {what} is not where its headers (mujoco.introspect) put it: "
                       "the compiled fluid kernel cannot read this build; use sim.kernel = \"python\"")


def _compare(lib, ref: mujoco.MjModel, m: int, d: int) -> None:
    i32, f64 = np.int32, np.float64
    for name in ("nv", "nnumeric", "ntuple", "nuserdata"):
        if _scalar(m, f"m.{name}", ctypes.c_int64) != getattr(ref, name):
            _fail(f"mjModel.{name}")
    sizes = {"numeric_adr": (i32, ref.nnumeric), "numeric_size": (i32, ref.nnumeric),
             "numeric_data": (f64, ref.nnumericdata), "tuple_adr": (i32, ref.ntuple),
             "tuple_size": (i32, ref.ntuple), "tuple_objtype": (i32, ref.ntupledata),
             "tuple_objid": (i32, ref.ntupledata), "tuple_objprm": (f64, ref.ntupledata),
             "jnt_qposadr": (i32, ref.njnt), "jnt_dofadr": (i32, ref.njnt), "M_rownnz": (i32, ref.nv),
             "M_rowadr": (i32, ref.nv), "M_colind": (i32, ref.nC)}
    for name, (dt, n) in sizes.items():
        if not np.array_equal(_read(m, f"m.{name}", dt, n), np.ravel(getattr(ref, name))):
            _fail(f"mjModel.{name}")
    # a state written through the offsets, read back by MuJoCo itself
    rng = np.random.default_rng(1)
    data = mujoco.MjData(ref)
    data.qpos[:] = ref.qpos0 + rng.uniform(-0.3, 0.3, ref.nq)
    data.qpos[3:7] /= np.linalg.norm(data.qpos[3:7])
    data.qvel[:] = rng.normal(size=ref.nv)
    data.ctrl[:] = rng.normal(size=ref.nu)
    data.userdata[:] = rng.normal(size=ref.nuserdata)
    data.time = 1.625
    ctypes.c_double.from_address(d + offsets()["d.time"]).value = data.time
    for name in ("qpos", "qvel", "ctrl", "userdata"):
        arr = getattr(data, name)
        dst = _pointer(d, f"d.{name}")
        ctypes.memmove(dst, arr.ctypes.data, arr.nbytes)
    spec = int(mujoco.mjtState.mjSTATE_TIME | mujoco.mjtState.mjSTATE_QPOS | mujoco.mjtState.mjSTATE_QVEL
               | mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_USERDATA)
    want = np.zeros(mujoco.mj_stateSize(ref, spec))
    mujoco.mj_getState(ref, data, want, spec)
    got = np.zeros_like(want)
    lib.mj_getState(m, d, got.ctypes.data, spec)
    if not np.array_equal(got, want):
        _fail("MjData state (time, qpos, qvel, ctrl or userdata)")
    # what the pipeline writes, read through the offsets (the hook is this process's, or none:
    # the check's model carries no fluid constants, so the flyfish hook leaves it alone)
    mujoco.mj_forward(ref, data)
    lib.mj_forward(m, d)
    for name in ("xpos", "xmat", "subtree_com", "qfrc_passive", "M"):
        arr = getattr(data, name)
        if not np.array_equal(_read(d, f"d.{name}", f64, arr.size), arr.ravel()):
            _fail(f"MjData.{name}")
