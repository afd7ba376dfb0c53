"""The pure rules of one tick: friction at a time, the zone in front of the car, the end conditions, the log row.

The loop (cosim/master.py) applies them; they read their inputs and return a
value, with no transport, SUMO, FMU or file behind them, so they are tested
directly (tests/test_tick_rules.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from cosim.navigation import SensorReadings, seed_light_colour
from cosim.report.runlog import LogRow
from cosim.scenario import Scenario
from cosim.world.codes import Code
from cosim.world.grid import OccupancyGrid
from cosim.world.state import ControlCommand, Estimate, VehicleState

#: the seed aborts a run after this many consecutive ticks of contact ("car lost")
CAR_LOST_CONTACT_TICKS = 41
#: the goal counts as reached when control says done with the true pose this close to the path's end
GOAL_TOLERANCE_M = 2.0


def mu_at(sc: Scenario, time_s: float) -> float:
    """Road friction at a time: the last wet-road event covering it, else the dry value."""
    mu = sc.events.dry_mu
    for ev in sc.events.wet_road:
        if ev.start_time_s <= time_s < ev.end_time_s:
            mu = ev.mu
    return mu


class FrontZone(NamedTuple):
    """What lies under the car's front point (the front bumper's centre)."""

    #: index of the zone there when the route passes through it, else 0 (the road beside it is not the car's)
    zone: int
    #: the occupancy code of the cell there (off-road off the grid)
    code: int
    #: 'r', 'y' or 'g' in a light zone of the route (SUMO's light, else the seed's cycle), else ''
    light: str


def front_zone(grid: OccupancyGrid, state: VehicleState, front_offset_m: float, route_zones: frozenset[int],
               light_states: dict[int, str], tick: int) -> FrontZone:
    """The zone, code and light under the front point of a car at ``state`` (rear axle) at ``tick``."""
    fx = state.x + front_offset_m * math.cos(state.theta)
    fy = state.y + front_offset_m * math.sin(state.theta)
    r, c = grid.world_to_cell_scalar(fx, fy)
    if not (0 <= r < grid.height and 0 <= c < grid.width):
        return FrontZone(0, int(Code.OFF_ROAD), "")
    code = int(grid.codes[r, c])
    zone = int(grid.zone_index[r, c]) if grid.zone_index is not None else 0
    if zone not in route_zones:
        return FrontZone(0, code, "")
    light = (light_states.get(zone) or seed_light_colour(tick)) if code == Code.TRAFFIC_LIGHT else ""
    return FrontZone(zone, code, light)


@dataclass(frozen=True)
class EndRules:
    """When a run is over, checked after every tick (the first rule that holds names the end)."""

    dt_s: float
    end_time_s: float
    #: end when the car is lost (long contact); benchmarks keep going to measure a fixed length
    stop_when_lost: bool = True
    #: stop after this many ticks; None = the scenario's end conditions only
    max_ticks: int | None = None

    def end_reason(self, tick: int, done: bool, state: VehicleState, path_end_xy, contact_ticks: int) -> str | None:
        """Why the run ends after ``tick`` (``state`` = after its FMU step), or None to go on."""
        if done:
            if math.hypot(state.x - path_end_xy[0], state.y - path_end_xy[1]) <= GOAL_TOLERANCE_M:
                return "goal"
            return "stopped_short_of_goal"
        if state.energy_J <= 0.0 and abs(state.v) < 1e-6:
            return "energy"
        if contact_ticks >= CAR_LOST_CONTACT_TICKS and self.stop_when_lost:
            return "car_lost"
        if (tick + 1) * self.dt_s >= self.end_time_s - 1e-9:
            return "end_time"
        if self.max_ticks is not None and tick + 1 >= self.max_ticks:
            return "max_ticks"
        return None


@dataclass(slots=True)
class TickRecord:
    """What one tick saw and decided: the stages' outputs, as the log takes them."""

    tick: int
    time_s: float
    #: the true state the tick started from (what the sensors read)
    sensed: VehicleState
    readings: SensorReadings
    estimate: Estimate
    command: ControlCommand
    mu: float
    front: FrontZone
    n_vehicles: int
    n_persons: int
    #: what happened in the tick besides the stages ('kidnap', 'replan', joined by ';')
    event: str


