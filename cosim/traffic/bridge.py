"""The SUMO bridge (libsumo; TraCI + sumo-gui for ``--gui``): one SUMO per process, stepped in lock step.

Each tick: scripted pedestrians are moved into place, SUMO advances one dt, and a
:class:`~cosim.world.state.TrafficSnapshot` is built from subscriptions (``snapshot.py``): the colour
of every grid light zone, persons, and every other vehicle's footprint and speed. The ego car is a
SUMO vehicle (``ego_in_sumo.py``) moved to the FMU pose each tick, so SUMO traffic reacts to it. The
command line is ``sumo_command.py``, the demand ``sumo_demand.py``, the scripted walkers
``scripted_walkers.py``; this module starts, steps and closes SUMO and holds them together.
"""

from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from cosim.errors import missing_package
from cosim.scenario import Scenario
from cosim.traffic.display import require_display
from cosim.traffic.ego_in_sumo import EgoInSumo
from cosim.traffic.link_facts import LinkWatch
from cosim.traffic.scripted_walkers import ScriptedWalkers
from cosim.traffic.snapshot import TrafficWatch
from cosim.traffic.sumo_command import SumoError, sumo_command
from cosim.traffic.sumo_demand import SumoDemand
from cosim.traffic.sumo_net_facts import CrossingsView, car_lane_midpoints, lane_matcher, trip_edges
from cosim.traffic.sumo_types import EGO_ID, add_vehicle_types, traci_exception
from cosim.world.codes import Code
from cosim.world.grid import OccupancyGrid
from cosim.world.lane_network import LaneNetwork, load_lane_network
from cosim.world.state import TrafficSnapshot, VehicleState

#: below this share of car lanes on drivable grid cells, grid and net are from different maps
MIN_LANES_ON_GRID_ROAD = 0.3


def return_freed_memory() -> None:
    """Give the heap's free pages back to the system (glibc's ``malloc_trim``; nothing elsewhere).

    SUMO frees its net when it closes, but glibc keeps those pages (about 225 MB for a 5 km grid): what
    the process does next (a run's reports) would add to its peak instead of reusing them.
    """
    try:
        ctypes.CDLL(None).malloc_trim(0)
    except (AttributeError, OSError):
        pass


