"""A drawn road region -> a :class:`~cosim.world.road_graph.RoadGraph` of centre lines with widths.

The stages of :func:`road_graph_from_mask`: skeletonise the road mask into node pixel clusters
and pixel paths; measure each path's width; prune the spurs the skeleton grows at road ends and
corners, and specks of paint; cut roads where their width changes for good; merge junction
clusters closer than the roads are wide; then build the graph (simplified centre lines), reach
out to open road ends, give loops a mid node and join roads through pass-through nodes.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from cosim.errors import CosimError
from cosim.world.grid import OccupancyGrid
from cosim.world.polyline import arc_length, point_at_fraction, polyline_length
from cosim.world.road_graph import RoadGraph, RoadNode, RoadSegment, split_segment

_NB8 = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


def _skeleton_graph(road: np.ndarray) -> tuple[dict[int, np.ndarray], list[tuple[int, int, list[tuple[int, int]]]]]:
    """Skeleton of a road mask as node pixel clusters and pixel paths between them."""
    from scipy import ndimage
    from skimage.morphology import skeletonize

    sk = skeletonize(road)
    nb = ndimage.convolve(sk.astype(np.uint8), np.ones((3, 3), np.uint8), mode="constant") - sk.astype(np.uint8)
    deg = np.where(sk, nb, 0)
    node_px = sk & (deg != 2)
    labels, n_nodes = ndimage.label(node_px, structure=np.ones((3, 3)))
    h, w = sk.shape
    visited = np.zeros_like(sk, dtype=bool)
    paths: list[tuple[int, int, list[tuple[int, int]]]] = []
    clusters = {i: np.argwhere(labels == i) for i in range(1, n_nodes + 1)}

    def walk(start_node: int, r: int, c: int, prev: tuple[int, int]) -> None:
        path = [prev, (r, c)]
        while True:
            lab = int(labels[r, c])
            if lab:
                paths.append((start_node, lab, path))
                return
            if visited[r, c]:
                return
            visited[r, c] = True
            nxt = None
            for dr, dc in _NB8:
                rr, cc = r + dr, c + dc
                if not (0 <= rr < h and 0 <= cc < w) or not sk[rr, cc] or (rr, cc) == path[-2]:
                    continue
                if labels[rr, cc]:
                    if labels[rr, cc] != start_node or len(path) > 3:  # not straight back into the start
                        nxt = (rr, cc)
                        break
                elif not visited[rr, cc]:
                    nxt = (rr, cc)
            if nxt is None:
                return
            r, c = nxt
            path.append(nxt)

    for nid, pix in clusters.items():
        for r0, c0 in pix:
            for dr, dc in _NB8:
                r, c = r0 + dr, c0 + dc
                if 0 <= r < h and 0 <= c < w and sk[r, c] and not labels[r, c] and not visited[r, c]:
                    walk(nid, r, c, (int(r0), int(c0)))
    # closed loops without any junction: cut each at one pixel
    rest = sk & ~visited & ~node_px
    loop_labels, n_loops = ndimage.label(rest, structure=np.ones((3, 3)))
    for i in range(1, n_loops + 1):
        pix = np.argwhere(loop_labels == i)
        if len(pix) < 8:
            continue
        r0, c0 = map(int, pix[0])
        n_nodes += 1
        labels[r0, c0] = n_nodes
        clusters[n_nodes] = np.array([[r0, c0]])
        for dr, dc in _NB8:
            r, c = r0 + dr, c0 + dc
            if 0 <= r < h and 0 <= c < w and sk[r, c] and not labels[r, c] and not visited[r, c]:
                walk(n_nodes, r, c, (r0, c0))
                break
    return clusters, paths


#: Holes in the road smaller than this are gaps between drawn polygons, not traffic islands.
MIN_ISLAND_AREA_M2 = 10.0


def _fill_small_holes(road: np.ndarray, max_cells: float) -> np.ndarray:
    """The road mask with enclosed off-road specks (fewer than ``max_cells`` cells) filled in."""
    from scipy import ndimage

    holes, n = ndimage.label(~road)
    if n == 0:
        return road
    sizes = np.bincount(holes.ravel())
    border = np.unique(np.concatenate([holes[0], holes[-1], holes[:, 0], holes[:, -1]]))
    small = sizes < max_cells
    small[0] = False
    small[border] = False
    return road | small[holes]


def _inner_median(widths: np.ndarray) -> float:
    """Median of the middle half (the ends run into junction areas and read too wide)."""
    n = len(widths)
    inner = widths[n // 4: max(n // 4 + 1, 3 * n // 4)]
    return float(np.median(inner)) if len(inner) else float(np.median(widths))


#: A road not connected to any other and shorter than this is a speck of paint, not a road.
MIN_ISOLATED_ROAD_M = 10.0
#: A road is cut where its width departs from the running piece's width by more than this ...
WIDTH_CHANGE_M = 1.0
WIDTH_CHANGE_REL = 0.15
#: ... over at least this length; pieces are at least this long.
WIDTH_RUN_M = 15.0


def _width_breaks(xy: np.ndarray, widths: np.ndarray, margin_m: float) -> list[int]:
    """Indices along a centre line where the road width changes for good (none near the ends)."""
    from scipy.ndimage import median_filter

    s = arc_length(xy)
    total = s[-1]
    if total < 2 * WIDTH_RUN_M + 2 * margin_m:
        return []
    step = max(total / max(len(s) - 1, 1), 1e-6)
    w = median_filter(np.asarray(widths, float), size=max(3, int(3.0 / step) | 1), mode="nearest")
    breaks: list[int] = []
    run_start = int(np.searchsorted(s, margin_m))
    stop = int(np.searchsorted(s, total - margin_m))
    i = run_start
    while i < stop:
        j_ref = int(np.searchsorted(s, s[run_start] + WIDTH_RUN_M))
        ref = float(np.median(w[run_start:max(j_ref, run_start + 1)]))
        tol = max(WIDTH_CHANGE_M, WIDTH_CHANGE_REL * ref)
        j = int(np.searchsorted(s, s[i] + WIDTH_RUN_M))
        if j >= stop:
            break
        if s[i] - s[run_start] >= WIDTH_RUN_M and np.all(np.abs(w[i:j] - ref) > tol):
            breaks.append(i)
            run_start = i
        i += 1
    return breaks


def _simplify(xy: np.ndarray, tol_m: float) -> np.ndarray:
    """Douglas-Peucker on a world polyline, keeping both ends."""
    if len(xy) <= 2:
        return xy
    pts = np.round(xy * 1000).astype(np.int64).reshape(-1, 1, 2)
    out = cv2.approxPolyDP(pts.astype(np.float32), tol_m * 1000, False).reshape(-1, 2) / 1000.0
    out[0], out[-1] = xy[0], xy[-1]
    return out


@dataclass(eq=False)  # compared by identity: pieces are removed from lists one object at a time
class _Piece:
    """A skeleton path between node clusters ``a`` and ``b``: centre line (world), length and widths."""

    a: int
    b: int
    xy: np.ndarray
    length_m: float
    #: the road's width: the median over the middle half of ``widths_m``
    width_m: float
    #: the road's width at each point of ``xy``
    widths_m: np.ndarray


@dataclass
class _Clusters:
    """The skeleton's node clusters by label: pixels, centre, half road width and degree, and which
    of them are cuts made where a road's width changes."""

    pixels: dict[int, np.ndarray]
    centre_xy: dict[int, np.ndarray]
    half_width_m: dict[int, float]
    degree: dict[int, int]
    width_cuts: set[int]


