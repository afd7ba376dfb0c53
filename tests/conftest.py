"""Shared fixtures. Data under ../shared (seed maps, OSM extracts) is read in place, never copied
into the project; tests that need it skip on a clone without it, unless COSIM_REQUIRE_SHARED=1
(set by .ci/run), where a missing ../shared is a failure."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

PROJECT_ROOT = Path(__file__).resolve().parent.parent
SHARED_DIR = PROJECT_ROOT.parent / "shared"


def require_shared(*parts: str) -> Path:
    """Path inside ../shared; skip (or fail under COSIM_REQUIRE_SHARED=1) when absent."""
    p = SHARED_DIR.joinpath(*parts)
    if not p.exists():
        msg = f"{p} not found: this test needs the project's ../shared data folder"
        if os.environ.get("COSIM_REQUIRE_SHARED") == "1":
            pytest.fail(msg + " (COSIM_REQUIRE_SHARED=1: it must be there)")
        pytest.skip(msg)
    return p


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    return require_shared()


@pytest.fixture(scope="session")
def seed_maps_dir() -> Path:
    return require_shared("seed_maps")


@pytest.fixture(scope="session")
def osm_dir() -> Path:
    return require_shared("osm")


def run_cli(monkeypatch, capsys, *args: str, env: dict[str, str | None] | None = None) -> tuple[int, str, str]:
    """`cosim ARGS` through the console entry point in this process: (exit code, stdout, stderr)."""
    from cosim.cli import main

    for k, v in (env or {}).items():
        if v is None:
            monkeypatch.delenv(k, raising=False)
        else:
            monkeypatch.setenv(k, v)
    monkeypatch.setattr(sys, "argv", ["cosim", *args])
    with pytest.raises(SystemExit) as e:
        main()
    out = capsys.readouterr()
    assert "Traceback" not in out.err
    return int(e.value.code or 0), out.out, out.err
