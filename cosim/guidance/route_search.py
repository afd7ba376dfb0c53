"""Default mode's search over the legs: one lattice A* per leg, the checkpoint rules between them.

The state (heading, simulated velocity, omega, cost) is carried from leg to
leg; an unreachable intermediate checkpoint is skipped, an unreachable last one
ends the route at the one before, and a route that cannot leave the start is a
:class:`PlanningError`. Every departure is explained in a warning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from cosim.guidance.core import (LOSS_DISTANCE, LOSS_VELOCITY, LatticeWorkspace, lattice_backtrack,
                                 run_lattice_search)
from cosim.guidance.lattice import Lattice
from cosim.guidance.result import PlanningError, PlanRequest
from cosim.world.state import wrap_angle

#: per heading count: a turn wider than this (rad) must be followed by a narrower one, so turns are a
#: node apart (8 headings: 45 deg turns; 16: every turn) and the route's corners can be rounded within
#: the car's turning radius; dropped for a leg that needs sharper turns (with a warning)
WIDE_TURN_RAD = {8: 0.6, 16: 0.3}


class SearchState(NamedTuple):
    """The search label carried into a leg: heading index, simulated velocity, omega, cost, free start."""

    heading: int
    v_hat: float
    omega: float
    cost: float
    free_start: bool    # the first move may turn away from the heading (every leg after the first)


@dataclass(frozen=True)
class LegResult:
    """One leg's states after its start node, their simulated velocity and cost, and how it ended."""

    states: np.ndarray
    v_hat: np.ndarray
    cost: np.ndarray
    final: SearchState
    heading_missed: bool        # the target's heading could not be met: another arrival was taken
    turn_rule_relaxed: bool     # the leg needed turns sharper than WIDE_TURN_RAD allows a node apart


@dataclass(frozen=True)
class LatticeRoute:
    """The searched route over the kept checkpoints, in planner nodes (world m)."""

    xy: np.ndarray
    v_hat: np.ndarray
    cost: np.ndarray
    kept: list[int]                 # checkpoint rows reached, in order (0 first)
    skipped: list[int]
    intermediate_at: dict[int, int]  # route index of each kept intermediate checkpoint -> its row
    end_heading_held: bool          # the last leg arrives with the end heading's lattice heading


def search_route(req: PlanRequest, lat: Lattice, nodes: list[int], warnings: list[str]) -> LatticeRoute:
    """Search the legs between the snapped ``nodes`` (one per checkpoint), applying the checkpoint rules."""
    cps = req.checkpoints_xy
    K = len(cps)
    H = lat.headings
    spacing_m = req.node_spacing_m
    loss = LOSS_VELOCITY if req.planner.loss == "velocity" else LOSS_DISTANCE
    gain = spacing_m / 10.0
    h_start = lat.nearest_heading(req.start_heading_rad)
    h_end = lat.nearest_heading(req.end_heading_rad)
    state = SearchState(h_start, 0.0, 0.0, 0.0, False)
    route_states = [np.array([(nodes[0] * H + h_start) * 2])]
    route_fields = [(np.zeros(1), np.zeros(1))]  # (v_hat, cost) per route state
    kept = [0]
    skipped: list[int] = []
    cur = 0
    i = 1
    end_held = True
    while i < K:
        last = i == K - 1
        found = _search_from(lat, nodes[cur], state, nodes[i], h_end if last else -1, loss, gain,
                             cur == 0, warnings)
        if found is not None and found.heading_missed:
            end_held = False
            warnings.append(f"last checkpoint {i}: no approach along the end heading "
                            f"{math.degrees(wrap_angle(req.end_heading_rad)):.1f} deg; arriving from another direction")
        if found is None:
            if cur == 0 and last:
                raise _unreachable_from_start(req, i)
            skipped.append(i)
            if last:
                warnings.append(f"last checkpoint {i} at ({cps[i][0]:.2f}, {cps[i][1]:.2f}) m is unreachable; "
                                f"the route ends at checkpoint {kept[-1]}")
                break
            warnings.append(f"checkpoint {i} at ({cps[i][0]:.2f}, {cps[i][1]:.2f}) m is unreachable; skipped")
            i += 1
            continue
        if found.turn_rule_relaxed:
            warnings.append(f"leg to checkpoint {i}: needs turns sharper than 45 deg per "
                            f"{spacing_m:.2f} m; the path may bend tighter than the car can")
        route_states.append(found.states)
        route_fields.append((found.v_hat, found.cost))
        state = found.final
        kept.append(i)
        cur = i
        i += 1

    route_nodes = np.concatenate(route_states) // (2 * H)
    route_xy = req.grid.cell_to_world(lat.node_cell(route_nodes).astype(float))
    leg_bounds = np.cumsum([1] + [len(s) for s in route_states[1:]])  # index in route of each kept checkpoint
    return LatticeRoute(xy=route_xy, v_hat=np.concatenate([f[0] for f in route_fields]),
                        cost=np.concatenate([f[1] for f in route_fields]), kept=kept, skipped=skipped,
                        intermediate_at={int(leg_bounds[j]) - 1: kept[j] for j in range(1, len(kept) - 1)},
                        end_heading_held=end_held)


