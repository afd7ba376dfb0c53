"""Live frames of a run on its own bus (``cosim run --live``): a tick observer that publishes what each tick
saw, sealed with the run's secret, and obeys pause / real time / step requests from a viewer.

The master knows nothing of it: :class:`LivePublisher` is handed to the master as ``RunOptions.tick_observer``
and reads ``master.last_tick`` (a :class:`cosim.tick_rules.TickRecord`), the traffic snapshot and the path in
force. It opens its own Zenoh session on a free loopback port and writes ``live.json`` (the endpoint and key)
into the run folder; the secret is the run's ``bus.secret`` (written there when the run has none: an
in-process run). Frames are msgpack maps sealed with :class:`cosim.bus.auth.Sealer` in the direction
:data:`LIVE_FRAMES`; a viewer's requests are sealed in :data:`LIVE_CONTROL`. Zenoh's own user/password,
derived from the secret, keeps strangers off the link.

No viewer, no cost: a frame is built only while a subscriber matches the publisher. Zenoh's matching
status is asked every :data:`MATCH_EVERY_TICKS` ticks (a call of about 2 us), so an unwatched tick counts
down and returns; the pacing code runs only after a viewer asked for it. (Not Zenoh's matching listener:
its callback into Python can arrive as the interpreter exits, which aborts the run's process.)

A viewer is told when a pace takes hold: a ``{"kind": "pace", "mode": .., "tick": n}`` message each time
the loop holds at tick n (pause, again after each step), and when real time or fast starts (at tick n).
"""

from __future__ import annotations

import json
import os
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import msgpack
import numpy as np

from cosim.bus.auth import (SECRET_FILE_NAME, Opener, Replayed, Sealer, Unauthenticated, new_secret,
                            read_secret_file, write_secret_file, zenoh_credentials)
from cosim.bus.zenoh_session import free_loopback_endpoint, open_session

#: the two directions of the live bus: each has its own key
LIVE_FRAMES = b"live frames run->viewer"
LIVE_CONTROL = b"live control viewer->run"
#: the run folder's file naming the live bus (endpoint, key expressions)
LIVE_FILE_NAME = "live.json"
LIVE_USRPWD_FILE_NAME = "live_users"
LIVE_FORMAT = 1
#: the path is re-sent this often (ticks) while a viewer watches, so one that joins late gets it
PATH_EVERY_TICKS = 50
#: the path goes out with one point per this many samples (0.05 m samples -> 0.5 m)
PATH_STRIDE = 10
#: an unwatched run asks Zenoh whether a viewer subscribed every this many ticks (a viewer that joins
#: misses at most these first frames; a watched run notices its viewer left as late)
MATCH_EVERY_TICKS = 10
#: after closing the live bus, this long for Zenoh's own threads to finish with it (see close())
CLOSE_SETTLE_S = 0.3
#: pacing modes a viewer may ask for
MODES = ("fast", "realtime", "pause")


@dataclass(frozen=True)
class LiveBus:
    """Where a run's live frames are: what ``live.json`` holds."""

    endpoint: str
    frames_key: str
    control_key: str
    dt_s: float

    def to_json(self) -> dict[str, Any]:
        return {"format": LIVE_FORMAT, "endpoint": self.endpoint, "frames_key": self.frames_key,
                "control_key": self.control_key, "dt_s": self.dt_s}

    @staticmethod
    def read(run_dir: Path) -> "LiveBus":
        d = json.loads((Path(run_dir) / LIVE_FILE_NAME).read_text())
        return LiveBus(d["endpoint"], d["frames_key"], d["control_key"], float(d["dt_s"]))


def _floats(a: np.ndarray, digits: int = 3) -> list:
    """An array as (nested) lists of rounded floats: a frame is for the eye, not for the log."""
    return np.round(np.asarray(a, float), digits).tolist()


def path_message(path, version: int, tick: int) -> dict[str, Any]:
    """The path in force, thinned to :data:`PATH_STRIDE`, with its predicted speed and lane limits."""
    sel = slice(None, None, PATH_STRIDE)
    xy = np.asarray(path.xy, float)
    msg = {"kind": "path", "version": version, "tick": tick, "xy": _floats(xy[sel], 2)}
    if path.v_hat is not None:
        msg["v_hat"] = _floats(np.asarray(path.v_hat)[sel], 3)
    if path.speed_limit_mps is not None:
        msg["limit_mps"] = _floats(np.asarray(path.speed_limit_mps)[sel], 2)
    return msg


