"""cosim.world.import_staging: the name check, targets, staged build and atomic publish every import shares."""

from __future__ import annotations

import pytest

from cosim import paths
from cosim.errors import CosimError
from cosim.world.import_staging import ImportTargets, check_import_name, copy_tree_atomic, staged_build
from cosim.world.osm import OsmError


@pytest.mark.parametrize("bad", ["", "a/b", "a\\b", "a b", ".hidden", "../evil"])
def test_a_name_must_be_a_plain_folder_name(bad):
    with pytest.raises(CosimError, match="plain folder name"):
        check_import_name(bad)
    with pytest.raises(OsmError, match="plain folder name"):
        ImportTargets.under(bad, error=OsmError)
    check_import_name("my_campus-2")


def test_targets(tmp_path):
    t = ImportTargets.under("x", tmp_path)
    assert (t.net_file, t.map_dir) == (tmp_path / "sumo_nets" / "x" / "x.net.xml", tmp_path / "maps" / "x")
    t = ImportTargets.under("x", tmp_path, maps_dir=tmp_path / "m", nets_dir=tmp_path / "n")
    assert (t.net_dir, t.map_dir) == (tmp_path / "n" / "x", tmp_path / "m" / "x")
    assert ImportTargets.under("x").nets_dir == paths.PROJECT_ROOT / "sumo_nets"


def test_a_finished_build_replaces_the_old_folders_and_leaves_no_temporary_folder(tmp_path):
    t = ImportTargets.under("x", tmp_path)
    (t.map_dir).mkdir(parents=True)
    (t.map_dir / "old.txt").write_text("old")
    with staged_build(t) as b:
        assert b.folder.parent == t.nets_dir and b.net_dir.is_dir() and b.map_dir.is_dir()
        b.write_netconvert_log("log")
        b.write_record({"source": "here"})
        (b.map_dir / "grid.json").write_text("{}")
        b.publish()
    assert sorted(p.name for p in t.net_dir.iterdir()) == ["import.json", "netconvert.log"]
    assert [p.name for p in t.map_dir.iterdir()] == ["grid.json"]             # the old map is gone
    assert [p.name for p in t.nets_dir.iterdir()] == ["x"]                      # no .import-* left


def test_a_failed_build_changes_nothing(tmp_path):
    t = ImportTargets.under("x", tmp_path)
    t.net_dir.mkdir(parents=True)
    (t.net_dir / "x.net.xml").write_text("old net")
    with pytest.raises(RuntimeError):
        with staged_build(t) as b:
            b.write_record({"half": "done"})
            raise RuntimeError("netconvert failed")
    assert [p.name for p in t.net_dir.iterdir()] == ["x.net.xml"]
    assert [p.name for p in t.nets_dir.iterdir()] == ["x"]


def test_a_map_rebuilt_in_place_keeps_its_source(tmp_path):
    t = ImportTargets.under("x", tmp_path)
    t.map_dir.mkdir(parents=True)
    (t.map_dir / "drawing.json").write_text("source")
    (t.map_dir / "grid.json").write_text("old")
    with staged_build(t) as b:
        (b.map_dir / "grid.json").write_text("new")
        b.publish(map_in_place=True)
    assert (t.map_dir / "drawing.json").read_text() == "source" and (t.map_dir / "grid.json").read_text() == "new"


def test_copy_tree_atomic_replaces_a_folder(tmp_path):
    src, dst = tmp_path / "src", tmp_path / "out" / "dst"
    src.mkdir()
    (src / "a").write_text("new")
    dst.mkdir(parents=True)
    (dst / "b").write_text("old")
    copy_tree_atomic(src, dst)
    assert [p.name for p in dst.iterdir()] == ["a"] and not src.exists()
    assert [p.name for p in dst.parent.iterdir()] == ["dst"]
