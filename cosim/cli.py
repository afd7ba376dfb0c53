"""The `cosim` command. Each command is a thin shell over the parts; errors exit non-zero."""

from __future__ import annotations

import sys
from enum import Enum
from pathlib import Path
from typing import Annotated, Optional

import typer

from cosim.errors import CosimError, Interrupted

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="gnc-cosim: closed-loop GNC co-simulation of an autonomous electric car.",
                  epilog="Exit codes: 0 done, 2 bad input (the message names the field and the fix), "
                         "3 a part is missing, 4 a node failed, 130 interrupted (Ctrl-C), 143 stopped (SIGTERM). A tour: README.md.")
import_app = typer.Typer(no_args_is_help=True, help="Import a map: OSM extract, SUMO net or configuration, drawn map, "
                                                   "or a seed map folder.")
app.add_typer(import_app, name="import")
scenario_app = typer.Typer(no_args_is_help=True, help="Write scenario files.")
app.add_typer(scenario_app, name="scenario")


class Transport(str, Enum):
    zenoh = "zenoh"
    inprocess = "inprocess"


class FmiVersion(str, Enum):
    two = "2"
    three = "3"
    both = "both"


def _fail(message: str, code: int = 2) -> None:
    typer.secho(message, err=True, fg=typer.colors.RED)
    raise typer.Exit(code)


def _refuse_overwrite(name: str, root: Optional[Path], force: bool, source: Optional[Path] = None,
                      scenario: bool = False) -> None:
    """An import never replaces an existing map (or its net, or scenario) unless --force: `--name campus`
    would otherwise overwrite a shipped map. Re-importing a drawn map into its own folder is allowed."""
    from cosim import paths
    from cosim.world.import_staging import check_import_name

    check_import_name(name)        # before the folders: `--name ..` is a bad name, not an existing folder
    base = Path(root) if root is not None else paths.PROJECT_ROOT
    targets = [base / "maps" / name, base / "sumo_nets" / name]
    if scenario:
        targets.append((base / "scenarios" if root is not None else paths.SCENARIOS_DIR) / f"{name}.toml")
    if source is not None and Path(source).resolve() == targets[0].resolve():
        return  # the drawing's own folder: rebuilding its grid and net is what is asked
    existing = [str(t) for t in targets if t.exists()]
    if existing and not force:
        raise CosimError(f"--name {name}: {' and '.join(existing)} already exist{'s' if len(existing) == 1 else ''}; "
                         "choose another --name, or add --force to replace them")


@app.command()
def run(
    scenario: Annotated[Optional[str], typer.Argument(
        help="scenario file or name under scenarios/ (default: campus_lights_stops)")] = None,
    transport: Annotated[Optional[Transport], typer.Option(
        help="override the scenario's transport: zenoh = one process per node, inprocess = one process")] = None,
    out: Annotated[Optional[Path], typer.Option(help="output folder (default runs/<scenario>-<time>)")] = None,
    gui: Annotated[bool, typer.Option(help="show the run live in sumo-gui, paced to the wall clock (needs a display)")] = False,
    real_time: Annotated[bool, typer.Option("--real-time", help="pace the loop to the wall clock (--gui does)")] = False,
    progress: Annotated[bool, typer.Option(help="show a progress bar")] = True,
    plots: Annotated[bool, typer.Option(help="write the plots after the run")] = True,
    animation: Annotated[bool, typer.Option(help="render the animation after the run")] = True,
    keep_traffic: Annotated[bool, typer.Option("--keep-traffic", help="keep traffic.npz (other vehicles, persons, "
                                               "light colours per tick) for a replay, also with --no-animation "
                                               "(the animation keeps it anyway)")] = False,
    live: Annotated[bool, typer.Option("--live", help="publish each tick on the run's own live bus (live.json in "
                                       "the run folder) for `cosim studio` to watch and pace")] = False,
    live_wait: Annotated[float, typer.Option("--live-wait", help="with --live: hold the first tick until a viewer "
                                             "attaches, at most this many seconds")] = 0.0,
) -> None:
    """Run a scenario closed-loop and write the run's outputs (runs/<scenario>-<UTC time>/ unless --out)."""
    from cosim.master import DEFAULT_SCENARIO
    from cosim.report.scenario_check import require_net_file
    from cosim.scenario import load_scenario, resolve_scenario_path

    # what would fail at SUMO's start fails here, before planning, tuning and starting the nodes
    if out is not None:  # checked again under the folder's lock when the run starts
        from cosim.run_guard import check_run_folder
        check_run_folder(out)
    if gui:
        from cosim.traffic import require_display
        require_display()
    scenario_file = resolve_scenario_path(scenario or DEFAULT_SCENARIO)
    sc = load_scenario(scenario_file)
    require_net_file(sc, scenario_file.parent, str(scenario_file))
    from cosim.vehicle import check_vehicle
    check_vehicle(sc.vehicle, scenario_file.parent)  # FMU and variable map
    # sumo-gui's own delay does not pace TraCI steps: unpaced, a GUI run is over before it can be watched
    run_command(scenario, transport=transport.value if transport else None, out=out, gui=gui,
                real_time=real_time or gui, progress=progress, plots=plots, animation=animation, live=live,
                live_wait_s=live_wait, keep_traffic=keep_traffic)


