"""Live streaming of a run to Foxglove over its WebSocket protocol (foxglove-sdk): `LiveStreamer`.

`LiveStreamer` is an Observer of `simulate()` serving the MCAP log's channels, same topics,
schemas, encodings and message bytes (batch.SampleBatch encodes both), from a foxglove-sdk
WebSocket server, paced to real time (or `rate` x real time; rate None: as fast as it runs).
Message log times and the server's clock (the protocol's Time capability) are simulated time,
as in the MCAP. In Foxglove: Open connection -> Foxglove WebSocket -> ws://127.0.0.1:8765.

The server binds when `open(model)` is called (the CLI does it before the run, so a port
problem costs nothing): a port in use moves on to the next ones and says so; an address other
than the loopback gets the machine's real addresses printed and a warning that the run is open
to anyone who can reach the port. It says when a client connects and disconnects, when the run
starts and when it ends (with its result, the "finished" line of /events). After the run it
keeps serving while a client is still connected (Foxglove and Lichtblick show a red
"Connection failed" the moment a server they are connected to stops), until that client
disconnects, `linger_s` has passed or Ctrl-C. The SDK's log lines about harmless connection
events (a client that drops without a close handshake, a probe that is no WebSocket) are not
printed; other warnings and errors of the SDK are, as "live: ..." lines. The channels are
made before the server starts: foxglove-sdk 0.30 can refuse a subscription that arrives right
after a channel is advertised to an already connected client ("unknown channel"). A client
that connects late gets /scene again (it is sent once, at t = 0, otherwise), a little after it
subscribed (the SDK may call on_subscribe before the client can receive); a client that drops
never touches the run, which only ever hands messages to the SDK. The server accepts clients
offering the subprotocol "foxglove.sdk.v1" (Foxglove and Lichtblick do).
"""

from __future__ import annotations

import ipaddress
import logging
import math
import socket
import sys
import threading
import time
from typing import Callable

from ..errors import ConfigError
from . import rate as rates
from . import scene
from . import schemas as sch
from .batch import SampleBatch, has_waves
from .events import EventLog, finished_line, run_line

SUBPROTOCOL = "foxglove.sdk.v1"
DEFAULT_PORT = 8765  # Foxglove's default for a WebSocket connection
PORT_TRIES = 10  # ports tried from the one asked for
BATCH_TICKS = 4  # log ticks encoded and sent together (16 ms at 250 Hz): smooth, cheap
LATE_S = 0.05  # a batch sent this much after its due wall time counts as late
SETTLE_S = 0.2  # s without a new subscription before a waiting run starts
RESEND_AFTER_S = 0.1  # s after a subscription to /scene before it is sent again (see the docstring)
# the SDK's log messages about events that harm nothing: a client gone without a close
# handshake, a connection that is no WebSocket (a browser or a port probe), a normal close
HARMLESS = ("connection reset", "without closing handshake", "handshake failed", "connection closed",
            "error receiving from client", "broken pipe")


def _say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def _loopback(host: str) -> bool:
    """Returns True when host is this machine only (127.0.0.0/8, ::1, localhost)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _wildcard(host: str) -> bool:
    return host in ("0.0.0.0", "::", "[::]", "")


def machine_addresses() -> list[str]:
    """Returns this machine's non-loopback IPv4 addresses (the default route's first), best effort."""
    found = []
    try:  # the source address of the default route; a UDP connect sends nothing
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("192.0.2.1", 9))  # TEST-NET-1 (RFC 5737): never routed anywhere real
            found.append(s.getsockname()[0])
    except OSError:
        pass
    try:
        for info in socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET):
            found.append(info[4][0])
    except OSError:
        pass
    return [a for a in dict.fromkeys(found) if not ipaddress.ip_address(a).is_loopback]


class _SdkLog(logging.Handler):
    """Prints the SDK's warnings and errors as "live: ..." lines, except the harmless ones."""

    def __init__(self, say: Callable[[str], None]):
        super().__init__(logging.WARNING)
        self.say = say

    def emit(self, record: logging.LogRecord) -> None:
        text = record.getMessage()
        if any(h in text.lower() for h in HARMLESS):
            return
        self.say(f"live: server {record.levelname.lower()}: {text}")


