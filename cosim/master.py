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
import sys
import time
import uuid
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from cosim import paths
from cosim.bus.launch import make_transport, remove_run_secrets
from cosim.bus.messages import (ControlInput, GridFiles, GridMessage, NodeSetup, PathUpdate, PlanReply, PlanRequest,
                                SensorsInput)
from cosim.bus.node import RUN_NODES
from cosim.bus.transport import Transport
from cosim.errors import CosimError, Interrupted
from cosim.lane_cache import cached_lane_network
from cosim.guidance.planner import wants_lanes
from cosim.navigation import PathProgress, SensorReadings, kidnap_pose
from cosim.node_inputs import REMOTE_PLAN_MARGIN_M, REMOTE_SENSE_MARGIN_M, NodeInputs
from cosim.report.outcome import write_outcome_report
from cosim.report.outputs import write_figures
from cosim.report.run_files import write_paths, write_traffic
from cosim.report.run_record import RunRecord
from cosim.report.scenario_check import resolve_scenario_route
from cosim.report.runlog import RunLog
from cosim.report.summary import build_summary, write_summary
from cosim.run_guard import lock_run_folder, stop_on_signals
from cosim.run_identity import compute_run_id, package_versions
from cosim.scenario import (Scenario, ScenarioError, resolve_map_dir, resolve_net_file, scenario_to_dict,
                            write_scenario_toml)
from cosim.stp_cache import tuned_stp
from cosim.tick_rules import EndRules, TickRecord, WaitWatch, front_zone, log_row, mu_at
from cosim.traffic import SumoBridge
from cosim.vehicle import open_vehicle, resolve_fmu_path
from cosim.vehicle.fmu import sweep_stale_unzip_dirs
from cosim.world.grid import OccupancyGrid, shared_grid
from cosim.world.sumo_material import SumoMaterial, load_sumo_material
from cosim.world.state import ControlCommand, Estimate, ReferencePath, TrafficSnapshot, VehicleState

DEFAULT_SCENARIO = "campus_lights_stops"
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
    #: keep traffic.npz (other vehicles, persons, light colours per tick) without an animation too, for a
    #: replay (the studio's runs); None = only with the animation
    keep_traffic: bool | None = None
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
    #: report.md's figures (report.outcome.Outcome), None when it could not be written
    outcome: Any = None


class StageClock:
    """Wall time of each stage of one tick, in COMPONENTS order (a lap per stage)."""

    __slots__ = ("marks",)

    def __init__(self) -> None:
        self.marks = [time.perf_counter()]

    def lap(self) -> None:
        """The stage in progress ends now; the next one starts."""
        self.marks.append(time.perf_counter())

    def restart(self) -> None:
        """The next stage starts now: the time since the last lap was nobody's (a tick observer's own work)."""
        self.marks[-1] = time.perf_counter()

    def add_to(self, timings: dict[str, list[float]]) -> None:
        """Append each stage's seconds to its component's list."""
        m = self.marks
        for i, name in enumerate(COMPONENTS):
            timings[name].append(m[i + 1] - m[i])


# ----------------------------------------------------------------------------- helpers
def default_out_dir(sc: Scenario) -> Path:
    """A new, empty folder for a run's outputs: runs/<scenario>-<UTC time>[-n]."""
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


