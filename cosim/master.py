"""The 0.1 s co-simulation loop: SUMO and the vehicle FMU in this process, the nodes over a transport.

One tick (DESIGN "One tick"): SUMO steps and gives a snapshot; sensors read
the true state; navigation estimates; control commands; the FMU steps; the
ego is moved in SUMO. Guidance plans once before tick 0 and again when
navigation detects a kidnap (from the estimate to the checkpoints not yet
passed). Events from the scenario: wet road sets mu, a kidnap moves the true
pose (the FMU is re-initialised there, keeping its energy). The run ends at
the goal (control done), with the battery empty and the car stopped, when
the car is lost (a contact of 41 ticks, the seed's rule), or at end_time_s.

Every random source lives in the parts, seeded from the scenario, and floats
cross transports losslessly: the same scenario and seed write the same
log.csv, byte for byte, in-process and over Zenoh.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import json
import math
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from cosim import paths
from cosim.bus.messages import (ControlInput, GridMessage, NodeSetup, PathUpdate, PlanReply, PlanRequest,
                                SensorsInput)
from cosim.bus.node import RUN_NODES
from cosim.bus.transport import InProcessTransport, Transport
from cosim.control import tune_stp, tuning_key
from cosim.errors import CosimError
from cosim.navigation import PathProgress, kidnap_pose, seed_light_colour
from cosim.report.runlog import RunLog
from cosim.scenario import (Scenario, ScenarioError, load_scenario, resolve_map_dir, resolve_net_file,
                            scenario_folder, scenario_to_dict, write_scenario_toml)
from cosim.traffic import SumoBridge
from cosim.vehicle import open_vehicle, resolve_fmu_path
from cosim.world.codes import Code
from cosim.world.grid import OccupancyGrid
from cosim.world.state import VehicleState

DEFAULT_SCENARIO = "campus_lights_stops"
#: the seed aborts a run after this many consecutive ticks of contact ("car lost")
CAR_LOST_CONTACT_TICKS = 41
#: the goal counts as reached when control says done with the true pose this close to the path's end
GOAL_TOLERANCE_M = 2.0
#: a stop sign counts as obeyed when the car was this slow at some tick from STOP_LOOKBACK_S before the zone
STOPPED_MPS = 0.1
STOP_LOOKBACK_S = 10.0
#: the master's own progress along the path (for replanning) is updated every this many ticks
PROGRESS_EVERY = 10
#: ... searched this far ahead of the last progress point (more than PROGRESS_EVERY ticks at top speed)
PROGRESS_WINDOW_M = 20.0
#: parts of a tick, timed: master = the loop's own work (progress, replans, zones, the log row)
COMPONENTS = ("traffic", "sensors", "navigation", "control", "vehicle", "ego", "master")


@dataclass
class RunOptions:
    """How to run a scenario (CLI flags over the scenario's own settings)."""

    transport: str | None = None
    out: Path | None = None
    gui: bool = False
    real_time: bool | None = None
    progress: bool = True
    plots: bool = True
    animation: bool = True
    pattern: str | None = None
    endpoint: str | None = None
    #: called with (master, tick, phase) after SUMO stepped ("traffic") and at the end of each tick ("end");
    #: tests use it to look inside the loop
    tick_observer: Callable[["Master", int, str], None] | None = None
    #: stop after this many ticks (tests, benchmarks); None = the scenario's end conditions only
    max_ticks: int | None = None
    #: tune stp when the scenario says "auto" (else the controller's default); cache the result
    stp_cache: bool = True
    log_flush_every: int = 50
    #: end the run when the car is lost (long contact); benchmarks keep going to measure a fixed length
    stop_when_lost: bool = True


@dataclass
class RunResult:
    out_dir: Path
    summary: dict[str, Any]
    reached_goal: bool
    end_reason: str


# ----------------------------------------------------------------------------- helpers
def _file_digest(h, path: Path | None) -> None:
    if path is None or not Path(path).is_file():
        h.update(b"<none>")
        return
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)


