"""`cosim import net` and `cosim import sumocfg`: an existing SUMO network (and a configuration's demand) -> a map.

The net is taken as it is (copied; gunzipped when it is ``.net.xml.gz``), so a configuration's
route and TLS files still fit it. netconvert touches it only when asked to change it: for the
other side of the road (``--lefthand`` / ``--righthand``, or chosen from the net's location,
:mod:`.traffic_side`), or to widen car lanes narrower than the car needs. From there the import
goes the way of ``cosim import osm`` (:mod:`.net_import`): grid, lint, ``import.json``.
A configuration's route and additional files are copied beside the net (:mod:`.sumo_material`),
so every run on the map loads them.
"""

from __future__ import annotations

import gzip
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

from cosim.errors import CosimError
from cosim.world.import_staging import ImportTargets, StagedBuild, staged_build
from cosim.world.net_import import NetImportResult, count_warnings, widen_narrow_lanes, write_map
from cosim.world.net_lanes import net_georeference, read_net
from cosim.world.net_raster import RasterOptions
from cosim.world.sumo_material import MATERIAL_DIR, SumoMaterial, write_sumo_material
from cosim.world.sumo_tools import run_netconvert
from cosim.world.sumocfg import SumoConfig, check_xml, read_sumocfg
from cosim.world.traffic_side import TrafficSide, choose_traffic_side, net_is_lefthand

NET_SUFFIXES = (".net.xml", ".net.xml.gz")


class SumoImportError(CosimError):
    """A SUMO net or configuration that cannot be imported."""


@dataclass
class SumoImportResult(NetImportResult):
    source_file: Path | None = None
    material: SumoMaterial | None = None

    def extra_lines(self) -> list[str]:
        m = self.material
        if m is None:
            return []
        lines = [f"SUMO material (every run on this map loads it): {len(m.route_files)} route file(s), "
                 f"{len(m.additional_files)} additional file(s) in {m.folder / MATERIAL_DIR}"]
        replaced = m.origin.get("replaced_by_scenario", {})
        if replaced:
            lines.append("the scenario's values win over the configuration's: "
                         + ", ".join(f"{k} -> {v}" for k, v in replaced.items()))
        others = sorted(set(m.origin.get("not_taken", {})) - set(replaced))
        if others:
            lines.append(f"options of {m.origin.get('config')} not carried over: {', '.join(others)}")
        begin = float(m.origin.get("begin_s", 0.0))
        if begin > 0:  # runs start at SUMO time 0; the warm-up steps SUMO alone up to the ego's start
            lines.append(f"{m.origin.get('config')} begins at {begin:g} s: set traffic.warmup_s = {begin:g} in a "
                         "scenario for the car to start when its demand does")
        return lines


def check_net_path(path: Path) -> Path:
    path = Path(path)
    if not path.name.lower().endswith(NET_SUFFIXES):
        raise SumoImportError(f"{path}: expected a SUMO network ({' or '.join(NET_SUFFIXES)}); for a configuration "
                              "use `cosim import sumocfg FILE.sumocfg`, for OSM `cosim import osm`")
    check_xml(path, "SUMO net")
    return path


def _net_side(src: Path, net, requested: bool | None) -> TrafficSide:
    """The side asked for; else the net's own when it is left-hand; else from its location."""
    if requested is None and net_is_lefthand(src):
        return TrafficSide(True, "the net is left-hand (lefthand=\"true\"; --righthand converts it)")
    geo = net_georeference(net)
    box = tuple(geo["orig_boundary_deg"]) if geo is not None else None
    return choose_traffic_side(requested, box)


def _place_net(build: StagedBuild, src: Path, side: TrafficSide, src_lefthand: bool) -> tuple[str, list[str]]:
    """The net into the build, as it is or converted to ``side``; netconvert's log and the options used."""
    if side.lefthand != src_lefthand:
        options = ["--lefthand", "true" if side.lefthand else "false"]
        log = run_netconvert(["-s", str(src), *options], build.net_file,
                             what=f"{side.name}-hand net of {src.name}", header_options=["-s", src.name, *options])
        return log, options
    if src.name.lower().endswith(".gz"):
        with gzip.open(src, "rb") as f, build.net_file.open("wb") as out:
            shutil.copyfileobj(f, out)
    else:
        shutil.copyfile(src, build.net_file)
    return "", []


