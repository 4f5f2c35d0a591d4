"""The fluid kernel for MuJoCo Warp, generated from the physics source numba compiles.

One physics source: every function physics/_kernel.py marks (the ones numba compiles into the
native hook, sim/native.py) is rewritten into a Warp function (`@wp.func`), module by module, into
a generated package in the cache folder — nothing in physics/ is written twice. The rewrite is
mechanical (an AST pass, `warp_source`):

- `@kernel` becomes `@wp.func`; every argument is annotated `typing.Any`, so Warp types each call
  by what it is given (a row of a `(nworld, n)` array, a tuple, a scalar);
- every float literal, float default and float module constant the functions read becomes
  `_F(value)`, `_F` being the generated package's scalar type (`wp.float32` — MuJoCo Warp's
  `float` — or `wp.float64`): Warp types an untyped literal as float32 and adds no implicit
  conversions, so this is what makes the same source compile in either precision, and what makes
  a variable that starts at a literal a variable (Warp treats `x = 0.0` as a constant);
- an integer or boolean literal assigned to a name becomes `int(v)` / `bool(v)` (a variable too);
- `a = b = v` becomes `a = v; b = a` (Warp has no chained assignment).

Nothing else changes: `math.*` are Warp builtins, tuples and multiple returns are Warp's, module
constants (the layout's slots) are compile-time constants. Every other construct the physics uses
— loops over fixed-size rows, `if`/`else`, early returns, conditional expressions — Warp compiles
as it stands; a construct it cannot compile is an error at generation with the line in the
generated file, which `tests/model/test_warp.py` catches on the current source.

The generated package holds the kernels of the batch (`loads_kernel`: one thread per world,
`robot_loads` on row w of S, O, W and the constants' row w, or row 0 when all worlds share them);
`sim/warp_engine.py` adds the MuJoCo Warp hook. Generated sources are cached per Warp version,
precision and a hash of the physics sources (`cache_dir()`); Warp caches the compiled kernels in
its own kernel cache (`warp.config.kernel_cache_dir`, ~/.cache/warp/<version> by default; one
compile of ~1 min per precision on a 2-core machine, loaded in ~1 s afterwards).

Warp is optional (`pip install "flyfish_mj[warp]"`); `require()` says how to install it.
"""

from __future__ import annotations

import ast
import copy
import hashlib
import importlib
import importlib.util
import inspect
import sys
import tempfile
import threading
import types
from pathlib import Path

from ..errors import ConfigError
from ..outputs import cache_root, folder_writable, write_if_changed
from ..physics import _kernel, joint_space, loads  # noqa: F401  (their kernel functions register)

INSTALL_HINT = ('the warp backend needs MuJoCo Warp: pip install "flyfish_mj[warp]" '
                '(mujoco-warp and warp-lang; the CPU device needs nothing else, a GPU needs an NVIDIA driver)')
PRECISIONS = ("float32", "float64")
_LOCK = threading.Lock()
_GENERATED: dict[str, types.ModuleType] = {}
_INIT: list[bool] = []


def available() -> bool:
    """Returns True when warp-lang and mujoco-warp are installed."""
    try:
        return importlib.util.find_spec("warp") is not None and importlib.util.find_spec("mujoco_warp") is not None
    except (ImportError, ValueError):  # (a module blocked in sys.modules)
        return False


def require():
    """Returns the warp module (initialised, quiet); raises ConfigError with the install hint
    when warp-lang or mujoco-warp is missing."""
    if not available():
        raise ConfigError(INSTALL_HINT)
    try:
        import warp as wp

        if not _INIT:
            wp.config.log_level = 30  # warp.LOG_WARNING, before Warp initialises: no banner or compile log
        import mujoco_warp  # noqa: F401
    except ImportError as exc:  # installed but broken (a missing shared library, ...)
        raise ConfigError(f"{INSTALL_HINT}; importing it failed: {exc}") from None
    if not _INIT:
        wp.init()
        _INIT.append(True)
    return wp


def _kernel_modules() -> list[str]:
    """Returns the physics modules holding kernel functions (short names)."""
    return sorted({f.__module__.rsplit(".", 1)[1] for f in _kernel.KERNEL_FUNCTIONS})


def source_hash() -> str:
    """Returns a hash of the physics sources, this generator and the kernels' template."""
    physics = Path(_kernel.__file__).parent
    h = hashlib.sha256()
    for f in sorted(physics.glob("*.py")) + [Path(__file__)]:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    """Returns the folder of the generated Warp sources for this Warp version and these sources."""
    import warp as wp

    return cache_root() / f"warp{wp.__version__}-{source_hash()}"


