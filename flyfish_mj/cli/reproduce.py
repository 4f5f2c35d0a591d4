"""`flyfish-mj reproduce`: the paper's study E1-E4 and beyond, into report, figures, results.json."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from .args import EXIT_DIVERGED, EXIT_OK, params_from_args


def register(sub: Any) -> None:
    """Adds the `reproduce` subcommand."""
    p = sub.add_parser("reproduce", help="run the paper's study E1-E4 and write report, figures, results.json",
                       description="Reproduce the paper's simulation study (E1-E4), its wind-tunnel and actuator "
                                   "benches, a full mission, sensitivity and ground-effect model comparisons.")
    p.add_argument("--out", type=Path, default=Path("results"), help="output folder (default: results/)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--no-mcap", action="store_true", help="do not write one MCAP per run")
    p.add_argument("--config", type=Path, metavar="FILE.toml",
                   help="base parameters (TOML) over the defaults; --set wins over it")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a parameter (repeatable; wins over --config)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs the study; returns the exit code (3 if a run did not finish normally)."""
    from ..studies.reproduce import run_reproduce

    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {args.workers}")
    params = params_from_args(args, scenario=False)
    res = run_reproduce(args.out, args.workers, not args.no_mcap, params)
    return EXIT_OK if not res["meta"]["failed_runs"] else EXIT_DIVERGED
