"""`flyfish-mj simulate`: one scenario, its metrics, optionally an MCAP log and a video."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from .args import EXIT_DIVERGED, EXIT_OK, add_backend_args, add_param_args, add_scenario_args, params_from_args


LIVE_DEFAULTS = {"host": "127.0.0.1", "port": 8765, "live_rate": 1.0, "live_wait": 30.0, "live_linger": -1.0}
LOG_RATE_HELP = ("MCAP and --live sample rate: the control rate over a whole number, 250/N Hz at the 4 ms control "
                 "period (250, 125, 83.33, 62.5, 50, 41.67, ...); any other rate is refused (default: 50 Hz, the "
                 "fastest within the 60 Hz above which Foxglove warns of high-frequency topics; 250: every "
                 "control tick)")


def register(sub: Any) -> None:
    """Adds the `simulate` subcommand."""
    p = sub.add_parser("simulate", help="run one scenario and print its metrics",
                       description="Run one scenario (glide, float or mission) and print its metrics.")
    add_scenario_args(p)
    add_param_args(p)
    add_backend_args(p, "run the scenario in N worlds at once, one batch (default 1; every world's result is the "
                        "same, world 0's is printed and logged)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--mcap", type=Path, metavar="PATH", help="write the run to an MCAP file (Foxglove; default: none)")
    p.add_argument("--log-rate", type=float, metavar="HZ", help=LOG_RATE_HELP)
    p.add_argument("--video", type=Path, metavar="PATH.mp4",
                   help="render an H.264 MP4 of the run (offscreen, EGL; the name must end in .mp4; default: none)")
    p.add_argument("--camera", default="track",
                   help="video camera: track (follows the CG; the default), side (fixed, whole glide), follow (pans) "
                        "or a camera name")
    p.add_argument("--width", type=int, default=640, help="video width in pixels (default 640)")
    p.add_argument("--height", type=int, default=480, help="video height in pixels (default 480)")
    p.add_argument("--fps", type=float, default=30.0, help="video frames per second (default 30)")
    p.add_argument("--slowmo", type=float, default=1.0, metavar="FACTOR", help="video slow-motion factor (default 1)")
    lv = p.add_argument_group("live streaming to Foxglove (WebSocket)")
    lv.add_argument("--live", action="store_true",
                    help="serve the run live to Foxglove (Open connection -> Foxglove WebSocket), paced to real time")
    lv.add_argument("--host",
                    help="interface to serve on (default 127.0.0.1: this machine only; 0.0.0.0: every interface, "
                         "so anyone who can reach the port can watch; it prints the addresses to open)")
    lv.add_argument("--port", type=int, help="first port to try (default 8765; the next ones if in use)")
    lv.add_argument("--live-rate", type=float, metavar="FACTOR",
                    help="simulated seconds per wall second (default 1: real time; 0: as fast as it runs)")
    lv.add_argument("--live-wait", type=float, metavar="S",
                    help="wait up to S seconds for a client before the run starts (default 30; 0: start at once)")
    lv.add_argument("--live-linger", type=float, metavar="S",
                    help="after the run, keep serving at most S seconds while a client is connected (default: "
                         "until it disconnects or Ctrl-C; Foxglove shows 'Connection failed' when the server stops "
                         "under it)")
    p.set_defaults(func=run)


def _print_metrics(summary: dict[str, Any]) -> None:
    print(f"status: {summary['status']}")
    for key, value in summary.items():
        if key in ("status", "events"):
            continue
        print(f"  {key:24s} {value if value is not None else '-'}")
    if summary.get("events"):
        print("events:")
        for ev in summary["events"]:
            print(f"  {ev['t']:8.3f} s  {ev['name']:12s} {ev['text']}")


def run(args: argparse.Namespace) -> int:
    """Runs one scenario; returns the exit code."""
    from ..outputs import check_writable
    from ..sim.simulate import simulate

    params = params_from_args(args)
    if args.worlds is not None and args.worlds < 1:
        raise ConfigError(f"--worlds must be a positive integer, got {args.worlds}")
    observers = []
    given = [f"--{k.replace('_', '-')}" for k, v in LIVE_DEFAULTS.items() if getattr(args, k) is not None]
    if given and not args.live:
        raise ConfigError(f"{', '.join(given)}: apply only with --live")
    for k, v in LIVE_DEFAULTS.items():
        if getattr(args, k) is None:
            setattr(args, k, v)
    if args.live:
        if not 0 <= args.port <= 65535:
            raise ConfigError(f"--port must be 0 ... 65535 (0: any free port), got {args.port}")
        if not (args.live_rate >= 0.0 and args.live_rate < float("inf")):
            raise ConfigError(f"--live-rate must be a number >= 0 (0: no pacing), got {args.live_rate}")
        for flag, v in (("--live-wait", args.live_wait),) + ((("--live-linger", args.live_linger),)
                                                               if args.live_linger != -1.0 else ()):
            if not (v >= 0.0 and v < float("inf")):
                raise ConfigError(f"{flag} must be a number of seconds >= 0, got {v}")
    for path in (args.mcap, args.video):
        if path is not None:
            check_writable(path)
    if args.video is not None:
        from ..video.mp4 import check_video_path

        check_video_path(args.video)
    if args.log_rate is not None and args.mcap is None and not args.live:
        raise ConfigError("--log-rate applies only with --mcap or --live")
    if args.mcap is not None or args.live:
        from ..mcap.rate import check_rate

        check_rate(args.log_rate, (params.sim.control_period,))
    if args.mcap is not None:
        from ..mcap.logger import McapLogger

        observers.append(McapLogger(args.mcap, rate_hz=args.log_rate))
    if args.video is not None:
        from ..video.recorder import VideoRecorder

        observers.append(VideoRecorder(args.video, camera=args.camera, width=args.width, height=args.height,
                                       fps=args.fps, slowmo=args.slowmo, mcap=observers[0] if args.mcap else None))
    live = None
    if args.live:
        from ..mcap.live import LiveStreamer
        from ..sim.simulate import prepare, resolve

        live = LiveStreamer(args.host, args.port, rate=args.live_rate or None, log_rate_hz=args.log_rate,
                            wait_s=args.live_wait, linger_s=None if args.live_linger == -1.0 else args.live_linger)
        live.open(prepare(resolve(params))[0])  # bound before the run: a port problem costs nothing
        observers.append(live)
    try:
        result = simulate(params, observers=tuple(observers), worlds=args.worlds or 1)
    finally:
        if live is not None:
            live.close()
    summary = result.summary()
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    else:
        _print_metrics(summary)
    if result.status != "ok":
        print(f"flyfish-mj simulate: the simulation diverged: {result.message}", file=sys.stderr)
        return EXIT_DIVERGED
    return EXIT_OK