def package_versions() -> dict[str, str]:
    """Versions of what shapes a run's numbers (for the run id and the summary)."""
    from importlib import metadata

    out = {"python": sys.version.split()[0]}
    for dist in ("gnc-cosim", "numpy", "scipy", "fmpy", "eclipse-sumo", "libsumo", "eclipse-zenoh", "msgpack",
                 "numba", "filterpy"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "-"
    return out


def compute_run_id(sc: Scenario, map_dir: Path, net_file: Path | None, fmu_file: Path | None) -> str:
    """Hash of what determines the run's numbers: scenario (transport aside), map, net, FMU, seed, versions."""
    h = hashlib.sha256()
    d = scenario_to_dict(sc)
    d.pop("transport", None)
    d.get("simulation", {}).pop("real_time", None)
    h.update(json.dumps(d, sort_keys=True).encode())
    for name in ("grid.json", "grid.png", "zones.png"):
        _file_digest(h, map_dir / name)
    _file_digest(h, net_file)
    _file_digest(h, fmu_file)
    h.update(str(sc.simulation.seed).encode())
    h.update(json.dumps(package_versions(), sort_keys=True).encode())
    return h.hexdigest()[:16]


def default_out_dir(sc: Scenario) -> Path:
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    paths.RUNS_DIR.mkdir(parents=True, exist_ok=True)
    n = 1
    while True:  # created here, so two runs started in the same second never share a folder
        out = paths.RUNS_DIR / (f"{sc.name}-{stamp}" if n == 1 else f"{sc.name}-{stamp}-{n}")
        try:
            out.mkdir()
            return out
        except FileExistsError:
            n += 1


def mu_at(sc: Scenario, time_s: float) -> float:
    """Road friction at a time: the last wet-road event covering it, else the dry value."""
    mu = sc.events.dry_mu
    for ev in sc.events.wet_road:
        if ev.start_time_s <= time_s < ev.end_time_s:
            mu = ev.mu
    return mu


def tuned_stp(path, sc: Scenario, cache: bool = True) -> tuple[float | None, dict[str, Any]]:
    """stp for the avatar controller: the scenario's number, or tuned (cached by path and scenario) for "auto"."""
    cfg = sc.controller
    if cfg.kind != "avatar":
        return None, {"stp": None, "source": f"not used by {cfg.kind}"}
    if cfg.stp != "auto":
        return float(cfg.stp), {"stp": float(cfg.stp), "source": "scenario"}
    key = tuning_key(path, sc)
    cache_file = paths.RUNS_DIR / ".cache" / "stp" / f"{key}.json"
    if cache and cache_file.is_file():
        try:
            d = json.loads(cache_file.read_text())
            return float(d["stp"]), {**d, "source": "cache"}
        except (ValueError, KeyError):
            pass
    res = tune_stp(path, sc)
    d = {"stp": float(res.stp), "tracking_error_m": float(res.tracking_error_m), "seconds": float(res.seconds)}
    if cache:  # written whole then renamed: parallel runs never read half a file
        import os
        import tempfile

        cache_file.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=cache_file.parent, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(json.dumps(d))
        os.replace(tmp, cache_file)
    return float(res.stp), {**d, "source": "tuned"}


# ----------------------------------------------------------------------------- the loop
class Master:
    """One run: set up every part, loop the ticks, write the outputs. ``run()`` once."""

    def __init__(self, scenario: Scenario, scenario_dir: Path | None, transport: Transport, out_dir: Path,
                 options: RunOptions | None = None) -> None:
        self.sc = scenario
        self.transport = transport
        self.out_dir = Path(out_dir)
        self.opt = options or RunOptions()
        self.dt = float(scenario.simulation.dt_s)
        self.real_time = self.opt.real_time if self.opt.real_time is not None else scenario.simulation.real_time
        #: the scenario file's folder (its relative paths start there); None: the working directory
        self.scenario_dir = Path(scenario_dir) if scenario_dir is not None else None
        self.grid: OccupancyGrid | None = None
        self.bridge = None
        self.vehicle = None
        self.log: RunLog | None = None
        self.state: VehicleState | None = None
        self.estimate = None
        self.readings = None
        self.command = None
        self.snapshot = None
        self.tick = -1
        self.paths: list[tuple[int, Any]] = []
        self.plan_reply: PlanReply | None = None
        self.replans: list[dict[str, Any]] = []
        self.events: list[dict[str, Any]] = []
        self.warnings: list[str] = []
        self.timings = {c: [] for c in COMPONENTS}
        self.end_reason = "running"
        self.error: str | None = None
        self.run_id = ""
        self.stp_info: dict[str, Any] = {}
        self.fmu_file: Path | None = None
        self.energy0 = 0.0
        #: (tick, vehicle footprints, person positions) per tick, kept for the animation when one is wanted
        self._traffic_frames: list | None = [] if self.opt.animation else None
        self.net_file: Path | None = None
        self._route_zones: frozenset[int] = frozenset()
        self._checkpoint_index: list[int] = []
        self._progress: PathProgress | None = None
        self.wall_start = 0.0
        self.setup_wall_s = 0.0
        self.wall_loop_s = 0.0

    # -- set-up ---------------------------------------------------------------
    def _load_world(self) -> None:
        sc = self.sc
        if len(sc.route.checkpoints) < 2:
            raise ScenarioError(f"{sc.name}: route.checkpoints: need a start and a goal "
                                f"(got {len(sc.route.checkpoints)} point(s))")
        self.map_dir = resolve_map_dir(sc, self.scenario_dir)
        try:
            self.grid = OccupancyGrid.load(self.map_dir)
        except (FileNotFoundError, ValueError) as e:
            raise ScenarioError(f"{sc.name}: map {sc.map!r}: {e}") from None
        self.net_file = resolve_net_file(sc, self.scenario_dir)
        self.fmu_file = resolve_fmu_path(sc.vehicle.fmu, sc.vehicle.fmi_version, self.scenario_dir)
        self.run_id = compute_run_id(sc, self.map_dir, self.net_file, self.fmu_file)

    def _node_setup(self, **extra) -> NodeSetup:
        return NodeSetup(scenario=scenario_to_dict(self.sc), grid=self._grid_msg,
                         scenario_dir=str(self.scenario_dir or Path.cwd()),
                         **extra)

    def _set_path(self, tick: int, reply: PlanReply) -> None:
        path = reply.path
        self.paths.append((tick, path))
        self._progress = PathProgress(path, window_m=PROGRESS_WINDOW_M)
        zi = self.grid.zone_at(np.asarray(path.xy, float))
        self._route_zones = frozenset(int(v) for v in np.unique(zi) if v)

    def _plan(self, tick: int, checkpoints_xy: np.ndarray, start_heading: float) -> PlanReply:
        req = PlanRequest(checkpoints_xy=np.asarray(checkpoints_xy, float), start_heading_rad=float(start_heading),
                          end_heading_rad=self.sc.route.end_heading_rad)
        # planning takes longer than a tick: it gets the start-up timeout
        reply = self.transport.step("guidance", tick, req, timeout_s=max(self.sc.transport.node_timeout_s,
                                                                          self.sc.transport.startup_timeout_s))
        for w in reply.warnings:
            self.warnings.append(f"plan at tick {tick}: {w}")
        return reply

    def _checkpoint_indices(self, path, checkpoints: np.ndarray) -> list[int]:
        out = []
        for cp in checkpoints:
            d = np.hypot(path.xy[:, 0] - cp[0], path.xy[:, 1] - cp[1])
            out.append(int(np.argmin(d)))
        return out

    def setup(self) -> None:
        sc = self.sc
        self._load_world()
        self._grid_msg = GridMessage.from_grid(self.grid)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        write_scenario_toml(sc, self.scenario_dir, self.out_dir / "scenario.toml")
        # the bus tells runs apart by run id plus a random suffix: two runs of one scenario are still two runs
        import uuid
        self.bus_run_id = f"{self.run_id}.{uuid.uuid4().hex[:8]}"
        self.transport.open(self.bus_run_id, RUN_NODES)
        self.transport.setup("guidance", self._node_setup())
        cps = np.asarray(sc.route.checkpoints, float)
        self.plan_reply = self._plan(-1, cps, sc.route.start_heading_rad)
        path = self.plan_reply.path
        self._set_path(0, self.plan_reply)
        passed = path.checkpoints_xy if path.checkpoints_xy is not None and len(path.checkpoints_xy) >= 2 else cps
        self._remaining_checkpoints = np.asarray(passed, float)[1:]  # what a replan still has to visit
        self._checkpoint_index = self._checkpoint_indices(path, self._remaining_checkpoints)
        stp, self.stp_info = tuned_stp(path, sc, cache=self.opt.stp_cache)
        x0, y0, th0 = float(path.xy[0, 0]), float(path.xy[0, 1]), float(path.heading[0])
        self._last_est_xy = (x0, y0)
        self.transport.setup("sensors", self._node_setup(path=path))
        self.transport.setup("navigation", self._node_setup(path=path, initial_pose=(x0, y0, th0)))
        self.transport.setup("control", self._node_setup(path=path, stp=stp))
        self.vehicle = open_vehicle(sc.vehicle, x0, y0, th0, scenario_dir=self.scenario_dir)
        self.state = self.vehicle.state
        self.energy0 = float(self.state.energy_J)
        if self.net_file is not None:
            self.bridge = SumoBridge(self.net_file, self.grid, sc, scenario_dir=self.scenario_dir,
                                     out_dir=self.out_dir / "sumo",
                                             gui=self.opt.gui)
            self.bridge.start(path.xy, self.state)
        else:
            self.warnings.append(f"map {sc.map!r} has no SUMO net (sumo_nets/{Path(sc.map).name}/): "
                                 "no traffic, lights follow the seed's cycle")
        self.log = RunLog(self.out_dir / "log.csv", flush_every=self.opt.log_flush_every)

    # -- one tick -------------------------------------------------------------
    def _empty_snapshot(self, t: float):
        from cosim.world.state import TrafficSnapshot
        return TrafficSnapshot(time_s=t)

    def _front_zone(self, st: VehicleState, tick: int) -> tuple[int, int, str]:
        v = self.sc.vehicle
        d = v.front_offset_m
        fx, fy = st.x + d * math.cos(st.theta), st.y + d * math.sin(st.theta)
        r, c = self.grid.world_to_cell(np.array([fx, fy])).tolist()
        if not (0 <= r < self.grid.height and 0 <= c < self.grid.width):
            return 0, int(Code.OFF_ROAD), ""
        code = int(self.grid.codes[r, c])
        zone = int(self.grid.zone_index[r, c]) if self.grid.zone_index is not None else 0
        light = ""
        if code == Code.TRAFFIC_LIGHT:
            light = (self.snapshot.light_states.get(zone) if self.snapshot is not None else None) or ""
            if not light:
                light = seed_light_colour(tick)
        return zone, code, light

    def _replan(self, tick: int) -> None:
        est = self.estimate
        passed = self._progress.index if self._progress else 0
        remaining = [cp for cp, i in zip(self._remaining_checkpoints, self._checkpoint_index) if i > passed]
        if not remaining:
            remaining = [self._remaining_checkpoints[-1]]
        cps = np.vstack([[est.x, est.y], np.asarray(remaining, float)])
        try:
            reply = self._plan(tick, cps, est.theta)
        except CosimError as e:
            self.warnings.append(f"replan at tick {tick} failed ({e}); keeping the old path")
            self.replans.append({"tick": tick, "ok": False, "error": str(e)})
            return
        self._set_path(tick, reply)
        self._last_est_xy = (est.x, est.y)
        self._remaining_checkpoints = np.asarray(remaining, float)
        self._checkpoint_index = self._checkpoint_indices(reply.path, self._remaining_checkpoints)
        upd = PathUpdate(path=reply.path)
        for name in ("sensors", "navigation", "control"):
            self.transport.call(name, "replace_path", upd, tick)
        self.replans.append({"tick": tick, "ok": True, "from_xy": [est.x, est.y], "checkpoints": len(remaining),
                             "distance_m": reply.metrics.get("distance_m")})

    def _tick(self, k: int) -> bool:
        """Run tick k; False when the run is over (end_reason set)."""
        sc, tr, dt = self.sc, self.transport, self.dt
        pc = time.perf_counter
        t = k * dt
        event = ""

        jump = kidnap_pose(sc, k)
        if jump is not None:
            self.state = self.vehicle.relocate(*jump)
            if self.bridge is not None:
                self.bridge.move_ego(self.state)
            event = "kidnap"
            self.events.append({"tick": k, "time_s": t, "event": "kidnap", "to": list(jump)})
        t0 = pc()
        self.snapshot = self.bridge.step() if self.bridge is not None else self._empty_snapshot(t + dt)
        if self._traffic_frames is not None:  # references only (each snapshot is new): the animation draws them
            self._traffic_frames.append((k, self.snapshot.vehicle_footprints, self.snapshot.persons_xy))
        t1 = pc()
        if self.opt.tick_observer is not None:
            self.opt.tick_observer(self, k, "traffic")  # SUMO has stepped; the FMU has not yet
            t1 = pc()  # an observer's own work is no component's
        sensed = self.state  # the true state this tick starts from (what the sensors read); logged with the estimate
        readings = tr.step("sensors", k, SensorsInput(true_state=sensed, snapshot=self.snapshot))
        t2 = pc()
        est = tr.step("navigation", k, readings)
        t3 = pc()
        mu = mu_at(sc, t)
        cmd = tr.step("control", k, ControlInput(time_s=t, estimate=est, flags=readings.flags, v_mps=self.state.v,
                                                 phi_rad=self.state.phi, mu=mu))
        t4 = pc()
        self.state = self.vehicle.step(cmd.v_cmd, cmd.steer_rate_cmd, mu, dt)
        t5 = pc()
        if self.bridge is not None:
            self.bridge.move_ego(self.state)
        t6 = pc()
        self.readings, self.estimate, self.command = readings, est, cmd
        st = sensed
        if self._progress is not None and (k % PROGRESS_EVERY == 0 or est.kidnap_detected):
            # the estimate before this tick's one: a kidnap detection has already moved the estimate
            self._progress.update(self._last_est_xy[0], self._last_est_xy[1])
        self._last_est_xy = (est.x, est.y) if not est.kidnap_detected else self._last_est_xy
        if est.kidnap_detected:
            event = (event + ";" if event else "") + "replan"
            self._replan(k)
        zone, code, light = self._front_zone(st, k)
        if zone not in self._route_zones:
            zone, light = 0, ""  # a zone the path does not pass through (the road beside it) is not the car's
        f = readings.flags
        P = est.covariance
        gps = readings.gps_xy
        # floats as float, flags as 0/1 ints, text as str (RunLog writes floats with repr: lossless)
        nan = math.nan
        self.log.append_row(k, (
            t,
            float(st.x), float(st.y), float(st.theta), float(st.phi), float(st.v), float(st.a), float(st.energy_J),
            float(st.power_W),
            float(est.x), float(est.y), float(est.theta), float(P[0, 0]), float(P[1, 1]), float(P[2, 2]),
            float(est.speed_cap_mps), float(cmd.v_cmd), float(cmd.steer_rate_cmd), float(mu),
            float(gps[0]) if gps is not None else nan, float(gps[1]) if gps is not None else nan,
            float(f.vehicle_ahead_distance_m),
        ), (
            int(bool(cmd.done)), int(gps is not None),
            int(f.red_light), int(f.stop_sign), int(f.person), int(f.crosswalk), int(f.speed_limit),
            int(f.inherent_collision), int(f.proximity_collision), int(f.gps_lost), int(f.energy_empty),
            int(bool(est.kidnap_detected)),
            int(readings.collisions), int(readings.contact_ticks), zone, code,
            len(self.snapshot.vehicle_ids), len(self.snapshot.person_ids), int(f.vehicle_ahead),
        ), (str(cmd.reason), light, event))
        t7 = pc()
        tm = self.timings
        tm["traffic"].append(t1 - t0)
        tm["sensors"].append(t2 - t1)
        tm["navigation"].append(t3 - t2)
        tm["control"].append(t4 - t3)
        tm["vehicle"].append(t5 - t4)
        tm["ego"].append(t6 - t5)
        tm["master"].append(t7 - t6)
        self.tick = k
        if self.opt.tick_observer is not None:
            self.opt.tick_observer(self, k, "end")
        # end conditions
        st = self.state
        if cmd.done:
            end = self.paths[-1][1].xy[-1]
            if math.hypot(st.x - end[0], st.y - end[1]) <= GOAL_TOLERANCE_M:
                self.end_reason = "goal"
            else:
                self.end_reason = "stopped_short_of_goal"
            return False
        if st.energy_J <= 0.0 and abs(st.v) < 1e-6:
            self.end_reason = "energy"
            return False
        if readings.contact_ticks >= CAR_LOST_CONTACT_TICKS and self.opt.stop_when_lost:
            self.end_reason = "car_lost"
            return False
        if (k + 1) * dt >= sc.simulation.end_time_s - 1e-9:
            self.end_reason = "end_time"
            return False
        if self.opt.max_ticks is not None and k + 1 >= self.opt.max_ticks:
            self.end_reason = "max_ticks"
            return False
        return True

    def loop(self) -> None:
        bar = None
        if self.opt.progress:  # how much of the path is behind the car, with sim time and speed-up
            from tqdm import tqdm
            bar = tqdm(total=100, desc=self.sc.name, leave=False, mininterval=0.5,
                       file=sys.stderr, bar_format="{desc}: {percentage:3.0f}% of the path |{bar}|{postfix}")
        start = time.perf_counter()
        try:
            k = 0
            while True:
                go = self._tick(k)
                if bar is not None and (k % 50 == 49 or not go):
                    el = time.perf_counter() - start
                    p = self._progress
                    share = 100.0 * p.index / max(1, len(p.xy) - 1) if p is not None else 0.0
                    if not go and self.end_reason == "goal":
                        share = 100.0
                    bar.set_postfix_str(f"t {(k + 1) * self.dt:.0f} s, {(k + 1) * self.dt / max(el, 1e-9):.0f}x "
                                        "real time", refresh=False)
                    bar.update(share - bar.n)
                if not go:
                    break
                k += 1
                if self.real_time:
                    lag = start + k * self.dt - time.perf_counter()
                    if lag > 0:
                        time.sleep(lag)
        finally:
            self.wall_loop_s = time.perf_counter() - start
            if bar is not None:
                bar.close()

    def _write_paths(self) -> None:
        if self.paths and self.out_dir.is_dir():
            from cosim.report.outputs import write_paths
            write_paths(self.out_dir, self.paths)

    def _write_traffic(self) -> None:
        if self._traffic_frames and self.out_dir.is_dir():
            from cosim.report.outputs import write_traffic
            write_traffic(self.out_dir, self._traffic_frames)

    def close(self) -> None:
        """Release everything (each step guarded: closing must not hide the run's outcome)."""
        for fn in (lambda: self.log and self.log.close(parquet=self.error is None),  # a failed run exits fast
                   self._write_paths,
                   self._write_traffic,
                   lambda: self.transport.close(),
                   lambda: self.bridge and self.bridge.close(),
                   lambda: self.vehicle and self.vehicle.close()):
            try:
                fn()
            except Exception as e:  # noqa: BLE001
                self.warnings.append(f"closing: {e}")

    def run(self) -> RunResult:
        from cosim.report.summary import build_summary, write_summary

        self.wall_start = time.perf_counter()
        try:
            self.setup()
            self.setup_wall_s = time.perf_counter() - self.wall_start
            self.loop()
        except BaseException as e:
            self.error = f"{type(e).__name__}: {e}" if not isinstance(e, KeyboardInterrupt) else "interrupted (Ctrl-C)"
            self.end_reason = "interrupted" if isinstance(e, KeyboardInterrupt) else "error"
            self.close()
            try:
                if self.out_dir.is_dir():
                    write_summary(self.out_dir, build_summary(self))
            except Exception as e2:  # noqa: BLE001 - the original error matters more
                print(f"warning: could not write the partial summary: {e2}", file=sys.stderr)
            raise
        self.close()
        summary = build_summary(self)
        write_summary(self.out_dir, summary)
        return RunResult(self.out_dir, summary, bool(summary["reached_goal"]), self.end_reason)


# ----------------------------------------------------------------------------- entry points
def make_transport(sc: Scenario, scenario_dir: Path | None, opt: RunOptions, out_dir: Path):
    """The transport the scenario (or --transport) asks for, and its child processes (or None)."""
    kind = opt.transport or sc.transport.kind
    if kind == "inprocess":
        return InProcessTransport(), None
    if kind != "zenoh":
        raise CosimError(f"unknown transport {kind!r}: use zenoh or inprocess")
    from cosim.bus.processes import NodeProcesses
    from cosim.bus.zenoh_bus import DEFAULT_PATTERN, ZenohTransport

    tc = sc.transport
    endpoint = opt.endpoint or tc.endpoint
    cfg_file = tc.zenoh_config
    if cfg_file and not Path(cfg_file).is_absolute() and scenario_dir is not None:
        cfg_file = str(Path(scenario_dir) / cfg_file)
    unknown = sorted(set(tc.external_nodes) - set(RUN_NODES))
    if unknown:
        raise ScenarioError(f"transport.external_nodes: unknown node(s) {unknown}; the nodes are "
                            f"{', '.join(RUN_NODES)}")
    children = [n for n in RUN_NODES if n not in tc.external_nodes]
    if not tc.external_nodes and opt.endpoint is None:
        endpoint = _usable_loopback_endpoint(endpoint)
    procs = NodeProcesses(children, endpoint, cfg_file, log_dir=out_dir / "nodes")
    transport = ZenohTransport(endpoint, cfg_file, node_timeout_s=tc.node_timeout_s,
                               startup_timeout_s=tc.startup_timeout_s,
                               pattern=opt.pattern or DEFAULT_PATTERN, supervisor=procs.check,
                               external_nodes=tc.external_nodes)
    return transport, procs


def _usable_loopback_endpoint(endpoint: str) -> str:
    """The endpoint, or a free loopback port when it is a busy loopback port (another run holds it).

    Only for runs whose nodes are all our own children: nobody else needs to know the port.
    """
    import socket

    from cosim.bus.zenoh_bus import free_loopback_endpoint

    proto, _, addr = endpoint.partition("/")
    host, _, port = addr.rpartition(":")
    if proto != "tcp" or host not in ("127.0.0.1", "localhost") or not port.isdigit():
        return endpoint
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # a port left in TIME_WAIT is free to Zenoh too
        try:
            s.bind(("127.0.0.1", int(port)))
            return endpoint
        except OSError:
            free = free_loopback_endpoint()
            print(f"note: {endpoint} is in use (another run?); this run's nodes use {free}", file=sys.stderr)
            return free


def run_scenario(sc: Scenario, scenario_dir: Path | None, options: RunOptions | None = None) -> RunResult:
    """Run a loaded scenario end to end and write its outputs; raises CosimError subclasses on failure.

    ``scenario_dir``: the scenario file's folder, where its relative paths start (None: the working directory).
    """
    opt = options or RunOptions()
    out_dir = Path(opt.out) if opt.out else default_out_dir(sc)
    out_dir.mkdir(parents=True, exist_ok=True)
    if opt.transport:
        sc = dataclasses.replace(sc, transport=dataclasses.replace(sc.transport, kind=opt.transport))
    if opt.real_time is not None:
        sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, real_time=opt.real_time))
    transport, procs = make_transport(sc, scenario_dir, opt, out_dir)
    old_term = None
    try:
        if procs is not None:
            procs.start()
            # a SIGTERM to the master stops the children too (via the finally below); only the main thread
            # may set it (a sweep's engine runs a run in a worker thread, and stops its processes itself)
            if threading.current_thread() is threading.main_thread():
                old_term = signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
        master = Master(sc, scenario_dir, transport, out_dir, opt)
        result = master.run()
    finally:
        if procs is not None:
            procs.stop()
            if old_term is not None:
                signal.signal(signal.SIGTERM, old_term)
    if opt.plots or opt.animation:
        from cosim.report.outputs import write_figures

        problems = write_figures(out_dir, plots=opt.plots, animation=opt.animation)
        if problems:
            result.summary.setdefault("report_problems", []).extend(problems)
            from cosim.report.summary import write_summary
            write_summary(out_dir, result.summary)
    return result


