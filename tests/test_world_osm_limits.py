"""OSM import: a gzip bomb (a small .osm.gz that unpacks to gigabytes) is refused before it is held in memory."""

from __future__ import annotations

import gzip
import resource
import sys
from pathlib import Path

import pytest

from cosim.cli import main
from cosim.world.osm import MAX_OSM_XML_MB, OsmError, clean_osm

TINY_OSM = b'<?xml version="1.0"?>\n<osm version="0.6"><node id="1" lat="0.0" lon="0.0"/></osm>\n'


def write_bomb(path: Path, unpacked_mb: int) -> Path:
    """An OSM header followed by ``unpacked_mb`` MB of spaces: gzip members of 1 MB each (1 kB packed)."""
    member = gzip.compress(b" " * 1_000_000, compresslevel=9)
    with path.open("wb") as f:
        f.write(gzip.compress(TINY_OSM))
        for _ in range(unpacked_mb):
            f.write(member)
    return path


def test_a_gzip_bomb_is_refused_at_the_cap_without_unpacking_it(tmp_path):
    bomb = write_bomb(tmp_path / "bomb.osm.gz", 2000)      # 2 GB of XML
    assert bomb.stat().st_size < 3_000_000
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with pytest.raises(OsmError) as e:
        clean_osm(bomb, tmp_path / "clean.osm.xml")
    msg = str(e.value)
    assert str(bomb) in msg and f"more than {MAX_OSM_XML_MB:g} MB" in msg and "--max-osm-mb" in msg
    grown_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0) / 1024
    assert grown_mb < MAX_OSM_XML_MB * 1.5                 # the cap is what was held, not the 2 GB
    assert not (tmp_path / "clean.osm.xml").exists()


def test_the_cap_applies_to_plain_xml_and_can_be_raised(tmp_path):
    padded = tmp_path / "padded.osm"
    padded.write_bytes(TINY_OSM + b" " * 2_000_000)         # whitespace after the root is valid XML
    gz = tmp_path / "padded.osm.gz"
    gz.write_bytes(gzip.compress(padded.read_bytes()))
    for src in (padded, gz):
        with pytest.raises(OsmError, match="more than 1 MB of OSM XML"):
            clean_osm(src, tmp_path / "clean.osm.xml", max_xml_mb=1.0)
        info = clean_osm(src, tmp_path / "clean.osm.xml", max_xml_mb=3.0)
        assert info.nodes == 1


def test_import_osm_refuses_a_bomb_names_the_flag_and_writes_nothing(tmp_path, monkeypatch, capsys):
    bomb = write_bomb(tmp_path / "bomb.osm.gz", 5)
    monkeypatch.setattr(sys, "argv", ["cosim", "import", "osm", str(bomb), "--name", "bomb",
                                      "--out-root", str(tmp_path / "out"), "--max-osm-mb", "2"])
    with pytest.raises(SystemExit) as e:
        main()
    err = capsys.readouterr().err
    assert e.value.code == 2 and "Traceback" not in err
    assert "more than 2 MB of OSM XML" in err and "--max-osm-mb" in err
    assert not (tmp_path / "out" / "maps" / "bomb").exists() and not (tmp_path / "out" / "sumo_nets" / "bomb").exists()
