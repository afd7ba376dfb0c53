"""Reading a SUMO configuration (``.sumocfg``) with sumolib: its net, route and additional files, and the rest.

Only what a map needs is carried over: the net (imported as ``cosim import net`` does), the
route files (vehicles, persons) and the additional files (TLS programs, vehicle types, ...).
The scenario's ``simulation.dt_s`` and ``simulation.seed`` win over the configuration's
``step-length`` and ``seed``; its begin and end times, and every other option, are not taken
(they are listed, so the import can say so). Paths in a configuration are relative to its folder.
"""

from __future__ import annotations

import gzip
import xml.sax
from dataclasses import dataclass, field
from pathlib import Path

from cosim.errors import CosimError

#: the option names (and SUMO's short synonyms) a configuration names its files with
NET_OPTIONS = ("net-file", "n")
ROUTE_OPTIONS = ("route-files", "r", "routes")
ADDITIONAL_OPTIONS = ("additional-files", "a", "additional")
#: options the scenario's own values replace
REPLACED_BY_SCENARIO = {"step-length": "simulation.dt_s", "seed": "simulation.seed",
                        "begin": "the run starts at 0 s", "b": "the run starts at 0 s",
                        "end": "simulation.end_time_s", "e": "simulation.end_time_s"}


class SumoConfigError(CosimError):
    """A SUMO configuration, or a file it names, is missing or not readable XML."""


@dataclass
class SumoConfig:
    """What a configuration names: files (absolute) and the options the run does not take."""

    path: Path
    net_file: Path
    route_files: list[Path] = field(default_factory=list)
    additional_files: list[Path] = field(default_factory=list)
    #: option -> value of the configuration, for each option a run leaves out
    not_taken: dict[str, str] = field(default_factory=dict)

    @property
    def begin_s(self) -> float:
        """The configuration's begin time (0 when it names none or it cannot be read)."""
        from sumolib.miscutils import parseTime

        value = self.not_taken.get("begin", self.not_taken.get("b", "0"))
        try:
            return float(parseTime(value))
        except (TypeError, ValueError):
            return 0.0

    def origin(self) -> dict[str, object]:
        """Where the material came from and what was left out (the record's ``origin``)."""
        return {"config": self.path.name, "net": self.net_file.name, "begin_s": self.begin_s,
                "not_taken": dict(sorted(self.not_taken.items())),
                "replaced_by_scenario": {k: REPLACED_BY_SCENARIO[k] for k in sorted(self.not_taken)
                                         if k in REPLACED_BY_SCENARIO}}


def check_xml(path: Path, what: str, handler: xml.sax.ContentHandler | None = None) -> None:
    """Refuse a file that is missing or not well-formed XML (gzip allowed), naming ``what`` it is.

    ``handler`` sees the parse (to read something from the file on the way); a plain one by default.
    """
    if not path.is_file():
        raise SumoConfigError(f"{what} {path} not found")
    opener = gzip.open if path.name.endswith(".gz") else open
    try:
        with opener(path, "rb") as f:
            xml.sax.parse(f, handler or xml.sax.ContentHandler())
    except xml.sax.SAXParseException as e:
        raise SumoConfigError(f"{what} {path}: not well-formed XML (line {e.getLineNumber()}, column "
                              f"{e.getColumnNumber()}: {e.getMessage()}); fix or re-export the file") from None
    except (OSError, EOFError) as e:
        raise SumoConfigError(f"{what} {path}: cannot be read ({e})") from None


def _file_list(value: str) -> list[str]:
    """SUMO's file list: comma separated (spaces around the commas allowed)."""
    return [v.strip() for v in value.split(",") if v.strip()]


def read_sumocfg(path: str | Path) -> SumoConfig:
    """Read ``path`` (sumolib's option reader); every file it names must exist and be well-formed XML."""
    from sumolib.options import readOptions

    cfg = Path(path)
    if not cfg.is_file():
        raise SumoConfigError(f"SUMO configuration {cfg} not found (give the .sumocfg file)")
    try:
        options = readOptions(str(cfg))
    except xml.sax.SAXParseException as e:
        raise SumoConfigError(f"SUMO configuration {cfg}: not well-formed XML (line {e.getLineNumber()}, column "
                              f"{e.getColumnNumber()}: {e.getMessage()})") from None
    except OSError as e:
        raise SumoConfigError(f"SUMO configuration {cfg}: cannot be read ({e})") from None
    base = cfg.parent

    def resolve(name: str) -> Path:
        p = Path(name)
        return p if p.is_absolute() else base / p

    net: Path | None = None
    routes: list[Path] = []
    additional: list[Path] = []
    not_taken: dict[str, str] = {}
    for opt in options:
        if opt.name in NET_OPTIONS:
            net = resolve(opt.value.strip())
        elif opt.name in ROUTE_OPTIONS:
            routes += [resolve(v) for v in _file_list(opt.value)]
        elif opt.name in ADDITIONAL_OPTIONS:
            additional += [resolve(v) for v in _file_list(opt.value)]
        else:
            not_taken[opt.name] = opt.value
    if net is None:
        raise SumoConfigError(f"SUMO configuration {cfg} names no net (<net-file value=\"...\"/> in its <input>): "
                              "add it, or import the net alone with `cosim import net FILE.net.xml`")
    check_xml(net, f"the net of {cfg.name} (net-file)")
    for p in routes:
        check_xml(p, f"route file of {cfg.name} (route-files)")
    for p in additional:
        check_xml(p, f"additional file of {cfg.name} (additional-files)")
    return SumoConfig(cfg, net, routes, additional, not_taken)
