"""Every parameter in one typed place: value, SI unit and source, validated on the way in.

Parameters are grouped in sections (`environment`, `robot`, `aero`, ...); a key is
`section.name`. `load_params(config=..., overrides=[...])` reads an optional TOML file and then
`section.key=value` overrides; any unknown key or bad value raises ConfigError naming what is
allowed. `describe()` lists every key with unit, value and source (`flyfish-mj params`).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .physics import geometry as geo
from .physics import ground_effect
from .physics import waves as _waves
from . import registry
from .errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def _p(default, unit: str, source: str, lo=None, hi=None, choices=None):
    return field(
        default=default,
        metadata={"unit": unit, "source": source, "min": lo, "max": hi, "choices": choices},
    )


@dataclass(frozen=True)
class Environment:
    air_density: float = _p(1.225, "kg/m^3", "ISA sea level", 0.0, 100.0)
    water_density: float = _p(1025.0, "kg/m^3", "sea water (flying fish habitat), assumed", 0.0, 2000.0)
    water_viscosity: float = _p(
        1.1883e-6, "m^2/s", "sea water at 15 deg C (ITTC 7.5-02-01-03, 2011): the hull's Reynolds number", 1e-8, 1e-3
    )
    gravity: float = _p(9.81, "m/s^2", "standard gravity", 0.0, 100.0)
    wind_x: float = _p(0.0, "m/s", "still air; wind velocity in world x (virtual wind tunnel)", -100.0, 100.0)
    wind_y: float = _p(0.0, "m/s", "still air; wind velocity in world y", -100.0, 100.0)
    wind_z: float = _p(0.0, "m/s", "still air; wind velocity in world z", -100.0, 100.0)


@dataclass(frozen=True)
class Waves:
    kind: str = _p(
        "none", "-",
        "none: still water, the surface is the plane z = 0; regular: one linear (Airy) wave; spectrum: a "
        "random-phase JONSWAP sea (physics/waves.py, docs/physics_parts/waves.md)",
        choices=("none", "regular", "spectrum"),
    )
    height: float = _p(
        0.0, "m", "regular: crest-to-trough height H; spectrum: significant height Hs = 4 sqrt(m0); 0 gives "
        "zero amplitudes (the still-water run, to the last bit)", 0.0, 20.0,
    )
    period: float = _p(
        2.74, "s", "regular: the period; spectrum: the peak period Tp. Default: the fully developed "
        "Pierson-Moskowitz Tp = 5.0 sqrt(Hs) of Douglas 2 (Hs 0.3 m)", 0.1, 30.0,
    )
    direction: float = _p(
        0.0, "deg", "direction the waves travel toward (the mean one for a spectrum), from world +x (the launch "
        "direction) toward +y", -360.0, 360.0,
    )
    gamma: float = _p(
        1.0, "-", "JONSWAP peak enhancement (DNV-RP-C205 §3.5.5): 1 = Pierson-Moskowitz, 3.3 = the mean JONSWAP "
        "(Hasselmann et al. 1973); valid 1 ... 7", 1.0, 7.0,
    )
    spreading: float = _p(
        10.0, "-", "s of the cos-2s directional spreading cos^2s((b - direction)/2) (Longuet-Higgins et al. 1963); "
        "~10 wind sea, 25-75 swell (Goda 2000); used when n_dir > 1", 0.0, 200.0,
    )
    n_freq: int = _p(
        20, "-", "spectrum: frequency components, equal-energy bins each at its rms frequency (m0 and m2 exact for "
        "any count); the kernel's cost grows with n_freq x n_dir", 1, _waves.MAX_COMPONENTS,
    )
    n_dir: int = _p(1, "-", "spectrum: directions (1 = long-crested)", 1, 64)
    seed: int = _p(0, "-", "numpy Generator seed of the random phases: the same seed gives the same sea", 0,
                   2 ** 32 - 1)
    depth: float = _p(
        0.0, "m", "water depth for the dispersion relation and the profiles; 0 = deep water (kh > pi is within "
        "0.4 % of deep)", 0.0, 1e4,
    )
    stretching: str = _p(
        "wheeler", "-", "kinematics up to the moving surface: Wheeler (DNV-RP-C205 §3.2.3) or none (plain Airy, "
        "extrapolated above z = 0)", choices=("wheeler", "none"),
    )
    wind_speed: float = _p(
        0.0, "m/s", "mean wind U10 at 10 m over the sea (neutral log profile, Charnock z0); 0 = off; adds to "
        "environment.wind_*", 0.0, 40.0,
    )
    wind_direction: float = _p(0.0, "deg", "direction the wind blows toward, from world +x toward +y", -360.0, 360.0)
    charnock: float = _p(
        _waves.CHARNOCK, "-", "Charnock (1955) constant of z0 = alpha u*^2 / g; 0.011 open ocean (Smith 1988)",
        0.005, 0.05,
    )


@dataclass(frozen=True)
class Robot:
    mass: float = _p(0.353, "kg", "paper Table 1 (dry robot, ballast empty)", 0.05, 5.0)
    wing_arm_length: float = _p(geo.WING_ARM_LENGTH, "m", "paper §II.C (170 mm carbon tube)", 0.02, 1.0)
    wing_root_spacing: float = _p(
        geo.WING_ROOT_SPACING, "m", "docs/spec.md §2: b(90 deg) = 2 l + L = 455 mm gives L", 0.0, 1.0
    )
    ballast_volume: float = _p(0.0, "mL", "water taken into the ballast tank; 0 floats", 0.0, 80.0)
    ballast_capacity: float = _p(
        80.0, "mL", "assumed: enough to cancel the ~12 % reserve buoyancy and sink", 0.0, 200.0
    )
    cg_shift: float = _p(
        0.0, "m", "shift of the dry robot's centre of gravity along the body x axis (+ toward the nose) from the "
        "design CG 130 mm behind the nose (paper §IV.B): where the battery and electronics sit; the inertia "
        "about the CG is kept (sim/model.py)", -0.05, 0.05,
    )


@dataclass(frozen=True)
class Aero:
    s_ref: float = _p(0.0454, "m^2", "table reference: both wings fully open at the design arm l0 = 0.17 m, "
                      "pi l0^2 / 2; it stays when robot.wing_arm_length changes: the wings' share of the forces "
                      "scales by (l / l0)^2 instead", 1e-4, 1.0)
    c_ref: float = _p(0.1, "m", "mean chord (docs/spec.md §4.1)", 1e-3, 1.0)
    pitch_damping: float = _p(
        -1.10,
        "1/rad",
        "C_mq on q c/2V of the two open fans by strip theory (aerodynamics.pitch_damping_derivative); "
        "pelvic fins add theirs through their local flow",
        -50.0,
        0.0,
    )
    oswald: float = _p(0.85, "-", "span efficiency of a low-AR fan wing, assumed", 0.3, 1.0)
    table: str = _p("", "path", "built-in data/aero_coefficients.csv when empty")


@dataclass(frozen=True)
class GroundEffect:
    model: str = _p(
        "wieselsberger",
        "-",
        "default: Wieselsberger 1922 induced drag with the lifting-line lift ratio; within 8 % of "
        "Fink & Lastinger 1961 (NASA TN D-926) at AR 1-6, where Phillips & Hunsaker 2013 is +17 % "
        "(docs/validation.md, case ground_effect)",
        choices=ground_effect.MODEL_NAMES,
    )


@dataclass(frozen=True)
class Hydro:
    # Viscous crossflow (Allen & Perkins 1951, NACA TR 1048): per unit length
    # -1/2 rho eta C_dc D |v_n| v_n. 2-D subcritical drag of a 1.5:1 elliptic section (Hoerner 1965
    # ch. 3, Delany & Sorensen 1953, interpolated): broadside to its long axis (sway, D = 2b)
    # C_d ~ 1.47; along it (heave, D = 2a) C_d ~ 0.89. Allen & Perkins' finite-length factor
    # eta ~ 0.65 for l/d ~ 6: eta C_d = 0.95 in sway (heave: x 0.6, hydrodynamics.py).
    crossflow_cd: float = _p(
        0.95, "-",
        "sway crossflow drag of the elliptic sections incl. Allen & Perkins' finite-length factor (Hoerner); "
        "heave uses 0.6x", 0.0, 5.0,
    )
    bem_radiation: bool = _p(
        True, "-", "radiation damping and diffraction of the hull piercing the surface from the boundary-element "
        "solution of the float (flyfish_mj/data/bem_robot.json; off: ideal-flow checks)")
    enabled: bool = _p(True, "-", "viscous and circulatory hydrodynamics: hull and fin drag and lift (off: ideal-flow checks)")
    added_mass: bool = _p(True, "-", "added mass in MuJoCo's mass matrix, its Coriolis-centripetal and entry loads")


@dataclass(frozen=True)
class Propulsion:
    power: float = _p(300.0, "W", "paper Table 1 (motor power)", 0.0, 5000.0)
    # motor 0.75: a small brushless outrunner + ESC at full load on a 3S pack; figure of merit
    # 0.55: a small fixed-pitch water propeller (profile, swirl, tip and hub losses); both assumed.
    efficiency: float = _p(
        0.41, "-", "motor 0.75 x propeller figure of merit 0.55, assumed: 39 N bollard (docs/spec.md §4.5: 30-45 N)", 0.01, 1.0
    )
    diameter: float = _p(geo.PROPELLER_DIAMETER, "m", "assumed: fits behind the tail", 0.005, 0.5)


@dataclass(frozen=True)
class Actuator:
    full_volume: float = _p(2.0, "mL", "paper §IV.A: 2 mL of liquid opens the wing fully", 0.1, 20.0)
    deg_per_kpa: float = _p(1.2, "deg/kPa", "paper eq. theta = 1.2 P", 0.01, 10.0)
    max_flow: float = _p(4.0, "mL/s", "servo syringe rate, assumed (full opening in 0.5 s)", 0.01, 1000.0)


@dataclass(frozen=True)
class Scenario:
    kind: str = _p("glide", "-", "the scenario (a task of sim/tasks, flyfish_mj.registry): glide: the paper-mode "
                   "exit; float: at rest; mission: from submerged; escape: from a glide's apex; `flyfish-mj params` "
                   "lists every registered kind", choices=registry.kinds)
    discharge_angle: float = _p(35.0, "deg", "paper §IV.C (10-50 deg studied)", 0.0, 90.0)
    speed: float = _p(10.0, "m/s", "paper §IV.C exit speed", 0.0, 40.0)
    wing_angle: float = _p(90.0, "deg", "wing opening k, paper §IV.C (0-90)", 0.0, 90.0)
    ground_effect: bool = _p(True, "-", "paper §IV.C.3 compares with and without")
    fold_at_apex: bool = _p(False, "-", "paper §IV.C.2: fold the wings at the highest point")
    fold_time: float = _p(-1.0, "s", "fold the wings at this time; -1 = never", -1.0, 1e4)
    duration: float = _p(10.0, "s", "longest simulated time; glides end at touchdown", 0.01, 1e4)
    start_depth: float = _p(0.5, "m", "mission: depth of the CG at the start", 0.05, 50.0)
    hops: int = _p(2, "-", "mission: number of water exits to attempt", 1, 20)
    throttle: float = _p(1.0, "-", "mission: motor throttle while swimming", 0.0, 1.0)
    wave_phase: str = _p(
        "none", "-", "glide in waves: start on the nearest point ahead of x = 0 where the surface is at this phase "
        "(crest, trough, up-slope: rising ahead, down-slope: falling ahead); none: start at x = 0",
        choices=("none", "crest", "trough", "up-slope", "down-slope"),
    )
    exit_on_crest: bool = _p(
        False, "-", "mission in waves: wait under water and time each climb so the robot breaks the surface at a "
        "crest (the controller reads the incident wave ahead: a stand-in for wave sensing)",
    )


@dataclass(frozen=True)
class Sim:
    timestep: float = _p(0.002, "s", "RK4 step near and in the water: every scenario's metrics within 0.5 % of "
                         "the dt -> 0 limit (convergence study in reproduce)", 1e-5, 0.01)
    air_timestep: float = _p(0.004, "s", "RK4 step while no part of the robot can reach the water within a "
                             "control period (glides: converged to 1e-6 at 4 ms)", 1e-5, 0.02)
    entry_timestep: float = _p(0.0005, "s", "RK4 step through each water entry, from the tick before first "
                               "contact (the robot closing on the water, within a tick of it) to 0.15 s after it, "
                               "where the entry's peak loads are read: peak entry force, water load and CG "
                               "acceleration within 2 % of the dt -> 0 limit (convergence study in reproduce)",
                               1e-5, 0.01)
    integrator: str = _p("rk4", "-", "MuJoCo integrator; RK4 keeps body + fluid energy (the added mass's "
                         "Coriolis loads are explicit in Euler: first-order drift)", choices=("rk4", "euler", "implicitfast"))
    kernel: str = _p("native", "-", "the fluid loads compiled by numba (native) or the plain-Python reference; "
                     "both give the same floats", choices=("native", "python"))
    backend: str = _p("mujoco", "-", "what integrates the physics steps: MuJoCo on the CPU in float64 (mujoco), or "
                      "MuJoCo Warp in float32 over all worlds of a batch at once, the fluid kernel generated for "
                      "Warp as its passive hook (warp: needs the warp extra; metrics within 5e-4 relative of "
                      "mujoco, the tolerance study in docs/architecture.md)", choices=("mujoco", "warp"))
    device: str = _p("auto", "-", "the warp backend's Warp device: cuda (an NVIDIA GPU), cpu (Warp's CPU device), "
                     "auto: cuda where Warp sees one, else cpu", choices=("auto", "cpu", "cuda"))
    control_period: float = _p(0.004, "s", "controllers act every this long (zero-order hold), independent of "
                               "the time step; a whole number of steps", 1e-4, 1.0)
    energy_limit: float = _p(
        5.0, "-", "divergence if mechanical energy exceeds this multiple of its start value + 10 J", 1.0, 1e6
    )


SECTIONS: dict[str, type] = {
    "environment": Environment,
    "robot": Robot,
    "aero": Aero,
    "ground_effect": GroundEffect,
    "hydro": Hydro,
    "waves": Waves,
    "propulsion": Propulsion,
    "actuator": Actuator,
    "scenario": Scenario,
    "sim": Sim,
}


_FIELDS = {cls: dataclasses.fields(cls) for cls in SECTIONS.values()}


@dataclass(frozen=True)
class Params:
    environment: Environment = field(default_factory=Environment)
    robot: Robot = field(default_factory=Robot)
    aero: Aero = field(default_factory=Aero)
    ground_effect: GroundEffect = field(default_factory=GroundEffect)
    hydro: Hydro = field(default_factory=Hydro)
    waves: Waves = field(default_factory=Waves)
    propulsion: Propulsion = field(default_factory=Propulsion)
    actuator: Actuator = field(default_factory=Actuator)
    scenario: Scenario = field(default_factory=Scenario)
    sim: Sim = field(default_factory=Sim)

    def replace(self, **flat: Any) -> "Params":
        """Returns a copy with `section.key` (or section__key) values replaced and validated."""
        return apply_overrides(self, {k.replace("__", "."): v for k, v in flat.items()})

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Returns {section: {key: value}} (TOML-serialisable)."""
        out = {}
        for name, cls in SECTIONS.items():  # fields + getattr: ~10x faster than dataclasses.asdict
            obj = getattr(self, name)
            out[name] = {f.name: getattr(obj, f.name) for f in _FIELDS[cls]}
        return out

    def flat(self) -> dict[str, Any]:
        """Returns {"section.key": value} for every parameter."""
        return {f"{s}.{k}": v for s, d in self.to_dict().items() for k, v in d.items()}


