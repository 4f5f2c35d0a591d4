"""Sweep grids: parse `KEY=SPEC` axes, expand them (Cartesian, zip, Latin hypercube), validate.

An axis spec is `start:stop:step` (inclusive), a comma list `a,b,c`, a TOML list, or (Latin
hypercube only) a continuous range `lo:hi`. Every key and every value goes through
flyfish_mj.params, so an unknown key lists the valid ones and an out-of-range value is a
ConfigError before any run starts.
"""

from __future__ import annotations

import functools
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from ..params import Params, apply_overrides, check_effective, load_toml_file, to_toml

MODES = ("cartesian", "zip", "lhs")
MAX_RUNS = 1_000_000  # guard against a typo that asks for a billion runs
_REL_TOL = 1e-9  # float steps: (stop - start) / step within this of an integer counts as landing on stop


@dataclass(frozen=True)
class Axis:
    """One swept key: discrete typed `values`, or (LHS only) a continuous range lo..hi."""

    key: str
    values: tuple[Any, ...] | None = None
    lo: float | None = None
    hi: float | None = None


@dataclass(frozen=True)
class Grid:
    """A validated sweep: mode, axes, LHS samples and seed."""

    mode: str
    axes: tuple[Axis, ...]
    samples: int = 0
    seed: int = 0

    @property
    def keys(self) -> list[str]:
        """Returns the swept keys in grid order."""
        return [a.key for a in self.axes]


@functools.lru_cache(maxsize=1)
def _defaults() -> dict[str, Any]:
    return Params().flat()


def key_type(key: str) -> type:
    """Returns the Python type of a parameter key (raises ConfigError listing valid keys if unknown)."""
    defaults = _defaults()
    if key not in defaults:
        apply_overrides(Params(), {key: None})  # raises the unknown-key error naming the valid keys
    return type(defaults[key])


def coerce(key: str, value: Any) -> Any:
    """Returns value converted and range-checked for key (ConfigError otherwise)."""
    try:
        return apply_overrides(Params(), {key: value}).flat()[key]
    except ConfigError as exc:
        raise ConfigError(f"sweep axis {key}: {exc}") from None


def _num(key: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"sweep axis {key}: '{text}' is not a number") from None
    if not math.isfinite(value):
        raise ConfigError(f"sweep axis {key}: '{text}' is not a finite number")
    return value


def _tidy(x: float) -> float:
    """Returns x rounded to 12 significant digits (10 + 3*0.1 prints as 10.3, not 10.299999999999999)."""
    return float(f"{x:.12g}")


def inclusive_range(start: float, stop: float, step: float) -> list[float]:
    """Returns start, start+step, ... up to stop inclusive (stop kept when step lands on it within 1e-9)."""
    if not step > 0.0:
        raise ConfigError(f"range step must be > 0, got {step:g}")
    if stop < start:
        raise ConfigError(f"range stop {stop:g} is below start {start:g}")
    ratio = (stop - start) / step
    n = round(ratio)
    if abs(ratio - n) > _REL_TOL * max(1.0, abs(ratio)):
        n = math.floor(ratio)  # step does not land on stop: stop before it
    if n + 1 > MAX_RUNS:
        raise ConfigError(f"range {start:g}:{stop:g}:{step:g} has {n + 1} values (limit {MAX_RUNS})")
    values = [_tidy(start + i * step) for i in range(n + 1)]
    if abs(ratio - round(ratio)) <= _REL_TOL * max(1.0, abs(ratio)):
        values[-1] = stop
    return values