def _search_from(lat: Lattice, start_node: int, state: SearchState, target_node: int, target_heading: int,
                 loss: int, gain: float, from_start: bool, warnings: list[str]) -> LegResult | None:
    """One leg; from the start, when there is no room to leave along the start heading, again with a free turn."""
    found = _search_leg(lat, start_node, state, target_node, target_heading, loss, gain)
    if found is None and from_start and not state.free_start:
        # no room to leave exactly along the start heading: let the first move turn by up to 45 deg
        # (the path itself still starts along the requested heading)
        found = _search_leg(lat, start_node, state._replace(free_start=True), target_node, target_heading,
                            loss, gain)
        if found is not None:
            warnings.append("start: no room for a first move along the start heading; the route turns by up "
                            "to 45 deg right after the start")
    return found


def _unreachable_from_start(req: PlanRequest, i: int) -> PlanningError:
    """The first leg failed with no checkpoint left to try: nothing can be reached from the start."""
    cps = req.checkpoints_xy
    return PlanningError(
        f"checkpoint {i} at ({cps[i][0]:.2f}, {cps[i][1]:.2f}) m"
        f"{' (and every checkpoint before it)' if i > 1 else ''} cannot be reached from checkpoint 0 at "
        f"({cps[0][0]:.2f}, {cps[0][1]:.2f}) m leaving along the start heading "
        f"{math.degrees(wrap_angle(req.start_heading_rad)):.1f} deg: check that a road joins them, the start heading, "
        "and that the road is wider than twice the forbidden distance "
        f"{req.forbidden_distance_m:.2f} m (planner.forbidden_distance_m)")


def _search_leg(lat: Lattice, start_node: int, state: SearchState, target_node: int, target_heading: int,
                loss: int, gain: float) -> LegResult | None:
    """One leg, or None when the target is unreachable.

    The search first keeps 45 deg turns a node apart (a turning radius the
    smoothing can round within the car's); a leg that needs sharper turns is
    searched again without that rule.

    When the target cannot be reached with ``target_heading``, the search has
    settled every state it can reach, so the cheapest arrival with any other
    heading is taken from it (flagged as heading missed) without a second search.
    """
    h0, v0, om0, c0, free = state
    H = lat.headings
    if start_node == target_node and (target_heading < 0 or target_heading == h0):
        return LegResult(np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0), state, False, False)
    ws = _workspace(lat.rows * lat.cols * H * 2)
    missed_fallback = None
    for attempt, wide_turn in enumerate((WIDE_TURN_RAD[H], math.inf)):
        reached, goal = run_lattice_search(
            ws, lat.edge_ok, lat.weight, lat.mark, lat.moves, lat.move_len, lat.move_angle, lat.max_turn,
            start_node, h0, v0, om0, c0, free, target_node, target_heading, loss, gain, 1.0, wide_turn)
        if reached:
            return _leg_result(ws, goal, H, missed=False, relaxed=attempt > 0)
        if target_heading >= 0 and missed_fallback is None:
            # every reachable state is settled: the cheapest arrival with another heading, if any
            arrivals = ws.cost[target_node * H * 2:(target_node + 1) * H * 2]
            if np.isfinite(arrivals).any():
                goal = target_node * H * 2 + int(np.argmin(arrivals))
                missed_fallback = _leg_result(ws, goal, H, missed=True, relaxed=attempt > 0)
    return missed_fallback


def _leg_result(ws: LatticeWorkspace, goal: int, H: int, missed: bool, relaxed: bool) -> LegResult:
    states = lattice_backtrack(ws.parent, goal)
    final = SearchState(int((goal >> 1) % H), float(ws.vel[goal]), float(ws.om[goal]), float(ws.cost[goal]), True)
    return LegResult(states, ws.vel[states].copy(), ws.cost[states].copy(), final, missed, relaxed)


_WORKSPACES: dict[int, LatticeWorkspace] = {}


def _workspace(n_states: int) -> LatticeWorkspace:
    """The search arrays for this state count, kept between plans (only the last size is kept)."""
    ws = _WORKSPACES.get(n_states)
    if ws is None:
        _WORKSPACES.clear()
        ws = _WORKSPACES[n_states] = LatticeWorkspace(n_states)
    return ws