def run_command(scenario, transport=None, out=None, gui=False, real_time=False, progress=True,
                plots=True, animation=True) -> None:
    """`cosim run`: load, run, print where the outputs are and the key figures; non-zero exit on failure."""
    scenario = scenario or DEFAULT_SCENARIO
    sc = load_scenario(scenario)
    opt = RunOptions(transport=transport, out=out, gui=gui, real_time=True if real_time else None,
                     progress=progress, plots=plots, animation=animation)
    if opt.out is None:
        opt.out = default_out_dir(sc)
    try:
        result = run_scenario(sc, scenario_folder(scenario), opt)
    except KeyboardInterrupt:
        print(f"interrupted: the run stopped; its log so far is in {opt.out}", file=sys.stderr, flush=True)
        raise
    except CosimError:
        if (Path(opt.out) / "log.csv").is_file():
            print(f"the run's log so far is in {opt.out}", file=sys.stderr, flush=True)
        raise
    s = result.summary
    print(f"run {s['run_id']} ({s['transport']}): {result.end_reason}; "
          f"{s['sim_time_s']:.1f} s simulated in {s['wall_time_s']:.1f} s ({s['real_time_factor']:.0f}x real time), "
          f"{s['distance_driven_m']:.1f} m driven, cross-track error rms {s['cross_track_error_rms_m']:.2f} m, "
          f"collisions {s['collisions']}, red lights run {s['red_lights_run']}")
    if not result.reached_goal:
        print(f"the car did NOT reach the goal ({result.end_reason})")
    print(f"outputs: {result.out_dir}")