# -- the rewrite -----------------------------------------------------------------------------------
#
# Kinds (what the rewrite knows of a value): "int", "float", "bool", "array" (a flat array of
# floats: C, S, O, W, a table), ("tuple", (kind, ...)), or None (unknown). Parameters take the
# kinds their call sites pass (joined over every call; the entry points' are declared in ENTRIES),
# returns the kinds their return statements give: a few passes over the whole program until
# nothing changes, then the rewrite with what was found.

_UNSEEN = "unseen"  # a parameter no call has reached yet
ENTRIES = {  # the functions the generated kernels call, and what they pass
    ("loads", "robot_loads"): ("array", "array", "array", "array"),
    ("joint_space", "free_joint_mass"): (("tuple", ("float",) * 9), "array", "array"),
    ("joint_space", "add_loads"): ("array", "array", "int", "int", "int"),
}


def _is_float(v) -> bool:
    return isinstance(v, float) and not isinstance(v, bool)


def _join(a, b):
    """Returns the kind that holds both a and b: None where they differ; an unknown (None) leaves
    a known kind (where the unknown is in fact another kind, Warp refuses the mix: a wrong guess
    is an error when it compiles, never a silent conversion)."""
    if a in (_UNSEEN, None):
        return b if b != _UNSEEN else a
    if b in (_UNSEEN, None) or a == b:
        return a
    if isinstance(a, tuple) and isinstance(b, tuple) and len(a[1]) == len(b[1]):
        return ("tuple", tuple(_join(x, y) for x, y in zip(a[1], b[1])))
    return None


def _typed(value: ast.expr, name: str) -> ast.Call:
    return ast.Call(func=ast.Name(id=name, ctx=ast.Load()), args=[value], keywords=[])


def _static(test: ast.expr) -> ast.Call:
    return ast.Call(func=ast.Attribute(value=ast.Name(id="wp", ctx=ast.Load()), attr="static", ctx=ast.Load()),
                    args=[test], keywords=[])


def _flatten(results) -> list[ast.stmt]:
    out: list[ast.stmt] = []
    for r in results:
        if r is None:
            continue
        out.extend(r if isinstance(r, list) else [r])
    return out


def _rebound_names(fn: ast.FunctionDef) -> set[str]:
    """Returns the names a function binds more than once, or inside a loop (parameters count
    as one binding)."""
    count: dict[str, int] = {a.arg: 1 for a in fn.args.args + fn.args.kwonlyargs}
    in_loop: set[str] = set()

    def stores(target):
        return [n.id for n in ast.walk(target) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)]

    def walk(node, loop):
        for child in ast.iter_child_nodes(node):
            names = []
            if isinstance(child, (ast.Assign, ast.AugAssign, ast.AnnAssign)):
                for t in (child.targets if isinstance(child, ast.Assign) else [child.target]):
                    names += stores(t)
            elif isinstance(child, ast.For):
                names += stores(child.target)
            for n in names:
                count[n] = count.get(n, 0) + 1
                if loop:
                    in_loop.add(n)
            walk(child, loop or isinstance(child, (ast.For, ast.While)))
    walk(fn, False)
    return {n for n, c in count.items() if c > 1} | in_loop


def _bound_names(fn: ast.FunctionDef) -> set[str]:
    """Returns the names a function binds (arguments, assignment and loop targets)."""
    names = {a.arg for a in fn.args.args + fn.args.kwonlyargs}
    for node in ast.walk(fn):
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
    return names


class _Program:
    """Every kernel function's AST (module, name) -> FunctionDef, and what the passes found."""

    def __init__(self, names: list[str]):
        self.modules = {n: importlib.import_module(f"flyfish_mj.physics.{n}") for n in names}
        self.trees = {n: ast.parse(inspect.getsource(m)) for n, m in self.modules.items()}
        self.functions: dict[tuple[str, str], ast.FunctionDef] = {}
        for n, tree in self.trees.items():
            for node in tree.body:
                if isinstance(node, ast.FunctionDef) and _is_kernel(node, self.modules[n]):
                    self.functions[(n, node.name)] = node
        self._by_object = {id(getattr(self.modules[k[0]], k[1])): k for k in self.functions}
        self.params = {k: [_UNSEEN] * len(f.args.args) for k, f in self.functions.items()}
        self.returns: dict[tuple[str, str], object] = {k: _UNSEEN for k in self.functions}
        for k, kinds in ENTRIES.items():
            self.params[k] = list(kinds)

    def key_of(self, obj) -> tuple[str, str] | None:
        """Returns the key of a kernel function object (or None)."""
        return self._by_object.get(id(obj))

    def solve(self, max_passes: int = 20) -> None:
        """Runs the analysis until the parameters' and returns' kinds no longer change."""
        for _ in range(max_passes):
            before = (copy.deepcopy(self.params), dict(self.returns))
            for key, fn in self.functions.items():
                tr = _ToWarp(self, key)
                tr.rewrite(copy.deepcopy(fn))
                self.returns[key] = _join(self.returns[key], tr.returned)
            if (self.params, self.returns) == before:
                return
        raise RuntimeError("flyfish_mj.sim.warp_kernel: the kinds of the kernel's values did not settle")