def _copy_material(build: StagedBuild, cfg: SumoConfig) -> SumoMaterial:
    """The configuration's route and additional files copied into the build's net folder, and their record."""
    folder = build.net_dir / MATERIAL_DIR
    folder.mkdir()
    used: set[str] = set()

    def copy(p: Path) -> str:
        name = p.name
        k = 1
        while name in used:  # two files of one name from different folders
            k += 1
            name = f"{k}_{p.name}"
        used.add(name)
        shutil.copyfile(p, folder / name)
        return f"{MATERIAL_DIR}/{name}"

    additional = tuple(copy(p) for p in cfg.additional_files)
    routes = tuple(copy(p) for p in cfg.route_files)
    material = SumoMaterial(build.net_dir, routes, additional, cfg.origin())
    write_sumo_material(material)
    return material


def import_net(net_file: str | Path, name: str, *, resolution_m: float = 0.2, out_root: str | Path | None = None,
               raster: RasterOptions | None = None, lefthand: bool | None = None,
               config: SumoConfig | None = None) -> SumoImportResult:
    """An existing SUMO net -> ``<root>/sumo_nets/NAME/NAME.net.xml`` and ``<root>/maps/NAME/``.

    ``lefthand``: True / False builds a left- / right-hand net; None keeps a left-hand net and
    chooses from the location otherwise. ``config``: the configuration the net comes from; its
    route and additional files are copied beside the net.
    """
    t0 = time.perf_counter()
    targets = ImportTargets.under(name, out_root, error=SumoImportError)
    src = check_net_path(Path(net_file))
    net_in = read_net(src)
    side = _net_side(src, net_in, lefthand)
    with staged_build(targets) as build:
        t_nc = time.perf_counter()
        log, options = _place_net(build, src, side, net_is_lefthand(src))
        net = read_net(build.net_file) if options else net_in
        widening = widen_narrow_lanes(build, net, what=f"net of {src.name}",
                                      header_options=["-s", src.name, *options])
        net, log = widening.net, log + widening.log
        netconvert_s = time.perf_counter() - t_nc
        build.write_netconvert_log(log or f"{src.name} taken as it is (no netconvert pass)\n")
        material = _copy_material(build, config) if config is not None else None
        kind = "sumocfg" if config is not None else "sumo_net"
        written = write_map(build, net, resolution_m=resolution_m, raster=raster, traffic_side=side, widening=widening,
                            source={"kind": kind, "file": (config.path if config else src).name,
                                    "net": f"sumo_nets/{name}/{name}.net.xml", "netconvert_options": options},
                            record={"source": (config.path if config else src).name, "net": src.name,
                                    "netconvert_s": round(netconvert_s, 3),
                                    **({"sumo_material": material.to_json()} if material else {})})
        build.publish()
    final_material = (SumoMaterial(targets.net_dir, material.route_files, material.additional_files, material.origin)
                      if material is not None else None)
    return SumoImportResult(name=name, net_file=targets.net_file, map_dir=targets.map_dir, grid=written.grid,
                            lint=written.lint, netconvert_s=netconvert_s, raster_s=written.raster_s,
                            total_s=time.perf_counter() - t0, netconvert_warnings=count_warnings(log),
                            traffic_side=side, source_file=config.path if config else src, material=final_material)


def import_sumocfg(config_file: str | Path, name: str, **kw) -> SumoImportResult:
    """A SUMO configuration -> the map of its net (:func:`import_net`) with its route and additional files."""
    cfg = read_sumocfg(config_file)
    if not cfg.net_file.name.lower().endswith(NET_SUFFIXES):
        raise SumoImportError(f"the net of {cfg.path} is {cfg.net_file}: expected a SUMO network "
                              f"({' or '.join(NET_SUFFIXES)})")
    return import_net(cfg.net_file, name, config=cfg, **kw)
