"""`flyfish-mj sweep`: a resumable batch of runs over a parameter grid, local or on Dask."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from ..params import apply_overrides
from .args import EXIT_OK, add_param_args, params_from_args
from .simulate import LOG_RATE_HELP


def register(sub: Any) -> None:
    """Adds the `sweep` subcommand."""
    p = sub.add_parser(
        "sweep", help="run a resumable batch of simulations over a parameter grid",
        description="Run every point of a grid (Cartesian, --zip or --lhs N) on local processes or Dask; "
                    "resumable: the same command after a crash runs only what is missing.")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder (created; resumed if it exists)")
    p.add_argument("--grid-file", type=Path, metavar="FILE.toml", help="[grid] key = spec ...; [sweep] mode, samples, seed")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=SPEC",
                   help="swept key: start:stop:step (inclusive), a,b,c, or lo:hi with --lhs (repeatable)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--zip", action="store_true", help="pair the axes' values instead of their Cartesian product")
    mode.add_argument("--lhs", type=int, metavar="N", help="N Latin-hypercube samples over the axes' ranges")
    p.add_argument("--seed", type=int, metavar="S", help="LHS seed (default 0)")
    add_param_args(p)
    p.add_argument("--workers", type=int, metavar="N", help="worker processes (default: all cores)")
    p.add_argument("--backend", choices=("local", "dask"), default="local", help="local processes (the default) or Dask distributed")
    p.add_argument("--address", metavar="tcp://HOST:PORT", help="Dask scheduler (default: start a LocalCluster)")
    p.add_argument("--mcap", action="store_true", help="also write DIR/runs/<hash>.mcap per run")
    p.add_argument("--log-rate", type=float, metavar="HZ", help=LOG_RATE_HELP.replace("MCAP and --live", "MCAP"))
    p.add_argument("--force", action="store_true", help="replace a differing DIR/sweep.json")
    p.add_argument("--dry-run", action="store_true", help="validate and list the runs; run nothing")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        return os.cpu_count() or 1


def grid_from_args(args: argparse.Namespace):
    """Returns the Grid from --grid-file, --grid, --zip, --lhs, --seed."""
    from ..studies.grid import build_grid, parse_cli_axis, read_grid_file

    axes, opts = read_grid_file(args.grid_file) if args.grid_file else ({}, {})
    for item in args.grid:
        key, spec = parse_cli_axis(item)
        axes.pop(key, None)
        axes[key] = spec  # the command line wins over the file
    mode, samples, seed = opts.get("mode", "cartesian"), opts.get("samples", 0), opts.get("seed", 0)
    if args.zip:
        mode = "zip"
    if args.lhs is not None:
        mode, samples = "lhs", args.lhs
    if args.seed is not None:
        if mode != "lhs":
            raise ConfigError("--seed only applies to Latin-hypercube sampling (--lhs N)")
        seed = args.seed
    return build_grid(axes, mode, samples, seed)


def run(args: argparse.Namespace) -> int:
    """Runs `flyfish-mj sweep`; returns the exit code."""
    from ..studies.sweep import load_run, plan_sweep, run_sweep

    base = params_from_args(args, scenario=False)
    grid = grid_from_args(args)
    workers = args.workers if args.workers is not None else _default_workers()
    if not 1 <= workers <= 4096:
        raise ConfigError(f"--workers must be 1 ... 4096, got {workers}")
    if args.address and args.backend != "dask":
        raise ConfigError("--address needs --backend dask")
    plan = plan_sweep(base, grid, args.out)
    mcap_rate = None
    if args.log_rate is not None and not args.mcap:
        raise ConfigError("--log-rate applies only with --mcap")
    if args.mcap:
        from ..mcap.rate import check_rate

        periods = {apply_overrides(base, p).sim.control_period for p in plan.points}
        check_rate(args.log_rate, periods)
        mcap_rate = args.log_rate
        if mcap_rate is None:  # the default rate, the same for every point
            from ..mcap.rate import default_rate

            defaults = {default_rate(dt) for dt in periods}
            if len(defaults) > 1:
                raise ConfigError("--mcap: the runs' control periods give different default log rates "
                                  f"({', '.join(f'{r:.4g}' for r in sorted(defaults))} Hz); give --log-rate HZ")
            mcap_rate = defaults.pop()
    if args.dry_run:
        done = sum(load_run(plan, h) is not None for h in plan.first)
        print(f"{len(plan.points)} runs ({len(plan.first)} distinct) over {', '.join(grid.keys)} "
              f"[{grid.mode}]; {done} already in {args.out}")
        for p, h in list(zip(plan.points, plan.hashes))[:10]:
            print(f"  {h}  {p}")
        return EXIT_OK
    stats = run_sweep(plan, workers, args.backend, args.address, mcap_rate, args.force, not args.quiet)
    print(f"sweep: {stats['runs']} runs ({stats['executed']} run now, {stats['resumed']} resumed): "
          f"{stats['ok']} ok, {stats['diverged']} diverged, {stats['error']} error; "
          f"{stats['results_csv']}" + (f", {stats['results_parquet']}" if stats["results_parquet"] else ""))
    return EXIT_OK