class WarpGenerationError(RuntimeError):
    """The physics source uses a construct the Warp rewrite cannot carry over (the message says
    which function and what to write instead)."""


class _ToWarp(ast.NodeTransformer):
    """Rewrites one kernel function (see the module docstring). It follows which values are ints
    and which floats (literals, int()/float(), range() loop variables, module constants, math.*,
    the arrays' floats, what calls pass and return), and where Python mixes the two in
    arithmetic, a comparison, min/max or a conditional expression, it converts the int to _F as
    Python does; `/` of two ints is true division as in Python (Warp's int / int floors). What
    it cannot type it leaves to Warp, which refuses a real mix when it compiles."""

    def __init__(self, program: _Program, key: tuple[str, str]):
        self.program = program
        self.key = key
        self.module = program.modules[key[0]]
        self.fn = program.functions[key]
        self.locals = _bound_names(self.fn)
        self.kinds: dict[str, object] = {}
        self.unrolled: list[str] = []  # enclosing loop variables over constant ranges (Warp unrolls them)
        self.returned = _UNSEEN
        # tuples bound more than once are kept as scalars (name__0, name__1, ...): Warp can neither
        # rebind a tuple variable nor merge two tuples where branches meet
        self.rebound = _rebound_names(self.fn)
        self.scalar: dict[str, int] = {}
        self.temps = 0
        self._in_loop = 0

    def rewrite(self, fn: ast.FunctionDef) -> ast.FunctionDef:
        """Returns fn rewritten for Warp (and records what its calls pass and it returns)."""
        params = self.program.params[self.key]
        args = fn.args.args
        defaults = [None] * (len(args) - len(fn.args.defaults)) + list(fn.args.defaults)
        new_defaults = []
        for a, kind, d in zip(args, params, defaults):
            if d is not None:
                d = self.visit(d)
                new_defaults.append(d)
                kind = _join(kind, self._kind(d))
            self.kinds[a.arg] = None if kind == _UNSEEN else kind
            a.annotation = ast.Name(id="_Any", ctx=ast.Load())
        fn.args.defaults = new_defaults
        unpack = []
        for a in args:  # a tuple parameter the body rebinds: its elements into scalars first
            kind = self.kinds.get(a.arg)
            if a.arg in self.rebound and isinstance(kind, tuple):
                target = self._scalar_target(a.arg, kind)
                unpack.append(ast.Assign(targets=[target], value=ast.Name(id=a.arg, ctx=ast.Load())))
        body = [stmt for stmt in fn.body
                if not (isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Constant))]  # (the docstring)
        doc = fn.body[:1] if len(body) < len(fn.body) else []
        fn.body = doc + unpack + _flatten(self.visit(stmt) for stmt in body)
        fn.returns = None
        return fn

    # -- tuples kept as scalars ------------------------------------------------------------------
    def _scalar_target(self, name: str, kind) -> ast.Tuple:
        """Returns the store target (name__0, ..., name__k) of a tuple name kept as scalars."""
        n = len(kind[1])
        if self.scalar.setdefault(name, n) != n:
            raise WarpGenerationError(f"{self.key[0]}.{self.key[1]}: {name} is bound to tuples of different lengths")
        for i, k in enumerate(kind[1]):
            self._bind(f"{name}__{i}", k)
        return ast.Tuple(elts=[ast.Name(id=f"{name}__{i}", ctx=ast.Store()) for i in range(n)], ctx=ast.Store())

    def _scalar_load(self, name: str) -> ast.Tuple:
        elts = [self.visit(ast.Name(id=f"{name}__{i}", ctx=ast.Load())) for i in range(self.scalar[name])]
        return self._mark(ast.Tuple(elts=elts, ctx=ast.Load()), ("tuple", tuple(self._kind(e) for e in elts)))

    def _scalar_target_of(self, target: ast.expr, kind):
        """Returns the store target for a Name target that is (or becomes) a tuple kept as
        scalars, else None."""
        if isinstance(target, ast.Name) and (target.id in self.scalar or (
                target.id in self.rebound and isinstance(kind, tuple))):
            if not isinstance(kind, tuple):
                kind = ("tuple", (None,) * self.scalar[target.id])
            return self._scalar_target(target.id, kind)
        return None

    # -- kinds ---------------------------------------------------------------------------------
    @staticmethod
    def _kind(node):
        return getattr(node, "_flyfish_kind", None)

    @staticmethod
    def _mark(node, kind):
        node._flyfish_kind = kind
        return node

    def _to_float(self, node: ast.expr) -> ast.expr:
        return self._mark(_typed(node, "_F"), "float")

    def _bind(self, name: str, kind) -> None:
        """Records a binding: a name bound to different kinds is unknown (Warp refuses a real
        mismatch anyway); an unknown binding leaves a known kind."""
        old = self.kinds.get(name, _UNSEEN)
        if kind is None:
            self.kinds.setdefault(name, None)
        elif old in (_UNSEEN, None):
            self.kinds[name] = kind
        elif old != kind:
            self.kinds[name] = _join(old, kind)

    def _global(self, node: ast.expr):
        """Returns the module-level value a Name or module.attr refers to, or _UNSEEN."""
        g = vars(self.module)
        if isinstance(node, ast.Name) and node.id not in self.locals and node.id in g:
            return g[node.id]
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id not in self.locals:
            mod = g.get(node.value.id)
            if isinstance(mod, types.ModuleType) and hasattr(mod, node.attr):
                return getattr(mod, node.attr)
        return _UNSEEN

    def _constant(self, node: ast.expr):
        """Returns the rewrite of a module constant: a float typed, an int marked, a tuple of
        numbers spelled out (Warp reads no tuple from a module), else None."""
        value = self._global(node)
        if _is_float(value):
            return self._to_float(node)
        if isinstance(value, bool):
            return self._mark(node, "bool")
        if isinstance(value, int):
            return self._mark(node, "int")
        if isinstance(value, tuple) and value and all(isinstance(v, (int, float)) for v in value):
            elts = [self.visit(ast.Constant(v)) for v in value]
            return self._mark(ast.Tuple(elts=elts, ctx=ast.Load()), ("tuple", tuple(self._kind(e) for e in elts)))
        return None

    # -- expressions ---------------------------------------------------------------------------
    def visit_Constant(self, node: ast.Constant):
        if _is_float(node.value):
            return self._to_float(node)
        if isinstance(node.value, bool):
            return self._mark(node, "bool")
        if isinstance(node.value, int):
            return self._mark(node, "int")
        return node

    def visit_Name(self, node: ast.Name):
        if not isinstance(node.ctx, ast.Load):
            return node
        if node.id in self.scalar:
            return self._scalar_load(node.id)
        if node.id in self.locals:
            kind = self.kinds.get(node.id)
            return self._mark(node, None if kind == _UNSEEN else kind)
        return self._constant(node) or node

    def visit_Attribute(self, node: ast.Attribute):
        if isinstance(node.ctx, ast.Load):
            out = self._constant(node)
            if out is not None:
                return out
        return self.generic_visit(node)

    def visit_Tuple(self, node: ast.Tuple):
        self.generic_visit(node)
        return self._mark(node, ("tuple", tuple(self._kind(e) for e in node.elts)))

    def visit_Subscript(self, node: ast.Subscript):
        if isinstance(node.value, ast.Name) and node.value.id in self.scalar and isinstance(node.ctx, ast.Load):
            name, n = node.value.id, self.scalar[node.value.id]
            index = node.slice
            if isinstance(index, ast.Constant) and isinstance(index.value, int) and -n <= index.value < n:
                return self.visit(ast.Name(id=f"{name}__{index.value % n}", ctx=ast.Load()))
            if isinstance(index, ast.Name) and index.id in self.unrolled:  # g[i], i a constant: one branch
                out = ast.Name(id=f"{name}__{n - 1}", ctx=ast.Load())
                for i in range(n - 2, -1, -1):
                    test = ast.Compare(left=ast.Name(id=index.id, ctx=ast.Load()), ops=[ast.Eq()],
                                       comparators=[ast.Constant(i)])
                    out = ast.IfExp(test=test, body=ast.Name(id=f"{name}__{i}", ctx=ast.Load()), orelse=out)
                return self.visit(out)
            raise WarpGenerationError(f"{self.key[0]}.{self.key[1]}: the rebound tuple {name} is indexed by "
                                      f"{ast.unparse(index)}, not a constant")
        self.generic_visit(node)
        base = self._kind(node.value)
        if base == "array":
            return self._mark(node, "float")
        if isinstance(base, tuple):
            elts = base[1]
            index = node.slice
            if isinstance(index, ast.Constant) and isinstance(index.value, int) and -len(elts) <= index.value < len(elts):
                return self._mark(node, elts[index.value])
            kind = _UNSEEN
            for e in elts:
                kind = _join(kind, e)
            return self._mark(node, None if kind == _UNSEEN else kind)
        return node

    def _callee(self, f: ast.expr):
        g = vars(self.module)
        if isinstance(f, ast.Name) and f.id not in self.locals:
            return self.program.key_of(g.get(f.id))
        if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name):
            mod = g.get(f.value.id)
            if isinstance(mod, types.ModuleType):
                return self.program.key_of(getattr(mod, f.attr, None))
        return None

    def visit_Call(self, node: ast.Call):
        self.generic_visit(node)
        f = node.func
        name = f.id if isinstance(f, ast.Name) else None
        if name in ("int", "len"):
            return self._mark(node, "int")
        if name in ("float", "_F"):
            return self._mark(node, "float")
        if name == "bool":
            return self._mark(node, "bool")
        if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and f.value.id == "math":
            return self._mark(node, "float")
        if name in ("abs", "min", "max"):
            kinds = [self._kind(a) for a in node.args]
            if "float" in kinds and "int" in kinds:
                node.args = [self._to_float(a) if k == "int" else a for a, k in zip(node.args, kinds)]
                return self._mark(node, "float")
            if kinds and all(k == kinds[0] for k in kinds):
                return self._mark(node, kinds[0])
            return node
        callee = self._callee(f)
        if callee is not None:
            params = self.program.params[callee]
            for i, a in enumerate(node.args[:len(params)]):
                params[i] = _join(params[i], self._kind(a))
            fdef = self.program.functions[callee]
            names = [a.arg for a in fdef.args.args]
            for kw in node.keywords:
                if kw.arg in names:
                    i = names.index(kw.arg)
                    params[i] = _join(params[i], self._kind(kw.value))
            ret = self.program.returns[callee]
            return self._mark(node, None if ret == _UNSEEN else ret)
        return node

    def _pair(self, a: ast.expr, b: ast.expr):
        """Returns (a, b, kind) with an int converted where the other is a float."""
        ka, kb = self._kind(a), self._kind(b)
        if ka == "int" and kb == "float":
            return self._to_float(a), b, "float"
        if ka == "float" and kb == "int":
            return a, self._to_float(b), "float"
        if ka == kb:
            return a, b, ka
        return a, b, None

    def visit_BinOp(self, node: ast.BinOp):
        self.generic_visit(node)
        if isinstance(node.op, ast.Div):
            if self._kind(node.left) == "int":
                node.left = self._to_float(node.left)
            if self._kind(node.right) == "int":
                node.right = self._to_float(node.right)
        node.left, node.right, kind = self._pair(node.left, node.right)
        return self._mark(node, kind)

    def visit_UnaryOp(self, node: ast.UnaryOp):
        self.generic_visit(node)
        return self._mark(node, "bool" if isinstance(node.op, ast.Not) else self._kind(node.operand))

    def visit_Compare(self, node: ast.Compare):
        self.generic_visit(node)
        operands = [node.left] + list(node.comparators)
        for i in range(len(operands) - 1):
            operands[i], operands[i + 1], _ = self._pair(operands[i], operands[i + 1])
        node.left, node.comparators = operands[0], operands[1:]
        return self._mark(node, "bool")

    def visit_BoolOp(self, node: ast.BoolOp):
        self.generic_visit(node)
        return self._mark(node, "bool")

    def _is_static(self, expr: ast.expr, loop_var: bool = True) -> bool:
        """Returns True for an expression of unrolled loop variables (at least one, unless
        loop_var is False) and int constants only, which Warp evaluates at compile time under
        wp.static. A test: Warp then takes one branch, as Python takes one at run time (else it
        compiles both, and `pelvic[i] if i < 2 else 0.0` indexes a pair out of bounds); a range
        bound (`range(i + 1)` in a loop over i): Warp unrolls that loop too."""
        names = [n for n in ast.walk(expr) if isinstance(n, ast.Name)]
        if any(isinstance(n, ast.Call) for n in ast.walk(expr)):
            return False
        if loop_var and not any(n.id in self.unrolled for n in names):
            return False
        return all(n.id in self.unrolled or (n.id not in self.locals and isinstance(self._global(n), int))
                   for n in names)

    def visit_IfExp(self, node: ast.IfExp):
        static = self._is_static(node.test)
        self.generic_visit(node)
        if static:
            node.test = _static(node.test)
        node.body, node.orelse, kind = self._pair(node.body, node.orelse)
        return self._mark(node, kind)

    # -- statements ----------------------------------------------------------------------------
    def visit_Return(self, node: ast.Return):
        if node.value is not None:
            node.value = self.visit(node.value)
            self.returned = _join(self.returned, self._kind(node.value))
        return node

    def visit_Assign(self, node: ast.Assign):
        node.value = value = self.visit(node.value)

        def variable(e):  # a literal int/bool assigned: a variable, not a constant
            if isinstance(e, ast.Constant) and isinstance(e.value, (bool, int)):
                return self._mark(_typed(e, "bool" if isinstance(e.value, bool) else "int"), self._kind(e))
            return e
        if isinstance(value, ast.Tuple):
            value.elts = [variable(e) for e in value.elts]
        else:
            node.value = value = variable(value)
        kind = self._kind(value)
        before: list[ast.stmt] = []
        after: list[ast.stmt] = []
        for ti, t in enumerate(node.targets):
            scalar = self._scalar_target_of(t, kind)
            if scalar is not None:
                node.targets[ti] = scalar
            elif isinstance(t, ast.Name):
                self._bind(t.id, kind)
            elif isinstance(t, ast.Tuple):
                elts = kind[1] if isinstance(kind, tuple) and len(kind[1]) == len(t.elts) else (None,) * len(t.elts)
                for ei, (e, k) in enumerate(zip(t.elts, elts)):
                    scalar = self._scalar_target_of(e, k)
                    if scalar is not None:  # x, g = f(): g through a temporary (bound once: not in a loop)
                        if self.unrolled or self._in_loop:
                            raise WarpGenerationError(
                                f"{self.key[0]}.{self.key[1]}: the rebound tuple {e.id} is unpacked from a "
                                "tuple inside a loop (Warp cannot rebind the temporary): return its elements")
                        self.temps += 1
                        temp = f"_flyfish_t{self.temps}"
                        t.elts[ei] = ast.Name(id=temp, ctx=ast.Store())
                        after.append(ast.Assign(targets=[scalar], value=ast.Name(id=temp, ctx=ast.Load())))
                    elif isinstance(e, ast.Name):
                        self._bind(e.id, k)
        if after:
            return before + [node] + after
        targets = [self.visit(t) for t in node.targets]
        if len(targets) == 1:
            node.targets = targets
            return node
        out = [ast.Assign(targets=[targets[0]], value=value)]
        for t in targets[1:]:  # a = b = v -> a = v; b = a
            out.append(ast.Assign(targets=[t], value=ast.Name(id=targets[0].id, ctx=ast.Load())))
        return out

    def visit_AugAssign(self, node: ast.AugAssign):
        node.value = self.visit(node.value)
        if isinstance(node.target, ast.Name):
            if self.kinds.get(node.target.id) == "float" and self._kind(node.value) == "int":
                node.value = self._to_float(node.value)
        else:
            node.target = self.visit(node.target)
            if self._kind(node.target) == "float" and self._kind(node.value) == "int":
                node.value = self._to_float(node.value)
        return node

    def visit_For(self, node: ast.For):
        it = node.iter
        unrolled = False
        if isinstance(node.target, ast.Name) and isinstance(it, ast.Call) and isinstance(it.func, ast.Name) \
                and it.func.id == "range":
            # a range of constants: Warp unrolls it (up to its max_unroll, 16 iterations; always
            # when its body holds a wp.static) and the variable is a compile-time constant in each
            # copy of the body; a bound computed from constants is made one with wp.static
            static = [not isinstance(a, (ast.Constant, ast.Name, ast.Attribute)) and self._is_static(a, loop_var=False)
                      for a in it.args]
            unrolled = all(st or isinstance(a, ast.Constant) or (isinstance(a, (ast.Name, ast.Attribute))
                                                                 and isinstance(self._global(a), int))
                           for a, st in zip(it.args, static))
            node.iter = it = self.visit(it)
            it.args = [_static(a) if st else a for a, st in zip(it.args, static)]
            self._bind(node.target.id, "int")
        else:
            node.iter = self.visit(it)
        if unrolled:
            self.unrolled.append(node.target.id)
        self._in_loop += 1
        node.body = _flatten(self.visit(s) for s in node.body)
        node.orelse = _flatten(self.visit(s) for s in node.orelse)
        self._in_loop -= 1
        if unrolled:
            self.unrolled.pop()
        return node

    def visit_If(self, node: ast.If):
        static = self._is_static(node.test)
        node.test = self.visit(node.test)
        if static:
            node.test = _static(node.test)
        node.body = _flatten(self.visit(s) for s in node.body)
        node.orelse = _flatten(self.visit(s) for s in node.orelse)
        return node

    def visit_While(self, node: ast.While):
        node.test = self.visit(node.test)
        self._in_loop += 1
        node.body = _flatten(self.visit(s) for s in node.body)
        node.orelse = _flatten(self.visit(s) for s in node.orelse)
        self._in_loop -= 1
        return node