def all_keys() -> list[str]:
    """Returns every valid `section.key`."""
    return [f"{s}.{f.name}" for s, cls in SECTIONS.items() for f in dataclasses.fields(cls)]


def _field(key: str) -> tuple[str, dataclasses.Field]:
    section, _, name = key.partition(".")
    cls = SECTIONS.get(section)
    if cls is None or not name:
        raise ConfigError(
            f"unknown parameter '{key}'; valid sections: {', '.join(SECTIONS)} (keys: flyfish-mj params)"
        )
    for f in dataclasses.fields(cls):
        if f.name == name:
            return section, f
    valid = ", ".join(f"{section}.{f.name}" for f in dataclasses.fields(cls))
    raise ConfigError(f"unknown parameter '{key}'; valid keys in [{section}]: {valid}")


def _coerce(key: str, f: dataclasses.Field, value: Any) -> Any:
    """Returns value converted to the field's type and checked against its range/choices."""
    meta = f.metadata
    typ = type(f.default)
    if isinstance(value, str) and typ is not str:
        text = value.strip()
        if typ is bool:
            low = text.lower()
            if low in ("true", "1", "yes", "on"):
                value = True
            elif low in ("false", "0", "no", "off"):
                value = False
            else:
                raise ConfigError(f"{key} must be true or false, got '{value}'")
        else:
            try:
                value = float(text) if typ is int else typ(text)
            except ValueError:
                raise ConfigError(f"{key} must be a number ({meta['unit']}), got '{value}'") from None
    if typ is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key} must be true or false, got {value!r}")
    elif typ in (int, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key} must be a number ({meta['unit']}), got {value!r}")
        if typ is int and float(value) != int(value):
            raise ConfigError(f"{key} must be an integer, got {value!r}")
        value = typ(value)
        if not math.isfinite(value):
            raise ConfigError(f"{key} must be a finite number, got {value}")
        lo, hi = meta["min"], meta["max"]
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise ConfigError(f"{key} = {value} is out of range; allowed {lo} ... {hi} {meta['unit']}")
    elif typ is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key} must be a string, got {value!r}")
        choices = meta["choices"]
        if callable(choices):  # a registry's live list (scenario.kind: every registered task)
            choices = choices()
        if choices and value not in choices:
            raise ConfigError(f"{key} = '{value}' is not allowed; choose one of: {', '.join(choices)}")
    return value


