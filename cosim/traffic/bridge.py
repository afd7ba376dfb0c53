"""The SUMO bridge (libsumo; TraCI + sumo-gui for ``--gui``): one SUMO per process, stepped in lock step.

Each tick: scripted pedestrians are moved into place, SUMO advances one dt, and a
:class:`~cosim.world.state.TrafficSnapshot` is built from subscriptions (no per-call getters on the
hot path): the colour of every grid light zone, persons, and every other vehicle's footprint and
speed. The ego car is a SUMO vehicle on a route along the planned path, moved to the FMU pose each
tick (``moveToXY`` keepRoute=2 with its real speed), so SUMO traffic follows it, yields to it at
junctions and sees it at lights; off the network it stays in SUMO (remote-controlled, off-road).

Angles: SUMO's are degrees clockwise from north; ours radians CCW from east:
``theta = pi/2 - radians(angle)``. SUMO positions a vehicle by its front bumper centre; ours is the
rear axle, ``wheelbase + front overhang`` behind it.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from cosim.errors import CosimError, MissingPartError, missing_package
from cosim.scenario import Scenario
from cosim.traffic.demand import CrossingWalk, PoissonArrivals, ScriptedPedestrian, crossing_walks
from cosim.world.codes import Code
from cosim.world.grid import OccupancyGrid
from cosim.world.state import TrafficSnapshot, VehicleState, wrap_angle
from cosim.world.net_lanes import LaneMatcher, largest_component_edges, read_net
from cosim.world.sumo_tools import sumo_binary

EGO_ID = "ego"
EGO_TYPE = "ego"
TRAFFIC_TYPE = "traffic"
SCRIPTED_PREFIX = "scripted_"
#: a scripted walker is also a tiny SUMO vehicle ("shadow") on the car lane it stands on
SHADOW_TYPE = "scripted_person_shadow"
SHADOW_SUFFIX = "_shadow"
SHADOW_MATCH_M = 2.0
#: the ego is mapped onto a lane only this close to it; farther it is off-road (no phantom on a far lane)
EGO_MATCH_M = 4.0
#: below this share of car lanes on drivable grid cells, grid and net are from different maps
MIN_LANES_ON_GRID_ROAD = 0.3
#: SUMO's marker for "no value" (e.g. a vehicle that is teleporting)
_INVALID = -1073741824.0

#: SUMO link state letter -> our light colour ('g' go, 'y' amber, 'r' stop)
LIGHT_COLOUR = {"G": "g", "g": "g", "y": "y", "Y": "y", "u": "r", "r": "r", "R": "r", "s": "r",
                "o": "y", "O": "g"}


class SumoError(CosimError):
    """SUMO refused something (a bad net, route file, or a second SUMO in this process)."""


def sumo_angle_to_heading(angle_deg):
    """SUMO angle (deg, clockwise from north) -> heading (rad, CCW from east, wrapped)."""
    return wrap_angle(np.pi / 2 - np.radians(angle_deg))


def heading_to_sumo_angle(theta_rad: float) -> float:
    return float(np.mod(90.0 - math.degrees(theta_rad), 360.0))


def footprints_from_front(front_xy: np.ndarray, heading_rad: np.ndarray, length_m: np.ndarray,
                          width_m: np.ndarray) -> np.ndarray:
    """(V, 4, 2) corners of rectangles given their front-centre point: front-left, front-right, rear-right, rear-left."""
    front_xy = np.asarray(front_xy, float).reshape(-1, 2)
    c, s = np.cos(heading_rad), np.sin(heading_rad)
    fwd = np.stack([c, s], axis=-1)
    left = np.stack([-s, c], axis=-1)
    hw = (0.5 * np.asarray(width_m, float))[:, None]
    ln = np.asarray(length_m, float)[:, None]
    fl = front_xy + hw * left
    fr = front_xy - hw * left
    rr = fr - ln * fwd
    rl = fl - ln * fwd
    return np.stack([fl, fr, rr, rl], axis=1)


def _tc(api):
    return api.constants


def require_display() -> None:
    """Raise MissingPartError unless sumo-gui can open a window (a display, and sumo-gui installed).

    `cosim run --gui` calls it before any work, so a run never plans and tunes only to fail at SUMO's start.
    """
    if os.name != "nt" and not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise MissingPartError("--gui needs a display (DISPLAY is not set): run without --gui, on a desktop, "
                               "with X forwarding (ssh -X), or under a virtual display (xvfb-run cosim run --gui)")
    display = os.environ.get("DISPLAY", "")
    if os.name != "nt" and display and not os.environ.get("WAYLAND_DISPLAY") and not x_display_answers(display):
        # else sumo-gui fails to open it and TraCI retries for a minute before saying only "could not connect"
        raise MissingPartError(f"--gui: the X display DISPLAY={display} does not answer (no X server there; "
                               "a stale DISPLAY from an old session?): run without --gui, or set DISPLAY to a "
                               "running X server")
    sumo_binary("sumo-gui")  # a missing binary is named here too, not after the planning


def x_display_answers(display: str, timeout_s: float = 1.0) -> bool:
    """True when an X server accepts a connection at ``display`` (``:N``, ``unix:N``, ``host:N``, ``.S`` screen).

    Local displays are tried on the abstract and the file socket ``/tmp/.X11-unix/XN``, others on TCP 6000+N.
    An address this cannot parse is given the benefit of the doubt (True).
    """
    import socket

    host, sep, rest = display.rpartition(":")
    number = rest.split(".", 1)[0]
    if not sep or not number.isdigit() or host.startswith("/"):  # e.g. XQuartz's launchd socket path
        return True
    if host in ("", "unix"):
        for address in (f"\0/tmp/.X11-unix/X{number}", f"/tmp/.X11-unix/X{number}"):
            with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as sock:
                sock.settimeout(timeout_s)
                try:
                    sock.connect(address)
                    return True
                except OSError:
                    continue
        return False
    try:
        with socket.create_connection((host, 6000 + int(number)), timeout=timeout_s):
            return True
    except OSError:
        return False


class SumoBridge:
    """SUMO world of one run. ``start`` -> ``step``/``move_ego`` per tick -> ``close``."""

    _active: ClassVar["SumoBridge | None"] = None

    def __init__(self, net_file: str | Path, grid: OccupancyGrid, scenario: Scenario, *,
                 scenario_dir: Path | None = None, out_dir: Path | None = None, gui: bool = False,
                 use_subscriptions: bool = True, extra_sumo_args: tuple[str, ...] = (), net: Any = None):
        """``net``: the sumolib net of ``net_file`` when the caller has read it already (e.g. while waiting)."""
        self.net_file = Path(net_file)
        if not self.net_file.is_file():
            raise SumoError(f"SUMO net {self.net_file} not found: build it with `cosim import osm|drawing`")
        self.grid = grid
        self.scenario = scenario
        #: the scenario file's folder: a relative traffic.route_file starts there (None: the working directory)
        self.scenario_dir = Path(scenario_dir) if scenario_dir is not None else None
        self.out_dir = Path(out_dir) if out_dir is not None else None
        self.gui = gui
        self.use_subscriptions = use_subscriptions
        self.extra_sumo_args = tuple(extra_sumo_args)
        self.dt_s = float(scenario.simulation.dt_s)
        self.seed = int(scenario.simulation.seed)
        self.api: Any = None
        self._running = False
        self._net = None
        self._given_net = net
        self._time_offset_s = 0.0
        # light zones: grid zone index -> (tls id, link index)
        self.light_links: dict[int, tuple[str, int]] = {
            z.index: (z.tls_id, int(z.link_index)) for z in grid.zones
            if z.code == Code.TRAFFIC_LIGHT and z.tls_id is not None and z.link_index is not None}
        self._vehicles: dict[str, tuple[float, float]] = {}   # id -> (length, width), in depart order
        self._persons: dict[str, None] = {}
        self._scripted: list[ScriptedPedestrian] = [
            ScriptedPedestrian.from_event(f"{SCRIPTED_PREFIX}{i}", ev)
            for i, ev in enumerate(scenario.events.pedestrians)]
        self._scripted_in_sumo: set[str] = set()
        self._ego_in_sumo = False
        self._ego_route_n = 0
        self._ego_edges: list[str] = []
        self._n_added = 0
        self._n_persons_added = 0
        v = scenario.vehicle
        self.ego_length_m = v.length_m
        self.ego_front_offset_m = v.front_offset_m
        self.ego_width_m = v.width_m

    # ------------------------------------------------------------------ start
    def _sumo_command(self) -> list[str]:
        binary = sumo_binary("sumo-gui" if self.gui else "sumo")
        cmd = [str(binary), "-n", str(self.net_file), "--step-length", f"{self.dt_s:.6g}",
               "--seed", str(self.seed), "--no-step-log", "true", "--begin", "0",
               "--collision.action", "warn", "--collision.check-junctions", "true",
               # a collision is an overlap, not a gap below minGap (SUMO's default factor 1 reports the ego
               # stopped 2.4 m behind a scripted person's shadow as one)
               "--collision.mingap-factor", "0",
               "--ignore-route-errors", "true", "--pedestrian.model", "striping",
               "--time-to-teleport", "300", "--default.speeddev", "0.1"]
        if not self.gui:
            cmd += ["--no-warnings", "true"]
        else:
            cmd += ["--start", "true", "--quit-on-end", "true", "--delay", "100"]
        rf = self.scenario.traffic.route_file
        if rf:
            p = Path(rf)
            if not p.is_absolute() and self.scenario_dir is not None:
                p = self.scenario_dir / p
            if not p.is_file():
                raise SumoError(f"traffic.route_file {rf}: {p} not found (paths are relative to the scenario file)")
            cmd += ["-r", str(p)]
        if self.out_dir is not None:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            cmd += ["--tripinfo-output", str(self.out_dir / "sumo_tripinfo.xml"),
                    "--collision-output", str(self.out_dir / "sumo_collisions.xml"),
                    "--statistic-output", str(self.out_dir / "sumo_statistics.xml"),
                    "--log", str(self.out_dir / "sumo.log")]
        return cmd + list(self.extra_sumo_args)

    def _open_api(self):
        if self.gui:
            require_display()
            try:
                import traci
            except ImportError:
                raise missing_package("traci", "the SUMO window (--gui)") from None
            return traci
        try:
            import libsumo
        except ImportError:
            raise missing_package("libsumo", "SUMO traffic") from None
        return libsumo

    def start(self, ego_path_xy: np.ndarray, ego_state: VehicleState) -> None:
        """Start SUMO, add the demand, warm up, and insert the ego on a route along ``ego_path_xy``."""
        if SumoBridge._active is not None and SumoBridge._active is not self:
            raise SumoError("another SumoBridge is running in this process (libsumo runs one SUMO per "
                            "process): close() it first")
        if self._running:
            raise SumoError("this SumoBridge is already started")
        api = self._open_api()
        if api.__name__ == "libsumo" and SumoBridge._active is None and api.simulation.isLoaded():
            api.close()  # an orphan left by code that never closed its SUMO: no bridge owns it
        self._net = self._given_net if self._given_net is not None else read_net(self.net_file)
        self._given_net = None
        cmd = self._sumo_command()
        try:
            api.start(cmd)
        except Exception as e:  # libsumo raises TraCIException / FatalTraCIError with SUMO's message
            raise SumoError(f"SUMO could not start on {self.net_file}: {e}") from e
        SumoBridge._active = self
        self.api = api
        self._running = True
        try:
            self._setup(np.asarray(ego_path_xy, float).reshape(-1, 2), ego_state)
        except Exception:
            self.close()
            raise

    def _setup(self, ego_path_xy: np.ndarray, ego_state: VehicleState) -> None:
        api, tc = self.api, _tc(self.api)
        rng = np.random.default_rng(self.seed)
        self._rng = rng
        self._check_frames()
        tls_ids = set(api.trafficlight.getIDList())
        for zi, (tls, _) in self.light_links.items():
            if tls not in tls_ids:
                raise SumoError(f"grid light zone {zi} names traffic light {tls!r}, which {self.net_file} "
                                "does not have: re-import the map so grid and net match")
        api.vehicletype.copy("DEFAULT_VEHTYPE", TRAFFIC_TYPE)
        api.vehicletype.copy("DEFAULT_VEHTYPE", EGO_TYPE)
        api.vehicletype.setLength(EGO_TYPE, self.ego_length_m)
        api.vehicletype.setWidth(EGO_TYPE, self.ego_width_m)
        api.vehicletype.setColor(EGO_TYPE, (255, 0, 0, 255))
        api.vehicletype.setMaxSpeed(EGO_TYPE, 60.0)
        api.vehicletype.copy("DEFAULT_VEHTYPE", SHADOW_TYPE)
        api.vehicletype.setLength(SHADOW_TYPE, 0.5)
        api.vehicletype.setWidth(SHADOW_TYPE, 0.5)
        api.vehicletype.setMinGap(SHADOW_TYPE, 0.0)
        api.vehicletype.setColor(SHADOW_TYPE, (255, 0, 255, 255))
        big = largest_component_edges(self._net)
        self._trip_edges = [e.getID() for e in big]
        lengths = np.array([e.getLength() for e in big], float)
        self._trip_weights = lengths / lengths.sum() if len(lengths) else lengths
        self._walks: list[CrossingWalk] = crossing_walks(self._net)
        tr = self.scenario.traffic
        self._vehicle_arrivals = PoissonArrivals(tr.vehicles_per_hour, rng) if self._trip_edges else None
        self._person_arrivals = PoissonArrivals(tr.persons_per_hour, rng) if self._walks else None
        if self.use_subscriptions:
            api.simulation.subscribe([tc.VAR_DEPARTED_VEHICLES_IDS, tc.VAR_ARRIVED_VEHICLES_IDS,
                                      tc.VAR_DEPARTED_PERSONS_IDS, tc.VAR_ARRIVED_PERSONS_IDS])
            for tls in sorted({t for t, _ in self.light_links.values()}):
                api.trafficlight.subscribe(tls, [tc.TL_RED_YELLOW_GREEN_STATE])
        # warm-up: other traffic first, then the ego at run time 0
        n_warm = int(round(self.scenario.traffic.warmup_s / self.dt_s))
        for _ in range(n_warm):
            self._add_demand(api.simulation.getTime() + self.dt_s)
            api.simulation.step()
            self._track_departures()
        self._time_offset_s = api.simulation.getTime()
        self._matcher = LaneMatcher(self._net)
        self._ego_edges = self._route_along(ego_path_xy, ego_state)
        self._insert_ego(ego_state)
        if self.gui:
            try:
                api.vehicle.highlight(EGO_ID, (255, 0, 0, 255), 3.0)
                api.gui.trackVehicle("View #0", EGO_ID)
            except Exception:  # noqa: BLE001 - cosmetic only
                pass

    def _check_frames(self) -> None:
        """Grid and net must share one frame: most car lanes run over drivable cells."""
        mids = []
        for e in self._net.getEdges():
            for lane in e.getLanes():
                if lane.allows("passenger"):
                    shp = np.asarray(lane.getShape(), float)
                    mids.append(shp[len(shp) // 2] if len(shp) > 2 else shp.mean(axis=0))
        if not mids:
            raise SumoError(f"{self.net_file} has no lane a passenger car may use")
        mids = np.asarray(mids)[:: max(1, len(mids) // 300)]
        on_road = float(np.mean(self.grid.lookup(mids) != Code.OFF_ROAD))
        if on_road < MIN_LANES_ON_GRID_ROAD:
            raise SumoError(
                f"grid {self.grid.name!r} and net {self.net_file} do not match: only {100 * on_road:.0f} % of the "
                "net's car lanes lie on road cells of the grid; rebuild the map with `cosim import` so both "
                "come from the same source")

    # ------------------------------------------------------------------ ego
    def _route_along(self, path_xy: np.ndarray, state: VehicleState) -> list[str]:
        """A connected SUMO route following the planned path (gaps filled by SUMO's router)."""
        api = self.api
        seq = self._matcher.edge_sequence(path_xy) if len(path_xy) else []
        if not seq:
            seq = [e for e in self._matcher.match(np.array([[state.x, state.y]]), np.array([state.theta])) if e]
        if not seq:  # nowhere near a lane in the right direction: take the nearest car edge of any direction
            try:
                edge, _, _ = api.simulation.convertRoad(state.x, state.y, False, "passenger")
                seq = [edge] if edge and not edge.startswith(":") else []
            except Exception:  # noqa: BLE001
                seq = []
        if not seq:
            seq = [self._trip_edges[0]] if self._trip_edges else []
        if not seq:
            raise SumoError(f"{self.net_file} has no edge a car may use: cannot place the ego")
        route = [seq[0]]
        for e in seq[1:]:
            if e == route[-1]:
                continue
            try:
                r = api.simulation.findRoute(route[-1], e, vType=EGO_TYPE)
                edges = list(r.edges)
            except Exception:  # noqa: BLE001 - no route: keep the edges we have
                edges = []
            if len(edges) >= 2 and edges[0] == route[-1] and edges[-1] == e:
                route.extend(edges[1:])
            # an unreachable edge (e.g. a path shortcut off the net) is skipped; moveToXY still follows the car
        return route

    def _front_xy(self, state: VehicleState) -> tuple[float, float]:
        return (state.x + self.ego_front_offset_m * math.cos(state.theta),
                state.y + self.ego_front_offset_m * math.sin(state.theta))

    def _insert_ego(self, state: VehicleState) -> None:
        api = self.api
        self._ego_route_n += 1
        rid = f"ego_route_{self._ego_route_n}"
        api.route.add(rid, self._ego_edges)
        api.vehicle.add(EGO_ID, rid, typeID=EGO_TYPE, depart="now", departSpeed="0")
        api.vehicle.setSpeedMode(EGO_ID, 0)
        api.vehicle.setLaneChangeMode(EGO_ID, 0)
        self._ego_in_sumo = True
        self._move_ego_raw(state)

    def _move_ego_raw(self, state: VehicleState) -> None:
        x, y = self._front_xy(state)
        self.api.vehicle.moveToXY(EGO_ID, "", -1, x, y, heading_to_sumo_angle(state.theta), keepRoute=2,
                                  matchThreshold=EGO_MATCH_M)
        self.api.vehicle.setPreviousSpeed(EGO_ID, max(0.0, float(state.v)))

    def move_ego(self, state: VehicleState) -> None:
        """Put the ego at the FMU pose (rear axle) with its real speed; re-inserts it if SUMO dropped it."""
        self._check_running()
        if not self._ego_in_sumo:
            self._insert_ego(state)
            return
        try:
            self._move_ego_raw(state)
        except self._traci_exception():
            self._ego_in_sumo = False
            self._insert_ego(state)

    def ego_pose(self) -> tuple[float, float, float]:
        """SUMO's view of the ego: rear-axle (x, y, heading rad) in our frame (per-call getters; for tests)."""
        self._check_running()
        fx, fy = self.api.vehicle.getPosition(EGO_ID)
        th = sumo_angle_to_heading(self.api.vehicle.getAngle(EGO_ID))
        return (fx - self.ego_front_offset_m * math.cos(th), fy - self.ego_front_offset_m * math.sin(th), th)

    @property
    def ego_route(self) -> list[str]:
        return list(self._ego_edges)

    # ------------------------------------------------------------------ demand
    def add_vehicle(self, vehicle_id: str, edges: list[str], *, depart_pos_m: float | str = "base",
                    depart_speed: float | str = "0", depart_lane: str = "best") -> None:
        """Insert one other vehicle now on ``edges`` (for scripted traffic and tests)."""
        self._check_running()
        rid = f"r_{vehicle_id}"
        self.api.route.add(rid, list(edges))
        self.api.vehicle.add(vehicle_id, rid, typeID=TRAFFIC_TYPE, depart="now", departLane=depart_lane,
                             departPos=str(depart_pos_m), departSpeed=str(depart_speed))

    def add_random_vehicles(self, n: int) -> int:
        """Insert ``n`` random trips at once (random free positions), e.g. to fill a benchmark; returns how many."""
        self._check_running()
        return sum(1 for _ in range(n) if self._add_random_trip(depart_pos="random_free"))

    def add_crossing_persons(self, n: int) -> int:
        """Insert ``n`` persons that cross the road at random crossings; returns how many."""
        self._check_running()
        return sum(1 for _ in range(n) if self._add_crossing_person(self.api.simulation.getTime()))

    def _add_random_trip(self, depart_pos: str = "base") -> bool:
        if not self._trip_edges:
            return False
        api, rng = self.api, self._rng
        for _ in range(8):
            i, j = rng.choice(len(self._trip_edges), size=2, replace=True, p=self._trip_weights)
            if i == j:
                continue
            try:
                edges = list(api.simulation.findRoute(self._trip_edges[i], self._trip_edges[j], vType=TRAFFIC_TYPE).edges)
            except self._traci_exception():
                edges = []
            if len(edges) >= 2:
                vid = f"veh{self._n_added}"
                self._n_added += 1
                self.add_vehicle(vid, edges, depart_pos_m=depart_pos, depart_speed="0")
                return True
        return False

    def _add_crossing_person(self, depart_s: float) -> bool:
        if not self._walks:
            return False
        api, rng = self.api, self._rng
        w = self._walks[int(rng.integers(len(self._walks)))]
        pid = f"ped{self._n_persons_added}"
        self._n_persons_added += 1
        pos = max(0.0, w.from_length_m - float(rng.uniform(2.0, 15.0)))
        arrive = min(w.to_length_m, float(rng.uniform(2.0, 15.0)))
        try:
            api.person.add(pid, w.from_edge, pos, depart=depart_s)
            api.person.appendWalkingStage(pid, [w.from_edge, w.to_edge], arrive)
        except self._traci_exception():
            return False
        return True

    def _add_demand(self, t_next_s: float) -> None:
        if self._vehicle_arrivals is not None:
            for _ in range(self._vehicle_arrivals.due(t_next_s)):
                self._add_random_trip()
        if self._person_arrivals is not None:
            for _ in range(self._person_arrivals.due(t_next_s)):
                self._add_crossing_person(self.api.simulation.getTime())

    # ------------------------------------------------------------------ scripted pedestrians
    def _scripted_edge(self, x: float, y: float, first_vclass: str) -> tuple[str, float]:
        for vclass in (first_vclass, "passenger", "pedestrian"):
            try:
                edge, pos, _ = self.api.simulation.convertRoad(x, y, False, vclass)
                if edge and not edge.startswith(":"):
                    return edge, max(0.0, pos)
            except self._traci_exception():
                continue
        return self._trip_edges[0], 0.0

    def _update_scripted(self, t_run_s: float) -> None:
        api = self.api
        for p in self._scripted:
            live = p.person_id
            if p.active(t_run_s):
                x, y = p.position(t_run_s)
                angle = heading_to_sumo_angle(p.heading_rad)
                shadow = live + SHADOW_SUFFIX
                if live not in self._scripted_in_sumo:
                    edge, pos = self._scripted_edge(x, y, "pedestrian")
                    api.person.add(live, edge, pos, depart=api.simulation.getTime())
                    api.person.appendWaitingStage(live, p.duration_s + 10.0)
                    car_edge, _ = self._scripted_edge(x, y, "passenger")
                    rid = f"r_{shadow}"
                    api.route.add(rid, [car_edge])
                    api.vehicle.add(shadow, rid, typeID=SHADOW_TYPE, depart="now", departSpeed="0")
                    api.vehicle.setSpeedMode(shadow, 0)
                    self._scripted_in_sumo.add(live)
                api.person.moveToXY(live, "", x, y, angle, keepRoute=2)
                # the shadow stands on a car lane only while the walker is on one: SUMO cars brake for it
                api.vehicle.moveToXY(shadow, "", -1, x, y, _tc(api).INVALID_DOUBLE_VALUE, keepRoute=2,
                                     matchThreshold=SHADOW_MATCH_M)
                api.vehicle.setPreviousSpeed(shadow, 0.0)
            elif live in self._scripted_in_sumo and t_run_s > p.end_time_s:
                for remove, obj_id in ((api.person.remove, live), (api.vehicle.remove, live + SHADOW_SUFFIX)):
                    try:
                        remove(obj_id)
                    except self._traci_exception():
                        pass  # SUMO already removed it
                self._scripted_in_sumo.discard(live)

    # ------------------------------------------------------------------ step
    def _traci_exception(self):
        return getattr(self.api, "TraCIException", Exception)

    def _check_running(self) -> None:
        if not self._running:
            raise SumoError("the SumoBridge is not running: call start() first (or it was closed)")

    @property
    def time_s(self) -> float:
        """Run time (SUMO time minus the warm-up)."""
        return self.api.simulation.getTime() - self._time_offset_s

    def _track_departures(self) -> None:
        if not self.use_subscriptions:
            return
        api, tc = self.api, _tc(self.api)
        res = api.simulation.getSubscriptionResults()
        for vid in res.get(tc.VAR_ARRIVED_VEHICLES_IDS, ()):
            if vid == EGO_ID:
                self._ego_in_sumo = False
            self._vehicles.pop(vid, None)
        for vid in res.get(tc.VAR_DEPARTED_VEHICLES_IDS, ()):
            if vid == EGO_ID or vid.startswith(SCRIPTED_PREFIX):
                continue
            api.vehicle.subscribe(vid, [tc.VAR_POSITION, tc.VAR_ANGLE, tc.VAR_SPEED])
            self._vehicles[vid] = (api.vehicle.getLength(vid), api.vehicle.getWidth(vid))
        for pid in res.get(tc.VAR_ARRIVED_PERSONS_IDS, ()):
            self._persons.pop(pid, None)
        for pid in res.get(tc.VAR_DEPARTED_PERSONS_IDS, ()):
            if pid.startswith(SCRIPTED_PREFIX):
                continue
            api.person.subscribe(pid, [tc.VAR_POSITION, tc.VAR_ANGLE, tc.VAR_SPEED])
            self._persons[pid] = None

    def step(self) -> TrafficSnapshot:
        """Advance SUMO one dt and return what it shows at the new time (the ego excluded)."""
        self._check_running()
        api = self.api
        t_next = api.simulation.getTime() + self.dt_s
        self._add_demand(t_next)
        self._update_scripted(t_next - self._time_offset_s)
        try:
            api.simulation.step()
        except Exception as e:  # SUMO died or refused the step (FatalTraCIError / TraCIException)
            raise SumoError(f"SUMO failed stepping to t = {t_next:.2f} s on {self.net_file}: {e}") from e
        self._track_departures()
        return self._snapshot_subscribed() if self.use_subscriptions else self._snapshot_getters()

    def _scripted_arrays(self, t_run_s: float):
        ids, xy, hd, sp = [], [], [], []
        for p in self._scripted:
            if p.person_id in self._scripted_in_sumo and p.active(t_run_s):
                ids.append(p.person_id)
                xy.append(p.position(t_run_s))
                hd.append(wrap_angle(p.heading_rad))
                sp.append(p.speed_mps)
        return ids, xy, hd, sp

    def _light_states(self, tls_state: dict[str, str]) -> dict[int, str]:
        out = {}
        for zi, (tls, li) in self.light_links.items():
            state = tls_state.get(tls, "")
            out[zi] = LIGHT_COLOUR.get(state[li], "r") if li < len(state) else "r"
        return out

    def _build(self, vids, pos, ang, spd, dims, pids, ppos, pang, pspd) -> TrafficSnapshot:
        t_run = self.time_s
        s_ids, s_xy, s_hd, s_sp = self._scripted_arrays(t_run)
        if vids:
            pos = np.asarray(pos, float)
            ok = pos[:, 0] > _INVALID / 2
            heading = sumo_angle_to_heading(np.asarray(ang, float))
            dims = np.asarray(dims, float)
            fps = footprints_from_front(pos, np.atleast_1d(heading), dims[:, 0], dims[:, 1])[ok]
            vids = tuple(v for v, k in zip(vids, ok) if k)
            vspeed = np.asarray(spd, float)[ok]
        else:
            fps, vids, vspeed = np.zeros((0, 4, 2)), (), np.zeros(0)
        if pids:
            ppos_a = np.asarray(ppos, float)
            ok = ppos_a[:, 0] > _INVALID / 2
            person_ids = tuple(p for p, k in zip(pids, ok) if k) + tuple(s_ids)
            pxy = np.concatenate([ppos_a[ok], np.asarray(s_xy, float).reshape(-1, 2)])
            phd = np.concatenate([np.atleast_1d(sumo_angle_to_heading(np.asarray(pang, float)))[ok], s_hd])
            psp = np.concatenate([np.asarray(pspd, float)[ok], s_sp])
        else:
            person_ids = tuple(s_ids)
            pxy = np.asarray(s_xy, float).reshape(-1, 2)
            phd, psp = np.asarray(s_hd, float), np.asarray(s_sp, float)
        return TrafficSnapshot(time_s=t_run, light_states=self._light_states(self._tls_states()),
                               person_ids=person_ids, persons_xy=pxy, persons_heading=phd, persons_speed=psp,
                               vehicle_ids=vids, vehicle_footprints=fps, vehicle_speed=vspeed)

    def _tls_states(self) -> dict[str, str]:
        tc = _tc(self.api)
        if self.use_subscriptions:
            return {tls: r[tc.TL_RED_YELLOW_GREEN_STATE]
                    for tls, r in self.api.trafficlight.getAllSubscriptionResults().items()}
        return {tls: self.api.trafficlight.getRedYellowGreenState(tls)
                for tls in sorted({t for t, _ in self.light_links.values()})}

    def _snapshot_subscribed(self) -> TrafficSnapshot:
        """The snapshot from this step's subscription results (ids in SUMO's order, sorted)."""
        api, tc = self.api, _tc(self.api)
        P, A, S = tc.VAR_POSITION, tc.VAR_ANGLE, tc.VAR_SPEED
        vres = api.vehicle.getAllSubscriptionResults()
        vids = [v for v in vres if v in self._vehicles]
        rs = [vres[v] for v in vids]
        pres = api.person.getAllSubscriptionResults()
        pids = [p for p in pres if p in self._persons]
        ps = [pres[p] for p in pids]
        return self._build(vids, [r[P] for r in rs], [r[A] for r in rs], [r[S] for r in rs],
                           [self._vehicles[v] for v in vids],
                           pids, [r[P] for r in ps], [r[A] for r in ps], [r[S] for r in ps])

    def _snapshot_getters(self) -> TrafficSnapshot:
        """The same snapshot with per-call getters (the slow way; kept for the benchmark)."""
        v = self.api.vehicle
        vids = [x for x in v.getIDList() if x != EGO_ID and not x.startswith(SCRIPTED_PREFIX)]
        pos = [v.getPosition(x) for x in vids]
        ang = [v.getAngle(x) for x in vids]
        spd = [v.getSpeed(x) for x in vids]
        dims = [(v.getLength(x), v.getWidth(x)) for x in vids]
        p = self.api.person
        pids = [x for x in p.getIDList() if not x.startswith(SCRIPTED_PREFIX)]
        return self._build(vids, pos, ang, spd, dims, pids, [p.getPosition(x) for x in pids],
                           [p.getAngle(x) for x in pids], [p.getSpeed(x) for x in pids])

    # ------------------------------------------------------------------ close
    def close(self) -> None:
        """Stop SUMO (idempotent); SUMO's outputs are flushed into out_dir."""
        if self._running:
            self._running = False
            try:
                self.api.close()
            except Exception:  # noqa: BLE001 - closing a dead SUMO must not raise
                pass
        if SumoBridge._active is self:
            SumoBridge._active = None

    def __enter__(self) -> "SumoBridge":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
