"""MCAP logging of a run for Foxglove (docs/spec.md §7): the `McapLogger` observer, its bench and CLI.

`McapLogger(path, rate_hz=None)` is an Observer of `simulate()` (rate: flyfish_mj.mcap.rate; None,
the default, is the fastest rate within Foxglove's 60 Hz display limit: 50 Hz). It writes `PATH.part` beside
PATH and renames it onto PATH when the run finishes, so PATH is always a complete file. A run
stopped by an exception, Ctrl-C or SIGTERM is closed by `close(interrupted=True)` (the logger
is also a context manager, and turns SIGINT/SIGTERM into KeyboardInterrupt after closing): the
file then holds everything up to the interruption, with its summary. Times are simulated time
in integer nanoseconds, so the same run writes the same bytes. Log ticks are buffered and
encoded in batches (flyfish_mj.mcap.batch). Reading: flyfish_mj.mcap.reader.
"""

from __future__ import annotations

import atexit
import functools
import json
import math
import os
import platform
import signal
import threading
from pathlib import Path
from typing import Any

import mcap
import mujoco
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from . import scene as scene
from . import schemas as sch

from ..errors import ConfigError
from . import rate as rates
from .batch import SampleBatch, has_waves
from .chunk_writer import ChunkWriter
from .events import EventLog, finished_line, run_line
from ..outputs import check_writable

# force arrows redraw at most this often (at the default log rate: with every sample, at /tf's
# times); they are drawn in the moving level frame, so they stay on the robot in between
ARROW_RATE_HZ = 50.0
WATER_RATE_HZ = 12.5  # the moving water surface (waves) redraws this often: smooth in playback, ~30 KB a frame
BATCH_TICKS = 128  # log ticks encoded together (0.51 s at 250 Hz): numpy work amortised
# The writer keeps the open chunk in memory and writes it whole, so a SIGKILL loses the open
# chunk. A chunk holds a span of simulated time set by the data rate: with 256 KiB, 0.26 s of a
# mission logged at 250 Hz but 1.22 s at the default 50 Hz; 64 KiB holds 0.32 s at 50 Hz (0.065 s
# at 250 Hz), for a 2 % larger file (575 vs 564 kB) and the same CPU time (mission, best of 5
# interleaved: 0.469 vs 0.463 s).
CHUNK_BYTES = 64 * 1024


@functools.lru_cache(maxsize=1)
def _version() -> str:
    try:
        from importlib.metadata import version

        return version("flyfish_mj")
    except Exception:  # pragma: no cover - source tree without metadata
        return "unknown"


def _ns(t: float) -> int:
    return int(round(t * 1e9))


def water_z(C) -> float:
    """Returns the height (m) of the still-water sheet's top in /scene: the surface, or in waves 1 cm
    below the lowest trough (the moving surface of /scene/water draws the sea above it)."""
    from ..physics import layout as L

    return -0.001 if int(C[L.C_WAVE_N]) == 0 or C[L.C_WAVE_AMAX] <= 0.0 else -C[L.C_WAVE_AMAX] - 0.01


