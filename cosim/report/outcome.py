"""The outcome report of a run: what the car spent its time on, where it lost time against the plan, what it
touched, which lights and stop signs it met, and the energy per km (report.md, and the end of `cosim run`).

Everything is read from the run's summary.json and log.csv (never re-simulated). The control reasons are
the log's ``reason`` column, ordered as control ranks them (``cosim.control.rules.REASON_PRIORITY``), so a
reason that control adds shows up here without a change; a reason this module has no words for is shown by
its name.

Where the difference between the predicted and the driven duration went: the plan's mean speed
``v_plan = planned distance / predicted duration`` says how long each metre should take. A tick that covers
``ds`` metres in ``dt`` seconds loses ``dt - ds / v_plan`` seconds against the plan (negative: it gained).
Summed per control reason, plus ``(driven distance - planned distance) / v_plan`` for a longer or shorter
path, this adds up exactly to driven minus predicted duration.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cosim.control.rules import REASON_PRIORITY
from cosim.report.run_view import true_runs
from cosim.report.runlog import FLAG_COLUMNS, read_log
from cosim.report.summary import STOP_LOOKBACK_S, STOPPED_MPS, zone_visits
from cosim.world.codes import Code

REPORT_FILE = "report.md"

#: control reason -> (words, what it means); README "Control reasons" says the same
REASON_WORDS: dict[str, tuple[str, str]] = {
    "cruise": ("cruise", "the straight-road speed tier or the car's maximum speed binds"),
    "curve": ("curve", "a curve speed tier binds (heading change over the next 10 m, wheel angle)"),
    "energy_cap": ("energy cap", "the navigation's energy-based speed cap binds (battery running low)"),
    "speed_limit": ("speed limit", "a speed-limit zone (or the lane's speed) binds"),
    "crosswalk": ("crosswalk", "slowing to the crosswalk speed before a crosswalk"),
    "inherent_collision": ("collision predicted", "the lidar predicts a collision: slow to a crawl"),
    "goal": ("stopping at the goal", "braking to stand at the goal"),
    "stop_sign": ("stop sign", "braking for or standing at a stop sign"),
    "red_light": ("waiting at red light", "braking for or standing at a red (or yellow) light"),
    "person": ("person ahead", "braking for or standing before a person on the path"),
    "vehicle_ahead": ("vehicle ahead", "following or standing behind another vehicle on the path"),
    "yield": ("yielding", "giving way at a junction to a vehicle SUMO's link logic gives the right of way"),
    "crossing_person": ("person on a crossing", "waiting for a person on (or stepping onto) a crossing the car passes"),
    "stop_link": ("stop at a stop line", "the full stop a stop link or an all-way stop asks for, then go when clear"),
    "blocked": ("blocked", "the way ahead is blocked: waiting"),
    "off_path": ("off the path", "the estimate is too far from the path: stop and wait for a replan"),
    "energy_empty": ("battery empty", "the battery is empty: the car stops"),
}

#: log flag -> words (the sensors' flags, FLAG_COLUMNS); README "Flags" says what each means
FLAG_WORDS: dict[str, str] = {
    "red_light": "red light seen ahead",
    "stop_sign": "stop sign seen ahead",
    "person": "person seen ahead",
    "crosswalk": "crosswalk seen ahead",
    "speed_limit": "speed-limit zone ahead",
    "inherent_collision": "collision predicted",
    "proximity_collision": "touching (proximity)",
    "gps_lost": "GPS lost",
    "energy_empty": "battery empty",
    "kidnap_detected": "kidnap detected",
    "vehicle_ahead": "vehicle ahead",
}

#: contact kind -> words
CONTACT_WORDS = {"road_edge": "road edge (off-road cell)", "vehicle": "another vehicle", "person": "a person"}


def reason_words(reason: str) -> str:
    """The reason in words ('waiting at red light'); an unknown reason by its name, underscores as spaces."""
    return REASON_WORDS.get(reason, (reason.replace("_", " "), ""))[0]


def flag_words(flag: str) -> str:
    return FLAG_WORDS.get(flag, flag.replace("_", " "))


def ordered_reasons(seen) -> list[str]:
    """The reasons seen, in control's priority order; unknown ones after, by name."""
    seen = {str(r) for r in seen if str(r)}
    known = [r for r in REASON_PRIORITY if r in seen]
    return known + sorted(seen - set(known))


@dataclass
class ReasonTime:
    reason: str
    seconds: float
    share: float
    #: seconds lost against the plan's mean speed while this reason bound (negative: gained)
    lost_s: float