def tick_frame(master, version: int) -> dict[str, Any]:
    """What the browser draws of the master's last tick (pure reading of the master's state)."""
    rec = master.last_tick
    st, est, cmd, flags = rec.sensed, rec.estimate, rec.command, rec.readings.flags
    snap = master.snapshot
    P = np.asarray(est.covariance, float)
    sc = master.sc
    zone_max_kmh = sc.vehicle.max_speed_kmh
    if rec.front.code == 7:  # a speed-limit zone under the car's front
        zone_max_kmh = min(zone_max_kmh, sc.events.speed_limit_kmh)
    path = master.record.paths[-1][1] if master.record.paths else None
    if path is not None and path.speed_limit_mps is not None and len(path):
        i = int(np.argmin(np.hypot(path.xy[:, 0] - st.x, path.xy[:, 1] - st.y)))
        zone_max_kmh = min(zone_max_kmh, float(path.speed_limit_mps[i]) * 3.6)
    return {
        "kind": "tick", "tick": rec.tick, "t": round(rec.time_s, 3), "path_version": version,
        "pose": [round(float(st.x), 3), round(float(st.y), 3), round(float(st.theta), 4)],
        "phi": round(float(st.phi), 4), "v": round(float(st.v), 3),
        "energy_J": round(float(st.energy_J), 1), "energy0_J": float(master.record.initial_energy_J or sc.vehicle.energy_J),
        "power_W": round(float(st.power_W), 1),
        "est": [round(float(est.x), 3), round(float(est.y), 3), round(float(est.theta), 4)],
        "cov_xy": _floats(P[:2, :2], 6),
        "v_cmd": round(float(cmd.v_cmd), 3), "reason": str(cmd.reason), "done": bool(cmd.done),
        "zone_max_kmh": round(zone_max_kmh, 2), "mu": float(rec.mu), "light": rec.front.light,
        "flags": {k: bool(getattr(flags, k)) for k in ("red_light", "crosswalk", "stop_sign", "person", "speed_limit",
                                                        "gps_lost", "vehicle_ahead", "energy_empty")},
        "gps": rec.readings.gps_xy is not None, "collisions": int(rec.readings.collisions),
        "contact_kind": rec.readings.contact_kind if rec.readings.contact_ticks else "",
        "event": rec.event,
        "vehicles": _floats(snap.vehicle_footprints, 2) if snap is not None else [],
        "persons": _floats(snap.persons_xy, 2) if snap is not None else [],
        "lights": {str(k): v for k, v in (snap.light_states.items() if snap is not None else ())},
        "car": {"wheelbase_m": sc.vehicle.wheelbase_m, "rear_m": sc.vehicle.rear_overhang_m,
                "front_m": sc.vehicle.front_overhang_m, "width_m": sc.vehicle.width_m},
    }