def parse_axis(key: str, spec: Any, mode: str = "cartesian") -> Axis:
    """Returns the validated Axis for key from a CLI/TOML spec (string, list or scalar)."""
    typ = key_type(key)
    numeric = typ in (int, float)
    if isinstance(spec, list):
        raw: list[Any] = spec
    elif isinstance(spec, str):
        text = spec.strip()
        if not text and typ is not str:
            raise ConfigError(f"sweep axis {key}: empty value list")
        parts = text.split(":") if numeric and ":" in text else None
        if parts is not None:
            if len(parts) == 2:
                if mode != "lhs":
                    raise ConfigError(
                        f"sweep axis {key}: '{text}' is a lo:hi range, which only --lhs samples; "
                        f"give start:stop:step or a comma list"
                    )
                lo, hi = (_num(key, p) for p in parts)
                if not hi > lo:
                    raise ConfigError(f"sweep axis {key}: range {text} needs hi > lo")
                lo, hi = coerce(key, lo), coerce(key, hi)  # range-checks both ends
                return Axis(key, lo=float(lo), hi=float(hi))
            if len(parts) != 3:
                raise ConfigError(f"sweep axis {key}: '{text}' must be start:stop:step (or lo:hi with --lhs)")
            start, stop, step = (_num(key, p) for p in parts)
            try:
                raw = inclusive_range(start, stop, step)
            except ConfigError as exc:
                raise ConfigError(f"sweep axis {key}: {exc}") from None
        else:
            raw = [p.strip() for p in text.split(",")]
    else:
        raw = [spec]
    if not raw:
        raise ConfigError(f"sweep axis {key}: empty value list")
    values = tuple(coerce(key, v) for v in raw)
    if mode == "cartesian" and len(set(values)) != len(values):
        raise ConfigError(f"sweep axis {key}: repeated value in {list(values)}")
    return Axis(key, values=values)


def parse_cli_axis(item: str) -> tuple[str, str]:
    """Returns (key, spec) from a `--grid KEY=SPEC` argument."""
    key, sep, spec = item.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"--grid expects section.key=SPEC (start:stop:step or a,b,c), got '{item}'")
    return key.strip(), spec.strip()


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in table.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, name + "."))
        else:
            out[name] = v
    return out


def read_grid_file(path: Path | str) -> tuple[dict[str, Any], dict[str, Any]]:
    """Returns ({key: spec}, {mode, samples, seed}) from a grid TOML file ([grid] and [sweep] tables)."""
    path = Path(path)
    data = load_toml_file(path, "grid file")
    extra = set(data) - {"grid", "sweep"}
    if extra:
        raise ConfigError(
            f"grid file {path}: unknown table(s) {', '.join(sorted(extra))}; allowed [grid] and [sweep] "
            f"(fixed parameters go in --config FILE.toml)"
        )
    axes = _flatten(data.get("grid", {}))
    opts = data.get("sweep", {})
    bad = set(opts) - {"mode", "samples", "seed"}
    if bad:
        raise ConfigError(f"grid file {path}: unknown [sweep] key(s) {', '.join(sorted(bad))}; allowed mode, samples, seed")
    return axes, dict(opts)