def run_command(scenario, transport=None, out=None, gui=False, real_time=False, progress=True,
                plots=True, animation=True, live=False, live_wait_s=0.0, keep_traffic=False) -> None:
    """`cosim run` after its checks: load, run, print where the outputs are and the key figures.

    A failed run raises (non-zero exit) after saying where its log so far is.
    """
    from cosim.master import DEFAULT_SCENARIO, RunOptions, default_out_dir, run_scenario
    from cosim.scenario import load_scenario, scenario_folder

    scenario = scenario or DEFAULT_SCENARIO
    sc = load_scenario(scenario)
    opt = RunOptions(transport=transport, out=out, gui=gui, real_time=True if real_time else None,
                     progress=progress, plots=plots, animation=animation, keep_traffic=keep_traffic or None)
    if opt.out is None:
        opt.out = default_out_dir(sc)
    publisher = None
    if live:  # the bus layer's tick observer: the master never knows who watches
        from cosim.bus.live import LivePublisher
        publisher = opt.tick_observer = LivePublisher(opt.out, sc.simulation.dt_s, wait_for_viewer_s=live_wait_s)
    try:
        result = run_scenario(sc, scenario_folder(scenario), opt)
        if publisher is not None:
            publisher.close({"reached_goal": result.reached_goal, "end_reason": result.end_reason})
            publisher = None
    except KeyboardInterrupt as e:
        why = e.describe() if isinstance(e, Interrupted) else "interrupted (Ctrl-C, SIGINT)"
        kept = (f"its log so far is in {opt.out}" if (Path(opt.out) / "log.csv").is_file()
                else "it stopped before its first tick: no log was written")
        print(f"{why}: the run stopped; {kept}", file=sys.stderr, flush=True)
        raise typer.Exit(e.exit_code if isinstance(e, Interrupted) else 130) from None  # 143 for SIGTERM
    except CosimError:
        if (Path(opt.out) / "log.csv").is_file():
            print(f"the run's log so far is in {opt.out}", file=sys.stderr, flush=True)
        raise
    finally:
        if publisher is not None:
            publisher.close({"reached_goal": False, "end_reason": "error"})
    s = result.summary
    print(f"run {s['run_id']} ({s['transport']}): {result.end_reason}; "
          f"{s['sim_time_s']:.1f} s simulated in {s['wall_time_s']:.1f} s ({s['real_time_factor']:.0f}x real time), "
          f"{s['distance_driven_m']:.1f} m driven, cross-track error rms {s['cross_track_error_rms_m']:.2f} m, "
          f"collisions {s['collisions']} ({contact_counts(s)}), red lights run {s['red_lights_run']}")
    if not result.reached_goal:
        print(f"the car did NOT reach the goal ({result.end_reason})")
    if result.outcome is not None:
        from cosim.report.outcome import outcome_text
        print(outcome_text(result.outcome))
    print(f"outputs: {result.out_dir} (report.md says what happened)")