class SumoBridge:
    """SUMO world of one run. ``start`` -> ``step``/``move_ego`` per tick -> ``close``."""

    _active: ClassVar["SumoBridge | None"] = None

    def __init__(self, net_file: str | Path, grid: OccupancyGrid, scenario: Scenario, *,
                 scenario_dir: Path | None = None, out_dir: Path | None = None, gui: bool = False,
                 use_subscriptions: bool = True, extra_sumo_args: tuple[str, ...] = (),
                 lanes: LaneNetwork | None = None):
        """``lanes``: the car lanes of ``net_file`` when the caller has them (the master: from its lane cache;
        else they are read from the net file).

        The net itself is not parsed here: what the bridge needs of it beyond the car lanes is asked of
        the running SUMO (``sumo_net_facts.py``), which holds the net already.
        """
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
        self._started = False
        self._lanes = lanes
        self._time_offset_s = 0.0
        # light zones: grid zone index -> (tls id, link index)
        self.light_links: dict[int, tuple[str, int]] = {
            z.index: (z.tls_id, int(z.link_index)) for z in grid.zones
            if z.code == Code.TRAFFIC_LIGHT and z.tls_id is not None and z.link_index is not None}
        self._walkers = ScriptedWalkers(scenario.events.pedestrians)
        self._watch: TrafficWatch | None = None
        self._demand: SumoDemand | None = None
        self._ego: EgoInSumo | None = None
        self._links: LinkWatch | None = None
        v = scenario.vehicle
        self.ego_length_m = v.length_m
        self.ego_front_offset_m = v.front_offset_m
        self.ego_width_m = v.width_m

    # ------------------------------------------------------------------ start
    def _sumo_command(self) -> list[str]:
        return sumo_command(net_file=self.net_file, dt_s=self.dt_s, seed=self.seed, gui=self.gui,
                            route_file=self.scenario.traffic.route_file, scenario_dir=self.scenario_dir,
                            out_dir=self.out_dir, extra_sumo_args=self.extra_sumo_args)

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

    def import_api(self) -> None:
        """Import libsumo (or traci) now, while the node launcher loads what the nodes share: a big module
        (~0.2 s) that would otherwise add to SUMO's load, which the master waits for."""
        self._open_api()

    def load(self) -> None:
        """Start SUMO on the net (SUMO's own load of it: seconds on a big net); :meth:`start` then adds the
        demand and the ego. The master calls it while its nodes start, so the two overlap. Idempotent."""
        if self.api is not None:
            return
        if SumoBridge._active is not None and SumoBridge._active is not self:
            raise SumoError("another SumoBridge is running in this process (libsumo runs one SUMO per "
                            "process): close() it first")
        api = self._open_api()
        if api.__name__ == "libsumo" and SumoBridge._active is None and api.simulation.isLoaded():
            api.close()  # an orphan left by code that never closed its SUMO: no bridge owns it
        cmd = self._sumo_command()
        try:
            api.start(cmd)
        except Exception as e:  # libsumo raises TraCIException / FatalTraCIError with SUMO's message
            raise SumoError(f"SUMO could not start on {self.net_file}: {e}") from e
        SumoBridge._active = self
        self.api = api
        self._running = True

    def start(self, ego_path_xy: np.ndarray, ego_state: VehicleState, route_edges: list[str] | None = None) -> None:
        """Start SUMO (unless :meth:`load` did), add the demand, warm up, and insert the ego.

        Its SUMO route is ``route_edges`` (the planned lane route) when given, else edges matched along
        ``ego_path_xy`` (grid plans).
        """
        if self._started:
            raise SumoError("this SumoBridge is already started")
        self.load()
        self._started = True
        try:
            if self._lanes is None:  # the master gives them (from its lane cache); else read from the net
                self._lanes = load_lane_network(self.net_file)
            self._setup(np.asarray(ego_path_xy, float).reshape(-1, 2), ego_state, list(route_edges or []))
        except Exception:
            self.close()
            raise

    def _setup(self, ego_path_xy: np.ndarray, ego_state: VehicleState, route_edges: list[str]) -> None:
        api = self.api
        rng = np.random.default_rng(self.seed)
        self._check_frames()
        tls_ids = set(api.trafficlight.getIDList())
        for zi, (tls, _) in self.light_links.items():
            if tls not in tls_ids:
                raise SumoError(f"grid light zone {zi} names traffic light {tls!r}, which {self.net_file} "
                                "does not have: re-import the map so grid and net match")
        add_vehicle_types(api, ego_length_m=self.ego_length_m, ego_width_m=self.ego_width_m)
        trips, trip_lengths_m = trip_edges(api, self._lanes)
        crossings = CrossingsView(api)
        self._demand = SumoDemand(api, rng, trips, trip_lengths_m, crossings.crossing_walks(), self.scenario.traffic)
        self._walkers.attach(api, trips[0] if trips else "")
        self._watch = TrafficWatch(api, self.light_links, self.use_subscriptions)
        self._watch.subscribe()
        # warm-up: other traffic first, then the ego at run time 0
        n_warm = int(round(self.scenario.traffic.warmup_s / self.dt_s))
        for _ in range(n_warm):
            self._demand.add_due(api.simulation.getTime() + self.dt_s)
            api.simulation.step()
            self._track_departures()
        self._time_offset_s = api.simulation.getTime()
        self._ego = EgoInSumo(api, lambda: lane_matcher(self._lanes), front_offset_m=self.ego_front_offset_m,
                              fallback_edges=trips, net_name=str(self.net_file))
        self._ego.edges = self._ego.route_of_plan(route_edges) or self._ego.route_along(ego_path_xy, ego_state)
        self._links = LinkWatch(api, crossings)
        self._ego.insert(ego_state)
        if self.gui:
            try:
                api.vehicle.highlight(EGO_ID, (255, 0, 0, 255), 3.0)
                api.gui.trackVehicle("View #0", EGO_ID)
            except Exception:  # noqa: BLE001 - cosmetic only
                pass

    def _check_frames(self) -> None:
        """Grid and net must share one frame: most car lanes run over drivable cells."""
        mids = car_lane_midpoints(self._lanes, at_most=300)
        if not len(mids):
            raise SumoError(f"{self.net_file} has no lane a passenger car may use")
        on_road = float(np.mean(self.grid.lookup(mids) != Code.OFF_ROAD))
        if on_road < MIN_LANES_ON_GRID_ROAD:
            raise SumoError(
                f"grid {self.grid.name!r} and net {self.net_file} do not match: only {100 * on_road:.0f} % of the "
                "net's car lanes lie on road cells of the grid; rebuild the map with `cosim import` so both "
                "come from the same source")

    # ------------------------------------------------------------------ ego
    def move_ego(self, state: VehicleState) -> None:
        """Put the ego at the FMU pose (rear axle) with its real speed; re-inserts it if SUMO dropped it."""
        self._check_running()
        self._ego.move(state)

    def ego_pose(self) -> tuple[float, float, float]:
        """SUMO's view of the ego: rear-axle (x, y, heading rad) in our frame (per-call getters; for tests)."""
        self._check_running()
        return self._ego.pose()

    def replace_ego_route(self, route_edges: list[str]) -> bool:
        """A replan's lane route becomes the ego's SUMO route (False: SUMO refused it, the old one stays)."""
        self._check_running()
        return self._ego.replace_route(list(route_edges))

    def lane_to_pass(self, vehicle_id: str) -> tuple[str, list[str]]:
        """The lane ``vehicle_id`` stands in and its neighbours on the edge that a passenger car may change
        to from it by SUMO's rules (the lane's allowed classes and its changeLeft/changeRight permissions);
        ('', []) when SUMO does not know the vehicle or it is on a junction."""
        self._check_running()
        api = self.api
        try:
            lane = api.vehicle.getLaneID(vehicle_id)
            if not lane or lane.startswith(":"):
                return "", []
            edge, index = api.lane.getEdgeID(lane), api.vehicle.getLaneIndex(vehicle_id)
            n = api.edge.getLaneNumber(edge)
            out = []
            for direction in (1, -1):  # SUMO's: 1 = to the left, -1 = to the right
                other = f"{edge}_{index + direction}"
                if (0 <= index + direction < n and "passenger" in api.lane.getChangePermissions(lane, direction)
                        and "passenger" in api.lane.getAllowed(other)):
                    out.append(other)
            return lane, out
        except traci_exception(api):
            return "", []

    @property
    def ego_route(self) -> list[str]:
        return list(self._ego.edges) if self._ego is not None else []

    # ------------------------------------------------------------------ demand
    def add_vehicle(self, vehicle_id: str, edges: list[str], *, depart_pos_m: float | str = "base",
                    depart_speed: float | str = "0", depart_lane: str = "best") -> None:
        """Insert one other vehicle now on ``edges`` (for scripted traffic and tests)."""
        self._check_running()
        self._demand.add_vehicle(vehicle_id, edges, depart_pos_m=depart_pos_m, depart_speed=depart_speed,
                                 depart_lane=depart_lane)

    def add_random_vehicles(self, n: int) -> int:
        """Insert ``n`` random trips at once (random free positions), e.g. to fill a benchmark; returns how many."""
        self._check_running()
        return sum(1 for _ in range(n) if self._demand.add_random_trip(depart_pos="random_free"))

    def add_crossing_persons(self, n: int) -> int:
        """Insert ``n`` persons that cross the road at random crossings; returns how many."""
        self._check_running()
        return sum(1 for _ in range(n) if self._demand.add_crossing_person(self.api.simulation.getTime()))

    # ------------------------------------------------------------------ step
    def _check_running(self) -> None:
        if not (self._running and self._started):
            raise SumoError("the SumoBridge is not running: call start() first (or it was closed)")

    @property
    def time_s(self) -> float:
        """Run time (SUMO time minus the warm-up)."""
        return self.api.simulation.getTime() - self._time_offset_s

    def _track_departures(self) -> None:
        if self._watch.track_departures() and self._ego is not None:
            self._ego.in_sumo = False

    def step(self) -> TrafficSnapshot:
        """Advance SUMO one dt and return what it shows at the new time (the ego excluded)."""
        self._check_running()
        api = self.api
        t_next = api.simulation.getTime() + self.dt_s
        self._demand.add_due(t_next)
        self._walkers.update(t_next - self._time_offset_s)
        try:
            api.simulation.step()
        except Exception as e:  # SUMO died or refused the step (FatalTraCIError / TraCIException)
            raise SumoError(f"SUMO failed stepping to t = {t_next:.2f} s on {self.net_file}: {e}") from e
        self._track_departures()
        t_run = self.time_s
        snap = self._watch.snapshot(t_run, self._walkers.arrays(t_run))
        if self._ego.in_sumo:
            if self.use_subscriptions:  # the departures followed: at least as many as SUMO runs, not asked
                walkers = len(self._walkers.in_sumo)  # each a person and a shadow vehicle
                self._links.count_road_users(others=len(self._watch.vehicles) + walkers,
                                             persons=len(self._watch.persons) + walkers)
            else:
                self._links.count_road_users()
            snap.ego_link = self._links.facts(self._ego.routes_given, self._watch.light_states)
            snap.ego_leader_id = self._links.leader_id()
        return snap

    # ------------------------------------------------------------------ close
    def close(self) -> None:
        """Stop SUMO (idempotent); SUMO's outputs are flushed into out_dir."""
        if self._running:
            self._running = False
            try:
                self.api.close()
            except Exception:  # noqa: BLE001 - closing a dead SUMO must not raise
                pass
            return_freed_memory()
        self.api, self._started = None, False  # a closed bridge may be started again
        if SumoBridge._active is self:
            SumoBridge._active = None

    def __enter__(self) -> "SumoBridge":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
