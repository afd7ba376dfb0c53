"""A road graph -> netconvert plain XML (nodes, edges, connections with crossings), the netconvert
options for nets built from drawings, and the light zones of the grid linked to the built net's signals.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Sequence

import numpy as np

from cosim.errors import CosimError
from cosim.world.grid import Zone
from cosim.world.net_raster import light_links
from cosim.world.polyline import project_point
from cosim.world.road_graph import RoadGraph

SIDEWALK_WIDTH_M = 2.0


def _fmt(xy: np.ndarray) -> str:
    """A shape attribute: "x,y x,y ...", metres to the millimetre."""
    return " ".join(f"{x:.3f},{y:.3f}" for x, y in xy)


def write_plain_xml(graph: RoadGraph, folder: Path, sidewalks: bool = True) -> tuple[Path, Path, Path]:
    """netconvert plain XML (nodes, edges, connections with crossings) of a road graph."""
    folder.mkdir(parents=True, exist_ok=True)
    nod = ['<nodes>']
    for n in graph.nodes.values():
        if n.tls:
            typ = "traffic_light"
        elif n.stop:
            typ = "priority_stop"
        elif n.kind == "end":
            typ = "dead_end"
        else:
            typ = "priority"
        nod.append(f'    <node id="{n.id}" x="{n.xy[0]:.3f}" y="{n.xy[1]:.3f}" type="{typ}"/>')
    nod.append("</nodes>")
    edg = ['<edges>']
    for s in graph.segments.values():
        for eid, u, v, xy in ((s.id, s.u, s.v, s.xy), (f"-{s.id}", s.v, s.u, s.xy[::-1])):
            prio = 1 if eid in graph.stop_edges else 2
            side = f' sidewalkWidth="{SIDEWALK_WIDTH_M:.2f}"' if sidewalks else ""
            edg.append(f'    <edge id="{eid}" from="{u}" to="{v}" priority="{prio}" numLanes="{s.lanes_per_direction}" '
                       f'speed="{s.speed_mps:.3f}" width="{s.lane_width_m:.3f}" spreadType="right"'
                       f'{side} shape="{_fmt(xy)}"/>')
    edg.append("</edges>")
    con = ['<connections>']
    for node, sid, width in graph.crossings:
        con.append(f'    <crossing node="{node}" edges="{sid} -{sid}" priority="true" width="{min(width, 6.0):.2f}"/>')
    con.append("</connections>")
    paths_out = (folder / "net.nod.xml", folder / "net.edg.xml", folder / "net.con.xml")
    for p, lines in zip(paths_out, (nod, edg, con)):
        p.write_text("\n".join(lines) + "\n")
    return paths_out


#: netconvert options for nets built from drawings (our world frame kept as is).
NETCONVERT_PLAIN_OPTIONS = (
    "--offset.disable-normalization", "true",
    "--no-turnarounds.except-deadend", "true",
    "--walkingareas", "true",
    "--junctions.corner-detail", "5",
    "--tls.default-type", "static",
    # the seed's lights change every ~10 s (9.9 s red, 10 s green): a 20 s cycle where crossings allow it
    "--tls.cycle.time", "20",
    "--default.sidewalk-width", f"{SIDEWALK_WIDTH_M}",
)


def link_light_zones(net, zones: Sequence[Zone], light_edges: Sequence[tuple[str, str]],
                     lefthand: bool = False) -> list[Zone]:
    """Light zones with tls id and link index filled in (zone k of ``zones`` goes with ``light_edges[k]``;
    ``lefthand``: a lane with no straight link follows the near-side turn, left)."""
    lights = light_links(net, lefthand)
    out = []
    for z, (node, edge_id) in zip(zones, light_edges):
        try:
            edge = net.getEdge(edge_id)
        except KeyError:
            raise CosimError(f"light zone {z.name!r}: the net has no edge {edge_id} (internal error)") from None
        c = np.asarray(z.polygon_xy_m, float).mean(axis=0) if z.polygon_xy_m else None
        cands = [l for l in edge.getLanes() if l.getID() in lights]
        if not cands:
            raise CosimError(f"light zone {z.name!r}: junction {node} has no signal on edge {edge_id}")
        if c is not None:
            cands.sort(key=lambda l: project_point(np.asarray(l.getShape(), float), c)[0])
        tls_id, link_index = lights[cands[0].getID()]
        out.append(replace(z, tls_id=tls_id, link_index=link_index))
    return out