def contact_counts(summary: dict) -> str:
    """'road_edge 1, vehicle 0, person 0, SUMO ego collisions 0': the contacts by kind for the last line."""
    kinds = summary.get("contacts_by_kind") or {}
    text = ", ".join(f"{k} {n}" for k, n in kinds.items())
    sumo = summary.get("sumo_ego_collisions")
    if sumo is not None and sumo.get("count") is not None:
        text += f", SUMO ego collisions {sumo['count']}"
    return text


@app.command()
def plan(
    scenario: Annotated[str, typer.Argument(help="scenario file or name")],
    json_out: Annotated[bool, typer.Option("--json", help="print the figures as JSON (DESIGN keys)")] = False,
    plot: Annotated[Optional[Path], typer.Option(help="where to write the plan plot (PNG, or a folder)")] = None,
    geojson: Annotated[Optional[Path], typer.Option(
        help="also write the path as GeoJSON lon/lat (georeferenced maps: campus, OSM imports)")] = None,
) -> None:
    """Guidance only: plan, smooth, print the predicted table.

    The figures (DESIGN's keys): distance_m, the smoothed path's length; predicted_duration_s, the time along
    the predicted speed profile; mean_velocity_kmh = distance_m / predicted_duration_s, the mean speed along
    the path; speed_kmh = the straight line from the path's first to its last sample / predicted_duration_s
    (the seed's "speed": how fast the car nears the goal as the crow flies, so it is lower on a winding
    route); initial/final_orientation_error_deg, the median path heading over the first 1 m / last 2 m
    against the requested start/end heading. In seed mode, seed_statistics gives the same keys as the seed
    computes them (its G10 step 8), beside ours.
    """
    import json

    import numpy as np

    from cosim.report.plan_plot import plan_scenario, plan_table, plot_plan, plot_target, write_plan_geojson
    from cosim.report.scenario_check import load_map_of, resolve_scenario_route
    from cosim.scenario import ScenarioError, load_scenario, resolve_scenario_path

    scenario_file = resolve_scenario_path(scenario)
    sc = load_scenario(scenario_file)
    _, grid = load_map_of(sc, scenario_file.parent, str(scenario_file))
    try:
        sc = resolve_scenario_route(sc, scenario_file.parent, grid=grid)
    except CosimError as e:
        raise ScenarioError(f"{scenario_file}: {e}") from None
    if geojson is not None and not grid.georeference:  # say so before planning
        from cosim.world.georef import GeoreferenceError
        raise GeoreferenceError(f"--geojson: map {grid.name!r} of {scenario_file} has no georeference, so its "
                                "path has no lat/lon: drop --geojson, give the map's drawing a two_points scale "
                                "or an anchor, or use an OSM import")
    try:
        grid, result = plan_scenario(sc, scenario_file.parent, grid=grid)
    except CosimError as e:  # the planner's message names the checkpoint; this names the file too
        named = CosimError(f"{scenario_file}: {e}")
        named.exit_code = e.exit_code
        raise named from None
    for w in result.warnings:
        typer.secho(f"warning: {w}", err=True, fg=typer.colors.YELLOW)
    figures = result.metrics.to_json()
    if "seed_statistics" in result.extras:  # seed mode: the seed's own figures, with the plan's key names
        figures["seed_statistics"] = dict(result.extras["seed_statistics"])
    if json_out:
        typer.echo(json.dumps(figures, indent=1))
    else:
        typer.echo(plan_table(figures, f"plan {sc.name} on {grid.name} ({result.mode} mode, "
                                       f"{sc.planner.loss} loss, {len(result.path.checkpoints_xy)} checkpoints)"))
    if plot is not None:
        out = plot_plan(grid, result, plot_target(plot, sc.name), sc.vehicle.max_speed_kmh, title=f"{sc.name}",
                        checkpoints_xy=np.asarray(sc.route.checkpoints, float))
        typer.secho(f"plot: {out}", err=True)
    if geojson is not None:
        typer.secho(f"geojson: {write_plan_geojson(grid, result, geojson, sc.name)}", err=True)


