"""Compiled search cores (numba). Arrays in, arrays out; no Python objects in the hot loop.

* :func:`seed_search` — the seed's dynamical Dijkstra (spec G6): one label per
  cell, its binary heap semantics (strict comparisons, update in place + sift
  up) so that ties break exactly as the seed's and its route comes out bit for bit.
* :func:`lattice_search` — the default: state = node x heading (8 or 16
  headings, at most 45 deg change per step), A* with a Euclidean heuristic
  (admissible: every step costs at least its length), a binary heap with lazy
  deletion, the seed's per-label simulated velocities, per-edge collision check.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: seed move order N, NE, E, SE, S, SW, W, NW as (d_row, d_col); rows grow down
SEED_MOVES = np.array([(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)], dtype=np.int64)

LOSS_VELOCITY = 0
LOSS_DISTANCE = 1


# ----------------------------------------------------------------------------- seed heap
@njit(cache=True)
def _sift_up(heap, pos, cost, i):
    while i > 0:
        parent = (i - 1) // 2
        if cost[heap[parent]] > cost[heap[i]]:
            a = heap[parent]
            heap[parent] = heap[i]
            heap[i] = a
            pos[heap[i]] = i
            pos[heap[parent]] = parent
            i = parent
        else:
            break


@njit(cache=True)
def _sift_down(heap, pos, cost, n):
    i = 0
    while True:
        left = 2 * i + 1
        right = left + 1
        smallest = i
        if left < n and cost[heap[left]] < cost[heap[i]]:
            smallest = left
        if right < n and cost[heap[right]] < cost[heap[smallest]]:
            smallest = right
        if smallest == i:
            break
        a = heap[smallest]
        heap[smallest] = heap[i]
        heap[i] = a
        pos[heap[i]] = i
        pos[heap[smallest]] = smallest
        i = smallest


@njit(cache=True)
def seed_search(free, drivable, weight, mark, start_r, start_c, target_r, target_c,
                start_cost, start_dist, start_prev, start_v, start_om,
                first_start, start_move, loss, straight_gain):
    """Seed dynamical Dijkstra between two grid nodes.

    free/drivable/weight/mark: (rows, cols) per planner node. Returns
    (reached, cost, dist, prev, v, om) label arrays (per node, flattened).
    ``prev`` is the move index (0..7) that entered the node, -1 = none.
    """
    rows, cols = free.shape
    n = rows * cols
    cost = np.full(n, np.inf)
    dist = np.zeros(n)
    prev = np.full(n, -1, dtype=np.int64)
    vel = np.zeros(n)
    om = np.zeros(n)
    state = np.zeros(n, dtype=np.int8)  # 0 new, 1 in heap, 2 closed
    heap = np.empty(n, dtype=np.int64)
    pos = np.full(n, -1, dtype=np.int64)
    cos45 = math.cos(math.pi / 4.0)
    quarter = math.pi / 4.0
    sqrt2 = math.sqrt(2.0)

    s = start_r * cols + start_c
    cost[s] = start_cost
    dist[s] = start_dist
    prev[s] = start_prev
    vel[s] = start_v
    om[s] = start_om
    heap[0] = s
    pos[s] = 0
    size = 1
    state[s] = 1
    target = target_r * cols + target_c
    first = first_start
    while size > 0:
        u = heap[0]
        size -= 1
        if size > 0:
            heap[0] = heap[size]
            pos[heap[0]] = 0
            _sift_down(heap, pos, cost, size)
        state[u] = 2
        if u == target:
            return True, cost, dist, prev, vel, om
        ur = u // cols
        uc = u - ur * cols
        pm = prev[u]
        for m in range(8):
            if pm >= 0:
                d = (m - pm) % 8
                if d != 0 and d != 1 and d != 7:
                    continue
            r = ur + SEED_MOVES[m, 0]
            c = uc + SEED_MOVES[m, 1]
            if r < 0 or r >= rows or c < 0 or c >= cols:
                continue
            if not free[r, c] or not drivable[r, c]:
                continue
            vp = vel[u]
            turned = m != pm
            if vp < 0.05:
                v = 0.05
            elif turned:
                v = vp * cos45
            else:
                v = min(1.0, vp * straight_gain)
            v = v * mark[r, c]
            o = 0.5 * om[u] + (quarter if turned else 0.0)
            dd = dist[u] + (sqrt2 if (m % 2) == 1 else 1.0)
            if loss == LOSS_VELOCITY:
                lv = cost[u] + (1.0 - v) * (1.0 - v) + (1.0 + o) * (1.0 + o)
            else:
                lv = dd
            cc = lv * (1.0 + weight[r, c])
            if first and m != start_move:
                continue
            t = r * cols + c
            st = state[t]
            if st == 2:
                continue
            if st == 1 and not (cc < cost[t]):
                continue
            cost[t] = cc
            dist[t] = dd
            prev[t] = m
            vel[t] = v
            om[t] = o
            if st == 0:
                heap[size] = t
                pos[t] = size
                size += 1
                state[t] = 1
                _sift_up(heap, pos, cost, size - 1)
            else:
                _sift_up(heap, pos, cost, pos[t])
        first = False
    return False, cost, dist, prev, vel, om


@njit(cache=True)
def seed_backtrack(prev, cols, start, target):
    """Nodes from the target back to (not including) the start, in forward order."""
    out = np.empty(prev.shape[0], dtype=np.int64)
    k = 0
    u = target
    while u != start:
        out[k] = u
        k += 1
        m = prev[u]
        if m < 0 or k >= prev.shape[0]:
            return out[:0]
        r = u // cols - SEED_MOVES[m, 0]
        c = u % cols - SEED_MOVES[m, 1]
        u = r * cols + c
    return out[:k][::-1].copy()


# ----------------------------------------------------------------------------- default lattice
@njit(cache=True)
def _hpush(keys, vals, size, key, val):
    i = size
    keys[i] = key
    vals[i] = val
    while i > 0:
        p = (i - 1) >> 1
        if keys[p] > keys[i] or (keys[p] == keys[i] and vals[p] > vals[i]):
            k = keys[p]; keys[p] = keys[i]; keys[i] = k
            v = vals[p]; vals[p] = vals[i]; vals[i] = v
            i = p
        else:
            break
    return size + 1


@njit(cache=True)
def _hpop(keys, vals, size):
    key = keys[0]
    val = vals[0]
    size -= 1
    if size > 0:
        keys[0] = keys[size]
        vals[0] = vals[size]
        i = 0
        while True:
            left = 2 * i + 1
            right = left + 1
            best = i
            if left < size and (keys[left] < keys[best] or (keys[left] == keys[best] and vals[left] < vals[best])):
                best = left
            if right < size and (keys[right] < keys[best] or (keys[right] == keys[best] and vals[right] < vals[best])):
                best = right
            if best == i:
                break
            k = keys[best]; keys[best] = keys[i]; keys[i] = k
            v = vals[best]; vals[best] = vals[i]; vals[i] = v
            i = best
    return key, val, size


@njit(cache=True)
def _grow(keys, vals):
    nk = np.empty(keys.shape[0] * 2)
    nv = np.empty(vals.shape[0] * 2, dtype=np.int64)
    nk[:keys.shape[0]] = keys
    nv[:vals.shape[0]] = vals
    return nk, nv


class LatticeWorkspace:
    """Reusable per-state arrays of :func:`lattice_search` (allocated once per state count).

    The search leaves them as it found them except for the states it touched,
    which :meth:`reset` puts back; so a search costs what it explores, not the
    size of the map.
    """

    def __init__(self, n_states: int):
        self.n_states = n_states
        # 25 bytes a state: float32 velocities (label data, not ordering keys), int32 indices
        index = np.int32 if n_states < 2 ** 31 else np.int64
        self.cost = np.full(n_states, np.inf)
        self.parent = np.full(n_states, -1, dtype=index)
        self.vel = np.zeros(n_states, dtype=np.float32)
        self.om = np.zeros(n_states, dtype=np.float32)
        self.closed = np.zeros(n_states, dtype=np.bool_)
        self.touched = np.empty(n_states, dtype=index)
        self.n_touched = 0

    def reset(self) -> None:
        _reset_states(self.cost, self.parent, self.closed, self.touched, self.n_touched)
        self.n_touched = 0


@njit(cache=True)
def _reset_states(cost, parent, closed, touched, n):
    for i in range(n):
        s = touched[i]
        cost[s] = np.inf
        parent[s] = -1
        closed[s] = False


@njit(cache=True)
def lattice_search(edge_ok, weight, mark, moves, move_len, move_angle, max_turn,
                   start_node, start_heading, start_v, start_om, start_cost, free_start,
                   target_node, target_heading, loss, gain_per_cell, heuristic_scale, wide_turn_rad,
                   cost, parent, vel, om, closed, touched):
    """A* over (node, heading, wide-turn flag) with the seed's simulated velocities.

    edge_ok: (rows*cols, H) bool, move h from the node stays on admissible cells.
    moves: (H, 2) (d_row, d_col) in nodes; move_len: (H,) in nodes; move_angle: (H,) rad.
    The first move: exactly ``start_heading`` unless ``free_start`` (then within
    ``max_turn`` heading steps of it; any when start_heading < 0).
    target_heading -1 = any arrival heading.
    A turn wider than ``wide_turn_rad`` must be followed by one no wider than it
    (so 45 deg turns are a node apart: a minimum turning radius); inf disables.
    State = (node * H + heading) * 2 + flag. cost/parent/vel/om/closed: a
    :class:`LatticeWorkspace`'s arrays (cost inf, parent -1, closed False on
    entry); the states set are listed in ``touched``.
    Returns (reached, goal_state, number of touched states).
    """
    n_nodes, H = edge_ok.shape
    rows, cols = weight.shape
    n_t = 0
    cap = 1 << 16
    keys = np.empty(cap)
    vals = np.empty(cap, dtype=np.int64)
    size = 0
    tr = target_node // cols
    tc = target_node - tr * cols
    sr = start_node // cols
    sc = start_node - sr * cols
    for h in range(H):
        if not free_start and h != start_heading:
            continue
        if free_start and start_heading >= 0:
            dh = (h - start_heading) % H
            if dh > H // 2:
                dh = H - dh
            if dh > max_turn:
                continue
        if not edge_ok[start_node, h]:
            continue
        r = sr + moves[h, 0]
        c = sc + moves[h, 1]
        v, o, cc, turn = _step_cost(start_v, start_om, start_cost, start_heading, h, H, move_len[h], move_angle,
                                    weight[r, c], mark[r, c], loss, gain_per_cell)
        t = ((r * cols + c) * H + h) * 2 + (1 if turn > wide_turn_rad else 0)
        if cc < cost[t]:
            if cost[t] == np.inf:
                touched[n_t] = t
                n_t += 1
            cost[t] = cc
            parent[t] = -2  # the start
            vel[t] = v
            om[t] = o
            hh = heuristic_scale * math.sqrt((r - tr) ** 2 + (c - tc) ** 2)
            if size >= keys.shape[0]:
                keys, vals = _grow(keys, vals)
            size = _hpush(keys, vals, size, cc + hh, t)
    while size > 0:
        key, u, size = _hpop(keys, vals, size)
        if closed[u]:
            continue
        closed[u] = True
        wide = u & 1
        node = u // (2 * H)
        h0 = (u >> 1) - node * H
        if node == target_node and (target_heading < 0 or h0 == target_heading):
            return True, u, n_t
        ur = node // cols
        uc = node - ur * cols
        for dh in range(-max_turn, max_turn + 1):
            h = (h0 + dh) % H
            if not edge_ok[node, h]:
                continue
            r = ur + moves[h, 0]
            c = uc + moves[h, 1]
            v, o, cc, turn = _step_cost(vel[u], om[u], cost[u], h0, h, H, move_len[h], move_angle,
                                        weight[r, c], mark[r, c], loss, gain_per_cell)
            if turn > wide_turn_rad and wide == 1:
                continue
            t = ((r * cols + c) * H + h) * 2 + (1 if turn > wide_turn_rad else 0)
            if closed[t]:
                continue
            if cc < cost[t]:
                if cost[t] == np.inf:
                    touched[n_t] = t
                    n_t += 1
                cost[t] = cc
                parent[t] = u
                vel[t] = v
                om[t] = o
                hh = heuristic_scale * math.sqrt((r - tr) ** 2 + (c - tc) ** 2)
                if size >= keys.shape[0]:
                    keys, vals = _grow(keys, vals)
                size = _hpush(keys, vals, size, cc + hh, t)
    return False, -1, n_t


def run_lattice_search(ws: "LatticeWorkspace", *args):
    """lattice_search on a workspace (reset first); returns (reached, goal); results stay in ``ws``."""
    ws.reset()
    reached, goal, n_t = lattice_search(*args, ws.cost, ws.parent, ws.vel, ws.om, ws.closed, ws.touched)
    ws.n_touched = n_t
    return bool(reached), int(goal)


@njit(cache=True)
def _step_cost(vp, omp, costp, h_prev, h, H, length, move_angle, w, mark, loss, gain_per_cell):
    """Seed velocity rules with the turn measured in radians, cost per unit length (no compounding)."""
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
        v = min(1.0, vp * (1.0 + gain_per_cell * length))
    v = v * mark
    o = 0.5 * omp + turn
    if loss == LOSS_VELOCITY:
        step = ((1.0 - v) * (1.0 - v) + (1.0 + o) * (1.0 + o)) * length
    else:
        step = length
    return v, o, costp + step * (1.0 + w), turn


@njit(cache=True)
def lattice_backtrack(parent, goal_state):
    """States from the first move to the goal, in forward order."""
    out = np.empty(1024, dtype=np.int64)
    k = 0
    u = goal_state
    while u >= 0:
        if k >= out.shape[0]:
            bigger = np.empty(out.shape[0] * 2, dtype=np.int64)
            bigger[:k] = out[:k]
            out = bigger
        out[k] = u
        k += 1
        u = parent[u]
    return out[:k][::-1].copy()