@dataclass
class Episode:
    """A stretch of consecutive ticks: a wait at a light, a stop at a sign."""

    time_s: float
    duration_s: float
    x_m: float
    y_m: float
    min_speed_mps: float
    zone: int = 0
    name: str = ""
    detail: str = ""


@dataclass
class Outcome:
    """The report's figures (SI), built by :func:`build_outcome`."""

    scenario: str
    end_reason: str
    reached_goal: bool
    driven_s: float
    predicted_s: float
    planned_distance_m: float
    driven_distance_m: float
    reasons: list[ReasonTime]
    #: the part of driven - predicted that a longer (positive) or shorter path explains
    distance_difference_s: float
    contacts: list[dict[str, Any]]
    contacts_by_kind: dict[str, int]
    red_light_waits: list[Episode]
    red_lights_run: int
    stop_signs: list[Episode]
    stop_signs_run: int
    energy_used_J: float
    flags_s: dict[str, float] = field(default_factory=dict)

    @property
    def energy_Wh_per_km(self) -> float:
        km = self.driven_distance_m / 1000.0
        return self.energy_used_J / 3600.0 / km if km > 0 else float("nan")

    def to_json(self) -> dict[str, Any]:
        return {"driven_s": self.driven_s, "predicted_s": self.predicted_s,
                "time_per_reason": {r.reason: {"seconds": r.seconds, "share": r.share, "lost_s": r.lost_s}
                                    for r in self.reasons},
                "distance_difference_s": self.distance_difference_s,
                "red_light_waits": [vars(e) for e in self.red_light_waits],
                "stop_signs": [vars(e) for e in self.stop_signs],
                "energy_Wh_per_km": self.energy_Wh_per_km, "flags_s": self.flags_s}


def _next_zone(log: dict[str, np.ndarray], row: int, code: int) -> int:
    """The zone of ``code`` the car's front is in at ``row`` or enters next (0: none)."""
    if "front_zone" not in log or "front_code" not in log:
        return 0
    hit = np.flatnonzero(np.asarray(log["front_code"][row:]).astype(int) == int(code))
    return int(log["front_zone"][row + hit[0]]) if len(hit) else 0


#: zone names longer than this are cut in the report's tables (OSM light names hold whole junction ids)
ZONE_NAME_CHARS = 40


def _zone_name(zones: dict[int, str], z: int) -> str:
    name = zones.get(int(z), "")
    return name if len(name) <= ZONE_NAME_CHARS else name[:ZONE_NAME_CHARS - 3] + "..."


