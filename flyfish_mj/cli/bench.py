"""`flyfish-mj bench`: step cost, callback overhead, real-time factor, waves, logging, rendering, sweeps."""

from __future__ import annotations

import argparse
import json
from typing import Any

from ..errors import ConfigError
from .args import EXIT_OK, add_backend_args, add_param_args, params_from_args


def register(sub: Any) -> None:
    """Adds the `bench` subcommand."""
    p = sub.add_parser("bench", help="measure step cost, callback overhead, real-time factor, sweep throughput, compile time")
    add_param_args(p)
    add_backend_args(p, "--backend warp: the glides run at once, one batch (default 16)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--steps", type=int, default=2000, help="steps per timing round (default 2000)")
    p.add_argument("--no-cold-compile", action="store_true",
                   help="skip timing the kernel's cold compile in a fresh process (under a minute)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs the benchmark; returns the exit code."""
    from ..studies.benchmark import run_bench

    params = params_from_args(args, scenario=False)
    if args.steps < 100:
        raise ConfigError(f"--steps must be >= 100, got {args.steps}")
    if params.sim.backend == "warp":
        from ..studies.benchmark import warp_bench

        res = warp_bench(params, worlds=16 if args.worlds is None else args.worlds, progress=not args.json)
    elif args.worlds is not None:
        raise ConfigError("--worlds applies with --backend warp")
    else:
        res = run_bench(params, steps=args.steps, progress=not args.json, compile_cold=not args.no_cold_compile)
    if args.json:
        print(json.dumps(res, allow_nan=False))
    else:
        for k, v in res.items():
            print(f"{k:32s} {v}")
    return EXIT_OK
