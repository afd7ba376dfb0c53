"""Scenario files (TOML): schema, defaults and validation.

Every field has a default; unknown fields and bad values are errors naming the
file and the field. Units: SI, except where the field name says otherwise
(``_kmh``, ``_deg``, ``_kwh``); those are converted at the edge by callers.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import field
from pathlib import Path
from typing import Annotated, Any, Literal, Union

from pydantic import ConfigDict, Discriminator, Field, Tag, TypeAdapter, ValidationError
from pydantic.dataclasses import dataclass

from cosim import paths
from cosim.errors import CosimError, missing_package

#: every float must be finite (inf and nan in a file are errors), except where a field allows infinity
_STRICT = ConfigDict(extra="forbid", frozen=True, validate_default=True, allow_inf_nan=False)

#: field metadata of a path in the scenario file: relative paths are relative to the scenario's folder;
#: a "map" may also be a name under maps/, and a value starting with "builtin" is not a path
FILE_PATH = {"path": "file"}
MAP_PATH = {"path": "map"}

Point = tuple[float, float]

#: more checkpoints than this are refused: planning time grows with the legs (200 legs of 200 m: 5 s)
MAX_CHECKPOINTS = 1000
#: SUMO's --seed is a C int: 0 .. 2**31 - 1
MAX_SEED = 2**31 - 1
#: random demand beyond this is refused: SUMO cannot insert it on a campus-sized net, the backlog grows
MAX_VEHICLES_PER_HOUR = 10000.0
MAX_PERSONS_PER_HOUR = 10000.0
#: a road car's top speed (the FMU's v_max); more is a typo
MAX_SPEED_KMH = 250.0
#: the body grown by more than this is no longer a contact test
MAX_COLLISION_THRESHOLD_M = 5.0


class ScenarioError(CosimError, ValueError):
    """A scenario file (or something it points to) is invalid; the message says where and how to fix it."""


# --------------------------------------------------------------------------- sections
@dataclass(config=_STRICT)
class XYCheckpoint:
    """A checkpoint in world metres, written ``{x = .., y = ..}`` (``[x, y]`` is the same without a heading)."""

    x: float
    y: float
    #: the start's or the goal's heading (degrees CCW from east); left out: the direction of its lane
    heading_deg: float | None = None


@dataclass(config=_STRICT)
class LatLonCheckpoint:
    """A checkpoint in latitude/longitude (degrees), on a georeferenced map."""

    lat: float = Field(ge=-90.0, le=90.0)
    lon: float = Field(ge=-180.0, le=180.0)
    heading_deg: float | None = None


@dataclass(config=_STRICT)
class LaneCheckpoint:
    """A checkpoint on a SUMO edge (its rightmost car lane) or lane, ``pos_m`` along it (SUMO's lane position)."""

    pos_m: float = Field(ge=0.0)
    edge: str | None = None
    lane: str | None = None
    heading_deg: float | None = None

    def __post_init__(self) -> None:
        if (self.edge is None) == (self.lane is None):
            raise ValueError("give one of edge or lane (a SUMO id) with pos_m, not "
                             + ("both" if self.edge is not None else "neither"))


#: the formats a checkpoint may take, by the keys it has (one format per checkpoint)
CHECKPOINT_FORMATS = {"[x, y]": "a list of two world-metre numbers", "{x, y}": "x, y (world metres)",
                      "{lat, lon}": "lat, lon (degrees, georeferenced maps)",
                      "{edge|lane, pos_m}": "edge or lane (a SUMO id) and pos_m along it (maps with a net)"}
_FORMAT_KEYS = {"{x, y}": {"x", "y"}, "{lat, lon}": {"lat", "lon"}, "{edge|lane, pos_m}": {"edge", "lane", "pos_m"}}


def _checkpoint_format(value: Any) -> str | None:
    """The format tag of a checkpoint (raw data or a parsed one); None when its keys fit no single format."""
    for tag, cls in (("{x, y}", XYCheckpoint), ("{lat, lon}", LatLonCheckpoint), ("{edge|lane, pos_m}", LaneCheckpoint)):
        if isinstance(value, cls):
            return tag
    if isinstance(value, dict):
        fits = [tag for tag, keys in _FORMAT_KEYS.items() if keys & set(value)]
        return fits[0] if len(fits) == 1 else None
    return "[x, y]"


Checkpoint = Annotated[
    Union[Annotated[Point, Tag("[x, y]")], Annotated[XYCheckpoint, Tag("{x, y}")],
          Annotated[LatLonCheckpoint, Tag("{lat, lon}")], Annotated[LaneCheckpoint, Tag("{edge|lane, pos_m}")]],
    Discriminator(_checkpoint_format, custom_error_type="checkpoint_format",
                  custom_error_message="a checkpoint is one of: [x, y]; {x, y}; {lat, lon}; {edge or lane, pos_m} "
                                       "(a table may add heading_deg); its keys choose the format, so they must "
                                       "not mix two",
                  custom_error_context={})]


@dataclass(config=_STRICT)
class RouteConfig:
    """Checkpoints, start first, goal last: world metres, lat/lon or a SUMO edge/lane position (see Checkpoint).

    A start or end heading left out takes the direction of the lane its checkpoint snaps to
    (:func:`cosim.guidance.route_points.resolve_route`); one given (0 included) is kept. A resolved
    route (:attr:`resolved`) has world-metre points and both headings: what the planner and the run use.
    """

    checkpoints: list[Checkpoint] = Field(default_factory=list, max_length=MAX_CHECKPOINTS)
    start_heading_deg: float | None = None
    end_heading_deg: float | None = None

    def __post_init__(self) -> None:
        last = len(self.checkpoints) - 1
        for i, cp in enumerate(self.checkpoints):
            h = getattr(cp, "heading_deg", None)
            if h is None:
                continue
            if 0 < i < last:
                raise ValueError(f"route.checkpoints[{i}].heading_deg: only the start and the goal take a heading "
                                 "(the route between them follows the lanes); remove it")
            own = self.start_heading_deg if i == 0 else self.end_heading_deg
            name = "start_heading_deg" if i == 0 else "end_heading_deg"
            if own is not None:
                raise ValueError(f"route.checkpoints[{i}].heading_deg and route.{name} both give a heading: "
                                 "keep one of them")

    @property
    def resolved(self) -> bool:
        """Every checkpoint in world metres ([x, y]) and both headings known."""
        return (self.start_heading_deg is not None and self.end_heading_deg is not None
                and all(isinstance(cp, tuple) for cp in self.checkpoints))

    def _resolved_heading(self, name: str) -> float:
        value = getattr(self, name)
        if value is None or not self.resolved:
            raise ScenarioError(f"route.{name}: the route is not resolved yet (a checkpoint in lat/lon or on a lane, "
                                "or a heading to take from the lanes); resolve it on its map first with "
                                "cosim.report.scenario_check.resolve_scenario_route")
        return float(value)

    @property
    def start_heading_rad(self) -> float:
        return math.radians(self._resolved_heading("start_heading_deg"))

    @property
    def end_heading_rad(self) -> float:
        return math.radians(self._resolved_heading("end_heading_deg"))


@dataclass(config=_STRICT)
class PlannerConfig:
    """Guidance: safety matrix, dynamical Dijkstra, smoothing."""

    #: auto = lanes where the map has a SUMO net, else grid; lanes = along the net's car lanes (needs a net);
    #: grid = the heading lattice on the occupancy grid ("default" is its old name); seed = the seed's algorithm
    mode: Literal["auto", "lanes", "grid", "default", "seed"] = "auto"
    loss: Literal["velocity", "distance"] = "velocity"
    headings: Literal[8, 16] = 8
    #: planner grid spacing; None = the seed's floor(1 m / resolution) cells
    grid_spacing_m: float | None = Field(default=None, gt=0)
    #: cost weight rises towards road borders within this distance
    safe_distance_m: float = Field(default=0.5, ge=0)
    #: cells closer than this to off-road are forbidden; None = car half-width + position margin
    forbidden_distance_m: float | None = Field(default=None, ge=0)
    position_margin_m: float = Field(default=0.2, ge=0)
    sample_spacing_m: float = Field(default=0.05, gt=0)
    aware_distance_m: float = Field(default=10.0, gt=0)


@dataclass(config=_STRICT)
class VehicleConfig:
    """The ego car: which FMU, how its variables are named, car figures."""

    #: "builtin" = our vehicle FMU built from fmu/; else a path to any FMI 2/3 Co-Simulation FMU
    fmu: str = field(default="builtin", metadata=FILE_PATH)
    fmi_version: Literal[2, 3] = 2
    #: our variable name -> the FMU's name, for FMUs that name things differently
    variables: dict[str, str] = field(default_factory=dict)
    #: extra FMU parameters by (FMU) name, SI
    parameters: dict[str, float] = field(default_factory=dict)
    energy_J: float = Field(default=5e6, ge=0)
    max_speed_kmh: float = Field(default=20.0, gt=0, le=MAX_SPEED_KMH)
    collision_threshold_m: float = Field(default=0.1, ge=0, le=MAX_COLLISION_THRESHOLD_M)
    wheelbase_m: float = Field(default=2.2, gt=0)
    rear_overhang_m: float = Field(default=0.566, ge=0)
    front_overhang_m: float = Field(default=0.566, ge=0)
    width_m: float = Field(default=1.508, gt=0)
    mass_kg: float = Field(default=810.0, gt=0)
    idle_power_W: float = Field(default=1000.0, ge=0)
    max_accel_mps2: float = Field(default=3.3, gt=0)
    max_steer_rad: float = Field(default=0.7853981633974483, gt=0)
    max_steer_rate_radps: float = Field(default=1.5, gt=0)
    #: where the FMU's pose (x, y, x0, y0) is: this far ahead of the rear axle along the body (a
    #: centre-of-gravity pose: the CG's distance to the rear axle); 0 = the rear axle, as ours. The
    #: car's geometry is wheelbase_m and the overhangs above, also when the FMU has no single wheelbase
    #: variable (map L = "" and set its own, e.g. lf and lr, in [vehicle.parameters])
    pose_offset_m: float = Field(default=0.0, ge=-20.0, le=20.0)

    @property
    def max_speed_mps(self) -> float:
        """The speed limit of the car in m/s (the file says km/h)."""
        return self.max_speed_kmh / 3.6

    @property
    def front_offset_m(self) -> float:
        """From the rear axle (the pose's point) to the front bumper."""
        return self.wheelbase_m + self.front_overhang_m

    @property
    def length_m(self) -> float:
        """Bumper to bumper."""
        return self.rear_overhang_m + self.wheelbase_m + self.front_overhang_m


@dataclass(config=_STRICT)
class ControllerConfig:
    """Control: steering law, speed law and traffic-rule figures (SI)."""

    kind: Literal["avatar", "stanley", "pure_pursuit"] = "avatar"
    #: avatar look-ahead step (the avatar runs ceil(1/stp) samples ahead); "auto" = tune by simulation
    stp: float | Literal["auto"] = "auto"
    #: P gain of the steering-rate law: rate = gain * (target wheel angle - wheel angle), seed 10 1/s
    steering_gain: float = Field(default=10.0, gt=0)
    #: avatar wheel law: "distance" atan(L*dtheta/(0.75*d_avatar)), no offset on circles;
    #: "speed" the seed's atan(L*dtheta/v)
    avatar_wheel_law: Literal["distance", "speed"] = "distance"
    #: the avatar runs at least this time ahead at the car's speed (0 = the seed's fixed distance)
    avatar_min_lead_s: float = Field(default=0.5, ge=0)
    #: the wheel angle the seed's speed tiers judge: "path" the one the path needs over the next 2 m
    #: (noise-free), "command" the commanded one (seed)
    speed_tier_wheel: Literal["path", "command"] = "path"
    #: speed floor in the "speed" wheel law atan(L*dtheta/v), so a standing start does not saturate
    steer_speed_floor_mps: float = Field(default=1.0, gt=0)
    #: the energy speed cap is never below this (seed 1 m/s), except when a rule stops the car
    min_speed_cap_mps: float = Field(default=1.0, ge=0)
    #: planned stops use this share of the friction mu*g (the rest is margin for lag); 1 = full mu*g
    brake_planning_fraction: float = Field(default=0.8, gt=0, le=1)
    #: the car's front stops this far before a red-light or stop-sign zone
    stop_margin_m: float = Field(default=0.5, ge=0)
    #: the car's front stops this far before a person ahead
    person_margin_m: float = Field(default=1.5, ge=0)
    stop_sign_wait_s: float = Field(default=2.0, ge=0)
    #: a stop-sign detection this far (along the path) beyond the last sign stopped at is a new sign
    stop_sign_rearm_m: float = Field(default=3.0, ge=0)
    crosswalk_speed_mps: float = Field(default=2.0, gt=0)
    inherent_collision_speed_mps: float = Field(default=1.0, gt=0)
    #: car following: the front stops this far behind a vehicle ahead, and keeps this much more per m/s
    follow_standstill_gap_m: float = Field(default=2.5, ge=0)
    follow_headway_s: float = Field(default=1.5, ge=0)
    #: done when stopped within this distance of the goal (path end)
    goal_tolerance_m: float = Field(default=0.5, gt=0)
    #: farther than this from the path (estimate), the car stops until it is back or the path is replaced
    off_path_stop_m: float = Field(default=3.0, gt=0)
    #: Stanley cross-track gain k and softening speed: delta = dpsi + atan(k*e / (soft + v))
    stanley_gain: float = Field(default=2.5, gt=0)
    stanley_softening_mps: float = Field(default=1.0, gt=0)
    #: pure-pursuit look-ahead distance = max(min, gain*v)
    pure_pursuit_lookahead_gain_s: float = Field(default=1.0, ge=0)
    pure_pursuit_min_lookahead_m: float = Field(default=2.0, gt=0)


@dataclass(config=_STRICT)
class CameraConfig:
    """Camera footprint ahead of the car's front (seed: 3 m x 8 m)."""

    range_m: float = Field(default=3.0, gt=0)
    width_m: float = Field(default=8.0, gt=0)
    spacing_m: float = Field(default=0.1763, gt=0)
    #: a person in view raises the person flag when within the car's half-width plus this, sideways
    person_corridor_m: float = Field(default=1.0, ge=0)


@dataclass(config=_STRICT)
class LidarConfig:
    """Lidar trapezoid ahead of the car's front (seed: 0.25-2.75 m, 0.8 -> 4.8 m wide)."""

    min_range_m: float = Field(default=0.25, ge=0)
    range_m: float = Field(default=2.75, gt=0)
    near_width_m: float = Field(default=0.8, gt=0)
    far_width_m: float = Field(default=4.8, gt=0)
    #: sampling step of the footprint; None = fine enough to touch every grid cell (distances good to one cell)
    spacing_m: float | None = Field(default=None, gt=0)


@dataclass(config=_STRICT)
class SensorsConfig:
    gps_sigma_m: float = Field(default=0.1, ge=0)
    gps_rate_hz: float = Field(default=10.0, gt=0, le=10.0)
    gps_latency_s: float = Field(default=0.0, ge=0)
    compass_sigma_rad: float = Field(default=0.01, ge=0)
    odometry_drift_m: float = Field(default=0.005, ge=0)
    visual_odometry_sigma_rad: float = Field(default=0.001, ge=0)
    camera: CameraConfig = field(default_factory=CameraConfig)
    lidar: LidarConfig = field(default_factory=LidarConfig)
    #: other vehicles are looked for this far along the path ahead (at least camera.range_m)
    vehicle_range_m: float = Field(default=40.0, gt=0)
    #: ... and this far beyond half the car's width either side of the path
    vehicle_corridor_margin_m: float = Field(default=0.3, ge=0)


@dataclass(config=_STRICT)
class NavigationConfig:
    #: "ekf" = the fast unrolled EKF, "ekf_filterpy" = filterpy's EKF (reference), "ukf" = filterpy's UKF
    filter: Literal["ekf", "ekf_filterpy", "ukf"] = "ekf"
    #: chi-square probability beyond which a GPS fix is an outlier (kidnap detection)
    gate_probability: float = Field(default=0.9999, gt=0, lt=1)
    #: this many consecutive gated fixes that agree with each other = a kidnap (reset to GPS)
    kidnap_fixes: int = Field(default=3, ge=1)
    #: std of one odometry increment assumed by the filter; None = 3 x sensors.odometry_drift_m + 1 mm
    odometry_sigma_m: float | None = Field(default=None, gt=0)


@dataclass(config=_STRICT)
class PedestrianEvent:
    """A scripted pedestrian (the seed's kind): walks 20 m in duration_s from start."""

    start: Point
    heading_deg: float = 180.0
    start_time_s: float = Field(default=30.0, ge=0)
    duration_s: float = Field(default=5.0, gt=0)
    distance_m: float = Field(default=20.0, gt=0)

    @property
    def heading_rad(self) -> float:
        return math.radians(self.heading_deg)


@dataclass(config=_STRICT)
class WetRoadEvent:
    start_time_s: float = Field(default=0.0, ge=0)
    #: inf = the road never dries
    end_time_s: float = Field(default=float("inf"), ge=0, allow_inf_nan=True)
    mu: float = Field(default=0.5, gt=0, le=1.5)


@dataclass(config=_STRICT)
class KidnapEvent:
    time_s: float
    to: Point
    heading_deg: float = 0.0

    @property
    def heading_rad(self) -> float:
        return math.radians(self.heading_deg)


@dataclass(config=_STRICT)
class EventsConfig:
    wet_road: list[WetRoadEvent] = field(default_factory=list)
    dry_mu: float = Field(default=0.7, gt=0, le=1.5)
    speed_limit_kmh: float = Field(default=10.0, gt=0)
    pedestrians: list[PedestrianEvent] = field(default_factory=list)
    #: extra GPS-breakup polygons (world metres), added to the map's own zones
    gps_breakup_zones: list[list[Point]] = field(default_factory=list)
    random_breakup_probability: float = Field(default=0.0, ge=0, le=1)
    random_breakup_duration_s: float = Field(default=1.0, ge=0)
    kidnap: list[KidnapEvent] = field(default_factory=list)


@dataclass(config=_STRICT)
class TrafficConfig:
    vehicles_per_hour: float = Field(default=0.0, ge=0, le=MAX_VEHICLES_PER_HOUR)
    persons_per_hour: float = Field(default=0.0, ge=0, le=MAX_PERSONS_PER_HOUR)
    #: a SUMO route file instead of (or on top of) the random demand; relative to the scenario
    route_file: str | None = field(default=None, metadata=FILE_PATH)
    #: other traffic starts this many seconds before the ego (warm-up)
    warmup_s: float = Field(default=0.0, ge=0)


@dataclass(config=_STRICT)
class SimulationConfig:
    dt_s: float = Field(default=0.1, gt=0)
    seed: int = Field(default=1, ge=0, le=MAX_SEED)
    end_time_s: float = Field(default=600.0, gt=0)
    real_time: bool = False


@dataclass(config=_STRICT)
class TransportConfig:
    kind: Literal["zenoh", "inprocess"] = "zenoh"
    #: Zenoh endpoint the master listens on (loopback unless asked otherwise)
    endpoint: str = "tcp/127.0.0.1:7447"
    #: a Zenoh JSON5 config file (TLS, user/password) for runs across machines
    zenoh_config: str | None = field(default=None, metadata=FILE_PATH)
    node_timeout_s: float = Field(default=5.0, gt=0)
    #: how long the master waits for every node to join (and for set-up: map, plan) before failing
    startup_timeout_s: float = Field(default=60.0, gt=0)
    #: nodes started by hand (`cosim node NAME`) instead of by the master
    external_nodes: list[str] = field(default_factory=list)


@dataclass(config=_STRICT)
class Scenario:
    name: str = "scenario"
    description: str = ""
    #: a map name under maps/ (and sumo_nets/), or a path to a map folder
    map: str = field(default="campus", metadata=MAP_PATH)
    route: RouteConfig = field(default_factory=RouteConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    vehicle: VehicleConfig = field(default_factory=VehicleConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    sensors: SensorsConfig = field(default_factory=SensorsConfig)
    navigation: NavigationConfig = field(default_factory=NavigationConfig)
    events: EventsConfig = field(default_factory=EventsConfig)
    traffic: TrafficConfig = field(default_factory=TrafficConfig)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    transport: TransportConfig = field(default_factory=TransportConfig)


_ADAPTER = TypeAdapter(Scenario)


#: why a bound is what it is, added to the error of a value beyond it
_BOUND_REASONS = {
    "route.checkpoints": "planning time grows with every leg; split the route into several scenarios",
    "simulation.seed": "SUMO takes seeds 0 .. 2**31 - 1",
    "traffic.vehicles_per_hour": "SUMO cannot insert more on a campus-sized net: the backlog of waiting "
                                 "vehicles only grows; use a route file for heavier demand",
    "traffic.persons_per_hour": "SUMO cannot insert more on a campus-sized net: the backlog only grows",
    "vehicle.max_speed_kmh": "a road car's top speed",
    "vehicle.collision_threshold_m": "the car's body grown by this much is the contact test",
}


def _format_errors(where: str, err: ValidationError) -> str:
    lines = [f"{where}: invalid scenario"]
    for e in err.errors():
        # a checkpoint's format tag is not a field: route.checkpoints.1.lat, not route.checkpoints.1.{lat, lon}.lat
        loc = ".".join(str(p) for p in e["loc"] if p not in CHECKPOINT_FORMATS) or "(top level)"
        msg = str(e["msg"]).removeprefix("Value error, ")
        if e["type"] == "value_error" and msg.startswith(f"{loc}."):
            lines.append(f"  {msg}")  # the message names the field itself (a rule across fields)
        elif e["type"] == "extra_forbidden" or e["type"] == "unexpected_keyword_argument":
            lines.append(f"  {loc}: unknown field (check the spelling; see scenarios/*.toml for the fields)")
        else:
            got = e.get("input")
            got_r = repr(got)
            if isinstance(got, (list, tuple)) and len(got_r) > 80:
                got_r = f"{len(got)} items"
            elif len(got_r) > 80:
                got_r = got_r[:60] + "..."
            got_s = "" if isinstance(got, dict) else f" (got {got_r})"
            if e["type"] == "checkpoint_format" and isinstance(got, dict):
                got_s = f" (got keys {', '.join(map(str, got)) or 'none'})"
            reason = _BOUND_REASONS.get(loc) if e["type"] in ("less_than_equal", "too_long") else None
            lines.append(f"  {loc}: {msg}{got_s}" + (f": {reason}" if reason else ""))
    return "\n".join(lines)


def scenario_from_dict(data: dict[str, Any], where: str = "<scenario>") -> Scenario:
    try:
        return _ADAPTER.validate_python(data)
    except ValidationError as e:
        raise ScenarioError(_format_errors(where, e)) from None


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file. A bare name looks in scenarios/.

    Its relative paths are relative to its folder: pass :func:`scenario_folder` of the same ``path``
    as ``scenario_dir`` to what resolves them.
    """
    p = resolve_scenario_path(path)
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{p}: not valid TOML: {e}") from None
    return scenario_from_dict(data, where=str(p))


def scenario_folder(path: str | Path) -> Path:
    """The folder of a scenario file (a bare name looks in scenarios/): the base of its relative paths."""
    return resolve_scenario_path(path).parent


def resolve_scenario_path(path: str | Path) -> Path:
    p = Path(path)
    if p.is_file():
        return p
    for cand in (paths.SCENARIOS_DIR / p, paths.SCENARIOS_DIR / f"{p}.toml"):
        if cand.is_file():
            return cand
    raise ScenarioError(f"scenario {path}: no such file (looked in . and {paths.SCENARIOS_DIR})")


# --------------------------------------------------------------------------- serialising
def scenario_to_dict(sc: Scenario) -> dict[str, Any]:
    """The scenario as plain data (dicts, lists, strings, numbers): what was run. The model's own dump.

    The one serialiser: nodes get it over the bus (msgpack), the run id hashes it (JSON), and the run
    folder's scenario.toml is written from it (:func:`scenario_for_toml`). Infinities (a wet road that
    never dries) stay floats in all three: msgpack and TOML carry them, Python's json writes Infinity.
    """
    return _ADAPTER.dump_python(sc, mode="json")


def scenario_for_toml(sc: Scenario, scenario_dir: Path | None) -> dict[str, Any]:
    """The scenario as TOML-able data: None dropped, relative paths (fields marked FILE_PATH or MAP_PATH)
    made absolute against ``scenario_dir``, so the copy runs from anywhere."""
    d = scenario_to_dict(sc)
    if scenario_dir is not None:
        _absolute_paths(sc, d, Path(scenario_dir).resolve())
    return _drop_none(d)


def write_scenario_toml(sc: Scenario, scenario_dir: Path | None, path: Path) -> None:
    """Write the scenario as run (see :func:`scenario_for_toml`) to ``path``."""
    try:
        import tomli_w
    except ImportError:
        raise missing_package("tomli-w", "the run folder's scenario.toml") from None

    path.write_text(tomli_w.dumps(scenario_for_toml(sc, scenario_dir)))


def _absolute_paths(section: Any, data: dict[str, Any], base: Path) -> None:
    """Rewrite, in ``data`` (the dump of ``section``), the relative path fields as absolute ones."""
    for f in dataclasses.fields(section):
        value = getattr(section, f.name)
        if dataclasses.is_dataclass(value):
            _absolute_paths(value, data[f.name], base)
            continue
        kind = f.metadata.get("path")
        if kind is None or not value or Path(value).is_absolute() or value.startswith("builtin"):
            continue
        cand = (base / value).resolve()
        if kind == "file" or (cand / "grid.json").is_file():  # a map may also be a name under maps/
            data[f.name] = str(cand)


def _drop_none(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _drop_none(x) for k, x in value.items() if x is not None}
    if isinstance(value, list):
        return [_drop_none(x) for x in value]
    return value


# --------------------------------------------------------------------------- files a scenario points to
def resolve_map_dir(sc: Scenario, scenario_dir: Path | None) -> Path:
    """The map folder a scenario names: a path (relative to ``scenario_dir``, the scenario's folder) or maps/NAME."""
    cands = []
    if scenario_dir is not None:
        cands.append(Path(scenario_dir) / sc.map)
    cands += [Path(sc.map), paths.MAPS_DIR / sc.map]
    for c in cands:
        if (c / "grid.json").is_file():
            return c
    raise ScenarioError(
        f"map: {sc.map!r} is not a map folder "
        f"(looked for grid.json in {', '.join(str(c) for c in cands)}); "
        "build it with `cosim import` or `python maps/make_maps.py`")


def resolve_net_file(sc: Scenario, scenario_dir: Path | None) -> Path | None:
    """The SUMO net of the scenario's map (``scenario_dir``: the scenario's folder), or None if there is none.

    Looked for as sumo_nets/NAME/NAME.net.xml(.gz) beside the map folder's maps/ (a map imported
    with --out-root elsewhere), then in the project's sumo_nets/.
    """
    try:
        map_dir = resolve_map_dir(sc, scenario_dir)
    except ScenarioError:
        return net_file_of_map(None, Path(sc.map).name)
    return net_file_of_map(map_dir)


def net_file_of_map(map_dir: Path | None, name: str | None = None) -> Path | None:
    """The SUMO net of a map folder (sumo_nets/NAME/ beside its maps/, then the project's), or None."""
    name = name or map_dir.name
    roots = [map_dir.resolve().parent.parent / "sumo_nets"] if map_dir is not None else []
    roots.append(paths.SUMO_NETS_DIR)
    for root in roots:
        for c in (root / name / f"{name}.net.xml", root / name / f"{name}.net.xml.gz"):
            if c.is_file():
                return c
    return None