def log_row(rec: TickRecord) -> LogRow:
    """The tick's log.csv row: floats as float, flags as 0/1 ints, text as str (the log writes floats exactly)."""
    st, est, cmd, f = rec.sensed, rec.estimate, rec.command, rec.readings.flags
    P = est.covariance
    gps = rec.readings.gps_xy
    return LogRow(
        rec.tick,
        rec.time_s,
        float(st.x), float(st.y), float(st.theta), float(st.phi), float(st.v), float(st.a), float(st.energy_J),
        float(st.power_W),
        float(est.x), float(est.y), float(est.theta), float(P[0, 0]), float(P[1, 1]), float(P[2, 2]),
        float(est.speed_cap_mps), float(cmd.v_cmd), float(cmd.steer_rate_cmd), float(rec.mu),
        float(gps[0]) if gps is not None else math.nan, float(gps[1]) if gps is not None else math.nan,
        float(f.vehicle_ahead_distance_m),
        int(bool(cmd.done)), int(gps is not None),
        int(f.red_light), int(f.stop_sign), int(f.person), int(f.crosswalk), int(f.speed_limit),
        int(f.inherent_collision), int(f.proximity_collision), int(f.gps_lost), int(f.energy_empty),
        int(bool(est.kidnap_detected)),
        int(rec.readings.collisions), int(rec.readings.contact_ticks), rec.front.zone, rec.front.code,
        rec.n_vehicles, rec.n_persons, int(f.vehicle_ahead),
        str(cmd.reason), rec.front.light, rec.event,
    )


#: speed-law reasons that mean the car waits for another road user (a red light is not one)
WAIT_REASONS = frozenset({"vehicle_ahead", "yield", "crossing_person", "person", "stop_link"})
#: standing behind the same standing leader this long: the car is blocked (logged with the leader's id)
BLOCKED_LOG_S = 20.0
#: ... and this long: the run ends as ``blocked``
BLOCKED_END_S = 120.0


@dataclass
class WaitWatch:
    """How long the car has stood waiting for another road user, and when waiting behind a leader is a block.

    ``update`` is called once per tick with the car's speed, the speed law's reason and SUMO's leader of
    the ego; it returns ``("blocked", leader)`` on the tick the wait behind a leader passes
    :data:`BLOCKED_LOG_S`, ``("blocked_end", leader)`` when it passes :data:`BLOCKED_END_S`, else None.
    """

    dt_s: float
    standing_mps: float = 0.05
    wait_s: float = 0.0
    wait_reason: str = ""
    longest_wait_s: float = 0.0
    longest_wait_reason: str = ""
    behind_s: float = 0.0
    behind_leader: str = ""
    logged: bool = False

    def update(self, v_mps: float, reason: str, leader_id: str) -> tuple[str, str] | None:
        standing = abs(v_mps) < self.standing_mps
        if standing and reason in WAIT_REASONS:
            self.wait_s = self.wait_s + self.dt_s if self.wait_reason else self.dt_s
            self.wait_reason = self.wait_reason or reason
            if self.wait_s > self.longest_wait_s:
                self.longest_wait_s, self.longest_wait_reason = self.wait_s, self.wait_reason
        else:
            self.wait_s, self.wait_reason = 0.0, ""
        if standing and reason == "vehicle_ahead" and leader_id:
            if leader_id != self.behind_leader:
                self.behind_s, self.behind_leader, self.logged = 0.0, leader_id, False
            self.behind_s += self.dt_s
            if self.behind_s >= BLOCKED_END_S - 1e-9:
                return ("blocked_end", leader_id)
            if self.behind_s >= BLOCKED_LOG_S - 1e-9 and not self.logged:
                self.logged = True
                return ("blocked", leader_id)
        elif not standing:
            self.behind_s, self.behind_leader, self.logged = 0.0, "", False
        return None