def apply_overrides(params: Params, overrides: dict[str, Any]) -> Params:
    """Returns params with each `section.key: value` applied (validated)."""
    by_section: dict[str, dict[str, Any]] = {}
    for key, value in overrides.items():
        section, f = _field(key)
        by_section.setdefault(section, {})[f.name] = _coerce(key, f, value)
    changes = {s: dataclasses.replace(getattr(params, s), **kv) for s, kv in by_section.items()}
    return dataclasses.replace(params, **changes)


# -- parameters that do nothing where they are set ----------------------------------------------
_SEA_KEYS = ("height", "period", "direction", "gamma", "spreading", "n_freq", "n_dir", "seed", "depth", "stretching")
_SPECTRUM_ONLY = ("gamma", "spreading", "n_freq", "n_dir", "seed")


def inert(params: Params, scenario: bool = True) -> list[tuple[str, str]]:
    """Returns (key, why) for every parameter set away from its default that has no effect with the
    other parameters' values (a wave height in still water, a wind direction with no wind); with
    scenario, also the scenario keys its kind does not read (a mission's hops in a glide)."""
    out: list[tuple[str, str]] = []

    def check(section: str, keys, why: str) -> None:
        obj, ref = getattr(params, section), SECTIONS[section]()
        for k in keys:
            if getattr(obj, k) != getattr(ref, k):
                out.append((f"{section}.{k}", why))

    w = params.waves
    if w.kind == "none":
        check("waves", _SEA_KEYS, "waves.kind is 'none' (still water): set waves.kind = regular or spectrum "
              "(or --sea-state) for a sea")
    elif w.kind == "regular":
        check("waves", _SPECTRUM_ONLY, "waves.kind is 'regular' (one wave of waves.height and waves.period): "
              "it applies to waves.kind = spectrum")
    elif w.n_dir == 1:
        check("waves", ("spreading",), "waves.n_dir is 1 (a long-crested sea): the spreading needs n_dir > 1")
    if w.wind_speed == 0.0:
        check("waves", ("wind_direction", "charnock"), "waves.wind_speed is 0 (no wind over the sea)")
    if params.sim.backend != "warp":
        check("sim", ("device",), "sim.backend is not 'warp' (the device is the warp backend's)")
    if scenario:
        kind = registry.info(params.scenario.kind)  # the keys the kind's task reads (sim/tasks)
        for key in registry.SCENARIO_KEYS:
            if key not in kind.reads:
                check("scenario", (key,), kind.why_inert(key))
        if w.kind == "none":
            check("scenario", ("wave_phase", "exit_on_crest"), "waves.kind is 'none' (still water: no wave to time)")
    seen, uniq = set(), []
    for key, why in out:
        if key not in seen:
            seen.add(key)
            uniq.append((key, why))
    return uniq


