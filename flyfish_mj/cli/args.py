"""What several subcommands share: exit codes and the parameter options (--config, --set)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .. import registry
from ..params import SEA_STATES, Params, load_params, parse_set, sea_state_overrides

EXIT_OK, EXIT_BAD_INPUT, EXIT_DIVERGED = 0, 2, 3


def add_param_args(p: argparse.ArgumentParser) -> None:
    """Adds --config FILE.toml and repeatable --set SECTION.KEY=VALUE."""
    p.add_argument("--config", type=Path, metavar="FILE.toml",
                   help="TOML file of [section] key = value parameters over the defaults (`flyfish-mj params "
                        "--toml > my.toml` writes a complete one to edit); the shortcut flags and --set win over it")
    p.add_argument(
        "--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
        help="override any parameter (repeatable; wins over --config and the shortcut flags); "
             "`flyfish-mj params` lists the keys with their defaults",
    )


# the backend flags (add_backend_args): argparse dest -> parameter key
BACKEND_FLAGS = {"sim_backend": "sim.backend", "sim_device": "sim.device"}


def add_backend_args(p: argparse.ArgumentParser, worlds: str) -> None:
    """Adds --backend mujoco|warp, --device auto|cpu|cuda (shortcuts for --set sim.backend=...,
    sim.device=...) and --worlds N (its help: `worlds`)."""
    g = p.add_argument_group("backend (shortcuts for --set sim.backend=..., sim.device=...)")
    g.add_argument("--backend", dest="sim_backend", choices=("mujoco", "warp"),
                   help="mujoco: MuJoCo on the CPU, float64 (the default); warp: MuJoCo Warp, float32, all worlds "
                        "at once (needs the warp extra: pip install \"flyfish_mj[warp]\")")
    g.add_argument("--device", dest="sim_device", choices=("auto", "cpu", "cuda"),
                   help="the warp backend's device (default auto: cuda where Warp sees a GPU, else cpu)")
    g.add_argument("--worlds", type=int, metavar="N", help=worlds)


def add_scenario_args(p: argparse.ArgumentParser) -> None:
    """Adds the scenario shortcut flags (--scenario, --discharge-angle, ...; SCENARIO_FLAGS)."""
    g = p.add_argument_group("scenario (shortcuts for --set scenario.KEY=VALUE; they win over --config, --set wins "
                             "over them)")
    g.add_argument("--scenario", choices=registry.kinds(),
                   help="scenario kind (default glide; every task registered in flyfish_mj.registry)")
    g.add_argument("--discharge-angle", type=float, metavar="DEG", help="exit pitch angle, 0-90 deg (default 35)")
    g.add_argument("--speed", type=float, metavar="M_S", help="exit speed, m/s (default 10)")
    g.add_argument("--wing-angle", type=float, metavar="DEG", help="wing opening k, 0-90 deg (default 90)")
    g.add_argument("--ground-effect", action=argparse.BooleanOptionalAction, default=None,
                   help="model ground effect near the surface (default on)")
    g.add_argument("--fold-at-apex", action="store_true", default=None,
                   help="fold the wings at the highest point (default: they stay as set)")
    g.add_argument("--duration", type=float, metavar="S", help="longest simulated time, s (default 10)")
    g.add_argument("--sea-state", metavar="NAME",
                   help=f"waves preset ({', '.join(SEA_STATES)}: WMO/Douglas codes 0-3, a fully developed "
                        "Pierson-Moskowitz sea; shortcut for --set waves.*, which may refine it; default: still "
                        "water)")
    g.add_argument("--wave-phase", metavar="PHASE",
                   help="glide in waves: start from the wave's crest, trough, up-slope or down-slope "
                        "(scenario.wave_phase; default none: start at x = 0; refused in still water)")


# scenario shortcut flags (simulate, view) -> parameter keys
SCENARIO_FLAGS = {
    "scenario": "scenario.kind",
    "discharge_angle": "scenario.discharge_angle",
    "speed": "scenario.speed",
    "wing_angle": "scenario.wing_angle",
    "ground_effect": "scenario.ground_effect",
    "fold_at_apex": "scenario.fold_at_apex",
    "duration": "scenario.duration",
    "wave_phase": "scenario.wave_phase",
}


def params_from_args(args: argparse.Namespace, scenario: bool = True) -> Params:
    """Returns the validated parameters: defaults, then --config, then flags, then --set; a value
    with no effect is refused (params.inert; scenario: also the keys the scenario's kind does not
    read — off where a command runs several scenarios)."""
    overrides: dict[str, Any] = {}
    sea = getattr(args, "sea_state", None)
    if sea is not None:
        overrides.update(sea_state_overrides(sea))
    for attr, key in {**SCENARIO_FLAGS, **BACKEND_FLAGS}.items():
        value = getattr(args, attr, None)
        if value is not None:
            overrides[key] = value
    overrides.update(parse_set(getattr(args, "set", []) or []))
    return load_params(getattr(args, "config", None), overrides, scenario=scenario)
