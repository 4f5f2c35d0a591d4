"""The top-level parser of `flyfish-mj` and its entry point `main`."""

from __future__ import annotations

import argparse
import os
import sys
from typing import Sequence

from ..errors import FlyfishError
from . import baselines, bench, inspect, params, plot_sweep, render, reproduce, simulate, sweep, validate, view
from .args import EXIT_BAD_INPUT, EXIT_OK

# in the order `flyfish-mj --help` lists them
COMMANDS = (simulate, view, params, bench, reproduce, validate, inspect, render, sweep, plot_sweep, baselines)


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> None:  # noqa: D401
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """Returns the top-level parser with every subcommand."""
    ap = _Parser(
        prog="flyfish-mj",
        description="MuJoCo multiphysics simulator of a flying-fish robot with collapsible wings.",
    )
    from .. import __version__

    ap.add_argument("--version", action="version", version=f"flyfish-mj {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)
    for command in COMMANDS:
        command.register(sub)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console command; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except FlyfishError as exc:
        print(f"flyfish-mj {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"flyfish-mj {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `flyfish-mj params | head`
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