def road_graph_from_mask(grid: OccupancyGrid, road: np.ndarray | None = None,
                         junction_names: dict[str, np.ndarray] | None = None,
                         simplify_m: float = 0.25) -> RoadGraph:
    """Centre lines of the road region (skeleton) as a graph of nodes and segments with widths.

    Spurs the skeleton grows at road ends and corners are pruned; junction clusters closer than
    the roads are wide are merged; ``junction_names`` (name -> world xy) names the nearest nodes.
    """
    road = grid.drivable() if road is None else np.asarray(road, bool)
    res = grid.resolution_m
    road = _fill_small_holes(road, MIN_ISLAND_AREA_M2 / (res * res))
    clusters, pieces = _skeleton_pieces(grid, road)
    _prune_spurs(pieces, clusters)
    _drop_specks(pieces, clusters)
    _cut_at_width_changes(grid, pieces, clusters)
    root_of = _merge_close_junctions(pieces, clusters)
    graph = _assemble_graph(pieces, clusters, root_of, simplify_m)
    _reach_open_ends(graph, grid, road)
    _split_loops(graph)
    # a node between exactly two roads is not a junction: join them
    for nid in list(graph.nodes):
        _dissolve_if_pass_through(graph, nid)
    if junction_names:
        _name_nodes(graph, junction_names)
    return graph