def _is_kernel(fn: ast.FunctionDef, module: types.ModuleType) -> bool:
    """Returns True for a function physics/_kernel.py recorded (whichever of its decorators)."""
    return id(getattr(module, fn.name, None)) in {id(f) for f in _kernel.KERNEL_FUNCTIONS}


def _rewrite_import(node: ast.ImportFrom, kernel_mods: set[str], pkg: str) -> list[ast.stmt]:
    """Points a relative import at the generated package (kernel modules) or the installed one."""
    if node.level == 1 and node.module == "_kernel":  # its decorators (kernel, inline, ...): Warp functions
        return [ast.Assign(targets=[ast.Name(id=a.asname or a.name, ctx=ast.Store())],
                           value=ast.Attribute(value=ast.Name(id="wp", ctx=ast.Load()), attr="func", ctx=ast.Load()))
                for a in node.names if a.name != "KERNEL_FUNCTIONS"]
    if node.level == 1 and node.module is None:  # from . import a, b as c
        out = []
        for alias in node.names:
            base = pkg if alias.name in kernel_mods else "flyfish_mj.physics"
            out.append(ast.ImportFrom(module=base, names=[alias], level=0))
        return out
    if node.level == 1:
        base = f"{pkg}.{node.module}" if node.module in kernel_mods else f"flyfish_mj.physics.{node.module}"
        return [ast.ImportFrom(module=base, names=node.names, level=0)]
    if node.level == 2:
        return [ast.ImportFrom(module=f"flyfish_mj.{node.module}" if node.module else "flyfish_mj", names=node.names,
                               level=0)]
    return [node]


