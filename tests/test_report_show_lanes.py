"""`cosim show` and the street look-up read a net's lanes and street names from the lane cache (the .npz a
run writes), not from the net's XML: the first call writes the cache, later ones never call sumolib's parser,
and the picture is the same bit for bit."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from cosim import lane_cache, paths
from cosim.errors import CosimError
from cosim.report.map_render import STREET_LABEL_COLOUR
from cosim.report.map_show import show
from cosim.world.checkpoint_formats import CheckpointFormatError, find_street, street_names
from cosim.world.lane_network import load_lane_network
from cosim.world.net_lanes import read_net
from sumo_helpers import sumolib_street_names

JUNCTIONS_NET = paths.SUMO_NETS_DIR / "junctions" / "junctions.net.xml"


@pytest.fixture
def no_net_parse(monkeypatch):
    """After this, any parse of a SUMO net with sumolib fails the test."""
    import sumolib.net

    def refuse(*args, **kwargs):
        raise AssertionError(f"the net was parsed with sumolib: {args}")

    return lambda: monkeypatch.setattr(sumolib.net, "readNet", refuse)


def test_the_cache_keeps_the_edges_street_names(tmp_path, monkeypatch):
    monkeypatch.setattr(paths, "RUNS_DIR", tmp_path / "runs")
    fresh = load_lane_network(JUNCTIONS_NET)
    assert len(fresh.edge_names) == len(fresh.edge_ids)
    assert all(n == "" for n, internal in zip(fresh.edge_names, fresh.edge_internal) if internal)
    lane_cache.cached_lane_network(JUNCTIONS_NET)  # writes the cache
    cached = lane_cache.cached_lane_network(JUNCTIONS_NET)
    assert cached.edge_names == fresh.edge_names and cached.edge_ids == fresh.edge_ids
    streets = street_names(cached)
    # the same streets, the same edges in the same order, as sumolib's own edges give
    assert list(streets.items()) == list(sumolib_street_names(JUNCTIONS_NET).items())
    assert sorted(streets) == ["Main Road", "Ring", "Side Street"] and len(streets["Ring"]) >= 4


def test_an_older_cache_is_never_read_and_one_without_edge_names_is_made_again(tmp_path, monkeypatch):
    """The cache file's name carries the schema version, and a file lacking a field is written again."""
    monkeypatch.setattr(paths, "RUNS_DIR", tmp_path / "runs")
    new_file = lane_cache.lane_cache_file(JUNCTIONS_NET)
    monkeypatch.setattr(lane_cache.LaneNetwork, "SCHEMA_VERSION", 1)
    assert lane_cache.lane_cache_file(JUNCTIONS_NET) != new_file
    old_file = lane_cache.lane_cache_file(JUNCTIONS_NET)
    lane_cache.cached_lane_network(JUNCTIONS_NET)
    with np.load(old_file) as d:  # what a version 1 file held: no edge names
        arrays = {k: d[k] for k in d.files if k != "edge_names"}
    np.savez(old_file, **arrays)
    again = lane_cache.cached_lane_network(JUNCTIONS_NET)  # a file without them is made again
    assert sorted(street_names(again)) == ["Main Road", "Ring", "Side Street"]
    with np.load(old_file) as d:
        assert "edge_names" in d.files


def test_show_draws_the_street_names_from_the_cache_without_parsing_the_net(tmp_path, monkeypatch, no_net_parse):
    monkeypatch.setattr(paths, "RUNS_DIR", tmp_path / "runs")
    first = show("junctions", tmp_path / "first.png")
    assert first.has_net and lane_cache.lane_cache_file(JUNCTIONS_NET).is_file()  # the first show wrote it
    campus = cv2.imread(str(show("campus", tmp_path / "campus.png").path), cv2.IMREAD_COLOR)  # a net with no names
    no_net_parse()
    with pytest.raises(CosimError, match="parsed with sumolib"):  # the patch holds
        read_net(JUNCTIONS_NET)
    again = show("junctions", tmp_path / "again.png")
    assert (tmp_path / "again.png").read_bytes() == (tmp_path / "first.png").read_bytes()
    img = cv2.imread(str(again.path), cv2.IMREAD_COLOR)
    label_bgr = np.array(STREET_LABEL_COLOUR[::-1], np.uint8)
    assert np.all(img == label_bgr, axis=2).sum() > 300  # the three street names, in their colour
    assert np.all(campus == label_bgr, axis=2).sum() == 0  # and none where the net keeps no names


def test_find_street_on_the_cached_lanes(tmp_path, monkeypatch, no_net_parse):
    monkeypatch.setattr(paths, "RUNS_DIR", tmp_path / "runs")
    lane_cache.cached_lane_network(JUNCTIONS_NET)
    no_net_parse()
    lanes = lane_cache.cached_lane_network(JUNCTIONS_NET)
    street = find_street(lanes, "  side   STREET ", "--from")
    assert street.name == "Side Street" and street.edges == street_names(lanes)["Side Street"]
    assert find_street(lanes, "ring", "--to").name == "Ring"
    with pytest.raises(CheckpointFormatError, match="--to: no street named 'Main Street' in the net 'junctions'"):
        find_street(lanes, "Main Street", "--to")