class LivePublisher:
    """The ``--live`` tick observer of one run (see the module). ``close()`` once the run is over."""

    def __init__(self, out_dir: Path, dt_s: float, real_time: bool = False, wait_for_viewer_s: float = 0.0) -> None:
        self.out_dir = Path(out_dir)
        #: hold the first tick until a viewer subscribes, at most this long (a run started by the studio,
        #: so that its viewer sees it from the start)
        self.wait_for_viewer_s = float(wait_for_viewer_s)
        self.dt_s = float(dt_s)
        self.mode = "realtime" if real_time else "fast"
        self._steps = 0
        self._wake = threading.Event()
        self._session = None
        self._pub = None
        self._own_secret = False
        self._path_version = -1
        self._path_sent_tick = -10**9
        self._pace_origin: tuple[float, int] | None = None
        #: a subscriber matches the frames' publisher (Zenoh's matching status, asked every MATCH_EVERY_TICKS)
        self._watched = False
        self._match_countdown = 0
        #: the pace last announced to the viewer (the unwatched run starts fast and says nothing)
        self._announced = self.mode
        self.frames_sent = 0
        #: wall time spent in the observer (publishing, and pacing when a viewer asked for it)
        self.observer_s = 0.0
        self.bus: LiveBus | None = None
        self._ready = threading.Event()
        self._opener_thread: threading.Thread | None = None
        self.open_error: BaseException | None = None

    # -- the bus ------------------------------------------------------------
    def _open(self) -> None:
        """Open the live bus with the run's secret (made now when the run has none) and write live.json."""
        self.out_dir.mkdir(parents=True, exist_ok=True)
        secret_path = self.out_dir / SECRET_FILE_NAME
        if secret_path.is_file():
            secret = read_secret_file(secret_path)
        else:
            secret = new_secret()
            write_secret_file(self.out_dir, secret)
            self._own_secret = True
        user, password = zenoh_credentials(secret)
        users = self.out_dir / LIVE_USRPWD_FILE_NAME
        fd = os.open(users, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(f"{user}:{password}\n")
        endpoint = free_loopback_endpoint()
        self._session = open_session(listen=[endpoint], usrpwd=(user, password, str(users)))
        token = os.urandom(6).hex()
        self.bus = LiveBus(endpoint, f"cosim/live/{token}/frames", f"cosim/live/{token}/control", self.dt_s)
        self._sealer = Sealer(secret, LIVE_FRAMES)
        self._opener = Opener(secret, LIVE_CONTROL)
        self._pub = self._session.declare_publisher(self.bus.frames_key)
        self._sub = self._session.declare_subscriber(self.bus.control_key, self._on_control)
        tmp = self.out_dir / (LIVE_FILE_NAME + ".tmp")
        tmp.write_text(json.dumps(self.bus.to_json(), indent=1))
        tmp.replace(self.out_dir / LIVE_FILE_NAME)
        self._ready.set()

    def _open_guarded(self) -> None:
        try:
            self._open()
        except BaseException as e:  # noqa: BLE001 - the run goes on unwatched; close() reports it
            self.open_error = e

    def _matched(self) -> bool:
        """Does a viewer subscribe to the frames now? (False until the bus is open)"""
        if not self._ready.is_set():
            return False
        try:
            return bool(self._pub.matching_status.matching)
        except Exception:  # noqa: BLE001 - a Zenoh without matching status: publish always
            return True

    def _send(self, msg: dict[str, Any]) -> None:
        self._pub.put(self._sealer.seal(msgpack.packb(msg)))
        self.frames_sent += 1

    def _on_control(self, sample) -> None:
        """A viewer's request: {"mode": fast|realtime|pause} and/or {"step": n}; unsealed ones are dropped."""
        try:
            req = msgpack.unpackb(self._opener.open(bytes(sample.payload.to_bytes())))
        except (Unauthenticated, Replayed, ValueError, msgpack.UnpackException):
            return
        if not isinstance(req, dict):
            return
        mode = req.get("mode")
        if mode in MODES:
            self.mode = mode
            self._pace_origin = None
            self._announced = None  # every request is answered by the pace it sets
        steps = req.get("step")
        if isinstance(steps, int) and steps > 0:
            self._steps += steps
            self.mode = "pause"
        self._wake.set()

    # -- the observer -------------------------------------------------------
    def __call__(self, master, tick: int, phase: str) -> None:
        if phase != "end":
            return
        t0 = time.perf_counter()
        self._match_countdown -= 1
        if self._match_countdown <= 0:
            self._match_countdown = MATCH_EVERY_TICKS
            self._watched = self._matched()
        if self._watched or self.mode != "fast" or self._opener_thread is None:
            self._observe(master, tick)
        self.observer_s += time.perf_counter() - t0

    def _observe(self, master, tick: int) -> None:
        if self._opener_thread is None:  # the bus opens beside the loop (a Zenoh session takes ~20 ms)
            self._opener_thread = threading.Thread(target=self._open_guarded, name="live-bus-open", daemon=True)
            self._opener_thread.start()
            if self.wait_for_viewer_s > 0:
                end = time.monotonic() + self.wait_for_viewer_s
                self._ready.wait(self.wait_for_viewer_s)
                while time.monotonic() < end and self._ready.is_set() and not self._matched():
                    time.sleep(0.02)
                self._watched = self._matched()
        paced = self.mode != "fast"  # read once: the frame of a tick the loop holds at goes before its pace answer
        if self._watched and self._ready.is_set():
            paths = master.record.paths
            version = len(paths) - 1
            if version != self._path_version or tick - self._path_sent_tick >= PATH_EVERY_TICKS:
                if paths:
                    self._send(path_message(paths[-1][1], version, tick))
                self._path_version, self._path_sent_tick = version, tick
            self._send(tick_frame(master, version))
        if paced:
            self._pace(tick)
        elif self._announced != "fast":
            self._announce("fast", tick)

    def _announce(self, mode: str, tick: int) -> None:
        """Tell the viewer the pace that holds from this tick on (what its Pause / Real time / Fast did)."""
        self._announced = mode
        if self._watched and self._ready.is_set():
            self._send({"kind": "pace", "mode": mode, "tick": tick})

    def _pace(self, tick: int) -> None:
        """Hold the loop as the viewer asked: at the wall clock's pace, or paused (until a step or a resume)."""
        held = False
        while self.mode == "pause":
            if self._steps > 0:
                self._steps -= 1
                return
            if not held or self._announced != "pause":  # at each tick held at, and to each new request
                self._announce("pause", tick)
                held = True
            self._wake.wait(0.2)
            self._wake.clear()
        if self.mode == "realtime":
            now = time.perf_counter()
            if self._pace_origin is None or self._announced != "realtime":
                self._pace_origin = (now, tick)
                self._announce("realtime", tick)
            start, tick0 = self._pace_origin
            lag = start + (tick - tick0) * self.dt_s - now
            if lag > 0:
                time.sleep(lag)

    def close(self, result: dict[str, Any] | None = None) -> None:
        """Say the run is over (its end reason), close the bus, remove live.json and the secret it made."""
        if self._opener_thread is not None:
            self._opener_thread.join(10)
        if self.open_error is not None:
            print(f"warning: the live bus did not open: {self.open_error}", file=sys.stderr, flush=True)
        if self._ready.is_set():
            try:
                self._send({"kind": "end", **(result or {})})
                time.sleep(0.05)  # let Zenoh flush the last frame
                # the requests' callback goes first, here, not from a Zenoh thread as the interpreter exits
                self._sub.undeclare()
                self._session.close()
                # Zenoh tears the link down on its own threads, which may still touch Python objects: let it
                # finish while the interpreter lives (else the process can abort as it exits)
                time.sleep(CLOSE_SETTLE_S)
            except Exception:  # noqa: BLE001 - closing must not hide the run's outcome
                pass
        for name in (LIVE_FILE_NAME, LIVE_USRPWD_FILE_NAME) + ((SECRET_FILE_NAME,) if self._own_secret else ()):
            try:
                (self.out_dir / name).unlink()
            except FileNotFoundError:
                pass


class LiveViewer:
    """The other end: subscribes to a run's live frames with its secret, sends pacing requests."""

    def __init__(self, bus: LiveBus, secret: bytes, on_message: Callable[[dict[str, Any]], None]) -> None:
        self.bus = bus
        self.on_message = on_message
        self.dropped = 0
        self._opener = Opener(secret, LIVE_FRAMES)
        self._sealer = Sealer(secret, LIVE_CONTROL)
        user, password = zenoh_credentials(secret)
        self._session = open_session(connect=[bus.endpoint], usrpwd=(user, password, None))
        self._sub = self._session.declare_subscriber(bus.frames_key, self._on_frame)
        self._pub = self._session.declare_publisher(bus.control_key)

    def _on_frame(self, sample) -> None:
        try:
            msg = msgpack.unpackb(self._opener.open(bytes(sample.payload.to_bytes())), strict_map_key=False)
        except (Unauthenticated, Replayed, ValueError, msgpack.UnpackException):
            self.dropped += 1
            return
        self.on_message(msg)

    def wait_matched(self, timeout_s: float = 5.0) -> bool:
        """True once the run's publisher hears this viewer's control publisher (the link is up)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            try:
                if self._pub.matching_status.matching:
                    return True
            except Exception:  # noqa: BLE001
                return True
            time.sleep(0.02)
        return False

    def control(self, mode: str | None = None, step: int | None = None) -> None:
        req: dict[str, Any] = {}
        if mode is not None:
            if mode not in MODES:
                raise ValueError(f"mode {mode!r}: use one of {', '.join(MODES)}")
            req["mode"] = mode
        if step:
            req["step"] = int(step)
        self._pub.put(self._sealer.seal(msgpack.packb(req)))

    def close(self) -> None:
        try:
            self._session.close()
        except Exception:  # noqa: BLE001
            pass