class LiveStreamer:
    """simulate() observer serving the run live over Foxglove's WebSocket protocol (module docstring).

    host: interface to bind (127.0.0.1: this machine only); port: the first port tried (0: any
    free one); rate: simulated seconds per wall second (None: no pacing); log_rate_hz: sample
    rate (Hz) like the MCAP's (flyfish_mj.mcap.rate; None: the default, 50 Hz); wait_s: at start,
    wait up to this long for a client to subscribe; linger_s: after the run, keep serving while a
    client is connected, at most this long (None: until it disconnects or Ctrl-C; 0: stop at
    once); say: where messages for the user go.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = DEFAULT_PORT, rate: float | None = 1.0,
                 log_rate_hz: float | None = None, wait_s: float = 0.0, linger_s: float | None = 0.5,
                 say: Callable[[str], None] | None = _say):
        if rate is not None and not (rate > 0.0 and rate < float("inf")):
            raise ConfigError(f"live rate must be a number > 0 (x real time), got {rate!r}")
        if not 0 <= port <= 65535:
            raise ConfigError(f"live port must be 0 ... 65535, got {port}")
        if log_rate_hz is not None and not log_rate_hz > 0.0:
            raise ConfigError(f"live log rate must be > 0 Hz, got {log_rate_hz!r}")
        self.host, self.port, self.rate = host, port, rate
        self.log_rate_hz = None if log_rate_hz is None else float(log_rate_hz)
        self.wait_s = max(0.0, wait_s)
        self.linger_s = None if linger_s is None else max(0.0, linger_s)
        self.say = say or (lambda text: None)
        self.server = None
        self.url: str | None = None
        self.late_batches = 0  # batches published more than LATE_S after their due time
        self.subscriptions = 0
        self._clients: dict[int, set[str]] = {}  # client id -> topics it is subscribed to
        self._lock = threading.Lock()
        self._gone = threading.Event()  # set while no client is connected
        self._gone.set()
        self._sdk_log: _SdkLog | None = None
        self._events = EventLog()
        self._subscribed = threading.Event()
        self._scene: tuple[int, bytes] | None = None
        self._scene_due: float | None = None  # when to send /scene again (perf_counter s)
        self._ch: dict = {}
        self._shape: tuple | None = None  # (nq, sensor fields) the channels were made for
        self._batch: SampleBatch | None = None
        self._ctx = None

    # ---- the server ------------------------------------------------------------------------
    def open(self, model=None) -> str:
        """Makes the channels of model's runs (if given) and starts the WebSocket server (port,
        else the next free one); returns its ws:// URL. Raises ConfigError when no port binds."""
        if self.server is not None:
            return self.url
        import foxglove
        from foxglove.websocket import Capability

        if self._ctx is None:
            self._ctx = foxglove.Context()
        if model is not None:
            self._channels(model)
        ports = [self.port] if self.port == 0 else range(self.port, min(self.port + PORT_TRIES, 65536))
        self._quiet_sdk()
        errors = []
        for p in ports:
            try:
                self.server = foxglove.start_server(
                    name="flyfish_mj", host=self.host, port=p, context=self._ctx,
                    server_listener=_listener(self), capabilities=[Capability.Time])
            except RuntimeError as exc:  # "FoxgloveError: Failed to bind port: Address already in use ..."
                errors.append(f"{p}: {exc}")
                if "in use" in str(exc).lower():
                    continue
                self._loud_sdk()
                raise ConfigError(f"live: cannot serve on {self.host}:{p}: {exc}") from None
            break
        else:
            self._loud_sdk()
            raise ConfigError(f"live: no free port in {ports[0]} ... {ports[-1]} on {self.host} ({errors[-1]})")
        port = self.server.port

        def url(h: str) -> str:
            return f"ws://[{h}]:{port}" if ":" in h else f"ws://{h}:{port}"

        moved = f" (port {self.port} is in use)" if self.port and port != self.port else ""
        if _loopback(self.host):
            self.url = url(self.host)
            self.say(f"live: Foxglove WebSocket server on {self.url}{moved}; in Foxglove: Open connection -> "
                     f"Foxglove WebSocket -> {self.url}")
            return self.url
        if _wildcard(self.host):  # the real addresses: ws://0.0.0.0 is no address a client can open
            others = machine_addresses()
            self.url = url("127.0.0.1" if ":" not in self.host else "::1")
            where = f"{self.url} on this machine" + (
                ", " + " or ".join(url(a) for a in others) + " from other machines" if others else "")
            self.say(f"live: Foxglove WebSocket server on every interface of this machine, port {port}{moved}; "
                     f"in Foxglove: Open connection -> Foxglove WebSocket -> {where}")
        else:
            self.url = url(self.host)
            self.say(f"live: Foxglove WebSocket server on {self.url}{moved}; in Foxglove: Open connection -> "
                     f"Foxglove WebSocket -> {self.url}")
        self.say(f"live: WARNING: the run is exposed: anyone who can reach port {port} of {self.host} can watch "
                 f"it (the server has no authentication); --host 127.0.0.1 keeps it to this machine")
        return self.url

    def close(self) -> None:
        """Stops the server (idempotent); simulate() calls it when a run stops early."""
        if self.server is not None:
            server, self.server = self.server, None
            server.stop()
        self._loud_sdk()

    def _quiet_sdk(self) -> None:
        """Routes the SDK's log records (logger "foxglove") through _SdkLog while serving, unless
        the application has given that logger handlers of its own."""
        lg = logging.getLogger("foxglove")
        if self._sdk_log is None and not lg.handlers:
            self._sdk_log = _SdkLog(self.say)
            lg.addHandler(self._sdk_log)
            self._sdk_propagate, lg.propagate = lg.propagate, False

    def _loud_sdk(self) -> None:
        if self._sdk_log is not None:
            lg = logging.getLogger("foxglove")
            lg.removeHandler(self._sdk_log)
            lg.propagate = self._sdk_propagate
            self._sdk_log = None

    def __enter__(self) -> "LiveStreamer":
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _on_subscribe(self, client: int, topic: str) -> None:  # on the SDK's thread
        with self._lock:
            new = client not in self._clients
            self._clients.setdefault(client, set()).add(topic)
            self._gone.clear()
        if new:
            self.say(f"live: client {client} connected")
        self.subscriptions += 1
        self._subscribed.set()
        if topic == "/scene":
            self._scene_due = time.perf_counter() + RESEND_AFTER_S

    def _on_unsubscribe(self, client: int, topic: str) -> None:  # on the SDK's thread; also at a disconnect
        with self._lock:
            topics = self._clients.get(client)
            if topics is None:
                return
            topics.discard(topic)
            gone = not topics
            if gone:
                del self._clients[client]
                if not self._clients:
                    self._gone.set()
        if gone:
            self.say(f"live: client {client} disconnected")

    @property
    def clients(self) -> int:
        """Returns how many clients are subscribed to something now."""
        with self._lock:
            return len(self._clients)

    def _send_scene(self) -> None:
        self._scene_due = None
        if self._scene is not None and "/scene" in self._ch:
            ns, data = self._scene
            self._ch["/scene"].log(data, log_time=ns)

    def _channels(self, model) -> None:
        """Makes the run's channels in this streamer's context, unless they exist for this model."""
        import foxglove

        from ..sim.model import indices

        fields = SampleBatch(model, indices(model), 1.0, 1).sensor_fields
        waves = has_waves(model_sea(model))
        if self._shape == (model.nq, fields, waves):
            return
        if self._ch:
            raise ConfigError("a LiveStreamer serves runs of one model; make a new one for another")
        ch = {}
        for topic, cls in sch.proto_channels(waves):
            schema = foxglove.Schema(name=cls.DESCRIPTOR.full_name, encoding="protobuf",
                                     data=sch.file_descriptor_set(cls))
            ch[topic] = foxglove.Channel(topic, schema=schema, message_encoding="protobuf", context=self._ctx)
        for topic, name, data in sch.json_channels(fields, model.nq):
            ch[topic] = foxglove.Channel(topic, schema=foxglove.Schema(name=name, encoding="jsonschema", data=data),
                                         message_encoding="json", context=self._ctx)
        self._ch, self._shape = ch, (model.nq, fields, waves)

    # ---- Observer protocol -----------------------------------------------------------------
    def start(self, run) -> None:
        """Makes the channels and opens the server if need be, waits for a client (wait_s),
        sends /scene and t = 0."""
        if self.server is None:
            self.open(run.model)  # channels first, then the server
        else:
            self._channels(run.model)
        dt = run.params.sim.control_period  # observers see every control tick
        self._every = rates.ticks_per_sample(self.log_rate_hz, dt, "live log rate")
        from .logger import ARROW_RATE_HZ, WATER_RATE_HZ, water_z

        self._arrow_every = max(1, math.ceil((1.0 / (self._every * dt)) / ARROW_RATE_HZ - 1e-9))
        self._water_every = max(1, int(round((1.0 / (self._every * dt)) / WATER_RATE_HZ)))
        env = run.params.environment
        self._batch = SampleBatch(run.model, run.ix, env.water_density * env.gravity, BATCH_TICKS, sea=run.callback.C)
        ns0 = int(round(run.t * 1e9))
        self._scene = (ns0, scene.static_scene(run.model, ns0, water_z(run.callback.C)).SerializeToString())
        self._kind = run.params.scenario.kind
        self._events = EventLog()  # this run's
        if self.wait_s > 0.0:
            if not self._subscribed.is_set():
                self.say(f"live: waiting up to {self.wait_s:g} s for a client to subscribe ...")
            if self._subscribed.wait(self.wait_s):
                n = -1
                while n != self.subscriptions:  # let a client's other subscriptions land (milliseconds)
                    n = self.subscriptions
                    time.sleep(SETTLE_S)
            else:
                self.say("live: no client yet; running anyway")
        pace = "as fast as it runs" if self.rate is None else "in real time" if self.rate == 1.0 else \
            f"at {self.rate:g}x real time"
        self.say(f"live: starting the run ({run_line(run.params)}), {pace}, "
                 f"{self.clients} client{'s' if self.clients != 1 else ''} connected")
        self._send_scene()
        self._ticks = 0
        self._t0, self._wall0 = run.t, time.perf_counter()
        self._publish(self._events.add(ns0, "run", run_line(run.params)))
        self._tick(run)

    def step(self, run) -> None:
        """Samples every N physics steps; sends a batch when it is due on the wall clock."""
        if run.step % self._every == 0:
            self._tick(run)

    def event(self, run, t: float, name: str, text: str) -> None:
        """Sends a run event on /events (foxglove.Log) and the list so far on /events/list, in
        time order with the samples."""
        if self._batch is None:
            return
        self._flush()
        self._publish(self._events.add(int(round(t * 1e9)), name, text))

    def finish(self, run, result) -> None:
        """Sends the last state and the "finished" line, serves while a client is connected (at
        most linger_s; Ctrl-C stops it), stops the server."""
        if self._batch is None:
            return
        if self._last_step != run.step:
            self._tick(run)
        self._flush()
        summary = result.summary()
        line = finished_line(summary, self._kind)
        self._publish(self._events.add(int(round(run.t * 1e9)), "finished", line))
        self.say(f"live: run {line}")
        try:
            if self.server is not None and self.clients and self.linger_s != 0.0:
                limit = "" if self.linger_s is None else f" (at most {self.linger_s:g} s)"
                self.say(f"live: still serving while Foxglove is connected{limit}, so it keeps showing the run; "
                         f"close the connection in Foxglove or press Ctrl-C to stop")
                left = self._gone.wait(self.linger_s)
                self.say("live: no client connected; stopping the server" if left else
                         "live: --live-linger elapsed; stopping the server (Foxglove will say the connection failed)")
        except KeyboardInterrupt:
            self.say("live: stopped by Ctrl-C")
        finally:
            self.close()

    # ---- internals ---------------------------------------------------------------------------
    def _tick(self, run) -> None:
        self._last_step = run.step
        run.place_rays()
        full = self._batch.add(run.data, run.loads, run.controller, self._ticks % self._arrow_every == 0,
                               self._ticks % self._water_every == 0)
        self._ticks += 1
        if full:
            self._flush()

    def _publish(self, messages) -> None:
        for topic, ns, data in messages:
            self._ch[topic].log(data, log_time=ns)

    def _flush(self) -> None:
        b = self._batch
        if b is None or not b.n:
            return
        t_last = float(b.t[b.n - 1])
        messages, _ = b.drain()
        if self.rate is not None:  # pace: a batch goes when its last sample is due
            lag = time.perf_counter() - (self._wall0 + (t_last - self._t0) / self.rate)
            if lag < 0.0:
                time.sleep(-lag)
            elif lag > LATE_S:
                self.late_batches += 1
        if self._scene_due is not None and time.perf_counter() >= self._scene_due:
            self._send_scene()  # a client subscribed to /scene since
        ch = self._ch
        for topic, ns, data in messages:
            ch[topic].log(data, log_time=ns)
        if self.server is not None:
            self.server.broadcast_time(int(round(t_last * 1e9)))


def model_sea(model):
    """Returns the fluid constants a compiled model carries (sim.model.FLUID_NUMERIC), or None."""
    import mujoco

    from ..sim.model import FLUID_NUMERIC

    nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, FLUID_NUMERIC)
    if nid < 0:
        return None
    adr, size = int(model.numeric_adr[nid]), int(model.numeric_size[nid])
    return model.numeric_data[adr:adr + size]


def _listener(streamer: LiveStreamer):
    """Returns the foxglove.websocket.ServerListener that tells the streamer of subscriptions."""
    from foxglove.websocket import ServerListener

    class Listener(ServerListener):
        def on_subscribe(self, client, channel) -> None:
            streamer._on_subscribe(client.id, channel.topic)

        def on_unsubscribe(self, client, channel) -> None:
            streamer._on_unsubscribe(client.id, channel.topic)

    return Listener()
