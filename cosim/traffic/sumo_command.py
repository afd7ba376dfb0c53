"""SUMO's command line for one run: net, step, seed, collision checks, route file, outputs."""

from __future__ import annotations

from pathlib import Path

from cosim.errors import CosimError
from cosim.world.sumo_tools import sumo_binary


class SumoError(CosimError):
    """SUMO refused something (a bad net, route file, or a second SUMO in this process)."""


def sumo_command(*, net_file: Path, dt_s: float, seed: int, gui: bool, route_file: str | None,
                 scenario_dir: Path | None, out_dir: Path | None, extra_sumo_args: tuple[str, ...]) -> list[str]:
    """The command that starts SUMO (sumo-gui with ``gui``); a relative ``route_file`` starts at ``scenario_dir``."""
    binary = sumo_binary("sumo-gui" if gui else "sumo")
    cmd = [str(binary), "-n", str(net_file), "--step-length", f"{dt_s:.6g}",
           "--seed", str(seed), "--no-step-log", "true", "--begin", "0",
           "--collision.action", "warn", "--collision.check-junctions", "true",
           # a collision is an overlap, not a gap below minGap (SUMO's default factor 1 reports the ego
           # stopped 2.4 m behind a scripted person's shadow as one)
           "--collision.mingap-factor", "0",
           "--ignore-route-errors", "true", "--pedestrian.model", "striping",
           "--time-to-teleport", "300", "--default.speeddev", "0.1"]
    if not gui:
        cmd += ["--no-warnings", "true"]
    else:
        cmd += ["--start", "true", "--quit-on-end", "true", "--delay", "100"]
    rf = route_file
    if rf:
        p = Path(rf)
        if not p.is_absolute() and scenario_dir is not None:
            p = scenario_dir / p
        if not p.is_file():
            raise SumoError(f"traffic.route_file {rf}: {p} not found (paths are relative to the scenario file)")
        cmd += ["-r", str(p)]
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        cmd += ["--tripinfo-output", str(out_dir / "sumo_tripinfo.xml"),
                "--collision-output", str(out_dir / "sumo_collisions.xml"),
                "--statistic-output", str(out_dir / "sumo_statistics.xml"),
                "--log", str(out_dir / "sumo.log")]
    return cmd + list(extra_sumo_args)
