"""Options a user types the same way on every command."""

from __future__ import annotations

import sys

import pytest

from conftest import require_shared
from cosim.cli import main


def test_import_seed_takes_out_root_like_the_other_imports(tmp_path, monkeypatch, capsys):
    folder = require_shared("seed_maps", "car_track")
    monkeypatch.setattr(sys, "argv", ["cosim", "import", "seed", str(folder), "--name", "ct",
                                      "--out-root", str(tmp_path), "--no-net"])
    with pytest.raises(SystemExit) as e:
        main()
    assert int(e.value.code or 0) == 0, capsys.readouterr().err
    assert (tmp_path / "maps" / "ct" / "grid.json").is_file()
    assert (tmp_path / "scenarios" / "ct.toml").is_file()


def test_gui_paces_the_run_to_the_wall_clock(tmp_path, monkeypatch):
    """sumo-gui does not pace TraCI steps itself: `--gui` asks the master for real time."""
    import cosim.cli
    import cosim.traffic

    seen = {}
    monkeypatch.setattr(cosim.traffic, "require_display", lambda: None)
    monkeypatch.setattr(cosim.cli, "run_command", lambda scenario, **kw: seen.update(kw))
    for args, paced in ((["--gui"], True), ([], False), (["--real-time"], True)):
        seen.clear()
        monkeypatch.setattr(sys, "argv", ["cosim", "run", "track_basic", "--out", str(tmp_path / "r"), *args])
        with pytest.raises(SystemExit) as e:
            main()
        assert int(e.value.code or 0) == 0
        assert seen["real_time"] is paced and seen["gui"] is ("--gui" in args)