@app.command()
def check(scenario: Annotated[str, typer.Argument(help="scenario file or name")]) -> None:
    """Validate a scenario and everything it points to, and print a summary."""
    from cosim.report.scenario_check import check_scenario
    from cosim.scenario import ScenarioError
    from cosim.vehicle import check_vehicle

    report = check_scenario(scenario, vehicle_check=check_vehicle)
    for line in report.summary:
        typer.echo(line)
    for w in report.warnings:
        typer.secho(f"warning: {w}", err=True, fg=typer.colors.YELLOW)
    if report.errors:
        raise ScenarioError(f"{len(report.errors)} problem(s):\n" + "\n".join(f"  {e}" for e in report.errors))
    typer.secho(f"ok: {report.where}", fg=typer.colors.GREEN)


@app.command()
def show(
    target: Annotated[str, typer.Argument(help="a map name/folder or a scenario")],
    out: Annotated[Path, typer.Option(help="PNG to write")],
    around: Annotated[Optional[str], typer.Option(help="crop to a square around X,Y (world metres); needs --radius")] = None,
    radius: Annotated[Optional[float], typer.Option(help="half the side of the --around square (m)")] = None,
) -> None:
    """Draw a map (or a scenario: its checkpoints, headings and planned route, cropped to it): occupancy
    legend, axes in metres, scale bar, and street names and lane directions where the map has a net."""
    from cosim.report.map_show import show as show_map

    shown = show_map(target, out, around=around, radius_m=radius)
    for w in shown.warnings:
        typer.secho(f"warning: {w}", err=True, fg=typer.colors.YELLOW)
    sc, grid, (w, h) = shown.scenario, shown.grid, shown.size_px
    what = f"scenario {sc.name}, {len(sc.route.checkpoints)} checkpoints, on " if sc else ""
    win = shown.window_xy_m
    crop = f"; x {win[0]:.0f}..{win[2]:.0f}, y {win[1]:.0f}..{win[3]:.0f} m shown" if win else ""
    typer.echo(f"wrote {shown.path} ({w} x {h} px): {what}map {grid.name}, "
               f"{grid.extent_m[0]:.1f} m x {grid.extent_m[1]:.1f} m{crop}"
               + ("" if shown.has_net else "; no SUMO net: no street names or lane arrows"))


@scenario_app.command("new")
def scenario_new(
    map_ref: Annotated[str, typer.Argument(metavar="MAP", help="a map name under maps/ or a map folder (with a SUMO net)")],
    start: Annotated[str, typer.Option("--from", help="start: lat,lon (x,y with --xy) or a street name of the net")],
    goal: Annotated[str, typer.Option("--to", help="goal: lat,lon (x,y with --xy) or a street name")],
    out: Annotated[Path, typer.Option(help="the scenario file to write (.toml)")],
    via: Annotated[Optional[list[str]], typer.Option(help="a point to pass on the way (repeat for more)")] = None,
    xy: Annotated[bool, typer.Option("--xy", help="points are world metres x,y instead of lat,lon")] = False,
    force: Annotated[bool, typer.Option(help="replace --out if it exists")] = False,
) -> None:
    """A scenario from two points: checkpoints on lane centres, headings along the lanes, the route planned."""
    from cosim.report.scenario_new import new_scenario

    if out.exists() and not force:
        raise CosimError(f"--out {out} already exists; choose another file, or add --force to replace it")
    made = new_scenario(map_ref, start, goal, via or [], out, xy_mode=xy)
    for note in made.notes:
        typer.echo(note)
    typer.echo(f"wrote {made.path}: {len(made.scenario.route.checkpoints)} checkpoints, planned "
               f"{made.distance_m:.0f} m, predicted {made.predicted_duration_s:.0f} s; next: "
               f"cosim check {made.path}, cosim run {made.path}")