class McapLogger:
    """Observer that writes a run to an MCAP file (see module docstring); rate_hz in Hz."""

    def __init__(self, path: Path | str, rate_hz: float | None = None, *, arrow_rate_hz: float = ARROW_RATE_HZ,
                 handle_signals: bool = True):
        if rate_hz is not None and not (isinstance(rate_hz, (int, float)) and math.isfinite(rate_hz) and rate_hz > 0.0):
            raise ConfigError(f"MCAP log rate must be a number > 0 Hz, got {rate_hz!r}")
        if not (isinstance(arrow_rate_hz, (int, float)) and math.isfinite(arrow_rate_hz) and arrow_rate_hz > 0.0):
            raise ConfigError(f"MCAP arrow rate must be a number > 0 Hz, got {arrow_rate_hz!r}")
        self.path = check_writable(path)
        self.part = self.path.with_name(self.path.name + ".part")
        self.rate_hz = None if rate_hz is None else float(rate_hz)
        self.arrow_rate_hz = float(arrow_rate_hz)
        self._events = EventLog()
        self.handle_signals = handle_signals
        self._writer: Writer | None = None
        self._file = None
        self._batch: SampleBatch | None = None
        self._every = 1
        self._arrow_every = 1
        self._water_every = 1
        self._closed = False
        self._finished = False
        self._busy = False
        self._pending_signal: int | None = None
        self._old_handlers: dict[int, Any] = {}
        self._last_step = -1
        self._last_t = 0.0
        self._ticks = 0
        self._seq: dict[int, int] = {}
        self._last_ns: dict[int, int] = {}
        self._warned_nonfinite = False
        self._fast: ChunkWriter | None = None
        self._pending: list[tuple[int, list]] = []  # (rows buffered before it, messages) of each event not yet written

    # ---- Observer protocol -----------------------------------------------------------------
    def start(self, run) -> None:
        """Opens PATH.part and writes the header, schemas, metadata, attachments and t = 0."""
        if self._writer is not None or self._closed:
            raise RuntimeError("an McapLogger logs one run; make a new one for each run")
        dt = run.params.sim.control_period  # observers see every control tick
        self._every = rates.ticks_per_sample(self.rate_hz, dt, "MCAP log rate")
        self._arrow_every = max(1, math.ceil((1.0 / (self._every * dt)) / self.arrow_rate_hz - 1e-9))
        env = run.params.environment
        self._water_every = max(1, int(round((1.0 / (self._every * dt)) / WATER_RATE_HZ)))
        self._batch = SampleBatch(run.model, run.ix, env.water_density * env.gravity, BATCH_TICKS, sea=run.callback.C)
        self._kind = run.params.scenario.kind
        self._busy = True
        try:
            self._file = open(self.part, "wb")
            w = self._writer = Writer(self._file, compression=CompressionType.ZSTD, chunk_size=CHUNK_BYTES)
            self._fast = ChunkWriter.of(w, CHUNK_BYTES)
            w.start(profile="", library=f"flyfish_mj {_version()} (python mcap {mcap.__version__})")
            self._setup_channels(run)
            self._write_run_info(run)
            self._install_signals()
            atexit.register(self._at_exit)
            self._put("/scene", _ns(run.t),
                      scene.static_scene(run.model, _ns(run.t), water_z(run.callback.C)).SerializeToString())
            self._log(run.t, "run", run_line(run.params))
            self._tick(run, run.loads)
        except BaseException:
            self._abandon()
            raise
        finally:
            self._release()

    def ticks_to_next(self, step: int) -> int:
        """Returns how many ticks after tick `step` the next sample is (its step() does nothing between)."""
        return self._every - step % self._every

    def step(self, run) -> None:
        """Logs a sample every N control ticks (N = round(control rate / log rate))."""
        if run.step % self._every:
            return
        if self._closed:  # closed by a signal; MuJoCo may have swallowed our KeyboardInterrupt
            raise KeyboardInterrupt
        self._busy = True
        try:
            self._tick(run, run.loads)
        finally:
            self._release()

    def event(self, run, t: float, name: str, text: str) -> None:
        """Logs a run event (exit, wings_open, apex, fold, re-entry, divergence, ...) to /events."""
        if self._writer is None or self._closed:
            return
        self._busy = True
        try:
            if self._batch is not None and self._batch.n:
                # after the ticks buffered so far, in the file as in time: written with them at
                # the next flush (one batch encodes a run's ticks, not one batch per event)
                self._pending.append((self._batch.n, self._events.add(_ns(t), name, text)))
            else:
                self._log(t, name, text)
        finally:
            self._release()

    def finish(self, run, result) -> None:
        """Logs the last state and the run's summary, closes the file and renames it onto PATH."""
        if self._writer is None or self._closed:
            return
        self._busy = True
        try:
            if self._last_step != run.step:
                self._tick(run, run.loads)
            self._flush()
            summary = result.summary()
            summary.pop("wall_time_s", None)  # wall time would make reruns differ
            self._log(run.t, "finished", finished_line(summary, self._kind))
            self._writer.add_metadata("flyfish_mj.result", {k: json.dumps(v) for k, v in summary.items()})
            self._finished = True
            self._close_file(validate=False)
        finally:
            self._release()

    def log_image(self, t: float, data: bytes, fmt: str = "jpeg", topic: str = "/camera",
                  frame_id: str = "camera") -> None:
        """Logs one compressed camera frame (foxglove.CompressedImage) at simulated time t (s)."""
        if self._writer is None or self._closed:
            return
        self._busy = True
        try:
            self._flush()
            if topic not in self._ch:
                sid = self._writer.register_schema(name="foxglove.CompressedImage", encoding="protobuf",
                                                   data=sch.file_descriptor_set(CompressedImage))
                self._ch[topic] = self._writer.register_channel(topic, "protobuf", sid)
            msg = CompressedImage(data=data, format=fmt, frame_id=frame_id)
            scene.set_time(msg.timestamp, _ns(t))
            self._put(topic, _ns(t), msg.SerializeToString())
        finally:
            self._release()

    # ---- closing -----------------------------------------------------------------------------
    def close(self, interrupted: bool = True, reason: str = "") -> None:
        """Closes the file if finish() was not reached: PATH then holds the run so far (or nothing)."""
        if self._closed:
            return
        if self._writer is None:
            self._closed = True
            self._restore_signals()
            return
        self._busy = True
        try:
            try:
                self._flush()  # the ticks buffered so far
                self._log(self._last_t, "finished", f"finished: interrupted ({reason or 'run interrupted'}), "
                                                    f"t = {self._last_t:.3f} s")
            except Exception:
                pass
            md = {"status": json.dumps("interrupted"), "message": json.dumps(reason or "run interrupted"),
                  "simulated_time_s": json.dumps(round(self._last_t, 6)), "steps": json.dumps(self._last_step)}
            try:
                self._writer.add_metadata("flyfish_mj.result", md)
            except Exception:
                pass
            self._close_file(validate=True)
        finally:
            self._busy = False
            self._pending_signal = None  # we are closing already

    def __enter__(self) -> "McapLogger":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(interrupted=exc_type is not None or not self._finished,
                   reason=f"{exc_type.__name__}" if exc_type is not None else "")

    def _close_file(self, validate: bool) -> None:
        """Finishes the writer (summary), then renames PATH.part onto PATH; removes it on failure."""
        self._closed = True
        ok = False
        try:
            self._writer.finish()
            self._file.close()
            if validate:
                with open(self.part, "rb") as f:
                    ok = make_reader(f).get_summary() is not None
            else:
                ok = True
        except Exception:
            if not validate:
                self._abandon()
                raise
        finally:
            self._restore_signals()
            atexit.unregister(self._at_exit)
        if ok:
            os.replace(self.part, self.path)
        else:
            self._abandon()

    def _abandon(self) -> None:
        """Removes PATH.part: never leave a file a reader would reject."""
        self._closed = True
        try:
            if self._file is not None:
                self._file.close()
        except Exception:
            pass
        try:
            self.part.unlink()
        except FileNotFoundError:
            pass
        self._restore_signals()
        atexit.unregister(self._at_exit)

    def _at_exit(self) -> None:
        self.close(interrupted=True, reason="interpreter exit before the run finished")

    # ---- signals: SIGINT/SIGTERM close the file, then raise KeyboardInterrupt ---------------
    def _install_signals(self) -> None:
        if not self.handle_signals or threading.current_thread() is not threading.main_thread():
            return
        for sig, default in ((signal.SIGINT, signal.default_int_handler), (signal.SIGTERM, signal.SIG_DFL)):
            if signal.getsignal(sig) is default:  # leave a handler someone else installed alone
                self._old_handlers[sig] = signal.signal(sig, self._on_signal)

    def _restore_signals(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        for sig, old in self._old_handlers.items():
            signal.signal(sig, old)
        self._old_handlers = {}

    def _on_signal(self, signum, frame) -> None:
        if self._busy:  # mid-write: finish the record first
            self._pending_signal = signum
            return
        self._interrupt(signum)

    def _interrupt(self, signum: int) -> None:
        self.close(interrupted=True, reason=f"stopped by {signal.Signals(signum).name}")
        raise KeyboardInterrupt

    def _release(self) -> None:
        self._busy = False
        if self._pending_signal is not None:
            sig, self._pending_signal = self._pending_signal, None
            self._interrupt(sig)

    # ---- writing -----------------------------------------------------------------------------
    def _setup_channels(self, run) -> None:
        w = self._writer
        proto, self._ch = {}, {}
        waves = has_waves(run.callback.C)
        for _, cls in sch.proto_channels(waves):
            name = cls.DESCRIPTOR.full_name
            if name not in proto:
                proto[name] = w.register_schema(name=name, encoding="protobuf", data=sch.file_descriptor_set(cls))
        for topic, cls in sch.proto_channels(waves):
            self._ch[topic] = w.register_channel(topic, "protobuf", proto[cls.DESCRIPTOR.full_name])
        for topic, name, data in sch.json_channels(self._batch.sensor_fields, run.model.nq):
            sid = w.register_schema(name=name, encoding="jsonschema", data=data)
            self._ch[topic] = w.register_channel(topic, "json", sid)

    def _write_run_info(self, run) -> None:
        params = run.params
        flat = params.flat()
        dt = run.params.sim.control_period
        md = {
            "format": sch.FORMAT,
            "scenario": params.scenario.kind,
            "flyfish_mj_version": _version(),
            "python_version": platform.python_version(),
            "mujoco_version": mujoco.__version__,
            "mcap_version": mcap.__version__,
            "timestep_s": repr(run.params.sim.timestep),
            "control_period_s": repr(dt),
            "log_rate_hz": repr(1.0 / (self._every * dt)),
            "arrow_rate_hz": repr(1.0 / (self._every * self._arrow_every * dt)),
            "arrow_length": f"{scene.ARROW_LENGTH_M:g} m * ln(1 + |F| / {scene.ARROW_REF_N:g} N)",
            "phase_codes": json.dumps(sch.PHASE_CODES),
            "params_json": json.dumps(flat, sort_keys=True),
        }
        md.update({k: (v if isinstance(v, str) else json.dumps(v)) for k, v in flat.items()})
        self._writer.add_metadata("flyfish_mj", md)
        from ..params import to_toml

        self._writer.add_attachment(0, 0, "params.toml", "application/toml", to_toml(params).encode())
        xml = scene.compiled_mjcf(run.spec)
        self._writer.add_attachment(0, 0, "model.xml", "application/xml", xml.encode())

    def _tick(self, run, last) -> None:
        """Buffers one sample (arrows every K-th); encodes the batch when it is full."""
        self._last_step, self._last_t = run.step, float(run.data.time)
        # the drawn rays' poses: SampleBatch.poses computes them from the arms' (no place_rays here)
        full = self._batch.add(run.data, last, run.controller, self._ticks % self._arrow_every == 0,
                               self._ticks % self._water_every == 0)
        self._ticks += 1
        if full:
            self._flush()

    def _flush(self) -> None:
        """Encodes and writes the buffered ticks."""
        if self._batch is None or not self._batch.n:
            return
        messages, skipped = self._batch.drain()
        if self._pending:  # the events, each after the rows buffered before it
            starts, merged, i = self._batch.row_start + [len(messages)], [], 0
            for row, events in self._pending:
                merged += messages[i:starts[row]]
                merged += events
                i = starts[row]
            messages = merged + messages[i:]
            self._pending = []
        self._add_messages(messages)
        if skipped and not self._warned_nonfinite:  # a diverging state: say so once, keep the file valid
            self._warned_nonfinite = True
            self._log(self._last_t, "mcap", "samples with non-finite values are not logged")

    def _add_messages(self, messages) -> None:
        """Writes [(topic, ns, data)] in order: each channel's log times kept monotonic, its
        sequence numbers counted. With python mcap's chunked Writer the Message records go straight
        into the open chunk, the same bytes, indexes and statistics Writer.add_message makes
        (chunk_writer), at a fraction of its per-message cost; otherwise through add_message."""
        ch, last_ns, seqs = self._ch, self._last_ns, self._seq
        rows = []
        for topic, ns, data in messages:
            c = ch[topic]
            prev = last_ns.get(c, 0)
            if ns < prev:  # keep every channel's log times monotonic
                ns = prev
            last_ns[c] = ns
            seq = seqs.get(c, 0)
            seqs[c] = seq + 1
            rows.append((c, ns, data, seq))
        if self._fast is not None:
            self._fast.add(rows)
        else:
            add = self._writer.add_message
            for c, ns, data, seq in rows:
                add(c, log_time=ns, data=data, publish_time=ns, sequence=seq)

    def _log(self, t: float, name: str, text: str) -> None:
        """Writes an event to /events and the list so far to /events/list."""
        for topic, ns, data in self._events.add(_ns(t), name, text):
            self._put(topic, ns, data)

    def _put(self, topic: str, ns: int, data: bytes) -> None:
        self._add_messages(((topic, ns, data),))