_PRELUDE = '''"""Generated by flyfish_mj.sim.warp_kernel from flyfish_mj/physics/{name}.py: its kernel
functions as Warp functions in {precision} (do not edit)."""
import warp as wp
from typing import Any as _Any
_F = wp.{precision}
'''


def warp_sources(precision: str, pkg: str) -> dict[str, str]:
    """Returns every kernel module's source rewritten for Warp in `precision` (module name ->
    source; see the module docstring), its imports pointing at package `pkg`."""
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
    names = _kernel_modules()
    program = _Program(names)
    program.solve()
    out = {}
    for name in names:
        tree = program.trees[name]
        body: list[ast.stmt] = []
        for node in tree.body:
            if isinstance(node, ast.ImportFrom) and node.level > 0:
                body.extend(_rewrite_import(node, set(names), pkg))
            elif isinstance(node, ast.ImportFrom) and node.module == "__future__":
                continue
            elif isinstance(node, ast.FunctionDef) and _is_kernel(node, program.modules[name]):
                body.append(_ToWarp(program, (name, node.name)).rewrite(node))
            else:
                body.append(node)
        tree.body = body
        ast.fix_missing_locations(tree)
        out[name] = _PRELUDE.format(name=name, precision=precision) + ast.unparse(tree) + "\n"
    return out