@import_app.command("osm")
def import_osm(
    file: Annotated[Path, typer.Argument(help=".osm, .osm.xml or .osm.gz extract")],
    name: Annotated[str, typer.Option(help="name of the map (sumo_nets/NAME, maps/NAME)")],
    resolution: Annotated[float, typer.Option(help="grid resolution, m per cell")] = 0.2,
    bbox: Annotated[Optional[str], typer.Option(help="south,west,north,east: download from Overpass first")] = None,
    out_root: Annotated[Optional[Path], typer.Option(help="write DIR/sumo_nets/NAME and DIR/maps/NAME (default: the project)")] = None,
    crop: Annotated[bool, typer.Option(help="crop the net to the extract's <bounds>")] = False,
    overpass_url: Annotated[str, typer.Option(help="Overpass API endpoint for --bbox")] = "https://overpass-api.de/api/interpreter",
    speed_zone_below: Annotated[float, typer.Option(help="lanes slower than this (km/h) become speed-limit zones")] = 20.0,
    force: Annotated[bool, typer.Option(help="replace an existing map (and net) of that name")] = False,
    max_osm_mb: Annotated[float, typer.Option(help="refuse more OSM XML than this, MB after gunzip (a gzip bomb)",
                                              min=0.001)] = 256.0,
    lefthand: Annotated[Optional[bool], typer.Option("--lefthand/--righthand", help=LEFTHAND_HELP)] = None,
) -> None:
    """OSM extract -> sumo_nets/NAME (netconvert) and maps/NAME (rasterised grid). With --bbox, FILE is where the download goes."""
    from cosim.world.osm import download_overpass, import_osm, parse_bbox

    _refuse_overwrite(name, out_root, force)
    if bbox is not None:
        box = parse_bbox(bbox)
        typer.echo(f"downloading {bbox} from {overpass_url} -> {file}")
        download_overpass(box, file, url=overpass_url)
    from cosim.world.net_raster import RasterOptions

    result = import_osm(file, name, resolution_m=resolution, out_root=out_root, crop_to_bounds=crop,
                        raster=RasterOptions(speed_zone_below_kmh=speed_zone_below), max_xml_mb=max_osm_mb,
                        lefthand=lefthand)
    for line in result.report_lines():
        typer.echo(line)


#: the --lefthand/--righthand flag of the net-building imports
LEFTHAND_HELP = ("build a left-hand (--lefthand, netconvert's lefthand option) or right-hand net; default: chosen "
                 "from the map's location (left-hand inside a left-hand-traffic country of "
                 "cosim/world/data/lefthand_countries.json; a net that is already left-hand stays so)")


#: the same flag of the imports of drawn maps (drawing, seed), which have a location only when georeferenced
LEFTHAND_DRAWN_HELP = ("build a left-hand (--lefthand) or right-hand net; default: right-hand, unless the drawing is "
                       "georeferenced (a two_points scale or an anchor) inside a left-hand-traffic country of "
                       "cosim/world/data/lefthand_countries.json")


IMPORT_NET_HELP = (
    "An existing SUMO net -> sumo_nets/NAME (the net as it is) and maps/NAME (rasterised grid, lint).\n\n"
    "The net is copied unchanged unless it must go to the other side of the road or has car lanes too narrow "
    "for the car (then netconvert converts or patches it). Scenarios on the map drive its lanes, lights and "
    "crossings as SUMO defines them.")
IMPORT_SUMOCFG_HELP = (
    "A SUMO configuration -> the map of its net (as `import net`); every run on the map loads its route and "
    "additional files.\n\n"
    "The route files (vehicles, persons: the traffic) and additional files (TLS programs, vehicle types, ...) "
    "are copied to sumo_nets/NAME/sumo/ and listed in sumo_nets/NAME/sumo_material.json; a scenario on the map "
    "gets them on top of its own traffic. The scenario's simulation.dt_s and simulation.seed win over the "
    "configuration's step-length and seed; its begin/end times and other options are not taken (the import "
    "lists them).")