# ----------------------------------------------------------------------------- the loop
class Master:
    """One run: set up every part, loop the ticks, write the outputs. ``run()`` once.

    What the summary needs is kept in ``record`` (report.run_record.RunRecord);
    the attributes here are the loop's own working state.
    """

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
        self.record = RunRecord(scenario=scenario, out_dir=self.out_dir, dt_s=self.dt, versions=package_versions(),
                                timings={c: [] for c in COMPONENTS})
        self.end_rules = EndRules(dt_s=self.dt, end_time_s=scenario.simulation.end_time_s,
                                  stop_when_lost=self.opt.stop_when_lost, max_ticks=self.opt.max_ticks)
        self._waits = WaitWatch(self.dt)
        # the world (set up by _load_world)
        self.map_dir: Path | None = None
        self.grid: OccupancyGrid | None = None
        self.net_file: Path | None = None
        self.fmu_file: Path | None = None
        self._lanes = None  # the net's LaneNetwork when resolving the route needed it already
        #: SUMO's load of the net in a thread while guidance works (Zenoh; see _load_sumo_while_guidance_works)
        self._sumo_loader: ThreadPoolExecutor | None = None
        self._sumo_loading: Future | None = None
        #: what each node gets of the map and the lanes (set up once the world is loaded)
        self.node_inputs: NodeInputs | None = None
        #: the map's own SUMO route and additional files (`cosim import sumocfg`), loaded on top of the scenario's
        self.sumo_material: SumoMaterial | None = None
        # the parts in this process
        self.bridge: SumoBridge | None = None
        self.vehicle = None
        self.log: RunLog | None = None
        # what the loop carries from tick to tick
        self.state: VehicleState | None = None
        self.snapshot: TrafficSnapshot | None = None
        self.tick = -1
        #: what the last tick saw and decided (tick observers read it)
        self.last_tick: TickRecord | None = None
        #: (tick, vehicle footprints, person positions, light states) per tick, kept for the animation or a
        #: replay when one is wanted
        keep = self.opt.animation if self.opt.keep_traffic is None else self.opt.keep_traffic
        self._traffic_frames: list | None = [] if keep else None
        # the path in force, and what a replan still has to visit
        self._route_zones: frozenset[int] = frozenset()
        self._remaining_checkpoints = np.zeros((0, 2))
        self._checkpoint_index: list[int] = []
        self._progress: PathProgress | None = None
        self._last_est_xy: tuple[float, float] = (0.0, 0.0)

    # -- set-up ---------------------------------------------------------------
    def _load_world(self) -> None:
        sc = self.sc
        if len(sc.route.checkpoints) < 2:
            raise ScenarioError(f"{sc.name}: route.checkpoints: need a start and a goal "
                                f"(got {len(sc.route.checkpoints)} point(s))")
        self.map_dir = resolve_map_dir(sc, self.scenario_dir)
        try:
            self.grid = shared_grid(self.map_dir)
        except (FileNotFoundError, ValueError) as e:
            raise ScenarioError(f"{sc.name}: map {sc.map!r}: {e}") from None
        self.net_file = resolve_net_file(sc, self.scenario_dir)
        self.fmu_file = resolve_fmu_path(sc.vehicle.fmu, sc.vehicle.fmi_version, self.scenario_dir)
        if not sc.route.resolved:  # lat/lon, lane positions, headings from the lanes: world metres from here on
            self._lanes = cached_lane_network(self.net_file) if self.net_file is not None else None
            sc = self.sc = self.record.scenario = resolve_scenario_route(sc, self.scenario_dir, grid=self.grid,
                                                                         lanes=self._lanes)
        self.sumo_material = load_sumo_material(self.net_file)
        self.record.run_id = compute_run_id(sc, self.map_dir, self.net_file, self.fmu_file, self.record.versions,
                                            self.sumo_material.files if self.sumo_material is not None else ())

    def _node_setup(self, grid: GridMessage | GridFiles | None = None, **extra) -> NodeSetup:
        return NodeSetup(scenario=scenario_to_dict(self.sc), grid=grid,
                         scenario_dir=str(self.scenario_dir or Path.cwd()), **extra)

    def _set_path(self, tick: int, reply: PlanReply) -> None:
        path = reply.path
        self.record.paths.append((tick, path))
        self._progress = PathProgress(path, window_m=PROGRESS_WINDOW_M)
        zi = self.grid.zone_at(np.asarray(path.xy, float))
        self._route_zones = frozenset(int(v) for v in np.unique(zi) if v)

    def _plan(self, tick: int, checkpoints_xy: np.ndarray, start_heading: float,
              blocked_lane_ids: list[str] | None = None, setup: NodeSetup | None = None) -> PlanReply:
        """A plan of the guidance node; with ``setup``, the node's set-up goes first (the first plan: over Zenoh
        both are sent at once and SUMO loads its net while the node sets up and plans)."""
        req = PlanRequest(checkpoints_xy=np.asarray(checkpoints_xy, float), start_heading_rad=float(start_heading),
                          end_heading_rad=self.sc.route.end_heading_rad, blocked_lane_ids=list(blocked_lane_ids or []))
        # planning takes longer than a tick: it gets the start-up timeout
        timeout_s = max(self.sc.transport.node_timeout_s, self.sc.transport.startup_timeout_s)
        if setup is None:
            reply = self.transport.step("guidance", tick, req, timeout_s=timeout_s)
        else:
            _, reply = self.transport.setup_and_step("guidance", setup, tick, req, timeout_s=timeout_s,
                                                     while_node_works=self._load_sumo_while_guidance_works)
        for w in reply.warnings:
            self.record.warnings.append(f"plan at tick {tick}: {w}")
        return reply

    def _load_sumo_while_guidance_works(self) -> None:
        """Over Zenoh, SUMO loads its net (seconds on a big one) in a thread while the guidance node sets up and
        plans in its own process (libsumo holds the GIL while it loads: both of the node's requests are sent
        before, and the master only waits for them meanwhile). In process, SUMO loads when the bridge starts."""
        if self.bridge is None or self.transport.kind != "zenoh" or self.opt.gui:
            return
        self._sumo_loader = ThreadPoolExecutor(1, thread_name_prefix="sumo-load")
        self._sumo_loading = self._sumo_loader.submit(self.bridge.load)

    def _wait_for_sumo(self) -> None:
        """The SUMO load started by :meth:`_load_sumo_while_guidance_works` is over (its error, if any, raised)."""
        loading, self._sumo_loading = self._sumo_loading, None
        if self._sumo_loader is not None:
            self._sumo_loader.shutdown(wait=True)
            self._sumo_loader = None
        if loading is not None:
            loading.result()

    def _widen_guidance_window(self, tick: int, cps: np.ndarray) -> None:
        """A guidance node elsewhere holds a window of the map: send it the window a replan needs, else the
        plan is off its map."""
        grid = self.node_inputs.guidance_window_for_replan(cps)
        if grid is not None:
            self.transport.call("guidance", "replace_grid", grid, tick)

    def _checkpoint_indices(self, path: ReferencePath, checkpoints: np.ndarray) -> list[int]:
        out = []
        for cp in checkpoints:
            d = np.hypot(path.xy[:, 0] - cp[0], path.xy[:, 1] - cp[1])
            out.append(int(np.argmin(d)))
        return out

    def setup(self) -> None:
        self._load_world()
        sc, rec = self.sc, self.record  # the scenario with its route resolved
        self.out_dir.mkdir(parents=True, exist_ok=True)
        write_scenario_toml(sc, self.scenario_dir, self.out_dir / "scenario.toml")
        # the net's car lanes: guidance plans on them (lanes mode), the summary measures the lane offset
        rec.lanes = self._lanes if self._lanes is not None else (
            cached_lane_network(self.net_file) if self.net_file is not None else None)
        if self.net_file is not None:
            self.bridge = SumoBridge(self.net_file, self.grid, sc, scenario_dir=self.scenario_dir,
                                     out_dir=self.out_dir / "sumo", gui=self.opt.gui, lanes=rec.lanes,
                                     extra_sumo_args=tuple(self.sumo_material.sumo_args() if self.sumo_material
                                                           else ()))
            self.bridge.import_api()
        # the bus tells runs apart by run id plus a random suffix: two runs of one scenario are still two runs
        rec.bus_run_id = f"{rec.run_id}.{uuid.uuid4().hex[:8]}"
        # guidance plans first: the other nodes may still be starting while it does (and while SUMO loads)
        self.transport.open(rec.bus_run_id, RUN_NODES, first=("guidance",))
        inputs = self.node_inputs = NodeInputs(
            self.grid, self.map_dir, self.net_file, rec.lanes, frozenset(sc.transport.external_nodes),
            in_process=self.transport.kind != "zenoh")
        cps = np.asarray(sc.route.checkpoints, float)
        guidance = self._node_setup(inputs.grid_for("guidance", cps, REMOTE_PLAN_MARGIN_M),
                                    lanes=inputs.lanes_for_guidance() if wants_lanes(sc.planner) else None)
        plan = self._plan(-1, cps, sc.route.start_heading_rad, setup=guidance)
        rec.plan_metrics = plan.metrics
        path = plan.path
        self._set_path(0, plan)
        passed = path.checkpoints_xy if path.checkpoints_xy is not None and len(path.checkpoints_xy) >= 2 else cps
        self._remaining_checkpoints = np.asarray(passed, float)[1:]  # what a replan still has to visit
        self._checkpoint_index = self._checkpoint_indices(path, self._remaining_checkpoints)
        stp, rec.stp = tuned_stp(path, sc, cache=self.opt.stp_cache)
        x0, y0, th0 = float(path.xy[0, 0]), float(path.xy[0, 1]), float(path.heading[0])
        self._last_est_xy = (x0, y0)
        # over Zenoh the three set up side by side, while the master opens the FMU and starts the traffic
        self.transport.setup_many({
            "sensors": self._node_setup(inputs.grid_for("sensors", path.xy, REMOTE_SENSE_MARGIN_M), path=path),
            "navigation": self._node_setup(path=path, initial_pose=(x0, y0, th0)),
            "control": self._node_setup(path=path, stp=stp)},
            while_nodes_work=lambda: self._start_vehicle_and_traffic(path, (x0, y0, th0), plan.route_edges))
        self.log = RunLog(self.out_dir / "log.csv", flush_every=self.opt.log_flush_every)

    def _start_vehicle_and_traffic(self, path: ReferencePath, start_pose: tuple[float, float, float],
                                   route_edges: list[str]) -> None:
        """The FMU at the path's start, then SUMO's demand and the ego (over Zenoh SUMO has loaded its net
        while guidance planned)."""
        sc, rec = self.sc, self.record
        x0, y0, th0 = start_pose
        self.vehicle = open_vehicle(sc.vehicle, x0, y0, th0, scenario_dir=self.scenario_dir)
        self.state = self.vehicle.state
        rec.initial_energy_J = float(self.state.energy_J)
        if self.bridge is not None:
            self._wait_for_sumo()
            self.bridge.start(path.xy, self.state, route_edges=route_edges)
        else:
            rec.warnings.append(f"map {sc.map!r} has no SUMO net (sumo_nets/{Path(sc.map).name}/): "
                                "no traffic, lights follow the seed's cycle")

    # -- one tick -------------------------------------------------------------
    def _tick(self, k: int) -> bool:
        """Run tick k in DESIGN's order ("One tick"); False when the run is over (end_reason set)."""
        t = k * self.dt
        self.transport.check_alive()  # every node, every tick: a dead one (even one rarely asked) ends the run
        event = self._kidnap(k, t)
        clock = StageClock()
        self.snapshot = self._step_traffic(k, t)                                # 1. traffic
        clock.lap()
        if self.opt.tick_observer is not None:
            self.opt.tick_observer(self, k, "traffic")  # SUMO has stepped; the FMU has not yet
            clock.restart()
        sensed = self.state  # the true state this tick starts from (what the sensors read); logged with the estimate
        readings = self.transport.step("sensors", k, SensorsInput(true_state=sensed, snapshot=self.snapshot))  # 2.
        clock.lap()
        est = self.transport.step("navigation", k, readings)                    # 3. navigation
        clock.lap()
        mu = mu_at(self.sc, t)
        cmd = self._control(k, t, est, readings, mu)                            # 4. control
        clock.lap()
        self.state = self.vehicle.step(cmd.v_cmd, cmd.steer_rate_cmd, mu, self.dt)  # 5. vehicle
        clock.lap()
        if self.bridge is not None:                                             # 6. the ego in SUMO
            self.bridge.move_ego(self.state)
        clock.lap()
        if self._follow_path(k, est):  # the master's own work: progress along the path, a replan on a kidnap
            event = (event + ";" if event else "") + "replan"
        front = front_zone(self.grid, sensed, self.sc.vehicle.front_offset_m, self._route_zones,
                           self.snapshot.light_states, k)
        self.last_tick = TickRecord(k, t, sensed, readings, est, cmd, mu, front,
                                    len(self.snapshot.vehicle_ids), len(self.snapshot.person_ids), event)
        self.log.append(log_row(self.last_tick))
        if readings.contact_ticks == 1:  # a contact episode starts
            self.record.contacts.append({"tick": k, "time_s": t, "kind": readings.contact_kind or "road_edge",
                                         "other_id": readings.contact_other_id, "x_m": float(sensed.x),
                                         "y_m": float(sensed.y), "speed_mps": float(sensed.v)})
        clock.lap()
        clock.add_to(self.record.timings)
        self.tick = k
        if self.opt.tick_observer is not None:
            self.opt.tick_observer(self, k, "end")
        end = self.end_rules.end_reason(k, cmd.done, self.state, self.record.paths[-1][1].xy[-1],
                                        readings.contact_ticks)
        blocked = self._waits.update(float(sensed.v), cmd.reason, self.snapshot.ego_leader_id)
        if blocked is not None:  # standing behind a leader that does not move (issue 12: no deadlock)
            self.record.events.append({"tick": k, "time_s": t, "event": blocked[0], "leader": blocked[1]})
            self.record.warnings.append(f"blocked at tick {k}: standing behind {blocked[1]}, which does not move"
                                        + (" (the run ends)" if blocked[0] == "blocked_end" else ""))
            if blocked[0] == "blocked_end" and end is None:
                end = "blocked"
            elif blocked[0] == "blocked" and end is None:
                self._pass(k, t, est, blocked[1])
        if end is not None:
            self.record.end_reason = end
            return False
        return True

    def _kidnap(self, k: int, t: float) -> str:
        """Apply the scenario's kidnap at tick k, if any (the true pose jumps); the log's event text."""
        jump = kidnap_pose(self.sc, k)
        if jump is None:
            return ""
        self.state = self.vehicle.relocate(*jump)
        if self.bridge is not None:
            self.bridge.move_ego(self.state)
        self.record.events.append({"tick": k, "time_s": t, "event": "kidnap", "to": list(jump)})
        return "kidnap"

    def _step_traffic(self, k: int, t: float) -> TrafficSnapshot:
        """SUMO steps to the end of the tick (an empty snapshot without a net); kept for the animation."""
        snapshot = self.bridge.step() if self.bridge is not None else TrafficSnapshot(time_s=t + self.dt)
        if self._traffic_frames is not None:  # references only (each snapshot is new): the animation draws them
            self._traffic_frames.append((k, snapshot.vehicle_footprints, snapshot.persons_xy, snapshot.light_states))
        return snapshot

    def _control(self, k: int, t: float, est: Estimate, readings: SensorReadings, mu: float) -> ControlCommand:
        return self.transport.step("control", k, ControlInput(time_s=t, estimate=est, flags=readings.flags,
                                                              v_mps=self.state.v, phi_rad=self.state.phi, mu=mu))

    def _follow_path(self, k: int, est: Estimate) -> bool:
        """Progress along the path from the estimate; replan when navigation detected a kidnap (True then)."""
        if self._progress is not None and (k % PROGRESS_EVERY == 0 or est.kidnap_detected):
            # the estimate before this tick's one: a kidnap detection has already moved the estimate
            self._progress.update(self._last_est_xy[0], self._last_est_xy[1])
        if not est.kidnap_detected:
            self._last_est_xy = (est.x, est.y)
            return False
        self._replan(k, est)
        return True

    def _pass(self, k: int, t: float, est: Estimate, leader_id: str) -> None:
        """Behind a leader that does not move: replan out of its lane where SUMO allows a change to a
        neighbouring lane of its edge (the lanes planner changes lane at once); else the car keeps waiting."""
        if self.bridge is None:
            return
        lane, neighbours = self.bridge.lane_to_pass(leader_id)
        if not neighbours:
            return
        self.record.events.append({"tick": k, "time_s": t, "event": "pass", "leader": leader_id, "lane": lane,
                                   "to_lanes": neighbours})
        self._replan(k, est, blocked_lane_ids=[lane])

    def _replan(self, tick: int, est: Estimate, blocked_lane_ids: list[str] | None = None) -> None:
        """A new path from the estimate through the checkpoints not yet passed, sent to the nodes that follow it
        (``blocked_lane_ids``: lanes the new path leaves at once, see :meth:`_pass`)."""
        rec = self.record
        passed = self._progress.index if self._progress else 0
        remaining = [cp for cp, i in zip(self._remaining_checkpoints, self._checkpoint_index) if i > passed]
        if not remaining:
            remaining = [self._remaining_checkpoints[-1]]
        cps = np.vstack([[est.x, est.y], np.asarray(remaining, float)])
        try:
            self._widen_guidance_window(tick, cps)
            reply = self._plan(tick, cps, est.theta, blocked_lane_ids or [])
        except CosimError as e:
            self.transport.check_alive()  # a guidance node that died is the run's failure, not a failed replan
            rec.warnings.append(f"replan at tick {tick} failed ({e}); keeping the old path")
            rec.replans.append({"tick": tick, "ok": False, "error": str(e)})
            return
        self._set_path(tick, reply)
        self._last_est_xy = (est.x, est.y)
        self._remaining_checkpoints = np.asarray(remaining, float)
        self._checkpoint_index = self._checkpoint_indices(reply.path, self._remaining_checkpoints)
        if self.bridge is not None and reply.route_edges:
            self.bridge.replace_ego_route(reply.route_edges)
        upd = PathUpdate(path=reply.path)
        for name in ("sensors", "navigation", "control"):
            self.transport.call(name, "replace_path", upd, tick)
        rec.replans.append({"tick": tick, "ok": True, "from_xy": [est.x, est.y], "checkpoints": len(remaining),
                            "distance_m": reply.metrics.get("distance_m")})

    # -- the run --------------------------------------------------------------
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
                    if not go and self.record.end_reason == "goal":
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
            self.record.loop_wall_s = time.perf_counter() - start
            if bar is not None:
                bar.close()

    def _write_paths(self) -> None:
        if self.record.paths and self.out_dir.is_dir():
            write_paths(self.out_dir, self.record.paths)

    def _write_traffic(self) -> None:
        if self._traffic_frames and self.out_dir.is_dir():
            write_traffic(self.out_dir, self._traffic_frames)

    def close(self) -> None:
        """Release everything (each step guarded: closing must not hide the run's outcome)."""
        for fn in (lambda: self.log and self.log.close(parquet=False),  # the CSV first: nothing is lost after it
                   self._write_paths,
                   self._write_traffic,
                   lambda: self.transport.close(),
                   self._wait_for_sumo,  # a load still running ends before SUMO is closed
                   lambda: self.bridge and self.bridge.close(),  # SUMO's net freed before the reports load theirs
                   lambda: self.vehicle and self.vehicle.close(),
                   # a failed run exits fast
                   lambda: self.log and self.record.error is None and self.log.write_parquet()):
            try:
                fn()
            except Exception as e:  # noqa: BLE001
                self.record.warnings.append(f"closing: {e}")

    def _finish_record(self) -> RunRecord:
        """The record with what is known only at the end: the last true state, the transport's figures."""
        rec = self.record
        rec.final_state = self.state
        rec.transport_kind = self.transport.kind
        rec.transport_detail = self.transport.describe()
        rec.bus_counters = self.transport.counters.to_json()
        return rec

    def run(self) -> RunResult:
        rec = self.record
        wall_start = time.perf_counter()
        try:
            self.setup()
            rec.setup_wall_s = time.perf_counter() - wall_start
            self.loop()
        except BaseException as e:
            if isinstance(e, KeyboardInterrupt):
                rec.error = e.describe() if isinstance(e, Interrupted) else "interrupted (Ctrl-C, SIGINT)"
            else:
                rec.error = f"{type(e).__name__}: {e}"
            rec.end_reason = "interrupted" if isinstance(e, KeyboardInterrupt) else "error"
            self.close()
            try:
                if self.out_dir.is_dir():
                    write_summary(self.out_dir, build_summary(self._finish_record()))
                    if (self.out_dir / "log.csv").is_file():
                        write_outcome_report(self.out_dir)  # what the partial run did, as for a whole one
            except Exception as e2:  # noqa: BLE001 - the original error matters more
                print(f"warning: could not write the partial summary: {e2}", file=sys.stderr)
            raise
        self.close()
        summary = build_summary(self._finish_record())
        write_summary(self.out_dir, summary)
        return RunResult(self.out_dir, summary, bool(summary["reached_goal"]), rec.end_reason)


