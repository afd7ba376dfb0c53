"""`cosim import ... --name NAME`: one strict rule (ASCII letters, digits, - or _), checked before anything else,
and the interrupted-run message that names a log only when there is one."""

from __future__ import annotations

from pathlib import Path

import pytest

from conftest import run_cli

from cosim import master
from cosim.world.import_staging import check_import_name
from cosim.world.osm import OsmError

ROOT = Path(__file__).resolve().parent.parent
BAD_NAMES = ["", ".", "..", ".hidden", "a/b", "a\\b", "my map", "line\nbreak", "c:d", "tab\t", "é", "a*", "a;b"]


@pytest.mark.parametrize("name", BAD_NAMES, ids=repr)
def test_the_name_check_matches_its_message(name):
    with pytest.raises(OsmError, match=r"use a plain folder name \(letters, digits, - or _\)"):
        check_import_name(name, OsmError)


@pytest.mark.parametrize("name", ["campus", "IST_campus-2", "A", "0-9_"])
def test_plain_names_pass(name):
    check_import_name(name)


@pytest.mark.parametrize("command", ["osm", "drawing", "seed"])
@pytest.mark.parametrize("name", ["..", "c:d", "line\nbreak"], ids=repr)
def test_every_import_refuses_a_bad_name_before_looking_at_folders(tmp_path, monkeypatch, capsys, command, name):
    root = tmp_path / "root"
    (root / "maps").mkdir(parents=True)          # `--name ..` would be root itself: it exists
    src = {"osm": tmp_path / "new.osm", "drawing": ROOT / "maps" / "track", "seed": tmp_path / "seed"}[command]
    out_flag = "--out-dir" if command == "seed" else "--out-root"
    code, _, err = run_cli(monkeypatch, capsys, "import", command, str(src), "--name", name, out_flag, str(root),
                    "--force")
    assert code == 2 and "plain folder name (letters, digits, - or _)" in err and repr(name) in err
    assert "already exist" not in err
    assert sorted(p.name for p in root.rglob("*")) == ["maps"]     # nothing written


def _interrupt_at(monkeypatch, tick: int | None):
    """Ctrl-C in the run: in set-up (tick None) or at that tick of the loop."""
    if tick is None:
        def setup(self):
            raise KeyboardInterrupt
        monkeypatch.setattr(master.Master, "setup", setup)
    else:
        real = master.Master._tick

        def one_tick(self, k):
            if k == tick:
                raise KeyboardInterrupt
            return real(self, k)
        monkeypatch.setattr(master.Master, "_tick", one_tick)


@pytest.mark.parametrize("tick", [None, 20], ids=["in-setup", "at-tick-20"])
def test_an_interrupted_run_names_its_log_only_when_it_has_one(tmp_path, monkeypatch, capsys, tick):
    _interrupt_at(monkeypatch, tick)
    out = tmp_path / "run"
    code, _, err = run_cli(monkeypatch, capsys, "run", "track_basic", "--transport", "inprocess", "--out", str(out),
                    "--no-plots", "--no-animation", "--no-progress")
    assert code == 130 and "interrupted" in err
    if tick is None:
        assert not (out / "log.csv").exists()
        assert "log so far" not in err and "no log was written" in err
    else:
        assert (out / "log.csv").is_file() and f"its log so far is in {out}" in err