def _skeleton_pieces(grid: OccupancyGrid, road: np.ndarray) -> tuple[_Clusters, list[_Piece]]:
    """The skeleton of the road mask as node clusters and pieces between them, with widths."""
    res = grid.resolution_m
    dist_px = cv2.distanceTransform(road.astype(np.uint8), cv2.DIST_L2, 5)
    pixels, paths = _skeleton_graph(road)
    if not paths:
        raise CosimError("the road region has no centre line to build a net from (is it empty or tiny?)")
    centre = {i: grid.cell_to_world(pix.mean(axis=0)) for i, pix in pixels.items()}
    half_w = {i: float(max(dist_px[tuple(p)] for p in pix)) * res for i, pix in pixels.items()}
    pieces = []
    for a, b, path in paths:
        xy = grid.cell_to_world(np.array(path, float))
        # a road n cells wide has its centre cell ~(n + 1) / 2 cells from the nearest off-road cell
        widths = res * (2.0 * np.array([dist_px[int(r), int(c)] for r, c in path]) - 1.0)
        pieces.append(_Piece(a, b, xy, polyline_length(xy), _inner_median(widths), widths))
    degree = {i: 0 for i in pixels}
    for p in pieces:
        degree[p.a] += 1
        degree[p.b] += 1
    return _Clusters(pixels, centre, half_w, degree, set()), pieces


def _remove_piece(pieces: list[_Piece], piece: _Piece, clusters: _Clusters) -> None:
    pieces.remove(piece)
    clusters.degree[piece.a] -= 1
    clusters.degree[piece.b] -= 1


def _prune_spurs(pieces: list[_Piece], clusters: _Clusters) -> None:
    """Drop short pieces from a junction to a dead end, shorter than the road is wide (skeleton spurs)."""
    deg, half_w = clusters.degree, clusters.half_width_m
    changed = True
    while changed:
        changed = False
        for p in list(pieces):
            for end, other in ((p.a, p.b), (p.b, p.a)):
                if deg[end] == 1 and deg[other] >= 3 and p.length_m < max(p.width_m, 2 * half_w[other]) + 1.0:
                    _remove_piece(pieces, p, clusters)
                    changed = True
                    break
            if changed:
                break


def _drop_specks(pieces: list[_Piece], clusters: _Clusters) -> None:
    """Drop roads on their own shorter than a car could use."""
    deg = clusters.degree
    for p in [x for x in pieces if deg[x.a] == 1 and deg[x.b] == 1 and x.length_m < MIN_ISOLATED_ROAD_M]:
        _remove_piece(pieces, p, clusters)


def _cut_at_width_changes(grid: OccupancyGrid, pieces: list[_Piece], clusters: _Clusters) -> None:
    """Cut a road whose width changes along it where it changes: each piece gets its own lanes."""
    next_id = max(clusters.pixels) + 1
    for p in list(pieces):
        xy, widths = p.xy, p.widths_m
        cuts = _width_breaks(xy, widths, margin_m=max(clusters.half_width_m[p.a], clusters.half_width_m[p.b]) + 2.0)
        if not cuts:
            continue
        pieces.remove(p)
        bounds = [0, *cuts, len(xy) - 1]
        ends = [p.a]
        for i in cuts:
            clusters.pixels[next_id] = np.array([grid.world_to_cell(xy[i])])
            clusters.centre_xy[next_id] = xy[i]
            clusters.half_width_m[next_id] = 0.5 * float(widths[i])
            clusters.degree[next_id] = 2
            clusters.width_cuts.add(next_id)
            ends.append(next_id)
            next_id += 1
        ends.append(p.b)
        for k in range(len(bounds) - 1):
            i0, i1 = bounds[k], bounds[k + 1]
            part = xy[i0:i1 + 1]
            pieces.append(_Piece(ends[k], ends[k + 1], part, polyline_length(part),
                                 _inner_median(widths[i0:i1 + 1]), widths[i0:i1 + 1]))


def _merge_close_junctions(pieces: list[_Piece], clusters: _Clusters) -> dict[int, int]:
    """Cluster -> the root of its group, junction clusters joined by a piece shorter than their road width merged."""
    parent = {i: i for i in clusters.pixels}

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    deg, half_w = clusters.degree, clusters.half_width_m
    for p in list(pieces):
        if p.a != p.b and deg[p.a] >= 3 and deg[p.b] >= 3 and p.length_m < max(half_w[p.a], half_w[p.b]) * 2.0:
            ra, rb = find(p.a), find(p.b)
            if ra != rb:
                parent[rb] = ra
    return {i: find(i) for i in clusters.pixels}