def _sumo_import_command(importer: str, file_help: str):
    """The `cosim import net|sumocfg` command calling ``cosim.world.sumo_import.<importer>`` (same options)."""

    def command(
        file: Path,
        name: Annotated[str, typer.Option(help="name of the map (sumo_nets/NAME, maps/NAME)")],
        resolution: Annotated[float, typer.Option(help="grid resolution, m per cell")] = 0.2,
        out_root: Annotated[Optional[Path], typer.Option(
            help="write DIR/sumo_nets/NAME and DIR/maps/NAME (default: the project)")] = None,
        speed_zone_below: Annotated[float, typer.Option(
            help="lanes slower than this (km/h) become speed-limit zones")] = 20.0,
        force: Annotated[bool, typer.Option(help="replace an existing map (and net) of that name")] = False,
        lefthand: Annotated[Optional[bool], typer.Option("--lefthand/--righthand", help=LEFTHAND_HELP)] = None,
    ) -> None:
        from cosim.world import sumo_import
        from cosim.world.net_raster import RasterOptions

        _refuse_overwrite(name, out_root, force)
        result = getattr(sumo_import, importer)(file, name, resolution_m=resolution, out_root=out_root,
                                                lefthand=lefthand,
                                                raster=RasterOptions(speed_zone_below_kmh=speed_zone_below))
        for line in result.report_lines():
            typer.echo(line)

    # the annotations are strings (postponed evaluation) that typer resolves in this module's globals; the
    # argument's own help is this call's, so it goes in as an object
    command.__annotations__["file"] = Annotated[Path, typer.Argument(help=file_help)]
    return command


import_app.command("net", help=IMPORT_NET_HELP)(_sumo_import_command(
    "import_net", "a SUMO network, .net.xml or .net.xml.gz (netedit, netgenerate, netconvert)"))
import_app.command("sumocfg", help=IMPORT_SUMOCFG_HELP)(_sumo_import_command(
    "import_sumocfg", "a SUMO configuration (.sumocfg): its net, route and additional files"))


@import_app.command("drawing")
def import_drawing(
    folder: Annotated[Path, typer.Argument(help="folder with the image and its annotation JSON")],
    name: Annotated[str, typer.Option(help="name of the map")],
    out_root: Annotated[Optional[Path], typer.Option(help="write DIR/sumo_nets/NAME and DIR/maps/NAME (default: the project)")] = None,
    force: Annotated[bool, typer.Option(help="replace an existing map (and net) of that name")] = False,
    lefthand: Annotated[Optional[bool], typer.Option("--lefthand/--righthand", help=LEFTHAND_DRAWN_HELP)] = None,
) -> None:
    """Drawn map (image + annotation polygons) -> grid + SUMO net (into the drawing's own folder: rebuilt in place)."""
    from cosim.world.drawing_import import import_drawing as build

    _refuse_overwrite(name, out_root, force, source=folder)
    result = build(folder, name, out_root=out_root, lefthand=lefthand)
    for line in result.report_lines():
        typer.echo(line)


