"""summary.json: the seed's table plus tracking, estimation, rules, energy and timing figures (DESIGN keys).

Figures come from log.csv (read back), so a summary always agrees with its log.
Definitions:
- cross-track error: distance from the true rear-axle position to the path in
  force at that tick (nearest of its 0.05 m samples);
- estimate error: distance between the estimated and the true position;
- red light run: the car's front enters a light zone of its route while that
  light is red; stop sign run: it enters a stop zone of its route without
  having been below STOPPED_MPS (0.1 m/s) within STOP_LOOKBACK_S (10 s)
  before, or while in the zone;
- lane offset: distance from the true rear-axle position to the centre line of
  the car lane it is in (the nearest lane of its direction, internal lanes
  included; maps with a SUMO net);
- collisions: contact episodes counted by the proximity sensor (the car's body
  grown by the collision threshold on an off-road cell, another vehicle or a
  person); ``contacts`` lists each episode with its kind (``road_edge``,
  ``vehicle``, ``person``) and the other party's SUMO id, ``contacts_by_kind``
  counts them, and ``sumo_ego_collisions`` is SUMO's own collision output for
  the ego (a second judge).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from cosim.report.run_record import RunRecord
from cosim.report.runlog import read_log
from cosim.world.codes import Code
from cosim.world.lane_network import lane_offsets_m
from cosim.world.polyline import segment_lengths
from cosim.world.state import wrap_angle

#: a stop sign counts as obeyed when the car was slower than this ...
STOPPED_MPS = 0.1
#: ... at some tick from this long before the stop zone, or in it
STOP_LOOKBACK_S = 10.0


def cross_track_errors(log: dict[str, np.ndarray], paths: list[tuple[int, np.ndarray]]) -> np.ndarray:
    """Per log row: distance from the true position to the path in force at that tick (nearest sample)."""
    t = log["tick"].astype(int)
    out = np.full(len(t), np.nan)
    starts = [p[0] for p in paths] + [10 ** 12]
    pts = np.stack([log["x_m"], log["y_m"]], -1)
    for (t0, xy), t1 in zip(paths, starts[1:]):
        sel = (t >= t0) & (t < t1)
        if sel.any():
            out[sel] = cKDTree(xy).query(pts[sel])[0]
    return out


def _stats(values) -> dict[str, float]:
    a = np.asarray(values, float)
    if not len(a):
        return {"mean_s": 0.0, "p99_s": 0.0, "max_s": 0.0, "total_s": 0.0, "n": 0}
    return {"mean_s": float(a.mean()), "p99_s": float(np.percentile(a, 99)), "max_s": float(a.max()),
            "total_s": float(a.sum()), "n": int(len(a))}


def zone_visits(log: dict[str, np.ndarray], code: int) -> list[tuple[int, int, int]]:
    """(zone, first row, last row) of each stay of the front point in a route zone of ``code``."""
    zone = log["front_zone"].astype(int)
    codes = log["front_code"].astype(int)
    inz = np.where(codes == code, zone, 0)
    visits = []
    i, n = 0, len(inz)
    while i < n:
        if inz[i]:
            j = i
            while j + 1 < n and inz[j + 1] == inz[i]:
                j += 1
            visits.append((int(inz[i]), i, j))
            i = j + 1
        else:
            i += 1
    return visits


def rule_violations(log: dict[str, np.ndarray], dt_s: float) -> tuple[int, int]:
    """(red lights run, stop signs run) from the front-zone columns of the log."""
    light = log["front_light"]
    red = sum(1 for _, i, _ in zone_visits(log, Code.TRAFFIC_LIGHT) if str(light[i]) == "r")
    v = np.abs(log["v_mps"])
    back = int(round(STOP_LOOKBACK_S / dt_s)) if dt_s > 0 else 0
    stops = 0
    for _, i, j in zone_visits(log, Code.STOP_SIGN):
        if not np.any(v[max(0, i - back):j + 1] < STOPPED_MPS):
            stops += 1
    return red, stops


def lane_offset_figures(record: RunRecord, log: dict[str, np.ndarray]) -> dict[str, float | None]:
    """``lane_offset_rms_m``, ``lane_offset_max_m``: the pose (rear axle) to the centre line of the car lane it
    is in, each tick (None without a net; ticks with no lane of the car's direction near are left out)."""
    if record.lanes is None:
        return {"lane_offset_rms_m": None, "lane_offset_max_m": None}
    off = lane_offsets_m(record.lanes, np.stack([log["x_m"], log["y_m"]], axis=1), log["theta_rad"])
    off = off[np.isfinite(off)]
    if not len(off):
        return {"lane_offset_rms_m": None, "lane_offset_max_m": None}
    return {"lane_offset_rms_m": float(np.sqrt(np.mean(off ** 2))), "lane_offset_max_m": float(off.max())}


CONTACT_KINDS = ("road_edge", "vehicle", "person")
#: SUMO's id of the ego car (the traffic bridge adds it under this id)
EGO_SUMO_ID = "ego"


def contact_figures(record: RunRecord) -> dict[str, Any]:
    """``contacts`` (the episodes), ``contacts_by_kind`` and ``sumo_ego_collisions`` (SUMO's own judge)."""
    by_kind = {k: sum(1 for c in record.contacts if c["kind"] == k) for k in CONTACT_KINDS}
    return {"contacts": list(record.contacts), "contacts_by_kind": by_kind,
            "sumo_ego_collisions": sumo_ego_collisions(record.out_dir / "sumo" / "sumo_collisions.xml")}


def sumo_ego_collisions(collision_file: Path) -> dict[str, Any] | None:
    """SUMO's collisions that involve the ego (``--collision-output``): count, as collider, and each one.

    None when the run had no SUMO (no net) or SUMO wrote no file.
    """
    import xml.etree.ElementTree as ET

    if not collision_file.is_file():
        return None
    try:
        root = ET.parse(collision_file).getroot()
    except ET.ParseError:  # SUMO still writing (a crashed run): what is closed so far
        return {"count": None, "as_collider": None, "events": [], "note": f"{collision_file.name} unreadable"}
    events = [dict(c.attrib) for c in root.iter("collision")
              if EGO_SUMO_ID in (c.get("collider"), c.get("victim"))]
    return {"count": len(events), "as_collider": sum(1 for e in events if e.get("collider") == EGO_SUMO_ID),
            "events": events}


def build_summary(record: RunRecord) -> dict[str, Any]:
    """The run's figures from its record and its log.csv (works for partial runs too)."""
    sc = record.scenario
    out: dict[str, Any] = {}
    out["plan"] = dict(record.plan_metrics)
    log_path = record.out_dir / "log.csv"
    log = read_log(log_path) if log_path.is_file() else {}
    n = len(log.get("tick", ()))
    dt = record.dt_s
    sim_time = n * dt
    wall = float(record.loop_wall_s)
    out["reached_goal"] = record.end_reason == "goal"
    out["end_reason"] = record.end_reason
    out["sim_time_s"] = sim_time
    out["ticks"] = n
    out["wall_time_s"] = wall  # the loop's; set-up (nodes, plan, stp, SUMO, FMU) is setup_wall_time_s
    out["setup_wall_time_s"] = float(record.setup_wall_s)
    out["real_time_factor"] = sim_time / wall if wall > 0 else 0.0
    if n:
        x, y = log["x_m"], log["y_m"]
        x0, y0 = (record.paths[0][1].xy[0] if record.paths else (x[0], y[0]))
        step = segment_lengths(np.stack([np.concatenate([[x0], x]), np.concatenate([[y0], y])], axis=-1))
        jumps = np.zeros(n, bool)
        ev = log["event"]
        jumps[:] = [("kidnap" in str(e)) for e in ev]
        dist = float(step[~jumps].sum())
        cte = cross_track_errors(log, [(t0, np.asarray(p.xy, float)) for t0, p in record.paths])
        est_err = np.hypot(log["est_x_m"] - x, log["est_y_m"] - y)
        red, stops = rule_violations(log, dt)
        end_heading = sc.route.end_heading_rad
        start_heading = sc.route.start_heading_rad
        # the log holds the state each tick starts from; the run ends one FMU step later
        final = record.final_state if record.end_reason != "error" else None
        energy_left = float(final.energy_J) if final is not None else float(log["energy_J"][-1])
        straight = math.hypot(x[-1] - x0, y[-1] - y0)
        out.update({
            "distance_driven_m": dist,
            "duration_s": sim_time,
            "mean_velocity_kmh": 3.6 * dist / sim_time if sim_time > 0 else 0.0,
            "straight_line_speed_kmh": 3.6 * straight / sim_time if sim_time > 0 else 0.0,
            "cross_track_error_rms_m": float(np.sqrt(np.nanmean(cte ** 2))) if np.isfinite(cte).any() else 0.0,
            "cross_track_error_max_m": float(np.nanmax(cte)) if np.isfinite(cte).any() else 0.0,
            **lane_offset_figures(record, log),
            "estimate_error_rms_m": float(np.sqrt(np.mean(est_err ** 2))),
            "estimate_error_max_m": float(est_err.max()),
            "initial_orientation_error_deg": abs(math.degrees(wrap_angle(log["theta_rad"][0] - start_heading))),
            "final_orientation_error_deg": abs(math.degrees(wrap_angle(log["theta_rad"][-1] - end_heading))),
            "collisions": int(log["collisions"][-1]),
            **contact_figures(record),
            "red_lights_run": int(red),
            "stop_signs_run": int(stops),
            "energy_used_J": float(record.initial_energy_J - energy_left),
            "energy_left_J": energy_left,
            "gps_fix_share": float(np.mean(log["gps_fix"])),
            "max_speed_mps": float(np.max(log["v_mps"])),
        })
    else:
        out.update({k: 0.0 for k in ("distance_driven_m", "duration_s", "mean_velocity_kmh",
                                     "straight_line_speed_kmh", "cross_track_error_rms_m", "cross_track_error_max_m",
                                     "estimate_error_rms_m", "estimate_error_max_m", "initial_orientation_error_deg",
                                     "final_orientation_error_deg", "energy_used_J", "energy_left_J")})
        out.update({"collisions": 0, "red_lights_run": 0, "stop_signs_run": 0, **contact_figures(record)})
    out["transport"] = record.transport_kind
    out["transport_detail"] = record.transport_detail
    out["bus"] = record.bus_counters
    out["seed"] = int(sc.simulation.seed)
    out["run_id"] = record.run_id
    out["bus_run_id"] = record.bus_run_id
    out["scenario"] = sc.name
    out["stp"] = record.stp
    out["node_step_time_s"] = {name: _stats(record.timings[name]) for name in ("sensors", "navigation", "control")}
    comp = {name: _stats(v) for name, v in record.timings.items()}
    total = sum(c["total_s"] for c in comp.values())
    out["tick_breakdown"] = {name: {"mean_us": c["mean_s"] * 1e6, "p99_us": c["p99_s"] * 1e6,
                                    "share": (c["total_s"] / total if total > 0 else 0.0)}
                             for name, c in comp.items()}
    out["tick_mean_us"] = (total / n * 1e6) if n else 0.0
    out["replans"] = record.replans
    out["events"] = record.events
    out["warnings"] = record.warnings
    out["error"] = record.error
    out["versions"] = record.versions
    return out


def write_summary(out_dir: Path, summary: dict[str, Any]) -> Path:
    path = Path(out_dir) / "summary.json"
    path.write_text(json.dumps(summary, indent=1, default=str, allow_nan=True))
    return path