def build_outcome(summary: dict[str, Any], log: dict[str, np.ndarray], zone_names: dict[int, str] | None = None,
                  ) -> Outcome:
    """The outcome from a run's summary and log columns (pure: no files)."""
    zone_names = zone_names or {}
    n = len(log.get("tick", ()))
    t = np.asarray(log.get("time_s", np.zeros(0)), float)
    dt = float(np.median(np.diff(t))) if n > 1 else 0.1
    plan = summary.get("plan") or {}
    predicted = float(plan.get("predicted_duration_s") or 0.0)
    planned_m = float(plan.get("distance_m") or 0.0)
    driven_s = n * dt
    reasons_col = np.asarray([str(r) for r in log.get("reason", [])], dtype=object)
    x, y = np.asarray(log.get("x_m", []), float), np.asarray(log.get("y_m", []), float)
    v = np.abs(np.asarray(log.get("v_mps", []), float))
    # metres each tick covers: from its row to the next (a kidnap's jump left out; the last tick: its speed)
    ds = np.zeros(n)
    if n:
        ds[:-1] = np.hypot(np.diff(x), np.diff(y))
        jumped = np.array(["kidnap" in str(e) for e in log.get("event", [""] * n)], bool)[1:]
        ds[:-1][jumped] = v[:-1][jumped] * dt
        ds[-1] = v[-1] * dt
    driven_m = float(summary.get("distance_driven_m", ds.sum()))
    v_plan = planned_m / predicted if predicted > 0 and planned_m > 0 else 0.0
    reasons = []
    for r in ordered_reasons(reasons_col):
        sel = reasons_col == r
        secs = float(sel.sum()) * dt
        lost = float(np.sum(dt - ds[sel] / v_plan)) if v_plan > 0 else 0.0
        reasons.append(ReasonTime(r, secs, secs / driven_s if driven_s > 0 else 0.0, lost))
    reasons.sort(key=lambda rt: -rt.seconds)
    # sum over reasons of (dt - ds / v_plan) = driven - sum(ds) / v_plan; adding the path-length term
    # (sum(ds) - planned) / v_plan gives driven - planned / v_plan = driven - predicted, exactly
    dist_term = (float(ds.sum()) - planned_m) / v_plan if v_plan > 0 else 0.0

    waits = []
    for i, j in true_runs(reasons_col == "red_light"):
        zone = _next_zone(log, i, Code.TRAFFIC_LIGHT)
        waits.append(Episode(float(t[i]), float((j - i + 1) * dt), float(x[j]), float(y[j]), float(v[i:j + 1].min()),
                             zone, _zone_name(zone_names, zone),
                             "stood" if v[i:j + 1].min() < STOPPED_MPS else "slowed"))
    stops = []
    back = int(round(STOP_LOOKBACK_S / dt)) if dt > 0 else 0
    for zone, i, j in (zone_visits(log, Code.STOP_SIGN) if n else []):
        lo = max(0, i - back)
        still = np.flatnonzero(v[lo:j + 1] < STOPPED_MPS)
        if len(still):
            k0 = lo + int(still[0])
            stood = float(np.sum(v[lo:j + 1] < STOPPED_MPS)) * dt
            stops.append(Episode(float(t[k0]), float(stood), float(x[k0]), float(y[k0]), float(v[lo:j + 1].min()),
                                 zone, _zone_name(zone_names, zone), "stopped"))
        else:
            stops.append(Episode(float(t[i]), 0.0, float(x[i]), float(y[i]), float(v[lo:j + 1].min()), zone,
                                 _zone_name(zone_names, zone), "NOT stopped (run)"))
    flags = {f: float(np.sum(np.asarray(log[f]) > 0)) * dt for f in FLAG_COLUMNS if f in log}
    return Outcome(
        scenario=str(summary.get("scenario", "")), end_reason=str(summary.get("end_reason", "")),
        reached_goal=bool(summary.get("reached_goal", False)), driven_s=driven_s, predicted_s=predicted,
        planned_distance_m=planned_m, driven_distance_m=driven_m, reasons=reasons, distance_difference_s=dist_term,
        contacts=list(summary.get("contacts") or []), contacts_by_kind=dict(summary.get("contacts_by_kind") or {}),
        red_light_waits=waits, red_lights_run=int(summary.get("red_lights_run", 0)), stop_signs=stops,
        stop_signs_run=int(summary.get("stop_signs_run", 0)), energy_used_J=float(summary.get("energy_used_J", 0.0)),
        flags_s=flags)


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    w = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(header)]
    out = ["| " + " | ".join(h.ljust(w[i]) for i, h in enumerate(header)) + " |",
           "|" + "|".join("-" * (x + 2) for x in w) + "|"]
    out += ["| " + " | ".join(c.ljust(w[i]) for i, c in enumerate(r)) + " |" for r in rows]
    return out