@import_app.command("seed")
def import_seed(
    folder: Annotated[Path, typer.Argument(help="a seed map folder (occupancy_matrix.mat, ...)")],
    name: Annotated[str, typer.Option(help="name of the map")],
    out_dir: Annotated[Optional[Path], typer.Option(
        "--out-dir", "--out-root",
        help="write DIR/maps/NAME, DIR/sumo_nets/NAME and DIR/scenarios/NAME.toml instead of the project's")] = None,
    net: Annotated[bool, typer.Option(help="also build the SUMO net from the seed's road polygons")] = True,
    force: Annotated[bool, typer.Option(help="replace an existing map, net and scenario of that name")] = False,
    lefthand: Annotated[Optional[bool], typer.Option("--lefthand/--righthand", help=LEFTHAND_DRAWN_HELP)] = None,
) -> None:
    """A seed simulator map folder -> grid (+ SUMO net, + scenario replaying its route)."""
    from cosim import paths
    from cosim.world.seed_import import import_seed as run_import

    _refuse_overwrite(name, out_dir, force, scenario=True)

    maps_dir = out_dir / "maps" if out_dir else paths.MAPS_DIR
    scenarios_dir = out_dir / "scenarios" if out_dir else paths.SCENARIOS_DIR
    seed, map_dir, scen_path = run_import(folder, name, maps_dir, scenarios_dir, build_net=net, lefthand=lefthand)
    g = seed.grid
    typer.echo(f"map {map_dir}: {g.extent_m[0]:.1f} m x {g.extent_m[1]:.1f} m, {g.width} x {g.height} cells at "
               f"{g.resolution_m} m, {len(g.zones)} zones, georeference {'yes' if g.georeference else 'no'}")
    typer.echo(f"scenario {scen_path}: {len(seed.checkpoints_xy_m)} checkpoints, replays the seed's route")
    if net:
        linked = [f"{z.name} -> {z.tls_id}:{z.link_index}" for z in g.zones if z.tls_id]
        typer.echo(f"SUMO net: {maps_dir.parent / 'sumo_nets' / name / (name + '.net.xml')}; light zones: "
                   + (", ".join(linked) or "none linked"))
        typer.echo(seed.traffic_side.report_line())
    else:
        typer.echo(f"SUMO net: not built; `cosim import drawing {map_dir} --name {name}` builds it from the seed's "
                   "polygons (and re-rasterises them), or rerun this with --net")


@app.command("build-fmu")
def build_fmu(
    fmi: Annotated[FmiVersion, typer.Option(help="FMI version to build")] = FmiVersion.both,
    force: Annotated[bool, typer.Option(help="rebuild even if up to date")] = False,
) -> None:
    """Build the vehicle FMU(s) from fmu/ into fmu/build/."""
    from cosim.vehicle.build import build_all

    versions = (2, 3) if fmi == FmiVersion.both else (int(fmi.value),)
    for result in build_all(versions, force=force):
        typer.echo(f"{'built' if result.built else 'up to date'}: {result.path}")


@app.command()
def node(
    name: Annotated[str, typer.Argument(help="guidance, sensors, navigation or control (or echo, to test a link)")],
    connect: Annotated[str, typer.Option(help="Zenoh endpoint of the master, e.g. tcp/127.0.0.1:7447")] = "tcp/127.0.0.1:7447",
    zenoh_config: Annotated[Optional[Path], typer.Option(help="Zenoh JSON5 config (TLS, auth)")] = None,
    secret_file: Annotated[Optional[Path], typer.Option(
        help="the run's bus.secret that the master prints (re-read for each run), or a folder of runs "
             "(e.g. runs/): the bus.secret each master names in it; default: $COSIM_BUS_SECRET")] = None,
    once: Annotated[bool, typer.Option("--once", help="serve one run, then exit (default: serve run after run "
                                                      "until stopped)")] = False,
) -> None:
    """Serve one node over Zenoh for a run started elsewhere (a scenario's transport.external_nodes).

    The node serves only runs whose secret it holds, one at a time, and keeps serving the next run until
    stopped (Ctrl-C), unless --once.
    """
    import os

    from cosim.bus.auth import SECRET_ENV, SecretSource
    from cosim.bus.nodes import make_node
    from cosim.bus.zenoh_node import serve_node

    make_node(name)  # an unknown name fails here, before connecting
    secrets = SecretSource(secret_file, os.environ.get(SECRET_ENV))
    code = serve_node(name, connect, secrets, config_file=zenoh_config, once=once)
    raise typer.Exit(code)


