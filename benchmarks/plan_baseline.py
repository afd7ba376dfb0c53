"""Plain-Python baselines of the planner searches (heapq, no compilation), for benchmarks/plan.py.

Same states, moves, update rules and costs as the compiled cores in
cosim.guidance.core; they exist to measure what the compilation buys and to
cross-check the cores on small maps. Not used by the package.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

SEED_MOVES = [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)]


def lattice_search_heapq(edge_ok, weight, mark, moves, move_len, move_angle, max_turn,
                         start_node, start_heading, start_v, start_om, start_cost, free_start,
                         target_node, target_heading, loss, gain_per_cell, wide_turn_rad=math.inf):
    """heapq A* over (node, heading, wide-turn flag): returns (reached, states from the first move to the goal)."""
    n_nodes, H = edge_ok.shape
    rows, cols = weight.shape
    edge_ok = edge_ok.tolist()
    weight = weight.tolist()
    mark = mark.tolist()
    moves = [tuple(m) for m in moves.tolist()]
    move_len = move_len.tolist()
    move_angle = move_angle.tolist()
    tr, tc = divmod(target_node, cols)
    cost: dict[int, float] = {}
    parent: dict[int, int] = {}
    vel: dict[int, float] = {}
    om: dict[int, float] = {}
    closed: set[int] = set()
    heap: list[tuple[float, int]] = []

    def step(vp, omp, costp, h_prev, h, r, c):
        if h_prev < 0:
            turn = math.pi / 4.0
        else:
            turn = abs(move_angle[h] - move_angle[h_prev])
            if turn > math.pi:
                turn = 2.0 * math.pi - turn
        if vp < 0.05:
            v = 0.05
        elif turn > 1e-12:
            v = vp * math.cos(turn)
        else:
            v = min(1.0, vp * (1.0 + gain_per_cell * move_len[h]))
        v *= mark[r][c]
        o = 0.5 * omp + turn
        if loss == 0:
            st = ((1.0 - v) * (1.0 - v) + (1.0 + o) * (1.0 + o)) * move_len[h]
        else:
            st = move_len[h]
        return v, o, costp + st * (1.0 + weight[r][c]), turn

    def relax(u_cost, u_v, u_om, h_prev, node, h, par, wide):
        r0, c0 = divmod(node, cols)
        r, c = r0 + moves[h][0], c0 + moves[h][1]
        v, o, cc, turn = step(u_v, u_om, u_cost, h_prev, h, r, c)
        if turn > wide_turn_rad and wide:
            return
        t = ((r * cols + c) * H + h) * 2 + (1 if turn > wide_turn_rad else 0)
        if t in closed:
            return
        if cc < cost.get(t, math.inf):
            cost[t], parent[t], vel[t], om[t] = cc, par, v, o
            heapq.heappush(heap, (cc + math.hypot(r - tr, c - tc), t))

    for h in range(H):
        if not free_start and h != start_heading:
            continue
        if free_start and start_heading >= 0:
            dh = (h - start_heading) % H
            if min(dh, H - dh) > max_turn:
                continue
        if edge_ok[start_node][h]:
            relax(start_cost, start_v, start_om, start_heading, start_node, h, -2, False)
    while heap:
        _, u = heapq.heappop(heap)
        if u in closed:
            continue
        closed.add(u)
        node, h0 = divmod(u >> 1, H)
        if node == target_node and (target_heading < 0 or h0 == target_heading):
            out = []
            while u >= 0:
                out.append(u)
                u = parent[u]
            return True, out[::-1]
        for dh in range(-max_turn, max_turn + 1):
            h = (h0 + dh) % H
            if edge_ok[node][h]:
                relax(cost[u], vel[u], om[u], h0, node, h, u, u & 1)
    return False, []


def seed_search_heapq(free, drivable, weight, mark, start, target, first_move, loss, straight_gain):
    """heapq Dijkstra over cells with the seed's rules (lazy deletion instead of the seed's heap update).

    Returns (reached, list of (row, col) from after the start to the target).
    """
    rows, cols = free.shape
    free = free.tolist()
    drivable = drivable.tolist()
    weight = weight.tolist()
    mark = mark.tolist()
    cos45 = math.cos(math.pi / 4)
    s = start[0] * cols + start[1]
    tgt = target[0] * cols + target[1]
    cost = {s: 0.0}
    dist = {s: 0.0}
    prev = {s: -1}
    vel = {s: 0.0}
    om = {s: 0.0}
    closed: set[int] = set()
    heap = [(0.0, 0, s)]
    order = 1
    first = first_move is not None
    while heap:
        c_u, _, u = heapq.heappop(heap)
        if u in closed or c_u != cost[u]:
            continue
        closed.add(u)
        if u == tgt:
            out = []
            while u != s:
                out.append(divmod(u, cols))
                dr, dc = SEED_MOVES[prev[u]]
                r, c = divmod(u, cols)
                u = (r - dr) * cols + (c - dc)
            return True, out[::-1]
        ur, uc = divmod(u, cols)
        pm = prev[u]
        for m in range(8):
            if pm >= 0 and (m - pm) % 8 not in (0, 1, 7):
                continue
            r, c = ur + SEED_MOVES[m][0], uc + SEED_MOVES[m][1]
            if not (0 <= r < rows and 0 <= c < cols) or not free[r][c] or not drivable[r][c]:
                continue
            if first and m != first_move:
                continue
            vp = vel[u]
            turned = m != pm
            v = 0.05 if vp < 0.05 else (vp * cos45 if turned else min(1.0, vp * straight_gain))
            v *= mark[r][c]
            o = 0.5 * om[u] + (math.pi / 4 if turned else 0.0)
            dd = dist[u] + (math.sqrt(2) if m % 2 else 1.0)
            lv = cost[u] + (1 - v) ** 2 + (1 + o) ** 2 if loss == 0 else dd
            cc = lv * (1.0 + weight[r][c])
            t = r * cols + c
            if t in closed or cc >= cost.get(t, math.inf):
                continue
            cost[t], dist[t], prev[t], vel[t], om[t] = cc, dd, m, v, o
            heapq.heappush(heap, (cc, order, t))
            order += 1
        first = False
    return False, []


if __name__ == "__main__":  # `make bench` runs every script here: cross-check on a small map
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from cosim.guidance.core import LatticeWorkspace, lattice_backtrack, run_lattice_search
    from cosim.guidance.lattice import build_lattice

    rng = np.random.default_rng(3)
    adm = np.ones((200, 200), dtype=bool)
    for _ in range(40):
        r, c = rng.integers(0, 190, 2)
        adm[r:r + 10, c:c + 10] = False
    lat = build_lattice(adm, rng.random(adm.shape) * 0.9, np.ones(adm.shape), 5, 16)
    args = (lat.edge_ok, lat.weight, lat.mark, lat.moves, lat.move_len, lat.move_angle, lat.max_turn,
            0, 0, 0.0, 0.0, 0.0, True, lat.rows * lat.cols - 1, -1, 0, 0.1)
    ws = LatticeWorkspace(lat.rows * lat.cols * lat.headings * 2)
    ok, goal = run_lattice_search(ws, *args, 1.0, 0.6)
    ok_b, states_b = lattice_search_heapq(*args, 0.6)
    same = ok == ok_b and list(lattice_backtrack(ws.parent, goal)) == states_b
    print(f"heapq baseline and numba lattice core agree on a random 200 x 200 map: {same}")
    sys.exit(0 if same else 1)