def outcome_markdown(o: Outcome) -> str:
    """report.md: the outcome as Markdown tables."""
    lines = [f"# Run report: {o.scenario}", "",
             f"End: **{o.end_reason}** ({'goal reached' if o.reached_goal else 'goal NOT reached'}), "
             f"{o.driven_s:.1f} s driven over {o.driven_distance_m:.1f} m.", "",
             "## Time per control reason", "",
             "What bound the speed command each tick (README: Control reasons). 'Lost' is the time against the "
             "plan's mean speed while the reason bound (negative: gained).", ""]
    lines += _table(["reason", "seconds", "share", "lost vs plan s"],
                    [[reason_words(r.reason), f"{r.seconds:.1f}", f"{100 * r.share:.1f} %", f"{r.lost_s:+.1f}"]
                     for r in o.reasons])
    diff = o.driven_s - o.predicted_s
    lines += ["", "## Predicted against driven", "",
              f"Predicted {o.predicted_s:.1f} s for {o.planned_distance_m:.1f} m "
              f"(plan mean {3.6 * o.planned_distance_m / o.predicted_s if o.predicted_s > 0 else 0:.1f} km/h); "
              f"driven {o.driven_s:.1f} s for {o.driven_distance_m:.1f} m: {diff:+.1f} s.", ""]
    parts = sorted(o.reasons, key=lambda r: -abs(r.lost_s))
    rows = [[reason_words(r.reason), f"{r.lost_s:+.1f}"] for r in parts if abs(r.lost_s) >= 0.05]
    rows.append(["distance driven against planned", f"{o.distance_difference_s:+.1f}"])
    rows.append(["total (driven - predicted)", f"{diff:+.1f}"])
    lines += ["Where the difference went:", ""] + _table(["part", "seconds"], rows)
    lines += ["", "## Contacts", ""]
    kinds = ", ".join(f"{k} {n}" for k, n in o.contacts_by_kind.items()) or "none"
    lines += [f"By kind: {kinds}.", ""]
    if o.contacts:
        lines += _table(["time s", "kind", "other id", "x m", "y m", "speed km/h"],
                        [[f"{c.get('time_s', 0):.1f}", CONTACT_WORDS.get(c.get("kind"), str(c.get("kind"))),
                          str(c.get("other_id") or "-"), f"{c.get('x_m', 0):.1f}", f"{c.get('y_m', 0):.1f}",
                          f"{3.6 * float(c.get('speed_mps', 0)):.1f}"] for c in o.contacts])
    else:
        lines.append("No contact.")
    lines += ["", "## Red lights", "", f"Red lights run: {o.red_lights_run}. Waits at a red (or yellow) light: "
              f"{len(o.red_light_waits)}.", ""]
    if o.red_light_waits:
        lines += _table(["from s", "for s", "x m", "y m", "light", "outcome"],
                        [[f"{e.time_s:.1f}", f"{e.duration_s:.1f}", f"{e.x_m:.1f}", f"{e.y_m:.1f}",
                          e.name or (f"zone {e.zone}" if e.zone else "-"), e.detail] for e in o.red_light_waits])
    lines += ["", "## Stop signs", "", f"Stop signs run: {o.stop_signs_run}. Stop signs met: {len(o.stop_signs)}.", ""]
    if o.stop_signs:
        lines += _table(["at s", "stood s", "x m", "y m", "sign", "outcome"],
                        [[f"{e.time_s:.1f}", f"{e.duration_s:.1f}", f"{e.x_m:.1f}", f"{e.y_m:.1f}",
                          e.name or f"zone {e.zone}", e.detail] for e in o.stop_signs])
    lines += ["", "## Energy", "",
              f"{o.energy_used_J / 1e3:.1f} kJ used ({o.energy_used_J / 3.6e6:.4f} kWh) over "
              f"{o.driven_distance_m / 1000:.3f} km: **{o.energy_Wh_per_km:.1f} Wh/km**.", "",
              "## Flags", "", "Seconds each sensor flag was raised (README: Flags).", ""]
    lines += _table(["flag", "seconds"], [[flag_words(f), f"{s:.1f}"] for f, s in o.flags_s.items()])
    return "\n".join(lines) + "\n"


def outcome_text(o: Outcome, top: int = 5) -> str:
    """The few lines `cosim run` prints at its end."""
    diff = o.driven_s - o.predicted_s
    reasons = ", ".join(f"{reason_words(r.reason)} {r.seconds:.1f} s ({100 * r.share:.0f} %)" for r in o.reasons[:top])
    lost = sorted((r for r in o.reasons if r.lost_s > 0.05), key=lambda r: -r.lost_s)[:3]
    went = ", ".join(f"{reason_words(r.reason)} {r.lost_s:+.1f} s" for r in lost) or "nowhere in particular"
    lines = [f"time per control reason: {reasons}",
             f"predicted {o.predicted_s:.1f} s, driven {o.driven_s:.1f} s ({diff:+.1f} s): lost to {went}; "
             f"distance driven against planned {o.distance_difference_s:+.1f} s"]
    if o.contacts:
        lines.append("contacts: " + "; ".join(
            f"{c.get('kind')} {c.get('other_id') or ''} at ({c.get('x_m', 0):.1f}, {c.get('y_m', 0):.1f}) m, "
            f"t {c.get('time_s', 0):.1f} s".replace("  ", " ") for c in o.contacts[:5]))
    lines.append(f"red lights waited at {len(o.red_light_waits)} (run {o.red_lights_run}), stop signs stopped at "
                 f"{sum(1 for e in o.stop_signs if e.detail == 'stopped')} of {len(o.stop_signs)} (run "
                 f"{o.stop_signs_run}), energy {o.energy_Wh_per_km:.1f} Wh/km")
    return "\n".join(lines)


def load_outcome(out_dir: Path) -> Outcome:
    """The outcome of a run folder (summary.json, log.csv and the map's zone names)."""
    out_dir = Path(out_dir)
    summary = json.loads((out_dir / "summary.json").read_text())
    log = read_log(out_dir / "log.csv")
    try:
        from cosim.report.run_files import load_zone_names
        names = load_zone_names(out_dir)
    except Exception:  # noqa: BLE001 - the names are a nicety; the report stands without them
        names = {}
    return build_outcome(summary, log, names)


def write_outcome_report(out_dir: Path) -> tuple[Path, Outcome]:
    """report.md in the run folder; returns its path and the outcome."""
    o = load_outcome(out_dir)
    p = Path(out_dir) / REPORT_FILE
    p.write_text(outcome_markdown(o))
    return p, o