def check_effective(params: Params, scenario: bool = True) -> Params:
    """Returns params; raises ConfigError naming every parameter set to no effect (see inert) and why."""
    bad = inert(params, scenario)
    if bad:
        flat = params.flat()
        raise ConfigError("; ".join(f"{k} = {flat[k]!r} has no effect: {why}" for k, why in bad))
    return params


def parse_set(items: list[str]) -> dict[str, str]:
    """Returns {key: raw value} from repeated `section.key=value` strings."""
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set expects section.key=value, got '{item}'")
        out[key.strip()] = value.strip()
    return out


def load_toml_file(path: Path | str, what: str = "config file") -> dict[str, Any]:
    """Returns the parsed TOML document; raises ConfigError saying what was wrong with the file."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{what} not found: {path}") from None
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {path}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{what} {path} is not text (UTF-8 TOML expected)") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{what} {path} is not valid TOML: {exc}") from None


def read_toml(path: Path | str) -> dict[str, Any]:
    """Returns the flattened {"section.key": value} of a TOML config file."""
    path = Path(path)
    data = load_toml_file(path)
    flat: dict[str, Any] = {}
    for section, table in data.items():
        if not isinstance(table, dict):
            raise ConfigError(
                f"config file {path}: top-level '{section}' must be a [section] table; "
                f"valid sections: {', '.join(SECTIONS)}"
            )
        for key, value in table.items():
            flat[f"{section}.{key}"] = value
    return flat


def load_params(config: Path | str | None = None, overrides: dict[str, Any] | None = None,
                scenario: bool = True) -> Params:
    """Returns defaults, then the TOML file's values, then the overrides, all validated; a value
    that has no effect with the others (inert: a wave height in still water; with scenario, a
    key the scenario's kind does not read) is a ConfigError saying why."""
    params = Params()
    if config is not None:
        params = apply_overrides(params, read_toml(config))
    if overrides:
        params = apply_overrides(params, overrides)
    return check_effective(params, scenario)


def to_toml(params: Params) -> str:
    """Returns params as TOML text that load_params reads back to the same values."""
    lines: list[str] = []
    for section, values in params.to_dict().items():
        lines.append(f"[{section}]")
        for key, value in values.items():
            if isinstance(value, bool):
                text = "true" if value else "false"
            elif isinstance(value, str):
                text = '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
            else:
                text = repr(value)
            lines.append(f"{key} = {text}")
        lines.append("")
    return "\n".join(lines)


# `--sea-state` presets: WMO sea-state code (WMO-No. 306, code table 3700; the Douglas sea scale),
# Hs at the middle of each code's height range, Tp of the fully developed Pierson-Moskowitz sea
# (physics/waves.pm_peak_period, Pierson & Moskowitz 1964), gamma = 1; long-crested, no wind.
SEA_STATES = tuple(_waves.SEA_STATES)


def from_toml(text: str) -> Params:
    """Returns the Params of a to_toml text (every key validated): the inverse of to_toml."""
    flat = {f"{s}.{k}": v for s, tab in tomllib.loads(text).items() for k, v in tab.items()}
    return apply_overrides(Params(), flat)


def sea_state_overrides(name: str) -> dict[str, Any]:
    """Returns the `waves.*` values of a --sea-state preset (calm, douglas1 ... douglas3);
    raises ConfigError naming the presets."""
    kind, hs, tp, gamma = _waves.sea_state(name)
    if kind == "none":
        return {"waves.kind": "none", "waves.height": 0.0}
    return {"waves.kind": kind, "waves.height": hs, "waves.period": round(tp, 6), "waves.gamma": gamma}


def describe(params: Params) -> list[tuple[str, str, str, str]]:
    """Returns rows (key, value, unit, source) for every parameter."""
    rows = []
    for section, cls in SECTIONS.items():
        obj = getattr(params, section)
        for f in dataclasses.fields(cls):
            value = getattr(obj, f.name)
            meta = f.metadata
            choices = meta["choices"]() if callable(meta["choices"]) else meta["choices"]
            extra = f" [{' | '.join(choices)}]" if choices else ""
            rows.append((f"{section}.{f.name}", f"{value!r}", meta["unit"], meta["source"] + extra))
    return rows