# ----------------------------------------------------------------------------- entry point
def run_scenario(sc: Scenario, scenario_dir: Path | None, options: RunOptions | None = None) -> RunResult:
    """Run a loaded scenario end to end and write its outputs; raises CosimError subclasses on failure.

    ``scenario_dir``: the scenario file's folder, where its relative paths start (None: the working directory).
    """
    opt = options or RunOptions()
    out_dir = Path(opt.out) if opt.out else default_out_dir(sc)
    lock = lock_run_folder(out_dir)  # before anything is written there: a second run with this --out is refused
    try:
        sweep_stale_unzip_dirs()  # unpacked FMUs of masters that were killed (SIGKILL leaves them)
        with stop_on_signals():  # SIGTERM like Ctrl-C: the parts close, the summary and paths are written
            return _run_locked(sc, scenario_dir, opt, out_dir)
    finally:
        lock.close()


def _run_locked(sc: Scenario, scenario_dir: Path | None, opt: RunOptions, out_dir: Path) -> RunResult:
    if opt.transport:
        sc = dataclasses.replace(sc, transport=dataclasses.replace(sc.transport, kind=opt.transport))
    if opt.real_time is not None:
        sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, real_time=opt.real_time))
    transport, procs = make_transport(sc, scenario_dir, out_dir, endpoint=opt.endpoint, pattern=opt.pattern)
    try:  # the transport starts the child nodes once it listens; they stop here, whatever happened
        master = Master(sc, scenario_dir, transport, out_dir, opt)
        result = master.run()
    finally:
        if procs is not None:
            procs.stop()
            remove_run_secrets(out_dir)
    try:  # report.md: what the time went to, contacts, lights, stop signs, energy per km (from the files)
        result.outcome = write_outcome_report(out_dir)[1]
    except Exception as e:  # noqa: BLE001 - the report must not lose the run; the problem is reported
        result.summary.setdefault("report_problems", []).append(f"report.md: {type(e).__name__}: {e}")
    if opt.plots or opt.animation:
        problems = write_figures(out_dir, plots=opt.plots, animation=opt.animation)
        if problems:
            result.summary.setdefault("report_problems", []).extend(problems)
    if result.summary.get("report_problems"):
        write_summary(out_dir, result.summary)
    return result