def build_grid(axes: dict[str, Any], mode: str = "cartesian", samples: int = 0, seed: int = 0) -> Grid:
    """Returns the validated Grid over {key: spec} (keys in the given order)."""
    if mode not in MODES:
        raise ConfigError(f"sweep mode '{mode}' is not allowed; choose one of: {', '.join(MODES)}")
    if not axes:
        raise ConfigError("no sweep axes: give --grid KEY=SPEC or --grid-file FILE.toml with a [grid] table")
    for name, value in (("samples", samples), ("seed", seed)):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"sweep {name} must be an integer, got {value!r}")
    if mode == "lhs" and not 1 <= samples <= MAX_RUNS:
        raise ConfigError(f"Latin-hypercube sampling needs 1 <= samples <= {MAX_RUNS}, got {samples}")
    if seed < 0:
        raise ConfigError(f"sweep seed must be >= 0, got {seed}")
    parsed = tuple(parse_axis(k, v, mode) for k, v in axes.items())
    if mode == "zip":
        lengths = {a.key: len(a.values) for a in parsed}
        if len(set(lengths.values())) > 1:
            raise ConfigError(
                "--zip needs every axis to have the same number of values; got "
                + ", ".join(f"{k}: {n}" for k, n in lengths.items())
            )
    grid = Grid(mode, parsed, samples if mode == "lhs" else 0, seed if mode == "lhs" else 0)
    n = n_points(grid)
    if n > MAX_RUNS:
        raise ConfigError(f"the sweep has {n} runs (limit {MAX_RUNS}); narrow the grid or use --lhs N")
    if mode == "lhs" and any(a.values is not None for a in parsed):
        # a discrete axis (start:stop:step, a list) gives each sample one of its values: samples can repeat
        distinct = len({tuple(p.values()) for p in expand(grid)})
        if distinct < samples:
            stepped = ", ".join(f"{a.key} ({len(a.values)} values)" for a in parsed if a.values is not None)
            raise ConfigError(
                f"--lhs {samples} over {stepped} gives only {distinct} distinct points; give lo:hi ranges to "
                f"sample, fewer samples, or no --lhs for the full grid")
    return grid


def n_points(grid: Grid) -> int:
    """Returns the number of runs in the grid."""
    if grid.mode == "lhs":
        return grid.samples
    if grid.mode == "zip":
        return len(grid.axes[0].values)
    return math.prod(len(a.values) for a in grid.axes)


def lhs_unit(n: int, d: int, seed: int):
    """Returns an (n, d) Latin hypercube in [0, 1): each column has one sample in each of n strata."""
    import numpy as np

    rng = np.random.default_rng(seed)
    u = np.empty((n, d))
    for j in range(d):
        u[:, j] = (rng.permutation(n) + rng.random(n)) / n
    return u


def expand(grid: Grid) -> list[dict[str, Any]]:
    """Returns the grid points in grid order, each {key: typed value}."""
    import itertools

    keys = grid.keys
    if grid.mode == "cartesian":
        return [dict(zip(keys, combo)) for combo in itertools.product(*(a.values for a in grid.axes))]
    if grid.mode == "zip":
        return [dict(zip(keys, combo)) for combo in zip(*(a.values for a in grid.axes))]
    u = lhs_unit(grid.samples, len(grid.axes), grid.seed)
    is_int = [key_type(a.key) is int for a in grid.axes]
    points = []
    for row in u:
        point = {}
        for a, integer, x in zip(grid.axes, is_int, row):
            x = float(x)
            if a.values is not None:  # discrete axis: stratify over the value indices
                point[a.key] = a.values[min(int(x * len(a.values)), len(a.values) - 1)]
            elif integer:
                lo, hi = int(math.ceil(a.lo)), int(math.floor(a.hi))
                point[a.key] = min(lo + int(x * (hi - lo + 1)), hi)
            else:
                point[a.key] = a.lo + x * (a.hi - a.lo)
        points.append(point)
    return points


def run_hash(params: Params) -> str:
    """Returns the run's key: the first 16 hex digits of sha256 of params.to_toml (all parameters)."""
    return hashlib.sha256(to_toml(params).encode()).hexdigest()[:16]


def point_params(base: Params, point: dict[str, Any]) -> Params:
    """Returns base with the point's values applied (validated; the point wins over --set)."""
    try:
        return check_effective(apply_overrides(base, point))
    except ConfigError as exc:
        raise ConfigError(f"sweep point {point}: {exc}") from None


def grid_dict(grid: Grid) -> dict[str, Any]:
    """Returns the JSON-able description of the grid (sweep.json's 'grid')."""
    axes = {}
    for a in grid.axes:
        axes[a.key] = list(a.values) if a.values is not None else {"lo": a.lo, "hi": a.hi}
    out: dict[str, Any] = {"mode": grid.mode, "axes": axes}
    if grid.mode == "lhs":
        out.update(samples=grid.samples, seed=grid.seed)
    return out