_KERNELS = '''"""Generated by flyfish_mj.sim.warp_kernel: the batch kernels in {precision} (do not edit)."""
import warp as wp
from flyfish_mj.physics import layout as L
from {pkg}.joint_space import add_loads, free_joint_mass
from {pkg}.loads import robot_loads

F = wp.{precision}
# no adjoints (half the code to compile); on the CPU, LLVM's own inlining (Warp's default raises its
# thresholds 30-fold, which makes this module take minutes to compile)
wp.set_module_options({{"enable_backward": False, "cpu_compiler_flags": "-march=native"}})
# the hook's object indices (ix): root body, root dof, wing qpos x2, wing dofs x2, pelvic qpos x2,
# propeller actuator (sim.callback.Objects.as_array)
IX_BODY = 0
IX_DOF = 1
IX_WQ = 2
IX_WD = 4
IX_PQ = 6
IX_ACT = 8


@wp.kernel
def loads_kernel(C: wp.array2d(dtype=F), S: wp.array2d(dtype=F), O: wp.array2d(dtype=F), W: wp.array2d(dtype=F)):
    """robot_loads of world w: S[w] -> O[w] (scratch W[w]); constants C[w], or C[0] for all."""
    w = wp.tid()
    robot_loads(C[w % C.shape[0]], S[w], O[w], W[w])


@wp.kernel
def passive_kernel(C: wp.array2d(dtype=F), S: wp.array2d(dtype=F), O: wp.array2d(dtype=F), W: wp.array2d(dtype=F),
                   J: wp.array2d(dtype=F), Q: wp.array2d(dtype=F), ix: wp.array(dtype=int), adr: wp.array(dtype=int),
                   xpos: wp.array2d(dtype=wp.vec3), xquat: wp.array2d(dtype=wp.quat), com: wp.array2d(dtype=wp.vec3),
                   qpos: wp.array2d(dtype=wp.float32), qvel: wp.array2d(dtype=wp.float32),
                   ctrl: wp.array2d(dtype=wp.float32), time: wp.array(dtype=wp.float32),
                   qfrc: wp.array2d(dtype=wp.float32), M: wp.array2d(dtype=wp.float32)):
    """MuJoCo Warp's passive hook for world w: MjData's state -> S[w] (as sim/native.py's
    fill_state), robot_loads, the wrench and hinge torques added into qfrc_passive (through Q, the
    kernel's precision) and J' M_A J into the free joint's 21 entries of M (addresses adr), which
    MuJoCo Warp factorises after the passive stage."""
    w = wp.tid()
    s = S[w]
    b = ix[IX_BODY]
    d0 = ix[IX_DOF]
    p = xpos[w, b]
    for i in range(3):
        s[L.S_POS + i] = F(p[i])
    # world_R_body from the body's quaternion (MuJoCo Warp keeps no xmat), as mju_quat2Mat does
    # (MuJoCo Warp stores MuJoCo's (w, x, y, z) order in its wp.quat)
    qt = xquat[w, b]
    q0 = F(qt[0])
    q1 = F(qt[1])
    q2 = F(qt[2])
    q3 = F(qt[3])
    q00 = q0 * q0
    q01 = q0 * q1
    q02 = q0 * q2
    q03 = q0 * q3
    q11 = q1 * q1
    q12 = q1 * q2
    q13 = q1 * q3
    q22 = q2 * q2
    q23 = q2 * q3
    q33 = q3 * q3
    s[L.S_R + 0] = q00 + q11 - q22 - q33
    s[L.S_R + 4] = q00 - q11 + q22 - q33
    s[L.S_R + 8] = q00 - q11 - q22 + q33
    s[L.S_R + 1] = F(2.0) * (q12 - q03)
    s[L.S_R + 2] = F(2.0) * (q13 + q02)
    s[L.S_R + 3] = F(2.0) * (q12 + q03)
    s[L.S_R + 5] = F(2.0) * (q23 - q01)
    s[L.S_R + 6] = F(2.0) * (q13 - q02)
    s[L.S_R + 7] = F(2.0) * (q23 + q01)
    for i in range(3):
        s[L.S_V + i] = F(qvel[w, d0 + i])
        s[L.S_W + i] = F(qvel[w, d0 + 3 + i])
    s[L.S_WING] = F(qpos[w, ix[IX_WQ]])
    s[L.S_WING + 1] = F(qpos[w, ix[IX_WQ + 1]])
    s[L.S_WING_RATE] = F(qvel[w, ix[IX_WD]])
    s[L.S_WING_RATE + 1] = F(qvel[w, ix[IX_WD + 1]])
    s[L.S_PELVIC] = F(qpos[w, ix[IX_PQ]])
    s[L.S_PELVIC + 1] = F(qpos[w, ix[IX_PQ + 1]])
    s[L.S_THROTTLE] = F(ctrl[w, ix[IX_ACT]])
    c = com[w, b]
    dx = F(c[0]) - F(p[0])
    dy = F(c[1]) - F(p[1])
    dz = F(c[2]) - F(p[2])
    for i in range(3):
        s[L.S_CG + i] = s[L.S_R + i] * dx + s[L.S_R + 3 + i] * dy + s[L.S_R + 6 + i] * dz
    s[L.S_SURFACE] = F(0.0)
    s[L.S_TIME] = F(time[w])
    o = O[w]
    robot_loads(C[w % C.shape[0]], s, o, W[w])
    q = Q[w]
    for i in range(q.shape[0]):
        q[i] = F(0.0)
    add_loads(o, q, d0, ix[IX_WD], ix[IX_WD + 1])
    for i in range(q.shape[0]):
        qfrc[w, i] += wp.float32(q[i])
    if o[L.O_ACTIVE] > F(0.0):
        jm = J[w]
        free_joint_mass((o[L.O_R], o[L.O_R + 1], o[L.O_R + 2], o[L.O_R + 3], o[L.O_R + 4], o[L.O_R + 5],
                         o[L.O_R + 6], o[L.O_R + 7], o[L.O_R + 8]), o, jm)
        for k in range(L.N_TRI):
            M[w, adr[k]] += wp.float32(jm[k])
'''


def generated(precision: str = "float32") -> types.ModuleType:
    """Returns the generated kernels' module in `precision` (float32, MuJoCo Warp's; or float64),
    writing the package on first use in the process. Warp compiles it at the first launch."""
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
    with _LOCK:
        mod = _GENERATED.get(precision)
        if mod is not None:
            return mod
        require()
        folder = cache_dir()
        if not folder_writable(folder):
            folder = Path(tempfile.mkdtemp(prefix="flyfish_mj_warp_"))
        tag = "f32" if precision == "float32" else "f64"
        pkg = f"_flyfish_warp_{tag}_{folder.name.rsplit('-', 1)[-1]}"
        root = folder / pkg
        root.mkdir(parents=True, exist_ok=True)
        write_if_changed(root / "__init__.py", '"""Generated by flyfish_mj.sim.warp_kernel (do not edit)."""\n')
        for name, text in warp_sources(precision, pkg).items():
            write_if_changed(root / f"{name}.py", text)
        write_if_changed(root / "kernels.py", _KERNELS.format(precision=precision, pkg=pkg))
        if str(folder) not in sys.path:
            sys.path.insert(0, str(folder))
        mod = importlib.import_module(f"{pkg}.kernels")
        _GENERATED[precision] = mod
        return mod