@app.command()
def sweep(
    spec: Annotated[Path, typer.Argument(help="sweep file (TOML): base scenario, [axes], seeds (README: Sweeps)")],
    out: Annotated[Optional[Path], typer.Option(
        help="sweep folder (default runs/sweep-<spec>-<time>); an earlier sweep's folder resumes it")] = None,
    address: Annotated[Optional[str], typer.Option(
        help="Dask scheduler to join, e.g. tcp://10.0.0.5:8786 (default: DASK_SCHEDULER_ADDRESS, else a local "
             "cluster on 127.0.0.1)")] = None,
    workers: Annotated[Optional[int], typer.Option(help="local cluster: worker processes (at most the cores)")] = None,
    progress: Annotated[bool, typer.Option(help="show a progress bar over the runs")] = True,
) -> None:
    """Run many variations of a scenario (axes over its fields, seeds) on a Dask cluster; write sweep.csv."""
    from cosim.sweep.runner import sweep_command

    sweep_command(spec, out, address=address, workers=workers, progress=progress)


@app.command()
def compare(
    run_dirs: Annotated[list[Path], typer.Argument(help="run folders, or a sweep folder (all its runs)")],
    out: Annotated[Optional[Path], typer.Option(help="where compare.csv and compare.png go "
                                                     "(default runs/compare-<time>)")] = None,
) -> None:
    """Key figures of runs side by side, time per control reason, and their paths and speeds overlaid."""
    from cosim.report.compare import compare_command

    compare_command(run_dirs, out)


@app.command()
def export(
    run_dir: Annotated[Path, typer.Argument(help="a run folder written by `cosim run`")],
    mcap: Annotated[bool, typer.Option("--mcap", help="write the run as MCAP with Foxglove's schemas")] = False,
    out: Annotated[Optional[Path], typer.Option(help="file to write (default RUN_DIR/run.mcap)")] = None,
    check: Annotated[bool, typer.Option(help="read the file back and check every message against its schema")] = True,
) -> None:
    """Export a run for robotics tools: --mcap writes pose, footprint, path, traffic, lights and the log's
    time series as MCAP (open it in Foxglove: README, Export)."""
    if not mcap:
        _fail("cosim export: choose a format: --mcap (the only one so far)")
    from cosim.report.mcap_check import check_mcap
    from cosim.report.mcap_export import export_mcap

    path, counts = export_mcap(run_dir, out)
    typer.echo(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB): " + ", ".join(f"{t} {n}" for t, n in counts.items()))
    if check:
        checked = check_mcap(path)
        typer.echo(f"checked: {sum(n for _, n in checked.values())} messages on {len(checked)} topics match "
                   "their schemas")


@app.command()
def studio(
    host: Annotated[str, typer.Option(help="address to listen on (loopback by default; anything else is reachable "
                                           "from other machines)")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="port to listen on")] = 8765,
    root: Annotated[Optional[Path], typer.Option(help="the folder holding maps/, sumo_nets/, scenarios/, runs/ "
                                                      "(default: the project)")] = None,
    dirs: Annotated[Optional[list[Path]], typer.Option("--dir", help="another folder the studio may read and "
                                                                     "write (repeat for more)")] = None,
    browser: Annotated[bool, typer.Option(help="open the studio in a browser when one is available")] = True,
) -> None:
    """The web app: draw a map, build a scenario, plan, run and watch it live, replay and compare runs."""
    from cosim.studio.serve import studio_command

    studio_command(host=host, port=port, root=root, dirs=dirs, open_browser=browser)


def main() -> None:
    """Console entry point: user errors print one clear message and exit non-zero."""
    try:
        app()
    except CosimError as e:
        typer.secho(f"error: {e}", err=True, fg=typer.colors.RED)
        sys.exit(e.exit_code)
    except OSError as e:  # a path that cannot be read or written (--out, --plot, ...): the system's words, no traceback
        import os

        if os.environ.get("COSIM_DEBUG") == "1":
            raise
        what = f"{e.strerror}: {e.filename}" if e.strerror and e.filename else str(e)
        typer.secho(f"error: {what} (check the path and its permissions; COSIM_DEBUG=1 shows where it happened)",
                    err=True, fg=typer.colors.RED)
        sys.exit(2)
    except KeyboardInterrupt as e:
        typer.secho(e.describe() if isinstance(e, Interrupted) else "interrupted", err=True)
        sys.exit(e.exit_code if isinstance(e, Interrupted) else 130)


if __name__ == "__main__":
    main()
