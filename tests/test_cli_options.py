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