def _assemble_graph(pieces: list[_Piece], clusters: _Clusters, root_of: dict[int, int],
                    simplify_m: float) -> RoadGraph:
    """One node per used group of clusters (n0, n1, ...), one segment per piece (r0, r1, ...)."""
    groups: dict[int, list[int]] = {}
    for i, root in root_of.items():
        groups.setdefault(root, []).append(i)
    graph = RoadGraph()
    node_of: dict[int, str] = {}
    used = {root_of[p.a] for p in pieces} | {root_of[p.b] for p in pieces}
    k = 0
    for root, members in sorted(groups.items()):
        if root not in used:
            continue
        xy = np.mean([clusters.centre_xy[m] for m in members], axis=0)
        d = sum(clusters.degree[m] for m in members)
        nid = f"n{k}"
        k += 1
        kind = "end" if d <= 1 else ("split" if all(m in clusters.width_cuts for m in members) else "junction")
        graph.nodes[nid] = RoadNode(nid, xy, kind)
        for m in members:
            node_of[m] = nid
    k = 0
    for p in pieces:
        u, v = node_of[root_of[p.a]], node_of[root_of[p.b]]
        if u == v and p.length_m < 4 * p.width_m:
            continue  # a tiny loop inside a merged junction
        pts = _simplify(p.xy, simplify_m)
        pts = np.concatenate([[graph.nodes[u].xy], pts[1:-1], [graph.nodes[v].xy]])
        sid = f"r{k}"
        k += 1
        graph.segments[sid] = RoadSegment(sid, u, v, pts, p.width_m)
    return graph


def _reach_open_ends(graph: RoadGraph, grid: OccupancyGrid, road: np.ndarray) -> None:
    """Move each dead end out to the end of the drawn road: the skeleton stops half a road width short."""
    res = grid.resolution_m
    for node in graph.nodes.values():
        if node.kind != "end":
            continue
        seg = next((sg for sg in graph.segments.values() if node.id in (sg.u, sg.v)), None)
        if seg is None:
            continue
        xy = seg.xy if seg.v == node.id else seg.xy[::-1]
        d = xy[-1] - xy[-2]
        d = d / max(float(np.linalg.norm(d)), 1e-9)
        step = 0.0
        while step < seg.width_m and grid.lookup(xy[-1] + (step + res) * d, outside=0) != 0 and \
                road[tuple(np.clip(grid.world_to_cell(xy[-1] + (step + res) * d), 0, np.array(road.shape) - 1))]:
            step += res
        node.xy = xy[-1] + step * d
        if seg.v == node.id:
            seg.xy[-1] = node.xy
        else:
            seg.xy[0] = node.xy


def _split_loops(graph: RoadGraph) -> None:
    """Give a road that starts and ends at the same node a mid node: SUMO needs from != to."""
    for sid in [s for s, seg in graph.segments.items() if seg.u == seg.v]:
        seg = graph.segments[sid]
        split_segment(graph, sid, point_at_fraction(seg.xy, 0.5), kind="split")


def _dissolve_if_pass_through(graph: RoadGraph, nid: str) -> None:
    """Join the two roads through ``nid`` into one when nothing marks the node and the road does not change."""
    node = graph.nodes[nid]
    if node.kind in ("split", "crossing") or node.tls or node.stop:
        return
    touching = [s for s in graph.segments.values() if nid in (s.u, s.v)]
    if len(touching) != 2 or touching[0].id == touching[1].id:
        return
    s1, s2 = touching
    if s1.u == s1.v or s2.u == s2.v:
        return
    a = s1.xy if s1.v == nid else s1.xy[::-1]
    start = s1.u if s1.v == nid else s1.v
    b = s2.xy if s2.u == nid else s2.xy[::-1]
    end = s2.v if s2.u == nid else s2.u
    if start == end:
        return  # would make a loop onto one node
    if s1.speed_mps != s2.speed_mps or abs(s1.width_m - s2.width_m) > WIDTH_CHANGE_REL * max(s1.width_m, s2.width_m):
        return  # a real change of the road: keep the node
    del graph.segments[s1.id], graph.segments[s2.id]
    merged = RoadSegment(s1.id, start, end, np.concatenate([a, b[1:]]),
                         float((s1.width_m * s1.length_m() + s2.width_m * s2.length_m())
                               / max(s1.length_m() + s2.length_m(), 1e-9)), s1.speed_mps)
    graph.segments[merged.id] = merged
    del graph.nodes[nid]


def _name_nodes(graph: RoadGraph, names: dict[str, np.ndarray], reach_m: float = 15.0) -> None:
    """Rename the node nearest each named point (within ``reach_m``) after it."""
    ids = list(graph.nodes)
    for name, xy in names.items():
        d = [float(np.linalg.norm(graph.nodes[i].xy - xy)) for i in ids]
        if not d:
            return
        j = int(np.argmin(d))
        if d[j] <= reach_m and name not in graph.nodes and ids[j].startswith("n"):
            node = graph.nodes.pop(ids[j])
            node.id = name
            graph.nodes[name] = node
            for s in graph.segments.values():
                s.u = name if s.u == ids[j] else s.u
                s.v = name if s.v == ids[j] else s.v
            ids[j] = name
