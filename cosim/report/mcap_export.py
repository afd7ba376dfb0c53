"""`cosim export RUN_DIR --mcap`: a finished (or crashed) run as MCAP with Foxglove's schemas (foxglove-sdk), for
Foxglove and other robotics tools. Read from the run folder only (log.csv, plan_paths.csv, traffic.npz,
summary.json, the map); nothing is re-simulated.

Topics (log time = the run's simulated time, from 0 s; frame ``world`` = the SUMO net's frame, metres):

| topic | schema | what |
|---|---|---|
| /tf | foxglove.FrameTransform | world -> base_link: the car's true rear-axle pose each tick |
| /ego/pose, /ego/estimate | foxglove.PoseInFrame | the true and the estimated pose each tick |
| /ego/footprint | foxglove.SceneUpdate | the car's body (a box over its footprint) each tick |
| /plan/path | foxglove.SceneUpdate | the planned path (a line), at tick 0 and at each replan |
| /traffic/vehicles, /traffic/persons | foxglove.SceneUpdate | other vehicles' footprints and persons each tick |
| /lights | foxglove.SceneUpdate | each light zone's colour as SUMO showed it, each tick |
| /contacts | foxglove.SceneUpdate | each contact, where and when it began |
| /log | JSON (JSON Schema) | every column of log.csv each tick (plot them in Foxglove's Plot panel) |
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from cosim.errors import CosimError
from cosim.report.run_files import load_run, read_light_states, read_traffic
from cosim.report.run_view import light_rgb, light_zone_centres
from cosim.report.runlog import FLOAT_COLUMNS, INT_COLUMNS, TEXT_COLUMNS

MCAP_FILE = "run.mcap"
WORLD_FRAME = "world"
CAR_FRAME = "base_link"
#: drawn heights of the boxes (m): the scene is 2-D, the boxes only make it readable in 3-D
CAR_HEIGHT_M = 1.5
PERSON_HEIGHT_M = 1.7
PERSON_RADIUS_M = 0.4
LIGHT_DRAW_Z_M = 3.0


def log_json_schema() -> dict:
    """The JSON Schema of a /log message: one property per log.csv column (numbers, integers, strings)."""
    props = {"tick": {"type": "integer"}}
    props.update({c: {"type": ["number", "null"]} for c in FLOAT_COLUMNS})
    props.update({c: {"type": "integer"} for c in INT_COLUMNS})
    props.update({c: {"type": "string"} for c in TEXT_COLUMNS})
    return {"title": "cosim.LogRow", "type": "object", "properties": props, "required": list(props),
            "additionalProperties": False}


def _ns(t_s: float) -> int:
    return int(round(t_s * 1e9))


def _box_from_corners(c: np.ndarray) -> tuple[float, float, float, float, float]:
    """(centre x, centre y, heading, length, width) of a rectangle given by its 4 corners in order."""
    e0, e1 = c[1] - c[0], c[2] - c[1]
    l0, l1 = float(np.hypot(*e0)), float(np.hypot(*e1))
    along = e0 if l0 >= l1 else e1
    centre = c.mean(axis=0)
    return float(centre[0]), float(centre[1]), math.atan2(along[1], along[0]), max(l0, l1), min(l0, l1)


def export_mcap(run_dir: Path, out: Path | None = None) -> tuple[Path, dict[str, int]]:
    """Write the run as MCAP; returns the file and the number of messages per topic."""
    import foxglove
    from foxglove.channels import FrameTransformChannel, PoseInFrameChannel, SceneUpdateChannel
    from foxglove.messages import (
        Color, CubePrimitive, CylinderPrimitive, FrameTransform, LinePrimitive, Point3, Pose, PoseInFrame,
        Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, TextPrimitive, Timestamp, Vector3,
    )

    run_dir = Path(run_dir)
    if not (run_dir / "log.csv").is_file() or not (run_dir / "scenario.toml").is_file():
        raise CosimError(f"{run_dir}: not a run folder (it needs log.csv and scenario.toml, as `cosim run` "
                         "writes them); give the folder a run wrote")
    sc, grid, log, paths = load_run(run_dir)
    n = len(log["tick"])
    if n == 0:
        raise CosimError(f"{run_dir}/log.csv has no rows: nothing to export")
    out = Path(out) if out is not None else run_dir / MCAP_FILE
    summary_file = run_dir / "summary.json"
    contacts = (json.loads(summary_file.read_text()).get("contacts") or []) if summary_file.is_file() else []
    traffic = read_traffic(run_dir)
    lights = read_light_states(run_dir)
    centres = light_zone_centres(grid)
    veh = sc.vehicle
    counts: dict[str, int] = {}

    def stamp(t_s: float):
        ns = _ns(t_s)
        return Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)

    def quat(yaw: float):
        return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))

    def pose(x: float, y: float, yaw: float, z: float = 0.0):
        return Pose(position=Vector3(x=float(x), y=float(y), z=float(z)), orientation=quat(yaw))

    def colour(rgb, a: float = 1.0):
        return Color(r=rgb[0] / 255, g=rgb[1] / 255, b=rgb[2] / 255, a=a)

    ctx = foxglove.Context()
    out.parent.mkdir(parents=True, exist_ok=True)
    writer = foxglove.open_mcap(out, allow_overwrite=True, context=ctx)
    try:
        ch_tf = FrameTransformChannel("/tf", context=ctx)
        ch_pose = PoseInFrameChannel("/ego/pose", context=ctx)
        ch_est = PoseInFrameChannel("/ego/estimate", context=ctx)
        ch_body = SceneUpdateChannel("/ego/footprint", context=ctx)
        ch_path = SceneUpdateChannel("/plan/path", context=ctx)
        ch_veh = SceneUpdateChannel("/traffic/vehicles", context=ctx)
        ch_per = SceneUpdateChannel("/traffic/persons", context=ctx)
        ch_lights = SceneUpdateChannel("/lights", context=ctx) if lights else None
        ch_contacts = SceneUpdateChannel("/contacts", context=ctx)
        ch_log = foxglove.Channel("/log", schema=log_json_schema(), message_encoding="json", context=ctx)

        def put(channel, msg, t_s: float) -> None:
            channel.log(msg, log_time=_ns(t_s))
            counts[channel.topic()] = counts.get(channel.topic(), 0) + 1

        # the planned path and each replan, when it took over
        ticks = log["tick"].astype(int)
        t_of_tick = dict(zip(ticks.tolist(), log["time_s"].tolist()))
        for i, (t0, xy) in enumerate(paths):
            t_s = float(t_of_tick.get(int(t0), int(t0) * sc.simulation.dt_s))
            line = LinePrimitive(thickness=0.4, points=[Point3(x=float(p[0]), y=float(p[1]), z=0.05) for p in xy[::4]],
                                 color=colour((255, 215, 0)))
            put(ch_path, SceneUpdate(entities=[SceneEntity(timestamp=stamp(t_s), frame_id=WORLD_FRAME, id="plan",
                                                           lines=[line])]), t_s)
        centre_ahead = (veh.front_offset_m - veh.rear_overhang_m) / 2
        length = veh.front_offset_m + veh.rear_overhang_m
        no_traffic = (np.zeros((0, 4, 2)), np.zeros((0, 2)))
        for k in range(n):
            t_s = float(log["time_s"][k])
            ts = stamp(t_s)
            x, y, th = float(log["x_m"][k]), float(log["y_m"][k]), float(log["theta_rad"][k])
            put(ch_tf, FrameTransform(timestamp=ts, parent_frame_id=WORLD_FRAME, child_frame_id=CAR_FRAME,
                                      translation=Vector3(x=x, y=y, z=0.0), rotation=quat(th)), t_s)
            put(ch_pose, PoseInFrame(timestamp=ts, frame_id=WORLD_FRAME, pose=pose(x, y, th)), t_s)
            put(ch_est, PoseInFrame(timestamp=ts, frame_id=WORLD_FRAME,
                                    pose=pose(log["est_x_m"][k], log["est_y_m"][k], log["est_theta_rad"][k])), t_s)
            body = CubePrimitive(pose=pose(x + centre_ahead * math.cos(th), y + centre_ahead * math.sin(th), th,
                                           CAR_HEIGHT_M / 2),
                                 size=Vector3(x=length, y=veh.width_m, z=CAR_HEIGHT_M), color=colour((255, 60, 60), 0.9))
            put(ch_body, SceneUpdate(entities=[SceneEntity(timestamp=ts, frame_id=WORLD_FRAME, id="ego",
                                                           cubes=[body])]), t_s)
            others, persons = traffic.get(int(ticks[k]), no_traffic)
            cubes = []
            for c in np.asarray(others, float).reshape(-1, 4, 2):
                cx, cy, h, ln, wd = _box_from_corners(c)
                cubes.append(CubePrimitive(pose=pose(cx, cy, h, CAR_HEIGHT_M / 2),
                                           size=Vector3(x=ln, y=wd, z=CAR_HEIGHT_M), color=colour((235, 235, 235), 0.9)))
            put(ch_veh, SceneUpdate(entities=[SceneEntity(timestamp=ts, frame_id=WORLD_FRAME, id="vehicles",
                                                          cubes=cubes)]), t_s)
            cyl = [CylinderPrimitive(pose=pose(p[0], p[1], 0.0, PERSON_HEIGHT_M / 2),
                                     size=Vector3(x=2 * PERSON_RADIUS_M, y=2 * PERSON_RADIUS_M, z=PERSON_HEIGHT_M),
                                     bottom_scale=1.0, top_scale=1.0, color=colour((255, 0, 255)))
                   for p in np.asarray(persons, float).reshape(-1, 2)]
            put(ch_per, SceneUpdate(entities=[SceneEntity(timestamp=ts, frame_id=WORLD_FRAME, id="persons",
                                                          cylinders=cyl)]), t_s)
            if ch_lights is not None:
                spheres = [SpherePrimitive(pose=pose(*centres[z], 0.0, LIGHT_DRAW_Z_M),
                                           size=Vector3(x=1.5, y=1.5, z=1.5), color=colour(light_rgb(s)))
                           for z, s in sorted(lights.get(int(ticks[k]), {}).items()) if z in centres]
                put(ch_lights, SceneUpdate(entities=[SceneEntity(timestamp=ts, frame_id=WORLD_FRAME, id="lights",
                                                                 spheres=spheres)]), t_s)
            row = {"tick": int(ticks[k])}
            row.update({c: (float(log[c][k]) if math.isfinite(float(log[c][k])) else None) for c in FLOAT_COLUMNS})
            row.update({c: int(log[c][k]) for c in INT_COLUMNS})
            row.update({c: str(log[c][k]) for c in TEXT_COLUMNS})
            put(ch_log, row, t_s)
        for j, c in enumerate(contacts, start=1):
            t_s = float(c.get("time_s", 0.0))
            mark = SpherePrimitive(pose=pose(c["x_m"], c["y_m"], 0.0, 0.5), size=Vector3(x=1.5, y=1.5, z=1.5),
                                   color=colour((255, 0, 255), 0.8))
            text = TextPrimitive(pose=pose(c["x_m"], c["y_m"], 0.0, 2.5), billboard=True, font_size=14.0,
                                 scale_invariant=True, color=colour((255, 255, 255)),
                                 text=f"contact {j}: {c.get('kind')} {c.get('other_id') or ''}".strip())
            put(ch_contacts, SceneUpdate(entities=[SceneEntity(timestamp=stamp(t_s), frame_id=WORLD_FRAME,
                                                               id=f"contact-{j}", spheres=[mark], texts=[text])]), t_s)
    finally:
        writer.close()
    return out, counts
